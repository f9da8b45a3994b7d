//! `sim vision`'s library side: the slope estimator on image files.
//!
//! Input: a PNG or JPEG path and the options of `sim vision` ([`VisionOpts`]).
//! Output: the frame estimate (cell angles in radians, counter-clockwise from
//! the image horizontal; cell centres in pixels) in the original image's
//! pixels, and the documented JSON object ([`vision_json`]). Images are read
//! at a capped working resolution ([`crate::photo::picture`]); images too small for
//! the grid, and blank ones, are errors that name the file. Does not draw or
//! write files, and knows nothing of the closed loop.

pub mod jpeg_scan;
pub mod picture;

use std::path::Path;

use anyhow::{bail, Context, Result};
use serde_json::json;

/// The `sim vision` JSON object of one image.
pub fn vision_json(name: &str, est: &vision::FrameEstimate) -> serde_json::Value {
    json!({
        "image": name,
        "width": est.width,
        "height": est.height,
        "mask_thresholds": [est.mask_thresholds[0], est.mask_thresholds[1]],
        "mask_fraction": est.mask_fraction,
        "cells": est.cells.iter().map(|c| json!({
            "row": c.row,
            "col": c.col,
            // `+ 0.0` turns -0 into 0.
            "angle_deg": c.angle_rad.to_degrees() + 0.0,
            "confidence": c.confidence,
            "u_px": c.u_px,
            "v_px": c.v_px,
        })).collect::<Vec<_>>(),
    })
}

/// The estimator options of `sim vision`.
pub struct VisionOpts {
    /// Region mask.
    pub mask: vision::MaskMode,
    /// Cells below this confidence have no estimate (None: the vision default).
    pub min_confidence: Option<f64>,
    /// Grid rows.
    pub rows: usize,
    /// Grid columns.
    pub cols: usize,
    /// Largest working resolution, pixels.
    pub max_pixels: u64,
}

impl VisionOpts {
    /// Parses `--mask`, `--min-confidence` and `--grid`; `max_pixels` is
    /// [`crate::photo::picture::DEFAULT_MAX_PIXELS`].
    pub fn parse(mask: &str, min_confidence: Option<f64>, grid: &str) -> Result<Self> {
        let mask = vision::MaskMode::from_name(mask)
            .with_context(|| format!("--mask: expected `auto` or `paper`, got `{mask}`"))?;
        if let Some(c) = min_confidence {
            if !(0.0..=1.0).contains(&c) {
                bail!("--min-confidence: expected a number in [0, 1], got {c}");
            }
        }
        let parsed = grid
            .split_once(['x', 'X'])
            .and_then(|(r, c)| Some((r.trim().parse().ok()?, c.trim().parse().ok()?)));
        let Some((rows, cols)) = parsed
            .filter(|&(r, c): &(usize, usize)| (1..=256).contains(&r) && (1..=256).contains(&c))
        else {
            bail!("--grid: expected ROWSxCOLS with 1 to 256 each (e.g. 8x8), got `{grid}`");
        };
        Ok(Self {
            mask,
            min_confidence,
            rows,
            cols,
            max_pixels: picture::DEFAULT_MAX_PIXELS,
        })
    }

    /// The estimator parameters for a `w` × `h` working image.
    pub fn params(&self, w: u32, h: u32) -> vision::EstimatorParams {
        let mut p = vision::EstimatorParams::for_size(w, h);
        if self.mask == vision::MaskMode::Paper {
            p = p.paper();
        }
        p.grid.rows = self.rows;
        p.grid.cols = self.cols;
        if let Some(c) = self.min_confidence {
            p.min_confidence = c;
        }
        p
    }
}

/// Smallest cell side, pixels, that `sim vision` accepts.
pub const MIN_CELL_PX: u32 = vision::grid::MIN_CELL_PX as u32;

