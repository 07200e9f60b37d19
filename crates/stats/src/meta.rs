//! Random-effects pooling of per-map effects (DerSimonian & Laird 1986).
//!
//! Each map `i` contributes an effect `yᵢ` (e.g. the mean paired difference of APE reduction
//! over its seeds) with a within-map variance `vᵢ` (the squared standard error of that mean).
//! With fixed-effect weights `wᵢ = 1/vᵢ`:
//!
//! * fixed-effect mean `ȳ_F = Σwᵢyᵢ / Σwᵢ`, Cochran's `Q = Σwᵢ(yᵢ − ȳ_F)²`, `df = k − 1`;
//! * between-map variance `τ² = max(0, (Q − df) / (Σwᵢ − Σwᵢ²/Σwᵢ))`;
//! * random-effects weights `wᵢ* = 1/(vᵢ + τ²)`, pooled effect `μ̂ = Σwᵢ*yᵢ / Σwᵢ*`,
//!   `SE(μ̂) = (Σwᵢ*)^(−1/2)`, the `level` interval `μ̂ ± z_{(1+level)/2}·SE` (normal, as
//!   statsmodels' `combine_effects(..., method_re="dl", use_t=False)`), and the two-sided
//!   p-value of `z = μ̂/SE`;
//! * `I² = max(0, (Q − df)/Q)`: the share of the spread between maps not explained by
//!   within-map noise (0 when `Q = 0`).

use crate::{check_finite, check_level, Error, Result};
use serde::{Deserialize, Serialize};

/// One map's (study's) effect and its within-map variance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Study {
    /// The effect estimate.
    pub effect: f64,
    /// Its variance (squared standard error), > 0.
    pub variance: f64,
}

impl Study {
    /// The mean of a sample (e.g. per-seed paired differences) with the variance of that mean,
    /// `s²/n`. Needs at least two finite values.
    pub fn from_sample(x: &[f64]) -> Result<Study> {
        crate::check_len("random-effects study", x, 2)?;
        check_finite("random-effects study", x)?;
        let m = crate::describe::mean_unchecked(x);
        let v = crate::describe::variance_unchecked(x, m) / x.len() as f64;
        Ok(Study {
            effect: m,
            variance: v,
        })
    }
}

/// The random-effects pooled estimate and its heterogeneity figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RandomEffects {
    /// Number of studies (maps).
    pub k: usize,
    /// Pooled effect `μ̂`.
    pub pooled: f64,
    /// Its standard error.
    pub se: f64,
    /// Confidence level of the interval.
    pub level: f64,
    /// Lower end of the interval.
    pub ci_low: f64,
    /// Upper end of the interval.
    pub ci_high: f64,
    /// `μ̂ / SE`.
    pub z: f64,
    /// Two-sided p-value of `μ̂ = 0` (normal).
    pub p_value: f64,
    /// Between-study variance τ² (DerSimonian–Laird, truncated at 0).
    pub tau2: f64,
    /// Cochran's Q.
    pub q: f64,
    /// Degrees of freedom of Q, `k − 1`.
    pub df: usize,
    /// I² in [0, 1].
    pub i2: f64,
    /// Fixed-effect (inverse-variance) pooled effect, for comparison.
    pub fixed: f64,
    /// Its standard error.
    pub fixed_se: f64,
}

