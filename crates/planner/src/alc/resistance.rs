//! `resistance`: our re-planner. It asks the actual SLAM graph what a revisit would buy.
//!
//! The paper scores revisit places on the *road graph* alone (D-opt of a re-weighted Laplacian
//! per metre) and triggers on a fixed uncertainty threshold. Both leave out what decides the
//! online error: how strongly the old keyframe at the place is still correlated with the
//! current pose (a closure with a keyframe the robot left a minute ago changes nothing; one
//! with the start of a long loop resets the drift), how far away the place is (the error keeps
//! growing on the way), and whether the current plan is about to close a loop by itself.
//!
//! At a keyframe (at most every [`ResistanceParams::check_every_m`]) we
//!
//! 1. compare options over a horizon of [`ResistanceParams::horizon_m`] metres: *keep the
//!    plan* and, for every visited place `c` that the exploration-preferring path from
//!    `next_node` reaches before any other visited place, *detour to `c`* (R2, then R3 as the
//!    paper);
//! 2. walk each option's route node by node, growing the predicted covariance along every road
//!    (odometry noise per metre, yaw swinging the displacement), and at **every** arrival at a
//!    place mapped before predict the loop closure there ([`super::predict`]): the joint
//!    marginal of the current pose and the keyframe at the place
//!    ([`crate::SlamView::joint_marginal`]), rotated to the map frame, fused by a Kalman update
//!    whose innovation is the effective resistance between the two poses plus the closure
//!    noise. The closure is **expected**, not certain: with `p` the probability that the
//!    simulator's (or the front end's) detector recognises the passage
//!    ([`predict::passage_detection_probability`]), the second moment becomes
//!    `p·posterior + (1 − p)·prior`. Later closures are taken "as if first" from now and only
//!    lower the covariance (a conservative reading: closures compound);
//! 3. integrate the expected (RMS) position error over the horizon for each option — the
//!    drift on the way to the detour's place is in this integral;
//! 4. for the few most promising detours (scored on R2 alone), build R3 (Rural Postman over
//!    what is still unexplored, as the paper) and walk R2 + R3; charge the extra length at `beta × ē` metres
//!    of error per metre, with `ē` the mean expected error seen so far in the mission
//!    (`beta = 1` would trade one percent of mean error for one percent of trajectory length;
//!    the default asks for more), refuse detours longer than
//!    [`ResistanceParams::max_extra_m`] and stop detouring once the mission has added
//!    [`ResistanceParams::length_budget`] of its initial plan.
//!
//! The detour with the largest net saving replaces the plan if that saving is clearly
//! positive: more than [`ResistanceParams::min_saving`] of the keep-the-plan error integral.
//! So the trigger is the predicted benefit, not a threshold: no re-plan while uncertainty is
//! small, none when the plan itself revisits well-anchored places soon, and none when every
//! visited place is too far for the closure to pay off.

use super::predict::{self, OdometryNoise};
use super::{Candidate, GraphCache, PendingTarget};

use crate::strategy::{Decision, MissionState, ReplanRecord, Strategy};
use crate::{Error, Result};
use arcroute::{NodeIx, Route};
use nalgebra::{Matrix3, Vector2};
use rayon::prelude::*;
use std::time::Instant;

/// Parameters of [`ResistanceAlc`].
#[derive(Debug, Clone, PartialEq)]
pub struct ResistanceParams {
    /// Horizon over which the predicted position error is integrated, metres.
    pub horizon_m: f64,
    /// Price of one extra metre of trajectory in units of the mission's mean expected error.
    pub beta: f64,
    /// Evaluate at most once per this many metres travelled.
    pub check_every_m: f64,
    /// Build R3 (a Rural Postman solve) for at most this many of the best detours.
    pub top_k: usize,
    /// Cost factor of explored edges in the R2 Dijkstra (the paper's 3).
    pub exploration_factor: f64,
    /// Ignore revisit places whose R2 is longer than this, metres.
    pub max_detour_m: f64,
    /// Refuse a detour that makes the rest of the mission longer than this, metres.
    pub max_extra_m: f64,
    /// Stop detouring once the detours have added this fraction of the initial plan length.
    pub length_budget: f64,
    /// A detour must save more than this fraction of the keep-the-plan error integral (net of
    /// its length charge): re-plan only when the predicted saving is clearly positive.
    pub min_saving: f64,
    /// Do not evaluate while the expected position error is below this, metres.
    pub min_error_m: f64,
}

