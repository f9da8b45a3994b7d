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

//!
//! Files: this one holds the loop ([`simulate_into`]) and what a run
//! returns; [`rows`] the rows, sinks and running statistics; [`estimates`]
//! the conversion of a frame's cell lines into slopes for every estimator;
//! [`stats`] the accuracy statistics; `drive` the scripted drive.

mod drive;
pub mod estimates;
pub mod rows;
pub mod stats;

use std::time::Instant;

use glam::{DVec2, DVec3};

use crate::model::camera::Camera;
use crate::model::rover::{self, AttitudeSensor, Stop};
use crate::model::truth::GroundTruth;
use crate::scenario::{Estimator, Scenario};

use drive::pure_pursuit;
pub use estimates::estimator_params;
use estimates::{estimate_rows, known_camera_model, slope_grid, truth_rows, vanishing_tracker};
use rows::Thinned;
pub use rows::{
    EstimateRow, Keep, NoSink, Pick, RowSink, RunStats, StepRow, ESTIMATORS, LEVEL_SLOPE_DEG,
};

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
    /// Every outcome.
    pub const ALL: [Outcome; 3] = [Outcome::Completed, Outcome::LeftWorld, Outcome::TippedOver];

    /// The name used in `summary.json`.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Completed => "completed",
            Outcome::LeftWorld => "left_world",
            Outcome::TippedOver => "tipped_over",
        }
    }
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
    /// The controller's input set of each row's slope (`rows[i]` is in set
    /// `terms[i]`), under the sets the run's controller uses; `Missing`
    /// for a row without a slope.
    pub terms: &'a [&'a str],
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
pub(super) fn lap(acc: &mut f64, t: Instant) -> Instant {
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

/// Travel between two points of the rover's own track, metres.
pub const TRACK_POINT_SPACING_M: f64 = 0.25;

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

/// The checks [`simulate_into`] makes before its first step (the
/// controller's slope sets, the start pose on the world), without running:
/// a caller can refuse a run before it touches its output folder.
pub fn preflight(sc: &Scenario, world: &worlds::World) -> Result<(), RunError> {
    start(sc, world).map(|_| ())
}

/// A run's controller and the rover placed at its start pose.
fn start(
    sc: &Scenario,
    world: &worlds::World,
) -> Result<(nav::Controller, rover::RoverState), RunError> {
    let mut controller = nav::Controller::paper().with_slope_sets(&sc.control.slope_sets())?;
    if let Some(on) = sc.control.lock_previous {
        controller = controller.with_lock_previous(on);
    }
    let start_xy = DVec2::new(sc.start.x_m, sc.start.y_m);
    let state = rover::place(world, &sc.rover, start_xy, sc.start.heading_rad, 0.0).ok_or(
        RunError::StartOffWorld {
            x_m: sc.start.x_m,
            y_m: sc.start.y_m,
        },
    )?;
    Ok((controller, state))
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
    let (controller, mut state) = start(sc, world)?;
    let vparams = estimator_params(sc);
    let truth = GroundTruth::new(world, sc.truth.offset_m);
    let mut sensor = AttitudeSensor::new(sc.sensor, sc.seed);
    let mut tracker = vanishing_tracker(sc);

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
    // Frames come every `steps_per_frame` steps, which `rate_hz` only
    // approximates when its period is not a whole number of `dt_s`; the
    // hold counts frames of that actual period (a part in 10⁹ of slack
    // keeps a whole number of frames whole).
    let frame_period_s = steps_per_frame as f64 * sc.dt_s;
    let mut memory = match sc.control.hold_max_s {
        Some(s) => nav::Memory::with_hold_limit((s / frame_period_s + 1e-9).floor() as usize),
        None => nav::Memory::default(),
    };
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
                    crate::model::seeds::stream_seed(sc.seed, "pixel_noise", frames as u64),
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
                let terms: Vec<&str> = rows
                    .iter()
                    .map(|r| controller.input_term(r.slope_rad.to_degrees()))
                    .collect();
                observer.on_frame(&FrameRecord {
                    index: frames,
                    t_s,
                    camera: &camera,
                    frame,
                    estimate: &est,
                    rows: &rows,
                    terms: &terms,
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
            Err(Stop::LeftWorld) => {
                // The step would leave the world: the run ends at the last
                // recorded row (a row one step later would repeat its pose).
                outcome = Some(Outcome::LeftWorld);
                lap(&mut times.rover_s, t);
                break;
            }
            Err(Stop::TippedOver) => {
                // Record the state that tipped, then stop.
                outcome = Some(Outcome::TippedOver);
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
                } else {
                    // The tipping pose is not on the world: the last row
                    // stands (a row one step later would repeat its pose).
                    lap(&mut times.rover_s, t);
                    break;
                }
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
