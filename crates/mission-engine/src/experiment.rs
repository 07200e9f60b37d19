//! The experiment runner: every map × strategy × seed, the paper's Table 2 with 95 %
//! confidence intervals, and an HTML report with one seed per map plotted side by side.
//!
//! Pairing: for a given map and seed every strategy sees the same world (OSM offsets, hard
//! terrain) and the same random streams until the first re-plan, so the APE reduction and the
//! length change are computed per seed against `none` and then averaged (paired differences,
//! Student-t intervals, [`crate::stats`]).

use crate::error::{Context, Error, Result};
use crate::input::{MapInput, MapOptions, MapSpec};
use crate::stats::Ci;
use crate::strategies::Tuning;
use alc_types::NodeIx;
use arcroute::Route;
use rayon::prelude::*;
use roadgraph::RoadGraph;
use serde::Serialize;
use sim::mission::{MissionConfig, MissionResult};
use sim::world::{World, WorldParams};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// Largest number of seeds per map (each seed is one mission per strategy).
pub const MAX_SEEDS: u64 = 10_000;
/// Largest number of missions of one experiment (maps × seeds × strategies); results are
/// held in memory until the tables are written.
pub const MAX_MISSIONS: usize = 100_000;

/// What an experiment runs.
#[derive(Debug, Clone)]
pub struct ExperimentSpec {
    /// The maps.
    pub maps: Vec<MapSpec>,
    /// How each map is built (the crop comes from its spec).
    pub map_options: MapOptions,
    /// Strategies; `none` (the baseline) is always run first.
    pub strategies: Vec<String>,
    /// Seeds per map: `first_seed..first_seed + seeds`.
    pub seeds: u64,
    /// The first seed (`--first-seed`, 1 by default): a new comparison runs on seeds no earlier
    /// run has seen.
    pub first_seed: u64,
    /// Candidate circuits sampled by the global route search (the w/o-ALC plan).
    pub plan_attempts: usize,
    /// Strategy parameter overrides.
    pub tuning: Tuning,
    /// Largest OSM-to-true-road offset of the simulated world, metres (default: the
    /// simulator's).
    pub osm_offset_m: Option<f64>,
    /// Factor on the simulated odometry noise standard deviations and the heading bias.
    pub odometry_noise: f64,
    /// Detection probability of the loop-closure model at distance 0.
    pub loop_detection_probability: Option<f64>,
    /// The loop-closure front end (`--front-end`; the model by default).
    pub front_end: mission_data::FrontEnd,
    /// Heading bias of the odometry at noise factor 1, rad/m (`None`: the simulator's
    /// default, 1e-5; `Some(0.0)`: no bias); scaled by [`ExperimentSpec::odometry_noise`]
    /// like the σ.
    pub heading_bias_rad_per_m: Option<f64>,
    /// Write the HTML report and figures.
    pub report: bool,
    /// Output folder.
    pub out: PathBuf,
    /// Keep the missions a previous run of the same experiment finished in `out` and run
    /// only the others (`--resume`).
    pub resume: bool,
    /// Run only this slice of the map × seed × strategy grid (`--shard K/N`); the folder
    /// then holds a shard (its missions and `shard.json`), merged by [`merge`].
    pub shard: Option<Shard>,
}

/// A deterministic slice of an experiment's grid: the tasks whose index (in the order map,
/// seed, strategy) is `index` modulo `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// This shard, `0..count`.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = Error;
    /// `K/N` with `0 ≤ K < N` (what a Slurm array or a Kubernetes Indexed Job gives as the
    /// task index).
    fn from_str(s: &str) -> Result<Self> {
        let bad = || Error::option("--shard", format!("must be K/N with 0 <= K < N, got `{s}`"));
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// Whether task `i` of the grid belongs to this shard.
    pub fn owns(&self, i: usize) -> bool {
        i % self.count == self.index
    }
}

/// What a shard folder says about itself (`shard.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShardInfo {
    /// The experiment's fingerprint ([`ExperimentSpec::fingerprint`]).
    pub fingerprint: String,
    /// Seeds per map.
    pub seeds: u64,
    /// The slice.
    pub shard: Shard,
    /// Missions of the slice (all finished when the file is written).
    pub missions: usize,
    /// The arguments the shard ran with (for `experiment merge` to rebuild the experiment).
    pub args: Vec<String>,
}

/// The shard file's name inside a shard folder.
pub const SHARD_FILE: &str = "shard.json";

impl ExperimentSpec {
    /// What identifies the experiment in the resume store: everything that changes a
    /// mission's result except the seed count (a resumed run may add seeds).
    pub fn fingerprint(&self) -> String {
        format!(
            "osm-alc experiment v1\nmaps {:?}\nmap options {:?}\nstrategies {:?}\nplan attempts {}\n\
             tuning {:?}\nosm offset {:?}\nodometry noise {:?}\nloop detection {:?}\n",
            self.maps,
            self.map_options,
            self.strategy_list().unwrap_or_default(),
            self.plan_attempts,
            self.tuning,
            self.osm_offset_m,
            self.odometry_noise,
            self.loop_detection_probability
        ) + &match &self.front_end {
            // Unchanged for the model, so that earlier resume stores still match.
            mission_data::FrontEnd::Model => String::new(),
            f => format!("front end {f:?}\n"),
        }
                + &self
            .heading_bias_rad_per_m
            // Added only when set, so that the missions of earlier runs stay resumable.
            .map(|b| format!("heading bias {b:?}\n"))
            .unwrap_or_default()
            // Likewise added only when not 1.
            + &if self.first_seed == 1 {
                String::new()
            } else {
                format!("first seed {}\n", self.first_seed)
            }
    }

    /// The simulation seed of the `i`-th seed of the experiment (1-based, `1..=seeds`).
    pub fn seed(&self, i: u64) -> u64 {
        self.first_seed + (i - 1)
    }

