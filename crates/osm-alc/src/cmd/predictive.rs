//! `osm-alc predictive`: predictive validity of the global planner's objective (paper Eq. 5)
//! — Spearman ρ between each sampled circuit's prediction and its simulated online
//! uncertainty and APE (`mission_engine::predictive`).

use super::Output;
use mission_engine::predictive::PredictiveSpec;
use std::path::PathBuf;

/// Arguments of `osm-alc predictive`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Maps: `FILE` or `FILE@MIN_LON,MIN_LAT,MAX_LON,MAX_LAT` (a crop in degrees).
    #[arg(required = true)]
    pub maps: Vec<String>,
    /// Distinct covering circuits sampled per map.
    #[arg(long, default_value_t = 50)]
    pub circuits: usize,
    /// Seeds per circuit (seeds 1..=N; seed s is the same world for every circuit).
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// Seed of the circuit sampling.
    #[arg(long, default_value_t = 1)]
    pub sample_seed: u64,
    /// Bootstrap resamples of each ρ.
    #[arg(long, default_value_t = 2000)]
    pub bootstrap: usize,
    /// Evaluations of the planner's local search for the reference plan.
    #[arg(long, default_value_t = 2000)]
    pub plan_attempts: usize,
    /// Output folder (predictive.json, predictive.md, report.html, figures/).
    #[arg(long, default_value = "predictive")]
    pub out: PathBuf,
    /// Road profile for OSM input.
    #[arg(long, default_value = "drive")]
    pub profile: String,
    /// Merge intersections closer than this many metres.
    #[arg(long)]
    pub consolidate: Option<f64>,
    /// Keep the maps an interrupted run of the same study finished in --out (each is stored
    /// in `maps/` when it finishes) and run only the rest.
    #[arg(long)]
    pub resume: bool,
    /// Remove the dead-end stubs a crop leaves where roads leave the box (the graph's 2-core).
    #[arg(long)]
    pub prune_dead_ends: bool,
}

/// Run `osm-alc predictive`.
pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let (maps, map_options) = mission_engine::input::multi_map(
        &args.maps,
        args.profile,
        args.consolidate,
        args.prune_dead_ends,
    )?;
    let spec = PredictiveSpec {
        maps,
        map_options,
        circuits: args.circuits,
        seeds: args.seeds,
        sample_seed: args.sample_seed,
        bootstrap: args.bootstrap,
        plan_attempts: args.plan_attempts,
        out: args.out,
        resume: args.resume,
    };
    spec.check()?;
    let total = spec.maps.len() as u64 * (spec.circuits as u64 + 1) * spec.seeds;
    let pb = super::missions_bar(total, out.json);
    let s = mission_engine::predictive::run(&spec, &|| pb.inc(1));
    pb.finish_and_clear();
    let s = s?;
    out.emit(&s, || mission_engine::predictive::human(&s))
}
