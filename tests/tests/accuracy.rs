//! The accuracy study of Fig. 5 on the scripted traverse, for both
//! estimators, checked from `estimates.csv` and `summary.json`:
//! - paper mode (image angle minus roll): r > 0.9, |mean error| ≤ 0.5°,
//!   error std < 3°, fit slope in 0.7-1.0, truth range ≥ 15°;
//! - perspective mode: fit slope 0.95-1.05, error std ≤ 1.5°, r ≥ 0.97;
//! - bands turned 30° off the view: the paper's estimator reads the heading
//!   as slope (mean error > 4°), the known-bands estimator does not
//!   (|mean| ≤ 0.5°, std ≤ 2.5°, fit 0.9-1.1).

use tests::{out_dir, run_scenario, Csv};

fn check_range(dir: &std::path::Path) {
    let c = Csv::read(&dir.join("estimates.csv"));
    let t: Vec<f64> = c
        .col("truth_deg")
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    let lo = t.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = t.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!(hi - lo >= 15.0, "truth range only {lo:.1} to {hi:.1} deg");
    assert!(c.len > 500, "only {} estimates", c.len);
}

fn num(v: &serde_json::Value, k: &str) -> f64 {
    v["accuracy"][k]
        .as_f64()
        .unwrap_or_else(|| panic!("accuracy.{k} missing: {v}"))
}

#[test]
fn paper_estimator_reproduces_fig5() {
    let dir = out_dir("traverse_paper");
    let s = run_scenario("scenarios/traverse.toml", &dir, false).to_json();
    check_range(&dir);
    let (r, m, sd, fit) = (
        num(&s, "correlation"),
        num(&s, "error_mean_deg"),
        num(&s, "error_std_deg"),
        num(&s, "fit_slope"),
    );
    let msg = format!("r {r:.3}, mean {m:.2}, std {sd:.2}, fit {fit:.3}");
    assert!(r > 0.9, "{msg}");
    assert!(m.abs() <= 0.5, "{msg}");
    assert!(sd < 3.0, "{msg}");
    assert!((0.7..=1.0).contains(&fit), "{msg}");
}

#[test]
fn perspective_estimator_beats_the_paper() {
    let dir = out_dir("traverse_perspective");
    let s = run_scenario("scenarios/traverse_perspective.toml", &dir, false).to_json();
    check_range(&dir);
    let (r, sd, fit) = (
        num(&s, "correlation"),
        num(&s, "error_std_deg"),
        num(&s, "fit_slope"),
    );
    let msg = format!("r {r:.3}, std {sd:.2}, fit {fit:.3}");
    assert!((0.95..=1.05).contains(&fit), "{msg}");
    assert!(sd <= 1.5, "{msg}");
    assert!(r >= 0.97, "{msg}");
}

#[test]
fn known_bands_estimator_is_not_fooled_by_bands_off_the_view() {
    let (mut sc, _) = sim::scenario::load(&tests::repo_root().join("scenarios/traverse.toml"))
        .expect("scenario loads");
    sc.world.texture.stripe_direction_deg += 30.0;
    sc.vision.striation_azimuth_deg = Some(sc.world.texture.stripe_direction_deg);
    sc.vision.estimator = sim::scenario::Estimator::Bands;
    let world = worlds::World::new(sc.world.clone()).expect("world");
    let dir = out_dir("traverse_bands30");
    let (_, s) =
        sim::report::run_into(&sc, &world, &dir, &Default::default(), false).expect("run succeeds");
    let s = s.to_json();
    check_range(&dir);
    let get = |est: &str, k: &str| {
        s["accuracy_by_estimator"][est][k]
            .as_f64()
            .unwrap_or_else(|| panic!("{est}.{k} missing: {s}"))
    };
    let paper_mean = get("paper", "error_mean_deg");
    let (m, sd, fit) = (
        get("bands", "error_mean_deg"),
        get("bands", "error_std_deg"),
        get("bands", "fit_slope"),
    );
    let msg = format!("paper mean {paper_mean:.2}; bands mean {m:.2}, std {sd:.2}, fit {fit:.3}");
    assert!(paper_mean > 4.0, "{msg}");
    assert!(m.abs() <= 0.5, "{msg}");
    assert!(sd <= 2.5, "{msg}");
    assert!((0.9..=1.1).contains(&fit), "{msg}");
    // The controller used the bands estimate.
    assert!((num(&s, "error_mean_deg") - m).abs() < 1e-9, "{msg}");
}
