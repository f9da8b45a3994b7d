//! Accuracy of the whole pipeline on synthetic striated frames with known
//! angles (vision::synth): median and 90th-percentile angle error, coverage
//! of snow cells, and how often all-sky cells get an estimate. Both Hough
//! methods, two image sizes.

use vision::grid::CellLayout;
use vision::synth::{striated, SynthParams};
use vision::{estimate, EstimatorParams, HoughMethod};

/// Deterministic pseudo-random numbers for choosing the test scenes.
struct Lcg(u64);
impl Lcg {
    fn f(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.f()
    }
}

/// A varied set of scenes: random angles, one or two regions, sky, rocks,
/// contrast, grain, lighting.
fn scenes(n: usize, width: u32, height: u32) -> Vec<SynthParams> {
    let mut r = Lcg(2024);
    let s = width as f64 / 640.0;
    (0..n)
        .map(|i| {
            let a0 = r.range(-40.0, 40.0);
            let two = i % 2 == 1;
            let a1 = if two {
                a0 + r.range(15.0, 40.0) * if r.f() < 0.5 { -1.0 } else { 1.0 }
            } else {
                a0
            };
            SynthParams {
                width,
                height,
                seed: 100 + i as u64,
                angle_deg: [a0, a1.clamp(-60.0, 60.0)],
                split_frac: two.then(|| r.range(0.35, 0.65)),
                period_px: r.range(18.0, 36.0) * s,
                sky_frac: r.range(0.1, 0.3),
                rocks: (r.f() * 4.0) as usize,
                contrast: r.range(15.0, 35.0),
                snow_level: r.range(120.0, 170.0),
                lighting_gradient: r.range(0.0, 0.4),
                grain_sigma: r.range(3.0, 9.0),
                blotch_amplitude: r.range(2.0, 6.0),
                cloud_contrast: 0.0,
            }
        })
        .collect()
}

#[derive(Debug)]
#[allow(dead_code)] // fields are read through Debug in the test output
struct Stats {
    median_err_deg: f64,
    p90_err_deg: f64,
    n_err: usize,
    snow_coverage: f64,
    n_snow_cells: usize,
    sky_estimated: f64,
    n_sky_cells: usize,
    /// Fraction of all estimates (any cell) more than 3° off the angle of
    /// every snow region covering at least 10 % of the cell.
    false_frac: f64,
    n_estimates: usize,
}

fn evaluate(scenes: &[SynthParams], method: HoughMethod) -> Stats {
    evaluate_with(scenes, |p| p.hough.method = method)
}

