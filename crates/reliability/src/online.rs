//! The *online* uncertainty a route's abstract pose graph predicts along the way.
//!
//! Eq. 5 of the paper scores a route by the D-optimality of the pose graph it leaves behind
//! *at the end*. What a mapping mission reports, though, is the uncertainty of the current
//! pose *while* driving (and the online position error). This module predicts that profile
//! from the same abstract pose graph ([`crate::abstract_pose_graph`], the same parameters):
//! poses are added in route order; each new pose inherits its predecessor's uncertainty plus
//! the odometry piece's variance `1/w` (the inverse of the edge's weight, i.e. the D-opt of
//! the piece's covariance), and every loop-closure edge to an earlier visit of the same place
//! is fused on arrival as a scalar Kalman update of the joint covariance of all poses so far
//! (`S = Σ_ii − 2Σ_ij + Σ_jj + 1/w_loop`, `Σ ← Σ − Σh hᵀΣ / S`, `h = e_i − e_j`). The
//! posterior variance of pose `i` equals the `i`-th diagonal entry of the inverse reduced
//! Laplacian of the pose graph of poses `0..=i` (anchored at pose 0), which the tests check.
//!
//! Between two poses the variance grows linearly along the odometry piece, so the
//! distance-weighted mean ([`OnlineProfile::mean`]) and the mean of its square root
//! ([`OnlineProfile::mean_sd`], a position-error proxy) are exact integrals of the profile.
//!
//! Cost: `O(n²)` memory and `O(n²)` per loop-closure edge for `n` poses; refused above
//! [`MAX_POSES`].

use crate::route_graph::{abstract_pose_graph, RouteGraphParams};
use crate::{Error, Result};
use arcroute::{ArcGraph, Route};
use serde::{Deserialize, Serialize};

/// Largest number of poses [`online_profile`] accepts (its dense joint covariance has `n²`
/// entries: 2,500 poses are 50 MB).
pub const MAX_POSES: usize = 2500;

/// The predicted online uncertainty at every pose of a route (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OnlineProfile {
    /// Distance along the route at each pose, metres (pose 0 at 0).
    pub distance_m: Vec<f64>,
    /// Predicted uncertainty on arrival at each pose, before its loop closures.
    pub prior: Vec<f64>,
    /// Predicted uncertainty after the loop closures on arrival.
    pub posterior: Vec<f64>,
}

impl OnlineProfile {
    /// Route length, metres.
    pub fn length_m(&self) -> f64 {
        self.distance_m.last().copied().unwrap_or(0.0)
    }

    /// Iterator over the odometry pieces: (length, variance at the start, variance at the
    /// end before closures).
    fn pieces(&self) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
        (1..self.distance_m.len()).map(|i| {
            (
                self.distance_m[i] - self.distance_m[i - 1],
                self.posterior[i - 1],
                self.prior[i],
            )
        })
    }

    /// Distance-weighted mean of the predicted uncertainty along the route (`∫ v ds / L`).
    pub fn mean(&self) -> f64 {
        let l = self.length_m();
        if l <= 0.0 {
            return 0.0;
        }
        self.pieces()
            .map(|(len, a, b)| len * 0.5 * (a + b))
            .sum::<f64>()
            / l
    }

    /// Distance-weighted mean of the square root of the predicted uncertainty
    /// (`∫ √v ds / L`, exact for the linear growth along each piece).
    pub fn mean_sd(&self) -> f64 {
        let l = self.length_m();
        if l <= 0.0 {
            return 0.0;
        }
        self.pieces()
            .map(|(len, a, b)| {
                let (a, b) = (a.max(0.0), b.max(0.0));
                if (b - a).abs() <= 1e-12 * b.max(a).max(1e-300) {
                    len * a.sqrt()
                } else {
                    // ∫₀ᴸ √(a + (b − a) s/L) ds = 2L/(3(b − a)) · (b^{3/2} − a^{3/2})
                    2.0 * len / (3.0 * (b - a)) * (b.powf(1.5) - a.powf(1.5))
                }
            })
            .sum::<f64>()
            / l
    }

    /// Largest predicted uncertainty (the peak just before a closure or at the end).
    pub fn max(&self) -> f64 {
        self.prior.iter().copied().fold(0.0, f64::max)
    }
}