    /// The strategies in run order: `none` first, then the others without repeats.
    pub fn strategy_list(&self) -> Result<Vec<String>> {
        let mut list: Vec<String> = vec!["none".into()];
        for s in &self.strategies {
            let s = s.trim();
            if !s.is_empty() && !list.iter().any(|x| x == s) {
                list.push(s.to_string());
            }
        }
        if list.len() < 2 {
            return Err(Error::option(
                "--strategies",
                format!(
                    "give at least one strategy to compare with `none` (known: {})",
                    planner::STRATEGY_NAMES.join(", ")
                ),
            ));
        }
        Ok(list)
    }

    /// The mission configuration: the simulator's defaults, with the odometry noise scaled
    /// and the detection probability set.
    pub fn mission_config(&self) -> Result<MissionConfig> {
        let mut c = MissionConfig::default();
        let f = self.odometry_noise;
        if !(f.is_finite() && f > 0.0) {
            return Err(Error::option(
                "--odometry-noise",
                format!("must be a positive finite factor, got {f}"),
            ));
        }
        if let Some(b) = self.heading_bias_rad_per_m {
            c.odometry.heading_bias_rad_per_m = b;
        }
        c.odometry.sigma_per_sqrt_m = c.odometry.sigma_per_sqrt_m.map(|s| s * f);
        c.odometry.heading_bias_rad_per_m *= f;
        if let Some(p) = self.loop_detection_probability {
            c.loops.detection_probability = p;
        }
        c.front_end = self.front_end.clone();
        c.validate()
            .map_err(|e| Error::option("mission parameters", e.to_string()))?;
        Ok(c)
    }

    /// The world parameters.
    pub fn world_params(&self) -> Result<WorldParams> {
        let mut w = WorldParams::default();
        if let Some(o) = self.osm_offset_m {
            w.osm_offset_max_m = o;
        }
        w.validate()
            .map_err(|e| Error::option("--osm-offset-m", e.to_string()))?;
        Ok(w)
    }

    /// Every check that needs no map: seeds, strategies, tuning, mission and world
    /// parameters, the mission count. Run before any work.
    pub fn check(&self) -> Result<()> {
        if self.seeds == 0 || self.seeds > MAX_SEEDS {
            return Err(Error::option(
                "--seeds",
                format!("must be 1..={MAX_SEEDS}, got {}", self.seeds),
            ));
        }
        if self.first_seed == 0 || self.first_seed.checked_add(self.seeds).is_none() {
            return Err(Error::option(
                "--first-seed",
                format!(
                    "must be ≥ 1 with --first-seed + --seeds within 64 bits, got {} and {}",
                    self.first_seed, self.seeds
                ),
            ));
        }
        if self.maps.is_empty() {
            return Err(Error::option("maps", "give at least one map"));
        }
        let strategies = self.strategy_list()?;
        self.tuning.check(&strategies)?;
        self.mission_config()?;
        self.world_params()?;
        let missions = self.maps.len() as u128 * self.seeds as u128 * strategies.len() as u128;
        if missions > MAX_MISSIONS as u128 {
            return Err(Error::option(
                "--seeds",
                format!(
                    "{} maps × {} seeds × {} strategies = {missions} missions, more than the \
                     limit of {MAX_MISSIONS}",
                    self.maps.len(),
                    self.seeds,
                    strategies.len()
                ),
            ));
        }
        Ok(())
    }
}

/// A loaded map with its global plan.
#[derive(Clone)]
pub struct Map {
    /// Its spec.
    pub spec: MapSpec,
    /// Label in tables.
    pub label: String,
    /// The road graph.
    pub graph: RoadGraph,
    /// The w/o-ALC plan.
    pub plan: Route,
    /// The map's OSM features (buildings, trees, areas, barriers) in the graph's frame, read
    /// only for the sensor front end (its 3-D worlds are built from them,
    /// [`crate::mission::sensor_world`]); `None` for the model front end and for maps without
    /// OSM features (a GeoJSON or CSV graph: the procedural fill furnishes their streets).
    pub features: Option<roadgraph::osm::features::OsmFeatures>,
}

/// Load one map and plan it from the default start ([`crate::start`]); with
/// `with_features`, also read its OSM features ([`Map::features`]).
pub fn load_map(
    spec: &MapSpec,
    options: &MapOptions,
    attempts: usize,
    with_features: bool,
) -> Result<Map> {
    let label = spec.label();
    let input = MapInput {
        spec: spec.clone(),
        options: options.clone(),
    };
    let graph = input.load()?.graph;
    let features = if with_features {
        input.features(&graph)?
    } else {
        None
    };
    if graph.edges.is_empty() {
        return Err(Error::EmptyGraph {
            map: label,
            what: "edge",
        });
    }
    let start = crate::start::default_start(&graph).unwrap_or(NodeIx(0));
    let plan = crate::plan::experiment_plan(&graph, start, attempts)
        .with_context(|| format!("planning on {label}"))?;
    Ok(Map {
        spec: spec.clone(),
        label,
        graph,
        plan,
        features,
    })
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
    /// Failed re-plans (the strategy could not re-plan; the plan was kept), summed over the
    /// seeds of this row.
    pub failed_replans: usize,
    /// Mean and largest wall time of one `decide` call, seconds (in `timings.json`, not in
    /// `results.json`, which holds only what the seeds determine).
    #[serde(skip)]
    pub decide_mean_s: f64,
    /// See `decide_mean_s`.
    #[serde(skip)]
    pub decide_max_s: f64,
    /// Missions stopped by the travel guard.
    pub truncated: usize,
}

/// Pooled over maps: a CI over all (map, seed) pairs.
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

