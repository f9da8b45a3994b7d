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
//! `None` when the ray misses or a sample falls off the world.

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
        let ray = Ray::new(
            crate::model::terrain::parry_point(self.world, origin),
            crate::model::terrain::parry_dir(dir),
        );
        let t = self.heightfield.cast_local_ray(&ray, max_t as f32, true)?;
        Some(origin + dir * f64::from(t))
    }

    /// Slope (radians) and range (metres) at the terrain seen through pixel
    /// `(u_px, v_px)` of `camera`.
    pub fn slope_at_pixel(&self, camera: &Camera, u_px: f64, v_px: f64) -> Option<(f64, f64)> {
        let (origin, dir) = camera.ray_through_px(u_px, v_px);
        let max_t = 4.0 * (self.world.size_m()[0] + self.world.size_m()[1]);
        let p = self.hit(origin, dir, max_t)?;
        let right = camera.world_from_camera.matrix3.x_axis;
        let right_h = glam::DVec2::new(right.x, right.y).try_normalize()?;
        let d = self.offset_m;
        let hr = self
            .world
            .height_m(p.x + right_h.x * d, p.y + right_h.y * d)?;
        let hl = self
            .world
            .height_m(p.x - right_h.x * d, p.y - right_h.y * d)?;
        Some((((hr - hl) / (2.0 * d)).atan(), (p - origin).length()))
    }
}
