//! Drawing the results: per-cell lines coloured by slope on the frame (the
//! paper's Fig. 2e) and the histogram panel with the mask thresholds
//! (Fig. 2b). Pure pixel operations on in-memory images; writing files is the
//! caller's job.
//!
//! Colour scale ([`slope_color`]): green at 0°, through yellow to red at
//! +30° and beyond (rising to the right), through cyan to blue at -30° and
//! beyond.

use crate::grid::CellLayout;
use crate::{EstimatorParams, FrameEstimate};
use image::{Rgb, RgbImage};

/// Slope at which the colour scale saturates, degrees.
pub const SLOPE_COLOR_SATURATION_DEG: f64 = 30.0;

/// Colour of a slope (or image angle) in degrees: green 0°, yellow +15°,
/// red ≥ +30°, cyan -15°, blue ≤ -30°. NaN is gray.
pub fn slope_color(slope_deg: f64) -> [u8; 3] {
    if slope_deg.is_nan() {
        return [128, 128, 128];
    }
    let t = (slope_deg / SLOPE_COLOR_SATURATION_DEG).clamp(-1.0, 1.0);
    let lerp = |a: [f64; 3], b: [f64; 3], f: f64| -> [u8; 3] {
        [0, 1, 2].map(|i| (a[i] + (b[i] - a[i]) * f).round().clamp(0.0, 255.0) as u8)
    };
    const GREEN: [f64; 3] = [0.0, 200.0, 0.0];
    const YELLOW: [f64; 3] = [255.0, 220.0, 0.0];
    const RED: [f64; 3] = [255.0, 0.0, 0.0];
    const CYAN: [f64; 3] = [0.0, 200.0, 255.0];
    const BLUE: [f64; 3] = [0.0, 0.0, 255.0];
    match t {
        t if t >= 0.5 => lerp(YELLOW, RED, (t - 0.5) * 2.0),
        t if t >= 0.0 => lerp(GREEN, YELLOW, t * 2.0),
        t if t >= -0.5 => lerp(GREEN, CYAN, -t * 2.0),
        t => lerp(CYAN, BLUE, (-t - 0.5) * 2.0),
    }
}

fn blend(img: &mut RgbImage, x: i64, y: i64, c: [u8; 3], alpha: f64) {
    if x < 0 || y < 0 || x >= img.width() as i64 || y >= img.height() as i64 {
        return;
    }
    let p = img.get_pixel_mut(x as u32, y as u32);
    for (ch, &ci) in p.0.iter_mut().zip(&c) {
        *ch = (*ch as f64 * (1.0 - alpha) + ci as f64 * alpha).round() as u8;
    }
}

/// Draws a faint grid and, for each estimated cell, its line through
/// (u_px, v_px) at its angle, clipped to the cell, coloured by
/// `slopes_deg[i]` (index-aligned with `est.cells`) or by the image angle if
/// `slopes_deg` is `None` or too short.
pub fn draw_overlay(
    rgb: &mut RgbImage,
    est: &FrameEstimate,
    slopes_deg: Option<&[f64]>,
    params: &EstimatorParams,
) {
    let layout = CellLayout::new(est.width as usize, est.height as usize, &params.grid);
    // Faint grid on the cell boundaries.
    for idx in 0..layout.rows() * layout.cols() {
        let r = layout.rect(idx);
        for x in r.x0..r.x1 {
            blend(rgb, x as i64, r.y0 as i64, [255, 255, 255], 0.3);
        }
        for y in r.y0 + 1..r.y1 {
            blend(rgb, r.x0 as i64, y as i64, [255, 255, 255], 0.3);
        }
    }
    let thick = (est.width.max(est.height) / 400).max(1) as i64;
    for (i, c) in est.cells.iter().enumerate() {
        if c.row >= layout.rows() || c.col >= layout.cols() {
            continue;
        }
        let r = layout.rect(c.row * layout.cols() + c.col);
        let slope = slopes_deg
            .and_then(|s| s.get(i).copied())
            .unwrap_or(c.angle_rad.to_degrees());
        let colour = slope_color(slope);
        let (dx, dy) = (c.angle_rad.cos(), -c.angle_rad.sin());
        let reach = (r.width() + r.height()) as f64;
        let steps = (reach * 4.0) as i64;
        for k in -steps..=steps {
            let t = k as f64 * 0.25;
            let (u, v) = (c.u_px + t * dx, c.v_px + t * dy);
            if u < r.x0 as f64 || v < r.y0 as f64 || u >= r.x1 as f64 || v >= r.y1 as f64 {
                continue;
            }
            let (px, py) = (u.floor() as i64, v.floor() as i64);
            for oy in 0..thick {
                for ox in 0..thick {
                    let (x, y) = (px + ox - thick / 2, py + oy - thick / 2);
                    if x >= r.x0 as i64 && y >= r.y0 as i64 && x < r.x1 as i64 && y < r.y1 as i64 {
                        blend(rgb, x, y, colour, 1.0);
                    }
                }
            }
        }
    }
}

