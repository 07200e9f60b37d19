//! Spearman's rank correlation ρ: Pearson's correlation of the average ranks
//! (`scipy.stats.spearmanr`), its p-value from the t approximation with `n − 2` degrees of
//! freedom (as SciPy), and a percentile bootstrap confidence interval over resampled pairs,
//! seeded (ChaCha8), so the interval is reproducible.

use crate::rank::average_ranks;
use crate::{check_finite, check_len, check_level, check_pair, Error, Result};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// Pearson correlation of two equal-length samples; `None` when either has no spread.
fn pearson(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    (sxx > 0.0 && syy > 0.0).then(|| (sxy / (sxx * syy).sqrt()).clamp(-1.0, 1.0))
}

fn rho_of(x: &[f64], y: &[f64]) -> Option<f64> {
    pearson(&average_ranks(x).0, &average_ranks(y).0)
}

fn check(x: &[f64], y: &[f64]) -> Result<()> {
    const WHAT: &str = "Spearman correlation";
    check_pair(WHAT, x, y)?;
    check_len(WHAT, x, 3)?;
    check_finite(WHAT, x)?;
    check_finite(WHAT, y)
}

/// Spearman's ρ of paired samples (at least 3 pairs, finite; neither sample constant).
pub fn spearman(x: &[f64], y: &[f64]) -> Result<f64> {
    check(x, y)?;
    rho_of(x, y).ok_or(Error::NoSpread {
        what: "Spearman correlation",
    })
}

/// Spearman's ρ with its p-value and a bootstrap confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpearmanCi {
    /// Number of pairs.
    pub n: usize,
    /// ρ of the sample.
    pub rho: f64,
    /// Two-sided p-value of ρ = 0 (t approximation, `t = ρ·√((n−2)/(1−ρ²))`, `n − 2` df).
    pub p_value: f64,
    /// Confidence level of the interval.
    pub level: f64,
    /// Lower percentile of the bootstrap distribution of ρ.
    pub ci_low: f64,
    /// Upper percentile.
    pub ci_high: f64,
    /// Resamples drawn.
    pub resamples: usize,
    /// Resamples left out because one side had no spread (ρ undefined).
    pub degenerate: usize,
    /// Seed of the resampling.
    pub seed: u64,
}

/// ρ of `x`, `y` with a `level` percentile bootstrap interval from `resamples` resamples of
/// the pairs (with replacement), drawn from a ChaCha8 stream seeded by `seed`. Percentiles
/// interpolate linearly between order statistics (NumPy's default `np.percentile`).
pub fn spearman_bootstrap(
    x: &[f64],
    y: &[f64],
    resamples: usize,
    level: f64,
    seed: u64,
) -> Result<SpearmanCi> {
    check_level("Spearman bootstrap", level)?;
    if resamples < 2 {
        return Err(Error::Parameter {
            what: "Spearman bootstrap resamples",
            value: resamples as f64,
            expected: "at least 2",
        });
    }
    let rho = spearman(x, y)?;
    let n = x.len();
    let df = (n - 2) as f64;
    let p_value = if rho.abs() >= 1.0 {
        0.0
    } else {
        crate::tdist::t_two_sided_p(rho * (df / (1.0 - rho * rho)).sqrt(), df)?
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (mut bx, mut by) = (vec![0.0; n], vec![0.0; n]);
    let mut boot = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        for i in 0..n {
            let k = rng.random_range(0..n);
            bx[i] = x[k];
            by[i] = y[k];
        }
        if let Some(r) = rho_of(&bx, &by) {
            boot.push(r);
        }
    }
    let degenerate = resamples - boot.len();
    if boot.len() < 2 {
        return Err(Error::NoSpread {
            what: "Spearman bootstrap (almost every resample is constant)",
        });
    }
    boot.sort_by(f64::total_cmp);
    let a = 0.5 * (1.0 - level);
    Ok(SpearmanCi {
        n,
        rho,
        p_value,
        level,
        ci_low: percentile(&boot, a),
        ci_high: percentile(&boot, 1.0 - a),
        resamples,
        degenerate,
        seed,
    })
}

