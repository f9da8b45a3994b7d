#!/usr/bin/env bash
# Checks a recording with the real Rerun tools of the SDK's exact version:
# `rerun rrd verify`, then the Python SDK's reader lists the entities a user
# expects to see. Installs rerun-sdk==0.36.3 into a venv under /tmp if needed.
# Usage: tools/verify_rrd.sh runs/trial4/recording.rrd
set -euo pipefail
rrd=${1:?usage: tools/verify_rrd.sh FILE.rrd}
venv=${RERUN_VENV:-/tmp/sim-rerun-venv}
if [[ ! -x $venv/bin/rerun ]]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet "rerun-sdk==0.36.3"
fi
"$venv/bin/rerun" analytics disable >/dev/null 2>&1 || true
"$venv/bin/rerun" rrd verify "$rrd"
"$venv/bin/python" "$(dirname "$0")/read_rrd.py" "$rrd"
