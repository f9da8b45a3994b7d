//! `sim trials [DIR]`: the paper's six trials in parallel, their map (Fig.
//! 4a) and behaviour checks; with `--matrix`, under every estimator.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use rayon::prelude::*;
use serde_json::json;

use crate::closed_loop::{self, RunResult};
use crate::report::rrd::Sinks;
use crate::report::summary::Summary;
use crate::report::{run_into, Show};
use crate::scenario::{load_with, Override, Scenario};

/// The six trials of one estimator, run.
struct SixTrials {
    /// Per trial: name, result, summary.
    runs: Vec<(String, RunResult, Summary)>,
    /// Each trial's world, in trial order (all six share one on the
    /// shipped courses).
    worlds: Vec<worlds::World>,
}

impl SixTrials {
    /// Trial 1's world: the map's and the route's.
    fn world(&self) -> &worlds::World {
        &self.worlds[0]
    }

    /// Every Table I behaviour of `tracks` (this set's [`SixTrials::tracks`]),
    /// trial 4's edge judged on its own world.
    fn checks(
        &self,
        tracks: &[crate::report::behaviour::Track],
    ) -> Vec<crate::report::behaviour::Check> {
        crate::report::behaviour::evaluate(tracks, &self.worlds[3])
    }

    fn tracks(&self) -> Vec<crate::report::behaviour::Track> {
        self.runs
            .iter()
            .map(|(_, r, _)| {
                crate::report::behaviour::Track::from_steps(
                    &r.steps,
                    r.outcome == closed_loop::Outcome::TippedOver,
                )
            })
            .collect()
    }
}

/// Loads trial1..6 with `overrides` (all before anything is written).
fn load_six(scenarios: &Path, overrides: &[Override]) -> Result<Vec<(Scenario, worlds::World)>> {
    let six: Vec<(Scenario, worlds::World)> = (1..=6)
        .map(|i| load_with(&scenarios.join(format!("trial{i}.toml")), overrides))
        .collect::<Result<_>>()?;
    // Each trial writes into the folder of its name: two of one name would
    // write over each other.
    for (i, (a, _)) in six.iter().enumerate() {
        if let Some((b, _)) = six[..i].iter().find(|(b, _)| b.name == a.name) {
            anyhow::bail!(
                "{} and {} have the same name `{}` (with the overrides), so their outputs would share one folder; the six trials need six names (nothing was run)",
                b.path.display(),
                a.path.display(),
                a.name
            );
        }
    }
    // A trial that cannot start is refused before any of the six runs (and
    // before the folder changes), not after the other five have written.
    for (sc, world) in &six {
        closed_loop::preflight(sc, world)
            .with_context(|| format!("{}: cannot start (nothing was run)", sc.path.display()))?;
    }
    Ok(six)
}

/// Runs loaded trial sets in parallel, set `k` into `dirs[k]/<trial name>`.
fn run_sets(
    sets: Vec<Vec<(Scenario, worlds::World)>>,
    dirs: &[PathBuf],
    no_rrd: bool,
) -> Result<Vec<SixTrials>> {
    let jobs: Vec<(usize, &Scenario, &worlds::World)> = sets
        .iter()
        .enumerate()
        .flat_map(|(k, six)| six.iter().map(move |(sc, w)| (k, sc, w)))
        .collect();
    let total_s: f64 = jobs.iter().map(|(_, sc, _)| sc.duration_s.ceil()).sum();
    let bar = crate::report::shared_bar("trials", total_s);
    let show = bar.as_ref().map_or(Show::Quiet, Show::Into);
    let results: Vec<Result<(RunResult, Summary)>> = jobs
        .par_iter()
        .map(|&(k, sc, world)| {
            let d = dirs[k].join(&sc.name);
            let sinks = Sinks {
                rrd: (!no_rrd).then(|| d.join(crate::report::output::RECORDING)),
                ..Default::default()
            };
            run_into(sc, world, &d, &sinks, show)
        })
        .collect();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let mut out: Vec<SixTrials> = Vec::new();
    let mut results = results.into_iter();
    for six in sets {
        let mut runs = Vec::new();
        let mut worlds = Vec::new();
        for (sc, w) in six {
            let (r, s) = results.next().context("missing trial result")??;
            runs.push((sc.name.clone(), r, s));
            worlds.push(w);
        }
        if worlds.len() != 6 {
            bail!("{} trials, not six", worlds.len());
        }
        out.push(SixTrials { runs, worlds });
    }
    Ok(out)
}

