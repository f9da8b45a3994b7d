#!/usr/bin/env bash
# Screenshots a recording in the real Rerun viewer of the SDK's exact
# version (rerun-sdk==0.36.3, installed into a venv under /tmp if needed),
# under a virtual X server: the viewer opens the file with the recording's
# own layout, and `--screenshot-to` saves the window once it has loaded.
# Needs xvfb-run (Debian: apt-get install xvfb) and a Vulkan or GL driver
# (Mesa's software ones do); xdotool, if present, keeps the pointer off the
# window so no hover tooltip covers the views.
# Usage: tools/rrd_screenshot.sh FILE.rrd OUT.png [WIDTHxHEIGHT]
set -euo pipefail
rrd=${1:?usage: tools/rrd_screenshot.sh FILE.rrd OUT.png [WIDTHxHEIGHT]}
out=${2:?usage: tools/rrd_screenshot.sh FILE.rrd OUT.png [WIDTHxHEIGHT]}
size=${3:-1600x1000}
venv=${RERUN_VENV:-/tmp/sim-rerun-venv}
command -v xvfb-run >/dev/null || { echo "rrd_screenshot: needs xvfb-run (apt-get install xvfb)" >&2; exit 77; }
if [[ ! -x $venv/bin/rerun ]]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet "rerun-sdk==0.36.3"
fi
"$venv/bin/rerun" analytics disable >/dev/null 2>&1 || true
rm -f "$out"
log=$(mktemp)
# The 0.36.3 viewer can panic while quitting after it has saved the
# screenshot, so success is the file, not the exit status.
xvfb-run -a -s "-screen 0 3840x2160x24" bash -c '
  if command -v xdotool >/dev/null; then
    (for _ in $(seq 120); do xdotool mousemove 3839 2159 2>/dev/null; sleep 0.5; done) &
  fi
  exec "$0" "$1" --window-size "$2" --screenshot-to "$3"
' "$venv/bin/rerun" "$rrd" "$size" "$out" >"$log" 2>&1 || true
if [[ ! -s $out ]]; then
  echo "rrd_screenshot: the viewer saved no screenshot; its log:" >&2
  cat "$log" >&2
  exit 1
fi
rm -f "$log"
echo "$out"
