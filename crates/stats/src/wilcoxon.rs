//! The Wilcoxon signed-rank test (two-sided), matching `scipy.stats.wilcoxon` (SciPy 1.17)
//! with its defaults `zero_method='wilcox'`, `correction=False`, `method='auto'`.
//!
//! Statistic: `r₊` (`r₋`), the sum of the average ranks of `|d|` over the positive (negative)
//! differences; zeros are dropped before ranking (`ZeroMethod::Wilcox`) or ranked and then
//! left out of both sums (`ZeroMethod::Pratt`). The reported statistic is `min(r₊, r₋)`.
//!
//! P-value, `Method::Auto` as SciPy decides:
//! * more than 50 differences (zeros included): the normal approximation;
//! * otherwise, no ties and no zeros: the exact null distribution of `r₊` (every `2ⁿ` sign
//!   assignment of the ranks `1..=n` equally likely), `p = min(1, 2·min(P(T ≤ r₊), P(T ≥ r₊)))`;
//! * otherwise, at most 13 differences: the exact sign-flip permutation distribution of `r₊`
//!   over the observed (tied) ranks, as SciPy's `permutation_test` enumerates it;
//! * otherwise: the normal approximation.
//!
//! Normal approximation: with `m` the number of ranked differences, `z = (r₊ − m(m+1)/4) / σ`,
//! `σ² = (m(m+1)(2m+1) − Σ(t³ − t)/2) / 24` over the tie groups `t` of non-zero `|d|` (the
//! tie correction); Pratt's zeros subtract their own share `z₀(z₀+1)/4` and
//! `z₀(z₀+1)(2z₀+1)/24` (Cureton 1967). With `correction` a continuity correction of
//! `0.5/σ` towards zero is applied. `p = 2·P(Z > |z|)`.
//!
//! When every difference is zero (Wilcox) nothing is ranked: the result has `p = 1` (no
//! evidence of a shift) where SciPy returns NaN.

use crate::rank::average_ranks;
use crate::{check_finite, check_len, check_pair, Error, Result};
use serde::{Deserialize, Serialize};

/// How zero differences are treated (SciPy's `zero_method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum ZeroMethod {
    /// Drop zeros before ranking (Wilcoxon's; SciPy's default).
    #[default]
    Wilcox,
    /// Rank zeros with the others, then leave them out of the rank sums (Pratt's).
    Pratt,
}

/// How the p-value is computed (SciPy's `method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Method {
    /// Choose as SciPy does (module docs).
    #[default]
    Auto,
    /// The exact null distribution of `r₊` for untied ranks `1..=m`; with ties or zeros the
    /// statistic is rounded conservatively as SciPy does (up for the lower tail, down for the
    /// upper).
    Exact,
    /// The normal approximation with tie correction.
    Asymptotic,
}

/// What was actually used for the p-value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum MethodUsed {
    /// Exact null distribution of untied ranks.
    Exact,
    /// Exact sign-flip permutation distribution of the observed ranks.
    Permutation,
    /// Normal approximation.
    Asymptotic,
}

/// Options of [`wilcoxon`]; the default is SciPy's default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct WilcoxonOptions {
    /// Treatment of zero differences.
    pub zero_method: ZeroMethod,
    /// Continuity correction of the normal approximation (SciPy's `correction`, default off).
    pub correction: bool,
    /// P-value method.
    pub method: Method,
}

/// Result of a two-sided Wilcoxon signed-rank test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Wilcoxon {
    /// Number of differences given (zeros included).
    pub n: usize,
    /// Number of zero differences.
    pub n_zero: usize,
    /// `min(r₊, r₋)`, SciPy's two-sided statistic.
    pub statistic: f64,
    /// Rank sum of the positive differences.
    pub r_plus: f64,
    /// Rank sum of the negative differences.
    pub r_minus: f64,
    /// The z statistic of the normal approximation (when it was used), `−|z|` as SciPy reports.
    pub z: Option<f64>,
    /// Two-sided p-value.
    pub p_value: f64,
    /// How the p-value was computed.
    pub method: MethodUsed,
}

