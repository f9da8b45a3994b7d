//! A campaign's plan: every run of a [`Spec`], with its parameters, master
//! seed and a stable id, and the runs of one shard.
//!
//! Points are the grid's combinations (the first grid key varies slowest),
//! each crossed with the random samples; every point runs once per seed.
//! Random sample `i` draws key `k` from its own stream,
//! `seeds::stream_seed(random.seed, "sweep_random:" + k, i)`, so adding a key
//! or raising `samples` leaves the earlier draws as they were. A run's id is
//! a 64-bit hash of its full parameter text (the `[set]` overrides, the swept
//! values, the sample index and the seed), so it does not depend on the
//! order of the plan, the shard or the machine. Shard `K/N` (1-based) holds
//! the runs whose plan index `i` has `i % N == K - 1`: the N shards cover
//! every run exactly once and interleave the points, so shards take about
//! equal time. Nothing here runs or writes anything.

use std::collections::HashSet;

use anyhow::{bail, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::Distribution;

use super::spec::{Dist, Seeds, Spec};
use crate::model::seeds::{splitmix64, stream_seed};

/// One planned run.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedRun {
    /// Stable id: 16 hex digits, derived from the parameters.
    pub id: String,
    /// Index of its point in the plan.
    pub point: usize,
    /// Random sample index (None without `[random]`).
    pub sample: Option<usize>,
    /// Values of the swept keys, aligned with [`Plan::keys`].
    pub values: Vec<toml::Value>,
    /// Master seed.
    pub seed: u64,
}

/// Every run of a campaign, in plan order.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The swept keys (grid, then random), in spec order.
    pub keys: Vec<String>,
    /// The overrides every run shares (`[set]`).
    pub set: Vec<(String, toml::Value)>,
    /// Whether the spec has `[random]` (runs then carry a sample index).
    pub random: bool,
    /// Number of points.
    pub points: usize,
    /// The runs.
    pub runs: Vec<PlannedRun>,
}

impl PlannedRun {
    /// Every override of this run, in order: `[set]`, the swept keys, then
    /// `seed`, as `(dotted key, TOML value)`.
    pub fn overrides(&self, plan: &Plan) -> Vec<(String, toml::Value)> {
        let mut o = plan.set.clone();
        o.extend(plan.keys.iter().cloned().zip(self.values.iter().cloned()));
        o.push(("seed".into(), toml::Value::Integer(self.seed as i64)));
        o
    }
}

/// A stable 64-bit hash of text.
pub fn hash_text(text: &str) -> u64 {
    splitmix64(crate::model::seeds::fnv1a(text.as_bytes()))
}

/// Seeds with `runs_per_point` stay below 2^53, so every JSON reader keeps
/// them exact (and `--set seed=N` reproduces any run).
const SEED_MASK: u64 = (1 << 53) - 1;

/// The canonical text of a point's parameters (without the seed).
fn point_text(
    set: &[(String, toml::Value)],
    keys: &[String],
    values: &[toml::Value],
    sample: Option<usize>,
) -> String {
    let mut t = String::new();
    for (k, v) in set
        .iter()
        .map(|(k, v)| (k, v))
        .chain(keys.iter().zip(values))
    {
        t.push_str(k);
        t.push('=');
        t.push_str(&v.to_string());
        t.push('\n');
    }
    if let Some(s) = sample {
        t.push_str(&format!("sample={s}\n"));
    }
    t
}

/// Draws sample `i` of a distribution for `key`.
fn draw(seed: u64, key: &str, i: usize, d: &Dist) -> toml::Value {
    let mut rng =
        ChaCha8Rng::seed_from_u64(stream_seed(seed, &format!("sweep_random:{key}"), i as u64));
    match d {
        Dist::Uniform { lo, hi } => toml::Value::Float(
            rand_distr::Uniform::new(*lo, *hi).map_or(*lo, |u| u.sample(&mut rng)),
        ),
        Dist::Normal { mean, std } => toml::Value::Float(
            rand_distr::Normal::new(*mean, *std).map_or(*mean, |n| n.sample(&mut rng)),
        ),
        Dist::Choice(vals) => {
            let k = rand_distr::Uniform::new(0, vals.len()).map_or(0, |u| u.sample(&mut rng));
            vals[k].clone()
        }
    }
}

