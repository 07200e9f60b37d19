//! Arc routing on undirected multigraphs.
//!
//! Shared types: the [`ArcGraph`] trait (the small interface every algorithm is generic over,
//! implemented for [`roadgraph::RoadGraph`]) and [`Route`] (a walk through the graph).
//!
//! Modules:
//! - [`graph`]: [`MultiGraph`], a CSR adjacency over any [`ArcGraph`] (parallel edges and
//!   self-loops kept, edge ids stable), validated lengths, degrees, components.
//! - [`route`]: [`Route`] helpers and the route validator.
//! - [`dijkstra`]: shortest paths with a pluggable [`dijkstra::EdgeCost`] (plain length or the
//!   paper's "prefer unexplored" cost), trees, all-pairs among a node subset in parallel.
//! - [`matching`]: exact minimum-weight perfect matching of terminals on shortest-path
//!   distances in integer millimetres (dense `integer-blossom`, or a sparse candidate graph
//!   solved by our own primal-dual [`blossom`] with an LP optimality certificate over the
//!   complete graph).
//! - [`cpp`]: the Chinese Postman tour; [`euler`]: Hierholzer circuits, the seeded random
//!   circuit sampler and the exhaustive enumerator; [`rpp`]: the open Rural Postman route.
//! - [`io`]: route export (one GeoJSON shape, GPX, CSV).
//!
//! See `docs/arcroute.md` for the design and the measured figures.
#![warn(missing_docs)]

pub mod blossom;
pub mod cpp;
pub mod dijkstra;
pub mod euler;
pub mod graph;
pub mod io;
pub mod matching;
pub mod route;
pub mod rpp;

pub use graph::MultiGraph;
pub use route::{RouteCheck, RouteError, Validation};

pub use roadgraph::{EdgeIx, NodeIx};
use serde::{Deserialize, Serialize};

/// The small graph interface the routing algorithms need: an undirected multigraph with
/// dense node and edge indices and a length per edge.
pub trait ArcGraph {
    /// Number of nodes; node indices are `0..node_count()`.
    fn node_count(&self) -> usize;
    /// Number of edges; edge indices are `0..edge_count()`.
    fn edge_count(&self) -> usize;
    /// End nodes `(u, v)` of edge `e` (for a self-loop, `u == v`).
    fn endpoints(&self, e: EdgeIx) -> (NodeIx, NodeIx);
    /// Length of edge `e` in metres (finite and positive in a valid graph).
    fn length_m(&self, e: EdgeIx) -> f64;
}

impl ArcGraph for roadgraph::RoadGraph {
    fn node_count(&self) -> usize {
        self.nodes.len()
    }
    fn edge_count(&self) -> usize {
        self.edges.len()
    }
    fn endpoints(&self, e: EdgeIx) -> (NodeIx, NodeIx) {
        (self.edges[e.index()].u, self.edges[e.index()].v)
    }
    fn length_m(&self, e: EdgeIx) -> f64 {
        self.edges[e.index()].length_m
    }
}

/// One traversal of an edge: `forward` means from `u` to `v`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Step {
    /// The edge traversed.
    pub edge: EdgeIx,
    /// `true` when traversed from `endpoints(edge).0` to `endpoints(edge).1`.
    pub forward: bool,
}

