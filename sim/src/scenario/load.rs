//! Scenario and world files: TOML in, validated Rust values out.
//!
//! A scenario (`scenarios/*.toml`) names a world file (path relative to the
//! scenario), the run length, the master seed, the start pose and optional
//! tables for the rover, camera, sensor, vision, control, ground truth and a
//! scripted drive. A world file (`worlds/presets/*.toml`) gives the heightfield
//! size, cell size, elliptical hills, an optional 16-bit heightmap and the
//! texture/backdrop parameters. Every key is documented in
//! `scenarios/README.md`; units are in the key names (`_m`, `_s`, `_deg`).
//!
//! Unknown keys are rejected; every error names the file and the key (TOML
//! syntax errors give line and column). Degrees are converted to radians here,
//! at the edge, into the types of [`super::schema`]. This module does not
//! run anything: it only reads and checks.
//!
//! Command-line overrides ([`Override`], `--set KEY=VALUE`): `KEY` is a dotted
//! scenario key (`vision.estimator`, `start.heading_deg`), `VALUE` is parsed
//! as a TOML value and taken as a string when it is not one. Overrides are
//! written into the parsed TOML table of the scenario file before the typed
//! deserialisation, so an unknown key or a wrong type fails exactly as it
//! would in the file, and the error names the key.

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use serde::Deserialize;

use super::heightmap::load_heightmap;
use super::schema::*;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    world: String,
    duration_s: f64,
    seed: u64,
    dt_s: Option<f64>,
    start: RawStart,
    #[serde(default)]
    rover: RoverParams,
    #[serde(default)]
    camera: CameraParams,
    #[serde(default)]
    sensor: SensorParams,
    #[serde(default)]
    vision: VisionConfig,
    #[serde(default)]
    control: ControlParams,
    #[serde(default)]
    truth: TruthParams,
    drive: Option<RawDrive>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStart {
    x_m: f64,
    y_m: f64,
    heading_deg: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDrive {
    #[serde(deserialize_with = "points")]
    waypoints_m: Vec<[f64; 2]>,
    #[serde(default = "default_lookahead_m")]
    lookahead_m: f64,
}

fn default_lookahead_m() -> f64 {
    2.0
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWorld {
    #[serde(deserialize_with = "point")]
    size_m: [f64; 2],
    cell_m: f64,
    #[serde(default)]
    hills: Vec<RawHill>,
    heightmap: Option<RawHeightmap>,
    #[serde(default)]
    texture: worlds::TextureParams,
    #[serde(default)]
    backdrop: worlds::BackdropParams,
    #[serde(default = "default_texture_seed")]
    texture_seed: u64,
    #[serde(default)]
    tracks: Vec<RawTrack>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTrack {
    #[serde(deserialize_with = "points")]
    points_m: Vec<[f64; 2]>,
    #[serde(default = "default_rut_width_m")]
    width_m: f64,
    #[serde(default = "default_gauge_m")]
    gauge_m: f64,
    #[serde(default = "default_track_darkness")]
    darkness: f64,
}

fn default_rut_width_m() -> f64 {
    0.25
}

fn default_gauge_m() -> f64 {
    1.2
}

fn default_track_darkness() -> f64 {
    0.35
}

fn default_texture_seed() -> u64 {
    1
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHill {
    #[serde(deserialize_with = "point")]
    center_m: [f64; 2],
    #[serde(deserialize_with = "point")]
    semi_axes_m: [f64; 2],
    height_m: f64,
    #[serde(default)]
    rotation_deg: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawHeightmap {
    pub(super) path: String,
    #[serde(deserialize_with = "point")]
    pub(super) height_range_m: [f64; 2],
}

/// Why `path`, which is not a regular file, cannot be read as one.
pub(super) fn not_a_file(path: &Path) -> &'static str {
    if path.as_os_str().is_empty() {
        "is empty (no path given)"
    } else if path.is_dir() {
        "is a folder, not a file"
    } else if path.exists() {
        "is not a regular file"
    } else {
        "does not exist"
    }
}

/// A pair of numbers, `[a, b]`: exactly two elements (a plain `[f64; 2]`
/// would let a longer array through and drop its tail).
fn point<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<[f64; 2], D::Error> {
    pair(&Vec::<f64>::deserialize(d)?).map_err(serde::de::Error::custom)
}

/// `v` as a pair, or the message for one that is not.
fn pair(v: &[f64]) -> std::result::Result<[f64; 2], String> {
    match *v {
        [a, b] => Ok([a, b]),
        _ => Err(format!(
            "expected an array of 2 numbers, got {} element(s)",
            v.len()
        )),
    }
}

/// A list of pairs `[[x, y], ...]`, each exactly two numbers.
fn points<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Vec<[f64; 2]>, D::Error> {
    let v = Vec::<Vec<f64>>::deserialize(d)?;
    v.iter()
        .enumerate()
        .map(|(i, p)| pair(p).map_err(|e| serde::de::Error::custom(format!("element {i}: {e}"))))
        .collect()
}

/// Reads a TOML file into `T`, with the file named in every error.
fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    read_toml_checked(path, &[], &[])
}

/// The keys of a scenario file that hold a table of named keys.
const SCENARIO_TABLES: &[&str] = &[
    "start", "rover", "camera", "sensor", "vision", "control", "truth", "drive",
];

/// The keys of a world file that hold a table of named keys, and those that
/// hold an array of such tables (`[[hills]]`).
const WORLD_TABLES: &[&str] = &["heightmap", "texture", "backdrop"];
const WORLD_TABLE_ARRAYS: &[&str] = &["hills", "tracks"];

/// Fails unless each of `tables` present in `doc` is a table and each
/// element of each of `arrays` is one. A struct would otherwise also take a
/// positional array (`start = [5.0, 15.0, 90.0]` as x, y, heading, extra
/// elements dropped), which the files' named keys exist to rule out.
fn tables_named(file: &Path, doc: &toml::Table, tables: &[&str], arrays: &[&str]) -> Result<()> {
    for &key in tables {
        if let Some(v) = doc.get(key).filter(|v| !v.is_table()) {
            bail!(
                "{}: `{key}` must be a table of named keys (`[{key}]` or `{key} = {{ ... }}`), got {} {v}",
                file.display(),
                kind(v)
            );
        }
    }
    for &key in arrays {
        let Some(v) = doc.get(key) else { continue };
        let Some(items) = v.as_array() else {
            bail!(
                "{}: `{key}` must be an array of tables (`[[{key}]]` entries), got {} {v}",
                file.display(),
                kind(v)
            );
        };
        if let Some((i, e)) = items.iter().enumerate().find(|(_, e)| !e.is_table()) {
            bail!(
                "{}: `{key}[{i}]` must be a table of named keys (a `[[{key}]]` entry), got {} {e}",
                file.display(),
                kind(e)
            );
        }
    }
    Ok(())
}

/// A TOML value's kind, for messages.
fn kind(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "the string",
        toml::Value::Integer(_) => "the integer",
        toml::Value::Float(_) => "the number",
        toml::Value::Boolean(_) => "the boolean",
        toml::Value::Datetime(_) => "the date",
        toml::Value::Array(_) => "the array",
        toml::Value::Table(_) => "the table",
    }
}

/// [`read_toml`], after checking with [`tables_named`] that `tables` and the
/// elements of `arrays` are tables.
fn read_toml_checked<T: serde::de::DeserializeOwned>(
    path: &Path,
    tables: &[&str],
    arrays: &[&str],
) -> Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let syntax = |e: toml::de::Error| anyhow!("{}: {}", path.display(), e.to_string().trim_end());
    if !(tables.is_empty() && arrays.is_empty()) {
        let doc: toml::Table = toml::from_str(&text).map_err(syntax)?;
        tables_named(path, &doc, tables, arrays)?;
    }
    toml::from_str(&text).map_err(syntax)
}

/// Fails with `file: key: message` unless `value` is finite.
pub(super) fn finite(file: &Path, key: &str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        bail!(
            "{}: `{key}` must be a finite number, got {value}",
            file.display()
        )
    }
}

