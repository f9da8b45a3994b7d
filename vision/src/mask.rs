//! Stage 2: region-of-interest mask by adaptive histogram thresholds
//! (paper Sec. IV-A, after its ref. \[4\]).
//!
//! Input: 8-bit grayscale image. Output: the 256-bin histogram, the inclusive
//! gray range `[lo, hi]` of the largest histogram peak, and a binary mask
//! (one byte per pixel, row-major, 1 inside) of the pixels in that range,
//! eroded by a square structuring element so that the borders of excluded
//! objects (rocks, the rover, sky) are concealed.
//!
//! Peak boundaries: the histogram is smoothed with a Gaussian (so single-bin
//! noise cannot make a minimum), its maximum located, then searched outwards
//! in both directions for the first local minimum that is the lowest value
//! within `min_separation_bins` on either side (the paper's "criteria on the
//! number of points between consecutive local minima"). If no minimum exists
//! the search ends at 0 or 255.
//!
//! Two additions to the paper, both switchable off, make it robust on
//! striated snow: a minimum only separates two modes if it is at most
//! `max_valley_ratio` times the lower of the two peaks it separates (the light
//! and dark bands of strong striations otherwise split the snow in two), and
//! with `largest_by_mass` the mode holding the most pixels is chosen instead
//! of the tallest one (a narrow, uniform sky band can be taller than the broad
//! snow mode while holding fewer pixels; the paper's assumption is that snow
//! fills most of the image).
//!
//! Limitation: a nearly noise-free texture of strong contrast (a clean
//! sinusoid) has a two-peaked histogram whose valley is deep enough to split
//! the snow into its light and dark bands; `max_valley_ratio = 0` only splits
//! at empty histogram bins.
//!
//! Does not: separate regions of the same gray range (grey clouds pass, as the
//! paper notes), or look at texture or colour: that is the default mask,
//! [`crate::terrain`]. This one is `mask = "paper"`.

use image::GrayImage;

/// Parameters of the region mask.
#[derive(Clone, Debug, PartialEq)]
pub struct MaskParams {
    /// Standard deviation of the Gaussian that smooths the histogram, bins.
    /// 0 disables smoothing.
    pub smooth_sigma_bins: f64,
    /// A local minimum must be the lowest smoothed value within this many bins
    /// on either side.
    pub min_separation_bins: usize,
    /// A minimum separates two modes only if its smoothed count is at most
    /// this fraction of the lower of the two peaks beside it. 1 accepts any
    /// local minimum (the paper).
    pub max_valley_ratio: f64,
    /// Choose the mode with the most pixels (true) or the tallest (false,
    /// the paper).
    pub largest_by_mass: bool,
    /// Erosion radius, pixels: a pixel stays in the mask only if the whole
    /// (2r+1)×(2r+1) square around it is in the thresholded range.
    pub erosion_radius_px: usize,
    /// If true, pixels outside the image count as outside the mask, so the
    /// image border is eroded too. Default false: the border is not an object.
    pub erode_at_border: bool,
}

impl MaskParams {
    /// Defaults for a `width` × `height` image: erosion radius 1.5 % of the
    /// width (10 px at 640), at least 1: about 3 σ_low of the default
    /// band-pass, so that the band-pass side lobes of an excluded object's
    /// outline (sky, rocks) fall outside the mask.
    pub fn for_size(width: u32, _height: u32) -> Self {
        Self {
            smooth_sigma_bins: 2.0,
            min_separation_bins: 8,
            max_valley_ratio: 0.2,
            largest_by_mass: true,
            erosion_radius_px: ((width as f64 * 0.015).round() as usize).max(1),
            erode_at_border: false,
        }
    }
}

impl Default for MaskParams {
    fn default() -> Self {
        Self::for_size(640, 480)
    }
}

/// 256-bin histogram of the gray levels.
pub fn histogram(gray: &GrayImage) -> [u32; 256] {
    let mut h = [0u32; 256];
    for &p in gray.as_raw() {
        h[p as usize] += 1;
    }
    h
}

fn smooth(hist: &[u32; 256], sigma: f64) -> [f64; 256] {
    let mut out = [0.0; 256];
    if sigma <= 0.0 {
        for (o, &v) in out.iter_mut().zip(hist) {
            *o = v as f64;
        }
        return out;
    }
    let r = (3.0 * sigma).ceil().min(255.0) as i64;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    for (i, o) in out.iter_mut().enumerate() {
        let (mut s, mut ws) = (0.0, 0.0);
        for (j, &kj) in (-r..=r).zip(&k) {
            let b = i as i64 + j;
            if (0..256).contains(&b) {
                s += kj * hist[b as usize] as f64;
                ws += kj;
            }
        }
        *o = s / ws;
    }
    out
}

