//! Table 2 writers: Markdown (`table2.md`) and the HTML report (`report.html` with figures).

use crate::error::Result;
use crate::experiment::{Map, Missions, Paired, Pooled, Row, Summary};
use crate::output::put;
use maud::{html, Markup, PreEscaped, DOCTYPE};
use mission_data::{MissionConfig, MissionResult};
use outputs::OutDir;
use serde::Serialize;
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
    let mut sections = Vec::with_capacity(maps.len());
    for (m, map) in maps.iter().enumerate() {
        // The experiment's first seed.
        let rs: Vec<&MissionResult> = (0..strategies).map(|k| missions.get(m, 1, k)).collect();
        let seed = rs[0].seed;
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
            put_figure(out, &format!("figures/{stem}_{}", f.name), &f.svg, &f.png)?;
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
            (1..=seeds as u64).map(move |i| report::drilldown::Group {
                map: maps[m].label.clone(),
                seed: missions.get(m, i, 0).seed,
                missions: (0..strategies).map(|k| missions.get(m, i, k)).collect(),
            })
        })
        .collect();
    let drill = report::drilldown::render(&groups, "figures/drill/")?;
    for f in &drill.files {
        put(out, &f.name, &f.bytes)?;
    }
    let decision = summary
        .decision
        .as_ref()
        .map(|d| decision_html(out, d))
        .transpose()?;
    let page = page(
        "osm-alc experiment: Table 2",
        "Active loop closure: Table 2",
        html! {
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
                @if let Some(d) = &decision { (d) }
                @for sec in sections { (sec) }
                (drill.html)
        },
    );
    put(out, "report.html", page.into_string().as_bytes())?;
    Ok(())
}

/// An HTML page of the report: `title`, a first heading `h1`, then `body`.
fn page(title: &str, h1: &str, body: Markup) -> Markup {
    html! {
        (DOCTYPE)
        html {
            head {
                meta charset="utf-8";
                title { (title) }
                style { (PreEscaped(CSS)) }
            }
            body {
                h1 { (h1) }
                (body)
            }
        }
    }
}

/// Write a figure as `STEM.svg` and `STEM.png`.
fn put_figure(out: &mut OutDir, stem: &str, svg: &str, png: &[u8]) -> Result<()> {
    put(out, &format!("{stem}.svg"), svg.as_bytes())?;
    put(out, &format!("{stem}.png"), png)?;
    Ok(())
}

// ---------------------------------------------------------------------------------------
// The decision tables of the pre-registered analysis plan (docs/results/table2.md).

/// Family-wise significance level of the per-map tests (Holm over the maps of a family).
pub const ALPHA: f64 = 0.05;

/// What a family compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// APE reduction against `none` (percent), or the difference of two strategies' APE
    /// reductions (percentage points).
    ApeReduction,
    /// Length change against `none` (percent), or the difference of two strategies' length
    /// changes (percentage points).
    LengthChange,
}

impl Quantity {
    fn describe(self, against_none: bool) -> &'static str {
        match (self, against_none) {
            (Quantity::ApeReduction, true) => "APE reduction (%)",
            (Quantity::ApeReduction, false) => "APE-reduction difference (pp)",
            (Quantity::LengthChange, true) => "length change (%)",
            (Quantity::LengthChange, false) => "length-change difference (pp)",
        }
    }
}

/// One map of a family: how many (map, seed) pairs entered, how many were dropped.
#[derive(Debug, Clone, Serialize)]
pub struct FamilyMap {
    /// Map label.
    pub map: String,
    /// Pairs tested.
    pub n: usize,
    /// Pairs dropped because a figure was not finite.
    pub dropped: usize,
}

/// One family of the analysis plan: `strategy` against `against` (`none`, or another ALC
/// strategy) on one quantity, per map and pooled.
#[derive(Debug, Clone, Serialize)]
pub struct Family {
    /// The strategy compared.
    pub strategy: String,
    /// What it is compared against (`none`: the quantity itself is tested against 0).
    pub against: String,
    /// The quantity.
    pub quantity: Quantity,
    /// The maps, in the order of the experiment.
    pub maps: Vec<FamilyMap>,
    /// Per-map tests (Holm-corrected) and the random-effects pooling; `None` with `error`
    /// set when the tests could not be computed (e.g. fewer than two seeds).
    pub comparison: Option<stats::Comparison>,
    /// Why `comparison` is missing.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl Family {
    /// `gated − paper: APE-reduction difference (pp)`, or `gated vs none: APE reduction (%)`.
    pub fn title(&self) -> String {
        let none = self.against == "none";
        if none {
            format!(
                "{} vs none: {}",
                self.strategy,
                self.quantity.describe(true)
            )
        } else {
            format!(
                "{} − {}: {}",
                self.strategy,
                self.against,
                self.quantity.describe(false)
            )
        }
    }

