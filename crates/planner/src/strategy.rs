//! The plan-following interface between the mission loop and re-planners.

use alc_types::{Cov3, Pose2};
use arcroute::{NodeIx, Route};
use roadgraph::RoadGraph;

/// What a strategy sees at a keyframe. Covariances are in the order **x, y, yaw** (SE(2),
/// metres and radians, body frame of the current pose).
#[derive(Clone, Copy)]
pub struct MissionState<'a> {
    /// The road graph being mapped.
    pub graph: &'a RoadGraph,
    /// Everything driven so far, from the mission start up to `next_node`.
    pub traversed: &'a Route,
    /// Per edge of `graph`: has it been driven at least once (including the edge being driven now).
    pub explored: &'a [bool],
    /// The rest of the current plan, starting at `next_node`.
    pub remaining: &'a Route,
    /// The node the robot is driving towards: a replacement plan must start here.
    pub next_node: NodeIx,
    /// Where the mission must end (the global route's end).
    pub end_node: NodeIx,
    /// Distance travelled so far, metres.
    pub travelled_m: f64,
    /// Current pose estimate in the map frame.
    pub estimate: Pose2,
    /// Marginal covariance of the current pose, order x, y, yaw.
    pub covariance: Cov3,
    /// Uncertainty measure of the current pose: D-opt = det(covariance)^(1/3).
    pub uncertainty_dopt: f64,
    /// Number of keyframes so far (the current keyframe has index `keyframes - 1`).
    pub keyframes: usize,
    /// Per road-graph node: the most recent keyframe taken at that node, if visited.
    pub keyframe_at_node: &'a [Option<usize>],
    /// Odometry noise of the robot as variances per metre travelled, order x, y, yaw
    /// (m²/m, m²/m, rad²/m), for predicting uncertainty along a detour.
    pub odometry_var_per_m: [f64; 3],
    /// Covariance of a loop-closure measurement, order x, y, yaw.
    pub loop_closure_cov: Cov3,
    /// The simulator's loop-closure detection model, given only with the model front end
    /// (`None` with the sensor front end: a robot does not know such parameters, and its
    /// strategies must learn from [`MissionState::place_closures`] instead).
    pub detector: Option<DetectorModel>,
    /// What the robot observed of its own loop closures, per road-graph node (same index;
    /// may be empty when the mission does not keep it): revisits of the place and how many
    /// of them closed a loop.
    pub place_closures: &'a [PlaceClosures],
    /// Distance between keyframes, metres (how many detection attempts a passage gives).
    pub keyframe_spacing_m: f64,
    /// Read-only view of the SLAM back end, for strategies that query it.
    pub slam: &'a dyn SlamView,
}

/// The simulator's loop-closure detection model (see `sim::loops`): simulator knowledge,
/// handed to strategies only with the model front end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectorModel {
    /// A revisit is recognised only within this true distance of an old keyframe, metres.
    pub radius_m: f64,
    /// Probability that one keyframe at distance 0 from an old keyframe is recognised
    /// (falling as `1 − (d / radius_m)²` with distance `d`).
    pub detection_probability: f64,
}

/// The robot's own record of one place (road-graph node): how often it came back to it
/// after mapping it, and how many of those revisits closed a loop (an accepted closure
/// within a window of road distance around the arrival).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PlaceClosures {
    /// Arrivals at the place after its first visit.
    pub revisits: u32,
    /// Of those, arrivals with an accepted loop closure nearby.
    pub closed: u32,
}

impl PlaceClosures {
    /// The chance that a revisit closes a loop learned from `places` (pooled over them): the
    /// posterior mean of a Beta prior of mean `prior_mean` worth `prior_weight` revisits.
    pub fn pooled_chance(places: &[PlaceClosures], prior_mean: f64, prior_weight: f64) -> f64 {
        let (n, k) = places.iter().fold((0.0, 0.0), |(n, k), p| {
            (n + f64::from(p.revisits), k + f64::from(p.closed))
        });
        let w = if prior_weight.is_finite() {
            prior_weight.max(0.0)
        } else {
            0.0
        };
        let m = if prior_mean.is_finite() {
            prior_mean.clamp(0.0, 1.0)
        } else {
            0.5
        };
        if w + n <= 0.0 {
            return m;
        }
        ((m * w + k) / (w + n)).clamp(0.0, 1.0)
    }
}

