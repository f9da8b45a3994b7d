#!/usr/bin/env python3
"""Golden outputs of the exported nav controller, computed by fuzzylite itself.

Reads nav/tests/data/paper_export.fll (Controller::paper().to_fll(); the Rust
test `export_is_up_to_date` keeps it current, UPDATE_GOLDEN=1 rewrites it),
evaluates it with pyfuzzylite on a few hundred random and edge input rows and
writes nav/tests/data/fuzzylite_golden.csv (12 inputs, fuzzylite's output).
The Rust test `fuzzylite_agrees` checks nav against that file.

It also writes nav/tests/data/fuzzylite_sequence.csv: a sequence of frames
evaluated one after another on one engine, mixing complete rows with blind
rows (every input NaN, so no rule fires). With `lock-previous: true` (switched
on in the export for this sequence) fuzzylite
holds the previous output on a blind row (the default before any output); the
Rust test `fuzzylite_holds_on_blind_frames` checks nav's Memory against it.

Setup (once):  python3 -m venv /tmp/fzvenv && /tmp/fzvenv/bin/pip install pyfuzzylite==8.0.6
Run:           /tmp/fzvenv/bin/python nav/tools/fuzzylite_golden.py
Only complete or all-NaN inputs: fuzzylite has no notion of a missing input
(nav's partial-missing semantics are checked by nav's own tests).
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
    write_sequence(fll_path, np.random.default_rng(20080520))


def write_sequence(fll_path, rng):
    # The export with lock-previous switched on (the Rust test does the same).
    text = fll_path.read_text().replace("lock-previous: false", "lock-previous: true")
    engine = fl.FllImporter().from_string(text)
    out_var = engine.output_variables[0]
    assert out_var.lock_previous, "expected lock-previous: true"
    names = [v.name for v in engine.input_variables]
    seq = [np.full(12, np.nan)]  # blind before any output: the default
    for _ in range(40):
        seq.append(rng.uniform(-25.0, 25.0, size=12))
        for _ in range(int(rng.integers(0, 3))):
            seq.append(np.full(12, np.nan))
    n_blind = 0
    with open(DATA / "fuzzylite_sequence.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(names + [out_var.name])
        for xi in seq:
            for j, v in enumerate(engine.input_variables):
                v.value = xi[j]
            engine.process()
            yi = float(np.atleast_1d(out_var.value)[-1])
            assert np.isfinite(yi)
            n_blind += bool(np.isnan(xi).all())
            w.writerow([repr(float(v)) for v in xi] + [repr(yi)])
    print(f"sequence: {len(seq)} frames, {n_blind} blind")


if __name__ == "__main__":
    main()
