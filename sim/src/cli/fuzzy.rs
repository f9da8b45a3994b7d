//! `sim fuzzy`: the fuzzy controller evaluated on rows of twelve inputs
//! from standard input, or exported as FuzzyLite (FLL).

use std::io::{BufRead, Write};
use std::process::ExitCode;

use super::ExportLang;
use anyhow::{bail, Context, Result};
use serde_json::json;

/// Parses one row of twelve comma-separated inputs.
fn parse_inputs(line: &str, where_: &str) -> Result<[Option<f64>; 12]> {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    if fields.len() != 12 {
        bail!(
            "{where_}: expected 12 comma-separated values, got {}",
            fields.len()
        );
    }
    let mut out = [None; 12];
    for (i, f) in fields.iter().enumerate() {
        let unsigned = f.strip_prefix(['-', '+']).unwrap_or(f);
        if f.is_empty() || unsigned.eq_ignore_ascii_case("nan") {
            continue;
        }
        let v: f64 = f
            .parse()
            .with_context(|| format!("{where_}: value {} ({f:?}) is not a number", i + 1))?;
        if !v.is_finite() {
            bail!("{where_}: value {} ({f:?}) is not finite", i + 1);
        }
        out[i] = Some(v);
    }
    Ok(out)
}

fn decision_json(d: &nav::Decision) -> serde_json::Value {
    json!({
        "output": d.yaw_rate_deg_s,
        "held": d.held,
        "fired": d.fired.iter().map(|f| json!({"rule": f.index, "text": f.text, "strength": f.strength})).collect::<Vec<_>>(),
    })
}

/// `inputs` and `export` are exclusive and one is given (clap checks it).
pub(super) fn cmd_fuzzy(inputs: Option<&str>, export: Option<ExportLang>) -> Result<ExitCode> {
    let c = nav::Controller::paper();
    match (inputs, export) {
        (_, Some(ExportLang::Fll)) => super::out(format_args!("{}", c.to_fll()))?,
        (None, None) => bail!("sim fuzzy: give --inputs v1,...,v12 (or -) or --export fll"),
        (Some("-"), None) => {
            let stdin = std::io::stdin();
            let mut out = std::io::stdout().lock();
            // Rows are successive frames: the controller's memory (its last
            // output, held on a row where no rule fires) carries over.
            let mut memory = nav::Memory::default();
            for (i, line) in stdin.lock().lines().enumerate() {
                let line = line.context("cannot read stdin")?;
                if line.trim().is_empty() {
                    continue;
                }
                let v = parse_inputs(&line, &format!("stdin line {}", i + 1))?;
                writeln!(out, "{}", decision_json(&c.evaluate_with(&v, &mut memory)))?;
            }
        }
        (Some(s), None) => {
            let v = parse_inputs(s, "--inputs")?;
            outln!("{}", decision_json(&c.evaluate(&v)))?;
        }
    }
    Ok(ExitCode::SUCCESS)
}