/// Read-only queries a strategy may make of the SLAM back end. Keys are keyframe indices.
pub trait SlamView: Sync {
    /// Joint marginal covariance of keyframes `a` and `b` (6×6, row-major, order
    /// `x_a, y_a, yaw_a, x_b, y_b, yaw_b`, each pose in its own body frame), or `None` when it
    /// cannot be computed (unknown key, singular system).
    fn joint_marginal(&self, a: usize, b: usize) -> Option<[[f64; 6]; 6]>;

    /// Current estimate of keyframe `key` in the map frame, or `None`
    /// when unknown. Optional (default `None`): strategies that need a keyframe's heading fall
    /// back to the road geometry when the back end does not provide it.
    fn estimate(&self, key: usize) -> Option<Pose2> {
        let _ = key;
        None
    }
}

/// One re-planning event of a strategy, for the mission log and the report.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReplanRecord {
    /// Keyframe index at which the strategy evaluated the candidates.
    pub keyframe: usize,
    /// Distance travelled at that moment, metres.
    pub travelled_m: f64,
    /// Uncertainty (D-opt of the current pose covariance) that was seen.
    pub uncertainty_dopt: f64,
    /// Number of candidate revisit places evaluated.
    pub candidates: usize,
    /// The chosen loop target, or `None` when the strategy decided to keep the plan.
    pub chosen: Option<NodeIx>,
    /// Score of the chosen candidate (strategy-specific units; larger is better).
    pub score: f64,
    /// Length of the new rest of the plan minus the old one, metres (0 when kept).
    pub extra_m: f64,
    /// Wall time of the evaluation, seconds.
    pub elapsed_s: f64,
}

/// A strategy's answer at a keyframe.
#[derive(Debug, Clone, PartialEq)]
pub enum Decision {
    /// Keep following the current plan.
    Continue,
    /// Replace the rest of the plan by this route, which starts at `next_node` and ends at
    /// `end_node`. `loop_target` is the revisited node the detour aims at, if any.
    Replace {
        /// The new rest of the plan.
        route: Route,
        /// The node whose revisit should close a loop.
        loop_target: Option<NodeIx>,
    },
}

/// A plan-following policy consulted at every keyframe.
pub trait Strategy: Send {
    /// Short name used on the command line and in reports (`none`, `paper`, ...).
    fn name(&self) -> &str;
    /// Decide whether to replace the rest of the plan.
    ///
    /// An error means the strategy could not re-plan at this keyframe (an inconsistent state,
    /// a failed route construction): the mission keeps the current plan, records the failure
    /// with its reason and counts it, so a broken strategy is never mistaken for one that
    /// chose not to act.
    fn decide(&mut self, state: &MissionState<'_>) -> crate::Result<Decision>;
    /// Every re-planning evaluation made so far (empty for strategies that never re-plan).
    /// The mission loop may copy these into its result; the default is none.
    fn replans(&self) -> &[ReplanRecord] {
        &[]
    }
    /// Precompute what the strategy keeps per map for a mission on `graph` ending at
    /// `end_node`, so that no later decision pays for it (for a node that must answer a
    /// trigger quickly). Optional: the decisions are the same with or without it. The cache
    /// is tied to this `graph` value (pass the one the mission states will refer to). The
    /// default does nothing.
    fn prepare(&mut self, graph: &RoadGraph, end_node: NodeIx) -> crate::Result<()> {
        let _ = (graph, end_node);
        Ok(())
    }
}

/// Follow the global route and never re-plan (the paper's "w/o ALC").
#[derive(Debug, Clone, Copy, Default)]
pub struct FollowRoute;

impl Strategy for FollowRoute {
    fn name(&self) -> &str {
        "none"
    }
    fn decide(&mut self, _state: &MissionState<'_>) -> crate::Result<Decision> {
        Ok(Decision::Continue)
    }
}
