//! The `sim` command line as outside programs use it (the interfaces in README.md): bad
//! input gives a clear error naming the file and key and a non-zero exit,
//! never a panic and never a `summary.json`; `sim vision --json` and
//! `sim fuzzy` print the documented JSON.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sim"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("run sim")
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sim-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const WORLD: &str = "size_m = [30.0, 20.0]\ncell_m = 0.25\n[[hills]]\ncenter_m = [15.0, 14.0]\nsemi_axes_m = [4.0, 3.0]\nheight_m = 1.0\nrotation_deg = 0.0\n";
const SCENARIO: &str =
    "world = \"w.toml\"\nduration_s = 2\nseed = 1\n[start]\nx_m = 3\ny_m = 10\nheading_deg = 0\n";

/// A fresh folder holding the small world (`w.toml`) and the scenario
/// (`s.toml`) of [`WORLD`] and [`SCENARIO`].
fn scenario_dir(tag: &str) -> PathBuf {
    let d = tmp(tag);
    std::fs::write(d.join("w.toml"), WORLD).unwrap();
    std::fs::write(d.join("s.toml"), SCENARIO).unwrap();
    d
}

/// Writes a 121 × 81 16-bit heightmap (a ramp along x) to `path`: the
/// vertex grid of [`WORLD`]'s 30 m × 20 m in 0.25 m cells.
fn save_ramp_heightmap(path: &Path) {
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(121, 81, |x, _| {
        image::Luma([(x * 100) as u16])
    })
    .save(path)
    .unwrap();
}

