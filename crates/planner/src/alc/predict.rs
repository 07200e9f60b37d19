//! Linear-Gaussian prediction of the current pose's uncertainty along a detour and after a
//! loop closure: the model behind the `resistance` strategy (and the `paper` strategy's
//! threshold expressed as a dead-reckoning distance).
//!
//! State: a planar pose error `[x_m, y_m, yaw_rad]` in the **map frame** (world frame), so
//! that the errors of two poses can be compared. The back end reports covariances in each
//! pose's **body frame** (right perturbation `X·Exp(ξ)`); [`body_to_world`] rotates them.
//!
//! Model, all first order:
//! * driving a net displacement `Δ = (dx, dy)` over a path of `d` metres maps the error by
//!   `F = [[1, 0, -dy], [0, 1, dx], [0, 0, 1]]` (a yaw error swings the displacement) and adds
//!   the odometry noise `Q(d) = diag(q·d + v_ψ·d³/6, q·d + v_ψ·d³/6, v_ψ·d)`, with
//!   `q = (v_x + v_y)/2` the per-metre position variance (isotropic in the map frame, since the
//!   detour's shape is not modelled) and `v_ψ` the per-metre yaw variance, whose random walk
//!   adds `v_ψ·d³/3` of lateral variance along a straight path (split over both axes);
//! * a loop closure between the arriving pose `a` and an old keyframe `k` observes
//!   `z = x_a − x_k + v`, `v ~ N(0, R)`: a Kalman update with innovation covariance
//!   `S = Σ_aa − Σ_ak − Σ_ka + Σ_kk + R`. `S − R` is the *effective resistance* between the
//!   two poses in the SLAM information graph: the more the old keyframe is independent of the
//!   current pose (a long loop), the larger it is and the more the closure helps.

use nalgebra::{Matrix3, Matrix6, Vector2};

/// Rotation `blockdiag(R(yaw), 1)` taking a body-frame pose error to the map frame.
pub fn frame_rotation(yaw_rad: f64) -> Matrix3<f64> {
    let (s, c) = yaw_rad.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Rotate a body-frame covariance (x, y, yaw) of a pose with heading `yaw_rad` to the map frame.
pub fn body_to_world(cov_body: &Matrix3<f64>, yaw_rad: f64) -> Matrix3<f64> {
    let j = frame_rotation(yaw_rad);
    j * cov_body * j.transpose()
}

/// Rotate a 6×6 joint body-frame covariance (order x_a, y_a, yaw_a, x_b, y_b, yaw_b) to the
/// map frame, given both headings.
pub fn joint_to_world(joint_body: &Matrix6<f64>, yaw_a_rad: f64, yaw_b_rad: f64) -> Matrix6<f64> {
    let mut j = Matrix6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&frame_rotation(yaw_a_rad));
    j.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&frame_rotation(yaw_b_rad));
    j * joint_body * j.transpose()
}

/// Odometry noise of the robot, variances per metre travelled (m²/m, m²/m, rad²/m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryNoise {
    /// Per-metre variance of the forward position increment.
    pub var_x_per_m: f64,
    /// Per-metre variance of the lateral position increment.
    pub var_y_per_m: f64,
    /// Per-metre variance of the heading increment.
    pub var_yaw_per_m: f64,
}

impl OdometryNoise {
    /// From the mission's `odometry_var_per_m` array (order x, y, yaw). Negative or non-finite
    /// entries are treated as zero.
    pub fn from_array(v: [f64; 3]) -> Self {
        let clean = |x: f64| if x.is_finite() && x > 0.0 { x } else { 0.0 };
        Self {
            var_x_per_m: clean(v[0]),
            var_y_per_m: clean(v[1]),
            var_yaw_per_m: clean(v[2]),
        }
    }

    /// The noise `Q(d)` that driving `d` metres adds (map frame; see the module docs).
    pub fn accumulated(&self, d_m: f64) -> Matrix3<f64> {
        let d = d_m.max(0.0);
        let q = 0.5 * (self.var_x_per_m + self.var_y_per_m);
        let lateral = self.var_yaw_per_m * d * d * d / 6.0;
        Matrix3::from_diagonal(&nalgebra::Vector3::new(
            q * d + lateral,
            q * d + lateral,
            self.var_yaw_per_m * d,
        ))
    }
}

/// Map-frame covariance after driving a net displacement `delta_m` along a path of
/// `path_m` metres from a pose with map-frame covariance `cov`.
pub fn propagate(
    cov: &Matrix3<f64>,
    delta_m: Vector2<f64>,
    path_m: f64,
    noise: &OdometryNoise,
) -> Matrix3<f64> {
    let f = swing(delta_m);
    f * cov * f.transpose() + noise.accumulated(path_m)
}