/// Fails unless `value` is finite and strictly positive.
fn positive(file: &Path, key: &str, value: f64) -> Result<f64> {
    if finite(file, key, value)? > 0.0 {
        Ok(value)
    } else {
        bail!(
            "{}: `{key}` must be positive, got {}",
            file.display(),
            super::Shown(value)
        )
    }
}

/// Fails unless `value` is finite and not negative.
fn non_negative(file: &Path, key: &str, value: f64) -> Result<f64> {
    if finite(file, key, value)? >= 0.0 {
        Ok(value)
    } else {
        bail!(
            "{}: `{key}` must not be negative, got {}",
            file.display(),
            super::Shown(value)
        )
    }
}

/// Reads the scenario file, applies `overrides` to its TOML table and
/// deserialises the result. Without overrides the file is deserialised
/// directly (errors then show the line). With overrides, an error is the
/// file's own (shown with its line) when the file alone fails the same way;
/// otherwise it names the override that brings it: the one whose
/// application, in order, first gives the error.
fn read_scenario(path: &Path, overrides: &[Override]) -> Result<RawScenario> {
    if overrides.is_empty() {
        return read_toml_checked(path, SCENARIO_TABLES, &[]);
    }
    let table: toml::Table = read_toml(path)?;
    let merged = |ovs: &[Override]| -> Result<toml::Table> {
        let mut t = table.clone();
        for o in ovs {
            o.apply(&mut t)
                .with_context(|| format!("{}", path.display()))?;
        }
        Ok(t)
    };
    let all = merged(overrides)?;
    if let Err(e) = tables_named(path, &all, SCENARIO_TABLES, &[]) {
        // The file's own, unless an override brings it.
        tables_named(path, &table, SCENARIO_TABLES, &[])?;
        for k in 1..=overrides.len() {
            if tables_named(path, &merged(&overrides[..k])?, SCENARIO_TABLES, &[]).is_err() {
                return Err(e.context(format!("--set {}", overrides[k - 1].to_text())));
            }
        }
        return Err(e);
    }
    let message = |e: toml::de::Error| e.to_string().trim_end().replace('\n', " ");
    let msg = match RawScenario::deserialize(all) {
        Ok(raw) => return Ok(raw),
        Err(e) => message(e),
    };
    if RawScenario::deserialize(table.clone()).is_err_and(|e| message(e) == msg) {
        // The file's own error, with its line.
        read_toml::<RawScenario>(path)?;
    }
    for k in 1..=overrides.len() {
        let same = merged(&overrides[..k])
            .ok()
            .and_then(|t| RawScenario::deserialize(t).err())
            .is_some_and(|e| message(e) == msg);
        if same {
            let o = &overrides[k - 1];
            bail!("{}: --set {}: {msg}", path.display(), o.to_text());
        }
    }
    bail!("{} with the --set overrides: {msg}", path.display())
}

/// Whether `overrides` fit the scenario file: every key exists and every
/// value has the right type (the deserialisation of [`load_scenario_with`],
/// without its range checks and without reading the world).
pub fn check_overrides(path: &Path, overrides: &[Override]) -> Result<()> {
    read_scenario(path, overrides).map(|_| ())
}

/// Loads a scenario and builds its world.
pub fn load(path: &Path) -> Result<(Scenario, worlds::World)> {
    load_with(path, &[])
}

