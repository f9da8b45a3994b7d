//! `sim sweep merge DIR`: one table, one report and plots from the run
//! folders of a campaign, whatever shards and machines produced them.
//!
//! Input: `DIR/campaign.json` and each `DIR/runs/<id>/summary.json` (or
//! `error.json`). Output: `DIR/results.csv` (one row per run, in plan order,
//! see [`super::table`]), `DIR/plots/*.png` and `DIR/report.md` (written
//! last). The report groups runs by the levels of the swept keys (grid
//! values, choices, or equal-width bins of a uniform/normal key) and gives,
//! per group, the success rate with its Wilson score 95 % interval
//! (E. B. Wilson, "Probable inference, the law of succession, and
//! statistical inference", JASA 22, 1927) and each metric's mean and sample
//! standard deviation (n − 1). Failed runs count in no rate; they are listed.
//! Everything is computed from the files alone, in plan order, so the
//! outputs are byte-identical for any sharding and any `--jobs`. Missing
//! runs stop the merge (nothing written) unless `partial` is set.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use super::campaign::{Axis, Campaign};
use super::exec::status_of;
use super::plots;
use super::spec::{self, Condition};
use super::table::{self, Status};
use crate::report::output::{md_row, write_atomic};

/// z of a two-sided 95 % interval.
const Z95: f64 = 1.959_963_984_540_054;

/// Wilson score interval of `k` successes in `n` trials (95 %); None for
/// `n = 0`.
pub fn wilson95(k: usize, n: usize) -> Option<(f64, f64)> {
    if n == 0 {
        return None;
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = Z95 * Z95;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = Z95 / denom * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    Some(((centre - half).max(0.0), (centre + half).min(1.0)))
}

/// Mean and sample standard deviation (n − 1; None below two values) of
/// the finite values.
pub fn mean_std(values: &[f64]) -> (usize, Option<f64>, Option<f64>) {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    let n = v.len();
    if n == 0 {
        return (0, None, None);
    }
    let m = v.iter().sum::<f64>() / n as f64;
    let s =
        (n > 1).then(|| (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64).sqrt());
    (n, Some(m), s)
}

/// Levels of one swept key, for grouping.
#[derive(Clone, Debug)]
pub struct Levels {
    /// The key.
    pub key: String,
    /// Label of each level (a value, a choice, or a bin `[a, b)`).
    pub labels: Vec<String>,
    /// Position of each level on a plot axis (the value, the bin centre, or
    /// the index for non-numbers).
    pub positions: Vec<f64>,
    /// Level of each run, in plan order.
    pub of_run: Vec<usize>,
}

/// A short number for labels and tables: up to 4 significant digits.
pub fn short(x: f64) -> String {
    if !x.is_finite() {
        return "—".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    let s = if !(1e-3..1e5).contains(&a) {
        format!("{x:.3e}")
    } else {
        let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
        format!("{x:.decimals$}")
    };
    if s.contains('.') && !s.contains('e') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s
    }
}

/// The levels of every swept key of a campaign.
pub fn levels(c: &Campaign, bins: usize) -> Vec<Levels> {
    c.axes
        .iter()
        .enumerate()
        .map(|(j, a)| axis_levels(c, j, a, bins))
        .collect()
}

fn axis_levels(c: &Campaign, j: usize, a: &Axis, bins: usize) -> Levels {
    let value = |r: &super::campaign::Run| spec::parse_value(&r.values[j]);
    if a.levels.is_empty() {
        // Numeric draws: equal-width bins over the drawn range.
        let xs: Vec<f64> = c
            .runs
            .iter()
            .map(|r| spec::as_f64(&value(r)).unwrap_or(f64::NAN))
            .collect();
        let (lo, hi) = match (a.kind.as_str(), a.params) {
            ("uniform", Some([lo, hi])) => (lo, hi),
            _ => xs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
                    (l.min(x), h.max(x))
                }),
        };
        let nb = bins.max(1);
        let w = if hi > lo { (hi - lo) / nb as f64 } else { 1.0 };
        let of_run = xs
            .iter()
            .map(|&x| (((x - lo) / w).floor().max(0.0) as usize).min(nb - 1))
            .collect();
        let labels = (0..nb)
            .map(|b| {
                let (a0, a1) = (lo + w * b as f64, lo + w * (b + 1) as f64);
                format!(
                    "[{}, {}{}",
                    short(a0),
                    short(a1),
                    if b + 1 == nb { "]" } else { ")" }
                )
            })
            .collect();
        let positions = (0..nb).map(|b| lo + w * (b as f64 + 0.5)).collect();
        return Levels {
            key: a.key.clone(),
            labels,
            positions,
            of_run,
        };
    }
    // Labelled levels sit at their labels' numbers when all are numbers.
    let vals: Vec<toml::Value> = if a.labels.len() == a.levels.len() {
        a.labels.iter().map(|t| spec::parse_value(t)).collect()
    } else {
        a.levels.iter().map(|t| spec::parse_value(t)).collect()
    };
    let numeric = vals.iter().all(|v| spec::as_f64(v).is_some());
    let positions = vals
        .iter()
        .enumerate()
        .map(|(i, v)| {
            if numeric {
                spec::as_f64(v).unwrap_or(i as f64)
            } else {
                i as f64
            }
        })
        .collect();
    let labels = a.levels.iter().map(|l| a.show(l)).collect();
    let of_run = c
        .runs
        .iter()
        .map(|r| a.levels.iter().position(|l| *l == r.values[j]).unwrap_or(0))
        .collect();
    Levels {
        key: a.key.clone(),
        labels,
        positions,
        of_run,
    }
}