    /// Maps significantly below zero (both Holm-adjusted tests at [`ALPHA`]).
    pub fn significantly_negative(&self) -> Vec<String> {
        self.comparison
            .as_ref()
            .map(|c| {
                c.maps
                    .iter()
                    .zip(&self.maps)
                    .filter(|(t, _)| t.verdict(ALPHA) == Some(false))
                    .map(|(_, m)| m.map.clone())
                    .collect()
            })
            .unwrap_or_default()
    }
}

/// The three win criteria of the analysis plan for `strategy` against `against`.
#[derive(Debug, Clone, Serialize)]
pub struct Win {
    /// Ours.
    pub strategy: String,
    /// The re-planner it must beat.
    pub against: String,
    /// Pooled (random effects) APE-reduction gain over `against`, pp, with its 95 % interval.
    pub gain_pp: Option<[f64; 3]>,
    /// Criterion 1: the interval of `gain_pp` lies above zero.
    pub gain_above_zero: bool,
    /// Pooled (random effects) length-change difference to `against`, pp, with its interval.
    pub length_pp: Option<[f64; 3]>,
    /// Criterion 2: the pooled length-change difference is ≤ 0.
    pub length_not_more: bool,
    /// Maps on which `strategy` is significantly worse than `none` (APE reduction < 0, both
    /// Holm-adjusted tests).
    pub harmed_maps: Vec<String>,
    /// Criterion 3: no such map.
    pub no_harm: bool,
    /// All three.
    pub win: bool,
}

/// A mission stopped by the travel guard (it counts with the figures it reached).
#[derive(Debug, Clone, Serialize)]
pub struct Truncated {
    /// Map label.
    pub map: String,
    /// Strategy.
    pub strategy: String,
    /// Seed.
    pub seed: u64,
}

/// The decision tables of an experiment (`results.json` → `decision`).
#[derive(Debug, Clone, Serialize)]
pub struct Decision {
    /// Family-wise level of the per-map tests.
    pub alpha: f64,
    /// Every family, the primary comparisons first.
    pub families: Vec<Family>,
    /// The win criteria (when the experiment ran both `gated` and `paper`, or the
    /// strategies of [`choose_ours`]).
    pub win: Option<Win>,
    /// Missions stopped by the travel guard.
    pub truncated: Vec<Truncated>,
}

/// Our strategies, most recent first: the first that ran is "ours" in the decision tables.
pub const OURS: [&str; 1] = ["gated"];

/// Ours and what its own contribution is measured against: `gated` against its ablation
/// without the gate.
pub const ABLATIONS: [(&str, &str); 1] = [("gated", "gated-nogate")];

/// Ours and the re-planner it must beat: the first of [`OURS`] that ran and `paper` when both
/// ran, otherwise the last strategy and the first ALC one (`None` with fewer than two ALC
/// strategies).
pub fn choose_ours(strategies: &[String]) -> Option<(usize, usize)> {
    let find = |n: &str| strategies.iter().position(|s| s == n).filter(|&i| i > 0);
    match (OURS.iter().find_map(|o| find(o)), find("paper")) {
        (Some(g), Some(p)) => Some((g, p)),
        _ if strategies.len() >= 3 => Some((strategies.len() - 1, 1)),
        _ => None,
    }
}

/// The index of the ablation of strategy `ours` ([`ABLATIONS`]) when it ran.
fn ablation_of(strategies: &[String], ours: usize) -> Option<usize> {
    let (_, abl) = ABLATIONS.iter().find(|(o, _)| *o == strategies[ours])?;
    strategies.iter().position(|s| s == abl).filter(|&a| a > 0)
}

/// The families of the analysis plan for these strategies (index 0 is `none`), as
/// `(strategy, against, quantity)`: ours − the re-planner (APE, length), ours vs `none` (APE,
/// length), ours − its ablation ([`ABLATIONS`]) (APE, length) when it ran, then for context
/// every other strategy vs `none` (APE, length), `resistance − paper` and any other strategy
/// against the re-planner (APE).
pub fn families(strategies: &[String]) -> Vec<(usize, usize, Quantity)> {
    use Quantity::{ApeReduction as A, LengthChange as L};
    let mut f: Vec<(usize, usize, Quantity)> = Vec::new();
    let mut add = |x: (usize, usize, Quantity)| {
        if x.0 != x.1 && !f.contains(&x) {
            f.push(x);
        }
    };
    let find = |n: &str| strategies.iter().position(|s| s == n);
    let ours = choose_ours(strategies);
    if let Some((ours, base)) = ours {
        for against in [Some(base), Some(0), ablation_of(strategies, ours)]
            .into_iter()
            .flatten()
        {
            add((ours, against, A));
            add((ours, against, L));
        }
    }
    for k in 1..strategies.len() {
        add((k, 0, A));
        add((k, 0, L));
    }
    if let Some((ours, base)) = ours {
        if let (Some(r), Some(p)) = (find("resistance"), find("paper")) {
            add((r, p, A));
        }
        for k in (1..strategies.len()).filter(|&k| k != ours) {
            add((k, base, A));
        }
    }
    f
}

