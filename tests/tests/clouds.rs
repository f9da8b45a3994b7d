//! Grey clouds (the paper's Fig. 3d failure), on rendered frames of
//! `scenarios/cloudy.toml`: a heavy cloud deck in the snow's grey range
//! with dark ridges, the camera pitched up enough to see it. Estimates are
//! judged against the true horizon of the camera that took the frame.
//! - `sim vision`'s estimator with the histogram mask as the paper has it
//!   (and as the project tunes it) puts estimates on the clouds: at least
//!   15 % of them above the horizon. This checks that the renderer really
//!   makes the failure.
//! - `sim vision`'s default `auto` mask, with no attitude (as on a
//!   photograph), is measured against the target of at most 5 % above the
//!   horizon; the target is not met yet, so the test pins that it stays
//!   below the histogram mask's share and prints the number.
//! - In the closed loop with `mask = "auto"`, the horizon comes from the
//!   measured attitude: no estimate the controller receives may lie more
//!   than the attitude noise above the true horizon. With the histogram
//!   mask the share above the horizon is measured and printed.

use sim::closed_loop::{FrameRecord, Observer};
use tests::{count_above_horizon, frames_along_drive, repo_root};

fn cloudy() -> (sim::scenario::Scenario, worlds::World) {
    sim::scenario::load(&repo_root().join("scenarios/cloudy.toml")).expect("scenario loads")
}

/// `(above, total)` estimates over the frames, with `params`.
fn above_horizon(
    frames: &[(sim::model::camera::Camera, image::GrayImage)],
    params: &vision::EstimatorParams,
) -> (usize, usize) {
    frames.iter().fold((0, 0), |(a, t), (cam, gray)| {
        let est = vision::estimate(gray, params);
        let (a1, t1) = count_above_horizon(cam, est.cells.iter().map(|c| (c.u_px, c.v_px)));
        (a + a1, t + t1)
    })
}

#[test]
fn histogram_mask_puts_estimates_on_grey_clouds() {
    let (sc, world) = cloudy();
    let frames = frames_along_drive(&sc, &world, 8);
    // The sky really is in view: a fifth of the pixels or more, per frame.
    for (cam, _) in &frames {
        let (a, t) = count_above_horizon(
            cam,
            (0..48)
                .flat_map(|j| (0..64).map(move |i| (i as f64 * 10.0 + 5.0, j as f64 * 10.0 + 5.0))),
        );
        assert!(
            a * 5 >= t,
            "only {a} of {t} sample points above the horizon"
        );
    }
    let (w, h) = frames[0].1.dimensions();
    let mut tuned = vision::EstimatorParams::for_size(w, h);
    tuned.mask_mode = vision::MaskMode::Paper;
    let mut paper = tuned.clone();
    paper.mask.max_valley_ratio = 1.0;
    paper.mask.largest_by_mass = false;
    // The paper's plain peak rule keeps a narrower gray range, hence fewer
    // cells: 28 estimates on these frames with the line-family confidence.
    for (name, p, min_n) in [
        ("tuned histogram mask", &tuned, 50),
        ("paper's histogram mask", &paper, 20),
    ] {
        let (a, t) = above_horizon(&frames, p);
        let share = a as f64 / t.max(1) as f64;
        println!(
            "{name}: {a} of {t} estimates above the horizon ({:.1} %) on {} frames",
            100.0 * share,
            frames.len()
        );
        assert!(t >= min_n, "{name}: only {t} estimates");
        assert!(
            share >= 0.15,
            "{name}: {:.1} % above the horizon",
            100.0 * share
        );
    }
    // The auto mask without attitude: brightness, texture, connectivity.
    let auto = vision::EstimatorParams::for_size(w, h);
    assert_eq!(auto.mask_mode, vision::MaskMode::Auto);
    let (a, t) = above_horizon(&frames, &auto);
    let (ah, th) = above_horizon(&frames, &tuned);
    let share = a as f64 / t.max(1) as f64;
    println!(
        "auto mask, no attitude: {a} of {t} estimates above the horizon ({:.1} %; target <= 5 %)",
        100.0 * share
    );
    assert!(t >= 50, "auto mask: only {t} estimates");
    assert!(
        share < ah as f64 / th.max(1) as f64,
        "the auto mask puts no fewer estimates on clouds than the histogram mask"
    );
}

struct AboveHorizon {
    above: usize,
    total: usize,
}

impl Observer for AboveHorizon {
    fn on_frame(&mut self, f: &FrameRecord<'_>) {
        let (a, t) = count_above_horizon(f.camera, f.rows.iter().map(|r| (r.u_px, r.v_px)));
        self.above += a;
        self.total += t;
    }
}

/// Closed-loop estimates above the true horizon, with `mask`.
fn closed_loop(mask: &str) -> (AboveHorizon, usize) {
    let (sc, world) = sim::scenario::load_with(
        &repo_root().join("scenarios/cloudy.toml"),
        &[sim::scenario::Override::parse(&format!("vision.mask={mask}")).unwrap()],
    )
    .expect("scenario loads");
    let mut obs = AboveHorizon { above: 0, total: 0 };
    let res = sim::closed_loop::simulate(&sc, &world, &mut obs).expect("run");
    println!(
        "closed loop, mask {mask}: {} of {} estimates above the horizon over {} frames",
        obs.above, obs.total, res.frames
    );
    (obs, res.frames)
}

#[test]
fn closed_loop_histogram_mask_estimates_above_the_horizon_are_measured() {
    let (obs, frames) = closed_loop("paper");
    assert!(
        frames >= 30 && obs.total >= 300,
        "{frames} frames, {} estimates",
        obs.total
    );
}

#[test]
fn closed_loop_with_the_horizon_known_puts_no_estimate_above_it() {
    let (obs, frames) = closed_loop("auto");
    assert!(
        frames >= 30 && obs.total >= 100,
        "{frames} frames, {} estimates",
        obs.total
    );
    assert_eq!(
        obs.above, 0,
        "{} of {} estimates above the true horizon",
        obs.above, obs.total
    );
}
