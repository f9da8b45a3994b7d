//! `nav`: the fuzzy-logic navigation controller of Williams & Howard (ICRA 2008,
//! Sec. V) on a small Mamdani engine, with its rule base as FLL data.
//!
//! Inputs: a [`SlopeGrid`] of terrain slopes in **degrees**, global frame
//! (after the roll correction), positive when the terrain rises to the RIGHT
//! of the view direction; row 0 is the top (far) row of the image grid.
//! Output: a [`Decision`] with a yaw-rate command in **deg/s**, positive =
//! turn LEFT (counter-clockwise, ENU), and the rules that fired.
//!
//! Pipeline: the `rows × cols` grid (both divisible by 4; the paper's 8×8)
//! is averaged into 4×4 blocks using only the cells that have an estimate;
//! the top (far) block row is dropped; the 12 blocks, far row first and left
//! to right, are the inputs `s_r{row}_c{col}` (row 0 = far … 2 = near, col 0 =
//! left … 3 = right). Each input has five terms (NegativeSteep,
//! NegativeSloped, Flat, PositiveSloped, PositiveSteep) that must form a
//! partition of unity. Seven rules come from `rules/paper.fll`; their mirrors
//! (columns swapped, slope signs flipped, turn flipped) are generated here,
//! giving 14. Inference: min AND, max OR, min implication, max aggregation,
//! centroid with fuzzylite's midpoint rule (resolution 1000 by default), and
//! the output variable's explicit `default` when nothing fires.
//!
//! **Mirror convention** (how `rules/paper.fll` marks the mapping: by names).
//! The mirror of a rule swaps columns (`s_r{R}_c{C}` → `s_r{R}_c{3−C}`),
//! flips slope signs (input term `Positive<X>` ↔ `Negative<X>`, `Flat` fixed)
//! and flips the turn (output term `<X>Left` ↔ `<X>Right`, `Straight` fixed).
//! Loading checks that the sets really are mirror images (`Positive<X>(x)`
//! equals `Negative<X>(−x)` bit for bit) and that the output range is
//! symmetric, and rejects a rule that is its own mirror or whose mirror is
//! already present (so the 14 rules are distinct). File rule `i` keeps index
//! `i`; its mirror is `i + 7`. With symmetric midpoint sampling in the
//! centroid (see [`engine`]) mirrored inputs give exactly the negated output.
//!
//! **The seven rules** (each turns left; the mirrors turn right): 1 hill on
//! the right seen far/mid → Left; 2 near right half gently rising → Left;
//! 3 steep rise close ahead on the right → HardLeft; 4 fall line: the near
//! row rises to the right across the left half too (on a hillside) →
//! HardLeft, downhill; 5 near edge: centre-left level or rising, right half
//! falling away → HardLeft; 6 hilltop apex: middle level, right column falls
//! away further out → Left; 7 near right half level → Straight.
//!
//! **Missing estimates.** A 4×4 block with no estimate in any of its cells is
//! a missing input (`None`). A missing input has membership 0 in every term:
//! it takes no part in inference — a rule that needs it (through AND) does
//! not fire, an OR simply ignores it. This is the safe choice: imputing Flat
//! would invent evidence of level ground, firing "go straight" rules that
//! dilute the warnings coming from the cells that do see a slope; with no
//! evidence the controller adds none. When no rule can fire at all (e.g. an
//! empty grid), the command is the explicit default, 0 deg/s (hold the
//! heading). fuzzylite has no notion of a missing input (a NaN input makes its
//! whole output NaN → default), so the fuzzylite check covers complete inputs
//! and, for lock-previous, frames on which every input is missing.
//!
//! **Blind frames** (`lock-previous: true` on the output variable, fuzzylite's
//! semantics). When no rule fires — every input a rule needs is missing, as
//! when the bands are seen end-on, the view is untextured or masked out —
//! the output holds its previous value instead of dropping to the default
//! 0 deg/s: a rover that was turning keeps turning through the blind
//! interval instead of locking onto whatever heading it went blind at. The
//! state this needs is one number, the previous output, kept by the caller
//! in a [`Memory`] ([`Controller::evaluate_with`]); [`Controller::evaluate`]
//! stays stateless (a fresh memory: the default).
//!
//! Does not do: any image processing, file IO, state between calls other
//! than the [`Memory`] the caller passes, or more than the FLL subset
//! described in [`fll`].
//! References: the paper; fuzzylite 8 (`pyfuzzylite`) for FLL and semantics.

