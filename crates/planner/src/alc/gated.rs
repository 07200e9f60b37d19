//! `gated`: a re-planner that knows when not to act. Every detour is gated on its predicted
//! benefit for the quantity Table 2 measures — the mission's **mean online position error** —
//! per extra metre; otherwise the plan is kept.
//!
//! Why another strategy: `paper` detours whenever the uncertainty crosses a threshold, and
//! `resistance` scores detours over a 300 m horizon. Both help on maps where the plain route
//! leaves long stretches without a revisit, and both hurt where the plain route already
//! closes loops early: a detour adds drift and length whose price only shows later in the
//! mission, after the horizon. `gated` predicts the whole rest of the mission instead.
//!
//! At a keyframe (at most every [`GatedParams::check_every_m`]):
//!
//! 1. **Keep the plan**: walk the remaining plan node by node from the current pose's
//!    covariance (map frame), growing it with the robot's odometry noise
//!    ([`predict::propagate`]) and integrating the expected RMS position error `e(s)` over
//!    every road ([`predict::error_integral`]). At every arrival at a place mapped before
//!    now, predict the loop closure with the old keyframe from the SLAM back end's joint
//!    marginal ([`crate::SlamView::joint_marginal`], the effective resistance of the new loop
//!    edge; [`predict::fuse_loop_closure`]); at every second arrival at a place first reached
//!    *on the walk*, predict the closure of that future loop (the two poses correlated
//!    through the odometry driven between them). Each closure is **expected**: with `p` the
//!    chance that a revisit closes a loop, the second moment becomes
//!    `p·posterior + (1 − p)·prior` ([`predict::expected_after_closure`]).
//! 2. **Mean online error of the mission**: `M = (E_past + ∫e ds) / (L_past + L_rest)`, with
//!    `E_past`, `L_past` what the robot's own covariance said so far.
//! 3. **Detours**: for every visited place reached first along its exploration-preferring path
//!    R2 (as `resistance`), screened on R2 plus a straight run to a common horizon, the
//!    [`GatedParams::top_k`] best get their R3 (Rural Postman over what is still unexplored, as
//!    the paper) and the same whole-mission walk.
//! 4. **The gate**: with `r = (M_keep − M_detour) / M_keep` the predicted relative saving of
//!    mean error and `x = extra / L_plan` the relative extra length, the net benefit is
//!    `r − ρ·x` ([`GatedParams::length_price`] = ρ: one percent of mean error is worth ρ
//!    percent of length). The best detour is taken only if its net benefit exceeds
//!    [`GatedParams::min_net_saving`] and the detours so far stay within
//!    [`GatedParams::length_budget`] of the initial plan.
//!
//! **The chance that a revisit closes a loop** ([`ClosureChance::Learned`], the default) is
//! learned from what the robot itself observed, not from the simulator's detector model
//! (issue: strategies see only what a robot has): every arrival at a place mapped before is
//! an attempt; it succeeded if the pose uncertainty (D-opt) fell — which only a loop closure
//! does — within [`ClosureChance::Learned::window_m`] of the arrival. The chance is the
//! posterior mean of a Beta prior (`prior_mean`, `prior_weight` pseudo-attempts) updated by
//! those counts. [`ClosureChance::DetectorModel`] uses the mission's detector parameters
//! instead (for comparison).
//!
//! **Ablation** ([`Trigger::Threshold`], strategy `gated-nogate`): the same candidates, the
//! same predictor and the same choice of detour, but no gate — it re-plans whenever the
//! paper's trigger fires (uncertainty above the dead-reckoning threshold, previous loop target
//! reached, then [`GatedParams::rearm_after_m`] of cooling), whatever the predicted benefit.
//! The difference between `gated` and `gated-nogate` is what knowing when not to act is worth.

use super::paper::Threshold;
use super::predict::{self, OdometryNoise};
use super::{Candidate, GraphCache, PendingTarget};
use crate::strategy::{Decision, MissionState, ReplanRecord, Strategy};
use arcroute::{NodeIx, Route};
use nalgebra::{Matrix3, Vector2};
use rayon::prelude::*;
use roadgraph::RoadGraph;
use std::sync::OnceLock;
use std::time::Instant;

/// When the strategy re-plans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trigger {
    /// Whenever the predicted net benefit of the best detour passes the gate (module docs).
    Gate,
    /// Ablation: whenever the paper's threshold trigger fires (with the loop target reached
    /// and [`GatedParams::rearm_after_m`] of cooling after it), taking the best predicted
    /// detour whatever its benefit.
    Threshold(Threshold),
}

