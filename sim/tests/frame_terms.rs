//! The fuzzy set each slope line is coloured by, in `frame.png` and the
//! recording, is the set of the controller the run used: with `[control]`
//! breakpoints other than the paper's, the terms carried in
//! [`sim::closed_loop::FrameRecord::terms`] follow the scenario's sets, and
//! differ from the paper's sets on some rows (so the check can fail).
//! Also checks that an annotated frame draws each line in its term's colour.

use sim::closed_loop::{self, FrameRecord, Observer};
use sim::report::figures::{annotated_frame_png, term_rgb, AnnotatedFrame};
use sim::scenario::Override;

#[derive(Default)]
struct Terms {
    /// (slope, term) of every row of every frame.
    seen: Vec<(f64, String)>,
}

impl Observer for Terms {
    fn wants_frame(&self, _t_s: f64) -> bool {
        true
    }
    fn on_frame(&mut self, f: &FrameRecord<'_>) {
        assert_eq!(f.rows.len(), f.terms.len());
        for (r, t) in f.rows.iter().zip(f.terms) {
            self.seen.push((r.slope_rad.to_degrees(), (*t).to_owned()));
        }
    }
}

#[test]
fn frame_terms_follow_the_scenarios_fuzzy_sets() {
    let sets = [
        "control.flat_full_deg=0.5",
        "control.sloped_full_deg=1.0",
        "control.steep_start_deg=1.5",
        "control.steep_full_deg=2.0",
        "duration_s=20.0",
        "camera.width_px=160",
        "camera.height_px=120",
    ];
    let ovs: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let (sc, world) = sim::scenario::load_with(&root.join("scenarios/trial4.toml"), &ovs).unwrap();
    let mut obs = Terms::default();
    closed_loop::simulate(&sc, &world, &mut obs).expect("run");
    let ours = nav::Controller::paper()
        .with_slope_sets(&sc.control.slope_sets())
        .unwrap();
    let paper = nav::Controller::paper();
    let mut differ = 0;
    for (slope_deg, term) in &obs.seen {
        assert_eq!(
            term,
            ours.input_term(*slope_deg),
            "slope {slope_deg:.2} deg"
        );
        if term != paper.input_term(*slope_deg) {
            differ += 1;
        }
    }
    assert!(obs.seen.len() > 100, "only {} rows seen", obs.seen.len());
    assert!(
        differ * 10 > obs.seen.len(),
        "only {differ} of {} rows fall in another set under the paper's breakpoints",
        obs.seen.len()
    );
}

#[test]
fn annotated_frames_draw_each_line_in_its_terms_colour() {
    let (w, h) = (160u32, 120u32);
    let terms = [
        "Positive Steep",
        "Positive Sloped",
        "Flat",
        "Negative Sloped",
        "Negative Steep",
    ];
    let rows: Vec<closed_loop::EstimateRow> = terms
        .iter()
        .enumerate()
        .map(|(i, _)| closed_loop::EstimateRow {
            t_s: 0.0,
            frame: 0,
            row: 5,
            col: i,
            u_px: 20.0 + 30.0 * i as f64,
            v_px: 80.0,
            image_angle_rad: 0.0,
            slope_rad: 0.0,
            paper_slope_rad: 0.0,
            perspective_slope_rad: 0.0,
            bands_slope_rad: 0.0,
            vanishing_slope_rad: 0.0,
            vanishing_azimuth_rad: 0.0,
            truth_rad: 0.0,
            range_m: 5.0,
            confidence: 1.0,
        })
        .collect();
    let png = annotated_frame_png(&AnnotatedFrame {
        t_s: 0.0,
        gray: image::GrayImage::new(w, h),
        rows,
        terms: terms.iter().map(|t| (*t).to_owned()).collect(),
        grid_cols: 8,
        command_deg_s: None,
        roll_deg: 0.0,
    })
    .unwrap();
    let img = image::load_from_memory(&png).unwrap().to_rgb8();
    for (i, t) in terms.iter().enumerate() {
        let px = img.get_pixel(20 + 30 * i as u32, 80).0;
        assert_eq!(px, term_rgb(t), "{t}");
    }
}
