//! Parser and writer for the subset of the FuzzyLite Language (FLL) that the
//! controller needs.
//!
//! Input: FLL text. Output: an [`FllEngine`] syntax tree with line numbers
//! (names not yet resolved; [`crate::Controller`] resolves and validates them).
//!
//! Supported, as fuzzylite 8 reads it (`fuzzylite.importer.FllImporter`):
//! blocks `Engine:`, `InputVariable:`, `OutputVariable:`, `RuleBlock:` with
//! indented `key: value` lines; `#` starts a comment to the end of the line.
//! Keys: `description`, `enabled`, `range`, `lock-range`, `term` (Triangle,
//! Trapezoid, Rectangle, optional trailing height 1.0), `aggregation`
//! (Maximum), `defuzzifier` (`Centroid [RESOLUTION]`, default 1000, at most [`MAX_RESOLUTION`]), `default`,
//! `lock-previous` (true or false), `conjunction` (Minimum), `disjunction` (Maximum),
//! `implication` (Minimum), `activation` (General), `rule`. Rules:
//! `if A then OUT is TERM`, where `A` is built from `VAR is TERM`, `and`,
//! `or` and parentheses (`and` binds tighter than `or`, as in fuzzylite).
//!
//! The comment lines directly above a `rule:` line are kept as that rule's
//! intent. Not supported (a parse error names the line): hedges, `with`
//! weights, several consequents, other term kinds, norms or defuzzifiers.

use crate::engine::{Shape, Term};
use crate::NavError;

/// The largest centroid resolution accepted: an evaluation samples the
/// output range this many times (1000 by default, about 10 µs per
/// evaluation; at this limit about 1 ms), so a larger one would let a rule
/// file stall the controller.
pub const MAX_RESOLUTION: usize = 100_000;

/// A parsed FLL document.
#[derive(Debug, Clone, PartialEq)]
pub struct FllEngine {
    /// `Engine:` name.
    pub name: String,
    /// Engine description.
    pub description: String,
    /// Input variables, in file order.
    pub inputs: Vec<FllInput>,
    /// Output variables, in file order.
    pub outputs: Vec<FllOutput>,
    /// Rule blocks, in file order.
    pub rule_blocks: Vec<FllRuleBlock>,
}

/// An `InputVariable:` block.
#[derive(Debug, Clone, PartialEq)]
pub struct FllInput {
    /// Variable name.
    pub name: String,
    /// Line of the block header (1-based).
    pub line: usize,
    /// `description:`.
    pub description: String,
    /// `enabled:` (default true).
    pub enabled: bool,
    /// `range:` (default -inf..inf).
    pub range: (f64, f64),
    /// `lock-range:` (default false): clip the input to the range.
    pub lock_range: bool,
    /// `term:` lines.
    pub terms: Vec<Term>,
}

/// An `OutputVariable:` block.
#[derive(Debug, Clone, PartialEq)]
pub struct FllOutput {
    /// Variable name.
    pub name: String,
    /// Line of the block header (1-based).
    pub line: usize,
    /// `description:`.
    pub description: String,
    /// `enabled:` (default true).
    pub enabled: bool,
    /// `range:`.
    pub range: (f64, f64),
    /// `lock-range:`: clip the output to the range.
    pub lock_range: bool,
    /// Centroid resolution (`defuzzifier: Centroid N`, default 1000, at
    /// most [`MAX_RESOLUTION`]).
    pub resolution: usize,
    /// `default:` value when no rule fires (default NaN, as fuzzylite).
    pub default: f64,
    /// `lock-previous:` (default false): when no rule fires, the output keeps
    /// its previous value (before falling back to `default`), as fuzzylite.
    pub lock_previous: bool,
    /// `term:` lines.
    pub terms: Vec<Term>,
}

/// A `RuleBlock:`.
#[derive(Debug, Clone, PartialEq)]
pub struct FllRuleBlock {
    /// Block name (may be empty).
    pub name: String,
    /// `description:`.
    pub description: String,
    /// `enabled:`.
    pub enabled: bool,
    /// Rules in file order.
    pub rules: Vec<FllRule>,
}

/// One `rule:` line.
#[derive(Debug, Clone, PartialEq)]
pub struct FllRule {
    /// Line number (1-based).
    pub line: usize,
    /// Comment lines directly above the rule, joined with spaces.
    pub intent: String,
    /// The antecedent.
    pub antecedent: NameExpr,
    /// Output variable of the consequent.
    pub output: String,
    /// Output term of the consequent.
    pub term: String,
}

