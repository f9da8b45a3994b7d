//! Helpers for the end-to-end regression tests in `tests/tests/`: run a
//! scenario through the same code path as `sim run` into a fresh directory,
//! then read its outputs (`path.csv`, `estimates.csv`, `summary.json`) back
//! as plain numbers. The tests check behaviour from those files only, as an
//! outside user of the CLI would.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The repository root (the workspace folder).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// A fresh, empty output directory under the target folder.
pub fn out_dir(tag: &str) -> PathBuf {
    let d = repo_root()
        .join("target")
        .join("e2e")
        .join(format!("{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create output dir");
    d
}

/// Runs `scenario` (a path relative to the repo root) into `dir`, with or
/// without a Rerun recording, exactly as `sim run` does.
pub fn run_scenario(scenario: &str, dir: &Path, record: bool) -> serde_json::Value {
    run_scenario_with(scenario, dir, record, &[])
}

/// [`run_scenario`] with `--set KEY=VALUE` overrides, as `sim run --set`.
pub fn run_scenario_with(
    scenario: &str,
    dir: &Path,
    record: bool,
    overrides: &[&str],
) -> serde_json::Value {
    let ovs: Vec<sim::config::Override> = overrides
        .iter()
        .map(|o| sim::config::Override::parse(o).expect("override parses"))
        .collect();
    let (sc, world) =
        sim::cli::load_with(&repo_root().join(scenario), &ovs).expect("scenario loads");
    let sinks = sim::record::Sinks {
        rrd: record.then(|| dir.join("recording.rrd")),
        ..Default::default()
    };
    let (_, summary) = sim::cli::run_into(&sc, &world, dir, &sinks, false).expect("run succeeds");
    summary
}

/// A CSV file as columns of numbers (empty fields are NaN).
pub struct Csv {
    /// Column names in order.
    pub header: Vec<String>,
    /// Column name → values.
    pub cols: HashMap<String, Vec<f64>>,
    /// Rows.
    pub len: usize,
}

impl Csv {
    /// Reads `path`.
    pub fn read(path: &Path) -> Csv {
        let text =
            std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .expect("header row")
            .split(',')
            .map(str::to_owned)
            .collect();
        let mut cols: HashMap<String, Vec<f64>> =
            header.iter().map(|h| (h.clone(), Vec::new())).collect();
        let mut len = 0;
        for line in lines {
            for (h, f) in header.iter().zip(line.split(',')) {
                let v = if f.is_empty() {
                    f64::NAN
                } else {
                    f.parse().unwrap_or(f64::NAN)
                };
                cols.get_mut(h).expect("column").push(v);
            }
            len += 1;
        }
        Csv { header, cols, len }
    }

    /// One column.
    pub fn col(&self, name: &str) -> &[f64] {
        self.cols
            .get(name)
            .unwrap_or_else(|| panic!("no column {name}"))
    }
}

/// The track of a run directory's `path.csv` (and whether `summary.json`
/// says it tipped over), for `sim::behaviour`.
pub fn track_of(dir: &Path, summary: &serde_json::Value) -> sim::behaviour::Track {
    let c = Csv::read(&dir.join("path.csv"));
    sim::behaviour::Track {
        t_s: c.col("t_s").to_vec(),
        x_m: c.col("x_m").to_vec(),
        y_m: c.col("y_m").to_vec(),
        z_m: c.col("z_m").to_vec(),
        heading_deg: c.col("heading_deg").to_vec(),
        roll_deg: c.col("roll_deg").to_vec(),
        pitch_deg: c.col("pitch_deg").to_vec(),
        terrain_slope_deg: c.col("terrain_slope_deg").to_vec(),
        cmd_deg_s: c.col("yaw_rate_cmd_deg_s").to_vec(),
        tipped: summary["outcome"] == "tipped_over",
    }
}
