//! Synthetic striated snow frames with known line angles, for tests and
//! benchmarks (no file IO; deterministic from a seed).
//!
//! Output: an 8-bit gray image and a per-pixel label map ([`Label`]): a sky
//! band at the top (smooth, bright, wavy horizon), snow with straight
//! striations at a known image angle (one or two regions, split by a slanted
//! boundary), dark rocks (ellipses), a multiplicative lighting gradient,
//! blotchy low-frequency noise and per-pixel grain. Striations are alternating
//! light and dark bands of random width (`period_px` on average) with softened
//! edges; their amplitude varies slowly along the bands but their edges stay
//! straight, so the true angle is exact everywhere in a region.
//!
//! Angles follow the crate convention: radians in code, counter-clockwise
//! from the image horizontal, positive rising to the right (v down).
//!
//! Does not: model perspective (bands are parallel in the image) or render a
//! world; the simulator's renderer does that.

use crate::grid::CellRect;
use image::GrayImage;

/// What a synthetic pixel shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Label {
    /// Sky band.
    Sky = 0,
    /// A dark rock.
    Rock = 1,
    /// Snow of region 0 (left of the split).
    Snow0 = 2,
    /// Snow of region 1 (right of the split).
    Snow1 = 3,
}

/// Parameters of a synthetic frame.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthParams {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Seed of all randomness.
    pub seed: u64,
    /// Striation angle of region 0 and region 1, degrees (crate convention).
    pub angle_deg: [f64; 2],
    /// Region boundary at u = `split_frac` · width at mid-height (slanted by
    /// 10 %); `None` for a single region (region 0 everywhere).
    pub split_frac: Option<f64>,
    /// Mean striation period (one light plus one dark band), pixels.
    pub period_px: f64,
    /// Height of the sky band as a fraction of the image height.
    pub sky_frac: f64,
    /// Number of dark rocks.
    pub rocks: usize,
    /// Striation half-amplitude, gray levels.
    pub contrast: f64,
    /// Mean snow gray level.
    pub snow_level: f64,
    /// Relative brightness change across the image (multiplicative).
    pub lighting_gradient: f64,
    /// Standard deviation of the per-pixel grain, gray levels.
    pub grain_sigma: f64,
    /// Amplitude of the blotchy low-frequency noise, gray levels.
    pub blotch_amplitude: f64,
    /// 0 for a clear, bright sky. Above 0: grey clouds in the snow's gray
    /// range, textured with this amplitude (gray levels): the paper's
    /// Fig. 3(d) case that the histogram mask cannot remove.
    pub cloud_contrast: f64,
}

impl Default for SynthParams {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            seed: 1,
            angle_deg: [15.0, 15.0],
            split_frac: None,
            period_px: 24.0,
            sky_frac: 0.2,
            rocks: 2,
            contrast: 28.0,
            snow_level: 150.0,
            lighting_gradient: 0.25,
            grain_sigma: 6.0,
            blotch_amplitude: 5.0,
            cloud_contrast: 0.0,
        }
    }
}

/// A synthetic frame and its ground truth.
#[derive(Clone, Debug)]
pub struct SynthImage {
    /// The frame.
    pub image: GrayImage,
    /// One [`Label`] per pixel, row-major.
    pub labels: Vec<Label>,
    /// Striation angle of region 0 and 1, radians.
    pub angle_rad: [f64; 2],
}

/// Ground truth of one cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellTruth {
    /// Fraction of sky pixels.
    pub sky_frac: f64,
    /// Fraction of rock pixels.
    pub rock_frac: f64,
    /// Fraction of snow pixels of region 0 and 1.
    pub snow_frac: [f64; 2],
}

impl CellTruth {
    /// The angle of the snow region covering at least `min_frac` of the cell.
    pub fn dominant_angle(&self, img: &SynthImage, min_frac: f64) -> Option<f64> {
        (0..2)
            .find(|&r| self.snow_frac[r] >= min_frac)
            .map(|r| img.angle_rad[r])
    }
}

impl SynthImage {
    /// Label fractions inside a cell.
    pub fn cell_truth(&self, rect: &CellRect) -> CellTruth {
        let w = self.image.width() as usize;
        let mut counts = [0usize; 4];
        for y in rect.y0..rect.y1 {
            for x in rect.x0..rect.x1 {
                counts[self.labels[y * w + x] as usize] += 1;
            }
        }
        let n = (rect.width() * rect.height()).max(1) as f64;
        CellTruth {
            sky_frac: counts[0] as f64 / n,
            rock_frac: counts[1] as f64 / n,
            snow_frac: [counts[2] as f64 / n, counts[3] as f64 / n],
        }
    }
}

