//! The renderer's reference worlds and cameras, shared by its criterion
//! bench (`sim/benches/render.rs`), its profiling example
//! (`sim/examples/render_frame.rs`) and its unit tests, so all three measure
//! the same frames.
//!
//! - [`course_world`]: the course preset `worlds/presets/course.toml` of this
//!   source tree, through the real world loader;
//! - [`course_entrance_camera`]: the trial-1 start, looking east along the
//!   course;
//! - [`flat_hill_world`] / [`flat_hill_camera`]: a level square of `cells`²
//!   cells of 0.25 m with one 3 m hill 12 m ahead of a camera 20 m from the
//!   west edge looking east (size scaling of the ray cast).
//!
//! Does not: read scenarios or anything outside the source tree.

use anyhow::{Context, Result};
use glam::DVec3;

use crate::model::camera::{Camera, CameraParams};

/// Cell size of the flat-hill worlds, metres.
const FLAT_CELL_M: f64 = 0.25;

/// The course preset, loaded as `sim run` loads a world.
pub fn course_world() -> Result<worlds::World> {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../worlds/presets/course.toml");
    let spec = crate::scenario::load_world(&path)?;
    worlds::World::new(spec).with_context(|| format!("{}: invalid world", path.display()))
}

/// Camera at the course entrance (trial 1's start), level, looking east.
pub fn course_entrance_camera(params: &CameraParams) -> Camera {
    Camera::from_rover_pose(params, DVec3::new(6.1, 30.05, 0.0), 0.0, 0.0, 0.0)
}

/// A level world of `cells`² cells of 0.25 m with one 3 m hill.
pub fn flat_hill_world(cells: usize) -> Result<worlds::World, worlds::WorldError> {
    let size = cells as f64 * FLAT_CELL_M;
    worlds::World::new(worlds::WorldSpec {
        size_m: [size, size],
        cell_m: FLAT_CELL_M,
        hills: vec![worlds::Hill {
            center_m: [32.0, 0.5 * size + 3.0],
            semi_axes_m: [6.0, 5.0],
            height_m: 3.0,
            rotation_rad: 0.3,
        }],
        ..worlds::WorldSpec::default()
    })
}

/// The camera of [`flat_hill_world`]`(cells)`: 20 m from the west edge,
/// half-way up, looking east at the hill.
pub fn flat_hill_camera(cells: usize, params: &CameraParams) -> Camera {
    let size = cells as f64 * FLAT_CELL_M;
    Camera::from_rover_pose(
        params,
        DVec3::new(20.1, 0.5 * size + 0.05, 0.0),
        0.0,
        0.0,
        0.0,
    )
}
