//! The closed loop: world → camera frame → slope estimates → controller →
//! rover, one fixed step at a time (the paper's Sec. VI).
//!
//! Inputs: a parsed [`Scenario`] and its built [`worlds::World`]. Every
//! `1 / control.rate_hz` seconds the camera renders a frame from the true
//! pose, `vision` estimates one line angle per cell, the roll-pitch sensor
//! turns the angles into slopes in the global frame (paper mode: angle minus
//! measured roll; perspective mode: the tilted stripe's vanishing point), each
//! estimate gets its ground truth, and the controller (or a scripted drive)
//! issues a yaw-rate command that holds until the next frame. Under the
//! `truth` estimator (privileged perception) no vision runs: every cell below
//! `skip_top_rows` gets the ground truth at its centre, and frames are
//! rendered only for observers that want them. Outputs: a
//! [`RunResult`] with one row per step and one per estimate.
//!
//! Memory: [`simulate_into`] hands every row to a [`RowSink`] as it is made
//! (the CLI streams them to `path.csv` and `estimates.csv`), folds them into
//! constant-size running statistics ([`RunStats`], from which `summary.json`
//! is written), and keeps in the [`RunResult`] at most [`Keep`]'s number of
//! rows, thinned evenly (every 2ᵏ-th row from the first, plus the last step)
//! when a run is longer. Peak memory is then independent of the run's
//! length. [`simulate`] keeps every row.
//!
//! Snow tracks: frames show a per-run track set, the world's own tracks
//! plus (with `rover.leaves_tracks`) the ruts the rover leaves as it drives,
//! grown one point every [`TRACK_POINT_SPACING_M`] of travel; runs may share
//! one set ([`simulate_with_tracks`]), so a later run sees an earlier one's
//! tracks. The world itself is never changed.
//!
//! Observers ([`Observer`]) see every step and frame but cannot change the
//! run, so recordings and progress bars never alter results. Time is simulated
//! time only; the wall clock is read only to fill [`StepTimes`] (what
//! `sim bench` reports), which nothing in the run reads back.

use std::time::Instant;

use glam::{DVec2, DVec3};

use crate::camera::Camera;
use crate::config::{Estimator, Scenario};
use crate::rover::{self, AttitudeReading, AttitudeSensor, RoverState, Stop};
use crate::truth::GroundTruth;

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Ran for the whole duration (or reached the last scripted waypoint).
    Completed,
    /// A wheel left the heightfield.
    LeftWorld,
    /// Roll or pitch passed the tip-over limit.
    TippedOver,
}

impl Outcome {
    /// The name used in `summary.json`.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Completed => "completed",
            Outcome::LeftWorld => "left_world",
            Outcome::TippedOver => "tipped_over",
        }
    }
}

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
    /// frames by the measured heading), radians (NaN where the frame is
    /// blind or the bands are seen end-on).
    pub vanishing_slope_rad: f64,
    /// The bands' world azimuth the vanishing estimator used: its fitted
    /// relative azimuth plus the measured heading, radians in `[0, π)` (NaN
    /// without one). The same for every row of a frame.
    pub vanishing_azimuth_rad: f64,
    /// Ground truth, radians (NaN where the ray misses the terrain).
    pub truth_rad: f64,
    /// Distance from the camera to the ground point, metres (NaN on a miss).
    pub range_m: f64,
    /// Estimator confidence in [0, 1].
    pub confidence: f64,
}

/// Everything a processed frame produced, for observers.
pub struct FrameRecord<'a> {
    /// Frame index.
    pub index: usize,
    /// Frame time, seconds.
    pub t_s: f64,
    /// The camera that took it (true pose).
    pub camera: &'a Camera,
    /// The rendered frame.
    pub frame: &'a crate::render::Frame,
    /// The vision result.
    pub estimate: &'a vision::FrameEstimate,
    /// The rows this frame added to `estimates.csv`.
    pub rows: &'a [EstimateRow],
    /// The controller's decision (None under a scripted drive).
    pub decision: Option<&'a nav::Decision>,
    /// Grid columns of the estimator.
    pub grid_cols: usize,
    /// Measured roll at this frame, radians.
    pub roll_measured_rad: f64,
}

