//! A run's output folder: the files that come after the rows
//! (`summary.json`, `map.png`, `scatter.png`, `frame.png`), written so that
//! a folder with a `summary.json` always holds a complete run, and the
//! estimator × behaviour matrix tables of `sim trials --matrix`.
//!
//! Failure safety: `summary.json` of an earlier run, and the figures a run
//! may not write (`scatter.png`, `frame.png`), are removed before anything
//! else is written ([`begin`]); the new summary is written last, through a
//! temporary file and a rename ([`write_atomic`]).

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use crate::closed_loop::RunResult;
use crate::report::figures::{map_png, scatter_png_of};
use crate::report::summary::Summary;
use crate::scenario::Scenario;

use super::csv::cannot_write;

/// The outputs of an earlier run that a run may leave unwritten:
/// `summary.json` (an interrupted run), `scatter.png` (no estimates, or
/// ground truth without spread) and `frame.png` (no frame rendered, e.g. a
/// rover that tips over at once).
pub const STALE_OUTPUTS: [&str; 3] = ["summary.json", "scatter.png", "frame.png"];

/// The recording's name in a run folder (when no other path is given).
pub const RECORDING: &str = "recording.rrd";

/// The lock file of an output folder ([`begin`]).
pub const LOCK: &str = ".sim.lock";

/// Every file `sim run` may write into a run folder.
pub const RUN_OUTPUTS: [&str; 8] = [
    "path.csv",
    "estimates.csv",
    "summary.json",
    "map.png",
    "scatter.png",
    "frame.png",
    RECORDING,
    LOCK,
];

/// An output folder that another process is writing into (see [`begin`]).
#[derive(Debug, thiserror::Error)]
#[error("{}: another sim process is writing into this folder (nothing was changed); wait for it, or choose another output folder", .0.display())]
pub struct Busy(pub PathBuf);

/// Holds an output folder for one process while it writes there; dropped,
/// it removes the lock file and releases the lock (the operating system
/// releases it too when the process ends, however it ends; a killed
/// process's empty lock file is taken over by the next run).
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
    file: Option<std::fs::File>,
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Removed while still held: a process that opened it meanwhile
        // finds, once it holds it, that the path names another file (or
        // none) and tries again.
        if self.file.is_some() {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Whether the open `file` is still the file at `path` (not removed and
/// replaced by a holder that has finished).
fn still_at(file: &std::fs::File, path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (file.metadata(), std::fs::metadata(path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = file;
        path.exists()
    }
}

/// Takes the folder `dir` (created if missing) for this process: an
/// advisory lock on [`LOCK`] in it. A folder another process holds is
/// refused ([`Busy`]) before anything in it changes: two writers would
/// leave one run's table beside the other's summary. On a file system
/// without locks (some network and FUSE mounts) the folder is used
/// unlocked, with a warning, as before locks existed.
pub fn hold(dir: &Path) -> Result<FolderLock> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    let path = dir.join(LOCK);
    for _ in 0..16 {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        match file.try_lock() {
            Ok(()) if still_at(&file, &path) => {
                return Ok(FolderLock {
                    path,
                    file: Some(file),
                })
            }
            // Removed by a holder that finished: take the new file.
            Ok(()) => continue,
            Err(std::fs::TryLockError::WouldBlock) => return Err(Busy(dir.to_path_buf()).into()),
            Err(std::fs::TryLockError::Error(e)) => {
                eprintln!(
                    "warning: cannot lock {} ({e}); writing into the folder unlocked",
                    path.display()
                );
                return Ok(FolderLock { path, file: None });
            }
        }
    }
    bail!(
        "{}: its lock file keeps being replaced; is another process removing it?",
        path.display()
    )
}

/// `p` with links and `..` resolved when it exists (as written otherwise),
/// so that two names of one file compare equal.
fn resolve(p: &Path) -> PathBuf {
    p.canonicalize().unwrap_or_else(|_| p.to_path_buf())
}

/// The one of `inputs` that `out` names, if any (links and `..` resolved
/// where the files exist).
pub fn input_at<'a>(out: &Path, inputs: &'a [PathBuf]) -> Option<&'a PathBuf> {
    let target = resolve(out);
    inputs.iter().find(|i| resolve(i) == target)
}

