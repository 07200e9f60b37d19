//! `osm-alc experiment`: every map × strategy × seed, the paper's Table 2 with 95 %
//! confidence intervals, and an HTML report with one seed per map plotted side by side.
//!
//! Pairing: for a given map and seed every strategy sees the same world (OSM offsets, hard
//! terrain) and the same random streams until the first re-plan, so the APE reduction and the
//! length change are computed per seed against `none` and then averaged (paired differences,
//! Student-t intervals).

use super::Output;
use anyhow::{bail, Context};
use arcroute::{NodeIx, Route};
use indicatif::{ParallelProgressIterator, ProgressBar, ProgressStyle};
use planner::alc::paper::{PaperAlc, PaperParams, Threshold};
use planner::alc::resistance::{ResistanceAlc, ResistanceParams};
use planner::Strategy;
use rayon::prelude::*;
use roadgraph::RoadGraph;
use serde::Serialize;
use sim::mission::{MissionConfig, MissionResult};
use sim::world::{World, WorldParams};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `osm-alc experiment`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Maps: `FILE` or `FILE@MIN_LON,MIN_LAT,MAX_LON,MAX_LAT` (a crop in degrees).
    #[arg(required = true)]
    pub maps: Vec<String>,
    /// Strategies to compare, comma separated; `none` (the baseline) is always run.
    #[arg(long, value_delimiter = ',', default_value = "none,paper,resistance")]
    pub strategies: Vec<String>,
    /// Seeds per map (seeds 1..=N).
    #[arg(long, default_value_t = 20)]
    pub seeds: u64,
    /// Output folder (table2.md, results.json, report.html, figures).
    #[arg(long, default_value = "experiment")]
    pub out: PathBuf,
    /// Road profile for OSM input.
    #[arg(long, default_value = "drive")]
    pub profile: String,
    /// Merge intersections closer than this many metres.
    #[arg(long)]
    pub consolidate: Option<f64>,
    /// Candidate circuits sampled by the global route search (the w/o-ALC plan).
    #[arg(long, default_value_t = 2000)]
    pub plan_attempts: usize,
    /// `paper`: trigger when the uncertainty exceeds what dead reckoning reaches after this
    /// many metres (see docs/planner.md).
    #[arg(long)]
    pub paper_threshold_m: Option<f64>,
    /// `paper`: trigger threshold as a raw D-opt value (overrides --paper-threshold-m).
    #[arg(long)]
    pub paper_threshold_dopt: Option<f64>,
    /// `paper`: re-arm the trigger once the uncertainty fell below this fraction of the
    /// threshold (hysteresis, see docs/planner.md; default 0.5).
    #[arg(long)]
    pub paper_rearm_ratio: Option<f64>,
    /// `paper`: ... or once the robot drove this far past the reached loop target, metres
    /// (default 400; 0 = the literal reading, which thrashes).
    #[arg(long)]
    pub paper_rearm_after_m: Option<f64>,
    /// `resistance`: price of one extra metre in units of the mission's mean expected error.
    #[arg(long)]
    pub resistance_beta: Option<f64>,
    /// `resistance`: a detour must save more than this fraction of the keep-the-plan error.
    #[arg(long)]
    pub resistance_min_saving: Option<f64>,
    /// `resistance`: stop detouring once detours added this fraction of the plan length.
    #[arg(long)]
    pub resistance_length_budget: Option<f64>,
    /// `resistance`: prediction horizon, metres.
    #[arg(long)]
    pub resistance_horizon_m: Option<f64>,
    /// Largest OSM-to-true-road offset of the simulated world, metres.
    #[arg(long)]
    pub osm_offset_m: Option<f64>,
    /// Factor on the simulated odometry noise standard deviations (and the heading bias):
    /// 1 = the simulator's defaults (docs/sim.md); 2 = a drift twice as large.
    #[arg(long, default_value_t = 1.0)]
    pub odometry_noise: f64,
    /// Detection probability of the loop-closure model at distance 0 (default 0.8).
    #[arg(long)]
    pub loop_detection_probability: Option<f64>,
    /// Do not write the HTML report and figures (tables only).
    #[arg(long)]
    pub no_report: bool,
    /// Remove the dead-end stubs a crop leaves where roads leave the box (the graph's 2-core;
    /// docs/roadgraph.md), as the Table 1 maps do.
    #[arg(long)]
    pub prune_dead_ends: bool,
}

