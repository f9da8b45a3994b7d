//! Campaign specs: a `SPEC.toml` file in, a validated [`Spec`] out.
//!
//! A spec names a base scenario (path relative to the spec file) and the
//! points to run: a `[grid]` of dotted scenario keys to lists of values
//! (every combination), and/or `[random]` draws (`uniform = [lo, hi]`,
//! `normal = [mean, std]`, `choice = [...]`) with `samples` and `seed`,
//! fixed `[set]` overrides for every run, and the master seeds
//! (`seeds = [first, last]` or `runs_per_point`). `[report]` says what
//! `sim sweep merge` counts as a success and which metrics it tabulates and
//! plots. Every key is documented in `docs/sweeps.md`.
//!
//! Values are TOML values, applied to the scenario exactly like
//! `--set KEY=VALUE`. Whether a key exists and a value has the right type is
//! not known here (only the scenario loader knows); the plan checks that
//! before anything runs. Every error names the spec file and the key.
//! This module only reads and checks: it runs nothing and writes nothing.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};

/// A parsed and validated campaign spec.
#[derive(Clone, Debug)]
pub struct Spec {
    /// The spec file.
    pub path: PathBuf,
    /// Campaign name (`name`, or the file stem).
    pub name: String,
    /// The base scenario file, resolved against the spec's folder.
    pub scenario: PathBuf,
    /// Overrides applied to every run, in file order.
    pub set: Vec<(String, toml::Value)>,
    /// Grid axes in file order; every combination is a point.
    pub grid: Vec<(String, Vec<toml::Value>)>,
    /// Labels of each grid key's values (`{ values = [...], labels = [...] }`),
    /// aligned with `grid`; None shows the values themselves.
    pub grid_labels: Vec<Option<Vec<String>>>,
    /// Random draws, if any.
    pub random: Option<RandomSpec>,
    /// Master seeds of the runs of each point.
    pub seeds: Seeds,
    /// What the merged report counts and shows.
    pub report: ReportSpec,
}

/// The `[random]` table: `samples` draws of every key, from stream `seed`.
#[derive(Clone, Debug)]
pub struct RandomSpec {
    /// Number of samples drawn.
    pub samples: usize,
    /// Seed of the draws (independent of the runs' master seeds).
    pub seed: u64,
    /// Keys and their distributions, in file order.
    pub draws: Vec<(String, Dist)>,
}

/// One random distribution.
#[derive(Clone, Debug, PartialEq)]
pub enum Dist {
    /// Uniform on `[lo, hi)`.
    Uniform {
        /// Lower bound.
        lo: f64,
        /// Upper bound (> lo).
        hi: f64,
    },
    /// Gaussian.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (> 0).
        std: f64,
    },
    /// One of the listed values, each equally likely.
    Choice(Vec<toml::Value>),
}

/// How the master seeds of a point's runs are chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Seeds {
    /// One run per point with the base scenario's seed.
    Base,
    /// Every point runs with each seed in `first..=last` (the same seeds for
    /// every point: differences between points are not seed noise).
    Range {
        /// First seed.
        first: u64,
        /// Last seed (inclusive).
        last: u64,
    },
    /// `R` runs per point, each with its own seed derived from the base
    /// seed and the point's parameters (independent noise per point).
    PerPoint(usize),
}

/// The `[report]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReportSpec {
    /// Conditions that must all hold for a run to count as a success, as
    /// written (`"outcome == completed"`, `"final_pose.y_m >= 25"`).
    pub success: Vec<String>,
    /// Summary fields (dotted, as in `results.csv`) whose mean and std are
    /// tabulated.
    pub metrics: Vec<String>,
    /// Quantities plotted: `"success"` (rate with its Wilson interval) or
    /// metrics.
    pub plot: Vec<String>,
    /// The two swept keys of the heat maps (default: the first two).
    pub heatmap: Option<[String; 2]>,
    /// Bins of a numeric random key in tables and plots.
    pub bins: usize,
}

/// The metrics tabulated when `[report] metrics` is not given.
pub const DEFAULT_METRICS: [&str; 5] = [
    "accuracy.error_std_deg",
    "accuracy.correlation",
    "max_abs_roll_deg",
    "time_on_level_frac",
    "distance_m",
];

impl Default for ReportSpec {
    fn default() -> Self {
        Self {
            success: vec!["outcome == completed".into()],
            metrics: DEFAULT_METRICS.iter().map(|s| (*s).to_owned()).collect(),
            plot: vec!["success".into(), DEFAULT_METRICS[0].into()],
            heatmap: None,
            bins: 5,
        }
    }
}

/// A comparison operator of a success condition.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    /// `==`
    Eq,
    /// `!=`
    Ne,
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
}