/// `sim vision` on one file with the default options and mask `mask`
/// (`"auto"` or `"paper"`): decoding, the checks for bad input, the estimate.
pub fn vision_file(path: &Path, mask: &str) -> Result<vision::FrameEstimate> {
    let opts = VisionOpts::parse(mask, None, "8x8")?;
    let f = estimate_file(path, &opts, false)?;
    Ok(in_original_px(&f.estimate, &f.picture))
}

/// One file's estimate at its working resolution.
pub struct FileEstimate {
    /// The image at its working resolution.
    pub picture: picture::Picture,
    /// The parameters used.
    pub params: vision::EstimatorParams,
    /// The estimate, in working-resolution pixels.
    pub estimate: vision::FrameEstimate,
    /// The pipeline's intermediate images, when asked for.
    pub stages: Option<vision::Stages>,
}

/// A working-resolution estimate with its size and cell coordinates in the
/// original image's pixels.
pub fn in_original_px(est: &vision::FrameEstimate, p: &picture::Picture) -> vision::FrameEstimate {
    let mut e = est.clone();
    e.width = p.width_px;
    e.height = p.height_px;
    for c in &mut e.cells {
        c.u_px = p.to_original_px(c.u_px);
        c.v_px = p.to_original_px(c.v_px);
    }
    e
}

/// Reads one file ([`crate::photo::picture::read`]), refuses images too small for
/// the grid or blank, and runs the estimator with every cue a photograph
/// has (colour, unless the image is gray; no horizon); with `want_stages`
/// it also returns the intermediate images.
pub fn estimate_file(path: &Path, opts: &VisionOpts, want_stages: bool) -> Result<FileEstimate> {
    let picture = picture::read(path, opts.max_pixels)?;
    let img = &picture.image;
    let gray = vision::to_gray(img);
    let (w, h) = gray.dimensions();
    if w < opts.cols as u32 * MIN_CELL_PX || h < opts.rows as u32 * MIN_CELL_PX {
        let (need_w, need_h) = (
            opts.cols as u32 * MIN_CELL_PX,
            opts.rows as u32 * MIN_CELL_PX,
        );
        if picture.scale > 1 {
            bail!(
                "{}: the {}x{} image, reduced {}x to {w}x{h} pixels to fit --max-pixels {}, \
                 is smaller than the {}x{} grid needs (at least {need_w}x{need_h}: \
                 {MIN_CELL_PX} pixels per cell); raise --max-pixels or use a coarser --grid",
                path.display(),
                picture.width_px,
                picture.height_px,
                picture.scale,
                opts.max_pixels,
                opts.rows,
                opts.cols,
            );
        }
        bail!(
            "{}: {w}x{h} pixels is smaller than the {}x{} grid needs (at least {need_w}x{need_h}: \
             {MIN_CELL_PX} pixels per cell); use a larger image or a coarser --grid",
            path.display(),
            opts.rows,
            opts.cols,
        );
    }
    let raw = gray.as_raw();
    let (lo, hi) = raw
        .iter()
        .fold((u8::MAX, u8::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    if hi - lo <= 2 {
        bail!(
            "{}: the image is blank (gray levels {lo} to {hi} only): no striations to estimate",
            path.display()
        );
    }
    let params = opts.params(w, h);
    // A gray image has no colour cue to give (every block would pass it),
    // so it is not copied into three channels; a colour image is borrowed
    // when it is 8-bit RGB already.
    let converted;
    let rgb = match img {
        image::DynamicImage::ImageLuma8(_) => None,
        image::DynamicImage::ImageRgb8(rgb) => Some(rgb),
        other => {
            converted = other.to_rgb8();
            Some(&converted)
        }
    };
    let cues = vision::FrameCues { rgb, horizon: None };
    let (estimate, stages) = if want_stages {
        let (e, s) = vision::estimate_with_cues_and_stages(&gray, &cues, &params);
        (e, Some(s))
    } else {
        (vision::estimate_with(&gray, &cues, &params), None)
    };
    Ok(FileEstimate {
        picture,
        params,
        estimate,
        stages,
    })
}
