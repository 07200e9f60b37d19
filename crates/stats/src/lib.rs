//! Statistics for paired experiments (Table 2 of the active-loop-closure study, Table 1's
//! summaries): what the experiment runner needs to say whether one strategy beats another.
//!
//! * [`describe`]: mean, sample standard deviation, mean with a Student-t confidence interval;
//! * [`tdist`]: Student-t and normal quantiles and tail probabilities (from `statrs`);
//! * [`ttest`]: one-sample and paired t tests with a confidence interval of the mean difference;
//! * [`mod@wilcoxon`]: the Wilcoxon signed-rank test, exact for small samples and by the normal
//!   approximation with tie correction otherwise, choosing the method as SciPy's
//!   `scipy.stats.wilcoxon` does by default;
//! * [`meta`]: random-effects pooling of per-map effects (DerSimonian–Laird: pooled effect, its
//!   standard error and confidence interval, τ², Cochran's Q, I²);
//! * [`mod@holm`]: the Holm (Holm–Bonferroni) step-down correction for testing several maps;
//! * [`mod@spearman`]: Spearman's ρ with its t-approximation p-value and a seeded percentile
//!   bootstrap confidence interval;
//! * [`compare`]: the per-map paired tests with Holm correction and the pooled effect, in one
//!   call (what Table 2 reports);
//! * [`rank`]: average ranks with tie groups (shared by the rank tests).
//!
//! Every function validates its input (length, finiteness, ranges) and returns a typed
//! [`Error`] naming what was wrong; none panics. Reference values in the unit tests were
//! computed with SciPy 1.17.1 and statsmodels 0.15.0 (the call is stated beside each test).
#![warn(missing_docs)]

pub mod compare;
pub mod describe;
pub mod holm;
pub mod meta;
pub mod rank;
pub mod spearman;
pub mod tdist;
pub mod ttest;
pub mod wilcoxon;

pub use compare::{compare_maps, Comparison, MapComparison};
pub use describe::{mean, mean_ci, sd, variance, MeanCi};
pub use holm::{holm, holm_reject};
pub use meta::{random_effects, RandomEffects, Study};
pub use spearman::{spearman, spearman_bootstrap, SpearmanCi};
pub use tdist::{normal_quantile, t_critical, t_quantile, t_two_sided_p};
pub use ttest::{one_sample_t, paired_t, TTest};
pub use wilcoxon::{wilcoxon, wilcoxon_paired, Method, Wilcoxon, WilcoxonOptions};

/// Errors of this crate. Each names the quantity (`what`) it was checking.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Too few values for the statistic.
    #[error("{what}: needs at least {need} values, got {got}")]
    TooFew {
        /// The statistic or input.
        what: &'static str,
        /// Minimum number of values.
        need: usize,
        /// Number given.
        got: usize,
    },
    /// A value is NaN or infinite.
    #[error("{what}: value #{index} is not finite ({value})")]
    NotFinite {
        /// The input.
        what: &'static str,
        /// Zero-based position of the value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// Two inputs that must pair up have different lengths.
    #[error("{what}: the inputs have different lengths ({left} and {right})")]
    LengthMismatch {
        /// The statistic.
        what: &'static str,
        /// Length of the first input.
        left: usize,
        /// Length of the second input.
        right: usize,
    },
    /// A probability or confidence level outside its open interval.
    #[error("{what}: {value} is not in (0, 1)")]
    Probability {
        /// The parameter.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// A p-value outside [0, 1].
    #[error("{what}: p-value #{index} = {value} is not in [0, 1]")]
    PValue {
        /// The input.
        what: &'static str,
        /// Zero-based position.
        index: usize,
        /// The value.
        value: f64,
    },
    /// Degrees of freedom that are not positive.
    #[error("{what}: degrees of freedom {df} must be positive")]
    DegreesOfFreedom {
        /// The statistic.
        what: &'static str,
        /// The degrees of freedom given.
        df: f64,
    },
    /// A variance that must be positive is not.
    #[error("{what}: variance #{index} = {value} must be positive")]
    Variance {
        /// The input.
        what: &'static str,
        /// Zero-based position.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A statistic is undefined because an input has no spread (e.g. a constant sample for a
    /// rank correlation).
    #[error("{what}: undefined, the input has no spread")]
    NoSpread {
        /// The statistic.
        what: &'static str,
    },
    /// A parameter of a procedure is out of range (e.g. zero bootstrap resamples).
    #[error("{what}: {value} is out of range ({expected})")]
    Parameter {
        /// The parameter.
        what: &'static str,
        /// The value given.
        value: f64,
        /// What is expected.
        expected: &'static str,
    },
    /// The Student-t distribution could not be built.
    #[error("Student t distribution: {0}")]
    StudentsT(#[from] statrs::distribution::StudentsTError),
    /// The normal distribution could not be built.
    #[error("normal distribution: {0}")]
    Normal(#[from] statrs::distribution::NormalError),
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Every value finite, else [`Error::NotFinite`] naming the first bad one.
pub(crate) fn check_finite(what: &'static str, x: &[f64]) -> Result<()> {
    match x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((index, &value)) => Err(Error::NotFinite { what, index, value }),
        None => Ok(()),
    }
}

/// At least `need` values, else [`Error::TooFew`].
pub(crate) fn check_len(what: &'static str, x: &[f64], need: usize) -> Result<()> {
    if x.len() < need {
        Err(Error::TooFew {
            what,
            need,
            got: x.len(),
        })
    } else {
        Ok(())
    }
}

/// A confidence level in (0, 1), else [`Error::Probability`].
pub(crate) fn check_level(what: &'static str, level: f64) -> Result<()> {
    if level > 0.0 && level < 1.0 {
        Ok(())
    } else {
        Err(Error::Probability { what, value: level })
    }
}

/// Equal lengths, else [`Error::LengthMismatch`].
pub(crate) fn check_pair(what: &'static str, x: &[f64], y: &[f64]) -> Result<()> {
    if x.len() == y.len() {
        Ok(())
    } else {
        Err(Error::LengthMismatch {
            what,
            left: x.len(),
            right: y.len(),
        })
    }
}

/// Assert that `got` equals `want` to a relative tolerance (tests only).
#[cfg(test)]
pub(crate) fn assert_close(got: f64, want: f64, rel: f64) {
    let tol = rel * want.abs().max(1e-300);
    assert!(
        (got - want).abs() <= tol,
        "got {got:e}, want {want:e} (relative tolerance {rel:e})"
    );
}