/// Where the chance that a revisit closes a loop comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ClosureChance {
    /// Learned from the robot's own revisits (module docs).
    Learned {
        /// Prior mean of the chance.
        prior_mean: f64,
        /// Weight of the prior, in pseudo-attempts.
        prior_weight: f64,
        /// A fall of the uncertainty within this distance of the arrival counts as a closure
        /// of that revisit, metres.
        window_m: f64,
    },
    /// From the mission's loop-closure detector parameters
    /// ([`predict::passage_detection_probability`]); with the sensor front end, which gives
    /// no such parameters, from the robot's revisits ([`predict::passage_closure_chance`]).
    DetectorModel,
}

/// Parameters of [`GatedAlc`].
#[derive(Debug, Clone, PartialEq)]
pub struct GatedParams {
    /// Gate (the strategy) or threshold (the ablation).
    pub trigger: Trigger,
    /// Source of the closure chance.
    pub closure_chance: ClosureChance,
    /// Evaluate at most once per this many metres travelled.
    pub check_every_m: f64,
    /// Cost factor of explored edges in the R2 Dijkstra (the paper's 3).
    pub exploration_factor: f64,
    /// Ignore revisit places whose R2 is longer than this, metres.
    pub max_detour_m: f64,
    /// Screening horizon (R2, then straight on), metres.
    pub screen_horizon_m: f64,
    /// Build R3 and walk the whole mission for at most this many screened detours.
    pub top_k: usize,
    /// ρ: price of one percent of extra length in percent of mean error.
    pub length_price: f64,
    /// The gate: a detour must save more than this fraction of the predicted mean error, net
    /// of its length price.
    pub min_net_saving: f64,
    /// Stop detouring once the detours have added this fraction of the initial plan length.
    pub length_budget: f64,
    /// Refuse a detour that makes the rest of the mission longer than this, metres.
    pub max_extra_m: f64,
    /// Do not evaluate while the expected position error is below this, metres.
    pub min_error_m: f64,
    /// Threshold trigger only: after reaching a loop target, wait this far before the next.
    pub rearm_after_m: f64,
}

impl Default for GatedParams {
    /// The defaults: ρ = 1 (a percent of mean error for a percent of length, the trade that
    /// Table 2's two columns show), a net saving of at least 3 % (below the seed-to-seed noise
    /// of a prediction, a detour is a gamble), at most 15 % of added length (less than
    /// `paper` adds on average on the project's map sets), learned closure chance with a
    /// prior of one half worth two revisits.
    fn default() -> Self {
        Self {
            trigger: Trigger::Gate,
            closure_chance: ClosureChance::Learned {
                prior_mean: 0.5,
                prior_weight: 2.0,
                window_m: 20.0,
            },
            check_every_m: 10.0,
            exploration_factor: 3.0,
            max_detour_m: 400.0,
            screen_horizon_m: 300.0,
            top_k: 6,
            length_price: 1.0,
            min_net_saving: 0.03,
            length_budget: 0.15,
            max_extra_m: 400.0,
            min_error_m: 0.05,
            rearm_after_m: 400.0,
        }
    }
}

impl GatedParams {
    /// The ablation `gated-nogate`: the paper's default trigger instead of the gate.
    pub fn no_gate() -> Self {
        Self {
            trigger: Trigger::Threshold(super::paper::PaperParams::default().threshold),
            ..Self::default()
        }
    }

    /// The variant `gated-model`: the closure chance from the detector model's parameters.
    pub fn detector_model() -> Self {
        Self {
            closure_chance: ClosureChance::DetectorModel,
            ..Self::default()
        }
    }
}

/// What the robot observed of its own loop closures (module docs).
#[derive(Debug, Clone, Default)]
struct ClosureHistory {
    /// Arrivals at places mapped before, travelled distance of each, not yet resolved.
    open: Vec<f64>,
    /// Travelled distances at which the uncertainty fell.
    falls: Vec<f64>,
    attempts: usize,
    successes: usize,
    last_dopt: Option<f64>,
    /// Arrivals of `traversed` already looked at, and the length up to the last of them.
    seen_nodes: usize,
    seen_len_m: f64,
}

