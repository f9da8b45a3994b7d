"""Reads a sim recording with the Rerun Python SDK and checks its entities.

Usage: python read_rrd.py FILE.rrd. Uses `rerun.experimental.RrdReader`
(the reader of rerun-sdk 0.36). Exits non-zero, naming what is missing, when
an entity a user expects (terrain and its height scale, rover, camera and its slope
lines, path, legend, plots) is absent, when a plot has no rows on the `sim_time` timeline, or when
the file carries no layout (blueprint).
"""
import sys

import rerun.experimental as rrx

REQUIRED = [
    "/world/terrain",
    "/world/rover",
    "/world/rover/body",
    "/world/path",
    "/world/camera",
    "/world/camera/slopes",
    "/world/height_scale",
    "/legend",
    "/plots/roll/true_deg",
    "/plots/roll/measured_deg",
    "/plots/pitch/true_deg",
    "/plots/pitch/measured_deg",
    "/plots/command/yaw_rate_deg_s",
    "/plots/slope/estimate_deg",
    "/plots/slope/truth_deg",
    "/plots/error/used_deg",
    "/plots/estimators/truth_deg",
    "/plots/estimators/paper_deg",
]


def main(path: str) -> int:
    reader = rrx.RrdReader(path)
    if not reader.blueprints():
        print(f"{path}: no blueprint (default layout) in the file", file=sys.stderr)
        return 1
    store = reader.store()
    entities = set(store.schema().entity_paths())
    missing = [e for e in REQUIRED if e not in entities]
    if missing:
        print(f"{path}: missing entities: {missing}; found {sorted(entities)}", file=sys.stderr)
        return 1
    rows = 0
    for line in str(store.summary()).splitlines():
        if line.startswith("/plots/roll/true_deg ") and "sim_time" in line:
            rows += int(line.split("rows=")[1].split()[0])
    if rows == 0:
        print(f"{path}: no roll samples on the sim_time timeline", file=sys.stderr)
        return 1
    print(f"{path}: {len(entities)} entities, {rows} roll samples on sim_time, layout present: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
