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
pub fn run_scenario(scenario: &str, dir: &Path, record: bool) -> sim::report::summary::Summary {
    run_scenario_with(scenario, dir, record, &[])
}

/// [`run_scenario`] with `--set KEY=VALUE` overrides, as `sim run --set`.
pub fn run_scenario_with(
    scenario: &str,
    dir: &Path,
    record: bool,
    overrides: &[&str],
) -> sim::report::summary::Summary {
    let ovs: Vec<sim::scenario::Override> = overrides
        .iter()
        .map(|o| sim::scenario::Override::parse(o).expect("override parses"))
        .collect();
    let (sc, world) =
        sim::scenario::load_with(&repo_root().join(scenario), &ovs).expect("scenario loads");
    let sinks = sim::report::rrd::Sinks {
        rrd: record.then(|| dir.join("recording.rrd")),
        ..Default::default()
    };
    let (_, summary) = sim::report::run_into(&sc, &world, dir, &sinks, sim::report::Show::Quiet)
        .expect("run succeeds");
    summary
}

/// Runs a scenario edited in code on the world its `world` spec builds,
/// into `dir`, as `sim run --no-rrd` does.
pub fn run_edited(sc: &sim::scenario::Scenario, dir: &Path) -> sim::report::summary::Summary {
    let world = worlds::World::new(sc.world.clone()).expect("world");
    let (_, summary) = sim::report::run_into(
        sc,
        &world,
        dir,
        &Default::default(),
        sim::report::Show::Quiet,
    )
    .expect("run succeeds");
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

    /// The smallest and largest finite value of a column (`(inf, -inf)`
    /// when it has none).
    pub fn finite_range(&self, name: &str) -> (f64, f64) {
        self.col(name)
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    }
}

/// The track of a run directory's `path.csv` (and whether `summary.json`
/// says it tipped over), for `sim::report::behaviour`.
pub fn track_of(
    dir: &Path,
    summary: &sim::report::summary::Summary,
) -> sim::report::behaviour::Track {
    let c = Csv::read(&dir.join("path.csv"));
    sim::report::behaviour::Track {
        t_s: c.col("t_s").to_vec(),
        x_m: c.col("x_m").to_vec(),
        y_m: c.col("y_m").to_vec(),
        z_m: c.col("z_m").to_vec(),
        heading_deg: c.col("heading_deg").to_vec(),
        roll_deg: c.col("roll_deg").to_vec(),
        pitch_deg: c.col("pitch_deg").to_vec(),
        terrain_slope_deg: c.col("terrain_slope_deg").to_vec(),
        cmd_deg_s: c.col("yaw_rate_cmd_deg_s").to_vec(),
        tipped: summary.outcome == "tipped_over",
    }
}

/// Elevation of the ray through image point `(u_px, v_px)` of `camera`
/// above the true horizontal, radians: positive above the horizon.
pub fn elevation_rad(camera: &sim::model::camera::Camera, u_px: f64, v_px: f64) -> f64 {
    let (_, d) = camera.ray_through_px(u_px, v_px);
    d.z.clamp(-1.0, 1.0).asin()
}

/// Counts `(above, total)`: of the image points `uv_px` seen by `camera`,
/// those whose ray points above the true horizon.
pub fn count_above_horizon(
    camera: &sim::model::camera::Camera,
    uv_px: impl IntoIterator<Item = (f64, f64)>,
) -> (usize, usize) {
    let (mut above, mut total) = (0, 0);
    for (u, v) in uv_px {
        total += 1;
        if elevation_rad(camera, u, v) > 0.0 {
            above += 1;
        }
    }
    (above, total)
}

/// The true cameras and rover states at `n` poses spread along a
/// scenario's scripted drive (waypoint polyline from the start, at
/// `(k + 0.5) / n` of the way, heading along the leg; rover attitude from
/// the terrain). Panics without a drive.
pub fn poses_along_drive(
    sc: &sim::scenario::Scenario,
    world: &worlds::World,
    n: usize,
) -> Vec<(sim::model::camera::Camera, sim::model::rover::RoverState)> {
    use glam::DVec2;
    let drive = sc.drive.as_ref().expect("scenario has a [drive]");
    let mut pts = vec![DVec2::new(sc.start.x_m, sc.start.y_m)];
    pts.extend(drive.waypoints_m.iter().map(|&p| DVec2::from(p)));
    let lens: Vec<f64> = pts.windows(2).map(|w| (w[1] - w[0]).length()).collect();
    let total: f64 = lens.iter().sum();
    (0..n)
        .map(|k| {
            let mut s = total * (k as f64 + 0.5) / n as f64;
            let mut leg = 0;
            while leg + 1 < lens.len() && s > lens[leg] {
                s -= lens[leg];
                leg += 1;
            }
            let dir = (pts[leg + 1] - pts[leg]).normalize();
            let xy = pts[leg] + dir * s;
            let heading = dir.y.atan2(dir.x);
            let state = sim::model::rover::place(world, &sc.rover, xy, heading, 0.0)
                .expect("pose on the world");
            let cam = sim::model::camera::Camera::from_rover_pose(
                &sc.camera,
                state.position_in_world,
                state.heading_rad,
                state.roll_rad,
                state.pitch_rad,
            );
            (cam, state)
        })
        .collect()
}

/// Rendered frames of a scenario's world at the `n` poses of
/// [`poses_along_drive`], each with the camera that took it (gray levels
/// and depth). Panics without a drive.
pub fn frames_along_drive(
    sc: &sim::scenario::Scenario,
    world: &worlds::World,
    n: usize,
) -> Vec<(sim::model::camera::Camera, sim::render::Frame)> {
    let params = sim::render::RenderParams::from_camera(&sc.camera);
    poses_along_drive(sc, world, n)
        .into_iter()
        .enumerate()
        .map(|(k, (cam, _))| (cam, sim::render::render(world, &cam, &params, k as u64)))
        .collect()
}

/// Count, correlation, least-squares slope of estimate on truth, and mean
/// and std (population) of estimate − truth, of (truth, estimate) pairs.
pub fn pair_stats(p: &[(f64, f64)]) -> (usize, f64, f64, f64, f64) {
    let n = p.len() as f64;
    let mt = p.iter().map(|x| x.0).sum::<f64>() / n;
    let me = p.iter().map(|x| x.1).sum::<f64>() / n;
    let (mut stt, mut see, mut ste) = (0.0, 0.0, 0.0);
    for &(t, e) in p {
        stt += (t - mt) * (t - mt);
        see += (e - me) * (e - me);
        ste += (t - mt) * (e - me);
    }
    let errs: Vec<f64> = p.iter().map(|x| x.1 - x.0).collect();
    let m = errs.iter().sum::<f64>() / n;
    let var = errs.iter().map(|e| (e - m) * (e - m)).sum::<f64>() / n;
    (p.len(), ste / (stt * see).sqrt(), ste / stt, m, var.sqrt())
}
