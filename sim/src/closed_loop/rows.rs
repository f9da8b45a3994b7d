//! The rows a run makes and where they go: one [`StepRow`] per step (a
//! line of `path.csv`), one [`EstimateRow`] per cell estimate (a line of
//! `estimates.csv`), the [`RowSink`] that receives them as they are made,
//! how many a result keeps ([`Keep`], thinned evenly), and the constant-size
//! running statistics ([`RunStats`]) the summary is built from.
//!
//! Units: seconds, metres, radians (the CSV writer converts to degrees).
//! Nothing here does IO.

use crate::model::rover::{AttitudeReading, RoverState};
use crate::scenario::Estimator;

/// One row of `path.csv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRow {
    /// Simulated time, seconds.
    pub t_s: f64,
    /// Rover state at `t_s`.
    pub state: RoverState,
    /// Yaw-rate command in force, rad/s.
    pub yaw_rate_cmd_rad_s: f64,
    /// Attitude sensor reading at the last frame.
    pub measured: AttitudeReading,
    /// Slope of the terrain under the rover origin (steepest), radians.
    pub terrain_slope_rad: f64,
}

/// One row of `estimates.csv`: one cell estimate of one processed frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimateRow {
    /// Frame time, seconds.
    pub t_s: f64,
    /// Frame index.
    pub frame: usize,
    /// Grid row (0 = top).
    pub row: usize,
    /// Grid column (0 = left).
    pub col: usize,
    /// Line centre, pixels.
    pub u_px: f64,
    /// Line centre, pixels.
    pub v_px: f64,
    /// Image line angle, radians (CCW from horizontal).
    pub image_angle_rad: f64,
    /// Slope the controller used, radians.
    pub slope_rad: f64,
    /// Paper estimate (angle minus measured roll), radians.
    pub paper_slope_rad: f64,
    /// Perspective estimate, radians (NaN where it has no solution).
    pub perspective_slope_rad: f64,
    /// Perspective estimate for bands of the known azimuth
    /// (`vision.striation_azimuth_deg`) and the measured heading, radians
    /// (NaN without an azimuth, or where the bands are seen end-on).
    pub bands_slope_rad: f64,
    /// Perspective estimate for bands of the azimuth found in the frame (the
    /// vanishing point of the frame's lines on the horizon, fused over
    /// frames by the measured heading; with `vanishing_families = 2`, both
    /// families' vanishing points of this frame alone), radians (NaN where
    /// the frame is blind or the bands are seen end-on).
    pub vanishing_slope_rad: f64,
    /// The bands' world azimuth the vanishing estimator used: its fitted
    /// relative azimuth plus the measured heading, radians in `[0, π)` (NaN
    /// without one; with two families the frame's first fit, which may be
    /// either family). The same for every row of a frame.
    pub vanishing_azimuth_rad: f64,
    /// Ground truth, radians (NaN where the ray misses the terrain).
    pub truth_rad: f64,
    /// Distance from the camera to the ground point, metres (NaN on a miss).
    pub range_m: f64,
    /// Estimator confidence in [0, 1].
    pub confidence: f64,
}

/// Terrain under the rover flatter than this counts as level (the trials'
/// level-ground criterion), degrees.
pub const LEVEL_SLOPE_DEG: f64 = 5.0;

/// Picks one slope estimate (radians) out of an estimate row.
pub type Pick = fn(&EstimateRow) -> f64;

/// The slope estimator `e` gave a row, radians (`truth`: the ground truth).
pub const fn pick(e: Estimator) -> Pick {
    match e {
        Estimator::Paper => |r| r.paper_slope_rad,
        Estimator::Perspective => |r| r.perspective_slope_rad,
        Estimator::Bands => |r| r.bands_slope_rad,
        Estimator::Vanishing => |r| r.vanishing_slope_rad,
        Estimator::Truth => |r| r.truth_rad,
    }
}

/// The slope estimators every row carries, compared in `summary.json`'s
/// `accuracy_by_estimator`, the study and `estimates.csv`'s per-estimator
/// columns, with their names: [`Estimator::ALL`] in its order, but `truth`
/// (whose slope is the row's `truth_rad`).
pub const ESTIMATORS: [(&str, Pick); Estimator::ALL.len() - 1] = {
    let mut out = [("", pick(Estimator::Truth)); Estimator::ALL.len() - 1];
    let (mut i, mut k) = (0, 0);
    while i < Estimator::ALL.len() {
        let e = Estimator::ALL[i];
        if !matches!(e, Estimator::Truth) {
            out[k] = (e.name(), pick(e));
            k += 1;
        }
        i += 1;
    }
    out
};

/// Where a run's rows go as they are made, in order. An error stops the run.
pub trait RowSink {
    /// One step's row.
    fn step(&mut self, row: &StepRow) -> anyhow::Result<()>;
    /// One processed frame's estimate rows (possibly none).
    fn estimates(&mut self, rows: &[EstimateRow]) -> anyhow::Result<()>;
}

/// A sink that drops every row (the rows kept in the [`RunResult`](super::RunResult) are all
/// a caller needs).
pub struct NoSink;

