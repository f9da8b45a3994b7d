//! The typed scenario: what a scenario file holds once it is parsed and
//! checked ([`Scenario`] and its parameter tables, each with `Default`),
//! and the `--set KEY=VALUE` command-line override ([`Override`]).
//!
//! Every key is documented in `scenarios/README.md`; units are in the key
//! names (`_m`, `_s`, `_deg`). Degrees are converted to radians at the edge,
//! by the loader ([`mod@crate::scenario::load`]). Nothing here reads a file.

use std::path::PathBuf;

use anyhow::{bail, Result};
use serde::Deserialize;

/// Camera intrinsics and mount (TOML table `[camera]`; missing keys take the
/// defaults, unknown keys are rejected).
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraParams {
    /// Image width, pixels (default 640).
    pub width_px: u32,
    /// Image height, pixels (default 480).
    pub height_px: u32,
    /// Horizontal field of view, degrees (default 60).
    pub hfov_deg: f64,
    /// Camera height above the ground at the rover origin, along body z, metres (default 1.2).
    pub height_m: f64,
    /// Downward pitch of the optical axis relative to the body, degrees (default 20).
    pub pitch_down_deg: f64,
    /// Camera position ahead of the rover origin along body x, metres (default 0).
    pub forward_offset_m: f64,
    /// Standard deviation of additive Gaussian pixel noise, gray levels (default 0).
    pub pixel_noise_std: f64,
    /// Draw the rover's hood at the bottom of the frame (default false).
    pub hood: bool,
}

impl CameraParams {
    /// Focal length of the square-pixel pinhole, pixels:
    /// `(width / 2) / tan(hfov / 2)`.
    pub fn focal_px(&self) -> f64 {
        0.5 * f64::from(self.width_px) / (0.5 * self.hfov_deg.to_radians()).tan()
    }
}

impl Default for CameraParams {
    fn default() -> Self {
        CameraParams {
            width_px: 640,
            height_px: 480,
            hfov_deg: 60.0,
            height_m: 1.2,
            pitch_down_deg: 20.0,
            forward_offset_m: 0.0,
            pixel_noise_std: 0.0,
            hood: false,
        }
    }
}

/// A fully parsed and validated scenario, with its world.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Scenario name (the `name` key, or the file stem).
    pub name: String,
    /// The scenario file this came from.
    pub path: PathBuf,
    /// The resolved world file path.
    pub world_path: PathBuf,
    /// The world specification (heights not yet built).
    pub world: worlds::WorldSpec,
    /// Simulated run length, seconds.
    pub duration_s: f64,
    /// Master seed; every noise source derives its own stream from it.
    pub seed: u64,
    /// Fixed simulation step, seconds.
    pub dt_s: f64,
    /// Start pose.
    pub start: StartPose,
    /// Rover geometry and limits.
    pub rover: RoverParams,
    /// Camera mount and intrinsics.
    pub camera: CameraParams,
    /// Roll-pitch-yaw sensor noise.
    pub sensor: SensorParams,
    /// Vision settings.
    pub vision: VisionConfig,
    /// Camera/vision/control rate.
    pub control: ControlParams,
    /// Ground-truth settings.
    pub truth: TruthParams,
    /// Optional scripted drive replacing the fuzzy controller.
    pub drive: Option<DriveParams>,
    /// The `--set` overrides applied on top of the file, in order.
    pub overrides: Vec<Override>,
}

/// One `--set KEY=VALUE` override of a scenario key.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// Dotted key path, e.g. `vision.estimator`.
    pub key: String,
    /// The value: `VALUE` parsed as TOML, or the raw text as a string.
    pub value: toml::Value,
}