/// The Jacobian `F` of a pose error under a net displacement `delta_m` (module docs).
pub fn swing(delta_m: Vector2<f64>) -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, -delta_m.y, 0.0, 1.0, delta_m.x, 0.0, 0.0, 1.0)
}

/// Posterior map-frame covariance of pose `a` after a loop closure `z = x_a − x_k + v`,
/// `v ~ N(0, r)`, given the prior blocks `Σ_aa`, `Σ_kk` and `Σ_ak` (map frame).
///
/// Returns `None` when the innovation covariance is not positive definite (degenerate input).
pub fn fuse_loop_closure(
    cov_aa: &Matrix3<f64>,
    cov_kk: &Matrix3<f64>,
    cov_ak: &Matrix3<f64>,
    r: &Matrix3<f64>,
) -> Option<Matrix3<f64>> {
    let c = cov_aa - cov_ak;
    let s = cov_aa - cov_ak - cov_ak.transpose() + cov_kk + r;
    let s = 0.5 * (s + s.transpose());
    let chol = s.cholesky()?;
    let post = cov_aa - c * chol.solve(&c.transpose());
    let post = 0.5 * (post + post.transpose());
    if post.iter().all(|x| x.is_finite()) {
        Some(post)
    } else {
        None
    }
}

/// D-optimality `det(Σ)^(1/3)` of a 3×3 covariance (0 for a singular or invalid one),
/// computed through a Cholesky factor.
pub fn dopt3(cov: &Matrix3<f64>) -> f64 {
    match (0.5 * (cov + cov.transpose())).cholesky() {
        Some(ch) => {
            let l = ch.l();
            let log_det = 2.0 * (0..3).map(|i| l[(i, i)].ln()).sum::<f64>();
            (log_det / 3.0).exp()
        }
        None => 0.0,
    }
}

/// Expected squared position error `tr(Σ_xy) (m²)` after driving `s_m` further (straight
/// ahead) from a pose with map-frame covariance `cov`: the yaw variance swings the
/// displacement (`Σ_ψψ·s²`), odometry adds `2q·s + v_ψ·s³/3`.
pub fn position_variance_after(cov: &Matrix3<f64>, s_m: f64, noise: &OdometryNoise) -> f64 {
    let s = s_m.max(0.0);
    let q = 0.5 * (noise.var_x_per_m + noise.var_y_per_m);
    let tr = cov[(0, 0)] + cov[(1, 1)];
    (tr + cov[(2, 2)].max(0.0) * s * s + 2.0 * q * s + noise.var_yaw_per_m * s * s * s / 3.0)
        .max(0.0)
}

/// ∫₀^len √(position variance) ds: the integrated expected (RMS) position error over `len_m`
/// metres of driving from `cov`, by Simpson's rule on `steps` (even, ≥ 2) intervals. Unit m·m.
pub fn error_integral(cov: &Matrix3<f64>, len_m: f64, noise: &OdometryNoise) -> f64 {
    if len_m <= 0.0 {
        return 0.0;
    }
    let steps = 16usize;
    let h = len_m / steps as f64;
    let f = |s: f64| position_variance_after(cov, s, noise).sqrt();
    let mut acc = f(0.0) + f(len_m);
    for i in 1..steps {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        acc += w * f(i as f64 * h);
    }
    acc * h / 3.0
}

/// Predicted integrated position error over a horizon of `horizon_m` metres from now, for an
/// option whose first loop closure happens after `closure_at_m` metres and leaves the
/// covariance `posterior` (map frame), or that closes no loop within the horizon (`None`).
pub fn option_cost(
    now: &Matrix3<f64>,
    closure: Option<(f64, Matrix3<f64>)>,
    horizon_m: f64,
    noise: &OdometryNoise,
) -> f64 {
    match closure {
        Some((at_m, post)) if at_m < horizon_m => {
            error_integral(now, at_m, noise) + error_integral(&post, horizon_m - at_m, noise)
        }
        _ => error_integral(now, horizon_m, noise),
    }
}

