//! Rows of `results.csv`: one per run, from its `summary.json` or its error.
//!
//! Columns: `id`, `point`, `sample` (with `[random]`), the swept keys, `seed`,
//! `outcome` (the summary's, or `error` / `missing`), `success` (1/0 under
//! the report's conditions, empty without a summary), `error` (the message
//! of a failed run), then the metrics: the [`CORE`] summary fields, and in
//! the merged file every other number, string or boolean of the summaries
//! (dotted paths such as `accuracy_by_estimator.bands.error_std_deg`),
//! sorted by name. Numbers are written in Rust's shortest round-trip form,
//! so equal results give equal bytes; fields with a comma, quote or line
//! break are quoted (RFC 4180). Undefined values (JSON null) are empty.

use std::fmt::Write as _;

use super::campaign::{Campaign, Run};
use super::spec::{self, Condition};

/// The summary fields every row carries, in this order.
pub const CORE: [&str; 14] = [
    "sim_time_s",
    "distance_m",
    "max_abs_roll_deg",
    "max_abs_pitch_deg",
    "time_on_level_frac",
    "frames",
    "accuracy.n",
    "accuracy.correlation",
    "accuracy.fit_slope",
    "accuracy.error_mean_deg",
    "accuracy.error_std_deg",
    "final_pose.x_m",
    "final_pose.y_m",
    "final_pose.heading_deg",
];

/// Summary fields that are not metrics: already columns, or the
/// parameters themselves.
const NOT_METRICS: [&str; 3] = ["seed", "outcome", "overrides"];

/// What a run left behind.
#[derive(Clone, Debug)]
pub enum Status {
    /// It completed: its summary.
    Done(serde_json::Value),
    /// It failed: the error message.
    Failed(String),
    /// Neither a summary nor an error (not run yet, or killed).
    Missing,
}

/// A CSV field, quoted when it holds a comma, quote or line break.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// A JSON scalar as CSV text (null and containers: empty).
pub fn scalar_text(v: Option<&serde_json::Value>) -> String {
    match v {
        Some(serde_json::Value::Number(n)) => {
            if let Some(i) = n.as_i64() {
                i.to_string()
            } else if let Some(u) = n.as_u64() {
                u.to_string()
            } else {
                n.as_f64().map(|x| format!("{x}")).unwrap_or_default()
            }
        }
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(serde_json::Value::Bool(b)) => b.to_string(),
        _ => String::new(),
    }
}

/// The scalar leaves of a summary, as dotted paths (sorted, since JSON
/// objects here are ordered maps).
pub fn scalar_paths(v: &serde_json::Value) -> Vec<String> {
    fn walk(prefix: &str, v: &serde_json::Value, out: &mut Vec<String>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, x) in m {
                    let p = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&p, x, out);
                }
            }
            serde_json::Value::Array(_) => {}
            _ => out.push(prefix.to_owned()),
        }
    }
    let mut out = Vec::new();
    walk("", v, &mut out);
    out
}

/// The metric columns of a merged table: [`CORE`], then every other scalar
/// path of the summaries, sorted.
pub fn metric_columns<'a>(
    summaries: impl IntoIterator<Item = &'a serde_json::Value>,
) -> Vec<String> {
    let mut extra = std::collections::BTreeSet::new();
    for s in summaries {
        for p in scalar_paths(s) {
            let top = p.split('.').next().unwrap_or_default();
            if !CORE.contains(&p.as_str()) && !NOT_METRICS.contains(&top) {
                extra.insert(p);
            }
        }
    }
    CORE.iter().map(|s| (*s).to_owned()).chain(extra).collect()
}

/// The header line (with newline).
pub fn header(c: &Campaign, metrics: &[String]) -> String {
    let mut cols: Vec<String> = vec!["id".into(), "point".into()];
    if c.runs.iter().any(|r| r.sample.is_some()) {
        cols.push("sample".into());
    }
    cols.extend(c.axes.iter().map(|a| a.key.clone()));
    cols.extend(["seed", "outcome", "success", "error"].map(String::from));
    cols.extend(metrics.iter().cloned());
    let mut s = cols
        .iter()
        .map(|c| csv_field(c))
        .collect::<Vec<_>>()
        .join(",");
    s.push('\n');
    s
}

/// Whether a completed run meets every condition.
pub fn success(summary: &serde_json::Value, conds: &[Condition]) -> bool {
    conds.iter().all(|c| c.holds(summary))
}

/// One row (with newline).
pub fn row(
    c: &Campaign,
    run: &Run,
    status: &Status,
    conds: &[Condition],
    metrics: &[String],
) -> String {
    let mut f: Vec<String> = vec![run.id.clone(), run.point.to_string()];
    if c.runs.iter().any(|r| r.sample.is_some()) {
        f.push(run.sample.map(|s| s.to_string()).unwrap_or_default());
    }
    f.extend(run.values.iter().zip(&c.axes).map(|(v, a)| a.show(v)));
    f.push(run.seed.to_string());
    match status {
        Status::Done(s) => {
            f.push(scalar_text(s.get("outcome")));
            f.push(if success(s, conds) { "1" } else { "0" }.into());
            f.push(String::new());
            f.extend(metrics.iter().map(|m| scalar_text(spec::lookup(s, m))));
        }
        Status::Failed(e) => {
            f.push("error".into());
            f.push(String::new());
            f.push(e.clone());
            f.extend(metrics.iter().map(|_| String::new()));
        }
        Status::Missing => {
            f.push("missing".into());
            f.push(String::new());
            f.push(String::new());
            f.extend(metrics.iter().map(|_| String::new()));
        }
    }
    let mut s = String::new();
    for (i, x) in f.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        let _ = write!(s, "{}", csv_field(x));
    }
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_quoted_and_numbers_round_trip() {
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(csv_field("plain"), "plain");
        let v =
            serde_json::json!({"a": 0.1, "b": 3, "c": null, "d": "s", "e": {"f": true, "g": [1]}});
        assert_eq!(scalar_text(v.get("a")), "0.1");
        assert_eq!(scalar_text(v.get("b")), "3");
        assert_eq!(scalar_text(v.get("c")), "");
        assert_eq!(scalar_paths(&v), ["a", "b", "c", "d", "e.f"]);
        let cols = metric_columns([&v]);
        assert_eq!(cols.len(), CORE.len() + 5);
        assert_eq!(&cols[CORE.len()..], ["a", "b", "c", "d", "e.f"]);
    }
}
