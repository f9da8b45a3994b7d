//! Small seeded hash-based value noise (1D and 2D), deterministic and
//! platform-independent (integer hashing, then `f64` arithmetic only).
//!
//! Inputs are lattice coordinates in "noise units" (the caller divides by its
//! feature size); outputs are in `[0, 1]`. Interpolation is quintic
//! (C2-smooth), as in Perlin, "Improving Noise" (SIGGRAPH 2002). This module
//! deliberately offers no gradient noise, no fractal sums beyond [`fbm2`], and
//! no SIMD.

/// SplitMix64 finaliser: a good 64-bit mixing function.
#[inline]
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform number in `[0, 1)` from a 64-bit hash.
#[inline]
pub(crate) fn unit_from_hash(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Cheap 2D lattice hash (one multiply-xorshift round after combining).
#[inline]
fn hash2(seed: u64, ix: i64, iy: i64) -> f64 {
    let mut h = (ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (iy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ seed;
    h ^= h >> 29;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 32;
    h = h.wrapping_mul(0x94D0_49BB_1331_11EB);
    h ^= h >> 29;
    unit_from_hash(h)
}

/// `floor` without a libm call (valid for |x| < 2^63).
#[inline]
pub(crate) fn fast_floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// [`fast_floor`] as an integer: `fast_floor(x) == floor_i64(x) as f64` and
/// `fast_floor(x) as i64 == floor_i64(x)` for every `x` (NaN gives 0, the
/// saturated ends stay saturated), so lattice code can take both the index
/// and the coordinate from one conversion.
#[inline]
pub(crate) fn floor_i64(x: f64) -> i64 {
    let i = x as i64;
    if i as f64 > x {
        i.saturating_sub(1)
    } else {
        i
    }
}

/// `exp(-x)` for `x >= 0`, approximated by `(1 - x/16)^16` (0 beyond 16);
/// smooth and monotone, within 0.02 of `exp(-x)`. Used only for filter
/// attenuation factors.
#[inline]
pub(crate) fn exp_neg_approx(x: f64) -> f64 {
    if x >= 16.0 {
        return 0.0;
    }
    let mut y = 1.0 - x.max(0.0) * (1.0 / 16.0);
    y *= y;
    y *= y;
    y *= y;
    y * y
}

#[inline]
fn hash1(seed: u64, ix: i64) -> f64 {
    unit_from_hash(mix64(
        seed ^ (ix as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93),
    ))
}

/// Quintic fade `6t^5 - 15t^4 + 10t^3`.
#[inline]
fn fade(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// 1D value noise with an integer period (lattice wraps every `period` units).
pub(crate) fn value1_periodic(seed: u64, x: f64, period: i64) -> f64 {
    let x0 = fast_floor(x);
    let i = (x0 as i64).rem_euclid(period.max(1));
    let f = fade(x - x0);
    let a = hash1(seed, i);
    let b = hash1(seed, (i + 1).rem_euclid(period.max(1)));
    a + (b - a) * f
}

/// 2D value noise in `[0, 1]` at `(x, y)` (lattice spacing 1).
pub(crate) fn value2(seed: u64, x: f64, y: f64) -> f64 {
    let x0 = fast_floor(x);
    let y0 = fast_floor(y);
    let (i, j) = (x0 as i64, y0 as i64);
    let fx = fade(x - x0);
    let fy = fade(y - y0);
    let a = hash2(seed, i, j);
    let b = hash2(seed, i.wrapping_add(1), j);
    let c = hash2(seed, i, j.wrapping_add(1));
    let d = hash2(seed, i.wrapping_add(1), j.wrapping_add(1));
    let ab = a + (b - a) * fx;
    let cd = c + (d - c) * fx;
    ab + (cd - ab) * fy
}

/// Fractal sum of `octaves` octaves of [`value2`] (gain 0.5, lacunarity 2),
/// normalised to `[0, 1]`.
pub(crate) fn fbm2(seed: u64, x: f64, y: f64, octaves: u32) -> f64 {
    let mut sum = 0.0;
    let mut norm = 0.0;
    let mut amp = 1.0;
    let mut freq = 1.0;
    for o in 0..octaves {
        sum += amp * value2(mix64(seed.wrapping_add(u64::from(o))), x * freq, y * freq);
        norm += amp;
        amp *= 0.5;
        freq *= 2.0;
    }
    if norm > 0.0 {
        sum / norm
    } else {
        0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_bounded_continuous_and_seeded() {
        let mut prev = value2(7, 0.0, 0.3);
        for k in 1..2000 {
            let x = k as f64 * 0.01;
            let v = value2(7, x, 0.3);
            assert!((0.0..=1.0).contains(&v));
            assert!((v - prev).abs() < 0.05, "jump at {x}");
            prev = v;
        }
        let differs =
            (0..50).any(|k| value2(1, k as f64 * 0.37, 0.5) != value2(2, k as f64 * 0.37, 0.5));
        assert!(differs);
        assert_eq!(value1_periodic(3, 0.25, 8), value1_periodic(3, 8.25, 8));
        for x in [-2.5, -2.0, -0.1, 0.0, 0.3, 7.0, 1e12] {
            assert_eq!(fast_floor(x), f64::floor(x));
        }
        // `floor_i64` is `fast_floor` as an integer, saturated ends and NaN included.
        for x in [
            -2.5,
            -2.0,
            -0.1,
            -0.0,
            0.0,
            0.3,
            7.0,
            1e12,
            -1e12 - 0.5,
            9.3e18,
            -9.3e18,
            1e300,
            -1e300,
            f64::NAN,
        ] {
            assert_eq!(
                fast_floor(x).to_bits(),
                (floor_i64(x) as f64).to_bits(),
                "{x}"
            );
            assert_eq!(fast_floor(x) as i64, floor_i64(x), "{x}");
        }
        for k in 0..200 {
            let x = k as f64 * 0.1;
            assert!((exp_neg_approx(x) - (-x).exp()).abs() < 0.02);
        }
        assert!((0.0..=1.0).contains(&fbm2(5, 3.3, -2.1, 4)));
        assert!((0.0..=1.0).contains(&value1_periodic(5, -3.3, 8)));
    }
}
