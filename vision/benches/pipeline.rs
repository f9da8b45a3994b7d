//! Benchmark: one 640×480 synthetic frame (`vision::bench_frame`) through the
//! whole pipeline, single-threaded, per stage (and the vanishing estimator's
//! azimuth fit on its cells), and the same pipeline built
//! from imageproc (gaussian_blur_f32 ×2, canny, hough::detect_lines per cell)
//! as the peer measured in the same run. The OpenCV peer is
//! `vision/bench/opencv_pipeline.py`; `vision/bench/compare.sh` runs both.
//!
//! Writes the frame as PNG to `$VISION_BENCH_FRAME` (default
//! `<temp dir>/vision_bench_frame.png`) so the OpenCV script times the same
//! pixels. `cargo bench -p vision --bench pipeline`.

// criterion's macros generate undocumented public items.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use image::GrayImage;
use imageproc::hough::{detect_lines, LineDetectionOptions};
use std::hint::black_box;
use std::time::Duration;
use vision::grid::CellLayout;
use vision::{bandpass, canny, estimate, hough, mask, EstimatorParams, HoughMethod};

/// The same pipeline from imageproc building blocks: DoG from two
/// `gaussian_blur_f32`, rescaled to u8, imageproc's Canny, then
/// `detect_lines` (1° bins) on each of the 8×8 cells, keeping the best line.
fn imageproc_pipeline(img: &GrayImage, sigma_low: f32) -> Vec<Option<(f32, u32)>> {
    let low = imageproc::filter::gaussian_blur_f32(img, sigma_low);
    let high = imageproc::filter::gaussian_blur_f32(img, 2.0 * sigma_low);
    let dog = GrayImage::from_fn(img.width(), img.height(), |x, y| {
        let d = low.get_pixel(x, y).0[0] as f32 - high.get_pixel(x, y).0[0] as f32;
        image::Luma([(128.0 + 4.0 * d).clamp(0.0, 255.0) as u8])
    });
    let edges = imageproc::edges::canny(&dog, 40.0, 100.0);
    let (w, h) = (img.width(), img.height());
    let mut out = Vec::with_capacity(64);
    for r in 0..8 {
        for c in 0..8 {
            let (x0, y0) = (c * w / 8, r * h / 8);
            let (x1, y1) = ((c + 1) * w / 8, (r + 1) * h / 8);
            let cell = image::imageops::crop_imm(&edges, x0, y0, x1 - x0, y1 - y0).to_image();
            let lines = detect_lines(
                &cell,
                LineDetectionOptions {
                    vote_threshold: 20,
                    suppression_radius: 8,
                },
            );
            out.push(lines.first().map(|l| (l.r, l.angle_in_degrees)));
        }
    }
    out
}

fn write_frame(img: &GrayImage) {
    let path = std::env::var_os("VISION_BENCH_FRAME")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("vision_bench_frame.png"));
    if let Err(e) = img.save(&path) {
        eprintln!("could not write {}: {e}", path.display());
    } else {
        eprintln!("bench frame written to {}", path.display());
    }
}