impl ClosureHistory {
    fn observe(&mut self, state: &MissionState<'_>, window_m: f64) {
        let d = state.uncertainty_dopt;
        if let Some(last) = self.last_dopt {
            if d.is_finite() && d < last * (1.0 - 1e-3) {
                self.falls.push(state.travelled_m);
            }
        }
        if d.is_finite() {
            self.last_dopt = Some(d);
        }
        let t = state.traversed;
        if self.seen_nodes == 0 && !t.nodes.is_empty() {
            self.seen_nodes = 1;
        }
        // A re-plan replaces the rest, never the driven part: `traversed` only grows.
        while self.seen_nodes < t.nodes.len() {
            let i = self.seen_nodes;
            if let Some(step) = t.steps.get(i - 1) {
                self.seen_len_m += state
                    .graph
                    .edges
                    .get(step.edge.index())
                    .map_or(0.0, |e| e.length_m);
            }
            if t.nodes[..i].contains(&t.nodes[i]) {
                self.open.push(self.seen_len_m);
            }
            self.seen_nodes += 1;
        }
        let now = state.travelled_m;
        let falls = &self.falls;
        let mut resolved = Vec::new();
        self.open.retain(|&a| {
            let hit = falls.iter().any(|&f| (f - a).abs() <= window_m);
            if hit || now > a + window_m {
                resolved.push(hit);
                false
            } else {
                true
            }
        });
        self.attempts += resolved.len();
        self.successes += resolved.iter().filter(|&&h| h).count();
        let oldest = self.open.iter().copied().fold(now, f64::min) - window_m;
        self.falls.retain(|&f| f >= oldest);
    }

    fn chance(&self, prior_mean: f64, prior_weight: f64) -> f64 {
        let w = prior_weight.max(0.0);
        ((prior_mean.clamp(0.0, 1.0) * w + self.successes as f64) / (w + self.attempts as f64))
            .clamp(0.0, 1.0)
    }
}

/// The gated re-planner (module docs).
pub struct GatedAlc {
    name: &'static str,
    params: GatedParams,
    cache: Option<GraphCache>,
    pending: Option<PendingTarget>,
    cooling_until_m: f64,
    last_eval_m: f64,
    past_error_m2: f64,
    last_travelled_m: Option<f64>,
    initial_plan_m: Option<f64>,
    added_m: f64,
    history: ClosureHistory,
    records: Vec<ReplanRecord>,
}

impl GatedAlc {
    /// A new strategy with these parameters.
    pub fn new(params: GatedParams) -> Self {
        Self::named("gated", params)
    }

    /// A new strategy reporting `name` (the registered variants, [`by_name`]).
    pub fn named(name: &'static str, params: GatedParams) -> Self {
        Self {
            name,
            params,
            cache: None,
            pending: None,
            cooling_until_m: f64::NEG_INFINITY,
            last_eval_m: f64::NEG_INFINITY,
            past_error_m2: 0.0,
            last_travelled_m: None,
            initial_plan_m: None,
            added_m: 0.0,
            history: ClosureHistory::default(),
            records: Vec::new(),
        }
    }

    /// The parameters in use.
    pub fn params(&self) -> &GatedParams {
        &self.params
    }

    /// The chance that a revisit closes a loop, as the strategy currently estimates it.
    pub fn closure_chance(&self, state: &MissionState<'_>) -> f64 {
        match self.params.closure_chance {
            ClosureChance::Learned {
                prior_mean,
                prior_weight,
                ..
            } => self.history.chance(prior_mean, prior_weight),
            // Without a detector model (the sensor front end) this is the learned chance of
            // the robot's own revisits.
            ClosureChance::DetectorModel => predict::passage_closure_chance(state),
        }
    }

    /// Bookkeeping of every keyframe: error integral so far, closure history.
    fn observe(&mut self, state: &MissionState<'_>, e_now: f64) {
        if let Some(last) = self.last_travelled_m {
            let ds = (state.travelled_m - last).max(0.0);
            if e_now.is_finite() {
                self.past_error_m2 += e_now * ds;
            }
        }
        self.last_travelled_m = Some(state.travelled_m);
        if let ClosureChance::Learned { window_m, .. } = self.params.closure_chance {
            self.history.observe(state, window_m);
        }
        self.initial_plan_m
            .get_or_insert(state.traversed.length_m + state.remaining.length_m);
    }

