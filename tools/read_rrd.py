"""Reads a sim recording with the Rerun Python SDK and checks its entities.

Usage: python read_rrd.py FILE.rrd. Exits non-zero, naming what is missing,
when an entity a user expects (terrain, rover, camera, slope lines, path,
plots) is absent or the sim_time timeline is empty.
"""
import sys

import rerun as rr

REQUIRED = [
    "/world/terrain",
    "/world/rover",
    "/world/path",
    "/world/camera",
    "/world/camera/slopes",
    "/plots/attitude/roll_deg",
    "/plots/attitude/pitch_deg",
    "/plots/attitude/yaw_rate_cmd_deg_s",
    "/plots/slope/estimate_deg",
    "/plots/slope/truth_deg",
]


def main(path: str) -> int:
    rec = rr.dataframe.load_recording(path)
    schema = rec.schema()
    entities = {c.entity_path for c in schema.component_columns()}
    missing = [e for e in REQUIRED if e not in entities]
    if missing:
        print(f"{path}: missing entities: {missing}; found {sorted(entities)}", file=sys.stderr)
        return 1
    table = rec.view(index="sim_time", contents="/plots/attitude/roll_deg").select().read_all()
    if table.num_rows == 0:
        print(f"{path}: no rows on the sim_time timeline", file=sys.stderr)
        return 1
    print(f"{path}: {len(entities)} entities, {table.num_rows} roll samples on sim_time: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
