//! `osm-alc simulate`: one mapping mission with SLAM in the loop on a map, written as TUM
//! trajectories, a metrics JSON and an HTML report.

use super::graph_input::GraphInput;
use super::{BadInput, Output};
use anyhow::Context;
use arcroute::Route;
use roadgraph::RoadGraph;
use serde::{Deserialize, Serialize};
use sim::mission::{run_mission_observed, MissionConfig, MissionResult};
use sim::world::{World, WorldParams};
use std::path::{Path, PathBuf};

/// Arguments of `osm-alc simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub map: GraphInput,
    /// Re-planning strategy (`none` follows the global route; see `planner::STRATEGY_NAMES`).
    #[arg(long, default_value = "none")]
    pub strategy: String,
    /// Seed of the world (offset field, hard regions) and of the mission's noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output folder (created).
    #[arg(long, default_value = "osm-alc-sim")]
    pub out: PathBuf,
    /// Start node index (default: node 0).
    #[arg(long)]
    pub start: Option<usize>,
    /// Global plan: `cpp` (the Chinese Postman circuit) or `search` (the D-optimal circuit
    /// search of `osm-alc plan`, with its default budget).
    #[arg(long, value_enum, default_value = "cpp")]
    pub plan: PlanKind,
    /// JSON file with `{"mission": MissionConfig, "world": WorldParams}` (either part
    /// optional; missing fields take their defaults, see docs/sim.md).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Keyframe spacing, metres (overrides the config file).
    #[arg(long)]
    pub keyframe_spacing: Option<f64>,
    /// Largest OSM-to-truth offset, metres (overrides the config file).
    #[arg(long)]
    pub offset_max: Option<f64>,
    /// Probability per keyframe of a false-positive loop closure (overrides the config file).
    #[arg(long)]
    pub false_positive_rate: Option<f64>,
    /// Skip the HTML report.
    #[arg(long)]
    pub no_report: bool,
}

/// How the global route is chosen.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PlanKind {
    /// The Chinese Postman circuit.
    Cpp,
    /// The D-optimality circuit search (falls back to `cpp` on failure).
    Search,
}

/// The mission and world parameters of a run (the `--config` file).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SimConfig {
    /// Mission parameters.
    pub mission: MissionConfig,
    /// World parameters.
    pub world: WorldParams,
}

impl SimConfig {
    /// Read a config file (JSON), naming it in errors.
    pub fn read(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading the config {}", path.display()))?;
        serde_json::from_str(&text)
            .map_err(|e| BadInput(format!("{}: {e}", path.display())))
            .map_err(Into::into)
    }
}

/// The global plan of a mission and how it was made.
pub struct GlobalPlan {
    /// The route.
    pub route: Route,
    /// Description for reports.
    pub how: String,
}

/// A plain CPP circuit from `start`.
pub fn cpp_plan(g: &RoadGraph, start: usize) -> anyhow::Result<GlobalPlan> {
    let sol = arcroute::cpp::chinese_postman(g, start)
        .context("computing the Chinese Postman circuit")?;
    Ok(GlobalPlan {
        how: format!(
            "Chinese Postman circuit: {:.0} m ({:.0} m of road + {:.0} m deadhead)",
            sol.route.length_m, sol.total_edge_length_m, sol.deadhead_m
        ),
        route: sol.route,
    })
}

/// The global plan of the requested kind from `start`.
pub fn global_plan(
    g: &RoadGraph,
    start: usize,
    kind: PlanKind,
    seed: u64,
) -> anyhow::Result<GlobalPlan> {
    if start >= g.nodes.len() {
        return Err(BadInput(format!(
            "--start {start}: the graph has {} nodes",
            g.nodes.len()
        ))
        .into());
    }
    match kind {
        PlanKind::Cpp => cpp_plan(g, start),
        PlanKind::Search => super::demo::search_plan(g, start, seed),
    }
}

/// Write the TUM trajectories (`groundtruth.tum`, `online.tum`, `final.tum`) and
/// `metrics.json` of a mission into `dir`.
pub fn write_mission_files(dir: &Path, r: &MissionResult) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    trajeval::write_tum(dir.join("groundtruth.tum"), &r.true_trajectory())?;
    trajeval::write_tum(dir.join("online.tum"), &r.online_trajectory())?;
    trajeval::write_tum(dir.join("final.tum"), &r.final_trajectory())?;
    #[derive(Serialize)]
    struct Out<'a> {
        strategy: &'a str,
        seed: u64,
        metrics: &'a sim::mission::MissionMetrics,
        timings: &'a sim::mission::MissionTimings,
        loop_closures: &'a [sim::mission::LoopClosureRecord],
        replans: &'a [sim::mission::ReplanEvent],
        config: &'a MissionConfig,
    }
    let path = dir.join("metrics.json");
    let json = serde_json::to_string_pretty(&Out {
        strategy: &r.strategy,
        seed: r.seed,
        metrics: &r.metrics,
        timings: &r.timings,
        loop_closures: &r.loop_closures,
        replans: &r.replans,
        config: &r.config,
    })?;
    std::fs::write(&path, json).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// A progress bar over the plan length in metres (hidden when stderr is not a terminal).
pub fn progress_bar(
    mp: Option<&indicatif::MultiProgress>,
    name: &str,
    plan_m: f64,
) -> indicatif::ProgressBar {
    let pb = indicatif::ProgressBar::new(plan_m.max(1.0).round() as u64);
    let pb = match mp {
        Some(m) => m.add(pb),
        None => pb,
    };
    let style =
        indicatif::ProgressStyle::with_template("{prefix:>12} [{bar:30}] {pos:>6}/{len} m  {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> ");
    pb.set_style(style);
    pb.set_prefix(name.to_string());
    pb
}

