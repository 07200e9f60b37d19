//! Active loop closure re-planners (paper Algorithms 1 and 2, and our own).
//!
//! Both strategies share the candidate routes of the paper's Algorithm 2: for a revisit place
//! `c` (a node driven before), the new rest of the plan is
//!
//! * **R2** — from `next_node` to `c` by the exploration-preferring Dijkstra (explored edges
//!   cost `factor` × their length, `factor = 3` as in the paper), then
//! * **R3** — the open Rural Postman route from `c` to the mission's end over every edge that
//!   R1 (the traversed route) and R2 leave unexplored.
//!
//! They differ in *when* they re-plan and *which* `c` they pick:
//!
//! * [`paper::PaperAlc`] (`paper`): triggers when the pose uncertainty (D-opt of the current
//!   covariance) exceeds a fixed threshold and the previous loop target was reached; scores
//!   every visited node by D-opt of the Ω-re-weighted Laplacian of R1 + R2 + R3 per metre of
//!   the whole mission (paper Eq. 7). It only looks at the road graph.
//! * [`resistance::ResistanceAlc`] (`resistance`, ours): looks at the actual SLAM graph. For
//!   each revisit place it predicts, from the joint marginal of the current pose and the old
//!   keyframe at that place, how much the loop closure would shrink the current pose's
//!   covariance (the effective resistance of the new loop edge), integrates the expected
//!   position error over a horizon, and compares it with simply following the plan (which may
//!   close a loop by itself soon). It re-plans only when the predicted error saved outweighs
//!   the extra distance. See `docs/planner.md`.
//! * [`gated::GatedAlc`] (`gated`, ours): predicts the mission's mean online error over the
//!   whole rest of the mission for the plan and for each detour, with a loop-closure chance
//!   learned from the robot's own revisits, and detours only when the predicted saving per
//!   extra metre passes a gate; `gated-nogate` is its ablation without the gate.

/// `Default` (from the parameters' defaults) and the [`crate::Strategy`] impl shared by the
/// re-planners: the name, the records, and a `decide` that refuses an inconsistent state
/// (an error: the mission records it as a failed re-plan) and otherwise calls the strategy's
/// own `decide_checked`.
macro_rules! alc_strategy {
    ($ty:ty, $params:ty, $name:literal) => {
        impl Default for $ty {
            fn default() -> Self {
                Self::new(<$params>::default())
            }
        }

        impl Strategy for $ty {
            fn name(&self) -> &str {
                $name
            }

            fn replans(&self) -> &[ReplanRecord] {
                &self.records
            }

            fn decide(&mut self, state: &MissionState<'_>) -> crate::Result<Decision> {
                super::check_state(state)?;
                self.decide_checked(state)
            }

            fn prepare(
                &mut self,
                graph: &roadgraph::RoadGraph,
                end_node: arcroute::NodeIx,
            ) -> crate::Result<()> {
                super::GraphCache::get(&mut self.cache, graph, end_node)?.prepare();
                Ok(())
            }
        }
    };
}

pub mod gated;
pub mod paper;
pub mod predict;
pub mod resistance;

use crate::strategy::{MissionState, ReplanRecord};
use crate::{Error, Result};
use arcroute::dijkstra::{ExplorationCost, ShortestPathTree};
use arcroute::EdgeIx;
use arcroute::{MultiGraph, NodeIx, Route};
use rayon::prelude::*;
use roadgraph::RoadGraph;
use std::sync::OnceLock;

/// Largest road graph (nodes) on which R3 is also compared with the open Chinese Postman
/// fallback of `arcroute::rpp` (never worse, but a whole-graph matching per candidate).
pub const RPP_FALLBACK_MAX_NODES: usize = 400;

/// A candidate new rest of the plan through a revisit place.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The revisit place (loop target).
    pub target: NodeIx,
    /// R2: `next_node` → `target`, exploration-preferring.
    pub r2: Route,
    /// R3: `target` → end, covering every edge still unexplored after R1 and R2.
    pub r3: Route,
}

