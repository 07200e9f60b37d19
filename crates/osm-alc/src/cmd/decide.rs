//! Table 2's decision (the analysis plan of `docs/results/table2.md`): per map, a paired t
//! test and a Wilcoxon signed-rank test of the per-seed differences, Holm-corrected over the
//! maps, and a DerSimonian–Laird random-effects pooling over the maps — all from the `stats`
//! crate. Also the per-mission figures the tests are computed from (`missions.json`).

use serde::Serialize;
use std::fmt::Write as _;

/// One mission's figures, for re-analysis.
#[derive(Debug, Clone, Serialize)]
pub struct MissionRow {
    /// Map label.
    pub map: String,
    /// Strategy.
    pub strategy: String,
    /// Seed.
    pub seed: u64,
    /// Mean online APE, metres.
    pub ape_mean_m: f64,
    /// Trajectory length, metres.
    pub length_m: f64,
    /// Mean D-opt uncertainty.
    pub avg_uncertainty_dopt: f64,
    /// Plan replacements.
    pub replans: usize,
    /// Stopped by the travel guard.
    pub truncated: bool,
}

/// One comparison (e.g. `gated − paper`, APE reduction) over every map.
#[derive(Debug, Clone, Serialize)]
pub struct Decision {
    /// What is compared, e.g. `gated − paper`.
    pub comparison: String,
    /// The per-seed quantity, e.g. `APE reduction (pp)`.
    pub quantity: String,
    /// Map labels, in the order of `result.maps`.
    pub maps: Vec<String>,
    /// The tests and the pooling.
    pub result: stats::Comparison,
}

/// Run the tests on per-map, per-seed differences (each map at least two finite values).
pub fn decide(
    comparison: String,
    quantity: &str,
    maps: &[String],
    per_map: &[Vec<f64>],
) -> anyhow::Result<Decision> {
    let result = stats::compare_maps(per_map, 0.95)
        .map_err(|e| anyhow::anyhow!("statistics of {comparison} ({quantity}): {e}"))?;
    Ok(Decision {
        comparison,
        quantity: quantity.to_string(),
        maps: maps.to_vec(),
        result,
    })
}

fn p(v: f64) -> String {
    if v < 1e-4 {
        format!("{v:.1e}")
    } else {
        format!("{v:.4}")
    }
}

/// The decision tables as Markdown: per map, then pooled.
pub fn markdown(decisions: &[Decision]) -> String {
    let mut s = String::new();
    for d in decisions {
        let _ = writeln!(
            s,
            "\n**{}**, {} per seed: paired t (95 % CI) and Wilcoxon signed-rank per map, p-values \
             Holm-adjusted over the {} maps; verdict `+`/`−` when both tests are significant at \
             0.05 after the correction.\n",
            d.comparison,
            d.quantity,
            d.maps.len()
        );
        let _ = writeln!(
            s,
            "| map | n | mean diff | 95 % CI | t p (Holm) | Wilcoxon p (Holm) | verdict |"
        );
        let _ = writeln!(s, "|---|---:|---:|---|---:|---:|:---:|");
        for (m, r) in d.maps.iter().zip(&d.result.maps) {
            let verdict = match r.verdict(0.05) {
                Some(true) => "+",
                Some(false) => "−",
                None => "",
            };
            let _ = writeln!(
                s,
                "| {m} | {} | {:.2} | [{:.2}, {:.2}] | {} ({}) | {} ({}) | {verdict} |",
                r.t.n,
                r.t.mean,
                r.t.ci_low,
                r.t.ci_high,
                p(r.t.p_value),
                p(r.t_p_holm),
                p(r.wilcoxon.p_value),
                p(r.wilcoxon_p_holm),
            );
        }
        match &d.result.pooled {
            Some(re) => {
                let _ = writeln!(
                    s,
                    "| **pooled (random effects, {} maps)** | | **{:.2}** | **[{:.2}, {:.2}]** | {} | | τ² {:.2}, I² {:.0} % |",
                    re.k,
                    re.pooled,
                    re.ci_low,
                    re.ci_high,
                    p(re.p_value),
                    re.tau2,
                    100.0 * re.i2
                );
            }
            None => {
                let _ = writeln!(s, "| pooled | | no map with within-map variance | | | | |");
            }
        }
        if !d.result.not_pooled.is_empty() {
            let names: Vec<&str> = d
                .result
                .not_pooled
                .iter()
                .filter_map(|&i| d.maps.get(i).map(String::as_str))
                .collect();
            let _ = writeln!(
                s,
                "\nNot pooled (every seed gave the same difference): {}.",
                names.join(", ")
            );
        }
    }
    s
}