/// Probability that driving through a mapped place is recognised at least once, under the
/// simulator's detection model: every keyframe within `radius_m` of the old track is tried
/// with probability `p0 · (1 − (d / radius_m)²)`. The passage is taken as a crossing (the
/// worst case: the distance `d` to the old keyframe is the distance along the new track to
/// the crossing point), with keyframes every `spacing_m` metres. Out-of-range inputs give 0.
pub fn passage_detection_probability(radius_m: f64, p0: f64, spacing_m: f64) -> f64 {
    if !(radius_m.is_finite() && radius_m > 0.0 && p0.is_finite() && p0 > 0.0) {
        return 0.0;
    }
    let p0 = p0.min(1.0);
    let spacing = if spacing_m.is_finite() && spacing_m > 0.0 {
        spacing_m.max(radius_m / 1000.0)
    } else {
        1.0
    };
    let mut miss = 1.0f64;
    let mut t = -radius_m + 0.5 * spacing;
    while t < radius_m {
        let r = t / radius_m;
        miss *= 1.0 - p0 * (1.0 - r * r);
        t += spacing;
    }
    (1.0 - miss).clamp(0.0, 1.0)
}

/// The chance that driving through a mapped place closes a loop, as a strategy may know it:
/// from the simulator's detector model when the mission gives one (the model front end,
/// [`passage_detection_probability`]), else learned from the robot's own revisits
/// ([`crate::PlaceClosures::pooled_chance`] with a prior of one half worth two revisits).
pub fn passage_closure_chance(state: &crate::MissionState<'_>) -> f64 {
    match state.detector {
        Some(m) => passage_detection_probability(
            m.radius_m,
            m.detection_probability,
            state.keyframe_spacing_m,
        ),
        None => crate::PlaceClosures::pooled_chance(
            state.place_closures,
            LEARNED_PRIOR_MEAN,
            LEARNED_PRIOR_WEIGHT,
        ),
    }
}

/// Prior mean of the learned closure chance ([`passage_closure_chance`]).
pub const LEARNED_PRIOR_MEAN: f64 = 0.5;
/// Prior weight of the learned closure chance, in revisits.
pub const LEARNED_PRIOR_WEIGHT: f64 = 2.0;

/// The expected second moment of the pose error after a closure that happens with
/// probability `p_detect` (prior `prior`, posterior `posterior`): `p·posterior + (1 − p)·prior`.
/// Exact for the mixture's second moment (both branches are zero-mean), so the expected
/// squared error and its propagation stay linear.
pub fn expected_after_closure(
    prior: &Matrix3<f64>,
    posterior: &Matrix3<f64>,
    p_detect: f64,
) -> Matrix3<f64> {
    let p = if p_detect.is_finite() {
        p_detect.clamp(0.0, 1.0)
    } else {
        0.0
    };
    posterior * p + prior * (1.0 - p)
}

/// Matrix3 from a covariance (order x, y, yaw).
pub fn mat3(a: &alc_types::Cov3) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| a.rows()[i][j])
}

