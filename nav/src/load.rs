//! FLL text to a [`Controller`] and back: checks that the engine is the
//! controller's shape (12 inputs `s_r{0..2}_c{0..3}` sharing one partition of
//! mirror-symmetric terms; one output with a symmetric range and default 0;
//! one rule block), resolves rule names to indices, generates or links the
//! mirrors, and exports the expanded controller as FLL that fuzzylite loads.
//!
//! Errors name the FLL line where there is one. Does no IO.

use crate::controller::Output;
use crate::engine::{Expr, Term};
use crate::fll::{self, FllEngine, NameExpr};
use crate::grid::input_index;
use crate::mirror::{link_mirrors, term_mirror_map};
use crate::sets::check_partition;
use crate::{
    input_name, invalid, mirror_input_term_name, mirror_output_term_name, Controller, NavError,
    Rule, N_INPUTS, PAPER_FLL,
};

fn precedence_text(e: &Expr, ctl_in: &[Term], inside_and: bool, out: &mut String) {
    match e {
        Expr::Is { input, term } => {
            out.push_str(&input_name(*input));
            out.push_str(" is ");
            out.push_str(&ctl_in[*term].name);
        }
        Expr::And(a, b) => {
            precedence_text(a, ctl_in, true, out);
            out.push_str(" and ");
            precedence_text(b, ctl_in, true, out);
        }
        Expr::Or(a, b) => {
            if inside_and {
                out.push('(');
            }
            precedence_text(a, ctl_in, false, out);
            out.push_str(" or ");
            precedence_text(b, ctl_in, false, out);
            if inside_and {
                out.push(')');
            }
        }
    }
}

impl Controller {
    /// The paper's controller, from `rules/paper.fll` (7 rules + 7 mirrors).
    pub fn paper() -> Controller {
        match Controller::from_fll(PAPER_FLL) {
            Ok(c) => c,
            // The file is compiled in and tested; failing here is a bug.
            Err(e) => panic!("rules/paper.fll is invalid: {e}"),
        }
    }

    /// Loads a rule base whose rules are one side only and generates their
    /// mirrors (rule i + n mirrors rule i). A rule that equals its own mirror,
    /// or whose mirror is already in the file, is an error naming its line.
    pub fn from_fll(text: &str) -> Result<Controller, NavError> {
        Controller::load(text, true)
    }

    /// Loads an already expanded rule base (such as [`Controller::to_fll`]'s
    /// export) without generating mirrors; the rules must be closed under
    /// mirroring.
    pub fn from_fll_expanded(text: &str) -> Result<Controller, NavError> {
        Controller::load(text, false)
    }

    fn load(text: &str, generate_mirrors: bool) -> Result<Controller, NavError> {
        let eng: FllEngine = fll::parse(text)?;
        let inputs = check_inputs(&eng)?;
        let first = inputs[0];
        let input_term_mirror = term_mirror_map(&first.terms, "input", mirror_input_term_name)?;
        check_partition(&first.terms, first.range)?;
        let o = check_output(&eng)?;
        let output_term_mirror = term_mirror_map(&o.terms, "output", mirror_output_term_name)?;
        let block = check_rule_block(&eng)?;
        let in_terms = &first.terms;
        let text_of = |e: &Expr, ot: usize| rule_text(e, in_terms, &o.name, &o.terms[ot].name);
        let mut rules = Vec::with_capacity(2 * block.rules.len());
        let mut lines = Vec::with_capacity(block.rules.len());
        for r in &block.rules {
            if r.output != o.name {
                return Err(NavError::Parse {
                    line: r.line,
                    message: format!(
                        "expected output variable '{}', found '{}'",
                        o.name, r.output
                    ),
                });
            }
            let ot = o
                .terms
                .iter()
                .position(|t| t.name == r.term)
                .ok_or_else(|| NavError::Parse {
                    line: r.line,
                    message: format!("expected a term of '{}', found '{}'", o.name, r.term),
                })?;
            let antecedent = resolve(&r.antecedent, r.line, in_terms)?;
            rules.push(Rule {
                text: text_of(&antecedent, ot),
                antecedent,
                output_term: ot,
                intent: r.intent.clone(),
                mirror: usize::MAX,
                generated: false,
            });
            lines.push(r.line);
        }
        link_mirrors(
            &mut rules,
            &lines,
            generate_mirrors,
            &input_term_mirror,
            &output_term_mirror,
            text_of,
        )?;
        Ok(Controller {
            name: eng.name.clone(),
            description: eng.description.clone(),
            block_name: block.name.clone(),
            block_description: block.description.clone(),
            input_descriptions: inputs.iter().map(|v| v.description.clone()).collect(),
            input_range: first.range,
            input_lock_range: first.lock_range,
            input_terms: first.terms.clone(),
            input_term_mirror,
            output: Output {
                name: o.name.clone(),
                description: o.description.clone(),
                range: o.range,
                lock_range: o.lock_range,
                resolution: o.resolution,
                default: o.default,
                lock_previous: o.lock_previous,
                terms: o.terms.clone(),
            },
            output_term_mirror,
            rules,
        })
    }

