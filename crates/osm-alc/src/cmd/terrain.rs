//! `osm-alc terrain`: train, apply, evaluate and benchmark the terrain point classifier.

use super::{BadInput, Output};
use anyhow::Context;
use serde::Serialize;
use std::path::PathBuf;
use terrain::experiment::{split_cloud, Split};
use terrain::forest::{ClassWeight, ForestParams, RandomForest};
use terrain::metrics::{evaluate, Evaluation};
use terrain::submap::SubMapParams;
use terrain::synthetic::{drive_dataset, DriveParams, LidarPattern, Scene};
use terrain::{Label, VoxelSpec};

/// Arguments of `osm-alc terrain`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand, Debug)]
enum What {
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
    Bench(super::bench_terrain::Args),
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

impl ForestArgs {
    /// The forest parameters.
    pub fn params(&self) -> anyhow::Result<ForestParams> {
        let class_weight = match self.class_weight.as_str() {
            "uniform" | "none" => ClassWeight::Uniform,
            "balanced" => ClassWeight::Balanced,
            s => {
                let v: Vec<f64> = s
                    .split(',')
                    .map(|x| x.trim().parse::<f64>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| {
                        BadInput(format!(
                            "--class-weight `{s}`: expected uniform, balanced or three numbers"
                        ))
                    })?;
                if v.len() != 3 {
                    return Err(
                        BadInput(format!("--class-weight `{s}`: expected three weights")).into(),
                    );
                }
                ClassWeight::Manual([v[0], v[1], v[2]])
            }
        };
        if self.trees == 0 {
            return Err(BadInput("--trees must be ≥ 1".into()).into());
        }
        Ok(ForestParams {
            n_trees: self.trees,
            max_depth: (self.max_depth > 0).then_some(self.max_depth),
            min_samples_leaf: self.min_samples_leaf.max(1),
            class_weight,
            seed: self.seed,
            ..ForestParams::default()
        })
    }
}

/// Arguments of `osm-alc terrain train`.
#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// Labelled clouds: classified LAS (ASPRS 2 → road, 3/4/5 → impassable, others → obstacle)
    /// or PLY with a `label` property.
    data: Vec<PathBuf>,
    /// Where to write the model.
    #[arg(long)]
    out: PathBuf,
    /// Voxel grid of the features: `cube:S` or `column:S` (metres).
    #[arg(long, default_value = "cube:0.2")]
    voxel: String,
    /// Split every file at its median x (x < median trains, the rest tests), as the reference
    /// does; `none` trains on everything.
    #[arg(long, default_value = "median-x", value_parser = ["median-x", "none"])]
    split: String,
    /// Also train on synthetic scenes of these seeds (comma-separated), driven with the
    /// sub-map; seeds + 1000 are the held-out test scenes.
    #[arg(long, value_delimiter = ',')]
    synthetic: Vec<u64>,
    /// Scan pattern of the synthetic scenes: `livox` (Mid-360) or `spinning64`.
    #[arg(long, default_value = "livox")]
    pattern: String,
    #[command(flatten)]
    forest: ForestArgs,
}

/// Arguments of `osm-alc terrain predict`.
#[derive(clap::Args, Debug)]
pub struct PredictArgs {
    /// Model file written by `osm-alc terrain train`.
    model: PathBuf,
    /// The scan.
    scan: PathBuf,
    /// Labelled PLY to write.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Arguments of `osm-alc terrain eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// Model file.
    model: PathBuf,
    /// Labelled clouds.
    data: Vec<PathBuf>,
    /// Evaluate on the test halves (x ≥ median) only.
    #[arg(long)]
    split: bool,
}

/// Arguments of `osm-alc terrain synth`.
#[derive(clap::Args, Debug)]
pub struct SynthArgs {
    /// Seed of the scene and the noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// `livox` (Mid-360) or `spinning64`.
    #[arg(long, default_value = "livox")]
    pattern: String,
    /// Arc length along the main road (m).
    #[arg(long, default_value_t = 40.0)]
    at_m: f64,
    /// Sensor height (m).
    #[arg(long, default_value_t = 1.0)]
    height_m: f64,
    /// Output PLY (sensor frame, with labels).
    #[arg(long)]
    out: PathBuf,
}

/// Parses a scan pattern name.
pub fn pattern(name: &str) -> anyhow::Result<LidarPattern> {
    match name {
        "livox" | "mid360" | "livox-mid360" => Ok(LidarPattern::livox_mid360()),
        "spinning64" | "hdl64" | "velodyne64" => Ok(LidarPattern::spinning64()),
        other => Err(BadInput(format!(
            "unknown scan pattern `{other}` (livox or spinning64)"
        ))
        .into()),
    }
}

