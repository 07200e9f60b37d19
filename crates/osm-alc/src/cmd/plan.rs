//! `osm-alc plan`: global route search (paper Eq. 5) — the covering circuit whose pose graph
//! is most reliable — and the paper's Table 1 (`--table`).

use super::graph_input::GraphInput;
use super::{BadInput, Output};
use anyhow::Context;
use planner::global::{
    search_with_progress, GlobalPlan, GlobalSearchParams, SearchKind, SearchProgress,
};
use reliability::{OdometryNoise, RouteGraphParams};
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `osm-alc plan`.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "Table 1 (maps as FILE[@MIN_LON,MIN_LAT,MAX_LON,MAX_LAT]; the graph options apply to all):\n  \
osm-alc plan --table a.osm@11.12,49.46,11.13,49.47 b.osm.gz --densify 20 --attempts 100000 --table-out table1.md"
)]
pub struct Args {
    #[command(flatten)]
    graph: GraphInput,
    /// Table 1 mode: FILE and these further maps, each `FILE[@MIN_LON,MIN_LAT,MAX_LON,MAX_LAT]`.
    #[arg(requires = "table", value_name = "MAP[@BBOX]")]
    more_maps: Vec<String>,
    /// Start node index (default: the node nearest the centre of the graph).
    #[arg(long, conflicts_with = "start_near")]
    start: Option<usize>,
    /// Start at the node nearest LAT,LON (degrees).
    #[arg(
        long,
        value_delimiter = ',',
        num_args = 2,
        allow_hyphen_values = true,
        value_name = "LAT,LON"
    )]
    start_near: Option<Vec<f64>>,
    /// Budget of candidate evaluations (random: circuits sampled).
    #[arg(long, default_value_t = 100_000)]
    attempts: usize,
    /// `random` (the paper's sampling) or `local` (our local search over transition choices).
    #[arg(long, default_value = "local")]
    search: String,
    /// Seed of all randomness.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the best circuit as GeoJSON (LineString with the figures as properties).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Loop-closure edge weight (the authors used 100).
    #[arg(long, default_value_t = 100.0)]
    loop_weight: f64,
    /// Odometry position noise after 1 m, metres per sqrt(m).
    #[arg(long, default_value_t = 0.02)]
    sigma_xy: f64,
    /// Odometry heading noise after 1 m, radians per sqrt(m).
    #[arg(long, default_value_t = 0.002)]
    sigma_yaw: f64,
    /// Interior keyframes every this many metres along each traversal.
    #[arg(long)]
    keyframe_spacing: Option<f64>,
    /// Random search: stop when a batch of this many adds < 0.1% new distinct circuits.
    #[arg(long, default_value_t = 8192)]
    batch: usize,
    /// Table 1 mode: run the random and the local search on every map and print the table.
    #[arg(long)]
    table: bool,
    /// Table 1 mode: also write the Markdown table to this file.
    #[arg(long)]
    table_out: Option<PathBuf>,
}

#[derive(Serialize)]
struct PlanJson<'a> {
    map: String,
    nodes: usize,
    edges: usize,
    start: usize,
    search: SearchKind,
    best_dopt: f64,
    worst_dopt: f64,
    cpp_dopt: f64,
    best_log_det: f64,
    best_dopt_per_m: f64,
    attempts: usize,
    distinct_solutions: usize,
    converged: bool,
    elapsed_s: f64,
    evaluations_per_s: f64,
    length_m: f64,
    poses: usize,
    core_dim: usize,
    out: Option<&'a PathBuf>,
}

fn route_params(a: &Args) -> anyhow::Result<RouteGraphParams> {
    let p = RouteGraphParams {
        odometry: OdometryNoise::PerMetre {
            sigma_xy_m: a.sigma_xy,
            sigma_yaw_rad: a.sigma_yaw,
        },
        loop_weight: a.loop_weight,
        keyframe_spacing_m: a.keyframe_spacing,
        ..Default::default()
    };
    p.validate()
        .map_err(|e| BadInput(format!("pose-graph parameters: {e}")))?;
    Ok(p)
}