/// Antecedent with names not yet resolved.
#[derive(Debug, Clone, PartialEq)]
pub enum NameExpr {
    /// `variable is term`.
    Is {
        /// Variable name.
        variable: String,
        /// Term name.
        term: String,
    },
    /// `a and b`.
    And(Box<NameExpr>, Box<NameExpr>),
    /// `a or b`.
    Or(Box<NameExpr>, Box<NameExpr>),
}

fn err(line: usize, message: impl Into<String>) -> NavError {
    NavError::Parse {
        line,
        message: message.into(),
    }
}

fn parse_number(line: usize, what: &str, s: &str) -> Result<f64, NavError> {
    match s {
        "inf" | "+inf" => Ok(f64::INFINITY),
        "-inf" => Ok(f64::NEG_INFINITY),
        "nan" => Ok(f64::NAN),
        _ => s
            .parse::<f64>()
            .map_err(|_| err(line, format!("expected a number for {what}, found '{s}'"))),
    }
}

fn parse_bool(line: usize, key: &str, s: &str) -> Result<bool, NavError> {
    match s {
        "true" => Ok(true),
        "false" => Ok(false),
        _ => Err(err(
            line,
            format!("expected 'true' or 'false' for '{key}', found '{s}'"),
        )),
    }
}

fn parse_range(line: usize, s: &str) -> Result<(f64, f64), NavError> {
    let v: Vec<&str> = s.split_whitespace().collect();
    if v.len() != 2 {
        return Err(err(line, format!("expected 'range: MIN MAX', found '{s}'")));
    }
    let lo = parse_number(line, "range minimum", v[0])?;
    let hi = parse_number(line, "range maximum", v[1])?;
    if lo.is_nan() || hi.is_nan() || lo > hi {
        return Err(err(
            line,
            format!("expected MIN <= MAX in range, found '{s}'"),
        ));
    }
    Ok((lo, hi))
}

fn expect_word(line: usize, key: &str, s: &str, allowed: &[&str]) -> Result<(), NavError> {
    if allowed.contains(&s) {
        Ok(())
    } else {
        Err(err(
            line,
            format!("expected {} for '{key}', found '{s}'", allowed.join(" or ")),
        ))
    }
}

fn parse_term(line: usize, s: &str) -> Result<Term, NavError> {
    let v: Vec<&str> = s.split_whitespace().collect();
    if v.len() < 2 {
        return Err(err(
            line,
            format!("expected 'term: NAME KIND PARAMETERS...', found '{s}'"),
        ));
    }
    let name = v[0].to_string();
    check_identifier(line, "term name", &name)?;
    let kind = v[1];
    let n = match kind {
        "Triangle" => 3,
        "Trapezoid" => 4,
        "Rectangle" => 2,
        _ => {
            return Err(err(
                line,
                format!("expected term kind Triangle, Trapezoid or Rectangle, found '{kind}'"),
            ))
        }
    };
    let params: Vec<f64> = v[2..]
        .iter()
        .map(|p| parse_number(line, "a term parameter", p))
        .collect::<Result<_, _>>()?;
    if params.len() != n && params.len() != n + 1 {
        return Err(err(
            line,
            format!(
                "expected {n} parameters for {kind} (plus optional height), found {}",
                params.len()
            ),
        ));
    }
    if params.len() == n + 1 && params[n] != 1.0 {
        return Err(err(
            line,
            format!("expected term height 1.0, found {}", params[n]),
        ));
    }
    let p = &params[..n];
    if p.iter().any(|x| x.is_nan()) || p.windows(2).any(|w| w[0] > w[1]) {
        return Err(err(
            line,
            format!("expected non-decreasing {kind} parameters, found {p:?}"),
        ));
    }
    let shape = match kind {
        "Triangle" => Shape::Triangle {
            a: p[0],
            b: p[1],
            c: p[2],
        },
        "Trapezoid" => Shape::Trapezoid {
            a: p[0],
            b: p[1],
            c: p[2],
            d: p[3],
        },
        _ => Shape::Rectangle {
            start: p[0],
            end: p[1],
        },
    };
    Ok(Term { name, shape })
}

