#!/usr/bin/env python3
"""Golden outputs of the exported nav controller, computed by fuzzylite itself.

Reads nav/tests/data/paper_export.fll (Controller::paper().to_fll(); the Rust
test `export_is_up_to_date` keeps it current, UPDATE_GOLDEN=1 rewrites it),
evaluates it with pyfuzzylite on a few hundred random and edge input rows and
writes nav/tests/data/fuzzylite_golden.csv (12 inputs, fuzzylite's output).
The Rust test `fuzzylite_agrees` checks nav against that file.

Setup (once):  python3 -m venv /tmp/fzvenv && /tmp/fzvenv/bin/pip install pyfuzzylite==8.0.6
Run:           /tmp/fzvenv/bin/python nav/tools/fuzzylite_golden.py
Only complete inputs (no NaN): fuzzylite has no notion of a missing input.
"""
import csv
import pathlib

import fuzzylite as fl
import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
DATA = HERE.parent / "tests" / "data"
BREAKPOINTS = [3.0, 7.0, 12.0, 18.0]


def rows(rng):
    out = []
    # Uniform over the interesting range.
    out += list(rng.uniform(-30.0, 30.0, size=(200, 12)))
    # Mostly small slopes (level ground with noise).
    out += list(rng.normal(0.0, 4.0, size=(40, 12)))
    # Values at and around the set breakpoints.
    pts = np.array([s * b + e for b in BREAKPOINTS for s in (-1, 1) for e in (-1e-9, 0.0, 1e-9, 0.5, -0.5)] + [0.0])
    out += list(rng.choice(pts, size=(80, 12)))
    # Structured scenes: hills left/right, hillsides, hilltop edges, extremes.
    for k in [0.0, 2.0, 5.0, 9.0, 15.0, 25.0, 89.0, 90.0, 150.0]:
        for sign in (1.0, -1.0):
            v = sign * k
            out.append(np.full(12, v))  # hillside / uniform
            right = np.zeros(12); right[[2, 3, 6, 7, 10, 11]] = v
            out.append(right)
            left = np.zeros(12); left[[0, 1, 4, 5, 8, 9]] = v
            out.append(left)
            near = np.zeros(12); near[8:] = v
            out.append(near)
            far = np.zeros(12); far[:4] = v
            out.append(far)
    return np.array(out)


def main():
    fll_path = DATA / "paper_export.fll"
    engine = fl.FllImporter().from_string(fll_path.read_text())
    assert len(engine.input_variables) == 12
    assert len(engine.rule_blocks[0].rules) == 14, "expected the expanded 14-rule export"
    names = [v.name for v in engine.input_variables]
    out_var = engine.output_variables[0]
    x = rows(np.random.default_rng(20080519))
    for j, v in enumerate(engine.input_variables):
        v.value = x[:, j]
    engine.process()
    y = np.atleast_1d(out_var.value)
    assert y.shape == (x.shape[0],) and np.all(np.isfinite(y))
    with open(DATA / "fuzzylite_golden.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(names + [out_var.name])
        for xi, yi in zip(x, y):
            w.writerow([repr(float(v)) for v in xi] + [repr(float(yi))])
    print(f"fuzzylite {fl.__version__}: wrote {len(y)} rows; output range {y.min():.3f}..{y.max():.3f}")


if __name__ == "__main__":
    main()