/// DerSimonian–Laird random-effects pooling of `studies` at confidence `level` (module docs).
/// Needs at least one study; every effect finite and every variance finite and positive (a
/// map whose seeds all gave the same difference has no within-map variance: leave it out
/// and report it separately).
pub fn random_effects(studies: &[Study], level: f64) -> Result<RandomEffects> {
    const WHAT: &str = "random-effects pooling";
    check_level(WHAT, level)?;
    if studies.is_empty() {
        return Err(Error::TooFew {
            what: WHAT,
            need: 1,
            got: 0,
        });
    }
    let y: Vec<f64> = studies.iter().map(|s| s.effect).collect();
    check_finite(WHAT, &y)?;
    for (index, s) in studies.iter().enumerate() {
        if !(s.variance.is_finite() && s.variance > 0.0) {
            return Err(Error::Variance {
                what: WHAT,
                index,
                value: s.variance,
            });
        }
    }
    let k = studies.len();
    let w: Vec<f64> = studies.iter().map(|s| 1.0 / s.variance).collect();
    let sw: f64 = w.iter().sum();
    let sw2: f64 = w.iter().map(|x| x * x).sum();
    let fixed = w.iter().zip(&y).map(|(w, y)| w * y).sum::<f64>() / sw;
    let q: f64 = w.iter().zip(&y).map(|(w, y)| w * (y - fixed).powi(2)).sum();
    let df = k - 1;
    let c = sw - sw2 / sw;
    let tau2 = if c > 0.0 {
        ((q - df as f64) / c).max(0.0)
    } else {
        0.0
    };
    let ws: Vec<f64> = studies.iter().map(|s| 1.0 / (s.variance + tau2)).collect();
    let sws: f64 = ws.iter().sum();
    let pooled = ws.iter().zip(&y).map(|(w, y)| w * y).sum::<f64>() / sws;
    let se = sws.sqrt().recip();
    let zc = crate::tdist::normal_quantile(0.5 * (1.0 + level))?;
    let z = pooled / se;
    let i2 = if q > 0.0 {
        ((q - df as f64) / q).max(0.0)
    } else {
        0.0
    };
    Ok(RandomEffects {
        k,
        pooled,
        se,
        level,
        ci_low: pooled - zc * se,
        ci_high: pooled + zc * se,
        z,
        p_value: crate::tdist::normal_two_sided_p(z)?,
        tau2,
        q,
        df,
        i2,
        fixed,
        fixed_se: sw.sqrt().recip(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assert_close;

    /// Seven map effects (the per-map APE reductions of an earlier Table 2) with standard
    /// errors = CI half-width / 2.093. statsmodels 0.15.0
    /// `combine_effects(eff, se**2, method_re="dl", use_t=False)`: random effect
    /// 4.851776586380397, SE 4.696844802342115, CI (−4.353870, 14.057423), τ² =
    /// 96.23329559689729, I² = 0.6612049177150165, Q = 17.709820223875017, fixed effect
    /// 2.979429 (SE 2.502864); p = 0.30161028484802255 = `2*scipy.stats.norm.sf(z)`
    /// (SciPy 1.17.1).
    #[test]
    fn heterogeneous_maps_match_statsmodels() {
        let eff = [9.2, -0.0, 2.3, -3.6, 31.6, 14.3, -13.4];
        let half = [22.8, 8.1, 13.1, 16.1, 18.8, 17.3, 17.1];
        let studies: Vec<Study> = eff
            .iter()
            .zip(half)
            .map(|(&e, h)| Study {
                effect: e,
                variance: (h / 2.093f64).powi(2),
            })
            .collect();
        let r = random_effects(&studies, 0.95).unwrap();
        assert_eq!((r.k, r.df), (7, 6));
        assert_close(r.pooled, 4.851776586380397, 1e-12);
        assert_close(r.se, 4.696844802342115, 1e-12);
        assert_close(r.tau2, 96.23329559689729, 1e-12);
        assert_close(r.i2, 0.6612049177150165, 1e-12);
        assert_close(r.q, 17.709820223875017, 1e-12);
        assert_close(r.ci_low, -4.353870067184296, 1e-9);
        assert_close(r.ci_high, 14.057423239945091, 1e-9);
        assert_close(r.p_value, 0.30161028484802255, 1e-9);
        assert_close(r.fixed, 2.979428778653333, 1e-12);
        assert_close(r.fixed_se, 2.502864, 1e-6);
    }

    /// Homogeneous studies: Q < df, so τ² = 0 and the random-effects estimate is the fixed
    /// effect. Computed with NumPy 2.4.6 by the formulas of the module docs (statsmodels does
    /// not truncate τ² at 0): pooled 1.0653061224489793, SE 0.34992710611188255, CI
    /// (0.37946159725536366, 1.7511506476425949), Q = 0.10183673469387754,
    /// p = 0.002331714158103683.
    #[test]
    fn homogeneous_maps_truncate_tau2() {
        let studies: Vec<Study> = [(1.0, 0.5), (1.2, 0.4), (0.9, 0.6), (1.1, 0.5)]
            .iter()
            .map(|&(effect, variance)| Study { effect, variance })
            .collect();
        let r = random_effects(&studies, 0.95).unwrap();
        assert_eq!(r.tau2, 0.0);
        assert_eq!(r.i2, 0.0);
        assert_close(r.pooled, 1.0653061224489793, 1e-12);
        assert_close(r.se, 0.34992710611188255, 1e-12);
        assert_close(r.ci_low, 0.37946159725536366, 1e-9);
        assert_close(r.ci_high, 1.7511506476425949, 1e-9);
        assert_close(r.q, 0.10183673469387754, 1e-9);
        assert_close(r.p_value, 0.002331714158103683, 1e-8);
    }

    #[test]
    fn from_sample_and_bad_input() {
        let s = Study::from_sample(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_close(s.effect, 2.5, 1e-15);
        assert_close(s.variance, (5.0 / 3.0) / 4.0, 1e-15);
        assert!(matches!(
            random_effects(&[], 0.95),
            Err(Error::TooFew { .. })
        ));
        let zero = Study {
            effect: 1.0,
            variance: 0.0,
        };
        assert!(matches!(
            random_effects(&[s, zero], 0.95),
            Err(Error::Variance { index: 1, .. })
        ));
        let one = random_effects(&[s], 0.95).unwrap();
        assert_eq!((one.pooled, one.tau2, one.i2), (s.effect, 0.0, 0.0));
    }

    proptest::proptest! {
        /// The pooled effect is a weighted mean: it lies between the smallest and largest
        /// effect, and its interval contains it.
        #[test]
        fn pooled_is_between_the_effects(
            v in proptest::collection::vec((-50.0f64..50.0, 0.01f64..100.0), 1..12)
        ) {
            let studies: Vec<Study> =
                v.iter().map(|&(effect, variance)| Study { effect, variance }).collect();
            let r = random_effects(&studies, 0.95).unwrap();
            let lo = v.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
            let hi = v.iter().map(|s| s.0).fold(f64::NEG_INFINITY, f64::max);
            proptest::prop_assert!(r.pooled >= lo - 1e-9 && r.pooled <= hi + 1e-9);
            proptest::prop_assert!(r.ci_low <= r.pooled && r.pooled <= r.ci_high);
            proptest::prop_assert!(r.tau2 >= 0.0 && (0.0..=1.0).contains(&r.i2));
        }
    }
}