/// Wilcoxon signed-rank test of the differences `d` (module docs).
pub fn wilcoxon(d: &[f64], opts: WilcoxonOptions) -> Result<Wilcoxon> {
    const WHAT: &str = "Wilcoxon signed-rank test";
    check_len(WHAT, d, 1)?;
    check_finite(WHAT, d)?;
    let n = d.len();
    let n_zero = d.iter().filter(|&&v| v == 0.0).count();
    // The values that are ranked, and which of them carry a sign.
    let ranked: Vec<f64> = match opts.zero_method {
        ZeroMethod::Wilcox => d.iter().filter(|&&v| v != 0.0).copied().collect(),
        ZeroMethod::Pratt => d.to_vec(),
    };
    let (ranks, mut ties) = average_ranks(&ranked.iter().map(|v| v.abs()).collect::<Vec<_>>());
    if opts.zero_method == ZeroMethod::Pratt && n_zero > 1 {
        // The zeros form the lowest tie group: not part of the tie correction.
        if let Some(pos) = ties.iter().position(|&t| t == n_zero) {
            ties.remove(pos);
        }
    }
    let has_ties = !ties.is_empty();
    let (mut r_plus, mut r_minus) = (0.0, 0.0);
    let mut signed_ranks = Vec::with_capacity(ranked.len());
    for (v, r) in ranked.iter().zip(&ranks) {
        if *v > 0.0 {
            r_plus += r;
            signed_ranks.push(*r);
        } else if *v < 0.0 {
            r_minus += r;
            signed_ranks.push(*r);
        }
    }
    let count = ranked.len();
    let mut result = Wilcoxon {
        n,
        n_zero,
        statistic: r_plus.min(r_minus),
        r_plus,
        r_minus,
        z: None,
        p_value: 1.0,
        method: MethodUsed::Asymptotic,
    };
    if signed_ranks.is_empty() {
        result.method = MethodUsed::Exact;
        return Ok(result);
    }
    let method = match opts.method {
        Method::Asymptotic => MethodUsed::Asymptotic,
        Method::Exact => MethodUsed::Exact,
        Method::Auto if n > 50 => MethodUsed::Asymptotic,
        Method::Auto if !(has_ties || n_zero > 0) => MethodUsed::Exact,
        Method::Auto if n <= 13 => MethodUsed::Permutation,
        Method::Auto => MethodUsed::Asymptotic,
    };
    result.method = method;
    match method {
        MethodUsed::Asymptotic => {
            let m = count as f64;
            let mut mn = m * (m + 1.0) * 0.25;
            let mut var = m * (m + 1.0) * (2.0 * m + 1.0);
            if opts.zero_method == ZeroMethod::Pratt {
                let z0 = n_zero as f64;
                mn -= z0 * (z0 + 1.0) * 0.25;
                var -= z0 * (z0 + 1.0) * (2.0 * z0 + 1.0);
            }
            let tie: f64 = ties.iter().map(|&t| (t as f64).powi(3) - t as f64).sum();
            let se = ((var - 0.5 * tie) / 24.0).sqrt();
            if se.is_nan() || se <= 0.0 {
                return Err(Error::NoSpread { what: WHAT });
            }
            let mut z = (r_plus - mn) / se;
            if opts.correction {
                z -= z.signum() * 0.5 / se;
            }
            result.z = Some(-z.abs());
            result.p_value = crate::tdist::normal_two_sided_p(z)?;
        }
        MethodUsed::Exact => {
            // Untied ranks 1..=count; a non-integral statistic is rounded conservatively.
            let weights: Vec<usize> = (1..=count).collect();
            let dist = subset_sum_distribution(&weights);
            let lower = cdf(&dist, r_plus.ceil() as usize);
            let upper = sf(&dist, r_plus.floor() as usize);
            result.p_value = (2.0 * lower.min(upper)).clamp(0.0, 1.0);
        }
        MethodUsed::Permutation => {
            // Ranks are multiples of 1/2: work on doubled ranks, exactly.
            let weights: Vec<usize> = signed_ranks.iter().map(|r| (2.0 * r) as usize).collect();
            let dist = subset_sum_distribution(&weights);
            let obs = (2.0 * r_plus).round() as usize;
            let lower = cdf(&dist, obs);
            let upper = sf(&dist, obs);
            result.p_value = (2.0 * lower.min(upper)).clamp(0.0, 1.0);
        }
    }
    Ok(result)
}