impl Default for ResistanceParams {
    fn default() -> Self {
        Self {
            horizon_m: 300.0,
            beta: 1.5,
            check_every_m: 10.0,
            top_k: 6,
            exploration_factor: 3.0,
            max_detour_m: 400.0,
            max_extra_m: 400.0,
            length_budget: 0.25,
            min_saving: 0.05,
            min_error_m: 0.05,
        }
    }
}

impl ResistanceParams {
    /// Check every parameter, naming the first one out of range.
    pub fn validate(&self) -> Result<()> {
        let check = |name: &'static str, v: f64, ok: bool, need: &'static str| {
            if ok {
                Ok(())
            } else {
                Err(Error::BadParameter {
                    strategy: "resistance",
                    name,
                    value: v,
                    need,
                })
            }
        };
        let fin = |v: f64| v.is_finite();
        check(
            "horizon_m",
            self.horizon_m,
            fin(self.horizon_m) && self.horizon_m > 0.0,
            "finite > 0",
        )?;
        check(
            "beta",
            self.beta,
            fin(self.beta) && self.beta >= 0.0,
            "finite >= 0",
        )?;
        check(
            "check_every_m",
            self.check_every_m,
            fin(self.check_every_m) && self.check_every_m >= 0.0,
            "finite >= 0",
        )?;
        check("top_k", self.top_k as f64, self.top_k >= 1, ">= 1")?;
        check(
            "exploration_factor",
            self.exploration_factor,
            fin(self.exploration_factor) && self.exploration_factor >= 1.0,
            "finite >= 1",
        )?;
        check(
            "max_detour_m",
            self.max_detour_m,
            !self.max_detour_m.is_nan() && self.max_detour_m >= 0.0,
            ">= 0",
        )?;
        check(
            "max_extra_m",
            self.max_extra_m,
            !self.max_extra_m.is_nan() && self.max_extra_m >= 0.0,
            ">= 0",
        )?;
        check(
            "length_budget",
            self.length_budget,
            !self.length_budget.is_nan() && self.length_budget >= 0.0,
            ">= 0",
        )?;
        check(
            "min_saving",
            self.min_saving,
            fin(self.min_saving),
            "finite",
        )?;
        check(
            "min_error_m",
            self.min_error_m,
            fin(self.min_error_m) && self.min_error_m >= 0.0,
            "finite >= 0",
        )
    }
}

/// Our re-planner: predicted covariance drop of the current pose from the actual SLAM graph,
/// per metre of detour, triggered by predicted benefit (module docs).
pub struct ResistanceAlc {
    params: ResistanceParams,
    cache: Option<GraphCache>,
    pending: Option<PendingTarget>,
    last_eval_m: f64,
    err_sum: f64,
    err_n: usize,
    initial_plan_m: Option<f64>,
    added_m: f64,
    records: Vec<ReplanRecord>,
}

impl ResistanceAlc {
    /// A new strategy with these parameters.
    pub fn new(params: ResistanceParams) -> Self {
        Self {
            params,
            cache: None,
            pending: None,
            last_eval_m: f64::NEG_INFINITY,
            err_sum: 0.0,
            err_n: 0,
            initial_plan_m: None,
            added_m: 0.0,
            records: Vec::new(),
        }
    }

    /// The parameters in use.
    pub fn params(&self) -> &ResistanceParams {
        &self.params
    }

    /// Evaluate the options now, whatever the trigger conditions (for benchmarks and tests):
    /// the decision and its record (not stored). A replacement sets the pending loop target.
    /// An error (an inconsistent state, no exploration tree) is returned with the record.
    pub fn evaluate_now(&mut self, state: &MissionState<'_>) -> (Result<Decision>, ReplanRecord) {
        let t0 = Instant::now();
        let cov_body = predict::mat3(&state.covariance);
        let e_now = (cov_body[(0, 0)] + cov_body[(1, 1)]).max(0.0).sqrt();
        let e_ref = (self.err_sum / self.err_n.max(1) as f64).max(e_now * 0.25);
        let plan_m = *self
            .initial_plan_m
            .get_or_insert(state.traversed.length_m + state.remaining.length_m);
        let budget_m = (self.params.length_budget * plan_m - self.added_m)
            .min(self.params.max_extra_m)
            .max(0.0);
        let (decision, mut record) = match (
            super::check_state(state),
            GraphCache::get(&mut self.cache, state.graph, state.end_node),
        ) {
            (Ok(()), Ok(cache)) => {
                let ctx = Ctx::new(&self.params, state, &cov_body);
                evaluate(&ctx, cache, e_ref, budget_m)
            }
            (Err(e), _) | (_, Err(e)) => (Err(e), super::empty_record(state)),
        };
        record.elapsed_s = t0.elapsed().as_secs_f64();
        if let Ok(Decision::Replace {
            loop_target: Some(t),
            ..
        }) = &decision
        {
            self.pending = Some(PendingTarget::new(state, *t));
            self.added_m += record.extra_m.max(0.0);
        }
        (decision, record)
    }
}

