//! Geometric verification of a place-recognition candidate: ICP from the descriptor's yaw,
//! then acceptance tests on the alignment's quality and conditioning.
//!
//! [`verify`] gives the accepted [`Closure`] (what the back end needs) or `None`;
//! [`assess`] gives the full [`Verdict`] with the reason of a rejection (what a strategy's
//! history of attempted closures records).

use crate::icp::{icp, yaw_guess, IcpParams, IcpResult, Target};
use crate::Result;
use nalgebra::{Isometry3, Matrix3, Matrix6};

/// Acceptance thresholds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerifyParams {
    /// ICP parameters.
    pub icp: IcpParams,
    /// Least fitness (fraction of source points with an inlier correspondence).
    pub min_fitness: f64,
    /// Largest point-to-plane RMSE of the inliers, metres.
    pub max_rmse_m: f64,
    /// Least smallest eigenvalue of the planar (x, y) information, 1/m² (rejects
    /// alignments that slide along a featureless direction).
    pub min_xy_information: f64,
    /// Least ratio of the smallest to the largest eigenvalue of the planar (x, y)
    /// information. Scale-free, unlike [`VerifyParams::min_xy_information`], which grows with
    /// the number of points: in a uniform corridor the noise of thousands of ground and wall
    /// normals adds a spurious along-corridor information that passes an absolute floor, but
    /// it stays a tiny fraction of the across-corridor information.
    pub min_xy_ratio: f64,
    /// Largest horizontal distance between the two scans' sensors, metres.
    pub max_offset_m: f64,
    /// ICP stops early ([`IcpParams::abandon_fitness`]) when its fitness is below this
    /// fraction of [`VerifyParams::min_fitness`] once the correspondence distance has shrunk
    /// to its end value: the local iterations left cannot lift it to the least fitness, and
    /// the candidate is rejected for [`Rejection::LowFitness`] at once. 0: ICP runs to the
    /// end.
    pub abandon_fraction: f64,
}

impl Default for VerifyParams {
    fn default() -> Self {
        VerifyParams {
            icp: IcpParams::default(),
            min_fitness: 0.5,
            max_rmse_m: 0.2,
            min_xy_information: 1e3,
            min_xy_ratio: 0.02,
            max_offset_m: 15.0,
            abandon_fraction: 0.9,
        }
    }
}

/// Why a candidate was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    /// Too few inlier correspondences.
    LowFitness,
    /// Inlier residual too large.
    HighResidual,
    /// A horizontal direction is unconstrained.
    Degenerate,
    /// The aligned sensors are too far apart for a revisit.
    TooFar,
}

/// The outcome of [`verify`].
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// `None` when accepted, else the first failed test.
    pub rejection: Option<Rejection>,
    /// The alignment (relative pose of the query sensor in the candidate's frame, its
    /// fitness, residual and information, order (x, y, z, rotX, rotY, rotZ)).
    pub icp: IcpResult,
}

impl Verdict {
    /// Whether the closure is accepted.
    pub fn accepted(&self) -> bool {
        self.rejection.is_none()
    }

    /// The closure when accepted.
    pub fn closure(&self) -> Option<Closure> {
        self.accepted().then(|| Closure {
            relative_pose: self.icp.transform,
            relative_pose_se2: self.icp.pose_se2(),
            fitness: self.icp.fitness,
            rmse_m: self.icp.rmse_m,
            information: self.icp.information,
            information_se2: self.icp.information_se2(),
        })
    }
}

/// An accepted loop closure: the constraint for the back end.
#[derive(Debug, Clone, PartialEq)]
pub struct Closure {
    /// Pose of the query keyframe's sensor in the candidate keyframe's sensor frame
    /// (`candidate point ≈ relative_pose · query point`).
    pub relative_pose: Isometry3<f64>,
    /// The planar part of [`Closure::relative_pose`]: `(x_m, y_m, yaw_rad)`.
    pub relative_pose_se2: [f64; 3],
    /// Fraction of the query's (downsampled) points with a candidate point within the
    /// inlier distance.
    pub fitness: f64,
    /// Point-to-plane RMSE of the inliers, metres.
    pub rmse_m: f64,
    /// Information matrix of `relative_pose` (local frame, right perturbation), order
    /// **(x, y, z, rotX, rotY, rotZ)**.
    pub information: Matrix6<f64>,
    /// Planar information, order **(x, y, yaw)** (z, rotX, rotY marginalised out).
    pub information_se2: Matrix3<f64>,
}

/// Verifies a candidate (see [`assess`]): the closure if accepted, `None` if rejected.
///
/// # Errors
/// When ICP cannot run: too few points in the query ([`crate::Error::TooFewPoints`]) or no
/// usable correspondences ([`crate::Error::NoCorrespondences`]).
pub fn verify(
    query: &[[f32; 3]],
    candidate: &Target,
    yaw_rad: f32,
    p: &VerifyParams,
) -> Result<Option<Closure>> {
    Ok(assess(query, candidate, yaw_rad, p)?.closure())
}

/// Aligns the query scan to the candidate's (both sensor frames) from the descriptor yaw
/// `yaw_rad` (candidate ≈ Rz(yaw) · query) and applies the tests of `p` in the order
/// fitness, residual, offset, conditioning.
///
/// # Errors
/// As [`verify`].
pub fn assess(
    query: &[[f32; 3]],
    candidate: &Target,
    yaw_rad: f32,
    p: &VerifyParams,
) -> Result<Verdict> {
    assess_from(query, candidate, &yaw_guess(f64::from(yaw_rad)), p)
}

/// [`assess`] from a full initial guess `init` (`candidate ≈ init · query`), e.g. the
/// relative pose of the two keyframes in the current SLAM estimate.
///
/// # Errors
/// As [`verify`].
pub fn assess_from(
    query: &[[f32; 3]],
    candidate: &Target,
    init: &Isometry3<f64>,
    p: &VerifyParams,
) -> Result<Verdict> {
    let icp_params = IcpParams {
        abandon_fitness: p.abandon_fraction * p.min_fitness,
        ..p.icp
    };
    let res = icp(query, candidate, init, &icp_params)?;
    let t = res.transform.translation.vector;
    let (lo, hi) = res.xy_information_eigenvalues();
    let rejection = if res.fitness < p.min_fitness {
        Some(Rejection::LowFitness)
    } else if res.rmse_m > p.max_rmse_m {
        Some(Rejection::HighResidual)
    } else if t.x.hypot(t.y) > p.max_offset_m {
        Some(Rejection::TooFar)
    } else if lo < p.min_xy_information || lo < p.min_xy_ratio * hi {
        Some(Rejection::Degenerate)
    } else {
        None
    };
    Ok(Verdict {
        rejection,
        icp: res,
    })
}