fn check_identifier(line: usize, what: &str, s: &str) -> Result<(), NavError> {
    let ok = !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !["if", "then", "is", "and", "or", "with", "not"].contains(&s);
    if ok {
        Ok(())
    } else {
        Err(err(
            line,
            format!("expected an identifier ([A-Za-z0-9_]) for {what}, found '{s}'"),
        ))
    }
}

struct Tokens<'a> {
    line: usize,
    toks: Vec<&'a str>,
    pos: usize,
}

impl<'a> Tokens<'a> {
    fn peek(&self) -> Option<&'a str> {
        self.toks.get(self.pos).copied()
    }
    fn next(&mut self, expected: &str) -> Result<&'a str, NavError> {
        let t = self.peek().ok_or_else(|| {
            err(
                self.line,
                format!("expected {expected}, found the end of the rule"),
            )
        })?;
        self.pos += 1;
        Ok(t)
    }
    fn keyword(&mut self, kw: &str) -> Result<(), NavError> {
        let t = self.next(&format!("'{kw}'"))?;
        if t == kw {
            Ok(())
        } else {
            Err(err(self.line, format!("expected '{kw}', found '{t}'")))
        }
    }
    fn ident(&mut self, what: &str) -> Result<String, NavError> {
        let t = self.next(what)?;
        if t == "not"
            || t == "very"
            || t == "somewhat"
            || t == "seldom"
            || t == "any"
            || t == "extremely"
        {
            return Err(err(
                self.line,
                format!("expected {what}, found hedge '{t}' (hedges are not supported)"),
            ));
        }
        check_identifier(self.line, what, t)?;
        Ok(t.to_string())
    }
    fn or_expr(&mut self) -> Result<NameExpr, NavError> {
        let mut e = self.and_expr()?;
        while self.peek() == Some("or") {
            self.pos += 1;
            let r = self.and_expr()?;
            e = NameExpr::Or(Box::new(e), Box::new(r));
        }
        Ok(e)
    }
    fn and_expr(&mut self) -> Result<NameExpr, NavError> {
        let mut e = self.atom()?;
        while self.peek() == Some("and") {
            self.pos += 1;
            let r = self.atom()?;
            e = NameExpr::And(Box::new(e), Box::new(r));
        }
        Ok(e)
    }
    fn atom(&mut self) -> Result<NameExpr, NavError> {
        if self.peek() == Some("(") {
            self.pos += 1;
            let e = self.or_expr()?;
            self.keyword(")")?;
            return Ok(e);
        }
        let variable = self.ident("an input variable or '('")?;
        self.keyword("is")?;
        let term = self.ident("a term name")?;
        Ok(NameExpr::Is { variable, term })
    }
}

/// Parses the text of one rule (`if ... then OUT is TERM`).
pub fn parse_rule(line: usize, text: &str, intent: String) -> Result<FllRule, NavError> {
    let spaced = text.replace('(', " ( ").replace(')', " ) ");
    let mut t = Tokens {
        line,
        toks: spaced.split_whitespace().collect(),
        pos: 0,
    };
    t.keyword("if")?;
    let antecedent = t.or_expr()?;
    t.keyword("then")?;
    let output = t.ident("an output variable")?;
    t.keyword("is")?;
    let term = t.ident("an output term name")?;
    if let Some(extra) = t.peek() {
        return Err(err(
            line,
            format!("expected the end of the rule after the consequent, found '{extra}' ('with' weights and several consequents are not supported)"),
        ));
    }
    Ok(FllRule {
        line,
        intent,
        antecedent,
        output,
        term,
    })
}

enum Block {
    None,
    Engine,
    Input(FllInput),
    Output(FllOutput),
    Rules(FllRuleBlock),
}

