//! Renderer benchmarks (criterion): one 640×480 frame on the course world
//! with our hierarchical ray cast vs one parry3d `HeightField` ray per pixel
//! (same rays, threads and shading), and our renderer on a flat world with a
//! hill at 256² vs 4096² cells of the same size (cost vs heightfield size).
//!
//! Run: `cargo bench -p sim --bench render`. Medians are printed by
//! criterion; the ratios are in BENCHMARKS.md. Not a test: nothing here
//! asserts on time.

use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use sim::camera::{Camera, CameraParams};
use sim::render::{parry_heightfield, render, render_parry, RenderParams};
use std::hint::black_box;
use std::time::Duration;

/// The course preset, through the real world loader.
fn course_world() -> worlds::World {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../worlds/presets/course.toml");
    let spec = sim::config::load_world(&path).expect("course.toml loads");
    worlds::World::new(spec).expect("valid course")
}

/// A flat square world of `cells`² cells of 0.25 m with one 3 m hill 12 m
/// ahead of the camera, which sits 20 m from the west edge looking east.
fn flat_world(cells: usize) -> worlds::World {
    let size = cells as f64 * 0.25;
    worlds::World::new(worlds::WorldSpec {
        size_m: [size, size],
        cell_m: 0.25,
        hills: vec![worlds::Hill {
            center_m: [32.0, 0.5 * size + 3.0],
            semi_axes_m: [6.0, 5.0],
            height_m: 3.0,
            rotation_rad: 0.3,
        }],
        ..worlds::WorldSpec::default()
    })
    .expect("valid flat world")
}

fn benches(c: &mut Criterion) {
    let cp = CameraParams::default();
    let params = RenderParams::default();

    let course = course_world();
    let hf = parry_heightfield(&course);
    // Trial 1 start: the entrance, looking east along the course.
    let cam = Camera::from_rover_pose(&cp, DVec3::new(6.1, 30.05, 0.0), 0.0, 0.0, 0.0);
    let mut g = c.benchmark_group("course_640x480");
    g.sample_size(20).measurement_time(Duration::from_secs(8));
    g.bench_function("render", |b| {
        b.iter(|| black_box(render(&course, &cam, &params, 1)))
    });
    g.sample_size(10).measurement_time(Duration::from_secs(15));
    g.bench_function("render_parry", |b| {
        b.iter(|| black_box(render_parry(&course, &hf, &cam, &params)))
    });
    g.finish();

    let mut g = c.benchmark_group("flat_hill_640x480");
    g.sample_size(20).measurement_time(Duration::from_secs(8));
    for cells in [256usize, 4096] {
        let world = flat_world(cells);
        let size = cells as f64 * 0.25;
        let cam =
            Camera::from_rover_pose(&cp, DVec3::new(20.1, 0.5 * size + 0.05, 0.0), 0.0, 0.0, 0.0);
        g.bench_function(format!("render_{cells}"), |b| {
            b.iter(|| black_box(render(&world, &cam, &params, 1)))
        });
    }
    g.finish();
}

criterion_group!(render_benches, benches);
criterion_main!(render_benches);