/// One success condition: `FIELD OP VALUE`.
#[derive(Clone, Debug, PartialEq)]
pub struct Condition {
    /// Dotted summary field, e.g. `final_pose.y_m`.
    pub field: String,
    /// Comparison.
    pub op: Op,
    /// Right-hand side: a TOML value, or the bare text as a string.
    pub value: toml::Value,
}

impl Condition {
    /// Parses `FIELD OP VALUE` (`OP` one of `== != < <= > >=`).
    pub fn parse(text: &str) -> Result<Condition> {
        const OPS: [(&str, Op); 6] = [
            ("==", Op::Eq),
            ("!=", Op::Ne),
            ("<=", Op::Le),
            (">=", Op::Ge),
            ("<", Op::Lt),
            (">", Op::Gt),
        ];
        let (pos, sym, op) = OPS
            .iter()
            .filter_map(|&(s, op)| text.find(s).map(|p| (p, s, op)))
            .min_by_key(|&(p, s, _)| (p, std::cmp::Reverse(s.len())))
            .ok_or_else(|| {
                anyhow!("{text:?}: expected FIELD OP VALUE with OP one of == != < <= > >=")
            })?;
        let field = text[..pos].trim();
        let rhs = text[pos + sym.len()..].trim();
        if !is_dotted_key(field) {
            bail!("{text:?}: `{field}` is not a dotted field name");
        }
        if rhs.is_empty() {
            bail!("{text:?}: missing value after `{sym}`");
        }
        if rhs.starts_with(['=', '<', '>', '!']) {
            bail!(
                "{text:?}: `{sym}{}` is not an operator (use one of == != < <= > >=)",
                &rhs[..1]
            );
        }
        let value = parse_value(rhs);
        if field == "outcome" {
            let names = crate::closed_loop::Outcome::ALL.map(|o| o.as_str());
            if !matches!(&value, toml::Value::String(v) if names.contains(&v.as_str())) {
                bail!("{text:?}: a run's `outcome` is one of {}", names.join(", "));
            }
        }
        if matches!(op, Op::Lt | Op::Le | Op::Gt | Op::Ge) && as_f64(&value).is_none() {
            bail!("{text:?}: `{sym}` needs a number on the right");
        }
        if as_f64(&value).is_some_and(|x| !x.is_finite()) {
            bail!("{text:?}: the value on the right must be a finite number, got `{rhs}`");
        }
        Ok(Condition {
            field: field.to_owned(),
            op,
            value,
        })
    }

    /// Whether the condition holds for a run's summary. A missing or null
    /// field makes it false.
    pub fn holds(&self, summary: &serde_json::Value) -> bool {
        let Some(v) = lookup(summary, &self.field) else {
            return false;
        };
        let ord = match (v, &self.value) {
            (serde_json::Value::Number(n), rhs) => match (n.as_f64(), as_f64(rhs)) {
                (Some(a), Some(b)) => a.partial_cmp(&b),
                _ => None,
            },
            (serde_json::Value::String(s), toml::Value::String(r)) => Some(s.as_str().cmp(r)),
            (serde_json::Value::Bool(b), toml::Value::Boolean(r)) => Some(b.cmp(r)),
            _ => None,
        };
        match (self.op, ord) {
            (_, None) => self.op == Op::Ne,
            (Op::Eq, Some(o)) => o.is_eq(),
            (Op::Ne, Some(o)) => o.is_ne(),
            (Op::Lt, Some(o)) => o.is_lt(),
            (Op::Le, Some(o)) => o.is_le(),
            (Op::Gt, Some(o)) => o.is_gt(),
            (Op::Ge, Some(o)) => o.is_ge(),
        }
    }
}

/// The value at a dotted path of a JSON object (`None` when absent or null).
pub fn lookup<'a>(v: &'a serde_json::Value, dotted: &str) -> Option<&'a serde_json::Value> {
    walk(v, dotted).filter(|x| !x.is_null())
}

/// The value at the dotted path, null included; `None` when a key is missing.
pub fn walk<'a>(v: &'a serde_json::Value, dotted: &str) -> Option<&'a serde_json::Value> {
    dotted.split('.').try_fold(v, |cur, seg| cur.get(seg))
}

/// Whether the dotted path exists in `v`, whatever its value (null too).
pub fn has_path(v: &serde_json::Value, dotted: &str) -> bool {
    walk(v, dotted).is_some()
}

/// A TOML number as `f64`.
pub fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        _ => None,
    }
}

/// Parses text as a TOML value, or takes it as a string when it is not one
/// (the rule of `--set`).
pub fn parse_value(text: &str) -> toml::Value {
    let t = text.trim();
    if !t.contains(['\n', '\r']) {
        if let Ok(mut table) = toml::from_str::<toml::Table>(&format!("v = {t}")) {
            if table.len() == 1 {
                if let Some(v) = table.remove("v") {
                    return v;
                }
            }
        }
    }
    toml::Value::String(t.to_owned())
}

