//! Ranges that mean something: a parsed scenario that is well-formed but
//! physically meaningless, or too large to run on one machine, is refused
//! here with an error that names the file and the key(s).
//!
//! Input: a [`Scenario`] that [`crate::scenario::load()`] has already parsed and
//! checked for types, finiteness and signs. Output: `Ok(())` or the first
//! limit it breaks. The limits (also listed in `scenarios/README.md`):
//!
//! - at most [`MAX_STEPS`] simulation steps (`duration_s / dt_s`): the run
//!   writes one row per step to disk (tens of GB at that count), so more
//!   is a typo, not an experiment;
//! - `rover.speed_m_s` at most [`MAX_SPEED_M_S`] (a fast snowmobile is
//!   ~30 m/s) and `rover.max_yaw_rate_deg_s` at most [`MAX_YAW_RATE_DEG_S`];
//!   `rover.tip_roll_deg` and `rover.tip_pitch_deg` at most [`MAX_TIP_DEG`]
//!   (beyond, the rover could never tip over); `rover.rut_width_m` and
//!   `rover.track_m` at most [`MAX_RUT_M`] (the limits of a world's
//!   `[[tracks]]`, which the rover's own ruts join); `drive.lookahead_m` at
//!   most [`MAX_LOOKAHEAD_M`];
//! - a camera that can see the ground: on level ground the lowest image row
//!   must look below the horizon (`camera.pitch_down_deg` + half the vertical
//!   field of view > 0) and the camera must not look past straight down;
//! - noise smaller than the signal it disturbs: `camera.pixel_noise_std`
//!   at most 255 gray levels, attitude noise at most 90°;
//! - `camera.height_m` at most [`MAX_CAMERA_HEIGHT_M`], the size of
//!   `camera.forward_offset_m` at most [`MAX_CAMERA_OFFSET_M`]; roll and pitch
//!   biases at most [`MAX_TILT_BIAS_DEG`] in size, the yaw bias at most
//!   [`MAX_YAW_BIAS_DEG`]; `start.heading_deg` at most
//!   [`MAX_START_HEADING_DEG`] in size, the bands' azimuths at most
//!   [`MAX_AZIMUTH_DEG`];
//! - estimation cells of at least [`MIN_CELL_PX`] pixels each way
//!   (`vision.grid_rows`, `vision.grid_cols` against the frame size), and
//!   `vision.min_confidence` at most 1.
//!
//! Does not: read files, or judge whether a scenario is a good experiment.

use anyhow::{bail, Result};

use crate::scenario::Scenario;

/// Largest number of simulation steps a run may have.
pub const MAX_STEPS: f64 = 1e8;
/// Largest rover speed, m/s.
pub const MAX_SPEED_M_S: f64 = 50.0;
/// Largest yaw rate limit, deg/s.
pub const MAX_YAW_RATE_DEG_S: f64 = 720.0;
/// Largest tip-over roll or pitch, degrees.
pub const MAX_TIP_DEG: f64 = 90.0;
/// Largest rut width and wheel track of the rover, metres.
pub const MAX_RUT_M: f64 = 100.0;
/// Largest ground-truth offset (`truth.offset_m`), metres: the terrain
/// slope across a wider span is no longer the slope at the hit point, and
/// its two sample points leave small worlds.
pub const MAX_TRUTH_OFFSET_M: f64 = 10.0;
/// Largest look-ahead of the scripted drive, metres.
pub const MAX_LOOKAHEAD_M: f64 = 100.0;
/// Largest camera mount height, metres.
pub const MAX_CAMERA_HEIGHT_M: f64 = 100.0;
/// Largest pixel noise standard deviation, gray levels.
pub const MAX_PIXEL_NOISE_STD: f64 = 255.0;
/// Largest attitude-sensor noise standard deviation, degrees.
pub const MAX_ATTITUDE_NOISE_STD_DEG: f64 = 90.0;
/// Largest roll or pitch sensor bias, either way, degrees.
pub const MAX_TILT_BIAS_DEG: f64 = 90.0;
/// Largest heading sensor bias, either way, degrees.
pub const MAX_YAW_BIAS_DEG: f64 = 180.0;
/// Largest camera offset ahead of or behind the rover origin, metres.
pub const MAX_CAMERA_OFFSET_M: f64 = 100.0;
/// Largest start heading, either way, degrees (larger is a typo).
pub const MAX_START_HEADING_DEG: f64 = 1e6;
/// Largest size of `vision.striation_azimuth_deg` and
/// `vision.second_striation_azimuth_deg`, degrees (beyond it a typo, and the
/// angle's fraction of a turn is lost to rounding).
pub const MAX_AZIMUTH_DEG: f64 = 1e6;
/// Smallest estimation cell, pixels along either side (the same as for
/// photographs).
pub const MIN_CELL_PX: usize = vision::grid::MIN_CELL_PX;

