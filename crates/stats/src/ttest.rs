//! One-sample and paired Student-t tests with the confidence interval of the mean
//! (difference), as `scipy.stats.ttest_1samp` / `ttest_rel` with `alternative='two-sided'`.

use crate::describe::{mean_unchecked, variance_unchecked};
use crate::{check_finite, check_len, check_level, check_pair, Result};
use serde::{Deserialize, Serialize};

/// Result of a one-sample (or paired) t test of "the mean (difference) is `mu0`".
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TTest {
    /// Number of values (pairs).
    pub n: usize,
    /// Mean of the values (of the differences `x − y`).
    pub mean: f64,
    /// Sample standard deviation (`n − 1` divisor).
    pub sd: f64,
    /// Standard error of the mean, `sd / √n`.
    pub se: f64,
    /// Degrees of freedom, `n − 1`.
    pub df: f64,
    /// t statistic `(mean − mu0) / se`. With no spread (`sd = 0`): ±∞ when the mean differs
    /// from `mu0`, 0 when it equals it (SciPy gives NaN there; we report "no evidence").
    pub t: f64,
    /// Two-sided p-value.
    pub p_value: f64,
    /// Confidence level of the interval.
    pub level: f64,
    /// Lower end of the confidence interval of the mean.
    pub ci_low: f64,
    /// Upper end of the confidence interval of the mean.
    pub ci_high: f64,
}

impl TTest {
    /// Half-width of the confidence interval.
    pub fn half_width(&self) -> f64 {
        0.5 * (self.ci_high - self.ci_low)
    }
}

/// One-sample t test of `mean(x) = mu0` (two-sided), with the `level` confidence interval of
/// the mean. Needs at least two finite values.
pub fn one_sample_t(x: &[f64], mu0: f64, level: f64) -> Result<TTest> {
    const WHAT: &str = "t test";
    check_level(WHAT, level)?;
    check_len(WHAT, x, 2)?;
    check_finite(WHAT, x)?;
    check_finite("t test mu0", &[mu0])?;
    let n = x.len();
    let m = mean_unchecked(x);
    let sd = variance_unchecked(x, m).sqrt();
    let se = sd / (n as f64).sqrt();
    let df = (n - 1) as f64;
    let diff = m - mu0;
    let t = if se > 0.0 {
        diff / se
    } else if diff == 0.0 {
        0.0
    } else {
        diff.signum() * f64::INFINITY
    };
    let p_value = crate::tdist::t_two_sided_p(t, df)?;
    let half = crate::tdist::t_critical(level, df)? * se;
    Ok(TTest {
        n,
        mean: m,
        sd,
        se,
        df,
        t,
        p_value,
        level,
        ci_low: m - half,
        ci_high: m + half,
    })
}

/// Paired t test of `mean(x − y) = 0` (two-sided, `scipy.stats.ttest_rel(x, y)`), with the
/// `level` confidence interval of the mean difference.
pub fn paired_t(x: &[f64], y: &[f64], level: f64) -> Result<TTest> {
    check_pair("paired t test", x, y)?;
    let d: Vec<f64> = x.iter().zip(y).map(|(a, b)| a - b).collect();
    one_sample_t(&d, 0.0, level)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{assert_close, Error};

    const X: [f64; 10] = [12.1, 3.4, -5.2, 8.8, 15.0, 0.7, 22.3, -1.9, 6.6, 9.4];
    const Y: [f64; 10] = [10.0, 4.1, -8.0, 2.5, 11.2, 1.5, 14.9, -4.4, 7.0, 3.3];

    /// `r = scipy.stats.ttest_rel(x, y)`; `r.confidence_interval(0.95)` (SciPy 1.17.1):
    /// t = 3.06345963538449, p = 0.01349592025738639, df = 9,
    /// CI = (0.7611623695944116, 5.05883763040559).
    #[test]
    fn paired_matches_scipy_ttest_rel() {
        let r = paired_t(&X, &Y, 0.95).unwrap();
        assert_eq!(r.n, 10);
        assert_eq!(r.df, 9.0);
        assert_close(r.t, 3.06345963538449, 1e-12);
        assert_close(r.p_value, 0.01349592025738639, 1e-9);
        assert_close(r.ci_low, 0.7611623695944116, 1e-9);
        assert_close(r.ci_high, 5.05883763040559, 1e-9);
    }

    /// `scipy.stats.ttest_1samp(x, 0.0)` (SciPy 1.17.1): t = 2.7263533747376423,
    /// p = 0.02336357003678869; and for 30 values drawn by NumPy's
    /// `default_rng(7).normal(0.8, 3.0, 30)` rounded to 4 decimals: t = −0.9654669072222644,
    /// p = 0.34229375822799585, CI (−1.3789805855911765, 0.4945605855911764).
    #[test]
    fn one_sample_matches_scipy_ttest_1samp() {
        let r = one_sample_t(&X, 0.0, 0.95).unwrap();
        assert_close(r.t, 2.7263533747376423, 1e-12);
        assert_close(r.p_value, 0.02336357003678869, 1e-9);
        let r = one_sample_t(&crate::wilcoxon::tests::D30, 0.0, 0.95).unwrap();
        assert_close(r.t, -0.9654669072222644, 1e-12);
        assert_close(r.p_value, 0.34229375822799585, 1e-9);
        assert_close(r.ci_low, -1.3789805855911765, 1e-9);
        assert_close(r.ci_high, 0.4945605855911764, 1e-9);
    }

    #[test]
    fn no_spread_is_reported_not_nan() {
        let same = one_sample_t(&[0.0; 5], 0.0, 0.95).unwrap();
        assert_eq!((same.t, same.p_value), (0.0, 1.0));
        let shifted = one_sample_t(&[2.0; 5], 0.0, 0.95).unwrap();
        assert_eq!((shifted.t, shifted.p_value), (f64::INFINITY, 0.0));
    }

    #[test]
    fn bad_input() {
        assert!(matches!(
            paired_t(&X, &Y[..3], 0.95),
            Err(Error::LengthMismatch {
                left: 10,
                right: 3,
                ..
            })
        ));
        assert!(matches!(
            one_sample_t(&[1.0], 0.0, 0.95),
            Err(Error::TooFew { .. })
        ));
        assert!(matches!(
            one_sample_t(&[1.0, f64::INFINITY], 0.0, 0.95),
            Err(Error::NotFinite { index: 1, .. })
        ));
    }
}