/// The node nearest the centre of the graph's extent (the default start).
pub fn central_node(g: &roadgraph::RoadGraph) -> usize {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for n in &g.nodes {
        lo = [lo[0].min(n.x_m), lo[1].min(n.y_m)];
        hi = [hi[0].max(n.x_m), hi[1].max(n.y_m)];
    }
    g.nearest_node_xy(0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]))
        .unwrap_or(0)
}

fn progress_bar(budget: usize, hidden: bool) -> indicatif::ProgressBar {
    if hidden || budget < 20_000 {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(budget as u64);
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} evaluations, {msg} [{elapsed_precise}]",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    pb
}

/// Run one search with a progress bar.
pub fn run_search(
    g: &roadgraph::RoadGraph,
    start: usize,
    params: &GlobalSearchParams,
    hidden: bool,
) -> anyhow::Result<GlobalPlan> {
    let pb = progress_bar(params.attempts, hidden);
    let cb = |p: SearchProgress| {
        pb.set_position(p.evaluations as u64);
        pb.set_message(format!(
            "best D-opt {:.5}, {} distinct",
            p.best_dopt, p.distinct_solutions
        ));
    };
    let r = search_with_progress(g, start, params, &cb);
    pb.finish_and_clear();
    Ok(r?)
}

/// Write a route as a GeoJSON LineString (WGS84) with properties.
pub fn write_route_geojson(
    g: &roadgraph::RoadGraph,
    route: &arcroute::Route,
    props: serde_json::Value,
    path: &std::path::Path,
) -> anyhow::Result<()> {
    let mut coords: Vec<[f64; 2]> = Vec::new();
    for s in &route.steps {
        let e = &g.edges[s.edge];
        let pts: Box<dyn Iterator<Item = &[f64; 2]>> = if s.forward {
            Box::new(e.geometry.iter())
        } else {
            Box::new(e.geometry.iter().rev())
        };
        for p in pts {
            let (lat, lon) = g.projection.inverse(p[0], p[1]);
            if coords.last() != Some(&[lon, lat]) {
                coords.push([lon, lat]);
            }
        }
    }
    let value = serde_json::json!({
        "type": "FeatureCollection",
        "features": [{
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": coords},
            "properties": props,
        }]
    });
    std::fs::write(path, serde_json::to_string(&value)?)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Run `osm-alc plan`.
pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let outs: Vec<&PathBuf> = args.out.iter().chain(&args.table_out).collect();
    super::check_outputs(&[&args.graph.file], &outs)?;
    if args.table {
        return run_table(&args, out);
    }
    let gi = &args.graph;
    let search: SearchKind = args
        .search
        .parse()
        .map_err(|e| BadInput(format!("--search: {e}")))?;
    let g = gi.load()?;
    if g.nodes.is_empty() {
        return Err(BadInput(format!("{}: the graph has no nodes", gi.file.display())).into());
    }
    let start = match (&args.start, &args.start_near) {
        (Some(s), _) => {
            if *s >= g.nodes.len() {
                return Err(BadInput(format!(
                    "--start {s}: the graph has {} nodes",
                    g.nodes.len()
                ))
                .into());
            }
            *s
        }
        (None, Some(ll)) => g.nearest_node(ll[0], ll[1]).unwrap_or(0),
        (None, None) => central_node(&g),
    };
    let params = GlobalSearchParams {
        attempts: args.attempts,
        seed: args.seed,
        search,
        route_graph: route_params(&args)?,
        batch: args.batch,
        ..Default::default()
    };
    let plan = run_search(&g, start, &params, out.json)
        .with_context(|| format!("planning on {}", gi.file.display()))?;
    let json = PlanJson {
        map: gi.file.display().to_string(),
        nodes: g.nodes.len(),
        edges: g.edges.len(),
        start,
        search,
        best_dopt: plan.best_dopt,
        worst_dopt: plan.worst_dopt,
        cpp_dopt: plan.cpp_dopt,
        best_log_det: plan.best_log_det,
        best_dopt_per_m: plan.best_dopt_per_m,
        attempts: plan.attempts,
        distinct_solutions: plan.distinct_solutions,
        converged: plan.converged,
        elapsed_s: plan.elapsed_s,
        evaluations_per_s: plan.evaluations_per_s,
        length_m: plan.length_m,
        poses: plan.poses,
        core_dim: plan.core_dim,
        out: args.out.as_ref(),
    };
    if let Some(p) = &args.out {
        write_route_geojson(&g, &plan.route, serde_json::to_value(&json)?, p)?;
    }
    out.emit(&json, || {
        format!(
            "{}: {} nodes, {} edges, start {start}\n\
             search {:?}: best D-opt {:.6} (worst {:.6}, CPP circuit {:.6}; ratio best/worst {:.3})\n\
             {} evaluations, {} distinct circuits{}, {:.2} s ({:.0} evaluations/s; paper: 443/s)\n\
             route {:.0} m, {} poses, core matrix {}×{}{}",
            json.map,
            json.nodes,
            json.edges,
            search,
            plan.best_dopt,
            plan.worst_dopt,
            plan.cpp_dopt,
            plan.best_dopt / plan.worst_dopt,
            plan.attempts,
            plan.distinct_solutions,
            if plan.converged { " (converged)" } else { "" },
            plan.elapsed_s,
            plan.evaluations_per_s,
            plan.length_m,
            plan.poses,
            plan.core_dim,
            plan.core_dim,
            args.out.as_ref().map(|p| format!("\nwrote {}", p.display())).unwrap_or_default()
        )
    })
}