/// SplitMix64: a small deterministic generator.
#[derive(Clone, Debug)]
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.f64()
    }
    /// Approximately standard normal (Irwin-Hall, 4 uniforms).
    fn normal(&mut self) -> f64 {
        (self.f64() + self.f64() + self.f64() + self.f64() - 2.0) * 3f64.sqrt()
    }
}

/// Value noise: random values on a grid of spacing `cell_px`, bilinear.
struct ValueNoise {
    gw: usize,
    cell_px: f64,
    v: Vec<f64>,
}

impl ValueNoise {
    fn new(rng: &mut Rng, w: usize, h: usize, cell_px: f64) -> Self {
        let cell_px = cell_px.max(1.0);
        let gw = (w as f64 / cell_px) as usize + 2;
        let gh = (h as f64 / cell_px) as usize + 2;
        let v = (0..gw * gh).map(|_| rng.range(-1.0, 1.0)).collect();
        Self { gw, cell_px, v }
    }
    fn at(&self, x: f64, y: f64) -> f64 {
        let (gx, gy) = (x / self.cell_px, y / self.cell_px);
        let (ix, iy) = (gx as usize, gy as usize);
        let (fx, fy) = (gx - ix as f64, gy - iy as f64);
        let (fx, fy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
        let g = |i: usize, j: usize| self.v[j * self.gw + i];
        let a = g(ix, iy) * (1.0 - fx) + g(ix + 1, iy) * fx;
        let b = g(ix, iy + 1) * (1.0 - fx) + g(ix + 1, iy + 1) * fx;
        a * (1.0 - fy) + b * fy
    }
}

/// A 1-D striation profile in [-1, 1] along the band normal, sampled every
/// quarter pixel over [-len/2, len/2].
struct Profile {
    half_len: f64,
    s: Vec<f64>,
}

impl Profile {
    fn new(rng: &mut Rng, len: f64, period: f64) -> Self {
        const STEP: f64 = 0.25;
        let n = (len / STEP) as usize + 2;
        let mut raw = vec![0.0; n];
        let mut i = 0;
        let mut sign = 1.0;
        while i < n {
            let width = rng.range(0.3, 0.7) * period / STEP;
            let amp = sign * rng.range(0.25, 1.0);
            let end = (i + width.max(1.0) as usize).min(n);
            raw[i..end].fill(amp);
            i = end;
            sign = -sign;
        }
        // Soften edges: Gaussian of σ = 1 px (4 samples).
        let k: Vec<f64> = (-12i64..=12)
            .map(|j| (-((j * j) as f64) / 32.0).exp())
            .collect();
        let ks: f64 = k.iter().sum();
        let s = (0..n)
            .map(|i| {
                let mut acc = 0.0;
                for (j, &kj) in (-12i64..=12).zip(&k) {
                    let idx = (i as i64 + j).clamp(0, n as i64 - 1) as usize;
                    acc += kj * raw[idx];
                }
                acc / ks
            })
            .collect();
        Self {
            half_len: len / 2.0,
            s,
        }
    }
    fn at(&self, t: f64) -> f64 {
        let f = ((t + self.half_len) / 0.25).max(0.0);
        let i = (f as usize).min(self.s.len() - 2);
        let a = (f - i as f64).min(1.0);
        self.s[i] * (1.0 - a) + self.s[i + 1] * a
    }
}

/// Renders a synthetic frame.
pub fn striated(p: &SynthParams) -> SynthImage {
    let (w, h) = (p.width as usize, p.height as usize);
    let mut rng = Rng(p.seed ^ 0x005E_ED0F_5A0A);
    let diag = ((w * w + h * h) as f64).sqrt() + 4.0;
    let scale = w.max(1) as f64 / 640.0;
    let profiles = [
        Profile::new(&mut rng, diag, p.period_px),
        Profile::new(&mut rng, diag, p.period_px),
    ];
    let amp_noise = ValueNoise::new(&mut rng, w, h, 60.0 * scale);
    let blotch = ValueNoise::new(&mut rng, w, h, 6.0 * scale);
    let horizon_phase = rng.range(0.0, std::f64::consts::TAU);
    // Clouds draw from their own stream so that they leave the rest unchanged.
    let mut cloud_rng = Rng(p.seed ^ 0xC10D_C10D_C10D_C10D);
    let clouds = [
        ValueNoise::new(&mut cloud_rng, w, h, 45.0 * scale),
        ValueNoise::new(&mut cloud_rng, w, h, 12.0 * scale),
    ];
    let rocks: Vec<(f64, f64, f64, f64, f64)> = (0..p.rocks)
        .map(|_| {
            let cx = rng.range(0.1, 0.9) * w as f64;
            let cy = rng.range(p.sky_frac + 0.15, 0.95) * h as f64;
            let a = rng.range(0.03, 0.07) * w as f64;
            let b = a * rng.range(0.5, 1.0);
            let level = rng.range(35.0, 65.0);
            (cx, cy, a, b, level)
        })
        .collect();
    let angle_rad = [p.angle_deg[0].to_radians(), p.angle_deg[1].to_radians()];
    // Band normals (crate convention: direction (cos a, -sin a), v down).
    let normals = angle_rad.map(|a| (a.sin(), a.cos()));
    let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
    let mut data = vec![0u8; w * h];
    let mut labels = vec![Label::Sky; w * h];
    for y in 0..h {
        for x in 0..w {
            let (u, v) = (x as f64 + 0.5, y as f64 + 0.5);
            let horizon =
                h as f64 * (p.sky_frac + 0.02 * (u / w as f64 * 9.0 + horizon_phase).sin());
            let (label, value) = if v < horizon {
                let t = v / horizon.max(1.0);
                let value = if p.cloud_contrast > 0.0 {
                    let c = 0.7 * clouds[0].at(u, v) + 0.3 * clouds[1].at(u, v);
                    p.snow_level + 10.0 - 10.0 * t + p.cloud_contrast * c + 2.0 * rng.normal()
                } else {
                    238.0 - 22.0 * t + 1.5 * rng.normal()
                };
                (Label::Sky, value)
            } else if let Some(r) = rocks
                .iter()
                .find(|r| ((u - r.0) / r.2).powi(2) + ((v - r.1) / r.3).powi(2) <= 1.0)
            {
                (
                    Label::Rock,
                    r.4 + 10.0 * blotch.at(u, v) + 8.0 * rng.normal(),
                )
            } else {
                let region = match p.split_frac {
                    Some(f) => usize::from(u > w as f64 * (f + 0.1 * (v / h as f64 - 0.5))),
                    None => 0,
                };
                let (nx, ny) = normals[region];
                let t = (u - cx) * nx + (v - cy) * ny;
                let amp = p.contrast * (0.75 + 0.25 * amp_noise.at(u, v));
                let light =
                    1.0 + p.lighting_gradient * ((u / w as f64 - 0.5) + 0.5 * (v / h as f64 - 0.5));
                let s = (p.snow_level + amp * profiles[region].at(t)) * light
                    + p.blotch_amplitude * blotch.at(u, v)
                    + p.grain_sigma * rng.normal();
                (
                    if region == 0 {
                        Label::Snow0
                    } else {
                        Label::Snow1
                    },
                    s,
                )
            };
            data[y * w + x] = value.round().clamp(0.0, 255.0) as u8;
            labels[y * w + x] = label;
        }
    }
    let image = GrayImage::from_raw(p.width, p.height, data)
        .unwrap_or_else(|| GrayImage::new(p.width, p.height));
    SynthImage {
        image,
        labels,
        angle_rad,
    }
}

/// The deterministic 640×480 benchmark frame: two regions (15° and -10°),
/// sky band, two rocks, seed 1.
pub fn bench_frame() -> GrayImage {
    striated(&SynthParams {
        angle_deg: [15.0, -10.0],
        split_frac: Some(0.55),
        ..Default::default()
    })
    .image
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_and_labelled() {
        let p = SynthParams {
            width: 160,
            height: 120,
            ..Default::default()
        };
        let a = striated(&p);
        let b = striated(&p);
        assert_eq!(a.image, b.image);
        assert!(a.labels[0] == Label::Sky);
        assert!(a.labels.iter().filter(|&&l| l == Label::Snow0).count() > 160 * 120 / 2);
        let c = striated(&SynthParams { seed: 2, ..p });
        assert_ne!(a.image, c.image);
        let tiny = striated(&SynthParams {
            width: 1,
            height: 1,
            ..Default::default()
        });
        assert_eq!(tiny.image.dimensions(), (1, 1));
    }
}
