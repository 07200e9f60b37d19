//! The node's logic without the middleware: inputs in arrival order → outputs. Deterministic
//! (no clock: every output is stamped with the stamp of the input that caused it), so the
//! same input sequence gives the same outputs through Zenoh or in a test.
//!
//! Keyframes: the first `/odom` message is keyframe 0, placed at the plan's start node facing
//! along the first step (or at the first GPS fix, if one came earlier; or at the `/odom` pose
//! itself with `odom_frame_is_map`); then a keyframe every `keyframe_spacing_m` of odometry
//! path length (or at every message with `keyframe_per_message`). Each keyframe adds the
//! odometry increment between the two keyframes' `/odom` poses to the pose graph and advances
//! the plan follower along the plan, as the simulator's robot does. The increment's variance
//! (order x, y, yaw) is the growth of the front end's reported pose variance between the two
//! keyframes when that is positive and finite, otherwise the noise model's
//! `var_per_m × distance`.
//!
//! Loop closures add a relative-pose factor (Cauchy kernel) and re-optimise; a closure whose
//! later stamp is ahead of the newest keyframe waits for that keyframe. After each keyframe
//! (with the closures that arrived for it) the strategy is consulted once with the current
//! marginals, exactly as `sim::mission` does — or, when `/slam/pose` is published, with that
//! estimate and covariance. A closure for an older keyframe consults it again.

use crate::params::NodeParams;
use crate::topics;
use alc_types::{Cov3, Pose2};
use arcroute::Route;
use planner::{Decision, MissionState, Strategy};
use roadgraph::RoadGraph;
use ros2_msgs::*;
use serde_json::json;
use sim::mission::MissionConfig;
use sim::robot::Robot;
use sim::slam::{uncertainty, Slam};
use std::collections::BTreeMap;
use std::time::Instant;

/// Loop closures waiting for their keyframe, at most.
const MAX_PENDING_LOOPS: usize = 100;

/// One input, decoded.
// Each input is moved once through the queue; boxing would add an allocation per message.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Input {
    /// `/odom`.
    Odom(Odometry),
    /// `/slam/pose`.
    SlamPose(PoseWithCovarianceStamped),
    /// The loop-closure topic.
    Loop(LoopClosure),
    /// `/gps/fix`.
    Gps(NavSatFix),
    /// `/points`.
    Points(PointCloud2),
    /// Something that could not be used, reported by the message-handling path.
    Bad {
        /// The topic.
        topic: String,
        /// Counter name (`malformed_cdr`, `wrong_type`, ...).
        kind: &'static str,
        /// What was wrong.
        detail: String,
    },
}

/// One output message; the `u64` is its stamp in ns where the message has no header.
// Outputs are built and published right away; boxing would add an allocation per message.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// The rest of the plan.
    Path(Path),
    /// The guidance waypoint.
    Goal(PoseStamped),
    /// D-opt of the current pose covariance.
    Uncertainty(Float64, u64),
    /// One decision or warning as JSON.
    Event(StringMsg, u64),
    /// The road graph.
    Markers(MarkerArray),
    /// The current estimate (recorded only).
    Estimate(Odometry),
}

/// One keyframe: its `/odom` stamp (ns), pose and reported variances (x, y, yaw).
#[derive(Debug, Clone, Copy)]
struct Keyframe {
    stamp: u64,
    pose: Pose2,
    var: [f64; 3],
}

/// The node's state.
pub struct Engine {
    graph: RoadGraph,
    params: NodeParams,
    cfg: MissionConfig,
    strategy: Box<dyn Strategy>,
    robot: Robot,
    end_node: alc_types::NodeIx,
    start_pose: Pose2,
    slam: Option<Slam>,
    keyframes: Vec<Keyframe>,
    last_odom: Option<(u64, Pose2)>,
    since_kf_m: f64,
    explored: Vec<bool>,
    keyframe_at_node: Vec<Option<usize>>,
    pending_loops: Vec<LoopClosure>,
    external: Option<(Pose2, Cov3)>,
    replans: usize,
    loop_closures: usize,
    counters: BTreeMap<String, u64>,
    clouds: u64,
    replan_clock: Option<(Instant, Instant)>,
    /// The driven part and the rest of the plan, for (step index, re-plans) — rebuilt only
    /// when the robot starts a new step or the plan changes, as `sim::mission` does.
    routes: Option<((usize, usize), Route, Route)>,
}

