//! Grey clouds (the paper's Fig. 3d failure), on rendered frames of
//! `scenarios/cloudy.toml`: a heavy cloud deck in the snow's grey range
//! with dark ridges, the camera pitched up enough to see it. Estimates are
//! judged against the true horizon of the camera that took the frame.
//! - `sim vision`'s estimator with the histogram mask as the paper has it
//!   (and as the project tunes it) puts estimates on the clouds: at least
//!   15 % of them above the horizon. This checks that the renderer really
//!   makes the failure.
//! - `sim vision`'s default `auto` mask, with no attitude (as on a
//!   photograph), must put at most 5 % of its estimates above the horizon
//!   on the scenario's frames. On seven more drives through the same world
//!   (other lines, headings and camera pitches, none of which the mask was
//!   looked at on) the share above the horizon is measured and printed, and
//!   the share whose cell centre shows sky (a ray that hits no terrain) must
//!   stay at most 5 %; the rest of what lies above the horizon are hills
//!   that rise above it. The column scan of the mask is what removes the
//!   clouds: both tests also run with it off and print the result; the
//!   second requires the scan to remove at least half of at least 100 sky
//!   estimates.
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
    frames: &[(sim::model::camera::Camera, sim::render::Frame)],
    params: &vision::EstimatorParams,
) -> (usize, usize) {
    frames.iter().fold((0, 0), |(a, t), (cam, frame)| {
        let est = vision::estimate(&frame.gray, params);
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
    let (w, h) = frames[0].1.gray.dimensions();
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
    // The auto mask without attitude: brightness, texture, connectivity
    // and the column scan.
    let auto = vision::EstimatorParams::for_size(w, h);
    assert_eq!(auto.mask_mode, vision::MaskMode::Auto);
    assert!(auto.terrain.column_scan_without_horizon);
    let (a, t) = above_horizon(&frames, &auto);
    let mut no_scan = auto.clone();
    no_scan.terrain.column_scan_without_horizon = false;
    let (an, tn) = above_horizon(&frames, &no_scan);
    let share = a as f64 / t.max(1) as f64;
    println!(
        "auto mask, no attitude: {a} of {t} estimates above the horizon ({:.1} %; target <= 5 %); \
         without the column scan {an} of {tn} ({:.1} %)",
        100.0 * share,
        100.0 * an as f64 / tn.max(1) as f64
    );
    assert!(t >= 50, "auto mask: only {t} estimates");
    assert!(
        share <= 0.05,
        "auto mask, no attitude: {:.1} % of the estimates above the horizon (at most 5 %)",
        100.0 * share
    );
}

/// Per drive: `(above the horizon, centre on sky, total)` estimates of the
/// auto mask without attitude, over `n` frames, with the column scan on
/// and off.
fn sky_counts(overrides: &[&str], n: usize) -> [(usize, usize, usize); 2] {
    let ov: Vec<_> = overrides
        .iter()
        .map(|s| sim::scenario::Override::parse(s).expect("override"))
        .collect();
    let (sc, world) = sim::scenario::load_with(&repo_root().join("scenarios/cloudy.toml"), &ov)
        .expect("scenario loads");
    let frames = frames_along_drive(&sc, &world, n);
    let (w, h) = frames[0].1.gray.dimensions();
    let on = vision::EstimatorParams::for_size(w, h);
    let mut off = on.clone();
    off.terrain.column_scan_without_horizon = false;
    [on, off].map(|p| {
        frames.iter().fold((0, 0, 0), |(a, s, t), (cam, frame)| {
            let depth = &frame.depth_m;
            let est = vision::estimate(&frame.gray, &p);
            let (a1, t1) = count_above_horizon(cam, est.cells.iter().map(|c| (c.u_px, c.v_px)));
            let s1 = est
                .cells
                .iter()
                .filter(|c| {
                    let (x, y) = (c.u_px as usize, c.v_px as usize);
                    !depth[y.min(h as usize - 1) * w as usize + x.min(w as usize - 1)].is_finite()
                })
                .count();
            (a + a1, s + s1, t + t1)
        })
    })
}

#[test]
fn auto_mask_without_attitude_on_other_cloudy_drives() {
    let drives: [(&str, &[&str]); 7] = [
        (
            "east, y = 15",
            &[
                "start.y_m=15.0",
                "drive.waypoints_m=[[60.0,15.0],[120.0,15.0]]",
            ],
        ),
        (
            "east, y = 45",
            &[
                "start.y_m=45.0",
                "drive.waypoints_m=[[60.0,45.0],[120.0,45.0]]",
            ],
        ),
        (
            "north-east diagonal",
            &[
                "start.y_m=10.0",
                "start.heading_deg=20.0",
                "drive.waypoints_m=[[60.0,27.0],[120.0,50.0]]",
            ],
        ),
        (
            "west, y = 30",
            &[
                "start.x_m=140.0",
                "start.heading_deg=180.0",
                "drive.waypoints_m=[[100.0,30.0],[20.0,30.0]]",
            ],
        ),
        (
            "east, camera pitched down 4 deg",
            &["camera.pitch_down_deg=4.0"],
        ),
        (
            "east, camera pitched down 12 deg",
            &["camera.pitch_down_deg=12.0"],
        ),
        (
            "west, y = 20, pitched down 5 deg",
            &[
                "start.x_m=140.0",
                "start.y_m=20.0",
                "start.heading_deg=180.0",
                "camera.pitch_down_deg=5.0",
                "drive.waypoints_m=[[100.0,20.0],[20.0,20.0]]",
            ],
        ),
    ];
    let mut sum = [(0, 0, 0); 2];
    for (name, ov) in drives {
        let c = sky_counts(ov, 8);
        println!(
            "{name}: column scan on: {} above the horizon, {} on sky, of {}; off: {}, {}, of {}",
            c[0].0, c[0].1, c[0].2, c[1].0, c[1].1, c[1].2
        );
        for (s, x) in sum.iter_mut().zip(c) {
            *s = (s.0 + x.0, s.1 + x.1, s.2 + x.2);
        }
    }
    let pct = |a: usize, t: usize| 100.0 * a as f64 / t.max(1) as f64;
    let ([a, s, t], [ao, so, to]) = (
        [sum[0].0, sum[0].1, sum[0].2],
        [sum[1].0, sum[1].1, sum[1].2],
    );
    println!(
        "7 drives, 56 frames, auto mask without attitude: {a} of {t} estimates above the horizon \
         ({:.1} %; target <= 5 %), {s} with the cell centre on sky ({:.1} %); without the column \
         scan {ao} ({:.1} %) and {so} ({:.1} %) of {to}",
        pct(a, t),
        pct(s, t),
        pct(ao, to),
        pct(so, to)
    );
    assert!(t >= 7 * 100, "only {t} estimates on 56 frames");
    assert!(
        pct(s, t) <= 5.0,
        "{:.1} % of the estimates have their centre on sky",
        pct(s, t)
    );
    assert!(
        so >= 100 && 2 * s <= so,
        "the column scan removes fewer than half of the sky estimates ({so} -> {s})"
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