/// Parses FLL text.
pub fn parse(text: &str) -> Result<FllEngine, NavError> {
    let mut eng = FllEngine {
        name: String::new(),
        description: String::new(),
        inputs: Vec::new(),
        outputs: Vec::new(),
        rule_blocks: Vec::new(),
    };
    let mut block = Block::None;
    let mut comments: Vec<String> = Vec::new();
    let mut seen_engine = false;

    fn close(eng: &mut FllEngine, block: Block) {
        match block {
            Block::Input(v) => eng.inputs.push(v),
            Block::Output(v) => eng.outputs.push(v),
            Block::Rules(v) => eng.rule_blocks.push(v),
            Block::None | Block::Engine => {}
        }
    }

    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let (code, comment) = match raw.find('#') {
            Some(k) => (&raw[..k], Some(raw[k + 1..].trim())),
            None => (raw, None),
        };
        let code = code.trim();
        if code.is_empty() {
            match comment {
                Some(c) if !c.is_empty() => comments.push(c.to_string()),
                Some(_) => {}
                None => comments.clear(), // a blank line ends a comment paragraph
            }
            continue;
        }
        let Some((key, value)) = code.split_once(':') else {
            return Err(err(line, format!("expected 'key: value', found '{code}'")));
        };
        let key = key.trim();
        let value = value.trim();
        let header = match key {
            "Engine" => {
                if seen_engine {
                    return Err(err(line, "expected a single 'Engine:' block"));
                }
                seen_engine = true;
                eng.name = value.to_string();
                Some(Block::Engine)
            }
            "InputVariable" | "OutputVariable" => {
                check_identifier(line, "a variable name", value)?;
                if key == "InputVariable" {
                    Some(Block::Input(FllInput {
                        name: value.to_string(),
                        line,
                        description: String::new(),
                        enabled: true,
                        range: (f64::NEG_INFINITY, f64::INFINITY),
                        lock_range: false,
                        terms: Vec::new(),
                    }))
                } else {
                    Some(Block::Output(FllOutput {
                        name: value.to_string(),
                        line,
                        description: String::new(),
                        enabled: true,
                        range: (f64::NEG_INFINITY, f64::INFINITY),
                        lock_range: false,
                        resolution: 1000,
                        default: f64::NAN,
                        lock_previous: false,
                        terms: Vec::new(),
                    }))
                }
            }
            "RuleBlock" => Some(Block::Rules(FllRuleBlock {
                name: value.to_string(),
                description: String::new(),
                enabled: true,
                rules: Vec::new(),
            })),
            _ => None,
        };
        if let Some(h) = header {
            if !seen_engine {
                return Err(err(line, format!("expected 'Engine:' before '{key}:'")));
            }
            let old = std::mem::replace(&mut block, h);
            close(&mut eng, old);
            comments.clear();
            continue;
        }
        match &mut block {
            Block::None => {
                return Err(err(line, format!("expected 'Engine:' first, found '{key}:'")));
            }
            Block::Engine => match key {
                "description" => eng.description = value.to_string(),
                _ => return Err(err(line, format!("expected 'description' in Engine, found '{key}'"))),
            },
            Block::Input(v) => match key {
                "description" => v.description = value.to_string(),
                "enabled" => v.enabled = parse_bool(line, key, value)?,
                "range" => v.range = parse_range(line, value)?,
                "lock-range" => v.lock_range = parse_bool(line, key, value)?,
                "term" => v.terms.push(parse_term(line, value)?),
                _ => {
                    return Err(err(
                        line,
                        format!("expected description, enabled, range, lock-range or term in InputVariable, found '{key}'"),
                    ))
                }
            },
            Block::Output(v) => match key {
                "description" => v.description = value.to_string(),
                "enabled" => v.enabled = parse_bool(line, key, value)?,
                "range" => v.range = parse_range(line, value)?,
                "lock-range" => v.lock_range = parse_bool(line, key, value)?,
                "term" => v.terms.push(parse_term(line, value)?),
                "aggregation" => expect_word(line, key, value, &["Maximum"])?,
                "lock-previous" => v.lock_previous = parse_bool(line, key, value)?,
                "default" => v.default = parse_number(line, "default", value)?,
                "defuzzifier" => {
                    let w: Vec<&str> = value.split_whitespace().collect();
                    match w.as_slice() {
                        ["Centroid"] => v.resolution = 1000,
                        ["Centroid", n] => {
                            v.resolution = n.parse::<usize>().ok().filter(|r| *r > 0).ok_or_else(|| {
                                err(line, format!("expected a positive integer resolution, found '{n}'"))
                            })?;
                            if v.resolution > MAX_RESOLUTION {
                                return Err(err(
                                    line,
                                    format!(
                                        "centroid resolution {} exceeds the limit {MAX_RESOLUTION} (each evaluation samples the output that many times)",
                                        v.resolution
                                    ),
                                ));
                            }
                        }
                        _ => {
                            return Err(err(
                                line,
                                format!("expected 'defuzzifier: Centroid [RESOLUTION]', found '{value}'"),
                            ))
                        }
                    }
                }
                _ => {
                    return Err(err(
                        line,
                        format!("expected description, enabled, range, lock-range, aggregation, defuzzifier, default, lock-previous or term in OutputVariable, found '{key}'"),
                    ))
                }
            },
            Block::Rules(b) => match key {
                "description" => b.description = value.to_string(),
                "enabled" => b.enabled = parse_bool(line, key, value)?,
                "conjunction" => expect_word(line, key, value, &["Minimum", "none"])?,
                "disjunction" => expect_word(line, key, value, &["Maximum", "none"])?,
                "implication" => expect_word(line, key, value, &["Minimum"])?,
                "activation" => expect_word(line, key, value, &["General", "none"])?,
                "rule" => {
                    let intent = comments.join(" ");
                    b.rules.push(parse_rule(line, value, intent)?);
                }
                _ => {
                    return Err(err(
                        line,
                        format!("expected description, enabled, conjunction, disjunction, implication, activation or rule in RuleBlock, found '{key}'"),
                    ))
                }
            },
        }
        comments.clear();
    }
    close(&mut eng, block);
    if !seen_engine {
        return Err(err(
            text.lines().count().max(1),
            "expected an 'Engine:' block",
        ));
    }
    Ok(eng)
}