/// Refuses a run folder `dir` (and a recording at `rrd`) in which one of
/// the [`RUN_OUTPUTS`] would land on one of `inputs` (the files the
/// scenario was read from), before anything is written.
pub fn refuse_inputs(dir: &Path, rrd: Option<&Path>, inputs: &[PathBuf]) -> Result<()> {
    let inputs: Vec<(PathBuf, &PathBuf)> = inputs.iter().map(|i| (resolve(i), i)).collect();
    let outputs = RUN_OUTPUTS
        .iter()
        .map(|n| dir.join(n))
        .chain(rrd.map(Path::to_path_buf));
    for out in outputs {
        let target = resolve(&out);
        if let Some((_, i)) = inputs.iter().find(|(r, _)| *r == target) {
            bail!(
                "{}: the run would write {} over {}, which this scenario reads (nothing was run or written); choose another output folder",
                dir.display(),
                out.display(),
                i.display()
            );
        }
    }
    Ok(())
}

/// Removes [`STALE_OUTPUTS`] of an earlier run from a folder this process
/// holds ([`hold`]), so an interrupted run never looks complete and a
/// folder never mixes figures of two runs, and the temporary files
/// ([`temp_path`]) that a killed process left behind.
pub fn begin(dir: &Path, _held: &FolderLock) -> Result<()> {
    for name in STALE_OUTPUTS {
        remove_if_present(&dir.join(name))?;
    }
    remove_orphaned_temps(dir)
}

/// Removes `path` if it exists; the error names it.
pub fn remove_if_present(path: &Path) -> Result<()> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(e).with_context(|| format!("cannot remove stale {}", path.display()))
        }
        _ => Ok(()),
    }
}

/// How long a dead process's temporary file must have gone unwritten
/// before a run removes it.
const ORPHAN_AGE: std::time::Duration = std::time::Duration::from_secs(60);

/// The process id in a [`temp_path`] name (`.NAME.PID.N.tmp`), if it is one.
fn temp_owner(file_name: &str) -> Option<u32> {
    let mid = file_name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let mut parts = mid.rsplitn(3, '.');
    let n = parts.next()?;
    let pid = parts.next()?;
    let name = parts.next()?;
    (!name.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
        .then(|| pid.parse().ok())
        .flatten()
}

/// Removes the [`temp_path`] files in `dir` whose process is gone (a run
/// killed while it wrote; a recording's can be many megabytes) and that
/// nothing has written to for [`ORPHAN_AGE`]. Files of live processes
/// (another shard writing) are left alone; where `/proc` cannot tell,
/// nothing is removed. The age also covers a writer in another PID
/// namespace sharing the folder, whose process `/proc` does not list.
fn remove_orphaned_temps(dir: &Path) -> Result<()> {
    let proc_fs = Path::new("/proc/self");
    if !proc_fs.exists() {
        return Ok(());
    }
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("cannot list {}", dir.display()))?;
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name.to_str().and_then(temp_owner) else {
            continue;
        };
        let idle = e
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age >= ORPHAN_AGE);
        if idle && pid != std::process::id() && !Path::new("/proc").join(pid.to_string()).exists() {
            remove_if_present(&e.path())?;
        }
    }
    Ok(())
}

/// Renames a finished temporary file to its final path; the error names both.
pub fn rename_into_place(tmp: &Path, path: &Path) -> Result<()> {
    std::fs::rename(tmp, path)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))
}

/// A temporary path beside `path` for writing it before a rename: hidden,
/// with the process id and a counter, so no other process or thread uses
/// the same one.
pub fn temp_path(path: &Path) -> PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.{n}.tmp", std::process::id()))
}

/// Writes `bytes` to `path` through a temporary file ([`temp_path`]) and a
/// rename, so concurrent writers of the same file (campaign shards) never
/// see each other's partial output.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temp_path(path);
    let written = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    if let Err(e) = written {
        // A partial temporary file is no output; do not leave it behind.
        let _ = std::fs::remove_file(&tmp);
        return Err(e).with_context(|| cannot_write(path, &tmp));
    }
    rename_into_place(&tmp, path).inspect_err(|_| {
        // The target is unusable (a folder, say): drop the finished copy too.
        let _ = std::fs::remove_file(&tmp);
    })
}

