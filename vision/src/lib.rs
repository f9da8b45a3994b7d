//! Monocular terrain-slope estimation from snow striations: the pipeline of
//! Williams & Howard, "A Single Camera Terrain Slope Estimation Technique for
//! Natural Arctic Environments" (ICRA 2008), Sec. IV.
//!
//! Input: an 8-bit grayscale image (any size, pixel (i, j) centred at
//! (i + 0.5, j + 0.5), u right, v down). Output: per grid cell, the angle of
//! the dominant striation line in the image (radians, counter-clockwise from
//! the image horizontal, in (-π/2, π/2], positive when the line rises to the
//! right), the centre of that line's segment inside the cell (full-image
//! pixels) and a confidence in [0, 1]. Cells below the confidence threshold
//! have no estimate; missing estimates are data, not errors.
//!
//! Stages, one module each, each with a documented `...Params` struct:
//! [`gray`] → region mask → [`bandpass`] (difference of Gaussians) →
//! [`canny`] (edges, masked) → [`grid`] cells → [`hough`] (Fast Hough
//! Transform or ρ-θ accumulator, then a least-squares refit; the confidence
//! weighs the line's support, its family of parallel edges and the cell's
//! orientation coherence). The region mask is either [`terrain`]
//! ([`MaskMode::Auto`], the default: brightness, colour, band-pass texture
//! energy, connectivity to the bottom of the frame, the horizon) or [`mask`]
//! ([`MaskMode::Paper`]: the paper's histogram peak thresholds), both eroded.
//!
//! Per frame the caller may pass [`FrameCues`] to [`estimate_with`]: the
//! colour image (photographs) and the horizon line from the intrinsics and
//! the measured attitude ([`Horizon::from_camera`], the closed loop).
//! After the Hough stage, [`tracks`] (opt-in) drops cells whose line breaks
//! from its neighbours' (snow tracks) and cells left without three
//! confirming neighbours, and rut pixels darker than their surroundings
//! leave the mask. [`estimate`] is `estimate_with` without cues. [`overlay`] draws results (Fig. 2b, 2e), [`synth`] makes synthetic
//! striated test frames with known angles, [`slope`] converts image angles to
//! terrain slopes, [`perspective`] and [`vanishing`] do so with the camera's
//! geometry, [`crossed`] with two band families of known azimuths, and
//! [`consistency`] drops the slopes of a frame that break from
//! their neighbours' (the median test on the grid of slopes).
//!
//! ```
//! let frame = vision::bench_frame(); // or vision::to_gray(&decoded_image)
//! let params = vision::EstimatorParams::for_size(frame.width(), frame.height());
//! let est = vision::estimate(&frame, &params);
//! for c in &est.cells {
//!     let slope_rad = vision::paper_slope_rad(c.angle_rad, 0.0 /* measured roll */);
//!     assert!(c.confidence >= params.min_confidence && slope_rad.abs() <= std::f64::consts::FRAC_PI_2);
//! }
//! assert!(est.cells.len() > 40);
//! ```
//!
//! Deliberately not here: file IO (the caller decodes and writes images),
//! knowledge of the world or camera pose beyond the measured roll, threads
//! (the pipeline is single-threaded and deterministic).

pub mod bandpass;
pub mod canny;
pub mod consistency;
pub mod crossed;
pub mod gray;
pub mod grid;
pub mod hough;
pub mod mask;
pub mod overlay;
pub mod perspective;
mod scratch;
pub mod slope;
pub mod synth;
pub mod terrain;
pub mod tracks;
pub mod vanishing;

pub use bandpass::BandPassParams;
pub use canny::CannyParams;
pub use consistency::ConsistencyParams;
pub use gray::to_gray;
pub use grid::GridParams;
pub use hough::{HoughMethod, HoughParams};
pub use mask::MaskParams;
pub use overlay::{draw_histogram, draw_overlay, slope_color};
pub use slope::paper_slope_rad;
pub use synth::bench_frame;
pub use terrain::{FrameCues, Horizon, MaskMode, TerrainMaskParams};
pub use tracks::TrackParams;

use image::{GrayImage, RgbImage};