/// Expands a spec into its plan. `base_seed` is the base scenario's seed
/// (used without `seeds`, and to derive `runs_per_point` seeds).
pub fn expand(spec: &Spec, base_seed: u64) -> Result<Plan> {
    let keys = spec.swept_keys();
    // Grid points: mixed-radix counting, the first key slowest.
    let radices: Vec<usize> = spec.grid.iter().map(|(_, v)| v.len()).collect();
    let n_grid: usize = radices.iter().product();
    let samples: Vec<Vec<toml::Value>> = match &spec.random {
        None => vec![Vec::new()],
        Some(r) => (0..r.samples)
            .map(|i| r.draws.iter().map(|(k, d)| draw(r.seed, k, i, d)).collect())
            .collect(),
    };
    let mut runs = Vec::new();
    let mut ids = HashSet::new();
    let mut point = 0usize;
    for g in 0..n_grid {
        let mut rem = g;
        let mut grid_vals = vec![toml::Value::Boolean(false); radices.len()];
        for (j, &r) in radices.iter().enumerate().rev() {
            grid_vals[j] = spec.grid[j].1[rem % r].clone();
            rem /= r;
        }
        for (s, sample_vals) in samples.iter().enumerate() {
            let mut values = grid_vals.clone();
            values.extend(sample_vals.iter().cloned());
            let sample = spec.random.as_ref().map(|_| s);
            let text = point_text(&spec.set, &keys, &values, sample);
            let seeds: Vec<u64> = match spec.seeds {
                Seeds::Base => vec![base_seed],
                Seeds::Range { first, last } => (first..=last).collect(),
                Seeds::PerPoint(r) => {
                    let ph = hash_text(&text);
                    (0..r as u64)
                        .map(|i| stream_seed(base_seed ^ ph, "sweep_run_seed", i) & SEED_MASK)
                        .collect()
                }
            };
            for seed in seeds {
                let id = format!("{:016x}", hash_text(&format!("{text}seed={seed}\n")));
                if !ids.insert(id.clone()) {
                    bail!(
                        "{}: two runs share the id {id} (the same parameters and seed twice)",
                        spec.path.display()
                    );
                }
                runs.push(PlannedRun {
                    id,
                    point,
                    sample,
                    values: values.clone(),
                    seed,
                });
            }
            point += 1;
        }
    }
    Ok(Plan {
        keys,
        set: spec.set.clone(),
        random: spec.random.is_some(),
        points: point,
        runs,
    })
}

/// One shard of a campaign: `k` of `n`, 1-based.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 1..=n.
    pub k: usize,
    /// Number of shards.
    pub n: usize,
}

impl Shard {
    /// The whole campaign as one shard.
    pub const ALL: Shard = Shard { k: 1, n: 1 };

    /// Parses `K/N` (1 <= K <= N).
    pub fn parse(text: &str) -> Result<Shard> {
        let Some((k, n)) = text.split_once('/') else {
            bail!("expected K/N (e.g. 2/8, 1-based), got {text:?}");
        };
        let (Ok(k), Ok(n)) = (k.trim().parse::<usize>(), n.trim().parse::<usize>()) else {
            bail!("expected K/N with two whole numbers (e.g. 2/8), got {text:?}");
        };
        if n == 0 {
            bail!("{text:?}: N (the number of shards) must be at least 1");
        }
        if k == 0 || k > n {
            bail!("{text:?}: K must be 1..={n} (shards are numbered from 1, as Slurm array task ids with --array=1-{n})");
        }
        Ok(Shard { k, n })
    }

    /// Whether plan index `i` belongs to this shard.
    pub fn holds(&self, i: usize) -> bool {
        i % self.n == self.k - 1
    }

    /// The file-name tag of this shard, `K-of-N`.
    pub fn tag(&self) -> String {
        format!("{}-of-{}", self.k, self.n)
    }
}

#[cfg(test)]
mod tests {
    use super::super::spec;
    use super::*;

