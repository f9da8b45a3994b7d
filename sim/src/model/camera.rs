//! Pinhole camera mounted on the rover: intrinsics, mount, pose, pixel rays
//! and projection.
//!
//! Inputs: [`CameraParams`] (pixels, degrees, metres; TOML table `[camera]`)
//! and a rover pose (rover origin on the ground in the world frame, heading
//! counter-clockwise from +x, REP 103 roll and pitch, radians). Outputs: a
//! [`Camera`] with [`Intrinsics`] and `world_from_camera` (camera frame:
//! x right, y down, z forward), rays through pixels and projections.
//!
//! Conventions (ARCHITECTURE.md): world ENU; rover body x forward, y left,
//! z up; `world_from_body = T(position) · Rz(heading) · Ry(pitch) · Rx(roll)`
//! so roll > 0 puts the right side down and pitch > 0 the nose down. The
//! camera sits at body `(forward_offset_m, 0, height_m)`, looking along body
//! +x pitched down by `pitch_down_deg`. Pixel `(i, j)` covers `[i, i+1) ×
//! [j, j+1)`; its centre is `(i + 0.5, j + 0.5)`; `cx = width/2`,
//! `cy = height/2`, square pixels, `fx = (width/2) / tan(hfov/2)`.
//!
//! Deliberately not modelled: lens distortion, rolling shutter, exposure,
//! motion blur.

use glam::{DAffine3, DMat3, DVec2, DVec3};

pub use crate::scenario::CameraParams;

/// Pinhole intrinsics, pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    /// Focal length along u, pixels.
    pub fx_px: f64,
    /// Focal length along v, pixels.
    pub fy_px: f64,
    /// Principal point u, pixels.
    pub cx_px: f64,
    /// Principal point v, pixels.
    pub cy_px: f64,
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
}

impl Intrinsics {
    /// Square-pixel intrinsics from the image size and horizontal field of view.
    pub fn from_hfov(width_px: u32, height_px: u32, hfov_deg: f64) -> Intrinsics {
        let fx = CameraParams {
            width_px,
            hfov_deg,
            ..CameraParams::default()
        }
        .focal_px();
        Intrinsics {
            fx_px: fx,
            fy_px: fx,
            cx_px: 0.5 * f64::from(width_px),
            cy_px: 0.5 * f64::from(height_px),
            width_px,
            height_px,
        }
    }
}

/// A posed pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// Camera-to-world transform; camera frame x right, y down, z forward.
    pub world_from_camera: DAffine3,
}

/// Rotation from the camera frame (x right, y down, z forward) to the body
/// frame (x forward, y left, z up) for a camera pitched down by `pitch_rad`.
pub fn body_from_camera_rotation(pitch_down_rad: f64) -> DMat3 {
    let (s, c) = pitch_down_rad.sin_cos();
    let forward = DVec3::new(c, 0.0, -s);
    let right = DVec3::new(0.0, -1.0, 0.0);
    let down = forward.cross(right);
    DMat3::from_cols(right, down, forward)
}

/// World-from-body rotation for a heading and REP 103 roll and pitch.
pub fn world_from_body_rotation(heading_rad: f64, roll_rad: f64, pitch_rad: f64) -> DMat3 {
    DMat3::from_rotation_z(heading_rad)
        * DMat3::from_rotation_y(pitch_rad)
        * DMat3::from_rotation_x(roll_rad)
}

impl Camera {
    /// Rover pose: position of the rover origin (on the ground) in world,
    /// `heading_rad` (CCW from +x), `roll_rad`, `pitch_rad` (REP 103: roll + =
    /// right side down, pitch + = nose down).
    pub fn from_rover_pose(
        params: &CameraParams,
        position_in_world: DVec3,
        heading_rad: f64,
        roll_rad: f64,
        pitch_rad: f64,
    ) -> Camera {
        let intrinsics = Intrinsics::from_hfov(params.width_px, params.height_px, params.hfov_deg);
        let world_from_body = world_from_body_rotation(heading_rad, roll_rad, pitch_rad);
        let rot = world_from_body * body_from_camera_rotation(params.pitch_down_deg.to_radians());
        let cam_in_body = DVec3::new(params.forward_offset_m, 0.0, params.height_m);
        let translation = position_in_world + world_from_body * cam_in_body;
        Camera {
            intrinsics,
            world_from_camera: DAffine3::from_mat3_translation(rot, translation),
        }
    }