/// Loads a scenario with `--set` overrides and builds its world.
pub fn load_with(path: &Path, overrides: &[Override]) -> Result<(Scenario, worlds::World)> {
    let sc = load_scenario_with(path, overrides)?;
    let world = worlds::World::new(sc.world.clone())
        .with_context(|| format!("{}: invalid world", sc.world_path.display()))?;
    Ok((sc, world))
}

/// Reads and validates a scenario file and the world it names.
pub fn load_scenario(path: &Path) -> Result<Scenario> {
    load_scenario_with(path, &[])
}

/// [`load_scenario`] with `--set` overrides applied on top of the file (see
/// [`Override`]); every check below then applies to the overridden values.
pub fn load_scenario_with(path: &Path, overrides: &[Override]) -> Result<Scenario> {
    let raw = read_scenario(path, overrides)?;
    let err = match validate_scenario(path, overrides, raw) {
        Ok(sc) => return Ok(sc),
        Err(e) => e,
    };
    if overrides.is_empty() {
        return Err(err);
    }
    // A value that is well typed but out of range: name the override that
    // brings the error, unless the file alone fails the same way.
    let msg = format!("{err:#}");
    let same = |ovs: &[Override]| {
        read_scenario(path, ovs)
            .and_then(|raw| validate_scenario(path, ovs, raw))
            .is_err_and(|e| format!("{e:#}") == msg)
    };
    if same(&[]) {
        return Err(err);
    }
    match (1..=overrides.len()).find(|&k| same(&overrides[..k])) {
        Some(k) => Err(err.context(format!("--set {}", overrides[k - 1].to_text()))),
        None => Err(err.context("with the --set overrides")),
    }
}