impl std::fmt::Debug for Engine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Engine")
            .field("keyframes", &self.keyframes.len())
            .field("replans", &self.replans)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

fn finite3(p: &[f64; 3]) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// Variances x, y, yaw of a ROS 6×6 covariance (indices 0, 7, 35).
fn ros_var(c: &Cov6) -> [f64; 3] {
    [c.0[0], c.0[7], c.0[35]]
}

impl Engine {
    /// A node following `plan` on `graph` with the simulator's default robot model
    /// ([`MissionConfig::default`], keyframe spacing from the parameters).
    pub fn new(graph: RoadGraph, plan: Route, params: NodeParams) -> crate::Result<Self> {
        let cfg = MissionConfig {
            keyframe_spacing_m: params.keyframe_spacing_m,
            max_replans: params.max_replans,
            ..MissionConfig::default()
        };
        Self::with_config(graph, plan, params, cfg)
    }

    /// [`Engine::new`] with an explicit robot model (odometry and loop-closure noise, prior).
    pub fn with_config(
        graph: RoadGraph,
        plan: Route,
        params: NodeParams,
        cfg: MissionConfig,
    ) -> crate::Result<Self> {
        let strategy = mission_engine::strategies::build(&params.strategy)?;
        let robot = Robot::new(&graph, plan.clone())?;
        let start = plan.nodes[0];
        let pts = topics::route_points(&graph, &plan);
        let yaw = match pts.as_slice() {
            [a, b, ..] => (b[1] - a[1]).atan2(b[0] - a[0]),
            _ => 0.0,
        };
        let mut explored = vec![false; graph.edges.len()];
        if let Some(st) = robot.current_step() {
            explored[st.edge.index()] = true;
        }
        let mut keyframe_at_node = vec![None; graph.nodes.len()];
        keyframe_at_node[start.index()] = Some(0);
        Ok(Self {
            start_pose: Pose2::new(
                graph.nodes[start.index()].x_m,
                graph.nodes[start.index()].y_m,
                yaw,
            ),
            end_node: *plan.nodes.last().unwrap_or(&start),
            explored,
            keyframe_at_node,
            graph,
            params,
            cfg,
            strategy,
            robot,
            slam: None,
            keyframes: Vec::new(),
            last_odom: None,
            since_kf_m: 0.0,
            pending_loops: Vec::new(),
            external: None,
            replans: 0,
            loop_closures: 0,
            counters: BTreeMap::new(),
            clouds: 0,
            replan_clock: None,
            routes: None,
        })
    }

    /// The road graph.
    pub fn graph(&self) -> &RoadGraph {
        &self.graph
    }
    /// The current plan (driven part and rest).
    pub fn plan(&self) -> &Route {
        self.robot.plan()
    }
    /// Bad-input counters.
    pub fn counters(&self) -> &BTreeMap<String, u64> {
        &self.counters
    }
    /// Keyframes so far.
    pub fn keyframes(&self) -> usize {
        self.keyframes.len()
    }
    /// Re-plans so far.
    pub fn replans(&self) -> usize {
        self.replans
    }
    /// Loop closures added to the pose graph so far.
    pub fn loop_closures(&self) -> usize {
        self.loop_closures
    }
    /// Point clouds accepted so far.
    pub fn clouds(&self) -> u64 {
        self.clouds
    }
    /// When the strategy's decision of the latest re-plan started and ended (wall clock, for
    /// latency measurements; never part of an output); taken once.
    pub fn take_replan_clock(&mut self) -> Option<(Instant, Instant)> {
        self.replan_clock.take()
    }

