#!/usr/bin/env python3
"""OpenCV's pipeline alone (vision/bench/opencv_pipeline.py) over every PNG in
a folder, decoded beforehand: the peer of one `sim vision` process on the
same files. Single-threaded. Prints the frame count and the seconds taken.

Usage: opencv_frames.py DIR
"""
import glob
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cv2  # noqa: E402
from opencv_pipeline import pipeline  # noqa: E402


def main():
    cv2.setNumThreads(1)
    files = sorted(glob.glob(os.path.join(sys.argv[1], "*.png")))
    if not files:
        sys.exit(f"opencv_frames.py: no PNG files in {sys.argv[1]}")
    imgs = [cv2.imread(f, cv2.IMREAD_GRAYSCALE) for f in files]
    t0 = time.perf_counter()
    for im in imgs:
        pipeline(im)
    print(f"opencv_frames {len(imgs)} {time.perf_counter() - t0:.3f}")


if __name__ == "__main__":
    main()
