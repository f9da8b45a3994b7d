//! Accuracy off the across-the-bands heading, on the scripted winding drive
//! (`scenarios/winding.toml`), checked from `estimates.csv`, `path.csv` and
//! `summary.json`:
//! - the drive's heading ranges at least ±60° from across the bands, over
//!   ground truth of both signs;
//! - `vanishing` (the bands' direction found in the frame): r ≥ 0.93, fit
//!   0.9-1.1, |mean| ≤ 0.5°, std ≤ 2.0°, with at least 70 % of the paper
//!   estimator's estimate count;
//! - `bands` (the direction known): the same targets;
//! - `paper` is printed as measured.
//!
//! One run serves every check: the drive is scripted, so the estimator in
//! use does not change the path, and every row carries every estimate.

use tests::{out_dir, run_scenario, Csv};

fn acc(s: &serde_json::Value, est: &str, k: &str) -> f64 {
    s["accuracy_by_estimator"][est][k]
        .as_f64()
        .unwrap_or_else(|| panic!("accuracy_by_estimator.{est}.{k} missing: {s}"))
}

fn line(s: &serde_json::Value, est: &str) -> String {
    format!(
        "{est}: n {}, r {:.3}, fit {:.3}, mean {:.2}, std {:.2}",
        acc(s, est, "n"),
        acc(s, est, "correlation"),
        acc(s, est, "fit_slope"),
        acc(s, est, "error_mean_deg"),
        acc(s, est, "error_std_deg")
    )
}

fn meets_targets(s: &serde_json::Value, est: &str, paper_n: f64) {
    let msg = line(s, est);
    let n = acc(s, est, "n");
    assert!(n >= 0.7 * paper_n, "{msg}; paper n {paper_n}");
    assert!(acc(s, est, "correlation") >= 0.93, "{msg}");
    assert!(
        (0.9..=1.1).contains(&acc(s, est, "fit_slope")),
        "{msg}"
    );
    assert!(acc(s, est, "error_mean_deg").abs() <= 0.5, "{msg}");
    assert!(acc(s, est, "error_std_deg") <= 2.0, "{msg}");
}

#[test]
fn winding_drive_vanishing_and_bands_meet_the_targets() {
    let dir = out_dir("winding");
    let s = run_scenario("scenarios/winding.toml", &dir, false);
    assert_eq!(s["outcome"], "completed", "{s}");
    assert_eq!(s["estimator"], "vanishing", "{s}");

    // The drive: heading at least ±60° from east (across the north-south bands).
    let path = Csv::read(&dir.join("path.csv"));
    let h = path.col("heading_deg");
    let (lo, hi) = h
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    assert!(lo <= -60.0 && hi >= 60.0, "heading only {lo:.1} to {hi:.1} deg");

    // Ground truth of both signs, and a vanishing column in the CSV that
    // matches the summary.
    let est = Csv::read(&dir.join("estimates.csv"));
    let truth = est.col("truth_deg");
    let rising = truth.iter().filter(|t| **t >= 5.0).count();
    let falling = truth.iter().filter(|t| **t <= -5.0).count();
    assert!(
        rising >= 100 && falling >= 100,
        "{rising} estimates of truth >= 5 deg, {falling} <= -5 deg"
    );
    let v = est.col("vanishing_slope_deg");
    let n_csv = v
        .iter()
        .zip(truth)
        .filter(|(v, t)| v.is_finite() && t.is_finite())
        .count();
    assert_eq!(n_csv as f64, acc(&s, "vanishing", "n"));
    // The controller's column is the vanishing one.
    let used = est.col("slope_deg");
    assert!(used
        .iter()
        .zip(v)
        .all(|(a, b)| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())));

    let paper_n = acc(&s, "paper", "n");
    assert!(paper_n > 3000.0, "only {paper_n} paper estimates");
    eprintln!("{}", line(&s, "paper"));
    eprintln!("{}", line(&s, "perspective"));
    eprintln!("{}", line(&s, "bands"));
    eprintln!("{}", line(&s, "vanishing"));
    meets_targets(&s, "vanishing", paper_n);
    meets_targets(&s, "bands", paper_n);
}
