//! D-optimality of the pose graph a route would build.
//!
//! The paper (Gao et al., IROS 2024) ranks candidate routes by the D-optimality of the pose
//! graph they would produce. Following Placed & Castellanos and Khosoussi et al., the
//! D-optimality of the Fisher information of a 2-D pose graph with isotropic noise is
//! approximated by the D-optimality of the *weighted reduced Laplacian* of the graph, whose
//! determinant is the weighted number of spanning trees (matrix-tree theorem).
//!
//! Modules:
//! - [`laplacian`]: weighted Laplacians of multigraphs, reduced log-determinants by Cholesky
//!   (dense or sparse, chosen automatically), D-optimality, determinant-lemma gains.
//! - [`route_graph`]: the abstract pose graph of a route (one pose per visit, odometry and
//!   loop-closure edges) and its score.
//! - [`circuit`]: the fast exact scorer for many circuits over the same edge multiset (the
//!   *place-contraction identity*), with incremental re-scoring for local search.
//! - [`counts`]: the paper's Algorithm 1 (edge-optimisation counts).
//! - [`online`]: the online uncertainty a route's pose graph predicts along the way.
//! - [`reweight`]: the paper's Eq. 6 edge re-weighting Ω, in its finite reading.
//!
//! Everything is written here rather than taken from a crate because no crate offers
//! log-determinants of reduced Laplacians (faer gives the Cholesky factors, we read their
//! diagonals), and the pose-graph constructions are specific to the paper.
#![warn(missing_docs)]

pub mod circuit;
pub mod counts;
pub mod laplacian;
pub mod online;
pub mod reweight;
pub mod route_graph;

pub use circuit::{CircuitScorer, IncrementalScorer, Transitions};
pub use counts::{edge_optimisation_counts, Counts, CountsTracker};
pub use laplacian::{dopt_from_log_det, log_det_reduced, LaplacianFactor, LogDetWorkspace};
pub use reweight::{omega, OmegaParams};
pub use route_graph::{
    abstract_pose_graph, score_route, LoopModel, OdometryNoise, Place, RouteGraphParams,
    RouteScore, WeightedGraph,
};

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter out of its range.
    #[error("{name} = {value} is out of range (need {expected})")]
    BadParameter {
        /// The parameter (e.g. `"loop_weight"`, `"Ω alpha"`).
        name: &'static str,
        /// The value given.
        value: f64,
        /// The accepted range (e.g. `"finite and > 0"`).
        expected: &'static str,
    },
    /// A Laplacian of a graph without nodes.
    #[error("Laplacian of an empty graph (0 nodes)")]
    EmptyGraph,
    /// A graph too small for the operation.
    #[error("{what} needs at least {need} nodes, the graph has {nodes}")]
    TooFewNodes {
        /// The operation.
        what: &'static str,
        /// The minimum number of nodes.
        need: usize,
        /// Number of nodes of the graph.
        nodes: usize,
    },
    /// A node index out of range (the anchor of a reduced Laplacian, an end of an effective
    /// resistance).
    #[error("{what} node {node} out of range (graph has {nodes} nodes)")]
    NodeOutOfRange {
        /// What the node was for (`"anchor"`, `"effective resistance"`).
        what: &'static str,
        /// The index given.
        node: usize,
        /// Number of nodes of the graph.
        nodes: usize,
    },
    /// A weighted edge with an end node out of range.
    #[error("edge {edge} ({u}, {v}) names a node out of range (graph has {nodes} nodes)")]
    EdgeEndOutOfRange {
        /// Position of the edge in the edge list.
        edge: usize,
        /// Its first end node.
        u: usize,
        /// Its second end node.
        v: usize,
        /// Number of nodes of the graph.
        nodes: usize,
    },
    /// A weighted edge with a NaN, infinite or negative weight.
    #[error("edge {edge} ({u}, {v}) has weight {weight}: weights must be finite and non-negative")]
    BadWeight {
        /// Position of the edge in the edge list.
        edge: usize,
        /// Its first end node.
        u: usize,
        /// Its second end node.
        v: usize,
        /// The rejected weight.
        weight: f64,
    },
    /// A right-hand side whose length is not the number of nodes.
    #[error("right-hand side has {len} entries, the graph has {nodes} nodes")]
    RhsLength {
        /// Entries given.
        len: usize,
        /// Number of nodes of the graph.
        nodes: usize,
    },
    /// The graph is disconnected, so its reduced Laplacian is singular (zero spanning trees).
    #[error("the graph is disconnected ({components} components among {nodes} nodes): its reduced Laplacian is singular and D-optimality is undefined")]
    Disconnected {
        /// Number of connected components (counting isolated nodes).
        components: usize,
        /// Number of nodes.
        nodes: usize,
    },
    /// Cholesky failed although the graph is connected (weights too extreme for f64).
    #[error("Cholesky factorisation failed at pivot {pivot} of {dim}: the matrix is not numerically positive definite (weights span too many orders of magnitude?)")]
    NotPositiveDefinite {
        /// Index of the failing pivot (in the factorised order).
        pivot: usize,
        /// Matrix dimension.
        dim: usize,
    },
    /// The sparse symbolic Cholesky analysis failed (index overflow or out of memory).
    #[error("sparse symbolic Cholesky failed: {0}")]
    SparseSymbolic(#[from] faer::sparse::FaerError),
    /// A route that is not a walk in the graph.
    #[error("invalid route: {0}")]
    Route(#[from] arcroute::RouteError),
    /// The fast circuit scorer was asked for a loop model it cannot score.
    #[error(
        "the fast circuit scorer needs LoopModel::AllPairs (Consecutive depends on visit order)"
    )]
    NeedsAllPairs,
    /// A route without a step where one is needed.
    #[error("{what} needs a route with at least one step")]
    EmptyRoute {
        /// The operation.
        what: &'static str,
    },
    /// A route that is not one of the circuits of a [`CircuitScorer`]: its number of steps.
    #[error("route has {steps} steps, the scorer's circuits have {expected}")]
    NotOfScorerSteps {
        /// Steps of the route.
        steps: usize,
        /// Steps of the scorer's circuits.
        expected: usize,
    },
    /// A route that is not one of the circuits of a [`CircuitScorer`]: its ends.
    #[error("route runs {start}→{end}, the scorer's circuits run {want_start}→{want_end}")]
    NotOfScorerEnds {
        /// First node of the route.
        start: arcroute::NodeIx,
        /// Last node of the route.
        end: arcroute::NodeIx,
        /// First node of the scorer's circuits.
        want_start: arcroute::NodeIx,
        /// Last node of the scorer's circuits.
        want_end: arcroute::NodeIx,
    },
    /// A route that is not one of the circuits of a [`CircuitScorer`]: its edge multiset.
    #[error("route step {step} traverses edge {edge}, which is not in (or not that often in) the scorer's circuits")]
    NotOfScorerEdge {
        /// Position of the step.
        step: usize,
        /// The edge.
        edge: arcroute::EdgeIx,
    },
    /// A local-search move that changes too many places at once.
    #[error("a move changes {changes} places, at most {max} are allowed")]
    TooManyChanges {
        /// Places changed.
        changes: usize,
        /// The limit.
        max: usize,
    },
    /// A local-search move naming a place that does not vary.
    #[error("a move names place {place}, but the scorer has {places} varying places")]
    UnknownPlace {
        /// The place given.
        place: usize,
        /// Number of varying places.
        places: usize,
    },
    /// A local-search move whose labels do not fit its place.
    #[error("a move gives {labels} labels for place {place}, which has {ports} ports")]
    LabelCount {
        /// The place.
        place: usize,
        /// Its number of ports.
        ports: usize,
        /// Labels given.
        labels: usize,
    },
    /// [`CountsTracker::push`] before [`CountsTracker::reset`] with a start node.
    #[error("CountsTracker::push before reset(Some(start))")]
    TrackerNotStarted,
    /// An internal consistency check failed on a validated walk (a bug, never caused by the
    /// input).
    #[error("internal check failed: node {node} has {ends} edge-ends on a validated walk")]
    InconsistentWalk {
        /// The node.
        node: arcroute::NodeIx,
        /// Its number of edge-ends on the route.
        ends: usize,
    },
}