pub mod engine;
pub mod fll;

use engine::{Expr, Shape, Term};
use fll::{FllEngine, NameExpr};

/// The paper's rule base, in FLL: 7 rules, mirrors generated on load.
pub const PAPER_FLL: &str = include_str!("../rules/paper.fll");

/// Number of controller inputs (3 block rows × 4 block columns).
pub const N_INPUTS: usize = 12;
/// Block rows kept after dropping the far one.
pub const N_ROWS: usize = 3;
/// Block columns.
pub const N_COLS: usize = 4;

/// Errors from loading a controller or reducing a grid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NavError {
    /// FLL syntax or content error, with its 1-based line.
    #[error("FLL line {line}: {message}")]
    Parse { line: usize, message: String },
    /// A well-formed FLL engine that this controller cannot use.
    #[error("invalid controller: {0}")]
    Invalid(String),
    /// Grid dimensions not positive multiples of 4, or wrong cell count.
    #[error("slope grid {rows}x{cols} with {len} cells: rows and cols must be positive multiples of 4 and len = rows*cols")]
    GridShape {
        rows: usize,
        cols: usize,
        len: usize,
    },
    /// A present grid cell that is not finite.
    #[error("slope grid cell (row {row}, col {col}) is not finite: {value}")]
    NonFiniteSlope { row: usize, col: usize, value: f64 },
    /// Bad [`SlopeSetParams`].
    #[error("slope set breakpoints must be finite with 0 <= flat_full < sloped_full <= steep_start < steep_full, got {0:?}")]
    BadBreakpoints(SlopeSetParams),
}

/// Slope grid from the vision stage. Row-major, row 0 = top (far) row,
/// col 0 = left. `None` = no estimate for that cell.
#[derive(Debug, Clone, PartialEq)]
pub struct SlopeGrid {
    /// Number of rows (multiple of 4).
    pub rows: usize,
    /// Number of columns (multiple of 4).
    pub cols: usize,
    /// `rows * cols` slopes in degrees, global frame, + = rises to the right.
    pub slopes_deg: Vec<Option<f64>>,
}

/// The controller's decision for one set of inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// Yaw-rate command, deg/s, positive = turn left.
    pub yaw_rate_deg_s: f64,
    /// Rules with activation strength > 0, in rule order.
    pub fired: Vec<FiredRule>,
    /// True when no rule fired and the output is the previous frame's
    /// (`lock-previous: true`, see [`Memory`]).
    pub held: bool,
}

/// The controller's state between calls: the last output it gave. With
/// `lock-previous: true` on the output variable (fuzzylite's semantics), a
/// call on which no rule fires (every input the rules need is missing: a
/// blind frame) returns this value instead of the `default`; with no
/// previous value yet, the `default`. This is the only state the controller
/// keeps; [`Controller::evaluate`] uses a fresh memory (stateless).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Memory {
    /// The last output, deg/s (NaN before the first call).
    pub previous_deg_s: f64,
}

impl Default for Memory {
    fn default() -> Self {
        Memory {
            previous_deg_s: f64::NAN,
        }
    }
}

/// One fired rule.
#[derive(Debug, Clone, PartialEq)]
pub struct FiredRule {
    /// Rule index: 0..7 from the file, 7..14 their mirrors (i + 7 mirrors i).
    pub index: usize,
    /// The rule in FLL (`if ... then yaw_rate_deg_s is Left`).
    pub text: String,
    /// Activation degree in (0, 1].
    pub strength: f64,
}

