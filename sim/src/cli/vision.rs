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
                eprintln!("error: {e:#}");
            }
        }
    }
    if failed > 0 {
        eprintln!("{failed} of {} images failed", images.len());
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn vision_one(
    path: &Path,
    n: usize,
    overlay: Option<&Path>,
    stages: Option<&Path>,
    opts: &VisionOpts,
) -> Result<(vision::FrameEstimate, u32)> {
    let FileEstimate {
        picture,
        params,
        estimate: est,
        stages: st,
    } = estimate_file(path, opts, stages.is_some())?;
    let img = &picture.image;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "image".into());
    let draw = || {
        let mut rgb = img.to_rgb8();
        vision::draw_overlay(&mut rgb, &est, None, &params);
        rgb
    };
    if let Some(o) = overlay {
        let target = if n == 1 {
            o.to_path_buf()
        } else {
            let ext = o
                .extension()
                .map(|e| e.to_string_lossy().into_owned())
                .unwrap_or_else(|| "png".into());
            let base = o.with_extension("");
            PathBuf::from(format!("{}_{stem}.{ext}", base.display()))
        };
        save_image(&draw().into(), &target)?;
    }
    if let (Some(d), Some(st)) = (stages, &st) {
        let d = if n == 1 {
            d.to_path_buf()
        } else {
            d.join(&stem)
        };
        std::fs::create_dir_all(&d).with_context(|| format!("cannot create {}", d.display()))?;
        save_image(
            &vision::draw_histogram(&st.histogram, est.mask_thresholds, 512, 256).into(),
            &d.join("1_histogram.png"),
        )?;
        save_image(&st.mask.clone().into(), &d.join("2_mask.png"))?;
        save_image(&st.bandpass.clone().into(), &d.join("3_bandpass.png"))?;
        save_image(&st.edges.clone().into(), &d.join("4_edges.png"))?;
        save_image(&draw().into(), &d.join("5_overlay.png"))?;
        if let Some(c) = &st.cues {
            save_image(
                &c.colour.clone().into(),
                &d.join("2a_cue_brightness_colour.png"),
            )?;
            save_image(&c.texture.clone().into(), &d.join("2b_cue_texture.png"))?;
            save_image(&c.horizon.clone().into(), &d.join("2c_cue_horizon.png"))?;
            save_image(&c.connected.clone().into(), &d.join("2d_cue_connected.png"))?;
        }
    }
    Ok((in_original_px(&est, &picture), picture.scale))
}