/// A value as shown in tables and `results.csv`: strings bare, everything
/// else as TOML.
pub fn display_value(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Whether `key` is bare TOML keys joined by dots.
pub fn is_dotted_key(key: &str) -> bool {
    !key.is_empty()
        && key.split('.').all(|seg| {
            !seg.is_empty()
                && seg
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        })
}

/// Flattens nested tables into `(dotted key, leaf)` pairs, in file order.
/// `is_leaf` decides which tables are values rather than nesting.
fn flatten(
    prefix: &str,
    table: &toml::Table,
    is_leaf: &dyn Fn(&toml::Value) -> bool,
    out: &mut Vec<(String, toml::Value)>,
) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) if !is_leaf(v) => flatten(&key, t, is_leaf, out),
            other => out.push((key, other.clone())),
        }
    }
}

/// Integer in `min..=max` from a TOML value.
fn uint(file: &Path, key: &str, v: &toml::Value, min: u64, max: u64) -> Result<u64> {
    match v {
        toml::Value::Integer(i) if *i >= 0 && (min..=max).contains(&(*i as u64)) => Ok(*i as u64),
        toml::Value::Integer(i) => bail!(
            "{}: `{key}` must be an integer in {min}..={max}, got {i}",
            file.display()
        ),
        other => bail!(
            "{}: `{key}` must be an integer, got {} {other}",
            file.display(),
            other.type_str()
        ),
    }
}

/// A finite number from a TOML value.
fn number(file: &Path, key: &str, v: &toml::Value) -> Result<f64> {
    match as_f64(v) {
        Some(x) if x.is_finite() => Ok(x),
        Some(x) => bail!("{}: `{key}` must be finite, got {x}", file.display()),
        None => bail!(
            "{}: `{key}` must be a number, got {} {v}",
            file.display(),
            v.type_str()
        ),
    }
}

/// A list of strings (or one string) from a TOML value.
fn strings(file: &Path, key: &str, v: &toml::Value) -> Result<Vec<String>> {
    match v {
        toml::Value::String(s) => Ok(vec![s.clone()]),
        toml::Value::Array(a) => a
            .iter()
            .map(|x| match x {
                toml::Value::String(s) => Ok(s.clone()),
                other => bail!(
                    "{}: `{key}` must list strings, got {} {other}",
                    file.display(),
                    other.type_str()
                ),
            })
            .collect(),
        other => bail!(
            "{}: `{key}` must be a string or a list of strings, got {}",
            file.display(),
            other.type_str()
        ),
    }
}

/// Largest number of runs a campaign may plan.
pub const MAX_RUNS: usize = 10_000_000;

/// Keys of a spec file's top level.
const TOP_KEYS: [&str; 8] = [
    "name",
    "scenario",
    "seeds",
    "runs_per_point",
    "set",
    "grid",
    "random",
    "report",
];

/// Reads and validates a spec file.
pub fn load(path: &Path) -> Result<Spec> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    parse(path, &text)
}

