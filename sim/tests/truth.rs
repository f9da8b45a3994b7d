//! Direct tests of the ground truth every accuracy figure rests on
//! (`sim::model::truth::GroundTruth`): on a tilted plane `z = g · (x, y) + c` the
//! slope seen through any pixel must be `atan(g · r_h)`, with `r_h` the
//! camera's horizontal right vector, and the range the distance to the
//! plane along the pixel's ray; a ray into the sky has no truth.

use glam::{DVec2, DVec3};
use sim::model::camera::{Camera, CameraParams};
use sim::model::truth::GroundTruth;

const SIZE_M: f64 = 40.0;
const CELL_M: f64 = 0.25;

fn plane_world(g: DVec2, c: f64) -> worlds::World {
    let n = (SIZE_M / CELL_M).round() as usize + 1;
    let mut heights_m = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            heights_m.push(g.x * i as f64 * CELL_M + g.y * j as f64 * CELL_M + c);
        }
    }
    worlds::World::new(worlds::WorldSpec {
        size_m: [SIZE_M, SIZE_M],
        cell_m: CELL_M,
        base: Some(worlds::HeightGrid {
            nx: n,
            ny: n,
            heights_m,
        }),
        ..worlds::WorldSpec::default()
    })
    .expect("plane world")
}

#[test]
fn slope_on_a_tilted_plane_is_the_gradient_along_the_right_vector() {
    let params = CameraParams::default();
    let (w, h) = (params.width_px as f64, params.height_px as f64);
    let mut checked = 0usize;
    for g in [
        DVec2::new(0.2, 0.0),
        DVec2::new(0.0, -0.3),
        DVec2::new(0.15, 0.25),
    ] {
        let c = 5.0;
        let world = plane_world(g, c);
        let truth = GroundTruth::new(&world, 0.5);
        for (x, y, heading, roll, pitch) in [
            (20.1, 20.05, 0.0, 0.0, 0.0),
            (15.3, 22.7, 0.7, 0.1, -0.05),
            (25.2, 14.9, -2.2, -0.08, 0.12),
        ] {
            let z = world.height_m(x, y).expect("on the world");
            let cam = Camera::from_rover_pose(&params, DVec3::new(x, y, z), heading, roll, pitch);
            let right = cam.world_from_camera.matrix3.x_axis;
            let right_h = DVec2::new(right.x, right.y).normalize();
            let want = g.dot(right_h).atan();
            for (fu, fv) in [(0.5, 0.7), (0.2, 0.9), (0.8, 0.6), (0.5, 0.95)] {
                let Some((slope, range)) = truth.slope_at_pixel(&cam, fu * w, fv * h) else {
                    continue;
                };
                assert!(
                    (slope - want).abs() < 1e-6,
                    "g {g}, pose ({x}, {y}, {heading}): slope {slope} want {want}"
                );
                let (o, d) = cam.ray_through_px(fu * w, fv * h);
                let p = o + d.normalize() * range;
                let plane_z = g.dot(DVec2::new(p.x, p.y)) + c;
                assert!(
                    (p.z - plane_z).abs() < 1e-3,
                    "hit {p} is {} m off the plane",
                    p.z - plane_z
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 30, "only {checked} pixels hit the plane");
}

#[test]
fn a_ray_into_the_sky_has_no_truth() {
    let params = CameraParams::default();
    let world = plane_world(DVec2::ZERO, 0.0);
    let truth = GroundTruth::new(&world, 0.5);
    let cam = Camera::from_rover_pose(&params, DVec3::new(20.1, 20.05, 0.0), 0.0, 0.0, 0.0);
    assert!(truth.slope_at_pixel(&cam, 320.0, 1.0).is_none());
    assert!(truth.slope_at_pixel(&cam, 320.0, 470.0).is_some());
}
