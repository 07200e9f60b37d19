//! The Table 2 decision in one call: per map, a paired t test and a Wilcoxon signed-rank test
//! of the per-seed differences (strategy A − strategy B), both Holm-corrected over the maps,
//! and a DerSimonian–Laird random-effects pooling of the per-map mean differences.

use crate::meta::{random_effects, RandomEffects, Study};
use crate::ttest::{one_sample_t, TTest};
use crate::wilcoxon::{wilcoxon, Wilcoxon, WilcoxonOptions};
use crate::Result;
use serde::{Deserialize, Serialize};

/// One map's paired comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapComparison {
    /// Paired t test of the mean difference (with its confidence interval).
    pub t: TTest,
    /// Wilcoxon signed-rank test (SciPy defaults).
    pub wilcoxon: Wilcoxon,
    /// Holm-adjusted p-value of the t test over the maps.
    pub t_p_holm: f64,
    /// Holm-adjusted p-value of the Wilcoxon test over the maps.
    pub wilcoxon_p_holm: f64,
}

/// Every map's comparison and the pooled effect.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Per map, in the order given.
    pub maps: Vec<MapComparison>,
    /// Random-effects pooling over the maps with within-map variance (`None` when no map has
    /// any: every difference on every map identical).
    pub pooled: Option<RandomEffects>,
    /// Maps left out of the pooling because all their differences are equal (no within-map
    /// variance; their t test reports the difference itself).
    pub not_pooled: Vec<usize>,
}

impl MapComparison {
    /// Significantly positive / negative at family-wise level `alpha` by both tests after
    /// Holm's correction: `Some(true)` for a significant positive mean difference,
    /// `Some(false)` for a significant negative one, `None` otherwise.
    pub fn verdict(&self, alpha: f64) -> Option<bool> {
        let sig = self.t_p_holm <= alpha && self.wilcoxon_p_holm <= alpha;
        (sig && self.t.mean != 0.0).then_some(self.t.mean > 0.0)
    }
}

/// Compare per-seed differences on every map (each at least two finite values) at
/// confidence `level` (e.g. 0.95).
pub fn compare_maps(per_map: &[Vec<f64>], level: f64) -> Result<Comparison> {
    let mut tests = Vec::with_capacity(per_map.len());
    let mut studies = Vec::new();
    let mut not_pooled = Vec::new();
    for (i, d) in per_map.iter().enumerate() {
        let t = one_sample_t(d, 0.0, level)?;
        let w = wilcoxon(d, WilcoxonOptions::default())?;
        if t.sd > 0.0 {
            studies.push(Study::from_sample(d)?);
        } else {
            not_pooled.push(i);
        }
        tests.push((t, w));
    }
    let tp = crate::holm::holm(&tests.iter().map(|x| x.0.p_value).collect::<Vec<_>>())?;
    let wp = crate::holm::holm(&tests.iter().map(|x| x.1.p_value).collect::<Vec<_>>())?;
    let maps = tests
        .into_iter()
        .zip(tp.into_iter().zip(wp))
        .map(
            |((t, wilcoxon), (t_p_holm, wilcoxon_p_holm))| MapComparison {
                t,
                wilcoxon,
                t_p_holm,
                wilcoxon_p_holm,
            },
        )
        .collect();
    let pooled = if studies.is_empty() {
        None
    } else {
        Some(random_effects(&studies, level)?)
    };
    Ok(Comparison {
        maps,
        pooled,
        not_pooled,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Error;

    #[test]
    fn two_maps_one_clear_one_not() {
        let clear: Vec<f64> = (0..30).map(|i| 5.0 + (i % 7) as f64 * 0.3).collect();
        let noise: Vec<f64> = (0..30)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.1 } * (i as f64 + 1.0))
            .collect();
        let c = compare_maps(&[clear.clone(), noise.clone()], 0.95).unwrap();
        assert_eq!(c.maps.len(), 2);
        assert_eq!(c.maps[0].verdict(0.05), Some(true));
        assert_eq!(c.maps[1].verdict(0.05), None);
        // Holm never lowers a p-value.
        assert!(c.maps[0].t_p_holm >= c.maps[0].t.p_value);
        let pooled = c.pooled.unwrap();
        assert_eq!(pooled.k, 2);
        assert!(c.not_pooled.is_empty());
    }

    #[test]
    fn constant_map_is_not_pooled() {
        let c = compare_maps(&[vec![0.0; 10], vec![1.0, 2.0, 3.0]], 0.95).unwrap();
        assert_eq!(c.not_pooled, vec![0]);
        assert_eq!(c.pooled.unwrap().k, 1);
        assert_eq!(c.maps[0].verdict(0.05), None);
        let c = compare_maps(&[vec![0.0; 4]], 0.95).unwrap();
        assert!(c.pooled.is_none());
        assert!(matches!(
            compare_maps(&[vec![1.0]], 0.95),
            Err(Error::TooFew { .. })
        ));
    }
}
