//! Point-to-plane ICP (Chen & Medioni 1992) with a k-d tree, giving the relative pose, a
//! fitness, a residual and an information matrix.
//!
//! Why our own (crates.io surveyed with `cargo info`): there is no KISS-ICP or small_gicp
//! crate. `simple-icp` 0.2 (a KISS-ICP port) pins nalgebra 0.33 (a second nalgebra next to
//! the workspace's 0.35); `kornia-icp` 0.1 is point-to-point only, on faer 0.20 (the
//! workspace has faer 0.24); `modern-icp` 0.13 and `threecrate-algorithms` 0.12 return a
//! transform and an error (f32 in the latter) but no Gauss–Newton Hessian; `rigidity-core`
//! 0.2 does return one but is AGPL-3.0-only (this workspace is MIT OR Apache-2.0) and needs
//! Rust 1.97. The back end needs the Hessian as the closure's information matrix and the
//! verifier needs it to detect degenerate (corridor) alignments, so this module is about 300
//! lines on `kiddo` and `nalgebra`.
//!
//! Method: both clouds are voxel-downsampled (centroid per voxel); target normals come from
//! the `k` nearest neighbours (smallest eigenvector of their covariance), each computed the
//! first time a correspondence needs it and kept with the [`Target`]. A neighbourhood
//! gets a normal only when it is a surface: thin (`λ_min < 0.1 λ_mid`) and two-dimensional
//! (`λ_mid > 0.05 λ_max`). Linear neighbourhoods — on distant ground the neighbours are the
//! points of a single scan ring — have no defined normal; their smallest eigenvector points
//! anywhere across the ring and would invent constraints along a featureless corridor. Each iteration pairs every source
//! point `p' = T p` with its nearest target point `q` (normal `n`) within a correspondence
//! distance that shrinks over the iterations, and solves the Gauss–Newton step of
//! `Σ w ρ(nᵀ(p' − q))` (Huber weights) for a left perturbation `ξ = (ρ, φ)`:
//! `J = [nᵀ, (p' × n)ᵀ]`, `T ← exp(ξ) T`. Coarse to fine: while the distance shrinks (the
//! first half of the iterations) every [`IcpParams::coarse_stride`]-th source point is used,
//! then all of them; a run whose fitness is still below [`IcpParams::abandon_fitness`] when
//! the distance reaches its end value stops there.
//!
//! **Information matrix**: `Λ = Σ JᵀJ / σ²` over the final inlier correspondences, with
//! `σ` the point-to-plane RMSE (floored at 2 cm), moved to the **local** frame of the
//! estimate (right perturbation, `Λ_r = Ad_Tᵀ Λ Ad_T`, as for a GTSAM between factor) and
//! given in the ROS order **(x, y, z, rotX, rotY, rotZ)**. [`IcpResult::information_se2`]
//! marginalises z, rotX and rotY (Schur complement) for the planar back end, order
//! **(x, y, yaw)**. Summing over all points treats them as independent, which makes `Λ`
//! optimistic; the back end's robust kernel and the verifier's thresholds account for that.

use crate::{Error, Result};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{
    Isometry3, Matrix3, Matrix6, Point3, SymmetricEigen, Translation3, UnitQuaternion, Vector3,
    Vector6,
};
use rayon::prelude::*;
use std::collections::HashMap;
use std::num::NonZero;
use std::sync::OnceLock;

/// Least ratio of the middle to the largest eigenvalue of a neighbourhood's covariance for
/// it to count as a surface (below: a line, no normal).
const PLANARITY_MIN: f64 = 0.05;

/// ICP parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpParams {
    /// Voxel of the target downsampling, metres.
    pub target_voxel_m: f32,
    /// Voxel of the source downsampling, metres.
    pub source_voxel_m: f32,
    /// Points farther than this from the sensor are not used, metres.
    pub max_range_m: f32,
    /// Neighbours for a target normal.
    pub normal_neighbours: usize,
    /// Iterations at most.
    pub max_iterations: usize,
    /// Correspondence distance at the first iteration, metres.
    pub max_correspondence_start_m: f64,
    /// Correspondence distance from the middle iteration on, metres.
    pub max_correspondence_end_m: f64,
    /// Distance under which a final correspondence counts as an inlier, metres.
    pub inlier_m: f64,
    /// Huber threshold on the point-to-plane residual, metres.
    pub huber_m: f64,
    /// Coarse-to-fine schedule: while the correspondence distance shrinks (the first half of
    /// the iterations) only every `coarse_stride`-th downsampled source point is used; the
    /// second half and the final evaluation use them all. 1: every point throughout.
    pub coarse_stride: usize,
    /// A run whose fitness ([`IcpResult::fitness`], at [`IcpParams::inlier_m`]) is below this
    /// when the correspondence distance reaches its end value stops there (the remaining
    /// iterations are local and move the fitness by a few thousandths, see
    /// [`crate::verify::VerifyParams::abandon_fraction`]). 0: never stop early.
    pub abandon_fitness: f64,
}

