//! Renderer benchmarks (criterion): one 640×480 frame on the course world
//! with our hierarchical ray cast vs one parry3d `HeightField` ray per pixel
//! (same rays, threads and shading), and our renderer on a flat world with a
//! hill at 256² vs 4096² cells of the same size (cost vs heightfield size).
//!
//! Run: `cargo bench -p sim --bench render`. Medians are printed by
//! criterion; the ratios are in BENCHMARKS.md. Not a test: nothing here
//! asserts on time.

// criterion's macros generate undocumented public items.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use sim::model::camera::CameraParams;
use sim::render::{parry_heightfield, render, render_parry, RenderParams};
use std::hint::black_box;
use std::time::Duration;

/// The course preset, through the real world loader.
fn benches(c: &mut Criterion) {
    let cp = CameraParams::default();
    let params = RenderParams::default();

    let course = sim::render::fixtures::course_world().expect("course loads");
    let hf = parry_heightfield(&course);
    // Trial 1 start: the entrance, looking east along the course.
    let cam = sim::render::fixtures::course_entrance_camera(&cp);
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
        let world = sim::render::fixtures::flat_hill_world(cells).expect("valid flat world");
        let cam = sim::render::fixtures::flat_hill_camera(cells, &cp);
        g.bench_function(format!("render_{cells}"), |b| {
            b.iter(|| black_box(render(&world, &cam, &params, 1)))
        });
    }
    g.finish();
}

criterion_group!(render_benches, benches);
criterion_main!(render_benches);
