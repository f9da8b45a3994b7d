//! Radiance of rays that miss the terrain: sky gradient, optional clouds, a
//! distant dark ridge silhouette just above the horizon, and a far snow plain
//! below the horizon (rays that leave the world's rectangle going down).
//!
//! Input: a world-frame direction (ENU, need not be unit). Output: radiance
//! in `[0, 1]` (the same scale as shaded terrain: albedo × irradiance).
//!
//! Model: elevation `e = asin(d_z/|d|)`, azimuth `α = atan2(d_y, d_x)`.
//! Sky = lerp(horizon, zenith, sin e). Clouds: 4-octave value-noise fBm on
//! the plane `z = 1` (coordinates `d_xy / d_z · 1/cloud_scale`), thresholded
//! smoothly so `cloud_amount` is roughly the covered fraction, faded out
//! below `cloud_fade_deg` of elevation (0: clouds reach the horizon). Inside
//! a cloud the radiance is `cloud_brightness + cloud_contrast · (2 m − 1)`,
//! `m` a second, three times finer fBm (billows): grey clouds with texture in
//! the snow's grey range are the paper's Fig. 3d failure. Seen towards the
//! horizon the cloud plane is foreshortened, so its billows become
//! near-horizontal streaks, as real cloud decks do. The plane coordinates
//! are capped at `d_z ≥ 0.02` (about 1.1° of elevation) so that the noise
//! does not alias into pixel-scale speckle at the horizon. Ridge: for `0 ≤ e < ridge_top(α)` with
//! `ridge_top(α) = ridge_height_deg · (0.35 + 0.65 · n(α))`, `n` a periodic
//! 1D value noise over azimuth (two octaves). Below the horizon: the mean
//! snow albedo lit like level ground.
//!
//! Deliberately not done: no sun disc, no atmospheric scattering, no colour.

use crate::noise::{fbm2, mix64, value1_periodic};
use crate::BackdropParams;
use glam::DVec3;

#[derive(Clone, Debug)]
pub(crate) struct Backdrop {
    params: BackdropParams,
    far_ground: f64,
    ridge_seed: u64,
    cloud_seed: u64,
}

#[inline]
fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl Backdrop {
    pub(crate) fn new(params: &BackdropParams, far_ground: f64, seed: u64) -> Backdrop {
        Backdrop {
            params: params.clone(),
            far_ground,
            ridge_seed: mix64(seed ^ 0x121D_6E00_0000_0003),
            cloud_seed: mix64(seed ^ 0xC10D_0000_0000_0004),
        }
    }

    /// Ridge top elevation (degrees) at azimuth `az_rad`.
    pub(crate) fn ridge_top_deg(&self, az_rad: f64) -> f64 {
        let p = &self.params;
        if p.ridge_height_deg <= 0.0 {
            return 0.0;
        }
        // 48 lattice points around the horizon, plus a finer octave.
        let u = az_rad.rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU;
        let n1 = value1_periodic(self.ridge_seed, u * 48.0, 48);
        let n2 = value1_periodic(self.ridge_seed ^ 1, u * 192.0, 192);
        let n = (0.75 * n1 + 0.25 * n2).clamp(0.0, 1.0);
        p.ridge_height_deg * (0.35 + 0.65 * n)
    }

    pub(crate) fn radiance(&self, dir: DVec3) -> f64 {
        let p = &self.params;
        let len = dir.length();
        if len.is_nan() || len <= 0.0 || !len.is_finite() {
            return p.sky_horizon_brightness;
        }
        let d = dir / len;
        if d.z < 0.0 {
            return self.far_ground;
        }
        let elev_deg = d.z.clamp(-1.0, 1.0).asin().to_degrees();
        if p.ridge_height_deg > 0.0 && elev_deg < p.ridge_height_deg {
            let az = d.y.atan2(d.x);
            if elev_deg < self.ridge_top_deg(az) {
                return p.ridge_brightness.clamp(0.0, 1.0);
            }
        }
        let mut v =
            p.sky_horizon_brightness + (p.sky_zenith_brightness - p.sky_horizon_brightness) * d.z;
        if p.cloud_amount > 0.0 && d.z > 1e-3 {
            let inv = 1.0 / (d.z.max(0.02) * p.cloud_scale);
            let n = fbm2(self.cloud_seed, d.x * inv, d.y * inv, 4);
            let thr = 1.0 - p.cloud_amount;
            let fade = if p.cloud_fade_deg > 0.0 {
                smoothstep(0.0, p.cloud_fade_deg.to_radians().sin(), d.z)
            } else {
                1.0
            };
            let cover = smoothstep(thr - 0.12, thr + 0.12, n) * fade;
            let mut cloud = p.cloud_brightness;
            if p.cloud_contrast > 0.0 {
                let m = fbm2(
                    self.cloud_seed ^ 0x00B1_110E,
                    3.0 * d.x * inv,
                    3.0 * d.y * inv,
                    3,
                );
                cloud = (cloud + p.cloud_contrast * (2.0 * m - 1.0)).clamp(0.0, 1.0);
            }
            v += (cloud - v) * cover;
        }
        v.clamp(0.0, 1.0)
    }
}