/// All parameters of the estimator. `Default` is tuned for a 640×480 frame;
/// use [`EstimatorParams::for_size`] for other sizes (the band-pass σ, the
/// erosion radius and the inlier tolerance scale with the image width, or
/// with twice the height for images wider than 2:1).
#[derive(Clone, Debug, PartialEq)]
pub struct EstimatorParams {
    /// Which region mask: the cue-based terrain mask (default) or the paper's
    /// histogram peak.
    pub mask_mode: MaskMode,
    /// Region mask (histogram thresholds; the erosion serves both modes).
    pub mask: MaskParams,
    /// The cue-based terrain mask ([`terrain`]), used with [`MaskMode::Auto`].
    pub terrain: TerrainMaskParams,
    /// Difference-of-Gaussians band-pass.
    pub bandpass: BandPassParams,
    /// Canny edge detector on the band-passed image.
    pub canny: CannyParams,
    /// Grid of cells, one estimate per cell.
    pub grid: GridParams,
    /// Line finding per cell.
    pub hough: HoughParams,
    /// Snow-track cells (flagged cells get no estimate).
    pub tracks: TrackParams,
    /// Cells whose confidence is below this have no estimate, in [0, 1].
    pub min_confidence: f64,
}

impl EstimatorParams {
    /// Parameters scaled for an image of `width` × `height` pixels. The
    /// scales follow the width of images up to 2:1; a wider image (a
    /// panorama, frames side by side) is taken as one whose pixels see as
    /// much of the scene as a 2:1 image of its height, so its filters are
    /// sized by `2 × height` rather than stretched with its width.
    pub fn for_size(width: u32, height: u32) -> Self {
        let width = width.min(height.saturating_mul(2)).max(1);
        let bandpass = BandPassParams::for_size(width, height);
        let canny = CannyParams {
            // The reach of the band-pass's border effect: its wide σ.
            border_zone_px: (bandpass.sigma_low_px * bandpass.sigma_ratio).ceil() as usize,
            ..CannyParams::for_size(width, height)
        };
        Self {
            mask_mode: MaskMode::Auto,
            mask: MaskParams::for_size(width, height),
            terrain: TerrainMaskParams::for_size(width, height),
            bandpass,
            canny,
            grid: GridParams::default(),
            hough: HoughParams::for_size(width, height),
            tracks: TrackParams::for_size(width, height),
            min_confidence: 0.3,
        }
    }
}

impl EstimatorParams {
    /// The paper's pipeline: its histogram mask and the line support alone
    /// as confidence (no family or coherence factor).
    pub fn paper(mut self) -> Self {
        self.mask_mode = MaskMode::Paper;
        self.hough.family_lines = 0;
        self.hough.coherence_full = 0.0;
        self
    }
}

impl Default for EstimatorParams {
    fn default() -> Self {
        Self::for_size(640, 480)
    }
}

/// The estimate of one grid cell.
#[derive(Clone, Debug, PartialEq)]
pub struct CellEstimate {
    /// Grid row, 0 at the top.
    pub row: usize,
    /// Grid column, 0 at the left.
    pub col: usize,
    /// Image line angle, radians, counter-clockwise from the image horizontal,
    /// in (-π/2, π/2], positive when the line rises to the right.
    pub angle_rad: f64,
    /// Inlier edge pixels divided by the number of pixels a full-length edge
    /// line through the cell centre at this angle would have, clamped to
    /// [0, 1] (see [`hough`]).
    pub confidence: f64,
    /// Centre of the line's segment inside the cell, full-image pixels (u right).
    pub u_px: f64,
    /// Centre of the line's segment inside the cell, full-image pixels (v down).
    pub v_px: f64,
    /// Edge pixels supporting the fitted line.
    pub inliers: usize,
}

/// The result for one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameEstimate {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Inclusive gray-level range `[lo, hi]` of the region mask: the
    /// histogram peak with [`MaskMode::Paper`]; with [`MaskMode::Auto`] the
    /// range the brightness cue allows (`[dark, 255]`).
    pub mask_thresholds: [u8; 2],
    /// Share of the image's pixels inside the (eroded) mask, in [0, 1].
    pub mask_fraction: f64,
    /// Only cells with an estimate, row-major.
    pub cells: Vec<CellEstimate>,
}

impl FrameEstimate {
    /// The estimate of cell (`row`, `col`), if it has one.
    pub fn cell(&self, row: usize, col: usize) -> Option<&CellEstimate> {
        self.cells.iter().find(|c| c.row == row && c.col == col)
    }
}

