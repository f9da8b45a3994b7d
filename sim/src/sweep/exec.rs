//! Running a campaign's shard: each run through [`crate::report::run_into`],
//! the same library entry as `sim run`, into `DIR/runs/<id>/`.
//!
//! Before anything is written, [`prepare`] reads the spec, expands the plan
//! and checks every point's overrides against the base scenario (unknown
//! keys and wrong types stop here, naming the spec and the key). [`execute`]
//! then writes `DIR/campaign.json`, skips every run of the shard whose
//! `summary.json` exists (it is written last, so it marks a complete run),
//! and runs the rest on a pool of `jobs` threads. A run that fails (a start
//! pose off the world, an invalid value) leaves `runs/<id>/error.json` and
//! the campaign goes on; failed runs are retried when the campaign is
//! started again. Each finished run appends one line to the shard's
//! `DIR/results-K-of-N.csv`, which is rebuilt from the completed runs at
//! every start. Recordings are off unless asked for. Results do not depend
//! on `jobs` or on the sharding: a run's outputs depend only on its
//! scenario and seed. Wall-clock times are printed, never written.

use std::collections::HashMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use rayon::prelude::*;

use super::campaign::Campaign;
use super::plan::{self, Plan, Shard};
use super::scenario;
use super::spec::{self, Spec};
use super::table::{self, Status};
use crate::report::output::write_atomic;

/// Which files of a run are kept.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Keep {
    /// Only `summary.json`.
    Summary,
    /// `summary.json`, `path.csv` and `estimates.csv`.
    Csv,
    /// Everything `sim run` writes.
    All,
}

/// How a shard is run.
#[derive(Clone, Debug)]
pub struct Options {
    /// Campaign folder.
    pub out: PathBuf,
    /// Runs at the same time (threads of the pool).
    pub jobs: usize,
    /// The shard to run.
    pub shard: Shard,
    /// Files kept per run.
    pub keep: Keep,
    /// Write `recording.rrd` for every run.
    pub rrd: bool,
}

/// A spec read, expanded and checked: ready to run.
pub struct Prepared {
    /// The spec.
    pub spec: Spec,
    /// Its plan.
    pub plan: Plan,
    /// The record written to `campaign.json`.
    pub campaign: Campaign,
}

/// The base scenario's master seed (the `seed` key, read directly: the
/// scenario may only become valid with the campaign's overrides).
fn base_seed(spec: &Spec) -> Result<u64> {
    let text = std::fs::read_to_string(&spec.scenario)
        .with_context(|| format!("cannot read {}", spec.scenario.display()))?;
    let t: toml::Table = toml::from_str(&text)
        .map_err(|e| anyhow!("{}: {}", spec.scenario.display(), e.to_string().trim_end()))?;
    match t.get("seed") {
        Some(toml::Value::Integer(i)) if *i >= 0 => Ok(*i as u64),
        _ => bail!(
            "{}: `seed` must be an integer >= 0 (the campaign derives its seeds from it)",
            spec.scenario.display()
        ),
    }
}

/// The world files the runs may use: the base scenario's and every `world`
/// value of the spec, resolved against the base scenario's folder.
fn world_files(spec: &Spec) -> Result<Vec<PathBuf>> {
    let text = std::fs::read_to_string(&spec.scenario)
        .with_context(|| format!("cannot read {}", spec.scenario.display()))?;
    let t: toml::Table = toml::from_str(&text).unwrap_or_default();
    let mut names: Vec<toml::Value> = t.get("world").cloned().into_iter().collect();
    names.extend(
        spec.set
            .iter()
            .filter(|(k, _)| k == "world")
            .map(|(_, v)| v.clone()),
    );
    for (k, vals) in &spec.grid {
        if k == "world" {
            names.extend(vals.iter().cloned());
        }
    }
    if let Some(r) = &spec.random {
        for (k, d) in &r.draws {
            if let (true, spec::Dist::Choice(c)) = (k == "world", d) {
                names.extend(c.iter().cloned());
            }
        }
    }
    let base = spec.scenario.parent().unwrap_or_else(|| Path::new("."));
    let mut out: Vec<PathBuf> = names
        .iter()
        .filter_map(|v| v.as_str().map(|s| base.join(s)))
        .collect();
    out.dedup();
    Ok(out)
}

