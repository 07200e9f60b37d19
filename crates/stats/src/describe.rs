//! Mean, sample variance and standard deviation, and the mean with its Student-t confidence
//! interval.

use crate::{check_finite, check_len, check_level, Result};
use serde::{Deserialize, Serialize};

/// Arithmetic mean of a non-empty, finite sample.
pub fn mean(x: &[f64]) -> Result<f64> {
    check_len("mean", x, 1)?;
    check_finite("mean", x)?;
    Ok(mean_unchecked(x))
}

pub(crate) fn mean_unchecked(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sample variance (divisor `n − 1`, `numpy.var(x, ddof=1)`) of at least two finite values.
pub fn variance(x: &[f64]) -> Result<f64> {
    check_len("variance", x, 2)?;
    check_finite("variance", x)?;
    Ok(variance_unchecked(x, mean_unchecked(x)))
}

/// Two-pass sample variance around `m`.
pub(crate) fn variance_unchecked(x: &[f64], m: f64) -> f64 {
    x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64
}

/// Sample standard deviation (divisor `n − 1`).
pub fn sd(x: &[f64]) -> Result<f64> {
    variance(x).map(f64::sqrt)
}

/// A sample mean with its two-sided Student-t confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanCi {
    /// Sample size.
    pub n: usize,
    /// Sample mean.
    pub mean: f64,
    /// Sample standard deviation (`n − 1` divisor); `None` for a single value.
    pub sd: Option<f64>,
    /// Confidence level of the interval (e.g. 0.95).
    pub level: f64,
    /// Half-width `t_{(1+level)/2, n−1} · sd / √n`; `None` for a single value (undefined).
    pub half_width: Option<f64>,
}

impl MeanCi {
    /// Lower end of the interval (`None` for a single value).
    pub fn low(&self) -> Option<f64> {
        self.half_width.map(|h| self.mean - h)
    }
    /// Upper end of the interval (`None` for a single value).
    pub fn high(&self) -> Option<f64> {
        self.half_width.map(|h| self.mean + h)
    }
}

/// Mean of a non-empty finite sample with its Student-t confidence interval at `level`
/// (e.g. 0.95). A single value has a mean but no interval.
pub fn mean_ci(x: &[f64], level: f64) -> Result<MeanCi> {
    check_level("mean confidence interval", level)?;
    let m = mean(x)?;
    let n = x.len();
    if n == 1 {
        return Ok(MeanCi {
            n,
            mean: m,
            sd: None,
            level,
            half_width: None,
        });
    }
    let s = variance_unchecked(x, m).sqrt();
    let t = crate::tdist::t_critical(level, (n - 1) as f64)?;
    Ok(MeanCi {
        n,
        mean: m,
        sd: Some(s),
        level,
        half_width: Some(t * s / (n as f64).sqrt()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{assert_close, Error};

    const X: [f64; 10] = [12.1, 3.4, -5.2, 8.8, 15.0, 0.7, 22.3, -1.9, 6.6, 9.4];

    /// `x.mean()`, `x.std(ddof=1)` (NumPy 2.4.6) and
    /// `scipy.stats.ttest_1samp(x, 0).confidence_interval(0.95)` = (1.2122702286627982,
    /// 13.027729771337203) (SciPy 1.17.1).
    #[test]
    fn mean_sd_and_interval_match_numpy_and_scipy() {
        assert_close(mean(&X).unwrap(), 7.12, 1e-14);
        assert_close(sd(&X).unwrap(), 8.258436763563536, 1e-13);
        let ci = mean_ci(&X, 0.95).unwrap();
        assert_eq!(ci.n, 10);
        assert_close(ci.low().unwrap(), 1.2122702286627982, 1e-9);
        assert_close(ci.high().unwrap(), 13.027729771337203, 1e-9);
    }

    #[test]
    fn single_value_has_no_interval() {
        let ci = mean_ci(&[3.0], 0.95).unwrap();
        assert_eq!(ci.mean, 3.0);
        assert_eq!(ci.half_width, None);
        assert_eq!(ci.low(), None);
    }

    #[test]
    fn bad_input_is_named() {
        assert_eq!(
            mean(&[]),
            Err(Error::TooFew {
                what: "mean",
                need: 1,
                got: 0
            })
        );
        assert!(matches!(
            mean(&[1.0, f64::NAN]),
            Err(Error::NotFinite { index: 1, .. })
        ));
        assert!(matches!(variance(&[1.0]), Err(Error::TooFew { .. })));
        assert!(matches!(mean_ci(&X, 0.0), Err(Error::Probability { .. })));
    }
}
