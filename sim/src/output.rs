//! Writing a run's outputs: `path.csv`, `estimates.csv`, `summary.json`,
//! `map.png`, `scatter.png` and an annotated camera frame (the interfaces in README.md).
//!
//! Input: the rows of a run as it goes ([`CsvStreams`], a [`RowSink`] that
//! appends them to the two CSV files), then the finished [`RunResult`] and
//! its scenario and world for the figures and the summary. Angles are
//! written in degrees (`_deg` columns), distances in metres, times in seconds.
//! Failure safety: `summary.json` of an earlier run is removed before anything
//! else is written and the new one is written last (to a temporary name, then
//! renamed), so a directory with a `summary.json` always holds a complete run.
//! The CSV files grow under temporary names (`path.tmp`, `estimates.tmp`)
//! and take their real names only when the run has ended; a run that fails
//! removes them, a killed run leaves them under the temporary names.
//! Numbers are formatted with Rust's shortest round-trip representation, so
//! identical runs give byte-identical files.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde_json::json;

use crate::config::Scenario;
use crate::plot;
use crate::run::{EstimateRow, RowSink, RunResult, StepRow};
pub use crate::run::{Pick, ESTIMATORS, LEVEL_SLOPE_DEG};
use crate::stats::{self, Accuracy};

/// The header of `path.csv`.
pub const PATH_HEADER: &str = "t_s,x_m,y_m,z_m,heading_deg,roll_deg,pitch_deg,yaw_rate_cmd_deg_s,yaw_rate_deg_s,roll_meas_deg,pitch_meas_deg,terrain_slope_deg";

/// The header of `estimates.csv`.
pub const ESTIMATES_HEADER: &str = "t_s,frame,row,col,u_px,v_px,image_angle_deg,slope_deg,truth_deg,confidence,paper_slope_deg,perspective_slope_deg,range_m,bands_slope_deg,vanishing_slope_deg";

/// Removes a stale `summary.json` so an interrupted run never looks complete.
pub fn begin(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    let s = dir.join("summary.json");
    if s.exists() {
        std::fs::remove_file(&s).with_context(|| format!("cannot remove stale {}", s.display()))?;
    }
    Ok(())
}

/// A CSV number: finite values as shortest round-trip, others empty.
fn num(out: &mut String, x: f64) {
    if x.is_finite() {
        let _ = write!(out, "{x}");
    }
}

/// Comma-separated numbers (as [`num`]) and a newline.
fn nums_line(out: &mut String, vals: &[f64]) {
    for (i, v) in vals.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        num(out, *v);
    }
    out.push('\n');
}

/// Appends one `path.csv` line.
fn path_line(s: &mut String, r: &StepRow) {
    let p = r.state.position_in_world;
    let vals = [
        r.t_s,
        p.x,
        p.y,
        p.z,
        r.state.heading_rad.to_degrees(),
        r.state.roll_rad.to_degrees(),
        r.state.pitch_rad.to_degrees(),
        r.yaw_rate_cmd_rad_s.to_degrees(),
        r.state.yaw_rate_rad_s.to_degrees(),
        r.measured.roll_rad.to_degrees(),
        r.measured.pitch_rad.to_degrees(),
        r.terrain_slope_rad.to_degrees(),
    ];
    nums_line(s, &vals);
}

/// Appends one `estimates.csv` line.
fn estimate_line(s: &mut String, r: &EstimateRow) {
    num(s, r.t_s);
    let _ = write!(s, ",{},{},{},", r.frame, r.row, r.col);
    let vals = [
        r.u_px,
        r.v_px,
        r.image_angle_rad.to_degrees(),
        r.slope_rad.to_degrees(),
        r.truth_rad.to_degrees(),
        r.confidence,
        r.paper_slope_rad.to_degrees(),
        r.perspective_slope_rad.to_degrees(),
        r.range_m,
        r.bands_slope_rad.to_degrees(),
        r.vanishing_slope_rad.to_degrees(),
    ];
    nums_line(s, &vals);
}