pub(super) fn cmd_trials(
    dir: Option<PathBuf>,
    scenarios: &Path,
    no_rrd: bool,
    overrides: &[Override],
    matrix: bool,
) -> Result<ExitCode> {
    let dir = dir.unwrap_or_else(|| PathBuf::from("runs/trials"));
    if matrix {
        return cmd_matrix(&dir, scenarios, overrides);
    }
    let loaded = load_six(scenarios, overrides)?;
    // Trial numbers (1-6) whose scenario and world match `pick`.
    let trials_where = |pick: &dyn Fn(&Scenario, &worlds::World) -> bool| -> String {
        let numbers: Vec<String> = (1..=loaded.len())
            .zip(&loaded)
            .filter(|(_, (sc, w))| pick(sc, w))
            .map(|(i, _)| i.to_string())
            .collect();
        numbers.join(", ")
    };
    let scripted = trials_where(&|sc, _| sc.drive.is_some());
    if !scripted.is_empty() {
        eprintln!(
            "note: trial(s) {scripted} follow a scripted [drive], not the controller: their \
             behaviours measure the script"
        );
    }
    let others = trials_where(&|_, w| w.spec() != loaded[0].1.spec());
    if !others.is_empty() {
        eprintln!(
            "note: trial(s) {others} run on another world than trial 1: map.png shows trial 1's, \
             and \"rejoins the route\" measures against trial 1's path in the same coordinates"
        );
    }
    let estimator_dirs: Vec<String> = crate::scenario::Estimator::ALL
        .iter()
        .map(|e| e.name().to_owned())
        .collect();
    // Held while its tables and run folders change (and a plain and a
    // `--matrix` run of the same folder would remove each other's).
    let _held = crate::report::output::hold(&dir)?;
    remove_trial_tables(&dir, &estimator_dirs)?;
    let started = Instant::now();
    let six = run_sets(vec![loaded], std::slice::from_ref(&dir), no_rrd)?
        .pop()
        .context("no trials")?;
    let wall_s = started.elapsed().as_secs_f64();
    let runs: Vec<(&str, &RunResult)> = six.runs.iter().map(|(n, r, _)| (n.as_str(), r)).collect();
    let map = crate::report::figures::map_png(
        six.world(),
        &runs,
        "Trials 1-6 over the course (Fig. 4a)",
    )?;
    crate::report::output::write_atomic(&dir.join("map.png"), &map)?;
    let sim_total: f64 = six.runs.iter().map(|(_, r, _)| r.sim_time_s).sum();
    let tracks = six.tracks();
    let checks = six.checks(&tracks);
    // trials.json first: the table below goes to a pipe that may close.
    let table: Vec<serde_json::Value> = six.runs.iter().map(|(_, _, s)| s.to_json()).collect();
    let checks_json: Vec<serde_json::Value> = checks.iter().map(check_json).collect();
    let text = serde_json::to_string_pretty(&json!({ "trials": table, "behaviours": checks_json }))
        .context("encode trials")?
        + "\n";
    crate::report::output::write_atomic(&dir.join("trials.json"), text.as_bytes())?;
    outln!(
        "{:<8} {:<12} {:>8} {:>10} {:>10} {:>8} {:>9}",
        "trial",
        "outcome",
        "time_s",
        "distance_m",
        "max_roll",
        "level",
        "flips/10s"
    )?;
    for ((name, _, s), t) in six.runs.iter().zip(&tracks) {
        outln!(
            "{:<8} {:<12} {:>8.1} {:>10.1} {:>10.1} {:>7.0}% {:>9.2}",
            name,
            s.outcome,
            s.sim_time_s,
            s.distance_m,
            s.max_abs_roll_deg,
            100.0 * s.time_on_level_frac,
            crate::report::behaviour::chatter_per_10s(t),
        )?;
    }
    outln!(
        "\n{:<6} {:<48} {:<6} {:>10}  unit",
        "trial",
        "behaviour",
        "",
        "value"
    )?;
    for c in &checks {
        outln!(
            "{:<6} {:<48} {:<6} {:>10}  {} ({})",
            c.trial,
            c.behaviour,
            if c.pass { "pass" } else { "FAIL" },
            c.value_text(3),
            c.unit,
            c.threshold
        )?;
    }
    outln!(
        "six trials: {sim_total:.0} s simulated in {wall_s:.1} s wall (real-time factor {:.1})",
        sim_total / wall_s
    )?;
    eprintln!("map in {}", dir.join("map.png").display());
    Ok(ExitCode::SUCCESS)
}

fn check_json(c: &crate::report::behaviour::Check) -> serde_json::Value {
    json!({
        "trial": c.trial,
        "behaviour": c.behaviour,
        "pass": c.pass,
        "value": c.value,
        "unit": c.unit,
        "threshold": c.threshold,
        "n": c.n,
    })
}

