//! Figures of a road graph, as `osm-alc graph` prints them.

use crate::RoadGraph;
use serde::{Deserialize, Serialize};

/// Counts and lengths of a [`RoadGraph`] (degrees count a self-loop twice).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraphStats {
    /// Nodes.
    pub nodes: usize,
    /// Edges (parallel edges and self-loops included).
    pub edges: usize,
    /// Sum of edge lengths, metres.
    pub total_length_m: f64,
    /// Nodes of odd degree.
    pub odd_nodes: usize,
    /// Nodes of degree >= 3.
    pub intersections: usize,
    /// Nodes of degree 1.
    pub dead_ends: usize,
    /// Self-loop edges.
    pub self_loops: usize,
    /// Edges minus distinct unordered node pairs.
    pub parallel_extra_edges: usize,
    /// Connected components.
    pub components: usize,
    /// `[west_lon, min_lat, east_lon, max_lat]` of the nodes, degrees (west > east across the
    /// antimeridian: [`crate::RoadGraph::bbox`]).
    pub bbox: [f64; 4],
}

impl GraphStats {
    /// Compute the figures of `g`.
    pub fn of(g: &RoadGraph) -> Self {
        let deg = g.degrees();
        let mut pairs: Vec<(crate::NodeIx, crate::NodeIx)> = g
            .edges
            .iter()
            .map(|e| (e.u.min(e.v), e.u.max(e.v)))
            .collect();
        pairs.sort_unstable();
        pairs.dedup();
        Self {
            nodes: g.nodes.len(),
            edges: g.edges.len(),
            total_length_m: g.total_length_m(),
            odd_nodes: deg.iter().filter(|&&d| d % 2 == 1).count(),
            intersections: deg.iter().filter(|&&d| d >= 3).count(),
            dead_ends: deg.iter().filter(|&&d| d == 1).count(),
            self_loops: g.edges.iter().filter(|e| e.u == e.v).count(),
            parallel_extra_edges: g.edges.len() - pairs.len(),
            components: crate::ops::components(g).1,
            bbox: g.bbox(),
        }
    }
}