/// Statistics of one group of runs.
#[derive(Clone, Debug, Default)]
pub struct GroupStats {
    /// Runs with a summary.
    pub done: usize,
    /// Runs that failed.
    pub failed: usize,
    /// Runs missing.
    pub missing: usize,
    /// Successes among `done`.
    pub successes: usize,
    /// Per metric: (n, mean, std).
    pub metrics: Vec<(usize, Option<f64>, Option<f64>)>,
}

impl GroupStats {
    /// The success rate.
    pub fn rate(&self) -> Option<f64> {
        (self.done > 0).then(|| self.successes as f64 / self.done as f64)
    }

    /// A plotted quantity: (value, low, high) — the rate and its Wilson
    /// interval, or the mean ± one standard deviation of a metric.
    pub fn quantity(&self, which: Quantity) -> Option<(f64, f64, f64)> {
        match which {
            Quantity::Success => {
                let (lo, hi) = wilson95(self.successes, self.done)?;
                Some((self.rate()?, lo, hi))
            }
            Quantity::Metric(i) => {
                let (_, m, s) = self.metrics[i];
                let m = m?;
                let s = s.unwrap_or(0.0);
                Some((m, m - s, m + s))
            }
        }
    }
}

/// What a plot shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// The success rate.
    Success,
    /// A report metric, by index.
    Metric(usize),
}

/// A merged campaign, in memory.
pub struct Merged {
    /// The campaign record.
    pub campaign: Campaign,
    /// Each run's state, in plan order.
    pub status: Vec<Status>,
    /// The report's metrics' values per run (NaN when undefined).
    pub values: Vec<Vec<f64>>,
    /// Successes per run (false without a summary).
    pub success: Vec<bool>,
}

impl Merged {
    /// Statistics of the runs `members` (plan indices).
    pub fn stats(&self, members: &[usize]) -> GroupStats {
        let mut g = GroupStats::default();
        for &i in members {
            match self.status[i] {
                Status::Done(_) => {
                    g.done += 1;
                    g.successes += usize::from(self.success[i]);
                }
                Status::Failed(_) => g.failed += 1,
                Status::Missing => g.missing += 1,
            }
        }
        let nm = self.campaign.report.metrics.len();
        g.metrics = (0..nm)
            .map(|m| {
                let v: Vec<f64> = members.iter().map(|&i| self.values[i][m]).collect();
                mean_std(&v)
            })
            .collect();
        g
    }
}

