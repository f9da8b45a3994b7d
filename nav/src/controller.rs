//! The controller type and its inference: memberships of the 12 inputs,
//! rule strengths (min AND, max OR), max aggregation per output term, the
//! centroid, the lock-previous fallback through a [`Memory`], the accessors,
//! and the search for an input combination that fires no rule.
//!
//! Inputs in degrees (`None` = missing), output in deg/s, positive = left.
//! Loading is in `load`, the slope sets in `sets`, the grid in `grid`.

use crate::engine::{self, Expr, Term};
use crate::{input_name, NavError, SlopeGrid, N_INPUTS};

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
///
/// A hold can be bounded ([`Memory::with_hold_limit`], an addition to
/// fuzzylite's semantics that lives with the caller, not in the rule base):
/// after `max_held_calls` blind calls in a row, further blind calls give
/// the `default` until a rule fires again. Meant for a rover whose view is
/// blind for a moment (bands seen end-on while it turns through them): it
/// keeps turning, while one that stays blind does not circle for ever.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Memory {
    /// The last output, deg/s (NaN before the first call).
    pub previous_deg_s: f64,
    /// Consecutive blind calls so far (no rule fired), held or not.
    pub blind_calls: usize,
    /// Blind calls in a row that may hold the previous output (default:
    /// unbounded, fuzzylite's semantics).
    pub max_held_calls: usize,
}

impl Default for Memory {
    fn default() -> Self {
        Memory {
            previous_deg_s: f64::NAN,
            blind_calls: 0,
            max_held_calls: usize::MAX,
        }
    }
}

impl Memory {
    /// A fresh memory that holds at most `max_held_calls` calls in a row.
    pub fn with_hold_limit(max_held_calls: usize) -> Memory {
        Memory {
            max_held_calls,
            ..Memory::default()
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

/// The output variable as loaded.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Output {
    pub(crate) name: String,
    pub(crate) description: String,
    pub(crate) range: (f64, f64),
    pub(crate) lock_range: bool,
    pub(crate) resolution: usize,
    pub(crate) default: f64,
    pub(crate) lock_previous: bool,
    pub(crate) terms: Vec<Term>,
}

/// The fuzzy controller: 12 slope inputs, one yaw-rate output, mirrored rules.
#[derive(Debug, Clone, PartialEq)]
pub struct Controller {
    pub(crate) name: String,
    pub(crate) description: String,
    pub(crate) block_name: String,
    pub(crate) block_description: String,
    pub(crate) input_descriptions: Vec<String>,
    pub(crate) input_range: (f64, f64),
    pub(crate) input_lock_range: bool,
    pub(crate) input_terms: Vec<Term>,
    pub(crate) input_term_mirror: Vec<usize>,
    pub(crate) output: Output,
    pub(crate) output_term_mirror: Vec<usize>,
    pub(crate) rules: Vec<Rule>,
}

impl Controller {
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
    /// lock-previous (if there is one and the hold limit is not reached),
    /// else the default. Returns whether the previous value was held.
    fn fallback(&self, memory: &Memory) -> (f64, bool) {
        if self.output.lock_previous
            && memory.previous_deg_s.is_finite()
            && memory.blind_calls < memory.max_held_calls
        {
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
            Some(y) => {
                memory.blind_calls = 0;
                (y, false)
            }
            None => {
                let out = self.fallback(memory);
                memory.blind_calls = memory.blind_calls.saturating_add(1);
                out
            }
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

    /// This controller with the output's `lock-previous:` set to `on` (the
    /// rest of the rule base unchanged).
    pub fn with_lock_previous(&self, on: bool) -> Controller {
        let mut c = self.clone();
        c.output.lock_previous = on;
        c
    }

    /// The output variable's range in deg/s.
    pub fn output_range_deg_s(&self) -> (f64, f64) {
        self.output.range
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
}