impl Default for IcpParams {
    fn default() -> Self {
        IcpParams {
            target_voxel_m: 0.3,
            source_voxel_m: 0.6,
            max_range_m: 60.0,
            normal_neighbours: 10,
            max_iterations: 40,
            max_correspondence_start_m: 5.0,
            max_correspondence_end_m: 1.0,
            inlier_m: 0.5,
            huber_m: 0.2,
            coarse_stride: 4,
            abandon_fitness: 0.0,
        }
    }
}

/// The result of [`icp`].
#[derive(Debug, Clone, PartialEq)]
pub struct IcpResult {
    /// `T` with `target point ≈ T · source point`: the source sensor's pose in the target's
    /// frame.
    pub transform: Isometry3<f64>,
    /// Fraction of (downsampled) source points with a target point within
    /// [`IcpParams::inlier_m`] after alignment (the overlap, as Open3D's fitness).
    pub fitness: f64,
    /// Root-mean-square point-to-plane residual of the inliers, metres.
    pub rmse_m: f64,
    /// Inlier correspondences: source points within [`IcpParams::inlier_m`] of a target
    /// point that has a normal (the terms of the residual and the information).
    pub inliers: usize,
    /// Iterations run.
    pub iterations: usize,
    /// Whether the step fell below the tolerance before the iteration limit.
    pub converged: bool,
    /// Whether the run stopped early for a fitness below [`IcpParams::abandon_fitness`].
    pub abandoned: bool,
    /// Information matrix of `transform`, local frame, order (x, y, z, rotX, rotY, rotZ).
    pub information: Matrix6<f64>,
}

impl IcpResult {
    /// The planar information matrix, order (x, y, yaw): z, rotX and rotY marginalised out
    /// (Schur complement of the 6 × 6 matrix).
    pub fn information_se2(&self) -> Matrix3<f64> {
        let l = &self.information;
        let keep = [0usize, 1, 5];
        let drop = [2usize, 3, 4];
        let kk = Matrix3::from_fn(|i, j| l[(keep[i], keep[j])]);
        let kd = Matrix3::from_fn(|i, j| l[(keep[i], drop[j])]);
        let dd = Matrix3::from_fn(|i, j| l[(drop[i], drop[j])]);
        match dd.try_inverse() {
            Some(inv) => kk - kd * inv * kd.transpose(),
            None => kk,
        }
    }

    /// The planar relative pose `(x, y, yaw)` of `transform`, metres and radians.
    pub fn pose_se2(&self) -> [f64; 3] {
        let t = self.transform.translation.vector;
        let (_, _, yaw) = self.transform.rotation.euler_angles();
        [t.x, t.y, yaw]
    }

    /// Eigenvalues `(smallest, largest)` of the (x, y) block of
    /// [`IcpResult::information_se2`], 1/m².
    pub fn xy_information_eigenvalues(&self) -> (f64, f64) {
        let i = self.information_se2();
        let (a, b, c) = (i[(0, 0)], i[(0, 1)], i[(1, 1)]);
        let m = 0.5 * (a + c);
        let h = (0.25 * (a - c) * (a - c) + b * b).sqrt();
        (m - h, m + h)
    }

    /// Smallest eigenvalue of the (x, y) block of [`IcpResult::information_se2`] (1/m²): small
    /// when the scene leaves a horizontal direction unconstrained (a featureless corridor).
    pub fn min_xy_information(&self) -> f64 {
        self.xy_information_eigenvalues().0
    }
}