/// Refuses, before anything runs, a `[report]` that names a field no
/// `summary.json` has (it would fail only at the merge, after every run).
fn check_report_fields(spec: &Spec) -> Result<()> {
    let known = crate::report::summary::Summary::template().to_json();
    // (key, field, whether it must be a number): metrics, plots and order
    // comparisons need numbers (the template's nulls are numbers a run may
    // not have); `==` and `!=` take any single value, not a table or list.
    let fields = spec
        .report
        .metrics
        .iter()
        .chain(spec.report.plot.iter().filter(|p| *p != "success"))
        .map(|m| ("report", m.clone(), true))
        .chain(spec.conditions().into_iter().map(|c| {
            let ordered = !matches!(c.op, spec::Op::Eq | spec::Op::Ne);
            ("report.success", c.field, ordered)
        }));
    for (key, field, numeric) in fields {
        let Some(v) = spec::walk(&known, &field) else {
            bail!(
                "{}: `{key}`: `{field}` is not a field of summary.json (for example \
                 `distance_m`, `accuracy.error_std_deg`, `accuracy_by_estimator.bands.n`, \
                 `final_pose.y_m`)",
                spec.path.display()
            );
        };
        let fits = if numeric {
            v.is_number() || v.is_null()
        } else {
            !(v.is_object() || v.is_array())
        };
        if !fits {
            bail!(
                "{}: `{key}`: `{field}` of summary.json is {}, not {} (for example \
                 `distance_m`, `accuracy.error_std_deg`, `final_pose.y_m`)",
                spec.path.display(),
                match v {
                    serde_json::Value::Object(_) => "a table",
                    serde_json::Value::Array(_) => "a list",
                    serde_json::Value::String(_) => "text",
                    _ => "not a number",
                },
                if numeric {
                    "a number"
                } else {
                    "a single value"
                }
            );
        }
    }
    Ok(())
}

/// Reads the spec, expands its plan and checks every point's overrides.
pub fn prepare(spec_path: &Path) -> Result<Prepared> {
    let spec = spec::load(spec_path)?;
    check_report_fields(&spec)?;
    let plan = plan::expand(&spec, base_seed(&spec)?)?;
    // An error of the base scenario itself is its own, not the overrides'.
    let base_error = scenario::check(&spec.scenario, &[])
        .err()
        .map(|e| format!("{e:#}"));
    let mut seen = std::collections::HashSet::new();
    for r in &plan.runs {
        if !seen.insert(r.point) {
            continue;
        }
        let o = r.overrides(&plan);
        let checked = scenario::check(&spec.scenario, &o);
        if let (Err(e), Some(base)) = (&checked, &base_error) {
            if format!("{e:#}") == *base {
                bail!(
                    "{}: its base scenario does not load: {base}",
                    spec.path.display()
                );
            }
        }
        checked.with_context(|| {
            let vals: Vec<String> = plan
                .keys
                .iter()
                .zip(&r.values)
                .map(|(k, v)| format!("{k} = {v}"))
                .collect();
            format!(
                "{}: the overrides of point {} ({}) do not fit the base scenario",
                spec.path.display(),
                r.point,
                if vals.is_empty() {
                    "[set] only".to_owned()
                } else {
                    vals.join(", ")
                }
            )
        })?;
    }
    let mut inputs = vec![std::fs::read(&spec.scenario)
        .with_context(|| format!("cannot read {}", spec.scenario.display()))?];
    for w in world_files(&spec)? {
        if let Ok(b) = std::fs::read(&w) {
            inputs.push(b);
        }
    }
    let campaign = Campaign::new(&spec, &plan, &inputs);
    Ok(Prepared {
        spec,
        plan,
        campaign,
    })
}