/// The error context of a failed write of `path` through its temporary `tmp`.
fn cannot_write(path: &Path, tmp: &Path) -> String {
    format!(
        "cannot write {} (through {})",
        path.display(),
        tmp.display()
    )
}

/// One CSV file growing under a temporary name. Dropped before
/// [`CsvFile::commit`], it removes the temporary file.
struct CsvFile {
    path: PathBuf,
    tmp: PathBuf,
    out: Option<std::io::BufWriter<std::fs::File>>,
    line: String,
}

impl CsvFile {
    fn create(path: PathBuf, header: &str) -> Result<Self> {
        let tmp = path.with_extension("tmp");
        let f = std::fs::File::create(&tmp).with_context(|| cannot_write(&path, &tmp))?;
        let mut me = Self {
            path,
            tmp,
            out: Some(std::io::BufWriter::with_capacity(1 << 16, f)),
            line: String::with_capacity(256),
        };
        me.line.push_str(header);
        me.line.push('\n');
        me.flush_line()?;
        Ok(me)
    }

    fn error(&self, e: std::io::Error) -> anyhow::Error {
        anyhow::Error::new(e).context(cannot_write(&self.path, &self.tmp))
    }

    fn flush_line(&mut self) -> Result<()> {
        let r = match self.out.as_mut() {
            Some(w) => w.write_all(self.line.as_bytes()),
            None => Ok(()),
        };
        self.line.clear();
        r.map_err(|e| self.error(e))
    }

    /// Flushes, syncs and renames to the real name.
    fn commit(mut self) -> Result<()> {
        if let Some(w) = self.out.take() {
            let synced = w
                .into_inner()
                .map_err(|e| e.into_error())
                .and_then(|f| f.sync_all());
            synced.map_err(|e| self.error(e))?;
        }
        std::fs::rename(&self.tmp, &self.path).with_context(|| {
            format!(
                "cannot rename {} to {}",
                self.tmp.display(),
                self.path.display()
            )
        })?;
        // Renamed: nothing for `drop` to remove.
        self.tmp = PathBuf::new();
        Ok(())
    }
}

impl Drop for CsvFile {
    fn drop(&mut self) {
        if !self.tmp.as_os_str().is_empty() {
            self.out = None;
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// `path.csv` and `estimates.csv` written as the run goes: a [`RowSink`]
/// whose memory does not grow with the run.
pub struct CsvStreams {
    path: CsvFile,
    estimates: CsvFile,
}

impl CsvStreams {
    /// Opens both files in `dir` (under temporary names).
    pub fn create(dir: &Path) -> Result<Self> {
        Ok(Self {
            path: CsvFile::create(dir.join("path.csv"), PATH_HEADER)?,
            estimates: CsvFile::create(dir.join("estimates.csv"), ESTIMATES_HEADER)?,
        })
    }

    /// Ends both files: flushed, synced, and under their real names.
    pub fn commit(self) -> Result<()> {
        let Self { path, estimates } = self;
        path.commit()?;
        estimates.commit()
    }
}

impl RowSink for CsvStreams {
    fn step(&mut self, row: &StepRow) -> Result<()> {
        path_line(&mut self.path.line, row);
        self.path.flush_line()
    }
    fn estimates(&mut self, rows: &[EstimateRow]) -> Result<()> {
        for r in rows {
            estimate_line(&mut self.estimates.line, r);
        }
        self.estimates.flush_line()
    }
}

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

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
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
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))
}

/// The world's heights as a plot height map.
pub fn height_samples(world: &worlds::World) -> (usize, usize, Vec<f64>) {
    let (nx, ny) = world.vertex_counts();
    let mut h = Vec::with_capacity(nx * ny);
    for iy in 0..ny {
        for ix in 0..nx {
            h.push(world.vertex_height_m(ix, iy));
        }
    }
    (nx, ny, h)
}

/// Six distinct path colours.
pub const PATH_COLORS: [plot::Rgb; 6] = [
    plot::Rgb(220, 30, 30),
    plot::Rgb(30, 100, 220),
    plot::Rgb(20, 150, 40),
    plot::Rgb(230, 130, 0),
    plot::Rgb(150, 40, 180),
    plot::Rgb(0, 160, 170),
];