    /// Precompute the strategy's per-map tables ([`Strategy::prepare`]), so that the first
    /// re-plan is as fast as the later ones. Call it where the engine stays while it runs
    /// (the tables are tied to its graph); the outputs are the same without it.
    pub fn prepare(&mut self) -> crate::Result<()> {
        self.strategy.prepare(&self.graph, self.end_node)?;
        Ok(())
    }

    /// What the node publishes at start: the road graph and the whole plan.
    pub fn start(&self) -> Vec<Output> {
        let frame = &self.params.map_frame;
        vec![
            Output::Markers(topics::road_markers(&self.graph, Time::default(), frame)),
            Output::Path(topics::route_path(
                &self.graph,
                self.robot.plan(),
                Time::default(),
                frame,
            )),
        ]
    }

    fn event(&self, v: serde_json::Value, stamp_ns: u64) -> Output {
        Output::Event(
            StringMsg {
                data: v.to_string(),
            },
            stamp_ns,
        )
    }

    /// Count a bad input, log a warning and report it on the events topic.
    fn bad(&mut self, topic: &str, kind: &str, detail: String, stamp_ns: u64) -> Vec<Output> {
        let c = self.counters.entry(kind.to_string()).or_insert(0);
        *c += 1;
        let n = *c;
        tracing::warn!(topic, kind, count = n, "{detail}");
        vec![self.event(
            json!({"event": "bad_input", "topic": topic, "kind": kind, "detail": detail,
                   "count": n, "counts": self.counters}),
            stamp_ns,
        )]
    }

    /// Handle one input.
    pub fn handle(&mut self, input: Input) -> Vec<Output> {
        let t = self.params.topics.clone();
        match input {
            Input::Bad {
                topic,
                kind,
                detail,
            } => {
                let s = self.last_odom.map(|o| o.0).unwrap_or(0);
                self.bad(&topic, kind, detail, s)
            }
            Input::Odom(m) => self.odom(&t.odom, m),
            Input::SlamPose(m) => {
                let stamp = m.header.stamp.as_nanos();
                let p = m.pose.pose.to_se2();
                let c = Cov3(m.pose.covariance.to_se2());
                if !finite3(&p) || !c.is_finite() {
                    let d = "NaN or infinite pose or covariance".to_string();
                    return self.bad(&t.slam_pose, "nan_covariance", d, stamp);
                }
                self.external = Some((Pose2::from_array(p), c));
                Vec::new()
            }
            Input::Loop(m) => self.loop_closure(&t.loop_closure, m),
            Input::Gps(m) => self.gps(&t.gps, m),
            Input::Points(m) => self.points(&t.points, m),
        }
    }

    fn gps(&mut self, topic: &str, m: NavSatFix) -> Vec<Output> {
        let stamp = m.header.stamp.as_nanos();
        if !(m.latitude.is_finite() && m.longitude.is_finite())
            || m.latitude.abs() > 90.0
            || m.longitude.abs() > 180.0
        {
            let d = format!("fix {} {} is not a position", m.latitude, m.longitude);
            return self.bad(topic, "gps_invalid", d, stamp);
        }
        if m.status.status < 0 {
            return self.bad(topic, "gps_no_fix", "status NO_FIX".into(), stamp);
        }
        let [x, y] = self.graph.projection.forward(m.latitude, m.longitude);
        let near = self
            .graph
            .nodes
            .iter()
            .map(|n| (n.x_m - x).hypot(n.y_m - y))
            .fold(f64::INFINITY, f64::min);
        if near > self.params.gps_max_distance_m {
            let d = format!(
                "fix {:.6},{:.6} is {near:.0} m from the nearest road node",
                m.latitude, m.longitude
            );
            return self.bad(topic, "gps_far_from_map", d, stamp);
        }
        if self.keyframes.is_empty() {
            // Registers the map frame: keyframe 0 will be placed at this fix.
            self.start_pose.x_m = x;
            self.start_pose.y_m = y;
        }
        Vec::new()
    }