impl alc_types::Classify for Error {
    /// A matrix that is not numerically positive definite is a numerical failure; a failed
    /// symbolic analysis (memory), a tracker used before its start and a failed internal
    /// check are other; everything else is about the input.
    fn class(&self) -> alc_types::ErrorClass {
        use alc_types::ErrorClass::*;
        match self {
            Error::NotPositiveDefinite { .. } => Numerical,
            Error::SparseSymbolic(_)
            | Error::TrackerNotStarted
            | Error::InconsistentWalk { .. } => Other,
            _ => BadInput,
        }
    }
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;
    use alc_types::{Classify, ErrorClass};

    #[test]
    fn a_bad_parameter_is_bad_input_and_names_itself() {
        let p = RouteGraphParams {
            loop_weight: f64::NAN,
            ..Default::default()
        };
        let e = p.validate().unwrap_err();
        assert!(
            matches!(
                e,
                Error::BadParameter {
                    name: "loop_weight",
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(e.class(), ErrorClass::BadInput);
        let e = OmegaParams {
            alpha: 0.0,
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert!(
            matches!(e, Error::BadParameter { name: "Ω alpha", value, .. } if value == 0.0),
            "{e}"
        );
        let e = RouteGraphParams {
            odometry: OdometryNoise::Fixed { weight: -1.0 },
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert!(
            matches!(
                e,
                Error::BadParameter {
                    name: "odometry weight",
                    ..
                }
            ),
            "{e}"
        );
        let e = log_det_reduced(3, &[(0, 1, 1.0), (1, 5, 1.0)], 0).unwrap_err();
        assert!(
            matches!(e, Error::EdgeEndOutOfRange { edge: 1, v: 5, .. }),
            "{e}"
        );
        assert_eq!(e.class(), ErrorClass::BadInput);
    }

    #[test]
    fn a_failed_factorisation_is_numerical() {
        // Connected, valid weights, but the diagonal overflows to infinity.
        let e =
            laplacian::log_det_reduced_dense(2, &[(0, 1, 1e308), (0, 1, 1e308)], 0).unwrap_err();
        assert!(
            matches!(e, Error::NotPositiveDefinite { pivot: 0, dim: 1 }),
            "{e}"
        );
        assert_eq!(e.class(), ErrorClass::Numerical);
        assert_eq!(e.class().exit_code(), 3);
    }

    #[test]
    fn route_problems_come_from_arcroute() {
        let e: Error = arcroute::RouteError::NodeCount { nodes: 1, steps: 1 }.into();
        assert!(matches!(e, Error::Route(_)));
        assert_eq!(e.class(), ErrorClass::BadInput);
        let e =
            counts::edge_optimisation_counts(&[0, 1].map(arcroute::NodeIx), &[], 2).unwrap_err();
        assert!(
            matches!(
                e,
                Error::Route(arcroute::RouteError::NodeCount { nodes: 2, steps: 0 })
            ),
            "{e}"
        );
    }
}