/// The family of `strategy` against `against` for quantity `q`, if it was computed.
pub fn family<'a>(
    families: &'a [Family],
    strategy: &str,
    against: &str,
    q: Quantity,
) -> Option<&'a Family> {
    families
        .iter()
        .find(|f| f.strategy == strategy && f.against == against && f.quantity == q)
}

/// Per map, the per-seed values of a family (non-finite pairs dropped and counted).
fn family_values(
    maps: &[Map],
    seeds: u64,
    missions: &Missions,
    (k, against, q): (usize, usize, Quantity),
) -> (Vec<Vec<f64>>, Vec<FamilyMap>) {
    use crate::experiment::{length_change, reduction};
    let f = match q {
        Quantity::ApeReduction => reduction,
        Quantity::LengthChange => length_change,
    };
    let mut values = Vec::with_capacity(maps.len());
    let mut info = Vec::with_capacity(maps.len());
    for (m, map) in maps.iter().enumerate() {
        let mut v = Vec::with_capacity(seeds as usize);
        let mut dropped = 0;
        for s in 1..=seeds {
            let b = missions.get(m, s, 0);
            let x = f(b, missions.get(m, s, k));
            let x = if against == 0 {
                x
            } else {
                x - f(b, missions.get(m, s, against))
            };
            if x.is_finite() {
                v.push(x);
            } else {
                dropped += 1;
            }
        }
        info.push(FamilyMap {
            map: map.label.clone(),
            n: v.len(),
            dropped,
        });
        values.push(v);
    }
    (values, info)
}

/// The decision tables of the analysis plan from the missions.
pub fn decide(maps: &[Map], strategies: &[String], seeds: u64, missions: &Missions) -> Decision {
    let mut fams = Vec::new();
    for spec in families(strategies) {
        let (values, info) = family_values(maps, seeds, missions, spec);
        let (comparison, error) = match stats::compare_maps(&values, 0.95) {
            Ok(c) => (Some(c), None),
            Err(e) => (None, Some(e.to_string())),
        };
        fams.push(Family {
            strategy: strategies[spec.0].clone(),
            against: strategies[spec.1].clone(),
            quantity: spec.2,
            maps: info,
            comparison,
            error,
        });
    }
    let win = choose_ours(strategies).map(|(ours, base)| {
        let find =
            |against: usize, q: Quantity| family(&fams, &strategies[ours], &strategies[against], q);
        let pooled = |f: Option<&Family>| {
            f.and_then(|f| f.comparison.as_ref())
                .and_then(|c| c.pooled)
                .map(|p| [p.pooled, p.ci_low, p.ci_high])
        };
        let gain_pp = pooled(find(base, Quantity::ApeReduction));
        let length_pp = pooled(find(base, Quantity::LengthChange));
        let harm = find(0, Quantity::ApeReduction);
        let harmed_maps = harm.map(Family::significantly_negative).unwrap_or_default();
        let no_harm = harm.is_some_and(|f| f.comparison.is_some()) && harmed_maps.is_empty();
        let gain_above_zero = gain_pp.is_some_and(|g| g[1] > 0.0);
        let length_not_more = length_pp.is_some_and(|l| l[0] <= 0.0);
        Win {
            strategy: strategies[ours].clone(),
            against: strategies[base].clone(),
            gain_pp,
            gain_above_zero,
            length_pp,
            length_not_more,
            harmed_maps,
            no_harm,
            win: gain_above_zero && length_not_more && no_harm,
        }
    });
    let mut truncated = Vec::new();
    for (m, map) in maps.iter().enumerate() {
        for s in 1..=seeds {
            for (k, name) in strategies.iter().enumerate() {
                let r = missions.get(m, s, k);
                if r.metrics.truncated {
                    truncated.push(Truncated {
                        map: map.label.clone(),
                        strategy: name.clone(),
                        seed: r.seed,
                    });
                }
            }
        }
    }
    Decision {
        alpha: ALPHA,
        families: fams,
        win,
        truncated,
    }
}

/// A p-value for the tables: 3 significant digits, `< 1e-4` below.
fn fmt_p(p: f64) -> String {
    if p < 1e-4 {
        "< 0.0001".into()
    } else {
        format!("{p:.4}")
    }
}

fn yes(b: bool) -> &'static str {
    if b {
        "**yes**"
    } else {
        "**no**"
    }
}

