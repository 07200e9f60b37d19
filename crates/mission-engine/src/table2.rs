//! Table 2 writers: Markdown (`table2.md`) and the HTML report (`report.html` with figures).

use crate::error::Result;
use crate::experiment::{Map, Missions, Paired, Pooled, Row, Summary};
use crate::output::put;
use maud::{html, Markup, PreEscaped, DOCTYPE};
use mission_data::{MissionConfig, MissionResult};
use outputs::OutDir;
use sim::world::{World, WorldParams};
use std::fmt::Write as _;

/// Index of the APE-reduction cell (bold) in [`figure_cells`].
const REDUCTION_CELL: usize = 8;

/// The figure cells of a row (uncertainty, length, APE, reduction in bold, length change,
/// re-plans, failed re-plans), shared by the Markdown and the HTML table.
fn figure_cells(r: &Row) -> [String; 12] {
    [
        r.unc_avg_without.fmt(4),
        r.unc_max_without.fmt(4),
        r.length_without_m.fmt(0),
        r.unc_avg_with.fmt(4),
        r.unc_max_with.fmt(4),
        r.length_with_m.fmt(0),
        r.ape_without_m.fmt(2),
        r.ape_with_m.fmt(2),
        format!("**{}**", r.ape_reduction_pct.fmt(1)),
        r.length_change_pct.fmt(1),
        format!("{:.1}", r.replans),
        r.failed_replans.to_string(),
    ]
}

/// Table 2 (and the pooled summary) as Markdown.
pub fn markdown(
    rows: &[Row],
    pooled: &[Pooled],
    paired: &[Paired],
    seeds: u64,
    config: &MissionConfig,
    missions: usize,
) -> String {
    let mut s = String::new();
    let o = &config.odometry;
    let _ = writeln!(
        s,
        "Means over {} seeds ± 95 % confidence half-widths (Student t). Uncertainty = D-opt of the \
         current pose's covariance (x, y, yaw); APE = mean online position error (m); reduction and \
         length change are paired per seed against `none`. {missions} missions. Odometry σ \
         {:?} per √m (x, y, yaw), heading bias {:e} rad/m; loop detection probability {}.\n",
        seeds, o.sigma_per_sqrt_m, o.heading_bias_rad_per_m, config.loops.detection_probability
    );
    let _ = writeln!(
        s,
        "| map | nodes | plan (m) | strategy | unc. avg w/o | unc. max w/o | length w/o (m) | unc. avg w/ | unc. max w/ | length w/ (m) | APE w/o (m) | APE w/ (m) | APE reduction (%) | length change (%) | re-plans | failed re-plans |"
    );
    let _ = writeln!(
        s,
        "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.0} | {} | {} |",
            r.map,
            r.nodes,
            r.plan_m,
            r.strategy,
            figure_cells(r).join(" | ")
        );
    }
    let _ = writeln!(s, "\nPooled over every map × seed:\n");
    let _ = writeln!(s, "| strategy | APE reduction (%) | length change (%) |");
    let _ = writeln!(s, "|---|---:|---:|");
    for p in pooled {
        let _ = writeln!(
            s,
            "| {} | **{}** | {} |",
            p.strategy,
            p.ape_reduction_pct.fmt(1),
            p.length_change_pct.fmt(1)
        );
    }
    if !paired.is_empty() {
        let _ = writeln!(
            s,
            "\nPaired per map × seed (difference of the two strategies' figures, percentage points):\n"
        );
        let _ = writeln!(
            s,
            "| comparison | APE reduction diff (pp) | length change diff (pp) |"
        );
        let _ = writeln!(s, "|---|---:|---:|");
        for p in paired {
            let _ = writeln!(
                s,
                "| {} − {} | **{}** | {} |",
                p.strategy,
                p.against,
                p.ape_reduction_diff_pct.fmt(1),
                p.length_change_diff_pct.fmt(1)
            );
        }
    }
    s
}

const CSS: &str =
    "body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;font-size:13px}\
td,th{border:1px solid #ccc;padding:3px 6px;text-align:right}th{background:#eee}\
td:first-child,td:nth-child(2){text-align:left}.row{display:flex;flex-wrap:wrap;gap:8px}\
.row figure{margin:0;flex:1 1 30%;min-width:320px}.row svg,.row img{width:100%;height:auto}";

