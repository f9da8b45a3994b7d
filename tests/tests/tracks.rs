//! Snow tracks (the paper's Fig. 3e failure) and the rover's own tracks.
//! - On two traverses with three tracks crossing the view each
//!   (`scenarios/traverse_tracks.toml`, the one the detector was developed
//!   on, and `scenarios/traverse_tracks_b.toml`, other tracks on another
//!   part of the course), the tracks cost visibly (error std ≥ 1.15× that
//!   of the same traverse with the world's tracks removed, detector off)
//!   for the paper's estimator (image angle minus roll) and the project's
//!   (`perspective`, and `bands` with the bands' azimuth given), which
//!   checks that the rendered tracks really fool them.
//! - With the track detector on, each one's error std with tracks is at
//!   most 1.1× that of the same traverse without tracks, with the detector
//!   off there and with it on.
//! - A rover with `leaves_tracks` sees its own ruts when its path comes back
//!   in front of it, and a later run sharing the track set sees them too;
//!   frames that cannot see them are bit-identical to a run without tracks.

use rayon::prelude::*;
use sim::closed_loop::{FrameRecord, Observer};
use tests::{out_dir, repo_root, run_edited};

/// Error std (deg) and estimate count of `estimator` in a run's summary.
fn std_of(s: &sim::report::summary::Summary, estimator: &str) -> (f64, u64) {
    let a = &s.accuracy_by_estimator[estimator];
    (a.error_std_deg.expect("error_std_deg"), a.n as u64)
}

/// The two tracks traverses: the one the detector was developed on, and a
/// second layout of other tracks (other widths, gauges and darkness) on
/// another part of the course.
const LAYOUTS: [&str; 2] = [
    "scenarios/traverse_tracks.toml",
    "scenarios/traverse_tracks_b.toml",
];

/// Error std (deg) of `estimator` on one tracks traverse (`LAYOUTS`), in
/// four runs: the same traverse with the world's tracks removed, detector
/// off (the default) and on; with the tracks, detector on and off. The
/// runs are made once per layout and shared by the tests.
fn traverse_stds(layout: usize, estimator: &str) -> [f64; 4] {
    static RUNS: [std::sync::OnceLock<Vec<sim::report::summary::Summary>>; 2] =
        [std::sync::OnceLock::new(), std::sync::OnceLock::new()];
    let path = LAYOUTS[layout];
    let runs = RUNS[layout].get_or_init(|| {
        RUN_SET
            .par_iter()
            .map(|&(label, tracks, detector)| {
                let (mut sc, _) = sim::scenario::load(&repo_root().join(path)).expect("scenario");
                if !tracks {
                    sc.world.tracks.clear();
                }
                sc.vision.track_detector = detector;
                // Fills the `bands` column as well; the paper's estimator
                // (the one the scenario uses) ignores it.
                sc.vision.striation_azimuth_deg = Some(90.0);
                let dir = out_dir(&format!(
                    "tracks-{layout}-{}",
                    label.replace([' ', ','], "_")
                ));
                run_edited(&sc, &dir)
            })
            .collect()
    });
    let out: Vec<(f64, u64)> = runs.iter().map(|s| std_of(s, estimator)).collect();
    for ((label, ..), (sd, n)) in RUN_SET.iter().zip(&out) {
        println!("{path}, {estimator}, {label}: error std {sd:.3} deg over {n} estimates");
        assert!(
            *n >= 500,
            "{path}, {estimator}, {label}: only {n} estimates"
        );
    }
    let [base, base_on, on, off] = [out[0].0, out[1].0, out[2].0, out[3].0];
    println!(
        "{path}, {estimator}: tracks cost: detector on {:.2}x the std without tracks \
         ({:.2}x with the detector on there too), detector off {:.2}x",
        on / base,
        on / base_on,
        off / base
    );
    [base, base_on, on, off]
}

/// (label, with the world's tracks, track detector) of the four runs.
const RUN_SET: [(&str, bool, bool); 4] = [
    ("no tracks", false, false),
    ("no tracks, detector on", false, true),
    ("tracks, detector on", true, true),
    ("tracks, detector off", true, false),
];

#[test]
fn tracks_fool_the_estimators() {
    for (layout, at) in LAYOUTS.iter().enumerate() {
        for estimator in ["paper", "perspective", "bands"] {
            let [base, _, _, off] = traverse_stds(layout, estimator);
            assert!(
                off >= 1.15 * base,
                "{at}, {estimator}, detector off: {off:.3} vs {base:.3} deg: the tracks do not fool it"
            );
        }
    }
}

