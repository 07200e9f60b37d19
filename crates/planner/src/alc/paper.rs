//! `paper`: the active loop closure of Gao et al. (IROS 2024), Algorithms 1 and 2 with
//! Eq. 6–7, as faithfully as the text allows.
//!
//! At a keyframe, when
//! 1. the uncertainty of the current pose (D-opt of its marginal covariance,
//!    [`MissionState::uncertainty_dopt`]) exceeds the threshold, and
//! 2. the loop target of the previous re-plan (if any) has been reached,
//!
//! every node visited before is a candidate `c`. For each (in parallel):
//! R2 = exploration-preferring Dijkstra `next_node → c`; R3 = open Rural Postman `c → end` over
//! the edges R1 (traversed) and R2 leave unexplored; Algorithm 1 edge-optimisation counts
//! `C` over R1 + R2 + R3; Ω re-weighting (Eq. 6, finite reading, see `reliability::reweight`);
//! score (Eq. 7) `D-opt(Σ_k B_k B_kᵀ Ω_k) / (Dis(R1) + Dis(R2 ∪ R3))`, the Laplacian over the
//! road graph's nodes and edges (`B_k` the incidence vector of road edge `k`). The best
//! candidate's R2 + R3 replaces the plan.
//!
//! Readings where the paper is ambiguous (each documented at its use):
//! * **Candidates**: nodes visited *before* the current arrival; `next_node` itself is excluded
//!   (R2 would be empty: no detour, and if it was visited earlier the plan closes that loop
//!   anyway).
//! * **Laplacian**: road-graph nodes (fixed dimension, so candidates are comparable) and every
//!   road edge weighted by Ω (an edge no route drives has `C = 0` and drops out; none does when
//!   R3 covers everything).
//! * **`n` and `C` in Eq. 6**: `n` = traversals of the edge and `C` = its Algorithm 1 count,
//!   both over R1 + R2 + R3 (the reading `reliability::reweight` implements: Ω grows with the
//!   optimisations loops bring beyond the traversals); `w_true` = `ω0_weight / length`, the
//!   odometry information of the edge under per-metre isotropic noise.
//! * **Dis(R2 ∪ R3)** = length of R2 followed by R3 (a re-driven edge counts twice: it is
//!   driven twice).
//! * **Threshold**: a D-opt value; by default derived from the robot's own odometry noise as
//!   the uncertainty that dead reckoning reaches after [`Threshold::DeadReckoningM`] metres,
//!   so that one setting means the same on every noise model.
//! * **Guards the paper does not state** (to behave sensibly): candidates with R2 longer than
//!   [`PaperParams::max_detour_m`] are dropped; after an evaluation without a usable candidate
//!   the next one waits [`PaperParams::retry_after_m`] metres; nothing is done once the route is
//!   complete.
//! * **Trigger hysteresis** (the paper's intent made explicit). The paper re-plans when the
//!   uncertainty is high, drives to the loop target, and relies on the loop closure there to
//!   reset the uncertainty. Read literally ("above the threshold and the previous target was
//!   reached") it thrashes whenever the closure does *not* bring the uncertainty under the
//!   threshold — the old keyframe at the target was itself uncertain, the closure was missed,
//!   or hard terrain keeps the noise high: it fires again at the very keyframe the target is
//!   reached, detours again, and so on (session 1: 205 re-plans and +146 % length on a 17-node
//!   map). So after a re-plan the trigger is *disarmed* and re-arms only when the loop target
//!   has been reached **and** either
//!   - the uncertainty has fallen below [`PaperParams::rearm_ratio`] × threshold at some
//!     keyframe since the re-plan (a loop closure did reset it: the normal case), or
//!   - the robot has driven [`PaperParams::rearm_after_m`] metres since reaching the target
//!     (the revisit did not help enough; try again, but not at once).
//!
//!   Either way no more than one re-plan per `rearm_after_m` metres happens while the closures
//!   fail, and after a successful reset the strategy behaves exactly as the paper describes.
//!   A target whose revisit failed to reset the uncertainty is not a candidate again
//!   ([`PaperParams::avoid_failed_targets`]): on a map whose steady uncertainty stays above
//!   the threshold (hard terrain everywhere) the paper's score otherwise picks the same
//!   detour loop again and again (+754 m every ~770 m on the Vaduz crop, until the travel
//!   guard stops the mission).

