//! `sim vision IMAGES`: the slope estimator on photographs and frames,
//! with JSON output, overlays and the pipeline's stages as images.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use serde_json::json;

use crate::photo::{estimate_file, in_original_px, vision_json, FileEstimate, VisionOpts};

use super::render::save_image;

pub(super) fn cmd_vision(
    images: &[PathBuf],
    as_json: bool,
    overlay: Option<&Path>,
    stages: Option<&Path>,
    opts: &VisionOpts,
) -> Result<ExitCode> {
    check_outputs(images, overlay, stages)?;
    let mut failed = 0usize;
    let stdout = std::io::stdout();
    for path in images {
        match vision_one(path, images.len(), overlay, stages, opts) {
            Ok((est, scale)) => {
                let mut out = stdout.lock();
                if as_json {
                    let mut j = vision_json(&path.display().to_string(), &est);
                    j["working_scale"] = json!(scale);
                    writeln!(out, "{j}")?;
                } else {
                    let reduced = if scale > 1 {
                        format!(" (worked on at 1/{scale})")
                    } else {
                        String::new()
                    };
                    writeln!(
                        out,
                        "{}: {}x{}{reduced}, mask [{}, {}] keeps {:.0} %, {} cells estimated",
                        path.display(),
                        est.width,
                        est.height,
                        est.mask_thresholds[0],
                        est.mask_thresholds[1],
                        100.0 * est.mask_fraction,
                        est.cells.len()
                    )?;
                }
            }
            Err(e) => {
                failed += 1;
                eprintln!("error: {}", super::error_text(&e));
            }
        }
    }
    if failed > 0 {
        eprintln!("{failed} of {} images failed", images.len());
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// The name an image's outputs are filed under.
fn stem_of(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "image".into())
}

/// Where the overlay of one of `n` images with stem `stem` goes.
fn overlay_target(o: &Path, n: usize, stem: &str) -> PathBuf {
    if n == 1 {
        return o.to_path_buf();
    }
    let ext = o
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_else(|| "png".into());
    let base = o.with_extension("");
    PathBuf::from(format!("{}_{stem}.{ext}", base.display()))
}

/// Where the stage panels of one of `n` images with stem `stem` go.
fn stage_dir(d: &Path, n: usize, stem: &str) -> PathBuf {
    if n == 1 {
        d.to_path_buf()
    } else {
        d.join(stem)
    }
}

// The files `--stages` writes into an image's stage folder.
const HISTOGRAM_PNG: &str = "1_histogram.png";
const MASK_PNG: &str = "2_mask.png";
const CUE_COLOUR_PNG: &str = "2a_cue_brightness_colour.png";
const CUE_TEXTURE_PNG: &str = "2b_cue_texture.png";
const CUE_HORIZON_PNG: &str = "2c_cue_horizon.png";
const CUE_CONNECTED_PNG: &str = "2d_cue_connected.png";
const BANDPASS_PNG: &str = "3_bandpass.png";
const EDGES_PNG: &str = "4_edges.png";
const OVERLAY_PNG: &str = "5_overlay.png";
const STAGE_FILES: [&str; 9] = [
    HISTOGRAM_PNG,
    MASK_PNG,
    CUE_COLOUR_PNG,
    CUE_TEXTURE_PNG,
    CUE_HORIZON_PNG,
    CUE_CONNECTED_PNG,
    BANDPASS_PNG,
    EDGES_PNG,
    OVERLAY_PNG,
];

/// Refuses, before any image is read, an overlay in a format that cannot
/// be written, and outputs that would overwrite an input image or each
/// other: an overlay or stage file that is one of the images, or (with
/// several images) two images of the same name, whose overlays and stage
/// folders would share a path.
fn check_outputs(images: &[PathBuf], overlay: Option<&Path>, stages: Option<&Path>) -> Result<()> {
    // Paths compared as the file system resolves them (once each); a path
    // that does not exist yet is compared as given.
    let resolve = |p: &Path| p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
    let inputs: Vec<PathBuf> = images.iter().map(|i| resolve(i)).collect();
    let n = images.len();
    let mut targets: Vec<(PathBuf, &PathBuf, &str)> = Vec::new();
    for img in images {
        let stem = stem_of(img);
        if let Some(o) = overlay {
            let target = overlay_target(o, n, &stem);
            super::render::output_format(&target).context("--overlay")?;
            targets.push((target, img, "--overlay"));
        }
        if let Some(d) = stages {
            let dir = stage_dir(d, n, &stem);
            for f in STAGE_FILES {
                targets.push((dir.join(f), img, "--stages"));
            }
        }
    }
    for (target, img, option) in &targets {
        writable_place(target).with_context(|| format!("{option} for {}", img.display()))?;
        let t = resolve(target);
        if let Some(k) = inputs.iter().position(|i| *i == t) {
            anyhow::bail!(
                "{option}: the output {} for {} would overwrite the input image {} (nothing was written)",
                target.display(),
                img.display(),
                images[k].display()
            );
        }
    }
    if n > 1 && (overlay.is_some() || stages.is_some()) {
        let mut seen: std::collections::HashMap<String, usize> = Default::default();
        for (k, img) in images.iter().enumerate() {
            if let Some(first) = seen.insert(stem_of(img), k) {
                if inputs[first] != inputs[k] {
                    anyhow::bail!(
                        "{} and {} have the same name `{}`: their overlays and stage folders would overwrite each other (nothing was written; rename one, or run them separately)",
                        images[first].display(),
                        img.display(),
                        stem_of(img)
                    );
                }
            }
        }
    }
    Ok(())
}

/// Refuses an output file path that is a folder, or whose nearest existing
/// ancestor is not a folder (so the file could never be created there).
fn writable_place(target: &Path) -> Result<()> {
    if target.is_dir() {
        anyhow::bail!(
            "{} is a folder, not a file (nothing was written)",
            target.display()
        );
    }
    if let Some(up) = target.ancestors().skip(1).find(|a| a.exists()) {
        if !up.is_dir() {
            anyhow::bail!(
                "{} cannot be written: {} is a file, not a folder (nothing was written)",
                target.display(),
                up.display()
            );
        }
    }
    Ok(())
}

fn vision_one(
    path: &Path,
    n: usize,
    overlay: Option<&Path>,
    stages: Option<&Path>,
    opts: &VisionOpts,
) -> Result<(vision::FrameEstimate, u32)> {
    let stem = stem_of(path);
    // An earlier run's outputs for this image go first: if the image now
    // fails, nothing of it may be left that looks complete.
    if let Some(o) = overlay {
        crate::report::output::remove_if_present(&overlay_target(o, n, &stem))?;
    }
    if let Some(d) = stages {
        let d = stage_dir(d, n, &stem);
        for f in STAGE_FILES {
            crate::report::output::remove_if_present(&d.join(f))?;
        }
    }
    let FileEstimate {
        picture,
        params,
        estimate: est,
        stages: st,
    } = estimate_file(path, opts, stages.is_some())?;
    let img = &picture.image;
    let draw = || {
        let mut rgb = img.to_rgb8();
        vision::draw_overlay(&mut rgb, &est, None, &params);
        rgb
    };
    if let Some(o) = overlay {
        save_image(&draw().into(), &overlay_target(o, n, &stem))?;
    }
    if let (Some(d), Some(st)) = (stages, &st) {
        let d = stage_dir(d, n, &stem);
        std::fs::create_dir_all(&d).with_context(|| format!("cannot create {}", d.display()))?;
        save_image(
            &vision::draw_histogram(&st.histogram, est.mask_thresholds, 512, 256).into(),
            &d.join(HISTOGRAM_PNG),
        )?;
        save_image(&st.mask.clone().into(), &d.join(MASK_PNG))?;
        save_image(&st.bandpass.clone().into(), &d.join(BANDPASS_PNG))?;
        save_image(&st.edges.clone().into(), &d.join(EDGES_PNG))?;
        save_image(&draw().into(), &d.join(OVERLAY_PNG))?;
        if let Some(c) = &st.cues {
            save_image(&c.colour.clone().into(), &d.join(CUE_COLOUR_PNG))?;
            save_image(&c.texture.clone().into(), &d.join(CUE_TEXTURE_PNG))?;
            save_image(&c.horizon.clone().into(), &d.join(CUE_HORIZON_PNG))?;
            save_image(&c.connected.clone().into(), &d.join(CUE_CONNECTED_PNG))?;
        }
    }
    Ok((in_original_px(&est, &picture), picture.scale))
}
