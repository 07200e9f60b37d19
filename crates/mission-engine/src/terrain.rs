//! Terrain workflows of the front ends: train the point classifier on labelled clouds and
//! synthetic scenes, label a scan, evaluate a model, write a synthetic scan.

#[cfg(feature = "cli")]
pub mod cli;

use crate::error::{Context, Error, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use terrain::experiment::{split_cloud, Split};
use terrain::forest::{ClassWeight, ForestParams, RandomForest};
use terrain::metrics::{evaluate, Evaluation};
use terrain::submap::SubMapParams;
use terrain::synthetic::{drive_dataset, DriveParams, LidarPattern, Scene};
use terrain::{Label, VoxelSpec};

/// Forest parameters from the front end's values: `class_weight` is `uniform`, `balanced`
/// or three numbers `road,impassable,obstacle`; `max_depth` 0 = unlimited.
pub fn forest_params(
    trees: usize,
    max_depth: usize,
    min_samples_leaf: usize,
    class_weight: &str,
    seed: u64,
) -> Result<ForestParams> {
    let class_weight = match class_weight {
        "uniform" | "none" => ClassWeight::Uniform,
        "balanced" => ClassWeight::Balanced,
        s => {
            let v: Vec<f64> = s
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| {
                    Error::option(
                        "--class-weight",
                        format!("`{s}`: expected uniform, balanced or three numbers"),
                    )
                })?;
            match v.as_slice() {
                [a, b, c] if v.iter().all(|w| w.is_finite() && *w >= 0.0) => {
                    ClassWeight::Manual([*a, *b, *c])
                }
                _ => {
                    return Err(Error::option(
                        "--class-weight",
                        format!("`{s}`: expected three finite weights ≥ 0"),
                    ))
                }
            }
        }
    };
    if trees == 0 {
        return Err(Error::option("--trees", "must be ≥ 1"));
    }
    Ok(ForestParams {
        n_trees: trees,
        max_depth: (max_depth > 0).then_some(max_depth),
        min_samples_leaf: min_samples_leaf.max(1),
        class_weight,
        seed,
        ..ForestParams::default()
    })
}

/// What `terrain train` asks for.
#[derive(Debug, Clone)]
pub struct TrainRequest {
    /// Labelled clouds.
    pub data: Vec<PathBuf>,
    /// Where to write the model.
    pub out: PathBuf,
    /// Voxel grid of the features (`cube:S` or `column:S`).
    pub voxel: String,
    /// Split every file at its median x (the reference's split) instead of training on all.
    pub split_median_x: bool,
    /// Synthetic training scenes (seeds; seeds + 1000 are the held-out test scenes).
    pub synthetic: Vec<u64>,
    /// Scan pattern of the synthetic scenes.
    pub pattern: String,
    /// Forest parameters.
    pub forest: ForestParams,
}

/// Parses a scan pattern name.
pub fn pattern(name: &str) -> Result<LidarPattern> {
    match name {
        "livox" | "mid360" | "livox-mid360" => Ok(LidarPattern::livox_mid360()),
        "spinning64" | "hdl64" | "velodyne64" => Ok(LidarPattern::spinning64()),
        other => Err(Error::option(
            "--pattern",
            format!("unknown scan pattern `{other}` (livox or spinning64)"),
        )),
    }
}

/// Parses a voxel grid (`cube:S` or `column:S`).
pub fn voxel(s: &str) -> Result<VoxelSpec> {
    VoxelSpec::parse(s).map_err(|e| Error::option("--voxel", e.to_string()))
}