use super::predict::{self, OdometryNoise};
use super::{Candidate, GraphCache, PendingTarget};
use crate::strategy::{Decision, MissionState, ReplanRecord, Strategy};
use crate::{Error, Result};
use arcroute::EdgeIx;
use arcroute::{NodeIx, Route};
use nalgebra::{Matrix3, Vector2};
use rayon::prelude::*;
use reliability::counts::CountsTracker;
use reliability::reweight::OmegaParams;
use reliability::LogDetWorkspace;
use roadgraph::RoadGraph;
use std::time::Instant;

/// When the `paper` strategy triggers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Threshold {
    /// Trigger when `uncertainty_dopt` exceeds this value (units of the covariance D-opt).
    Dopt(f64),
    /// Trigger when `uncertainty_dopt` exceeds the D-opt that pure dead reckoning reaches
    /// after this many metres of straight driving from a perfectly known pose, under the
    /// mission's odometry noise (see [`predict::OdometryNoise::accumulated`]).
    DeadReckoningM(f64),
}

impl Threshold {
    /// The threshold as a D-opt value for the given per-metre odometry variances.
    pub fn dopt(&self, odometry_var_per_m: [f64; 3]) -> f64 {
        match *self {
            Threshold::Dopt(v) => v,
            Threshold::DeadReckoningM(d) => {
                let noise = OdometryNoise::from_array(odometry_var_per_m);
                // Dead reckoning over d metres in 1 m increments, with the yaw swing.
                let mut cov = Matrix3::zeros();
                let steps = d.max(0.0).ceil() as usize;
                let step = if steps > 0 { d / steps as f64 } else { 0.0 };
                for _ in 0..steps {
                    cov = predict::propagate(&cov, Vector2::new(step, 0.0), step, &noise);
                }
                predict::dopt3(&cov)
            }
        }
    }
}

/// Parameters of [`PaperAlc`].
#[derive(Debug, Clone, PartialEq)]
pub struct PaperParams {
    /// Trigger threshold on the current pose's D-opt uncertainty.
    pub threshold: Threshold,
    /// Cost factor of explored edges in the R2 Dijkstra (the paper: 3).
    pub exploration_factor: f64,
    /// Ω re-weighting parameters (paper Eq. 6).
    pub omega: OmegaParams,
    /// Drop candidates whose R2 is longer than this, metres (a guard absent from the paper).
    pub max_detour_m: f64,
    /// After an evaluation that found no usable candidate, wait this far before the next.
    pub retry_after_m: f64,
    /// Hysteresis: after a re-plan the trigger re-arms (once the loop target was reached) as
    /// soon as the uncertainty has been below `rearm_ratio × threshold` (module docs). In
    /// `[0, 1]`; 1 = no hysteresis on the level, 0 = only `rearm_after_m` re-arms.
    pub rearm_ratio: f64,
    /// Hysteresis: ... or once the robot has driven this far past the reached loop target,
    /// metres (module docs). 0 = re-arm at the target (the literal reading, which thrashes).
    pub rearm_after_m: f64,
    /// A loop target whose revisit did not bring the uncertainty below the re-arm level is
    /// not a candidate again (without this, a map whose steady uncertainty stays above the
    /// threshold makes the paper pick the same detour loop every `rearm_after_m`).
    pub avoid_failed_targets: bool,
}

impl Default for PaperParams {
    /// The defaults. `rearm_ratio = 0.5`: a closure that "resets" the uncertainty brings it
    /// well below the trigger (D-opt grows about as distance^(5/3) under dead reckoning, so
    /// half the threshold is what about 65 % of the trigger distance accumulates); one that
    /// only nudges it under the threshold does not re-arm the trigger at once.
    /// `rearm_after_m = 400`: at most one retry per 400 m (a little over half the default
    /// threshold's 700 m of dead reckoning) while revisits fail to reset the uncertainty, i.e.
    /// a handful on the paper's 1–2 km routes instead of one per keyframe. On the 5 real-map
    /// crops of docs/results/table2.md × 5 seeds, 100, 200 and 400 m gave the same APE
    /// reduction within noise (6.3 ± 10.0, 1.8 ± 9.3, 0.8 ± 11.1 %) and 400 m the least
    /// extra length (+42, +42, +27 %).
    fn default() -> Self {
        Self {
            threshold: Threshold::DeadReckoningM(700.0),
            exploration_factor: 3.0,
            omega: OmegaParams::default(),
            max_detour_m: 500.0,
            retry_after_m: 20.0,
            rearm_ratio: 0.5,
            rearm_after_m: 400.0,
            avoid_failed_targets: true,
        }
    }
}