/// Voxel centroids of the points within `max_range_m` (and beyond 1 m) of the sensor.
pub fn downsample(points: &[[f32; 3]], voxel_m: f32, max_range_m: f32) -> Vec<[f32; 3]> {
    let mut cells: HashMap<[i32; 3], ([f64; 3], u32)> = HashMap::new();
    for p in points {
        if !p.iter().all(|v| v.is_finite()) {
            continue;
        }
        let r = p[0].hypot(p[1]);
        if r > max_range_m || r < 1.0 {
            continue;
        }
        let k = [
            (p[0] / voxel_m).floor() as i32,
            (p[1] / voxel_m).floor() as i32,
            (p[2] / voxel_m).floor() as i32,
        ];
        let e = cells.entry(k).or_insert(([0.0; 3], 0));
        for i in 0..3 {
            e.0[i] += f64::from(p[i]);
        }
        e.1 += 1;
    }
    let mut out: Vec<([i32; 3], [f32; 3])> = cells
        .into_iter()
        .map(|(k, (s, n))| {
            let n = f64::from(n);
            (k, [(s[0] / n) as f32, (s[1] / n) as f32, (s[2] / n) as f32])
        })
        .collect();
    // Deterministic order (HashMap iteration is not).
    out.sort_unstable_by_key(|(k, _)| *k);
    out.into_iter().map(|(_, p)| p).collect()
}

/// A target cloud prepared for ICP: downsampled points, a k-d tree, and the points'
/// normals, each computed the first time a correspondence needs it.
///
/// A normal depends only on the target (its point's `k` nearest neighbours), so computing
/// it on demand gives the same value as computing every one up front; an ICP run pairs the
/// source with a fraction of the target points (the source is downsampled more coarsely and
/// overlaps the target only in part), and a kept target reuses the normals earlier runs
/// computed.
pub struct Target {
    points: Vec<[f32; 3]>,
    normals: Vec<OnceLock<Option<Vector3<f64>>>>,
    tree: ImmutableKdTree<f32, 3>,
    neighbours: NonZero<usize>,
}

impl Target {
    /// Prepares `points` (sensor frame).
    pub fn new(points: &[[f32; 3]], p: &IcpParams) -> Result<Target> {
        let pts = downsample(points, p.target_voxel_m, p.max_range_m);
        let k = p.normal_neighbours.max(3);
        if pts.len() < k.max(10) {
            return Err(Error::TooFewPoints {
                what: "the target",
                points: pts.len(),
                needed: k.max(10),
            });
        }
        let tree = ImmutableKdTree::new_from_slice(&pts).map_err(|_| Error::TooFewPoints {
            what: "the target",
            points: pts.len(),
            needed: k.max(10),
        })?;
        let normals = (0..pts.len()).map(|_| OnceLock::new()).collect();
        Ok(Target {
            points: pts,
            normals,
            tree,
            neighbours: NonZero::new(k).unwrap_or(NonZero::<usize>::MIN),
        })
    }

    /// The normal of target point `i` (computed on first use), `None` when its
    /// neighbourhood is not a surface.
    fn normal(&self, i: usize) -> Option<Vector3<f64>> {
        *self.normals[i].get_or_init(|| self.compute_normal(i))
    }

    /// The smallest eigenvector of the covariance of point `i`'s `k` nearest neighbours,
    /// when they form a surface.
    fn compute_normal(&self, i: usize) -> Option<Vector3<f64>> {
        let pts = &self.points;
        let nn = self
            .tree
            .query(&pts[i])
            .nearest_n::<SquaredEuclidean<f32>>(self.neighbours)
            .execute();
        let mut mean = Vector3::zeros();
        for r in &nn {
            let v = pts[r.item as usize];
            mean += Vector3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
        }
        mean /= nn.len() as f64;
        let mut cov = Matrix3::zeros();
        for r in &nn {
            let v = pts[r.item as usize];
            let d = Vector3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])) - mean;
            cov += d * d.transpose();
        }
        let eig = SymmetricEigen::new(cov);
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let [imin, imid, imax] = order;
        let (lmin, lmid, lmax) = (
            eig.eigenvalues[imin],
            eig.eigenvalues[imid],
            eig.eigenvalues[imax],
        );
        // A surface: thin (λ_min ≪ λ_mid) and two-dimensional (λ_mid comparable to
        // λ_max). A linear neighbourhood — the points of one scan ring on distant
        // ground, a pole — has no defined normal: its smallest eigenvector is any
        // direction across the line and would invent constraints along it.
        (lmax > 0.0 && lmin < 0.1 * lmid && lmid > PLANARITY_MIN * lmax)
            .then(|| eig.eigenvectors.column(imin).into_owned())
    }

    /// Number of downsampled target points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// How many normals have been computed so far (the others were not needed yet).
    pub fn normals_computed(&self) -> usize {
        self.normals.iter().filter(|n| n.get().is_some()).count()
    }
}