/// The checks of [`load_scenario_with`] on the file's values with the
/// overrides applied.
fn validate_scenario(path: &Path, overrides: &[Override], raw: RawScenario) -> Result<Scenario> {
    let f = path;
    let name = match raw.name {
        // The name is a folder name (`runs/<name>`, a trial's folder): no
        // path separators, no `.` or `..`, nothing that climbs out.
        Some(n) if n.contains(['/', '\\', '\0']) || n.trim() == "." || n.trim() == ".." => {
            bail!(
                "{}: `name` ({n:?}) must be a plain folder name: no `/` or `\\`, and not `.` or `..`",
                f.display()
            )
        }
        Some(n) if !n.trim().is_empty() => n,
        Some(_) => bail!("{}: `name` must not be empty", f.display()),
        None => path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scenario".to_owned()),
    };
    let base = path.parent().unwrap_or_else(|| Path::new("."));
    if raw.world.trim().is_empty() {
        bail!(
            "{}: `world` is empty: it must name the world file",
            f.display()
        );
    }
    let world_path = base.join(&raw.world);
    if !world_path.is_file() {
        bail!(
            "{}: `world`: world file {} {}",
            f.display(),
            world_path.display(),
            not_a_file(&world_path)
        );
    }
    let world = load_world(&world_path)?;

    if raw.seed > i64::MAX as u64 {
        // TOML's integers are 64-bit signed; a larger seed could not be
        // written back (an override, a campaign's scenario) as the same file.
        bail!(
            "{}: `seed` must be 0 to 9223372036854775807 (a TOML integer), got {}",
            f.display(),
            raw.seed
        );
    }
    let duration_s = positive(f, "duration_s", raw.duration_s)?;
    let dt_s = positive(f, "dt_s", raw.dt_s.unwrap_or(0.05))?;
    if dt_s > duration_s {
        bail!(
            "{}: `dt_s` ({}) is longer than `duration_s` ({})",
            f.display(),
            super::Shown(dt_s),
            super::Shown(duration_s)
        );
    }
    let start = StartPose {
        x_m: finite(f, "start.x_m", raw.start.x_m)?,
        y_m: finite(f, "start.y_m", raw.start.y_m)?,
        heading_rad: finite(f, "start.heading_deg", raw.start.heading_deg)?.to_radians(),
    };
    let [sx, sy] = world.size_m;
    if !(0.0..=sx).contains(&start.x_m) || !(0.0..=sy).contains(&start.y_m) {
        bail!(
            "{}: `start`: ({}, {}) m is outside the world, which spans (0, 0) to ({sx}, {sy}) m",
            f.display(),
            start.x_m,
            start.y_m
        );
    }

    let r = raw.rover;
    positive(f, "rover.speed_m_s", r.speed_m_s)?;
    positive(f, "rover.max_yaw_rate_deg_s", r.max_yaw_rate_deg_s)?;
    positive(f, "rover.yaw_accel_deg_s2", r.yaw_accel_deg_s2)?;
    positive(f, "rover.wheelbase_m", r.wheelbase_m)?;
    positive(f, "rover.track_m", r.track_m)?;
    positive(f, "rover.tip_roll_deg", r.tip_roll_deg)?;
    positive(f, "rover.tip_pitch_deg", r.tip_pitch_deg)?;
    positive(f, "rover.rut_width_m", r.rut_width_m)?;
    if !(0.0..=1.0).contains(&finite(f, "rover.rut_darkness", r.rut_darkness)?) {
        bail!(
            "{}: `rover.rut_darkness` must be in [0, 1], got {}",
            f.display(),
            r.rut_darkness
        );
    }

    let c = &raw.camera;
    if c.width_px < 8 || c.height_px < 8 || c.width_px > 8192 || c.height_px > 8192 {
        bail!(
            "{}: `camera.width_px`/`camera.height_px` must be 8..=8192, got {}x{}",
            f.display(),
            c.width_px,
            c.height_px
        );
    }
    let hfov = positive(f, "camera.hfov_deg", c.hfov_deg)?;
    if hfov >= 170.0 {
        bail!(
            "{}: `camera.hfov_deg` must be below 170, got {hfov}",
            f.display()
        );
    }
    positive(f, "camera.height_m", c.height_m)?;
    finite(f, "camera.pitch_down_deg", c.pitch_down_deg)?;
    finite(f, "camera.forward_offset_m", c.forward_offset_m)?;
    non_negative(f, "camera.pixel_noise_std", c.pixel_noise_std)?;

    let s = raw.sensor;
    non_negative(f, "sensor.roll_noise_std_deg", s.roll_noise_std_deg)?;
    non_negative(f, "sensor.pitch_noise_std_deg", s.pitch_noise_std_deg)?;
    finite(f, "sensor.roll_bias_deg", s.roll_bias_deg)?;
    finite(f, "sensor.pitch_bias_deg", s.pitch_bias_deg)?;
    non_negative(f, "sensor.yaw_noise_std_deg", s.yaw_noise_std_deg)?;
    finite(f, "sensor.yaw_bias_deg", s.yaw_bias_deg)?;

    let v = raw.vision;
    if v.grid_rows == 0
        || v.grid_cols == 0
        || !v.grid_rows.is_multiple_of(4)
        || !v.grid_cols.is_multiple_of(4)
    {
        bail!(
            "{}: `vision.grid_rows`/`vision.grid_cols` must be positive multiples of 4, got {}x{}",
            f.display(),
            v.grid_rows,
            v.grid_cols
        );
    }
    if v.skip_top_rows >= v.grid_rows {
        bail!(
            "{}: `vision.skip_top_rows` ({}) must be below `vision.grid_rows` ({})",
            f.display(),
            v.skip_top_rows,
            v.grid_rows
        );
    }
    if let Some(mc) = v.min_confidence {
        non_negative(f, "vision.min_confidence", mc)?;
    }
    non_negative(f, "vision.neighbour_threshold", v.neighbour_threshold)?;
    non_negative(f, "vision.neighbour_noise_deg", v.neighbour_noise_deg)?;
    positive(f, "vision.track_deviation_deg", v.track_deviation_deg)?;
    if !(0.0..1.0).contains(&finite(f, "vision.track_dark_ratio", v.track_dark_ratio)?) {
        bail!(
            "{}: `vision.track_dark_ratio` must be in [0, 1), got {}",
            f.display(),
            v.track_dark_ratio
        );
    }
    if let Some(az) = v.striation_azimuth_deg {
        finite(f, "vision.striation_azimuth_deg", az)?;
    } else if v.estimator == Estimator::Bands {
        bail!(
            "{}: `vision.estimator = \"bands\"` needs `vision.striation_azimuth_deg`",
            f.display()
        );
    }
    if let Some(az2) = v.second_striation_azimuth_deg {
        finite(f, "vision.second_striation_azimuth_deg", az2)?;
        let Some(az) = v.striation_azimuth_deg else {
            bail!(
                "{}: `vision.second_striation_azimuth_deg` needs `vision.striation_azimuth_deg`",
                f.display()
            );
        };
        let apart = (az2 - az).rem_euclid(180.0);
        let min_deg = vision::crossed::CrossedParams::default()
            .min_family_angle_rad
            .to_degrees();
        if apart.min(180.0 - apart) < min_deg {
            bail!(
                "{}: `vision.second_striation_azimuth_deg` must be at least {} degrees from `vision.striation_azimuth_deg` (mod 180), got {} and {}",
                f.display(),
                super::Shown(min_deg),
                super::Shown(az2),
                super::Shown(az)
            );
        }
    }
    if !(1..=2).contains(&v.vanishing_families) {
        bail!(
            "{}: `vision.vanishing_families` must be 1 or 2, got {}",
            f.display(),
            v.vanishing_families
        );
    }
    if v.vanishing_window_frames == 0 || v.vanishing_window_frames > 1000 {
        bail!(
            "{}: `vision.vanishing_window_frames` must be in 1..=1000, got {}",
            f.display(),
            v.vanishing_window_frames
        );
    }
    positive(f, "control.rate_hz", raw.control.rate_hz)?;
    if 1.0 / raw.control.rate_hz < dt_s {
        bail!(
            "{}: `control.rate_hz` ({}) is faster than the simulation step `dt_s` ({})",
            f.display(),
            super::Shown(raw.control.rate_hz),
            super::Shown(dt_s)
        );
    }
    positive(f, "truth.offset_m", raw.truth.offset_m)?;
    if raw.truth.offset_m > super::limits::MAX_TRUTH_OFFSET_M {
        bail!(
            "{}: `truth.offset_m` must be at most {} m, got {}",
            f.display(),
            super::limits::MAX_TRUTH_OFFSET_M,
            super::Shown(raw.truth.offset_m)
        );
    }
    let cp = raw.control;
    if let Some(hold_s) = cp.hold_max_s {
        non_negative(f, "control.hold_max_s", hold_s)?;
    }
    positive(f, "control.flat_full_deg", cp.flat_full_deg)?;
    if !(cp.flat_full_deg < cp.sloped_full_deg
        && cp.sloped_full_deg <= cp.steep_start_deg
        && cp.steep_start_deg < cp.steep_full_deg
        && cp.steep_full_deg.is_finite())
    {
        bail!(
            "{}: `control`: need 0 < flat_full_deg < sloped_full_deg <= steep_start_deg < steep_full_deg, got {} {} {} {}",
            f.display(),
            cp.flat_full_deg,
            cp.sloped_full_deg,
            cp.steep_start_deg,
            cp.steep_full_deg
        );
    }

    let drive = match raw.drive {
        None => None,
        Some(d) => {
            if d.waypoints_m.is_empty() {
                bail!(
                    "{}: `drive.waypoints_m` must list at least one waypoint",
                    f.display()
                );
            }
            for (i, w) in d.waypoints_m.iter().enumerate() {
                finite(f, &format!("drive.waypoints_m[{i}]"), w[0])?;
                finite(f, &format!("drive.waypoints_m[{i}]"), w[1])?;
            }
            positive(f, "drive.lookahead_m", d.lookahead_m)?;
            Some(DriveParams {
                waypoints_m: d.waypoints_m,
                lookahead_m: d.lookahead_m,
            })
        }
    };

    let sc = Scenario {
        name,
        path: path.to_path_buf(),
        world_path,
        world,
        duration_s,
        seed: raw.seed,
        dt_s,
        start,
        rover: raw.rover,
        camera: raw.camera,
        sensor: raw.sensor,
        vision: raw.vision,
        control: raw.control,
        truth: raw.truth,
        drive,
        overrides: overrides.to_vec(),
    };
    super::limits::check(&sc)?;
    Ok(sc)
}