/// What training produced.
#[derive(Serialize)]
#[allow(missing_docs)]
pub struct TrainFigures {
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

/// Train and save a model, calling `on_tree` after each tree.
pub fn train(a: &TrainRequest, on_tree: &(dyn Fn() + Sync)) -> Result<TrainFigures> {
    for p in &a.data {
        crate::output::refuse_same_file(p, &a.out)?;
    }
    let voxel = voxel(&a.voxel)?;
    let params = a.forest;
    if a.data.is_empty() && a.synthetic.is_empty() {
        return Err(Error::option(
            "training data",
            "give labelled files and/or --synthetic SEEDS",
        ));
    }
    let mut all = Split::default();
    let mut names = Vec::new();
    for p in &a.data {
        let cloud = terrain::cloud::read_any(p)?;
        if a.split_median_x {
            let (s, _) = split_cloud(&cloud, &voxel, p)?;
            all.extend(s);
        } else {
            let labels = cloud.labels.clone().ok_or_else(|| no_labels(p))?;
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
        return Err(Error::option(
            "training data",
            "the training split is empty",
        ));
    }
    let t0 = std::time::Instant::now();
    let mut forest =
        RandomForest::fit_with_progress(&all.train_x, &all.train_y, &params, |_| on_tree())?;
    let train_time_s = t0.elapsed().as_secs_f64();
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
    Ok(fig)
}

impl TrainFigures {
    /// The human summary.
    pub fn human(&self) -> String {
        let fig = self;
        let mut s = format!(
            "trained {} trees (depth ≤ {}, {} nodes) on {} rows in {:.2} s, voxel {} → {}\nfeature importances (elev, planarity, z-std, intensity): {:.3?}",
            fig.trees, fig.max_depth_reached, fig.nodes, fig.train_rows, fig.train_time_s, fig.voxel, fig.model, fig.feature_importances
        );
        if let Some(e) = &fig.test {
            s.push_str(&format!(
                "\ntest split ({} rows):\n{}",
                fig.test_rows,
                e.table()
            ));
        }
        s
    }
}

/// What labelling a scan produced.
#[derive(Serialize)]
#[allow(missing_docs)]
pub struct PredictFigures {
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

/// Label every point of `scan` with `model`, optionally writing a labelled PLY to `out`.
pub fn predict(model: &Path, scan: &Path, out: Option<&Path>) -> Result<PredictFigures> {
    if let Some(o) = out {
        crate::output::refuse_same_file(scan, o)?;
        crate::output::refuse_same_file(model, o)?;
    }
    let forest = RandomForest::load(model)?;
    let voxel = forest.meta.voxel.unwrap_or_default();
    let cloud = terrain::cloud::read_any(scan)?;
    let t0 = std::time::Instant::now();
    let f = terrain::features(&cloud.points, &voxel)
        .with_context(|| format!("features of {}", scan.display()))?;
    let feature_time_s = t0.elapsed().as_secs_f64();
    let t1 = std::time::Instant::now();
    let labels = forest.predict(&f.rows);
    let predict_time_s = t1.elapsed().as_secs_f64();
    let mut counts = [0usize; 3];
    for l in &labels {
        counts[l.index()] += 1;
    }
    if let Some(p) = out {
        terrain::cloud::write_ply(p, &cloud.points, Some(&labels))?;
    }
    let fig = PredictFigures {
        scan: scan.display().to_string(),
        points: cloud.len(),
        voxel: voxel.to_string(),
        label_counts: counts,
        feature_time_s,
        predict_time_s,
        predict_points_per_s: cloud.len() as f64 / predict_time_s.max(1e-9),
        written: out.map(|p| p.display().to_string()),
        truth: cloud.labels.as_ref().map(|t| evaluate(t, &labels)),
    };
    Ok(fig)
}

impl PredictFigures {
    /// The human summary.
    pub fn human(&self) -> String {
        let (fig, counts) = (self, self.label_counts);
        let mut s = format!(
            "{}: {} points, voxel {}: road {}, impassable {}, obstacle {} (features {:.1} ms, prediction {:.1} ms = {:.2} M points/s)",
            fig.scan,
            fig.points,
            fig.voxel,
            counts[0],
            counts[1],
            counts[2],
            fig.feature_time_s * 1e3,
            fig.predict_time_s * 1e3,
            fig.predict_points_per_s / 1e6
        );
        if let Some(w) = &fig.written {
            s.push_str(&format!("\nwrote {w}"));
        }
        if let Some(e) = &fig.truth {
            s.push_str(&format!("\nagainst the file's labels:\n{}", e.table()));
        }
        s
    }
}

fn no_labels(p: &Path) -> Error {
    Error::option(
        p.display().to_string(),
        "has no per-point labels (LAS classes or a PLY `label` property)",
    )
}

/// Evaluate `model` on labelled clouds (their test halves, x ≥ median, with `split`).
pub fn evaluate_files(model: &Path, data: &[PathBuf], split: bool) -> Result<Evaluation> {
    let forest = RandomForest::load(model)?;
    let voxel = forest.meta.voxel.unwrap_or_default();
    if data.is_empty() {
        return Err(Error::option("data", "no labelled files to evaluate on"));
    }
    let mut truth: Vec<Label> = Vec::new();
    let mut pred = Vec::new();
    for p in data {
        let cloud = terrain::cloud::read_any(p)?;
        let (x, y) = if split {
            let (s, _) = split_cloud(&cloud, &voxel, p)?;
            (s.test_x, s.test_y)
        } else {
            let y = cloud.labels.clone().ok_or_else(|| no_labels(p))?;
            (terrain::features(&cloud.points, &voxel)?.rows, y)
        };
        pred.extend(forest.predict(&x));
        truth.extend(y);
    }
    Ok(evaluate(&truth, &pred))
}

/// What a synthetic scan produced.
#[derive(Serialize)]
pub struct SynthFigures {
    /// Points.
    pub points: usize,
    /// Points per label (road, impassable, obstacle).
    pub label_counts: [usize; 3],
    /// The PLY written.
    pub written: String,
}

/// Write one labelled synthetic scan (sensor frame) of scene `seed` at `at_m` along the
/// main road, sensor `height_m` above it.
pub fn synth(
    seed: u64,
    pattern_name: &str,
    at_m: f64,
    height_m: f64,
    out: &Path,
) -> Result<SynthFigures> {
    if !(at_m.is_finite() && height_m.is_finite()) {
        return Err(Error::option(
            "--at-m / --height-m",
            format!("must be finite, got {at_m} and {height_m}"),
        ));
    }
    let scene = Scene::demo(seed);
    let pose = scene.pose_on_road(0, at_m, 0.0, height_m)?;
    let s = terrain::synthetic::scan(
        &scene,
        &pattern(pattern_name)?,
        &pose,
        0,
        &Default::default(),
        seed,
    );
    terrain::cloud::write_ply(out, &s.points, Some(&s.labels))?;
    let mut counts = [0usize; 3];
    for l in &s.labels {
        counts[l.index()] += 1;
    }
    Ok(SynthFigures {
        points: s.points.len(),
        label_counts: counts,
        written: out.display().to_string(),
    })
}