impl Candidate {
    /// R2 followed by R3: the replacement for the rest of the plan.
    pub fn route(&self) -> Result<Route> {
        concat(&self.r2, &self.r3)
    }
    /// Length of R2 ∪ R3, metres.
    pub fn length_m(&self) -> f64 {
        self.r2.length_m + self.r3.length_m
    }
}

/// What a strategy keeps per road graph across keyframes: the CSR adjacency, its connected
/// components, and the Chinese-Postman fallbacks of R3 (below), rebuilt when the graph or
/// the mission's end node changes.
pub(crate) struct GraphCache {
    key: (usize, usize, usize),
    pub(crate) multi: MultiGraph,
    /// Component id of every node.
    component_of: Vec<u32>,
    /// The end node the fallbacks lead to.
    end: NodeIx,
    /// Per start node `c`: the open Chinese Postman route `c → end` over every edge of `c`'s
    /// component and its length (the fallback `arcroute::rpp` compares R3's heuristic with),
    /// or why it failed; solved at most once per mission.
    fallback: Vec<OnceLock<std::result::Result<(Route, f64), String>>>,
}

impl GraphCache {
    /// The cache of `graph` for missions ending at `end`, rebuilt when either changes.
    pub(crate) fn get<'a>(
        slot: &'a mut Option<GraphCache>,
        graph: &RoadGraph,
        end: NodeIx,
    ) -> Result<&'a GraphCache> {
        let key = (
            graph as *const RoadGraph as usize,
            graph.nodes.len(),
            graph.edges.len(),
        );
        let cache = match slot.take() {
            Some(c) if c.key == key && c.end == end => c,
            Some(c) if c.key == key => GraphCache {
                end,
                fallback: (0..graph.nodes.len()).map(|_| OnceLock::new()).collect(),
                ..c
            },
            _ => {
                let multi = MultiGraph::from_graph(graph)?;
                GraphCache {
                    key,
                    component_of: multi.components().of,
                    end,
                    fallback: (0..graph.nodes.len()).map(|_| OnceLock::new()).collect(),
                    multi,
                }
            }
        };
        Ok(slot.insert(cache))
    }

    /// Solve the fallback of every start node now (in parallel), so that no re-plan has to.
    pub(crate) fn prepare(&self) {
        (0..self.fallback.len()).into_par_iter().for_each(|c| {
            let _ = self.fallback_from(NodeIx(c));
        });
    }

    /// The fallback from `start` to the end node (solved on first use).
    fn fallback_from(&self, start: NodeIx) -> Result<&(Route, f64)> {
        let slot = self.fallback.get(start.index()).ok_or(Error::StateNode {
            what: "target",
            node: start,
            nodes: self.fallback.len(),
        })?;
        slot.get_or_init(|| {
            let cs = self.component_of[start.index()];
            let all: Vec<bool> = (0..self.multi.edge_count())
                .map(|e| self.component_of[self.multi.ends(EdgeIx(e)).0.index()] == cs)
                .collect();
            let opts = arcroute::rpp::RppOptions {
                compare_fallback: false,
                ..Default::default()
            };
            arcroute::rpp::rural_postman_with(
                &self.multi,
                &arcroute::dijkstra::LengthCost,
                &all,
                start,
                self.end,
                &opts,
            )
            .map(|sol| (sol.route, sol.cost))
            .map_err(|e| e.to_string())
        })
        .as_ref()
        .map_err(|e| Error::Arcroute(arcroute::Error::Internal(e.clone())))
    }
}