/// Matrix6 from a row-major array.
pub fn mat6(a: &[[f64; 6]; 6]) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| a[i][j])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise() -> OdometryNoise {
        OdometryNoise::from_array([1e-4, 1e-4, 1e-6])
    }

    #[test]
    fn rotation_keeps_determinant_and_trace() {
        let c = Matrix3::new(2.0, 0.3, 0.1, 0.3, 1.0, 0.05, 0.1, 0.05, 0.01);
        let w = body_to_world(&c, 0.7);
        assert!((w.determinant() - c.determinant()).abs() < 1e-12);
        assert!((w.trace() - c.trace()).abs() < 1e-12);
        // A body-frame x error of a pose facing +y is a map-frame y error.
        let bx = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 0.0, 0.0));
        let wx = body_to_world(&bx, std::f64::consts::FRAC_PI_2);
        assert!((wx[(1, 1)] - 1.0).abs() < 1e-12 && wx[(0, 0)].abs() < 1e-12);
    }

    #[test]
    fn joint_rotation_matches_blocks() {
        let mut j = Matrix6::identity() * 0.5;
        j[(0, 3)] = 0.2;
        j[(3, 0)] = 0.2;
        let w = joint_to_world(&j, 0.3, -1.1);
        let a = w.fixed_view::<3, 3>(0, 0).into_owned();
        let expect = body_to_world(&(Matrix3::identity() * 0.5), 0.3);
        assert!((a - expect).norm() < 1e-12);
        assert!((w - w.transpose()).norm() < 1e-12);
    }

    #[test]
    fn propagation_grows_uncertainty() {
        let c0 = Matrix3::from_diagonal(&nalgebra::Vector3::new(0.1, 0.1, 1e-3));
        let c1 = propagate(&c0, Vector2::new(100.0, 0.0), 100.0, &noise());
        // yaw variance swings the 100 m displacement into y: 1e-3 * 100^2 = 10 m².
        assert!(c1[(1, 1)] > 10.0);
        assert!((c1[(0, 0)] - (0.1 + 1e-2 + 1e-6 * 1e6 / 6.0)).abs() < 1e-9);
        assert!(dopt3(&c1) > dopt3(&c0));
    }

    #[test]
    fn closure_with_independent_keyframe_helps_most() {
        let a = Matrix3::from_diagonal(&nalgebra::Vector3::new(4.0, 4.0, 1e-2));
        let k = Matrix3::from_diagonal(&nalgebra::Vector3::new(0.01, 0.01, 1e-5));
        let r = Matrix3::from_diagonal(&nalgebra::Vector3::new(0.01, 0.01, 1e-4));
        let independent = fuse_loop_closure(&a, &k, &Matrix3::zeros(), &r).unwrap();
        assert!(independent[(0, 0)] < 0.05, "{independent}");
        // Fully correlated (the keyframe is the pose itself): no information.
        let same = fuse_loop_closure(&a, &a, &a, &r).unwrap();
        assert!((same - a).norm() < 1e-9);
        // Half correlated: in between.
        let half = fuse_loop_closure(&a, &a, &(a * 0.5), &r).unwrap();
        assert!(half[(0, 0)] > independent[(0, 0)] && half[(0, 0)] < a[(0, 0)]);
    }

    #[test]
    fn degenerate_closure_is_none() {
        let z = Matrix3::zeros();
        assert!(fuse_loop_closure(&z, &z, &z, &z).is_none());
        let nan = Matrix3::repeat(f64::NAN);
        assert!(fuse_loop_closure(&nan, &z, &z, &Matrix3::identity()).is_none());
    }

    #[test]
    fn error_integral_matches_closed_form_for_constant_error() {
        let c = Matrix3::from_diagonal(&nalgebra::Vector3::new(2.0, 2.0, 0.0));
        let zero = OdometryNoise::from_array([0.0; 3]);
        let e = error_integral(&c, 50.0, &zero);
        assert!((e - 2.0 * 50.0).abs() < 1e-9);
        assert_eq!(error_integral(&c, 0.0, &zero), 0.0);
    }

    #[test]
    fn an_early_closure_costs_less() {
        let now = Matrix3::from_diagonal(&nalgebra::Vector3::new(4.0, 4.0, 1e-3));
        let post = Matrix3::from_diagonal(&nalgebra::Vector3::new(0.1, 0.1, 1e-5));
        let n = noise();
        let none = option_cost(&now, None, 300.0, &n);
        let late = option_cost(&now, Some((200.0, post)), 300.0, &n);
        let early = option_cost(&now, Some((20.0, post)), 300.0, &n);
        let beyond = option_cost(&now, Some((400.0, post)), 300.0, &n);
        assert!(early < late && late < none);
        assert_eq!(beyond, none);
    }

    #[test]
    fn passage_probability_of_the_default_model() {
        // 0.8 at the crossing, 20 tries within 10 m: a passage is all but certain.
        let p = passage_detection_probability(10.0, 0.8, 1.0);
        assert!(p > 0.999 && p <= 1.0, "{p}");
        // A weak detector: fewer than one in two passages.
        let weak = passage_detection_probability(10.0, 0.03, 1.0);
        assert!(weak > 0.2 && weak < 0.5, "{weak}");
        assert_eq!(passage_detection_probability(0.0, 0.8, 1.0), 0.0);
        assert_eq!(passage_detection_probability(10.0, f64::NAN, 1.0), 0.0);
        assert!(passage_detection_probability(10.0, 0.8, 0.0) > 0.999);
    }

    #[test]
    fn expected_closure_interpolates() {
        let prior = Matrix3::identity() * 4.0;
        let post = Matrix3::identity() * 0.5;
        assert_eq!(expected_after_closure(&prior, &post, 1.0), post);
        assert_eq!(expected_after_closure(&prior, &post, 0.0), prior);
        let half = expected_after_closure(&prior, &post, 0.5);
        assert!((half[(0, 0)] - 2.25).abs() < 1e-12);
        assert_eq!(expected_after_closure(&prior, &post, f64::NAN), prior);
    }

    #[test]
    fn dopt3_of_identity_and_singular() {
        assert!((dopt3(&(Matrix3::identity() * 2.0)) - 2.0).abs() < 1e-12);
        assert_eq!(dopt3(&Matrix3::zeros()), 0.0);
    }
}
