#!/usr/bin/env bash
# Runs the vision pipeline benchmark (criterion, Rust: our pipeline and the
# imageproc-built peer) and the OpenCV peer on the same 640x480 frame, and
# prints ms per frame and the ratios. Single-threaded throughout.
#
# Usage: vision/bench/compare.sh            (from anywhere inside the repo)
# Env:   VENV (default /tmp/vision-opencv-venv), CARGO_TARGET_DIR (default target/)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
venv="${VENV:-/tmp/vision-opencv-venv}"
target="${CARGO_TARGET_DIR:-$root/target}"
frame="${VISION_BENCH_FRAME:-${TMPDIR:-/tmp}/vision_bench_frame.png}"

if ! "$venv/bin/python" -c "import cv2, numpy" 2>/dev/null; then
    echo "installing opencv-python-headless and numpy into $venv" >&2
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q opencv-python-headless numpy
fi

cd "$root"
VISION_BENCH_FRAME="$frame" CARGO_TARGET_DIR="$target" \
    cargo bench -p vision --bench pipeline -- 'pipeline_fht|pipeline_accumulator|pipeline_auto_rgb_horizon|pipeline_paper_mask|imageproc_pipeline' >&2

cv_out="$("$venv/bin/python" "$root/vision/bench/opencv_pipeline.py" "$frame")"
echo "$cv_out"
cv_ms="$(echo "$cv_out" | awk '/^opencv_ms_per_frame/ {print $2}')"

"$venv/bin/python" - "$target/criterion/vision_640x480" "$cv_ms" <<'PY'
import json, sys, os
base, cv_ms = sys.argv[1], float(sys.argv[2])
def ms(name):
    with open(os.path.join(base, name, "new", "estimates.json")) as f:
        return json.load(f)["median"]["point_estimate"] / 1e6
fht, acc, ip = ms("pipeline_fht"), ms("pipeline_accumulator"), ms("imageproc_pipeline")
auto, paper = ms("pipeline_auto_rgb_horizon"), ms("pipeline_paper_mask")
print(f"vision (FHT, default: auto mask, gray)        {fht:7.2f} ms/frame")
print(f"vision (FHT, auto mask, colour + horizon)     {auto:7.2f} ms/frame")
print(f"vision (FHT, paper mask)                      {paper:7.2f} ms/frame")
print(f"vision (accumulator)    {acc:7.2f} ms/frame")
print(f"imageproc pipeline      {ip:7.2f} ms/frame")
print(f"opencv pipeline         {cv_ms:7.2f} ms/frame")
print(f"ratio vision_auto_rgb_horizon/opencv  {auto / cv_ms:5.2f}  (target <= 0.7)")
print(f"ratio vision_fht/opencv               {fht / cv_ms:5.2f}  (target <= 0.7)")
print(f"ratio opencv/vision_fht     {cv_ms / fht:5.2f}  (target >= 1)")
print(f"ratio imageproc/vision_fht  {ip / fht:5.2f}  (target >= 3)")
print(f"ratio opencv/vision_acc     {cv_ms / acc:5.2f}")
print(f"ratio imageproc/vision_acc  {ip / acc:5.2f}")
PY