/// A map argument: file plus optional crop.
#[derive(Debug, Clone)]
struct MapSpec {
    file: PathBuf,
    bbox: Option<[f64; 4]>,
    label: String,
}

fn parse_map(s: &str) -> anyhow::Result<MapSpec> {
    let (file, bbox) = match s.rsplit_once('@') {
        Some((f, b)) => {
            let v: Vec<f64> = b
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| super::BadInput(format!("`{s}`: the crop after @ must be four numbers MIN_LON,MIN_LAT,MAX_LON,MAX_LAT")))?;
            let [w, so, e, n] = <[f64; 4]>::try_from(v.as_slice()).map_err(|_| {
                super::BadInput(format!(
                    "`{s}`: the crop after @ must be four numbers MIN_LON,MIN_LAT,MAX_LON,MAX_LAT"
                ))
            })?;
            if !(w < e && so < n) {
                return Err(super::BadInput(format!("`{s}`: the crop needs MIN < MAX")).into());
            }
            (PathBuf::from(f), Some([w, so, e, n]))
        }
        None => (PathBuf::from(s), None),
    };
    let stem = file
        .file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_else(|| s.to_string());
    let stem = stem
        .trim_end_matches(".bz2")
        .trim_end_matches(".gz")
        .trim_end_matches(".pbf")
        .trim_end_matches(".osm")
        .trim_end_matches(".xml")
        .to_string();
    let label = match bbox {
        Some(b) => format!("{stem}@{:.4},{:.4}", b[0], b[1]),
        None => stem,
    };
    Ok(MapSpec { file, bbox, label })
}

/// A loaded map with its global plan.
struct Map {
    spec: MapSpec,
    graph: RoadGraph,
    plan: Route,
}

/// The node nearest to the centroid of the graph's nodes: a deterministic start for the
/// global route.
pub(crate) fn central_node(g: &RoadGraph) -> NodeIx {
    let n = g.nodes.len().max(1) as f64;
    let cx = g.nodes.iter().map(|p| p.x_m).sum::<f64>() / n;
    let cy = g.nodes.iter().map(|p| p.y_m).sum::<f64>() / n;
    (0..g.nodes.len())
        .min_by(|&a, &b| {
            let da = (g.nodes[a].x_m - cx).hypot(g.nodes[a].y_m - cy);
            let db = (g.nodes[b].x_m - cx).hypot(g.nodes[b].y_m - cy);
            da.total_cmp(&db).then(a.cmp(&b))
        })
        .unwrap_or(0)
}

/// The w/o-ALC plan: the global route search (paper Eq. 5), seeded, from [`central_node`].
pub(crate) fn plan_for(g: &RoadGraph, attempts: usize) -> anyhow::Result<Route> {
    let start = central_node(g);
    let params = planner::global::GlobalSearchParams {
        attempts,
        seed: 1,
        ..Default::default()
    };
    let plan = planner::global::search(g, start, &params).context("global route search")?;
    Ok(plan.route)
}

fn load_map(
    spec: &MapSpec,
    profile: &str,
    consolidate: Option<f64>,
    attempts: usize,
    prune_dead_ends: bool,
) -> anyhow::Result<Map> {
    let input = super::graph_input::GraphInput {
        file: spec.file.clone(),
        profile: profile.to_string(),
        bbox: spec.bbox.map(|b| b.to_vec()),
        consolidate,
        densify: None,
        all_components: false,
        prune_dead_ends,
    };
    let graph = input.load()?;
    if graph.edges.is_empty() {
        bail!(super::BadInput(format!("{}: no roads", spec.label)));
    }
    let plan = plan_for(&graph, attempts).with_context(|| format!("planning on {}", spec.label))?;
    Ok(Map {
        spec: spec.clone(),
        graph,
        plan,
    })
}