/// Fig. 4a for a set of runs: elevation contours and each path.
pub fn map_png(world: &worlds::World, runs: &[(&str, &RunResult)], title: &str) -> Result<Vec<u8>> {
    let (nx, ny, h) = height_samples(world);
    let map = plot::HeightMap {
        nx,
        ny,
        cell_m: world.cell_m(),
        heights_m: &h,
    };
    let paths: Vec<plot::PathSeries> = runs
        .iter()
        .enumerate()
        .map(|(i, (name, r))| plot::PathSeries {
            label: (*name).to_owned(),
            color: PATH_COLORS[i % PATH_COLORS.len()],
            xy_m: r
                .steps
                .iter()
                .map(|s| [s.state.position_in_world.x, s.state.position_in_world.y])
                .collect(),
        })
        .collect();
    plot::map_png(&map, &paths, title, 1200).map_err(|e| anyhow::anyhow!("map plot: {e}"))
}

/// Fig. 5: estimate against truth for the estimates the controller used.
pub fn scatter_png(rows: &[EstimateRow], title: &str) -> Result<Option<Vec<u8>>> {
    scatter_png_of(rows, &used_accuracy(rows), title)
}

/// [`scatter_png`] with the statistics (legend, fit line) given: those of
/// the whole run when `rows` are a thinned sample of it.
pub fn scatter_png_of(rows: &[EstimateRow], a: &Accuracy, title: &str) -> Result<Option<Vec<u8>>> {
    let (t, e): (Vec<f64>, Vec<f64>) = rows
        .iter()
        .filter(|r| r.truth_rad.is_finite() && r.slope_rad.is_finite())
        .map(|r| (r.truth_rad.to_degrees(), r.slope_rad.to_degrees()))
        .unzip();
    let (Some(slope), Some(icpt)) = (a.fit_slope, a.fit_intercept_deg) else {
        return Ok(None);
    };
    let f = |x: Option<f64>| x.map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into());
    let legend = vec![
        format!("n = {}", a.n),
        format!("r = {}", f(a.correlation)),
        format!("fit slope = {}", f(a.fit_slope)),
        format!("error mean = {} deg", f(a.error_mean_deg)),
        format!("error std = {} deg", f(a.error_std_deg)),
    ];
    plot::scatter_png(&t, &e, (slope, icpt), &legend, title)
        .map(Some)
        .map_err(|e| anyhow::anyhow!("scatter plot: {e}"))
}

/// Colour of a fuzzy input set, for slope lines: red/orange = positive
/// steep/sloped (rising to the right), grey = flat, light/dark blue =
/// negative sloped/steep.
pub fn term_rgb(term: &str) -> [u8; 3] {
    let t = term.to_ascii_lowercase();
    if t.contains("positive") && t.contains("steep") {
        [220, 30, 30]
    } else if t.contains("positive") {
        [245, 150, 30]
    } else if t.contains("negative") && t.contains("steep") {
        [20, 40, 200]
    } else if t.contains("negative") {
        [80, 170, 245]
    } else {
        [200, 200, 200]
    }
}

/// The image angle to draw a row's line at: its line angle, or level for a
/// row without one (the `truth` estimator runs no vision).
pub fn display_angle_rad(r: &EstimateRow) -> f64 {
    if r.image_angle_rad.is_finite() {
        r.image_angle_rad
    } else {
        0.0
    }
}

/// A camera frame annotated like the paper's Fig. 4c: each estimate's line
/// through its centre, coloured by the fuzzy set of the slope the controller
/// used, and a caption with time, roll and the command.
pub struct AnnotatedFrame {
    /// Frame time, seconds.
    pub t_s: f64,
    /// The frame.
    pub gray: image::GrayImage,
    /// Its estimate rows.
    pub rows: Vec<EstimateRow>,
    /// Grid columns.
    pub grid_cols: usize,
    /// Yaw-rate command issued, deg/s (None under a scripted drive).
    pub command_deg_s: Option<f64>,
    /// Measured roll, degrees.
    pub roll_deg: f64,
}

