//! Two band families (`scenarios/winding_crossed.toml`: bands at 90° and
//! 135° on the winding drive), from `summary.json`, `estimates.csv` and
//! `path.csv`: the `bands` estimator told both azimuths
//! (`vision.second_striation_azimuth_deg`, `vision::crossed`) against the
//! same estimator told only the first, and the `vanishing` estimator looking
//! for two vanishing points (`vision.vanishing_families = 2`) against one.
//! Checked:
//! - `bands` over the whole drive, with both azimuths: r ≥ 0.78, fit
//!   0.8-1.2, |mean| ≤ 0.5°, error std ≤ 3.0° and at most a quarter of the
//!   one-family std, with at least 60 % of the one-family estimate count;
//! - `bands` where the heading is 60-64° from across the first family
//!   (either way), error std ≤ 2.0° over at least 500 estimates;
//! - `vanishing` with two families: r ≥ 0.55, error std ≤ 4.5° and at most
//!   60 % of its one-family std, |mean| ≤ 1°, with at least 60 % of its
//!   one-family estimate count.
//!
//! Not met, and said so in the README: the winding-drive targets of one
//! family (r ≥ 0.93, std ≤ 2.0°) over the whole drive; the fit slope is
//! below 1 (lines are given the wrong family where neither level ground nor
//! the rover's plane is a fair guess at the ground in view).
//!
//! The drive is scripted: both runs follow the same path. The one-family
//! numbers come from lines whose truth spread differs from the two-family
//! run's (the estimators keep different lines), so they compare the
//! estimators, not the same estimates.

use tests::{out_dir, pair_stats, run_scenario_with, Csv};

fn acc_of(s: &serde_json::Value, est: &str, k: &str) -> f64 {
    s["accuracy_by_estimator"][est][k]
        .as_f64()
        .unwrap_or_else(|| panic!("accuracy_by_estimator.{est}.{k} missing: {s}"))
}

fn acc(s: &serde_json::Value, k: &str) -> f64 {
    acc_of(s, "bands", k)
}

#[test]
fn two_known_families_remove_the_leak_of_one() {
    let one_dir = out_dir("crossed_one_family");
    let two_dir = out_dir("crossed_two_families");
    let one = run_scenario_with(
        "scenarios/winding_crossed.toml",
        &one_dir,
        false,
        &["vision.estimator=bands"],
    );
    let two = run_scenario_with(
        "scenarios/winding_crossed.toml",
        &two_dir,
        false,
        &[
            "vision.estimator=bands",
            "vision.second_striation_azimuth_deg=135",
            "vision.vanishing_families=2",
        ],
    );
    let one = serde_json::to_value(&one).expect("summary");
    let two = serde_json::to_value(&two).expect("summary");
    let show = |s: &serde_json::Value| {
        format!(
            "n {}, r {:.3}, fit {:.3}, mean {:.2}, std {:.2}",
            acc(s, "n"),
            acc(s, "correlation"),
            acc(s, "fit_slope"),
            acc(s, "error_mean_deg"),
            acc(s, "error_std_deg")
        )
    };
    let msg = format!("one family: {}; two families: {}", show(&one), show(&two));
    eprintln!("{msg}");
    assert!(acc(&two, "correlation") >= 0.78, "{msg}");
    assert!((0.8..=1.2).contains(&acc(&two, "fit_slope")), "{msg}");
    assert!(acc(&two, "error_mean_deg").abs() <= 0.5, "{msg}");
    assert!(acc(&two, "error_std_deg") <= 3.0, "{msg}");
    assert!(
        acc(&two, "error_std_deg") <= 0.25 * acc(&one, "error_std_deg"),
        "{msg}"
    );
    assert!(acc(&two, "n") >= 0.6 * acc(&one, "n"), "{msg}");

    // By the heading's angle from across the first family (east-west).
    let path = Csv::read(&two_dir.join("path.csv"));
    let est = Csv::read(&two_dir.join("estimates.csv"));
    let heading_at = |t: f64| {
        let ts = path.col("t_s");
        let i = ts.partition_point(|&x| x < t - 1e-9).min(ts.len() - 1);
        path.col("heading_deg")[i]
    };
    let mut far = Vec::new();
    for i in 0..est.len {
        let (b, t) = (est.col("bands_slope_deg")[i], est.col("truth_deg")[i]);
        if !b.is_finite() || !t.is_finite() {
            continue;
        }
        let h = heading_at(est.col("t_s")[i]).rem_euclid(180.0);
        if h.min(180.0 - h) >= 60.0 {
            far.push((t, b));
        }
    }
    let (n, _, _, mean, std) = pair_stats(&far);
    let msg =
        format!("heading 60-64° from across the first family: n {n}, mean {mean:.2}, std {std:.2}");
    eprintln!("{msg}");
    assert!(n >= 500, "{msg}");
    assert!(std <= 2.0, "{msg}");

    let v = |s: &serde_json::Value, k: &str| acc_of(s, "vanishing", k);
    let msg = format!(
        "vanishing, one family: r {:.3}, std {:.2}; two: n {}, r {:.3}, fit {:.3}, mean {:.2}, std {:.2}",
        v(&one, "correlation"),
        v(&one, "error_std_deg"),
        v(&two, "n"),
        v(&two, "correlation"),
        v(&two, "fit_slope"),
        v(&two, "error_mean_deg"),
        v(&two, "error_std_deg")
    );
    eprintln!("{msg}");
    assert!(v(&two, "correlation") >= 0.55, "{msg}");
    assert!(v(&two, "error_std_deg") <= 4.5, "{msg}");
    assert!(
        v(&two, "error_std_deg") <= 0.6 * v(&one, "error_std_deg"),
        "{msg}"
    );
    assert!(v(&two, "error_mean_deg").abs() <= 1.0, "{msg}");
    assert!(
        v(&two, "n") >= 0.6 * v(&one, "n"),
        "{msg}; one family n {}",
        v(&one, "n")
    );
}
