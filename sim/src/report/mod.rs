//! Running one scenario into an output folder, as `sim run`, `sim trials`
//! and `sim sweep` do: the observers of a run (progress bar, the frame kept
//! for `frame.png`, the Rerun recording) and [`run_into`], which streams the
//! rows to `path.csv` and `estimates.csv` and writes the figures and
//! `summary.json` last.
//!
//! Input: a loaded scenario and world ([`crate::scenario::load_with`]), an
//! output folder and the recording sinks. Output: the files listed in
//! README.md, and the run's result with its summary. Observers never change
//! a run: outputs are identical with and without a recording or progress
//! bar. Does not parse command lines.

pub mod behaviour;
pub mod csv;
pub mod figures;
pub mod output;
pub mod plot;
pub mod rrd;
pub mod study;
pub mod summary;

use std::io::IsTerminal;
use std::path::Path;

use anyhow::{Context, Result};

use crate::closed_loop::{self, FrameRecord, Observer, RunResult, StepRow};
use crate::scenario::Scenario;
use rrd::{RecordingObserver, Sinks};

/// How a run shows its progress: not at all, on a bar of its own over its
/// simulated time, or by adding its simulated seconds to a bar that several
/// runs share (`sim trials`, `sim study`). Bars are drawn only on a terminal.
#[derive(Clone, Copy, Debug)]
pub enum Show<'a> {
    /// No bar.
    Quiet,
    /// A bar of the run's own, when stderr is a terminal.
    Bar,
    /// Seconds added to this bar.
    Into(&'a indicatif::ProgressBar),
}

/// A bar over `total` simulated seconds of several runs, labelled `label`;
/// `None` when stderr is not a terminal.
pub fn shared_bar(label: &str, total_s: f64) -> Option<indicatif::ProgressBar> {
    std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(total_s.ceil() as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{prefix:>8} [{bar:30}] {pos}/{len} s simulated ({elapsed}, eta {eta})",
        ) {
            b.set_style(style.progress_chars("=> "));
        }
        b.set_prefix(label.to_owned());
        b
    })
}

/// A progress bar over simulated time (see [`Show`]).
pub(crate) struct Progress {
    bar: Option<indicatif::ProgressBar>,
    /// Whether the bar is shared: the run adds to it rather than sets it.
    shared: bool,
    last: u64,
}

impl Progress {
    fn new(label: &str, duration_s: f64) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = indicatif::ProgressBar::new(duration_s.ceil() as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{prefix:>10} [{bar:40}] {pos}/{len} s sim time ({elapsed})",
            ) {
                b.set_style(style.progress_chars("=> "));
            }
            b.set_prefix(label.to_owned());
            b
        });
        Self {
            bar,
            shared: false,
            last: 0,
        }
    }

    /// Adds the run's whole simulated seconds to `bar`.
    pub(crate) fn into_shared(bar: &indicatif::ProgressBar) -> Self {
        Self {
            bar: Some(bar.clone()),
            shared: true,
            last: 0,
        }
    }
}

impl Observer for Progress {
    fn wants_frame(&self, _t_s: f64) -> bool {
        false
    }
    fn on_step(&mut self, row: &StepRow) {
        if let Some(b) = &self.bar {
            let t = row.t_s as u64;
            if t > self.last {
                if self.shared {
                    b.inc(t - self.last);
                } else {
                    b.set_position(t);
                }
                self.last = t;
            }
        }
    }
}

/// Keeps the processed frame nearest the middle of the run, for
/// `frame.png` (Fig. 4c).
struct FrameGrab {
    target_t_s: f64,
    /// Frames further than this from the target are not wanted, seconds.
    window_s: f64,
    best: Option<figures::AnnotatedFrame>,
}

impl Observer for FrameGrab {
    fn wants_frame(&self, t_s: f64) -> bool {
        // The first frame (so a run that ends early still has one), then
        // the frames around the middle of the run.
        self.best.is_none() || (t_s - self.target_t_s).abs() <= self.window_s
    }
    fn on_frame(&mut self, f: &FrameRecord<'_>) {
        let closer = self
            .best
            .as_ref()
            .is_none_or(|b| (f.t_s - self.target_t_s).abs() < (b.t_s - self.target_t_s).abs());
        if closer {
            self.best = Some(figures::AnnotatedFrame {
                t_s: f.t_s,
                gray: f.frame.gray.clone(),
                rows: f.rows.to_vec(),
                terms: f.terms.iter().map(|t| (*t).to_owned()).collect(),
                grid_cols: f.grid_cols,
                command_deg_s: f.decision.map(|d| d.yaw_rate_deg_s),
                roll_deg: f.roll_measured_rad.to_degrees(),
            });
        }
    }
}

/// Fans one run's events out to several observers.
struct Fan<'a>(Vec<&'a mut dyn Observer>);
impl Observer for Fan<'_> {
    fn wants_frame(&self, t_s: f64) -> bool {
        self.0.iter().any(|o| o.wants_frame(t_s))
    }
    fn on_step(&mut self, row: &StepRow) {
        for o in &mut self.0 {
            o.on_step(row);
        }
    }
    fn on_frame(&mut self, f: &FrameRecord<'_>) {
        for o in &mut self.0 {
            o.on_frame(f);
        }
    }
}