/// Basic consistency checks of a mission state; an inconsistent state is an error (the
/// strategies then keep the plan rather than panic).
pub(crate) fn check_state(state: &MissionState<'_>) -> Result<()> {
    let g = state.graph;
    let n = g.nodes.len();
    if state.explored.len() != g.edges.len() {
        return Err(Error::StateLength {
            field: "explored",
            len: state.explored.len(),
            expected: g.edges.len(),
            per: "edges",
        });
    }
    if state.keyframe_at_node.len() != n {
        return Err(Error::StateLength {
            field: "keyframe_at_node",
            len: state.keyframe_at_node.len(),
            expected: n,
            per: "nodes",
        });
    }
    for (what, node) in [("next", state.next_node), ("end", state.end_node)] {
        if node >= NodeIx(n) {
            return Err(Error::StateNode {
                what,
                node,
                nodes: n,
            });
        }
    }
    if state.traversed.nodes.last() != Some(&state.next_node) {
        return Err(Error::StateTraversedEnd {
            last: state.traversed.nodes.last().copied(),
            next_node: state.next_node,
        });
    }
    for (route, r) in [
        ("traversed", state.traversed),
        ("remaining", state.remaining),
    ] {
        if let Some((step, s)) = r
            .steps
            .iter()
            .enumerate()
            .find(|(_, s)| s.edge >= EdgeIx(g.edges.len()))
        {
            return Err(Error::StateEdge {
                route,
                step,
                edge: s.edge,
                edges: g.edges.len(),
            });
        }
    }
    Ok(())
}

/// Per node: visited before the robot's arrival at `next_node` (the traversed route without
/// its last node). The current arrival is not a revisit place: going "back" to it is no
/// detour, and if it was visited earlier, the plan closes a loop there anyway.
pub(crate) fn visited_before(state: &MissionState<'_>) -> Vec<bool> {
    let mut v = vec![false; state.graph.nodes.len()];
    let nodes = &state.traversed.nodes;
    for &n in &nodes[..nodes.len().saturating_sub(1)] {
        v[n.index()] = true;
    }
    v
}

/// Every edge is explored (nothing left to map).
pub(crate) fn all_explored(explored: &[bool]) -> bool {
    explored.iter().all(|&e| e)
}

/// The route is complete: nothing left to drive and nothing left to map. No strategy
/// re-plans then.
pub(crate) fn route_complete(state: &MissionState<'_>) -> bool {
    state.remaining.steps.is_empty() && all_explored(state.explored)
}

/// The loop target of the last re-plan, waiting to be reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PendingTarget {
    /// The revisit place.
    pub(crate) node: NodeIx,
    /// Index into `traversed.nodes` of the arrival at which the re-plan was made: only
    /// arrivals after it count.
    from: usize,
}

impl PendingTarget {
    /// The target `node` of a re-plan made in `state`.
    pub(crate) fn new(state: &MissionState<'_>, node: NodeIx) -> Self {
        Self {
            node,
            from: state.traversed.nodes.len().saturating_sub(1),
        }
    }

    /// Whether the robot has arrived at the target since the re-plan.
    pub(crate) fn reached(&self, state: &MissionState<'_>) -> bool {
        state
            .traversed
            .nodes
            .get(self.from + 1..)
            .unwrap_or(&[])
            .contains(&self.node)
    }
}

/// A re-planning record of `state` with nothing chosen yet (filled in by the strategy).
pub(crate) fn empty_record(state: &MissionState<'_>) -> ReplanRecord {
    ReplanRecord {
        keyframe: state.keyframes.saturating_sub(1),
        travelled_m: state.travelled_m,
        uncertainty_dopt: state.uncertainty_dopt,
        candidates: 0,
        chosen: None,
        score: 0.0,
        extra_m: 0.0,
        elapsed_s: 0.0,
    }
}

/// `explored` plus every edge of `route`.
pub(crate) fn explored_with(explored: &[bool], route: &Route) -> Vec<bool> {
    let mut e = explored.to_vec();
    for s in &route.steps {
        e[s.edge.index()] = true;
    }
    e
}

/// `a` followed by `b`; `b` must start where `a` ends (always so for R1, R2 and R3, which
/// are built to chain; a mismatch is reported rather than silently joined).
pub(crate) fn concat(a: &Route, b: &Route) -> Result<Route> {
    let mut r = a.clone();
    r.concat(b)?;
    Ok(r)
}

/// The exploration-preferring shortest-path tree from `next_node` (one Dijkstra for all
/// candidates: every R2 is a path in this tree).
pub(crate) fn r2_tree<'g>(
    multi: &'g MultiGraph,
    explored: &[bool],
    from: NodeIx,
    factor: f64,
) -> Result<ShortestPathTree<'g>> {
    let cost = ExplorationCost { explored, factor };
    Ok(arcroute::dijkstra::shortest_path_tree(multi, &cost, from)?)
}

