//! SE(2)/SE(3) pose-graph optimisation with marginal covariances, matching GTSAM.
//!
//! * [`Pose2`], [`Pose3`] ([`lie`]): GTSAM's exp/log/compose/inverse/adjoint; **right
//!   perturbation** `X·Exp(ξ)` (body-frame tangents). Tangent orders: Pose2 `[x, y, θ]`,
//!   Pose3 `[rx, ry, rz, tx, ty, tz]` internally (GTSAM's). Reported Pose3 covariances are in
//!   our order `[tx, ty, tz, rx, ry, rz]` ([`cov`] converts to GTSAM and ROS orders).
//! * [`PoseGraph`] ([`graph`]): between factors `e = Log(Z⁻¹ X_i⁻¹ X_j)` and priors
//!   `e = Log(μ⁻¹ X)` with information matrices and robust kernels ([`RobustKernel`]); the
//!   error is GTSAM's `0.5 Σ ‖e‖²_Ω`.
//! * [`optimize()`]: Gauss–Newton / Levenberg–Marquardt over the sparse normal equations with
//!   GTSAM's default stopping rules and λ schedule ([`linear`]: faer sparse Cholesky, AMD on
//!   the block graph, symbolic factorisation reused across iterations).
//! * [`Marginals`] ([`marginals`]): marginal and joint covariances by solves with the factor.
//! * [`io`]: g2o and TORO read/write (GTSAM's `readG2o` conventions).
//! * [`incremental::Slam2`]: the mission loop's incremental SE(2) SLAM.
//! * [`sesync`]: SE-Sync's objective, to compare with published global optima.
//!
//! # Why we wrote it instead of adopting `apex-solver`
//!
//! `apex-solver` 1.5 (faer-based LM/GN, SE2/SE3, robust losses, g2o I/O) was evaluated against
//! this crate's requirements from its documentation and the workspace crate survey, without
//! building it: its covariance is a **dense full inverse** of the system (`llt.solve(I_n)`,
//! O(n²) memory — 288 MB at 2,000 SE(2) poses, ~7 GB at 10,000), while we need single-pose
//! and joint marginals of ~2,000-pose graphs tens of times per re-plan; it depends on
//! nalgebra 0.33 while the workspace uses 0.35 (two nalgebras, type mismatches at our API
//! boundary); its `apex-io` pulls `image` with default codecs (rav1e, exr, tiff, webp, ~25 %
//! of the workspace's compile time); and its error/Jacobian conventions are its own, while
//! our acceptance criteria are GTSAM's error values to 1e-6. Neither `factrs` (no marginals,
//! faer 0.23 + nalgebra 0.34) nor `tiny-solver` (no SE2) nor `sophus_opt` (no marginals)
//! meets them either. What we do use: `faer` for the sparse Cholesky and AMD, `nalgebra` for
//! the small fixed-size algebra.

#![warn(missing_docs)]

pub mod cov;
pub mod graph;
pub mod incremental;
pub mod io;
pub mod kernel;
pub mod lie;
pub mod linear;
pub mod marginals;
pub mod optimize;
pub mod sesync;
pub mod solve;

pub use graph::{Between, PoseGraph, PoseGraph2, PoseGraph3, Prior};
pub use incremental::Slam2;
pub use io::{Dataset, Format, ReadInfo};
pub use kernel::RobustKernel;
pub use lie::{LieGroup, Pose2, Pose2Ext, Pose3};
pub use marginals::Marginals;
pub use optimize::{optimize, optimize_with, Method, OptimizeSummary, OptimizerParams};

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Invalid input, with a message naming what and where.
    #[error("{0}")]
    Invalid(String),
    /// A malformed line in a pose-graph file.
    #[error("{file}:{line}: {msg}")]
    Parse {
        /// File name.
        file: String,
        /// 1-based line number (0 = the whole file).
        line: usize,
        /// What is wrong.
        msg: String,
    },
    /// An edge or a FIX references a vertex that does not exist.
    #[error("unknown vertex: {0}")]
    UnknownVertex(String),
    /// An information or covariance matrix that is not symmetric positive definite.
    #[error("not positive definite: {0}")]
    NotPositiveDefinite(String),
    /// A connected part of the graph has neither a prior nor a fixed pose.
    #[error("graph not anchored: {0}")]
    NotAnchored(String),
    /// NaN or infinity in the input or during optimisation.
    #[error("non-finite value: {0}")]
    NonFinite(String),
    /// The normal equations are not positive definite (under-constrained or degenerate).
    #[error("singular system: {0}")]
    Singular(String),
    /// Failure in the sparse linear algebra.
    #[error("linear algebra: {0}")]
    Linear(String),
    /// A pose key that does not exist.
    #[error("unknown pose key {0}")]
    UnknownKey(usize),
    /// An I/O error on a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
