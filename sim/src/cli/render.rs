//! `sim render SCENARIO`: the rover camera's frame at the start pose (or a
//! pose given) to a PNG, grey or colour.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{bail, Context, Result};

use crate::render;
use crate::scenario::load;

/// Refuses an output that is one of the files the scenario was read from:
/// the scenario, its world, or the world's heightmap image.
fn refuse_overwriting_inputs(sc: &crate::scenario::Scenario, out: &Path) -> Result<()> {
    if let Some(i) = crate::report::output::input_at(out, &sc.input_files()) {
        bail!(
            "-o {}: that is {}, which this scenario reads (nothing was written)",
            out.display(),
            i.display()
        );
    }
    Ok(())
}

pub(super) fn cmd_render(
    scenario: &Path,
    out: &Path,
    x_m: Option<f64>,
    y_m: Option<f64>,
    heading_deg: Option<f64>,
    rgb: bool,
) -> Result<ExitCode> {
    output_format(out)?;
    let (sc, world) = load(scenario)?;
    refuse_overwriting_inputs(&sc, out)?;
    let x = x_m.unwrap_or(sc.start.x_m);
    let y = y_m.unwrap_or(sc.start.y_m);
    let h = heading_deg
        .map(f64::to_radians)
        .unwrap_or(sc.start.heading_rad);
    for (k, v) in [("--x-m", x), ("--y-m", y), ("--heading-deg", h)] {
        if !v.is_finite() {
            bail!("{k} must be a finite number");
        }
    }
    let limit = crate::scenario::limits::MAX_START_HEADING_DEG;
    if let Some(hd) = heading_deg.filter(|hd| hd.abs() > limit) {
        bail!("--heading-deg {hd:e} is larger than {limit:e} in size (a typo, not a heading)");
    }
    let state = crate::model::rover::place(&world, &sc.rover, glam::DVec2::new(x, y), h, 0.0)
        .with_context(|| {
            format!(
                "pose ({x}, {y}) m is not on the world (size {:?} m)",
                world.size_m()
            )
        })?;
    let camera = crate::model::camera::Camera::from_rover_pose(
        &sc.camera,
        state.position_in_world,
        h,
        state.roll_rad,
        state.pitch_rad,
    );
    let params = render::RenderParams::from_camera(&sc.camera);
    let img: image::DynamicImage = if rgb {
        render::render_rgb(&world, &camera, &params).into()
    } else {
        render::render(
            &world,
            &camera,
            &params,
            crate::model::seeds::stream_seed(sc.seed, "pixel_noise", 0),
        )
        .gray
        .into()
    };
    save_image(&img, out)?;
    eprintln!("wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}

/// The format an output image is written in, by its extension: PNG or
/// JPEG (the encoders this binary has); anything else is refused, so that
/// a command can check its outputs before it does any work.
pub(super) fn output_format(out: &Path) -> Result<image::ImageFormat> {
    match image::ImageFormat::from_path(out) {
        Ok(f @ (image::ImageFormat::Png | image::ImageFormat::Jpeg)) => Ok(f),
        _ => anyhow::bail!(
            "{}: unknown output image format (use .png or .jpg)",
            out.display()
        ),
    }
}

/// Encodes an image by the file's extension, through a temporary file.
pub(super) fn save_image(img: &image::DynamicImage, out: &Path) -> Result<()> {
    let fmt = output_format(out)?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, fmt)
        .with_context(|| format!("cannot encode {}", out.display()))?;
    if let Some(d) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    crate::report::output::write_atomic(out, &bytes.into_inner())
}
