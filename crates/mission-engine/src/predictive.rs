//! Predictive validity of the global planner's objective: does a covering circuit with a
//! better paper Eq. 5 score (D-optimality of its abstract pose graph per metre) give a lower
//! online uncertainty and a lower online position error when it is driven?
//!
//! On each map, from the default start ([`crate::start`]):
//! 1. sample covering circuits with the planner's own randomised generator (the Chinese
//!    Postman augmentation and arcroute's randomised Hierholzer, what the `random` global
//!    search draws), keeping the first `circuits` **distinct** edge sequences;
//! 2. score each with the planner's objective, [`reliability::CircuitScorer`] on the
//!    planner's default pose-graph parameters (`dopt / length`, as [`planner::global`] does),
//!    and with alternative predictors: the online uncertainty the same pose graph predicts
//!    along the route ([`reliability::online`]: its distance-weighted mean and its peak,
//!    with node poses only and with interior poses every 10 m, and the mean of its square
//!    root);
//! 3. drive each circuit in the simulator with strategy `none` (no re-plans) over seeds
//!    `1..=seeds` (seed `s` = the same world for every circuit, as in an experiment);
//! 4. per map and predictor, Spearman's ρ between the prediction and the circuit's mean (over
//!    seeds) of (a) the mean online uncertainty (D-opt of the current pose's covariance) and
//!    (b) the mean online APE, with a seeded percentile bootstrap 95 % interval
//!    ([`stats::spearman_bootstrap`]); pooled over maps by a random-effects model of the
//!    Fisher-transformed ρ (`z = atanh ρ`, variance `1.06/(n − 3)`, Fieller, Hartley &
//!    Pearson 1957; [`stats::random_effects`]).
//!
//! The planner's own plan (the local search the experiments use) is driven too, as a
//! reference: where its prediction and its simulated figures fall among the random circuits.
//!
//! Outputs (atomically, through [`outputs::OutDir`]): `predictive.json`, `predictive.md`,
//! `report.html` and `figures/*.svg|png` (scatter plots).

use crate::error::{Context, Error, Result};
use crate::input::{MapInput, MapOptions, MapSpec};
use arcroute::euler::CircuitSampler;
use arcroute::{Route, Step};
use maud::{html, PreEscaped, DOCTYPE};
use rayon::prelude::*;
use reliability::online::online_profile;
use reliability::RouteGraphParams;
use roadgraph::{NodeIx, RoadGraph};
use serde::{Deserialize, Serialize};
use sim::mission::{MissionConfig, MissionResult};
use sim::world::{World, WorldParams};
use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Fewest circuits per map (Spearman's ρ with a Fisher-z variance needs at least 4).
pub const MIN_CIRCUITS: usize = 4;
/// Most circuits per map.
pub const MAX_CIRCUITS: usize = 5_000;
/// Most seeds per circuit.
pub const MAX_SEEDS: u64 = 1_000;
/// Most missions of one run (maps × (circuits + 1) × seeds).
pub const MAX_MISSIONS: usize = 200_000;
/// Circuits drawn per distinct circuit asked for, at most, before giving up on a map whose
/// circuits are fewer than asked.
pub const DRAWS_PER_CIRCUIT: usize = 200;
/// Interior pose spacing of the "10 m" online predictors, metres.
pub const KEYFRAME_SPACING_M: f64 = 10.0;

/// What a predictive-validity run does.
#[derive(Debug, Clone)]
pub struct PredictiveSpec {
    /// The maps.
    pub maps: Vec<MapSpec>,
    /// How each map is built.
    pub map_options: MapOptions,
    /// Distinct circuits per map.
    pub circuits: usize,
    /// Seeds per circuit (seeds 1..=N).
    pub seeds: u64,
    /// Seed of the circuit sampling.
    pub sample_seed: u64,
    /// Bootstrap resamples of each ρ.
    pub bootstrap: usize,
    /// Evaluations of the planner's local search for the reference plan.
    pub plan_attempts: usize,
    /// Output folder.
    pub out: PathBuf,
    /// Keep the maps an earlier run of the same study finished in `out` (each is stored in
    /// `out/maps/` when it finishes) and run only the others.
    pub resume: bool,
}

impl PredictiveSpec {
    /// Every check that needs no map, before any work.
    pub fn check(&self) -> Result<()> {
        if self.maps.is_empty() {
            return Err(Error::option("maps", "give at least one map"));
        }
        if !(MIN_CIRCUITS..=MAX_CIRCUITS).contains(&self.circuits) {
            return Err(Error::option(
                "--circuits",
                format!(
                    "must be {MIN_CIRCUITS}..={MAX_CIRCUITS}, got {}",
                    self.circuits
                ),
            ));
        }
        if self.seeds == 0 || self.seeds > MAX_SEEDS {
            return Err(Error::option(
                "--seeds",
                format!("must be 1..={MAX_SEEDS}, got {}", self.seeds),
            ));
        }
        if !(100..=100_000).contains(&self.bootstrap) {
            return Err(Error::option(
                "--bootstrap",
                format!("must be 100..=100000 resamples, got {}", self.bootstrap),
            ));
        }
        if self.plan_attempts == 0 || self.plan_attempts > 10_000_000 {
            return Err(Error::option(
                "--plan-attempts",
                format!("must be 1..=10000000, got {}", self.plan_attempts),
            ));
        }
        let missions = self.maps.len() as u128 * (self.circuits as u128 + 1) * self.seeds as u128;
        if missions > MAX_MISSIONS as u128 {
            return Err(Error::option(
                "--seeds",
                format!(
                    "{} maps × ({} circuits + the plan) × {} seeds = {missions} missions, more \
                     than the limit of {MAX_MISSIONS}",
                    self.maps.len(),
                    self.circuits,
                    self.seeds
                ),
            ));
        }
        Ok(())
    }
}

/// The predictors of a circuit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Predictor {
    /// Paper Eq. 5: D-opt of the abstract pose graph per metre (the planner's objective;
    /// larger = more reliable, so a valid predictor has ρ < 0).
    Eq5DoptPerM,
    /// Predicted online uncertainty, distance-weighted mean (poses at nodes).
    OnlineMean,
    /// Predicted online uncertainty, peak (poses at nodes).
    OnlineMax,
    /// Predicted online uncertainty, distance-weighted mean, interior poses every 10 m.
    OnlineMean10m,
    /// Mean of the square root of the predicted online uncertainty, interior poses every
    /// 10 m (an error-like, metre-like scale).
    OnlineSd10m,
}