/// The strategies of this run, built from their names and the tuning flags.
fn build_strategy(name: &str, args: &Args) -> anyhow::Result<Box<dyn Strategy>> {
    Ok(match name {
        "paper" => {
            let mut p = PaperParams::default();
            if let Some(m) = args.paper_threshold_m {
                p.threshold = Threshold::DeadReckoningM(m);
            }
            if let Some(d) = args.paper_threshold_dopt {
                p.threshold = Threshold::Dopt(d);
            }
            if let Some(r) = args.paper_rearm_ratio {
                p.rearm_ratio = r;
            }
            if let Some(m) = args.paper_rearm_after_m {
                p.rearm_after_m = m;
            }
            p.validate().map_err(|e| super::BadInput(e.to_string()))?;
            Box::new(PaperAlc::new(p))
        }
        "resistance" => {
            let mut p = ResistanceParams::default();
            if let Some(b) = args.resistance_beta {
                p.beta = b;
            }
            if let Some(h) = args.resistance_horizon_m {
                p.horizon_m = h;
            }
            if let Some(m) = args.resistance_min_saving {
                p.min_saving = m;
            }
            if let Some(b) = args.resistance_length_budget {
                p.length_budget = b;
            }
            Box::new(ResistanceAlc::new(p))
        }
        other => planner::make_strategy(other).map_err(|e| super::BadInput(e.to_string()))?,
    })
}

/// The mission configuration of this run: the simulator's defaults, with the odometry noise
/// scaled by `--odometry-noise` and the detection probability of `--loop-detection-probability`.
fn mission_config(args: &Args) -> anyhow::Result<MissionConfig> {
    let mut c = MissionConfig::default();
    let f = args.odometry_noise;
    if !(f.is_finite() && f > 0.0) {
        bail!(super::BadInput(format!(
            "--odometry-noise must be a positive factor, got {f}"
        )));
    }
    c.odometry.sigma_per_sqrt_m = c.odometry.sigma_per_sqrt_m.map(|s| s * f);
    c.odometry.heading_bias_rad_per_m *= f;
    if let Some(p) = args.loop_detection_probability {
        c.loops.detection_probability = p;
    }
    c.validate().map_err(|e| super::BadInput(e.to_string()))?;
    Ok(c)
}

/// Mean and 95 % confidence half-width (Student t) of a sample.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Ci {
    /// Sample mean.
    pub mean: f64,
    /// Half-width of the 95 % confidence interval of the mean.
    pub half: f64,
    /// Sample size.
    pub n: usize,
}

impl Ci {
    /// From a sample (NaN-free); an empty sample gives NaN.
    pub fn of(x: &[f64]) -> Ci {
        let n = x.len();
        if n == 0 {
            return Ci {
                mean: f64::NAN,
                half: f64::NAN,
                n,
            };
        }
        let mean = x.iter().sum::<f64>() / n as f64;
        if n == 1 {
            return Ci {
                mean,
                half: f64::NAN,
                n,
            };
        }
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        Ci {
            mean,
            half: t975(n - 1) * (var / n as f64).sqrt(),
            n,
        }
    }

    fn fmt(&self, digits: usize) -> String {
        if self.half.is_finite() {
            format!("{:.*} ± {:.*}", digits, self.mean, digits, self.half)
        } else {
            format!("{:.*}", digits, self.mean)
        }
    }
}

/// Two-sided 95 % Student-t critical value for `df` degrees of freedom.
fn t975(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::NAN,
        1..=30 => T[df - 1],
        _ => 1.960 + 2.4 / df as f64,
    }
}

