//! Mamdani fuzzy inference engine: membership functions, rule expressions and
//! centroid defuzzification, with fuzzylite's semantics.
//!
//! Inputs: crisp input values (any unit; the controller uses degrees) or `None`
//! for a missing value. Output: one crisp value (the controller: deg/s).
//!
//! Semantics (fuzzylite 8, `fuzzylite.term`, `fuzzylite.defuzzifier`):
//! - `Triangle`, `Trapezoid`, `Rectangle` memberships exactly as fuzzylite
//!   computes them (same branch order, same arithmetic, `±inf` shoulders).
//! - AND = Minimum, OR = Maximum, implication = Minimum, aggregation = Maximum.
//! - Centroid: midpoint rectangle rule with `resolution` samples,
//!   `x_i = min + (i + ½)·(max − min)/resolution`, `z = Σ x·μ(x) / Σ μ(x)`;
//!   when `Σ μ = 0` (no rule fired) the output is the variable's `default`.
//!
//! One deliberate difference in *how* the centroid sum is formed: samples are
//! taken in mirror pairs `m ± d_i` about the range centre `m`, and the sum is
//! `m + Σ d_i (μ(m+d_i) − μ(m−d_i)) / Σ (μ(m+d_i) + μ(m−d_i))`. That is the same
//! quantity as fuzzylite's sum (it differs only by floating-point rounding,
//! ~1e-15 relative), but it makes a mirrored aggregate give an exactly negated
//! output (for `m = 0`), because `fl(a − b) = −fl(b − a)` and `fl(a + b) = fl(b + a)`.
//!
//! A missing input (`None` or non-finite) has membership 0 in every term: it
//! takes no part in inference (an AND over it is 0, an OR ignores it).
//!
//! Does not do: hedges, rule weights, other norms or defuzzifiers, more than
//! one output variable, state (`lock-previous` is applied by
//! [`crate::Controller::evaluate_with`]). Reference: J. Rada-Vilela,
//! *fuzzylite: a fuzzy logic control library*, <https://fuzzylite.com>.

/// A membership function. Parameters in the variable's unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Triangle with vertices `a ≤ b ≤ c` (peak at `b`).
    Triangle {
        /// Left foot.
        a: f64,
        /// Peak.
        b: f64,
        /// Right foot.
        c: f64,
    },
    /// Trapezoid `a ≤ b ≤ c ≤ d` (plateau on `[b, c]`); `a = b = -inf` or
    /// `c = d = inf` make open shoulders.
    Trapezoid {
        /// Left foot.
        a: f64,
        /// Start of the plateau.
        b: f64,
        /// End of the plateau.
        c: f64,
        /// Right foot.
        d: f64,
    },
    /// 1 on `[start, end]`, 0 elsewhere.
    Rectangle {
        /// Lower edge.
        start: f64,
        /// Upper edge.
        end: f64,
    },
}

impl Shape {
    /// Membership of `x` (finite), exactly as fuzzylite computes it.
    pub fn membership(&self, x: f64) -> f64 {
        match *self {
            Shape::Triangle { a, b, c } => {
                if x < a || x > c {
                    0.0
                } else if x == b
                    || (a == f64::NEG_INFINITY && x < b)
                    || (c == f64::INFINITY && x > b)
                {
                    1.0
                } else if x < b {
                    (x - a) / (b - a)
                } else {
                    (c - x) / (c - b)
                }
            }
            Shape::Trapezoid { a, b, c, d } => {
                if x < a || x > d {
                    0.0
                } else if (b <= x && x <= c)
                    || (a == f64::NEG_INFINITY && x < b)
                    || (d == f64::INFINITY && x > c)
                {
                    1.0
                } else if x < b {
                    (x - a) / (b - a)
                } else {
                    (d - x) / (d - c)
                }
            }
            Shape::Rectangle { start, end } => {
                if start <= x && x <= end {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }

    /// The shape reflected about zero: `m(-x)` of the result equals `m(x)` of
    /// `self`, bit for bit.
    pub fn mirrored(&self) -> Shape {
        match *self {
            Shape::Triangle { a, b, c } => Shape::Triangle {
                a: -c,
                b: -b,
                c: -a,
            },
            Shape::Trapezoid { a, b, c, d } => Shape::Trapezoid {
                a: -d,
                b: -c,
                c: -b,
                d: -a,
            },
            Shape::Rectangle { start, end } => Shape::Rectangle {
                start: -end,
                end: -start,
            },
        }
    }

    /// Parameters in FLL order.
    pub fn parameters(&self) -> Vec<f64> {
        match *self {
            Shape::Triangle { a, b, c } => vec![a, b, c],
            Shape::Trapezoid { a, b, c, d } => vec![a, b, c, d],
            Shape::Rectangle { start, end } => vec![start, end],
        }
    }

    /// FLL class name.
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Triangle { .. } => "Triangle",
            Shape::Trapezoid { .. } => "Trapezoid",
            Shape::Rectangle { .. } => "Rectangle",
        }
    }
}

/// A named linguistic term of a variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Term {
    /// Term name, e.g. `PositiveSteep`.
    pub name: String,
    /// Its membership function.
    pub shape: Shape,
}