/// The results of an experiment (`results.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Every Table 2 row.
    pub rows: Vec<Row>,
    /// Pooled figures per strategy.
    pub pooled: Vec<Pooled>,
    /// Paired comparisons of two ALC strategies over every map × seed.
    pub paired: Vec<Paired>,
    /// The decision tables of the analysis plan (per-map tests, random-effects pooling, win
    /// criteria; [`crate::table2::decide`]); absent when nothing was tabulated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub decision: Option<crate::table2::Decision>,
    /// Missions run.
    pub missions: usize,
    /// Set when the run was interrupted: the tables cover only the seeds finished on every
    /// map (absent from a complete run's `results.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub partial: Option<Partial>,
    /// Wall time, seconds (not in `results.json`, which depends only on the experiment, so
    /// that a merged sharded run and a resumed run give the same file).
    #[serde(skip)]
    pub elapsed_s: f64,
    /// Output folder (not in `results.json`).
    #[serde(skip)]
    pub out: PathBuf,
}

/// What an interrupted experiment's tables cover.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Partial {
    /// Missions finished (stored for `--resume`).
    pub finished: usize,
    /// Missions of the whole experiment.
    pub total: usize,
    /// The tables cover the first `seeds_tabulated` seeds (those finished on every map and
    /// strategy); 0 = none yet, so the tables are empty.
    pub seeds_tabulated: u64,
}

/// The wall times of an experiment (`timings.json`): what differs between two runs of the
/// same experiment, kept out of `results.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Timings {
    /// Wall time of the run, seconds (for a merge: of the merge).
    pub elapsed_s: f64,
    /// Per Table 2 row: map, strategy, mean and largest `decide` wall time, seconds.
    pub decide_s: Vec<(String, String, f64, f64)>,
}

impl Summary {
    /// The timing figures of the run.
    pub fn timings(&self) -> Timings {
        Timings {
            elapsed_s: self.elapsed_s,
            decide_s: self
                .rows
                .iter()
                .map(|r| {
                    (
                        r.map.clone(),
                        r.strategy.clone(),
                        r.decide_mean_s,
                        r.decide_max_s,
                    )
                })
                .collect(),
        }
    }
}

/// What [`run`] returns: the summary and the Markdown table.
pub struct Outcome {
    /// The summary (also written as `results.json`).
    pub summary: Summary,
    /// Table 2 as Markdown (also written as `table2.md`).
    pub markdown: String,
}

/// The missions of one experiment, indexed by map, seed and strategy. Seeds are counted
/// `1..=seeds` from the experiment's first seed ([`ExperimentSpec::first_seed`]); a
/// mission's own [`MissionResult::seed`] is the simulation seed.
pub struct Missions {
    results: Vec<MissionResult>,
    seeds: usize,
    strategies: usize,
}

impl Missions {
    /// The mission of map `m`, the `seed`-th seed (1-based) and strategy `k`.
    pub fn get(&self, m: usize, seed: u64, k: usize) -> &MissionResult {
        &self.results[(m * self.seeds + (seed as usize - 1)) * self.strategies + k]
    }
    /// Number of missions.
    pub fn len(&self) -> usize {
        self.results.len()
    }
    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.results.is_empty()
    }
    /// Missions in the order map, seed, strategy (tests).
    #[cfg(test)]
    pub(crate) fn from_parts(results: Vec<MissionResult>, seeds: usize, strategies: usize) -> Self {
        Self {
            results,
            seeds,
            strategies,
        }
    }
}

/// APE reduction of `w` against the baseline `b`, percent.
pub(crate) fn reduction(b: &MissionResult, w: &MissionResult) -> f64 {
    100.0 * (b.metrics.online_ape.mean - w.metrics.online_ape.mean) / b.metrics.online_ape.mean
}

/// Length change of `w` against the baseline `b`, percent.
pub(crate) fn length_change(b: &MissionResult, w: &MissionResult) -> f64 {
    100.0 * (w.metrics.length_m - b.metrics.length_m) / b.metrics.length_m
}