/// Parses and validates spec text; `path` names the file in errors and
/// resolves the base scenario.
pub fn parse(path: &Path, text: &str) -> Result<Spec> {
    let f = path;
    let top: toml::Table = toml::from_str(text)
        .map_err(|e| anyhow!("{}: {}", f.display(), e.to_string().trim_end()))?;
    for k in top.keys() {
        if !TOP_KEYS.contains(&k.as_str()) {
            bail!(
                "{}: unknown key `{k}` (expected one of {})",
                f.display(),
                TOP_KEYS.join(", ")
            );
        }
    }
    let name = match top.get("name") {
        None => path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .filter(|s| s != "." && s != "..")
            .unwrap_or_else(|| "campaign".into()),
        Some(toml::Value::String(s))
            if !s.is_empty()
                && s != "."
                && s != ".."
                && s.chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.')) =>
        {
            s.clone()
        }
        Some(other) => bail!(
            "{}: `name` must be a non-empty string of letters, digits, `_`, `-`, `.`, and not `.` or `..` (it names the campaign's folder); got {other}",
            f.display()
        ),
    };
    let scenario = match top.get("scenario") {
        Some(toml::Value::String(s)) if !s.is_empty() => {
            path.parent().unwrap_or_else(|| Path::new(".")).join(s)
        }
        Some(other) => bail!(
            "{}: `scenario` must be the base scenario's path (a string), got {other}",
            f.display()
        ),
        None => bail!(
            "{}: `scenario` (the base scenario file, relative to the spec) is required",
            f.display()
        ),
    };
    if !scenario.is_file() {
        let what = if scenario.is_dir() {
            "is a directory, not a scenario file"
        } else {
            "does not exist"
        };
        bail!("{}: `scenario`: {} {what}", f.display(), scenario.display());
    }

    let table_of = |key: &str| -> Result<Option<&toml::Table>> {
        match top.get(key) {
            None => Ok(None),
            Some(toml::Value::Table(t)) => Ok(Some(t)),
            Some(other) => bail!(
                "{}: `{key}` must be a table ([{key}]), got {}",
                f.display(),
                other.type_str()
            ),
        }
    };

    let mut set = Vec::new();
    if let Some(t) = table_of("set")? {
        flatten("", t, &|_| false, &mut set);
    }

    let mut grid = Vec::new();
    let mut grid_labels = Vec::new();
    if let Some(t) = table_of("grid")? {
        let mut leaves = Vec::new();
        let labelled =
            |v: &toml::Value| matches!(v, toml::Value::Table(t) if t.contains_key("values"));
        flatten("", t, &labelled, &mut leaves);
        if leaves.is_empty() {
            bail!(
                "{}: `grid` is empty: list at least one key with its values, e.g. \"start.x_m\" = [60, 72]",
                f.display()
            );
        }
        for (k, v) in leaves {
            let (v, labels) = match v {
                toml::Value::Table(t) => {
                    for name in t.keys() {
                        if name != "values" && name != "labels" {
                            bail!(
                                "{}: unknown key `grid.{k}.{name}` (a labelled grid key has `values` and `labels`)",
                                f.display()
                            );
                        }
                    }
                    let labels = match t.get("labels") {
                        None => None,
                        Some(l) => Some(strings(f, &format!("grid.{k}.labels"), l)?),
                    };
                    (
                        t.get("values")
                            .cloned()
                            .unwrap_or(toml::Value::Boolean(false)),
                        labels,
                    )
                }
                other => (other, None),
            };
            let toml::Value::Array(vals) = v else {
                bail!(
                    "{}: `grid.{k}` must be a list of values, got {} {v}",
                    f.display(),
                    v.type_str()
                );
            };
            if vals.is_empty() {
                bail!(
                    "{}: `grid.{k}` is an empty list: the grid would have no points",
                    f.display()
                );
            }
            // `10` and `10.0` are one value of a number key.
            let same = |a: &toml::Value, b: &toml::Value| match (a, b) {
                (toml::Value::Integer(x), toml::Value::Integer(y)) => x == y,
                _ => match (as_f64(a), as_f64(b)) {
                    (Some(x), Some(y)) => x == y,
                    _ => a == b,
                },
            };
            for (i, a) in vals.iter().enumerate() {
                if vals[..i].iter().any(|b| same(a, b)) {
                    bail!("{}: `grid.{k}` lists {a} twice", f.display());
                }
            }
            if let Some(l) = &labels {
                if l.len() != vals.len() {
                    bail!(
                        "{}: `grid.{k}.labels` has {} labels for {} values",
                        f.display(),
                        l.len(),
                        vals.len()
                    );
                }
                for (i, a) in l.iter().enumerate() {
                    if l[..i].contains(a) || a.is_empty() {
                        bail!(
                            "{}: `grid.{k}.labels`: label {a:?} is empty or given twice",
                            f.display()
                        );
                    }
                }
            }
            grid.push((k, vals));
            grid_labels.push(labels);
        }
    }

    let random = match table_of("random")? {
        None => None,
        Some(t) => Some(parse_random(f, t)?),
    };

    // Keys: well formed, not `seed`, and no key set twice or nested in another.
    let mut keys: Vec<(&str, &str)> = Vec::new();
    keys.extend(set.iter().map(|(k, _)| ("set", k.as_str())));
    keys.extend(grid.iter().map(|(k, _)| ("grid", k.as_str())));
    if let Some(r) = &random {
        keys.extend(r.draws.iter().map(|(k, _)| ("random", k.as_str())));
    }
    for (i, &(table, k)) in keys.iter().enumerate() {
        if !is_dotted_key(k) {
            bail!(
                "{}: `{table}.{k}`: a key is bare TOML keys joined by dots (letters, digits, `_`, `-`)",
                f.display()
            );
        }
        if k == "seed" {
            bail!(
                "{}: `{table}.seed`: give the master seeds with `seeds = [first, last]` or `runs_per_point`",
                f.display()
            );
        }
        for &(t2, k2) in &keys[..i] {
            let nested = |a: &str, b: &str| {
                b.len() > a.len() && b.starts_with(a) && b.as_bytes()[a.len()] == b'.'
            };
            if k == k2 || nested(k, k2) || nested(k2, k) {
                bail!(
                    "{}: `{table}.{k}` and `{t2}.{k2}` set the same scenario key",
                    f.display()
                );
            }
        }
    }

    let seeds = match (top.get("seeds"), top.get("runs_per_point")) {
        (Some(_), Some(_)) => bail!(
            "{}: give either `seeds = [first, last]` or `runs_per_point`, not both",
            f.display()
        ),
        (None, None) => Seeds::Base,
        (Some(v), None) => {
            let toml::Value::Array(a) = v else {
                bail!(
                    "{}: `seeds` must be [first, last], got {} {v}",
                    f.display(),
                    v.type_str()
                );
            };
            if a.len() != 2 {
                bail!(
                    "{}: `seeds` must be [first, last] (two integers), got {} values",
                    f.display(),
                    a.len()
                );
            }
            let max = i64::MAX as u64;
            let first = uint(f, "seeds[0]", &a[0], 0, max)?;
            let last = uint(f, "seeds[1]", &a[1], 0, max)?;
            if last < first {
                bail!(
                    "{}: `seeds` = [{first}, {last}]: the last seed is below the first",
                    f.display()
                );
            }
            Seeds::Range { first, last }
        }
        (None, Some(v)) => {
            let r = uint(f, "runs_per_point", v, 1, MAX_RUNS as u64)?;
            Seeds::PerPoint(r as usize)
        }
    };

    let report = match table_of("report")? {
        None => ReportSpec::default(),
        Some(t) => parse_report(f, t, &grid, random.as_ref())?,
    };

    let spec = Spec {
        path: path.to_path_buf(),
        name,
        scenario,
        set,
        grid,
        grid_labels,
        random,
        seeds,
        report,
    };
    let n = spec.n_runs();
    if n > MAX_RUNS as u128 {
        bail!(
            "{}: the campaign would plan {n} runs, more than {MAX_RUNS}",
            f.display()
        );
    }
    Ok(spec)
}