    /// Camera centre in the world frame, metres.
    pub fn position(&self) -> DVec3 {
        self.world_from_camera.translation
    }

    /// Un-normalised camera-frame direction through pixel `(u, v)` (z = 1).
    #[inline]
    pub fn dir_in_camera(&self, u_px: f64, v_px: f64) -> DVec3 {
        let k = &self.intrinsics;
        DVec3::new((u_px - k.cx_px) / k.fx_px, (v_px - k.cy_px) / k.fy_px, 1.0)
    }

    /// World-frame ray `(origin, unit dir)` through the image point `(u_px,
    /// v_px)` (pixel centres are at half-integers).
    pub fn ray_through_px(&self, u_px: f64, v_px: f64) -> (DVec3, DVec3) {
        let d = self.world_from_camera.matrix3 * self.dir_in_camera(u_px, v_px);
        (self.world_from_camera.translation, d.normalize())
    }

    /// Pixel coordinates of a world point, or `None` if it is not in front of
    /// the camera (depth ≤ 1 mm). The result may lie outside the image.
    pub fn project(&self, point_in_world: DVec3) -> Option<DVec2> {
        let p = self
            .world_from_camera
            .inverse()
            .transform_point3(point_in_world);
        if p.z <= 1e-3 {
            return None;
        }
        let k = &self.intrinsics;
        Some(DVec2::new(
            k.fx_px * p.x / p.z + k.cx_px,
            k.fy_px * p.y / p.z + k.cy_px,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_camera_geometry() {
        let p = CameraParams::default();
        let cam = Camera::from_rover_pose(&p, DVec3::new(10.0, 5.0, 0.0), 0.0, 0.0, 0.0);
        assert!((cam.position() - DVec3::new(10.0, 5.0, 1.2)).length() < 1e-12);
        // Optical axis: east, 20° down.
        let (_, d) = cam.ray_through_px(320.0, 240.0);
        assert!(
            (d - DVec3::new(20f64.to_radians().cos(), 0.0, -20f64.to_radians().sin())).length()
                < 1e-12
        );
        // Right edge of the image points south-east (to the right of east).
        let (_, d) = cam.ray_through_px(640.0, 240.0);
        assert!(d.y < 0.0);
        // Horizontal FOV is 60°.
        let (_, l) = cam.ray_through_px(0.0, cam.intrinsics.cy_px);
        let (_, r) = cam.ray_through_px(640.0, cam.intrinsics.cy_px);
        let lh = DVec3::new(l.x, l.y, 0.0).normalize();
        let rh = DVec3::new(r.x, r.y, 0.0).normalize();
        // Off-axis rows are not horizontal, so compare in the camera frame.
        let inv = cam.world_from_camera.matrix3.transpose();
        let (lc, rc) = (inv * l, inv * r);
        assert!(
            (lc.angle_between(rc).to_degrees() - 60.0).abs() < 1e-9,
            "{lh} {rh}"
        );
        // Project and back-project.
        for (u, v) in [(10.5, 400.5), (320.0, 240.0), (600.0, 30.0)] {
            let (o, d) = cam.ray_through_px(u, v);
            let px = cam.project(o + d * 7.0).unwrap();
            assert!((px - DVec2::new(u, v)).length() < 1e-9);
        }
        assert!(cam.project(DVec3::new(0.0, 5.0, 1.2)).is_none());
    }

    #[test]
    fn rep103_roll_and_pitch_signs() {
        let p = CameraParams {
            pitch_down_deg: 0.0,
            ..CameraParams::default()
        };
        // Roll + = right side down: the camera's right vector points down.
        let cam = Camera::from_rover_pose(&p, DVec3::ZERO, 0.0, 0.1, 0.0);
        assert!(cam.world_from_camera.matrix3.x_axis.z < 0.0);
        // Pitch + = nose down: the optical axis points down.
        let cam = Camera::from_rover_pose(&p, DVec3::ZERO, 0.0, 0.0, 0.1);
        assert!(cam.world_from_camera.matrix3.z_axis.z < 0.0);
        // Heading 90°: looking north.
        let cam = Camera::from_rover_pose(&p, DVec3::ZERO, std::f64::consts::FRAC_PI_2, 0.0, 0.0);
        assert!((cam.world_from_camera.matrix3.z_axis - DVec3::Y).length() < 1e-12);
        // The rotation is proper.
        assert!((cam.world_from_camera.matrix3.determinant() - 1.0).abs() < 1e-12);
    }
}
