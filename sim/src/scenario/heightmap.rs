//! 16-bit grayscale PNG heightmaps for world files (`[heightmap]` table):
//! the image decoded, checked against the world's size and cell, and
//! scaled to heights in metres over `height_range_m`.
//!
//! Input: the world file's path (the image path is relative to it), the
//! table, the world's `size_m` and `cell_m`. Output: a
//! [`worlds::HeightGrid`] in world orientation (row 0 of the image is the
//! north edge, column 0 the west edge). Errors name the world file and key.
//! Heights between samples are the world's business, not this module's.

use std::path::Path;

use anyhow::{bail, Context, Result};
use image::ImageDecoder as _;

use super::load::{finite, RawHeightmap};

/// Decodes a 16-bit grayscale PNG heightmap into world-oriented samples.
/// Row 0 of the image is the north edge; column 0 the west edge.
pub(super) fn load_heightmap(
    world_file: &Path,
    hm: &RawHeightmap,
    size_m: [f64; 2],
    cell_m: f64,
) -> Result<worlds::HeightGrid> {
    let f = world_file;
    let lo = finite(f, "heightmap.height_range_m[0]", hm.height_range_m[0])?;
    let hi = finite(f, "heightmap.height_range_m[1]", hm.height_range_m[1])?;
    if hi < lo {
        bail!(
            "{}: `heightmap.height_range_m` must be [lo, hi] with lo <= hi",
            f.display()
        );
    }
    if lo.abs().max(hi.abs()) > worlds::MAX_HEIGHT_M {
        bail!(
            "{}: `heightmap.height_range_m` [{}, {}] reaches beyond {} m in size",
            f.display(),
            super::Shown(lo),
            super::Shown(hi),
            worlds::MAX_HEIGHT_M
        );
    }
    let base = f.parent().unwrap_or_else(|| Path::new("."));
    let img_path = base.join(&hm.path);
    if !img_path.is_file() {
        bail!(
            "{}: `heightmap.path`: heightmap file {} {}",
            f.display(),
            img_path.display(),
            super::load::not_a_file(&img_path)
        );
    }
    let reader = image::ImageReader::open(&img_path)
        .and_then(|r| r.with_guessed_format())
        .with_context(|| {
            format!(
                "{}: `heightmap.path`: cannot open {}",
                f.display(),
                img_path.display()
            )
        })?;
    let nx = (size_m[0] / cell_m).round() as usize + 1;
    let ny = (size_m[1] / cell_m).round() as usize + 1;
    let cannot_decode = || {
        format!(
            "{}: `heightmap.path`: cannot decode {}",
            f.display(),
            img_path.display()
        )
    };
    let decoder = reader.into_decoder().with_context(cannot_decode)?;
    // The size from the header: an image of the wrong size is refused
    // before it is decoded (the grid's size is bounded by the world's
    // vertex limit, so the decoder's default memory limit holds it).
    let (w, h) = decoder.dimensions();
    let (w, h) = (w as usize, h as usize);
    if w != nx || h != ny {
        bail!(
            "{}: `heightmap.path`: {} is {w}x{h} pixels but `size_m` / `cell_m` need {nx}x{ny} samples",
            f.display(),
            img_path.display()
        );
    }
    let img = image::DynamicImage::from_decoder(decoder).with_context(cannot_decode)?;
    let gray = match img {
        image::DynamicImage::ImageLuma16(g) => g,
        other => bail!(
            "{}: `heightmap.path`: {} must be a 16-bit grayscale PNG, got {:?}",
            f.display(),
            img_path.display(),
            other.color()
        ),
    };
    let mut heights_m = vec![0.0; nx * ny];
    for iy in 0..ny {
        let row = ny - 1 - iy; // image row 0 is north (largest y)
        for ix in 0..nx {
            let p = gray.get_pixel(ix as u32, row as u32).0[0];
            heights_m[iy * nx + ix] = lo + (hi - lo) * f64::from(p) / 65535.0;
        }
    }
    Ok(worlds::HeightGrid { nx, ny, heights_m })
}