/// Intermediate images of the pipeline, for display (the panels of Fig. 2).
#[derive(Clone, Debug)]
pub struct Stages {
    /// 256-bin gray-level histogram of the input.
    pub histogram: [u32; 256],
    /// Eroded region mask, 255 inside, 0 outside.
    pub mask: GrayImage,
    /// Band-passed image rescaled for display: 128 is zero, ±127 is the
    /// largest absolute response.
    pub bandpass: GrayImage,
    /// Canny edges inside the mask, 255 on edges.
    pub edges: GrayImage,
    /// The terrain mask's cues ([`MaskMode::Auto`] only).
    pub cues: Option<terrain::CueMaps>,
}

/// Runs the whole pipeline on one grayscale frame (no colour, no horizon).
pub fn estimate(gray: &GrayImage, params: &EstimatorParams) -> FrameEstimate {
    run(gray, &FrameCues::default(), params, false).0
}

/// Runs the whole pipeline on one grayscale frame with what else the frame
/// comes with: its colour image and/or the horizon from the measured attitude
/// (see [`FrameCues`]; used by [`MaskMode::Auto`]).
pub fn estimate_with(
    gray: &GrayImage,
    cues: &FrameCues,
    params: &EstimatorParams,
) -> FrameEstimate {
    run(gray, cues, params, false).0
}

/// Runs the pipeline and also returns the intermediate images.
pub fn estimate_with_stages(gray: &GrayImage, params: &EstimatorParams) -> (FrameEstimate, Stages) {
    estimate_with_cues_and_stages(gray, &FrameCues::default(), params)
}

/// [`estimate_with`] that also returns the intermediate images.
pub fn estimate_with_cues_and_stages(
    gray: &GrayImage,
    cues: &FrameCues,
    params: &EstimatorParams,
) -> (FrameEstimate, Stages) {
    let (est, stages) = run(gray, cues, params, true);
    let stages = stages.unwrap_or_else(|| Stages {
        histogram: [0; 256],
        mask: GrayImage::new(gray.width(), gray.height()),
        bandpass: GrayImage::new(gray.width(), gray.height()),
        edges: GrayImage::new(gray.width(), gray.height()),
        cues: None,
    });
    (est, stages)
}

/// Converts an RGB image to the gray frame the estimator sees (Rec. 709
/// luma, as [`to_gray`]).
pub fn rgb_to_gray(rgb: &RgbImage) -> GrayImage {
    to_gray(&image::DynamicImage::ImageRgb8(rgb.clone()))
}