/// One row of Table 2: a map and an ALC strategy against `none`.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Map label.
    pub map: String,
    /// Strategy.
    pub strategy: String,
    /// Road-graph nodes and edges, length of the global plan (m).
    pub nodes: usize,
    /// See `nodes`.
    pub edges: usize,
    /// See `nodes`.
    pub plan_m: f64,
    /// Uncertainty (D-opt) without ALC: mean over keyframes, then over seeds.
    pub unc_avg_without: Ci,
    /// Largest uncertainty without ALC.
    pub unc_max_without: Ci,
    /// Trajectory length without ALC, metres.
    pub length_without_m: Ci,
    /// Same with the strategy.
    pub unc_avg_with: Ci,
    /// See `unc_avg_with`.
    pub unc_max_with: Ci,
    /// See `unc_avg_with`.
    pub length_with_m: Ci,
    /// Mean online APE without ALC, metres.
    pub ape_without_m: Ci,
    /// Mean online APE with the strategy, metres.
    pub ape_with_m: Ci,
    /// Per-seed APE reduction `100·(w/o − w)/w/o`, percent.
    pub ape_reduction_pct: Ci,
    /// Per-seed trajectory length change `100·(w − w/o)/w/o`, percent.
    pub length_change_pct: Ci,
    /// Mean number of re-plans per mission.
    pub replans: f64,
    /// Mean and largest wall time of one `decide` call, seconds.
    pub decide_mean_s: f64,
    /// See `decide_mean_s`.
    pub decide_max_s: f64,
    /// Missions stopped by the travel guard.
    pub truncated: usize,
}

/// Pooled over maps: the mean of per-map means, with a CI over all (map, seed) pairs.
#[derive(Debug, Clone, Serialize)]
pub struct Pooled {
    /// Strategy.
    pub strategy: String,
    /// APE reduction over every map × seed, percent.
    pub ape_reduction_pct: Ci,
    /// Length change over every map × seed, percent.
    pub length_change_pct: Ci,
}

/// A paired comparison of two ALC strategies: per map × seed, the difference of their mean
/// online APE relative to `none` (percentage points of reduction), so that the seed-to-seed
/// variation both share cancels.
#[derive(Debug, Clone, Serialize)]
pub struct Paired {
    /// The strategy compared.
    pub strategy: String,
    /// The strategy it is compared against.
    pub against: String,
    /// APE reduction of `strategy` minus that of `against`, percentage points.
    pub ape_reduction_diff_pct: Ci,
    /// Length change of `strategy` minus that of `against`, percentage points.
    pub length_change_diff_pct: Ci,
}

/// What `--json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Every Table 2 row.
    pub rows: Vec<Row>,
    /// Pooled figures per strategy.
    pub pooled: Vec<Pooled>,
    /// Paired comparisons of two ALC strategies over every map × seed.
    pub paired: Vec<Paired>,
    /// The per-map tests and the random-effects pooling (docs/results/table2.md).
    pub decisions: Vec<super::decide::Decision>,
    /// Missions run.
    pub missions: usize,
    /// Wall time, seconds.
    pub elapsed_s: f64,
    /// Output folder.
    pub out: PathBuf,
}

