//! The command-line arguments of `osm-alc terrain` and their call (feature `cli`): the binary
//! parses [`Args`], calls [`run`] and prints the [`Report`].

use crate::bench::{Output, Report};
use crate::error::Result;
use std::path::PathBuf;

/// Arguments of `osm-alc terrain`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The workflow.
    #[command(subcommand)]
    pub what: What,
}

/// The terrain workflows.
#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// Train a random forest on labelled clouds (classified LAS, labelled PLY) and/or
    /// synthetic scenes; report the test-split accuracy.
    #[command(
        after_help = "Examples:\n  osm-alc terrain train ../shared/data/lidar/las/*.las --out model.rf\n  osm-alc terrain train --synthetic 1,2,3 --voxel column:1.0 --out synth.rf"
    )]
    Train(TrainArgs),
    /// Label every point of a scan (KITTI .bin, nuScenes .pcd.bin, PCD, LAS, PLY) and write a
    /// PLY with a `label` property (0 road, 1 impassable, 2 obstacle).
    #[command(
        after_help = "Example:\n  osm-alc terrain predict model.rf scan.bin --out labelled.ply"
    )]
    Predict(PredictArgs),
    /// Evaluate a model on labelled clouds (all points, or the test half with --split).
    Eval(EvalArgs),
    /// Write one labelled synthetic LiDAR scan (sensor frame) as PLY.
    #[command(
        after_help = "Example:\n  osm-alc terrain synth --seed 7 --pattern spinning64 --out scan.ply"
    )]
    Synth(SynthArgs),
    /// Benchmarks against the scikit-learn reference (same code as `osm-alc bench terrain`).
    Bench(crate::bench::terrain::Args),
}

/// Forest hyper-parameters on the command line.
#[derive(clap::Args, Debug, Clone)]
pub struct ForestArgs {
    /// Number of trees.
    #[arg(long, default_value_t = 20)]
    pub trees: usize,
    /// Maximum tree depth (0 = unlimited).
    #[arg(long, default_value_t = 12)]
    pub max_depth: usize,
    /// Minimum rows per leaf.
    #[arg(long, default_value_t = 1)]
    pub min_samples_leaf: usize,
    /// Class weights: `uniform`, `balanced`, or three numbers `road,impassable,obstacle`.
    #[arg(long, default_value = "uniform")]
    pub class_weight: String,
    /// Seed of the bootstrap and feature draws.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Arguments of `osm-alc terrain train`.
#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// Labelled clouds: classified LAS (ASPRS 2 → road, 3/4/5 → impassable, others → obstacle)
    /// or PLY with a `label` property.
    pub data: Vec<PathBuf>,
    /// Where to write the model.
    #[arg(long)]
    pub out: PathBuf,
    /// Voxel grid of the features: `cube:S` or `column:S` (metres).
    #[arg(long, default_value = "cube:0.2")]
    pub voxel: String,
    /// Split every file at its median x (x < median trains, the rest tests), as the reference
    /// does; `none` trains on everything.
    #[arg(long, default_value = "median-x", value_parser = ["median-x", "none"])]
    pub split: String,
    /// Also train on synthetic scenes of these seeds (comma-separated), driven with the
    /// sub-map; seeds + 1000 are the held-out test scenes.
    #[arg(long, value_delimiter = ',')]
    pub synthetic: Vec<u64>,
    /// Scan pattern of the synthetic scenes: `livox` (Mid-360) or `spinning64`.
    #[arg(long, default_value = "livox")]
    pub pattern: String,
    /// Forest hyper-parameters.
    #[command(flatten)]
    pub forest: ForestArgs,
}

/// Arguments of `osm-alc terrain predict`.
#[derive(clap::Args, Debug)]
pub struct PredictArgs {
    /// Model file written by `osm-alc terrain train`.
    pub model: PathBuf,
    /// The scan.
    pub scan: PathBuf,
    /// Labelled PLY to write.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Arguments of `osm-alc terrain eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// Model file.
    pub model: PathBuf,
    /// Labelled clouds.
    pub data: Vec<PathBuf>,
    /// Evaluate on the test halves (x ≥ median) only.
    #[arg(long)]
    pub split: bool,
}

/// Arguments of `osm-alc terrain synth`.
#[derive(clap::Args, Debug)]
pub struct SynthArgs {
    /// Seed of the scene and the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// `livox` (Mid-360) or `spinning64`.
    #[arg(long, default_value = "livox")]
    pub pattern: String,
    /// Arc length along the main road (m).
    #[arg(long, default_value_t = 40.0)]
    pub at_m: f64,
    /// Sensor height (m).
    #[arg(long, default_value_t = 1.0)]
    pub height_m: f64,
    /// Output PLY (sensor frame, with labels).
    #[arg(long)]
    pub out: PathBuf,
}

/// Run `osm-alc terrain`: `on_tree(done, total)` after each trained tree (progress).
pub fn run(args: Args, out: Output, on_tree: &(dyn Fn(usize, usize) + Sync)) -> Result<Report> {
    use super as t;
    match args.what {
        What::Train(a) => {
            let req = t::TrainRequest {
                data: a.data,
                out: a.out,
                voxel: a.voxel,
                split_median_x: a.split == "median-x",
                synthetic: a.synthetic,
                pattern: a.pattern,
                forest: t::forest_params(
                    a.forest.trees,
                    a.forest.max_depth,
                    a.forest.min_samples_leaf,
                    &a.forest.class_weight,
                    a.forest.seed,
                )?,
            };
            let total = req.forest.n_trees;
            let done = std::sync::atomic::AtomicUsize::new(0);
            let f = t::train(&req, &|| {
                let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                on_tree(d, total)
            })?;
            out.emit(&f, || f.human())
        }
        What::Predict(a) => {
            let f = t::predict(&a.model, &a.scan, a.out.as_deref())?;
            out.emit(&f, || f.human())
        }
        What::Eval(a) => {
            let e = t::evaluate_files(&a.model, &a.data, a.split)?;
            out.emit(&e, || e.table())
        }
        What::Synth(a) => {
            let f = t::synth(a.seed, &a.pattern, a.at_m, a.height_m, &a.out)?;
            out.emit(&f, || {
                let c = f.label_counts;
                format!(
                    "{} points (road {}, impassable {}, obstacle {}) → {}",
                    f.points, c[0], c[1], c[2], f.written
                )
            })
        }
        What::Bench(a) => crate::bench::terrain::run(a, out),
    }
}