/// What a merge wrote.
#[derive(Clone, Debug)]
pub struct MergeReport {
    /// Runs in the campaign.
    pub runs: usize,
    /// Runs with a summary.
    pub done: usize,
    /// Failed runs.
    pub failed: usize,
    /// Missing runs.
    pub missing: usize,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// File-name form of a key: letters, digits, `.`, `-`, `_`.
fn file_key(k: &str) -> String {
    k.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn stat_cells(g: &GroupStats, out: &mut Vec<String>) {
    out.push(g.done.to_string());
    out.push(if g.failed + g.missing > 0 {
        format!("{}", g.failed + g.missing)
    } else {
        "0".into()
    });
    out.push(format!("{}/{}", g.successes, g.done));
    out.push(match (g.rate(), wilson95(g.successes, g.done)) {
        (Some(r), Some((lo, hi))) => {
            format!("{:.0} % [{:.0}, {:.0}]", 100.0 * r, 100.0 * lo, 100.0 * hi)
        }
        _ => "—".into(),
    });
    for &(n, m, s) in &g.metrics {
        out.push(match (m, s) {
            (Some(m), Some(s)) if n == g.done => format!("{} ± {}", short(m), short(s)),
            (Some(m), Some(s)) => format!("{} ± {} (n={n})", short(m), short(s)),
            (Some(m), None) => format!("{} (n={n})", short(m)),
            _ => "—".into(),
        });
    }
}

/// Groups runs by the levels of the axes `which`: (level per axis, members),
/// non-empty groups only, in level order.
fn group_by(lv: &[Levels], which: &[usize], n_runs: usize) -> Vec<(Vec<usize>, Vec<usize>)> {
    let mut map: std::collections::BTreeMap<Vec<usize>, Vec<usize>> = Default::default();
    for i in 0..n_runs {
        let key: Vec<usize> = which.iter().map(|&a| lv[a].of_run[i]).collect();
        map.entry(key).or_default().push(i);
    }
    map.into_iter().collect()
}

/// Most groups the per-point table lists.
const MAX_TABLE_ROWS: usize = 200;

/// Merges the campaign in `dir`.
pub fn merge(dir: &Path, partial: bool) -> Result<MergeReport> {
    let c = Campaign::read(dir)?;
    let runs_dir = dir.join("runs");
    let status: Vec<Status> = c
        .runs
        .iter()
        .map(|r| status_of(&runs_dir.join(&r.id)))
        .collect::<Result<_>>()?;
    let missing: Vec<&str> = c
        .runs
        .iter()
        .zip(&status)
        .filter(|(_, s)| matches!(s, Status::Missing))
        .map(|(r, _)| r.id.as_str())
        .collect();
    if !missing.is_empty() && !partial {
        bail!(
            "{}: {} of {} runs have neither summary.json nor error.json (first: runs/{}); run the missing shards again (done runs are skipped), or merge with --partial",
            dir.display(),
            missing.len(),
            c.runs.len(),
            missing[0]
        );
    }
    let conds: Vec<Condition> = spec::parse_conditions(&c.report.success)
        .with_context(|| format!("{}: `report.success`", dir.join("campaign.json").display()))?;
    let summaries: Vec<&serde_json::Value> = status
        .iter()
        .filter_map(|s| match s {
            Status::Done(v) => Some(v),
            _ => None,
        })
        .collect();
    let columns = table::metric_columns(summaries.iter().copied());
    if !summaries.is_empty() {
        for m in c
            .report
            .metrics
            .iter()
            .chain(c.report.plot.iter().filter(|p| *p != "success"))
        {
            if !columns.contains(m) {
                bail!(
                    "{}: `report`: `{m}` is not a field of any summary.json (numbers there: {})",
                    c.spec,
                    columns.join(", ")
                );
            }
        }
        for cond in &conds {
            // A field that is null in every run (no estimates) is still a
            // field: only a name that no summary has is refused.
            if !summaries.iter().any(|s| spec::has_path(s, &cond.field)) {
                bail!(
                    "{}: `report.success`: `{}` is not a field of any summary.json (numbers there: {})",
                    c.spec,
                    cond.field,
                    columns.join(", ")
                );
            }
        }
    }

    // results.csv
    let mut csv = table::header(&c, &columns);
    for (r, s) in c.runs.iter().zip(&status) {
        csv.push_str(&table::row(&c, r, s, &conds, &columns));
    }

    let values: Vec<Vec<f64>> = status
        .iter()
        .map(|s| {
            c.report
                .metrics
                .iter()
                .map(|m| match s {
                    Status::Done(v) => spec::lookup(v, m)
                        .and_then(|x| x.as_f64())
                        .unwrap_or(f64::NAN),
                    _ => f64::NAN,
                })
                .collect()
        })
        .collect();
    let success: Vec<bool> = status
        .iter()
        .map(|s| matches!(s, Status::Done(v) if table::success(v, &conds)))
        .collect();
    let merged = Merged {
        campaign: c.clone(),
        status,
        values,
        success,
    };
    let lv = levels(&c, c.report.bins);
    let n = c.runs.len();

    // Plots.
    let plots_dir = dir.join("plots");
    std::fs::create_dir_all(&plots_dir)
        .with_context(|| format!("cannot create {}", plots_dir.display()))?;
    for e in std::fs::read_dir(&plots_dir)
        .with_context(|| format!("cannot list {}", plots_dir.display()))?
    {
        let p = e?.path();
        if p.extension().is_some_and(|x| x == "png") {
            std::fs::remove_file(&p).with_context(|| format!("cannot remove {}", p.display()))?;
        }
    }
    let quantities: Vec<(Quantity, String)> = c
        .report
        .plot
        .iter()
        .filter_map(|p| {
            if p == "success" {
                Some((Quantity::Success, "success".to_owned()))
            } else {
                c.report
                    .metrics
                    .iter()
                    .position(|m| m == p)
                    .map(|i| (Quantity::Metric(i), p.clone()))
            }
        })
        .collect();
    // Plotted metrics that are not tabulated: add them as extra metrics.
    let mut extra_plot: Vec<String> = c
        .report
        .plot
        .iter()
        .filter(|p| *p != "success" && !c.report.metrics.contains(p))
        .cloned()
        .collect();
    extra_plot.dedup();
    let merged = if extra_plot.is_empty() {
        merged
    } else {
        let mut m2 = merged;
        m2.campaign
            .report
            .metrics
            .extend(extra_plot.iter().cloned());
        for (i, s) in m2.status.iter().enumerate() {
            for e in &extra_plot {
                m2.values[i].push(match s {
                    Status::Done(v) => spec::lookup(v, e)
                        .and_then(|x| x.as_f64())
                        .unwrap_or(f64::NAN),
                    _ => f64::NAN,
                });
            }
        }
        m2
    };
    let quantities: Vec<(Quantity, String)> = quantities
        .into_iter()
        .chain(extra_plot.iter().map(|e| {
            let i = merged
                .campaign
                .report
                .metrics
                .iter()
                .position(|m| m == e)
                .unwrap_or(0);
            (Quantity::Metric(i), e.clone())
        }))
        .collect();
    let tabulated = c.report.metrics.len();

    let mut files = Vec::new();
    let mut plot_links: Vec<(String, String)> = Vec::new();
    let label_of = |q: &str| {
        if q == "success" {
            "success rate".to_owned()
        } else {
            q.to_owned()
        }
    };
    if merged.status.iter().any(|s| matches!(s, Status::Done(_))) {
        for (q, qname) in &quantities {
            for (a, la) in lv.iter().enumerate() {
                // One series per level of the first other axis with few levels.
                let b = (0..lv.len()).find(|&b| b != a && lv[b].labels.len() <= 8);
                let mut series = Vec::new();
                let by: Vec<Option<usize>> = match b {
                    Some(b) => (0..lv[b].labels.len()).map(Some).collect(),
                    None => vec![None],
                };
                for bl in by {
                    let mut pts = Vec::new();
                    for (al, &x) in la.positions.iter().enumerate() {
                        let members: Vec<usize> = (0..n)
                            .filter(|&i| {
                                la.of_run[i] == al
                                    && bl.is_none_or(|bl| lv[b.unwrap_or(0)].of_run[i] == bl)
                            })
                            .collect();
                        if let Some((y, lo, hi)) = merged.stats(&members).quantity(*q) {
                            pts.push(plots::Point { x, y, lo, hi });
                        }
                    }
                    if !pts.is_empty() {
                        series.push(plots::Series {
                            label: match (b, bl) {
                                (Some(b), Some(bl)) => {
                                    format!("{} = {}", lv[b].key, lv[b].labels[bl])
                                }
                                _ => "all runs".into(),
                            },
                            points: pts,
                        });
                    }
                }
                if series.is_empty() {
                    continue;
                }
                let bars = if *q == Quantity::Success {
                    "Wilson 95 % interval"
                } else {
                    "± 1 std"
                };
                let png = plots::line_png(&plots::LinePlot {
                    title: format!("{}: {} against {}", c.name, label_of(qname), la.key),
                    x_label: la.key.clone(),
                    y_label: format!("{} ({bars})", label_of(qname)),
                    ticks: la
                        .positions
                        .iter()
                        .copied()
                        .zip(la.labels.iter().cloned())
                        .collect(),
                    series,
                    y_range: (*q == Quantity::Success).then_some((0.0, 1.0)),
                })?;
                let name = format!("{}_vs_{}.png", file_key(qname), file_key(&la.key));
                write_atomic(&plots_dir.join(&name), &png)?;
                files.push(plots_dir.join(&name));
                plot_links.push((format!("{} against `{}`", label_of(qname), la.key), name));
            }
            if lv.len() >= 2 {
                let (ax, ay) = match &c.report.heatmap {
                    Some([x, y]) => (
                        lv.iter().position(|l| &l.key == x).unwrap_or(0),
                        lv.iter().position(|l| &l.key == y).unwrap_or(1),
                    ),
                    None => (0, 1),
                };
                let (nx, ny) = (lv[ax].labels.len(), lv[ay].labels.len());
                let mut cells = vec![None; nx * ny];
                let mut text = vec![String::new(); nx * ny];
                for (key, members) in group_by(&lv, &[ax, ay], n) {
                    let g = merged.stats(&members);
                    if let Some((v, _, _)) = g.quantity(*q) {
                        cells[key[1] * nx + key[0]] = Some(v);
                        text[key[1] * nx + key[0]] = match q {
                            Quantity::Success => {
                                format!("{:.0}%\n{}/{}", 100.0 * v, g.successes, g.done)
                            }
                            Quantity::Metric(_) => format!(
                                "{}\nn={}",
                                short(v),
                                g.metrics[match q {
                                    Quantity::Metric(i) => *i,
                                    _ => 0,
                                }]
                                .0
                            ),
                        };
                    }
                }
                let png = plots::heatmap_png(&plots::HeatMap {
                    title: format!("{}: {}", c.name, label_of(qname)),
                    x_label: lv[ax].key.clone(),
                    x_levels: lv[ax].labels.clone(),
                    y_label: lv[ay].key.clone(),
                    y_levels: lv[ay].labels.clone(),
                    cells,
                    text,
                    z_label: label_of(qname),
                    z_range: (*q == Quantity::Success).then_some((0.0, 1.0)),
                })?;
                let name = format!("{}_heatmap.png", file_key(qname));
                write_atomic(&plots_dir.join(&name), &png)?;
                files.push(plots_dir.join(&name));
                plot_links.push((
                    format!(
                        "{} over `{}` × `{}`",
                        label_of(qname),
                        lv[ax].key,
                        lv[ay].key
                    ),
                    name,
                ));
            }
        }
    }

    // report.md
    let done = merged
        .status
        .iter()
        .filter(|s| matches!(s, Status::Done(_)))
        .count();
    let failed = merged
        .status
        .iter()
        .filter(|s| matches!(s, Status::Failed(_)))
        .count();
    let mut md = String::new();
    let _ = writeln!(md, "# Campaign `{}`\n", c.name);
    let _ = writeln!(
        md,
        "Base scenario `{}`, spec `{}`: {} runs ({} points, {}).",
        c.scenario, c.spec, n, c.points, c.seeds
    );
    if !c.set.is_empty() {
        let s: Vec<String> = c.set.iter().map(|[k, v]| format!("`{k} = {v}`")).collect();
        let _ = writeln!(md, "Every run: {}.", s.join(", "));
    }
    let _ = writeln!(
        md,
        "{done} completed, {failed} failed{}. A run succeeds when {}. Rates are successes over completed runs with the Wilson score 95 % interval; metrics are mean ± sample standard deviation over the runs where they are defined (n shown when fewer).\n",
        if missing.is_empty() { String::new() } else { format!(", {} missing (partial merge)", missing.len()) },
        c.report.success.iter().map(|s| format!("`{s}`")).collect::<Vec<_>>().join(" and ")
    );
    let metric_heads: Vec<String> = c.report.metrics[..tabulated]
        .iter()
        .map(|m| format!("`{m}`"))
        .collect();
    let stats_heads = |keys: &[String]| -> String {
        let mut h: Vec<String> = keys.iter().map(|k| format!("`{k}`")).collect();
        h.extend(["runs", "failed", "successes", "rate [95 % CI]"].map(String::from));
        h.extend(metric_heads.iter().cloned());
        let sep: Vec<String> = h.iter().map(|_| "---".to_owned()).collect();
        md_row(&h) + &md_row(&sep)
    };
    let trim = |g: GroupStats| -> GroupStats {
        let mut g = g;
        g.metrics.truncate(tabulated);
        g
    };
    let all: Vec<usize> = (0..n).collect();
    let _ = writeln!(md, "## All runs\n");
    md.push_str(&stats_heads(&[]));
    let mut cells = Vec::new();
    stat_cells(&trim(merged.stats(&all)), &mut cells);
    md.push_str(&md_row(&cells));
    md.push('\n');
    if !lv.is_empty() {
        let which: Vec<usize> = (0..lv.len()).collect();
        let groups = group_by(&lv, &which, n);
        let keys: Vec<String> = lv.iter().map(|l| l.key.clone()).collect();
        let _ = writeln!(md, "## By point\n");
        if groups.len() > MAX_TABLE_ROWS {
            let _ = writeln!(
                md,
                "{} groups: too many to list here (see results.csv and the tables below).\n",
                groups.len()
            );
        } else {
            md.push_str(&stats_heads(&keys));
            for (key, members) in &groups {
                let mut cells: Vec<String> = key
                    .iter()
                    .enumerate()
                    .map(|(a, &l)| lv[a].labels[l].clone())
                    .collect();
                stat_cells(&trim(merged.stats(members)), &mut cells);
                md.push_str(&md_row(&cells));
            }
            md.push('\n');
        }
        if lv.len() >= 2 {
            for (a, l) in lv.iter().enumerate() {
                let _ = writeln!(md, "## By `{}` (pooled over the other keys)\n", l.key);
                md.push_str(&stats_heads(std::slice::from_ref(&l.key)));
                for (key, members) in group_by(&lv, &[a], n) {
                    let mut cells = vec![l.labels[key[0]].clone()];
                    stat_cells(&trim(merged.stats(&members)), &mut cells);
                    md.push_str(&md_row(&cells));
                }
                md.push('\n');
            }
        }
    }
    let failures: Vec<(usize, &String)> = merged
        .status
        .iter()
        .enumerate()
        .filter_map(|(i, s)| match s {
            Status::Failed(e) => Some((i, e)),
            _ => None,
        })
        .collect();
    if !failures.is_empty() {
        let _ = writeln!(md, "## Failed runs\n");
        let mut h: Vec<String> = vec!["id".into()];
        h.extend(lv.iter().map(|l| format!("`{}`", l.key)));
        h.extend(["seed".into(), "error".into()]);
        md.push_str(&md_row(&h));
        md.push_str(&md_row(
            &h.iter().map(|_| "---".to_owned()).collect::<Vec<_>>(),
        ));
        for (i, e) in failures {
            let r = &c.runs[i];
            let mut cells = vec![format!("`{}`", r.id)];
            cells.extend(r.values.iter().zip(&c.axes).map(|(v, a)| a.show(v)));
            cells.push(r.seed.to_string());
            cells.push(e.replace('\n', " "));
            md.push_str(&md_row(&cells));
        }
        md.push('\n');
    }
    if !plot_links.is_empty() {
        let _ = writeln!(md, "## Plots\n");
        for (what, name) in &plot_links {
            let _ = writeln!(md, "![{what}](plots/{name})\n");
        }
    }
    let _ = writeln!(
        md,
        "Every run in `results.csv`; reproduce one with `sim run {} --set KEY=VALUE ... --set seed=SEED`.",
        c.scenario
    );

    let csv_path = dir.join("results.csv");
    write_atomic(&csv_path, csv.as_bytes())?;
    files.insert(0, csv_path);
    let md_path = dir.join("report.md");
    write_atomic(&md_path, md.as_bytes())?;
    files.push(md_path);
    Ok(MergeReport {
        runs: n,
        done,
        failed,
        missing: missing.len(),
        files,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_published_values() {
        // Newcombe (1998), Statistics in Medicine 17, Table I: 81/263 ->
        // 0.2553-0.3662; 15/148 -> 0.0624-0.1605; 0/20 -> 0-0.1611.
        let (lo, hi) = wilson95(81, 263).unwrap();
        assert!(
            (lo - 0.2553).abs() < 5e-4 && (hi - 0.3662).abs() < 5e-4,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson95(15, 148).unwrap();
        assert!(
            (lo - 0.0624).abs() < 5e-4 && (hi - 0.1605).abs() < 5e-4,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson95(0, 20).unwrap();
        assert!(lo == 0.0 && (hi - 0.1611).abs() < 5e-4, "{lo} {hi}");
        assert!(wilson95(0, 0).is_none());
    }

    #[test]
    fn mean_and_sample_std() {
        let (n, m, s) = mean_std(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0, f64::NAN]);
        assert_eq!(n, 8);
        assert_eq!(m, Some(5.0));
        assert!((s.unwrap() - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        assert_eq!(mean_std(&[1.0]), (1, Some(1.0), None));
        assert_eq!(mean_std(&[]), (0, None, None));
    }

    #[test]
    fn short_numbers() {
        assert_eq!(short(1.23456), "1.235");
        assert_eq!(short(85.3), "85.3");
        assert_eq!(short(0.5), "0.5");
        assert_eq!(short(12000.0), "12000");
        assert_eq!(short(0.0), "0");
        assert_eq!(short(-3.0), "-3");
    }
}
