//! Golden digests of rendered frames: the renderer's output, bit for bit.
//!
//! Renders fixed worlds built in code (so a change to a world preset does not
//! move them) from fixed poses, with and without attitude and pixel noise,
//! hashes the gray plane and the depth plane (f32 bits) with 64-bit FNV-1a,
//! and compares against the digests below. A failure means frames changed:
//! if that was intended (a renderer change), check the accuracy figures
//! still hold, then replace the digests with the ones the failure prints.
//! Also checks that the digest does not depend on rayon's thread count.
//! After rapier's snapshot-style determinism tests.

use glam::DVec3;
use sim::model::camera::{Camera, CameraParams};
use sim::render::{render, Frame, RenderParams};

fn fnv1a(bytes: impl IntoIterator<Item = u8>, mut h: u64) -> u64 {
    for b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn digest(f: &Frame) -> u64 {
    let h = fnv1a(f.gray.as_raw().iter().copied(), 0xcbf2_9ce4_8422_2325);
    fnv1a(f.depth_m.iter().flat_map(|d| d.to_bits().to_le_bytes()), h)
}

/// (name, camera pose: x, y, heading, roll, pitch, pixel noise std).
type Pose = (&'static str, [f64; 5], f64);

const POSES: [Pose; 4] = [
    ("level, facing the hill", [20.1, 32.05, 0.0, 0.0, 0.0], 0.0),
    ("rolled and pitched", [22.3, 30.4, 0.35, 0.12, -0.08], 0.0),
    ("heading away, noisy", [40.2, 20.7, 2.6, -0.05, 0.1], 3.0),
    ("on the hill flank", [30.1, 33.3, 1.2, 0.0, 0.0], 0.0),
];

fn frames() -> Vec<(String, u64)> {
    let world = sim::render::fixtures::flat_hill_world(256).expect("world");
    let params = CameraParams::default();
    POSES
        .iter()
        .enumerate()
        .map(|(i, (name, [x, y, h, r, p], noise))| {
            let z = world.height_m(*x, *y).expect("pose on the world");
            let cam = Camera::from_rover_pose(&params, DVec3::new(*x, *y, z), *h, *r, *p);
            let rp = RenderParams {
                pixel_noise_std: *noise,
                ..RenderParams::from_camera(&params)
            };
            let f = render(&world, &cam, &rp, 1000 + i as u64);
            (name.to_string(), digest(&f))
        })
        .collect()
}

/// The digests of [`POSES`], in order.
const GOLDEN: [u64; 4] = [
    0x55fd8dace9d7ce9a, // level, facing the hill
    0x31cdf337cf2ac4c6, // rolled and pitched
    0x5b3dfcc6d6980f76, // heading away, noisy
    0xb25b48a0753bd301, // on the hill flank
];

#[test]
fn frames_match_their_golden_digests() {
    let got = frames();
    assert_eq!(got.len(), GOLDEN.len());
    let listing: Vec<String> = got
        .iter()
        .map(|(n, d)| format!("{d:#018x}, // {n}"))
        .collect();
    let same = got.iter().zip(GOLDEN).filter(|((_, d), g)| d == g).count();
    assert_eq!(
        same,
        GOLDEN.len(),
        "{same} of {} frames match; digests now:\n{}",
        GOLDEN.len(),
        listing.join("\n")
    );
}

#[test]
fn digests_do_not_depend_on_the_thread_count() {
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(frames);
    let three = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap()
        .install(frames);
    assert_eq!(one.len(), POSES.len());
    assert_eq!(one, three);
}
