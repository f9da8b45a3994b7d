//! `summary.json`: a run's figures (outcome, distance, time on level
//! ground, and one accuracy block per estimator), built from the running
//! statistics the closed loop keeps, so a run of any length is summarised
//! without holding its rows.
//!
//! Input: the scenario (for its name, seed, estimator and overrides) and the
//! [`RunResult`]. Output: a JSON value; [`crate::report::output`] writes it,
//! last, so a folder with a `summary.json` holds a complete run. Accuracy is
//! in degrees, against the parry ground truth.

use serde_json::json;

use crate::closed_loop::stats::{self, Accuracy};
use crate::closed_loop::{EstimateRow, Pick, RunResult, ESTIMATORS};
use crate::scenario::Scenario;

/// Accuracy of the estimates the controller used.
pub fn used_accuracy(rows: &[EstimateRow]) -> Accuracy {
    accuracy_of(rows, |r| r.slope_rad)
}

/// Accuracy (degrees) of the estimate `pick` selects, against ground truth.
pub fn accuracy_of<'a>(rows: impl IntoIterator<Item = &'a EstimateRow>, pick: Pick) -> Accuracy {
    stats::accuracy(
        rows.into_iter()
            .map(|r| (r.truth_rad.to_degrees(), pick(r).to_degrees())),
    )
}

/// The summary of a run, as written to `summary.json`: from the run's
/// statistics over every row, however many rows it kept.
pub fn summary(sc: &Scenario, res: &RunResult) -> serde_json::Value {
    let st = &res.stats;
    let acc = st.used.finish();
    let by_estimator: serde_json::Map<String, serde_json::Value> = ESTIMATORS
        .iter()
        .zip(&st.by_estimator)
        .map(|(&(name, _), a)| (name.to_owned(), json!(a.finish())))
        .collect();
    let last = st.last_step.map(|r| r.state);
    let (max_abs_roll_deg, max_abs_pitch_deg) = (st.max_abs_roll_deg, st.max_abs_pitch_deg);
    let time_on_level_frac = st.time_on_level_frac();
    json!({
        "scenario": sc.name,
        "outcome": res.outcome.as_str(),
        "sim_time_s": res.sim_time_s,
        "distance_m": res.distance_m,
        "max_abs_roll_deg": max_abs_roll_deg,
        "max_abs_pitch_deg": max_abs_pitch_deg,
        "time_on_level_frac": time_on_level_frac,
        "frames": res.frames,
        "seed": sc.seed,
        "estimator": sc.vision.estimator.name(),
        "final_pose": last.map(|s| json!({
            "x_m": s.position_in_world.x,
            "y_m": s.position_in_world.y,
            "heading_deg": s.heading_rad.to_degrees(),
        })),
        "accuracy": acc,
        "accuracy_by_estimator": by_estimator,
        "overrides": sc.overrides.iter().map(|o| json!({
            "key": o.key,
            "value": o.value,
        })).collect::<Vec<_>>(),
    })
}
