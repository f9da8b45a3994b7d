//! Grey clouds (the paper's Fig. 3d failure), on rendered frames of
//! `scenarios/cloudy.toml`: a heavy cloud deck in the snow's grey range
//! with dark ridges, the camera pitched up enough to see it. Estimates are
//! judged against the true horizon of the camera that took the frame.
//! - `sim vision`'s estimator with the histogram mask as the paper has it
//!   (and as the project tunes it) puts estimates on the clouds: at least
//!   15 % of them above the horizon. This checks that the renderer really
//!   makes the failure.
//! - In the closed loop, the share of estimates the controller receives
//!   from above the horizon is measured and printed.

use sim::run::{FrameRecord, Observer};
use tests::{count_above_horizon, frames_along_drive, repo_root};

fn cloudy() -> (sim::config::Scenario, worlds::World) {
    sim::cli::load(&repo_root().join("scenarios/cloudy.toml")).expect("scenario loads")
}

/// `(above, total)` estimates over the frames, with `params`.
fn above_horizon(
    frames: &[(sim::camera::Camera, image::GrayImage)],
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
    let tuned = vision::EstimatorParams::for_size(w, h);
    let mut paper = tuned.clone();
    paper.mask.max_valley_ratio = 1.0;
    paper.mask.largest_by_mass = false;
    for (name, p) in [
        ("tuned histogram mask", &tuned),
        ("paper's histogram mask", &paper),
    ] {
        let (a, t) = above_horizon(&frames, p);
        let share = a as f64 / t.max(1) as f64;
        println!(
            "{name}: {a} of {t} estimates above the horizon ({:.1} %) on {} frames",
            100.0 * share,
            frames.len()
        );
        assert!(t >= 50, "{name}: only {t} estimates");
        assert!(
            share >= 0.15,
            "{name}: {:.1} % above the horizon",
            100.0 * share
        );
    }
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

#[test]
fn closed_loop_estimates_above_the_horizon_are_measured() {
    let (sc, world) = cloudy();
    let mut obs = AboveHorizon { above: 0, total: 0 };
    let res = sim::run::simulate(&sc, &world, &mut obs).expect("run");
    println!(
        "closed loop: {} of {} estimates above the horizon over {} frames",
        obs.above, obs.total, res.frames
    );
    assert!(
        res.frames >= 30 && obs.total >= 300,
        "{} frames, {} estimates",
        res.frames,
        obs.total
    );
}
