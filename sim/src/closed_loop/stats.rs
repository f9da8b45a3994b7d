//! Accuracy statistics of slope estimates against ground truth (Fig. 5).
//!
//! Input: pairs (truth, estimate) in degrees; pairs with a non-finite member
//! are skipped. Output: count, Pearson correlation, least-squares fit of
//! estimate on truth (`estimate ≈ fit_slope · truth + fit_intercept`), and the
//! mean and standard deviation (population, n) of `estimate − truth`.
//! Undefined values (too few points, zero variance) are `None`, written as
//! JSON `null`, never NaN. The correlation and the fit are also `None` when
//! the truth barely varies (standard deviation below
//! [`MIN_TRUTH_SPREAD_DEG`]): against a near-constant truth they measure
//! only the estimates' noise (a fit slope of −41598 on truths 0.001° apart).

use serde::{Deserialize, Serialize};

/// Accuracy of one set of estimates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Accuracy {
    /// Pairs used.
    pub n: usize,
    /// Pearson correlation of estimate with truth.
    pub correlation: Option<f64>,
    /// Least-squares slope of estimate on truth.
    pub fit_slope: Option<f64>,
    /// Least-squares intercept, degrees.
    pub fit_intercept_deg: Option<f64>,
    /// Mean of estimate − truth, degrees.
    pub error_mean_deg: Option<f64>,
    /// Standard deviation of estimate − truth, degrees.
    pub error_std_deg: Option<f64>,
    /// Smallest truth, degrees.
    pub truth_min_deg: Option<f64>,
    /// Largest truth, degrees.
    pub truth_max_deg: Option<f64>,
}

/// Smallest standard deviation of the truth, degrees, for which the
/// correlation and the fit are given.
pub const MIN_TRUTH_SPREAD_DEG: f64 = 0.05;

/// Computes [`Accuracy`] over `(truth_deg, estimate_deg)` pairs, in one
/// pass with [`AccuracyAcc`].
pub fn accuracy(pairs: impl IntoIterator<Item = (f64, f64)>) -> Accuracy {
    let mut acc = AccuracyAcc::default();
    for (t, e) in pairs {
        acc.push(t, e);
    }
    acc.finish()
}

/// A running [`Accuracy`]: constant memory however many pairs are pushed,
/// so a run of any length can be summarised while it streams its rows to
/// disk. Means and centred sums are updated with Welford's recurrences
/// (B. P. Welford, "Note on a method for calculating corrected sums of
/// squares and products", Technometrics 4(3), 1962), which stay accurate
/// where the textbook sums of squares cancel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AccuracyAcc {
    n: usize,
    mean_t: f64,
    mean_e: f64,
    mean_d: f64,
    /// Centred sums: truth², estimate², truth·estimate, error².
    s_tt: f64,
    s_ee: f64,
    s_te: f64,
    s_dd: f64,
    min_t: f64,
    max_t: f64,
}

impl AccuracyAcc {
    /// Adds one pair; pairs with a non-finite member are skipped.
    pub fn push(&mut self, truth_deg: f64, estimate_deg: f64) {
        let (t, e) = (truth_deg, estimate_deg);
        if !(t.is_finite() && e.is_finite()) {
            return;
        }
        if self.n == 0 {
            self.min_t = t;
            self.max_t = t;
        } else {
            self.min_t = self.min_t.min(t);
            self.max_t = self.max_t.max(t);
        }
        self.n += 1;
        let nf = self.n as f64;
        let dt = t - self.mean_t;
        self.mean_t += dt / nf;
        let de = e - self.mean_e;
        self.mean_e += de / nf;
        self.s_tt += dt * (t - self.mean_t);
        self.s_ee += de * (e - self.mean_e);
        self.s_te += dt * (e - self.mean_e);
        let d = e - t;
        let dd = d - self.mean_d;
        self.mean_d += dd / self.n as f64;
        self.s_dd += dd * (d - self.mean_d);
    }

    /// Pairs pushed so far (finite ones).
    pub fn n(&self) -> usize {
        self.n
    }