impl Override {
    /// Parses `KEY=VALUE`. `KEY` is one or more dot-separated bare TOML keys
    /// (letters, digits, `_`, `-`); `VALUE` is a TOML value (`3`, `-90.5`,
    /// `true`, `"text"`, `[1, 2]`) or, when it is not valid TOML, the text
    /// itself as a string (`truth`, `../worlds/flat.toml`).
    pub fn parse(text: &str) -> Result<Override> {
        let Some((key, value)) = text.split_once('=') else {
            bail!("--set {text:?}: expected KEY=VALUE");
        };
        let key = key.trim();
        let bare = |seg: &str| {
            !seg.is_empty()
                && seg
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        };
        if !key.split('.').all(bare) {
            bail!(
                "--set {text:?}: `{key}` is not a dotted key (bare TOML keys joined by '.', e.g. vision.estimator)"
            );
        }
        let value = value.trim();
        let parsed = if value.contains(['\n', '\r']) {
            None
        } else {
            toml::from_str::<toml::Table>(&format!("v = {value}"))
                .ok()
                .filter(|t| t.len() == 1)
                .and_then(|mut t| t.remove("v"))
        };
        let digits = value.strip_prefix(['-', '+']).unwrap_or(value);
        let out_of_range = digits.len() > 18
            && digits.bytes().all(|b| b.is_ascii_digit())
            && value.parse::<i64>().is_err();
        if parsed.is_none() && out_of_range {
            bail!(
                "--set {text:?}: {value} is outside the integers TOML can hold \
                 (-9223372036854775808 to 9223372036854775807)"
            );
        }
        Ok(Override {
            key: key.to_owned(),
            value: parsed.unwrap_or_else(|| toml::Value::String(value.to_owned())),
        })
    }

    /// `KEY=VALUE` with the value in TOML syntax.
    pub fn to_text(&self) -> String {
        format!("{}={}", self.key, self.value)
    }

    /// Writes the value into `table` at the dotted key, creating tables on
    /// the way; fails when the path crosses a key that is not a table.
    pub(super) fn apply(&self, table: &mut toml::Table) -> Result<()> {
        let mut segs: Vec<&str> = self.key.split('.').collect();
        let last = segs.pop().unwrap_or_default();
        let mut t = table;
        let mut path = String::new();
        for seg in segs {
            if !path.is_empty() {
                path.push('.');
            }
            path.push_str(seg);
            let entry = t
                .entry(seg.to_owned())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            t = match entry {
                toml::Value::Table(inner) => inner,
                other => bail!(
                    "--set {}: `{path}` is a {}, not a table",
                    self.to_text(),
                    other.type_str()
                ),
            };
        }
        t.insert(last.to_owned(), self.value.clone());
        Ok(())
    }
}

/// Where and how the rover starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartPose {
    /// East coordinate of the rover origin, metres.
    pub x_m: f64,
    /// North coordinate of the rover origin, metres.
    pub y_m: f64,
    /// Heading, radians counter-clockwise from +x.
    pub heading_rad: f64,
}

/// Rover geometry, speed and limits.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RoverParams {
    /// Forward speed, m/s.
    pub speed_m_s: f64,
    /// Largest yaw rate the rover can turn at, deg/s.
    pub max_yaw_rate_deg_s: f64,
    /// Largest change of yaw rate, deg/s².
    pub yaw_accel_deg_s2: f64,
    /// Distance between front and rear contact points, metres.
    pub wheelbase_m: f64,
    /// Distance between left and right contact points, metres.
    pub track_m: f64,
    /// Roll beyond which the rover tips over, degrees.
    pub tip_roll_deg: f64,
    /// Pitch beyond which the rover tips over, degrees.
    pub tip_pitch_deg: f64,
    /// Whether the rover's wheels leave tracks in the snow that its camera
    /// sees later in the run (two ruts `track_m` apart).
    pub leaves_tracks: bool,
    /// Width of each rut the rover leaves, metres.
    pub rut_width_m: f64,
    /// Albedo reduction inside the rover's ruts, `[0, 1]`.
    pub rut_darkness: f64,
}