/// Watches a run without changing it.
pub trait Observer {
    /// Called after each step (and once for the start state).
    fn on_step(&mut self, _row: &StepRow) {}
    /// Called after each processed frame.
    fn on_frame(&mut self, _frame: &FrameRecord<'_>) {}
    /// Whether this observer wants the camera frame processed at `t_s`.
    /// Under the `truth` estimator no frame is needed for the run itself,
    /// so one is rendered (and [`Observer::on_frame`] called) only when an
    /// observer wants it; under every other estimator all frames are
    /// rendered and observed. The answer never changes the run.
    fn wants_frame(&self, _t_s: f64) -> bool {
        true
    }
}

/// An observer that does nothing.
pub struct NoObserver;
impl Observer for NoObserver {
    fn wants_frame(&self, _t_s: f64) -> bool {
        false
    }
}

/// The result of one run.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// How it ended.
    pub outcome: Outcome,
    /// One row per step, starting with the initial state; with a [`Keep`]
    /// limit, every `steps_stride`-th row from the first, and the last.
    pub steps: Vec<StepRow>,
    /// One row per cell estimate per frame; with a [`Keep`] limit, every
    /// `estimates_stride`-th row from the first.
    pub estimates: Vec<EstimateRow>,
    /// 1 when `steps` holds every step; else the thinning stride.
    pub steps_stride: usize,
    /// 1 when `estimates` holds every estimate; else the thinning stride.
    pub estimates_stride: usize,
    /// Statistics over every row of the run, thinned or not.
    pub stats: RunStats,
    /// Simulated time at the end, seconds.
    pub sim_time_s: f64,
    /// Horizontal distance driven, metres.
    pub distance_m: f64,
    /// Frames processed.
    pub frames: usize,
}

/// Wall-clock time a run spent in each part of its closed loop, seconds
/// (filled by [`simulate_timed`]; `sim bench` divides by the frame count).
/// The parts are measured separately, so `total_s` minus their sum is what
/// no part names.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTimes {
    /// Before the first step: controller, vision parameters, the ground
    /// truth's heightfield, the start pose.
    pub setup_s: f64,
    /// Rendering frames.
    pub render_s: f64,
    /// The vision pipeline on each frame (`vision::estimate_with`).
    pub vision_s: f64,
    /// Turning cell lines into slopes for every estimator (paper,
    /// perspective, bands, vanishing fit and fusion), ground truth excluded.
    pub slopes_s: f64,
    /// Ground truth per estimate (or per cell under `truth`).
    pub truth_s: f64,
    /// The controller's grid and its evaluation (or pure pursuit).
    pub controller_s: f64,
    /// Rover integration (`rover::step`) and its own track points.
    pub rover_s: f64,
    /// The rest of each step: attitude reading, camera pose, the terrain
    /// slope under the rover, rows and observers.
    pub bookkeeping_s: f64,
    /// The whole call, setup included.
    pub total_s: f64,
}

/// Adds the time since `t` to `acc` and returns now.
#[inline]
fn lap(acc: &mut f64, t: Instant) -> Instant {
    let now = Instant::now();
    *acc += (now - t).as_secs_f64();
    now
}

