#!/usr/bin/env python3
"""Pass counts of the Table I behaviours over master seeds.

Runs `sim trials OUT/seed_S --scenarios DIR --no-rrd --set seed=S [--set ...]`
for each seed S (one `sim trials` at a time; it runs the six trials in
parallel), reads each `trials.json` and prints a Markdown report: checks
passed per seed, then one row per trial and behaviour with the number of
seeds that pass and the key value at each seed. A seed whose `trials.json`
already exists is not run again (delete it to rerun).

Usage:
  tools/trial_seeds.py --sim target/release/sim --scenarios scenarios/corridor \
      --seeds 1-10 --out runs/seeds [--set vision.estimator=bands ...] > report.md
"""
import argparse
import json
import os
import subprocess
import sys


def seed_list(text):
    out = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out.extend(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sim", default="target/release/sim")
    ap.add_argument("--scenarios", required=True)
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--out", required=True)
    ap.add_argument("--set", action="append", default=[], dest="sets")
    args = ap.parse_args()
    seeds = seed_list(args.seeds)
    results = {}
    for s in seeds:
        d = os.path.join(args.out, f"seed_{s}")
        path = os.path.join(d, "trials.json")
        if not os.path.exists(path):
            cmd = [args.sim, "trials", d, "--scenarios", args.scenarios, "--no-rrd",
                   "--set", f"seed={s}"]
            for kv in args.sets:
                cmd += ["--set", kv]
            print(f"seed {s}: {' '.join(cmd)}", file=sys.stderr)
            r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            if r.returncode != 0:
                print(f"seed {s} failed:\n{r.stderr}", file=sys.stderr)
                sys.exit(1)
        with open(path) as f:
            results[s] = json.load(f)["behaviours"]
    sets = " ".join(f"--set {kv}" for kv in args.sets)
    print("# Table I behaviours over master seeds\n")
    print(f"Each run: `sim trials DIR --scenarios {args.scenarios} --no-rrd --set seed=S {sets}`"
          " (written by `tools/trial_seeds.py`).\n")
    per_seed = ", ".join(
        f"seed {s}: {sum(c['pass'] for c in results[s])}/{len(results[s])}" for s in seeds)
    print(f"Checks passed per seed: {per_seed}.\n")
    print("| trial | behaviour | seeds passing | values (seed order) |")
    print("| --- | --- | --- | --- |")
    first = results[seeds[0]]
    for k, c in enumerate(first):
        vals = [results[s][k] for s in seeds]
        assert all(v["behaviour"] == c["behaviour"] and v["trial"] == c["trial"] for v in vals)
        passing = sum(v["pass"] for v in vals)
        shown = ", ".join(f"{v['value']:.2f}" for v in vals)
        print(f"| {c['trial']} | {c['behaviour']} | {passing}/{len(seeds)} | {shown} |")


if __name__ == "__main__":
    main()
