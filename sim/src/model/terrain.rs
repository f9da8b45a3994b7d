//! The terrain as parry sees it: a parry3d `HeightField` with exactly the
//! world's vertex heights and triangulation, and the maps between the world
//! frame (ENU, z up) and the heightfield's local frame (Y up, centred on its
//! origin): `parry = (x − size_x/2, z, size_y/2 − y)`, a proper rotation
//! plus a shift.
//!
//! Used by the ground truth ([`crate::model::truth`]) and by the renderer's
//! parry peer ([`crate::render::render_parry`]). Precision: parry works in
//! `f32`, so points far from the world's centre lose a few millimetres.

use glam::DVec3;

/// A parry3d `HeightField` with exactly the world's vertex heights and
/// triangulation. Rows (parry `Z`) run north → south, columns (parry `X`)
/// west → east; scale = `(size_x, 1, size_y)`.
pub fn parry_heightfield(world: &worlds::World) -> parry3d::shape::HeightField {
    let (nx, ny) = world.vertex_counts();
    let h = world.vertex_heights_f32();
    let heights = parry3d::utils::Array2::from_fn(ny, nx, |i, j| h[(ny - 1 - i) * nx + j]);
    let [sx, sy] = world.size_m();
    parry3d::shape::HeightField::new(
        heights,
        parry3d::math::Vector::new(sx as f32, 1.0, sy as f32),
    )
}

/// World point → the local frame of [`parry_heightfield`]:
/// `(x − size_x/2, z, size_y/2 − y)`.
pub fn parry_point(world: &worlds::World, p: DVec3) -> parry3d::math::Vector {
    let [sx, sy] = world.size_m();
    parry3d::math::Vector::new((p.x - 0.5 * sx) as f32, p.z as f32, (0.5 * sy - p.y) as f32)
}

/// World direction → parry heightfield frame: `(x, z, −y)`.
pub fn parry_dir(d: DVec3) -> parry3d::math::Vector {
    parry3d::math::Vector::new(d.x as f32, d.z as f32, -d.y as f32)
}

/// Parry heightfield-frame point → world point (inverse of [`parry_point`]).
pub fn world_point_from_parry(world: &worlds::World, p: parry3d::math::Vector) -> DVec3 {
    let [sx, sy] = world.size_m();
    DVec3::new(
        f64::from(p.x) + 0.5 * sx,
        0.5 * sy - f64::from(p.z),
        f64::from(p.y),
    )
}

/// Parry heightfield-frame direction → world direction (inverse of [`parry_dir`]).
pub fn world_dir_from_parry(d: parry3d::math::Vector) -> DVec3 {
    DVec3::new(f64::from(d.x), -f64::from(d.z), f64::from(d.y))
}