impl Spec {
    /// The swept keys, grid first, then random, in file order.
    pub fn swept_keys(&self) -> Vec<String> {
        let mut k: Vec<String> = self.grid.iter().map(|(k, _)| k.clone()).collect();
        if let Some(r) = &self.random {
            k.extend(r.draws.iter().map(|(k, _)| k.clone()));
        }
        k
    }

    /// Runs per point.
    pub fn runs_per_point(&self) -> u128 {
        match self.seeds {
            Seeds::Base => 1,
            Seeds::Range { first, last } => u128::from(last - first) + 1,
            Seeds::PerPoint(r) => r as u128,
        }
    }

    /// Number of points (grid combinations × random samples).
    pub fn n_points(&self) -> u128 {
        let g: u128 = self.grid.iter().map(|(_, v)| v.len() as u128).product();
        g * self.random.as_ref().map_or(1, |r| r.samples as u128)
    }

    /// Number of runs the campaign plans.
    pub fn n_runs(&self) -> u128 {
        self.n_points() * self.runs_per_point()
    }

    /// The success conditions, parsed.
    pub fn conditions(&self) -> Vec<Condition> {
        parse_conditions(&self.report.success).unwrap_or_default()
    }
}

/// Parses success conditions (already checked when the spec was read).
pub fn parse_conditions(texts: &[String]) -> Result<Vec<Condition>> {
    texts.iter().map(|t| Condition::parse(t)).collect()
}

const RANDOM_KEYS: [&str; 3] = ["uniform", "normal", "choice"];

/// Whether a TOML value is a distribution table (`{ uniform = ... }`, ...).
fn is_dist(v: &toml::Value) -> bool {
    match v {
        toml::Value::Table(t) => {
            !t.is_empty() && t.keys().any(|k| RANDOM_KEYS.contains(&k.as_str()))
        }
        _ => false,
    }
}