    fn points(&mut self, topic: &str, m: PointCloud2) -> Vec<Output> {
        let stamp = m.header.stamp.as_nanos();
        let has = |n: &str| {
            m.fields
                .iter()
                .any(|f| f.name == n && f.datatype == POINT_FIELD_FLOAT32 && f.count == 1)
        };
        if !(has("x") && has("y") && has("z")) {
            let names: Vec<&str> = m.fields.iter().map(|f| f.name.as_str()).collect();
            let d = format!("fields {names:?} lack float32 x, y, z");
            return self.bad(topic, "points_fields", d, stamp);
        }
        let need = u64::from(m.point_step) * u64::from(m.width) * u64::from(m.height);
        let field_outside = m
            .fields
            .iter()
            .any(|f| u64::from(f.offset) + 4 > u64::from(m.point_step));
        if m.is_bigendian || need != m.data.len() as u64 || field_outside {
            let d = format!(
                "{} bytes for {}×{} points of {} bytes",
                m.data.len(),
                m.width,
                m.height,
                m.point_step
            );
            return self.bad(topic, "points_layout", d, stamp);
        }
        self.clouds += 1;
        Vec::new()
    }

    fn odom(&mut self, topic: &str, m: Odometry) -> Vec<Output> {
        let stamp = m.header.stamp.as_nanos();
        let p = m.pose.pose.to_se2();
        if !finite3(&p) || !m.pose.pose.position.z.is_finite() {
            return self.bad(topic, "nan_pose", "NaN or infinite pose".into(), stamp);
        }
        if let Some((last, _)) = self.last_odom {
            if stamp <= last {
                let d = format!("stamp {stamp} ns is not after {last} ns; message ignored");
                return self.bad(topic, "stamp_backwards", d, stamp);
            }
        }
        let mut out = Vec::new();
        let mut var = ros_var(&m.pose.covariance);
        if !var.iter().all(|v| v.is_finite()) {
            // The pose is still usable: the noise model gives the increment's variance.
            let d = "NaN in the pose covariance; the noise model is used".to_string();
            out = self.bad(topic, "nan_covariance", d, stamp);
            var = [f64::NAN; 3];
        }
        out.extend(self.odom_pose(stamp, Pose2::from_array(p), var));
        out
    }

    fn odom_pose(&mut self, stamp: u64, p: Pose2, var: [f64; 3]) -> Vec<Output> {
        if let Some((_, q)) = self.last_odom {
            self.since_kf_m += q.distance_m(&p);
        }
        self.last_odom = Some((stamp, p));
        let kf = Keyframe {
            stamp,
            pose: p,
            var,
        };
        if self.keyframes.is_empty() {
            let prior = if self.params.odom_frame_is_map {
                p
            } else {
                self.start_pose
            };
            self.slam = Some(Slam::new(prior, self.cfg.prior_sigma.map(|s| s * s)));
            self.keyframes.push(kf);
            self.since_kf_m = 0.0;
            return self.after_keyframe(stamp);
        }
        if !self.params.keyframe_per_message
            && self.since_kf_m + 1e-9 < self.params.keyframe_spacing_m
        {
            return Vec::new();
        }
        let odom_m = std::mem::take(&mut self.since_kf_m);
        let along_m = if self.params.keyframe_per_message {
            self.params.keyframe_spacing_m
        } else {
            odom_m
        };
        let prev = self.keyframes[self.keyframes.len() - 1];
        let delta = prev.pose.between(&p);
        let growth = [0, 1, 2].map(|i| var[i] - prev.var[i]);
        let inc_var = if growth.iter().all(|v| v.is_finite() && *v > 0.0) {
            growth
        } else {
            self.cfg.odometry.var_per_m().map(|v| v * along_m.max(1e-3))
        };
        let k_prev = self.keyframes.len() - 1;
        let step_before = self.robot.step_index();
        let adv = self.robot.advance(&self.graph, along_m);
        for &(n, past) in &adv.crossed {
            let before = adv.moved_m - past;
            self.keyframe_at_node[n.index()] =
                Some(if past <= before { k_prev + 1 } else { k_prev });
        }
        let plan_now = self.robot.plan();
        let last = self
            .robot
            .step_index()
            .min(plan_now.steps.len().saturating_sub(1));
        for st in plan_now.steps.iter().take(last + 1).skip(step_before) {
            self.explored[st.edge.index()] = true;
        }
        if let Some(slam) = self.slam.as_mut() {
            slam.add_odometry(delta, inc_var);
        }
        self.keyframes.push(kf);
        // Closures that waited for this keyframe, then one decision.
        let mut out = Vec::new();
        let pending = std::mem::take(&mut self.pending_loops);
        let topic = self.params.topics.loop_closure.clone();
        for m in pending {
            out.extend(self.apply_loop(&topic, m, true));
        }
        out.extend(self.after_keyframe(stamp));
        out
    }

