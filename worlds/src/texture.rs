//! Procedural, seeded snow albedo: sastrugi-like light/dark bands plus fine grain.
//!
//! Input: a world point `(x_m, y_m)` (ENU metres) and the pixel footprint on
//! the ground (metres; either isotropic, or as the two ground-plane
//! derivatives of the hit point per pixel step). Output: albedo in `[0, 1]`.
//!
//! Model. Let `a` be the unit stripe direction (the direction the bands run
//! along, `stripe_direction_deg` counter-clockwise from +x) and
//! `c = (-a_y, a_x)` the unit vector across the bands (90° counter-clockwise
//! from `a`). The band coordinate is
//! `s = p·c + A·sin(2π (p·a)/λ + φ1) + ¼A·sin(2π (p·a)/(0.47 λ) + φ2)`
//! (meander amplitude `A`, wavelength `λ`). Along `s` a seeded table of
//! half-bands alternates light and dark; each half-band has a random width in
//! `[period_min/2, period_max/2]` and a random contrast factor. Edges between
//! half-bands are smoothstep ramps whose half-width is
//! `min(w_left, w_right) / (2·sharpness)`. Grain is 2D value noise of size
//! `grain_scale_m` (a seeded periodic 256 × 256 lattice, smoothstep-interpolated,
//! its axes turned to the bands' direction modulo 90°; see `grain_turn_rad`).
//!
//! Pre-filtering (anti-aliasing): a box/Gaussian filter of standard deviation
//! `σ` attenuates a sinusoid of period `P` by `exp(-2π²σ²/P²)`; each band's
//! deviation from the mean and the grain are multiplied by that factor, with
//! `σ = footprint / 2` and `P` = the local light+dark cycle (`2·w`) or the
//! grain size. Edge ramps widen with `σ` too. Detail finer than the footprint
//! therefore fades to the mean albedo instead of aliasing. For speed the
//! filtered band profile is tabulated at construction in a 1D pyramid
//! (level `j`: spacing `ds0·2^j`, footprint `ds0·2^(j+1)`, `ds0` a tenth of
//! the narrowest half-band) and looked up with linear interpolation in `s`
//! and between levels (a 1D mip-map, Williams, "Pyramidal Parametrics",
//! SIGGRAPH 1983); the analytic version is kept as the test reference.
//!
//! A second band family (`second_stripe_direction_deg`, off by default) is
//! a second table of the same kind in its own direction whose deviation is
//! added to the first's albedo (then clamped).
//!
//! Deliberately not done: no 2D sastrugi shapes, no colour, no lighting (the
//! renderer shades), no texture images.

use crate::noise::{exp_neg_approx, fast_floor, floor_i64, mix64, unit_from_hash};
use crate::TextureParams;
use glam::DVec2;

/// Number of half-bands in the periodic band table (even, so light/dark
/// alternation is consistent across the wrap).
const HALF_BANDS: usize = 1024;

/// Edge of the periodic grain lattice tile (period `GRAIN_TILE · grain_scale_m`,
/// 7.7 m at the default 3 cm grain: far larger than any grain feature).
const GRAIN_TILE: usize = 256;

/// Largest batch of [`Texture::albedo_batch`] (its stage buffers live on
/// the stack).
pub(crate) const BATCH: usize = 32;

/// Precomputed band table for one world.
#[derive(Clone, Debug)]
pub(crate) struct Texture {
    params: TextureParams,
    along: DVec2,
    across: DVec2,
    phase1: f64,
    phase2: f64,
    /// Half-band left edges along `s`, metres; `edges[HALF_BANDS]` = period.
    edges: Vec<f64>,
    /// Signed deviation of each half-band from the base albedo.
    deviation: Vec<f64>,
    /// Lookup: first half-band overlapping bin `k` (bins of width `bin_m`).
    bins: Vec<u32>,
    bin_m: f64,
    period_m: f64,
    /// `P(1 − 2⁻⁵⁰)` and `−P·2⁻¹⁰⁰⁰` for `P = period_m`, see `wrap_s`.
    wrap_zero_max_m: f64,
    wrap_minus_one_max_m: f64,
    /// Grain lattice values minus ½, periodic `GRAIN_TILE × GRAIN_TILE`.
    grain: Box<[f32; GRAIN_TILE * GRAIN_TILE]>,
    /// Meander offset tabulated along `p·a` (linear interpolation).
    meander_t0: f64,
    meander_inv_step: f64,
    meander: Vec<f64>,
    /// Pre-filtered band deviations, coarsest last (see `band_lookup`).
    pyramid: Vec<Vec<f32>>,
    /// `inv_ds0 / 2^j` per pyramid level `j` (tabulated: a division per
    /// lookup otherwise).
    inv_ds: Vec<f64>,
    inv_ds0: f64,
    inv_two_ds0: f64,
    /// `1 / grain_scale_m`.
    inv_grain_m: f64,
    /// The grain lattice's axes turned to the bands, `(cos r, sin r)`
    /// (see [`grain_turn_rad`]); `None` when `r = 0` (bands along a world
    /// axis), where the lattice uses the world coordinates as they are.
    grain_axes: Option<(f64, f64)>,
}