/// Run `osm-alc experiment`.
pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let t0 = std::time::Instant::now();
    if args.seeds == 0 {
        bail!(super::BadInput("--seeds must be at least 1".into()));
    }
    let mut strategies: Vec<String> = vec!["none".into()];
    for s in &args.strategies {
        let s = s.trim();
        if !s.is_empty() && !strategies.iter().any(|x| x == s) {
            strategies.push(s.to_string());
        }
    }
    for s in &strategies {
        build_strategy(s, &args)?; // unknown names fail before any work
    }
    let specs: Vec<MapSpec> = args
        .maps
        .iter()
        .map(|m| parse_map(m))
        .collect::<anyhow::Result<_>>()?;
    let maps: Vec<Map> = specs
        .par_iter()
        .map(|s| {
            load_map(
                s,
                &args.profile,
                args.consolidate,
                args.plan_attempts,
                args.prune_dead_ends,
            )
        })
        .collect::<anyhow::Result<_>>()?;

    let mut world_params = WorldParams::default();
    if let Some(o) = args.osm_offset_m {
        world_params.osm_offset_max_m = o;
    }
    let config = mission_config(&args)?;
    let ns = strategies.len();
    let nseeds = args.seeds;
    let tasks: Vec<(usize, u64, usize)> = (0..maps.len())
        .flat_map(|m| (1..=nseeds).flat_map(move |s| (0..ns).map(move |k| (m, s, k))))
        .collect();
    let pb = ProgressBar::new(tasks.len() as u64);
    pb.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} missions ({eta} left)",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    if out.json {
        pb.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let results: Vec<((usize, u64, usize), MissionResult)> = tasks
        .par_iter()
        .progress_with(pb.clone())
        .map(|&(m, seed, k)| {
            let map = &maps[m];
            let world = World::new(&map.graph, &world_params, seed)
                .with_context(|| format!("world of {}", map.spec.label))?;
            let mut strat = build_strategy(&strategies[k], &args)?;
            let r = sim::mission::run_mission(
                &map.graph,
                &world,
                &map.plan,
                strat.as_mut(),
                &config,
                seed,
            )
            .with_context(|| {
                format!(
                    "mission on {} with `{}`, seed {seed}",
                    map.spec.label, strategies[k]
                )
            })?;
            Ok(((m, seed, k), r))
        })
        .collect::<anyhow::Result<_>>()?;
    pb.finish_and_clear();

    let get = |m: usize, seed: u64, k: usize| -> &MissionResult {
        &results
            .iter()
            .find(|((a, b, c), _)| *a == m && *b == seed && *c == k)
            .expect("every task ran")
            .1
    };
    let seeds: Vec<u64> = (1..=args.seeds).collect();
    let mut rows = Vec::new();
    let mut pooled: Vec<(Vec<f64>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); strategies.len()];
    for (m, map) in maps.iter().enumerate() {
        let base: Vec<&MissionResult> = seeds.iter().map(|&s| get(m, s, 0)).collect();
        for (k, name) in strategies.iter().enumerate().skip(1) {
            let with: Vec<&MissionResult> = seeds.iter().map(|&s| get(m, s, k)).collect();
            let f = |rs: &[&MissionResult], g: &dyn Fn(&MissionResult) -> f64| -> Ci {
                Ci::of(&rs.iter().map(|r| g(r)).collect::<Vec<_>>())
            };
            let red: Vec<f64> = base
                .iter()
                .zip(&with)
                .map(|(b, w)| {
                    100.0 * (b.metrics.online_ape.mean - w.metrics.online_ape.mean)
                        / b.metrics.online_ape.mean
                })
                .filter(|x| x.is_finite())
                .collect();
            let len: Vec<f64> = base
                .iter()
                .zip(&with)
                .map(|(b, w)| {
                    100.0 * (w.metrics.length_m - b.metrics.length_m) / b.metrics.length_m
                })
                .filter(|x| x.is_finite())
                .collect();
            pooled[k].0.extend(&red);
            pooled[k].1.extend(&len);
            rows.push(Row {
                map: map.spec.label.clone(),
                strategy: name.clone(),
                nodes: map.graph.nodes.len(),
                edges: map.graph.edges.len(),
                plan_m: map.plan.length_m,
                unc_avg_without: f(&base, &|r| r.metrics.avg_uncertainty_dopt),
                unc_max_without: f(&base, &|r| r.metrics.max_uncertainty_dopt),
                length_without_m: f(&base, &|r| r.metrics.length_m),
                unc_avg_with: f(&with, &|r| r.metrics.avg_uncertainty_dopt),
                unc_max_with: f(&with, &|r| r.metrics.max_uncertainty_dopt),
                length_with_m: f(&with, &|r| r.metrics.length_m),
                ape_without_m: f(&base, &|r| r.metrics.online_ape.mean),
                ape_with_m: f(&with, &|r| r.metrics.online_ape.mean),
                ape_reduction_pct: Ci::of(&red),
                length_change_pct: Ci::of(&len),
                replans: with.iter().map(|r| r.metrics.replans as f64).sum::<f64>()
                    / with.len() as f64,
                decide_mean_s: with.iter().map(|r| r.metrics.decide_mean_s).sum::<f64>()
                    / with.len() as f64,
                decide_max_s: with
                    .iter()
                    .map(|r| r.metrics.decide_max_s)
                    .fold(0.0, f64::max),
                truncated: with.iter().filter(|r| r.metrics.truncated).count(),
            });
        }
    }
    let pooled: Vec<Pooled> = strategies
        .iter()
        .enumerate()
        .skip(1)
        .map(|(k, s)| Pooled {
            strategy: s.clone(),
            ape_reduction_pct: Ci::of(&pooled[k].0),
            length_change_pct: Ci::of(&pooled[k].1),
        })
        .collect();

    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    // Paired comparisons: every later ALC strategy against the first one (e.g. ours − paper).
    let mut paired = Vec::new();
    for k in 2..strategies.len() {
        let (mut dr, mut dl) = (Vec::new(), Vec::new());
        for m in 0..maps.len() {
            for &s in &seeds {
                let (b, p, w) = (get(m, s, 0), get(m, s, 1), get(m, s, k));
                let red = |r: &MissionResult| {
                    100.0 * (b.metrics.online_ape.mean - r.metrics.online_ape.mean)
                        / b.metrics.online_ape.mean
                };
                let len = |r: &MissionResult| {
                    100.0 * (r.metrics.length_m - b.metrics.length_m) / b.metrics.length_m
                };
                let (x, y) = (red(w) - red(p), len(w) - len(p));
                if x.is_finite() && y.is_finite() {
                    dr.push(x);
                    dl.push(y);
                }
            }
        }
        paired.push(Paired {
            strategy: strategies[k].clone(),
            against: strategies[1].clone(),
            ape_reduction_diff_pct: Ci::of(&dr),
            length_change_diff_pct: Ci::of(&dl),
        });
    }
    // The decision of the analysis plan (docs/results/table2.md): per-map paired t and
    // Wilcoxon tests, Holm over the maps, random-effects pooling.
    let labels: Vec<String> = maps.iter().map(|m| m.spec.label.clone()).collect();
    let red = |b: &MissionResult, r: &MissionResult| {
        100.0 * (b.metrics.online_ape.mean - r.metrics.online_ape.mean) / b.metrics.online_ape.mean
    };
    let len = |b: &MissionResult, r: &MissionResult| {
        100.0 * (r.metrics.length_m - b.metrics.length_m) / b.metrics.length_m
    };
    // Per map, per seed: g(k) against `none`, minus g(against) when given.
    let series = |k: usize,
                  against: Option<usize>,
                  g: &dyn Fn(&MissionResult, &MissionResult) -> f64|
     -> Vec<Vec<f64>> {
        (0..maps.len())
            .map(|m| {
                seeds
                    .iter()
                    .map(|&s| {
                        let b = get(m, s, 0);
                        let x = g(b, get(m, s, k));
                        against.map_or(x, |a| x - g(b, get(m, s, a)))
                    })
                    .filter(|x| x.is_finite())
                    .collect()
            })
            .collect()
    };
    let pos = |name: &str| strategies.iter().position(|s| s == name);
    let mut decisions = Vec::new();
    if seeds.len() >= 2 {
        for (k, name) in strategies.iter().enumerate().skip(1) {
            decisions.push(super::decide::decide(
                format!("{name} against none"),
                "APE reduction (%)",
                &labels,
                &series(k, None, &red),
            )?);
        }
        if let Some(p) = pos("paper") {
            for (k, name) in strategies.iter().enumerate().skip(1) {
                if k == p {
                    continue;
                }
                decisions.push(super::decide::decide(
                    format!("{name} − paper"),
                    "APE reduction difference (pp)",
                    &labels,
                    &series(k, Some(p), &red),
                )?);
                decisions.push(super::decide::decide(
                    format!("{name} − paper"),
                    "length change difference (pp)",
                    &labels,
                    &series(k, Some(p), &len),
                )?);
            }
        }
        if let (Some(a), Some(b)) = (pos("gated"), pos("gated-nogate")) {
            decisions.push(super::decide::decide(
                "gated − gated-nogate".into(),
                "APE reduction difference (pp)",
                &labels,
                &series(a, Some(b), &red),
            )?);
        }
    }
    let missions: Vec<super::decide::MissionRow> = results
        .iter()
        .map(|((m, seed, k), r)| super::decide::MissionRow {
            map: maps[*m].spec.label.clone(),
            strategy: strategies[*k].clone(),
            seed: *seed,
            ape_mean_m: r.metrics.online_ape.mean,
            length_m: r.metrics.length_m,
            avg_uncertainty_dopt: r.metrics.avg_uncertainty_dopt,
            replans: r.metrics.replans,
            truncated: r.metrics.truncated,
        })
        .collect();
    write(
        &args.out.join("missions.json"),
        serde_json::to_string_pretty(&missions)?.as_bytes(),
    )?;
    let mut md = table_markdown(&rows, &pooled, &paired, &args, &config, results.len());
    if !decisions.is_empty() {
        md.push_str(
            "
### Decision (per-map tests, Holm, random-effects pooling)
",
        );
        md.push_str(&super::decide::markdown(&decisions));
    }
    write(&args.out.join("table2.md"), md.as_bytes())?;
    let summary = Summary {
        rows,
        pooled,
        paired,
        decisions,
        missions: results.len(),
        elapsed_s: t0.elapsed().as_secs_f64(),
        out: args.out.clone(),
    };
    write(
        &args.out.join("results.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    if !args.no_report {
        let first: Vec<Vec<&MissionResult>> = (0..maps.len())
            .map(|m| (0..strategies.len()).map(|k| get(m, seeds[0], k)).collect())
            .collect();
        write_report(&args.out, &maps, &first, &summary, &world_params, seeds[0])?;
    }
    out.emit(&summary, || {
        let mut s = md.clone();
        let _ = write!(
            s,
            "\n{} missions in {:.1} s; written to {}",
            summary.missions,
            summary.elapsed_s,
            args.out.display()
        );
        s
    })
}