impl PaperParams {
    /// Check the parameters, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, value: f64, need: &'static str| {
            Err(Error::BadParameter {
                strategy: "paper",
                name,
                value,
                need,
            })
        };
        if !(self.exploration_factor.is_finite() && self.exploration_factor >= 1.0) {
            return bad(
                "exploration_factor",
                self.exploration_factor,
                "finite and >= 1",
            );
        }
        if self.max_detour_m.is_nan() || self.max_detour_m < 0.0 {
            return bad("max_detour_m", self.max_detour_m, ">= 0");
        }
        if !(self.retry_after_m.is_finite() && self.retry_after_m >= 0.0) {
            return bad("retry_after_m", self.retry_after_m, "finite and >= 0");
        }
        if !(0.0..=1.0).contains(&self.rearm_ratio) {
            return bad("rearm_ratio", self.rearm_ratio, "0..=1");
        }
        if self.rearm_after_m.is_nan() || self.rearm_after_m < 0.0 {
            return bad("rearm_after_m", self.rearm_after_m, ">= 0");
        }
        let (Threshold::Dopt(v) | Threshold::DeadReckoningM(v)) = self.threshold;
        if v.is_nan() || v < 0.0 {
            return bad("threshold", v, ">= 0");
        }
        Ok(self.omega.validate()?)
    }
}

/// Where the `paper` trigger stands (module docs, "trigger hysteresis").
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TriggerPhase {
    /// Re-plans when the uncertainty exceeds the threshold.
    Armed,
    /// A re-plan was made; driving to its loop target.
    Pending {
        /// The loop target.
        target: NodeIx,
        /// Whether the uncertainty has been below the re-arm level since the re-plan.
        reset_seen: bool,
    },
    /// The loop target was reached without the uncertainty falling below the re-arm level;
    /// re-arms at `until_m` travelled or when it does fall.
    Cooling {
        /// Travelled distance at which the trigger re-arms, metres.
        until_m: f64,
    },
}

/// A scored candidate of the `paper` strategy.
#[derive(Debug, Clone)]
pub struct ScoredCandidate {
    /// R2 and R3 of the candidate.
    pub candidate: Candidate,
    /// D-opt of the Ω-weighted road-graph Laplacian of R1 + R2 + R3.
    pub dopt: f64,
    /// Eq. 7: `dopt / (Dis(R1) + Dis(R2 ∪ R3))`, per metre.
    pub score: f64,
}

/// The paper's re-planner (module docs).
pub struct PaperAlc {
    params: PaperParams,
    cache: Option<GraphCache>,
    phase: TriggerPhase,
    pending: Option<PendingTarget>,
    failed: Vec<NodeIx>,
    retry_at_m: f64,
    records: Vec<ReplanRecord>,
}

impl PaperAlc {
    /// A new strategy with these parameters.
    pub fn new(params: PaperParams) -> Self {
        Self {
            params,
            cache: None,
            phase: TriggerPhase::Armed,
            pending: None,
            failed: Vec::new(),
            retry_at_m: f64::NEG_INFINITY,
            records: Vec::new(),
        }
    }

    /// The parameters in use.
    pub fn params(&self) -> &PaperParams {
        &self.params
    }

    /// Loop targets whose revisit did not reset the uncertainty (no longer candidates when
    /// [`PaperParams::avoid_failed_targets`] is set).
    pub fn failed_targets(&self) -> &[NodeIx] {
        &self.failed
    }

    /// Where the trigger stands now.
    pub fn phase(&self) -> TriggerPhase {
        self.phase
    }