/// Antecedent expression over (input index, term index) propositions.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    /// `input is term`.
    Is {
        /// Input variable index.
        input: usize,
        /// Term index within that input.
        term: usize,
    },
    /// Conjunction (Minimum).
    And(Box<Expr>, Box<Expr>),
    /// Disjunction (Maximum).
    Or(Box<Expr>, Box<Expr>),
}

impl Expr {
    /// Activation degree given the row-major membership table
    /// `mu[input * stride + term]`.
    pub fn degree(&self, mu: &[f64], stride: usize) -> f64 {
        match self {
            Expr::Is { input, term } => mu[*input * stride + *term],
            Expr::And(a, b) => a.degree(mu, stride).min(b.degree(mu, stride)),
            Expr::Or(a, b) => a.degree(mu, stride).max(b.degree(mu, stride)),
        }
    }

    /// Three-valued truth of "degree > 0" when each input `i` with
    /// `assignment[i] = Some(t)` has exactly term `t` positive and inputs with
    /// `None` are not yet decided. `Some(true)`: positive whatever the rest.
    pub fn fires_under(&self, assignment: &[Option<usize>]) -> Option<bool> {
        match self {
            Expr::Is { input, term } => assignment[*input].map(|t| t == *term),
            Expr::And(a, b) => match (a.fires_under(assignment), b.fires_under(assignment)) {
                (Some(false), _) | (_, Some(false)) => Some(false),
                (Some(true), Some(true)) => Some(true),
                _ => None,
            },
            Expr::Or(a, b) => match (a.fires_under(assignment), b.fires_under(assignment)) {
                (Some(true), _) | (_, Some(true)) => Some(true),
                (Some(false), Some(false)) => Some(false),
                _ => None,
            },
        }
    }

    /// Inputs mentioned, appended to `out`.
    pub fn inputs(&self, out: &mut Vec<usize>) {
        match self {
            Expr::Is { input, .. } => out.push(*input),
            Expr::And(a, b) | Expr::Or(a, b) => {
                a.inputs(out);
                b.inputs(out);
            }
        }
    }

    /// A canonical form: nested AND (OR) chains flattened, operands sorted and
    /// deduplicated. Two expressions with equal canonical forms have equal
    /// degrees for every input (min and max are commutative, associative and
    /// idempotent).
    pub fn canonical(&self) -> Canon {
        fn collect(e: &Expr, and: bool, out: &mut Vec<Canon>) {
            match e {
                Expr::And(a, b) if and => {
                    collect(a, and, out);
                    collect(b, and, out);
                }
                Expr::Or(a, b) if !and => {
                    collect(a, and, out);
                    collect(b, and, out);
                }
                other => out.push(other.canonical()),
            }
        }
        let (and, mut v) = match self {
            Expr::Is { input, term } => return Canon::Is(*input, *term),
            Expr::And(..) => (true, Vec::new()),
            Expr::Or(..) => (false, Vec::new()),
        };
        collect(self, and, &mut v);
        v.sort();
        v.dedup();
        if and {
            Canon::And(v)
        } else {
            Canon::Or(v)
        }
    }