/// Wilcoxon signed-rank test of the paired differences `x − y` (`scipy.stats.wilcoxon(x, y)`).
pub fn wilcoxon_paired(x: &[f64], y: &[f64], opts: WilcoxonOptions) -> Result<Wilcoxon> {
    check_pair("Wilcoxon signed-rank test", x, y)?;
    let d: Vec<f64> = x.iter().zip(y).map(|(a, b)| a - b).collect();
    wilcoxon(&d, opts)
}

/// `P(S = s)` for `S` the sum of a uniformly random subset of `weights` (each included with
/// probability 1/2, independently): the null distribution of the signed-rank statistic.
/// O(len · Σweights) by dynamic programming.
fn subset_sum_distribution(weights: &[usize]) -> Vec<f64> {
    let total: usize = weights.iter().sum();
    let mut p = vec![0.0; total + 1];
    p[0] = 1.0;
    let mut reach = 0;
    for &w in weights {
        reach += w;
        for s in (0..=reach).rev() {
            let with = if s >= w { p[s - w] } else { 0.0 };
            p[s] = 0.5 * (p[s] + with);
        }
    }
    p
}

/// `P(S ≤ k)`.
fn cdf(dist: &[f64], k: usize) -> f64 {
    dist[..=k.min(dist.len() - 1)].iter().sum()
}