impl Predictor {
    /// Every predictor, in table order.
    pub const ALL: [Predictor; 5] = [
        Predictor::Eq5DoptPerM,
        Predictor::OnlineMean,
        Predictor::OnlineMax,
        Predictor::OnlineMean10m,
        Predictor::OnlineSd10m,
    ];

    /// Short description for tables.
    pub fn describe(self) -> &'static str {
        match self {
            Predictor::Eq5DoptPerM => "Eq. 5 D-opt per metre (the planner's objective)",
            Predictor::OnlineMean => "predicted online uncertainty, mean along the route",
            Predictor::OnlineMax => "predicted online uncertainty, peak",
            Predictor::OnlineMean10m => "predicted online uncertainty, mean, poses every 10 m",
            Predictor::OnlineSd10m => "√(predicted online uncertainty), mean, poses every 10 m",
        }
    }

    /// The sign of ρ a valid predictor has (−1: larger prediction, lower outcome).
    pub fn expected_sign(self) -> f64 {
        match self {
            Predictor::Eq5DoptPerM => -1.0,
            _ => 1.0,
        }
    }

    fn index(self) -> usize {
        Predictor::ALL.iter().position(|&p| p == self).unwrap_or(0)
    }
}

/// The simulated outcomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Mean over keyframes of the online uncertainty (D-opt), then over seeds.
    Uncertainty,
    /// Mean online APE (m), then mean over seeds.
    Ape,
}

impl Outcome {
    /// Both, in table order.
    pub const ALL: [Outcome; 2] = [Outcome::Uncertainty, Outcome::Ape];

    /// Description for tables.
    pub fn describe(self) -> &'static str {
        match self {
            Outcome::Uncertainty => "mean online uncertainty",
            Outcome::Ape => "mean online APE",
        }
    }
}

/// One circuit: its predictions and its simulated figures over the seeds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CircuitResult {
    /// The predictions, in [`Predictor::ALL`] order.
    pub predictions: [f64; 5],
    /// Mean over seeds of the mission's mean online uncertainty (D-opt).
    pub uncertainty_mean: f64,
    /// Sample standard deviation over seeds of the same.
    pub uncertainty_sd: f64,
    /// Mean over seeds of the mission's mean online APE, metres.
    pub ape_mean_m: f64,
    /// Sample standard deviation over seeds of the same, metres.
    pub ape_sd_m: f64,
    /// Per seed: the mission's mean online uncertainty.
    pub uncertainty_by_seed: Vec<f64>,
    /// Per seed: the mission's mean online APE, metres.
    pub ape_by_seed_m: Vec<f64>,
    /// Missions stopped by the travel guard.
    pub truncated: usize,
}

impl CircuitResult {
    fn outcome(&self, o: Outcome) -> f64 {
        match o {
            Outcome::Uncertainty => self.uncertainty_mean,
            Outcome::Ape => self.ape_mean_m,
        }
    }
    fn by_seed(&self, o: Outcome) -> &[f64] {
        match o {
            Outcome::Uncertainty => &self.uncertainty_by_seed,
            Outcome::Ape => &self.ape_by_seed_m,
        }
    }
}

/// Spearman's ρ of one predictor against one outcome.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Correlation {
    /// The predictor.
    pub predictor: Predictor,
    /// The outcome.
    pub outcome: Outcome,
    /// ρ with its bootstrap interval; `None` when undefined (see `note`).
    pub rho: Option<stats::SpearmanCi>,
    /// Why ρ is undefined (e.g. every circuit has the same prediction).
    pub note: Option<String>,
}

/// Where the planner's plan falls among the sampled circuits.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlanReference {
    /// Its figures.
    pub circuit: CircuitResult,
    /// Fraction of sampled circuits with a smaller Eq. 5 score (1 = the plan scores best).
    pub eq5_percentile: f64,
    /// Fraction of sampled circuits with a larger simulated mean uncertainty (1 = best).
    pub uncertainty_percentile: f64,
    /// Fraction of sampled circuits with a larger simulated mean APE (1 = best).
    pub ape_percentile: f64,
}