struct Normal {
    h: Matrix6<f64>,
    g: Vector6<f64>,
    /// Correspondences with a target normal (the residual's terms).
    n: usize,
    /// Source points with any target point within the distance (the overlap).
    close: usize,
    /// Source points with a target point within `inlier` (the fitness's count).
    within: usize,
    sq: f64,
}

fn accumulate(
    src: &[[f32; 3]],
    t: &Isometry3<f64>,
    target: &Target,
    max_d: f64,
    inlier: f64,
    huber: Option<f64>,
) -> Normal {
    let zero = || Normal {
        h: Matrix6::zeros(),
        g: Vector6::zeros(),
        n: 0,
        close: 0,
        within: 0,
        sq: 0.0,
    };
    // Fixed chunks summed in order: the result does not depend on how rayon schedules the
    // work (a fold/reduce over work-stealing splits would make the sums, and every closure
    // built from them, differ in the last bits from run to run).
    let parts: Vec<Normal> = src
        .par_chunks(ACCUMULATE_CHUNK)
        .map(|chunk| {
            chunk.iter().fold(zero(), |mut acc, p| {
                let pw = t * Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
                let q = [pw.x as f32, pw.y as f32, pw.z as f32];
                let nn = target
                    .tree
                    .query(&q)
                    .nearest_one::<SquaredEuclidean<f32>>()
                    .execute();
                if f64::from(nn.distance) <= inlier * inlier {
                    acc.within += 1;
                }
                if f64::from(nn.distance) > max_d * max_d {
                    return acc;
                }
                acc.close += 1;
                let i = nn.item as usize;
                let Some(n) = target.normal(i) else {
                    return acc;
                };
                let tq = target.points[i];
                let d =
                    pw.coords - Vector3::new(f64::from(tq[0]), f64::from(tq[1]), f64::from(tq[2]));
                let r = n.dot(&d);
                let c = pw.coords.cross(&n);
                let j = Vector6::new(n.x, n.y, n.z, c.x, c.y, c.z);
                let w = match huber {
                    Some(delta) if r.abs() > delta => delta / r.abs(),
                    _ => 1.0,
                };
                acc.h += w * j * j.transpose();
                acc.g += w * r * j;
                acc.n += 1;
                acc.sq += r * r;
                acc
            })
        })
        .collect();
    parts.into_iter().fold(zero(), |mut a, b| {
        a.h += b.h;
        a.g += b.g;
        a.n += b.n;
        a.close += b.close;
        a.within += b.within;
        a.sq += b.sq;
        a
    })
}