/// The inclusive gray range `[lo, hi]` bounding the largest histogram peak.
/// An empty histogram gives `[0, 255]`.
pub fn thresholds(hist: &[u32; 256], params: &MaskParams) -> [u8; 2] {
    let total: u64 = hist.iter().map(|&v| v as u64).sum();
    if total == 0 {
        return [0, 255];
    }
    let s = smooth(hist, params.smooth_sigma_bins);
    let mut used = [false; 256];
    let mut best: Option<(u64, [u8; 2])> = None;
    // Modes in order of height; with `largest_by_mass`, keep looking until one
    // holds more than half of the pixels or none is left.
    for _ in 0..16 {
        let Some(peak) = (0..256)
            .filter(|&i| !used[i])
            .fold(None, |b: Option<usize>, i| match b {
                Some(j) if s[j] >= s[i] => Some(j),
                _ => Some(i),
            })
        else {
            break;
        };
        let [lo, hi] = mode_bounds(&s, &used, peak, params);
        let mass: u64 = hist[lo..=hi].iter().map(|&v| v as u64).sum();
        for u in &mut used[lo..=hi] {
            *u = true;
        }
        if best.is_none_or(|(m, _)| mass > m) {
            best = Some((mass, [lo as u8, hi as u8]));
        }
        if !params.largest_by_mass || 2 * mass > total {
            break;
        }
    }
    best.map_or([0, 255], |(_, t)| t)
}

/// Bounds of the mode around `peak`: the first qualifying minimum on each
/// side, not crossing bins already assigned to another mode.
fn mode_bounds(s: &[f64; 256], used: &[bool; 256], peak: usize, params: &MaskParams) -> [usize; 2] {
    let sep = params.min_separation_bins.min(255) as i64;
    let ratio = params.max_valley_ratio;
    let is_min = |i: usize| {
        let lo = (i as i64 - sep).max(0) as usize;
        let hi = (i as i64 + sep).min(255) as usize;
        s[lo..=hi].iter().all(|&v| s[i] <= v)
    };
    // Left: the outer side is s[..i], limited to unused bins.
    let mut lo = 0;
    let mut i = peak;
    while i > 0 {
        i -= 1;
        if used[i] {
            lo = i + 1;
            break;
        }
        if is_min(i) {
            let outer = (0..i)
                .rev()
                .take_while(|&j| !used[j])
                .fold(0.0f64, |m, j| m.max(s[j]));
            if s[i] <= ratio * outer.min(s[peak]) || outer <= s[i] && s[i] == 0.0 {
                lo = i;
                break;
            }
        }
    }
    let mut hi = 255;
    let mut i = peak;
    while i < 255 {
        i += 1;
        if used[i] {
            hi = i - 1;
            break;
        }
        if is_min(i) {
            let outer = (i + 1..256)
                .take_while(|&j| !used[j])
                .fold(0.0f64, |m, j| m.max(s[j]));
            if s[i] <= ratio * outer.min(s[peak]) || outer <= s[i] && s[i] == 0.0 {
                hi = i;
                break;
            }
        }
    }
    [lo, hi]
}

/// Thresholds `gray` to `[lo, hi]` and erodes the result. One byte per pixel,
/// row-major, 1 inside the mask.
pub fn region_mask(gray: &GrayImage, thresholds: [u8; 2], params: &MaskParams) -> Vec<u8> {
    let [lo, hi] = thresholds;
    let mut m: Vec<u8> = gray
        .as_raw()
        .iter()
        .map(|&p| u8::from(p >= lo && p <= hi))
        .collect();
    erode(
        &mut m,
        gray.width() as usize,
        gray.height() as usize,
        params.erosion_radius_px,
        params.erode_at_border,
    );
    m
}

/// Binary erosion with a (2r+1)² square, separable: each 1-D pass is a
/// sliding-window AND of length 2r+1 built by doubling (windows of 1, 2, 4,
/// ... combined by the binary digits of 2r+1), O(log r) whole-row vector
/// operations per pixel. Mask values must be 0 or 1.
pub fn erode(m: &mut [u8], w: usize, h: usize, r: usize, at_border: bool) {
    if r == 0 || w == 0 || h == 0 || m.len() != w * h {
        return;
    }
    // Eroding by more than the image size is the same as by the image size.
    let r = r.min(w.max(h));
    let pad = u8::from(!at_border);
    // Horizontal pass, row by row, on a padded copy of the row.
    let mut line = vec![pad; w + 2 * r];
    let mut scratch = Vec::new();
    let mut acc = Vec::new();
    for row in m.chunks_exact_mut(w) {
        line[r..r + w].copy_from_slice(row);
        window_and(&line, 1, 2 * r + 1, &mut scratch, &mut acc);
        row.copy_from_slice(&acc[..w]);
    }
    // Vertical pass: the same on rows as elements (stride w).
    let mut img = crate::scratch::filled((h + 2 * r) * w, pad);
    img[r * w..(r + h) * w].copy_from_slice(m);
    window_and(&img, w, 2 * r + 1, &mut scratch, &mut acc);
    m.copy_from_slice(&acc[..w * h]);
    crate::scratch::give(img);
}