/// Build candidate `target` from its R2 (a path of the tree): R3 is the open Rural Postman
/// route over the edges left unexplored by R1 and R2, from `target` to `cache`'s end node.
///
/// On graphs of up to [`RPP_FALLBACK_MAX_NODES`] nodes R3 is `arcroute::rpp`'s heuristic
/// compared with its Chinese-Postman fallback (`RppOptions::compare_fallback`, the same
/// comparison); the fallback depends only on the graph and the two ends, so it comes from
/// the cache, solved once per start node instead of once per candidate and keyframe.
pub(crate) fn build_candidate(
    cache: &GraphCache,
    explored: &[bool],
    r2: Route,
    target: NodeIx,
) -> Result<Candidate> {
    let multi = &cache.multi;
    let after = explored_with(explored, &r2);
    let required: Vec<bool> = after.iter().map(|&e| !e).collect();
    let opts = arcroute::rpp::RppOptions {
        compare_fallback: false,
        ..Default::default()
    };
    let sol = arcroute::rpp::rural_postman_with(
        multi,
        &arcroute::dijkstra::LengthCost,
        &required,
        target,
        cache.end,
        &opts,
    )?;
    let mut r3 = sol.route;
    // The Chinese-Postman fallback comparison only pays on small graphs; on large ones the
    // heuristic alone keeps a re-plan in budget. As in `rural_postman_with`: only when some
    // edge is required and some edge of the start's component is not.
    if multi.node_count() <= RPP_FALLBACK_MAX_NODES {
        let cs = cache.component_of[target.index()];
        let m = multi.edge_count();
        let in_component = (0..m)
            .filter(|&e| cache.component_of[multi.ends(EdgeIx(e)).0.index()] == cs)
            .count();
        let needed = required.iter().take(m).filter(|&&r| r).count();
        if needed > 0 && in_component > needed {
            let (fb, fc) = cache.fallback_from(target)?;
            if *fc < sol.cost {
                r3 = fb.clone();
            }
        }
    }
    Ok(Candidate { target, r2, r3 })
}

/// Map-frame heading (radians) of the robot when it last arrived at `node` along `traversed`,
/// from the road geometry (the last segment of the edge it arrived by). `None` if the node was
/// never arrived at by an edge (e.g. the start node before any step).
pub(crate) fn arrival_heading(graph: &RoadGraph, traversed: &Route, node: NodeIx) -> Option<f64> {
    let i = traversed
        .nodes
        .iter()
        .enumerate()
        .skip(1)
        .rev()
        .skip(1) // not the current arrival at next_node
        .find(|(_, &n)| n == node)
        .map(|(i, _)| i)?;
    let step = traversed.steps.get(i - 1)?;
    let e = graph.edges.get(step.edge.index())?;
    let (a, b) = if step.forward {
        let g = &e.geometry;
        (g.get(g.len().wrapping_sub(2))?, g.last()?)
    } else {
        (e.geometry.get(1)?, e.geometry.first()?)
    };
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    if dx == 0.0 && dy == 0.0 {
        return None;
    }
    Some(dy.atan2(dx))
}

/// The candidate through `target` for this mission state: R2 by the exploration-preferring
/// Dijkstra (explored edges cost `factor` × length) from `next_node`, R3 by the open Rural
/// Postman to `end_node`. `Ok(None)` when `target` cannot be reached from `next_node`.
pub fn candidate_for(
    state: &MissionState<'_>,
    target: NodeIx,
    factor: f64,
) -> Result<Option<Candidate>> {
    check_state(state)?;
    let mut slot = None;
    let cache = GraphCache::get(&mut slot, state.graph, state.end_node)?;
    let tree = r2_tree(&cache.multi, state.explored, state.next_node, factor)?;
    match tree.path_to(target) {
        Some(r2) => build_candidate(cache, state.explored, r2, target).map(Some),
        None => Ok(None),
    }
}