/// How much of the circuit-to-circuit spread of an outcome's seed means is not seed noise:
/// `1 − (mean within-circuit variance / seeds) / variance of the circuit means`, clamped to
/// [0, 1] (the reliability of a mean over the seeds; `None` with one seed).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Reliability {
    /// The outcome.
    pub outcome: Outcome,
    /// The reliability, 0..=1.
    pub value: Option<f64>,
}

/// The figures of one map.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MapResult {
    /// Map label.
    pub map: String,
    /// Road-graph nodes.
    pub nodes: usize,
    /// Road-graph edges.
    pub edges: usize,
    /// Start node of every circuit.
    pub start: NodeIx,
    /// Length of every covering circuit (they share one edge multiset), metres.
    pub circuit_length_m: f64,
    /// Circuits drawn to find the distinct ones.
    pub draws: usize,
    /// Missions simulated on this map ((circuits + the plan) × seeds).
    pub missions: usize,
    /// The distinct circuits (fewer than asked when the map has fewer).
    pub circuits: Vec<CircuitResult>,
    /// Spearman's ρ of every predictor against every outcome.
    pub correlations: Vec<Correlation>,
    /// Reliability of the simulated circuit means.
    pub reliability: Vec<Reliability>,
    /// The planner's plan among them.
    pub plan: PlanReference,
}

/// ρ pooled over the maps.
#[derive(Debug, Clone, Serialize)]
pub struct PooledCorrelation {
    /// The predictor.
    pub predictor: Predictor,
    /// The outcome.
    pub outcome: Outcome,
    /// Maps pooled (those with a defined ρ and more than 3 circuits).
    pub maps: usize,
    /// Pooled ρ (`tanh` of the pooled Fisher z).
    pub rho: f64,
    /// 95 % interval, lower end.
    pub ci_low: f64,
    /// 95 % interval, upper end.
    pub ci_high: f64,
    /// Two-sided p-value of ρ = 0.
    pub p_value: f64,
    /// Between-map heterogeneity I² (0..=1).
    pub i2: f64,
}

/// Everything a run found (`predictive.json`).
#[derive(Debug, Clone, Serialize)]
pub struct PredictiveSummary {
    /// Circuits asked for per map.
    pub circuits: usize,
    /// Seeds per circuit.
    pub seeds: u64,
    /// Seed of the circuit sampling.
    pub sample_seed: u64,
    /// Bootstrap resamples per ρ.
    pub bootstrap: usize,
    /// The pose-graph parameters of the predictions (the planner's defaults).
    pub route_graph: RouteGraphParams,
    /// Per map.
    pub maps: Vec<MapResult>,
    /// Pooled over maps.
    pub pooled: Vec<PooledCorrelation>,
    /// Missions simulated.
    pub missions: usize,
    /// Wall time, seconds (not in `predictive.json`).
    #[serde(skip)]
    pub elapsed_s: f64,
    /// The output folder (not in `predictive.json`).
    #[serde(skip)]
    pub out: PathBuf,
}

/// The distinct circuits of one map and their predictions.
struct Prepared {
    label: String,
    graph: RoadGraph,
    start: NodeIx,
    length_m: f64,
    draws: usize,
    /// Sampled circuits, then the plan last.
    routes: Vec<Route>,
    predictions: Vec<[f64; 5]>,
}

/// The predictions of one circuit, in [`Predictor::ALL`] order.
fn predict(
    g: &RoadGraph,
    route: &Route,
    scorer: &reliability::CircuitScorer,
    params: &RouteGraphParams,
) -> Result<[f64; 5]> {
    let eq5 = scorer.dopt(scorer.log_det(route)?) / scorer.length_m();
    let nodes = online_profile(g, route, params)?;
    let fine = online_profile(
        g,
        route,
        &RouteGraphParams {
            keyframe_spacing_m: Some(KEYFRAME_SPACING_M),
            ..*params
        },
    )?;
    Ok([eq5, nodes.mean(), nodes.max(), fine.mean(), fine.mean_sd()])
}

/// Up to `n` distinct circuits from the planner's randomised generator, and the draws made.
fn sample_circuits(
    g: &RoadGraph,
    problem: &planner::global::Problem,
    n: usize,
    seed: u64,
) -> Result<(Vec<Route>, usize)> {
    let mut sampler = CircuitSampler::new(&problem.augmented, problem.start, seed)?;
    let mut seen: HashSet<Vec<Step>> = HashSet::new();
    let mut routes = Vec::with_capacity(n);
    let mut draws = 0;
    while routes.len() < n && draws < n * DRAWS_PER_CIRCUIT {
        let steps = sampler.sample_steps().to_vec();
        draws += 1;
        if seen.insert(steps.clone()) {
            routes.push(Route::from_steps(g, problem.start, steps)?);
        }
    }
    Ok((routes, draws))
}

