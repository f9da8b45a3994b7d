//! Stage 4: Canny edge detector on the band-passed image (paper Sec. IV-B;
//! J. Canny, "A Computational Approach to Edge Detection", PAMI 1986).
//!
//! Input: `f32` band-passed image, row-major `w` × `h`, and optionally the
//! region mask (one byte per pixel, non-zero inside). Output: an [`EdgeMap`],
//! the edge pixels inside the mask in row-major order with their Sobel
//! gradient (gray levels of the band-passed image per pixel, ×8 Sobel gain;
//! the gradient is normal to the edge line).
//!
//! Steps: 3×3 Sobel gradient, non-maximum suppression along the gradient
//! direction quantised to four sectors, hysteresis (8-connected) between a low
//! and a high threshold. The band-pass has already smoothed the image, so no
//! extra Gaussian is applied. The thresholds are adaptive: the high threshold
//! is a quantile of the gradient magnitude over the masked pixels (so the
//! result does not depend on lighting or contrast), with an absolute floor so
//! that flat images give no edges. Edges outside the mask are dropped after
//! hysteresis, and so are edges within `border_margin_px` of the image border
//! (default 1: the outermost pixels). The border pixels keep their gradient
//! magnitude for the non-maximum suppression of their neighbours, so a
//! gradient that merely falls off towards the border does not read as an
//! edge line one pixel in from it. Within `border_zone_px` of a border,
//! edges that run along that border (within `border_zone_angle_deg` of
//! it) are dropped too: the band-pass's replicated border turns any
//! intensity slope that meets the border into a ridge along it (the two
//! Gaussians extend the slope differently), which reads as a line there on
//! smooth, wide bands. An edge across the border is kept.

use crate::scratch;
use image::GrayImage;

/// Parameters of the Canny detector.
#[derive(Clone, Debug, PartialEq)]
pub struct CannyParams {
    /// The high threshold is this quantile (0..1) of the gradient magnitude
    /// over the masked pixels.
    pub high_quantile: f64,
    /// Low threshold = `low_ratio` × high threshold.
    pub low_ratio: f64,
    /// Floor of the high threshold, Sobel magnitude of the band-passed image.
    pub min_high_threshold: f64,
    /// Edges closer than this to the image border are dropped, pixels (at
    /// least 1: the outermost pixels never have a gradient neighbour).
    pub border_margin_px: usize,
    /// Width of the zone along each border in which edges running along
    /// that border are dropped, pixels (0: none). The pipeline sets it to
    /// the band-pass's wide σ, the reach of its border effect.
    pub border_zone_px: usize,
    /// An edge in the zone runs along the border when its direction is
    /// within this angle of the border's, degrees.
    pub border_zone_angle_deg: f64,
}

impl CannyParams {
    /// Defaults for a `width`-pixel-wide image. The floor scales as 1/width
    /// because the band-pass σ grows with the width and the gradients of the
    /// band-passed image shrink accordingly.
    pub fn for_size(width: u32, _height: u32) -> Self {
        let scale = 640.0 / (width.max(1) as f64);
        Self {
            high_quantile: 0.8,
            low_ratio: 0.4,
            min_high_threshold: (4.0 * scale).min(4.0),
            border_margin_px: 1,
            border_zone_px: 0,
            border_zone_angle_deg: 10.0,
        }
    }
}

impl Default for CannyParams {
    fn default() -> Self {
        Self::for_size(640, 480)
    }
}

/// One edge pixel: pixel indices and the Sobel gradient there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgePoint {
    /// Column (u), pixels.
    pub x: u32,
    /// Row (v, down), pixels.
    pub y: u32,
    /// Sobel gradient along u.
    pub gx: f32,
    /// Sobel gradient along v.
    pub gy: f32,
}

/// Edge pixels of an image, row-major order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EdgeMap {
    /// Image width, pixels.
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
    /// The edge pixels.
    pub points: Vec<EdgePoint>,
}

