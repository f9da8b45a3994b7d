//! `summary.json`: a run's figures (outcome, distance, time on level
//! ground, and one accuracy block per estimator), built from the running
//! statistics the closed loop keeps, so a run of any length is summarised
//! without holding its rows.
//!
//! Input: the scenario (for its name, seed, estimator and overrides) and the
//! [`RunResult`]. Output: a JSON value; [`crate::report::output`] writes it,
//! last, so a folder with a `summary.json` holds a complete run. Accuracy is
//! in degrees, against the parry ground truth.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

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

/// A run's `summary.json`. Its keys are written sorted (the fields are
/// declared in that order and [`Summary::to_json`] goes through a sorted
/// map), so identical runs give identical bytes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Summary {
    /// Accuracy of the estimates the controller used.
    pub accuracy: Accuracy,
    /// Accuracy of every slope estimator on the same cells, by name
    /// ([`ESTIMATORS`]).
    pub accuracy_by_estimator: BTreeMap<String, Accuracy>,
    /// Distance driven, metres.
    pub distance_m: f64,
    /// The estimator the controller used ([`crate::scenario::Estimator::name`]).
    pub estimator: String,
    /// The last pose, if the run made a step.
    pub final_pose: Option<FinalPose>,
    /// Frames processed.
    pub frames: usize,
    /// Largest |pitch| over the run, degrees.
    pub max_abs_pitch_deg: f64,
    /// Largest |roll| over the run, degrees.
    pub max_abs_roll_deg: f64,
    /// How the run ended ([`crate::closed_loop::Outcome::as_str`]).
    pub outcome: String,
    /// The `--set` overrides applied, in order.
    pub overrides: Vec<OverrideRecord>,
    /// The scenario's name.
    pub scenario: String,
    /// The master seed.
    pub seed: u64,
    /// Simulated time, seconds.
    pub sim_time_s: f64,
    /// Fraction of steps on level terrain.
    pub time_on_level_frac: f64,
}

/// Where a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FinalPose {
    /// Heading, degrees counter-clockwise from +x.
    pub heading_deg: f64,
    /// East, metres.
    pub x_m: f64,
    /// North, metres.
    pub y_m: f64,
}

/// One `--set KEY=VALUE` override as recorded.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OverrideRecord {
    /// The dotted key.
    pub key: String,
    /// The value, as JSON.
    pub value: serde_json::Value,
}

impl Summary {
    /// A summary with every field `summary.json` can have (numbers zero,
    /// accuracy blocks empty, `final_pose` present): the field names a
    /// campaign's report may ask for, known before any run.
    pub fn template() -> Summary {
        let empty = stats::accuracy(std::iter::empty());
        Summary {
            accuracy: empty,
            accuracy_by_estimator: ESTIMATORS
                .iter()
                .map(|&(name, _)| (name.to_owned(), empty))
                .collect(),
            distance_m: 0.0,
            estimator: String::new(),
            final_pose: Some(FinalPose {
                heading_deg: 0.0,
                x_m: 0.0,
                y_m: 0.0,
            }),
            frames: 0,
            max_abs_pitch_deg: 0.0,
            max_abs_roll_deg: 0.0,
            outcome: String::new(),
            overrides: Vec::new(),
            scenario: String::new(),
            seed: 0,
            sim_time_s: 0.0,
            time_on_level_frac: 0.0,
        }
    }

    /// The summary as JSON, keys sorted.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }

    /// The text of `summary.json`: pretty JSON and a final newline.
    pub fn to_pretty(&self) -> String {
        let mut text = serde_json::to_string_pretty(&self.to_json()).unwrap_or_default();
        text.push('\n');
        text
    }
}

/// The summary of a run, as written to `summary.json`: from the run's
/// statistics over every row, however many rows it kept.
pub fn summary(sc: &Scenario, res: &RunResult) -> Summary {
    let st = &res.stats;
    Summary {
        accuracy: st.used.finish(),
        accuracy_by_estimator: ESTIMATORS
            .iter()
            .zip(&st.by_estimator)
            .map(|(&(name, _), a)| (name.to_owned(), a.finish()))
            .collect(),
        distance_m: res.distance_m,
        estimator: sc.vision.estimator.name().to_owned(),
        final_pose: st.last_step.map(|r| FinalPose {
            heading_deg: r.state.heading_rad.to_degrees(),
            x_m: r.state.position_in_world.x,
            y_m: r.state.position_in_world.y,
        }),
        frames: res.frames,
        max_abs_pitch_deg: st.max_abs_pitch_deg,
        max_abs_roll_deg: st.max_abs_roll_deg,
        outcome: res.outcome.as_str().to_owned(),
        overrides: sc
            .overrides
            .iter()
            .map(|o| OverrideRecord {
                key: o.key.clone(),
                value: serde_json::to_value(&o.value).unwrap_or(serde_json::Value::Null),
            })
            .collect(),
        scenario: sc.name.clone(),
        seed: sc.seed,
        sim_time_s: res.sim_time_s,
        time_on_level_frac: st.time_on_level_frac(),
    }
}