    /// The whole controller (every rule, mirrors expanded) in FLL. fuzzylite
    /// loading it computes the same outputs; [`Controller::from_fll_expanded`]
    /// loads it back to an identical controller.
    pub fn to_fll(&self) -> String {
        use fll::{fmt_number as num, fmt_term};
        let mut s = String::new();
        s.push_str("# Generated by nav::Controller::to_fll: the whole controller, with the\n");
        s.push_str("# generated mirror rules written out. fuzzylite 8 loads it as it is;\n");
        s.push_str("# nav loads it with Controller::from_fll_expanded.\n");
        s.push_str(&format!("Engine: {}\n", self.name));
        if !self.description.is_empty() {
            s.push_str(&format!("  description: {}\n", self.description));
        }
        for i in 0..N_INPUTS {
            s.push_str(&format!("InputVariable: {}\n", input_name(i)));
            if !self.input_descriptions[i].is_empty() {
                s.push_str(&format!("  description: {}\n", self.input_descriptions[i]));
            }
            s.push_str("  enabled: true\n");
            s.push_str(&format!(
                "  range: {} {}\n",
                num(self.input_range.0),
                num(self.input_range.1)
            ));
            s.push_str(&format!("  lock-range: {}\n", self.input_lock_range));
            for t in &self.input_terms {
                s.push_str(&format!("  term: {}\n", fmt_term(t)));
            }
        }
        let o = &self.output;
        s.push_str(&format!("OutputVariable: {}\n", o.name));
        if !o.description.is_empty() {
            s.push_str(&format!("  description: {}\n", o.description));
        }
        s.push_str("  enabled: true\n");
        s.push_str(&format!("  range: {} {}\n", num(o.range.0), num(o.range.1)));
        s.push_str(&format!("  lock-range: {}\n", o.lock_range));
        s.push_str("  aggregation: Maximum\n");
        s.push_str(&format!("  defuzzifier: Centroid {}\n", o.resolution));
        s.push_str(&format!("  default: {}\n", num(o.default)));
        s.push_str(&format!("  lock-previous: {}\n", o.lock_previous));
        for t in &o.terms {
            s.push_str(&format!("  term: {}\n", fmt_term(t)));
        }
        s.push_str(&format!("RuleBlock: {}\n", self.block_name));
        if !self.block_description.is_empty() {
            s.push_str(&format!("  description: {}\n", self.block_description));
        }
        s.push_str("  enabled: true\n");
        s.push_str("  conjunction: Minimum\n");
        s.push_str("  disjunction: Maximum\n");
        s.push_str("  implication: Minimum\n");
        s.push_str("  activation: General\n");
        for (i, r) in self.rules.iter().enumerate() {
            let intent = if r.generated {
                r.intent.clone()
            } else {
                format!("{} (mirrored by rule {})", r.intent, r.mirror)
            };
            s.push_str(&format!("  # rule {i}: {}\n", intent.replace('#', "")));
            s.push_str(&format!("  rule: {}\n", r.text));
        }
        s
    }
}