/// One rule of the expanded rule base.
#[derive(Debug, Clone, PartialEq)]
pub struct Rule {
    /// Antecedent over (input index, input term index).
    pub antecedent: Expr,
    /// Output term index.
    pub output_term: usize,
    /// Canonical FLL text.
    pub text: String,
    /// The comment from the rule file (for a mirror: the original's).
    pub intent: String,
    /// Index of the rule this one mirrors (both directions).
    pub mirror: usize,
    /// True for rules generated as mirrors.
    pub generated: bool,
}

/// Breakpoints (degrees, on |slope|) of the five input sets, mirrored about 0:
/// Flat = Trapezoid(−b, −a, a, b), PositiveSloped = Trapezoid(a, b, c, d),
/// PositiveSteep = Trapezoid(c, d, inf, inf), and the Negative sets mirrored,
/// where a = `flat_full_deg`, b = `sloped_full_deg`, c = `steep_start_deg`,
/// d = `steep_full_deg`. Adjacent sets cross linearly, so they sum to one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlopeSetParams {
    /// Up to this |slope| the input is fully Flat.
    pub flat_full_deg: f64,
    /// From this |slope| it is fully Sloped (Flat has fallen to 0).
    pub sloped_full_deg: f64,
    /// Up to this |slope| it is fully Sloped; Steep starts rising here.
    pub steep_start_deg: f64,
    /// From this |slope| it is fully Steep.
    pub steep_full_deg: f64,
}