/// What a shard did.
#[derive(Clone, Debug, Default)]
pub struct ShardReport {
    /// Runs in the shard.
    pub runs: usize,
    /// Runs skipped because their `summary.json` existed.
    pub skipped: usize,
    /// Runs that completed now.
    pub completed: usize,
    /// Runs that failed now.
    pub failed: usize,
    /// Runs left to another process that held them, or finished them after
    /// this shard started.
    pub busy: usize,
    /// Wall time of the shard, seconds.
    pub wall_s: f64,
    /// Sum of the runs' own wall times, seconds.
    pub runs_wall_s: f64,
}

/// Files `sim run` writes that `keep` drops.
fn prune(dir: &Path, keep: Keep) -> Result<()> {
    let drop: &[&str] = match keep {
        Keep::All => &[],
        Keep::Csv => &["map.png", "scatter.png", "frame.png"],
        Keep::Summary => &[
            "map.png",
            "scatter.png",
            "frame.png",
            "path.csv",
            "estimates.csv",
        ],
    };
    for name in drop {
        let p = dir.join(name);
        if p.exists() {
            std::fs::remove_file(&p).with_context(|| format!("cannot remove {}", p.display()))?;
        }
    }
    Ok(())
}

/// Worlds built once per world file and shared by the runs.
#[derive(Default)]
struct Worlds(Mutex<HashMap<PathBuf, Arc<worlds::World>>>);

impl Worlds {
    fn get(&self, sc: &crate::scenario::Scenario) -> Result<Arc<worlds::World>> {
        let mut m = self.0.lock().map_err(|_| anyhow!("world cache poisoned"))?;
        if let Some(w) = m.get(&sc.world_path) {
            return Ok(w.clone());
        }
        let w = Arc::new(
            worlds::World::new(sc.world.clone())
                .with_context(|| format!("{}: invalid world", sc.world_path.display()))?,
        );
        m.insert(sc.world_path.clone(), w.clone());
        Ok(w)
    }
}

/// Runs one planned run into its folder; `Ok` holds its summary.
fn run_one(
    prep: &Prepared,
    run: &plan::PlannedRun,
    dir: &Path,
    held: &crate::report::output::FolderLock,
    opts: &Options,
    worlds: &Worlds,
) -> Result<serde_json::Value> {
    let sc = scenario::load(&prep.spec.scenario, &run.overrides(&prep.plan))?;
    let world = worlds.get(&sc)?;
    let sinks = crate::report::rrd::Sinks {
        rrd: opts.rrd.then(|| dir.join(crate::report::output::RECORDING)),
        ..Default::default()
    };
    let (_res, summary) =
        crate::report::run_into_held(&sc, &world, dir, held, &sinks, crate::report::Show::Quiet)?;
    prune(dir, opts.keep)?;
    Ok(summary.to_json())
}

/// The error record of a failed run.
fn write_error(dir: &Path, id: &str, message: &str) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let text =
        serde_json::to_string_pretty(&serde_json::json!({ "id": id, "error": message }))? + "\n";
    write_atomic(&dir.join("error.json"), text.as_bytes())
}

/// Reads a run folder's state.
pub fn status_of(dir: &Path) -> Result<Status> {
    let s = dir.join("summary.json");
    if s.exists() {
        let text =
            std::fs::read_to_string(&s).with_context(|| format!("cannot read {}", s.display()))?;
        let v: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not JSON", s.display()))?;
        let names = crate::closed_loop::Outcome::ALL.map(|o| o.as_str());
        let outcome = v.get("outcome").and_then(|o| o.as_str());
        if !outcome.is_some_and(|o| names.contains(&o)) {
            anyhow::bail!(
                "{}: not a run's summary (its `outcome` must be one of {}); remove the run's folder and run its shard again",
                s.display(),
                names.join(", ")
            );
        }
        return Ok(Status::Done(v));
    }
    let e = dir.join("error.json");
    if e.exists() {
        let text =
            std::fs::read_to_string(&e).with_context(|| format!("cannot read {}", e.display()))?;
        let v: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not JSON", e.display()))?;
        if !v.get("error").is_some_and(|m| m.is_string()) {
            anyhow::bail!(
                "{}: not a run's error record (no `error` text); remove the run's folder and run its shard again",
                e.display()
            );
        }
        return Ok(Status::Failed(table::scalar_text(v.get("error"))));
    }
    Ok(Status::Missing)
}