    /// Advance the trigger's hysteresis with this keyframe; `true` when it is armed.
    fn update_phase(&mut self, state: &MissionState<'_>, threshold: f64) -> bool {
        let low = state.uncertainty_dopt < self.params.rearm_ratio * threshold; // false for NaN
        self.phase = match self.phase {
            TriggerPhase::Armed => TriggerPhase::Armed,
            TriggerPhase::Pending { target, reset_seen } => {
                let reset_seen = reset_seen || low;
                if !self.pending.is_some_and(|p| p.reached(state)) {
                    TriggerPhase::Pending { target, reset_seen }
                } else if reset_seen || self.params.rearm_after_m <= 0.0 {
                    TriggerPhase::Armed
                } else {
                    if self.params.avoid_failed_targets && !self.failed.contains(&target) {
                        self.failed.push(target);
                    }
                    TriggerPhase::Cooling {
                        until_m: state.travelled_m + self.params.rearm_after_m,
                    }
                }
            }
            TriggerPhase::Cooling { until_m } => {
                if low || state.travelled_m >= until_m {
                    TriggerPhase::Armed
                } else {
                    TriggerPhase::Cooling { until_m }
                }
            }
        };
        if self.phase == TriggerPhase::Armed {
            self.pending = None;
        }
        self.phase == TriggerPhase::Armed
    }

    /// Algorithm 2's inner loop: every candidate (visited node) with its R2, R3 and Eq. 7
    /// score, best first (ties: smaller node index first). Candidates whose R3 fails (e.g. an
    /// unreachable end) are left out.
    pub fn evaluate(&mut self, state: &MissionState<'_>) -> Result<Vec<ScoredCandidate>> {
        super::check_state(state)?;
        let cache = GraphCache::get(&mut self.cache, state.graph, state.end_node)?;
        evaluate_candidates(&self.params, cache, state, &self.failed)
    }
}

alc_strategy!(PaperAlc, PaperParams, "paper");

impl PaperAlc {
    /// [`Strategy::decide`] on a state that passed the consistency checks.
    fn decide_checked(&mut self, state: &MissionState<'_>) -> Result<Decision> {
        if super::route_complete(state) {
            return Ok(Decision::Continue);
        }
        let threshold = self.params.threshold.dopt(state.odometry_var_per_m);
        // Algorithm 2, condition 2 (the previous loop target was reached), with hysteresis.
        if !self.update_phase(state, threshold) {
            return Ok(Decision::Continue);
        }
        // Condition 1: uncertainty above the threshold.
        let above = state.uncertainty_dopt > threshold; // false for NaN
        if !above || state.travelled_m < self.retry_at_m {
            return Ok(Decision::Continue);
        }
        let t0 = Instant::now();
        let scored = self.evaluate(state);
        let mut record = super::empty_record(state);
        record.elapsed_s = t0.elapsed().as_secs_f64();
        let decision = match scored {
            Ok(list) => {
                record.candidates = list.len();
                match list
                    .into_iter()
                    .find_map(|b| b.candidate.route().ok().map(|r| (b, r)))
                {
                    Some((best, route)) => {
                        let target = best.candidate.target;
                        record.chosen = Some(target);
                        record.score = best.score;
                        record.extra_m = best.candidate.length_m() - state.remaining.length_m;
                        self.pending = Some(PendingTarget::new(state, target));
                        self.phase = TriggerPhase::Pending {
                            target,
                            reset_seen: false,
                        };
                        Ok(Decision::Replace {
                            route,
                            loop_target: Some(target),
                        })
                    }
                    None => Ok(Decision::Continue),
                }
            }
            // The mission keeps the plan and records the failure with its reason.
            Err(e) => Err(e),
        };
        if record.chosen.is_none() {
            self.retry_at_m = state.travelled_m + self.params.retry_after_m;
        }
        self.records.push(record);
        decision
    }
}