    /// [`Strategy::decide`] on a state that passed the consistency checks.
    fn decide_checked(&mut self, state: &MissionState<'_>) -> Decision {
        let cov_body = predict::mat3(&state.covariance);
        let e_now = (cov_body[(0, 0)] + cov_body[(1, 1)]).max(0.0).sqrt();
        self.observe(state, e_now);
        if super::route_complete(state) {
            return Decision::Continue;
        }
        if let Some(p) = self.pending {
            if !p.reached(state) {
                return Decision::Continue;
            }
            self.pending = None;
            self.cooling_until_m = state.travelled_m + self.params.rearm_after_m;
        }
        if state.travelled_m - self.last_eval_m < self.params.check_every_m
            || !e_now.is_finite()
            || e_now < self.params.min_error_m
        {
            return Decision::Continue;
        }
        match self.params.trigger {
            Trigger::Gate => {
                if super::visited_before(state)[state.next_node.index()] {
                    // The plan is about to revisit a place: a closure is coming anyway.
                    return Decision::Continue;
                }
            }
            Trigger::Threshold(th) => {
                let above = state.uncertainty_dopt > th.dopt(state.odometry_var_per_m);
                if !above || state.travelled_m < self.cooling_until_m {
                    return Decision::Continue;
                }
            }
        }
        self.last_eval_m = state.travelled_m;
        let (decision, record) = self.evaluate_now(state);
        self.records.push(record);
        decision
    }

    /// Evaluate the options now, whatever the trigger conditions (for benchmarks and tests):
    /// the decision and its record (not stored). A replacement sets the pending loop target.
    pub fn evaluate_now(&mut self, state: &MissionState<'_>) -> (Decision, ReplanRecord) {
        let t0 = Instant::now();
        let plan_m = *self
            .initial_plan_m
            .get_or_insert(state.traversed.length_m + state.remaining.length_m);
        let budget_m = (self.params.length_budget * plan_m - self.added_m)
            .min(self.params.max_extra_m)
            .max(0.0);
        let p_close = self.closure_chance(state);
        let past = (self.past_error_m2, state.travelled_m);
        let (decision, mut record) = match (
            super::check_state(state),
            GraphCache::get(&mut self.cache, state.graph, state.end_node),
        ) {
            (Ok(()), Ok(cache)) => {
                let walker = Walker::new(state, p_close, past);
                choose(&self.params, &walker, cache, plan_m, budget_m)
            }
            (Err(e), _) | (_, Err(e)) => {
                tracing::warn!("gated: {e}; keeping the plan");
                (Decision::Continue, super::empty_record(state))
            }
        };
        record.elapsed_s = t0.elapsed().as_secs_f64();
        if let Decision::Replace {
            loop_target: Some(t),
            ..
        } = &decision
        {
            self.pending = Some(PendingTarget::new(state, *t));
            self.added_m += record.extra_m.max(0.0);
        }
        (decision, record)
    }
}

impl Default for GatedAlc {
    fn default() -> Self {
        Self::new(GatedParams::default())
    }
}

impl Strategy for GatedAlc {
    fn name(&self) -> &str {
        self.name
    }

    fn replans(&self) -> &[ReplanRecord] {
        &self.records
    }

    fn decide(&mut self, state: &MissionState<'_>) -> crate::Result<Decision> {
        super::check_state(state)?;
        Ok(self.decide_checked(state))
    }

    fn prepare(&mut self, graph: &RoadGraph, end_node: NodeIx) -> crate::Result<()> {
        GraphCache::get(&mut self.cache, graph, end_node)?.prepare();
        Ok(())
    }
}

/// The blocks of the joint marginal of the current pose and the old keyframe at a place,
/// rotated to the map frame.
#[derive(Debug, Clone, Copy)]
struct OldPlace {
    s_cc: Matrix3<f64>,
    s_kk: Matrix3<f64>,
    s_ck: Matrix3<f64>,
    p_k: Vector2<f64>,
}

/// The whole-mission predictor (module docs, steps 1–2).
struct Walker<'s, 'a> {
    state: &'s MissionState<'a>,
    visited: Vec<bool>,
    noise: OdometryNoise,
    yaw_now: f64,
    p_now: Vector2<f64>,
    cov_now: Matrix3<f64>,
    current_key: usize,
    r_world: Matrix3<f64>,
    p_close: f64,
    to_next: f64,
    past_error_m2: f64,
    past_len_m: f64,
    old: Vec<OnceLock<Option<OldPlace>>>,
}

/// A place first reached on a walk: covariance (map frame), position and walked distance then.
type FirstVisit = (Matrix3<f64>, Vector2<f64>, f64);