/// Renders trial 1's start frame into `path` (RGB for `.jpg`), as a user
/// makes a test image; panics if `sim render` fails.
fn render_frame(path: &Path) {
    let mut args = vec![
        "render",
        "scenarios/trial1.toml",
        "-o",
        path.to_str().unwrap(),
    ];
    if path.extension().is_some_and(|e| e == "jpg") {
        args.push("--rgb");
    }
    let o = sim(&args);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Runs a scenario made of `world` and `scenario` texts; returns the output
/// and the run directory.
fn run_texts(tag: &str, world: &str, scenario: &str) -> (Output, PathBuf) {
    let d = tmp(tag);
    std::fs::write(d.join("w.toml"), world).unwrap();
    std::fs::write(d.join("s.toml"), scenario).unwrap();
    let out = d.join("out");
    let o = sim(&[
        "run",
        d.join("s.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-rrd",
    ]);
    (o, out)
}

/// A refused command: a non-zero exit that is not a panic, an error that
/// mentions every one of `must_mention`, and no `summary.json` in `out`.
fn assert_refused(tag: &str, o: &Output, out: &Path, must_mention: &[&str]) {
    let e = stderr(o);
    assert!(!o.status.success(), "{tag}: succeeded");
    assert_ne!(o.status.code(), Some(101), "{tag}: panicked: {e}");
    assert!(!e.contains("panicked"), "{tag}: panicked: {e}");
    for m in must_mention {
        assert!(e.contains(m), "{tag}: error does not mention {m:?}: {e}");
    }
    assert!(
        !out.join("summary.json").exists(),
        "{tag}: left a summary.json"
    );
}

fn assert_bad(tag: &str, world: &str, scenario: &str, must_mention: &[&str]) {
    let (o, out) = run_texts(tag, world, scenario);
    assert_refused(tag, &o, &out, must_mention);
}

#[test]
fn good_run_writes_every_output() {
    let (o, out) = run_texts("good", WORLD, SCENARIO);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["path.csv", "estimates.csv", "summary.json", "map.png"] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for k in [
        "scenario",
        "outcome",
        "sim_time_s",
        "distance_m",
        "max_abs_roll_deg",
        "time_on_level_frac",
        "accuracy",
    ] {
        assert!(s.get(k).is_some(), "summary lacks {k}");
    }
    for k in [
        "n",
        "correlation",
        "fit_slope",
        "error_mean_deg",
        "error_std_deg",
    ] {
        assert!(s["accuracy"].get(k).is_some(), "accuracy lacks {k}");
    }
    let path = std::fs::read_to_string(out.join("path.csv")).unwrap();
    assert!(path.starts_with("t_s,x_m,y_m,z_m,heading_deg,roll_deg,pitch_deg,yaw_rate_cmd_deg_s"));
    let est = std::fs::read_to_string(out.join("estimates.csv")).unwrap();
    assert!(est
        .starts_with("t_s,frame,row,col,u_px,v_px,image_angle_deg,slope_deg,truth_deg,confidence"));
}

/// A rover that drives off the world ends at its last pose on it: the
/// last `path.csv` row is that pose at its own time (no row one step later
/// repeating it), and `summary.json` agrees with the rows on time and
/// distance.
#[test]
fn a_run_that_leaves_the_world_ends_at_its_last_row() {
    let scenario = SCENARIO
        .replace("duration_s = 2", "duration_s = 20")
        .replace("x_m = 3", "x_m = 27");
    let (o, out) = run_texts("leaves", WORLD, &scenario);
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["outcome"], "left_world", "{s}");
    let path = std::fs::read_to_string(out.join("path.csv")).unwrap();
    let rows: Vec<Vec<f64>> = path
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(rows.len() >= 3, "{} rows", rows.len());
    let (a, b) = (&rows[rows.len() - 2], &rows[rows.len() - 1]);
    assert!(
        (b[1], b[2]) != (a[1], a[2]),
        "the last row repeats the pose of the one before: {a:?} then {b:?}"
    );
    assert_eq!(s["sim_time_s"].as_f64(), Some(b[0]), "{s}");
    let driven: f64 = rows
        .windows(2)
        .map(|w| (w[1][1] - w[0][1]).hypot(w[1][2] - w[0][2]))
        .sum();
    let distance = s["distance_m"].as_f64().unwrap();
    assert!(
        (distance - driven).abs() <= 0.02 * driven.max(0.1),
        "summary distance {distance} m against {driven} m along the rows"
    );
    // At 1 m/s, 3 m from the east edge, the run ends after about 2.5 s.
    assert!(b[0] < 5.0, "ended at {} s", b[0]);
}

#[test]
fn bad_inputs_name_file_and_key() {
    assert_bad(
        "unknown_key",
        WORLD,
        &format!("{SCENARIO}speed = 3\n"),
        &["s.toml", "speed"],
    );
    assert_bad(
        "wrong_type",
        WORLD,
        &SCENARIO.replace("duration_s = 2", "duration_s = \"long\""),
        &["s.toml", "duration_s"],
    );
    assert_bad(
        "missing_key",
        WORLD,
        &SCENARIO.replace("seed = 1\n", ""),
        &["s.toml", "seed"],
    );
    assert_bad(
        "missing_world",
        WORLD,
        &SCENARIO.replace("w.toml", "nope.toml"),
        &["nope.toml"],
    );
    assert_bad(
        "nan",
        WORLD,
        &SCENARIO.replace("x_m = 3", "x_m = nan"),
        &["s.toml", "x_m"],
    );
    assert_bad(
        "inf",
        WORLD,
        &SCENARIO.replace("duration_s = 2", "duration_s = inf"),
        &["duration_s"],
    );
    assert_bad(
        "off_world",
        WORLD,
        &SCENARIO.replace("x_m = 3", "x_m = 300"),
        &["s.toml", "start"],
    );
    assert_bad(
        "syntax",
        WORLD,
        "world = \"w.toml\"\nduration_s = = 2\n",
        &["s.toml", "line"],
    );
    assert_bad(
        "zero_size",
        &WORLD.replace("[30.0, 20.0]", "[0.0, 20.0]"),
        SCENARIO,
        &["w.toml", "size_m"],
    );
    assert_bad(
        "neg_cell",
        &WORLD.replace("cell_m = 0.25", "cell_m = -0.25"),
        SCENARIO,
        &["w.toml", "cell_m"],
    );
    assert_bad(
        "zero_axis",
        &WORLD.replace("[4.0, 3.0]", "[4.0, 0.0]"),
        SCENARIO,
        &["w.toml", "semi_axes_m"],
    );
    assert_bad(
        "world_unknown",
        &format!("{WORLD}colour = 1\n"),
        SCENARIO,
        &["w.toml", "colour"],
    );
    assert_bad(
        "missing_heightmap",
        &format!("{WORLD}[heightmap]\npath = \"h.png\"\nheight_range_m = [0.0, 2.0]\n"),
        SCENARIO,
        &["w.toml", "h.png"],
    );
}

#[test]
fn heightmap_must_be_16_bit_and_match_size() {
    let d = tmp("hm");
    // 8-bit image: rejected.
    image::GrayImage::new(121, 81)
        .save(d.join("h8.png"))
        .unwrap();
    // 16-bit of the wrong size: rejected. Of the right size: accepted.
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(10, 10)
        .save(d.join("h16_small.png"))
        .unwrap();
    save_ramp_heightmap(&d.join("h16.png"));
    for (name, ok) in [
        ("h8.png", false),
        ("h16_small.png", false),
        ("h16.png", true),
    ] {
        let world = format!(
            "{WORLD}[heightmap]\npath = \"{}\"\nheight_range_m = [0.0, 2.0]\n",
            d.join(name).display()
        );
        let (o, _) = run_texts(&format!("hm_{name}"), &world, SCENARIO);
        assert_eq!(o.status.success(), ok, "{name}: {}", stderr(&o));
        if !ok {
            assert!(stderr(&o).contains(name), "{name}: {}", stderr(&o));
        }
    }
}

#[test]
fn vision_json_and_bad_files() {
    let d = tmp("vision");
    let frame = d.join("frame.png");
    render_frame(&frame);
    std::fs::write(d.join("empty.png"), b"").unwrap();
    std::fs::write(d.join("text.jpg"), b"not an image").unwrap();
    let o = sim(&[
        "vision",
        "--json",
        d.join("empty.png").to_str().unwrap(),
        frame.to_str().unwrap(),
        d.join("text.jpg").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("empty.png") && e.contains("text.jpg"), "{e}");
    let out = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 1, "one JSON line for the one good image");
    let v: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
    assert_eq!(v["width"], 640);
    assert_eq!(v["height"], 480);
    assert_eq!(v["mask_thresholds"].as_array().unwrap().len(), 2);
    let cells = v["cells"].as_array().unwrap();
    assert!(
        cells.len() > 20,
        "only {} cells estimated on a rendered frame",
        cells.len()
    );
    for c in cells {
        for k in ["row", "col", "angle_deg", "confidence", "u_px", "v_px"] {
            assert!(c.get(k).is_some(), "cell lacks {k}");
        }
        let a = c["angle_deg"].as_f64().unwrap();
        assert!(a > -90.0 && a <= 90.0);
    }
}

#[test]
fn vision_bad_images_are_named_and_the_rest_still_run() {
    let d = tmp("vision-bad");
    let frame = d.join("frame.jpg");
    render_frame(&frame);
    let bytes = std::fs::read(&frame).unwrap();
    // Cut at 60 %: the decoder alone would fill the rest with grey.
    std::fs::write(d.join("cut.jpg"), &bytes[..bytes.len() * 6 / 10]).unwrap();
    let mut corrupt = bytes.clone();
    for b in corrupt.iter_mut().skip(200).step_by(7) {
        *b = 0xFF;
    }
    std::fs::write(d.join("corrupt.jpg"), &corrupt).unwrap();
    image::GrayImage::from_pixel(640, 480, image::Luma([180]))
        .save(d.join("blank.png"))
        .unwrap();
    image::GrayImage::from_fn(40, 30, |x, y| image::Luma([((x * 9 + y * 5) % 256) as u8]))
        .save(d.join("tiny.png"))
        .unwrap();
    let png = d.join("frame.png");
    render_frame(&png);
    let pbytes = std::fs::read(&png).unwrap();
    std::fs::write(d.join("cut.png"), &pbytes[..pbytes.len() / 2]).unwrap();
    let names = ["cut.jpg", "corrupt.jpg", "blank.png", "tiny.png", "cut.png"];
    let mut args = vec!["vision".to_string(), "--json".to_string()];
    args.push(frame.to_str().unwrap().to_string());
    args.extend(
        names
            .iter()
            .map(|n| d.join(n).to_str().unwrap().to_string()),
    );
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = sim(&args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(e.contains("cut.jpg") && e.contains("truncated"), "{e}");
    assert!(e.contains("blank.png") && e.contains("blank"), "{e}");
    assert!(e.contains("tiny.png") && e.contains("smaller than"), "{e}");
    assert!(e.contains("cut.png"), "{e}");
    // An image reduced below the grid by --max-pixels: the message says so,
    // with the image's own size, rather than calling the image too small.
    let reduced = sim(&["vision", "--max-pixels", "4096", png.to_str().unwrap()]);
    let re = stderr(&reduced);
    assert_eq!(reduced.status.code(), Some(1), "{re}");
    assert!(
        re.contains("640x480 image, reduced") && re.contains("raise --max-pixels"),
        "{re}"
    );
    // The good frame is still estimated; the corrupt JPEG is either refused
    // by name or decoded into a frame of its own, never a panic.
    let out = String::from_utf8(o.stdout).unwrap();
    let good: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(good
        .iter()
        .any(|v| v["image"].as_str().unwrap().ends_with("frame.jpg")));
    let corrupt_decoded = good
        .iter()
        .any(|v| v["image"].as_str().unwrap().ends_with("corrupt.jpg"));
    assert!(corrupt_decoded || e.contains("corrupt.jpg"), "{e}");
    assert_eq!(good.len(), 1 + usize::from(corrupt_decoded));
    for v in &good {
        let f = v["mask_fraction"].as_f64().expect("mask_fraction");
        assert!((0.0..=1.0).contains(&f), "{v}");
    }
    let failed = e.lines().filter(|l| l.starts_with("error:")).count();
    assert!(failed >= 4, "{failed} errors: {e}");
}

#[test]
fn vision_options_and_overlay_into_a_new_folder() {
    let d = tmp("vision-opts");
    let frame = d.join("frame.png");
    render_frame(&frame);
    let f = frame.to_str().unwrap();
    let json = |args: &[&str]| -> serde_json::Value {
        let mut a = vec!["vision", "--json", f];
        a.extend_from_slice(args);
        let o = sim(&a);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let auto = json(&[]);
    let paper = json(&["--mask", "paper"]);
    let strict = json(&["--min-confidence", "0.9"]);
    let coarse = json(&["--grid", "4x6"]);
    let n = |v: &serde_json::Value| v["cells"].as_array().unwrap().len();
    assert!(
        n(&auto) > 10 && n(&paper) > 10,
        "{} {}",
        n(&auto),
        n(&paper)
    );
    assert!(n(&strict) < n(&auto));
    for c in strict["cells"].as_array().unwrap() {
        assert!(c["confidence"].as_f64().unwrap() >= 0.9);
    }
    assert!(coarse["cells"]
        .as_array()
        .unwrap()
        .iter()
        .all(|c| c["row"].as_u64().unwrap() < 4 && c["col"].as_u64().unwrap() < 6));
    // The paper's mask keeps a histogram peak, the auto mask less than the
    // whole frame (the sky is smooth).
    assert!(auto["mask_fraction"].as_f64().unwrap() < 0.95, "{auto}");
    for bad in [
        vec!["--grid", "8"],
        vec!["--grid", "0x8"],
        vec!["--min-confidence", "2"],
        vec!["--mask", "histogram"],
    ] {
        let mut a = vec!["vision", f];
        a.extend_from_slice(&bad);
        let o = sim(&a);
        assert!(!o.status.success(), "{bad:?} accepted");
        assert!(
            stderr(&o).contains(bad[0]) || stderr(&o).contains(bad[1]),
            "{bad:?}: {}",
            stderr(&o)
        );
    }
    // --overlay and --stages create missing folders.
    let ov = d.join("new/deeper/overlay.png");
    let st = d.join("stages_new");
    let o = sim(&[
        "vision",
        f,
        "--overlay",
        ov.to_str().unwrap(),
        "--stages",
        st.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(ov.is_file());
    for p in [
        "2_mask.png",
        "2a_cue_brightness_colour.png",
        "2b_cue_texture.png",
        "2d_cue_connected.png",
        "5_overlay.png",
    ] {
        assert!(st.join(p).is_file(), "{p} missing");
    }
}

#[test]
fn fuzzy_inputs_and_export() {
    let o = sim(&["fuzzy", "--inputs", "0,0,0,0,0,0,0,0,0,0,0,0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["output"].as_f64().unwrap().abs() < 1e-9, "{v}");
    assert!(v["fired"].is_array());
    let right = sim(&["fuzzy", "--inputs", "0,0,10,15,0,0,10,15,0,0,10,15"]);
    let left = sim(&["fuzzy", "--inputs", "-15,-10,0,0,-15,-10,0,0,-15,-10,0,0"]);
    let r: serde_json::Value = serde_json::from_slice(&right.stdout).unwrap();
    let l: serde_json::Value = serde_json::from_slice(&left.stdout).unwrap();
    assert!(
        r["output"].as_f64().unwrap() > 0.5,
        "hill on the right must turn left: {r}"
    );
    assert_eq!(
        r["output"].as_f64().unwrap(),
        -l["output"].as_f64().unwrap()
    );
    let bad = sim(&["fuzzy", "--inputs", "1,2,3"]);
    assert!(!bad.status.success());
    assert!(stderr(&bad).contains("12"));
    // `nan` of either sign, and an empty field, are one and the same
    // missing input.
    let outs: Vec<Vec<u8>> = ["nan", "-nan", "NaN", ""]
        .iter()
        .map(|m| {
            let o = sim(&[
                "fuzzy",
                "--inputs",
                &format!("{m},0,10,15,0,0,10,15,0,0,10,15"),
            ]);
            assert!(o.status.success(), "{m:?}: {}", stderr(&o));
            o.stdout
        })
        .collect();
    assert!(
        outs.windows(2).all(|w| w[0] == w[1]),
        "missing inputs differ"
    );
    let fll = sim(&["fuzzy", "--export", "fll"]);
    assert!(fll.status.success());
    let text = String::from_utf8(fll.stdout).unwrap();
    assert!(text.contains("Engine:") && text.contains("RuleBlock:"));
    assert!(text.matches("rule:").count() >= 14);
    // clap refuses what the two uses cannot mean, naming the arguments.
    for (args, names) in [
        (
            vec![
                "fuzzy",
                "--inputs",
                "0,0,0,0,0,0,0,0,0,0,0,0",
                "--export",
                "fll",
            ],
            ["--inputs", "--export"],
        ),
        (vec!["fuzzy", "--export", "xml"], ["--export", "xml"]),
        (vec!["fuzzy"], ["--inputs", "--export"]),
        (vec!["bench", "--reps", "0"], ["--reps", "0"]),
    ] {
        let o = sim(&args);
        assert!(!o.status.success(), "{args:?} accepted");
        let e = stderr(&o);
        assert!(names.iter().all(|n| e.contains(n)), "{args:?}: {e}");
    }
}

/// `sim run --set`: overrides reach the run and are listed in summary.json;
/// a bad key, value or estimator name exits non-zero, names the key and
/// leaves no summary.json.
#[test]
fn run_set_overrides() {
    let d = tmp("set");
    std::fs::write(d.join("w.toml"), WORLD).unwrap();
    std::fs::write(d.join("s.toml"), SCENARIO).unwrap();
    let run = |tag: &str, sets: &[&str]| {
        let out = d.join(tag);
        let mut args = vec![
            "run".to_owned(),
            d.join("s.toml").display().to_string(),
            "--out".to_owned(),
            out.display().to_string(),
            "--no-rrd".to_owned(),
        ];
        for s in sets {
            args.push("--set".to_owned());
            args.push((*s).to_owned());
        }
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        (sim(&a), out)
    };
    let (o, out) = run(
        "good",
        &[
            "seed=5",
            "start.heading_deg=-30",
            "vision.estimator=perspective",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["seed"], 5);
    assert_eq!(s["estimator"], "perspective");
    let ov = s["overrides"].as_array().unwrap();
    assert_eq!(ov.len(), 3);
    assert_eq!(ov[1]["key"], "start.heading_deg");
    assert_eq!(ov[1]["value"], -30);
    let path = std::fs::read_to_string(out.join("path.csv")).unwrap();
    let h0: f64 = path
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(4)
        .unwrap()
        .parse()
        .unwrap();
    assert!((h0 + 30.0).abs() < 1e-9, "start heading {h0}");
    for (tag, set, key) in [
        ("unknown", "vision.bogus=1", "vision.bogus"),
        ("unknown_top", "speed=3", "speed"),
        ("type", "seed=\"x\"", "seed"),
        ("estimator", "vision.estimator=nonsense", "vision.estimator"),
        (
            "negative",
            "sensor.roll_noise_std_deg=-1",
            "sensor.roll_noise_std_deg",
        ),
        ("not_table", "seed.x=1", "seed"),
        ("no_equals", "seed", "seed"),
        (
            "hold_negative",
            "control.hold_max_s=-1",
            "control.hold_max_s",
        ),
        (
            "lock_type",
            "control.lock_previous=3",
            "control.lock_previous",
        ),
        (
            "forward_type",
            "vision.forward_slope_from_pitch=\"yes\"",
            "vision.forward_slope_from_pitch",
        ),
        ("truth_offset", "truth.offset_m=100", "truth.offset_m"),
    ] {
        let (o, out) = run(tag, &[set]);
        assert_refused(tag, &o, &out, &[key]);
        assert!(!out.join("path.csv").exists(), "{tag}: wrote path.csv");
    }
    // Values out of range name the override that brought them, after a
    // good one; the file's own errors stay the file's.
    for set in [
        "duration_s=nan",
        "camera.width_px=0",
        "sensor.roll_noise_std_deg=-1",
    ] {
        let (o, out) = run("range", &["seed=2", set]);
        let e = stderr(&o);
        assert!(
            !o.status.success() && !out.join("summary.json").exists(),
            "{set}: {e}"
        );
        assert!(
            e.contains(&format!("--set {set}")) && !e.contains("seed=2"),
            "{set}: {e}"
        );
    }
}

/// `sim trials --set` with a bad key fails before any trial runs.
#[test]
fn trials_set_bad_key_writes_nothing() {
    let d = tmp("trials_set");
    let out = d.join("out");
    let o = sim(&[
        "trials",
        out.to_str().unwrap(),
        "--no-rrd",
        "--set",
        "vision.estimator=nonsense",
    ]);
    assert_refused("trials", &o, &out, &["vision.estimator", "trial1.toml"]);
    assert!(!out.exists(), "wrote {}", out.display());
}

/// Outputs that would overwrite inputs or each other are refused before
/// anything runs: `--rrd` onto the scenario (or any file not named
/// `.rrd`), a scenario `name` that climbs out of `runs/`, six trials given
/// one name, an overlay onto its own image, and two images of one name.
#[test]
fn outputs_never_overwrite_inputs_or_each_other() {
    let d = tmp("clobber");
    std::fs::write(d.join("w.toml"), WORLD).unwrap();
    let scenario = d.join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let s = scenario.to_str().unwrap();
    let out = d.join("out");
    let o = sim(&["run", s, "--out", out.to_str().unwrap(), "--rrd", s]);
    assert_refused("rrd_onto_scenario", &o, &out, &["--rrd", ".rrd"]);
    assert_eq!(std::fs::read_to_string(&scenario).unwrap(), SCENARIO);
    for name in ["../../x", "/abs/x", "..", "a/b"] {
        let set = format!("name={name:?}");
        let o = sim(&[
            "run",
            s,
            "--out",
            out.to_str().unwrap(),
            "--no-rrd",
            "--set",
            &set,
        ]);
        assert_refused(name, &o, &out, &["s.toml", "name"]);
    }
    let trials = d.join("trials");
    let o = sim(&[
        "trials",
        trials.to_str().unwrap(),
        "--no-rrd",
        "--set",
        "name=\"same\"",
    ]);
    assert_refused("trials_one_name", &o, &trials, &["same name", "same"]);
    assert!(!trials.exists(), "wrote {}", trials.display());
    // Images: a small striped PNG in two folders.
    let img = image::GrayImage::from_fn(96, 72, |x, y| {
        image::Luma([if (x + y) % 8 < 4 { 60 } else { 200 }])
    });
    std::fs::create_dir_all(d.join("sub")).unwrap();
    let (a, b) = (d.join("p.png"), d.join("sub/p.png"));
    img.save(&a).unwrap();
    img.save(&b).unwrap();
    let before = std::fs::read(&a).unwrap();
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());
    let o = sim(&["vision", a, "--overlay", a]);
    assert_refused("overlay_onto_input", &o, &d, &["--overlay", "overwrite"]);
    // An output image in a format that cannot be written is refused before
    // any input is read: the input here is not even an image, and the error
    // names the output. With several images an overlay without an
    // extension gets `.png`.
    let not_image = d.join("text.png");
    std::fs::write(&not_image, "not an image").unwrap();
    let txt = d.join("o.txt");
    let o = sim(&[
        "vision",
        not_image.to_str().unwrap(),
        "--overlay",
        txt.to_str().unwrap(),
    ]);
    assert_refused("overlay_format", &o, &d, &["--overlay", "o.txt", ".png"]);
    assert!(!stderr(&o).contains("text.png"), "{}", stderr(&o));
    assert!(!txt.exists());
    let o = sim(&[
        "render",
        "scenarios/trial1.toml",
        "-o",
        txt.to_str().unwrap(),
    ]);
    assert_refused("render_format", &o, &d, &["o.txt", ".png"]);
    assert!(!txt.exists());
    let c = d.join("c.png");
    img.save(&c).unwrap();
    let ov = d.join("ovs/ov");
    let o = sim(&[
        "vision",
        a,
        c.to_str().unwrap(),
        "--overlay",
        ov.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.join("ovs/ov_p.png").exists() && d.join("ovs/ov_c.png").exists());
    assert_eq!(std::fs::read(d.join("p.png")).unwrap(), before);
    let ov = d.join("ov/o.png");
    let o = sim(&["vision", a, b, "--overlay", ov.to_str().unwrap()]);
    assert_refused("same_stem", &o, &d, &["same name", "p.png"]);
    assert!(!d.join("ov").exists(), "wrote overlays");
    // A stage panel onto the input: the image is itself a stage file.
    let staged = d.join("st/5_overlay.png");
    std::fs::create_dir_all(d.join("st")).unwrap();
    img.save(&staged).unwrap();
    let o = sim(&[
        "vision",
        staged.to_str().unwrap(),
        "--stages",
        d.join("st").to_str().unwrap(),
    ]);
    assert_refused("stages_onto_input", &o, &d, &["--stages", "overwrite"]);
    assert!(!d.join("st/1_histogram.png").exists(), "wrote stage panels");
    // The same image given twice is no collision.
    let o = sim(&[
        "vision",
        a,
        a,
        "--overlay",
        d.join("twice/o.png").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A JPEG whose EXIF orientation tag says "rotate 90° clockwise" (a camera
/// held on its side) is estimated upright: the reported size is the
/// upright one, and every cell lies inside it.
#[test]
fn vision_turns_a_photo_upright_by_its_exif_orientation() {
    let d = tmp("exif");
    // 96 × 64, stripes rising to the right: upright it is 64 × 96.
    let img = image::RgbImage::from_fn(96, 64, |x, y| {
        let v = if (x + 2 * y) % 12 < 6 { 70 } else { 210 };
        image::Rgb([v, v, v])
    });
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 95)
        .encode_image(&img)
        .unwrap();
    // APP1 with a big-endian TIFF header and one IFD entry: Orientation
    // (0x0112), SHORT, 1 value, 6.
    let mut app1: Vec<u8> = vec![0xFF, 0xE1, 0x00, 0x22];
    app1.extend_from_slice(b"Exif\0\0MM\0\x2A\0\0\0\x08\0\x01");
    app1.extend_from_slice(&[
        0x01, 0x12, 0x00, 0x03, 0, 0, 0, 1, 0x00, 0x06, 0, 0, 0, 0, 0, 0,
    ]);
    assert_eq!(app1.len(), 2 + 0x22);
    let mut tagged = jpeg[..2].to_vec();
    tagged.extend_from_slice(&app1);
    tagged.extend_from_slice(&jpeg[2..]);
    let (plain, turned) = (d.join("plain.jpg"), d.join("turned.jpg"));
    std::fs::write(&plain, &jpeg).unwrap();
    std::fs::write(&turned, &tagged).unwrap();
    let o = sim(&[
        "vision",
        "--json",
        "--min-confidence",
        "0",
        plain.to_str().unwrap(),
        turned.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(
        (lines[0]["width"].as_u64(), lines[0]["height"].as_u64()),
        (Some(96), Some(64))
    );
    assert_eq!(
        (lines[1]["width"].as_u64(), lines[1]["height"].as_u64()),
        (Some(64), Some(96))
    );
    for c in lines[1]["cells"].as_array().unwrap() {
        let (u, v) = (c["u_px"].as_f64().unwrap(), c["v_px"].as_f64().unwrap());
        assert!(
            (0.0..=64.0).contains(&u) && (0.0..=96.0).contains(&v),
            "{c}"
        );
    }
}

/// Every command that prints to standard output treats a closed pipe
/// (`sim trials | head -1`) as an error (exit 2, a message saying so), not
/// a panic, and `sim trials` has written `trials.json` before it prints.
#[test]
fn a_closed_stdout_is_an_error_not_a_panic() {
    let d = scenario_dir("pipe");
    std::fs::write(
        d.join("c.toml"),
        "scenario = \"s.toml\"\nseeds = [1, 2]\n[grid]\n\"start.x_m\" = [3, 6]\n",
    )
    .unwrap();
    let (s, spec, trials) = (d.join("s.toml"), d.join("c.toml"), d.join("trials"));
    let inputs = "0,0,0,0,0,0,0,0,0,0,0,0";
    let cases: Vec<Vec<&str>> = vec![
        vec!["fuzzy", "--export", "fll"],
        vec!["fuzzy", "--inputs", inputs],
        vec![
            "run",
            s.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
            "--no-rrd",
        ],
        vec!["sweep", spec.to_str().unwrap(), "--list"],
        vec![
            "trials",
            trials.to_str().unwrap(),
            "--no-rrd",
            "--set",
            "duration_s=1",
        ],
    ];
    for args in &cases {
        // The read end is closed before sim starts, so its first write fails.
        let (reader, writer) = std::io::pipe().expect("pipe");
        drop(reader);
        let o = Command::new(env!("CARGO_BIN_EXE_sim"))
            .args(args)
            .current_dir(repo())
            .stdout(writer)
            .output()
            .expect("run sim");
        let e = stderr(&o);
        assert!(!e.contains("panicked"), "{args:?}: {e}");
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains("standard output"), "{args:?}: {e}");
    }
    assert!(
        trials.join("trials.json").exists(),
        "sim trials wrote no trials.json before printing"
    );
}

/// A folder reused by a later run: a run refused at its start pose leaves
/// the earlier complete run untouched (it used to delete its summary and
/// figures first), and a run without a recording removes the earlier
/// run's `recording.rrd`, which would otherwise sit beside the new summary.
#[test]
fn a_reused_folder_never_mixes_two_runs() {
    let d = scenario_dir("reuse");
    let (s, out) = (d.join("s.toml"), d.join("out"));
    let run = |extra: &[&str]| {
        let mut args = vec!["run", s.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        sim(&args)
    };
    let o = run(&[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = std::fs::read(out.join("summary.json")).unwrap();
    assert!(out.join("recording.rrd").exists(), "no recording written");
    let o = run(&["--no-rrd", "--set", "start.x_m=0.01"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("wheels") && e.contains("s.toml"), "{e}");
    assert_eq!(
        std::fs::read(out.join("summary.json")).ok().as_deref(),
        Some(&summary[..]),
        "the refused run changed the earlier run's summary"
    );
    for f in ["recording.rrd", "map.png", "path.csv", "estimates.csv"] {
        assert!(out.join(f).exists(), "the refused run removed {f}");
    }
    // A viewer that cannot be reached refuses the run before the folder is
    // touched: nothing listens on the discard port, and no `rerun` is on an
    // empty PATH.
    let before: Vec<(String, Vec<u8>)> = ["summary.json", "recording.rrd", "map.png", "path.csv"]
        .iter()
        .map(|f| (f.to_string(), std::fs::read(out.join(f)).unwrap()))
        .collect();
    let empty_path = tmp("reuse_no_path");
    // `--spawn` reuses a viewer already listening on the default port, so
    // it can only be refused where none is.
    let viewer_running = std::net::TcpStream::connect("127.0.0.1:9876").is_ok();
    for (tag, viewer) in [
        (
            "connect",
            &["--connect", "rerun+http://127.0.0.1:9/proxy"][..],
        ),
        ("spawn", &["--spawn"][..]),
    ] {
        if tag == "spawn" && viewer_running {
            println!("SKIPPED the --spawn case: a viewer listens on 127.0.0.1:9876");
            continue;
        }
        let mut args = vec!["run", s.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend_from_slice(viewer);
        let o = Command::new(env!("CARGO_BIN_EXE_sim"))
            .args(&args)
            .current_dir(repo())
            .env("PATH", &empty_path)
            .output()
            .expect("run sim");
        let e = stderr(&o);
        assert!(!o.status.success(), "{tag}: succeeded without a viewer");
        assert_ne!(o.status.code(), Some(101), "{tag}: panicked: {e}");
        assert!(e.contains(viewer[0]), "{tag}: {e}");
        for (f, bytes) in &before {
            assert_eq!(
                std::fs::read(out.join(f)).ok().as_ref(),
                Some(bytes),
                "{tag}: the refused run changed or removed {f}"
            );
        }
    }
    let o = run(&["--no-rrd", "--set", "seed=5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        !out.join("recording.rrd").exists(),
        "an earlier run's recording sits beside a run without one"
    );
}

/// JPEGs whose scan data ends before the frame is full are refused even
/// when they close with an end-of-image marker (the decoder alone fills
/// the rest with grey and reports nothing): a file cut at half with FF D9
/// appended, and a header whose height was doubled.
#[test]
fn vision_refuses_jpegs_whose_data_runs_short() {
    let d = tmp("vision-short-jpeg");
    let frame = d.join("frame.jpg");
    render_frame(&frame);
    let bytes = std::fs::read(&frame).unwrap();
    let mut cut = bytes[..bytes.len() / 2].to_vec();
    cut.extend_from_slice(&[0xFF, 0xD9]);
    std::fs::write(d.join("cut_closed.jpg"), &cut).unwrap();
    let sof = bytes
        .windows(2)
        .position(|w| w == [0xFF, 0xC0])
        .expect("a baseline frame header");
    let mut taller = bytes.clone();
    let h = u16::from_be_bytes([taller[sof + 5], taller[sof + 6]]);
    taller[sof + 5..sof + 7].copy_from_slice(&(2 * h).to_be_bytes());
    std::fs::write(d.join("taller.jpg"), &taller).unwrap();
    let o = sim(&[
        "vision",
        frame.to_str().unwrap(),
        d.join("cut_closed.jpg").to_str().unwrap(),
        d.join("taller.jpg").to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    for name in ["cut_closed.jpg", "taller.jpg"] {
        assert!(
            e.lines()
                .any(|l| l.contains(name) && l.contains("truncated or corrupt JPEG")),
            "{name}: {e}"
        );
    }
    assert!(e.contains("2 of 3 images failed"), "{e}");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("frame.jpg"),
        "the intact frame was not estimated: {out}"
    );
}

/// A folder reused by another command of the same kind keeps none of the
/// earlier outputs that the new one does not write: `--stages` with the
/// paper's mask after the auto mask (which alone writes the cue panels),
/// and `sim trials` after `sim trials --matrix` (and back).
#[test]
fn reused_stage_and_trial_folders_hold_only_the_last_outputs() {
    let d = tmp("stale-stages");
    let png = d.join("frame.png");
    render_frame(&png);
    let stages = d.join("stages");
    let cue = stages.join("2a_cue_brightness_colour.png");
    for mask in ["auto", "paper"] {
        let o = sim(&[
            "vision",
            png.to_str().unwrap(),
            "--stages",
            stages.to_str().unwrap(),
            "--mask",
            mask,
        ]);
        assert!(o.status.success(), "{mask}: {}", stderr(&o));
        assert_eq!(cue.exists(), mask == "auto", "{mask}: cue panel");
        assert!(stages.join("2_mask.png").exists(), "{mask}: mask panel");
    }
    let trials = d.join("trials");
    let t = trials.to_str().unwrap();
    let short = ["--set", "duration_s=0.5"];
    for matrix in [true, false, true] {
        let mut args = vec!["trials", t, "--no-rrd"];
        args.extend_from_slice(&short);
        if matrix {
            args.push("--matrix");
        }
        let o = sim(&args);
        let e = stderr(&o);
        assert!(o.status.success(), "matrix {matrix}: {e}");
        // Not on a terminal: no progress bar.
        assert!(!e.contains("simulated (") && !e.contains('\r'), "{e}");
        assert_eq!(trials.join("matrix.md").exists(), matrix);
        assert_eq!(trials.join("map_bands.png").exists(), matrix);
        assert_eq!(trials.join("trials.json").exists(), !matrix);
        assert_eq!(trials.join("map.png").exists(), !matrix);
        // The other mode's run folders are gone.
        assert_eq!(trials.join("bands/trial1/summary.json").exists(), matrix);
        assert_eq!(trials.join("trial1/summary.json").exists(), !matrix);
    }
    // A run folder holding a file of the user's own is left alone.
    let o = sim(&["trials", t, "--no-rrd", "--set", "duration_s=0.5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(trials.join("trial2/notes.txt"), "mine").unwrap();
    let o = sim(&[
        "trials",
        t,
        "--no-rrd",
        "--set",
        "duration_s=0.5",
        "--matrix",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(trials.join("trial2/notes.txt").exists());
    assert!(!trials.join("trial1").exists());
}

/// `sim study` on a base that gives no vision estimates (the `truth`
/// estimator) says so, naming the scenario, and leaves no folder behind.
#[test]
fn study_without_estimates_says_why() {
    let d = scenario_dir("study-truth");
    std::fs::write(
        d.join("s.toml"),
        format!("{SCENARIO}[camera]\nwidth_px = 160\nheight_px = 120\n[vision]\nestimator = \"truth\"\n"),
    )
    .unwrap();
    // The two-band-family drive: the same small scenario on a world with a
    // second band family.
    std::fs::write(
        d.join("w2.toml"),
        format!("{WORLD}[texture]\nsecond_stripe_direction_deg = 45.0\n"),
    )
    .unwrap();
    std::fs::write(
        d.join("s2.toml"),
        std::fs::read_to_string(d.join("s.toml"))
            .unwrap()
            .replace("w.toml", "w2.toml"),
    )
    .unwrap();
    let out = d.join("study");
    let (s, s2) = (d.join("s.toml"), d.join("s2.toml"));
    let (s, s2) = (s.to_str().unwrap(), s2.to_str().unwrap());
    let study = |crossed: &str| {
        sim(&[
            "study",
            out.to_str().unwrap(),
            "--scenario",
            s,
            "--winding",
            s,
            "--crossed",
            crossed,
        ])
    };
    let o = study(s2);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("s.toml") && e.contains("no slope estimates") && e.contains("`truth`"),
        "{e}"
    );
    assert!(!out.exists(), "left {}", out.display());
    // A crossed drive without a second family is refused before any run.
    let o = study(s);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("s.toml") && e.contains("second_stripe_direction_deg"),
        "{e}"
    );
    assert!(!out.exists(), "left {}", out.display());
}

/// An image that fails keeps none of an earlier run's overlay or stage
/// panels (they would look like its results), and an output place that
/// can never be written (a folder as the overlay, a file as a parent
/// folder) is refused before any image is read.
#[test]
fn vision_leaves_no_earlier_outputs_for_an_image_that_fails() {
    let d = tmp("vision-stale");
    let (good, bad) = (d.join("good.png"), d.join("bad.png"));
    render_frame(&good);
    std::fs::copy(&good, &bad).unwrap();
    let (overlay, stages) = (d.join("ov/o.png"), d.join("st"));
    let args = [
        "vision",
        good.to_str().unwrap(),
        bad.to_str().unwrap(),
        "--overlay",
        overlay.to_str().unwrap(),
        "--stages",
        stages.to_str().unwrap(),
    ];
    let o = sim(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let bad_outputs = [d.join("ov/o_bad.png"), stages.join("bad/2_mask.png")];
    for f in &bad_outputs {
        assert!(f.exists(), "{} not written", f.display());
    }
    std::fs::write(&bad, "not an image").unwrap();
    let o = sim(&args);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("bad.png"), "{}", stderr(&o));
    for f in &bad_outputs {
        assert!(!f.exists(), "{} left from the earlier run", f.display());
    }
    assert!(d.join("ov/o_good.png").exists() && stages.join("good/2_mask.png").exists());
    let file = d.join("file.png");
    std::fs::write(&file, "x").unwrap();
    let nested = file.join("x.png");
    let folder = d.join("folder.png");
    std::fs::create_dir_all(&folder).unwrap();
    for (option, place, must) in [
        ("--overlay", nested.as_path(), "is a file, not a folder"),
        ("--overlay", folder.as_path(), "is a folder, not a file"),
        ("--stages", file.as_path(), "is a file, not a folder"),
    ] {
        let o = sim(&[
            "vision",
            good.to_str().unwrap(),
            option,
            place.to_str().unwrap(),
        ]);
        let e = stderr(&o);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{option} {}: {e}",
            place.display()
        );
        assert!(e.contains(must) && e.contains(option), "{e}");
        assert!(!e.contains("cells estimated"), "{e}");
    }
}

/// A folder that one `sim run` is writing into is refused to a second one
/// (exit 2, nothing changed) and is free again once the first has ended,
/// even killed.
#[test]
fn a_folder_another_run_is_writing_into_is_refused() {
    let d = scenario_dir("folder-lock");
    let out = d.join("out");
    let s = d.join("s.toml");
    // Trial 1 on the course for 600 s: still running when the second run
    // starts (it is killed below).
    let trial1 = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/trial1.toml");
    let mut first = Command::new(env!("CARGO_BIN_EXE_sim"))
        .args(["run", trial1.to_str().unwrap(), "--no-rrd", "--out"])
        .arg(&out)
        .args(["--set", "duration_s=600"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let lock = out.join(".sim.lock");
    let t0 = std::time::Instant::now();
    while !lock.exists() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(lock.exists(), "the first run never took the folder");
    // Once the first run's tables are growing, the folder's names stay as
    // they are until it ends.
    let names = || {
        let mut v: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    while !names().iter().any(|n| n.starts_with(".path.csv.")) && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let before = names();
    // With a recording: its sink must not open in a folder it cannot have.
    let second = sim(&[
        "run",
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "seed=2",
    ]);
    let after = names();
    let still_running = first.try_wait().unwrap().is_none();
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(still_running, "the first run ended before the check");
    let e = stderr(&second);
    assert_eq!(second.status.code(), Some(2), "{e}");
    assert!(
        e.contains("another sim process is writing into this folder"),
        "{e}"
    );
    assert_eq!(before, after, "the refused run changed the folder");
    assert!(!out.join("summary.json").exists());
    let third = sim(&[
        "run",
        s.to_str().unwrap(),
        "--no-rrd",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "seed=3",
    ]);
    assert!(third.status.success(), "{}", stderr(&third));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["seed"], 3);
}

/// `sim render -o` refuses to overwrite a file the scenario reads (here
/// the world's heightmap image), and writes nothing.
#[test]
fn render_refuses_to_overwrite_the_worlds_heightmap() {
    let d = tmp("render-inputs");
    let hm = d.join("h.png");
    save_ramp_heightmap(&hm);
    std::fs::write(
        d.join("w.toml"),
        "size_m = [30.0, 20.0]\ncell_m = 0.25\n[heightmap]\npath = \"h.png\"\nheight_range_m = [0.0, 1.0]\n",
    )
    .unwrap();
    std::fs::write(d.join("s.toml"), SCENARIO).unwrap();
    let before = std::fs::read(&hm).unwrap();
    let s = d.join("s.toml");
    let ok = sim(&[
        "render",
        s.to_str().unwrap(),
        "-o",
        d.join("f.png").to_str().unwrap(),
    ]);
    assert!(ok.status.success(), "{}", stderr(&ok));
    let o = sim(&["render", s.to_str().unwrap(), "-o", hm.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("h.png") && e.contains("which this scenario reads"),
        "{e}"
    );
    assert_eq!(std::fs::read(&hm).unwrap(), before, "the heightmap changed");
}

/// `sim run --out` into the folder that holds the scenario's own files is
/// refused when an output would land on one of them (a world file named
/// `summary.json`, a heightmap named `map.png`), and nothing changes.
#[test]
fn a_run_folder_holding_its_inputs_is_refused() {
    let d = tmp("run-inputs");
    save_ramp_heightmap(&d.join("map.png"));
    let world = "size_m = [30.0, 20.0]\ncell_m = 0.25\n[heightmap]\npath = \"map.png\"\nheight_range_m = [0.0, 1.0]\n";
    for (world_name, clash) in [("summary.json", "summary.json"), ("w.toml", "map.png")] {
        let _ = std::fs::remove_file(d.join("w.toml"));
        let _ = std::fs::remove_file(d.join("summary.json"));
        std::fs::write(d.join(world_name), world).unwrap();
        std::fs::write(d.join("s.toml"), SCENARIO.replace("w.toml", world_name)).unwrap();
        let before: Vec<(String, Vec<u8>)> = ["s.toml", world_name, "map.png"]
            .iter()
            .map(|n| (n.to_string(), std::fs::read(d.join(n)).unwrap()))
            .collect();
        let o = sim(&[
            "run",
            d.join("s.toml").to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
            "--no-rrd",
        ]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{world_name}: {e}");
        assert!(
            e.contains(clash) && e.contains("which this scenario reads"),
            "{world_name}: {e}"
        );
        for (n, bytes) in &before {
            assert_eq!(&std::fs::read(d.join(n)).unwrap(), bytes, "{n} changed");
        }
        for n in ["path.csv", "estimates.csv", ".sim.lock"] {
            assert!(!d.join(n).exists(), "{world_name}: wrote {n}");
        }
    }
}

/// A run that fails after its rows (here `path.csv` cannot be put in
/// place) leaves neither a summary nor a finished recording.
#[test]
fn a_run_that_fails_at_the_end_leaves_no_recording() {
    let d = scenario_dir("late-failure");
    let out = d.join("out");
    std::fs::create_dir_all(out.join("path.csv")).unwrap();
    let o = sim(&[
        "run",
        d.join("s.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("path.csv"), "{e}");
    for n in ["summary.json", "recording.rrd", "map.png"] {
        assert!(!out.join(n).exists(), "{n} was left behind: {e}");
    }
}

/// One trial that cannot start (its wheels off the world) stops `sim
/// trials` before any of the six runs or its folder is made.
#[test]
fn trials_refuse_a_trial_that_cannot_start_before_any_runs() {
    let d = tmp("trials-start");
    let scen = d.join("scenarios");
    std::fs::create_dir_all(&scen).unwrap();
    std::fs::write(scen.join("w.toml"), WORLD).unwrap();
    for i in 1..=6 {
        let x = if i == 5 { "29.95" } else { "3" };
        std::fs::write(
            scen.join(format!("trial{i}.toml")),
            SCENARIO.replace("x_m = 3", &format!("x_m = {x}")),
        )
        .unwrap();
    }
    let out = d.join("out");
    let o = sim(&[
        "trials",
        out.to_str().unwrap(),
        "--scenarios",
        scen.to_str().unwrap(),
        "--no-rrd",
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("trial5.toml") && e.contains("wheels"), "{e}");
    assert!(!out.exists(), "{} was made: {e}", out.display());
}

/// `path.csv` gives headings in (-180, 180]: a start heading of -180 is
/// written as 180, as the rover's own wrapped headings are.
#[test]
fn path_headings_are_wrapped_from_the_first_row() {
    let d = scenario_dir("heading-wrap");
    for (start, want) in [("-180", "180"), ("540", "180"), ("-90", "-90")] {
        std::fs::write(
            d.join("s.toml"),
            SCENARIO.replace("heading_deg = 0", &format!("heading_deg = {start}")),
        )
        .unwrap();
        let out = d.join(format!("out{start}"));
        let o = sim(&[
            "run",
            d.join("s.toml").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--no-rrd",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = std::fs::read_to_string(out.join("path.csv")).unwrap();
        let first = text.lines().nth(1).unwrap();
        assert_eq!(first.split(',').nth(4), Some(want), "{start}: {first}");
    }
}
