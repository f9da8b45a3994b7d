//! Renderer profiling and identity tool (not part of the simulator).
//!
//! `cargo run -p sim --release --example render_frame -- MODE`:
//!
//! - `ours` / `parry` / `world` / `setup`: render one 640×480 course frame
//!   from the entrance (the criterion bench's frame) with our renderer, with
//!   the parry peer, or only build the world (plus, for `setup`, the parry
//!   heightfield), to subtract set-up from instruction counts. Use as
//!   `RAYON_NUM_THREADS=1 valgrind --tool=callgrind target/release/examples/render_frame ours`.
//! - `flat256` / `flat4096` (and `flatworld256` / `flatworld4096`, world
//!   only): the criterion bench's flat worlds with one hill.
//! - `hash`: renders gray, RGB and depth on a fixed set of course poses
//!   (plus noise and hood) and prints one FNV-1a hash per frame over the gray
//!   bytes, RGB bytes and depth bits, so changes to the renderer can be
//!   checked for bit-identical output, depth included.
//! - `time N`: N frames of ours alone (median, minimum).
//! - `rows`: ray-cast time per image row.
//! - `paired N`: N frames alternating ours and parry, printing medians and
//!   minima in milliseconds and their ratio (same run, same load).

use glam::DVec3;
use sim::model::camera::{Camera, CameraParams};
use sim::render::{parry_heightfield, render, render_parry, render_rgb, RenderParams};
use std::hint::black_box;
use std::time::Instant;

fn fnv1a(hash: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *hash ^= u64::from(b);
        *hash = hash.wrapping_mul(0x0100_0000_01b3);
    }
}

/// Camera at `(x, y)` on the ground with a heading and a small tilt.
fn pose(world: &worlds::World, x: f64, y: f64, heading_deg: f64, tilt_rad: f64) -> Camera {
    let z = world.height_m(x, y).unwrap_or(0.0);
    Camera::from_rover_pose(
        &CameraParams::default(),
        DVec3::new(x, y, z),
        heading_deg.to_radians(),
        tilt_rad,
        -0.5 * tilt_rad,
    )
}