/// The `q` quantile (0..=1) of sorted values, linear interpolation.
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let h = q * (sorted.len() - 1) as f64;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assert_close;

    const A: [f64; 12] = [
        0.31, 0.45, 0.12, 0.88, 0.45, 0.67, 0.23, 0.91, 0.55, 0.05, 0.72, 0.45,
    ];
    const B: [f64; 12] = [1.9, 2.4, 1.1, 3.8, 2.0, 3.1, 1.7, 3.3, 2.9, 0.8, 2.6, 2.4];

    /// `scipy.stats.spearmanr(A, B)` (ties in both): statistic 0.9665038284285544,
    /// p = 3.1392452572788077e-07 (SciPy 1.17.1).
    #[test]
    fn rho_and_p_match_scipy() {
        assert_close(spearman(&A, &B).unwrap(), 0.9665038284285544, 1e-12);
        let r = spearman_bootstrap(&A, &B, 2000, 0.95, 1).unwrap();
        assert_close(r.p_value, 3.1392452572788077e-07, 1e-6);
        assert!(r.ci_low <= r.rho && r.rho <= r.ci_high && r.ci_high <= 1.0);
        assert!(r.ci_low > 0.7, "{r:?}");
    }

    #[test]
    fn bootstrap_is_reproducible_and_seeded() {
        let a = spearman_bootstrap(&A, &B, 500, 0.95, 7).unwrap();
        let b = spearman_bootstrap(&A, &B, 500, 0.95, 7).unwrap();
        let c = spearman_bootstrap(&A, &B, 500, 0.95, 8).unwrap();
        assert_eq!(a, b);
        assert_ne!((a.ci_low, a.ci_high), (c.ci_low, c.ci_high));
    }

    #[test]
    fn percentile_interpolates_like_numpy() {
        // np.percentile([1, 2, 3, 4], [2.5, 50, 97.5]) = [1.075, 2.5, 3.925]
        let s = [1.0, 2.0, 3.0, 4.0];
        assert_close(percentile(&s, 0.025), 1.075, 1e-12);
        assert_close(percentile(&s, 0.5), 2.5, 1e-12);
        assert_close(percentile(&s, 0.975), 3.925, 1e-12);
    }

    #[test]
    fn bad_input() {
        assert!(matches!(
            spearman(&[1.0, 2.0], &[1.0, 2.0]),
            Err(Error::TooFew { .. })
        ));
        assert!(matches!(
            spearman(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]),
            Err(Error::NoSpread { .. })
        ));
        assert!(matches!(
            spearman(&A, &B[..5]),
            Err(Error::LengthMismatch { .. })
        ));
        assert!(matches!(
            spearman_bootstrap(&A, &B, 0, 0.95, 1),
            Err(Error::Parameter { .. })
        ));
    }

    proptest::proptest! {
        /// ρ is invariant under strictly increasing transforms and flips sign under a
        /// decreasing one.
        #[test]
        fn rank_invariance(v in proptest::collection::vec((-10.0f64..10.0, -10.0f64..10.0), 3..30)) {
            let x: Vec<f64> = v.iter().map(|p| p.0).collect();
            let y: Vec<f64> = v.iter().map(|p| p.1).collect();
            if let Ok(r) = spearman(&x, &y) {
                let ex: Vec<f64> = x.iter().map(|a| a.exp()).collect();
                let neg: Vec<f64> = y.iter().map(|b| -b).collect();
                proptest::prop_assert!((spearman(&ex, &y).unwrap() - r).abs() < 1e-9);
                proptest::prop_assert!((spearman(&x, &neg).unwrap() + r).abs() < 1e-9);
            }
        }
    }
}
