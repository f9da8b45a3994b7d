//! The accuracy study of Fig. 5 on the scripted traverse, for both
//! estimators, checked from `estimates.csv` and `summary.json`:
//! - paper mode (image angle minus roll): r > 0.9, |mean error| ≤ 0.5°,
//!   error std < 3°, fit slope in 0.7-1.0, truth range ≥ 15°;
//! - perspective mode: fit slope 0.95-1.05, error std ≤ 1.5°, r ≥ 0.97;
//! - bands turned 30° off the view: the paper's estimator reads the heading
//!   as slope (mean error > 4°), the known-bands estimator does not
//!   (|mean| ≤ 0.5°, std ≤ 2.5°, fit 0.9-1.1).

use tests::{out_dir, run_edited, run_scenario, Csv};

fn check_range(dir: &std::path::Path) {
    let c = Csv::read(&dir.join("estimates.csv"));
    let (lo, hi) = c.finite_range("truth_deg");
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
    let dir = out_dir("traverse_bands30");
    let s = run_edited(&sc, &dir);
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

/// Turning a world and its drive together leaves the accuracy alone: level
/// snow seen by a camera pitched down 35° (so that the grain is resolved
/// in the near cells), the drive square across the bands, with the bands
/// along a world axis and at 135° and 37° to it. Judged by the share of
/// gross errors (over 3°) among the `perspective` estimates, at most 1 %
/// at every azimuth: the error std moves by a degree or two with a single
/// stray line (one −59° line in 828 makes it 2.1° at 90°). Before the grain
/// lattice turned with the bands, its diagonals gave an error std of 8.6°
/// at 135° against 0.5° at 90°.
#[test]
fn accuracy_does_not_depend_on_the_band_azimuth() {
    use rayon::prelude::*;
    let gross_at = |azimuth_deg: f64| -> (usize, usize, f64) {
        let (mut sc, _) = sim::scenario::load(&tests::repo_root().join("scenarios/traverse.toml"))
            .expect("scenario");
        sc.world = worlds::WorldSpec {
            size_m: [120.0, 120.0],
            cell_m: 0.25,
            texture: worlds::TextureParams {
                stripe_direction_deg: azimuth_deg,
                meander_amplitude_m: 0.05,
                meander_wavelength_m: 30.0,
                ..Default::default()
            },
            ..sc.world.clone()
        };
        sc.world.hills.clear();
        sc.world.tracks.clear();
        sc.camera.pitch_down_deg = 35.0;
        // Across the bands: the heading is the stripe direction minus 90°,
        // from 25 m before the centre to 40 m past it.
        let h = (azimuth_deg - 90.0).to_radians();
        let (c, s) = (h.cos(), h.sin());
        let at = |t: f64| [60.0 + c * t, 60.0 + s * t];
        sc.start = sim::scenario::StartPose {
            x_m: at(-25.0)[0],
            y_m: at(-25.0)[1],
            heading_rad: h,
        };
        sc.drive = Some(sim::scenario::DriveParams {
            waypoints_m: vec![at(0.0), at(40.0)],
            lookahead_m: 2.5,
        });
        sc.vision.striation_azimuth_deg = Some(azimuth_deg);
        let dir = out_dir(&format!("azimuth-{azimuth_deg}"));
        let summary = run_edited(&sc, &dir);
        let c = Csv::read(&dir.join("estimates.csv"));
        let errors: Vec<f64> = c
            .col("perspective_slope_deg")
            .iter()
            .zip(c.col("truth_deg"))
            .map(|(e, t)| e - t)
            .filter(|d| d.is_finite())
            .collect();
        let gross = errors.iter().filter(|d| d.abs() > 3.0).count();
        let sd = summary.accuracy_by_estimator["perspective"]
            .error_std_deg
            .expect("error std");
        (gross, errors.len(), sd)
    };
    let runs: Vec<(f64, (usize, usize, f64))> = [90.0, 135.0, 37.0]
        .par_iter()
        .map(|&az| (az, gross_at(az)))
        .collect();
    for (az, (gross, n, sd)) in &runs {
        println!(
            "bands at {az} deg: {gross} of {n} perspective estimates off by more than 3 deg \
             (error std {sd:.3} deg)"
        );
        assert!(*n >= 300, "bands at {az} deg: only {n} estimates");
        assert!(
            100 * gross <= *n,
            "bands at {az} deg: {gross} of {n} estimates off by more than 3 deg"
        );
    }
}

/// A drive along a hillside that fills the view: one round hill 8 m high
/// and 100 m across, the drive 25 m from its top, square across the bands,
/// the rover rolling up to 14° with it. No cell sees level ground, so the
/// vanishing point must be looked for on the plane the rover stands on:
/// on the level horizon alone a minority of cells agreed on azimuths
/// 35-45° off, and `vanishing` gave r 0.003, mean error +9.4° (`bands`,
/// told the azimuth: r 0.97, std 0.76°). Checks `vanishing` against
/// `bands` on the same frames.
#[test]
fn vanishing_point_on_a_hillside_that_fills_the_view() {
    let (mut sc, _) =
        sim::scenario::load(&tests::repo_root().join("scenarios/traverse.toml")).expect("scenario");
    sc.world = worlds::WorldSpec {
        size_m: [200.0, 200.0],
        cell_m: 0.25,
        hills: vec![worlds::Hill {
            center_m: [100.0, 125.0],
            semi_axes_m: [50.0, 50.0],
            height_m: 8.0,
            rotation_rad: 0.0,
        }],
        texture: worlds::TextureParams {
            meander_amplitude_m: 0.05,
            meander_wavelength_m: 30.0,
            ..Default::default()
        },
        ..sc.world.clone()
    };
    sc.world.tracks.clear();
    sc.start = sim::scenario::StartPose {
        x_m: 68.0,
        y_m: 100.0,
        heading_rad: 0.0,
    };
    sc.drive = Some(sim::scenario::DriveParams {
        waypoints_m: vec![[100.0, 100.0], [135.0, 100.0]],
        lookahead_m: 2.5,
    });
    sc.vision.striation_azimuth_deg = Some(90.0);
    let dir = out_dir("hillside");
    let s = run_edited(&sc, &dir);
    let get = |est: &str| {
        let a = &s.accuracy_by_estimator[est];
        (
            a.n,
            a.correlation.expect("r"),
            a.error_mean_deg.expect("mean"),
            a.error_std_deg.expect("std"),
        )
    };
    let (nb, rb, mb, sb) = get("bands");
    let (nv, rv, mv, sv) = get("vanishing");
    println!("bands: n {nb}, r {rb:.3}, mean {mb:+.2}, std {sb:.2} deg");
    println!("vanishing: n {nv}, r {rv:.3}, mean {mv:+.2}, std {sv:.2} deg");
    let truth_min = s.accuracy_by_estimator["bands"]
        .truth_min_deg
        .expect("truth");
    assert!(
        truth_min <= -12.0,
        "the drive never rolls far: {truth_min:.1} deg"
    );
    assert!(
        nv * 10 >= nb * 9,
        "vanishing {nv} estimates against {nb} for bands"
    );
    assert!(rv >= 0.8, "vanishing r {rv:.3}");
    assert!(mv.abs() <= 2.0, "vanishing mean error {mv:+.2} deg");
    assert!(sv <= 4.0, "vanishing error std {sv:.2} deg");
}