/// The turn `r` of the grain lattice, radians: the stripe direction minus
/// 90°, reduced into `(−45°, 45°]` (the lattice looks the same every 90°).
/// Value noise on a square lattice is not isotropic: its smoothstep
/// interpolation leaves edges along the lattice's axes and diagonals,
/// which a line finder picks up where the grain is resolved (near the
/// camera). Turned with the bands, that structure keeps one orientation
/// relative to the striations whatever their azimuth, so that a world and
/// its drive turned together render the same texture.
fn grain_turn_rad(stripe_direction_deg: f64) -> f64 {
    let mut r = (stripe_direction_deg - 90.0).rem_euclid(90.0);
    if r > 45.0 {
        r -= 90.0;
    }
    r.to_radians()
}

#[inline]
fn smoothstep01(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Lateral meander offset (metres) at along-band coordinate `t` (metres).
fn meander_exact(params: &TextureParams, phase1: f64, phase2: f64, t: f64) -> f64 {
    let lambda = params.meander_wavelength_m;
    let amp = params.meander_amplitude_m;
    let tau = std::f64::consts::TAU;
    amp * (tau * t / lambda + phase1).sin()
        + 0.25 * amp * (tau * t / (0.47 * lambda) + phase2).sin()
}

impl Texture {
    /// `extent_m` is the world's size: the meander is tabulated over the
    /// range of `p·a` it spans (and computed directly outside it).
    pub(crate) fn new(params: &TextureParams, seed: u64, extent_m: [f64; 2]) -> Texture {
        let dir = params.stripe_direction_deg.to_radians();
        let along = DVec2::new(dir.cos(), dir.sin());
        let across = DVec2::new(-along.y, along.x);
        let mut state = mix64(seed ^ 0x5EED_7E87_0000_0001);
        let mut next = || {
            state = mix64(state);
            unit_from_hash(state)
        };
        let phase1 = next() * std::f64::consts::TAU;
        let phase2 = next() * std::f64::consts::TAU;
        let mut edges = Vec::with_capacity(HALF_BANDS + 1);
        let mut deviation = Vec::with_capacity(HALF_BANDS);
        let mut s = 0.0;
        let half_min = 0.5 * params.stripe_period_min_m;
        let half_max = 0.5 * params.stripe_period_max_m;
        for i in 0..HALF_BANDS {
            edges.push(s);
            let w = half_min + (half_max - half_min) * next();
            s += w;
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            let c = 1.0 - params.stripe_contrast_variation * next();
            deviation.push(sign * 0.5 * params.stripe_contrast * c);
        }
        edges.push(s);
        let period_m = s;
        let bin_m = half_min;
        let nbins = (period_m / bin_m).ceil() as usize + 1;
        let mut bins = Vec::with_capacity(nbins);
        let mut band = 0usize;
        for k in 0..nbins {
            let x = k as f64 * bin_m;
            while band + 1 < HALF_BANDS && edges[band + 1] <= x {
                band += 1;
            }
            bins.push(band as u32);
        }
        let corners = [
            0.0,
            along.x * extent_m[0],
            along.y * extent_m[1],
            along.x * extent_m[0] + along.y * extent_m[1],
        ];
        let t_lo = corners.iter().cloned().fold(f64::INFINITY, f64::min) - 2.0;
        let t_hi = corners.iter().cloned().fold(f64::NEG_INFINITY, f64::max) + 2.0;
        let step = (params.meander_wavelength_m / 200.0).max((t_hi - t_lo) / 65536.0);
        let n = ((t_hi - t_lo) / step).ceil() as usize + 2;
        let meander = (0..n)
            .map(|k| meander_exact(params, phase1, phase2, t_lo + k as f64 * step))
            .collect();
        let mut tex = Texture {
            pyramid: Vec::new(),
            inv_ds: Vec::new(),
            inv_grain_m: 1.0 / params.grain_scale_m,
            grain_axes: {
                let r = grain_turn_rad(params.stripe_direction_deg);
                (r != 0.0).then(|| (r.cos(), r.sin()))
            },
            inv_ds0: 0.0,
            inv_two_ds0: 0.0,
            meander_t0: t_lo,
            meander_inv_step: 1.0 / step,
            meander,
            params: params.clone(),
            along,
            across,
            phase1,
            phase2,
            edges,
            deviation,
            bins,
            bin_m,
            period_m,
            wrap_zero_max_m: period_m * (1.0 - 2f64.powi(-50)),
            wrap_minus_one_max_m: -period_m * 2f64.powi(-1000),
            grain: {
                let gs = mix64(seed ^ 0x6A41_0000_0000_0002);
                let mut g = Box::new([0.0f32; GRAIN_TILE * GRAIN_TILE]);
                for (k, v) in g.iter_mut().enumerate() {
                    *v = (unit_from_hash(mix64(gs ^ k as u64)) - 0.5) as f32;
                }
                g
            },
        };
        tex.build_pyramid();
        tex
    }

    /// Samples `band_exact` into the pre-filtered pyramid (finest spacing a
    /// tenth of the narrowest half-band, at most 2^17 samples; levels until
    /// the footprint exceeds 8 longest periods, where the bands are gone).
    fn build_pyramid(&mut self) {
        let half_min = 0.5 * self.params.stripe_period_min_m;
        let ds0 = (half_min / 10.0).max(self.period_m / (1u64 << 17) as f64);
        let mut levels = Vec::new();
        let mut ds = ds0;
        loop {
            let footprint = 2.0 * ds;
            let n = (self.period_m / ds).ceil() as usize + 2;
            let level: Vec<f32> = (0..n)
                .map(|k| {
                    let s = (k as f64 * ds).min(self.period_m);
                    self.band_exact(s, footprint) as f32
                })
                .collect();
            levels.push(level);
            if footprint > 8.0 * self.params.stripe_period_max_m || n < 4 {
                break;
            }
            ds *= 2.0;
        }
        self.inv_ds0 = 1.0 / ds0;
        self.inv_two_ds0 = 0.5 / ds0;
        self.inv_ds = (0..levels.len())
            .map(|j| self.inv_ds0 / (1u64 << j) as f64)
            .collect();
        self.pyramid = levels;
    }

    /// Value noise (smoothstep-interpolated lattice), in `[-½, ½]`, at
    /// lattice coordinates `(x, y)`.
    #[inline]
    fn grain_at(&self, x: f64, y: f64) -> f64 {
        // One conversion each for the lattice index and the cell origin
        // (`floor_i64` matches `fast_floor` exactly, see there).
        let (ix, iy) = (floor_i64(x), floor_i64(y));
        let (x0, y0) = (ix as f64, iy as f64);
        let fx = x - x0;
        let fy = y - y0;
        let fx = fx * fx * (3.0 - 2.0 * fx);
        let fy = fy * fy * (3.0 - 2.0 * fy);
        let m = GRAIN_TILE - 1;
        let (i0, j0) = ((ix as usize) & m, (iy as usize) & m);
        let (i1, j1) = ((i0 + 1) & m, (j0 + 1) & m);
        let g = |i: usize, j: usize| {
            f64::from(self.grain[(j * GRAIN_TILE + i) & (GRAIN_TILE * GRAIN_TILE - 1)])
        };
        let a = g(i0, j0) + (g(i1, j0) - g(i0, j0)) * fx;
        let b = g(i0, j1) + (g(i1, j1) - g(i0, j1)) * fx;
        a + (b - a) * fy
    }

    /// The unit vector across the bands (the direction `s` increases).
    pub(crate) fn across(&self) -> DVec2 {
        self.across
    }

    /// Band coordinate `s` (metres) of a world point.
    #[inline]
    fn band_coordinate(&self, p: DVec2) -> f64 {
        let t = p.dot(self.along);
        let x = (t - self.meander_t0) * self.meander_inv_step;
        let tabulated = if x >= 0.0 {
            // `as i64` is one instruction, `as usize` a dozen; for `x ≥ 0`
            // both give `floor(x)` (or a value past the table's end).
            let k = x as i64;
            match self.meander.get(k as usize..k as usize + 2) {
                Some(&[a, b]) => Some(a + (b - a) * (x - k as f64)),
                _ => None,
            }
        } else {
            None
        };
        let offset =
            tabulated.unwrap_or_else(|| meander_exact(&self.params, self.phase1, self.phase2, t));
        p.dot(self.across) + offset
    }

    /// Band deviation from the base albedo at band coordinate `s` (metres,
    /// in `[0, period)`), pre-filtered analytically for a footprint across the
    /// bands of `footprint_across_m`.
    fn band_exact(&self, s: f64, footprint_across_m: f64) -> f64 {
        let prm = &self.params;
        let bin = ((s / self.bin_m) as usize).min(self.bins.len() - 1);
        let mut i = self.bins[bin] as usize;
        while i + 1 < HALF_BANDS && self.edges[i + 1] <= s {
            i += 1;
        }
        let left = self.edges[i];
        let right = self.edges[i + 1];
        let w = right - left;
        let sigma = 0.5 * footprint_across_m.max(0.0);
        let atten = |width: f64| {
            let period = 2.0 * width;
            exp_neg_approx(2.0 * std::f64::consts::PI.powi(2) * sigma * sigma / (period * period))
        };
        let wrap = |k: isize| (k.rem_euclid(HALF_BANDS as isize)) as usize;
        let own = self.deviation[i] * atten(w);
        // Nearest edge and the neighbour across it.
        let (dist, nb) = if s - left < right - s {
            (s - left, wrap(i as isize - 1))
        } else {
            (right - s, wrap(i as isize + 1))
        };
        let nb_w = self.edges[nb + 1] - self.edges[nb];
        let ramp0 = 0.5 * w.min(nb_w) / prm.stripe_sharpness.max(1.0);
        let ramp = (ramp0 * ramp0 + sigma * sigma)
            .sqrt()
            .min(0.5 * w.min(nb_w));
        if dist < ramp {
            let other = self.deviation[nb] * atten(nb_w);
            // weight of the neighbour: 0.5 at the edge, 0 at distance `ramp`.
            let wn = 0.5 * (1.0 - smoothstep01(dist / ramp));
            own + (other - own) * wn
        } else {
            own
        }
    }

    /// Band coordinate wrapped into `[0, period)`.
    #[inline]
    fn wrapped_s(&self, p: DVec2) -> f64 {
        self.wrap_s(self.band_coordinate(p))
    }

    /// `(s0 − floor(s0/P)·P)` clamped to `[0, P]` (`P` the period), with
    /// `floor(s0/P)` taken without the division where its value is certain:
    /// `0` for `0 ≤ s0 ≤ P(1 − 2⁻⁵⁰)` (the rounded quotient stays below 1)
    /// and `−1` for `−P ≤ s0 ≤ −P·2⁻¹⁰⁰⁰` (it stays in `[−1, 0)`). Those
    /// two ranges hold nearly every point of a world, and the division is
    /// a long-latency step of every shaded pixel. Bit-identical to
    /// [`Texture::wrap_s_reference`] (tested).
    #[inline]
    fn wrap_s(&self, s0: f64) -> f64 {
        let period = self.period_m;
        let k = if s0 >= 0.0 && s0 <= self.wrap_zero_max_m {
            0.0
        } else if s0 >= -period && s0 <= self.wrap_minus_one_max_m {
            -1.0
        } else {
            fast_floor(s0 / period)
        };
        (s0 - k * period).clamp(0.0, period)
    }

    /// The plain formula [`Texture::wrap_s`] must reproduce.
    #[cfg(test)]
    pub(crate) fn wrap_s_reference(&self, s0: f64) -> f64 {
        (s0 - fast_floor(s0 / self.period_m) * self.period_m).clamp(0.0, self.period_m)
    }

    #[cfg(test)]
    pub(crate) fn wrap_s_for_test(&self, s0: f64) -> f64 {
        self.wrap_s(s0)
    }

    #[cfg(test)]
    pub(crate) fn period_for_test(&self) -> f64 {
        self.period_m
    }

    /// Band deviation looked up in the pre-filtered pyramid: level `j` holds
    /// `band_exact` sampled every `ds0·2^j` for a footprint of `ds0·2^(j+1)`;
    /// levels and samples are blended linearly.
    #[inline(always)]
    fn band_lookup(&self, s: f64, footprint_across_m: f64) -> f64 {
        let x = footprint_across_m * self.inv_two_ds0;
        let top = self.pyramid.len() - 1;
        let (j, frac) = if x <= 1.0 {
            (0, 0.0)
        } else {
            // log2 from the float's exponent and (linearised) mantissa.
            let bits = x.to_bits();
            let e = ((bits >> 52) & 0x7ff) as usize - 1023;
            let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
            (e, m - 1.0)
        };
        if j >= top {
            return 0.0;
        }
        let sample = |level: &[f32], inv_ds: f64| -> f64 {
            let u = s * inv_ds;
            // `u ≥ 0` (or NaN, or −0): as in `band_coordinate`, the signed
            // conversion gives the same index as `as usize`, cheaper.
            let k = (u as i64).max(0);
            match level.get(k as usize..k as usize + 2) {
                Some(&[a, b]) => f64::from(a) + f64::from(b - a) * (u - k as f64),
                _ => level.last().map_or(0.0, |&v| f64::from(v)),
            }
        };
        let inv0 = self.inv_ds[j];
        let a = sample(&self.pyramid[j], inv0);
        if frac == 0.0 {
            return a;
        }
        let b = sample(&self.pyramid[j + 1], 0.5 * inv0);
        a + (b - a) * frac
    }

    /// Albedo from the analytic filter (slow; the reference for the pyramid).
    #[cfg(test)]
    pub(crate) fn albedo_exact(
        &self,
        p: DVec2,
        footprint_across_m: f64,
        footprint_grain_m: f64,
    ) -> f64 {
        let band = self.band_exact(self.wrapped_s(p), footprint_across_m);
        self.finish(p, band, footprint_grain_m)
    }

    /// The band deviation alone (no base albedo, no grain, no clamp) for a
    /// footprint across the bands of `footprint_across_m` metres: a second
    /// band family laid over the first.
    #[inline]
    pub(crate) fn band_deviation(&self, p: DVec2, footprint_across_m: f64) -> f64 {
        self.band_lookup(self.wrapped_s(p), footprint_across_m.max(0.0))
    }

    /// Albedo with separate footprints across the bands and for the grain (metres).
    #[inline]
    pub(crate) fn albedo(&self, p: DVec2, footprint_across_m: f64, footprint_grain_m: f64) -> f64 {
        let band = self.band_lookup(self.wrapped_s(p), footprint_across_m.max(0.0));
        self.finish(p, band, footprint_grain_m)
    }

    /// [`Texture::albedo`] of up to [`BATCH`] points (`out[k]` for `p[k]`,
    /// `footprint_across_m[k]`, `footprint_grain_m[k]`), stage by stage over
    /// the batch: each point's albedo is one long chain of dependent
    /// look-ups, divisions and roots, and short loops of independent
    /// iterations let the CPU overlap many chains. Each result is
    /// bit-identical to `albedo`'s (the same arithmetic per point).
    #[inline]
    pub(crate) fn albedo_batch(
        &self,
        p: &[DVec2],
        footprint_across_m: &[f64],
        footprint_grain_m: &[f64],
        out: &mut [f64],
    ) {
        debug_assert!(
            p.len() <= BATCH
                && footprint_across_m.len() == p.len()
                && footprint_grain_m.len() == p.len()
                && out.len() == p.len(),
            "albedo_batch: at most {BATCH} points, one footprint pair and output each"
        );
        let n = p.len().min(BATCH);
        let mut s = [0.0f64; BATCH];
        for (s, &q) in s.iter_mut().zip(&p[..n]) {
            *s = self.wrapped_s(q);
        }
        let mut band = [0.0f64; BATCH];
        for ((b, &s), &a) in band.iter_mut().zip(&s[..n]).zip(footprint_across_m) {
            *b = self.band_lookup(s, a.max(0.0));
        }
        for (((o, &q), &b), &g) in out
            .iter_mut()
            .zip(&p[..n])
            .zip(&band[..n])
            .zip(footprint_grain_m)
        {
            *o = self.finish(q, b, g);
        }
    }

    /// Base albedo + band deviation + pre-filtered grain, clamped to `[0, 1]`.
    #[inline(always)]
    fn finish(&self, p: DVec2, band: f64, footprint_grain_m: f64) -> f64 {
        let prm = &self.params;
        let mut albedo = prm.base_albedo + band;
        if prm.grain_amplitude > 0.0 {
            let g_sigma = 0.5 * footprint_grain_m.max(0.0);
            let period = 2.0 * prm.grain_scale_m;
            let g_att = exp_neg_approx(
                2.0 * std::f64::consts::PI.powi(2) * g_sigma * g_sigma / (period * period),
            );
            if g_att > 1e-4 {
                let inv = self.inv_grain_m;
                let q = match self.grain_axes {
                    None => p,
                    Some((c, s)) => DVec2::new(c * p.x + s * p.y, c * p.y - s * p.x),
                };
                let g = self.grain_at(q.x * inv, q.y * inv);
                albedo += 2.0 * prm.grain_amplitude * g * g_att;
            }
        }
        albedo.clamp(0.0, 1.0)
    }
}