/// `out[i] = AND of src[i + k·stride] for k in 0..win`, for every element
/// index `i < src.len() - (win - 1)·stride`; `acc` receives that many
/// elements. `pw` is scratch.
fn window_and(src: &[u8], stride: usize, win: usize, pw: &mut Vec<u8>, acc: &mut Vec<u8>) {
    let n = src.len();
    let out_len = n.saturating_sub((win - 1) * stride);
    acc.clear();
    if out_len == 0 {
        return;
    }
    // Invariants: pw[i] = AND of `plen` elements from i (pw.len() valid
    // entries); acc[i] = AND of `alen` elements from i.
    pw.clear();
    pw.extend_from_slice(src);
    let mut next = Vec::with_capacity(n);
    let (mut plen, mut alen) = (1usize, 0usize);
    let mut rem = win;
    while rem > 0 {
        if rem & 1 == 1 {
            if alen == 0 {
                acc.extend_from_slice(pw);
            } else {
                let off = alen * stride;
                let valid = acc.len().min(pw.len().saturating_sub(off));
                acc.truncate(valid);
                for (x, &y) in acc.iter_mut().zip(&pw[off..off + valid]) {
                    *x &= y;
                }
            }
            alen += plen;
        }
        rem >>= 1;
        if rem > 0 {
            let off = plen * stride;
            let valid = pw.len().saturating_sub(off);
            next.clear();
            next.extend(
                pw[..valid]
                    .iter()
                    .zip(&pw[off..off + valid])
                    .map(|(&a, &b)| a & b),
            );
            std::mem::swap(pw, &mut next);
            plen *= 2;
        }
    }
    acc.truncate(out_len);
}

/// The mask as a displayable image, 255 inside.
pub fn mask_image(mask: &[u8], w: u32, h: u32) -> GrayImage {
    let data = mask.iter().map(|&v| if v != 0 { 255 } else { 0 }).collect();
    GrayImage::from_raw(w, h, data).unwrap_or_else(|| GrayImage::new(w, h))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_erode(m: &[u8], w: usize, h: usize, r: usize, at_border: bool) -> Vec<u8> {
        let mut out = vec![0; w * h];
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let mut ok = true;
                for dy in -(r as i64)..=r as i64 {
                    for dx in -(r as i64)..=r as i64 {
                        let (xx, yy) = (x + dx, y + dy);
                        let inside = xx >= 0 && yy >= 0 && xx < w as i64 && yy < h as i64;
                        let v = if inside {
                            m[(yy as usize) * w + xx as usize] != 0
                        } else {
                            !at_border
                        };
                        ok &= v;
                    }
                }
                out[y as usize * w + x as usize] = u8::from(ok);
            }
        }
        out
    }

    #[test]
    fn erosion_matches_brute_force() {
        let (w, h) = (23, 17);
        let mut state = 12345u64;
        let m: Vec<u8> = (0..w * h)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                u8::from(!(state >> 33).is_multiple_of(7))
            })
            .collect();
        for r in [0, 1, 2, 3, 5, 12, 30] {
            for at_border in [false, true] {
                let mut fast = m.clone();
                erode(&mut fast, w, h, r, at_border);
                assert_eq!(
                    fast,
                    brute_erode(&m, w, h, r, at_border),
                    "r={r} border={at_border}"
                );
            }
        }
    }

    #[test]
    fn thresholds_bracket_largest_peak() {
        // Dark rocks around 40, big snow peak around 160, sky around 235.
        let mut hist = [0u32; 256];
        let mut add = |c: f64, s: f64, n: f64| {
            for (i, hv) in hist.iter_mut().enumerate() {
                *hv += (n * (-((i as f64 - c).powi(2)) / (2.0 * s * s)).exp()) as u32;
            }
        };
        add(40.0, 8.0, 500.0);
        add(160.0, 15.0, 3000.0);
        add(235.0, 5.0, 800.0);
        // Noise spikes that a naive minimum search would stop at.
        hist[150] += 200;
        hist[170] += 200;
        let [lo, hi] = thresholds(&hist, &MaskParams::default());
        assert!((70..=110).contains(&lo), "lo {lo}");
        assert!((195..=225).contains(&hi), "hi {hi}");
    }

    #[test]
    fn thresholds_of_degenerate_histograms() {
        let p = MaskParams::default();
        assert_eq!(thresholds(&[0; 256], &p), [0, 255]);
        let mut h = [0u32; 256];
        h[0] = 10;
        let [lo, hi] = thresholds(&h, &p);
        assert_eq!(lo, 0);
        assert!(hi > 0);
        let mut h = [0u32; 256];
        h[255] = 10;
        assert_eq!(thresholds(&h, &p)[1], 255);
    }
}