    fn spec_of(text: &str) -> Spec {
        let d = std::env::temp_dir().join(format!("sim-sweep-plan-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("base.toml"), "").unwrap();
        spec::parse(
            &d.join("p.toml"),
            &format!("scenario = \"base.toml\"\n{text}"),
        )
        .unwrap()
    }

    #[test]
    fn grid_order_counts_and_ids_are_stable() {
        let s = spec_of("seeds = [1, 2]\n[grid]\na = [1, 2, 3]\nb = [\"x\", \"y\"]\n");
        let p = expand(&s, 7).unwrap();
        assert_eq!((p.points, p.runs.len()), (6, 12));
        let firsts: Vec<String> = p
            .runs
            .iter()
            .step_by(2)
            .map(|r| format!("{}{}", r.values[0], r.values[1]))
            .collect();
        assert_eq!(
            firsts,
            ["1\"x\"", "1\"y\"", "2\"x\"", "2\"y\"", "3\"x\"", "3\"y\""]
        );
        assert_eq!(p.runs[0].seed, 1);
        assert_eq!(p.runs[1].seed, 2);
        // Ids do not depend on the order of the lists, only on parameters.
        let q = expand(
            &spec_of("seeds = [1, 2]\n[grid]\na = [3, 2, 1]\nb = [\"y\", \"x\"]\n"),
            7,
        )
        .unwrap();
        let mut a: Vec<&str> = p.runs.iter().map(|r| r.id.as_str()).collect();
        let mut b: Vec<&str> = q.runs.iter().map(|r| r.id.as_str()).collect();
        assert_ne!(a, b);
        a.sort();
        b.sort();
        assert_eq!(a, b);
        assert!(p.runs.iter().all(|r| r.id.len() == 16));
        let o = p.runs[3].overrides(&p);
        assert_eq!(o.len(), 3);
        assert_eq!(o[2], ("seed".into(), toml::Value::Integer(2)));
    }

    #[test]
    fn random_draws_are_seeded_per_key_and_extend() {
        let a = expand(&spec_of("[random]\nsamples = 50\nseed = 4\nu = { uniform = [2, 3] }\nn = { normal = [10, 2] }\nc = { choice = [\"p\", \"q\", \"r\"] }\n"), 1).unwrap();
        assert_eq!(a.runs.len(), 50);
        let us: Vec<f64> = a
            .runs
            .iter()
            .map(|r| r.values[0].as_float().unwrap())
            .collect();
        assert!(us.iter().all(|u| (2.0..3.0).contains(u)));
        let mean_n = a
            .runs
            .iter()
            .map(|r| r.values[1].as_float().unwrap())
            .sum::<f64>()
            / 50.0;
        assert!((mean_n - 10.0).abs() < 1.5, "{mean_n}");
        let cs: HashSet<String> = a.runs.iter().map(|r| r.values[2].to_string()).collect();
        assert_eq!(cs.len(), 3);
        // More samples and one more key: the first draws stay the same.
        let b = expand(&spec_of("[random]\nsamples = 60\nseed = 4\nu = { uniform = [2, 3] }\nz = { uniform = [0, 1] }\nn = { normal = [10, 2] }\nc = { choice = [\"p\", \"q\", \"r\"] }\n"), 1).unwrap();
        for (x, y) in a.runs.iter().zip(&b.runs) {
            assert_eq!(x.values[0], y.values[0]);
            assert_eq!(x.values[1], y.values[2]);
        }
        let c = expand(
            &spec_of("[random]\nsamples = 50\nseed = 5\nu = { uniform = [2, 3] }\n"),
            1,
        )
        .unwrap();
        assert_ne!(a.runs[0].values[0], c.runs[0].values[0]);
    }

    #[test]
    fn runs_per_point_seeds_are_distinct_and_small() {
        let p = expand(&spec_of("runs_per_point = 4\n[grid]\na = [1, 2, 3]\n"), 11).unwrap();
        let seeds: HashSet<u64> = p.runs.iter().map(|r| r.seed).collect();
        assert_eq!(seeds.len(), 12);
        assert!(seeds.iter().all(|&s| s < 1 << 53));
        let base = expand(&spec_of("[grid]\na = [1, 2]\n"), 11).unwrap();
        assert!(base.runs.iter().all(|r| r.seed == 11));
    }

    #[test]
    fn shards_cover_every_run_once() {
        let mut checked = 0;
        for total in [0usize, 1, 5, 12, 13] {
            for n in 1..=7 {
                let mut count = vec![0; total];
                for k in 1..=n {
                    let s = Shard::parse(&format!("{k}/{n}")).unwrap();
                    for (i, c) in count.iter_mut().enumerate() {
                        if s.holds(i) {
                            *c += 1;
                        }
                    }
                }
                assert!(count.iter().all(|&c| c == 1), "{total} runs, {n} shards");
                checked += total;
            }
        }
        assert!(checked > 100);
        for bad in ["0/3", "4/3", "1/0", "x", "1/x", "-1/3", "2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(Shard::parse("3/3").unwrap().tag(), "3-of-3");
    }
}