/// Predicted integral of the expected position error (m·m) and length (m) of a walk.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Walk {
    error_m2: f64,
    length_m: f64,
}

impl<'s, 'a> Walker<'s, 'a> {
    fn new(state: &'s MissionState<'a>, p_close: f64, past: (f64, f64)) -> Self {
        let cov_body = predict::mat3(&state.covariance);
        let yaw_now = state.estimate.yaw_rad;
        let p_now = Vector2::new(state.estimate.x_m, state.estimate.y_m);
        let lc = predict::mat3(&state.loop_closure_cov);
        let lc_pos = 0.5 * (lc[(0, 0)] + lc[(1, 1)]);
        let next = &state.graph.nodes[state.next_node.index()];
        Self {
            state,
            visited: super::visited_before(state),
            noise: OdometryNoise::from_array(state.odometry_var_per_m),
            yaw_now,
            p_now,
            cov_now: predict::body_to_world(&cov_body, yaw_now),
            current_key: state.keyframes.saturating_sub(1),
            r_world: Matrix3::from_diagonal(&nalgebra::Vector3::new(lc_pos, lc_pos, lc[(2, 2)])),
            p_close,
            to_next: (Vector2::new(next.x_m, next.y_m) - p_now).norm(),
            past_error_m2: past.0,
            past_len_m: past.1,
            old: (0..state.graph.nodes.len())
                .map(|_| OnceLock::new())
                .collect(),
        }
    }

    fn node_pos(&self, n: NodeIx) -> Vector2<f64> {
        let n = &self.state.graph.nodes[n.index()];
        Vector2::new(n.x_m, n.y_m)
    }

    /// The joint marginal blocks of the current pose and the keyframe at visited place `v`
    /// (one back-end query per place and evaluation).
    fn old_place(&self, v: NodeIx) -> Option<OldPlace> {
        *self.old[v.index()].get_or_init(|| {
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
            Some(OldPlace {
                s_cc: w.fixed_view::<3, 3>(0, 0).into_owned(),
                s_kk: w.fixed_view::<3, 3>(3, 3).into_owned(),
                s_ck: w.fixed_view::<3, 3>(0, 3).into_owned(),
                p_k,
            })
        })
    }

    /// Posterior of a closure at visited place `v`, `at_m` metres from now, as the first
    /// closure from now.
    fn closure_with_old(&self, v: NodeIx, at_m: f64) -> Option<Matrix3<f64>> {
        let o = self.old_place(v)?;
        let f = predict::swing(o.p_k - self.p_now);
        let s_arr = f * o.s_cc * f.transpose() + self.noise.accumulated(at_m);
        predict::fuse_loop_closure(&s_arr, &o.s_kk, &(f * o.s_ck), &self.r_world)
    }

    /// Posterior of closing a loop of `loop_m` metres driven on the walk, back to a pose of
    /// covariance `cov_k` at `p_k`, arriving at `p_a`: the two poses are correlated through
    /// the odometry between them (`x_a = F x_k + noise`).
    fn closure_on_walk(
        &self,
        cov_k: &Matrix3<f64>,
        p_k: Vector2<f64>,
        p_a: Vector2<f64>,
        loop_m: f64,
    ) -> Option<Matrix3<f64>> {
        let f = predict::swing(p_a - p_k);
        let s_aa = f * cov_k * f.transpose() + self.noise.accumulated(loop_m);
        predict::fuse_loop_closure(&s_aa, cov_k, &(f * cov_k), &self.r_world)
    }

    /// Walk `route` (starting at `next_node`; the robot is `to_next` metres before it) up to
    /// `horizon_m` (`None`: to its end), with expected closures (module docs). With a horizon,
    /// a walk that ends early continues straight on to it, so walks compare.
    fn walk(&self, route: &Route, horizon_m: Option<f64>) -> Walk {
        let g = self.state.graph;
        let h = horizon_m.unwrap_or(f64::INFINITY);
        let mut cov = self.cov_now;
        let mut pos = self.p_now;
        let mut s = 0.0;
        let mut err = 0.0;
        // Places first reached on this walk: covariance, position and distance then.
        let mut first: Vec<Option<FirstVisit>> = vec![None; g.nodes.len()];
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
            err += predict::error_integral(&cov, len.min(h - s), &self.noise);
            let to = self.node_pos(n);
            cov = predict::propagate(&cov, to - pos, len, &self.noise);
            pos = to;
            s += len;
            let post = if self.visited[n.index()] {
                self.closure_with_old(n, s)
            } else if let Some((cov_k, p_k, s_k)) = &first[n.index()] {
                self.closure_on_walk(cov_k, *p_k, to, s - s_k)
            } else {
                None
            };
            if let Some(post) = post {
                if post.trace() < cov.trace() {
                    cov = predict::expected_after_closure(&cov, &post, self.p_close);
                }
            }
            if !self.visited[n.index()] {
                first[n.index()] = Some((cov, to, s));
            }
        }
        if h.is_finite() && s < h {
            err += predict::error_integral(&cov, h - s, &self.noise);
            s = h;
        }
        Walk {
            error_m2: err,
            length_m: s.min(h),
        }
    }

    /// Predicted mean online error of the whole mission if the rest is `walk`, metres.
    fn mission_mean_m(&self, walk: &Walk) -> f64 {
        (self.past_error_m2 + walk.error_m2) / (self.past_len_m + walk.length_m).max(1e-9)
    }
}