/// Formats a number the way FLL (and Python's `float()`) reads it back
/// exactly: shortest round-trip decimal, `inf`, `-inf`, `nan`.
pub fn fmt_number(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x == f64::INFINITY {
        "inf".into()
    } else if x == f64::NEG_INFINITY {
        "-inf".into()
    } else {
        format!("{x:?}")
    }
}

/// One `term:` line body (`NAME KIND p1 p2 ...`).
pub fn fmt_term(t: &Term) -> String {
    let params: Vec<String> = t.shape.parameters().into_iter().map(fmt_number).collect();
    format!("{} {} {}", t.name, t.shape.kind(), params.join(" "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn and_binds_tighter_than_or() {
        let r = parse_rule(
            3,
            "if a is X or b is Y and c is Z then o is T",
            String::new(),
        )
        .expect("parses");
        match r.antecedent {
            NameExpr::Or(_, rhs) => assert!(matches!(*rhs, NameExpr::And(_, _))),
            other => panic!("unexpected tree {other:?}"),
        }
    }

    #[test]
    fn parentheses_group() {
        let r = parse_rule(
            1,
            "if (a is X or b is Y) and c is Z then o is T",
            String::new(),
        )
        .expect("parses");
        assert!(matches!(r.antecedent, NameExpr::And(_, _)));
    }

    #[test]
    fn errors_name_the_line_and_expectation() {
        let text = "Engine: e\nInputVariable: a\n  range: 0 1\n  term: X Gaussian 0 1\n";
        match parse(text) {
            Err(NavError::Parse { line, message }) => {
                assert_eq!(line, 4);
                assert!(message.contains("Triangle"), "{message}");
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
        let text = "Engine: e\nRuleBlock: r\n  rule: if a is X then\n";
        match parse(text) {
            Err(NavError::Parse { line, message }) => {
                assert_eq!(line, 3);
                assert!(message.contains("output variable"), "{message}");
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
        let text = "Engine: e\nRuleBlock: r\n  rule: if (a is X then o is T\n";
        assert!(matches!(parse(text), Err(NavError::Parse { line: 3, .. })));
        let text = "Engine: e\nRuleBlock: r\n  rule: if a is very X then o is T\n";
        assert!(matches!(parse(text), Err(NavError::Parse { line: 3, .. })));
        let text = "Engine: e\nOutputVariable: o\n  defuzzifier: Bisector 100\n";
        assert!(matches!(parse(text), Err(NavError::Parse { line: 3, .. })));
        let text = "InputVariable: a\n";
        assert!(matches!(parse(text), Err(NavError::Parse { line: 1, .. })));
    }

    #[test]
    fn comments_above_a_rule_become_its_intent() {
        let text = "Engine: e\nRuleBlock: r\n  # first\n  # second\n  rule: if a is X then o is T # trailing\n  rule: if a is Y then o is T\n";
        let e = parse(text).expect("parses");
        assert_eq!(e.rule_blocks[0].rules[0].intent, "first second");
        assert_eq!(e.rule_blocks[0].rules[1].intent, "");
    }

    #[test]
    fn numbers_round_trip() {
        for x in [0.1, -16.0, 2.5e-7, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(parse_number(1, "x", &fmt_number(x)).expect("number"), x);
        }
    }
}