    /// The keyframe whose stamp is nearest `t` within the tolerance.
    fn keyframe_at(&self, t: u64) -> Option<usize> {
        let tol = (self.params.loop_stamp_tolerance_s * 1e9) as u64;
        self.keyframes
            .iter()
            .enumerate()
            .min_by_key(|(_, k)| k.stamp.abs_diff(t))
            .filter(|(_, k)| k.stamp.abs_diff(t) <= tol)
            .map(|(i, _)| i)
    }

    fn loop_closure(&mut self, topic: &str, m: LoopClosure) -> Vec<Output> {
        // A stamp after the newest keyframe's: that keyframe has not arrived yet.
        let newest = self.keyframes.last().map(|k| k.stamp);
        let ahead = |t: u64| newest.is_none_or(|n| t > n);
        if ahead(m.to_stamp.as_nanos()) || ahead(m.from_stamp.as_nanos()) {
            if self.pending_loops.len() >= MAX_PENDING_LOOPS {
                let old = self.pending_loops.remove(0);
                let d = "no keyframe arrived for a waiting loop closure; dropped".to_string();
                let out = self.bad(topic, "loop_unmatched", d, old.header.stamp.as_nanos());
                self.pending_loops.push(m);
                return out;
            }
            self.pending_loops.push(m);
            return Vec::new();
        }
        self.apply_loop(topic, m, false)
    }

    /// Add one closure; `batched`: part of a keyframe's update (no decision of its own).
    fn apply_loop(&mut self, topic: &str, m: LoopClosure, batched: bool) -> Vec<Output> {
        let stamp = m.header.stamp.as_nanos();
        let found = (
            self.keyframe_at(m.from_stamp.as_nanos()),
            self.keyframe_at(m.to_stamp.as_nanos()),
        );
        let (Some(from), Some(to)) = found else {
            let d = "a stamp matches no keyframe".to_string();
            return self.bad(topic, "loop_unmatched", d, stamp);
        };
        if from == to {
            let d = format!("both stamps match keyframe {from}");
            return self.bad(topic, "loop_unmatched", d, stamp);
        }
        let measured = m.relative_pose.pose.to_se2();
        if !finite3(&measured) {
            return self.bad(topic, "nan_pose", "NaN in the relative pose".into(), stamp);
        }
        let mut cov = Cov3(m.relative_pose.covariance.to_se2());
        let mut out = Vec::new();
        if !(cov.is_finite() && cov.cholesky().is_some()) {
            let d = "covariance not finite and positive definite; the model's is used".into();
            out = self.bad(topic, "nan_covariance", d, stamp);
            cov = self.cfg.loops.covariance();
        }
        let Some(slam) = self.slam.as_mut() else {
            return out;
        };
        let res = slam
            .add_loop_closure(
                from,
                to,
                Pose2::from_array(measured),
                &cov,
                self.cfg.loops.cauchy_scale,
            )
            .and_then(|_| slam.optimize());
        match res {
            Ok(iterations) => {
                self.loop_closures += 1;
                out.push(self.event(
                    json!({"event": "loop_closure", "from": from, "to": to,
                           "iterations": iterations}),
                    stamp,
                ));
                if !batched {
                    let k_stamp = self.keyframes[self.keyframes.len() - 1].stamp;
                    out.extend(self.after_keyframe(k_stamp));
                }
            }
            Err(e) => out.extend(self.bad(topic, "loop_rejected", e.to_string(), stamp)),
        }
        out
    }