impl Default for RoverParams {
    fn default() -> Self {
        Self {
            speed_m_s: 1.0,
            max_yaw_rate_deg_s: 20.0,
            yaw_accel_deg_s2: 40.0,
            wheelbase_m: 1.0,
            track_m: 0.8,
            tip_roll_deg: 30.0,
            tip_pitch_deg: 35.0,
            leaves_tracks: false,
            rut_width_m: 0.25,
            rut_darkness: 0.35,
        }
    }
}

/// Roll-pitch-yaw sensor: Gaussian noise and a constant bias per axis.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorParams {
    /// Standard deviation of the roll noise, degrees.
    pub roll_noise_std_deg: f64,
    /// Standard deviation of the pitch noise, degrees.
    pub pitch_noise_std_deg: f64,
    /// Constant roll bias, degrees.
    pub roll_bias_deg: f64,
    /// Constant pitch bias, degrees.
    pub pitch_bias_deg: f64,
    /// Standard deviation of the heading (yaw) noise, degrees.
    pub yaw_noise_std_deg: f64,
    /// Constant heading bias, degrees.
    pub yaw_bias_deg: f64,
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            roll_noise_std_deg: 0.2,
            pitch_noise_std_deg: 0.2,
            roll_bias_deg: 0.0,
            pitch_bias_deg: 0.0,
            yaw_noise_std_deg: 1.0,
            yaw_bias_deg: 0.0,
        }
    }
}

/// Which slope estimator turns image angles into slopes (`[vision]
/// estimator`). To add one: a variant here, its name in [`Estimator::name`]
/// and [`Estimator::ALL`], and its slope in `closed_loop::estimates::estimate_rows`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Estimator {
    /// The paper: image angle minus measured roll.
    Paper,
    /// Camera geometry: vanishing point of the tilted stripe direction,
    /// bands assumed across the view.
    Perspective,
    /// Camera geometry with bands of a known azimuth
    /// (`vision.striation_azimuth_deg`) and the measured heading.
    Bands,
    /// Camera geometry with the bands' azimuth found in the frame itself:
    /// the vanishing point of the cells' lines on the horizon that the
    /// measured roll and pitch place, or on the horizon of the rover's own
    /// plane, whichever more lines support (never `striation_azimuth_deg`).
    Vanishing,
    /// Privileged perception, the baseline: every cell below
    /// `skip_top_rows` gets the ground-truth slope (as `truth_deg`) of the
    /// terrain seen through the cell centre; no vision runs.
    Truth,
}

impl Estimator {
    /// Every estimator, in the order tables list them.
    pub const ALL: [Estimator; 5] = [
        Estimator::Truth,
        Estimator::Paper,
        Estimator::Perspective,
        Estimator::Bands,
        Estimator::Vanishing,
    ];

    /// The name used in scenario files, `summary.json` and tables.
    pub const fn name(self) -> &'static str {
        match self {
            Estimator::Paper => "paper",
            Estimator::Perspective => "perspective",
            Estimator::Bands => "bands",
            Estimator::Truth => "truth",
            Estimator::Vanishing => "vanishing",
        }
    }
}

/// Which region mask the vision pipeline uses. The scenario default is the
/// paper's: with `auto` trials 4 and 5 miss their targets (see README).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum MaskChoice {
    /// Cue-based terrain mask; in the closed loop with the horizon from the
    /// measured attitude.
    Auto,
    /// The paper's pipeline: histogram-peak mask, line support as
    /// confidence.
    #[default]
    Paper,
}

impl MaskChoice {
    /// The vision crate's mask mode.
    pub fn mode(self) -> vision::MaskMode {
        match self {
            MaskChoice::Auto => vision::MaskMode::Auto,
            MaskChoice::Paper => vision::MaskMode::Paper,
        }
    }
}