impl EdgeMap {
    /// The edges as a displayable image, 255 on edges.
    pub fn to_image(&self, w: u32, h: u32) -> GrayImage {
        let mut img = GrayImage::new(w, h);
        for p in &self.points {
            if p.x < w && p.y < h {
                img.put_pixel(p.x, p.y, image::Luma([255]));
            }
        }
        img
    }
}

/// Sobel gradients with replicated borders.
fn sobel(src: &[f32], w: usize, h: usize) -> (Vec<f32>, Vec<f32>) {
    let mut gx = scratch::filled(w * h, 0.0f32);
    let mut gy = scratch::filled(w * h, 0.0f32);
    let mut s = vec![0.0f32; w];
    let mut d = vec![0.0f32; w];
    for y in 0..h {
        let rm = &src[y.saturating_sub(1) * w..][..w];
        let r0 = &src[y * w..][..w];
        let rp = &src[(y + 1).min(h - 1) * w..][..w];
        for x in 0..w {
            s[x] = rm[x] + 2.0 * r0[x] + rp[x];
            d[x] = rp[x] - rm[x];
        }
        let gxr = &mut gx[y * w..][..w];
        let gyr = &mut gy[y * w..][..w];
        if w >= 3 {
            for x in 1..w - 1 {
                gxr[x] = s[x + 1] - s[x - 1];
                gyr[x] = d[x - 1] + 2.0 * d[x] + d[x + 1];
            }
        }
    }
    (gx, gy)
}

