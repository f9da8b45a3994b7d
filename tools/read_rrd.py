"""Reads a sim recording with the Rerun Python SDK and checks its entities.

Usage: python read_rrd.py FILE.rrd. Uses `rerun.experimental.RrdReader`
(the reader of rerun-sdk 0.36). Exits non-zero, naming what is missing, when
an entity a user expects (terrain and its height scale, rover, camera and its slope
lines, path, legend, plots) is absent, when a plot has no rows on the `sim_time` timeline, or when
the file carries no layout (blueprint). When a `summary.json` lies beside
the file, the recording's properties `summary` and `accuracy/<estimator>`
must carry its figures, equal to the last bit.
"""
import json
import math
import os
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


def properties(reader) -> dict:
    """The recording properties, as {entity: {field: value}}."""
    props = {}
    for chunk in reader.store().stream().to_chunks():
        entity = str(chunk.entity_path)
        if not entity.startswith("/__properties"):
            continue
        batch = chunk.to_record_batch()
        fields = props.setdefault(entity[len("/__properties"):].lstrip("/"), {})
        for name in batch.schema.names:
            values = batch.column(name).to_pylist()
            value = values[-1] if values else None
            while isinstance(value, list):
                value = value[0] if value else None
            fields[name.split(":")[-1]] = value
    return props


def check_summary(path: str, props: dict) -> list:
    """Differences between the properties and summary.json beside `path`;
    returns the list of problems and the number of figures compared."""
    with open(os.path.join(os.path.dirname(path) or ".", "summary.json")) as f:
        summary = json.load(f)
    want = {("summary", k): summary[k] for k in [
        "sim_time_s", "distance_m", "max_abs_roll_deg", "max_abs_pitch_deg",
        "time_on_level_frac", "frames"]}
    if summary.get("final_pose"):
        for k in ["x_m", "y_m", "heading_deg"]:
            want[("summary", "final_" + k)] = summary["final_pose"][k]
    for k, v in summary["accuracy"].items():
        want[("summary", k)] = v
    for est, acc in summary["accuracy_by_estimator"].items():
        for k, v in acc.items():
            want[("accuracy/" + est, k)] = v
    problems = []
    for (entity, field), v in want.items():
        got = props.get(entity, {}).get(field)
        if v is None:
            if got is not None and not (isinstance(got, float) and math.isnan(got)):
                problems.append(f"{entity}:{field} = {got}, summary.json has null")
        elif got != v:
            problems.append(f"{entity}:{field} = {got}, summary.json has {v}")
    return problems, len(want)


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
    props = properties(reader)
    if not props.get("", {}).get("name"):
        print(f"{path}: the recording has no name; properties {props}", file=sys.stderr)
        return 1
    checked = ""
    if os.path.exists(os.path.join(os.path.dirname(path) or ".", "summary.json")):
        problems, n = check_summary(path, props)
        if problems:
            print(f"{path}: properties disagree with summary.json:", *problems, sep="\n  ",
                  file=sys.stderr)
            return 1
        checked = f", {n} figures equal to summary.json's"
    print(f"{path}: {len(entities)} entities, {rows} roll samples on sim_time, layout present"
          f"{checked}: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