    /// Same tree with every proposition mapped through `f`.
    pub fn map(&self, f: &impl Fn(usize, usize) -> (usize, usize)) -> Expr {
        match self {
            Expr::Is { input, term } => {
                let (input, term) = f(*input, *term);
                Expr::Is { input, term }
            }
            Expr::And(a, b) => Expr::And(Box::new(a.map(f)), Box::new(b.map(f))),
            Expr::Or(a, b) => Expr::Or(Box::new(a.map(f)), Box::new(b.map(f))),
        }
    }
}

/// Canonical form of an [`Expr`], for comparing rules up to reordering.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Canon {
    /// `input is term`.
    Is(usize, usize),
    /// Flattened, sorted conjunction.
    And(Vec<Canon>),
    /// Flattened, sorted disjunction.
    Or(Vec<Canon>),
}

/// Centroid of the aggregate `μ(x) = max_t min(strength[t], term_t(x))` over
/// `[min, max]` with `resolution` midpoint samples taken in mirror pairs (see
/// the module doc). Returns `None` when `Σ μ = 0`.
pub fn centroid(
    terms: &[Term],
    strength: &[f64],
    min: f64,
    max: f64,
    resolution: usize,
) -> Option<f64> {
    let active: Vec<(&Shape, f64)> = terms
        .iter()
        .zip(strength)
        .filter(|(_, s)| **s > 0.0)
        .map(|(t, s)| (&t.shape, *s))
        .collect();
    if active.is_empty() || resolution == 0 {
        return None;
    }
    let aggregate = |x: f64| -> f64 {
        let mut mu = 0.0_f64;
        for (shape, s) in &active {
            mu = mu.max(shape.membership(x).min(*s));
        }
        mu
    };
    let centre = if min == -max { 0.0 } else { 0.5 * (min + max) };
    let dx = (max - min) / resolution as f64;
    let half = resolution / 2;
    let mut num = 0.0_f64;
    let mut den = 0.0_f64;
    // Pair k < resolution/2: samples i = k and i = resolution-1-k, at distance
    // d_k = (resolution − 1 − 2k)·dx/2 either side of the centre. With an odd
    // resolution the middle sample x = centre adds μ(centre) to den only.
    for k in 0..half {
        let d = ((resolution - 1 - 2 * k) as f64) * 0.5 * dx;
        let hi = aggregate(centre + d);
        let lo = aggregate(centre - d);
        num += d * (hi - lo);
        den += hi + lo;
    }
    if resolution % 2 == 1 {
        den += aggregate(centre);
    }
    if den > 0.0 {
        let z = num / den;
        Some(if centre == 0.0 { z } else { centre + z })
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_shoulders_and_slopes() {
        let t = Shape::Trapezoid {
            a: 2.0,
            b: 6.0,
            c: f64::INFINITY,
            d: f64::INFINITY,
        };
        assert_eq!(t.membership(1.0), 0.0);
        assert_eq!(t.membership(4.0), 0.5);
        assert_eq!(t.membership(1e9), 1.0);
        let m = t.mirrored();
        for x in [0.3, 2.0, 3.7, 5.99, 6.0, 40.0] {
            assert_eq!(m.membership(-x).to_bits(), t.membership(x).to_bits());
        }
    }

    #[test]
    fn triangle_matches_definition() {
        let t = Shape::Triangle {
            a: -4.0,
            b: 0.0,
            c: 4.0,
        };
        assert_eq!(t.membership(0.0), 1.0);
        assert_eq!(t.membership(-1.0), 0.75);
        assert_eq!(t.membership(3.0), 0.25);
        assert_eq!(t.membership(5.0), 0.0);
    }

    #[test]
    fn centroid_of_single_triangle_is_its_centre() {
        let terms = vec![Term {
            name: "T".into(),
            shape: Shape::Triangle {
                a: 2.0,
                b: 8.0,
                c: 14.0,
            },
        }];
        let z = centroid(&terms, &[1.0], -20.0, 20.0, 1000).expect("fires");
        assert!((z - 8.0).abs() < 1e-9, "{z}");
        assert_eq!(centroid(&terms, &[0.0], -20.0, 20.0, 1000), None);
        // Asymmetric range and odd resolution use the same pairing.
        let z = centroid(&terms, &[1.0], 0.0, 30.0, 999).expect("fires");
        assert!((z - 8.0).abs() < 1e-4, "{z}");
    }
}