/// The decision tables as Markdown (appended to `table2.md`).
pub fn decision_markdown(d: &Decision) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n## Decision tables (analysis plan of docs/results/table2.md)\n\n\
         Per map: mean of the per-seed paired differences with its 95 % Student-t interval, the \
         two-sided paired t test and the Wilcoxon signed-rank test (SciPy defaults), each \
         Holm-adjusted over the maps of the family; `+` / `−` marks a map where **both** \
         adjusted p-values are ≤ {}. Pooled: DerSimonian–Laird random effects over the maps \
         (within-map variance s²/n; 95 % normal interval), τ² and I².",
        d.alpha
    );
    if let Some(w) = &d.win {
        let iv = |x: &Option<[f64; 3]>| {
            x.map_or("not computed".to_string(), |v| {
                format!("{:.2} [{:.2}, {:.2}]", v[0], v[1], v[2])
            })
        };
        let _ = writeln!(
            s,
            "\n### Win criteria: `{}` against `{}`\n",
            w.strategy, w.against
        );
        let _ = writeln!(s, "| criterion | figure | met |\n|---|---|---|");
        let _ = writeln!(
            s,
            "| 1. pooled `{0} − {1}` APE-reduction gain, 95 % CI above 0 | {2} pp | {3} |",
            w.strategy,
            w.against,
            iv(&w.gain_pp),
            yes(w.gain_above_zero)
        );
        let _ = writeln!(
            s,
            "| 2. pooled `{0} − {1}` length change ≤ 0 | {2} pp | {3} |",
            w.strategy,
            w.against,
            iv(&w.length_pp),
            yes(w.length_not_more)
        );
        let harmed = if w.harmed_maps.is_empty() {
            "none".to_string()
        } else {
            w.harmed_maps.join(", ")
        };
        let _ = writeln!(
            s,
            "| 3. no map where `{}` is significantly worse than `none` | maps worse: {harmed} | {} |",
            w.strategy,
            yes(w.no_harm)
        );
        let _ = writeln!(
            s,
            "\n**Verdict: {}.**",
            if w.win {
                "all three criteria are met; the claim is supported"
            } else {
                "not all criteria are met; the claim is not supported"
            }
        );
    }
    for f in &d.families {
        let _ = writeln!(s, "\n### {}\n", f.title());
        let Some(c) = &f.comparison else {
            let _ = writeln!(
                s,
                "Not computed: {}.",
                f.error.as_deref().unwrap_or("unknown")
            );
            continue;
        };
        let _ = writeln!(
            s,
            "| map | n | mean [95 % CI] | t p | t p (Holm) | Wilcoxon stat. | W p | W p (Holm) | sig. |"
        );
        let _ = writeln!(s, "|---|---:|---|---:|---:|---:|---:|---:|:-:|");
        for (m, t) in f.maps.iter().zip(&c.maps) {
            let sig = match t.verdict(d.alpha) {
                Some(true) => "+",
                Some(false) => "−",
                None => "",
            };
            let _ = writeln!(
                s,
                "| {} | {} | {:.2} [{:.2}, {:.2}] | {} | {} | {} | {} | {} | {sig} |",
                m.map,
                m.n,
                t.t.mean,
                t.t.ci_low,
                t.t.ci_high,
                fmt_p(t.t.p_value),
                fmt_p(t.t_p_holm),
                t.wilcoxon.statistic,
                fmt_p(t.wilcoxon.p_value),
                fmt_p(t.wilcoxon_p_holm),
            );
        }
        match &c.pooled {
            Some(p) => {
                let _ = writeln!(
                    s,
                    "| **pooled, random effects ({} maps)** | | **{:.2} [{:.2}, {:.2}]** | z p {} | | | | | τ² = {:.2}, I² = {:.0} % |",
                    p.k,
                    p.pooled,
                    p.ci_low,
                    p.ci_high,
                    fmt_p(p.p_value),
                    p.tau2,
                    100.0 * p.i2
                );
            }
            None => {
                let _ = writeln!(s, "\nNo map has within-map variance: nothing pooled.");
            }
        }
        if !c.not_pooled.is_empty() {
            let names: Vec<&str> = c
                .not_pooled
                .iter()
                .filter_map(|&i| f.maps.get(i).map(|m| m.map.as_str()))
                .collect();
            let _ = writeln!(
                s,
                "\nNot pooled (every seed gave the same difference): {}.",
                names.join(", ")
            );
        }
        let dropped: usize = f.maps.iter().map(|m| m.dropped).sum();
        if dropped > 0 {
            let _ = writeln!(s, "\nPairs dropped (a figure not finite): {dropped}.");
        }
    }
    if d.truncated.is_empty() {
        let _ = writeln!(s, "\nMissions stopped by the travel guard: none.");
    } else {
        let list: Vec<String> = d
            .truncated
            .iter()
            .map(|t| format!("{} / {} / seed {}", t.map, t.strategy, t.seed))
            .collect();
        let _ = writeln!(
            s,
            "\nMissions stopped by the travel guard ({}; counted with the figures they reached): {}.",
            list.len(),
            list.join("; ")
        );
    }
    s
}