/// A finished run's figures as PNG bytes: `map.png` and, when the run has
/// estimates with ground truth, `scatter.png`.
pub struct RunFigures {
    /// The path over the elevation map (Fig. 4a).
    pub map_png: Vec<u8>,
    /// Estimate against ground truth (Fig. 5).
    pub scatter_png: Option<Vec<u8>>,
}

/// Draws a finished run's figures.
pub fn run_figures(sc: &Scenario, world: &worlds::World, res: &RunResult) -> Result<RunFigures> {
    let map_png = map_png(
        world,
        &[(&sc.name, res)],
        &format!("{}: path over elevation", sc.name),
    )?;
    let used = res.stats.used.finish();
    let title = if res.estimates_stride > 1 {
        format!(
            "{}: estimate vs ground truth (every {}th point shown)",
            sc.name, res.estimates_stride
        )
    } else {
        format!("{}: estimate vs ground truth", sc.name)
    };
    let scatter_png = scatter_png_of(&res.estimates, &used, &title)?;
    Ok(RunFigures {
        map_png,
        scatter_png,
    })
}

/// Writes the figures of a finished run into `dir`: `map.png` and
/// `scatter.png`. The CSV files must already be in place
/// ([`CsvStreams::commit`](super::csv::CsvStreams::commit)); the recording
/// and [`write_summary`] come after.
pub fn write_figures(dir: &Path, figures: &RunFigures) -> Result<()> {
    write_atomic(&dir.join("map.png"), &figures.map_png)?;
    if let Some(png) = &figures.scatter_png {
        write_atomic(&dir.join("scatter.png"), png)?;
    }
    Ok(())
}

/// Writes `summary.json`, a run's last output (see [`STALE_OUTPUTS`]).
pub fn write_summary(dir: &Path, summary: &Summary) -> Result<()> {
    write_atomic(&dir.join("summary.json"), summary.to_pretty().as_bytes())
}

/// One Markdown table row of `cells`, each `|` in them escaped.
pub fn md_row(cells: &[String]) -> String {
    let esc: Vec<String> = cells.iter().map(|c| c.replace('|', "\\|")).collect();
    format!("| {} |\n", esc.join(" | "))
}