/// The 12 inputs `s_r{r}_c{c}` in index order, checked to be enabled, each
/// defined once, sharing terms, range and lock-range, with a non-empty set
/// of terms and a range symmetric about 0.
fn check_inputs(eng: &FllEngine) -> Result<Vec<&fll::FllInput>, NavError> {
    // Inputs: exactly the 12 s_r{r}_c{c}, sharing terms, range, lock-range.
    if eng.inputs.len() != N_INPUTS {
        return Err(invalid(format!(
            "expected {N_INPUTS} input variables s_r{{0..2}}_c{{0..3}}, found {}",
            eng.inputs.len()
        )));
    }
    let mut slots: Vec<Option<&fll::FllInput>> = vec![None; N_INPUTS];
    for v in &eng.inputs {
        let i = input_index(&v.name).ok_or_else(|| NavError::Parse {
            line: v.line,
            message: format!(
                "expected an input named s_r{{0..2}}_c{{0..3}}, found '{}'",
                v.name
            ),
        })?;
        if slots[i].is_some() {
            return Err(NavError::Parse {
                line: v.line,
                message: format!("input '{}' defined twice", v.name),
            });
        }
        if !v.enabled {
            return Err(NavError::Parse {
                line: v.line,
                message: "expected 'enabled: true'".into(),
            });
        }
        slots[i] = Some(v);
    }
    let inputs: Vec<&fll::FllInput> = slots.into_iter().flatten().collect();
    let first = inputs[0];
    for v in &inputs[1..] {
        if v.terms != first.terms || v.range != first.range || v.lock_range != first.lock_range {
            return Err(NavError::Parse {
                line: v.line,
                message: format!(
                    "expected input '{}' to have the same range, lock-range and terms as '{}'",
                    v.name, first.name
                ),
            });
        }
    }
    if first.terms.is_empty() {
        return Err(invalid("the inputs have no terms"));
    }
    if first.range.0 != -first.range.1 {
        return Err(invalid("the input range must be symmetric about 0"));
    }
    Ok(inputs)
}

/// The one output: enabled, with a finite range symmetric about 0 and an
/// explicit default of 0.
fn check_output(eng: &FllEngine) -> Result<&fll::FllOutput, NavError> {
    // Output.
    if eng.outputs.len() != 1 {
        return Err(invalid(format!(
            "expected 1 output variable, found {}",
            eng.outputs.len()
        )));
    }
    let o = &eng.outputs[0];
    if !o.enabled {
        return Err(NavError::Parse {
            line: o.line,
            message: "expected 'enabled: true'".into(),
        });
    }
    if !(o.range.0.is_finite()
        && o.range.1.is_finite()
        && o.range.0 == -o.range.1
        && o.range.1 > 0.0)
    {
        return Err(NavError::Parse {
            line: o.line,
            message: "expected a finite output range symmetric about 0".into(),
        });
    }
    if !o.default.is_finite() {
        return Err(NavError::Parse {
            line: o.line,
            message: "expected an explicit finite 'default:' for when no rule fires".into(),
        });
    }
    if o.default != 0.0 {
        return Err(NavError::Parse {
            line: o.line,
            message: "expected 'default: 0' (a nonzero default breaks mirror symmetry)".into(),
        });
    }
    Ok(o)
}

/// The one rule block: enabled and not empty.
fn check_rule_block(eng: &FllEngine) -> Result<&fll::FllRuleBlock, NavError> {
    if eng.rule_blocks.len() != 1 {
        return Err(invalid(format!(
            "expected 1 rule block, found {}",
            eng.rule_blocks.len()
        )));
    }
    let block = &eng.rule_blocks[0];
    if !block.enabled {
        return Err(invalid("the rule block is disabled"));
    }
    if block.rules.is_empty() {
        return Err(invalid("the rule block has no rules"));
    }

    Ok(block)
}

/// A rule antecedent with input and term names resolved to indices.
fn resolve(e: &NameExpr, line: usize, in_terms: &[Term]) -> Result<Expr, NavError> {
    Ok(match e {
        NameExpr::Is { variable, term } => {
            let input = input_index(variable).ok_or_else(|| NavError::Parse {
                line,
                message: format!("expected an input variable, found '{variable}'"),
            })?;
            let term = in_terms
                .iter()
                .position(|t| &t.name == term)
                .ok_or_else(|| NavError::Parse {
                    line,
                    message: format!("expected a term of '{variable}', found '{term}'"),
                })?;
            Expr::Is { input, term }
        }
        NameExpr::And(a, b) => Expr::And(
            Box::new(resolve(a, line, in_terms)?),
            Box::new(resolve(b, line, in_terms)?),
        ),
        NameExpr::Or(a, b) => Expr::Or(
            Box::new(resolve(a, line, in_terms)?),
            Box::new(resolve(b, line, in_terms)?),
        ),
    })
}

/// A rule's canonical FLL text: `if <antecedent> then <output> is <term>`.
fn rule_text(e: &Expr, in_terms: &[Term], output: &str, term: &str) -> String {
    let mut s = String::from("if ");
    precedence_text(e, in_terms, false, &mut s);
    s.push_str(" then ");
    s.push_str(output);
    s.push_str(" is ");
    s.push_str(term);
    s
}