/// The forest plot of a family: per map the mean difference with its 95 % t interval
/// (green / red where both Holm-adjusted tests find it positive / negative), and the pooled
/// random-effects estimate as a diamond.
pub fn forest_of(f: &Family) -> Option<report::decision_plots::Forest> {
    use report::decision_plots::{Forest, ForestRow};
    let c = f.comparison.as_ref()?;
    let rows = f
        .maps
        .iter()
        .zip(&c.maps)
        .map(|(m, t)| ForestRow {
            label: m.map.clone(),
            mean: t.t.mean,
            low: t.t.ci_low,
            high: t.t.ci_high,
            significant: t.verdict(ALPHA),
        })
        .collect();
    let pooled = c.pooled.map(|p| ForestRow {
        label: format!("pooled, random effects ({} maps)", p.k),
        mean: p.pooled,
        low: p.ci_low,
        high: p.ci_high,
        significant: (p.ci_low > 0.0 || p.ci_high < 0.0).then_some(p.pooled > 0.0),
    });
    let name = format!(
        "forest_{}_{}_{}",
        report::plots::sanitize(&f.strategy),
        report::plots::sanitize(&f.against),
        match f.quantity {
            Quantity::ApeReduction => "ape",
            Quantity::LengthChange => "length",
        }
    );
    Some(Forest {
        name,
        title: f.title(),
        x_label: if f.against == "none" {
            f.quantity.describe(true).to_string()
        } else {
            f.quantity.describe(false).to_string()
        },
        rows,
        pooled,
    })
}