fn bench(c: &mut Criterion) {
    let img = vision::bench_frame();
    write_frame(&img);
    let (w, h) = (img.width() as usize, img.height() as usize);
    let params = EstimatorParams::for_size(img.width(), img.height());
    let mut acc_params = params.clone();
    acc_params.hough.method = HoughMethod::Accumulator;

    let mut g = c.benchmark_group("vision_640x480");
    g.sample_size(30)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    g.bench_function("pipeline_fht", |b| {
        b.iter(|| estimate(black_box(&img), &params))
    });
    g.bench_function("pipeline_accumulator", |b| {
        b.iter(|| estimate(black_box(&img), &acc_params))
    });
    // The default (auto) mask with every cue: colour and the horizon of a
    // camera pitched down 20°.
    let rgb = image::RgbImage::from_fn(img.width(), img.height(), |x, y| {
        let v = img.get_pixel(x, y).0[0];
        image::Rgb([v, v, v])
    });
    let model = vision::perspective::CameraModel::from_attitude(
        554.3,
        554.3,
        320.0,
        240.0,
        20f64.to_radians(),
        0.0,
        0.0,
    );
    let cues = vision::FrameCues {
        rgb: Some(&rgb),
        horizon: vision::Horizon::from_camera(&model),
    };
    g.bench_function("pipeline_auto_rgb_horizon", |b| {
        b.iter(|| vision::estimate_with(black_box(&img), &cues, &params))
    });
    let mut paper_params = params.clone();
    paper_params.mask_mode = vision::MaskMode::Paper;
    g.bench_function("pipeline_paper_mask", |b| {
        b.iter(|| estimate(black_box(&img), &paper_params))
    });

    // Stages, each on the previous stage's output.
    let hist = mask::histogram(&img);
    let thr = mask::thresholds(&hist, &params.mask);
    g.bench_function("stage_mask", |b| {
        b.iter(|| {
            let hist = mask::histogram(black_box(&img));
            let t = mask::thresholds(&hist, &params.mask);
            mask::region_mask(&img, t, &params.mask)
        })
    });
    let region = mask::region_mask(&img, thr, &params.mask);
    g.bench_function("stage_dog", |b| {
        b.iter(|| bandpass::dog(black_box(img.as_raw()), w, h, &params.bandpass))
    });
    let bp = bandpass::dog(img.as_raw(), w, h, &params.bandpass);
    g.bench_function("stage_canny", |b| {
        b.iter(|| canny::canny(black_box(&bp), w, h, Some(&region), &params.canny))
    });
    let edges = canny::canny(&bp, w, h, Some(&region), &params.canny);
    let layout = CellLayout::new(w, h, &params.grid);
    let buckets = layout.bucket_edges(&edges);
    for (name, p) in [
        ("stage_hough_fht", &params),
        ("stage_hough_accumulator", &acc_params),
    ] {
        let mut finder = hough::LineFinder::new(&p.hough);
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut n = 0;
                for (i, pts) in buckets.iter().enumerate() {
                    n += usize::from(finder.find(black_box(pts), &layout.rect(i)).is_some());
                }
                n
            })
        });
    }
    // The vanishing estimator's extra work on this frame's cells: the
    // azimuth fit, the fusion over frames and one slope per cell (a camera
    // 20° down, 60° HFOV; the fit's cost grows with the square of the
    // number of lines, not with the image).
    let est = estimate(&img, &params);
    let cam = vision::perspective::CameraModel::from_attitude(
        554.3,
        554.3,
        320.0,
        240.0,
        20f64.to_radians(),
        0.02,
        -0.01,
    );
    let lines: Vec<vision::vanishing::BandLine> = est
        .cells
        .iter()
        .map(|c| vision::vanishing::BandLine {
            u_px: c.u_px,
            v_px: c.v_px,
            angle_rad: c.angle_rad,
            weight: c.confidence,
        })
        .collect();
    eprintln!("vanishing bench: {} lines", lines.len());
    let vparams = vision::vanishing::VanishingParams::default();
    let pparams = vision::perspective::PerspectiveParams::default();
    let mut tracker =
        vision::vanishing::AzimuthTracker::new(vision::vanishing::TrackerParams::default());
    let mut vanishing = |lines: &[vision::vanishing::BandLine]| {
        let fit = vision::vanishing::fit_band_azimuth(&cam, lines, &vparams);
        let az = tracker.update(fit.as_ref(), 0.3);
        let mut n = 0usize;
        if let Some(az) = az {
            for l in lines {
                n += usize::from(
                    vision::perspective::perspective_slope_known_stripe_rad(
                        &cam,
                        l.u_px,
                        l.v_px,
                        l.angle_rad,
                        az,
                        &pparams,
                    )
                    .is_some(),
                );
            }
        }
        n
    };
    g.bench_function("vanishing_fit", |b| b.iter(|| vanishing(black_box(&lines))));
    // All 64 cells with a line: the worst case of the fit.
    let full: Vec<vision::vanishing::BandLine> = (0..64)
        .map(|i| lines[i % lines.len().max(1)])
        .map(|mut l| {
            l.angle_rad += 1e-3;
            l
        })
        .collect();
    if !lines.is_empty() {
        g.bench_function("vanishing_fit_64_lines", |b| {
            b.iter(|| vanishing(black_box(&full)))
        });
    }
    g.bench_function("imageproc_pipeline", |b| {
        b.iter(|| imageproc_pipeline(black_box(&img), params.bandpass.sigma_low_px as f32))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