/// A walk through the graph: `nodes[i] --steps[i]--> nodes[i + 1]`.
///
/// Invariant: `nodes.len() == steps.len() + 1` (a route with no step is a single node).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Route {
    /// Visited nodes in order, start and end included.
    pub nodes: Vec<NodeIx>,
    /// Edge traversals in order.
    pub steps: Vec<Step>,
    /// Total length in metres.
    pub length_m: f64,
}

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An edge length (or edge cost) that is NaN, infinite, negative or zero.
    #[error("edge {edge} ({u} -> {v}) has an invalid {what} {value} (must be finite and > 0)")]
    BadLength {
        /// The offending edge.
        edge: EdgeIx,
        /// Its first end node.
        u: NodeIx,
        /// Its second end node.
        v: NodeIx,
        /// `"length"` or `"cost"`.
        what: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// An edge whose end node is not a node of the graph.
    #[error("edge {edge} has end node {node}, but the graph has only {nodes} nodes")]
    BadEndpoint {
        /// The offending edge.
        edge: EdgeIx,
        /// The out-of-range node.
        node: NodeIx,
        /// Number of nodes of the graph.
        nodes: usize,
    },
    /// A node index that is not a node of the graph (e.g. an unknown start node).
    #[error("unknown {what} node {node}: the graph has {nodes} nodes (0..{nodes})")]
    UnknownNode {
        /// What the node was for (`"start"`, `"end"`, ...).
        what: &'static str,
        /// The index given.
        node: NodeIx,
        /// Number of nodes of the graph.
        nodes: usize,
    },
    /// The graph (or the part that must be routed) is not connected.
    #[error("the graph is disconnected: {components} connected components ({detail}); keep the largest component (CLI: --largest-component) or connect it")]
    Disconnected {
        /// Number of connected components found.
        components: usize,
        /// What had to be connected.
        detail: String,
    },
    /// An edge index that is not an edge of the graph (a required edge, an extra edge of an
    /// augmentation).
    #[error("unknown {what} edge {edge}: the graph has {edges} edges (0..{edges})")]
    UnknownEdge {
        /// What the edge was for (`"required"`, `"extra"`, ...).
        what: &'static str,
        /// The index given.
        edge: EdgeIx,
        /// Number of edges of the graph.
        edges: usize,
    },
    /// The same terminal was given twice to the matching.
    #[error("terminal node {node} is given more than once (terminals must be distinct)")]
    DuplicateTerminal {
        /// The repeated node.
        node: NodeIx,
    },
    /// An odd number of terminals has no perfect matching.
    #[error("an odd number of terminals ({count}) has no perfect matching")]
    OddTerminals {
        /// Number of terminals given.
        count: usize,
    },
    /// A route that fails validation, with the first problem found.
    #[error("invalid route: {0}")]
    InvalidRoute(#[from] RouteError),
    /// The graph given to an Euler-circuit routine has a node of odd degree.
    #[error("not Eulerian: node {node} has odd degree {degree}")]
    NotEulerian {
        /// The first odd node.
        node: NodeIx,
        /// Its degree.
        degree: usize,
    },
    /// More distinct Euler circuits than the caller's limit.
    #[error("limit exceeded: more than {limit} distinct Euler circuits")]
    TooManyCircuits {
        /// The limit given.
        limit: usize,
    },
    /// An internal consistency check failed (a bug, never caused by the input; the message
    /// says which check).
    #[error("internal check failed: {0}")]
    Internal(String),
}

impl alc_types::Classify for Error {
    /// Everything is about the input (graph, nodes, edges, route, limits) except a failed
    /// internal check.
    fn class(&self) -> alc_types::ErrorClass {
        match self {
            Error::Internal(_) => alc_types::ErrorClass::Other,
            _ => alc_types::ErrorClass::BadInput,
        }
    }
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Test fixture shared by the unit tests: a triangle 0–1–2 with edge lengths 1, 2 and 3 m.
#[cfg(test)]
pub(crate) fn test_triangle() -> MultiGraph {
    MultiGraph::from_edges(
        3,
        &[
            (NodeIx(0), NodeIx(1), 1.0),
            (NodeIx(1), NodeIx(2), 2.0),
            (NodeIx(2), NodeIx(0), 3.0),
        ],
    )
    .unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;
    use alc_types::{Classify, ErrorClass};

    fn tri() -> MultiGraph {
        test_triangle()
    }

    #[test]
    fn bad_input_gives_its_variant_and_class() {
        let e = MultiGraph::from_edges(2, &[(NodeIx(0), NodeIx(1), f64::NAN)]).unwrap_err();
        assert!(
            matches!(
                e,
                Error::BadLength {
                    edge: EdgeIx(0),
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(e.class(), ErrorClass::BadInput);

        let e = cpp::chinese_postman(&tri(), NodeIx(5)).unwrap_err();
        assert!(
            matches!(
                e,
                Error::UnknownNode {
                    node: NodeIx(5),
                    nodes: 3,
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(e.class(), ErrorClass::BadInput);

        let e = rpp::rural_postman(&tri(), &[false, false, false, true], NodeIx(0), NodeIx(1))
            .unwrap_err();
        assert!(
            matches!(
                e,
                Error::UnknownEdge {
                    what: "required",
                    edge: EdgeIx(3),
                    edges: 3
                }
            ),
            "{e}"
        );

        let opts = matching::MatchingOptions::default();
        let e = matching::min_cost_matching(
            &tri(),
            &dijkstra::LengthCost,
            &[NodeIx(0), NodeIx(1), NodeIx(0), NodeIx(2)],
            &opts,
        )
        .unwrap_err();
        assert!(
            matches!(e, Error::DuplicateTerminal { node: NodeIx(0) }),
            "{e}"
        );
        let e = matching::min_cost_matching(
            &tri(),
            &dijkstra::LengthCost,
            &[NodeIx(0), NodeIx(1), NodeIx(2)],
            &opts,
        )
        .unwrap_err();
        assert!(matches!(e, Error::OddTerminals { count: 3 }), "{e}");
        assert_eq!(e.class(), ErrorClass::BadInput);
    }

    #[test]
    fn route_problems_carry_their_position() {
        let g = tri();
        let e = Route::from_steps(
            &g,
            NodeIx(0),
            vec![
                Step {
                    edge: EdgeIx(0),
                    forward: true,
                },
                Step {
                    edge: EdgeIx(0),
                    forward: true,
                },
            ],
        )
        .unwrap_err();
        assert!(
            matches!(
                e,
                Error::InvalidRoute(RouteError::NotContiguous {
                    step: 1,
                    edge: EdgeIx(0),
                    starts_at: NodeIx(0),
                    at: NodeIx(1),
                    ..
                })
            ),
            "{e}"
        );
        assert_eq!(e.class(), ErrorClass::BadInput);
        let mut r = Route::single(NodeIx(0));
        let e = r.concat(&Route::single(NodeIx(2))).unwrap_err();
        assert!(
            matches!(
                e,
                Error::InvalidRoute(RouteError::CannotConcatenate {
                    end: NodeIx(0),
                    start: NodeIx(2)
                })
            ),
            "{e}"
        );
        r.length_m = 1.0;
        let e = r.validate(&g, &Validation::default()).unwrap_err();
        assert!(
            matches!(e, Error::InvalidRoute(RouteError::LengthMismatch { .. })),
            "{e}"
        );
    }

    #[test]
    fn a_failed_internal_check_is_other() {
        assert_eq!(Error::Internal("x".into()).class(), ErrorClass::Other);
        assert_eq!(
            Error::TooManyCircuits { limit: 3 }.class(),
            ErrorClass::BadInput
        );
    }
}