/// Run one mission with a progress bar.
pub fn run_with_progress(
    g: &RoadGraph,
    world: &World,
    plan: &Route,
    strategy_name: &str,
    cfg: &MissionConfig,
    seed: u64,
    pb: &indicatif::ProgressBar,
) -> anyhow::Result<MissionResult> {
    let mut strategy = planner::make_strategy(strategy_name)?;
    let mut last = 0u64;
    let r = run_mission_observed(g, world, plan, strategy.as_mut(), cfg, seed, &mut |p| {
        if p.keyframes % 25 == 0 {
            let pos = p.travelled_m as u64;
            if pos != last {
                pb.set_length(p.plan_m.max(p.travelled_m).round() as u64);
                pb.set_position(pos);
                pb.set_message(format!(
                    "{} closures, {} replans",
                    p.loop_closures, p.replans
                ));
                last = pos;
            }
        }
    })
    .with_context(|| format!("running the `{strategy_name}` mission (seed {seed})"))?;
    pb.set_position(pb.length().unwrap_or(0));
    pb.finish_with_message(format!(
        "{} closures, {} replans, online APE rmse {:.2} m",
        r.metrics.loop_closures, r.metrics.replans, r.metrics.online_ape.rmse
    ));
    Ok(r)
}

#[derive(Serialize)]
struct Summary<'a> {
    map: String,
    strategy: &'a str,
    seed: u64,
    plan: PlanKind,
    plan_length_m: f64,
    out: String,
    report: Option<String>,
    metrics: &'a sim::mission::MissionMetrics,
    timings: &'a sim::mission::MissionTimings,
}

/// Run `osm-alc simulate`.
pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let mut cfg = match &args.config {
        Some(p) => SimConfig::read(p)?,
        None => SimConfig::default(),
    };
    if let Some(d) = args.keyframe_spacing {
        cfg.mission.keyframe_spacing_m = d;
    }
    if let Some(o) = args.offset_max {
        cfg.world.osm_offset_max_m = o;
    }
    if let Some(f) = args.false_positive_rate {
        cfg.mission.loops.false_positive_rate = f;
    }
    cfg.mission
        .validate()
        .map_err(|e| BadInput(format!("mission parameters: {e}")))?;
    cfg.world
        .validate()
        .map_err(|e| BadInput(format!("world parameters: {e}")))?;
    // Fail on an unknown strategy before loading anything.
    planner::make_strategy(&args.strategy)?;

    let g = args.map.load()?;
    if g.edges.is_empty() {
        return Err(BadInput(format!(
            "{}: the road graph has no edge to map",
            args.map.file.display()
        ))
        .into());
    }
    let start = args.start.unwrap_or(0);
    let plan = global_plan(&g, start, args.plan, args.seed)?;
    let world = World::new(&g, &cfg.world, args.seed)?;
    let pb = progress_bar(None, &args.strategy, plan.route.length_m);
    if out.json {
        pb.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let r = run_with_progress(
        &g,
        &world,
        &plan.route,
        &args.strategy,
        &cfg.mission,
        args.seed,
        &pb,
    )?;
    write_mission_files(&args.out, &r)?;
    let report = if args.no_report {
        None
    } else {
        let input = report::ReportInput {
            title: format!(
                "osm-alc mission: {} on {}",
                args.strategy,
                args.map.file.display()
            ),
            graph: Some(&g),
            world: Some(&world),
            results: vec![&r],
            facts: vec![
                (
                    "map".into(),
                    format!(
                        "{} ({} nodes, {} edges, {:.0} m of road)",
                        args.map.file.display(),
                        g.nodes.len(),
                        g.edges.len(),
                        g.total_length_m()
                    ),
                ),
                ("global plan".into(), plan.how.clone()),
                ("seed".into(), args.seed.to_string()),
            ],
        };
        Some(report::write_report(&args.out, &input)?)
    };
    let summary = Summary {
        map: args.map.file.display().to_string(),
        strategy: &args.strategy,
        seed: args.seed,
        plan: args.plan,
        plan_length_m: plan.route.length_m,
        out: args.out.display().to_string(),
        report: report.as_ref().map(|p| p.display().to_string()),
        metrics: &r.metrics,
        timings: &r.timings,
    };
    out.emit(&summary, || {
        let m = &r.metrics;
        let t = &r.timings;
        let mut s = format!(
            "{}\n\nplan: {}\nonline APE rmse {:.3} m (max {:.3} m), final APE rmse {:.3} m, RPE rmse {:.4} m\n\
             uncertainty D-opt avg {:.3e}, max {:.3e}; {} loop closures, {} replans; {:.0} m driven in {} keyframes\n\
             wall {:.2} s (motion {:.2}, SLAM {:.2}, covariance {:.2}, strategy {:.2})\n\
             wrote {}/groundtruth.tum, online.tum, final.tum, metrics.json",
            report::table::summary_text(&[&r]),
            plan.how,
            m.online_ape.rmse,
            m.online_ape.max,
            m.final_ape.rmse,
            m.rpe.rmse,
            m.avg_uncertainty_dopt,
            m.max_uncertainty_dopt,
            m.loop_closures,
            m.replans,
            m.driven_m,
            m.keyframes,
            t.total_s,
            t.motion_s,
            t.slam_s,
            t.covariance_s,
            t.strategy_s,
            args.out.display()
        );
        if let Some(p) = &report {
            s.push_str(&format!("\nreport: {}", p.display()));
        }
        s
    })
}
