//! Property tests over every parser and entry point: scenario TOML, world
//! TOML, heightmap PNG, the FLL rule base, images, `--set` overrides and
//! campaign specs.
//!
//! Each target starts from valid input and mutates it (bytes, keys, numbers,
//! nesting), or generates arbitrary input, and asserts that the result is a
//! named error or a valid value -- never a panic. Scenarios that load are also
//! run for their first simulated second (a valid run, bounded in time).
//! Inputs that ever failed are kept in `sim/tests/corpus/` and replayed by
//! [`corpus_inputs_never_panic`]. Case counts per target are the `CASES_*`
//! constants (override all with `PROPTEST_CASES`). Uses `proptest`.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use proptest::test_runner::Config;

fn dir(tag: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../target/props")
        .join(format!("{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn cases(n: u32) -> Config {
    let n = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(n);
    Config {
        cases: n,
        failure_persistence: None,
        ..Config::default()
    }
}

const CASES_SCENARIO: u32 = 1500;
const CASES_WORLD: u32 = 1500;
const CASES_HEIGHTMAP: u32 = 600;
const CASES_FLL: u32 = 1500;
const CASES_IMAGE: u32 = 600;
const CASES_SET: u32 = 1500;
const CASES_SPEC: u32 = 1500;

const WORLD: &str = r#"size_m = [24.0, 16.0]
cell_m = 0.5
texture_seed = 3

[[hills]]
center_m = [12.0, 8.0]
semi_axes_m = [4.0, 3.0]
height_m = 1.5
rotation_deg = 20.0

[texture]
stripe_direction_deg = 90.0
stripe_contrast = 0.3

[backdrop]
cloud_amount = 0.2
"#;

const SCENARIO: &str = r#"world = "w.toml"
duration_s = 1.0
seed = 5
dt_s = 0.05

[start]
x_m = 4.0
y_m = 8.0
heading_deg = 0.0

[rover]
speed_m_s = 1.0

[camera]
width_px = 160
height_px = 120
hfov_deg = 60.0
pitch_down_deg = 20.0

[sensor]
roll_noise_std_deg = 0.2

[vision]
estimator = "paper"
min_confidence = 0.5

[control]
rate_hz = 2.0
"#;

/// Numbers that break naive code.
const NASTY_NUMBERS: [&str; 16] = [
    "0",
    "-0.0",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "1e-300",
    "-1",
    "4294967296",
    "9223372036854775807",
    "-9223372036854775808",
    "0.0001",
    "1e9",
    "\"1\"",
    "[]",
];

/// Keys that exist somewhere in a scenario or world file.
const KEYS: [&str; 24] = [
    "world",
    "duration_s",
    "seed",
    "dt_s",
    "start",
    "x_m",
    "y_m",
    "heading_deg",
    "rover",
    "speed_m_s",
    "camera",
    "width_px",
    "height_px",
    "hfov_deg",
    "vision",
    "estimator",
    "grid_rows",
    "grid_cols",
    "size_m",
    "cell_m",
    "hills",
    "center_m",
    "semi_axes_m",
    "height_m",
];

#[derive(Clone, Debug)]
enum Mutation {
    /// Replace byte `at` (mod len) with `b`.
    Byte(usize, u8),
    /// Delete `n` bytes at `at`.
    Delete(usize, usize),
    /// Replace the `k`-th number in the text with a nasty one.
    Number(usize, usize),
    /// Replace the `k`-th key with a known key.
    Key(usize, usize),
    /// Duplicate line `k` (duplicate keys, repeated tables).
    DupLine(usize),
    /// Move line `k` to the top (out of its table).
    Hoist(usize),
    /// Wrap line `k` in a new table.
    Nest(usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(a, b)| Mutation::Byte(a, b)),
        (any::<usize>(), 1usize..8).prop_map(|(a, n)| Mutation::Delete(a, n)),
        (any::<usize>(), 0..NASTY_NUMBERS.len()).prop_map(|(k, i)| Mutation::Number(k, i)),
        (any::<usize>(), 0..KEYS.len()).prop_map(|(k, i)| Mutation::Key(k, i)),
        any::<usize>().prop_map(Mutation::DupLine),
        any::<usize>().prop_map(Mutation::Hoist),
        (any::<usize>(), 0..KEYS.len()).prop_map(|(k, i)| Mutation::Nest(k, i)),
    ]
}

fn apply(text: &str, m: &Mutation) -> Vec<u8> {
    let mut bytes = text.as_bytes().to_vec();
    let lines: Vec<&str> = text.lines().collect();
    match *m {
        Mutation::Byte(at, b) => {
            let i = at % bytes.len();
            bytes[i] = b;
        }
        Mutation::Delete(at, n) => {
            let i = at % bytes.len();
            let j = (i + n).min(bytes.len());
            bytes.drain(i..j);
        }
        Mutation::Number(k, i) => {
            let spans = number_spans(text);
            if !spans.is_empty() {
                let (a, b) = spans[k % spans.len()];
                bytes.splice(a..b, NASTY_NUMBERS[i].bytes());
            }
        }
        Mutation::Key(k, i) => {
            let keyed: Vec<usize> = (0..lines.len())
                .filter(|&l| lines[l].contains(" = "))
                .collect();
            if !keyed.is_empty() {
                let l = keyed[k % keyed.len()];
                let (_, v) = lines[l].split_once(" = ").unwrap();
                let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
                out[l] = format!("{} = {v}", KEYS[i]);
                bytes = out.join("\n").into_bytes();
            }
        }
        Mutation::DupLine(k) => {
            let mut out: Vec<&str> = lines.clone();
            let l = k % lines.len();
            out.insert(l, lines[l]);
            bytes = out.join("\n").into_bytes();
        }
        Mutation::Hoist(k) => {
            let mut out: Vec<&str> = lines.clone();
            let l = out.remove(k % lines.len());
            out.insert(0, l);
            bytes = out.join("\n").into_bytes();
        }
        Mutation::Nest(k, i) => {
            let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            let l = k % lines.len();
            out.insert(l, format!("[{}]", KEYS[i]));
            bytes = out.join("\n").into_bytes();
        }
    }
    bytes
}

/// Byte spans of the numbers in `text`.
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            && (i == 0 || !b[i - 1].is_ascii_alphanumeric() && b[i - 1] != b'_');
        if starts {
            let s = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
            let mut j = i;
            while j < b.len() && (b[j].is_ascii_digit() || b[j] == b'.' || b[j] == b'e') {
                j += 1;
            }
            out.push((s, j));
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

/// Loads `scenario` (with `world` beside it). On success, runs its first
/// simulated second. Panics propagate (and fail the property).
fn load_and_run(d: &Path, world: &[u8], scenario: &[u8]) -> Result<(), String> {
    std::fs::write(d.join("w.toml"), world).unwrap();
    let p = d.join("s.toml");
    std::fs::write(&p, scenario).unwrap();
    let mut sc = sim::scenario::load_scenario(&p).map_err(|e| format!("{e:#}"))?;
    let world = worlds::World::new(sc.world.clone()).map_err(|e| e.to_string())?;
    sc.duration_s = sc.duration_s.min(1.0).max(sc.dt_s);
    sim::closed_loop::simulate(&sc, &world, &mut sim::closed_loop::NoObserver)
        .map_err(|e| e.to_string())?;
    Ok(())
}

fn named(e: &str) -> bool {
    !e.trim().is_empty()
}

#[test]
fn the_unmutated_inputs_are_valid() {
    let d = dir("valid");
    load_and_run(&d, WORLD.as_bytes(), SCENARIO.as_bytes()).expect("the base scenario runs");
    assert!(number_spans(SCENARIO).len() > 10);
    nav::Controller::from_fll(nav::PAPER_FLL).expect("the paper's FLL loads");
}

proptest! {
    #![proptest_config(cases(CASES_SCENARIO))]
    #[test]
    fn scenario_mutations_give_a_named_error_or_a_run(ms in proptest::collection::vec(mutation(), 1..4)) {
        let d = dir("scenario");
        let mut text = SCENARIO.as_bytes().to_vec();
        for m in &ms {
            text = apply(&String::from_utf8_lossy(&text), m);
        }
        if let Err(e) = load_and_run(&d, WORLD.as_bytes(), &text) {
            prop_assert!(named(&e));
        }
    }
}

proptest! {
    #![proptest_config(cases(CASES_WORLD))]
    #[test]
    fn world_mutations_give_a_named_error_or_a_run(ms in proptest::collection::vec(mutation(), 1..4)) {
        let d = dir("world");
        let mut text = WORLD.as_bytes().to_vec();
        for m in &ms {
            text = apply(&String::from_utf8_lossy(&text), m);
        }
        if let Err(e) = load_and_run(&d, &text, SCENARIO.as_bytes()) {
            prop_assert!(named(&e));
        }
    }
}

/// A 16-bit gray PNG of `w` × `h` with the given samples.
fn png16(w: u32, h: u32, seed: u16) -> Vec<u8> {
    let img = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(w, h, |x, y| {
        image::Luma([(x as u16).wrapping_mul(977) ^ (y as u16).wrapping_mul(seed | 1)])
    });
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

proptest! {
    #![proptest_config(cases(CASES_HEIGHTMAP))]
    #[test]
    fn heightmaps_give_a_named_error_or_a_world(
        w in 0u32..60, h in 0u32..60, seed in any::<u16>(),
        cut in any::<usize>(), flip in any::<(usize, u8)>(), mode in 0u8..4,
        lo in -5.0f64..5.0, span in -1.0f64..10.0,
    ) {
        let d = dir("heightmap");
        // 49 × 33 samples fit `size_m = [24, 16]` at 0.5 m.
        let (w, h) = if mode == 0 { (49, 33) } else { (w, h) };
        let mut png = if w > 0 && h > 0 { png16(w, h, seed) } else { b"\x89PNG\r\n".to_vec() };
        match mode {
            1 => png.truncate(cut % (png.len() + 1)),
            2 => { let i = flip.0 % png.len(); png[i] = flip.1; }
            3 => png = image_8bit(w.max(1), h.max(1)),
            _ => {}
        }
        std::fs::write(d.join("hm.png"), &png).unwrap();
        let world = format!(
            "size_m = [24.0, 16.0]\ncell_m = 0.5\n[heightmap]\npath = \"hm.png\"\nheight_range_m = [{lo}, {}]\n",
            lo + span
        );
        let p = d.join("w.toml");
        std::fs::write(&p, world).unwrap();
        match sim::scenario::load_world(&p) {
            Ok(spec) => { let _ = worlds::World::new(spec); }
            Err(e) => {
                let msg = format!("{e:#}");
                prop_assert!(named(&msg), "empty error");
            }
        }
    }
}

fn image_8bit(w: u32, h: u32) -> Vec<u8> {
    let img = image::GrayImage::from_fn(w, h, |x, y| image::Luma([((x * 7) ^ y) as u8]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

proptest! {
    #![proptest_config(cases(CASES_FLL))]
    #[test]
    fn fll_mutations_give_a_named_error_or_a_controller(
        ms in proptest::collection::vec(mutation(), 1..4),
        inputs in proptest::collection::vec(proptest::option::of(-200.0f64..200.0), 12),
    ) {
        let mut text = nav::PAPER_FLL.as_bytes().to_vec();
        for m in &ms {
            text = apply(&String::from_utf8_lossy(&text), m);
        }
        match nav::Controller::from_fll(&String::from_utf8_lossy(&text)) {
            Ok(c) => {
                let mut x = [None; 12];
                x.copy_from_slice(&inputs);
                let y = c.yaw_rate_deg_s(&x);
                prop_assert!(y.is_finite(), "output {y}");
            }
            Err(e) => prop_assert!(named(&e.to_string())),
        }
    }
}

proptest! {
    #![proptest_config(cases(CASES_IMAGE))]
    #[test]
    fn images_decode_to_an_error_or_an_estimate(
        w in 1u32..200, h in 1u32..200, fmt in 0u8..2, cut in any::<usize>(),
        flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..4),
    ) {
        let img = image::RgbImage::from_fn(w, h, |x, y| {
            let v = (((x as f64 * 0.2 + y as f64) / 9.0).sin() * 60.0 + 150.0) as u8;
            image::Rgb([v, v, v.saturating_add((x % 7) as u8)])
        });
        let mut out = std::io::Cursor::new(Vec::new());
        let format = if fmt == 0 { image::ImageFormat::Png } else { image::ImageFormat::Jpeg };
        img.write_to(&mut out, format).unwrap();
        let mut bytes = out.into_inner();
        if cut % 3 == 0 {
            bytes.truncate(cut % (bytes.len() + 1));
        }
        for (at, b) in &flips {
            if !bytes.is_empty() {
                let i = at % bytes.len();
                bytes[i] = *b;
            }
        }
        if let Ok(decoded) = image::load_from_memory(&bytes) {
            let gray = vision::to_gray(&decoded);
            let p = vision::EstimatorParams::for_size(gray.width(), gray.height());
            let est = vision::estimate(&gray, &p);
            prop_assert!(est.cells.len() <= 64);
            for c in &est.cells {
                prop_assert!(c.angle_rad.is_finite() && (0.0..=1.0).contains(&c.confidence));
            }
        }
    }
}

/// Scenario keys and values for `--set`.
const SET_KEYS: [&str; 12] = [
    "seed",
    "duration_s",
    "start.heading_deg",
    "start.x_m",
    "vision.estimator",
    "sensor.roll_noise_std_deg",
    "camera.width_px",
    "rover.speed_m_s",
    "control.rate_hz",
    "vision.grid_rows",
    "nonsense.key",
    "start",
];
const SET_VALUES: [&str; 14] = [
    "1",
    "-1",
    "0.5",
    "1e308",
    "nan",
    "truth",
    "paper",
    "bands",
    "\"x\"",
    "[1, 2]",
    "{ a = 1 }",
    "true",
    "",
    "=",
];

proptest! {
    #![proptest_config(cases(CASES_SET))]
    #[test]
    fn set_overrides_give_a_named_error_or_a_run(
        sets in proptest::collection::vec((0..SET_KEYS.len(), 0..SET_VALUES.len()), 1..4),
        junk in "[ -~]{0,12}",
    ) {
        let d = dir("set");
        std::fs::write(d.join("w.toml"), WORLD).unwrap();
        let p = d.join("s.toml");
        std::fs::write(&p, SCENARIO).unwrap();
        let mut texts: Vec<String> = sets
            .iter()
            .map(|(k, v)| format!("{}={}", SET_KEYS[*k], SET_VALUES[*v]))
            .collect();
        texts.push(junk);
        let mut ovs = Vec::new();
        for t in &texts {
            match sim::scenario::Override::parse(t) {
                Ok(o) => ovs.push(o),
                Err(e) => {
                let msg = format!("{e:#}");
                prop_assert!(named(&msg), "empty error");
            }
            }
        }
        match sim::scenario::load_scenario_with(&p, &ovs) {
            Ok(mut sc) => {
                let world = worlds::World::new(sc.world.clone()).unwrap();
                sc.duration_s = sc.duration_s.min(1.0).max(sc.dt_s);
                let _ = sim::closed_loop::simulate(&sc, &world, &mut sim::closed_loop::NoObserver);
            }
            Err(e) => {
                let e = format!("{e:#}");
                prop_assert!(e.contains("s.toml"), "the error does not name the file: {e}");
            }
        }
    }
}

/// Every file in `sim/tests/corpus/`: `*.scenario.toml` (run with the
/// corpus world `world.toml`), `*.world.toml`, `*.fll`, and images.
#[test]
fn corpus_inputs_never_panic() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus");
    let world = std::fs::read(corpus.join("world.toml")).expect("corpus world");
    let mut n = 0;
    let mut entries: Vec<_> = std::fs::read_dir(&corpus)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    entries.sort();
    for p in entries {
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        let bytes = std::fs::read(&p).unwrap();
        let d = dir("corpus");
        if name.ends_with(".scenario.toml") {
            let _ = load_and_run(&d, &world, &bytes);
        } else if name.ends_with(".world.toml") {
            let _ = load_and_run(&d, &bytes, SCENARIO.as_bytes());
        } else if name.ends_with(".fll") {
            let _ = nav::Controller::from_fll(&String::from_utf8_lossy(&bytes));
        } else if name.ends_with(".png") || name.ends_with(".jpg") {
            if let Ok(img) = image::load_from_memory(&bytes) {
                let g = vision::to_gray(&img);
                let _ = vision::estimate(
                    &g,
                    &vision::EstimatorParams::for_size(g.width(), g.height()),
                );
            }
        } else {
            continue;
        }
        n += 1;
    }
    assert!(n >= 1, "the corpus is empty");
}

/// The mutations reach both outcomes (so the properties above are not
/// checking only errors, or only valid runs): over 300 fixed-seed mutated
/// scenarios, some load and run and some are refused.
#[test]
fn scenario_mutations_reach_both_outcomes() {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let d = dir("both");
    let (mut ok, mut err) = (0, 0);
    for _ in 0..300 {
        let m = mutation().new_tree(&mut runner).unwrap().current();
        let text = apply(SCENARIO, &m);
        match load_and_run(&d, WORLD.as_bytes(), &text) {
            Ok(()) => ok += 1,
            Err(_) => err += 1,
        }
    }
    assert!(ok >= 30 && err >= 30, "{ok} valid runs, {err} errors");
}

/// A valid campaign spec over the props scenario: every section used.
const SPEC: &str = "scenario = \"s.toml\"
name = \"props\"
seeds = [1, 2]

[set]
duration_s = 1

[grid]
\"start.x_m\" = [2.0, 3.0]
\"vision.estimator\" = [\"paper\", \"bands\"]

[random]
samples = 3
seed = 7
\"camera.pixel_noise_std\" = { uniform = [0.0, 8.0] }
\"sensor.roll_bias_deg\" = { normal = [0.0, 0.5] }
\"vision.striation_azimuth_deg\" = { choice = [80.0, 90.0] }

[report]
success = [\"outcome == completed\", \"final_pose.y_m >= 2\"]
metrics = [\"accuracy.error_std_deg\", \"max_abs_roll_deg\"]
plot = [\"success\"]
heatmap = [\"start.x_m\", \"vision.estimator\"]
bins = 5
";

/// Loads a spec file and, when it is valid, expands its plan and applies
/// the first runs' overrides to the base scenario, as `sim sweep` does
/// before it writes anything.
fn load_spec(d: &Path, spec: &[u8]) -> Result<usize, String> {
    std::fs::write(d.join("w.toml"), WORLD).unwrap();
    std::fs::write(d.join("s.toml"), SCENARIO).unwrap();
    let p = d.join("spec.toml");
    std::fs::write(&p, spec).unwrap();
    let spec = sim::sweep::spec::load(&p).map_err(|e| format!("{e:#}"))?;
    let plan = sim::sweep::plan::expand(&spec, 1).map_err(|e| format!("{e:#}"))?;
    for run in plan.runs.iter().take(3) {
        let ovs: Vec<sim::scenario::Override> = run
            .overrides(&plan)
            .into_iter()
            .map(|(key, value)| sim::scenario::Override { key, value })
            .collect();
        // A bad value is that run's error; it must still be a named one.
        if let Err(e) = sim::scenario::load_scenario_with(&spec.scenario, &ovs) {
            let e = format!("{e:#}");
            if !named(&e) {
                return Err(String::new());
            }
        }
    }
    Ok(plan.runs.len())
}

#[test]
fn the_unmutated_spec_is_valid() {
    let d = dir("spec-ok");
    assert_eq!(load_spec(&d, SPEC.as_bytes()), Ok(2 * 2 * 3 * 2));
}

proptest! {
    #![proptest_config(cases(CASES_SPEC))]
    #[test]
    fn spec_mutations_give_a_named_error_or_a_plan(ms in proptest::collection::vec(mutation(), 1..4)) {
        let d = dir("spec");
        let mut text = SPEC.to_owned();
        for m in &ms {
            text = String::from_utf8_lossy(&apply(&text, m)).into_owned();
        }
        if let Err(e) = load_spec(&d, text.as_bytes()) {
            prop_assert!(named(&e), "empty error for {text:?}");
        }
    }
}
