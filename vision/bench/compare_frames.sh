#!/usr/bin/env bash
# Times one whole `sim vision` process (PNG decoding included, one thread) on
# N rendered 640x480 frames of the traverse against OpenCV's pipeline alone
# on the same frames (vision/bench/opencv_frames.py), REPS alternations.
#
# Usage: vision/bench/compare_frames.sh [N=180] [REPS=3]
# Env:   VENV (default /tmp/vision-opencv-venv), SIM (default target/release/sim),
#        FRAMES (default /tmp/vision_frames_N; rendered if missing)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
n="${1:-180}"
reps="${2:-3}"
venv="${VENV:-/tmp/vision-opencv-venv}"
sim="${SIM:-$root/target/release/sim}"
frames="${FRAMES:-/tmp/vision_frames_$n}"
[[ -x "$sim" ]] || { echo "compare_frames: build $sim first (cargo build --release)" >&2; exit 1; }
if ! "$venv/bin/python" -c "import cv2, numpy" 2>/dev/null; then
    echo "installing opencv-python-headless and numpy into $venv" >&2
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q opencv-python-headless numpy
fi
if [[ $(ls "$frames"/*.png 2>/dev/null | wc -l) != "$n" ]]; then
    mkdir -p "$frames"
    for ((i = 0; i < n; i++)); do
        # Along the traverse, the heading swinging +-20 deg.
        x=$(awk -v i="$i" 'BEGIN { printf "%.2f", 10 + 0.5 * i }')
        h=$(awk -v i="$i" 'BEGIN { printf "%.2f", 20 * sin(i / 15) }')
        "$sim" render "$root/scenarios/traverse.toml" --x-m "$x" --y-m 30 \
            --heading-deg "$h" -o "$(printf '%s/f%03d.png' "$frames" "$i")" > /dev/null 2>&1 \
            || { echo "compare_frames: sim render failed for frame $i" >&2; exit 1; }
    done
fi
for ((r = 0; r < reps; r++)); do
    t0=$(date +%s.%N)
    RAYON_NUM_THREADS=1 "$sim" vision "$frames"/*.png > /dev/null
    t1=$(date +%s.%N)
    ours=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')
    cv=$("$venv/bin/python" "$root/vision/bench/opencv_frames.py" "$frames" | awk '{print $3}')
    awk -v o="$ours" -v c="$cv" -v n="$n" \
        'BEGIN { printf "sim vision (whole process) %s s, opencv pipeline alone %s s, %d frames: ratio %.2f (target <= 0.7)\n", o, c, n, o / c }'
done
