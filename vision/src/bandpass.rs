//! Stage 3: band-pass by difference of Gaussians (paper Sec. IV-B).
//!
//! Input: 8-bit gray pixels, row-major, `w` × `h`. Output: `f32` band-passed
//! image `G(σ_low) * I - G(σ_high) * I` (gray levels, zero mean on flat
//! areas), with `σ_high = ratio · σ_low` (the paper uses twice). The low-pass
//! removes the fine snow grain, the subtraction removes illumination
//! gradients and large shapes, leaving the mid-band striations.
//!
//! Each Gaussian is applied separably (rows, then columns) with a kernel
//! truncated at `truncate_sigmas · σ` and replicated borders. The inner loops
//! run along whole rows so the compiler vectorises them.
//!
//! With `decimate` (default), the wide Gaussian is computed as a cascade on
//! the low-passed image L = G(σ_low) * I, which is band-limited: L is
//! averaged over f×f blocks (f a power of two ≤ 0.785 σ_low, so L's response
//! at the new Nyquist frequency is below e^-8), blurred at the reduced
//! resolution by the remaining σ = sqrt(σ_high² - σ_low² - (f² - 1)/12) / f and
//! interpolated back bilinearly. The result differs from the direct DoG by
//! well under 1 % of the striation response (see the tests) and costs a third
//! of it at 640 px and a tenth at 4000 px. `decimate = false` gives the direct
//! computation.
//!
//! Does not: threshold or normalise contrast (Canny's thresholds are adaptive).

use crate::scratch;
use image::GrayImage;

/// Parameters of the difference-of-Gaussians band-pass.
#[derive(Clone, Debug, PartialEq)]
pub struct BandPassParams {
    /// σ of the low-pass Gaussian (removes grain), pixels.
    pub sigma_low_px: f64,
    /// σ_high / σ_low; the paper uses 2.
    pub sigma_ratio: f64,
    /// Kernel half-width in units of σ.
    pub truncate_sigmas: f64,
    /// Compute the wide Gaussian at reduced resolution (see the module doc).
    pub decimate: bool,
}

impl BandPassParams {
    /// Defaults for a `width`-pixel-wide image: σ_low = width / 200 (3.2 px at
    /// 640, passing striations of roughly 10-60 px period), at least 0.5 px.
    pub fn for_size(width: u32, _height: u32) -> Self {
        Self {
            sigma_low_px: (width as f64 / 200.0).max(0.5),
            sigma_ratio: 2.0,
            truncate_sigmas: 3.0,
            decimate: true,
        }
    }
}

impl Default for BandPassParams {
    fn default() -> Self {
        Self::for_size(640, 480)
    }
}