/// A `width` × `height` histogram panel: bars (linear scale, tallest bin at
/// full height), the in-mask gray range shaded light blue and the two
/// thresholds as red lines.
pub fn draw_histogram(hist: &[u32; 256], thresholds: [u8; 2], width: u32, height: u32) -> RgbImage {
    let mut img = RgbImage::from_pixel(width, height, Rgb([255, 255, 255]));
    if width == 0 || height == 0 {
        return img;
    }
    let max = hist.iter().copied().max().unwrap_or(0).max(1) as f64;
    let bin_of = |x: u32| ((x as u64 * 256) / width as u64).min(255) as usize;
    let [lo, hi] = thresholds;
    for x in 0..width {
        let b = bin_of(x);
        let bar = ((hist[b] as f64 / max) * height as f64).round() as u32;
        let shaded = b >= lo as usize && b <= hi as usize;
        for y in 0..height {
            let from_bottom = height - 1 - y;
            let c = if from_bottom < bar {
                Rgb([60, 60, 60])
            } else if shaded {
                Rgb([215, 230, 255])
            } else {
                Rgb([255, 255, 255])
            };
            img.put_pixel(x, y, c);
        }
    }
    for t in [lo, hi] {
        // First column showing bin t, two pixels wide.
        let x = ((t as u64 * width as u64).div_ceil(256)).min(width as u64 - 1) as u32;
        for xx in x..(x + 2).min(width) {
            for y in 0..height {
                img.put_pixel(xx, y, Rgb([220, 0, 0]));
            }
        }
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::CellEstimate;

    #[test]
    fn colour_scale_is_ordered() {
        assert_eq!(slope_color(0.0), [0, 200, 0]);
        assert_eq!(slope_color(30.0), [255, 0, 0]);
        assert_eq!(slope_color(90.0), [255, 0, 0]);
        assert_eq!(slope_color(-45.0), [0, 0, 255]);
        assert_eq!(slope_color(f64::NAN), [128, 128, 128]);
        // Red grows with positive slope, blue with negative.
        assert!(slope_color(20.0)[1] < slope_color(10.0)[1]);
        assert!(slope_color(-25.0)[2] >= slope_color(-5.0)[2]);
    }

    #[test]
    fn overlay_draws_inside_the_cell_only() {
        let est = FrameEstimate {
            width: 80,
            height: 80,
            mask_thresholds: [0, 255],
            mask_fraction: 1.0,
            cells: vec![CellEstimate {
                row: 3,
                col: 4,
                angle_rad: 0.3,
                confidence: 1.0,
                u_px: 45.0,
                v_px: 35.0,
                inliers: 10,
            }],
        };
        let mut img = RgbImage::new(80, 80);
        draw_overlay(&mut img, &est, Some(&[-40.0]), &EstimatorParams::default());
        let blue: Vec<(u32, u32)> = img
            .enumerate_pixels()
            .filter(|p| p.2 .0 == [0, 0, 255])
            .map(|p| (p.0, p.1))
            .collect();
        assert!(blue.len() >= 8);
        assert!(blue
            .iter()
            .all(|&(x, y)| (40..50).contains(&x) && (30..40).contains(&y)));
        // Out-of-range cells and mismatched image sizes do not panic.
        let mut small = RgbImage::new(3, 3);
        draw_overlay(&mut small, &est, None, &EstimatorParams::default());
    }

    #[test]
    fn histogram_marks_thresholds() {
        let mut h = [0u32; 256];
        h[100] = 50;
        let img = draw_histogram(&h, [64, 192], 256, 50);
        assert_eq!(img.get_pixel(64, 0).0, [220, 0, 0]);
        assert_eq!(img.get_pixel(192, 10).0, [220, 0, 0]);
        assert_eq!(img.get_pixel(100, 0).0, [60, 60, 60]);
        assert_eq!(img.get_pixel(30, 0).0, [255, 255, 255]);
        assert_eq!(img.get_pixel(150, 0).0, [215, 230, 255]);
        let _ = draw_histogram(&h, [0, 255], 1, 1);
    }
}