/// `P(S ≥ k)`.
fn sf(dist: &[f64], k: usize) -> f64 {
    dist.get(k..).map_or(0.0, |t| t.iter().sum())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::assert_close;

    /// NumPy 2.4.6 `np.round(np.random.default_rng(7).normal(0.8, 3.0, 30), 4)`.
    pub(crate) const D30: [f64; 30] = [
        0.8037, 1.6962, -0.0224, -1.8718, -0.564, -2.1749, 0.9804, 4.8206, -0.6766, -1.0614,
        2.2695, 1.8707, 1.1162, -1.9914, 0.7122, 2.8859, -3.2326, -0.5728, -4.9037, -3.0686,
        -4.7252, 0.0947, -3.0023, 1.6138, 1.2703, 0.2392, -6.7503, -0.8161, 0.6545, 1.1399,
    ];

    /// The next 60 draws of the same generator, `normal(0.5, 3.0, 60)`, rounded to 4 decimals.
    const D60: [f64; 60] = [
        -4.0904, -0.9333, -2.4356, -1.9265, 3.6827, -1.9226, 0.4024, 3.1532, -1.2508, 0.1649,
        0.8314, 0.6913, -3.1752, 0.7284, 4.5765, -4.1414, 3.0781, 0.8581, -1.4244, 6.5012, 2.7868,
        -3.0979, 0.7235, 2.2301, -0.0663, 2.5487, 0.3004, 2.5017, 4.8156, -1.527, 1.1094, -0.8899,
        0.8818, -3.0616, -1.2379, -0.0886, 3.1963, 3.9357, -3.4706, -1.8839, 2.4407, -5.4773,
        -0.8895, 0.2081, 4.271, 2.5682, -0.4816, -0.6057, -0.2506, 5.0706, -0.7841, -0.411, 1.5578,
        0.1377, -0.0919, -2.8422, 0.4654, -0.8307, 3.9984, 2.4593,
    ];

    /// NumPy 2.4.6 `np.round(np.random.default_rng(11).normal(0.9, 2.0, 50), 3)`.
    const D50: [f64; 50] = [
        0.968, 3.619, 3.349, -0.121, 0.304, -0.155, 2.039, 0.788, 2.394, -2.795, 4.033, 0.707,
        2.261, 0.627, 0.142, 1.826, 2.549, 0.495, 0.594, 2.271, -0.841, -2.129, 1.69, -0.441,
        -2.941, -0.728, -0.035, -1.486, -2.085, 0.973, 2.694, 0.434, -0.587, 1.67, 2.334, 0.3,
        1.989, 2.986, 0.486, -0.727, 1.595, 1.395, 3.098, -1.669, -0.423, -0.776, -2.568, 1.153,
        1.956, -0.578,
    ];

    /// Ties and two zeros, 20 values.
    const DT: [f64; 20] = [
        1.5, -2.0, 2.0, 3.0, 0.0, 4.5, -1.5, 2.0, 0.0, 6.0, 3.0, -0.5, 5.0, 2.5, 1.5, -3.0, 4.0,
        2.0, 0.5, 7.0,
    ];

    fn auto(d: &[f64]) -> Wilcoxon {
        wilcoxon(d, WilcoxonOptions::default()).unwrap()
    }

    /// `scipy.stats.wilcoxon(x, y)` for the ten pairs of `ttest::tests` (no ties, exact):
    /// statistic 6.0, p = 0.02734375 (SciPy 1.17.1).
    #[test]
    fn exact_small_sample_matches_scipy() {
        let x = [12.1, 3.4, -5.2, 8.8, 15.0, 0.7, 22.3, -1.9, 6.6, 9.4];
        let y = [10.0, 4.1, -8.0, 2.5, 11.2, 1.5, 14.9, -4.4, 7.0, 3.3];
        let w = wilcoxon_paired(&x, &y, WilcoxonOptions::default()).unwrap();
        assert_eq!(w.method, MethodUsed::Exact);
        assert_eq!(w.statistic, 6.0);
        assert_close(w.p_value, 0.02734375, 1e-12);
    }

    /// `scipy.stats.wilcoxon(D30)`: statistic 205.0, p = 0.583757072687149 (exact);
    /// `scipy.stats.wilcoxon(D50)`: 379.0, p = 0.01186723909238907 (exact, n = 50);
    /// `scipy.stats.wilcoxon(D30, method='asymptotic')`: p = 0.5716457836721114 (SciPy 1.17.1).
    #[test]
    fn exact_thirty_and_fifty_match_scipy() {
        let w = auto(&D30);
        assert_eq!(w.method, MethodUsed::Exact);
        assert_eq!(w.statistic, 205.0);
        assert_close(w.p_value, 0.583757072687149, 1e-10);
        let w = auto(&D50);
        assert_eq!(w.method, MethodUsed::Exact);
        assert_eq!(w.statistic, 379.0);
        assert_close(w.p_value, 0.01186723909238907, 1e-9);
        let opts = WilcoxonOptions {
            method: Method::Asymptotic,
            ..Default::default()
        };
        assert_close(
            wilcoxon(&D30, opts).unwrap().p_value,
            0.5716457836721114,
            1e-10,
        );
    }

    /// `scipy.stats.wilcoxon(D60)`: statistic 785.0, p = 0.3385630201651162 (n > 50: normal
    /// approximation); with `correction=True`: p = 0.3404241173188637 (SciPy 1.17.1).
    #[test]
    fn normal_approximation_matches_scipy() {
        let w = auto(&D60);
        assert_eq!(w.method, MethodUsed::Asymptotic);
        assert_eq!(w.statistic, 785.0);
        assert_close(w.p_value, 0.3385630201651162, 1e-10);
        let opts = WilcoxonOptions {
            correction: true,
            ..Default::default()
        };
        assert_close(
            wilcoxon(&D60, opts).unwrap().p_value,
            0.3404241173188637,
            1e-10,
        );
    }

    /// `scipy.stats.wilcoxon(DT)`: ties and zeros with n = 20 > 13, so the normal
    /// approximation with tie correction, zeros dropped: statistic 25.0,
    /// p = 0.008272252450997422; `correction=True`: 0.008820695607003406;
    /// `zero_method='pratt'`: 0.00832424720499991 (SciPy 1.17.1).
    #[test]
    fn ties_and_zeros_match_scipy() {
        let w = auto(&DT);
        assert_eq!(w.method, MethodUsed::Asymptotic);
        assert_eq!((w.n, w.n_zero), (20, 2));
        assert_eq!(w.statistic, 25.0);
        assert_close(w.p_value, 0.008272252450997422, 1e-10);
        let corr = WilcoxonOptions {
            correction: true,
            ..Default::default()
        };
        assert_close(
            wilcoxon(&DT, corr).unwrap().p_value,
            0.008820695607003406,
            1e-10,
        );
        let pratt = WilcoxonOptions {
            zero_method: ZeroMethod::Pratt,
            ..Default::default()
        };
        assert_close(
            wilcoxon(&DT, pratt).unwrap().p_value,
            0.00832424720499991,
            1e-10,
        );
    }

    /// Small samples with ties or zeros: SciPy enumerates all sign flips (permutation test).
    /// `scipy.stats.wilcoxon([1, -2, 2, 3, 4, -1, 5, 2])`: statistic 5.5, p = 0.1015625;
    /// `scipy.stats.wilcoxon([1.2, -0.4, 0, 2.2, 3.1, 0.9, -1.7, 2.8, 4.0, 0.6])`:
    /// statistic 6.0, p = 0.0546875 (SciPy 1.17.1).
    #[test]
    fn permutation_for_small_tied_samples_matches_scipy() {
        let w = auto(&[1.0, -2.0, 2.0, 3.0, 4.0, -1.0, 5.0, 2.0]);
        assert_eq!(w.method, MethodUsed::Permutation);
        assert_eq!(w.statistic, 5.5);
        assert_close(w.p_value, 0.1015625, 1e-12);
        let w = auto(&[1.2, -0.4, 0.0, 2.2, 3.1, 0.9, -1.7, 2.8, 4.0, 0.6]);
        assert_eq!(w.method, MethodUsed::Permutation);
        assert_eq!(w.statistic, 6.0);
        assert_close(w.p_value, 0.0546875, 1e-12);
    }

    #[test]
    fn degenerate_and_bad_input() {
        let w = auto(&[0.0, 0.0, 0.0]);
        assert_eq!((w.p_value, w.statistic), (1.0, 0.0));
        assert!(matches!(
            wilcoxon(&[], WilcoxonOptions::default()),
            Err(Error::TooFew { .. })
        ));
        assert!(matches!(
            wilcoxon(&[1.0, f64::NAN], WilcoxonOptions::default()),
            Err(Error::NotFinite { index: 1, .. })
        ));
        assert!(matches!(
            wilcoxon_paired(&[1.0], &[1.0, 2.0], WilcoxonOptions::default()),
            Err(Error::LengthMismatch { .. })
        ));
    }

    #[test]
    fn null_distribution_sums_to_one() {
        let d = subset_sum_distribution(&(1..=20).collect::<Vec<_>>());
        assert_close(d.iter().sum::<f64>(), 1.0, 1e-12);
        // Symmetric about n(n+1)/4.
        assert_close(d[10], d[210 - 10], 1e-15);
    }

    proptest::proptest! {
        /// Mirroring the differences swaps r₊ and r₋ and keeps the p-value.
        #[test]
        fn mirror_symmetry(v in proptest::collection::vec(-100.0f64..100.0, 1..40)) {
            let a = auto(&v);
            let m: Vec<f64> = v.iter().map(|x| -x).collect();
            let b = auto(&m);
            proptest::prop_assert!((a.p_value - b.p_value).abs() < 1e-12);
            proptest::prop_assert!((a.r_plus - b.r_minus).abs() < 1e-9);
            proptest::prop_assert!((0.0..=1.0).contains(&a.p_value));
        }
    }
}
