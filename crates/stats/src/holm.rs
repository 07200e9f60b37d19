//! The Holm (Holm–Bonferroni) step-down correction for `m` simultaneous tests (one per map):
//! with the p-values sorted `p₍₁₎ ≤ … ≤ p₍ₘ₎`, the adjusted value of the `j`-th is
//! `max_{i ≤ j} min(1, (m − i + 1)·p₍ᵢ₎)`; a test is rejected at family-wise level `α` when
//! its adjusted p-value is ≤ α. Same as statsmodels' `multipletests(p, method='holm')`.

use crate::{Error, Result};

/// Holm-adjusted p-values, in the order given. Every p-value must be in [0, 1].
pub fn holm(p: &[f64]) -> Result<Vec<f64>> {
    for (index, &value) in p.iter().enumerate() {
        if !(0.0..=1.0).contains(&value) {
            return Err(Error::PValue {
                what: "Holm correction",
                index,
                value,
            });
        }
    }
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]).then(a.cmp(&b)));
    let mut adj = vec![0.0; m];
    let mut running = 0.0f64;
    for (i, &k) in order.iter().enumerate() {
        running = running.max(((m - i) as f64 * p[k]).min(1.0));
        adj[k] = running;
    }
    Ok(adj)
}

/// Which hypotheses Holm's procedure rejects at family-wise level `alpha`.
pub fn holm_reject(p: &[f64], alpha: f64) -> Result<Vec<bool>> {
    crate::check_level("Holm correction alpha", alpha)?;
    Ok(holm(p)?.into_iter().map(|a| a <= alpha).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// statsmodels 0.15.0 `multipletests([0.01, 0.04, 0.03, 0.005, 0.2, 0.04], alpha=0.05,
    /// method='holm')`: adjusted [0.05, 0.12, 0.12, 0.03, 0.2, 0.12], reject
    /// [True, False, False, True, False, False].
    #[test]
    fn matches_statsmodels() {
        let p = [0.01, 0.04, 0.03, 0.005, 0.2, 0.04];
        let want = [0.05, 0.12, 0.12, 0.03, 0.2, 0.12];
        for (g, w) in holm(&p).unwrap().iter().zip(want) {
            assert!((g - w).abs() < 1e-12, "{g} vs {w}");
        }
        assert_eq!(
            holm_reject(&p, 0.05).unwrap(),
            vec![true, false, false, true, false, false]
        );
        assert!(holm(&[]).unwrap().is_empty());
    }

    #[test]
    fn bad_p_values() {
        assert!(matches!(
            holm(&[0.1, 1.5]),
            Err(Error::PValue { index: 1, .. })
        ));
        assert!(matches!(holm(&[f64::NAN]), Err(Error::PValue { .. })));
    }

    proptest::proptest! {
        /// Adjusted p-values are at least the raw ones, at most 1, and keep their order.
        #[test]
        fn adjusted_are_monotone(p in proptest::collection::vec(0.0f64..=1.0, 0..20)) {
            let a = holm(&p).unwrap();
            for i in 0..p.len() {
                proptest::prop_assert!(a[i] >= p[i] && a[i] <= 1.0);
                for j in 0..p.len() {
                    if p[i] < p[j] {
                        proptest::prop_assert!(a[i] <= a[j]);
                    }
                }
            }
        }
    }
}