fn main() {
    let mode = std::env::args().nth(1).unwrap_or_else(|| "ours".into());
    let world = sim::render::fixtures::course_world().expect("course loads");
    let cp = CameraParams::default();
    let params = RenderParams::default();
    let cam = sim::render::fixtures::course_entrance_camera(&cp);
    match mode.as_str() {
        "ours" => {
            black_box(render(&world, &cam, &params, 1));
        }
        "parry" => {
            let hf = parry_heightfield(&world);
            black_box(render_parry(&world, &hf, &cam, &params));
        }
        "setup" => {
            black_box(parry_heightfield(&world));
        }
        "world" => {
            black_box(&world);
        }
        "flat256" | "flat4096" | "flatworld256" | "flatworld4096" => {
            // The bench's flat worlds; `flatworld*` only builds them.
            let cells = if mode.ends_with("4096") { 4096 } else { 256 };
            let flat = sim::render::fixtures::flat_hill_world(cells).expect("valid flat world");
            let cam = sim::render::fixtures::flat_hill_camera(cells, &cp);
            if mode.starts_with("flat2") || mode.starts_with("flat4") {
                black_box(render(&flat, &cam, &params, 1));
            }
            black_box(&flat);
        }
        "hash" => {
            let poses = [
                (6.1, 30.05, 0.0, 0.0),
                (8.0, 33.0, -10.0, 0.02),
                (62.03, 46.02, 0.0, -0.05),
                (68.07, 13.02, -90.0, 0.1),
                (40.06, 30.03, 30.0, 0.0),
                (90.04, 20.09, 160.0, 0.07),
                (150.0, 55.0, 45.0, 0.0),
                (2.0, 2.0, 225.0, 0.0),
                (120.0, 30.0, 0.0, -0.3),
                (50.0, 40.0, 90.0, 0.3),
            ];
            let noisy = RenderParams {
                pixel_noise_std: 3.0,
                hood: true,
                ..RenderParams::default()
            };
            for (x, y, hd, tilt) in poses {
                let cam = pose(&world, x, y, hd, tilt);
                let mut h = 0xcbf2_9ce4_8422_2325u64;
                let f = render(&world, &cam, &params, 1);
                fnv1a(&mut h, f.gray.as_raw());
                for d in &f.depth_m {
                    fnv1a(&mut h, &d.to_bits().to_le_bytes());
                }
                fnv1a(&mut h, render_rgb(&world, &cam, &params).as_raw());
                let f = render(&world, &cam, &noisy, 9);
                fnv1a(&mut h, f.gray.as_raw());
                println!("{x} {y} {hd} {tilt}: {h:016x}");
            }
        }
        "paired" => {
            let n: usize = std::env::args()
                .nth(2)
                .and_then(|s| s.parse().ok())
                .unwrap_or(10);
            let hf = parry_heightfield(&world);
            let (mut ours, mut theirs) = (Vec::new(), Vec::new());
            for _ in 0..n {
                let t = Instant::now();
                black_box(render(&world, &cam, &params, 1));
                ours.push(t.elapsed().as_secs_f64() * 1e3);
                let t = Instant::now();
                black_box(render_parry(&world, &hf, &cam, &params));
                theirs.push(t.elapsed().as_secs_f64() * 1e3);
            }
            let stats = |v: &mut Vec<f64>| {
                v.sort_by(f64::total_cmp);
                (v[v.len() / 2], v[0])
            };
            let ((om, omin), (pm, pmin)) = (stats(&mut ours), stats(&mut theirs));
            println!(
                "ours median {om:.1} ms min {omin:.1} ms; parry median {pm:.1} ms min {pmin:.1} ms; \
                 ratio median {:.1} min {:.1}",
                pm / om,
                pmin / omin
            );
        }
        "time" => {
            // N frames of ours alone: median and minimum, milliseconds.
            let n: usize = std::env::args()
                .nth(2)
                .and_then(|s| s.parse().ok())
                .unwrap_or(20);
            let mut ms: Vec<f64> = (0..n)
                .map(|_| {
                    let t = Instant::now();
                    black_box(render(&world, &cam, &params, 1));
                    t.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            ms.sort_by(f64::total_cmp);
            println!("ours median {:.2} ms min {:.2} ms", ms[n / 2], ms[0]);
        }
        "rows" => {
            // Ray-cast time per image row (one thread, 20 repetitions,
            // minimum), with the hit fraction and median hit distance.
            let k = cam.intrinsics;
            let rot = cam.world_from_camera.matrix3;
            let o = cam.position();
            let origin = world.ray_origin(o);
            for row in (0..k.height_px).step_by(10) {
                let v = f64::from(row) + 0.5;
                let dirs: Vec<DVec3> = (0..k.width_px)
                    .map(|c| rot * cam.dir_in_camera(f64::from(c) + 0.5, v))
                    .collect();
                let mut best = f64::INFINITY;
                let mut hits = Vec::new();
                for _ in 0..20 {
                    hits.clear();
                    let t = Instant::now();
                    for &d in &dirs {
                        hits.push(black_box(world.raycast_from(&origin, d, 1e4 / d.length())));
                    }
                    best = best.min(t.elapsed().as_secs_f64() * 1e9 / dirs.len() as f64);
                }
                let mut dist: Vec<f64> = hits
                    .iter()
                    .zip(&dirs)
                    .filter_map(|(h, d)| h.map(|(t, _)| t * d.length()))
                    .collect();
                dist.sort_by(f64::total_cmp);
                let med = dist.get(dist.len() / 2).copied().unwrap_or(f64::NAN);
                println!(
                    "row {row:3}: {best:7.1} ns/ray, hits {:3}, median hit {med:6.1} m",
                    dist.len()
                );
            }
        }
        other => eprintln!(
            "unknown mode {other}: ours | parry | world | setup | flat256 | flat4096 | hash | time N | rows | paired N"
        ),
    }
}