/// Peak resident memory of this process, MiB (Linux; None elsewhere).
pub fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

/// Runs the shard `opts.shard` of a prepared campaign into `opts.out`.
pub fn execute(prep: &Prepared, opts: &Options) -> Result<ShardReport> {
    let started = Instant::now();
    let out = &opts.out;
    let runs_dir = out.join("runs");
    std::fs::create_dir_all(&runs_dir)
        .with_context(|| format!("cannot create {}", runs_dir.display()))?;
    prep.campaign.store(out)?;
    let c = &prep.campaign;
    let conds = prep.spec.conditions();
    let metrics: Vec<String> = table::CORE.iter().map(|s| (*s).to_owned()).collect();

    let mine: Vec<usize> = (0..prep.plan.runs.len())
        .filter(|&i| opts.shard.holds(i))
        .collect();
    let mut csv = table::header(c, &metrics);
    let mut pending = Vec::new();
    for &i in &mine {
        let r = &prep.plan.runs[i];
        let dir = runs_dir.join(&r.id);
        match status_of(&dir) {
            Ok(st @ Status::Done(_)) => {
                csv.push_str(&table::row(c, &c.runs[i], &st, &conds, &metrics))
            }
            _ => pending.push(i),
        }
    }
    let shard_csv = out.join(format!("results-{}.csv", opts.shard.tag()));
    write_atomic(&shard_csv, csv.as_bytes())?;
    let mut report = ShardReport {
        runs: mine.len(),
        skipped: mine.len() - pending.len(),
        ..Default::default()
    };
    eprintln!(
        "{}: shard {}/{}: {} of {} runs ({} already done, {} to run) into {}",
        c.name,
        opts.shard.k,
        opts.shard.n,
        mine.len(),
        c.runs.len(),
        report.skipped,
        pending.len(),
        out.display()
    );

    let appender = Mutex::new(
        std::fs::OpenOptions::new()
            .append(true)
            .open(&shard_csv)
            .with_context(|| format!("cannot open {}", shard_csv.display()))?,
    );
    let worlds = Worlds::default();
    let tally = Mutex::new((0usize, 0usize, 0.0f64));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.max(1))
        .build()
        .context("cannot start the thread pool")?;
    let total = pending.len();
    let fatal: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let busy = std::sync::atomic::AtomicUsize::new(0);
    pool.install(|| {
        pending.par_iter().with_max_len(1).for_each(|&i| {
            if fatal.lock().map(|f| f.is_some()).unwrap_or(true) {
                return;
            }
            let r = &prep.plan.runs[i];
            let dir = runs_dir.join(&r.id);
            // The run's folder is held from here until its error record is
            // written: another process (a second shard given the same runs)
            // that holds it, or has finished it meanwhile, keeps it.
            let held = match crate::report::output::hold(&dir) {
                Ok(h) => h,
                Err(e) => {
                    if e.downcast_ref::<crate::report::output::Busy>().is_some() {
                        eprintln!("[-/{total}] {} left to another process running it", r.id);
                        busy.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    } else if let Ok(mut f) = fatal.lock() {
                        f.get_or_insert(e);
                    }
                    return;
                }
            };
            if matches!(status_of(&dir), Ok(Status::Done(_))) {
                eprintln!("[-/{total}] {} done meanwhile by another process", r.id);
                busy.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                return;
            }
            let t = Instant::now();
            let stale = dir.join("error.json");
            let result = if stale.exists() {
                std::fs::remove_file(&stale)
                    .with_context(|| format!("cannot remove {}", stale.display()))
            } else {
                Ok(())
            }
            .and_then(|()| {
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    run_one(prep, r, &dir, &held, opts, &worlds)
                }))
                .unwrap_or_else(|p| {
                    let msg = p
                        .downcast_ref::<String>()
                        .cloned()
                        .or_else(|| p.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                        .unwrap_or_else(|| "unknown panic".into());
                    Err(anyhow!("the run panicked: {msg}"))
                })
            });
            let dt = t.elapsed().as_secs_f64();
            let status = match result {
                Ok(s) => Status::Done(s),
                Err(e) => {
                    let msg = format!("{e:#}");
                    if let Err(w) = write_error(&dir, &r.id, &msg) {
                        if let Ok(mut f) = fatal.lock() {
                            f.get_or_insert(w);
                        }
                        return;
                    }
                    Status::Failed(msg)
                }
            };
            let line = table::row(c, &c.runs[i], &status, &conds, &metrics);
            let (n, label) = {
                let mut t = tally.lock().expect("tally");
                match &status {
                    Status::Done(_) => t.0 += 1,
                    _ => t.1 += 1,
                }
                t.2 += dt;
                (
                    t.0 + t.1,
                    match &status {
                        Status::Done(s) => table::scalar_text(s.get("outcome")),
                        Status::Failed(e) => format!("error: {e}"),
                        Status::Missing => String::new(),
                    },
                )
            };
            if let Ok(mut f) = appender.lock() {
                if let Err(e) = f.write_all(line.as_bytes()) {
                    if let Ok(mut fa) = fatal.lock() {
                        fa.get_or_insert(anyhow!("cannot append to {}: {e}", shard_csv.display()));
                    }
                }
            }
            eprintln!("[{n}/{total}] {} {label} ({dt:.1} s)", r.id);
        });
    });
    if let Some(e) = fatal.into_inner().ok().flatten() {
        return Err(e);
    }
    let (completed, failed, runs_wall_s) = tally.into_inner().unwrap_or_default();
    report.completed = completed;
    report.failed = failed;
    report.busy = busy.into_inner();
    report.runs_wall_s = runs_wall_s;
    report.wall_s = started.elapsed().as_secs_f64();
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_folder_with_a_record_that_is_not_one_is_an_error() {
        let dir = std::env::temp_dir().join(format!("sim-status-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (s, e) = (dir.join("summary.json"), dir.join("error.json"));
        let state = |summary: Option<&str>, error: Option<&str>| {
            let _ = std::fs::remove_file(&s);
            let _ = std::fs::remove_file(&e);
            if let Some(t) = summary {
                std::fs::write(&s, t).unwrap();
            }
            if let Some(t) = error {
                std::fs::write(&e, t).unwrap();
            }
            status_of(&dir).map_err(|x| format!("{x:#}"))
        };
        assert!(matches!(state(None, None), Ok(Status::Missing)));
        assert!(matches!(
            state(Some(r#"{"outcome": "completed", "distance_m": 2.0}"#), None),
            Ok(Status::Done(_))
        ));
        assert!(matches!(
            state(None, Some(r#"{"id": "x", "error": "boom"}"#)),
            Ok(Status::Failed(m)) if m == "boom"
        ));
        for (summary, error) in [
            (Some(r#"{"garbage": 1}"#), None),
            (Some(r#"{"outcome": "exploded"}"#), None),
            (Some("[1, 2]"), None),
            (None, Some(r#"{"id": "x"}"#)),
        ] {
            let Err(msg) = state(summary, error) else {
                panic!("{summary:?} {error:?} accepted");
            };
            let file = if summary.is_some() {
                "summary.json"
            } else {
                "error.json"
            };
            assert!(msg.contains(file) && msg.contains("not a run's"), "{msg}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
