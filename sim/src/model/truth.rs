//! Ground truth for a slope estimate, computed as the paper does (Sec. VI-B).
//!
//! Input: the true camera, an estimate's line centre `(u_px, v_px)`. The ray
//! from the camera through that pixel is cast against a parry3d `HeightField`
//! of the world's heights (independent of the renderer's own ray caster, so a
//! renderer bug cannot hide in the truth). At the hit point the terrain
//! elevation is read a fixed distance `offset_m` either side along the
//! camera's horizontal right vector; the slope is
//! `atan((h_right − h_left) / (2 · offset_m))`, positive when the terrain
//! rises to the right. Output: slope (radians) and range to the hit (metres);
//! `None` when the ray misses or a sample falls off the world. A ray that
//! parry misses is cast again from a millimetre behind its origin (the same
//! line) and then from origins a millimetre aside: parry3d 0.31 misses every
//! ray from some origins that lie exactly on a cell boundary.

use glam::DVec3;
use parry3d::query::{Ray, RayCast};

use crate::model::camera::Camera;

/// Ground-truth oracle over one world.
pub struct GroundTruth<'w> {
    world: &'w worlds::World,
    heightfield: parry3d::shape::HeightField,
    offset_m: f64,
}

impl<'w> GroundTruth<'w> {
    /// Builds the parry heightfield of `world`.
    pub fn new(world: &'w worlds::World, offset_m: f64) -> Self {
        Self {
            world,
            heightfield: crate::model::terrain::parry_heightfield(world),
            offset_m,
        }
    }

    /// Where the world ray `origin + t·dir` first hits the terrain (parry).
    pub fn hit(&self, origin: DVec3, dir: DVec3, max_t: f64) -> Option<DVec3> {
        let cast = |start: DVec3, max_t: f64| {
            let ray = Ray::new(
                crate::model::terrain::parry_point(self.world, start),
                crate::model::terrain::parry_dir(dir),
            );
            let t = self.heightfield.cast_local_ray(&ray, max_t as f32, true)?;
            Some(start + dir * f64::from(t))
        };
        if let Some(p) = cast(origin, max_t) {
            return Some(p);
        }
        // parry3d 0.31 misses every ray from some origins that lie exactly
        // on a cell boundary (one x in about 200 along a drive at 1 m/s, a
        // whole frame's truth lost each time). Cast again from a millimetre
        // behind the origin (the same line: the same hit), and, for a ray
        // that runs along the boundary and so stays on it, from an origin
        // moved a millimetre across both grid directions (the hit moves by
        // as much, nothing at the truth's scale).
        let step = 1e-3 / dir.length();
        if !step.is_finite() {
            return None;
        }
        [
            origin - dir * step,
            origin + DVec3::new(1e-3, 1e-3, 0.0),
            origin - DVec3::new(1e-3, 1e-3, 0.0),
        ]
        .into_iter()
        .find_map(|start| cast(start, max_t + step))
    }

    /// Slope (radians) and range (metres) at the terrain seen through pixel
    /// `(u_px, v_px)` of `camera`.
    pub fn slope_at_pixel(&self, camera: &Camera, u_px: f64, v_px: f64) -> Option<(f64, f64)> {
        let (origin, dir) = camera.ray_through_px(u_px, v_px);
        let max_t = 4.0 * (self.world.size_m()[0] + self.world.size_m()[1]);
        let p = self.hit(origin, dir, max_t)?;
        let right = camera.world_from_camera.matrix3.x_axis;
        let right_h = glam::DVec2::new(right.x, right.y).try_normalize()?;
        Some((self.rise_along(p, right_h)?.atan(), (p - origin).length()))
    }

    /// The terrain's rise per metre at `p` along the horizontal unit vector
    /// `dir_h` (the tangent of the slope), read from the heights
    /// `offset_m` either side, as every truth here is; `None` when a sample
    /// falls off the world.
    pub fn rise_along(&self, p: DVec3, dir_h: glam::DVec2) -> Option<f64> {
        let d = self.offset_m;
        let ahead = self.world.height_m(p.x + dir_h.x * d, p.y + dir_h.y * d)?;
        let behind = self.world.height_m(p.x - dir_h.x * d, p.y - dir_h.y * d)?;
        Some((ahead - behind) / (2.0 * d))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Along drives over level snow with one hill far off, east and north,
    /// the truth rays through two pixels near the bottom middle of the
    /// frame hit from every one of 2000 camera positions 5 cm apart on each,
    /// at the renderer's own hit within a centimetre (parry works in f32).
    /// Without the retries parry missed from 9 of the eastward positions
    /// (x = 45.5, 54.25, 63, ... m), and with them every ray of those
    /// frames; the northward drive runs along x = 63, where the retry from
    /// behind the origin alone stays on the boundary.
    #[test]
    fn truth_rays_hit_from_every_origin_along_a_drive() {
        let spec = worlds::WorldSpec {
            size_m: [140.0, 140.0],
            cell_m: 0.25,
            hills: vec![worlds::Hill {
                center_m: [70.0, 110.0],
                semi_axes_m: [5.0, 5.0],
                height_m: 2.0,
                rotation_rad: 0.0,
            }],
            ..Default::default()
        };
        let world = worlds::World::new(spec).expect("world");
        let truth = GroundTruth::new(&world, 0.5);
        let cp = crate::model::camera::CameraParams::default();
        let mut checked = 0;
        // East along y = 70 and north along x = 63 (a boundary parry missed
        // from), through the middle column and the next one.
        for (east, heading) in [(true, 0.0), (false, std::f64::consts::FRAC_PI_2)] {
            for k in 0..2000 {
                let s = 20.0 + k as f64 * 0.05;
                let (x, y) = if east { (s, 70.0) } else { (63.0, s) };
                let cam = Camera::from_rover_pose(&cp, DVec3::new(x, y, 0.0), heading, 0.0, 0.0);
                for u in [320.0, 321.0] {
                    let (o, d) = cam.ray_through_px(u, 400.0);
                    let p = truth
                        .hit(o, d, 1000.0)
                        .unwrap_or_else(|| panic!("no truth hit from ({x}, {y}), u {u}"));
                    let ours = world.raycast(o, d, 1000.0).expect("the renderer's hit");
                    let q = o + d * ours.t;
                    assert!(
                        (p - q).length() < 0.01,
                        "({x}, {y}): parry {p:?}, ours {q:?}"
                    );
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 8000);
    }
}