fn parse_random(f: &Path, t: &toml::Table) -> Result<RandomSpec> {
    let samples = match t.get("samples") {
        None => bail!(
            "{}: `random.samples` (the number of random points) is required",
            f.display()
        ),
        Some(v) => uint(f, "random.samples", v, 1, MAX_RUNS as u64)? as usize,
    };
    let seed = match t.get("seed") {
        None => bail!(
            "{}: `random.seed` (the seed of the draws) is required",
            f.display()
        ),
        Some(v) => uint(f, "random.seed", v, 0, i64::MAX as u64)?,
    };
    let mut rest = t.clone();
    rest.remove("samples");
    rest.remove("seed");
    let mut leaves = Vec::new();
    flatten("", &rest, &is_dist, &mut leaves);
    if leaves.is_empty() {
        bail!(
            "{}: `random` draws nothing: add a key with a distribution, e.g. \"camera.pixel_noise_std\" = {{ uniform = [0, 8] }}",
            f.display()
        );
    }
    let mut draws = Vec::new();
    for (k, v) in leaves {
        let key = format!("random.{k}");
        let toml::Value::Table(d) = &v else {
            bail!(
                "{}: `{key}` must be a distribution: {{ uniform = [lo, hi] }}, {{ normal = [mean, std] }} or {{ choice = [...] }}; got {} {v}",
                f.display(),
                v.type_str()
            );
        };
        if d.len() != 1 {
            bail!(
                "{}: `{key}` must hold exactly one of uniform, normal, choice; got {}",
                f.display(),
                d.keys().cloned().collect::<Vec<_>>().join(", ")
            );
        }
        let (kind, args) = d.iter().next().expect("one entry");
        let pair = |what: &str| -> Result<[f64; 2]> {
            match args {
                toml::Value::Array(a) if a.len() == 2 => Ok([
                    number(f, &format!("{key}.{kind}[0]"), &a[0])?,
                    number(f, &format!("{key}.{kind}[1]"), &a[1])?,
                ]),
                other => bail!(
                    "{}: `{key}.{kind}` must be {what} (two numbers), got {other}",
                    f.display()
                ),
            }
        };
        let dist = match kind.as_str() {
            "uniform" => {
                let [lo, hi] = pair("[lo, hi]")?;
                if lo >= hi {
                    bail!(
                        "{}: `{key}.uniform` = [{lo}, {hi}]: need lo < hi",
                        f.display()
                    );
                }
                if !(hi - lo).is_finite() {
                    bail!(
                        "{}: `{key}.uniform` = [{}, {}]: the range hi - lo is too large for a number",
                        f.display(),
                        crate::scenario::Shown(lo),
                        crate::scenario::Shown(hi)
                    );
                }
                Dist::Uniform { lo, hi }
            }
            "normal" => {
                let [mean, std] = pair("[mean, std]")?;
                if std <= 0.0 {
                    bail!(
                        "{}: `{key}.normal` = [{mean}, {std}]: the standard deviation must be positive",
                        f.display()
                    );
                }
                // Draws stay within 16 standard deviations (the normal
                // sampler's tail ends near 9); beyond a number's range they
                // would be infinite.
                if !(mean.abs() + 16.0 * std).is_finite() {
                    bail!(
                        "{}: `{key}.normal` = [{}, {}]: draws would exceed the range of a number",
                        f.display(),
                        crate::scenario::Shown(mean),
                        crate::scenario::Shown(std)
                    );
                }
                Dist::Normal { mean, std }
            }
            "choice" => match args {
                toml::Value::Array(a) if !a.is_empty() => Dist::Choice(a.clone()),
                other => bail!(
                    "{}: `{key}.choice` must be a non-empty list of values, got {other}",
                    f.display()
                ),
            },
            other => bail!(
                "{}: `{key}`: unknown distribution `{other}` (expected uniform, normal or choice)",
                f.display()
            ),
        };
        draws.push((k, dist));
    }
    Ok(RandomSpec {
        samples,
        seed,
        draws,
    })
}

const REPORT_KEYS: [&str; 5] = ["success", "metrics", "plot", "heatmap", "bins"];