/// Half of a normalised Gaussian kernel: `k[0]` is the centre tap, the full
/// kernel is `k[r]..k[1], k[0], k[1]..k[r]`.
pub fn half_kernel(sigma: f64, truncate_sigmas: f64) -> Vec<f32> {
    if sigma.is_nan() || sigma <= 0.0 || !sigma.is_finite() {
        return vec![1.0];
    }
    // Capped so that absurd parameters cannot exhaust memory.
    let r = ((truncate_sigmas.max(1.0) * sigma).ceil().min(1e6) as usize).max(1);
    let k: Vec<f64> = (0..=r)
        .map(|i| (-((i * i) as f64) / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum = k[0] + 2.0 * k[1..].iter().sum::<f64>();
    k.iter().map(|&v| (v / sum) as f32).collect()
}

/// Horizontal pass of one row: `padded` holds the row with `r` replicated
/// pixels on both sides.
fn conv_row(padded: &[f32], k: &[f32], out: &mut [f32]) {
    let r = k.len() - 1;
    let w = out.len();
    let centre = &padded[r..r + w];
    for (o, &c) in out.iter_mut().zip(centre) {
        *o = k[0] * c;
    }
    for (i, &ki) in k.iter().enumerate().skip(1) {
        let a = &padded[r - i..r - i + w];
        let b = &padded[r + i..r + i + w];
        for ((o, &av), &bv) in out.iter_mut().zip(a).zip(b) {
            *o += ki * (av + bv);
        }
    }
}

/// Vertical pass for output row `y`.
fn conv_col(src: &[f32], w: usize, h: usize, y: usize, k: &[f32], out: &mut [f32]) {
    let row = |yy: i64| {
        let yy = yy.clamp(0, h as i64 - 1) as usize;
        &src[yy * w..(yy + 1) * w]
    };
    for (o, &c) in out.iter_mut().zip(row(y as i64)) {
        *o = k[0] * c;
    }
    for (i, &ki) in k.iter().enumerate().skip(1) {
        let a = row(y as i64 - i as i64);
        let b = row(y as i64 + i as i64);
        for ((o, &av), &bv) in out.iter_mut().zip(a).zip(b) {
            *o += ki * (av + bv);
        }
    }
}

/// Separable Gaussian blur of an `f32` image, replicated borders.
pub fn gaussian_blur(src: &[f32], w: usize, h: usize, k: &[f32]) -> Vec<f32> {
    let mut tmp = scratch::filled(w * h, 0.0f32);
    if w == 0 || h == 0 {
        return tmp;
    }
    let r = k.len() - 1;
    let mut padded = vec![0.0f32; w + 2 * r];
    for y in 0..h {
        let row = &src[y * w..(y + 1) * w];
        padded[..r].fill(row[0]);
        padded[r..r + w].copy_from_slice(row);
        padded[r + w..].fill(row[w - 1]);
        conv_row(&padded, k, &mut tmp[y * w..(y + 1) * w]);
    }
    let mut out = scratch::filled(w * h, 0.0f32);
    for (y, o) in out.chunks_exact_mut(w).enumerate() {
        conv_col(&tmp, w, h, y, k, o);
    }
    scratch::give(tmp);
    out
}

/// The band-passed image `G(σ_low) * I - G(σ_high) * I`, row-major `f32`.
///
/// Both horizontal passes share the symmetric tap sums of one padded row; the
/// vertical passes write the difference directly.
pub fn dog(gray: &[u8], w: usize, h: usize, params: &BandPassParams) -> Vec<f32> {
    if w == 0 || h == 0 || gray.len() != w * h {
        return vec![0.0; w * h];
    }
    // A Gaussian much wider than the image is a constant there: cap σ.
    let cap = 2.0 * w.max(h) as f64;
    let (sl, sh) = (
        params.sigma_low_px.min(cap),
        (params.sigma_low_px * params.sigma_ratio).min(cap),
    );
    let capped = BandPassParams {
        sigma_low_px: sl,
        sigma_ratio: if sl > 0.0 {
            sh / sl
        } else {
            params.sigma_ratio
        },
        ..params.clone()
    };
    let params = &capped;
    // Only where the image is large against the kernel (else borders dominate).
    if params.decimate && sl.is_finite() && sh.is_finite() && (w.min(h) as f64) >= 6.0 * sh {
        let mut f = 1usize;
        while (2 * f) as f64 <= 0.785 * sl && 2 * f <= w.min(h) {
            f *= 2;
        }
        let var_rem = sh * sh - sl * sl - ((f * f) as f64 - 1.0) / 12.0;
        if f >= 2 && var_rem > 0.0 {
            return dog_decimated(gray, w, h, params, f, var_rem.sqrt() / f as f64);
        }
    }
    dog_direct(gray, w, h, params)
}

/// DoG with the wide Gaussian at 1/f resolution; `sigma_rem` in reduced pixels.
fn dog_decimated(
    gray: &[u8],
    w: usize,
    h: usize,
    params: &BandPassParams,
    f: usize,
    sigma_rem: f64,
) -> Vec<f32> {
    let mut src = scratch::filled(w * h, 0.0f32);
    for (s, &p) in src.iter_mut().zip(gray) {
        *s = p as f32;
    }
    let mut low = gaussian_blur(
        &src,
        w,
        h,
        &half_kernel(params.sigma_low_px, params.truncate_sigmas),
    );
    scratch::give(src);
    // f×f block means, replicated borders for partial blocks.
    let (dw, dh) = (w.div_ceil(f), h.div_ceil(f));
    let mut dec = scratch::filled(dw * dh, 0.0f32);
    let mut colsum = vec![0.0f32; w];
    let inv = 1.0 / (f * f) as f32;
    for by in 0..dh {
        colsum.fill(0.0);
        for k in 0..f {
            let y = (by * f + k).min(h - 1);
            for (c, &v) in colsum.iter_mut().zip(&low[y * w..(y + 1) * w]) {
                *c += v;
            }
        }
        for bx in 0..dw {
            let mut acc = 0.0f32;
            for k in 0..f {
                acc += colsum[(bx * f + k).min(w - 1)];
            }
            dec[by * dw + bx] = acc * inv;
        }
    }
    let high = gaussian_blur(
        &dec,
        dw,
        dh,
        &half_kernel(sigma_rem, params.truncate_sigmas),
    );
    scratch::give(dec);
    // Bilinear interpolation back; block i is centred on full-res pixel
    // coordinate f·i + (f - 1) / 2.
    let coord = |x: usize, n: usize| -> (usize, usize, f32) {
        let t = (x as f64 - (f as f64 - 1.0) * 0.5) / f as f64;
        if t <= 0.0 {
            return (0, 0, 0.0);
        }
        let i0 = (t.floor() as usize).min(n - 1);
        let i1 = (i0 + 1).min(n - 1);
        (i0, i1, (t - t.floor()) as f32)
    };
    let xs: Vec<(usize, usize, f32)> = (0..w).map(|x| coord(x, dw)).collect();
    let mut row = vec![0.0f32; dw];
    let mut up = vec![0.0f32; w];
    for y in 0..h {
        let (i0, i1, wy) = coord(y, dh);
        let (r0, r1) = (&high[i0 * dw..(i0 + 1) * dw], &high[i1 * dw..(i1 + 1) * dw]);
        for ((o, &a), &b) in row.iter_mut().zip(r0).zip(r1) {
            *o = a + (b - a) * wy;
        }
        for (u, &(x0, x1, wx)) in up.iter_mut().zip(&xs) {
            *u = row[x0] + (row[x1] - row[x0]) * wx;
        }
        for (l, &u) in low[y * w..(y + 1) * w].iter_mut().zip(&up) {
            *l -= u;
        }
    }
    scratch::give(high);
    low
}

/// The direct DoG: both Gaussians at full resolution.
fn dog_direct(gray: &[u8], w: usize, h: usize, params: &BandPassParams) -> Vec<f32> {
    let k_low = half_kernel(params.sigma_low_px, params.truncate_sigmas);
    let k_high = half_kernel(
        params.sigma_low_px * params.sigma_ratio,
        params.truncate_sigmas,
    );
    let (rl, rh) = (k_low.len() - 1, k_high.len() - 1);
    let r = rl.max(rh);
    // Horizontal passes.
    let mut tl = scratch::filled(w * h, 0.0f32);
    let mut th = scratch::filled(w * h, 0.0f32);
    let mut padded = vec![0.0f32; w + 2 * r];
    let mut sum = vec![0.0f32; w];
    for y in 0..h {
        let row = &gray[y * w..(y + 1) * w];
        padded[..r].fill(row[0] as f32);
        for (p, &v) in padded[r..r + w].iter_mut().zip(row) {
            *p = v as f32;
        }
        padded[r + w..].fill(row[w - 1] as f32);
        let ol = &mut tl[y * w..(y + 1) * w];
        let oh = &mut th[y * w..(y + 1) * w];
        for ((a, b), &c) in ol.iter_mut().zip(oh.iter_mut()).zip(&padded[r..r + w]) {
            *a = k_low[0] * c;
            *b = k_high[0] * c;
        }
        for i in 1..=r {
            let pa = &padded[r - i..r - i + w];
            let pb = &padded[r + i..r + i + w];
            for ((s, &a), &b) in sum.iter_mut().zip(pa).zip(pb) {
                *s = a + b;
            }
            if i <= rl {
                let k = k_low[i];
                for (o, &s) in ol.iter_mut().zip(&sum) {
                    *o += k * s;
                }
            }
            if i <= rh {
                let k = k_high[i];
                for (o, &s) in oh.iter_mut().zip(&sum) {
                    *o += k * s;
                }
            }
        }
    }
    // Vertical passes, difference written directly.
    let mut out = scratch::filled(w * h, 0.0f32);
    let mut tmp = vec![0.0f32; w];
    for (y, o) in out.chunks_exact_mut(w).enumerate() {
        conv_col(&tl, w, h, y, &k_low, o);
        conv_col(&th, w, h, y, &k_high, &mut tmp);
        for (a, &b) in o.iter_mut().zip(&tmp) {
            *a -= b;
        }
    }
    scratch::give(tl);
    scratch::give(th);
    out
}

/// The band-passed image for display: 128 + 127 · v / max|v|.
pub fn display_image(bp: &[f32], w: u32, h: u32) -> GrayImage {
    let m = bp.iter().fold(0.0f32, |m, &v| m.max(v.abs()));
    let scale = if m > 0.0 { 127.0 / m } else { 0.0 };
    let data = bp
        .iter()
        .map(|&v| (128.0 + v * scale).round().clamp(0.0, 255.0) as u8)
        .collect();
    GrayImage::from_raw(w, h, data).unwrap_or_else(|| GrayImage::new(w, h))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_is_normalised() {
        for s in [0.6, 1.0, 3.2, 10.0] {
            let k = half_kernel(s, 3.0);
            let sum: f32 = k[0] + 2.0 * k[1..].iter().sum::<f32>();
            assert!((sum - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn blur_matches_direct_convolution() {
        let (w, h) = (13, 9);
        let src: Vec<f32> = (0..w * h).map(|i| ((i * 37) % 101) as f32).collect();
        let k = half_kernel(1.5, 3.0);
        let r = k.len() as i64 - 1;
        let fast = gaussian_blur(&src, w, h, &k);
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let mut s = 0.0f64;
                for dy in -r..=r {
                    for dx in -r..=r {
                        let xx = (x + dx).clamp(0, w as i64 - 1) as usize;
                        let yy = (y + dy).clamp(0, h as i64 - 1) as usize;
                        s += (k[dx.unsigned_abs() as usize] * k[dy.unsigned_abs() as usize]) as f64
                            * src[yy * w + xx] as f64;
                    }
                }
                assert!((s - fast[y as usize * w + x as usize] as f64).abs() < 1e-3);
            }
        }
    }

    #[test]
    fn dog_rejects_constant_and_ramp_passes_midband() {
        let (w, h) = (64, 48);
        let p = BandPassParams {
            sigma_low_px: 2.0,
            ..Default::default()
        };
        let flat = vec![100u8; w * h];
        assert!(dog(&flat, w, h, &p).iter().all(|v| v.abs() < 1e-3));
        // Stripes of period 14 px: strong response. Grain (period 2): weak.
        let stripes: Vec<u8> = (0..w * h)
            .map(|i| if (i % w) % 14 < 7 { 80 } else { 160 })
            .collect();
        let grain: Vec<u8> = (0..w * h)
            .map(|i| if (i % w + i / w) % 2 == 0 { 80 } else { 160 })
            .collect();
        let amp = |v: Vec<f32>| {
            v.iter()
                .skip(w * (h / 2))
                .take(w)
                .fold(0.0f32, |m, x| m.max(x.abs()))
        };
        let a_stripes = amp(dog(&stripes, w, h, &p));
        let a_grain = amp(dog(&grain, w, h, &p));
        assert!(
            a_stripes > 20.0 * a_grain,
            "stripes {a_stripes} grain {a_grain}"
        );
    }

    #[test]
    fn decimated_dog_matches_direct() {
        for (w, h, sigma) in [
            (640, 480, 3.2),
            (203, 151, 2.0),
            (1200, 900, 6.0),
            (2000, 1500, 10.0),
        ] {
            let img = crate::synth::striated(&crate::synth::SynthParams {
                width: w,
                height: h,
                period_px: 7.0 * sigma,
                ..Default::default()
            })
            .image;
            let p = BandPassParams {
                sigma_low_px: sigma,
                ..Default::default()
            };
            let (wu, hu) = (w as usize, h as usize);
            let fast = dog(img.as_raw(), wu, hu, &p);
            let direct = dog(
                img.as_raw(),
                wu,
                hu,
                &BandPassParams {
                    decimate: false,
                    ..p
                },
            );
            let peak = direct.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            let rms = (fast
                .iter()
                .zip(&direct)
                .map(|(a, b)| ((a - b) as f64).powi(2))
                .sum::<f64>()
                / fast.len() as f64)
                .sqrt();
            eprintln!("{w}x{h} sigma {sigma}: rms diff {rms:.4} peak {peak:.2}");
            assert!(peak > 5.0);
            assert!(
                rms < 0.01 * peak as f64,
                "{w}x{h} sigma {sigma}: rms diff {rms} vs peak {peak}"
            );
        }
    }
}