/// Reads and validates a world file (and its heightmap, if any).
pub fn load_world(path: &Path) -> Result<worlds::WorldSpec> {
    let raw: RawWorld = read_toml_checked(path, WORLD_TABLES, WORLD_TABLE_ARRAYS)?;
    if raw.texture_seed > i64::MAX as u64 {
        bail!(
            "{}: `texture_seed` must be 0 to 9223372036854775807 (a TOML integer), got {}",
            path.display(),
            raw.texture_seed
        );
    }
    let f = path;
    let sx = positive(f, "size_m[0]", raw.size_m[0])?;
    let sy = positive(f, "size_m[1]", raw.size_m[1])?;
    let cell = positive(f, "cell_m", raw.cell_m)?;
    if sx / cell > 16384.0 || sy / cell > 16384.0 {
        bail!(
            "{}: `cell_m` {cell} gives more than 16384 cells along a side of `size_m` [{sx}, {sy}]",
            f.display()
        );
    }
    // Before the heightmap, whose size follows from these.
    let mut vertices = 1usize;
    for (axis, size) in [sx, sy].into_iter().enumerate() {
        let n =
            worlds::cell_count(axis, size, cell).map_err(|e| anyhow!("{}: {e}", f.display()))?;
        vertices = vertices.saturating_mul(n + 1);
    }
    if vertices > worlds::MAX_VERTICES {
        bail!(
            "{}: `size_m` [{sx}, {sy}] in cells of `cell_m` {cell} has {vertices} vertices, more than the {} a world may have (e.g. 11585 x 11585 cells)",
            f.display(),
            worlds::MAX_VERTICES
        );
    }
    let mut hills = Vec::with_capacity(raw.hills.len());
    for (i, h) in raw.hills.iter().enumerate() {
        let k = |name: &str| format!("hills[{i}].{name}");
        finite(f, &k("center_m"), h.center_m[0])?;
        finite(f, &k("center_m"), h.center_m[1])?;
        positive(f, &k("semi_axes_m"), h.semi_axes_m[0])?;
        positive(f, &k("semi_axes_m"), h.semi_axes_m[1])?;
        if finite(f, &k("height_m"), h.height_m)?.abs() > worlds::MAX_HEIGHT_M {
            bail!(
                "{}: `{}` ({}) is more than {} m in size",
                f.display(),
                k("height_m"),
                super::Shown(h.height_m),
                worlds::MAX_HEIGHT_M
            );
        }
        finite(f, &k("rotation_deg"), h.rotation_deg)?;
        hills.push(worlds::Hill {
            center_m: h.center_m,
            semi_axes_m: h.semi_axes_m,
            height_m: h.height_m,
            rotation_rad: h.rotation_deg.to_radians(),
        });
    }
    let base = match &raw.heightmap {
        None => None,
        Some(hm) => Some(load_heightmap(f, hm, [sx, sy], cell)?),
    };
    let tracks: Vec<worlds::TrackSpec> = raw
        .tracks
        .into_iter()
        .map(|t| worlds::TrackSpec {
            points_m: t.points_m,
            width_m: t.width_m,
            gauge_m: t.gauge_m,
            darkness: t.darkness,
        })
        .collect();
    // The track rules live in `worlds`; check them here so that the error
    // names this file.
    worlds::Tracks::from_specs([sx, sy], &tracks).map_err(|e| anyhow!("{}: {e}", f.display()))?;
    let spec = worlds::WorldSpec {
        size_m: [sx, sy],
        cell_m: cell,
        hills,
        base,
        texture: raw.texture,
        backdrop: raw.backdrop,
        tracks,
        seed: raw.texture_seed,
    };
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn tmpdir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("sim-config-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    const WORLD: &str = "size_m = [20.0, 10.0]\ncell_m = 0.5\n[[hills]]\ncenter_m = [10.0, 5.0]\nsemi_axes_m = [3.0, 2.0]\nheight_m = 1.0\nrotation_deg = 30.0\n";

    #[test]
    fn good_scenario_parses() {
        let d = tmpdir("good");
        write(&d, "w.toml", WORLD);
        let s = write(&d, "s.toml", "world = \"w.toml\"\nduration_s = 10\nseed = 3\n[start]\nx_m = 1\ny_m = 5\nheading_deg = 90\n");
        let sc = load_scenario(&s).unwrap();
        assert_eq!(sc.name, "s");
        assert_eq!(sc.vision.mask, MaskChoice::Paper);
        assert_eq!(sc.world.hills.len(), 1);
        assert!((sc.start.heading_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((sc.world.hills[0].rotation_rad - 30f64.to_radians()).abs() < 1e-12);
    }

    fn err_of(world: &str, scenario: &str) -> String {
        // A folder of its own per call: tests run in parallel.
        static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let d = tmpdir(&format!("err-{n}"));
        write(&d, "w.toml", world);
        let s = write(&d, "s.toml", scenario);
        format!("{:#}", load_scenario(&s).unwrap_err())
    }

    const SC: &str = "world = \"w.toml\"\nduration_s = 10\nseed = 3\n[start]\nx_m = 1\ny_m = 5\nheading_deg = 0\n";

    /// Limits found by probing with values no run means: each refused at
    /// load with the file and key named, before anything is built.
    #[test]
    fn out_of_range_values_name_their_key() {
        for (extra, key) in [
            ("[rover]\ntip_roll_deg = 100\n", "rover.tip_roll_deg"),
            ("[rover]\ntip_pitch_deg = 91\n", "rover.tip_pitch_deg"),
            ("[rover]\nrut_width_m = 150\n", "rover.rut_width_m"),
            (
                "[drive]\nwaypoints_m = [[5.0, 5.0]]\nlookahead_m = 1e300\n",
                "drive.lookahead_m",
            ),
            ("[control]\nrate_hz = 1e300\n", "(1e300)"),
        ] {
            let e = err_of(WORLD, &format!("{SC}{extra}"));
            assert!(e.contains("s.toml") && e.contains(key), "{extra}: {e}");
        }
        for (world, key) in [
            (
                WORLD.replace("height_m = 1.0", "height_m = 1e300"),
                "hills[0].height_m",
            ),
            (
                WORLD.replace("cell_m = 0.5", "cell_m = 0.3"),
                "size_m[0] = 20 m is not a whole number of cells",
            ),
            (
                format!("{WORLD}[heightmap]\npath = \"h.png\"\nheight_range_m = [-1e300, 1e300]\n"),
                "heightmap.height_range_m",
            ),
            (
                WORLD
                    .replace("size_m = [20.0, 10.0]", "size_m = [4096.0, 4096.0]")
                    .replace("cell_m = 0.5", "cell_m = 0.25"),
                "vertices",
            ),
        ] {
            let e = err_of(&world, SC);
            assert!(e.contains("w.toml") && e.contains(key), "{key}: {e}");
        }
    }

    #[test]
    fn errors_name_file_and_key() {
        let e = err_of(WORLD, &format!("{SC}bogus = 1\n"));
        assert!(e.contains("s.toml") && e.contains("bogus"), "{e}");
        let e = err_of(WORLD, &SC.replace("duration_s = 10", "duration_s = \"x\""));
        assert!(e.contains("s.toml") && e.contains("duration_s"), "{e}");
        let e = err_of(WORLD, &SC.replace("duration_s = 10", "duration_s = nan"));
        assert!(e.contains("duration_s"), "{e}");
        let e = err_of(WORLD, &SC.replace("x_m = 1", "x_m = 100"));
        assert!(e.contains("outside the world"), "{e}");
        let e = err_of(WORLD, &SC.replace("w.toml", "missing.toml"));
        assert!(e.contains("missing.toml") && e.contains("world"), "{e}");
        let e = err_of(&WORLD.replace("[3.0, 2.0]", "[0.0, 2.0]"), SC);
        assert!(
            e.contains("w.toml") && e.contains("hills[0].semi_axes_m"),
            "{e}"
        );
        let e = err_of(&WORLD.replace("cell_m = 0.5", "cell_m = -1"), SC);
        assert!(e.contains("cell_m"), "{e}");
        let e = err_of(
            &format!("{WORLD}[heightmap]\npath = \"nope.png\"\nheight_range_m = [0.0, 1.0]\n"),
            SC,
        );
        assert!(e.contains("nope.png"), "{e}");
        let e = err_of(WORLD, &format!("{SC}[vision]\nvanishing_families = 3\n"));
        assert!(
            e.contains("s.toml") && e.contains("vision.vanishing_families") && e.contains("1 or 2"),
            "{e}"
        );
        let e = err_of(
            WORLD,
            &format!("{SC}[vision]\nsecond_striation_azimuth_deg = 0.0\n"),
        );
        assert!(
            e.contains("s.toml") && e.contains("needs `vision.striation_azimuth_deg`"),
            "{e}"
        );
        let e = err_of(
            WORLD,
            &format!("{SC}[vision]\nstriation_azimuth_deg = 90.0\nsecond_striation_azimuth_deg = 265.0\n"),
        );
        assert!(
            e.contains("s.toml")
                && e.contains("vision.second_striation_azimuth_deg")
                && e.contains("at least 20 degrees"),
            "{e}"
        );
        let e = err_of(WORLD, &format!("{SC}[vision]\nestimator = \"bands\"\n"));
        assert!(
            e.contains("s.toml") && e.contains("vision.striation_azimuth_deg"),
            "{e}"
        );
        let e = err_of(WORLD, &format!("{SC}[vision]\nmask = \"histogram\"\n"));
        assert!(e.contains("s.toml") && e.contains("mask"), "{e}");
        let e = err_of(WORLD, &format!("{SC}[sensor]\nyaw_noise_std_deg = -1\n"));
        assert!(e.contains("sensor.yaw_noise_std_deg"), "{e}");
        let tr = |body: &str| format!("{WORLD}[[tracks]]\n{body}\n");
        let e = err_of(&tr("points_m = [[1.0, 1.0], [5.0, 5.0]]\nwidth_m = -1"), SC);
        assert!(
            e.contains("w.toml") && e.contains("tracks[0].width_m"),
            "{e}"
        );
        let e = err_of(&tr("points_m = [[1.0, 1.0]]"), SC);
        assert!(
            e.contains("w.toml") && e.contains("tracks[0].points_m"),
            "{e}"
        );
        let e = err_of(&tr("points_m = [[1.0, 1.0], [2.0, 2.0]]\ndarkness = 2"), SC);
        assert!(e.contains("tracks[0].darkness"), "{e}");
        let e = err_of(&tr("points_m = [[1.0, 1.0], [2.0, 2.0]]\nrut = 2"), SC);
        assert!(e.contains("w.toml") && e.contains("rut"), "{e}");
        let e = err_of(WORLD, &format!("{SC}[rover]\nrut_darkness = 1.5\n"));
        assert!(e.contains("rover.rut_darkness"), "{e}");
        let e = err_of(WORLD, &format!("{SC}[rover]\nleaves_tracks = 1\n"));
        assert!(e.contains("leaves_tracks"), "{e}");
        let e = err_of(WORLD, "world = \"w.toml\"\nduration_s = 10\n[start\n");
        assert!(e.contains("s.toml") && e.contains("line"), "{e}");
        // Pairs are exactly two numbers, in worlds and scenarios alike.
        for (world, key) in [
            (
                WORLD.replace("size_m = [20.0, 10.0]", "size_m = [20.0, 10.0, 3.0]"),
                "size_m",
            ),
            (
                WORLD.replace("[3.0, 2.0]", "[3.0, 2.0, 1.0]"),
                "semi_axes_m",
            ),
            (WORLD.replace("[3.0, 2.0]", "[3.0]"), "semi_axes_m"),
            (tr("points_m = [[1.0, 1.0], [5.0, 5.0, 0.0]]"), "points_m"),
        ] {
            let e = err_of(&world, SC);
            assert!(
                e.contains("w.toml") && e.contains(key) && e.contains("2 numbers"),
                "{key}: {e}"
            );
        }
        let e = err_of(
            WORLD,
            &format!("{SC}[drive]\nwaypoints_m = [[1.0, 5.0], [9.0, 5.0, 1.0]]\n"),
        );
        assert!(e.contains("s.toml") && e.contains("waypoints_m"), "{e}");
    }

    fn with_sets(sets: &[&str]) -> Result<Scenario> {
        let d = tmpdir("sets");
        write(&d, "w.toml", WORLD);
        let s = write(&d, "s.toml", SC);
        let ovs: Vec<Override> = sets.iter().map(|t| Override::parse(t).unwrap()).collect();
        load_scenario_with(&s, &ovs)
    }

    #[test]
    fn override_values_parse_as_toml_or_strings() {
        let o = Override::parse("seed=7").unwrap();
        assert_eq!((o.key.as_str(), o.value.as_integer()), ("seed", Some(7)));
        let o = Override::parse("start.heading_deg=-90.5").unwrap();
        assert_eq!(o.value.as_float(), Some(-90.5));
        let o = Override::parse("vision.estimator=truth").unwrap();
        assert_eq!(o.value.as_str(), Some("truth"));
        let o = Override::parse("world=../a/b.toml").unwrap();
        assert_eq!(o.value.as_str(), Some("../a/b.toml"));
        let o = Override::parse("name=\"x y\"").unwrap();
        assert_eq!(o.value.as_str(), Some("x y"));
        assert!(Override::parse("seed").is_err());
        assert!(Override::parse("=3").is_err());
        assert!(Override::parse("vision..estimator=3").is_err());
        // Integers TOML cannot hold are refused as such, not taken as text.
        for big in [
            "9223372036854775808",
            "-9223372036854775809",
            "18446744073709551616",
        ] {
            let e = Override::parse(&format!("seed={big}"))
                .unwrap_err()
                .to_string();
            assert!(e.contains("outside the integers TOML can hold"), "{e}");
        }
        let o = Override::parse("seed=9223372036854775807").unwrap();
        assert_eq!(o.value.as_integer(), Some(i64::MAX));
        assert_eq!(
            Override::parse("name=007").unwrap().value.as_str(),
            Some("007")
        );
    }

    #[test]
    fn overrides_apply_before_deserialisation() {
        let sc = with_sets(&[
            "seed=9",
            "start.heading_deg=-45",
            "sensor.roll_noise_std_deg=0",
            "vision.estimator=perspective",
            "seed=11",
        ])
        .unwrap();
        assert_eq!(sc.seed, 11, "the last override of a key wins");
        assert!((sc.start.heading_rad + 45f64.to_radians()).abs() < 1e-12);
        assert_eq!(sc.sensor.roll_noise_std_deg, 0.0);
        assert_eq!(sc.vision.estimator, Estimator::Perspective);
        assert_eq!(sc.overrides.len(), 5);
        // Bad keys, types and values fail as in a file and name the key.
        for (set, key) in [
            ("bogus=1", "bogus"),
            ("vision.bogus=1", "vision.bogus"),
            ("seed=abc", "seed"),
            ("vision.estimator=nonsense", "vision.estimator"),
            ("start.x_m=1000", "start"),
            ("duration_s=-1", "duration_s"),
            ("seed.inner=1", "seed"),
            ("sensor.roll_noise_std_deg=-1", "sensor.roll_noise_std_deg"),
        ] {
            let e = format!("{:#}", with_sets(&["seed=2", set]).unwrap_err());
            assert!(e.contains(key) && e.contains("s.toml"), "{set}: {e}");
        }
    }

    /// An error in the file itself is the file's, with its line, whatever
    /// overrides come with it; an override is named only when it is the
    /// cause (here: one override mends the file's error, another brings
    /// one of its own).
    #[test]
    fn tables_must_have_named_keys() {
        let d = tmpdir("named_tables");
        let w = write(&d, "w.toml", WORLD);
        // A struct would take these arrays positionally.
        for (file, key) in [
            (
                SC.replace(
                    "[start]\nx_m = 1\ny_m = 5\nheading_deg = 0\n",
                    "start = [1.0, 5.0, 0.0]\n",
                ),
                "`start`",
            ),
            (format!("rover = [3.0]\n{SC}"), "`rover`"),
            (format!("vision = [\"paper\"]\n{SC}"), "`vision`"),
            (format!("drive = 2\n{SC}"), "`drive`"),
        ] {
            let s = write(&d, "s.toml", &file);
            for sets in [&[][..], &["seed=4"]] {
                let ovs: Vec<Override> = sets.iter().map(|t| Override::parse(t).unwrap()).collect();
                let e = format!("{:#}", load_scenario_with(&s, &ovs).unwrap_err());
                assert!(
                    e.contains("s.toml") && e.contains(key) && e.contains("named keys"),
                    "{key} with {sets:?}: {e}"
                );
                assert!(!e.contains("--set"), "{key} with {sets:?}: {e}");
            }
        }
        let s = write(&d, "s.toml", SC);
        let e = format!(
            "{:#}",
            with_sets(&["seed=4", "start=[1.0, 5.0, 0.0]"]).unwrap_err()
        );
        assert!(
            e.contains("--set start=[1.0, 5.0, 0.0]") && e.contains("named keys"),
            "{e}"
        );
        // An inline table with named keys is one.
        let ovs = vec![Override::parse("start={x_m = 2.0, y_m = 5.0, heading_deg = 0.0}").unwrap()];
        assert_eq!(load_scenario_with(&s, &ovs).unwrap().start.x_m, 2.0);
        for (text, key) in [
            (
                "size_m = [20.0, 10.0]\ncell_m = 0.5\nhills = [[[10.0, 5.0], [3.0, 2.0], 1.0, 30.0]]\n",
                "`hills[0]`",
            ),
            ("size_m = [20.0, 10.0]\ncell_m = 0.5\nhills = 3\n", "`hills`"),
            ("size_m = [20.0, 10.0]\ncell_m = 0.5\ntexture = [1.0]\n", "`texture`"),
            ("size_m = [20.0, 10.0]\ncell_m = 0.5\n[[tracks]]\npoints_m = [[1.0, 1.0], [5.0, 1.0]]\n[[hills]]\ncenter_m = [1.0, 1.0]\nsemi_axes_m = [1.0, 1.0]\nheight_m = 1.0\n", ""),
        ] {
            std::fs::write(&w, text).unwrap();
            let r = load_world(&w);
            if key.is_empty() {
                r.unwrap();
            } else {
                let e = format!("{:#}", r.unwrap_err());
                assert!(e.contains("w.toml") && e.contains(key) && e.contains("named keys") || e.contains("array of tables"), "{key}: {e}");
            }
        }
    }

    #[test]
    fn seeds_are_toml_integers() {
        let d = tmpdir("seed_range");
        write(&d, "w.toml", WORLD);
        let s = write(
            &d,
            "s.toml",
            &SC.replace("seed = 3", "seed = 9223372036854775808"),
        );
        for sets in [&[][..], &["duration_s=5"]] {
            let ovs: Vec<Override> = sets.iter().map(|t| Override::parse(t).unwrap()).collect();
            let e = format!("{:#}", load_scenario_with(&s, &ovs).unwrap_err());
            assert!(
                e.contains("s.toml") && e.contains("line 3"),
                "{sets:?}: {e}"
            );
        }
        let s = write(
            &d,
            "s.toml",
            &SC.replace("seed = 3", "seed = 9223372036854775807"),
        );
        assert_eq!(load_scenario(&s).unwrap().seed, i64::MAX as u64);
        let w = write(
            &d,
            "w.toml",
            &format!("texture_seed = 18446744073709551615\n{WORLD}"),
        );
        let e = format!("{:#}", load_world(&w).unwrap_err());
        assert!(e.contains("w.toml") && e.contains("line 1"), "{e}");
    }

    #[test]
    fn a_file_error_is_not_blamed_on_an_override() {
        let d = tmpdir("file_error_sets");
        write(&d, "w.toml", WORLD);
        for (file, key) in [
            (SC.replace("seed = 3", "seed = -1"), "seed"),
            (
                SC.replace("duration_s = 10", "duration_s = \"x\""),
                "duration_s",
            ),
            (format!("{SC}bogus = 2\n"), "bogus"),
        ] {
            let s = write(&d, "s.toml", &file);
            for sets in [
                &["start.heading_deg=10"][..],
                &["vision.estimator=truth", "sensor.roll_noise_std_deg=0"],
            ] {
                let ovs: Vec<Override> = sets.iter().map(|t| Override::parse(t).unwrap()).collect();
                let e = format!("{:#}", load_scenario_with(&s, &ovs).unwrap_err());
                assert!(
                    e.contains("s.toml") && e.contains("line") && e.contains(key),
                    "{key} with {sets:?}: {e}"
                );
                assert!(!e.contains("--set"), "{key} with {sets:?}: {e}");
            }
        }
        let s = write(&d, "s.toml", &SC.replace("seed = 3", "seed = -1"));
        let ovs: Vec<Override> = ["seed=4", "duration_s=abc"]
            .iter()
            .map(|t| Override::parse(t).unwrap())
            .collect();
        let e = format!("{:#}", load_scenario_with(&s, &ovs).unwrap_err());
        assert!(e.contains("--set duration_s=\"abc\""), "{e}");
        let ovs = vec![Override::parse("seed=4").unwrap()];
        assert_eq!(load_scenario_with(&s, &ovs).unwrap().seed, 4);
        // An override that replaces the file's bad value with a bad value of
        // its own is the one to blame; so is one of two bad overrides that
        // follow the one that mends the file.
        for sets in [
            &["seed=\"abc\""][..],
            &["seed=4", "duration_s=abc", "bogus=1"],
        ] {
            let ovs: Vec<Override> = sets.iter().map(|t| Override::parse(t).unwrap()).collect();
            let e = format!("{:#}", load_scenario_with(&s, &ovs).unwrap_err());
            assert!(
                e.contains("--set") && !e.contains("parse error at line"),
                "{sets:?}: {e}"
            );
        }
    }
}