impl Default for SlopeSetParams {
    /// The breakpoints of `rules/paper.fll`: 3, 7, 12, 18 degrees.
    fn default() -> Self {
        SlopeSetParams {
            flat_full_deg: 3.0,
            sloped_full_deg: 7.0,
            steep_start_deg: 12.0,
            steep_full_deg: 18.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Output {
    name: String,
    description: String,
    range: (f64, f64),
    lock_range: bool,
    resolution: usize,
    default: f64,
    lock_previous: bool,
    terms: Vec<Term>,
}

/// The fuzzy controller: 12 slope inputs, one yaw-rate output, mirrored rules.
#[derive(Debug, Clone, PartialEq)]
pub struct Controller {
    name: String,
    description: String,
    block_name: String,
    block_description: String,
    input_descriptions: Vec<String>,
    input_range: (f64, f64),
    input_lock_range: bool,
    input_terms: Vec<Term>,
    input_term_mirror: Vec<usize>,
    output: Output,
    output_term_mirror: Vec<usize>,
    rules: Vec<Rule>,
}

/// Name of input `index` (row-major): `s_r{row}_c{col}`.
pub fn input_name(index: usize) -> String {
    format!("s_r{}_c{}", index / N_COLS, index % N_COLS)
}

fn input_index(name: &str) -> Option<usize> {
    let rest = name.strip_prefix("s_r")?;
    let (r, c) = rest.split_once("_c")?;
    let r: usize = r.parse().ok()?;
    let c: usize = c.parse().ok()?;
    (r < N_ROWS && c < N_COLS && name == input_name(r * N_COLS + c)).then_some(r * N_COLS + c)
}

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

fn invalid(msg: impl Into<String>) -> NavError {
    NavError::Invalid(msg.into())
}

fn term_mirror_map(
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

/// Checks that the terms sum to one over `range` (piecewise linear, so the
/// breakpoints, midpoints between them and the range ends suffice).
fn check_partition(terms: &[Term], range: (f64, f64)) -> Result<(), NavError> {
    let mut pts: Vec<f64> = terms
        .iter()
        .flat_map(|t| t.shape.parameters())
        .filter(|x| x.is_finite() && *x >= range.0 && *x <= range.1)
        .collect();
    for end in [range.0, range.1] {
        if end.is_finite() {
            pts.push(end);
        }
    }
    pts.sort_by(f64::total_cmp);
    pts.dedup();
    let mut probes = pts.clone();
    for w in pts.windows(2) {
        probes.push(0.5 * (w[0] + w[1]));
    }
    if let (Some(first), Some(last)) = (pts.first(), pts.last()) {
        if !range.0.is_finite() {
            probes.push(first - 1.0);
        }
        if !range.1.is_finite() {
            probes.push(last + 1.0);
        }
    }
    for x in probes {
        // Rectangles and steps make sums jump; check just inside each side too.
        for p in [x, x - 1e-9, x + 1e-9] {
            if p < range.0 || p > range.1 {
                continue;
            }
            let sum: f64 = terms.iter().map(|t| t.shape.membership(p)).sum();
            if (sum - 1.0).abs() > 1e-9 {
                return Err(invalid(format!(
                    "input terms must form a partition (memberships sum to 1); at {p} they sum to {sum}"
                )));
            }
        }
    }
    Ok(())
}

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
            if v.terms != first.terms || v.range != first.range || v.lock_range != first.lock_range
            {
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
        let input_term_mirror = term_mirror_map(&first.terms, "input", mirror_input_term_name)?;
        check_partition(&first.terms, first.range)?;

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
        let output_term_mirror = term_mirror_map(&o.terms, "output", mirror_output_term_name)?;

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

        let in_terms = &first.terms;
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
        let mut base: Vec<(Expr, usize, String, usize)> = Vec::new();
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
            base.push((
                resolve(&r.antecedent, r.line, in_terms)?,
                ot,
                r.intent.clone(),
                r.line,
            ));
        }

        let mirror_expr = |e: &Expr| e.map(&|i, t| (mirror_input(i), input_term_mirror[t]));
        let n = base.len();
        let mut rules: Vec<Rule> = Vec::new();
        let mk_text = |e: &Expr, ot: usize| {
            let mut s = String::from("if ");
            precedence_text(e, in_terms, false, &mut s);
            s.push_str(" then ");
            s.push_str(&o.name);
            s.push_str(" is ");
            s.push_str(&o.terms[ot].name);
            s
        };
        for (e, ot, intent, _) in &base {
            rules.push(Rule {
                antecedent: e.clone(),
                output_term: *ot,
                text: mk_text(e, *ot),
                intent: intent.clone(),
                mirror: usize::MAX,
                generated: false,
            });
        }
        // Link or generate mirrors.
        let same = |a: &Rule, e: &Expr, ot: usize| {
            a.output_term == ot && a.antecedent.canonical() == e.canonical()
        };
        if generate_mirrors {
            for i in 0..n {
                let me = mirror_expr(&rules[i].antecedent);
                let mo = output_term_mirror[rules[i].output_term];
                if let Some(j) = rules[..n].iter().position(|r| same(r, &me, mo)) {
                    let line = base[i].3;
                    let msg = if j == i {
                        "this rule is its own mirror; write rules for one side only".to_string()
                    } else {
                        format!("the mirror of this rule is already in the file (line {}); write rules for one side only (an expanded export loads with from_fll_expanded)", base[j].3)
                    };
                    return Err(NavError::Parse { line, message: msg });
                }
                let text = mk_text(&me, mo);
                rules[i].mirror = n + i;
                let intent = format!("mirror of rule {i}: {}", rules[i].intent);
                rules.push(Rule {
                    antecedent: me,
                    output_term: mo,
                    text,
                    intent,
                    mirror: i,
                    generated: true,
                });
            }
        } else {
            for i in 0..n {
                let me = mirror_expr(&rules[i].antecedent);
                let mo = output_term_mirror[rules[i].output_term];
                let j =
                    rules
                        .iter()
                        .position(|r| same(r, &me, mo))
                        .ok_or_else(|| NavError::Parse {
                            line: base[i].3,
                            message: "expected the mirror of this rule in the expanded rule base"
                                .into(),
                        })?;
                rules[i].mirror = j;
            }
        }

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

    /// The same controller with the five input sets rebuilt from `params`.
    /// The input terms must be named NegativeSteep, NegativeSloped, Flat,
    /// PositiveSloped and PositiveSteep.
    pub fn with_slope_sets(&self, params: &SlopeSetParams) -> Result<Controller, NavError> {
        let SlopeSetParams {
            flat_full_deg: a,
            sloped_full_deg: b,
            steep_start_deg: c,
            steep_full_deg: d,
        } = *params;
        let ok = [a, b, c, d].iter().all(|x| x.is_finite()) && 0.0 <= a && a < b && b <= c && c < d;
        if !ok {
            return Err(NavError::BadBreakpoints(*params));
        }
        let inf = f64::INFINITY;
        let shapes = [
            (
                "NegativeSteep",
                Shape::Trapezoid {
                    a: -inf,
                    b: -inf,
                    c: -d,
                    d: -c,
                },
            ),
            (
                "NegativeSloped",
                Shape::Trapezoid {
                    a: -d,
                    b: -c,
                    c: -b,
                    d: -a,
                },
            ),
            (
                "Flat",
                Shape::Trapezoid {
                    a: -b,
                    b: -a,
                    c: a,
                    d: b,
                },
            ),
            ("PositiveSloped", Shape::Trapezoid { a, b, c, d }),
            (
                "PositiveSteep",
                Shape::Trapezoid {
                    a: c,
                    b: d,
                    c: inf,
                    d: inf,
                },
            ),
        ];
        let mut out = self.clone();
        for t in &mut out.input_terms {
            let s = shapes.iter().find(|(n, _)| *n == t.name).ok_or_else(|| {
                invalid(format!("with_slope_sets: unknown input term '{}'", t.name))
            })?;
            t.shape = s.1;
        }
        if out.input_terms.len() != shapes.len() {
            return Err(invalid("with_slope_sets needs exactly the five slope sets"));
        }
        check_partition(&out.input_terms, out.input_range)?;
        Ok(out)
    }

    /// Reduces a grid to the 12 inputs: 4×4 block averages of the available
    /// cells (`None` if a block has none), top block row dropped, row-major.
    /// Mirroring the grid (columns reversed, values negated) mirrors the
    /// inputs exactly.
    pub fn inputs_from_grid(&self, grid: &SlopeGrid) -> Result<[Option<f64>; N_INPUTS], NavError> {
        let SlopeGrid { rows, cols, .. } = *grid;
        if rows == 0
            || cols == 0
            || rows % 4 != 0
            || cols % 4 != 0
            || grid.slopes_deg.len() != rows * cols
        {
            return Err(NavError::GridShape {
                rows,
                cols,
                len: grid.slopes_deg.len(),
            });
        }
        for (k, s) in grid.slopes_deg.iter().enumerate() {
            if let Some(v) = s {
                if !v.is_finite() {
                    return Err(NavError::NonFiniteSlope {
                        row: k / cols,
                        col: k % cols,
                        value: *v,
                    });
                }
            }
        }
        let (bh, bw) = (rows / 4, cols / 4);
        let mut out = [None; N_INPUTS];
        for br in 1..4 {
            for bc in 0..4 {
                let mut sum = 0.0;
                let mut n = 0usize;
                // Each block row is summed in mirror pairs (outermost first,
                // then the middle cell of an odd width) so that the mirrored
                // grid gives exactly the negated mirrored inputs.
                for r in br * bh..(br + 1) * bh {
                    let row = &grid.slopes_deg[r * cols + bc * bw..r * cols + (bc + 1) * bw];
                    for k in 0..bw.div_ceil(2) {
                        let (a, b) = (row[k], row[bw - 1 - k]);
                        let pair = if k == bw - 1 - k { (a, None) } else { (a, b) };
                        match pair {
                            (Some(x), Some(y)) => {
                                sum += x + y;
                                n += 2;
                            }
                            (Some(x), None) | (None, Some(x)) => {
                                sum += x;
                                n += 1;
                            }
                            (None, None) => {}
                        }
                    }
                }
                out[(br - 1) * N_COLS + bc] = (n > 0).then(|| sum / n as f64);
            }
        }
        Ok(out)
    }

    fn memberships(&self, inputs: &[Option<f64>; N_INPUTS], mu: &mut [f64]) {
        let nt = self.input_terms.len();
        for (i, v) in inputs.iter().enumerate() {
            let row = &mut mu[i * nt..(i + 1) * nt];
            match v {
                Some(x) if x.is_finite() => {
                    let x = if self.input_lock_range {
                        x.clamp(self.input_range.0, self.input_range.1)
                    } else {
                        *x
                    };
                    for (m, t) in row.iter_mut().zip(&self.input_terms) {
                        *m = t.shape.membership(x);
                    }
                }
                _ => row.iter_mut().for_each(|m| *m = 0.0),
            }
        }
    }

    /// The crisp output, or `None` when no rule fires.
    fn infer(&self, inputs: &[Option<f64>; N_INPUTS], strengths: &mut Vec<f64>) -> Option<f64> {
        let nt = self.input_terms.len();
        let mut mu = [0.0_f64; N_INPUTS * 8];
        let mut heap;
        let mu: &mut [f64] = if nt <= 8 {
            &mut mu[..N_INPUTS * nt]
        } else {
            heap = vec![0.0; N_INPUTS * nt];
            &mut heap
        };
        self.memberships(inputs, mu);
        strengths.clear();
        let mut per_term = vec![0.0_f64; self.output.terms.len()];
        for r in &self.rules {
            let s = r.antecedent.degree(mu, nt);
            strengths.push(s);
            let t = &mut per_term[r.output_term];
            *t = t.max(s);
        }
        let (lo, hi) = self.output.range;
        let y = engine::centroid(
            &self.output.terms,
            &per_term,
            lo,
            hi,
            self.output.resolution,
        )?;
        Some(if self.output.lock_range {
            y.clamp(lo, hi)
        } else {
            y
        })
    }

    /// The output when no rule fires: the previous output under
    /// lock-previous (if there is one), else the default. Returns whether
    /// the previous value was held.
    fn fallback(&self, memory: &Memory) -> (f64, bool) {
        if self.output.lock_previous && memory.previous_deg_s.is_finite() {
            (memory.previous_deg_s, true)
        } else {
            (self.output.default, false)
        }
    }

    /// Evaluates the controller on 12 inputs (degrees; `None` or non-finite =
    /// missing, see the crate doc), without memory: when no rule fires the
    /// output is the default.
    pub fn evaluate(&self, inputs: &[Option<f64>; N_INPUTS]) -> Decision {
        self.evaluate_with(inputs, &mut Memory::default())
    }

    /// Evaluates the controller on 12 inputs with its [`Memory`] of the
    /// previous call, and updates the memory: under `lock-previous: true`
    /// a call on which no rule fires holds the previous output.
    pub fn evaluate_with(&self, inputs: &[Option<f64>; N_INPUTS], memory: &mut Memory) -> Decision {
        let mut strengths = Vec::with_capacity(self.rules.len());
        let (y, held) = match self.infer(inputs, &mut strengths) {
            Some(y) => (y, false),
            None => self.fallback(memory),
        };
        memory.previous_deg_s = y;
        let fired = strengths
            .iter()
            .enumerate()
            .filter(|(_, s)| **s > 0.0)
            .map(|(index, s)| FiredRule {
                index,
                text: self.rules[index].text.clone(),
                strength: *s,
            })
            .collect();
        Decision {
            yaw_rate_deg_s: y,
            fired,
            held,
        }
    }

    /// Only the crisp yaw-rate command (deg/s) of [`Controller::evaluate`].
    pub fn yaw_rate_deg_s(&self, inputs: &[Option<f64>; N_INPUTS]) -> f64 {
        let mut strengths = Vec::with_capacity(self.rules.len());
        self.infer(inputs, &mut strengths)
            .unwrap_or_else(|| self.fallback(&Memory::default()).0)
    }

    /// [`Controller::inputs_from_grid`] then [`Controller::evaluate`].
    pub fn evaluate_grid(&self, grid: &SlopeGrid) -> Result<Decision, NavError> {
        Ok(self.evaluate(&self.inputs_from_grid(grid)?))
    }

    /// [`Controller::inputs_from_grid`] then [`Controller::evaluate_with`].
    pub fn evaluate_grid_with(
        &self,
        grid: &SlopeGrid,
        memory: &mut Memory,
    ) -> Result<Decision, NavError> {
        Ok(self.evaluate_with(&self.inputs_from_grid(grid)?, memory))
    }

    /// Whether the output holds its previous value when no rule fires
    /// (`lock-previous:` in the rule base).
    pub fn lock_previous(&self) -> bool {
        self.output.lock_previous
    }

    /// The output variable's range in deg/s.
    pub fn output_range_deg_s(&self) -> (f64, f64) {
        self.output.range
    }

    /// Name of the input set with the highest membership at `slope_deg` (the
    /// first such set on ties), for colouring overlays; `"Missing"` when not
    /// finite.
    pub fn input_term(&self, slope_deg: f64) -> &str {
        if !slope_deg.is_finite() {
            return "Missing";
        }
        let mut best = 0;
        let mut best_mu = f64::NEG_INFINITY;
        for (i, t) in self.input_terms.iter().enumerate() {
            let m = t.shape.membership(slope_deg);
            if m > best_mu {
                best = i;
                best_mu = m;
            }
        }
        &self.input_terms[best].name
    }

    /// The expanded rule base (the file's rules, then their mirrors).
    pub fn rules(&self) -> &[Rule] {
        &self.rules
    }

    /// The input sets (shared by all 12 inputs).
    pub fn input_terms(&self) -> &[Term] {
        &self.input_terms
    }

    /// The output sets.
    pub fn output_terms(&self) -> &[Term] {
        &self.output.terms
    }

    /// The output variable's name (`yaw_rate_deg_s` for the paper).
    pub fn output_name(&self) -> &str {
        &self.output.name
    }

    /// The inputs mirrored: column `c` ← column `3 - c`, values negated.
    pub fn mirror_inputs(inputs: &[Option<f64>; N_INPUTS]) -> [Option<f64>; N_INPUTS] {
        let mut m = [None; N_INPUTS];
        for (i, v) in inputs.iter().enumerate() {
            m[mirror_input(i)] = v.map(|x| -x);
        }
        m
    }

    /// Searches every combination of one input term per input (only the
    /// inputs the rules mention) for one under which no rule fires. With
    /// partition sets every real input vector has, per input, a term with
    /// positive membership, so `None` proves that every complete input fires
    /// at least one rule. Returns the offending (input, term) names otherwise.
    pub fn uncovered_combination(&self) -> Option<Vec<(String, String)>> {
        let mut used = Vec::new();
        for r in &self.rules {
            r.antecedent.inputs(&mut used);
        }
        used.sort_unstable();
        used.dedup();
        let mut assignment = vec![None; N_INPUTS];
        fn search(ctl: &Controller, used: &[usize], assignment: &mut Vec<Option<usize>>) -> bool {
            // Returns true when an uncovered full assignment was found.
            let mut undecided = false;
            for r in &ctl.rules {
                match r.antecedent.fires_under(assignment) {
                    Some(true) => return false,
                    None => undecided = true,
                    Some(false) => {}
                }
            }
            if !undecided {
                return true;
            }
            let Some((&i, rest)) = used.split_first() else {
                return true;
            };
            for t in 0..ctl.input_terms.len() {
                assignment[i] = Some(t);
                if search(ctl, rest, assignment) {
                    return true;
                }
            }
            assignment[i] = None;
            false
        }
        if search(self, &used, &mut assignment) {
            Some(
                assignment
                    .iter()
                    .enumerate()
                    .filter_map(|(i, a)| {
                        a.map(|t| (input_name(i), self.input_terms[t].name.clone()))
                    })
                    .collect(),
            )
        } else {
            None
        }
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

#[cfg(test)]
mod tests;