impl RowSink for NoSink {
    fn step(&mut self, _row: &StepRow) -> anyhow::Result<()> {
        Ok(())
    }
    fn estimates(&mut self, _rows: &[EstimateRow]) -> anyhow::Result<()> {
        Ok(())
    }
}

/// How many rows a [`RunResult`](super::RunResult) keeps in memory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Keep {
    /// Most step rows kept (at least 2).
    pub max_steps: usize,
    /// Most estimate rows kept (at least 2).
    pub max_estimates: usize,
}

impl Keep {
    /// Every row, however long the run.
    pub const ALL: Keep = Keep {
        max_steps: usize::MAX,
        max_estimates: usize::MAX,
    };
    /// Enough for full-resolution figures and trial checks of runs up to
    /// about 25 minutes at 20 steps per second; a few MiB.
    pub const BOUNDED: Keep = Keep {
        max_steps: 1 << 15,
        max_estimates: 1 << 15,
    };
}

/// An evenly thinned list: holds every `stride`-th item pushed, from the
/// first; when it would pass `cap` items, it drops every other one and
/// doubles the stride. Deterministic, constant memory.
#[derive(Clone, Debug)]
pub(super) struct Thinned<T> {
    pub(super) items: Vec<T>,
    pub(super) stride: usize,
    pushed: usize,
    cap: usize,
}

impl<T: Copy> Thinned<T> {
    pub(super) fn new(cap: usize) -> Self {
        Self {
            items: Vec::new(),
            stride: 1,
            pushed: 0,
            cap: cap.max(2),
        }
    }

    pub(super) fn push(&mut self, x: T) {
        if self.pushed.is_multiple_of(self.stride) {
            if self.items.len() == self.cap {
                let mut k = 0;
                self.items.retain(|_| {
                    k += 1;
                    k % 2 == 1
                });
                self.stride *= 2;
                if !self.pushed.is_multiple_of(self.stride) {
                    self.pushed += 1;
                    return;
                }
            }
            self.items.push(x);
        }
        self.pushed += 1;
    }

    /// Whether the last item pushed is among those kept.
    pub(super) fn holds_last(&self) -> bool {
        self.pushed > 0 && (self.pushed - 1).is_multiple_of(self.stride)
    }
}

/// Statistics over every row of a run, in constant memory: what
/// `summary.json` reports.
#[derive(Clone, Debug, Default)]
pub struct RunStats {
    /// Step rows seen.
    pub steps: usize,
    /// Steps on terrain flatter than [`LEVEL_SLOPE_DEG`].
    pub level_steps: usize,
    /// Largest |roll| over the steps, degrees.
    pub max_abs_roll_deg: f64,
    /// Largest |pitch| over the steps, degrees.
    pub max_abs_pitch_deg: f64,
    /// The last step's row.
    pub last_step: Option<StepRow>,
    /// Estimate rows seen.
    pub estimates: usize,
    /// Accuracy of the slopes the controller used.
    pub used: crate::closed_loop::stats::AccuracyAcc,
    /// Accuracy of each of [`ESTIMATORS`], in that order.
    pub by_estimator: [crate::closed_loop::stats::AccuracyAcc; ESTIMATORS.len()],
}

impl RunStats {
    /// Folds in one step.
    pub fn push_step(&mut self, r: &StepRow) {
        self.steps += 1;
        if r.terrain_slope_rad.to_degrees() < LEVEL_SLOPE_DEG {
            self.level_steps += 1;
        }
        self.max_abs_roll_deg = self
            .max_abs_roll_deg
            .max(r.state.roll_rad.to_degrees().abs());
        self.max_abs_pitch_deg = self
            .max_abs_pitch_deg
            .max(r.state.pitch_rad.to_degrees().abs());
        self.last_step = Some(*r);
    }

    /// Folds in one estimate.
    pub fn push_estimate(&mut self, r: &EstimateRow) {
        self.estimates += 1;
        let t = r.truth_rad.to_degrees();
        self.used.push(t, r.slope_rad.to_degrees());
        for (acc, (_, pick)) in self.by_estimator.iter_mut().zip(ESTIMATORS) {
            acc.push(t, pick(r).to_degrees());
        }
    }

    /// Fraction of steps on level terrain.
    pub fn time_on_level_frac(&self) -> f64 {
        self.level_steps as f64 / self.steps.max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::Thinned;

    #[test]
    fn thinned_keeps_every_stride_th_item_within_its_cap() {
        let mut checked = 0;
        for cap in [2usize, 3, 4, 7, 16] {
            for n in [0usize, 1, 2, 5, 16, 17, 100, 1000] {
                let mut t = Thinned::new(cap);
                for i in 0..n {
                    t.push(i);
                }
                assert!(t.items.len() <= cap, "cap {cap} n {n}: {}", t.items.len());
                let want: Vec<usize> = (0..n).step_by(t.stride).collect();
                assert_eq!(t.items, want, "cap {cap} n {n} stride {}", t.stride);
                assert_eq!(t.holds_last(), n > 0 && want.last() == Some(&(n - 1)));
                if n <= cap {
                    assert_eq!(t.stride, 1, "cap {cap} n {n}");
                }
                checked += 1;
            }
        }
        assert_eq!(checked, 40);
    }
}