fn prepare(spec: &PredictiveSpec, map: &MapSpec) -> Result<Prepared> {
    let label = map.label();
    let graph = MapInput {
        spec: map.clone(),
        options: spec.map_options.clone(),
    }
    .load()?
    .graph;
    if graph.edges.is_empty() {
        return Err(Error::EmptyGraph {
            map: label,
            what: "edge",
        });
    }
    let start = crate::start::default_start(&graph).unwrap_or(NodeIx(0));
    let params = planner::global::GlobalSearchParams::default().route_graph;
    let problem = planner::global::Problem::new(&graph, start, &params)
        .with_context(|| format!("covering circuits of {label}"))?;
    let (mut routes, draws) = sample_circuits(&graph, &problem, spec.circuits, spec.sample_seed)
        .with_context(|| format!("sampling circuits of {label}"))?;
    if routes.len() < MIN_CIRCUITS {
        return Err(Error::option(
            "--circuits",
            format!(
                "{label} has only {} distinct covering circuits from {start} in {draws} draws; \
                 at least {MIN_CIRCUITS} are needed",
                routes.len()
            ),
        ));
    }
    if routes.len() < spec.circuits {
        tracing::warn!(
            "{label}: only {} distinct circuits in {draws} draws (asked for {})",
            routes.len(),
            spec.circuits
        );
    }
    routes.push(
        crate::plan::experiment_plan(&graph, start, spec.plan_attempts)
            .with_context(|| format!("planning on {label}"))?,
    );
    let predictions = routes
        .par_iter()
        .map(|r| predict(&graph, r, &problem.scorer, &params))
        .collect::<Result<Vec<_>>>()
        .with_context(|| format!("predicting on {label}"))?;
    Ok(Prepared {
        label,
        start,
        length_m: problem.scorer.length_m(),
        draws,
        graph,
        routes,
        predictions,
    })
}

fn mean_sd(x: &[f64]) -> (f64, f64) {
    let m = stats::mean(x).unwrap_or(f64::NAN);
    let s = stats::sd(x).unwrap_or(f64::NAN);
    (m, s)
}

/// Fraction of `xs` strictly below `v` (ties count half).
fn fraction_below(xs: &[f64], v: f64) -> f64 {
    let below = xs.iter().filter(|&&x| x < v).count() as f64;
    let ties = xs.iter().filter(|&&x| x == v).count() as f64;
    (below + 0.5 * ties) / xs.len().max(1) as f64
}

fn reliability_of(cs: &[CircuitResult], o: Outcome, seeds: u64) -> Option<f64> {
    if seeds < 2 || cs.len() < 2 {
        return None;
    }
    let means: Vec<f64> = cs.iter().map(|c| c.outcome(o)).collect();
    let between = stats::variance(&means).ok()?;
    let within = cs
        .iter()
        .filter_map(|c| stats::variance(c.by_seed(o)).ok())
        .sum::<f64>()
        / cs.len() as f64;
    if between.is_nan() || between <= 0.0 {
        return Some(0.0);
    }
    Some((1.0 - within / seeds as f64 / between).clamp(0.0, 1.0))
}

fn correlate(
    cs: &[CircuitResult],
    p: Predictor,
    o: Outcome,
    resamples: usize,
    seed: u64,
) -> Correlation {
    let x: Vec<f64> = cs.iter().map(|c| c.predictions[p.index()]).collect();
    let y: Vec<f64> = cs.iter().map(|c| c.outcome(o)).collect();
    match stats::spearman_bootstrap(&x, &y, resamples, 0.95, seed) {
        Ok(r) => Correlation {
            predictor: p,
            outcome: o,
            rho: Some(r),
            note: None,
        },
        Err(e) => Correlation {
            predictor: p,
            outcome: o,
            rho: None,
            note: Some(e.to_string()),
        },
    }
}

/// Random-effects pooling of the per-map ρ on Fisher's z scale.
fn pool(maps: &[MapResult], p: Predictor, o: Outcome) -> Option<PooledCorrelation> {
    let studies: Vec<stats::Study> = maps
        .iter()
        .filter_map(|m| {
            let c = m
                .correlations
                .iter()
                .find(|c| c.predictor == p && c.outcome == o)?;
            let r = c.rho?;
            (r.n > 3).then(|| stats::Study {
                effect: r.rho.clamp(-0.999_999, 0.999_999).atanh(),
                variance: 1.06 / (r.n as f64 - 3.0),
            })
        })
        .collect();
    let re = stats::random_effects(&studies, 0.95).ok()?;
    Some(PooledCorrelation {
        predictor: p,
        outcome: o,
        maps: studies.len(),
        rho: re.pooled.tanh(),
        ci_low: re.ci_low.tanh(),
        ci_high: re.ci_high.tanh(),
        p_value: re.p_value,
        i2: re.i2,
    })
}

/// What identifies one map's result in the resume store: everything that changes it (not
/// the other maps of the run).
fn map_fingerprint(spec: &PredictiveSpec, map: &MapSpec) -> String {
    format!(
        "osm-alc predictive v1\nmap {map:?}\nmap options {:?}\ncircuits {}\nseeds {}\n\
         sample seed {}\nbootstrap {}\nplan attempts {}\n",
        spec.map_options,
        spec.circuits,
        spec.seeds,
        spec.sample_seed,
        spec.bootstrap,
        spec.plan_attempts
    )
}

/// A finished map in the resume store (`out/maps/*.postcard`).
#[derive(Serialize, Deserialize)]
struct Stored {
    fingerprint: String,
    result: MapResult,
}

