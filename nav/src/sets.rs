//! The five slope sets (NegativeSteep, NegativeSloped, Flat,
//! PositiveSloped, PositiveSteep) as trapezoids from four breakpoints on
//! |slope| in degrees, the check that input sets form a partition of unity,
//! and the set a slope falls in.
//!
//! Does not parse FLL or evaluate rules.

use crate::engine::{Shape, Term};
use crate::{invalid, Controller, NavError};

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

/// Checks that the terms sum to one over `range` (piecewise linear, so the
/// breakpoints, midpoints between them and the range ends suffice).
pub(crate) fn check_partition(terms: &[Term], range: (f64, f64)) -> Result<(), NavError> {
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

impl Controller {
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
}