fn parse_report(
    f: &Path,
    t: &toml::Table,
    grid: &[(String, Vec<toml::Value>)],
    random: Option<&RandomSpec>,
) -> Result<ReportSpec> {
    for k in t.keys() {
        if !REPORT_KEYS.contains(&k.as_str()) {
            bail!(
                "{}: unknown key `report.{k}` (expected one of {})",
                f.display(),
                REPORT_KEYS.join(", ")
            );
        }
    }
    let mut r = ReportSpec::default();
    if let Some(v) = t.get("success") {
        r.success = strings(f, "report.success", v)?;
        if r.success.is_empty() {
            bail!(
                "{}: `report.success` must not be empty (leave it out for the default, `outcome == completed`)",
                f.display()
            );
        }
        for c in &r.success {
            Condition::parse(c).with_context(|| format!("{}: `report.success`", f.display()))?;
        }
    }
    if let Some(v) = t.get("metrics") {
        r.metrics = strings(f, "report.metrics", v)?;
        if r.metrics.is_empty() {
            bail!("{}: `report.metrics` must not be empty", f.display());
        }
    }
    r.plot = match t.get("plot") {
        Some(v) => strings(f, "report.plot", v)?,
        None => vec!["success".into(), r.metrics[0].clone()],
    };
    for m in r.metrics.iter().chain(&r.plot) {
        if !is_dotted_key(m) {
            bail!(
                "{}: `report`: `{m}` is not a dotted field name",
                f.display()
            );
        }
    }
    let swept: Vec<&str> = grid
        .iter()
        .map(|(k, _)| k.as_str())
        .chain(
            random
                .iter()
                .flat_map(|r| r.draws.iter().map(|(k, _)| k.as_str())),
        )
        .collect();
    if let Some(v) = t.get("heatmap") {
        let h = strings(f, "report.heatmap", v)?;
        if h.len() != 2 || h[0] == h[1] {
            bail!(
                "{}: `report.heatmap` must name two different swept keys",
                f.display()
            );
        }
        for k in &h {
            if !swept.contains(&k.as_str()) {
                bail!(
                    "{}: `report.heatmap`: `{k}` is not a key of [grid] or [random] (swept: {})",
                    f.display(),
                    swept.join(", ")
                );
            }
        }
        r.heatmap = Some([h[0].clone(), h[1].clone()]);
    }
    if let Some(v) = t.get("bins") {
        let b = uint(f, "report.bins", v, 1, 50)?;
        r.bins = b as usize;
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir() -> PathBuf {
        let d = std::env::temp_dir().join(format!("sim-sweep-spec-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("base.toml"), "# base\n").unwrap();
        d
    }

    fn spec(text: &str) -> Result<Spec> {
        parse(&dir().join("c.toml"), text)
    }

    fn err(text: &str) -> String {
        format!("{:#}", spec(text).unwrap_err())
    }

    const HEAD: &str = "scenario = \"base.toml\"\n";

    #[test]
    fn a_full_spec_parses_in_file_order() {
        let s = spec(&format!(
            "{HEAD}seeds = [3, 5]\n[set]\nduration_s = 4\n[grid]\n\"start.y_m\" = [2, 1]\nstart.x_m = [1.5, 2.5, 3.5]\n\"vision.estimator\" = [\"paper\", \"bands\"]\n[random]\nsamples = 4\nseed = 9\n\"camera.pixel_noise_std\" = {{ uniform = [0, 8] }}\nsensor.roll_bias_deg = {{ normal = [0, 0.5] }}\n[report]\nsuccess = [\"outcome == completed\", \"final_pose.y_m >= 25\"]\nmetrics = [\"distance_m\"]\nheatmap = [\"start.x_m\", \"vision.estimator\"]\n"
        ))
        .unwrap();
        assert_eq!(s.name, "c");
        let keys: Vec<&str> = s.grid.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["start.y_m", "start.x_m", "vision.estimator"]);
        assert_eq!(s.set, vec![("duration_s".into(), toml::Value::Integer(4))]);
        let r = s.random.as_ref().unwrap();
        assert_eq!(r.draws.len(), 2);
        assert_eq!(
            r.draws[1].1,
            Dist::Normal {
                mean: 0.0,
                std: 0.5
            }
        );
        assert_eq!(s.seeds, Seeds::Range { first: 3, last: 5 });
        assert_eq!(s.n_points(), 2 * 3 * 2 * 4);
        assert_eq!(s.n_runs(), 2 * 3 * 2 * 4 * 3);
        assert_eq!(s.report.plot, ["success", "distance_m"]);
        assert_eq!(s.conditions().len(), 2);
        let l = spec(&format!("{HEAD}[grid]\n\"drive.waypoints_m\" = {{ values = [[[1, 2]], [[3, 4]]], labels = [\"east\", \"north\"] }}\n")).unwrap();
        assert_eq!(l.grid[0].1.len(), 2);
        assert_eq!(
            l.grid_labels[0].as_deref(),
            Some(&["east".to_owned(), "north".to_owned()][..])
        );
        assert!(err(&format!(
            "{HEAD}[grid]\na = {{ values = [1, 2], labels = [\"x\"] }}\n"
        ))
        .contains("grid.a.labels"));
    }

    #[test]
    fn bad_specs_name_the_file_and_key() {
        for (text, must) in [
            ("seeds = [1, 2]\n", "scenario"),
            (&format!("{HEAD}name = \"..\"\n") as &str, "`name`"),
            (&format!("{HEAD}name = \".\"\n") as &str, "`name`"),
            ("scenario = \"nope.toml\"\n", "nope.toml"),
            (&format!("{HEAD}bogus = 1\n") as &str, "bogus"),
            (&format!("{HEAD}[grid]\n"), "grid"),
            (
                &format!("{HEAD}[grid]\n\"start.x_m\" = []\n"),
                "grid.start.x_m",
            ),
            (
                &format!("{HEAD}[grid]\n\"start.x_m\" = 3\n"),
                "grid.start.x_m",
            ),
            (&format!("{HEAD}[grid]\n\"start.x_m\" = [1, 1]\n"), "twice"),
            (&format!("{HEAD}[grid]\n\"start..x\" = [1]\n"), "start..x"),
            (&format!("{HEAD}[grid]\nseed = [1, 2]\n"), "grid.seed"),
            (
                &format!("{HEAD}[set]\nstart = {{ x_m = 1 }}\n[grid]\n\"start.x_m\" = [1]\n"),
                "grid.start.x_m",
            ),
            (
                &format!("{HEAD}[random]\nsamples = 3\nseed = 1\nx = {{ uniform = [2, 1] }}\n"),
                "random.x.uniform",
            ),
            (
                &format!("{HEAD}[random]\nsamples = 3\nseed = 1\nx = {{ uniform = [-1.7e308, 1.7e308] }}\n"),
                "too large",
            ),
            (
                &format!("{HEAD}[random]\nsamples = 3\nseed = 1\nx = {{ normal = [1e308, 1e308] }}\n"),
                "exceed the range",
            ),
            (
                &format!("{HEAD}[random]\nsamples = 0\nseed = 1\nx = {{ uniform = [0, 1] }}\n"),
                "1..=10000000",
            ),
            (
                &format!("{HEAD}[random]\nsamples = 3\nseed = 1\nx = {{ normal = [0, -1] }}\n"),
                "random.x.normal",
            ),
            (
                &format!("{HEAD}[random]\nsamples = 3\nseed = 1\nx = {{ gamma = [1, 2] }}\n"),
                "random.x",
            ),
            (
                &format!("{HEAD}[random]\nsamples = 3\nseed = 1\nx = {{ choice = [] }}\n"),
                "random.x.choice",
            ),
            (
                &format!("{HEAD}[random]\nsamples = 3\nseed = 1\nx = {{ uniform = [0, \"a\"] }}\n"),
                "random.x.uniform[1]",
            ),
            (
                &format!("{HEAD}[random]\nseed = 1\nx = {{ uniform = [0, 1] }}\n"),
                "random.samples",
            ),
            (
                &format!("{HEAD}[random]\nsamples = 2\nx = {{ uniform = [0, 1] }}\n"),
                "random.seed",
            ),
            (
                &format!("{HEAD}[random]\nsamples = 2\nseed = 1\n"),
                "random",
            ),
            (
                &format!("{HEAD}[random]\nsamples = 2\nseed = 1\nx = 3\n"),
                "random.x",
            ),
            (&format!("{HEAD}seeds = [5, 1]\n"), "seeds"),
            (
                &format!("{HEAD}seeds = [1, 2]\nruns_per_point = 3\n"),
                "runs_per_point",
            ),
            (&format!("{HEAD}runs_per_point = 0\n"), "runs_per_point"),
            (
                &format!("{HEAD}[report]\nsuccess = \"outcome ~ x\"\n"),
                "report.success",
            ),
            (
                &format!("{HEAD}[report]\nsuccess = \"distance_m > far\"\n"),
                "report.success",
            ),
            (
                &format!("{HEAD}[report]\nsuccess = [\"distance_m >= nan\"]\n"),
                "finite",
            ),
            (
                &format!("{HEAD}[report]\nsuccess = [\"distance_m < inf\"]\n"),
                "finite",
            ),
            (
                &format!("{HEAD}[report]\nsuccess = []\n"),
                "`report.success` must not be empty",
            ),
            (
                &format!("{HEAD}[grid]\n\"start.x_m\" = [10, 10.0]\n"),
                "twice",
            ),
            (&format!("{HEAD}[report]\nbogus = 1\n"), "report.bogus"),
            (
                &format!("{HEAD}[grid]\na = [1, 2]\n[report]\nheatmap = [\"a\", \"b\"]\n"),
                "report.heatmap",
            ),
            (&format!("{HEAD}[grid\n"), "line"),
        ] {
            let e = err(text);
            assert!(e.contains("c.toml") && e.contains(must), "{text:?}: {e}");
        }
    }

    #[test]
    fn conditions_compare_numbers_strings_and_missing_fields() {
        let s = serde_json::json!({"outcome": "completed", "final_pose": {"y_m": 26.5}, "accuracy": {"correlation": null}, "ok": true});
        let holds = |t: &str| Condition::parse(t).unwrap().holds(&s);
        assert!(holds("outcome == completed"));
        assert!(holds("outcome == \"completed\""));
        assert!(!holds("outcome != completed"));
        assert!(holds("final_pose.y_m >= 25"));
        assert!(holds("final_pose.y_m>26"));
        assert!(!holds("final_pose.y_m < 26.5"));
        assert!(holds("final_pose.y_m <= 26.5"));
        assert!(!holds("accuracy.correlation > 0"));
        assert!(!holds("missing.field == 1"));
        assert!(holds("ok == true"));
        assert!(holds("ok != 3"));
        // A null field exists (merge accepts it); a missing one does not.
        assert!(
            has_path(&s, "accuracy.correlation") && lookup(&s, "accuracy.correlation").is_none()
        );
        assert!(!has_path(&s, "accuracy.nope") && !has_path(&s, "missing.field"));
        // Typos are refused when the spec is read, not counted as failures.
        for bad in [
            "outcome == complted",
            "outcome === completed",
            "outcome != 3",
            "final_pose.y_m >= = 2",
            "final_pose.y_m => 2",
        ] {
            assert!(Condition::parse(bad).is_err(), "{bad} was accepted");
        }
    }

    #[test]
    fn values_parse_like_set() {
        assert_eq!(parse_value("3"), toml::Value::Integer(3));
        assert_eq!(parse_value("-2.5"), toml::Value::Float(-2.5));
        assert_eq!(parse_value("bands"), toml::Value::String("bands".into()));
        assert_eq!(parse_value("\"a b\""), toml::Value::String("a b".into()));
        assert_eq!(display_value(&toml::Value::String("x".into())), "x");
        assert_eq!(display_value(&toml::Value::Float(72.0)), "72.0");
    }
}