/// Errors that stop a run before it starts.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The start pose does not fit on the world.
    #[error("start pose ({x_m}, {y_m}) m: the rover's wheels are not all on the world")]
    StartOffWorld {
        /// East, metres.
        x_m: f64,
        /// North, metres.
        y_m: f64,
    },
    /// The controller could not take the vision grid.
    #[error("controller: {0}")]
    Nav(#[from] nav::NavError),
    /// The rover's own tracks cannot be made from its parameters.
    #[error("rover tracks: {0}")]
    Tracks(#[from] worlds::TrackError),
    /// The row sink failed (a full disk, a vanished folder); the message
    /// names the file.
    #[error("{0:#}")]
    Sink(anyhow::Error),
}

/// Terrain under the rover flatter than this counts as level (the trials'
/// level-ground criterion), degrees.
pub const LEVEL_SLOPE_DEG: f64 = 5.0;

/// Picks one slope estimate (radians) out of an estimate row.
pub type Pick = fn(&EstimateRow) -> f64;

/// The slope estimators every row carries, by the names `summary.json` and
/// the study use.
pub const ESTIMATORS: [(&str, Pick); 4] = [
    ("paper", |r| r.paper_slope_rad),
    ("perspective", |r| r.perspective_slope_rad),
    ("bands", |r| r.bands_slope_rad),
    ("vanishing", |r| r.vanishing_slope_rad),
];

/// Where a run's rows go as they are made, in order. An error stops the run.
pub trait RowSink {
    /// One step's row.
    fn step(&mut self, row: &StepRow) -> anyhow::Result<()>;
    /// One processed frame's estimate rows (possibly none).
    fn estimates(&mut self, rows: &[EstimateRow]) -> anyhow::Result<()>;
}

/// A sink that drops every row (the rows kept in the [`RunResult`] are all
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

/// How many rows a [`RunResult`] keeps in memory.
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
struct Thinned<T> {
    items: Vec<T>,
    stride: usize,
    pushed: usize,
    cap: usize,
}

impl<T: Copy> Thinned<T> {
    fn new(cap: usize) -> Self {
        Self {
            items: Vec::new(),
            stride: 1,
            pushed: 0,
            cap: cap.max(2),
        }
    }

    fn push(&mut self, x: T) {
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
    fn holds_last(&self) -> bool {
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
    pub used: crate::stats::AccuracyAcc,
    /// Accuracy of each of [`ESTIMATORS`], in that order.
    pub by_estimator: [crate::stats::AccuracyAcc; ESTIMATORS.len()],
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

/// Travel between two points of the rover's own track, metres.
pub const TRACK_POINT_SPACING_M: f64 = 0.25;

/// Vision parameters for a scenario's camera.
pub fn estimator_params(sc: &Scenario) -> vision::EstimatorParams {
    let mut p = vision::EstimatorParams::for_size(sc.camera.width_px, sc.camera.height_px);
    if sc.vision.mask == crate::config::MaskChoice::Paper {
        p = p.paper();
    }
    p.grid.rows = sc.vision.grid_rows;
    p.grid.cols = sc.vision.grid_cols;
    if let Some(c) = sc.vision.min_confidence {
        p.min_confidence = c;
    }
    p.tracks.enabled = sc.vision.track_detector;
    p.tracks.max_deviation_rad = sc.vision.track_deviation_deg.to_radians();
    p.tracks.dark_ratio = sc.vision.track_dark_ratio;
    p
}

/// Runs a scenario to the end; frames show the world's own tracks and, with
/// `rover.leaves_tracks`, the rover's.
pub fn simulate(
    sc: &Scenario,
    world: &worlds::World,
    observer: &mut dyn Observer,
) -> Result<RunResult, RunError> {
    let mut tracks = world.tracks().clone();
    simulate_with_tracks(sc, world, &mut tracks, observer)
}

/// [`simulate_into`] with no sink, keeping every row.
pub fn simulate_with_tracks(
    sc: &Scenario,
    world: &worlds::World,
    tracks: &mut worlds::Tracks,
    observer: &mut dyn Observer,
) -> Result<RunResult, RunError> {
    simulate_into(sc, world, tracks, observer, &mut NoSink, Keep::ALL)
}

/// [`simulate`] that also reports where its wall time went (see
/// [`StepTimes`]); the result is identical to [`simulate`]'s.
pub fn simulate_timed(
    sc: &Scenario,
    world: &worlds::World,
    observer: &mut dyn Observer,
) -> Result<(RunResult, StepTimes), RunError> {
    let mut tracks = world.tracks().clone();
    let mut times = StepTimes::default();
    let res = simulate_inner(
        sc,
        world,
        &mut tracks,
        observer,
        &mut NoSink,
        Keep::ALL,
        &mut times,
    )?;
    Ok((res, times))
}

/// Runs a scenario on a track set that outlives the run (start it from
/// [`worlds::World::tracks`] or [`worlds::World::empty_tracks`]): frames
/// show `tracks`, and with `rover.leaves_tracks` the rover's ruts are
/// added to it, so a later run given the same set sees them. Runs sharing a
/// set run one after the other, so results stay deterministic. Every row
/// goes to `sink` as it is made; the result keeps at most `keep` rows.
pub fn simulate_into(
    sc: &Scenario,
    world: &worlds::World,
    tracks: &mut worlds::Tracks,
    observer: &mut dyn Observer,
    sink: &mut dyn RowSink,
    keep: Keep,
) -> Result<RunResult, RunError> {
    let mut times = StepTimes::default();
    simulate_inner(sc, world, tracks, observer, sink, keep, &mut times)
}

/// [`simulate_into`] adding its wall time, part by part, to `times`.
fn simulate_inner(
    sc: &Scenario,
    world: &worlds::World,
    tracks: &mut worlds::Tracks,
    observer: &mut dyn Observer,
    sink: &mut dyn RowSink,
    keep: Keep,
    times: &mut StepTimes,
) -> Result<RunResult, RunError> {
    let t_start = Instant::now();
    let controller = nav::Controller::paper().with_slope_sets(&sc.control.slope_sets())?;
    let vparams = estimator_params(sc);
    let truth = GroundTruth::new(world, sc.truth.offset_m);
    let mut sensor = AttitudeSensor::new(sc.sensor, sc.seed);
    let mut tracker = vanishing_tracker(sc);

    let start_xy = DVec2::new(sc.start.x_m, sc.start.y_m);
    let mut state = rover::place(world, &sc.rover, start_xy, sc.start.heading_rad, 0.0).ok_or(
        RunError::StartOffWorld {
            x_m: sc.start.x_m,
            y_m: sc.start.y_m,
        },
    )?;
    let truth_mode = sc.vision.estimator == Estimator::Truth;
    let mut own_track = if sc.rover.leaves_tracks {
        let id = tracks.begin(
            sc.rover.rut_width_m,
            sc.rover.track_m,
            sc.rover.rut_darkness,
        )?;
        tracks.push_point(id, state.position_in_world.truncate());
        Some((id, state.position_in_world.truncate()))
    } else {
        None
    };
    let n_steps = (sc.duration_s / sc.dt_s).round().max(1.0) as usize;
    let steps_per_frame = ((1.0 / sc.control.rate_hz) / sc.dt_s).round().max(1.0) as usize;

    let mut steps = Thinned::new(keep.max_steps);
    let mut estimates = Thinned::new(keep.max_estimates);
    let mut stats = RunStats::default();
    let mut cmd = 0.0;
    // The controller's one piece of state: its last output (lock-previous).
    let mut memory = nav::Memory::default();
    let mut measured = sensor.read(&state);
    let mut distance_m = 0.0;
    let mut frames = 0usize;
    let mut outcome = if rover::check_tip(&sc.rover, &state).is_err() {
        Some(Outcome::TippedOver)
    } else {
        None
    };
    let mut waypoint = 0usize;
    let mut t_s;
    let mut i = 0usize;
    let mut t = lap(&mut times.setup_s, t_start);
    loop {
        t_s = i as f64 * sc.dt_s;
        if outcome.is_none() && i.is_multiple_of(steps_per_frame) {
            measured = sensor.read(&state);
            let camera = Camera::from_rover_pose(
                &sc.camera,
                state.position_in_world,
                state.heading_rad,
                state.roll_rad,
                state.pitch_rad,
            );
            t = lap(&mut times.bookkeeping_s, t);
            // The truth oracle needs no pixels: render only for observers.
            let frame = (!truth_mode || observer.wants_frame(t_s)).then(|| {
                crate::render::render_with_tracks(
                    world,
                    tracks,
                    &camera,
                    &crate::render::RenderParams::from_camera(&sc.camera),
                    crate::seeds::stream_seed(sc.seed, "pixel_noise", frames as u64),
                )
            });
            t = lap(&mut times.render_s, t);
            let truth_before_s = times.truth_s;
            let (est, rows) = match (&frame, truth_mode) {
                (Some(f), false) => {
                    // The horizon from what the rover knows: intrinsics,
                    // mount and the measured attitude.
                    let cues = vision::FrameCues {
                        rgb: None,
                        horizon: vision::Horizon::from_camera(&known_camera_model(sc, &measured)),
                    };
                    let est = vision::estimate_with(&f.gray, &cues, &vparams);
                    t = lap(&mut times.vision_s, t);
                    let rows = estimate_rows(
                        sc,
                        &camera,
                        &est,
                        &measured,
                        &truth,
                        &mut tracker,
                        t_s,
                        frames,
                        &mut times.truth_s,
                    );
                    (est, rows)
                }
                _ => (
                    vision::FrameEstimate {
                        width: sc.camera.width_px,
                        height: sc.camera.height_px,
                        mask_thresholds: [0, 255],
                        mask_fraction: 0.0,
                        cells: Vec::new(),
                    },
                    truth_rows(sc, &camera, &truth, t_s, frames, &mut times.truth_s),
                ),
            };
            // The conversion's time less the truth inside it: slopes.
            let now = Instant::now();
            times.slopes_s += (now - t).as_secs_f64() - (times.truth_s - truth_before_s);
            t = now;
            let decision = match &sc.drive {
                None => {
                    let grid = slope_grid(sc, &rows);
                    let d = controller.evaluate_grid_with(&grid, &mut memory)?;
                    cmd = d.yaw_rate_deg_s.to_radians();
                    Some(d)
                }
                Some(_) => None,
            };
            t = lap(&mut times.controller_s, t);
            if let Some(frame) = &frame {
                observer.on_frame(&FrameRecord {
                    index: frames,
                    t_s,
                    camera: &camera,
                    frame,
                    estimate: &est,
                    rows: &rows,
                    decision: decision.as_ref(),
                    grid_cols: sc.vision.grid_cols,
                    roll_measured_rad: measured.roll_rad,
                });
            }
            sink.estimates(&rows).map_err(RunError::Sink)?;
            for r in &rows {
                stats.push_estimate(r);
                estimates.push(*r);
            }
            frames += 1;
            t = lap(&mut times.bookkeeping_s, t);
        }
        if let Some(d) = &sc.drive {
            let (c, done) = pure_pursuit(
                &state,
                &d.waypoints_m,
                &mut waypoint,
                d.lookahead_m,
                sc.rover.speed_m_s,
            );
            cmd = c;
            if done && outcome.is_none() {
                outcome = Some(Outcome::Completed);
            }
            t = lap(&mut times.controller_s, t);
        }
        let row = StepRow {
            t_s,
            state,
            yaw_rate_cmd_rad_s: cmd,
            measured,
            terrain_slope_rad: terrain_slope_rad(world, state.position_in_world),
        };
        observer.on_step(&row);
        sink.step(&row).map_err(RunError::Sink)?;
        stats.push_step(&row);
        steps.push(row);
        t = lap(&mut times.bookkeeping_s, t);
        if outcome.is_some() || i >= n_steps {
            break;
        }
        match rover::step(world, &sc.rover, &state, cmd, sc.dt_s) {
            Ok(next) => {
                distance_m += (next.position_in_world.truncate()
                    - state.position_in_world.truncate())
                .length();
                state = next;
                if let Some((id, last)) = own_track.as_mut() {
                    let xy = state.position_in_world.truncate();
                    if (xy - *last).length() >= TRACK_POINT_SPACING_M {
                        tracks.push_point(*id, xy);
                        *last = xy;
                    }
                }
            }
            Err(Stop::LeftWorld) => outcome = Some(Outcome::LeftWorld),
            Err(Stop::TippedOver) => {
                // Record the state that tipped, then stop.
                let (fwd, _) = rover::heading_axes(state.heading_rad);
                let xy = state.position_in_world.truncate() + fwd * sc.rover.speed_m_s * sc.dt_s;
                if let Some(s) = rover::place(
                    world,
                    &sc.rover,
                    xy,
                    state.heading_rad,
                    state.yaw_rate_rad_s,
                ) {
                    distance_m += (s.position_in_world.truncate()
                        - state.position_in_world.truncate())
                    .length();
                    state = s;
                }
                outcome = Some(Outcome::TippedOver);
                t = lap(&mut times.rover_s, t);
                i += 1;
                continue;
            }
        }
        t = lap(&mut times.rover_s, t);
        i += 1;
    }
    times.total_s += t_start.elapsed().as_secs_f64();
    let steps_stride = steps.stride;
    let holds_last = steps.holds_last();
    let mut steps = steps.items;
    if let (false, Some(last)) = (holds_last, stats.last_step) {
        steps.push(last);
    }
    Ok(RunResult {
        outcome: outcome.unwrap_or(Outcome::Completed),
        steps,
        estimates: estimates.items,
        steps_stride,
        estimates_stride: estimates.stride,
        stats,
        sim_time_s: t_s,
        distance_m,
        frames,
    })
}

/// Steepest terrain slope at a point, radians (0 off the world).
pub fn terrain_slope_rad(world: &worlds::World, p: DVec3) -> f64 {
    world
        .normal(p.x, p.y)
        .map(|n| n.z.clamp(-1.0, 1.0).acos())
        .unwrap_or(0.0)
}

/// The `vanishing` estimator's fusion over frames: the scenario's window and
/// the heading sensor's noise (the rover's own specification).
fn vanishing_tracker(sc: &Scenario) -> vision::vanishing::AzimuthTracker {
    vision::vanishing::AzimuthTracker::new(vision::vanishing::TrackerParams {
        window_frames: sc.vision.vanishing_window_frames,
        heading_noise_std_rad: sc.sensor.yaw_noise_std_deg.to_radians(),
        ..Default::default()
    })
}

/// The camera as the rover knows it: intrinsics, mount and the measured
/// attitude (yaw 0, position irrelevant).
fn known_camera_model(
    sc: &Scenario,
    measured: &AttitudeReading,
) -> vision::perspective::CameraModel {
    let known = Camera::from_rover_pose(
        &sc.camera,
        DVec3::ZERO,
        0.0,
        measured.roll_rad,
        measured.pitch_rad,
    );
    vision::perspective::CameraModel {
        fx_px: known.intrinsics.fx_px,
        fy_px: known.intrinsics.fy_px,
        cx_px: known.intrinsics.cx_px,
        cy_px: known.intrinsics.cy_px,
        world_from_camera: known.world_from_camera.matrix3,
    }
}

/// Turns a frame's cell estimates into `estimates.csv` rows: every slope
/// estimate, the one the controller uses, and the ground truth.
#[allow(clippy::too_many_arguments)]
fn estimate_rows(
    sc: &Scenario,
    camera: &Camera,
    est: &vision::FrameEstimate,
    measured: &AttitudeReading,
    truth: &GroundTruth,
    tracker: &mut vision::vanishing::AzimuthTracker,
    t_s: f64,
    frame: usize,
    truth_s: &mut f64,
) -> Vec<EstimateRow> {
    let model = known_camera_model(sc, measured);
    let pparams = vision::perspective::PerspectiveParams::default();
    // The bands' direction from this frame's own lines (the cells the
    // estimator uses), fused with the last frames by the measured heading.
    let lines: Vec<vision::vanishing::BandLine> = est
        .cells
        .iter()
        .filter(|c| c.row >= sc.vision.skip_top_rows)
        .map(|c| vision::vanishing::BandLine {
            u_px: c.u_px,
            v_px: c.v_px,
            angle_rad: c.angle_rad,
            weight: c.confidence,
        })
        .collect();
    let fit = vision::vanishing::fit_band_azimuth(
        &model,
        &lines,
        &vision::vanishing::VanishingParams::default(),
    );
    let vanishing_az = tracker.update(fit.as_ref(), measured.heading_rad);
    let vanishing_world_az = vanishing_az
        .map(|a| (a + measured.heading_rad).rem_euclid(std::f64::consts::PI))
        .unwrap_or(f64::NAN);
    est.cells
        .iter()
        .filter(|c| c.row >= sc.vision.skip_top_rows)
        .map(|c| {
            let paper = vision::paper_slope_rad(c.angle_rad, measured.roll_rad);
            let persp = vision::perspective::perspective_slope_rad(
                &model,
                c.u_px,
                c.v_px,
                c.angle_rad,
                &pparams,
            )
            .unwrap_or(f64::NAN);
            let bands = sc
                .vision
                .striation_azimuth_deg
                .and_then(|az_deg| {
                    vision::perspective::perspective_slope_known_stripe_rad(
                        &model,
                        c.u_px,
                        c.v_px,
                        c.angle_rad,
                        az_deg.to_radians() - measured.heading_rad,
                        &pparams,
                    )
                })
                .unwrap_or(f64::NAN);
            let vanishing = vanishing_az
                .and_then(|az| {
                    vision::perspective::perspective_slope_known_stripe_rad(
                        &model,
                        c.u_px,
                        c.v_px,
                        c.angle_rad,
                        az,
                        &pparams,
                    )
                })
                .unwrap_or(f64::NAN);
            let slope = match sc.vision.estimator {
                Estimator::Paper => paper,
                Estimator::Perspective => persp,
                Estimator::Bands => bands,
                Estimator::Vanishing => vanishing,
                // Truth rows come from `truth_rows`; never reached.
                Estimator::Truth => f64::NAN,
            };
            let t = Instant::now();
            let (truth_rad, range_m) = truth
                .slope_at_pixel(camera, c.u_px, c.v_px)
                .unwrap_or((f64::NAN, f64::NAN));
            lap(truth_s, t);
            EstimateRow {
                t_s,
                frame,
                row: c.row,
                col: c.col,
                u_px: c.u_px,
                v_px: c.v_px,
                image_angle_rad: c.angle_rad,
                slope_rad: slope,
                paper_slope_rad: paper,
                perspective_slope_rad: persp,
                bands_slope_rad: bands,
                vanishing_slope_rad: vanishing,
                vanishing_azimuth_rad: vanishing_world_az,
                truth_rad,
                range_m,
                confidence: c.confidence,
            }
        })
        .collect()
}

/// The `truth` estimator's rows: one per grid cell below `skip_top_rows`
/// whose centre ray hits the terrain, with the ground-truth slope there (the
/// construction of [`GroundTruth::slope_at_pixel`], as `truth_deg`) as the
/// slope the controller uses. No image line: `image_angle_rad` and the
/// vision estimates are NaN, confidence 1.
fn truth_rows(
    sc: &Scenario,
    camera: &Camera,
    truth: &GroundTruth,
    t_s: f64,
    frame: usize,
    truth_s: &mut f64,
) -> Vec<EstimateRow> {
    let t = Instant::now();
    let grid = vision::GridParams {
        rows: sc.vision.grid_rows,
        cols: sc.vision.grid_cols,
    };
    let layout = vision::grid::CellLayout::new(
        sc.camera.width_px as usize,
        sc.camera.height_px as usize,
        &grid,
    );
    let mut out = Vec::new();
    for row in sc.vision.skip_top_rows..sc.vision.grid_rows {
        for col in 0..sc.vision.grid_cols {
            let r = layout.rect(row * sc.vision.grid_cols + col);
            let u_px = 0.5 * (r.x0 + r.x1) as f64;
            let v_px = 0.5 * (r.y0 + r.y1) as f64;
            let Some((truth_rad, range_m)) = truth.slope_at_pixel(camera, u_px, v_px) else {
                continue;
            };
            out.push(EstimateRow {
                t_s,
                frame,
                row,
                col,
                u_px,
                v_px,
                image_angle_rad: f64::NAN,
                slope_rad: truth_rad,
                paper_slope_rad: f64::NAN,
                perspective_slope_rad: f64::NAN,
                bands_slope_rad: f64::NAN,
                vanishing_slope_rad: f64::NAN,
                vanishing_azimuth_rad: f64::NAN,
                truth_rad,
                range_m,
                confidence: 1.0,
            });
        }
    }
    lap(truth_s, t);
    out
}

/// The controller's input grid from a frame's rows (degrees; missing cells
/// and estimates without a solution are `None`).
fn slope_grid(sc: &Scenario, rows: &[EstimateRow]) -> nav::SlopeGrid {
    let (nr, nc) = (sc.vision.grid_rows, sc.vision.grid_cols);
    let mut slopes_deg = vec![None; nr * nc];
    for r in rows {
        if r.row < nr && r.col < nc && r.slope_rad.is_finite() {
            slopes_deg[r.row * nc + r.col] = Some(r.slope_rad.to_degrees());
        }
    }
    nav::SlopeGrid {
        rows: nr,
        cols: nc,
        slopes_deg,
    }
}

/// Pure pursuit along a waypoint polyline (Coulter, "Implementation of the
/// pure pursuit path tracking algorithm", CMU-RI-TR-92-01). Returns the yaw
/// rate command (rad/s) and whether the last waypoint has been reached.
fn pure_pursuit(
    s: &RoverState,
    waypoints: &[[f64; 2]],
    next: &mut usize,
    lookahead_m: f64,
    speed_m_s: f64,
) -> (f64, bool) {
    let p = s.position_in_world.truncate();
    // Advance past waypoints already within the look-ahead circle.
    while *next < waypoints.len() && (DVec2::from(waypoints[*next]) - p).length() < lookahead_m {
        *next += 1;
    }
    if *next >= waypoints.len() {
        let last = DVec2::from(waypoints[waypoints.len() - 1]);
        if (last - p).length() < 0.5 * lookahead_m || waypoints.len() == 1 {
            return (0.0, true);
        }
        *next = waypoints.len() - 1;
    }
    let target = DVec2::from(waypoints[*next]);
    let (fwd, left) = rover::heading_axes(s.heading_rad);
    let d = target - p;
    let ld = d.length().max(1e-6);
    let sin_alpha = d.dot(left) / ld;
    let curvature = 2.0 * sin_alpha / ld;
    // Behind the rover: turn at the full rate toward the target.
    let rate = if d.dot(fwd) < 0.0 && sin_alpha.abs() < 0.2 {
        speed_m_s * 2.0 / ld
    } else {
        speed_m_s * curvature
    };
    (rate, false)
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