fn store_path(spec: &PredictiveSpec, map: &MapSpec) -> PathBuf {
    spec.out.join("maps").join(format!(
        "{}.postcard",
        report::plots::sanitize(&map.label())
    ))
}

/// A map finished by an earlier run of the same study (an unreadable or foreign file is
/// run again).
fn load_stored(spec: &PredictiveSpec, map: &MapSpec) -> Option<MapResult> {
    let bytes = std::fs::read(store_path(spec, map)).ok()?;
    let s: Stored = postcard::from_bytes(&bytes).ok()?;
    (s.fingerprint == map_fingerprint(spec, map)).then_some(s.result)
}

fn save_stored(spec: &PredictiveSpec, map: &MapSpec, result: &MapResult) -> Result<()> {
    let stored = Stored {
        fingerprint: map_fingerprint(spec, map),
        result: result.clone(),
    };
    let bytes = postcard::to_stdvec(&stored).map_err(Error::Encode)?;
    crate::output::write_file(&store_path(spec, map), &bytes)
}

fn take_folder(spec: &PredictiveSpec) -> Result<outputs::OutDir> {
    let inputs: Vec<&std::path::Path> = spec.maps.iter().map(|m| m.file.as_path()).collect();
    let out = if spec.resume {
        crate::output::resume_out_dir(&spec.out, Some(spec.sample_seed))?
    } else {
        crate::output::take_out_dir(&spec.out, Some(spec.sample_seed), &inputs)?
    };
    let store = spec.out.join("maps");
    if !spec.resume && store.exists() {
        std::fs::remove_dir_all(&store).map_err(|source| Error::Write {
            path: store.clone(),
            source,
        })?;
    }
    crate::output::create_dir(&store)?;
    Ok(out)
}