/// One map of Table 1: `FILE` or `FILE@MIN_LON,MIN_LAT,MAX_LON,MAX_LAT`.
#[derive(Debug, Clone)]
pub struct TableMap {
    /// The file.
    pub file: PathBuf,
    /// Optional crop.
    pub bbox: Option<[f64; 4]>,
}

impl std::str::FromStr for TableMap {
    type Err = BadInput;
    fn from_str(s: &str) -> Result<Self, BadInput> {
        match s.rsplit_once('@') {
            None => Ok(TableMap {
                file: s.into(),
                bbox: None,
            }),
            Some((f, b)) => {
                let v: Vec<f64> = b
                    .split(',')
                    .map(|x| x.trim().parse::<f64>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| {
                        BadInput(format!("`{s}`: the bbox after @ must be four numbers"))
                    })?;
                let bbox: [f64; 4] = v.try_into().map_err(|_| {
                    BadInput(format!(
                        "`{s}`: the bbox after @ must be MIN_LON,MIN_LAT,MAX_LON,MAX_LAT"
                    ))
                })?;
                Ok(TableMap {
                    file: f.into(),
                    bbox: Some(bbox),
                })
            }
        }
    }
}

impl TableMap {
    /// Load with the command line's graph options, this map's file and crop.
    pub fn load(&self, base: &GraphInput) -> anyhow::Result<roadgraph::RoadGraph> {
        let mut gi = base.clone();
        gi.file = self.file.clone();
        if let Some(b) = self.bbox {
            gi.bbox = Some(b.to_vec());
        }
        gi.load()
    }

    /// Short name: file stem.
    pub fn name(&self) -> String {
        let s = self
            .file
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        s.split('.').next().unwrap_or(&s).to_string()
    }
}

/// One row of Table 1 plus our local search.
#[derive(Debug, Clone, Serialize)]
pub struct TableRow {
    /// Map name.
    pub map: String,
    /// The crop used.
    pub bbox: Option<[f64; 4]>,
    /// Best D-opt of the random search (paper: Max).
    pub max: f64,
    /// Worst D-opt of the random search (paper: Min).
    pub min: f64,
    /// Road-graph nodes.
    pub nodes: usize,
    /// Poses of the pose graph.
    pub poses: usize,
    /// Random-search attempts.
    pub attempts: usize,
    /// Distinct circuits found.
    pub solutions: usize,
    /// Whether the distinct count converged before the budget.
    pub converged: bool,
    /// Random-search wall time, seconds.
    pub time_s: f64,
    /// Random-search evaluations per second.
    pub evaluations_per_s: f64,
    /// Route length, metres.
    pub length_m: f64,
    /// Best D-opt of the local search with a tenth of the budget.
    pub local_best: f64,
    /// Evaluations the local search needed to reach the random search's best (None: never).
    pub local_evals_to_random_best: Option<usize>,
    /// Local search budget.
    pub local_budget: usize,
}

