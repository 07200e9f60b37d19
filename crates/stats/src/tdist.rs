//! Student-t and normal quantiles and tail probabilities, from `statrs` (its regularised
//! incomplete beta function and its inverse).

use crate::{Error, Result};
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

fn check_p(what: &'static str, p: f64) -> Result<()> {
    if p > 0.0 && p < 1.0 {
        Ok(())
    } else {
        Err(Error::Probability { what, value: p })
    }
}

fn check_df(what: &'static str, df: f64) -> Result<()> {
    if df > 0.0 && !df.is_nan() {
        Ok(())
    } else {
        Err(Error::DegreesOfFreedom { what, df })
    }
}

/// The standard Student-t distribution with `df` degrees of freedom (`df` may be fractional
/// or infinite, which gives the normal distribution).
fn students_t(df: f64) -> Result<StudentsT> {
    check_df("Student t", df)?;
    Ok(StudentsT::new(0.0, 1.0, df)?)
}

/// The `p` quantile of the standard Student-t distribution with `df` degrees of freedom
/// (`scipy.stats.t.ppf(p, df)`); `p` in (0, 1), `df > 0`.
pub fn t_quantile(p: f64, df: f64) -> Result<f64> {
    check_p("t quantile", p)?;
    Ok(students_t(df)?.inverse_cdf(p))
}

/// The two-sided critical value for a confidence `level` (e.g. 0.95):
/// `t_quantile((1 + level) / 2, df)`.
pub fn t_critical(level: f64, df: f64) -> Result<f64> {
    crate::check_level("t critical value", level)?;
    t_quantile(0.5 * (1.0 + level), df)
}

/// Two-sided p-value `2 · P(T > |t|)` of a t statistic with `df` degrees of freedom.
/// An infinite `t` gives 0; a NaN `t` is an error.
pub fn t_two_sided_p(t: f64, df: f64) -> Result<f64> {
    if t.is_nan() {
        return Err(Error::NotFinite {
            what: "t statistic",
            index: 0,
            value: t,
        });
    }
    let dist = students_t(df)?;
    Ok((2.0 * dist.sf(t.abs())).clamp(0.0, 1.0))
}

/// The `p` quantile of the standard normal distribution (`scipy.stats.norm.ppf(p)`).
pub fn normal_quantile(p: f64) -> Result<f64> {
    check_p("normal quantile", p)?;
    Ok(Normal::new(0.0, 1.0)?.inverse_cdf(p))
}

/// Two-sided p-value `2 · P(Z > |z|)` of a standard normal statistic; NaN is an error.
pub fn normal_two_sided_p(z: f64) -> Result<f64> {
    if z.is_nan() {
        return Err(Error::NotFinite {
            what: "z statistic",
            index: 0,
            value: z,
        });
    }
    Ok((2.0 * Normal::new(0.0, 1.0)?.sf(z.abs())).clamp(0.0, 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assert_close;

    /// `scipy.stats.t.ppf(p, df)`, SciPy 1.17.1.
    #[test]
    fn t_quantiles_match_scipy() {
        let cases = [
            (0.975, 1.0, 12.706204736174694),
            (0.975, 2.0, 4.302652729749462),
            (0.975, 5.0, 2.5705818356363146),
            (0.975, 10.0, 2.228138851986274),
            (0.975, 29.0, 2.045229642132703),
            (0.975, 30.0, 2.0422724563012378),
            (0.975, 100.0, 1.9839715185235518),
            (0.975, 1000.0, 1.9623390808264083),
            (0.05, 7.0, -1.8945786050900066),
            (0.995, 2.5, 7.163728138948783),
        ];
        for (p, df, want) in cases {
            assert_close(t_quantile(p, df).unwrap(), want, 1e-9);
        }
        assert_close(t_critical(0.95, 29.0).unwrap(), 2.045229642132703, 1e-9);
    }

    /// `2 * scipy.stats.t.sf(2.3, 12)` = 2 × 0.02009878685673031 and
    /// `2 * scipy.stats.t.cdf(-1.1, 4)` = 2 × 0.16654182477377696 (SciPy 1.17.1).
    #[test]
    fn t_tails_match_scipy() {
        assert_close(
            t_two_sided_p(2.3, 12.0).unwrap(),
            2.0 * 0.02009878685673031,
            1e-9,
        );
        assert_close(
            t_two_sided_p(-1.1, 4.0).unwrap(),
            2.0 * 0.16654182477377696,
            1e-9,
        );
        assert_eq!(t_two_sided_p(f64::INFINITY, 4.0).unwrap(), 0.0);
    }

    /// `scipy.stats.norm.ppf(0.975)` = 1.959963984540054 (SciPy 1.17.1).
    #[test]
    fn normal_quantile_matches_scipy() {
        assert_close(normal_quantile(0.975).unwrap(), 1.959963984540054, 1e-12);
        assert_close(normal_two_sided_p(1.959963984540054).unwrap(), 0.05, 1e-9);
    }

    #[test]
    fn bad_arguments_are_typed_errors() {
        assert!(matches!(
            t_quantile(1.0, 3.0),
            Err(Error::Probability { .. })
        ));
        assert!(matches!(
            t_quantile(f64::NAN, 3.0),
            Err(Error::Probability { .. })
        ));
        assert!(matches!(
            t_quantile(0.5, 0.0),
            Err(Error::DegreesOfFreedom { .. })
        ));
        assert!(matches!(
            t_quantile(0.5, f64::NAN),
            Err(Error::DegreesOfFreedom { .. })
        ));
        assert!(matches!(
            t_critical(1.5, 3.0),
            Err(Error::Probability { .. })
        ));
        assert!(matches!(
            t_two_sided_p(f64::NAN, 3.0),
            Err(Error::NotFinite { .. })
        ));
    }
}