/// Removes the tables and maps of an earlier `sim trials` or `sim trials
/// --matrix` in `dir` (each mode writes its own afterwards): a folder never
/// mixes the two, and `trials.json` or `matrix.md`, written last, marks a
/// finished set. The other mode's run folders go too: `stale_runs` names
/// them (`dir/<trial>` before a matrix, `dir/<estimator>` before plain
/// trials), and each is removed only if it holds nothing but run outputs
/// (an estimator's folder: nothing but such run folders).
fn remove_trial_tables(dir: &Path, stale_runs: &[String]) -> Result<()> {
    for f in ["trials.json", "map.png", "matrix.md", "matrix.csv"] {
        crate::report::output::remove_if_present(&dir.join(f))?;
    }
    for e in crate::scenario::Estimator::ALL {
        crate::report::output::remove_if_present(&dir.join(format!("map_{}.png", e.name())))?;
    }
    for name in stale_runs {
        let d = dir.join(name);
        if holds_only(&d, &|p| holds_only(p, &is_run_output)) || holds_only(&d, &is_run_output) {
            std::fs::remove_dir_all(&d)
                .with_context(|| format!("cannot remove the stale run folder {}", d.display()))?;
        }
    }
    Ok(())
}

/// Whether `p` is a file a run writes into its folder (or a temporary one).
fn is_run_output(p: &Path) -> bool {
    let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
    p.is_file()
        && (crate::report::output::RUN_OUTPUTS.contains(&name)
            || (name.starts_with('.') && name.ends_with(".tmp")))
}

/// Whether `d` is a non-empty folder whose every entry passes `ok`.
fn holds_only(d: &Path, ok: &dyn Fn(&Path) -> bool) -> bool {
    let Ok(entries) = std::fs::read_dir(d) else {
        return false;
    };
    let mut any = false;
    for e in entries {
        match e {
            Ok(e) if ok(&e.path()) => any = true,
            _ => return false,
        }
    }
    any
}

/// `sim trials DIR --matrix`: the six trials under every estimator; writes
/// DIR/matrix.md, DIR/matrix.csv, DIR/map_<estimator>.png and each run in
/// DIR/<estimator>/<trial>/ (no recordings).
pub(super) fn cmd_matrix(dir: &Path, scenarios: &Path, overrides: &[Override]) -> Result<ExitCode> {
    let estimators = crate::scenario::Estimator::ALL;
    let mut sets = Vec::new();
    for e in estimators {
        let mut ovs = overrides.to_vec();
        ovs.push(Override {
            key: "vision.estimator".into(),
            value: toml::Value::String(e.name().into()),
        });
        sets.push(load_six(scenarios, &ovs)?);
    }
    let held = crate::report::output::hold(dir)?;
    crate::report::output::begin(dir, &held)?;
    let trial_dirs: Vec<String> = sets[0].iter().map(|(sc, _)| sc.name.clone()).collect();
    remove_trial_tables(dir, &trial_dirs)?;
    let dirs: Vec<PathBuf> = estimators.iter().map(|e| dir.join(e.name())).collect();
    let started = Instant::now();
    let all = run_sets(sets, &dirs, true)?;
    let wall_s = started.elapsed().as_secs_f64();
    let mut columns = Vec::new();
    for (e, six) in estimators.iter().zip(&all) {
        let runs: Vec<(&str, &RunResult)> =
            six.runs.iter().map(|(n, r, _)| (n.as_str(), r)).collect();
        let map = crate::report::figures::map_png(
            six.world(),
            &runs,
            &format!("Trials 1-6, estimator {}", e.name()),
        )?;
        crate::report::output::write_atomic(&dir.join(format!("map_{}.png", e.name())), &map)?;
        let tracks = six.tracks();
        let chatter: Vec<f64> = tracks
            .iter()
            .map(crate::report::behaviour::chatter_per_10s)
            .collect();
        columns.push((six.checks(&tracks), chatter));
    }
    let (md, csv) = crate::report::output::matrix_tables(&estimators.map(|e| e.name()), &columns);
    crate::report::output::write_atomic(&dir.join("matrix.csv"), csv.as_bytes())?;
    crate::report::output::write_atomic(&dir.join("matrix.md"), md.as_bytes())?;
    super::out(format_args!("{md}"))?;
    let sim_total: f64 = all
        .iter()
        .flat_map(|s| s.runs.iter().map(|(_, r, _)| r.sim_time_s))
        .sum();
    outln!(
        "matrix: {} runs, {sim_total:.0} s simulated in {wall_s:.1} s wall",
        all.len() * 6
    )?;
    eprintln!("matrix in {}", dir.join("matrix.md").display());
    Ok(ExitCode::SUCCESS)
}