/// Run the random search and the local search (a tenth of the budget) on one map.
pub fn table_row(
    map: &TableMap,
    g: &roadgraph::RoadGraph,
    params: &GlobalSearchParams,
    hidden: bool,
) -> anyhow::Result<TableRow> {
    let start = central_node(g);
    let rp = GlobalSearchParams {
        search: SearchKind::Random,
        ..params.clone()
    };
    let r = run_search(g, start, &rp, hidden)
        .with_context(|| format!("random search on {}", map.name()))?;
    let local_budget = (r.attempts / 10).max(1);
    let lp = GlobalSearchParams {
        search: SearchKind::Local,
        attempts: local_budget,
        ..params.clone()
    };
    let l = run_search(g, start, &lp, hidden)
        .with_context(|| format!("local search on {}", map.name()))?;
    let reach = l
        .history
        .iter()
        .find(|(_, d)| *d >= r.best_dopt * (1.0 - 1e-12))
        .map(|h| h.0);
    Ok(TableRow {
        map: map.name(),
        bbox: map.bbox,
        max: r.best_dopt,
        min: r.worst_dopt,
        nodes: g.nodes.len(),
        poses: r.poses,
        attempts: r.attempts,
        solutions: r.distinct_solutions,
        converged: r.converged,
        time_s: r.elapsed_s,
        evaluations_per_s: r.evaluations_per_s,
        length_m: r.length_m,
        local_best: l.best_dopt,
        local_evals_to_random_best: reach,
        local_budget,
    })
}

/// Markdown of Table 1.
pub fn table_markdown(rows: &[TableRow]) -> String {
    let mut s = String::from(
        "| Map | Max | Min | Max/Min | τ max/min | #Nodes | #Poses | Route (m) | #Attempts | #Solutions | Time (s) | eval/s | Local best (1/10 budget) | Local evals to reach Max |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {:.4} | {:.4} | {:.4} | {:.3} | {} | {} | {:.0} | {} | {}{} | {:.2} | {:.0} | {:.4} | {} |\n",
            r.map,
            r.max,
            r.min,
            r.max / r.min,
            ((r.max / r.min).ln() * (r.poses - 1) as f64).exp(),
            r.nodes,
            r.poses,
            r.length_m,
            r.attempts,
            r.solutions,
            if r.converged { " (conv.)" } else { "" },
            r.time_s,
            r.evaluations_per_s,
            r.local_best,
            r.local_evals_to_random_best.map(|e| e.to_string()).unwrap_or_else(|| format!("not within {}", r.local_budget)),
        );
    }
    s
}

fn run_table(args: &Args, out: Output) -> anyhow::Result<()> {
    let mut specs = vec![args.graph.file.display().to_string()];
    specs.extend(args.more_maps.iter().cloned());
    let maps: Vec<TableMap> = specs.iter().map(|s| s.parse()).collect::<Result<_, _>>()?;
    let params = GlobalSearchParams {
        attempts: args.attempts,
        seed: args.seed,
        route_graph: route_params(args)?,
        batch: args.batch,
        ..Default::default()
    };
    let mut rows = Vec::new();
    for m in &maps {
        let g = m.load(&args.graph)?;
        let row = table_row(m, &g, &params, out.json)?;
        if !out.json {
            eprintln!(
                "{}: done ({} nodes, {:.2} s)",
                row.map, row.nodes, row.time_s
            );
        }
        rows.push(row);
    }
    let md = table_markdown(&rows);
    if let Some(p) = &args.table_out {
        let argv: Vec<String> = std::iter::once("osm-alc".to_string())
            .chain(std::env::args().skip(1))
            .collect();
        let doc = format!(
            "# Table 1 reproduction (global route search)\n\n\
             Generated by:\n\n```\n{}\n```\n\n\
             Columns as in the paper's Table 1 (Max, Min: best and worst D-optimality among the random \
             search's circuits; #Attempts; #Solutions: distinct circuits; Time), plus the spanning-tree \
             ratio τ max/min = (Max/Min)^(#Poses−1), the evaluation rate, and our local search given a \
             tenth of the random search's evaluations. D-opt = exp(log det L_red / (#Poses − 1)).\n\n{}\n",
            argv.join(" "),
            md
        );
        std::fs::write(p, doc).with_context(|| format!("writing {}", p.display()))?;
    }
    out.emit(&rows, || md.clone())
}