fn run(
    gray: &GrayImage,
    cues: &FrameCues,
    params: &EstimatorParams,
    want_stages: bool,
) -> (FrameEstimate, Option<Stages>) {
    let (w, h) = gray.dimensions();
    let (wu, hu) = (w as usize, h as usize);
    let histogram = mask::histogram(gray);
    let bp = bandpass::dog(gray.as_raw(), wu, hu, &params.bandpass);
    let (thresholds, region, cue_maps) = match params.mask_mode {
        MaskMode::Paper => {
            let t = mask::thresholds(&histogram, &params.mask);
            (t, mask::region_mask(gray, t, &params.mask), None)
        }
        MaskMode::Auto => {
            let (mut m, dark, maps) =
                terrain::terrain_mask(gray, &bp, cues, &params.terrain, want_stages);
            mask::erode(
                &mut m,
                wu,
                hu,
                params.mask.erosion_radius_px,
                params.mask.erode_at_border,
            );
            ([dark, 255], m, maps)
        }
    };
    let mut region = region;
    let ruts = params
        .tracks
        .enabled
        .then(|| tracks::dark_mask(gray.as_raw(), wu, hu, &params.tracks));
    if let Some(ruts) = &ruts {
        for (r, &d) in region.iter_mut().zip(ruts) {
            if d != 0 {
                *r = 0;
            }
        }
    }
    let kept = region.iter().filter(|&&v| v != 0).count();
    let mask_fraction = if region.is_empty() {
        0.0
    } else {
        kept as f64 / region.len() as f64
    };
    let edges = canny::canny(&bp, wu, hu, Some(&region), &params.canny);
    let layout = grid::CellLayout::new(wu, hu, &params.grid);
    let mut cells = Vec::new();
    let mut finder = hough::LineFinder::new(&params.hough);
    for (idx, points) in layout.bucket_edges(&edges).iter().enumerate() {
        let rect = layout.rect(idx);
        if let Some(ruts) = &ruts {
            let n: usize = (rect.y0..rect.y1)
                .map(|y| {
                    ruts[y * wu + rect.x0..y * wu + rect.x1]
                        .iter()
                        .filter(|&&d| d != 0)
                        .count()
                })
                .sum();
            if n as f64 > params.tracks.dark_cell_fraction * (rect.width() * rect.height()) as f64 {
                continue;
            }
        }
        if let Some(fit) = finder.find(points, &rect) {
            if fit.confidence >= params.min_confidence {
                cells.push(CellEstimate {
                    row: idx / layout.cols(),
                    col: idx % layout.cols(),
                    angle_rad: fit.angle_rad,
                    confidence: fit.confidence,
                    u_px: fit.u_px,
                    v_px: fit.v_px,
                    inliers: fit.inliers,
                });
            }
        }
    }
    if params.tracks.enabled {
        let flags = tracks::flag_cells(&cells, layout.rows(), layout.cols(), &params.tracks);
        let mut keep = flags.iter().map(|&f| !f);
        cells.retain(|_| keep.next().unwrap_or(true));
    }
    let est = FrameEstimate {
        width: w,
        height: h,
        mask_thresholds: thresholds,
        mask_fraction,
        cells,
    };
    let stages = want_stages.then(|| Stages {
        histogram,
        mask: mask::mask_image(&region, w, h),
        bandpass: bandpass::display_image(&bp, w, h),
        edges: edges.to_image(w, h),
        cues: cue_maps,
    });
    scratch::give(bp);
    scratch::give(region);
    (est, stages)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params_for(img: &GrayImage) -> EstimatorParams {
        EstimatorParams::for_size(img.width(), img.height())
    }

    /// Checks that an estimate is well formed for a `rows` × `cols` grid:
    /// cells in the grid, row-major and unique, each with a finite angle in
    /// (-90°, 90°], a confidence in [0, 1], its centre inside the image, and
    /// at least two inlier pixels. Returns the number of cells checked.
    fn assert_well_formed(est: &FrameEstimate, rows: usize, cols: usize) -> usize {
        let half_pi = std::f64::consts::FRAC_PI_2;
        let mut last = None;
        for c in &est.cells {
            assert!(
                c.row < rows && c.col < cols,
                "cell ({}, {}) outside the grid",
                c.row,
                c.col
            );
            let key = c.row * cols + c.col;
            assert!(
                last.is_none_or(|k| k < key),
                "cells not row-major or repeated at {key}"
            );
            last = Some(key);
            assert!(
                c.angle_rad.is_finite() && c.angle_rad > -half_pi && c.angle_rad <= half_pi,
                "angle {} out of range",
                c.angle_rad
            );
            assert!(
                (0.0..=1.0).contains(&c.confidence),
                "confidence {}",
                c.confidence
            );
            assert!(
                (0.0..=f64::from(est.width)).contains(&c.u_px)
                    && (0.0..=f64::from(est.height)).contains(&c.v_px),
                "centre ({}, {}) outside {}x{}",
                c.u_px,
                c.v_px,
                est.width,
                est.height
            );
            assert!(c.inliers >= 2, "{} inliers", c.inliers);
        }
        assert!((0.0..=1.0).contains(&est.mask_fraction));
        est.cells.len()
    }

    #[test]
    fn degenerate_images_do_not_panic() {
        for (w, h) in [
            (0, 0),
            (1, 1),
            (1, 4000),
            (4000, 1),
            (3, 2),
            (7, 9),
            (8, 8),
            (17, 5),
        ] {
            let img =
                GrayImage::from_fn(w, h, |x, y| image::Luma([((x * 7 + y * 13) % 256) as u8]));
            let (est, stages) = estimate_with_stages(&img, &params_for(&img));
            assert_eq!((est.width, est.height), (w, h));
            assert_eq!(stages.mask.dimensions(), (w, h));
            assert_well_formed(&est, 8, 8);
            // A cell narrower or shorter than two pixels holds no line.
            if w < 16 || h < 16 {
                assert!(est.cells.is_empty(), "{w}x{h}: {} cells", est.cells.len());
            }
        }
    }

    #[test]
    fn absurd_parameters_do_not_panic() {
        let img = synth::striated(&synth::SynthParams {
            width: 96,
            height: 64,
            ..Default::default()
        })
        .image;
        let mut p = params_for(&img);
        p.bandpass.sigma_low_px = 1e12;
        p.hough.fht_min_size = usize::MAX / 2;
        p.hough.fht_max_size = usize::MAX;
        p.hough.theta_step_rad = 0.0;
        p.grid = GridParams {
            rows: 0,
            cols: 1000,
        };
        let (est, _) = estimate_with_stages(&img, &p);
        assert_well_formed(&est, 0, 1000);
        assert!(est.cells.is_empty(), "a grid with no rows has no cells");
        let mut p = params_for(&img);
        p.bandpass.sigma_low_px = f64::NAN;
        p.canny.high_quantile = f64::NAN;
        p.canny.low_ratio = f64::NAN;
        p.hough.vote_window_rad = f64::NAN;
        p.hough.inlier_dist_px = f64::NAN;
        p.min_confidence = f64::NAN;
        let (est, _) = estimate_with_stages(&img, &p);
        assert_well_formed(&est, 8, 8);
        let mut p = params_for(&img);
        p.hough.method = HoughMethod::Accumulator;
        p.hough.theta_step_rad = -1.0;
        p.mask.smooth_sigma_bins = 1e9;
        p.mask.min_separation_bins = usize::MAX;
        let (est, _) = estimate_with_stages(&img, &p);
        assert_well_formed(&est, 8, 8);
        // A larger frame of the same kind with sane parameters gives cells,
        // so the checks above are not vacuous.
        let img = synth::striated(&synth::SynthParams {
            width: 320,
            height: 240,
            ..Default::default()
        })
        .image;
        let (est, _) = estimate_with_stages(&img, &params_for(&img));
        assert!(
            assert_well_formed(&est, 8, 8) > 10,
            "{} cells",
            est.cells.len()
        );
    }

    #[test]
    #[cfg_attr(debug_assertions, ignore = "slow in debug builds; runs in release")]
    fn large_frame_is_estimated() {
        // Sinusoidal stripes plus hashed grain (a clean sinusoid has a
        // two-peaked histogram that the mask would split).
        let img = GrayImage::from_fn(4000, 3000, |x, y| {
            let t = (x as f64 * 0.3 + y as f64) / 120.0;
            let hash = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
                ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
            let grain = ((hash.wrapping_mul(0x1656_67B1_9E37_79F9) >> 40) % 25) as f64 - 12.0;
            image::Luma([(140.0 + 25.0 * (t * std::f64::consts::TAU).sin() + grain) as u8])
        });
        let est = estimate(&img, &params_for(&img));
        assert!(est.cells.len() > 50, "{} cells", est.cells.len());
        let want = 0.3f64.atan(); // v = -0.3 u + c rises to the right
        for c in &est.cells {
            assert!((c.angle_rad - want).abs() < 0.5f64.to_radians(), "{c:?}");
        }
    }

    #[test]
    fn uniform_image_has_no_cells() {
        for g in [0u8, 77, 255] {
            let img = GrayImage::from_pixel(320, 240, image::Luma([g]));
            let est = estimate(&img, &params_for(&img));
            assert!(est.cells.is_empty(), "uniform {g}: {:?}", est.cells);
        }
    }

    #[test]
    fn empty_mask_gives_no_cells() {
        let img = synth::striated(&synth::SynthParams::default()).image;
        let mut p = params_for(&img);
        // An erosion larger than the image removes every mask pixel.
        p.mask.erosion_radius_px = 10_000;
        p.mask.erode_at_border = true;
        assert!(estimate(&img, &p).cells.is_empty());
    }

    #[test]
    fn single_slanted_frame_is_estimated() {
        let s = synth::striated(&synth::SynthParams {
            angle_deg: [20.0, 20.0],
            ..Default::default()
        });
        let est = estimate(&s.image, &params_for(&s.image));
        assert!(est.cells.len() > 30, "only {} cells", est.cells.len());
        let first = &est.cells[0];
        assert_eq!(est.cell(first.row, first.col), Some(first));
        assert!(est.cell(99, 0).is_none());
        let mut errs: Vec<f64> = est
            .cells
            .iter()
            .map(|c| (c.angle_rad.to_degrees() - 20.0).abs())
            .collect();
        errs.sort_by(f64::total_cmp);
        assert!(
            errs[errs.len() / 2] < 0.5,
            "median error {}",
            errs[errs.len() / 2]
        );
        for c in &est.cells {
            assert!((0.0..=1.0).contains(&c.confidence));
            assert!(
                c.angle_rad > -std::f64::consts::FRAC_PI_2
                    && c.angle_rad <= std::f64::consts::FRAC_PI_2
            );
        }
    }

    #[test]
    fn deterministic() {
        let img = bench_frame();
        let p = params_for(&img);
        assert_eq!(estimate(&img, &p), estimate(&img, &p));
    }
}