/// Checks the limits above; errors name `file` and the key(s).
pub fn check(sc: &Scenario) -> Result<()> {
    let f = sc.path.display();
    let show = |v: f64| super::Shown(v).to_string();
    let steps = sc.duration_s / sc.dt_s;
    if steps > MAX_STEPS {
        let count = if steps.is_finite() {
            format!("{steps:.3e} steps")
        } else {
            "more steps than a number can hold".to_owned()
        };
        bail!(
            "{f}: `duration_s` ({}) / `dt_s` ({}) is {count}; at most {MAX_STEPS:.0e} are allowed",
            show(sc.duration_s),
            show(sc.dt_s)
        );
    }
    let c = &sc.camera;
    let half_vfov_deg = (0.5 * f64::from(c.height_px) / c.focal_px())
        .atan()
        .to_degrees();
    if c.pitch_down_deg + half_vfov_deg <= 0.0 {
        bail!(
            "{f}: `camera.pitch_down_deg` ({}) with a vertical field of view of {:.1} deg: the camera sees no ground (every row looks above the horizon)",
            c.pitch_down_deg,
            2.0 * half_vfov_deg
        );
    }
    if c.pitch_down_deg > 90.0 {
        bail!(
            "{f}: `camera.pitch_down_deg` ({}) looks past straight down (at most 90)",
            c.pitch_down_deg
        );
    }
    // Upper bounds: key, value, largest allowed, what passing it means.
    let s = &sc.sensor;
    let noise = "the noise would swamp any attitude";
    let never_tips = "deg: the rover could never tip over";
    let lookahead_m = sc.drive.as_ref().map_or(0.0, |d| d.lookahead_m);
    let bounds: [(&str, f64, f64, &str); 12] = [
        ("rover.speed_m_s", sc.rover.speed_m_s, MAX_SPEED_M_S, "m/s"),
        (
            "rover.tip_roll_deg",
            sc.rover.tip_roll_deg,
            MAX_TIP_DEG,
            never_tips,
        ),
        (
            "rover.tip_pitch_deg",
            sc.rover.tip_pitch_deg,
            MAX_TIP_DEG,
            never_tips,
        ),
        ("rover.rut_width_m", sc.rover.rut_width_m, MAX_RUT_M, "m"),
        ("rover.track_m", sc.rover.track_m, MAX_RUT_M, "m"),
        (
            "drive.lookahead_m",
            lookahead_m,
            MAX_LOOKAHEAD_M,
            "m: pure pursuit aims this far ahead",
        ),
        (
            "rover.max_yaw_rate_deg_s",
            sc.rover.max_yaw_rate_deg_s,
            MAX_YAW_RATE_DEG_S,
            "deg/s",
        ),
        ("camera.height_m", c.height_m, MAX_CAMERA_HEIGHT_M, "m"),
        (
            "camera.pixel_noise_std",
            c.pixel_noise_std,
            MAX_PIXEL_NOISE_STD,
            "gray levels: larger than the whole gray range",
        ),
        (
            "sensor.roll_noise_std_deg",
            s.roll_noise_std_deg,
            MAX_ATTITUDE_NOISE_STD_DEG,
            noise,
        ),
        (
            "sensor.pitch_noise_std_deg",
            s.pitch_noise_std_deg,
            MAX_ATTITUDE_NOISE_STD_DEG,
            noise,
        ),
        (
            "sensor.yaw_noise_std_deg",
            s.yaw_noise_std_deg,
            MAX_ATTITUDE_NOISE_STD_DEG,
            noise,
        ),
    ];
    for (key, v, max, what) in bounds {
        if v > max {
            bail!("{f}: `{key}` ({}) is above {max} ({what})", show(v));
        }
    }
    // Signed offsets, bounded in size.
    let not_azimuth = "degrees: a typo, not an azimuth";
    let signed: [(&str, f64, f64, &str); 7] = [
        (
            "start.heading_deg",
            // Back from radians: rounded to a micro-degree, so the message
            // shows the number that was written (not 1000001.0000000001).
            (sc.start.heading_rad.to_degrees() * 1e6).round() / 1e6,
            MAX_START_HEADING_DEG,
            "degrees: a typo, not a heading",
        ),
        (
            "sensor.roll_bias_deg",
            s.roll_bias_deg,
            MAX_TILT_BIAS_DEG,
            "a bias past a right angle",
        ),
        (
            "sensor.pitch_bias_deg",
            s.pitch_bias_deg,
            MAX_TILT_BIAS_DEG,
            "a bias past a right angle",
        ),
        (
            "sensor.yaw_bias_deg",
            s.yaw_bias_deg,
            MAX_YAW_BIAS_DEG,
            "a bias past a half turn",
        ),
        (
            "camera.forward_offset_m",
            c.forward_offset_m,
            MAX_CAMERA_OFFSET_M,
            "m from the rover",
        ),
        (
            "vision.striation_azimuth_deg",
            sc.vision.striation_azimuth_deg.unwrap_or(0.0),
            MAX_AZIMUTH_DEG,
            not_azimuth,
        ),
        (
            "vision.second_striation_azimuth_deg",
            sc.vision.second_striation_azimuth_deg.unwrap_or(0.0),
            MAX_AZIMUTH_DEG,
            not_azimuth,
        ),
    ];
    for (key, v, max, what) in signed {
        if v.abs() > max {
            bail!(
                "{f}: `{key}` ({}) is larger than {max} in size ({what})",
                show(v)
            );
        }
    }
    let v = &sc.vision;
    let (cell_w_px, cell_h_px) = (
        c.width_px as usize / v.grid_cols.max(1),
        c.height_px as usize / v.grid_rows.max(1),
    );
    if cell_w_px < MIN_CELL_PX || cell_h_px < MIN_CELL_PX {
        bail!(
            "{f}: `vision.grid_rows` x `vision.grid_cols` ({}x{}) on a {}x{} frame gives cells of {cell_w_px}x{cell_h_px} px; a cell needs at least {MIN_CELL_PX} px each way",
            v.grid_rows,
            v.grid_cols,
            c.width_px,
            c.height_px
        );
    }
    if let Some(mc) = v.min_confidence.filter(|&mc| mc > 1.0) {
        bail!("{f}: `vision.min_confidence` ({mc}) is above 1, the largest confidence: no cell could pass");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    const WORLD: &str = "size_m = [20.0, 10.0]\ncell_m = 0.5\n";
    /// Loads a scenario made of `top` (top-level keys, replacing the
    /// default `duration_s = 10` when it sets one) and `tables`.
    fn load(top: &str, tables: &str, tag: &str) -> anyhow::Result<crate::scenario::Scenario> {
        let d: PathBuf =
            std::env::temp_dir().join(format!("sim-limits-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("w.toml"), WORLD).unwrap();
        let duration = if top.contains("duration_s") {
            ""
        } else {
            "duration_s = 10\n"
        };
        let s = d.join("s.toml");
        let text = format!(
            "world = \"w.toml\"\nseed = 3\n{duration}{top}[start]\nx_m = 1\ny_m = 5\nheading_deg = 0\n{tables}"
        );
        std::fs::write(&s, text).unwrap();
        crate::scenario::load_scenario(&s)
    }

    #[test]
    fn meaningless_scenarios_are_refused_with_their_keys() {
        assert!(load("", "", "ok").is_ok());
        for (tag, extra, keys) in [
            ("steps", "duration_s = 1e12\n", &["duration_s", "dt_s"][..]),
            ("dt", "dt_s = 1e-9\n", &["duration_s", "dt_s"][..]),
            (
                "speed",
                "[rover]\nspeed_m_s = 1e30\n",
                &["rover.speed_m_s"][..],
            ),
            (
                "yaw",
                "[rover]\nmax_yaw_rate_deg_s = 1e5\n",
                &["rover.max_yaw_rate_deg_s"][..],
            ),
            (
                "sky",
                "[camera]\npitch_down_deg = -40\n",
                &["camera.pitch_down_deg", "no ground"][..],
            ),
            (
                "down",
                "[camera]\npitch_down_deg = 120\n",
                &["camera.pitch_down_deg"][..],
            ),
            (
                "high",
                "[camera]\nheight_m = 1e4\n",
                &["camera.height_m"][..],
            ),
            (
                "pixels",
                "[camera]\npixel_noise_std = 1000\n",
                &["camera.pixel_noise_std"][..],
            ),
            (
                "roll",
                "[sensor]\nroll_noise_std_deg = 400\n",
                &["sensor.roll_noise_std_deg"][..],
            ),
            (
                "bias",
                "[sensor]\nroll_bias_deg = -1e300\n",
                &["sensor.roll_bias_deg"][..],
            ),
            (
                "yawbias",
                "[sensor]\nyaw_bias_deg = 200\n",
                &["sensor.yaw_bias_deg"][..],
            ),
            (
                "offset",
                "[camera]\nforward_offset_m = 1e6\n",
                &["camera.forward_offset_m"][..],
            ),
            (
                "azimuth",
                "[vision]\nstriation_azimuth_deg = 1e300\n",
                &["vision.striation_azimuth_deg", "not an azimuth"][..],
            ),
            (
                "azimuth2",
                "[vision]\nstriation_azimuth_deg = 90\nsecond_striation_azimuth_deg = -2e6\n",
                &["vision.second_striation_azimuth_deg"][..],
            ),
            (
                "grid",
                "[vision]\ngrid_rows = 1000\ngrid_cols = 8\n",
                &["vision.grid_rows", "8 px"][..],
            ),
            (
                "conf",
                "[vision]\nmin_confidence = 2\n",
                &["vision.min_confidence"][..],
            ),
        ] {
            let (top, tables) = if extra.starts_with('[') {
                ("", extra)
            } else {
                (extra, "")
            };
            let e = format!("{:#}", load(top, tables, tag).expect_err(tag));
            assert!(e.contains("s.toml"), "{tag}: {e}");
            for k in keys {
                assert!(e.contains(k), "{tag}: `{k}` not in: {e}");
            }
        }
    }
}