fn write(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Table 2 (and the pooled summary) as Markdown.
fn table_markdown(
    rows: &[Row],
    pooled: &[Pooled],
    paired: &[Paired],
    args: &Args,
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
        args.seeds, o.sigma_per_sqrt_m, o.heading_bias_rad_per_m, config.loops.detection_probability
    );
    let _ = writeln!(
        s,
        "| map | nodes | plan (m) | strategy | unc. avg w/o | unc. max w/o | length w/o (m) | unc. avg w/ | unc. max w/ | length w/ (m) | APE w/o (m) | APE w/ (m) | APE reduction (%) | length change (%) | re-plans |"
    );
    let _ = writeln!(
        s,
        "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.0} | {} | {} | {} | {} | {} | {} | {} | {} | {} | **{}** | {} | {:.1} |",
            r.map,
            r.nodes,
            r.plan_m,
            r.strategy,
            r.unc_avg_without.fmt(4),
            r.unc_max_without.fmt(4),
            r.length_without_m.fmt(0),
            r.unc_avg_with.fmt(4),
            r.unc_max_with.fmt(4),
            r.length_with_m.fmt(0),
            r.ape_without_m.fmt(2),
            r.ape_with_m.fmt(2),
            r.ape_reduction_pct.fmt(1),
            r.length_change_pct.fmt(1),
            r.replans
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

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The HTML report: Table 2, then per map the plots of seed `seed` side by side.
fn write_report(
    dir: &Path,
    maps: &[Map],
    first: &[Vec<&MissionResult>],
    summary: &Summary,
    world_params: &WorldParams,
    seed: u64,
) -> anyhow::Result<()> {
    let fig_dir = dir.join("figures");
    std::fs::create_dir_all(&fig_dir).with_context(|| format!("creating {}", fig_dir.display()))?;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>osm-alc experiment: Table 2</title>\
         <style>body{{font-family:sans-serif;margin:2em}}table{{border-collapse:collapse;font-size:13px}}\
         td,th{{border:1px solid #ccc;padding:3px 6px;text-align:right}}th{{background:#eee}}\
         td:first-child,td:nth-child(2){{text-align:left}}.row{{display:flex;flex-wrap:wrap;gap:8px}}\
         .row figure{{margin:0;flex:1 1 30%;min-width:320px}}.row svg{{width:100%;height:auto}}</style></head><body>\
         <h1>Active loop closure: Table 2</h1><p>{} missions in {:.1} s. Means ± 95 % CI half-widths over seeds; \
         APE = mean online position error; reduction and length change paired per seed against <code>none</code>.</p>",
        summary.missions, summary.elapsed_s
    );
    h.push_str("<table><tr><th>map</th><th>strategy</th><th>unc. avg w/o</th><th>unc. max w/o</th><th>length w/o (m)</th><th>unc. avg w/</th><th>unc. max w/</th><th>length w/ (m)</th><th>APE w/o (m)</th><th>APE w/ (m)</th><th>APE reduction (%)</th><th>length change (%)</th><th>re-plans</th></tr>");
    for r in &summary.rows {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td><b>{}</b></td><td>{}</td><td>{:.1}</td></tr>",
            esc(&r.map),
            esc(&r.strategy),
            r.unc_avg_without.fmt(4),
            r.unc_max_without.fmt(4),
            r.length_without_m.fmt(0),
            r.unc_avg_with.fmt(4),
            r.unc_max_with.fmt(4),
            r.length_with_m.fmt(0),
            r.ape_without_m.fmt(2),
            r.ape_with_m.fmt(2),
            r.ape_reduction_pct.fmt(1),
            r.length_change_pct.fmt(1),
            r.replans
        );
    }
    h.push_str("</table><h2>Pooled</h2><table><tr><th>strategy</th><th>APE reduction (%)</th><th>length change (%)</th></tr>");
    for p in &summary.pooled {
        let _ = write!(
            h,
            "<tr><td>{}</td><td><b>{}</b></td><td>{}</td></tr>",
            esc(&p.strategy),
            p.ape_reduction_pct.fmt(1),
            p.length_change_pct.fmt(1)
        );
    }
    h.push_str("</table>");
    for (m, map) in maps.iter().enumerate() {
        let rs = &first[m];
        let world = World::new(&map.graph, world_params, seed)?;
        let _ = write!(
            h,
            "<h2>{} (seed {seed})</h2><p>{} nodes, {} edges, global plan {:.0} m.</p>",
            esc(&map.spec.label),
            map.graph.nodes.len(),
            map.graph.edges.len(),
            map.plan.length_m
        );
        let stem = report::plots::sanitize(&map.spec.label);
        let mut figs = vec![
            report::plots::uncertainty_vs_distance(rs)?,
            report::plots::ape_vs_distance(rs)?,
        ];
        h.push_str("<div class=\"row\">");
        for f in &figs {
            let _ = write!(
                h,
                "<figure>{}<figcaption>{}</figcaption></figure>",
                f.svg,
                esc(&f.title)
            );
        }
        h.push_str("</div><div class=\"row\">");
        let maps_figs: Vec<_> = rs
            .iter()
            .map(|r| report::plots::route_map(Some(&map.graph), Some(&world), r))
            .collect::<Result<_, _>>()?;
        for f in &maps_figs {
            let _ = write!(
                h,
                "<figure>{}<figcaption>{}</figcaption></figure>",
                f.svg,
                esc(&f.title)
            );
        }
        h.push_str("</div>");
        figs.extend(maps_figs);
        for f in &figs {
            write(
                &fig_dir.join(format!("{stem}_{}.svg", f.name)),
                f.svg.as_bytes(),
            )?;
            write(&fig_dir.join(format!("{stem}_{}.png", f.name)), &f.png)?;
        }
    }
    h.push_str("</body></html>");
    write(&dir.join("report.html"), h.as_bytes())
}