/// Table 2's rows, pooled figures and paired comparisons from the missions.
pub fn tabulate(
    maps: &[Map],
    strategies: &[String],
    seeds: u64,
    missions: &Missions,
) -> (Vec<Row>, Vec<Pooled>, Vec<Paired>) {
    let get = |m, s, k| missions.get(m, s, k);
    let seeds: Vec<u64> = (1..=seeds).collect();
    let mut rows = Vec::new();
    let mut pooled: Vec<(Vec<f64>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); strategies.len()];
    for (m, map) in maps.iter().enumerate() {
        let base: Vec<&MissionResult> = seeds.iter().map(|&s| get(m, s, 0)).collect();
        for (k, name) in strategies.iter().enumerate().skip(1) {
            let with: Vec<&MissionResult> = seeds.iter().map(|&s| get(m, s, k)).collect();
            let f = |rs: &[&MissionResult], g: &dyn Fn(&MissionResult) -> f64| -> Ci {
                Ci::of(&rs.iter().map(|r| g(r)).collect::<Vec<_>>())
            };
            let pairs = || base.iter().zip(&with);
            let red: Vec<f64> = pairs()
                .map(|(b, w)| reduction(b, w))
                .filter(|x| x.is_finite())
                .collect();
            let len: Vec<f64> = pairs()
                .map(|(b, w)| length_change(b, w))
                .filter(|x| x.is_finite())
                .collect();
            pooled[k].0.extend(&red);
            pooled[k].1.extend(&len);
            let n = with.len() as f64;
            rows.push(Row {
                map: map.label.clone(),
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
                replans: with.iter().map(|r| r.metrics.replans as f64).sum::<f64>() / n,
                failed_replans: with.iter().map(|r| r.metrics.failed_replans).sum(),
                decide_mean_s: with.iter().map(|r| r.metrics.decide_mean_s).sum::<f64>() / n,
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
    // Paired comparisons: every later ALC strategy against the first one (e.g. ours − paper).
    let mut paired = Vec::new();
    for k in 2..strategies.len() {
        let (mut dr, mut dl) = (Vec::new(), Vec::new());
        for m in 0..maps.len() {
            for &s in &seeds {
                let (b, p, w) = (get(m, s, 0), get(m, s, 1), get(m, s, k));
                let x = reduction(b, w) - reduction(b, p);
                let y = length_change(b, w) - length_change(b, p);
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
    (rows, pooled, paired)
}

/// The resume store: `out/missions/`, one file per finished mission (postcard, written
/// atomically when the mission finishes) and a manifest naming the experiment.
pub struct Store {
    dir: PathBuf,
    resume: bool,
}

impl Store {
    /// Open the store of `spec`: with `resume`, check that the folder's manifest names the
    /// same experiment; without, remove what a previous run left (the folder never mixes two
    /// runs).
    pub fn open(spec: &ExperimentSpec) -> Result<Self> {
        let dir = spec.out.join("missions");
        let manifest = dir.join("manifest.txt");
        let fingerprint = spec.fingerprint();
        if spec.resume {
            if let Ok(old) = std::fs::read_to_string(&manifest) {
                if old != fingerprint {
                    return Err(Error::option(
                        "--resume",
                        format!(
                            "{} holds the missions of a different experiment; give another --out \
                             or run without --resume to start over",
                            dir.display()
                        ),
                    ));
                }
            }
        } else if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(|source| Error::Write {
                path: dir.clone(),
                source,
            })?;
        }
        crate::output::create_dir(&dir)?;
        crate::output::write_file(&manifest, fingerprint.as_bytes())?;
        Ok(Self {
            dir,
            resume: spec.resume,
        })
    }

    /// The store of a finished folder, read-only (for [`merge`]).
    pub fn read(folder: &std::path::Path) -> Self {
        Self {
            dir: folder.join("missions"),
            resume: true,
        }
    }

    fn path(&self, map: usize, label: &str, strategy: &str, seed: u64) -> PathBuf {
        self.dir.join(format!(
            "{map}-{}_{}_seed{seed}.postcard",
            report::plots::sanitize(label),
            report::plots::sanitize(strategy)
        ))
    }

    /// A mission finished by an earlier run (only when resuming; an unreadable file is run
    /// again).
    pub fn load(
        &self,
        map: usize,
        label: &str,
        strategy: &str,
        seed: u64,
    ) -> Option<MissionResult> {
        if !self.resume {
            return None;
        }
        let bytes = std::fs::read(self.path(map, label, strategy, seed)).ok()?;
        postcard::from_bytes(&bytes).ok()
    }

    /// Store a finished mission.
    pub fn save(&self, map: usize, label: &str, r: &MissionResult) -> Result<()> {
        let bytes = postcard::to_stdvec(r).map_err(Error::Encode)?;
        crate::output::write_file(&self.path(map, label, &r.strategy, r.seed), &bytes)
    }
}

/// Everything an experiment needs before its missions: checked options, strategies, maps
/// with their plans, the mission and world parameters.
struct Prepared {
    strategies: Vec<String>,
    maps: Vec<Map>,
    world_params: WorldParams,
    config: MissionConfig,
}

impl Prepared {
    fn new(spec: &ExperimentSpec) -> Result<Self> {
        spec.check()?;
        let strategies = spec.strategy_list()?;
        let config = spec.mission_config()?;
        let sensor = config.front_end.sensor().is_some();
        let maps: Vec<Map> = spec
            .maps
            .iter()
            .map(|m| load_map(m, &spec.map_options, spec.plan_attempts, sensor))
            .collect::<Result<_>>()?;
        Ok(Self {
            strategies,
            maps,
            world_params: spec.world_params()?,
            config,
        })
    }

    /// The grid in its fixed order: (map, seed, strategy), seeds counted `1..=seeds`
    /// ([`ExperimentSpec::seed`] gives the simulation seed).
    fn tasks(&self, seeds: u64) -> Vec<(usize, u64, usize)> {
        let ns = self.strategies.len();
        (0..self.maps.len())
            .flat_map(|m| (1..=seeds).flat_map(move |s| (0..ns).map(move |k| (m, s, k))))
            .collect()
    }

    /// Run (or load from `store`) the mission of one task.
    fn mission(
        &self,
        spec: &ExperimentSpec,
        store: &Store,
        (m, i, k): (usize, u64, usize),
    ) -> Result<MissionResult> {
        let map = &self.maps[m];
        let seed = spec.seed(i);
        if let Some(r) = store.load(m, &map.label, &self.strategies[k], seed) {
            return Ok(r);
        }
        let world = World::new(&map.graph, &self.world_params, seed)
            .with_context(|| format!("world of {}", map.label))?;
        let mut strat = spec.tuning.build(&self.strategies[k])?;
        // The sensor front end's 3-D world of this map and seed, from the map's OSM features
        // (cheap beside the mission: 0.1–0.3 s, so it is not cached across strategies).
        let sw = crate::mission::sensor_world(
            &map.graph,
            &world,
            map.features.as_ref(),
            &self.config,
            seed,
        )
        .with_context(|| format!("3-D world of {}", map.label))?;
        let r = match &sw {
            Some(sw) => sim::mission::run_mission_sensor(
                &map.graph,
                &world,
                sw,
                &map.plan,
                strat.as_mut(),
                &self.config,
                seed,
                &mut |_| {},
            ),
            None => sim::mission::run_mission(
                &map.graph,
                &world,
                &map.plan,
                strat.as_mut(),
                &self.config,
                seed,
            ),
        }
        .with_context(|| {
            format!(
                "mission on {} with `{}`, seed {seed}",
                map.label, self.strategies[k]
            )
        })?;
        store.save(m, &map.label, &r)?;
        Ok(r)
    }

    /// Tables and report of the finished missions into the run's folder.
    fn finish(
        self,
        spec: &ExperimentSpec,
        out: &mut outputs::OutDir,
        results: Vec<MissionResult>,
        t0: std::time::Instant,
        partial: Option<Partial>,
    ) -> Result<Outcome> {
        let ns = self.strategies.len();
        let seeds = partial.map_or(spec.seeds, |p| p.seeds_tabulated);
        let missions = Missions {
            results,
            seeds: seeds as usize,
            strategies: ns,
        };
        let (rows, pooled, paired) = if seeds == 0 {
            (Vec::new(), Vec::new(), Vec::new())
        } else {
            tabulate(&self.maps, &self.strategies, seeds, &missions)
        };
        let decision = (seeds > 0)
            .then(|| crate::table2::decide(&self.maps, &self.strategies, seeds, &missions));
        let mut md =
            crate::table2::markdown(&rows, &pooled, &paired, seeds, &self.config, missions.len());
        if let Some(d) = &decision {
            md.push_str(&crate::table2::decision_markdown(d));
        }
        if spec.first_seed != 1 && seeds > 0 {
            md = format!(
                "Seeds {}..={} (`--first-seed {}`).\n\n{md}",
                spec.first_seed,
                spec.seed(seeds),
                spec.first_seed
            );
        }
        if let Some(p) = partial {
            md = format!(
                "**PARTIAL**: the run was interrupted after {} of {} missions; this table covers \
                 seeds {}..={} (those finished on every map and strategy). Run the same command \
                 with `--resume` to complete it.\n\n{md}",
                p.finished,
                p.total,
                spec.first_seed,
                spec.seed(p.seeds_tabulated)
            );
        }
        crate::output::put(out, "table2.md", md.as_bytes())?;
        let summary = Summary {
            rows,
            pooled,
            paired,
            decision,
            missions: missions.len(),
            partial,
            elapsed_s: t0.elapsed().as_secs_f64(),
            out: spec.out.clone(),
        };
        crate::output::put(
            out,
            "results.json",
            crate::output::to_json(&summary)?.as_bytes(),
        )?;
        crate::output::put(
            out,
            "timings.json",
            crate::output::to_json(&summary.timings())?.as_bytes(),
        )?;
        if spec.report && partial.is_none() {
            crate::table2::write_report(
                out,
                &self.maps,
                &missions,
                &summary,
                &self.world_params,
                ns,
            )?;
        }
        Ok(Outcome {
            summary,
            markdown: md,
        })
    }
}

fn take_folder(spec: &ExperimentSpec) -> Result<outputs::OutDir> {
    let inputs: Vec<&std::path::Path> = spec.maps.iter().map(|m| m.file.as_path()).collect();
    // The folder is ours for the whole run: a second concurrent writer is refused, and a
    // fresh run removes what the previous one wrote (a resumed one keeps it).
    if spec.resume {
        crate::output::resume_out_dir(&spec.out, None)
    } else {
        crate::output::take_out_dir(&spec.out, None, &inputs)
    }
}

/// Run the experiment: check everything, load and plan every map, run the missions in
/// parallel (`on_mission` is called after each), write `table2.md`, `results.json` and
/// (unless disabled) `report.html` with figures into `spec.out`. With [`ExperimentSpec::shard`]
/// use [`run_shard`] instead (this refuses it).
pub fn run(spec: &ExperimentSpec, on_mission: &(dyn Fn() + Sync)) -> Result<Outcome> {
    run_interruptible(spec, on_mission, &AtomicBool::new(false))
}

/// [`run`] that stops starting missions once `stop` is set (a front end sets it on SIGINT):
/// the missions running finish and are stored, the tables of what finished are written
/// marked partial (`results.json` gets `partial`, `table2.md` a first line saying so, no
/// report), and the call returns [`Error::Interrupted`]. `--resume` then completes the run.
pub fn run_interruptible(
    spec: &ExperimentSpec,
    on_mission: &(dyn Fn() + Sync),
    stop: &AtomicBool,
) -> Result<Outcome> {
    let t0 = std::time::Instant::now();
    if spec.shard.is_some() {
        return Err(Error::option(
            "--shard",
            "a shard writes no table; run it with `run_shard` and merge the shards",
        ));
    }
    spec.check()?;
    let out = take_folder(spec)?;
    let store = Store::open(spec)?;
    let prep = Prepared::new(spec)?;
    run_prepared(spec, prep, out, &store, on_mission, stop, t0)
}

/// The missions, tables and report of a run whose folder and store are taken and whose maps
/// are planned (the body of [`run_interruptible`], shared with [`run_grid`]).
fn run_prepared(
    spec: &ExperimentSpec,
    prep: Prepared,
    mut out: outputs::OutDir,
    store: &Store,
    on_mission: &(dyn Fn() + Sync),
    stop: &AtomicBool,
    t0: std::time::Instant,
) -> Result<Outcome> {
    let tasks = prep.tasks(spec.seeds);
    let results: Vec<Option<MissionResult>> = tasks
        .par_iter()
        .map(|&t| {
            if stop.load(Ordering::Relaxed) {
                return Ok(None);
            }
            let r = prep.mission(spec, store, t);
            on_mission();
            r.map(Some)
        })
        .collect::<Result<_>>()?;
    let total = results.len();
    let finished = results.iter().filter(|r| r.is_some()).count();
    if finished == total {
        let outcome = prep.finish(
            spec,
            &mut out,
            results.into_iter().flatten().collect(),
            t0,
            None,
        )?;
        out.finish()?;
        return Ok(outcome);
    }
    // Seeds finished on every map and strategy, from the first seed on.
    let per_seed = prep.strategies.len();
    let complete = |seed: u64| {
        tasks
            .iter()
            .zip(&results)
            .filter(|((_, s, _), _)| *s == seed)
            .all(|(_, r)| r.is_some())
    };
    let seeds_tabulated = (1..=spec.seeds).take_while(|&s| complete(s)).count() as u64;
    let kept: Vec<MissionResult> = tasks
        .iter()
        .zip(results)
        .filter(|((_, s, _), _)| *s <= seeds_tabulated)
        .filter_map(|(_, r)| r)
        .collect();
    debug_assert_eq!(
        kept.len(),
        prep.maps.len() * seeds_tabulated as usize * per_seed
    );
    let partial = Partial {
        finished,
        total,
        seeds_tabulated,
    };
    prep.finish(spec, &mut out, kept, t0, Some(partial))?;
    // The manifest stays incomplete: the folder holds an interrupted run.
    drop(out);
    Err(Error::Interrupted {
        finished,
        total,
        out: spec.out.clone(),
    })
}

/// One cell of the sensitivity grid: the simulated odometry and detector it runs with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GridCell {
    /// Factor on the odometry noise σ and the heading bias ([`ExperimentSpec::odometry_noise`]).
    pub odometry_noise: f64,
    /// Detection probability of the loop-closure model at distance 0.
    pub loop_detection_probability: f64,
    /// The simulator's heading bias (1e-5 rad/m × the noise factor) on, or off (0).
    pub heading_bias: bool,
}

impl GridCell {
    /// Folder name of the cell under `OUT/cells/`, e.g. `noise1_pdet0.8_bias-on`.
    pub fn name(&self) -> String {
        format!(
            "noise{}_pdet{}_bias-{}",
            self.odometry_noise,
            self.loop_detection_probability,
            if self.heading_bias { "on" } else { "off" }
        )
    }

    /// The experiment of this cell: `spec` with the cell's odometry and detector, its own
    /// folder under `spec.out/cells/`, and no report.
    pub fn apply(&self, spec: &ExperimentSpec) -> ExperimentSpec {
        let mut s = spec.clone();
        s.odometry_noise = self.odometry_noise;
        s.loop_detection_probability = Some(self.loop_detection_probability);
        s.heading_bias_rad_per_m = if self.heading_bias { None } else { Some(0.0) };
        s.report = false;
        s.shard = None;
        s.out = spec.out.join("cells").join(self.name());
        s
    }
}

/// The sensitivity grid of issue 16: odometry noise ×0.5 / ×1 / ×2, detection probability
/// 0.5 / 0.8, heading bias on / off (12 cells), in that nesting order.
pub fn sensitivity_grid() -> Vec<GridCell> {
    let mut cells = Vec::new();
    for odometry_noise in [0.5, 1.0, 2.0] {
        for loop_detection_probability in [0.5, 0.8] {
            for heading_bias in [true, false] {
                cells.push(GridCell {
                    odometry_noise,
                    loop_detection_probability,
                    heading_bias,
                });
            }
        }
    }
    cells
}

/// One cell's outcome in `sensitivity.json`.
#[derive(Debug, Clone, Serialize)]
pub struct GridResult {
    /// The cell.
    pub cell: GridCell,
    /// Missions of the cell.
    pub missions: usize,
    /// Its decision tables.
    pub decision: Option<crate::table2::Decision>,
}

/// What [`run_grid`] returns.
#[derive(Debug, Clone, Serialize)]
pub struct GridOutcome {
    /// Every cell, in [`sensitivity_grid`] order.
    pub cells: Vec<GridResult>,
    /// `sensitivity.md`.
    pub markdown: String,
    /// Missions run or loaded.
    pub missions: usize,
    /// Wall time, seconds.
    pub elapsed_s: f64,
    /// Output folder.
    pub out: PathBuf,
}

/// Run the sensitivity grid ([`sensitivity_grid`]) of the experiment `spec` (whose own noise,
/// detector and heading-bias settings are replaced by each cell's): the maps are loaded and
/// planned once, every cell is a complete experiment in `spec.out/cells/NAME/` (its
/// `table2.md`, `results.json`, mission store; `--resume` resumes each), then
/// `sensitivity.md`, `sensitivity.json` and (unless disabled) `report.html` with the heat maps
/// are written into `spec.out`. Stops like [`run_interruptible`] when `stop` is set.
pub fn run_grid(
    spec: &ExperimentSpec,
    on_mission: &(dyn Fn() + Sync),
    stop: &AtomicBool,
) -> Result<GridOutcome> {
    let t0 = std::time::Instant::now();
    if spec.shard.is_some() {
        return Err(Error::option("--grid", "a grid is not sharded"));
    }
    let cells = sensitivity_grid();
    for c in &cells {
        c.apply(spec).check()?;
    }
    let mut out = take_folder(spec)?;
    let first = Prepared::new(&cells[0].apply(spec))?;
    let mut results = Vec::with_capacity(cells.len());
    let mut missions = 0;
    for c in &cells {
        let sub = c.apply(spec);
        let cell_out = take_folder(&sub)?;
        let store = Store::open(&sub)?;
        let prep = Prepared {
            strategies: first.strategies.clone(),
            maps: first.maps.clone(),
            world_params: first.world_params.clone(),
            config: sub.mission_config()?,
        };
        let o = run_prepared(
            &sub,
            prep,
            cell_out,
            &store,
            on_mission,
            stop,
            std::time::Instant::now(),
        )?;
        missions += o.summary.missions;
        results.push(GridResult {
            cell: *c,
            missions: o.summary.missions,
            decision: o.summary.decision,
        });
    }
    let markdown = crate::table2::grid_markdown(&results, spec.seeds, spec.maps.len());
    crate::output::put(&mut out, "sensitivity.md", markdown.as_bytes())?;
    crate::output::put(
        &mut out,
        "sensitivity.json",
        crate::output::to_json(&results)?.as_bytes(),
    )?;
    if spec.report {
        crate::table2::write_grid_report(&mut out, &results, &markdown)?;
    }
    out.finish()?;
    Ok(GridOutcome {
        cells: results,
        markdown,
        missions,
        elapsed_s: t0.elapsed().as_secs_f64(),
        out: spec.out.clone(),
    })
}

/// What a shard run did.
#[derive(Debug, Clone, Serialize)]
pub struct ShardOutcome {
    /// The shard file written.
    pub info: ShardInfo,
    /// The shard folder.
    pub out: PathBuf,
    /// Wall time, seconds.
    pub elapsed_s: f64,
}

/// Run one shard of the experiment (`spec.shard` must be set): its missions go into the
/// folder's resume store (`missions/`), then `shard.json` names the experiment and the slice.
/// `args` are the command-line arguments that rebuild `spec` (stored for [`merge`]).
pub fn run_shard(
    spec: &ExperimentSpec,
    args: Vec<String>,
    on_mission: &(dyn Fn() + Sync),
) -> Result<ShardOutcome> {
    let t0 = std::time::Instant::now();
    let shard = spec
        .shard
        .ok_or_else(|| Error::option("--shard", "no shard given"))?;
    spec.check()?;
    let mut out = take_folder(spec)?;
    let store = Store::open(spec)?;
    let prep = Prepared::new(spec)?;
    let tasks: Vec<_> = prep
        .tasks(spec.seeds)
        .into_iter()
        .enumerate()
        .filter(|(i, _)| shard.owns(*i))
        .map(|(_, t)| t)
        .collect();
    tasks
        .par_iter()
        .map(|&t| {
            let r = prep.mission(spec, &store, t).map(|_| ());
            on_mission();
            r
        })
        .collect::<Result<Vec<()>>>()?;
    let info = ShardInfo {
        fingerprint: spec.fingerprint(),
        seeds: spec.seeds,
        shard,
        missions: tasks.len(),
        args,
    };
    crate::output::put(
        &mut out,
        SHARD_FILE,
        crate::output::to_json(&info)?.as_bytes(),
    )?;
    out.finish()?;
    Ok(ShardOutcome {
        info,
        out: spec.out.clone(),
        elapsed_s: t0.elapsed().as_secs_f64(),
    })
}

/// Read a shard folder's `shard.json`.
pub fn read_shard_info(dir: &std::path::Path) -> Result<ShardInfo> {
    let path = dir.join(SHARD_FILE);
    let text = std::fs::read_to_string(&path).map_err(|source| Error::Read {
        path: path.clone(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|source| Error::Json { path, source })
}

/// Merge the shard folders `dirs` of the experiment `spec` (which must be the experiment
/// the shards ran: same fingerprint and seeds, every shard `0..N` present once): the missions
/// are read from the shards' stores, none is run, and the tables and report are written into
/// `spec.out` exactly as one process would have written them.
pub fn merge(spec: &ExperimentSpec, dirs: &[PathBuf]) -> Result<Outcome> {
    let t0 = std::time::Instant::now();
    if dirs.is_empty() {
        return Err(Error::option("merge", "give the shard folders to merge"));
    }
    let fingerprint = spec.fingerprint();
    let mut stores: Vec<(Shard, Store)> = Vec::new();
    for d in dirs {
        let info = read_shard_info(d)?;
        let here = d.join(SHARD_FILE);
        if info.fingerprint != fingerprint || info.seeds != spec.seeds {
            return Err(Error::option(
                format!("merge {}", here.display()),
                "is a shard of a different experiment (or seed count)",
            ));
        }
        if stores
            .iter()
            .any(|(s, _)| s.count != info.shard.count || s.index == info.shard.index)
        {
            return Err(Error::option(
                format!("merge {}", here.display()),
                format!(
                    "shard {}/{} repeats or does not match the other shards",
                    info.shard.index, info.shard.count
                ),
            ));
        }
        stores.push((info.shard, Store::read(d)));
    }
    let count = stores[0].0.count;
    if stores.len() != count {
        let mut have: Vec<usize> = stores.iter().map(|(s, _)| s.index).collect();
        have.sort_unstable();
        return Err(Error::option(
            "merge",
            format!("{count} shards make the experiment, got only {have:?}"),
        ));
    }
    let prep = Prepared::new(spec)?;
    let results: Vec<MissionResult> = prep
        .tasks(spec.seeds)
        .into_iter()
        .enumerate()
        .map(|(i, (m, ordinal, k))| {
            let (_, store) = stores
                .iter()
                .find(|(s, _)| s.owns(i))
                .ok_or_else(|| Error::option("merge", "no shard owns a task"))?;
            let label = &prep.maps[m].label;
            let seed = spec.seed(ordinal);
            store
                .load(m, label, &prep.strategies[k], seed)
                .ok_or_else(|| {
                    Error::option(
                        "merge",
                        format!(
                            "the shard holding {label} / {} / seed {seed} lacks that mission \
                             (did it finish?)",
                            prep.strategies[k]
                        ),
                    )
                })
        })
        .collect::<Result<_>>()?;
    let mut out = crate::output::take_out_dir(&spec.out, None, &[])?;
    let outcome = prep.finish(spec, &mut out, results, t0, None)?;
    out.finish()?;
    Ok(outcome)
}

/// The arguments of an `experiment` command line (`argv` as the process got it) after the
/// word `experiment`, without the ones a merge replaces (`--out`, `--shard`, `--resume`) and
/// the global ones (`--json`, `-v`): what a shard stores so that `experiment merge` can
/// rebuild the same specification.
pub fn replay_args(argv: &[String]) -> Vec<String> {
    let from = argv
        .iter()
        .position(|a| a == "experiment")
        .map_or(argv.len(), |i| i + 1);
    let mut kept = Vec::new();
    let mut it = argv[from..].iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" | "--shard" => {
                it.next();
            }
            "--resume" | "--json" => {}
            _ if a.starts_with("--out=") || a.starts_with("--shard=") => {}
            _ if a == "--verbose" || (a.starts_with("-v") && a.trim_start_matches('v') == "-") => {}
            _ => kept.push(a.clone()),
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner::{Decision, MissionState, Strategy};

    /// A strategy whose re-planning always fails.
    struct Broken;
    impl Strategy for Broken {
        fn name(&self) -> &str {
            "broken"
        }
        fn decide(&mut self, _s: &MissionState<'_>) -> planner::Result<Decision> {
            Err(planner::Error::external("no candidate route"))
        }
    }

    #[test]
    fn failed_replans_are_counted_in_table2() {
        let graph = roadgraph::synthetic::grid(3, 3, 60.0);
        let plan = arcroute::cpp::chinese_postman(&graph, NodeIx(0))
            .unwrap()
            .route;
        let world = World::new(&graph, &WorldParams::default(), 1).unwrap();
        let cfg = MissionConfig::default();
        let mut results = Vec::new();
        for seed in 1..=2 {
            let base = sim::mission::run_mission(
                &graph,
                &world,
                &plan,
                &mut planner::FollowRoute,
                &cfg,
                seed,
            )
            .unwrap();
            let broken =
                sim::mission::run_mission(&graph, &world, &plan, &mut Broken, &cfg, seed).unwrap();
            results.extend([base, broken]);
        }
        let calls: usize = results[1].metrics.decide_calls + results[3].metrics.decide_calls;
        let maps = vec![Map {
            spec: "grid".parse().unwrap(),
            label: "grid".into(),
            graph,
            plan,
            features: None,
        }];
        let missions = Missions {
            results,
            seeds: 2,
            strategies: 2,
        };
        let names = vec!["none".to_string(), "broken".to_string()];
        let (rows, _, _) = tabulate(&maps, &names, 2, &missions);
        assert_eq!(rows.len(), 1);
        assert!(calls > 0);
        // Every consultation failed: all are counted, none hidden as "chose not to act".
        assert_eq!(rows[0].failed_replans, calls);
        assert_eq!(rows[0].replans, 0.0);
        let md = crate::table2::markdown(&rows, &[], &[], 2, &cfg, missions.len());
        assert!(md.contains("failed re-plans"), "{md}");
        assert!(md.contains(&format!("| {calls} |")), "{md}");
    }
}

#[cfg(test)]
mod seed_tests {
    use super::*;

    pub(super) fn spec(seeds: u64, first_seed: u64) -> ExperimentSpec {
        ExperimentSpec {
            maps: vec!["synthetic:3:20".parse().unwrap()],
            map_options: MapOptions::default(),
            strategies: vec!["paper".into()],
            seeds,
            first_seed,
            plan_attempts: 100,
            tuning: Tuning::default(),
            osm_offset_m: None,
            odometry_noise: 1.0,
            loop_detection_probability: None,
            front_end: mission_data::FrontEnd::Model,
            heading_bias_rad_per_m: None,
            report: false,
            out: PathBuf::from("unused"),
            resume: false,
            shard: None,
        }
    }

    #[test]
    fn first_seed_offsets_the_seeds_and_is_checked() {
        let s = spec(30, 31);
        assert!(s.check().is_ok());
        assert_eq!((s.seed(1), s.seed(30)), (31, 60));
        assert_eq!(spec(3, 1).seed(3), 3);
        // The fingerprint of a first seed of 1 is that of earlier runs (their stores resume);
        // another first seed is another experiment.
        assert!(!spec(3, 1).fingerprint().contains("first seed"));
        assert_ne!(spec(3, 1).fingerprint(), spec(3, 2).fingerprint());
        for (seeds, first) in [(3, 0), (2, u64::MAX), (1, u64::MAX)] {
            let e = spec(seeds, first).check().unwrap_err().to_string();
            assert!(e.contains("--first-seed"), "{e}");
        }
    }
}

#[cfg(test)]
mod sensor_world_tests {
    use super::*;

    /// With the sensor front end, an experiment's 3-D worlds come from the map's own OSM
    /// buildings (not only the procedural fill); with the model front end nothing is read.
    #[test]
    fn sensor_experiments_build_their_worlds_from_the_maps_osm_features() {
        let Some(file) = testdata::data_file("osm/graphhopper_bautzen.osm") else {
            return;
        };
        let map: MapSpec = file.display().to_string().parse().unwrap();
        let mut spec = super::seed_tests::spec(1, 1);
        spec.maps = vec![map];
        spec.plan_attempts = 10;
        let model = Prepared::new(&spec).unwrap();
        assert!(model.maps[0].features.is_none());
        spec.front_end = mission_data::FrontEnd::Sensor(Default::default());
        let prep = Prepared::new(&spec).unwrap();
        let m = &prep.maps[0];
        let f = m
            .features
            .as_ref()
            .expect("features read for the sensor front end");
        assert!(!f.buildings.is_empty());
        let world = World::new(&m.graph, &prep.world_params, spec.seed(1)).unwrap();
        let sw = crate::mission::sensor_world(&m.graph, &world, Some(f), &prep.config, 7)
            .unwrap()
            .unwrap();
        assert!(sw.stats.osm_buildings > 0, "{:?}", sw.stats);
        let bare = crate::mission::sensor_world(&m.graph, &world, None, &prep.config, 7)
            .unwrap()
            .unwrap();
        assert_eq!(bare.stats.osm_buildings, 0);
    }
}

#[cfg(test)]
mod replay_tests {
    #[test]
    fn replay_args_drop_what_a_merge_replaces() {
        let argv: Vec<String> = [
            "osm-alc",
            "-vv",
            "experiment",
            "a.osm",
            "--seeds",
            "3",
            "--out",
            "o",
            "--shard=1/3",
            "--resume",
            "--json",
            "--verbose",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        assert_eq!(super::replay_args(&argv), ["a.osm", "--seeds", "3"]);
    }
}
