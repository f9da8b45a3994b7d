//! Criterion benchmark: one evaluation of the paper's controller (12 inputs,
//! 14 rules, centroid with 1000 samples), with and without the fired-rule list,
//! and the 8×8 grid reduction. Inputs: fixed seeded pseudo-random slopes.

// criterion's macros generate undocumented public items.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use nav::{Controller, SlopeGrid};
use std::hint::black_box;

fn rows(n: usize) -> Vec<[Option<f64>; 12]> {
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    (0..n)
        .map(|_| {
            let mut x = [None; 12];
            for v in &mut x {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                *v = Some(((s >> 11) as f64 / (1u64 << 53) as f64) * 50.0 - 25.0);
            }
            x
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let ctl = Controller::paper();
    let inputs = rows(64);
    let mut k = 0;
    c.bench_function("evaluate (Decision with fired rules)", |b| {
        b.iter(|| {
            k = (k + 1) % inputs.len();
            black_box(ctl.evaluate(black_box(&inputs[k])))
        })
    });
    c.bench_function("yaw_rate_deg_s (crisp only)", |b| {
        b.iter(|| {
            k = (k + 1) % inputs.len();
            black_box(ctl.yaw_rate_deg_s(black_box(&inputs[k])))
        })
    });
    let grid = SlopeGrid {
        rows: 8,
        cols: 8,
        slopes_deg: (0..64)
            .map(|i| {
                if i % 9 == 0 {
                    None
                } else {
                    Some((i as f64 * 0.37).sin() * 20.0)
                }
            })
            .collect(),
    };
    c.bench_function("evaluate_grid 8x8", |b| {
        b.iter(|| black_box(ctl.evaluate_grid(black_box(&grid))))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