/// Runs one scenario into `dir` with the given recording sinks. The rows
/// stream to `path.csv` and `estimates.csv` as the run goes; the returned
/// result keeps at most [`closed_loop::Keep::BOUNDED`] of them (evenly thinned in
/// longer runs), and its statistics cover every row.
pub fn run_into(
    sc: &Scenario,
    world: &worlds::World,
    dir: &Path,
    sinks: &Sinks,
    show: Show<'_>,
) -> Result<(RunResult, summary::Summary)> {
    // Refused before the folder is taken, as well as before an earlier
    // run's outputs go.
    check_can_run(sc, world, dir, sinks)?;
    let held = output::hold(dir)?;
    run_checked(sc, world, dir, &held, sinks, show)
}

/// Refuses a run that cannot start, or whose outputs would land on the
/// scenario's own files.
fn check_can_run(sc: &Scenario, world: &worlds::World, dir: &Path, sinks: &Sinks) -> Result<()> {
    closed_loop::preflight(sc, world)
        .with_context(|| format!("{}: run failed", sc.path.display()))?;
    output::refuse_inputs(dir, sinks.rrd.as_deref(), &sc.input_files())
}

/// [`run_into`] into a folder this process already holds
/// ([`output::hold`]); a campaign holds a run's folder from before it
/// checks whether the run is done until its error record is written.
pub fn run_into_held(
    sc: &Scenario,
    world: &worlds::World,
    dir: &Path,
    held: &output::FolderLock,
    sinks: &Sinks,
    show: Show<'_>,
) -> Result<(RunResult, summary::Summary)> {
    check_can_run(sc, world, dir, sinks)?;
    run_checked(sc, world, dir, held, sinks, show)
}

/// [`run_into_held`] once [`check_can_run`] has passed.
fn run_checked(
    sc: &Scenario,
    world: &worlds::World,
    dir: &Path,
    held: &output::FolderLock,
    sinks: &Sinks,
    show: Show<'_>,
) -> Result<(RunResult, summary::Summary)> {
    // The sinks open before any earlier output is removed: a viewer that
    // cannot be reached (`--connect`, `--spawn`) leaves an earlier run's
    // outputs alone. The recording is written to a temporary file.
    let mut rec = rrd::Recorder::open(sinks, &sc.name, world)?.map(|recorder| RecordingObserver {
        recorder,
        error: None,
    });
    output::begin(dir, held)?;
    // An earlier recording at the default path (this run records elsewhere,
    // or not at all) would sit beside this run's summary as if it were this
    // run's; one at this run's path goes now, before the run, not at the end.
    output::remove_if_present(&dir.join(output::RECORDING))?;
    if let Some(p) = &sinks.rrd {
        output::remove_if_present(p)?;
    }
    if let Some(r) = &rec {
        r.recorder.log_scenario(sc)?;
    }
    let mut prog = match show {
        Show::Quiet => None,
        Show::Bar => Some(Progress::new(&sc.name, sc.duration_s)),
        Show::Into(bar) => Some(Progress::into_shared(bar)),
    };
    let mut grab = FrameGrab {
        target_t_s: 0.5 * sc.duration_s,
        window_s: 1.0 / sc.control.rate_hz,
        best: None,
    };
    let mut obs: Vec<&mut dyn Observer> = vec![&mut grab];
    if let Some(r) = rec.as_mut() {
        obs.push(r);
    }
    if let Some(p) = prog.as_mut() {
        obs.push(p);
    }
    let mut csv = csv::CsvStreams::create(dir)?;
    let mut tracks = world.tracks().clone();
    let res = closed_loop::simulate_into(
        sc,
        world,
        &mut tracks,
        &mut Fan(obs),
        &mut csv,
        closed_loop::Keep::BOUNDED,
    )
    .with_context(|| format!("{}: run failed", sc.path.display()))?;
    if let Some(p) = prog.filter(|p| !p.shared).and_then(|p| p.bar) {
        p.finish_and_clear();
    }
    let summary = summary::summary(sc, &res);
    let figs = output::run_figures(sc, world, &res)?;
    if let Some(e) = rec.as_mut().and_then(|r| r.error.take()) {
        return Err(e.context("recording failed"));
    }
    // The tables and figures first, then the recording, the summary last:
    // a run that fails (or is killed) on the way leaves no summary, and no
    // recording that looks whole.
    csv.commit()?;
    if let Some(f) = &grab.best {
        output::write_atomic(&dir.join("frame.png"), &figures::annotated_frame_png(f)?)?;
    }
    output::write_figures(dir, &figs)?;
    if let Some(r) = rec {
        r.recorder.log_result(
            &summary,
            &res.stats,
            &figs.map_png,
            figs.scatter_png.as_deref(),
        )?;
        r.recorder.finish()?;
    }
    if let Err(e) = output::write_summary(dir, &summary) {
        if let Some(p) = &sinks.rrd {
            let _ = std::fs::remove_file(p);
        }
        return Err(e);
    }
    Ok((res, summary))
}
