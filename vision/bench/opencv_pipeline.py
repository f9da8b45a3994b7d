#!/usr/bin/env python3
"""OpenCV peer of the vision pipeline, for benchmarks (vision/benches/pipeline.rs).

Runs the same stages on the same 640x480 frame, single-threaded:
GaussianBlur x2 (sigma_low = width/200 and 2*sigma_low, as the Rust defaults),
difference rescaled to uint8, Canny, then HoughLines on each of the 8x8 cells
at 1 px / 0.5 degree resolution, keeping the strongest line per cell.
Prints milliseconds per frame (median over repetitions) and per stage.

Usage: opencv_pipeline.py FRAME.png [--reps N]
Needs the PyPI packages opencv-python-headless and numpy.
"""
import argparse
import statistics
import sys
import time

import cv2
import numpy as np


def pipeline(img, timings=None):
    h, w = img.shape
    s_low = w / 200.0
    t0 = time.perf_counter()
    low = cv2.GaussianBlur(img, (0, 0), s_low)
    high = cv2.GaussianBlur(img, (0, 0), 2.0 * s_low)
    dog = cv2.addWeighted(low, 4.0, high, -4.0, 128.0)
    t1 = time.perf_counter()
    edges = cv2.Canny(dog, 40, 100)
    t2 = time.perf_counter()
    out = []
    for r in range(8):
        for c in range(8):
            x0, x1 = c * w // 8, (c + 1) * w // 8
            y0, y1 = r * h // 8, (r + 1) * h // 8
            lines = cv2.HoughLines(edges[y0:y1, x0:x1], 1, np.pi / 360, 20)
            out.append(None if lines is None or len(lines) == 0 else tuple(lines[0][0]))
    t3 = time.perf_counter()
    if timings is not None:
        timings["blur_dog"].append(t1 - t0)
        timings["canny"].append(t2 - t1)
        timings["hough"].append(t3 - t2)
        timings["total"].append(t3 - t0)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("frame")
    ap.add_argument("--reps", type=int, default=200)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    img = cv2.imread(args.frame, cv2.IMREAD_GRAYSCALE)
    if img is None:
        sys.exit(f"cannot read {args.frame}")
    for _ in range(10):
        pipeline(img)
    timings = {k: [] for k in ("blur_dog", "canny", "hough", "total")}
    for _ in range(args.reps):
        pipeline(img, timings)
    found = sum(1 for l in pipeline(img) if l is not None)
    med = {k: statistics.median(v) * 1e3 for k, v in timings.items()}
    print(f"opencv {cv2.__version__} threads=1 frame {img.shape[1]}x{img.shape[0]}: "
          f"blur+dog {med['blur_dog']:.2f} ms, canny {med['canny']:.2f} ms, "
          f"hough {med['hough']:.2f} ms, cells with a line {found}/64")
    print(f"opencv_ms_per_frame {med['total']:.3f}")


if __name__ == "__main__":
    main()