const HEADERS: [&str; 14] = [
    "map",
    "strategy",
    "unc. avg w/o",
    "unc. max w/o",
    "length w/o (m)",
    "unc. avg w/",
    "unc. max w/",
    "length w/ (m)",
    "APE w/o (m)",
    "APE w/ (m)",
    "APE reduction (%)",
    "length change (%)",
    "re-plans",
    "failed re-plans",
];

fn figures_html(figs: &[report::plots::Figure]) -> Markup {
    html! {
        div.row {
            @for f in figs {
                figure { (PreEscaped(&f.svg)) figcaption { (f.title) } }
            }
        }
    }
}

/// The HTML report: Table 2, then per map the plots of seed 1 side by side, then the
/// per-mission drill-down of every map × seed ([`report::drilldown`]).
pub fn write_report(
    out: &mut OutDir,
    maps: &[Map],
    missions: &Missions,
    summary: &Summary,
    world_params: &WorldParams,
    strategies: usize,
) -> Result<()> {
    let seed = 1;
    let mut sections = Vec::with_capacity(maps.len());
    for (m, map) in maps.iter().enumerate() {
        let rs: Vec<&MissionResult> = (0..strategies).map(|k| missions.get(m, seed, k)).collect();
        let world = World::new(&map.graph, world_params, seed)?.view(&map.graph);
        let stem = report::plots::sanitize(&map.label);
        let curves = vec![
            report::plots::uncertainty_vs_distance(&rs)?,
            report::plots::ape_vs_distance(&rs)?,
        ];
        let routes = rs
            .iter()
            .map(|r| report::plots::route_map(Some(&map.graph), Some(&world), r))
            .collect::<Result<Vec<_>, _>>()?;
        for f in curves.iter().chain(&routes) {
            put(
                out,
                &format!("figures/{stem}_{}.svg", f.name),
                f.svg.as_bytes(),
            )?;
            put(out, &format!("figures/{stem}_{}.png", f.name), &f.png)?;
        }
        sections.push(html! {
            h2 { (map.label) " (seed " (seed) ")" }
            p {
                (map.graph.nodes.len()) " nodes, " (map.graph.edges.len()) " edges, global plan "
                (format!("{:.0}", map.plan.length_m)) " m."
            }
            (figures_html(&curves))
            (figures_html(&routes))
        });
    }
    // Every mission (map × seed), collapsed, its plots loaded on opening (report::drilldown).
    let seeds = missions.len() / (maps.len() * strategies).max(1);
    let groups: Vec<report::drilldown::Group<'_>> = (0..maps.len())
        .flat_map(|m| {
            (1..=seeds as u64).map(move |seed| report::drilldown::Group {
                map: maps[m].label.clone(),
                seed,
                missions: (0..strategies).map(|k| missions.get(m, seed, k)).collect(),
            })
        })
        .collect();
    let drill = report::drilldown::render(&groups, "figures/drill/")?;
    for f in &drill.files {
        put(out, &f.name, &f.bytes)?;
    }
    let page = html! {
        (DOCTYPE)
        html {
            head {
                meta charset="utf-8";
                title { "osm-alc experiment: Table 2" }
                style { (PreEscaped(CSS)) }
            }
            body {
                h1 { "Active loop closure: Table 2" }
                p {
                    (summary.missions) " missions in " (format!("{:.1}", summary.elapsed_s))
                    " s. Means ± 95 % CI half-widths over seeds; APE = mean online position \
                     error; reduction and length change paired per seed against "
                    code { "none" } "."
                }
                table {
                    tr { @for h in HEADERS { th { (h) } } }
                    @for r in &summary.rows {
                        tr {
                            td { (r.map) }
                            td { (r.strategy) }
                            @for (i, c) in figure_cells(r).iter().enumerate() {
                                @if i == REDUCTION_CELL {
                                    td { b { (c.trim_matches('*')) } }
                                } @else {
                                    td { (c) }
                                }
                            }
                        }
                    }
                }
                h2 { "Pooled" }
                table {
                    tr { th { "strategy" } th { "APE reduction (%)" } th { "length change (%)" } }
                    @for p in &summary.pooled {
                        tr {
                            td { (p.strategy) }
                            td { b { (p.ape_reduction_pct.fmt(1)) } }
                            td { (p.length_change_pct.fmt(1)) }
                        }
                    }
                }
                @for sec in sections { (sec) }
                (drill.html)
            }
        }
    };
    put(out, "report.html", page.into_string().as_bytes())?;
    Ok(())
}