/// Source points per parallel work item of [`accumulate`].
const ACCUMULATE_CHUNK: usize = 512;

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Aligns `source` to `target` from the initial guess `init` (`target ≈ init · source`).
pub fn icp(
    source: &[[f32; 3]],
    target: &Target,
    init: &Isometry3<f64>,
    p: &IcpParams,
) -> Result<IcpResult> {
    let src = downsample(source, p.source_voxel_m, p.max_range_m);
    if src.len() < 10 {
        return Err(Error::TooFewPoints {
            what: "the source",
            points: src.len(),
            needed: 10,
        });
    }
    // The coarse phase's subset: every `coarse_stride`-th point (a deterministic
    // subsample of the voxel-ordered cloud), unless that leaves too few.
    let stride = p.coarse_stride.max(1);
    let coarse: Vec<[f32; 3]> = if stride > 1 && src.len() / stride >= 100 {
        src.iter().step_by(stride).copied().collect()
    } else {
        Vec::new()
    };
    let mut t = *init;
    let iters = p.max_iterations.max(1);
    let mut converged = false;
    let mut abandoned = false;
    let mut done = 0;
    for it in 0..iters {
        done = it + 1;
        let f = (it as f64 / (iters as f64 / 2.0)).min(1.0);
        let max_d = p.max_correspondence_start_m
            + f * (p.max_correspondence_end_m - p.max_correspondence_start_m);
        let pts = if f < 1.0 && !coarse.is_empty() {
            &coarse
        } else {
            &src
        };
        let acc = accumulate(pts, &t, target, max_d, p.inlier_m, Some(p.huber_m));
        if acc.n < 6 {
            return Err(Error::NoCorrespondences { iteration: it });
        }
        if f >= 1.0 && (acc.within as f64) < p.abandon_fitness * pts.len() as f64 {
            // The fitness at the pose this iteration started from: hopeless.
            abandoned = true;
            break;
        }
        let h = acc.h + Matrix6::identity() * 1e-6;
        let Some(chol) = h.cholesky() else {
            return Err(Error::NoCorrespondences { iteration: it });
        };
        let xi = chol.solve(&(-acc.g));
        let rho = Vector3::new(xi[0], xi[1], xi[2]);
        let phi = Vector3::new(xi[3], xi[4], xi[5]);
        let step = Isometry3::from_parts(
            Translation3::from(rho),
            UnitQuaternion::from_scaled_axis(phi),
        );
        t = step * t;
        if f >= 1.0 && rho.norm() < 1e-4 && phi.norm() < 1e-5 {
            converged = true;
            break;
        }
    }
    let fin = accumulate(&src, &t, target, p.inlier_m, p.inlier_m, None);
    let rmse = if fin.n > 0 {
        (fin.sq / fin.n as f64).sqrt()
    } else {
        f64::INFINITY
    };
    let sigma2 = rmse.max(0.02).powi(2);
    let lam_left = fin.h / sigma2;
    // Adjoint of T for twists ordered (ρ, φ): [[R, [t]× R], [0, R]].
    let r = t.rotation.to_rotation_matrix().into_inner();
    let tt = t.translation.vector;
    let mut ad = Matrix6::zeros();
    ad.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    ad.fixed_view_mut::<3, 3>(0, 3).copy_from(&(skew(&tt) * r));
    ad.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
    let information = ad.transpose() * lam_left * ad;
    Ok(IcpResult {
        transform: t,
        fitness: fin.close as f64 / src.len() as f64,
        rmse_m: rmse,
        inliers: fin.n,
        iterations: done,
        converged,
        abandoned,
        information,
    })
}

