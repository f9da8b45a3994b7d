//! The accuracy study of Fig. 5 on worlds the project was not tuned on.
//!
//! The shipped traverse (`scenarios/traverse.toml`) drives one course. Here
//! the same drive (due east, square across north-south bands, 60 s) runs
//! over worlds drawn in the test from fixed seeds: elliptical hills placed
//! along the route at random (either side, flanks under the wheels and in
//! view, slopes up to about 38°, as steep as the course's), and a texture
//! whose band periods, contrast, sharpness, meander, grain and base albedo
//! are drawn too. Checked on every world: the paper's estimator keeps the
//! Fig. 5 targets (r > 0.9, error std < 3°) over a truth range of at least
//! 10° and 500 estimates. The perspective and vanishing estimators are
//! measured and printed, not asserted.

use rayon::prelude::*;
use tests::{out_dir, run_edited};

/// SplitMix64: a small seeded source of uniform numbers for the worlds.
struct Draw(u64);

impl Draw {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// The traverse on a world drawn from `seed`.
fn scenario(seed: u64) -> sim::scenario::Scenario {
    let (mut sc, _) = sim::scenario::load(&tests::repo_root().join("scenarios/traverse.toml"))
        .expect("scenario loads");
    let mut d = Draw(seed);
    let mut hills = Vec::new();
    let mut x = 22.0;
    while x < 85.0 {
        let side = if d.unit() < 0.5 { -1.0 } else { 1.0 };
        let (a, b) = (d.range(6.0, 11.0), d.range(6.0, 10.0));
        let y = 30.0 + side * b * d.range(0.6, 1.1);
        hills.push(worlds::Hill {
            center_m: [x, y],
            semi_axes_m: [a, b],
            height_m: d.range(1.5, 3.0),
            rotation_rad: d.range(-40.0, 40.0).to_radians(),
        });
        x += d.range(8.0, 16.0);
    }
    sc.world.hills = hills;
    let t = &mut sc.world.texture;
    t.stripe_period_min_m = d.range(0.3, 0.6);
    t.stripe_period_max_m = t.stripe_period_min_m * d.range(1.8, 3.0);
    t.stripe_contrast = d.range(0.2, 0.4);
    t.stripe_sharpness = d.range(2.0, 4.0);
    t.meander_amplitude_m = d.range(0.0, 0.1);
    t.grain_amplitude = d.range(0.02, 0.07);
    t.base_albedo = d.range(0.65, 0.8);
    sc.seed = seed;
    sc
}

#[test]
fn fig5_holds_on_worlds_drawn_at_random() {
    let seeds: Vec<u64> = (101..107).collect();
    let results: Vec<(u64, serde_json::Value, f64)> = seeds
        .par_iter()
        .map(|&seed| {
            let dir = out_dir(&format!("unseen_world_{seed}"));
            let s = run_edited(&scenario(seed), &dir).to_json();
            let c = tests::Csv::read(&dir.join("estimates.csv"));
            let (lo, hi) = c.finite_range("truth_deg");
            (seed, s, hi - lo)
        })
        .collect();
    let get = |s: &serde_json::Value, est: &str, k: &str| {
        s["accuracy_by_estimator"][est][k]
            .as_f64()
            .unwrap_or(f64::NAN)
    };
    let mut failures = Vec::new();
    for (seed, s, span) in &results {
        let line: Vec<String> = ["paper", "perspective", "vanishing"]
            .iter()
            .map(|e| {
                format!(
                    "{e} r {:.3} std {:.2} n {}",
                    get(s, e, "correlation"),
                    get(s, e, "error_std_deg"),
                    get(s, e, "n")
                )
            })
            .collect();
        eprintln!(
            "world {seed}: truth span {span:.1} deg; {}",
            line.join(" | ")
        );
        let (r, sd, n) = (
            get(s, "paper", "correlation"),
            get(s, "paper", "error_std_deg"),
            get(s, "paper", "n"),
        );
        if !(r > 0.9 && sd < 3.0 && n >= 500.0 && *span >= 10.0) {
            failures.push(format!(
                "world {seed}: paper r {r:.3}, std {sd:.2}, n {n}, truth span {span:.1}"
            ));
        }
    }
    eprintln!("checked {} worlds", results.len());
    assert!(failures.is_empty(), "{}", failures.join("; "));
}