/// FNV-1a of a label: a per-map bootstrap seed that does not depend on the other maps.
fn label_hash(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Simulate every circuit of one prepared map over the seeds and compute its figures.
fn simulate_map(
    spec: &PredictiveSpec,
    p: &Prepared,
    on_mission: &(dyn Fn() + Sync),
) -> Result<MapResult> {
    let config = MissionConfig::default();
    let world_params = WorldParams::default();
    let tasks: Vec<(usize, u64)> = (0..p.routes.len())
        .flat_map(|c| (1..=spec.seeds).map(move |s| (c, s)))
        .collect();
    let missions: Vec<MissionResult> = tasks
        .par_iter()
        .map(|&(c, seed)| {
            let world = World::new(&p.graph, &world_params, seed)
                .with_context(|| format!("world of {}", p.label))?;
            let r = sim::mission::run_mission(
                &p.graph,
                &world,
                &p.routes[c],
                &mut planner::FollowRoute,
                &config,
                seed,
            )
            .with_context(|| format!("circuit {c} on {}, seed {seed}", p.label))?;
            on_mission();
            Ok(r)
        })
        .collect::<Result<_>>()?;
    let seeds = spec.seeds as usize;
    let mut cs: Vec<CircuitResult> = missions
        .chunks(seeds)
        .zip(&p.predictions)
        .map(|(rs, pred)| {
            let unc: Vec<f64> = rs.iter().map(|r| r.metrics.avg_uncertainty_dopt).collect();
            let ape: Vec<f64> = rs.iter().map(|r| r.metrics.online_ape.mean).collect();
            let (um, us) = mean_sd(&unc);
            let (am, asd) = mean_sd(&ape);
            CircuitResult {
                predictions: *pred,
                uncertainty_mean: um,
                uncertainty_sd: us,
                ape_mean_m: am,
                ape_sd_m: asd,
                uncertainty_by_seed: unc,
                ape_by_seed_m: ape,
                truncated: rs.iter().filter(|r| r.metrics.truncated).count(),
            }
        })
        .collect();
    let plan = cs
        .pop()
        .ok_or_else(|| Error::option("maps", format!("{}: no circuit", p.label)))?;
    let col = |f: fn(&CircuitResult) -> f64| cs.iter().map(f).collect::<Vec<f64>>();
    let plan_ref = PlanReference {
        eq5_percentile: fraction_below(&col(|c| c.predictions[0]), plan.predictions[0]),
        uncertainty_percentile: 1.0
            - fraction_below(&col(|c| c.uncertainty_mean), plan.uncertainty_mean),
        ape_percentile: 1.0 - fraction_below(&col(|c| c.ape_mean_m), plan.ape_mean_m),
        circuit: plan,
    };
    let base = spec.sample_seed ^ label_hash(&p.label);
    let mut correlations = Vec::new();
    for (i, pr) in Predictor::ALL.iter().enumerate() {
        for (j, o) in Outcome::ALL.iter().enumerate() {
            let seed = base ^ (((i as u64) << 4) | j as u64);
            correlations.push(correlate(&cs, *pr, *o, spec.bootstrap, seed));
        }
    }
    let reliability = Outcome::ALL
        .iter()
        .map(|&o| Reliability {
            outcome: o,
            value: reliability_of(&cs, o, spec.seeds),
        })
        .collect();
    Ok(MapResult {
        map: p.label.clone(),
        nodes: p.graph.nodes.len(),
        edges: p.graph.edges.len(),
        start: p.start,
        circuit_length_m: p.length_m,
        draws: p.draws,
        missions: missions.len(),
        circuits: cs,
        correlations,
        reliability,
        plan: plan_ref,
    })
}

/// Run the study (see the module docs): check, then map by map sample and predict the
/// circuits and simulate every circuit × seed in parallel (`on_mission` after each), storing
/// each finished map; then pool and write the outputs. With [`PredictiveSpec::resume`] the
/// maps an earlier run of the same study finished in the folder are read, not run again.
pub fn run(spec: &PredictiveSpec, on_mission: &(dyn Fn() + Sync)) -> Result<PredictiveSummary> {
    let t0 = std::time::Instant::now();
    spec.check()?;
    let mut out = take_folder(spec)?;
    let mut maps = Vec::with_capacity(spec.maps.len());
    for map in &spec.maps {
        if spec.resume {
            if let Some(r) = load_stored(spec, map) {
                maps.push(r);
                continue;
            }
        }
        let p = prepare(spec, map)?;
        let r = simulate_map(spec, &p, on_mission)?;
        save_stored(spec, map, &r)?;
        maps.push(r);
    }
    let pooled = Predictor::ALL
        .iter()
        .flat_map(|&p| Outcome::ALL.iter().map(move |&o| (p, o)))
        .filter_map(|(p, o)| pool(&maps, p, o))
        .collect();
    let summary = PredictiveSummary {
        circuits: spec.circuits,
        seeds: spec.seeds,
        sample_seed: spec.sample_seed,
        bootstrap: spec.bootstrap,
        route_graph: planner::global::GlobalSearchParams::default().route_graph,
        missions: maps.iter().map(|m| m.missions).sum(),
        maps,
        pooled,
        elapsed_s: t0.elapsed().as_secs_f64(),
        out: spec.out.clone(),
    };
    write_outputs(&mut out, &summary)?;
    out.finish()?;
    Ok(summary)
}

/// `ρ [low, high]` with two decimals, or the reason it is undefined.
fn fmt_rho(c: &Correlation) -> String {
    match &c.rho {
        Some(r) => format!("{:+.2} [{:+.2}, {:+.2}]", r.rho, r.ci_low, r.ci_high),
        None => "undefined".into(),
    }
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{v:.2}"))
}

/// The results as Markdown (`predictive.md`).
pub fn markdown(s: &PredictiveSummary) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "Spearman ρ between each predictor and the simulated outcome (circuit means over {} \
         seeds, strategy `none`), with percentile bootstrap 95 % intervals ({} resamples). Eq. 5 \
         is the planner's objective (larger = more reliable: a valid predictor has ρ < 0); the \
         online predictors are predicted uncertainties (a valid one has ρ > 0). {} missions.\n",
        s.seeds, s.bootstrap, s.missions
    );
    let _ = writeln!(t, "Predictors:\n");
    for p in Predictor::ALL {
        let _ = writeln!(t, "- `{}`: {}", serde_name(p), p.describe());
    }
    let _ = writeln!(t, "\n## Per map\n");
    let _ = write!(
        t,
        "| map | nodes | circuits (draws) | length (m) | outcome |"
    );
    for p in Predictor::ALL {
        let _ = write!(t, " `{}` |", serde_name(p));
    }
    let _ = writeln!(t, " reliability |");
    let _ = writeln!(t, "|---|---:|---:|---:|---|{}---:|", "---:|".repeat(5));
    for m in &s.maps {
        for o in Outcome::ALL {
            let _ = write!(
                t,
                "| {} | {} | {} ({}) | {:.0} | {} |",
                m.map,
                m.nodes,
                m.circuits.len(),
                m.draws,
                m.circuit_length_m,
                o.describe()
            );
            for p in Predictor::ALL {
                let c = m
                    .correlations
                    .iter()
                    .find(|c| c.predictor == p && c.outcome == o);
                let _ = write!(t, " {} |", c.map_or("–".into(), fmt_rho));
            }
            let rel = m
                .reliability
                .iter()
                .find(|r| r.outcome == o)
                .and_then(|r| r.value);
            let _ = writeln!(t, " {} |", fmt_opt(rel));
        }
    }
    let _ = writeln!(
        t,
        "\nReliability = share of the circuit-to-circuit spread of the simulated means that is \
         not seed noise (1 − within-circuit variance / seeds / between-circuit variance).\n"
    );
    let _ = writeln!(t, "## Pooled over maps (random effects on Fisher z)\n");
    let _ = writeln!(
        t,
        "| predictor | outcome | maps | ρ [95 % CI] | p | I² |\n|---|---|---:|---:|---:|---:|"
    );
    for p in &s.pooled {
        let _ = writeln!(
            t,
            "| `{}` | {} | {} | {:+.2} [{:+.2}, {:+.2}] | {:.2e} | {:.0} % |",
            serde_name(p.predictor),
            p.outcome.describe(),
            p.maps,
            p.rho,
            p.ci_low,
            p.ci_high,
            p.p_value,
            100.0 * p.i2
        );
    }
    let _ = writeln!(t, "\n## The planner's plan among the sampled circuits\n");
    let _ = writeln!(
        t,
        "Share of the sampled circuits that the plan beats (1 = best of all): on the Eq. 5 \
         score, and on the simulated means.\n\n\
         | map | Eq. 5 | mean uncertainty | mean APE | plan APE (m) | sampled APE (m), median [min, max] |\n\
         |---|---:|---:|---:|---:|---:|"
    );
    for m in &s.maps {
        let mut apes: Vec<f64> = m.circuits.iter().map(|c| c.ape_mean_m).collect();
        apes.sort_by(f64::total_cmp);
        let med = apes.get(apes.len() / 2).copied().unwrap_or(f64::NAN);
        let _ = writeln!(
            t,
            "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} [{:.2}, {:.2}] |",
            m.map,
            m.plan.eq5_percentile,
            m.plan.uncertainty_percentile,
            m.plan.ape_percentile,
            m.plan.circuit.ape_mean_m,
            med,
            apes.first().copied().unwrap_or(f64::NAN),
            apes.last().copied().unwrap_or(f64::NAN)
        );
    }
    t
}