/// The families drawn as forest plots in the report: ours − the re-planner and ours vs `none`
/// (APE), ours − the ablation (APE), ours − the re-planner (length).
fn forest_families(d: &Decision) -> Vec<&Family> {
    let Some(w) = &d.win else {
        return d.families.iter().take(2).collect();
    };
    let pick = |against: &str, q: Quantity| family(&d.families, &w.strategy, against, q);
    let ablation = ABLATIONS
        .iter()
        .find(|(o, _)| *o == w.strategy)
        .map_or("gated-nogate", |(_, a)| a);
    [
        pick(&w.against, Quantity::ApeReduction),
        pick("none", Quantity::ApeReduction),
        pick(ablation, Quantity::ApeReduction),
        pick(&w.against, Quantity::LengthChange),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// The decision section of the report: the win criteria and the forest plots (written as
/// files under `figures/` too).
fn decision_html(out: &mut OutDir, d: &Decision) -> Result<Markup> {
    let mut figs = Vec::new();
    for f in forest_families(d) {
        if let Some(forest) = forest_of(f) {
            let fig = report::decision_plots::forest_plot(&forest)?;
            put_figure(out, &format!("figures/{}", fig.name), &fig.svg, &fig.png)?;
            figs.push(fig);
        }
    }
    let iv = |x: &Option<[f64; 3]>| {
        x.map_or("not computed".to_string(), |v| {
            format!("{:.2} [{:.2}, {:.2}]", v[0], v[1], v[2])
        })
    };
    Ok(html! {
        h2 { "Decision" }
        @if let Some(w) = &d.win {
            table {
                tr { th { "criterion" } th { "figure" } th { "met" } }
                tr {
                    td { "1. pooled " code { (w.strategy) " − " (w.against) } " APE-reduction gain, 95 % CI above 0" }
                    td { (iv(&w.gain_pp)) " pp" }
                    td { b { (if w.gain_above_zero { "yes" } else { "no" }) } }
                }
                tr {
                    td { "2. pooled " code { (w.strategy) " − " (w.against) } " length change ≤ 0" }
                    td { (iv(&w.length_pp)) " pp" }
                    td { b { (if w.length_not_more { "yes" } else { "no" }) } }
                }
                tr {
                    td { "3. no map where " code { (w.strategy) } " is significantly worse than " code { "none" } }
                    td { "maps worse: " (if w.harmed_maps.is_empty() { "none".to_string() } else { w.harmed_maps.join(", ") }) }
                    td { b { (if w.no_harm { "yes" } else { "no" }) } }
                }
            }
            p { b { (if w.win { "All three criteria are met." } else { "Not all criteria are met: the claim is not supported." }) } }
        }
        p {
            "Forest plots: per map the mean of the per-seed paired differences with its 95 % \
             Student-t interval (green / red: both Holm-adjusted tests, t and Wilcoxon, \
             significant at " (d.alpha) "), the diamond the DerSimonian–Laird random-effects \
             pooled estimate with its 95 % interval. The full tables are in table2.md."
        }
        @for f in &figs {
            figure { (PreEscaped(&f.svg)) figcaption { (f.title) } }
        }
    })
}

/// Text of a pooled estimate: `m [lo, hi]`, or `n/a`.
fn pooled_text(f: Option<&Family>) -> (f64, String) {
    match f.and_then(|f| f.comparison.as_ref()).and_then(|c| c.pooled) {
        Some(p) => (
            p.pooled,
            format!("{:.1} [{:.1}, {:.1}]", p.pooled, p.ci_low, p.ci_high),
        ),
        None => (f64::NAN, "n/a".into()),
    }
}

/// Ours, the re-planner, and the families a grid cell reports: ours − re-planner (APE,
/// length), ours vs none (APE), re-planner vs none (APE).
fn grid_families(d: &Decision) -> Option<(&Win, [Option<&Family>; 4])> {
    let w = d.win.as_ref()?;
    let pick = |s: &str, against: &str, q: Quantity| family(&d.families, s, against, q);
    Some((
        w,
        [
            pick(&w.strategy, &w.against, Quantity::ApeReduction),
            pick(&w.strategy, &w.against, Quantity::LengthChange),
            pick(&w.strategy, "none", Quantity::ApeReduction),
            pick(&w.against, "none", Quantity::ApeReduction),
        ],
    ))
}

/// Ours and the re-planner of a grid (from its first cell with a decision).
fn grid_names(cells: &[crate::experiment::GridResult]) -> (String, String) {
    cells
        .iter()
        .find_map(|c| c.decision.as_ref().and_then(|d| d.win.as_ref()))
        .map(|w| (w.strategy.clone(), w.against.clone()))
        .unwrap_or_else(|| ("ours".into(), "paper".into()))
}

/// `sensitivity.md`: one row per grid cell with the pooled (random-effects) figures and the
/// win criteria.
pub fn grid_markdown(cells: &[crate::experiment::GridResult], seeds: u64, maps: usize) -> String {
    let mut s = String::new();
    let names = grid_names(cells);
    let (o, b) = (&names.0, &names.1);
    let _ = writeln!(
        s,
        "Sensitivity grid: {maps} maps × {seeds} seeds per cell. Pooled over the maps with \
         DerSimonian–Laird random effects (95 % interval). `{o} − {b}`: difference of the \
         per-seed APE reductions (pp) and length changes (pp); `vs none`: APE reduction (%). \
         Harmed maps: maps on which `{o}` is significantly worse than `none` (both Holm-adjusted \
         tests at 0.05). Win: the three criteria of the analysis plan.\n"
    );
    let _ = writeln!(
        s,
        "| odometry noise | detection p | heading bias | {o} − {b} APE (pp) | {o} − {b} length (pp) | {o} vs none APE (%) | {b} vs none APE (%) | harmed maps | win |"
    );
    let _ = writeln!(s, "|---:|---:|:-:|---|---|---|---|---:|:-:|");
    for c in cells {
        let cell = &c.cell;
        let head = format!(
            "| ×{} | {} | {} |",
            cell.odometry_noise,
            cell.loop_detection_probability,
            if cell.heading_bias { "on" } else { "off" }
        );
        match c.decision.as_ref().and_then(grid_families) {
            Some((w, f)) => {
                let t: Vec<String> = f.iter().map(|f| pooled_text(*f).1).collect();
                let _ = writeln!(
                    s,
                    "{head} {} | {} | {} | {} | {} | {} |",
                    t[0],
                    t[1],
                    t[2],
                    t[3],
                    w.harmed_maps.len(),
                    if w.win { "yes" } else { "no" }
                );
            }
            None => {
                let _ = writeln!(s, "{head} n/a | n/a | n/a | n/a | n/a | n/a |");
            }
        }
    }
    s
}

/// The grid's `report.html`: the table of `sensitivity.md` as text and one heat map per
/// pooled figure (columns: odometry noise; rows: detection probability × heading bias).
pub fn write_grid_report(
    out: &mut OutDir,
    cells: &[crate::experiment::GridResult],
    markdown: &str,
) -> Result<()> {
    use report::decision_plots::{heat_map, HeatMap};
    let mut noises: Vec<f64> = Vec::new();
    let mut rows: Vec<(f64, bool)> = Vec::new();
    for c in cells {
        if !noises.contains(&c.cell.odometry_noise) {
            noises.push(c.cell.odometry_noise);
        }
        let r = (c.cell.loop_detection_probability, c.cell.heading_bias);
        if !rows.contains(&r) {
            rows.push(r);
        }
    }
    let names = grid_names(cells);
    let titles = [
        (
            format!(
                "{} − {}: pooled APE-reduction difference (pp)",
                names.0, names.1
            ),
            format!(
                "blue: `{}` reduces the APE more than `{}`",
                names.0, names.1
            ),
        ),
        (
            format!(
                "{} − {}: pooled length-change difference (pp)",
                names.0, names.1
            ),
            format!("blue: `{}` drives more than `{}`", names.0, names.1),
        ),
        (
            format!("{} vs none: pooled APE reduction (%)", names.0),
            "blue: lower APE than `none`".to_string(),
        ),
        (
            format!("{} vs none: pooled APE reduction (%)", names.1),
            "blue: lower APE than `none`".to_string(),
        ),
    ];
    let mut figs = Vec::new();
    for (k, (title, legend)) in titles.iter().enumerate() {
        let mut values = vec![vec![f64::NAN; noises.len()]; rows.len()];
        let mut labels = vec![vec!["n/a".to_string(); noises.len()]; rows.len()];
        for c in cells {
            let (Some(i), Some(j)) = (
                rows.iter()
                    .position(|r| *r == (c.cell.loop_detection_probability, c.cell.heading_bias)),
                noises.iter().position(|n| *n == c.cell.odometry_noise),
            ) else {
                continue;
            };
            if let Some((_, f)) = c.decision.as_ref().and_then(grid_families) {
                let (v, t) = pooled_text(f[k]);
                values[i][j] = v;
                labels[i][j] = t;
            }
        }
        let h = HeatMap {
            name: format!("sensitivity_{k}"),
            title: title.clone(),
            columns: noises
                .iter()
                .map(|n| format!("odometry noise ×{n}"))
                .collect(),
            rows: rows
                .iter()
                .map(|(p, b)| {
                    format!(
                        "p detect {p}, heading bias {}",
                        if *b { "on" } else { "off" }
                    )
                })
                .collect(),
            values,
            labels,
            legend: format!("{legend}; red: the opposite; 95 % random-effects intervals"),
        };
        let fig = heat_map(&h)?;
        put_figure(out, &format!("figures/{}", fig.name), &fig.svg, &fig.png)?;
        figs.push(fig);
    }
    let page = page(
        "osm-alc experiment: sensitivity grid",
        "Active loop closure: sensitivity grid",
        html! {
            @for f in &figs {
                figure { (PreEscaped(&f.svg)) figcaption { (f.title) } }
            }
            h2 { "Table" }
            pre { (markdown) }
        },
    );
    put(out, "report.html", page.into_string().as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use alc_types::NodeIx;

    fn close(got: f64, want: f64, tol: f64) {
        assert!(
            (got - want).abs() <= tol * want.abs().max(1.0),
            "got {got}, want {want}"
        );
    }

    /// Two maps × 8 seeds × `none, paper, gated` with chosen figures: `none` has APE 10 m and
    /// length 1000 m, so a strategy's APE `10 − r/10` is an APE reduction of `r` % and its
    /// length `1000 + 10·l` a length change of `l` %.
    fn fixture() -> (Vec<Map>, Vec<String>, Missions) {
        let graph = roadgraph::synthetic::grid(2, 2, 50.0);
        let plan = arcroute::cpp::chinese_postman(&graph, NodeIx(0))
            .unwrap()
            .route;
        let world = sim::world::World::new(&graph, &WorldParams::default(), 1).unwrap();
        let template = sim::mission::run_mission(
            &graph,
            &world,
            &plan,
            &mut planner::FollowRoute,
            &MissionConfig::default(),
            1,
        )
        .unwrap();
        let paper = [
            [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0],
            [10.0, -5.0, 3.0, 0.0, 8.0, 2.0, -1.0, 4.0],
        ];
        let gated = [
            [3.5, 4.1, 6.2, 5.9, 9.3, 7.7, 10.4, 12.0],
            [7.0, -2.0, 1.5, -3.0, 9.0, 0.5, -4.0, 6.0],
        ];
        let gated_len = [
            [5.0, 6.0, 4.0, 5.0, 7.0, 3.0, 5.0, 6.0],
            [12.0, 9.0, 11.0, 10.0, 13.0, 8.0, 10.0, 9.0],
        ];
        let mission = |r: f64, l: f64, truncated: bool, seed: u64| {
            let mut m = template.clone();
            m.seed = seed;
            m.metrics.online_ape.mean = 10.0 - r / 10.0;
            m.metrics.length_m = 1000.0 + 10.0 * l;
            m.metrics.truncated = truncated;
            m
        };
        let mut results = Vec::new();
        for m in 0..2 {
            for s in 0..8 {
                let seed = s as u64 + 1;
                results.push(mission(0.0, 0.0, false, seed));
                results.push(mission(paper[m][s], 10.0, m == 1 && s == 2, seed));
                results.push(mission(gated[m][s], gated_len[m][s], false, seed));
            }
        }
        let maps = ["A", "B"]
            .iter()
            .map(|l| Map {
                spec: "grid".parse().unwrap(),
                label: (*l).into(),
                graph: graph.clone(),
                plan: plan.clone(),
                features: None,
            })
            .collect();
        let names = ["none", "paper", "gated"].map(String::from).to_vec();
        let missions = Missions::from_parts(results, 8, 3);
        (maps, names, missions)
    }

    /// Reference values: SciPy 1.17.1 `ttest_1samp(d, 0)` (p, `confidence_interval(0.95)`)
    /// and `wilcoxon(d)` (statistic, p) per map; Holm and DerSimonian–Laird by the formulas
    /// of `stats::holm` and `stats::meta` in NumPy 2.4 (DL checked against statsmodels in
    /// `stats::meta`). The per-map differences:
    /// gated − paper APE: A `[2.5, 2.1, 3.2, 1.9, 4.3, 1.7, 3.4, 4.0]`,
    /// B `[-3, 3, -1.5, -3, 1, -1.5, -3, 2]`; length: A `[-5, -4, -6, -5, -3, -7, -5, -4]`,
    /// B `[2, -1, 1, 0, 3, -2, 0, -1]`.
    #[test]
    fn decision_tables_match_scipy() {
        let (maps, names, missions) = fixture();
        let d = decide(&maps, &names, 8, &missions);
        let fam = |s: &str, a: &str, q: Quantity| {
            d.families
                .iter()
                .find(|f| f.strategy == s && f.against == a && f.quantity == q)
                .unwrap()
        };
        // The primary family comes first.
        assert_eq!(
            d.families[0].title(),
            "gated − paper: APE-reduction difference (pp)"
        );
        let ape = fam("gated", "paper", Quantity::ApeReduction);
        let c = ape.comparison.as_ref().unwrap();
        let (a, b) = (&c.maps[0], &c.maps[1]);
        close(a.t.mean, 2.8875, 1e-12);
        close(a.t.p_value, 7.102193685040213e-05, 1e-8);
        close(a.t.ci_low, 2.066619770286559, 1e-9);
        close(a.t.ci_high, 3.708380229713441, 1e-9);
        assert_eq!(a.wilcoxon.statistic, 0.0);
        close(a.wilcoxon.p_value, 0.0078125, 1e-12);
        close(a.t_p_holm, 0.00014204387370080426, 1e-8);
        close(a.wilcoxon_p_holm, 0.015625, 1e-12);
        close(b.t.mean, -0.75, 1e-12);
        close(b.t.p_value, 0.4098154805474895, 1e-8);
        close(b.t.ci_low, -2.7732989411745455, 1e-9);
        assert_eq!(b.wilcoxon.statistic, 11.5);
        close(b.wilcoxon.p_value, 0.40625, 1e-12);
        close(b.wilcoxon_p_holm, 0.40625, 1e-12);
        assert_eq!(a.verdict(ALPHA), Some(true));
        assert_eq!(b.verdict(ALPHA), None);
        let p = c.pooled.unwrap();
        close(p.pooled, 1.1528227785959746, 1e-9);
        close(p.se, 1.8168058042617412, 1e-9);
        close(p.ci_low, -2.408051164660365, 1e-9);
        close(p.ci_high, 4.7136967218523145, 1e-9);
        close(p.tau2, 6.189375, 1e-9);
        close(p.q, 15.51786695986806, 1e-9);
        close(p.i2, 0.935558153540936, 1e-9);
        close(p.p_value, 0.5257332023512298, 1e-8);

        let len = fam("gated", "paper", Quantity::LengthChange);
        let c = len.comparison.as_ref().unwrap();
        close(c.maps[0].t.p_value, 1.0954691572370324e-05, 1e-8);
        // Map B has zeros and ties: SciPy's permutation distribution.
        assert_eq!(c.maps[1].wilcoxon.statistic, 8.5);
        close(c.maps[1].wilcoxon.p_value, 0.8125, 1e-12);
        let p = c.pooled.unwrap();
        close(p.pooled, -2.327526132404181, 1e-9);
        close(p.ci_high, 2.6947952299609264, 1e-9);
        close(p.tau2, 12.861607142857146, 1e-9);
        assert_eq!(len.significantly_negative(), vec!["A".to_string()]);

        let harm = fam("gated", "none", Quantity::ApeReduction);
        let c = harm.comparison.as_ref().unwrap();
        close(c.maps[1].wilcoxon.p_value, 0.4609375, 1e-12);
        close(c.maps[0].t_p_holm, 0.0004506089556845969, 1e-8);
        let p = c.pooled.unwrap();
        close(p.pooled, 4.80249433106576, 1e-9);
        close(p.ci_low, -0.5892199799619418, 1e-9);
        close(p.p_value, 0.08085018976929503, 1e-8);

        let w = d.win.as_ref().unwrap();
        assert!(!w.gain_above_zero && w.length_not_more && w.no_harm && !w.win);
        assert_eq!(d.truncated.len(), 1);
        assert_eq!((d.truncated[0].map.as_str(), d.truncated[0].seed), ("B", 3));

        let md = decision_markdown(&d);
        assert!(md.contains("| 1. pooled `gated − paper` APE-reduction gain, 95 % CI above 0 | 1.15 [-2.41, 4.71] pp | **no** |"), "{md}");
        assert!(
            md.contains(
                "| A | 8 | 2.89 [2.07, 3.71] | < 0.0001 | 0.0001 | 0 | 0.0078 | 0.0156 | + |"
            ),
            "{md}"
        );
        assert!(md.contains("not all criteria are met"), "{md}");
        assert!(md.contains("B / paper / seed 3"), "{md}");
        // Every family draws.
        for f in &d.families {
            report::decision_plots::forest_plot(&forest_of(f).unwrap()).unwrap();
        }
    }

    #[test]
    fn families_without_gated_and_with_too_few_seeds() {
        let names = ["none", "paper", "resistance"].map(String::from).to_vec();
        let f = families(&names);
        // Ours = the last strategy, against the first ALC one.
        assert_eq!(f[0], (2, 1, Quantity::ApeReduction));
        assert!(f.contains(&(1, 0, Quantity::ApeReduction)));
        let two = ["none", "paper"].map(String::from).to_vec();
        assert!(choose_ours(&two).is_none());
        assert_eq!(families(&two).len(), 2);
        // One seed: the tests cannot be computed; the family says why.
        let (maps, names, missions) = fixture();
        let d = decide(&maps, &names, 1, &missions);
        assert!(d
            .families
            .iter()
            .all(|f| f.comparison.is_none() && f.error.is_some()));
        assert!(!d.win.as_ref().unwrap().win);
        assert!(decision_markdown(&d).contains("Not computed"));
    }
}