/// Vision settings exposed in scenarios.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VisionConfig {
    /// Slope estimator.
    pub estimator: Estimator,
    /// Region mask.
    pub mask: MaskChoice,
    /// Grid rows (the paper: 8).
    pub grid_rows: usize,
    /// Grid columns (the paper: 8).
    pub grid_cols: usize,
    /// Cells below this confidence have no estimate; `None` keeps the
    /// estimator's own default (0.3, tuned on photographs). The simulator's
    /// default is 0.5: in rendered frames the near cells below that are
    /// mostly snow grain (see the accuracy study).
    pub min_confidence: Option<f64>,
    /// Grid rows at the top of the frame that are not estimated at all (the
    /// paper: the uppermost row sees sky and distant ridges, and "in
    /// practice, not calculated at all").
    pub skip_top_rows: usize,
    /// Known world azimuth of the striations, degrees counter-clockwise from
    /// east (e.g. from the prevailing wind that shapes sastrugi). Needed by
    /// the `bands` estimator, which uses it with the measured heading instead
    /// of assuming the bands run across the view; `None` (the default): no
    /// `bands` estimates.
    pub striation_azimuth_deg: Option<f64>,
    /// Known world azimuth of a second band family, degrees counter-clockwise
    /// from east (old sastrugi crossing the new ones; the world's
    /// `texture.second_stripe_direction_deg`). With it the `bands` estimator
    /// reads each line as one of the two families and solves the terrain's
    /// whole gradient from both (`vision::crossed`) where lines of both are
    /// near, instead of assuming the slope ahead; at least 20° from `striation_azimuth_deg` (mod 180°).
    /// `None` (the default): one family.
    pub second_striation_azimuth_deg: Option<f64>,
    /// Band families the `vanishing` estimator looks for in each frame: 1
    /// (the default) or 2. With 2 it fits a second vanishing point on the
    /// lines the first leaves unexplained
    /// (`vision::vanishing::fit_two_band_azimuths_level_or_rover_plane`) and,
    /// when both are found, solves each line's slope from both families as
    /// `bands` does with `second_striation_azimuth_deg`; the fits are not
    /// fused over frames (`vanishing_window_frames` is not used).
    pub vanishing_families: usize,
    /// Frames over which the `vanishing` estimator fuses its fitted band
    /// azimuth, carried between frames by the measured heading (1, the
    /// default, = each frame on its own). Fusion steadies the azimuth but
    /// not the slopes: measured with 5 frames against 1, the error std is
    /// 0.61° against 0.56° on the traverse and 3.30° against 3.24° on the
    /// winding drive, and on the corridor's trials fusion costs trial 4 at
    /// two of six seeds; only on a hillside that fills the view is it a
    /// little better (3.0° against 3.1°).
    pub vanishing_window_frames: usize,
    /// The neighbour test on the slopes of the `perspective`, `bands` and
    /// `vanishing` estimators (`vision::consistency`, the normalised median
    /// test): a cell's estimate is dropped when its distance from the
    /// median of its 8 neighbours' estimates exceeds this many times the
    /// neighbours' own median spread plus `neighbour_noise_deg`, or when no
    /// neighbour has an estimate (default 2; 0 turns the test off). The
    /// `paper` estimator is never tested.
    pub neighbour_threshold: f64,
    /// The neighbour test's noise level `ε`, degrees (default 0.5).
    pub neighbour_noise_deg: f64,
    /// The `bands` and `vanishing` estimators assume the ground ahead
    /// rises along the heading as the ground under the rover does (the
    /// measured pitch) instead of being level along it
    /// (`vision::perspective::perspective_slope_known_stripe_forward_rad`):
    /// a band's image line cannot tell the slope along the view, and a
    /// wrong guess leaks into the lateral slope once the bands are oblique.
    /// Default false: it helps where the rover is on the slope it sees
    /// (down a hill's nose), but on a drive across hills of both signs the
    /// ground ahead often slopes otherwise than the ground under the rover.
    pub forward_slope_from_pitch: bool,
    /// Drop the estimates of cells whose line breaks from its neighbours'
    /// (snow tracks; `vision::tracks`).
    pub track_detector: bool,
    /// The track detector's largest median angle difference between a
    /// cell's line and its neighbours', degrees.
    pub track_deviation_deg: f64,
    /// The track detector's pixel cue: a pixel this fraction darker than
    /// the mean around it is a rut pixel (0 turns the cue off).
    pub track_dark_ratio: f64,
}