/// Predict the online uncertainty profile of `route` over `g` with the abstract pose graph of
/// `params` (see the module docs).
pub fn online_profile(
    g: &impl ArcGraph,
    route: &Route,
    params: &RouteGraphParams,
) -> Result<OnlineProfile> {
    let wg = abstract_pose_graph(g, route, params)?;
    let n = wg.n_nodes;
    if n > MAX_POSES {
        return Err(Error::BadParameter {
            name: "poses of the online uncertainty prediction",
            value: n as f64,
            expected: "at most 2500 (use a larger keyframe spacing)",
        });
    }
    // Lengths of the odometry pieces, in the order abstract_pose_graph emits them.
    let mut piece_m = Vec::with_capacity(wg.odometry_edges);
    for s in &route.steps {
        let len = g.length_m(s.edge);
        let k = params.interior_poses(len);
        piece_m.extend(std::iter::repeat_n(len / (k + 1) as f64, k + 1));
    }
    debug_assert_eq!(piece_m.len(), wg.odometry_edges);
    // Loop-closure edges by their later pose.
    let mut loops: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for &(a, b, w) in &wg.edges[wg.odometry_edges..] {
        let (early, late) = if a < b { (a, b) } else { (b, a) };
        if early != late && w > 0.0 {
            loops[late].push((early, w));
        }
    }
    // Joint covariance of poses 0..=i, row-major n×n (pose 0 anchored: row and column 0).
    let mut cov = vec![0.0f64; n * n];
    let mut distance_m = vec![0.0; n];
    let mut prior = vec![0.0; n];
    let mut posterior = vec![0.0; n];
    let mut sh = vec![0.0f64; n];
    for i in 1..n {
        let (u, v, w) = wg.edges[i - 1];
        debug_assert_eq!((u, v), (i - 1, i));
        if !(w.is_finite() && w > 0.0) {
            return Err(Error::BadParameter {
                name: "odometry weight",
                value: w,
                expected: "finite and > 0",
            });
        }
        distance_m[i] = distance_m[i - 1] + piece_m[i - 1];
        // New pose = predecessor + odometry noise: copy row/column i−1.
        for j in 0..i {
            let c = cov[(i - 1) * n + j];
            cov[i * n + j] = c;
            cov[j * n + i] = c;
        }
        cov[i * n + i] = cov[(i - 1) * n + (i - 1)] + 1.0 / w;
        prior[i] = cov[i * n + i];
        for &(j, wl) in &loops[i] {
            // h = e_i − e_j over poses 0..=i
            for (k, s) in sh.iter_mut().enumerate().take(i + 1) {
                *s = cov[k * n + i] - cov[k * n + j];
            }
            let s = sh[i] - sh[j] + 1.0 / wl;
            if !(s.is_finite() && s > 0.0) {
                return Err(Error::NotPositiveDefinite { pivot: i, dim: n });
            }
            for (a, &sa) in sh.iter().enumerate().take(i + 1) {
                let fa = sa / s;
                if fa == 0.0 {
                    continue;
                }
                let row = &mut cov[a * n..a * n + i + 1];
                for (c, &sb) in row.iter_mut().zip(&sh[..=i]) {
                    *c -= fa * sb;
                }
            }
        }
        posterior[i] = cov[i * n + i].max(0.0);
    }
    Ok(OnlineProfile {
        distance_m,
        prior,
        posterior,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::route_graph::tests::{route_from_nodes, TestGraph};
    use crate::route_graph::OdometryNoise;

    /// Inverse of a small symmetric positive definite matrix by Gauss–Jordan (tests only).
    fn inverse(mut a: Vec<f64>, n: usize) -> Vec<f64> {
        let mut inv = vec![0.0; n * n];
        for i in 0..n {
            inv[i * n + i] = 1.0;
        }
        for c in 0..n {
            let p = a[c * n + c];
            assert!(p > 0.0);
            for k in 0..n {
                a[c * n + k] /= p;
                inv[c * n + k] /= p;
            }
            for r in 0..n {
                if r != c {
                    let f = a[r * n + c];
                    for k in 0..n {
                        a[r * n + k] -= f * a[c * n + k];
                        inv[r * n + k] -= f * inv[c * n + k];
                    }
                }
            }
        }
        inv
    }

    /// Posterior of pose i = diagonal of the inverse reduced Laplacian of the prefix graph.
    fn brute_force(g: &TestGraph, route: &Route, params: &RouteGraphParams) -> Vec<f64> {
        let wg = abstract_pose_graph(g, route, params).unwrap();
        (0..wg.n_nodes)
            .map(|i| {
                if i == 0 {
                    return 0.0;
                }
                let m = i; // reduced: poses 1..=i
                let mut lap = vec![0.0; m * m];
                for &(a, b, w) in &wg.edges {
                    if a > i || b > i || a == b {
                        continue;
                    }
                    for (x, y, s) in [(a, a, w), (b, b, w), (a, b, -w), (b, a, -w)] {
                        if x > 0 && y > 0 {
                            lap[(x - 1) * m + (y - 1)] += s;
                        }
                    }
                }
                inverse(lap, m)[(i - 1) * m + (i - 1)]
            })
            .collect()
    }

    fn square() -> TestGraph {
        TestGraph {
            ends: vec![(0, 1), (1, 2), (2, 3), (3, 0), (0, 2)],
            len: vec![10.0, 20.0, 10.0, 20.0, 25.0],
            n: 4,
        }
    }

    #[test]
    fn a_chain_without_revisits_adds_the_odometry_variances() {
        let g = square();
        let r = route_from_nodes(&g, &[0, 1, 2, 3]);
        let p = RouteGraphParams {
            odometry: OdometryNoise::Fixed { weight: 4.0 },
            ..Default::default()
        };
        let prof = online_profile(&g, &r, &p).unwrap();
        assert_eq!(prof.posterior, vec![0.0, 0.25, 0.5, 0.75]);
        assert_eq!(prof.prior, prof.posterior);
        assert_eq!(prof.distance_m, vec![0.0, 10.0, 30.0, 40.0]);
        // mean of the piecewise-linear profile: (10·0.125 + 20·0.375 + 10·0.625) / 40
        assert!((prof.mean() - 15.0 / 40.0).abs() < 1e-12);
        assert_eq!(prof.max(), 0.75);
        // ∫√v on the first piece: 2·10/(3·0.25)·0.25^1.5 = 10·(2/3)·0.5
        let first = 2.0 * 10.0 / (3.0 * 0.25) * 0.25f64.powf(1.5);
        let second = 2.0 * 20.0 / (3.0 * 0.25) * (0.5f64.powf(1.5) - 0.25f64.powf(1.5));
        let third = 2.0 * 10.0 / (3.0 * 0.25) * (0.75f64.powf(1.5) - 0.5f64.powf(1.5));
        assert!((prof.mean_sd() - (first + second + third) / 40.0).abs() < 1e-12);
    }

    #[test]
    fn revisits_match_the_inverse_laplacian_of_every_prefix() {
        let g = square();
        // an Euler-like walk with several revisits of 0 and 2
        let r = route_from_nodes(&g, &[0, 1, 2, 0, 3, 2, 1, 0]);
        for params in [
            RouteGraphParams::default(),
            RouteGraphParams {
                keyframe_spacing_m: Some(4.0),
                loop_weight: 30.0,
                ..Default::default()
            },
        ] {
            let prof = online_profile(&g, &r, &params).unwrap();
            let want = brute_force(&g, &r, &params);
            assert_eq!(prof.posterior.len(), want.len());
            for (i, (a, b)) in prof.posterior.iter().zip(&want).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-9 * b.abs().max(1e-12),
                    "pose {i}: {a} vs {b}"
                );
            }
            // closures only ever lower the uncertainty
            assert!(prof.prior.iter().zip(&prof.posterior).all(|(p, q)| q <= p));
            assert!(prof.mean() > 0.0 && prof.mean() <= prof.max());
            assert!((prof.length_m() - r.length_m).abs() < 1e-9);
        }
    }

    #[test]
    fn too_many_poses_are_refused() {
        let g = square();
        let r = route_from_nodes(&g, &[0, 1, 2, 3, 0]);
        let p = RouteGraphParams {
            keyframe_spacing_m: Some(0.01),
            ..Default::default()
        };
        assert!(matches!(
            online_profile(&g, &r, &p),
            Err(Error::BadParameter { .. })
        ));
    }
}