/// Steps 3–4 of the module docs: screen, walk, gate.
fn choose(
    p: &GatedParams,
    walker: &Walker<'_, '_>,
    cache: &GraphCache,
    plan_m: f64,
    budget_m: f64,
) -> (Decision, ReplanRecord) {
    let state = walker.state;
    let mut record = super::empty_record(state);
    let keep = walker.walk(state.remaining, None);
    let m_keep = walker.mission_mean_m(&keep);
    let tree = match super::r2_tree(
        &cache.multi,
        state.explored,
        state.next_node,
        p.exploration_factor,
    ) {
        Ok(t) => t,
        Err(e) => {
            tracing::warn!("gated: {e}; keeping the plan");
            return (Decision::Continue, record);
        }
    };
    let visited = &walker.visited;
    let r2s: Vec<Route> = (0..state.graph.nodes.len())
        .filter(|&c| visited[c] && state.next_node != c)
        .filter_map(|c| {
            let r2 = tree.path_to(NodeIx(c))?;
            if r2.length_m > p.max_detour_m {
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
        .collect();
    record.candidates = r2s.len();
    let mut screened: Vec<(f64, Route)> = r2s
        .into_par_iter()
        .map(|r2| (walker.walk(&r2, Some(p.screen_horizon_m)).error_m2, r2))
        .collect();
    screened.sort_by(|a, b| {
        a.0.total_cmp(&b.0)
            .then(a.1.nodes.last().cmp(&b.1.nodes.last()))
    });
    screened.truncate(p.top_k.max(1));
    let best = screened
        .into_par_iter()
        .filter_map(|(_, r2)| {
            let target = *r2.nodes.last()?;
            let cand: Candidate = super::build_candidate(cache, state.explored, r2, target).ok()?;
            let extra = cand.length_m() - state.remaining.length_m;
            if extra > budget_m {
                return None;
            }
            let route = cand.route().ok()?;
            let m = walker.mission_mean_m(&walker.walk(&route, None));
            let saving = (m_keep - m) / m_keep.max(1e-12);
            let net = saving - p.length_price * extra / plan_m.max(1.0);
            net.is_finite().then_some((net, extra, target, route))
        })
        .max_by(|a, b| {
            a.0.total_cmp(&b.0)
                .then(b.2.cmp(&a.2))
                .then(b.1.total_cmp(&a.1))
        });
    let pass = |net: f64| match p.trigger {
        Trigger::Gate => net > p.min_net_saving,
        Trigger::Threshold(_) => true,
    };
    match best {
        Some((net, extra, target, route)) if pass(net) => {
            record.chosen = Some(target);
            record.score = net;
            record.extra_m = extra;
            (
                Decision::Replace {
                    route,
                    loop_target: Some(target),
                },
                record,
            )
        }
        Some((net, ..)) => {
            record.score = net;
            (Decision::Continue, record)
        }
        None => (Decision::Continue, record),
    }
}

/// A `gated` strategy by its registered name: `gated`, `gated-nogate` (the ablation without
/// the gate) or `gated-model` (closure chance from the detector model); `None` otherwise.
pub fn by_name(name: &str) -> Option<GatedAlc> {
    let (name, p) = match name {
        "gated" => ("gated", GatedParams::default()),
        "gated-nogate" => ("gated-nogate", GatedParams::no_gate()),
        "gated-model" => ("gated-model", GatedParams::detector_model()),
        _ => return None,
    };
    Some(GatedAlc::named(name, p))
}
