//! `osm-alc eval`: APE/RPE of an estimated trajectory against ground truth, as evo computes
//! them (`evo_ape` / `evo_rpe` with `--t_max_diff 0.01`, translation part).

use super::{BadInput, Output};
use anyhow::Context;
use std::path::PathBuf;
use trajeval::{self as metrics, Align, EvalOptions, Format};

/// Arguments of `osm-alc eval`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Ground-truth trajectory file.
    pub gt: PathBuf,
    /// Estimated trajectory file.
    pub est: PathBuf,
    /// Alignment of the estimate onto the ground truth (Umeyama): none, se3 (evo -a),
    /// sim3 (evo -a -s) or scale (evo -s).
    #[arg(long, value_enum, default_value = "none")]
    pub align: AlignArg,
    /// File format: tum (both TUM), kitti (both KITTI, paired by index), euroc (EuRoC
    /// ground-truth CSV and a TUM estimate, like `evo_ape euroc`).
    #[arg(long, value_enum, default_value = "tum")]
    pub format: FormatArg,
    /// Also print the RPE table (translation, consecutive frames `--delta` apart).
    #[arg(long)]
    pub rpe: bool,
    /// RPE frame delta (evo `--delta N --delta_unit f`).
    #[arg(long, default_value_t = 1)]
    pub delta: usize,
    /// Maximum timestamp difference for association, seconds (evo `--t_max_diff`).
    #[arg(long, default_value_t = 0.01)]
    pub t_max_diff: f64,
    /// Time offset added to the estimate's stamps, seconds (evo `--t_offset`).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub t_offset: f64,
}

/// `--align` values.
#[derive(clap::ValueEnum, Debug, Clone, Copy)]
pub enum AlignArg {
    /// No alignment.
    None,
    /// Rigid SE(3).
    Se3,
    /// Similarity Sim(3).
    Sim3,
    /// Scale only.
    Scale,
}

/// `--format` values.
#[derive(clap::ValueEnum, Debug, Clone, Copy)]
pub enum FormatArg {
    /// TUM `t x y z qx qy qz qw`.
    Tum,
    /// KITTI 3×4 row-major poses.
    Kitti,
    /// EuRoC ground-truth CSV (ground truth) + TUM (estimate).
    Euroc,
}

#[derive(serde::Serialize)]
struct Report {
    gt: String,
    est: String,
    format: Format,
    gt_poses: usize,
    est_poses: usize,
    evaluation: metrics::Evaluation,
}

fn table(name: &str, s: &metrics::Stats) -> String {
    format!(
        "{name} (translation part, m), {} values\n  rmse    {:.9}\n  mean    {:.9}\n  median  {:.9}\n  std     {:.9}\n  min     {:.9}\n  max     {:.9}\n  sse     {:.9}",
        s.count, s.rmse, s.mean, s.median, s.std, s.min, s.max, s.sse
    )
}

/// Run `osm-alc eval`.
pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    if !(args.t_max_diff.is_finite() && args.t_max_diff >= 0.0) {
        return Err(BadInput(format!("--t-max-diff must be ≥ 0, got {}", args.t_max_diff)).into());
    }
    if !args.t_offset.is_finite() {
        return Err(BadInput("--t-offset must be finite".into()).into());
    }
    if args.delta == 0 {
        return Err(BadInput("--delta must be at least 1".into()).into());
    }
    let (gt_fmt, est_fmt, format) = match args.format {
        FormatArg::Tum => (Format::Tum, Format::Tum, Format::Tum),
        FormatArg::Kitti => (Format::Kitti, Format::Kitti, Format::Kitti),
        FormatArg::Euroc => (Format::Euroc, Format::Tum, Format::Euroc),
    };
    let gt = metrics::read(&args.gt, gt_fmt)
        .with_context(|| format!("reading the ground truth {}", args.gt.display()))?;
    let est = metrics::read(&args.est, est_fmt)
        .with_context(|| format!("reading the estimate {}", args.est.display()))?;
    let align = match args.align {
        AlignArg::None => Align::None,
        AlignArg::Se3 => Align::Se3,
        AlignArg::Sim3 => Align::Sim3,
        AlignArg::Scale => Align::Scale,
    };
    let opts = EvalOptions {
        align,
        t_max_diff_s: args.t_max_diff,
        t_offset_s: args.t_offset,
        rpe_delta: args.rpe.then_some(args.delta),
    };
    let evaluation = metrics::evaluate(&gt, &est, &opts).with_context(|| {
        format!(
            "evaluating {} against {}",
            args.est.display(),
            args.gt.display()
        )
    })?;
    let report = Report {
        gt: args.gt.display().to_string(),
        est: args.est.display().to_string(),
        format,
        gt_poses: gt.len(),
        est_poses: est.len(),
        evaluation,
    };
    out.emit(&report, || {
        let e = &report.evaluation;
        let mut s = format!(
            "matched {} of {} / {} poses (t_max_diff {} s, t_offset {} s), alignment {:?}{}\n{}",
            e.matched_poses,
            report.gt_poses,
            report.est_poses,
            args.t_max_diff,
            args.t_offset,
            align,
            if matches!(align, Align::Sim3 | Align::Scale) {
                format!(" (scale {:.6})", e.scale)
            } else {
                String::new()
            },
            table("APE", &e.ape)
        );
        if let Some(rpe) = &e.rpe {
            s.push('\n');
            s.push_str(&table(&format!("RPE, delta {} frame(s)", args.delta), rpe));
        }
        s
    })
}