/// [`evaluate`] with the default parameters changed by `tune`.
fn evaluate_with(scenes: &[SynthParams], tune: impl Fn(&mut EstimatorParams)) -> Stats {
    let mut errs = Vec::new();
    let (mut snow, mut snow_hit, mut sky, mut sky_hit) = (0usize, 0usize, 0usize, 0usize);
    let (mut n_est, mut n_false) = (0usize, 0usize);
    for sp in scenes {
        let img = striated(sp);
        let mut params = EstimatorParams::for_size(sp.width, sp.height);
        tune(&mut params);
        let est = estimate(&img.image, &params);
        let layout = CellLayout::new(sp.width as usize, sp.height as usize, &params.grid);
        for c in &est.cells {
            let truth = img.cell_truth(&layout.rect(c.row * layout.cols() + c.col));
            // Off if no snow region covering 10 % of the cell has this angle.
            let off = (0..2).filter(|&r| truth.snow_frac[r] >= 0.1).all(|r| {
                let d = (c.angle_rad - img.angle_rad[r])
                    .to_degrees()
                    .rem_euclid(180.0);
                d.min(180.0 - d) > 3.0
            });
            n_est += 1;
            n_false += usize::from(off);
        }
        for idx in 0..layout.rows() * layout.cols() {
            let rect = layout.rect(idx);
            let truth = img.cell_truth(&rect);
            let found = est
                .cells
                .iter()
                .find(|c| c.row * layout.cols() + c.col == idx);
            if let Some(a) = truth.dominant_angle(&img, 0.9) {
                snow += 1;
                if let Some(c) = found {
                    snow_hit += 1;
                    let d = (c.angle_rad - a).to_degrees().rem_euclid(180.0);
                    errs.push(d.min(180.0 - d));
                }
            }
            if truth.sky_frac >= 0.99 {
                sky += 1;
                sky_hit += usize::from(found.is_some());
            }
        }
    }
    errs.sort_by(f64::total_cmp);
    let q = |f: f64| {
        errs.get(((errs.len() as f64 - 1.0) * f).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    Stats {
        median_err_deg: q(0.5),
        p90_err_deg: q(0.9),
        n_err: errs.len(),
        snow_coverage: snow_hit as f64 / snow.max(1) as f64,
        n_snow_cells: snow,
        sky_estimated: sky_hit as f64 / sky.max(1) as f64,
        n_sky_cells: sky,
        false_frac: n_false as f64 / n_est.max(1) as f64,
        n_estimates: n_est,
    }
}

fn check(label: &str, s: &Stats) {
    println!("{label}: {s:?}");
    assert!(
        s.n_err > 100 && s.n_sky_cells > 20,
        "too few cells to judge: {s:?}"
    );
    assert!(
        s.median_err_deg <= 0.5,
        "median error {:.3} deg",
        s.median_err_deg
    );
    assert!(
        s.p90_err_deg <= 2.0,
        "90th percentile error {:.3} deg",
        s.p90_err_deg
    );
    assert!(
        s.snow_coverage >= 0.8,
        "snow coverage {:.3}",
        s.snow_coverage
    );
    assert!(
        s.sky_estimated <= 0.02,
        "sky cells estimated {:.3}",
        s.sky_estimated
    );
    assert!(s.false_frac <= 0.05, "false estimates {:.3}", s.false_frac);
}

#[test]
fn fast_hough_640x480() {
    check(
        "fht 640x480",
        &evaluate(&scenes(16, 640, 480), HoughMethod::Fast),
    );
}

#[test]
fn accumulator_640x480() {
    check(
        "accumulator 640x480",
        &evaluate(&scenes(16, 640, 480), HoughMethod::Accumulator),
    );
}

#[test]
fn fast_hough_320x240() {
    check(
        "fht 320x240",
        &evaluate(&scenes(16, 320, 240), HoughMethod::Fast),
    );
}

#[test]
#[cfg_attr(debug_assertions, ignore = "slow in debug builds; runs in release")]
fn large_frames_both_methods() {
    for method in [HoughMethod::Fast, HoughMethod::Accumulator] {
        check(
            &format!("{method:?} 2000x1500"),
            &evaluate(&scenes(4, 2000, 1500), method),
        );
    }
}

/// The paper's Fig. 3(d) limitation, with `MaskMode::Paper` and the paper's
/// confidence (line support alone): grey clouds in
/// the snow's gray range pass the histogram mask, and their texture gives
/// fictitious estimates in cells a clear sky leaves empty. The default
/// (auto) mask, with no horizon given, leaves them out: the clouds are
/// smooth at the striation scale (see `auto_mask_leaves_grey_clouds_out`). (With these soft, blobby clouds the
/// confidence threshold rejects most of them: a few per cent of all-sky cells
/// are estimated; streaky real clouds may fare worse.)
#[test]
fn grey_clouds_pass_the_mask() {
    let mut clear = scenes(8, 640, 480);
    for s in &mut clear {
        s.sky_frac = 0.35;
    }
    let cloudy: Vec<SynthParams> = clear
        .iter()
        .map(|s| SynthParams {
            cloud_contrast: 35.0,
            ..s.clone()
        })
        .collect();
    // The paper's pipeline: its mask and the support alone as confidence
    // (the family and coherence factors reject most cloud lines on their own).
    let paper = |p: &mut EstimatorParams| {
        p.mask_mode = vision::MaskMode::Paper;
        p.hough.family_lines = 0;
        p.hough.coherence_full = 0.0;
    };
    let (c, k) = (evaluate_with(&clear, paper), evaluate_with(&cloudy, paper));
    println!("paper mask, clear sky: {c:?}\npaper mask, grey clouds: {k:?}");
    assert!(
        c.sky_estimated <= 0.02,
        "clear sky estimated {:.3}",
        c.sky_estimated
    );
    assert!(
        k.sky_estimated > c.sky_estimated,
        "cloud cells estimated {:.3}",
        k.sky_estimated
    );
    assert!(
        k.n_estimates > c.n_estimates + 20,
        "clouds added only {} estimates",
        k.n_estimates - c.n_estimates
    );
    // The snow itself is still estimated as well as before.
    assert!(k.median_err_deg <= 0.5 && k.snow_coverage >= 0.8, "{k:?}");
}

/// The same cloudy scenes with the default (auto) mask and no horizon: at
/// most 2 % of all-sky cells estimated, and the snow as well as before.
#[test]
fn auto_mask_leaves_grey_clouds_out() {
    let cloudy: Vec<SynthParams> = scenes(8, 640, 480)
        .into_iter()
        .map(|s| SynthParams {
            sky_frac: 0.35,
            cloud_contrast: 35.0,
            ..s
        })
        .collect();
    let k = evaluate(&cloudy, HoughMethod::Fast);
    println!("auto mask, grey clouds: {k:?}");
    assert!(k.n_sky_cells > 20 && k.n_err > 50, "{k:?}");
    assert!(
        k.sky_estimated <= 0.02,
        "cloud cells estimated {:.3}",
        k.sky_estimated
    );
    assert!(k.median_err_deg <= 0.5 && k.snow_coverage >= 0.8, "{k:?}");
}
