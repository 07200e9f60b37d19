//! The per-mission drill-down of an experiment report: one collapsible section per mission
//! (a map and a seed), with every strategy's figures in a table and its uncertainty and
//! online position error against travelled distance ([`crate::plots::drill`]).
//!
//! The plots are separate SVG files, loaded by the page only when a section is opened
//! (`<img loading="lazy">` inside a closed `<details>`), so a report of hundreds of missions
//! stays a small page.

use crate::plots::drill::{drill_svg, Quantity};
use crate::{OutputFile, Result};
use maud::{html, Markup};
use mission_data::MissionResult;

/// Points per line in a drill-down plot at most (about).
pub const MAX_POINTS: usize = 400;

/// One mission of an experiment: the runs of every strategy on one map with one seed.
#[derive(Debug, Clone)]
pub struct Group<'a> {
    /// The map's label.
    pub map: String,
    /// The seed.
    pub seed: u64,
    /// One result per strategy, in the report's strategy order (the first is the baseline).
    pub missions: Vec<&'a MissionResult>,
}

/// What [`render`] makes: the HTML section and the plot files it refers to.
#[derive(Debug, Clone)]
pub struct Drilldown {
    /// The section (a heading, then one `<details>` per group, grouped by map).
    pub html: Markup,
    /// The SVG files, named `{prefix}{map}_seed{seed}_{uncertainty|ape}.svg`.
    pub files: Vec<OutputFile>,
}

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{x:+.1}")
    } else {
        "–".into()
    }
}

/// The drill-down section of `groups`; plot files go under `prefix` (e.g. `figures/drill/`),
/// which the page links relative to itself.
pub fn render(groups: &[Group<'_>], prefix: &str) -> Result<Drilldown> {
    let mut files = Vec::with_capacity(2 * groups.len());
    let mut sections = Vec::with_capacity(groups.len());
    for g in groups {
        if g.missions.is_empty() {
            continue;
        }
        let stem = format!("{}_seed{}", crate::plots::sanitize(&g.map), g.seed);
        let unc = format!("{prefix}{stem}_uncertainty.svg");
        let ape = format!("{prefix}{stem}_ape.svg");
        files.push(OutputFile {
            name: unc.clone(),
            bytes: drill_svg(&g.missions, Quantity::Uncertainty, MAX_POINTS)?.into_bytes(),
        });
        files.push(OutputFile {
            name: ape.clone(),
            bytes: drill_svg(&g.missions, Quantity::OnlineError, MAX_POINTS)?.into_bytes(),
        });
        let base = g.missions[0];
        let b_ape = base.metrics.online_ape.mean;
        let b_len = base.metrics.length_m;
        let brief: Vec<String> = g
            .missions
            .iter()
            .map(|r| format!("{} {:.2} m", r.strategy, r.metrics.online_ape.mean))
            .collect();
        sections.push((
            g.map.clone(),
            html! {
                details {
                    summary { "seed " (g.seed) ": APE " (brief.join(", ")) }
                    table {
                        tr {
                            th { "strategy" } th { "driven (m)" } th { "length change (%)" }
                            th { "APE mean (m)" } th { "APE reduction (%)" } th { "APE max (m)" }
                            th { "unc. avg" } th { "unc. max" } th { "loop closures" }
                            th { "re-plans" } th { "failed re-plans" } th { "truncated" }
                        }
                        @for r in &g.missions {
                            @let m = &r.metrics;
                            tr {
                                td { (r.strategy) }
                                td { (format!("{:.0}", m.length_m)) }
                                td { (pct(100.0 * (m.length_m - b_len) / b_len)) }
                                td { (format!("{:.2}", m.online_ape.mean)) }
                                td { (pct(100.0 * (b_ape - m.online_ape.mean) / b_ape)) }
                                td { (format!("{:.2}", m.online_ape.max)) }
                                td { (format!("{:.3e}", m.avg_uncertainty_dopt)) }
                                td { (format!("{:.3e}", m.max_uncertainty_dopt)) }
                                td { (m.loop_closures) }
                                td { (m.replans) }
                                td { (m.failed_replans) }
                                td { (if m.truncated { "yes" } else { "no" }) }
                            }
                        }
                    }
                    div.row {
                        figure { img loading="lazy" src=(unc) alt="uncertainty against distance"; }
                        figure { img loading="lazy" src=(ape) alt="online error against distance"; }
                    }
                }
            },
        ));
    }
    let mut maps: Vec<&str> = Vec::new();
    for (m, _) in &sections {
        if !maps.contains(&m.as_str()) {
            maps.push(m);
        }
    }
    let html = html! {
        h2 { "Per-mission drill-down" }
        p {
            "Every mission (map × seed): each strategy's figures, and its uncertainty and online \
             position error against travelled distance (thinned to about " (MAX_POINTS)
            " points per line, peaks kept). Open a seed to load its plots."
        }
        @for map in &maps {
            h3 { (map) }
            @for (m, sec) in &sections {
                @if m.as_str() == *map { (sec) }
            }
        }
    };
    Ok(Drilldown { html, files })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thin_keeps_ends_and_peaks() {
        use crate::plots::drill::thin;
        let mut ks = Vec::new();
        let proto: mission_data::KeyframeRecord = serde_json::from_value(serde_json::json!({
            "index": 0, "time_s": 0.0, "travelled_m": 0.0, "true_pose": [0.0, 0.0, 0.0],
            "online_pose": [0.0, 0.0, 0.0], "online_error_m": 0.0, "final_error_m": 0.0,
            "uncertainty_dopt": 0.0, "uncertainty_trace": 0.0, "terrain_multiplier": 1.0,
            "edge": null, "z_m": 0.0
        }))
        .unwrap();
        for i in 0..1000 {
            let mut k = proto;
            k.travelled_m = i as f64;
            k.online_error_m = if i == 537 { 9.0 } else { (i % 10) as f64 * 0.1 };
            ks.push(k);
        }
        let t = thin(&ks, Quantity::OnlineError, 100);
        assert!(t.len() <= 102, "{}", t.len());
        assert_eq!(t.first().unwrap().0, 0.0);
        assert_eq!(t.last().unwrap().0, 999.0);
        assert!(t.iter().any(|p| p.1 == 9.0), "the peak survives");
        assert!(t.windows(2).all(|w| w[0].0 < w[1].0), "sorted by distance");
        // fewer keyframes than points: all kept
        assert_eq!(thin(&ks[..10], Quantity::OnlineError, 100).len(), 10);
    }
}
