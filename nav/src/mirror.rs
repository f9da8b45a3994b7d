//! The mirror convention of the rule base: a rule's mirror swaps columns
//! (`s_r{R}_c{C}` → `s_r{R}_c{3−C}`), flips slope signs (`Positive<X>` ↔
//! `Negative<X>`) and flips the turn (`<X>Left` ↔ `<X>Right`). Here are the
//! name maps, the check that the term sets really are mirror images, the
//! linking (or generation) of every rule's mirror, and the mirrored inputs.
//!
//! Does not parse FLL or evaluate anything.

use crate::engine::{Expr, Term};
use crate::{invalid, Controller, NavError, Rule, N_COLS, N_INPUTS};

/// Mirror of an input index: same row, column `3 - col`.
pub fn mirror_input(index: usize) -> usize {
    let (r, c) = (index / N_COLS, index % N_COLS);
    r * N_COLS + (N_COLS - 1 - c)
}

/// Mirror of an input term name: `Positive<X>` ↔ `Negative<X>`, others fixed.
pub fn mirror_input_term_name(name: &str) -> String {
    if let Some(x) = name.strip_prefix("Positive") {
        format!("Negative{x}")
    } else if let Some(x) = name.strip_prefix("Negative") {
        format!("Positive{x}")
    } else {
        name.to_string()
    }
}

/// Mirror of an output term name: `<X>Left` ↔ `<X>Right`, others fixed.
pub fn mirror_output_term_name(name: &str) -> String {
    if let Some(x) = name.strip_suffix("Left") {
        format!("{x}Right")
    } else if let Some(x) = name.strip_suffix("Right") {
        format!("{x}Left")
    } else {
        name.to_string()
    }
}

/// For each term, the index of its mirror (named by `rename`, shaped as the
/// exact x -> -x mirror), or an error naming the term.
pub(crate) fn term_mirror_map(
    terms: &[Term],
    what: &str,
    rename: fn(&str) -> String,
) -> Result<Vec<usize>, NavError> {
    let mut map = Vec::with_capacity(terms.len());
    for t in terms {
        let m = rename(&t.name);
        let j = terms
            .iter()
            .position(|u| u.name == m)
            .ok_or_else(|| invalid(format!("{what} term '{}' has no mirror term '{m}'", t.name)))?;
        if terms[j].shape != t.shape.mirrored() {
            return Err(invalid(format!(
                "{what} term '{m}' must be the exact mirror (x -> -x) of '{}'",
                t.name
            )));
        }
        map.push(j);
    }
    Ok(map)
}

/// Sets every rule's `mirror`. With `generate`, the first `rules.len()` rules
/// are the file's: their mirrors are appended (rule `i + n` mirrors `i`), and
/// a rule that is its own mirror or whose mirror is in the file is an error
/// on its line. Without, each rule's mirror must already be in `rules`.
/// `lines[i]` is rule `i`'s line in the file; `text` renders a rule.
pub(crate) fn link_mirrors(
    rules: &mut Vec<Rule>,
    lines: &[usize],
    generate: bool,
    input_term_mirror: &[usize],
    output_term_mirror: &[usize],
    text: impl Fn(&Expr, usize) -> String,
) -> Result<(), NavError> {
    let mirror_expr = |e: &Expr| e.map(&|i, t| (mirror_input(i), input_term_mirror[t]));
    let same = |a: &Rule, e: &Expr, ot: usize| {
        a.output_term == ot && a.antecedent.canonical() == e.canonical()
    };
    let n = rules.len();
    for i in 0..n {
        let me = mirror_expr(&rules[i].antecedent);
        let mo = output_term_mirror[rules[i].output_term];
        if generate {
            if let Some(j) = rules[..n].iter().position(|r| same(r, &me, mo)) {
                let message = if j == i {
                    "this rule is its own mirror; write rules for one side only".to_string()
                } else {
                    format!("the mirror of this rule is already in the file (line {}); write rules for one side only (an expanded export loads with from_fll_expanded)", lines[j])
                };
                return Err(NavError::Parse {
                    line: lines[i],
                    message,
                });
            }
            rules[i].mirror = n + i;
            let intent = format!("mirror of rule {i}: {}", rules[i].intent);
            rules.push(Rule {
                text: text(&me, mo),
                antecedent: me,
                output_term: mo,
                intent,
                mirror: i,
                generated: true,
            });
        } else {
            rules[i].mirror =
                rules
                    .iter()
                    .position(|r| same(r, &me, mo))
                    .ok_or_else(|| NavError::Parse {
                        line: lines[i],
                        message: "expected the mirror of this rule in the expanded rule base"
                            .into(),
                    })?;
        }
    }
    Ok(())
}

impl Controller {
    /// The inputs mirrored: column `c` ← column `3 - c`, values negated.
    pub fn mirror_inputs(inputs: &[Option<f64>; N_INPUTS]) -> [Option<f64>; N_INPUTS] {
        let mut m = [None; N_INPUTS];
        for (i, v) in inputs.iter().enumerate() {
            m[mirror_input(i)] = v.map(|x| -x);
        }
        m
    }
}