    /// The statistics of the pairs pushed so far.
    pub fn finish(&self) -> Accuracy {
        let n = self.n;
        let nf = n as f64;
        let some = |x: f64| if x.is_finite() { Some(x) } else { None };
        if n == 0 {
            return Accuracy {
                n,
                correlation: None,
                fit_slope: None,
                fit_intercept_deg: None,
                error_mean_deg: None,
                error_std_deg: None,
                truth_min_deg: None,
                truth_max_deg: None,
            };
        }
        let spread = n >= 2 && (self.s_tt / nf).sqrt() >= MIN_TRUTH_SPREAD_DEG;
        let (correlation, fit_slope, fit_intercept_deg) = if spread && self.s_tt > 0.0 {
            let slope = self.s_te / self.s_tt;
            let r = if self.s_ee > 0.0 {
                some(self.s_te / (self.s_tt * self.s_ee).sqrt())
            } else {
                None
            };
            (r, some(slope), some(self.mean_e - slope * self.mean_t))
        } else {
            (None, None, None)
        };
        Accuracy {
            n,
            correlation,
            fit_slope,
            fit_intercept_deg,
            error_mean_deg: some(self.mean_d),
            error_std_deg: some((self.s_dd.max(0.0) / nf).sqrt()),
            truth_min_deg: Some(self.min_t),
            truth_max_deg: Some(self.max_t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_linear_relation() {
        let a = accuracy((0..50).map(|i| {
            let t = i as f64 - 25.0;
            (t, 0.8 * t + 1.0)
        }));
        assert_eq!(a.n, 50);
        assert!((a.correlation.unwrap() - 1.0).abs() < 1e-12);
        assert!((a.fit_slope.unwrap() - 0.8).abs() < 1e-12);
        assert!((a.fit_intercept_deg.unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn skips_nan_and_handles_degenerate() {
        let a = accuracy([(f64::NAN, 1.0), (2.0, 3.0)]);
        assert_eq!(a.n, 1);
        assert_eq!(a.correlation, None);
        assert_eq!(a.error_mean_deg, Some(1.0));
        assert_eq!(a.error_std_deg, Some(0.0));
        assert_eq!(accuracy([]).n, 0);
    }

    /// The textbook two-pass formulas, as an independent reference.
    fn two_pass(v: &[(f64, f64)]) -> (f64, f64, f64, f64) {
        let nf = v.len() as f64;
        let mt = v.iter().map(|p| p.0).sum::<f64>() / nf;
        let me = v.iter().map(|p| p.1).sum::<f64>() / nf;
        let (mut stt, mut see, mut ste) = (0.0, 0.0, 0.0);
        for &(t, e) in v {
            stt += (t - mt) * (t - mt);
            see += (e - me) * (e - me);
            ste += (t - mt) * (e - me);
        }
        let dm = v.iter().map(|p| p.1 - p.0).sum::<f64>() / nf;
        let dv = v.iter().map(|p| (p.1 - p.0 - dm).powi(2)).sum::<f64>() / nf;
        (ste / (stt * see).sqrt(), ste / stt, dm, dv.sqrt())
    }

    #[test]
    fn no_fit_against_a_truth_that_barely_varies() {
        // Truth within 0.001 deg, estimates with a degree of noise.
        let a = accuracy((0..500).map(|i| {
            let t = 1.432 + 1e-6 * f64::from(i);
            (t, t + if i % 2 == 0 { 1.0 } else { -1.0 })
        }));
        assert_eq!(
            (a.correlation, a.fit_slope, a.fit_intercept_deg),
            (None, None, None)
        );
        assert!(a.error_std_deg.is_some() && a.truth_max_deg.is_some());
        // Just above the spread limit the fit is given.
        let b = accuracy((0..500).map(|i| {
            let t = if i % 2 == 0 {
                0.0
            } else {
                2.2 * MIN_TRUTH_SPREAD_DEG
            };
            (t, t)
        }));
        assert!((b.fit_slope.unwrap() - 1.0).abs() < 1e-9, "{b:?}");
    }

    #[test]
    fn running_sums_match_two_pass_formulas() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut checked = 0;
        for len in [2usize, 3, 10, 1000, 100_000] {
            // An offset far from zero is where one-pass sums of squares fail.
            let v: Vec<(f64, f64)> = (0..len)
                .map(|_| {
                    let t = 1.0e4 + rng.random_range(-10.0..10.0);
                    (t, 0.9 * t + rng.random_range(-2.0..2.0))
                })
                .collect();
            let a = accuracy(v.iter().copied());
            let (r, slope, dm, ds) = two_pass(&v);
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * (1.0 + y.abs());
            assert!(close(a.correlation.unwrap(), r), "n {len}: r");
            assert!(close(a.fit_slope.unwrap(), slope), "n {len}: slope");
            assert!(close(a.error_mean_deg.unwrap(), dm), "n {len}: mean");
            assert!(close(a.error_std_deg.unwrap(), ds), "n {len}: std");
            checked += 1;
        }
        assert_eq!(checked, 5);
    }
}