fn serde_name(p: Predictor) -> String {
    serde_json::to_value(p)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// Scatter panels of `predictor` against `outcome`, one per map.
fn scatter(
    s: &PredictiveSummary,
    predictor: Predictor,
    outcome: Outcome,
) -> Result<report::plots::Figure> {
    let panels: Vec<report::plots::scatter::Panel> = s
        .maps
        .iter()
        .map(|m| {
            let c = m
                .correlations
                .iter()
                .find(|c| c.predictor == predictor && c.outcome == outcome);
            report::plots::scatter::Panel {
                title: format!(
                    "{}: ρ = {}",
                    short_label(&m.map),
                    c.map_or("–".into(), fmt_rho)
                ),
                x_label: serde_name(predictor),
                y_label: match outcome {
                    Outcome::Uncertainty => "mean online uncertainty (D-opt)".into(),
                    Outcome::Ape => "mean online APE (m)".into(),
                },
                points: m
                    .circuits
                    .iter()
                    .map(|c| {
                        let (y, sd) = match outcome {
                            Outcome::Uncertainty => (c.uncertainty_mean, c.uncertainty_sd),
                            Outcome::Ape => (c.ape_mean_m, c.ape_sd_m),
                        };
                        // error bar: standard error of the mean over seeds
                        (
                            c.predictions[predictor.index()],
                            y,
                            sd / (s.seeds as f64).sqrt(),
                        )
                    })
                    .collect(),
            }
        })
        .collect();
    let name = format!(
        "scatter_{}_{}",
        serde_name(predictor),
        serde_name_o(outcome)
    );
    Ok(report::plots::scatter::scatter_panels(
        &name,
        &format!(
            "{} against the {} of each sampled circuit (mean over seeds ± standard error), one \
             panel per map",
            predictor.describe(),
            outcome.describe()
        ),
        &panels,
        5,
    )?)
}

/// A map label short enough for a panel title: the file stem without the extract's source
/// prefix, at most 20 characters.
fn short_label(label: &str) -> String {
    let stem = label.split('@').next().unwrap_or(label);
    let stem = stem
        .trim_start_matches("graphhopper_")
        .trim_start_matches("pyrosm_");
    stem.chars().take(20).collect()
}

fn serde_name_o(o: Outcome) -> &'static str {
    match o {
        Outcome::Uncertainty => "uncertainty",
        Outcome::Ape => "ape",
    }
}

/// The predictor/outcome pairs drawn as scatter figures.
const FIGURES: [(Predictor, Outcome); 4] = [
    (Predictor::Eq5DoptPerM, Outcome::Uncertainty),
    (Predictor::Eq5DoptPerM, Outcome::Ape),
    (Predictor::OnlineMean10m, Outcome::Uncertainty),
    (Predictor::OnlineMean10m, Outcome::Ape),
];

fn write_outputs(out: &mut outputs::OutDir, s: &PredictiveSummary) -> Result<()> {
    let md = markdown(s);
    crate::output::put(out, "predictive.md", md.as_bytes())?;
    crate::output::put(
        out,
        "predictive.json",
        crate::output::to_json(s)?.as_bytes(),
    )?;
    let mut figs = Vec::new();
    for (p, o) in FIGURES {
        let f = scatter(s, p, o)?;
        crate::output::put(out, &format!("figures/{}.svg", f.name), f.svg.as_bytes())?;
        crate::output::put(out, &format!("figures/{}.png", f.name), &f.png)?;
        figs.push(f);
    }
    let page = html! {
        (DOCTYPE)
        html lang="en" {
            head {
                meta charset="utf-8";
                title { "osm-alc: predictive validity of the global planner's objective" }
                style { (PreEscaped("body{font-family:sans-serif;margin:2em;max-width:1800px}\
                    table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ccc;\
                    padding:3px 6px}svg{max-width:100%;height:auto}")) }
            }
            body {
                h1 { "Predictive validity of the global planner's objective (paper Eq. 5)" }
                p {
                    (s.maps.len()) " maps, " (s.circuits) " distinct covering circuits each, "
                    (s.seeds) " seeds per circuit, " (s.missions) " missions (strategy "
                    code { "none" } ") in " (format!("{:.0}", s.elapsed_s)) " s."
                }
                @for f in &figs {
                    figure {
                        (PreEscaped(f.svg.find("<svg").map_or(f.svg.as_str(), |i| &f.svg[i..])))
                        figcaption { (f.title) }
                    }
                }
                h2 { "Tables" }
                pre { (md) }
            }
        }
    };
    crate::output::put(out, "report.html", page.into_string().as_bytes())?;
    Ok(())
}