/// The initial guess of a pure yaw `yaw_rad` (from a descriptor's best shift).
pub fn yaw_guess(yaw_rad: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_rad),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A box room with a floor, a few pillars: well constrained in every direction.
    fn room() -> Vec<[f32; 3]> {
        let mut v = Vec::new();
        let mut s = 0.0f32;
        while s < 30.0 {
            let mut z = -1.5f32;
            while z < 3.0 {
                v.push([s - 15.0, -10.0, z]);
                v.push([s - 15.0, 12.0, z]);
                if s < 22.0 {
                    v.push([-15.0, s - 10.0, z]);
                    v.push([15.0, s - 10.0, z]);
                }
                for (cx, cy) in [(4.0f32, 3.0f32), (-6.0, -4.0)] {
                    let a = s / 30.0 * std::f32::consts::TAU;
                    v.push([cx + 0.5 * a.cos(), cy + 0.5 * a.sin(), z]);
                }
                z += 0.2;
            }
            let mut y = -10.0;
            while y < 12.0 {
                v.push([s - 15.0, y, -1.7]);
                y += 0.4;
            }
            s += 0.2;
        }
        v
    }

    #[test]
    fn icp_recovers_a_known_transform_with_an_se2_information() {
        let tgt = room();
        let truth = Isometry3::from_parts(
            Translation3::new(0.8, -0.5, 0.05),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.12),
        );
        // Source points: target points seen from the moved sensor.
        let inv = truth.inverse();
        let src: Vec<[f32; 3]> = tgt
            .iter()
            .map(|q| {
                let p = inv * Point3::new(f64::from(q[0]), f64::from(q[1]), f64::from(q[2]));
                [p.x as f32, p.y as f32, p.z as f32]
            })
            .collect();
        let p = IcpParams::default();
        let target = Target::new(&tgt, &p).unwrap();
        let res = icp(&src, &target, &Isometry3::identity(), &p).unwrap();
        let err = res.transform.inverse() * truth;
        assert!(err.translation.vector.norm() < 0.05, "{:?}", res.transform);
        assert!(err.rotation.angle() < 0.01);
        assert!(res.fitness > 0.9, "{}", res.fitness);
        assert!(res.rmse_m < 0.05, "{}", res.rmse_m);
        let i2 = res.information_se2();
        assert!(i2.cholesky().is_some(), "{i2}");
        assert!(res.min_xy_information() > 0.0);
        let se2 = res.pose_se2();
        assert!((se2[2] - 0.12).abs() < 0.01);
    }

    /// The source of [`room`] seen from a sensor moved by `truth`.
    fn moved(tgt: &[[f32; 3]], truth: &Isometry3<f64>) -> Vec<[f32; 3]> {
        let inv = truth.inverse();
        tgt.iter()
            .map(|q| {
                let p = inv * Point3::new(f64::from(q[0]), f64::from(q[1]), f64::from(q[2]));
                [p.x as f32, p.y as f32, p.z as f32]
            })
            .collect()
    }

    #[test]
    fn the_coarse_schedule_and_lazy_normals_keep_the_alignment() {
        let tgt = room();
        let truth = Isometry3::from_parts(
            Translation3::new(-1.1, 0.7, 0.02),
            UnitQuaternion::from_euler_angles(0.0, 0.0, -0.2),
        );
        let src = moved(&tgt, &truth);
        let plain = IcpParams {
            coarse_stride: 1,
            ..IcpParams::default()
        };
        let fast = IcpParams::default();
        assert!(fast.coarse_stride > 1);
        let a = icp(
            &src,
            &Target::new(&tgt, &plain).unwrap(),
            &Isometry3::identity(),
            &plain,
        )
        .unwrap();
        let target = Target::new(&tgt, &fast).unwrap();
        let b = icp(&src, &target, &Isometry3::identity(), &fast).unwrap();
        let d = a.transform.inverse() * b.transform;
        assert!(d.translation.vector.norm() < 1e-3, "{d:?}");
        assert!(d.rotation.angle() < 1e-4);
        assert!((a.fitness - b.fitness).abs() < 0.01);
        // Only the normals a correspondence needed were computed; a second run on the same
        // target (its normals kept) gives the same result to the bit.
        assert!(target.normals_computed() <= target.len());
        let c = icp(&src, &target, &Isometry3::identity(), &fast).unwrap();
        assert_eq!(b, c);
        let fresh = icp(
            &src,
            &Target::new(&tgt, &fast).unwrap(),
            &Isometry3::identity(),
            &fast,
        )
        .unwrap();
        assert_eq!(b, fresh);
    }

    #[test]
    fn a_hopeless_alignment_is_abandoned_with_its_low_fitness() {
        let tgt = room();
        let target = Target::new(&tgt, &IcpParams::default()).unwrap();
        let early_p = IcpParams {
            abandon_fitness: 0.45,
            ..IcpParams::default()
        };
        // A well-overlapping source: the early stop changes nothing.
        let truth = Isometry3::from_parts(
            Translation3::new(0.5, 0.2, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.05),
        );
        let src = moved(&tgt, &truth);
        let full = icp(&src, &target, &Isometry3::identity(), &IcpParams::default()).unwrap();
        let early = icp(&src, &target, &Isometry3::identity(), &early_p).unwrap();
        assert!(!early.abandoned && full.fitness > 0.9);
        assert_eq!(early, full);
        // A source of which only the part at x < −3 m is in the room (the rest 10 m above
        // it, beyond every correspondence distance): fitness about a third, abandoned.
        let src: Vec<[f32; 3]> = tgt
            .iter()
            .map(|q| {
                if q[0] < -3.0 {
                    *q
                } else {
                    [q[0], q[1], q[2] + 10.0]
                }
            })
            .collect();
        let full = icp(&src, &target, &Isometry3::identity(), &IcpParams::default()).unwrap();
        let early = icp(&src, &target, &Isometry3::identity(), &early_p).unwrap();
        println!(
            "partial overlap: full fitness {:.3} after {} iterations; early {:.3} after {} (abandoned {})",
            full.fitness, full.iterations, early.fitness, early.iterations, early.abandoned
        );
        assert!(!full.abandoned && full.fitness < 0.45);
        assert!(early.abandoned && early.fitness < 0.45);
        assert!(early.iterations <= full.iterations);
        assert!(early.iterations <= early_p.max_iterations / 2 + 1);
    }

    #[test]
    fn too_few_points_is_an_error() {
        let p = IcpParams::default();
        assert!(matches!(
            Target::new(&[[1.0, 2.0, 0.0]; 3], &p),
            Err(Error::TooFewPoints { .. })
        ));
    }
}