impl Default for VisionConfig {
    fn default() -> Self {
        Self {
            estimator: Estimator::Paper,
            mask: MaskChoice::Paper,
            grid_rows: 8,
            grid_cols: 8,
            min_confidence: Some(0.5),
            skip_top_rows: 1,
            striation_azimuth_deg: None,
            second_striation_azimuth_deg: None,
            vanishing_families: 1,
            vanishing_window_frames: 1,
            neighbour_threshold: vision::ConsistencyParams::default().threshold,
            neighbour_noise_deg: vision::ConsistencyParams::default().noise_rad.to_degrees(),
            forward_slope_from_pitch: false,
            track_detector: false,
            track_deviation_deg: vision::TrackParams::default()
                .max_deviation_rad
                .to_degrees(),
            track_dark_ratio: vision::TrackParams::default().dark_ratio,
        }
    }
}

/// Rate of the camera → vision → controller chain.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControlParams {
    /// Frames processed (and commands issued) per simulated second.
    pub rate_hz: f64,
    /// Fuzzy input sets: up to this |slope| an input is fully Flat, degrees.
    pub flat_full_deg: f64,
    /// From this |slope| an input is fully Sloped, degrees.
    pub sloped_full_deg: f64,
    /// Up to this |slope| fully Sloped; Steep starts rising here, degrees.
    pub steep_start_deg: f64,
    /// From this |slope| fully Steep, degrees.
    pub steep_full_deg: f64,
    /// Blind frames (no rule fires: every input a rule needs is missing):
    /// `true` holds the previous command, `false` gives the rule base's
    /// default (0); `None` (the default) keeps the rule base's own
    /// `lock-previous:` (false in `nav/rules/paper.fll`).
    pub lock_previous: Option<bool>,
    /// With `lock_previous`, the longest run of blind frames that holds the
    /// previous command, seconds (converted to frames of the actual frame
    /// period, `rate_hz` rounded to whole `dt_s` steps, rounded down);
    /// after it the command is the default. `None` (the default): no
    /// limit, fuzzylite's semantics.
    pub hold_max_s: Option<f64>,
}

impl Default for ControlParams {
    fn default() -> Self {
        let s = nav::SlopeSetParams::default();
        Self {
            rate_hz: 2.0,
            flat_full_deg: s.flat_full_deg,
            sloped_full_deg: s.sloped_full_deg,
            steep_start_deg: s.steep_start_deg,
            steep_full_deg: s.steep_full_deg,
            lock_previous: None,
            hold_max_s: None,
        }
    }
}

impl ControlParams {
    /// The fuzzy input-set breakpoints.
    pub fn slope_sets(&self) -> nav::SlopeSetParams {
        nav::SlopeSetParams {
            flat_full_deg: self.flat_full_deg,
            sloped_full_deg: self.sloped_full_deg,
            steep_start_deg: self.steep_start_deg,
            steep_full_deg: self.steep_full_deg,
        }
    }
}

/// Ground truth for each estimate (the paper's Sec. VI-B).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TruthParams {
    /// Distance either side of the hit point along the camera's horizontal
    /// right vector at which the terrain elevation is measured, metres.
    pub offset_m: f64,
}

impl Default for TruthParams {
    fn default() -> Self {
        Self { offset_m: 0.5 }
    }
}

/// A scripted drive: waypoints followed by pure pursuit at the rover speed.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveParams {
    /// Waypoints, metres, world frame.
    pub waypoints_m: Vec<[f64; 2]>,
    /// Pure-pursuit look-ahead, metres.
    pub lookahead_m: f64,
}