    /// Uncertainty and estimate, then the strategy (events and Path on a re-plan), then the
    /// goal: the goal is the last output of every keyframe.
    fn after_keyframe(&mut self, stamp: u64) -> Vec<Output> {
        let Some(slam) = self.slam.as_ref() else {
            return Vec::new();
        };
        let k = self.keyframes.len() - 1;
        let (estimate, cov) = match self.external {
            Some(e) => e,
            None => (slam.estimate(k), slam.current_covariance()),
        };
        let dopt = uncertainty(&cov).0;
        let st = Time::from_nanos(stamp);
        let frame = self.params.map_frame.clone();
        let mut out = vec![
            Output::Uncertainty(Float64 { data: dopt }, stamp),
            Output::Estimate(topics::odometry(
                estimate.to_array(),
                &cov.0,
                st.clone(),
                &frame,
            )),
        ];
        let finished = self.robot.step_index() >= self.robot.plan().steps.len();
        if !finished && self.replans < self.cfg.max_replans {
            out.extend(self.decide(k, estimate, cov, dopt, stamp));
        }
        let nn = self.robot.next_node();
        let g = &self.graph.nodes[nn.index()];
        let yaw = (g.y_m - estimate.y_m).atan2(g.x_m - estimate.x_m);
        out.push(Output::Goal(topics::pose_stamped(
            [g.x_m, g.y_m],
            yaw,
            st,
            &frame,
        )));
        out
    }