alc_strategy!(ResistanceAlc, ResistanceParams, "resistance");

impl ResistanceAlc {
    /// [`Strategy::decide`] on a state that passed the consistency checks.
    fn decide_checked(&mut self, state: &MissionState<'_>) -> Result<Decision> {
        let cov_body = predict::mat3(&state.covariance);
        let e_now = (cov_body[(0, 0)] + cov_body[(1, 1)]).max(0.0).sqrt();
        if e_now.is_finite() {
            self.err_sum += e_now;
            self.err_n += 1;
        }
        self.initial_plan_m
            .get_or_insert(state.traversed.length_m + state.remaining.length_m);
        if super::route_complete(state) {
            return Ok(Decision::Continue);
        }
        if let Some(p) = self.pending {
            if !p.reached(state) {
                return Ok(Decision::Continue);
            }
            self.pending = None;
        }
        if state.travelled_m - self.last_eval_m < self.params.check_every_m
            || !e_now.is_finite()
            || e_now < self.params.min_error_m
        {
            return Ok(Decision::Continue);
        }
        if super::visited_before(state)[state.next_node.index()] {
            // The plan is about to revisit a place: a closure is coming anyway.
            return Ok(Decision::Continue);
        }
        self.last_eval_m = state.travelled_m;
        let (decision, record) = self.evaluate_now(state);
        self.records.push(record);
        decision
    }
}

/// What every option's prediction shares.
struct Ctx<'s, 'a> {
    p: &'s ResistanceParams,
    state: &'s MissionState<'a>,
    visited: Vec<bool>,
    noise: OdometryNoise,
    yaw_now: f64,
    p_now: Vector2<f64>,
    cov_now: Matrix3<f64>,
    current_key: usize,
    r_world: Matrix3<f64>,
    p_detect: f64,
    to_next: f64,
}

impl<'s, 'a> Ctx<'s, 'a> {
    fn new(p: &'s ResistanceParams, state: &'s MissionState<'a>, cov_body: &Matrix3<f64>) -> Self {
        let yaw_now = state.estimate.yaw_rad;
        let p_now = Vector2::new(state.estimate.x_m, state.estimate.y_m);
        let lc = predict::mat3(&state.loop_closure_cov);
        let lc_pos = 0.5 * (lc[(0, 0)] + lc[(1, 1)]);
        let next = &state.graph.nodes[state.next_node.index()];
        Self {
            p,
            state,
            visited: super::visited_before(state),
            noise: OdometryNoise::from_array(state.odometry_var_per_m),
            yaw_now,
            p_now,
            cov_now: predict::body_to_world(cov_body, yaw_now),
            current_key: state.keyframes.saturating_sub(1),
            r_world: Matrix3::from_diagonal(&nalgebra::Vector3::new(lc_pos, lc_pos, lc[(2, 2)])),
            p_detect: predict::passage_closure_chance(state),
            to_next: (Vector2::new(next.x_m, next.y_m) - p_now).norm(),
        }
    }

    fn node_pos(&self, n: NodeIx) -> Vector2<f64> {
        let n = &self.state.graph.nodes[n.index()];
        Vector2::new(n.x_m, n.y_m)
    }

    /// Posterior (map frame) of a closure at visited place `v`, reached after `at_m` metres
    /// from now, taken as the first closure from now (the joint marginal of now and the place's
    /// keyframe, the current block grown over `at_m`).
    fn closure_at(&self, v: NodeIx, at_m: f64) -> Option<Matrix3<f64>> {
        let st = self.state;
        let k = st.keyframe_at_node[v.index()]?;
        if k >= self.current_key {
            return None;
        }
        let joint = predict::mat6(&st.slam.joint_marginal(self.current_key, k)?);
        let est_k = st.slam.estimate(k);
        let yaw_k = est_k
            .map(|e| e.yaw_rad)
            .or_else(|| super::arrival_heading(st.graph, st.traversed, v))?;
        let p_k = est_k.map_or(self.node_pos(v), |e| Vector2::new(e.x_m, e.y_m));
        let w = predict::joint_to_world(&joint, self.yaw_now, yaw_k);
        let s_cc = w.fixed_view::<3, 3>(0, 0).into_owned();
        let s_kk = w.fixed_view::<3, 3>(3, 3).into_owned();
        let s_ck = w.fixed_view::<3, 3>(0, 3).into_owned();
        let f = predict::swing(p_k - self.p_now);
        let s_arr = f * s_cc * f.transpose() + self.noise.accumulated(at_m);
        predict::fuse_loop_closure(&s_arr, &s_kk, &(f * s_ck), &self.r_world)
    }

