//! Accuracy statistics of slope estimates against ground truth (Fig. 5).
//!
//! Input: pairs (truth, estimate) in degrees; pairs with a non-finite member
//! are skipped. Output: count, Pearson correlation, least-squares fit of
//! estimate on truth (`estimate ≈ fit_slope · truth + fit_intercept`), and the
//! mean and standard deviation (population, n) of `estimate − truth`.
//! Undefined values (too few points, zero variance) are `None`, written as
//! JSON `null`, never NaN.

use serde::Serialize;

/// Accuracy of one set of estimates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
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

/// Computes [`Accuracy`] over `(truth_deg, estimate_deg)` pairs.
pub fn accuracy(pairs: impl IntoIterator<Item = (f64, f64)>) -> Accuracy {
    let v: Vec<(f64, f64)> = pairs
        .into_iter()
        .filter(|(t, e)| t.is_finite() && e.is_finite())
        .collect();
    let n = v.len();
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
    let mt = v.iter().map(|p| p.0).sum::<f64>() / nf;
    let me = v.iter().map(|p| p.1).sum::<f64>() / nf;
    let (mut stt, mut see, mut ste) = (0.0, 0.0, 0.0);
    for &(t, e) in &v {
        stt += (t - mt) * (t - mt);
        see += (e - me) * (e - me);
        ste += (t - mt) * (e - me);
    }
    let err_mean = v.iter().map(|p| p.1 - p.0).sum::<f64>() / nf;
    let err_var = v
        .iter()
        .map(|p| (p.1 - p.0 - err_mean).powi(2))
        .sum::<f64>()
        / nf;
    let (correlation, fit_slope, fit_intercept_deg) = if n >= 2 && stt > 0.0 {
        let slope = ste / stt;
        let r = if see > 0.0 {
            some(ste / (stt * see).sqrt())
        } else {
            None
        };
        (r, some(slope), some(me - slope * mt))
    } else {
        (None, None, None)
    };
    Accuracy {
        n,
        correlation,
        fit_slope,
        fit_intercept_deg,
        error_mean_deg: some(err_mean),
        error_std_deg: some(err_var.sqrt()),
        truth_min_deg: v.iter().map(|p| p.0).reduce(f64::min),
        truth_max_deg: v.iter().map(|p| p.0).reduce(f64::max),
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
}