/// The estimator × behaviour matrix as Markdown and CSV: one row per trial
/// and behaviour, one column per estimator, each cell `pass` or `FAIL` with
/// the key number; then one row of command sign changes per 10 s per trial.
/// `columns[k]` holds estimator `names[k]`'s checks (all in the same order)
/// and its chatter per trial.
pub fn matrix_tables(
    names: &[&str],
    columns: &[(Vec<crate::report::behaviour::Check>, Vec<f64>)],
) -> (String, String) {
    let mut md = String::from("| trial | behaviour | unit | threshold |");
    let mut csv = String::from("trial,behaviour,unit,threshold");
    for n in names {
        let _ = write!(md, " {n} |");
        let _ = write!(csv, ",{n}");
    }
    md.push_str("\n| --- | --- | --- | --- |");
    for _ in names {
        md.push_str(" --- |");
    }
    md.push('\n');
    csv.push('\n');
    let rows = columns.first().map(|c| c.0.len()).unwrap_or(0);
    for i in 0..rows {
        let c0 = &columns[0].0[i];
        let mut cells = vec![
            c0.trial.to_string(),
            c0.behaviour.to_owned(),
            c0.unit.to_owned(),
            c0.threshold.to_owned(),
        ];
        let _ = write!(
            csv,
            "{},{},{},{}",
            c0.trial,
            c0.behaviour,
            c0.unit,
            c0.threshold.replace(',', ";")
        );
        for (checks, _) in columns {
            let c = &checks[i];
            let cell = format!(
                "{} {}",
                if c.pass { "pass" } else { "FAIL" },
                c.value_text(2)
            );
            let _ = write!(csv, ",{cell}");
            cells.push(cell);
        }
        md.push_str(&md_row(&cells));
        csv.push('\n');
    }
    let trials = columns.first().map(|c| c.1.len()).unwrap_or(0);
    for t in 0..trials {
        let _ = write!(
            md,
            "| {} | command sign changes | per 10 s | (measured) |",
            t + 1
        );
        let _ = write!(csv, "{},command sign changes,per 10 s,(measured)", t + 1);
        for (_, chatter) in columns {
            let _ = write!(md, " {:.2} |", chatter[t]);
            let _ = write!(csv, ",{:.2}", chatter[t]);
        }
        md.push('\n');
        csv.push('\n');
    }
    (md, csv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn begin_removes_an_earlier_runs_summary_and_figures_only() {
        let dir = std::env::temp_dir().join(format!("sim-begin-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for name in STALE_OUTPUTS.iter().chain(&["map.png", "notes.txt"]) {
            std::fs::write(dir.join(name), b"from an earlier run").unwrap();
        }
        let held = hold(&dir).unwrap();
        begin(&dir, &held).unwrap();
        for name in STALE_OUTPUTS {
            assert!(!dir.join(name).exists(), "{name} survived");
        }
        // Files every run rewrites, and files that are not the run's, stay.
        assert!(dir.join("map.png").exists() && dir.join("notes.txt").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn begin_removes_temporaries_of_dead_processes_only() {
        let dir = std::env::temp_dir().join(format!("sim-begin-tmp-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        // Above Linux's largest pid (2^22), so no process has it.
        let dead =
            temp_path(&dir.join("recording.rrd")).with_file_name(".recording.rrd.99999999.0.tmp");
        let ours = temp_path(&dir.join("summary.json"));
        let keep = [
            ".hidden.tmp",
            ".a.b.tmp",
            ".x.12.y.tmp",
            "recording.rrd.1.2.tmp",
        ];
        let fresh = dir.join(".path.csv.99999998.0.tmp");
        for p in [&dead, &ours, &fresh] {
            std::fs::write(p, b"partial").unwrap();
        }
        // The dead process's file was last written two minutes ago; the
        // other dead one just now (its writer may live in another PID
        // namespace).
        let two_minutes_ago = std::time::SystemTime::now() - std::time::Duration::from_secs(120);
        std::fs::File::options()
            .write(true)
            .open(&dead)
            .unwrap()
            .set_modified(two_minutes_ago)
            .unwrap();
        for k in keep {
            std::fs::write(dir.join(k), b"not ours").unwrap();
        }
        let held = hold(&dir).unwrap();
        begin(&dir, &held).unwrap();
        if Path::new("/proc/self").exists() {
            assert!(!dead.exists(), "a dead process's temporary survived");
        }
        assert!(ours.exists(), "this process's own temporary was removed");
        assert!(fresh.exists(), "a temporary written just now was removed");
        for k in keep {
            assert!(dir.join(k).exists(), "{k} was removed");
        }
        assert_eq!(temp_owner(".recording.rrd.435.0.tmp"), Some(435));
        assert_eq!(temp_owner(".a.b.tmp"), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Units such as "deg median |roll|" keep the matrix's columns: every
    /// row has as many unescaped `|` as the header.
    #[test]
    fn matrix_rows_escape_pipes_in_units() {
        let check = crate::report::behaviour::Check {
            trial: 4,
            behaviour: "comes down the fall line",
            pass: true,
            value: 1.5,
            unit: "deg median |roll|",
            threshold: "<= 3",
            n: 10,
        };
        let column = (vec![check], vec![0.5]);
        let (md, csv) = matrix_tables(&["truth", "bands"], &[column.clone(), column]);
        let bars = |l: &str| l.replace("\\|", "").matches('|').count();
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines.len(), 4, "{md}");
        for l in &lines {
            assert_eq!(bars(l), bars(lines[0]), "{l}");
        }
        assert!(md.contains("deg median \\|roll\\|"), "{md}");
        assert!(csv.contains("deg median |roll|"), "{csv}");
    }
}