    /// Expected integrated RMS position error over the horizon along `route` (which starts at
    /// `next_node`; the robot is `to_next` metres before it): every arrival at a place mapped
    /// before is an expected closure (module docs). Past the route's end the error keeps
    /// growing straight ahead until the horizon, so options of different length compare.
    fn route_cost(&self, route: &Route) -> f64 {
        let h = self.p.horizon_m;
        let g = self.state.graph;
        let mut cov = self.cov_now;
        let mut pos = self.p_now;
        let mut s = 0.0;
        let mut cost = 0.0;
        let legs = std::iter::once((self.state.next_node, self.to_next)).chain(
            route
                .steps
                .iter()
                .zip(&route.nodes[1..])
                .map(|(st, &n)| (n, g.edges[st.edge.index()].length_m)),
        );
        for (n, len) in legs {
            if s >= h {
                break;
            }
            let l = len.min(h - s);
            cost += predict::error_integral(&cov, l, &self.noise);
            let to = self.node_pos(n);
            cov = predict::propagate(&cov, to - pos, len, &self.noise);
            pos = to;
            s += len;
            if s < h && self.visited[n.index()] {
                if let Some(post) = self.closure_at(n, s) {
                    if post.trace() < cov.trace() {
                        cov = predict::expected_after_closure(&cov, &post, self.p_detect);
                    }
                }
            }
        }
        if s < h {
            cost += predict::error_integral(&cov, h - s, &self.noise);
        }
        cost
    }
}

fn evaluate(
    ctx: &Ctx<'_, '_>,
    cache: &GraphCache,
    e_ref: f64,
    budget_m: f64,
) -> (Result<Decision>, ReplanRecord) {
    let (p, state) = (ctx.p, ctx.state);
    let g = state.graph;
    let mut record = super::empty_record(state);
    let cost_keep = ctx.route_cost(state.remaining);

    // Detours: visited places reached first along their exploration-preferring path.
    let tree = match super::r2_tree(
        &cache.multi,
        state.explored,
        state.next_node,
        p.exploration_factor,
    ) {
        Ok(t) => t,
        Err(e) => return (Err(e), record),
    };
    let visited = &ctx.visited;
    let mut options: Vec<(f64, Route)> = (0..g.nodes.len())
        .filter(|&c| visited[c] && state.next_node != c)
        .filter_map(|c| {
            let r2 = tree.path_to(NodeIx(c))?;
            if r2.length_m > p.max_detour_m || ctx.to_next + r2.length_m >= p.horizon_m {
                return None;
            }
            if r2.nodes[1..r2.nodes.len() - 1]
                .iter()
                .any(|&n| visited[n.index()])
            {
                return None; // an earlier visited place on the way is its own candidate
            }
            Some(r2)
        })
        .collect::<Vec<_>>()
        .into_par_iter()
        .filter_map(|r2| {
            // Screening on R2 alone (then straight on to the horizon).
            let gain = cost_keep - ctx.route_cost(&r2);
            (gain > 0.0).then_some((gain, r2))
        })
        .collect();
    record.candidates = options.len();
    options.sort_by(|a, b| {
        b.0.total_cmp(&a.0)
            .then(a.1.nodes.last().cmp(&b.1.nodes.last()))
    });
    options.truncate(p.top_k.max(1));

    let lambda = p.beta * e_ref;
    let best = options
        .into_par_iter()
        .filter_map(|(_, r2)| {
            let target = *r2.nodes.last()?;
            let cand: Candidate = super::build_candidate(cache, state.explored, r2, target).ok()?;
            let extra = cand.length_m() - state.remaining.length_m;
            if extra > budget_m {
                return None;
            }
            let route = cand.route().ok()?;
            let net = cost_keep - ctx.route_cost(&route) - lambda * extra;
            Some((net, extra, target, route))
        })
        .max_by(|a, b| {
            a.0.total_cmp(&b.0)
                .then(b.2.cmp(&a.2))
                .then(b.1.total_cmp(&a.1))
        });
    match best {
        Some((net, extra, target, route)) if net > p.min_saving * cost_keep && net > 0.0 => {
            record.chosen = Some(target);
            record.score = net;
            record.extra_m = extra;
            (
                Ok(Decision::Replace {
                    route,
                    loop_target: Some(target),
                }),
                record,
            )
        }
        _ => (Ok(Decision::Continue), record),
    }
}