    fn decide(
        &mut self,
        k: usize,
        estimate: Pose2,
        covariance: Cov3,
        dopt: f64,
        stamp: u64,
    ) -> Vec<Output> {
        let key = (self.robot.step_index(), self.replans);
        if self.routes.as_ref().is_none_or(|r| r.0 != key) {
            let traversed = self.robot.traversed(&self.graph);
            let remaining = self.robot.remaining(&self.graph);
            self.routes = Some((key, traversed, remaining));
        }
        let (Some(slam), Some((_, traversed, remaining))) = (self.slam.as_ref(), &self.routes)
        else {
            return Vec::new();
        };
        let nn = self.robot.next_node();
        let state = MissionState {
            graph: &self.graph,
            traversed,
            explored: &self.explored,
            remaining,
            next_node: nn,
            end_node: self.end_node,
            travelled_m: self.robot.travelled_m(),
            estimate,
            covariance,
            uncertainty_dopt: dopt,
            keyframes: k + 1,
            keyframe_at_node: &self.keyframe_at_node,
            odometry_var_per_m: self.cfg.odometry.var_per_m(),
            loop_closure_cov: self.cfg.loops.covariance(),
            detector: Some(planner::DetectorModel {
                radius_m: self.cfg.loops.radius_m,
                detection_probability: self.cfg.loops.detection_probability,
            }),
            place_closures: &[],
            keyframe_spacing_m: self.cfg.keyframe_spacing_m,
            slam,
        };
        let t0 = Instant::now();
        let decision = self.strategy.decide(&state);
        let t1 = Instant::now();
        let decide_s = (t1 - t0).as_secs_f64();
        let (route, loop_target) = match decision {
            Ok(Decision::Continue) => return Vec::new(),
            Ok(Decision::Replace { route, loop_target }) => (route, loop_target),
            Err(e) => {
                let v = json!({"event": "replan_failed", "keyframe": k, "reason": e.to_string()});
                return vec![self.event(v, stamp)];
            }
        };
        let old_m = remaining.length_m;
        let usable = if route.nodes.last() != Some(&self.end_node) {
            Err(format!(
                "the replacement route ends at node {:?}, not at the mission's end node {}",
                route.nodes.last(),
                self.end_node
            ))
        } else {
            self.robot
                .replace_remaining(&self.graph, &route)
                .map_err(|e| e.to_string())
        };
        if let Err(reason) = usable {
            tracing::warn!("strategy returned an unusable route: {reason}");
            let v = json!({"event": "replan_failed", "keyframe": k, "reason": reason});
            return vec![self.event(v, stamp)];
        }
        self.replans += 1;
        self.replan_clock = Some((t0, t1));
        let frame = self.params.map_frame.clone();
        vec![
            self.event(
                json!({"event": "replan", "keyframe": k, "travelled_m": self.robot.travelled_m(),
                       "trigger_uncertainty_dopt": dopt, "next_node": self.robot.next_node(),
                       "chosen_target": loop_target, "old_remaining_m": old_m,
                       "new_remaining_m": route.length_m, "extra_m": route.length_m - old_m,
                       "decide_s": decide_s, "route": route}),
                stamp,
            ),
            Output::Path(topics::route_path(
                &self.graph,
                &route,
                Time::from_nanos(stamp),
                &frame,
            )),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn engine(strategy: &str) -> Engine {
        let g = roadgraph::synthetic::city(&roadgraph::synthetic::CityParams::sized(3, 25))
            .expect("city");
        let plan = arcroute::cpp::chinese_postman(&g, alc_types::NodeIx(0))
            .expect("cpp")
            .route;
        let params = NodeParams {
            strategy: strategy.into(),
            ..NodeParams::default()
        };
        Engine::new(g, plan, params).expect("engine")
    }

    fn odom(x: f64, stamp_s: f64) -> Input {
        let mut m = Odometry::default();
        m.header.stamp = Time::from_secs(stamp_s);
        m.pose.pose = Pose::from_se2([x, 0.0, 0.0], 0.0);
        Input::Odom(m)
    }

    fn kinds(out: &[Output]) -> Vec<String> {
        out.iter()
            .filter_map(|o| match o {
                Output::Event(e, _) => {
                    let v: serde_json::Value = serde_json::from_str(&e.data).ok()?;
                    v["kind"].as_str().map(str::to_string)
                }
                _ => None,
            })
            .collect()
    }

    fn has_goal(out: &[Output]) -> bool {
        matches!(out.last(), Some(Output::Goal(_)))
    }

    #[test]
    fn keyframes_by_distance_and_goal_last() {
        let mut e = engine("none");
        assert!(has_goal(&e.handle(odom(0.0, 0.0))));
        assert!(
            e.handle(odom(0.5, 0.5)).is_empty(),
            "no keyframe before 1 m"
        );
        assert!(has_goal(&e.handle(odom(1.0, 1.0))));
        assert_eq!(e.keyframes(), 2);
    }

    #[test]
    fn bad_input_is_counted_and_the_node_goes_on() {
        let mut e = engine("paper");
        e.handle(odom(0.0, 0.0));
        // Stamps going backwards: ignored.
        assert_eq!(kinds(&e.handle(odom(1.0, 0.0))), ["stamp_backwards"]);
        assert_eq!(e.keyframes(), 1);
        // NaN covariance: warned, the pose is used with the noise model.
        let Input::Odom(mut m) = odom(1.0, 1.0) else {
            unreachable!()
        };
        m.pose.covariance.0[0] = f64::NAN;
        let out = e.handle(Input::Odom(m));
        assert_eq!(kinds(&out), ["nan_covariance"]);
        assert!(has_goal(&out));
        assert_eq!(e.keyframes(), 2);
        // NaN pose: refused.
        assert_eq!(kinds(&e.handle(odom(f64::NAN, 2.0))), ["nan_pose"]);
        // A GPS fix 50 km from the map.
        let (lat, lon) = e.graph().projection.inverse(50_000.0, 0.0);
        let fix = NavSatFix {
            latitude: lat,
            longitude: lon,
            ..NavSatFix::default()
        };
        assert_eq!(kinds(&e.handle(Input::Gps(fix))), ["gps_far_from_map"]);
        // A point cloud with unexpected fields, and one with a wrong length.
        let field = |name: &str| PointField {
            name: name.into(),
            offset: 0,
            datatype: POINT_FIELD_FLOAT32,
            count: 1,
        };
        let odd = PointCloud2 {
            fields: vec![field("intensity"), field("ring")],
            point_step: 8,
            width: 1,
            height: 1,
            data: vec![0; 8],
            ..PointCloud2::default()
        };
        assert_eq!(kinds(&e.handle(Input::Points(odd))), ["points_fields"]);
        let short = PointCloud2 {
            fields: vec![field("x"), field("y"), field("z")],
            point_step: 12,
            width: 2,
            height: 1,
            data: vec![0; 12],
            ..PointCloud2::default()
        };
        assert_eq!(kinds(&e.handle(Input::Points(short))), ["points_layout"]);
        // Reported by the message-handling path (malformed CDR, wrong type).
        let bad = Input::Bad {
            topic: "/odom".into(),
            kind: "malformed_cdr",
            detail: "truncated".into(),
        };
        assert_eq!(kinds(&e.handle(bad)), ["malformed_cdr"]);
        // A loop closure naming no keyframe.
        let lc = LoopClosure {
            from_stamp: Time::from_secs(0.5),
            to_stamp: Time::from_secs(0.7),
            ..LoopClosure::default()
        };
        assert_eq!(kinds(&e.handle(Input::Loop(lc))), ["loop_unmatched"]);
        // Still running: the next odometry makes a keyframe.
        assert!(has_goal(&e.handle(odom(2.0, 3.0))));
        assert_eq!(e.keyframes(), 3);
        for k in [
            "stamp_backwards",
            "nan_covariance",
            "nan_pose",
            "gps_far_from_map",
            "points_fields",
            "points_layout",
            "malformed_cdr",
            "loop_unmatched",
        ] {
            assert_eq!(e.counters().get(k), Some(&1), "{k}");
        }
        // The events carry the running counts.
        let out = e.handle(odom(2.5, 2.0));
        let Some(Output::Event(ev, _)) = out.first() else {
            panic!("{out:?}")
        };
        let v: serde_json::Value = serde_json::from_str(&ev.data).unwrap();
        assert_eq!(v["counts"]["stamp_backwards"], 2);
    }

    #[test]
    fn a_loop_closure_ahead_waits_for_its_keyframe() {
        let mut e = engine("none");
        e.handle(odom(0.0, 0.0));
        e.handle(odom(1.0, 1.0));
        let mut lc = LoopClosure {
            from_stamp: Time::from_secs(0.0),
            to_stamp: Time::from_secs(2.0),
            ..LoopClosure::default()
        };
        lc.relative_pose.pose = Pose::from_se2([2.0, 0.0, 0.0], 0.0);
        lc.relative_pose.covariance = Cov6::from_se2(
            &[[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.001]],
            1.0,
        );
        assert!(e.handle(Input::Loop(lc)).is_empty());
        assert_eq!(e.loop_closures(), 0);
        let out = e.handle(odom(2.0, 2.0));
        assert_eq!(e.loop_closures(), 1);
        assert!(has_goal(&out));
        let goals = out.iter().filter(|o| matches!(o, Output::Goal(_))).count();
        assert_eq!(goals, 1, "one decision per keyframe");
    }
}