fn voxel(s: &str) -> anyhow::Result<VoxelSpec> {
    VoxelSpec::parse(s).map_err(|e| BadInput(format!("--voxel: {e}")).into())
}

#[derive(Serialize)]
struct TrainFigures {
    model: String,
    voxel: String,
    train_rows: usize,
    test_rows: usize,
    train_time_s: f64,
    trees: usize,
    max_depth_reached: usize,
    nodes: usize,
    feature_importances: [f64; 4],
    test: Option<Evaluation>,
}

fn train(a: TrainArgs, out: Output) -> anyhow::Result<()> {
    super::check_outputs(&a.data, &[&a.out])?;
    let voxel = voxel(&a.voxel)?;
    let params = a.forest.params()?;
    if a.data.is_empty() && a.synthetic.is_empty() {
        return Err(BadInput(
            "no training data: give labelled files and/or --synthetic SEEDS".into(),
        )
        .into());
    }
    let mut all = Split::default();
    let mut names = Vec::new();
    for p in &a.data {
        let cloud = terrain::cloud::read_any(p)?;
        if a.split == "median-x" {
            let (s, _) = split_cloud(&cloud, &voxel, p)?;
            all.extend(s);
        } else {
            let labels = cloud
                .labels
                .clone()
                .ok_or_else(|| BadInput(format!("{}: has no per-point labels", p.display())))?;
            let f = terrain::features(&cloud.points, &voxel)
                .with_context(|| format!("features of {}", p.display()))?;
            all.train_x.extend(f.rows);
            all.train_y.extend(labels);
        }
        names.push(p.display().to_string());
    }
    if !a.synthetic.is_empty() {
        let drive = DriveParams {
            pattern: pattern(&a.pattern)?,
            submap: SubMapParams {
                voxel,
                ..Default::default()
            },
            ..Default::default()
        };
        for &seed in &a.synthetic {
            let (x, y) = drive_dataset(&Scene::demo(seed), &drive, seed)?;
            all.train_x.extend(x.into_iter().step_by(4));
            all.train_y.extend(y.into_iter().step_by(4));
            let (tx, ty) = drive_dataset(&Scene::demo(seed + 1000), &drive, seed + 1000)?;
            all.test_x.extend(tx);
            all.test_y.extend(ty);
            names.push(format!("synthetic:{}:seed{seed}", a.pattern));
        }
    }
    if all.train_x.is_empty() {
        return Err(BadInput("the training split is empty".into()).into());
    }
    let bar = indicatif::ProgressBar::new(params.n_trees as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("training {bar:40} {pos}/{len} trees ({elapsed})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let mut forest =
        RandomForest::fit_with_progress(&all.train_x, &all.train_y, &params, |_| bar.inc(1))?;
    let train_time_s = t0.elapsed().as_secs_f64();
    bar.finish_and_clear();
    forest.meta.voxel = Some(voxel);
    forest.meta.trained_on = names;
    forest.save(&a.out)?;
    let test =
        (!all.test_x.is_empty()).then(|| evaluate(&all.test_y, &forest.predict(&all.test_x)));
    let fig = TrainFigures {
        model: a.out.display().to_string(),
        voxel: voxel.to_string(),
        train_rows: all.train_x.len(),
        test_rows: all.test_x.len(),
        train_time_s,
        trees: forest.trees().len(),
        max_depth_reached: forest.trees().iter().map(|t| t.depth()).max().unwrap_or(0),
        nodes: forest.trees().iter().map(|t| t.node_count()).sum(),
        feature_importances: forest.feature_importances(),
        test,
    };
    out.emit(&fig, || {
        let mut s = format!(
            "trained {} trees (depth ≤ {}, {} nodes) on {} rows in {:.2} s, voxel {} → {}\nfeature importances (elev, planarity, z-std, intensity): {:.3?}",
            fig.trees, fig.max_depth_reached, fig.nodes, fig.train_rows, fig.train_time_s, fig.voxel, fig.model, fig.feature_importances
        );
        if let Some(e) = &fig.test {
            s.push_str(&format!("\ntest split ({} rows):\n{}", fig.test_rows, e.table()));
        }
        s
    })
}

#[derive(Serialize)]
struct PredictFigures {
    scan: String,
    points: usize,
    voxel: String,
    label_counts: [usize; 3],
    feature_time_s: f64,
    predict_time_s: f64,
    predict_points_per_s: f64,
    written: Option<String>,
    truth: Option<Evaluation>,
}

fn predict(a: PredictArgs, out: Output) -> anyhow::Result<()> {
    super::check_outputs(&[&a.model, &a.scan], a.out.as_slice())?;
    let forest = RandomForest::load(&a.model)?;
    let voxel = forest.meta.voxel.unwrap_or_default();
    let cloud = terrain::cloud::read_any(&a.scan)?;
    let t0 = std::time::Instant::now();
    let f = terrain::features(&cloud.points, &voxel)
        .with_context(|| format!("features of {}", a.scan.display()))?;
    let feature_time_s = t0.elapsed().as_secs_f64();
    let t1 = std::time::Instant::now();
    let labels = forest.predict(&f.rows);
    let predict_time_s = t1.elapsed().as_secs_f64();
    let mut counts = [0usize; 3];
    for l in &labels {
        counts[l.index()] += 1;
    }
    if let Some(p) = &a.out {
        terrain::cloud::write_ply(p, &cloud.points, Some(&labels))?;
    }
    let fig = PredictFigures {
        scan: a.scan.display().to_string(),
        points: cloud.len(),
        voxel: voxel.to_string(),
        label_counts: counts,
        feature_time_s,
        predict_time_s,
        predict_points_per_s: cloud.len() as f64 / predict_time_s.max(1e-9),
        written: a.out.as_ref().map(|p| p.display().to_string()),
        truth: cloud.labels.as_ref().map(|t| evaluate(t, &labels)),
    };
    out.emit(&fig, || {
        let mut s = format!(
            "{}: {} points, voxel {}: road {}, impassable {}, obstacle {} (features {:.1} ms, prediction {:.1} ms = {:.2} M points/s)",
            fig.scan,
            fig.points,
            fig.voxel,
            counts[0],
            counts[1],
            counts[2],
            feature_time_s * 1e3,
            predict_time_s * 1e3,
            fig.predict_points_per_s / 1e6
        );
        if let Some(w) = &fig.written {
            s.push_str(&format!("\nwrote {w}"));
        }
        if let Some(e) = &fig.truth {
            s.push_str(&format!("\nagainst the file's labels:\n{}", e.table()));
        }
        s
    })
}

fn eval(a: EvalArgs, out: Output) -> anyhow::Result<()> {
    let forest = RandomForest::load(&a.model)?;
    let voxel = forest.meta.voxel.unwrap_or_default();
    if a.data.is_empty() {
        return Err(BadInput("no labelled files to evaluate on".into()).into());
    }
    let mut truth: Vec<Label> = Vec::new();
    let mut pred = Vec::new();
    for p in &a.data {
        let cloud = terrain::cloud::read_any(p)?;
        let (x, y) = if a.split {
            let (s, _) = split_cloud(&cloud, &voxel, p)?;
            (s.test_x, s.test_y)
        } else {
            let y = cloud
                .labels
                .clone()
                .ok_or_else(|| BadInput(format!("{}: has no per-point labels", p.display())))?;
            (terrain::features(&cloud.points, &voxel)?.rows, y)
        };
        pred.extend(forest.predict(&x));
        truth.extend(y);
    }
    let e = evaluate(&truth, &pred);
    out.emit(&e, || e.table())
}

fn synth(a: SynthArgs, out: Output) -> anyhow::Result<()> {
    super::check_outputs(&[] as &[&std::path::Path], &[&a.out])?;
    let scene = Scene::demo(a.seed);
    let pose = scene.pose_on_road(0, a.at_m, 0.0, a.height_m)?;
    let s = terrain::synthetic::scan(
        &scene,
        &pattern(&a.pattern)?,
        &pose,
        0,
        &Default::default(),
        a.seed,
    );
    terrain::cloud::write_ply(&a.out, &s.points, Some(&s.labels))?;
    let mut counts = [0usize; 3];
    for l in &s.labels {
        counts[l.index()] += 1;
    }
    #[derive(Serialize)]
    struct F {
        points: usize,
        label_counts: [usize; 3],
        written: String,
    }
    let f = F {
        points: s.points.len(),
        label_counts: counts,
        written: a.out.display().to_string(),
    };
    out.emit(&f, || {
        format!(
            "{} points (road {}, impassable {}, obstacle {}) → {}",
            f.points, counts[0], counts[1], counts[2], f.written
        )
    })
}

/// Run `osm-alc terrain`.
pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    match args.what {
        What::Train(a) => train(a, out),
        What::Predict(a) => predict(a, out),
        What::Eval(a) => eval(a, out),
        What::Synth(a) => synth(a, out),
        What::Bench(a) => super::bench_terrain::run(a, out),
    }
}