/// Runs Canny; see the module doc. `mask`, if given, must have `w * h` bytes.
pub fn canny(
    src: &[f32],
    w: usize,
    h: usize,
    mask: Option<&[u8]>,
    params: &CannyParams,
) -> EdgeMap {
    let mut out = EdgeMap {
        width: w,
        height: h,
        points: Vec::new(),
    };
    if w < 3 || h < 3 || src.len() != w * h || mask.is_some_and(|m| m.len() != w * h) {
        return out;
    }
    let (gx, gy) = sobel(src, w, h);
    let mut mag = scratch::filled(w * h, 0.0f32);
    for ((m, &a), &b) in mag.iter_mut().zip(&gx).zip(&gy) {
        *m = (a * a + b * b).sqrt();
    }
    // The border pixels keep their (replicated-border) magnitude: zeroing
    // it would make every pixel one in from the border a local maximum of a
    // gradient falling off towards the border, i.e. a false edge line along
    // it. They are never candidates themselves (the loops below skip them).

    // Adaptive high threshold: quantile of the masked magnitudes, from a
    // histogram over the top bits of the (non-negative) f32 magnitudes: a
    // logarithmic scale with 32 bins per octave (3 % steps) and no range pass.
    const SHIFT: u32 = 18;
    let mut hist = vec![0u32; (u32::MAX >> SHIFT) as usize + 1];
    let mut count = 0usize;
    match mask {
        Some(m) => {
            for (&v, &k) in mag.iter().zip(m) {
                if k != 0 {
                    hist[(v.to_bits() >> SHIFT) as usize] += 1;
                    count += 1;
                }
            }
        }
        None => {
            for &v in &mag {
                hist[(v.to_bits() >> SHIFT) as usize] += 1;
            }
            count = mag.len();
        }
    }
    if count == 0 || hist[0] as usize == count {
        return out;
    }
    let target = ((params.high_quantile.clamp(0.0, 1.0) * count as f64).ceil() as u64).max(1);
    let mut acc = 0u64;
    let mut qbin = hist.len() - 1;
    for (b, &c) in hist.iter().enumerate() {
        acc += c as u64;
        if acc >= target {
            qbin = b;
            break;
        }
    }
    // Upper edge of the quantile's bin.
    let q = f32::from_bits(((qbin as u32) + 1) << SHIFT);
    let high = (q as f64).max(params.min_high_threshold) as f32;
    let low = high * params.low_ratio.clamp(0.0, 1.0) as f32;

    // Non-maximum suppression; state 1 = weak, 2 = strong.
    const TAN_22_5: f32 = 0.414_213_57;
    let mut state = scratch::filled(w * h, 0u8);
    let mut stack = Vec::new();
    // Every NMS survivor, in raster order: the only pixels that can be edges.
    let mut candidates = Vec::new();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let i = y * w + x;
            let m = mag[i];
            if m < low {
                continue;
            }
            let (a, b) = (gx[i], gy[i]);
            let (ax, ay) = (a.abs(), b.abs());
            let (n1, n2) = if ay <= TAN_22_5 * ax {
                (mag[i - 1], mag[i + 1])
            } else if ax <= TAN_22_5 * ay {
                (mag[i - w], mag[i + w])
            } else if (a > 0.0) == (b > 0.0) {
                (mag[i - w - 1], mag[i + w + 1])
            } else {
                (mag[i - w + 1], mag[i + w - 1])
            };
            if m > n1 && m >= n2 {
                candidates.push(i);
                if m >= high {
                    state[i] = 2;
                    stack.push(i);
                } else {
                    state[i] = 1;
                }
            }
        }
    }
    // Hysteresis.
    while let Some(i) = stack.pop() {
        for j in [
            i - w - 1,
            i - w,
            i - w + 1,
            i - 1,
            i + 1,
            i + w - 1,
            i + w,
            i + w + 1,
        ] {
            if state[j] == 1 {
                state[j] = 2;
                stack.push(j);
            }
        }
    }
    let margin = params.border_margin_px.max(1);
    let zone = params.border_zone_px;
    let tan_zone = params.border_zone_angle_deg.to_radians().tan() as f32;
    let inside = |i: usize| {
        let (x, y) = (i % w, i / w);
        if !(x >= margin && y >= margin && x + margin < w && y + margin < h) {
            return false;
        }
        // An edge runs along a horizontal border when its gradient is
        // near vertical, and along a vertical border when it is near
        // horizontal.
        let (ax, ay) = (gx[i].abs(), gy[i].abs());
        let near_row_border = y < zone || y + zone >= h;
        let near_col_border = x < zone || x + zone >= w;
        !(near_row_border && ax <= tan_zone * ay || near_col_border && ay <= tan_zone * ax)
    };
    for i in candidates {
        if state[i] == 2 && mask.is_none_or(|m| m[i] != 0) && inside(i) {
            out.points.push(EdgePoint {
                x: (i % w) as u32,
                y: (i / w) as u32,
                gx: gx[i],
                gy: gy[i],
            });
        }
    }
    scratch::give(gx);
    scratch::give(gy);
    scratch::give(mag);
    scratch::give(state);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_edge_gives_one_thin_vertical_line() {
        let (w, h) = (40, 30);
        let src: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 20 { 0.0 } else { 50.0 })
            .collect();
        // Smooth it a little so the edge has a profile.
        let k = crate::bandpass::half_kernel(1.5, 3.0);
        let src = crate::bandpass::gaussian_blur(&src, w, h, &k);
        let p = CannyParams {
            border_margin_px: 1,
            ..CannyParams::default()
        };
        let e = canny(&src, w, h, None, &p);
        assert!(!e.points.is_empty());
        for p in &e.points {
            assert!(p.x == 19 || p.x == 20, "edge at x={}", p.x);
            assert!(p.gx > 0.0 && p.gy.abs() < 1e-3);
        }
        // One pixel per row except the border rows.
        assert_eq!(e.points.len(), h - 2);
    }

    #[test]
    fn no_edge_along_the_image_border() {
        // A pyramid that falls off towards every border: its only edges are
        // its ridges; none one pixel in from the border (a zeroed-border
        // non-maximum suppression puts a line there), none within an
        // explicit wider margin.
        let (w, h) = (64, 48);
        let src: Vec<f32> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                200.0 - (x - 32.0).abs() * 2.0 - (y - 24.0).abs() * 3.0
            })
            .collect();
        let p = CannyParams {
            min_high_threshold: 0.5,
            ..CannyParams::default()
        };
        let e = canny(&src, w, h, None, &p);
        for q in &e.points {
            let (x, y) = (q.x as usize, q.y as usize);
            assert!(x > 1 && y > 1 && x + 2 < w && y + 2 < h, "edge at {x},{y}");
        }
        let p = CannyParams {
            border_margin_px: 6,
            ..p
        };
        for q in &canny(&src, w, h, None, &p).points {
            let (x, y) = (q.x as usize, q.y as usize);
            assert!(
                x >= 6 && y >= 6 && x + 6 < w && y + 6 < h,
                "edge at {x},{y}"
            );
        }
    }

    #[test]
    fn no_line_along_the_border_from_the_band_pass() {
        // Smooth bands at 5° of period 90 px (wider than the band-pass
        // passes): with replicated borders, the band-pass makes a ridge
        // along the top and bottom rows where the bands' slope meets them.
        let (w, h) = (640usize, 480usize);
        let gray: Vec<u8> = (0..w * h)
            .map(|i| {
                let (u, v) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
                let s = u * 5f64.to_radians().sin() + v * 5f64.to_radians().cos();
                (150.0 + 60.0 * (std::f64::consts::TAU * s / 90.0).sin()) as u8
            })
            .collect();
        let params = crate::EstimatorParams::for_size(w as u32, h as u32);
        let bp = crate::bandpass::dog(&gray, w, h, &params.bandpass);
        let zone = params.canny.border_zone_px;
        assert!(zone >= 6, "zone {zone}");
        let near = |e: &EdgeMap, z: usize| {
            e.points
                .iter()
                .filter(|q| (q.y as usize) < z || q.y as usize + z >= h)
                .count()
        };
        let without = canny(
            &bp,
            w,
            h,
            None,
            &CannyParams {
                border_zone_px: 0,
                ..params.canny.clone()
            },
        );
        assert!(
            near(&without, 3) > 300,
            "the border effect is gone: {}",
            near(&without, 3)
        );
        let with = canny(&bp, w, h, None, &params.canny);
        // A few scattered points may stay (their gradient tilted past the
        // zone's angle), never a line.
        assert!(
            near(&with, zone) * 20 < near(&without, 3),
            "{} edges in the zones ({} without the rule)",
            near(&with, zone),
            near(&without, 3)
        );
        for mode in [crate::MaskMode::Paper, crate::MaskMode::Auto] {
            let img = GrayImage::from_raw(w as u32, h as u32, gray.clone()).unwrap();
            let est = crate::estimate(
                &img,
                &crate::EstimatorParams {
                    mask_mode: mode,
                    min_confidence: 0.0,
                    ..params.clone()
                },
            );
            for c in &est.cells {
                assert!(
                    c.v_px > zone as f64 && c.v_px + (zone as f64) < h as f64,
                    "{mode:?}: a line along the border at v = {}",
                    c.v_px
                );
            }
        }
        // Edges across the border stay: vertical bands.
        let gray: Vec<u8> = (0..w * h)
            .map(|i| (150.0 + 60.0 * (std::f64::consts::TAU * (i % w) as f64 / 24.0).sin()) as u8)
            .collect();
        let bp = crate::bandpass::dog(&gray, w, h, &params.bandpass);
        let e = canny(&bp, w, h, None, &params.canny);
        // As many per row in the zones (rows 1..zone and h-zone..h-1) as
        // in the interior.
        let per_row_interior = (e.points.len() - near(&e, zone)) as f64 / (h - 2 * zone) as f64;
        let per_row_zone = near(&e, zone) as f64 / (2 * zone - 2) as f64;
        assert!(
            per_row_interior > 40.0 && per_row_zone > 0.9 * per_row_interior,
            "{per_row_zone} edges per row in the zones, {per_row_interior} inside"
        );
    }

    #[test]
    fn mask_drops_edges_and_flat_gives_none() {
        let (w, h) = (40, 30);
        let src: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 20 { 0.0 } else { 50.0 })
            .collect();
        let mask = vec![0u8; w * h];
        assert!(canny(&src, w, h, Some(&mask), &CannyParams::default())
            .points
            .is_empty());
        let flat = vec![3.0f32; w * h];
        assert!(canny(&flat, w, h, None, &CannyParams::default())
            .points
            .is_empty());
        assert!(canny(&[], 0, 0, None, &CannyParams::default())
            .points
            .is_empty());
    }
}