/// Score every candidate (module docs), best first.
pub(crate) fn evaluate_candidates(
    params: &PaperParams,
    cache: &GraphCache,
    state: &MissionState<'_>,
    exclude: &[NodeIx],
) -> Result<Vec<ScoredCandidate>> {
    params.validate()?;
    let visited = super::visited_before(state);
    let tree = super::r2_tree(
        &cache.multi,
        state.explored,
        state.next_node,
        params.exploration_factor,
    )?;
    let r1 = state.traversed;
    let ctx = PaperContext::new(state.graph, r1, &params.omega)?;
    let candidates: Vec<(NodeIx, Route)> = (0..visited.len())
        .map(NodeIx)
        .filter(|&c| visited[c.index()] && c != state.next_node && !exclude.contains(&c))
        .filter_map(|c| {
            let r2 = tree.path_to(c)?;
            (r2.length_m <= params.max_detour_m).then_some((c, r2))
        })
        .collect();
    let mut scored: Vec<ScoredCandidate> = candidates
        .into_par_iter()
        .map_init(Buffers::default, |buf, (c, r2)| {
            let cand = super::build_candidate(cache, state.explored, r2, c).ok()?;
            let dopt = ctx.dopt(state.graph, &params.omega, &cand, buf).ok()?;
            let score = dopt / (r1.length_m + cand.length_m());
            score.is_finite().then_some(ScoredCandidate {
                candidate: cand,
                dopt,
                score,
            })
        })
        .flatten()
        .collect();
    scored.sort_by(|a, b| {
        b.score
            .total_cmp(&a.score)
            .then(a.candidate.target.cmp(&b.candidate.target))
    });
    Ok(scored)
}

/// What every candidate shares: the Algorithm 1 tracker after R1 (cloned per candidate,
/// so R1 is counted once), the road graph's edge list and the true weights.
struct PaperContext<'a> {
    r1: &'a Route,
    tracker: CountsTracker,
    /// `w_true` of every road edge: the D-opt of its odometry information under per-metre
    /// isotropic noise, `omega0_weight_m / length_m` (the scale of ω0).
    true_weight: Vec<f64>,
}

impl<'a> PaperContext<'a> {
    fn new(graph: &RoadGraph, r1: &'a Route, omega: &OmegaParams) -> Result<Self> {
        let mut tracker = CountsTracker::new(graph.edges.len());
        tracker.reset(r1.nodes.first().copied());
        for (i, s) in r1.steps.iter().enumerate() {
            tracker.push(s.edge, r1.nodes[i + 1])?;
        }
        let true_weight = graph
            .edges
            .iter()
            .map(|e| omega.omega0_weight_m / e.length_m)
            .collect();
        Ok(Self {
            r1,
            tracker,
            true_weight,
        })
    }

    /// D-opt of the Ω-weighted road-graph Laplacian of R1 + R2 + R3.
    ///
    /// Reading of Eq. 6 (shared with `reliability::reweight`): `n` = traversals of the edge
    /// and `C` = its Algorithm 1 count, both over the whole route R1 + R2 + R3; "visited" =
    /// `n ≥ 1`. So Ω amplifies the edges that the candidate's loops optimise beyond their
    /// traversals.
    fn dopt(
        &self,
        graph: &RoadGraph,
        omega: &OmegaParams,
        cand: &Candidate,
        buf: &mut Buffers,
    ) -> Result<f64> {
        let mut t = self.tracker.clone();
        for r in [&cand.r2, &cand.r3] {
            for (i, s) in r.steps.iter().enumerate() {
                t.push(s.edge, r.nodes[i + 1])?;
            }
        }
        t.counts_into(&mut buf.counts);
        buf.edges.clear();
        for (k, e) in graph.edges.iter().enumerate() {
            let w = reliability::reweight::omega(
                self.true_weight[k],
                e.length_m,
                buf.counts.n(EdgeIx(k)),
                buf.counts.c(EdgeIx(k)),
                omega,
            );
            buf.edges.push((e.u.index(), e.v.index(), w));
        }
        let n = graph.nodes.len();
        let anchor = self.r1.nodes.first().copied().unwrap_or(NodeIx(0));
        let log_det = buf.ws.log_det_reduced(n, &buf.edges, anchor.index())?;
        Ok(reliability::dopt_from_log_det(log_det, n.saturating_sub(1)))
    }
}

/// Per-thread buffers of the candidate scoring.
#[derive(Default)]
struct Buffers {
    ws: LogDetWorkspace,
    counts: reliability::counts::Counts,
    edges: Vec<(usize, usize, f64)>,
}