/// Encodes an [`AnnotatedFrame`] as PNG.
pub fn annotated_frame_png(f: &AnnotatedFrame) -> Result<Vec<u8>> {
    let (w, h) = f.gray.dimensions();
    let mut rgb: Vec<u8> = f.gray.as_raw().iter().flat_map(|&g| [g, g, g]).collect();
    let controller = nav::Controller::paper();
    let half = 0.42 * f64::from(w) / f.grid_cols.max(1) as f64;
    let segments: Vec<plot::Segment> = f
        .rows
        .iter()
        .map(|r| {
            // Truth-mode rows have no image line: drawn level, coloured by set.
            let (s, c) = display_angle_rad(r).sin_cos();
            let (du, dv) = (c * half, -s * half);
            let [cr, cg, cb] = term_rgb(controller.input_term(r.slope_rad.to_degrees()));
            plot::Segment {
                a: [r.u_px - du, r.v_px - dv],
                b: [r.u_px + du, r.v_px + dv],
                thickness_px: 3.0,
                color: plot::Rgb(cr, cg, cb),
            }
        })
        .collect();
    plot::draw_lines_rgb(&mut rgb, w, h, &segments);
    let cmd = f
        .command_deg_s
        .map(|c| format!(" cmd {c:+.1} deg/s"))
        .unwrap_or_default();
    let caption = format!("t {:.1} s roll {:+.1}{cmd}", f.t_s, f.roll_deg);
    plot::draw_text_rgb(&mut rgb, w, h, 6, 6, &caption, 16, plot::Rgb(255, 255, 60));
    plot::rgb_to_png(&rgb, w, h).map_err(|e| anyhow::anyhow!("annotated frame: {e}"))
}

/// The output files of one run, for the caller to report.
pub struct Written {
    /// The output directory.
    pub dir: PathBuf,
    /// The summary that was written.
    pub summary: serde_json::Value,
}

/// Writes the outputs of a finished run that come after its rows into
/// `dir`: `map.png`, `scatter.png` and, last, `summary.json`. The CSV files
/// must already be in place ([`CsvStreams::commit`]).
pub fn write_run(
    dir: &Path,
    sc: &Scenario,
    world: &worlds::World,
    res: &RunResult,
) -> Result<Written> {
    let map = map_png(
        world,
        &[(&sc.name, res)],
        &format!("{}: path over elevation", sc.name),
    )?;
    write_atomic(&dir.join("map.png"), &map)?;
    let used = res.stats.used.finish();
    let title = if res.estimates_stride > 1 {
        format!(
            "{}: estimate vs ground truth (every {}th point shown)",
            sc.name, res.estimates_stride
        )
    } else {
        format!("{}: estimate vs ground truth", sc.name)
    };
    if let Some(sc_png) = scatter_png_of(&res.estimates, &used, &title)? {
        write_atomic(&dir.join("scatter.png"), &sc_png)?;
    }
    let summary = summary(sc, res);
    let text = serde_json::to_string_pretty(&summary).context("cannot encode summary")? + "\n";
    write_atomic(&dir.join("summary.json"), text.as_bytes())?;
    Ok(Written {
        dir: dir.to_path_buf(),
        summary,
    })
}

/// The estimator × behaviour matrix as Markdown and CSV: one row per trial
/// and behaviour, one column per estimator, each cell `pass` or `FAIL` with
/// the key number; then one row of command sign changes per 10 s per trial.
/// `columns[k]` holds estimator `names[k]`'s checks (all in the same order)
/// and its chatter per trial.
pub fn matrix_tables(
    names: &[&str],
    columns: &[(Vec<crate::behaviour::Check>, Vec<f64>)],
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
        let _ = write!(
            md,
            "| {} | {} | {} | {} |",
            c0.trial, c0.behaviour, c0.unit, c0.threshold
        );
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
            let cell = format!("{} {:.2}", if c.pass { "pass" } else { "FAIL" }, c.value);
            let _ = write!(md, " {cell} |");
            let _ = write!(csv, ",{cell}");
        }
        md.push('\n');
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
