//! Golden-image regression tests for the pipeline stages (the panels of the
//! paper's Fig. 2) on a small synthetic frame. Compared pixel-exactly with
//! the PNGs in `tests/golden/`; regenerate them (after an intended change,
//! and look at them) with `UPDATE_GOLDEN=1 cargo test -p vision --test golden`.
//! On a mismatch the actual image is written next to the temp dir for
//! inspection.

use image::{DynamicImage, GrayImage, RgbImage};
use std::path::PathBuf;
use vision::synth::{striated, SynthParams};
use vision::{draw_histogram, draw_overlay, estimate_with_stages, EstimatorParams, HoughMethod};

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("golden")
}

fn check(name: &str, actual: DynamicImage) {
    let path = golden_dir().join(format!("{name}.png"));
    if std::env::var_os("UPDATE_GOLDEN").is_some_and(|v| v == "1") {
        std::fs::create_dir_all(golden_dir()).expect("create golden dir");
        actual.save(&path).expect("write golden image");
        return;
    }
    let expected = image::open(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; run with UPDATE_GOLDEN=1 to create it",
            path.display()
        )
    });
    let (a, e) = (actual.to_rgb8(), expected.to_rgb8());
    let differing = if a.dimensions() == e.dimensions() {
        a.pixels().zip(e.pixels()).filter(|(p, q)| p != q).count()
    } else {
        usize::MAX
    };
    if differing != 0 {
        let out = std::env::temp_dir().join(format!("vision_golden_actual_{name}.png"));
        let _ = actual.save(&out);
        panic!(
            "{name}: {differing} pixels differ from {}; actual written to {}",
            path.display(),
            out.display()
        );
    }
}

fn frame() -> GrayImage {
    striated(&SynthParams {
        width: 160,
        height: 120,
        seed: 7,
        angle_deg: [20.0, -15.0],
        split_frac: Some(0.5),
        period_px: 8.0,
        rocks: 1,
        grain_sigma: 3.0,
        ..Default::default()
    })
    .image
}

#[test]
fn golden_stages() {
    let img = frame();
    check("input", DynamicImage::ImageLuma8(img.clone()));
    let params = EstimatorParams::for_size(img.width(), img.height());
    let (est, st) = estimate_with_stages(&img, &params);
    assert!(
        !est.cells.is_empty(),
        "the golden frame should have estimates"
    );
    check(
        "histogram",
        DynamicImage::ImageRgb8(draw_histogram(&st.histogram, est.mask_thresholds, 256, 100)),
    );
    check("mask", DynamicImage::ImageLuma8(st.mask));
    check("bandpass", DynamicImage::ImageLuma8(st.bandpass));
    check("edges", DynamicImage::ImageLuma8(st.edges));
    let mut rgb: RgbImage = DynamicImage::ImageLuma8(img.clone()).to_rgb8();
    draw_overlay(&mut rgb, &est, None, &params);
    check("overlay_fht", DynamicImage::ImageRgb8(rgb));

    let mut acc = params.clone();
    acc.hough.method = HoughMethod::Accumulator;
    let (est, _) = estimate_with_stages(&img, &acc);
    let mut rgb: RgbImage = DynamicImage::ImageLuma8(img).to_rgb8();
    draw_overlay(&mut rgb, &est, None, &acc);
    check("overlay_accumulator", DynamicImage::ImageRgb8(rgb));
}