/// The human summary of a run: the pooled table and where the files are.
pub fn human(s: &PredictiveSummary) -> String {
    let mut t = String::new();
    for p in &s.pooled {
        let _ = writeln!(
            t,
            "{:<16} vs {:<24} pooled ρ {:+.2} [{:+.2}, {:+.2}] over {} maps",
            serde_name(p.predictor),
            p.outcome.describe(),
            p.rho,
            p.ci_low,
            p.ci_high,
            p.maps
        );
    }
    let _ = write!(
        t,
        "{} missions in {:.1} s; written to {}",
        s.missions,
        s.elapsed_s,
        s.out.display()
    );
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(out: PathBuf) -> PredictiveSpec {
        PredictiveSpec {
            maps: vec!["synthetic:3:12".parse().unwrap()],
            map_options: MapOptions::default(),
            circuits: 50,
            seeds: 10,
            sample_seed: 1,
            bootstrap: 2000,
            plan_attempts: 200,
            out,
            resume: false,
        }
    }

    #[test]
    fn options_are_bounded_before_any_work() {
        let dir = tempfile::tempdir().unwrap();
        let ok = spec(dir.path().join("x"));
        assert!(ok.check().is_ok());
        for bad in [
            PredictiveSpec {
                circuits: 3,
                ..ok.clone()
            },
            PredictiveSpec {
                circuits: MAX_CIRCUITS + 1,
                ..ok.clone()
            },
            PredictiveSpec {
                seeds: 0,
                ..ok.clone()
            },
            PredictiveSpec {
                seeds: MAX_SEEDS + 1,
                ..ok.clone()
            },
            PredictiveSpec {
                bootstrap: 10,
                ..ok.clone()
            },
            PredictiveSpec {
                plan_attempts: 0,
                ..ok.clone()
            },
            PredictiveSpec {
                maps: vec![],
                ..ok.clone()
            },
            PredictiveSpec {
                circuits: 5000,
                seeds: 1000,
                ..ok.clone()
            },
        ] {
            let e = bad.check().unwrap_err();
            assert_eq!(e.class(), crate::ErrorClass::BadInput, "{e}");
        }
        // refused before the folder is taken
        assert!(!dir.path().join("x").exists());
    }

    #[test]
    fn sampled_circuits_are_distinct_valid_covers() {
        let g = roadgraph::synthetic::grid(3, 4, 50.0);
        let params = RouteGraphParams::default();
        let problem = planner::global::Problem::new(&g, NodeIx(0), &params).unwrap();
        let (routes, draws) = sample_circuits(&g, &problem, 40, 7).unwrap();
        assert_eq!(routes.len(), 40);
        assert!(draws >= 40);
        let set: HashSet<&Vec<Step>> = routes.iter().map(|r| &r.steps).collect();
        assert_eq!(set.len(), 40, "distinct edge sequences");
        for r in &routes {
            assert!(r.is_closed() && r.nodes[0] == NodeIx(0));
            assert!((r.length_m - problem.scorer.length_m()).abs() < 1e-6);
            // the planner's score and a direct factorisation agree
            let direct = reliability::score_route(&g, r, &params).unwrap();
            let p = predict(&g, r, &problem.scorer, &params).unwrap();
            assert!((p[0] - direct.dopt_per_m).abs() <= 1e-9 * direct.dopt_per_m);
            assert!(p[1] > 0.0 && p[2] >= p[1] && p[3] > 0.0 && p[4] > 0.0);
        }
        // a single cycle has one circuit per direction: fewer than asked, no endless loop
        let ring = roadgraph::synthetic::grid(2, 2, 50.0);
        let problem = planner::global::Problem::new(&ring, NodeIx(0), &params).unwrap();
        let (routes, draws) = sample_circuits(&ring, &problem, 10, 1).unwrap();
        assert!(routes.len() <= 2);
        assert_eq!(draws, 10 * DRAWS_PER_CIRCUIT);
    }

    #[test]
    fn percentiles_and_reliability() {
        assert_eq!(fraction_below(&[1.0, 2.0, 3.0, 4.0], 3.0), 0.625);
        let c = |m: f64, by: Vec<f64>| CircuitResult {
            predictions: [0.0; 5],
            uncertainty_mean: m,
            uncertainty_sd: 0.0,
            ape_mean_m: m,
            ape_sd_m: 0.0,
            uncertainty_by_seed: by.clone(),
            ape_by_seed_m: by,
            truncated: 0,
        };
        // no seed noise: every bit of the spread is the circuits'
        let cs = vec![c(1.0, vec![1.0, 1.0]), c(2.0, vec![2.0, 2.0])];
        assert_eq!(reliability_of(&cs, Outcome::Ape, 2), Some(1.0));
        // seed noise much larger than the spread of the means: none of it
        let cs = vec![c(1.0, vec![-9.0, 11.0]), c(1.1, vec![-8.9, 11.1])];
        assert_eq!(reliability_of(&cs, Outcome::Ape, 2), Some(0.0));
        assert_eq!(reliability_of(&cs, Outcome::Ape, 1), None);
    }
}
