//! `DIR/campaign.json`: the plan of a campaign as the run folders and
//! `sim sweep merge` see it.
//!
//! It lists every run (id, point, sample, swept values as TOML text, seed),
//! the swept keys and how each was drawn (for grouping and binning), the
//! report settings, and a fingerprint of everything that decides the runs'
//! results: the plan's ids, the `[set]` overrides, and the bytes of the base
//! scenario and of every world file it uses. A campaign folder holds one
//! campaign: starting a spec whose fingerprint differs from the folder's is
//! refused, so resumed runs never mix with runs of another plan. The report
//! settings are not in the fingerprint; re-running the spec updates them.
//! Every shard writes the same bytes, so shards may start at the same time.

use std::path::Path;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use super::plan::Plan;
use super::spec::{Dist, ReportSpec, Seeds, Spec};

/// How one swept key was drawn.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    /// The dotted scenario key.
    pub key: String,
    /// `grid`, `choice`, `uniform` or `normal`.
    pub kind: String,
    /// Grid values or choices, as TOML text, in spec order (empty for
    /// `uniform` and `normal`).
    pub levels: Vec<String>,
    /// `uniform`: `[lo, hi]`; `normal`: `[mean, std]`.
    pub params: Option<[f64; 2]>,
    /// Labels shown for the levels instead of the values (labelled grid
    /// keys; empty otherwise).
    #[serde(default)]
    pub labels: Vec<String>,
}

/// One run of `campaign.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Run {
    /// Stable id (the folder `runs/<id>/`).
    pub id: String,
    /// Point index.
    pub point: usize,
    /// Random sample index.
    pub sample: Option<usize>,
    /// Swept values as TOML text, aligned with [`Campaign::axes`].
    pub values: Vec<String>,
    /// Master seed.
    pub seed: u64,
}

/// The content of `campaign.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Campaign {
    /// Format version of this file.
    pub format: u32,
    /// Campaign name.
    pub name: String,
    /// The spec file, as given.
    pub spec: String,
    /// The base scenario file.
    pub scenario: String,
    /// `[set]` overrides, as `[key, TOML text]`.
    pub set: Vec<[String; 2]>,
    /// The swept keys.
    pub axes: Vec<Axis>,
    /// How seeds were chosen, in words.
    pub seeds: String,
    /// Number of points.
    pub points: usize,
    /// Hex fingerprint of what decides the results.
    pub fingerprint: String,
    /// Report settings.
    pub report: ReportSpec,
    /// Every run, in plan order.
    pub runs: Vec<Run>,
}

/// The current format of `campaign.json`.
pub const FORMAT: u32 = 1;

impl Axis {
    /// How a run's value (TOML text) of this key is shown: its label, or
    /// the value (strings bare).
    pub fn show(&self, value: &str) -> String {
        match self.levels.iter().position(|l| l == value) {
            Some(i) if i < self.labels.len() => self.labels[i].clone(),
            _ => super::spec::display_value(&super::spec::parse_value(value)),
        }
    }
}

impl Campaign {
    /// Builds the record of a plan. `inputs` are the bytes of the base
    /// scenario and of every world file the runs use.
    pub fn new(spec: &Spec, plan: &Plan, inputs: &[Vec<u8>]) -> Campaign {
        let mut axes: Vec<Axis> = spec
            .grid
            .iter()
            .zip(&spec.grid_labels)
            .map(|((k, vals), labels)| Axis {
                key: k.clone(),
                kind: "grid".into(),
                levels: vals.iter().map(|v| v.to_string()).collect(),
                params: None,
                labels: labels.clone().unwrap_or_default(),
            })
            .collect();
        if let Some(r) = &spec.random {
            axes.extend(r.draws.iter().map(|(k, d)| match d {
                Dist::Uniform { lo, hi } => Axis {
                    key: k.clone(),
                    kind: "uniform".into(),
                    levels: Vec::new(),
                    params: Some([*lo, *hi]),
                    labels: Vec::new(),
                },
                Dist::Normal { mean, std } => Axis {
                    key: k.clone(),
                    kind: "normal".into(),
                    levels: Vec::new(),
                    params: Some([*mean, *std]),
                    labels: Vec::new(),
                },
                Dist::Choice(c) => Axis {
                    key: k.clone(),
                    kind: "choice".into(),
                    levels: c.iter().map(|v| v.to_string()).collect(),
                    params: None,
                    labels: Vec::new(),
                },
            }));
        }
        let set: Vec<[String; 2]> = plan
            .set
            .iter()
            .map(|(k, v)| [k.clone(), v.to_string()])
            .collect();
        let mut fp = String::new();
        fp.push_str(&format!("format={FORMAT}\n"));
        for [k, v] in &set {
            fp.push_str(&format!("set {k}={v}\n"));
        }
        for r in &plan.runs {
            fp.push_str(&r.id);
            fp.push('\n');
        }
        let mut h = super::plan::hash_text(&fp);
        for bytes in inputs {
            h = crate::model::seeds::splitmix64(
                h ^ super::plan::hash_text(&String::from_utf8_lossy(bytes)),
            );
        }
        let seeds = match spec.seeds {
            Seeds::Base => "the base scenario's seed".to_owned(),
            Seeds::Range { first, last } => format!("seeds {first}..={last} at every point"),
            Seeds::PerPoint(r) => format!("{r} runs per point, seeds derived per point"),
        };
        Campaign {
            format: FORMAT,
            name: spec.name.clone(),
            spec: spec.path.display().to_string(),
            scenario: spec.scenario.display().to_string(),
            set,
            axes,
            seeds,
            points: plan.points,
            fingerprint: format!("{h:016x}"),
            report: spec.report.clone(),
            runs: plan
                .runs
                .iter()
                .map(|r| Run {
                    id: r.id.clone(),
                    point: r.point,
                    sample: r.sample,
                    values: r.values.iter().map(|v| v.to_string()).collect(),
                    seed: r.seed,
                })
                .collect(),
        }
    }

    /// The file's text.
    pub fn to_text(&self) -> Result<String> {
        Ok(serde_json::to_string_pretty(self).context("cannot encode campaign.json")? + "\n")
    }

    /// Reads `DIR/campaign.json`.
    pub fn read(dir: &Path) -> Result<Campaign> {
        let p = dir.join("campaign.json");
        let text = std::fs::read_to_string(&p).with_context(|| {
            format!(
                "cannot read {} (is {} a campaign folder written by `sim sweep`?)",
                p.display(),
                dir.display()
            )
        })?;
        let c: Campaign = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a campaign file", p.display()))?;
        if c.format != FORMAT {
            bail!(
                "{}: campaign format {} (this sim reads format {FORMAT})",
                p.display(),
                c.format
            );
        }
        Ok(c)
    }

    /// Writes `DIR/campaign.json`, refusing a folder that holds a campaign
    /// with another fingerprint.
    pub fn store(&self, dir: &Path) -> Result<()> {
        let p = dir.join("campaign.json");
        if p.exists() {
            let old = Campaign::read(dir)?;
            if old.fingerprint != self.fingerprint {
                bail!(
                    "{} holds another campaign (`{}` from {}, fingerprint {}; this spec gives {}): the plan, the [set] overrides, the base scenario or a world file differ. Use another --out, or remove the folder",
                    dir.display(),
                    old.name,
                    old.spec,
                    old.fingerprint,
                    self.fingerprint
                );
            }
        }
        crate::report::output::write_atomic(&p, self.to_text()?.as_bytes())
    }
}
