//! Developer tool: times the pipeline once on large and degenerate synthetic
//! frames (4000×3000, 1×4000, 4000×1, uniform) to check they stay quick.
//! `cargo run -p vision --release --example big_frame`.

use std::time::Instant;
use vision::synth::{striated, SynthParams};

fn main() {
    let cases = [(4000, 3000), (1920, 1080), (1, 4000), (4000, 1), (3, 3)];
    for (w, h) in cases {
        let img = striated(&SynthParams {
            width: w,
            height: h,
            period_px: 24.0 * w as f64 / 640.0,
            ..Default::default()
        })
        .image;
        for method in [vision::HoughMethod::Fast, vision::HoughMethod::Accumulator] {
            let mut p = vision::EstimatorParams::for_size(w, h);
            p.hough.method = method;
            let t = Instant::now();
            let est = vision::estimate(&img, &p);
            println!(
                "{w}x{h} {method:?}: {} cells in {:.1} ms",
                est.cells.len(),
                t.elapsed().as_secs_f64() * 1e3
            );
        }
    }
    let uni = image::GrayImage::from_pixel(4000, 3000, image::Luma([200]));
    let t = Instant::now();
    let est = vision::estimate(&uni, &vision::EstimatorParams::for_size(4000, 3000));
    println!(
        "uniform 4000x3000: {} cells in {:.1} ms",
        est.cells.len(),
        t.elapsed().as_secs_f64() * 1e3
    );
}