#[test]
fn track_detector_meets_the_target_for_every_estimator() {
    for (layout, at) in LAYOUTS.iter().enumerate() {
        for estimator in ["paper", "perspective", "bands"] {
            let [base, base_on, on, _] = traverse_stds(layout, estimator);
            assert!(
                on <= 1.1 * base,
                "{at}, {estimator}, detector on: {on:.3} vs {base:.3} deg without tracks"
            );
            assert!(
                on <= 1.1 * base_on,
                "{at}, {estimator}, detector on: {on:.3} vs {base_on:.3} deg without tracks \
                 and the detector on"
            );
        }
    }
}

/// Keeps every frame's gray image.
struct Frames(Vec<image::GrayImage>);

impl Observer for Frames {
    fn on_frame(&mut self, f: &FrameRecord<'_>) {
        self.0.push(f.frame.gray.clone());
    }
}

/// Pixels darker by more than 20 gray levels in `a` than in `b`.
fn darker(a: &image::GrayImage, b: &image::GrayImage) -> usize {
    a.as_raw()
        .iter()
        .zip(b.as_raw())
        .filter(|(x, y)| i32::from(**y) - i32::from(**x) > 20)
        .count()
}

/// A loop on the flat world: east, then back west 3 m to the north, the
/// outbound ruts in view on the left of the way back.
fn loop_scenario(leaves: bool) -> (sim::scenario::Scenario, worlds::World) {
    let (mut sc, _) =
        sim::scenario::load(&repo_root().join("scenarios/traverse.toml")).expect("scenario");
    let flat =
        sim::scenario::load_world(&repo_root().join("worlds/presets/flat.toml")).expect("flat");
    let world = worlds::World::new(flat).expect("world");
    sc.world = world.spec().clone();
    sc.start = sim::scenario::StartPose {
        x_m: 10.0,
        y_m: 20.0,
        heading_rad: 0.0,
    };
    sc.duration_s = 40.0;
    sc.rover.leaves_tracks = leaves;
    sc.drive = Some(sim::scenario::DriveParams {
        waypoints_m: vec![[22.0, 20.0], [25.0, 21.5], [22.0, 23.0], [8.0, 23.0]],
        lookahead_m: 2.0,
    });
    (sc, world)
}

#[test]
fn rover_sees_its_own_tracks_and_a_later_run_sees_them_too() {
    let (with, world) = loop_scenario(true);
    let (without, _) = loop_scenario(false);
    let mut a = Frames(Vec::new());
    let mut b = Frames(Vec::new());
    let mut shared = world.empty_tracks();
    sim::closed_loop::simulate_with_tracks(&with, &world, &mut shared, &mut a).expect("run");
    sim::closed_loop::simulate(&without, &world, &mut b).expect("run");
    assert_eq!(a.0.len(), b.0.len());
    assert!(a.0.len() >= 30, "{} frames", a.0.len());
    assert!(
        shared.segment_count() > 40,
        "{} segments",
        shared.segment_count()
    );
    // Outbound: the ruts are behind the camera.
    for k in 0..8 {
        assert_eq!(a.0[k], b.0[k], "frame {k} differs before the turn");
    }
    // On the way back the outbound ruts are in view.
    let seen: Vec<usize> = (0..a.0.len()).map(|k| darker(&a.0[k], &b.0[k])).collect();
    let frames_seeing = seen.iter().filter(|&&n| n > 500).count();
    println!("pixels darkened by own tracks per frame: {seen:?}");
    assert!(
        frames_seeing >= 5,
        "only {frames_seeing} frames see the tracks: {seen:?}"
    );

    // A later run on the same track set, driving the outbound line again
    // without leaving tracks, sees the first run's ruts from its first frame.
    let (mut again, _) = loop_scenario(false);
    again.duration_s = 3.0;
    let mut c = Frames(Vec::new());
    let mut d = Frames(Vec::new());
    sim::closed_loop::simulate_with_tracks(&again, &world, &mut shared, &mut c).expect("run");
    sim::closed_loop::simulate(&again, &world, &mut d).expect("run");
    let n = darker(&c.0[0], &d.0[0]);
    println!("later run, first frame: {n} pixels darkened by the earlier run's tracks");
    assert!(n > 2000, "{n} pixels");
}
