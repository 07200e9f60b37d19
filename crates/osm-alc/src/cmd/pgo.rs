//! `osm-alc pgo`: optimise a pose graph (g2o or TORO) like GTSAM and report a marginal.

use super::{BadInput, Output};
use anyhow::Context;
use posegraph::io;
use posegraph::solve::{solve, MarginalOf, SolveOptions};
use posegraph::{OptimizerParams, RobustKernel};
use std::path::PathBuf;

/// Arguments of `osm-alc pgo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Pose-graph file: g2o (VERTEX_SE2/EDGE_SE2/VERTEX_SE3:QUAT/EDGE_SE3:QUAT/FIX) or TORO
    /// (VERTEX2/EDGE2/VERTEX3/EDGE3).
    pub file: PathBuf,
    /// Optimiser: `lm` (Levenberg–Marquardt) or `gn` (Gauss–Newton), GTSAM's defaults.
    #[arg(long, default_value = "lm")]
    pub solver: String,
    /// Robust kernel on loop closures (edges with |i−j| ≠ 1): `none`, `huber:K`, `cauchy:K`.
    #[arg(long, default_value = "none")]
    pub robust: String,
    /// Apply the robust kernel to every edge, odometry included.
    #[arg(long)]
    pub robust_all: bool,
    /// Which pose's marginal covariance to report: `last` (largest id), a pose id, or `none`.
    #[arg(long, default_value = "last")]
    pub marginal: String,
    /// Do not add GTSAM's example prior on the first pose (the file must then have FIX lines).
    #[arg(long)]
    pub no_prior: bool,
    /// Write the optimised graph here (`.graph`/`.toro` → TORO, otherwise g2o).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(serde::Serialize)]
struct Report {
    file: String,
    solver: String,
    robust: String,
    dimension: usize,
    poses: usize,
    edges: usize,
    prior: String,
    initial_error: f64,
    final_error: f64,
    iterations: usize,
    converged: bool,
    optimise_s: f64,
    marginal: Option<MarginalJson>,
    marginal_s: f64,
    out: Option<String>,
}

#[derive(serde::Serialize)]
struct MarginalJson {
    id: u64,
    frame: &'static str,
    order: Vec<&'static str>,
    matrix: Vec<Vec<f64>>,
    gtsam_order: Vec<&'static str>,
    gtsam_matrix: Vec<Vec<f64>>,
}

/// Run `osm-alc pgo`.
pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    super::check_outputs(&[&args.file], args.out.as_slice())?;
    let params = match args.solver.to_ascii_lowercase().as_str() {
        "lm" => OptimizerParams::lm(),
        "gn" => OptimizerParams::gn(),
        s => return Err(BadInput(format!("--solver {s}: expected lm or gn")).into()),
    };
    let robust = RobustKernel::parse(&args.robust).context("--robust")?;
    let marginal =
        match args.marginal.to_ascii_lowercase().as_str() {
            "last" => MarginalOf::Last,
            "none" => MarginalOf::Skip,
            s => MarginalOf::Id(s.parse::<u64>().map_err(|_| {
                BadInput(format!("--marginal {s}: expected last, none or a pose id"))
            })?),
        };
    let (mut ds, _info) =
        io::read(&args.file).with_context(|| format!("reading {}", args.file.display()))?;
    let opts = SolveOptions {
        params,
        robust,
        robust_all: args.robust_all,
        add_prior: !args.no_prior,
        marginal,
    };
    let rep =
        solve(&mut ds, &opts).with_context(|| format!("optimising {}", args.file.display()))?;
    if let Some(p) = &args.out {
        io::write(p, &ds).with_context(|| format!("writing {}", p.display()))?;
    }
    let report = Report {
        file: args.file.display().to_string(),
        solver: args.solver.to_ascii_lowercase(),
        robust: args.robust.clone(),
        dimension: rep.dimension,
        poses: rep.poses,
        edges: rep.edges,
        prior: rep.prior.clone(),
        initial_error: rep.summary.initial_error,
        final_error: rep.summary.final_error,
        iterations: rep.summary.iterations,
        converged: rep.summary.converged,
        optimise_s: rep.optimise_s,
        marginal: match (rep.marginal_id, &rep.marginal, &rep.marginal_gtsam) {
            (Some(id), Some(m), Some(g)) => Some(MarginalJson {
                id,
                frame: "body (right perturbation X·Exp(ξ))",
                order: rep.marginal_order.clone(),
                matrix: m.clone(),
                gtsam_order: rep.marginal_gtsam_order.clone(),
                gtsam_matrix: g.clone(),
            }),
            _ => None,
        },
        marginal_s: rep.marginal_s,
        out: args.out.as_ref().map(|p| p.display().to_string()),
    };
    out.emit(&report, || {
        let mut s = format!(
            "{}: {}-D, {} poses, {} edges, prior: {}\n{} {}: error {:.6e} -> {:.10e} in {} iterations ({:.3} s{})\n",
            report.file,
            report.dimension,
            report.poses,
            report.edges,
            report.prior,
            report.solver.to_uppercase(),
            if report.robust == "none" { String::new() } else { format!("robust {}", report.robust) },
            report.initial_error,
            report.final_error,
            report.iterations,
            report.optimise_s,
            if report.converged { "" } else { ", iteration limit" },
        );
        if let Some(m) = &report.marginal {
            s.push_str(&format!(
                "marginal covariance of pose {} ({:.4} ms), order [{}], body frame:\n",
                m.id,
                report.marginal_s * 1e3,
                m.order.join(", ")
            ));
            for row in &m.matrix {
                let cells: Vec<String> = row.iter().map(|x| format!("{x:>13.6e}")).collect();
                s.push_str(&format!("  {}\n", cells.join(" ")));
            }
        }
        if let Some(o) = &report.out {
            s.push_str(&format!("wrote {o}\n"));
        }
        s.trim_end().to_string()
    })
}
