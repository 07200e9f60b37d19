//! [`Route`] helpers and the route validator.

use crate::{ArcGraph, EdgeIx, NodeIx, Result, Route, Step};

/// What is wrong with a route: the first problem found, with its position.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RouteError {
    /// `nodes.len() != steps.len() + 1`.
    #[error("{nodes} nodes for {steps} steps (must be steps + 1)")]
    NodeCount {
        /// Number of nodes.
        nodes: usize,
        /// Number of steps.
        steps: usize,
    },
    /// A visited node that is not a node of the graph.
    #[error("position {position}: node {node} does not exist ({nodes} nodes)")]
    UnknownNode {
        /// Position in the node sequence.
        position: usize,
        /// The node.
        node: NodeIx,
        /// Number of nodes of the graph.
        nodes: usize,
    },
    /// A step whose edge is not an edge of the graph.
    #[error("step {step}: edge {edge} does not exist ({edges} edges)")]
    UnknownEdge {
        /// Position of the step.
        step: usize,
        /// The edge.
        edge: EdgeIx,
        /// Number of edges of the graph.
        edges: usize,
    },
    /// A step that does not start where the route is (building a route from steps).
    #[error("step {step}: edge {edge} {} starts at node {starts_at}, but the route is at node {at}", direction(*forward))]
    NotContiguous {
        /// Position of the step.
        step: usize,
        /// The edge.
        edge: EdgeIx,
        /// The direction of the traversal.
        forward: bool,
        /// Where the traversal starts.
        starts_at: NodeIx,
        /// Where the route is before the step.
        at: NodeIx,
    },
    /// A step that does not join the two nodes around it in the node sequence.
    #[error("step {step}: edge {edge} ({u} -> {v}, {}) does not lead from node {from} to node {to}", direction(*forward))]
    StepMismatch {
        /// Position of the step.
        step: usize,
        /// The edge.
        edge: EdgeIx,
        /// Its first end node.
        u: NodeIx,
        /// Its second end node.
        v: NodeIx,
        /// The direction of the traversal.
        forward: bool,
        /// The node before the step in the node sequence.
        from: NodeIx,
        /// The node after the step in the node sequence.
        to: NodeIx,
    },
    /// The stated length differs from the sum of the step lengths.
    #[error("length_m is {stated_m} but the steps add up to {recomputed_m}")]
    LengthMismatch {
        /// `Route::length_m`.
        stated_m: f64,
        /// The sum of the edge lengths of the steps.
        recomputed_m: f64,
    },
    /// The route starts elsewhere than required.
    #[error("starts at node {start}, not at node {want}")]
    WrongStart {
        /// The route's first node.
        start: NodeIx,
        /// The required start.
        want: NodeIx,
    },
    /// The route ends elsewhere than required.
    #[error("ends at node {end}, not at node {want}")]
    WrongEnd {
        /// The route's last node.
        end: NodeIx,
        /// The required end.
        want: NodeIx,
    },
    /// Required edges that the route never traverses.
    #[error("{missing} required edges not traversed, first: edge {first}")]
    MissingRequired {
        /// How many.
        missing: usize,
        /// The first (smallest index).
        first: EdgeIx,
    },
    /// Two routes that do not join.
    #[error(
        "cannot concatenate: the first route ends at node {end}, the second starts at node {start}"
    )]
    CannotConcatenate {
        /// End of the first route.
        end: NodeIx,
        /// Start of the second route.
        start: NodeIx,
    },
}

fn direction(forward: bool) -> &'static str {
    if forward {
        "forward"
    } else {
        "backward"
    }
}

/// What a route must satisfy, for [`Route::validate`]. `None` means "not checked".
#[derive(Debug, Clone, Copy, Default)]
pub struct Validation<'a> {
    /// The node the route must start at.
    pub start: Option<NodeIx>,
    /// The node the route must end at (use the start for a closed tour).
    pub end: Option<NodeIx>,
    /// Edges that must be traversed at least once (`required[e]`); shorter slices mean the
    /// missing edges are not required.
    pub required: Option<&'a [bool]>,
}

/// What [`Route::validate`] found about a valid route.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteCheck {
    /// Length recomputed from the graph, in metres.
    pub length_m: f64,
    /// Traversals of every edge of the graph, indexed by edge.
    pub edge_counts: Vec<u32>,
    /// Whether the route ends where it starts.
    pub closed: bool,
    /// Number of distinct edges traversed.
    pub distinct_edges: usize,
    /// Traversals beyond the first of an edge (repeated driving, "deadhead" traversals).
    pub repeated_traversals: usize,
    /// Length of those repeated traversals in metres.
    pub repeated_length_m: f64,
}

impl Route {
    /// The route that stays at `node` (no step, length 0).
    pub fn single(node: NodeIx) -> Self {
        Route {
            nodes: vec![node],
            steps: Vec::new(),
            length_m: 0.0,
        }
    }

    /// Build a route from its start node and steps, computing nodes and length from `g`.
    /// Fails when a step's edge does not exist or does not start where the previous one ended.
    pub fn from_steps<G: ArcGraph + ?Sized>(
        g: &G,
        start: NodeIx,
        steps: Vec<Step>,
    ) -> Result<Self> {
        let mut nodes = Vec::with_capacity(steps.len() + 1);
        nodes.push(start);
        let mut at = start;
        let mut length_m = 0.0;
        for (i, s) in steps.iter().enumerate() {
            if s.edge >= EdgeIx(g.edge_count()) {
                return Err(RouteError::UnknownEdge {
                    step: i,
                    edge: s.edge,
                    edges: g.edge_count(),
                }
                .into());
            }
            let (u, v) = g.endpoints(s.edge);
            let (a, b) = if s.forward { (u, v) } else { (v, u) };
            if a != at {
                return Err(RouteError::NotContiguous {
                    step: i,
                    edge: s.edge,
                    forward: s.forward,
                    starts_at: a,
                    at,
                }
                .into());
            }
            length_m += g.length_m(s.edge);
            at = b;
            nodes.push(b);
        }
        Ok(Route {
            nodes,
            steps,
            length_m,
        })
    }

    /// First node.
    pub fn start(&self) -> NodeIx {
        self.nodes[0]
    }

    /// Last node.
    pub fn end(&self) -> NodeIx {
        *self.nodes.last().unwrap_or(&NodeIx(0))
    }

    /// Whether the route ends where it starts.
    pub fn is_closed(&self) -> bool {
        self.start() == self.end()
    }

    /// Traversals of every edge `0..m` (edges outside `0..m` are ignored).
    pub fn edge_counts(&self, m: usize) -> Vec<u32> {
        let mut c = vec![0u32; m];
        for s in &self.steps {
            if let Some(x) = c.get_mut(s.edge.index()) {
                *x += 1;
            }
        }
        c
    }

    /// Append `other`, which must start where `self` ends.
    pub fn concat(&mut self, other: &Route) -> Result<()> {
        if other.start() != self.end() {
            return Err(RouteError::CannotConcatenate {
                end: self.end(),
                start: other.start(),
            }
            .into());
        }
        self.steps.extend_from_slice(&other.steps);
        self.nodes.extend_from_slice(&other.nodes[1..]);
        self.length_m += other.length_m;
        Ok(())
    }

    /// The same walk driven backwards.
    pub fn reversed(&self) -> Route {
        Route {
            nodes: self.nodes.iter().rev().copied().collect(),
            steps: self
                .steps
                .iter()
                .rev()
                .map(|s| Step {
                    edge: s.edge,
                    forward: !s.forward,
                })
                .collect(),
            length_m: self.length_m,
        }
    }

    /// The edges in visiting order.
    pub fn edges(&self) -> impl Iterator<Item = EdgeIx> + '_ {
        self.steps.iter().map(|s| s.edge)
    }

    /// Check the route against `g` and `want`: `nodes.len() == steps.len() + 1`, every step
    /// exists and continues where the previous ended (`nodes[i] --steps[i]--> nodes[i+1]`),
    /// `length_m` equals the recomputed length (to 1e-9 relative + 1 µm), the requested start
    /// and end, and every required edge traversed at least once. The error names the first
    /// problem and its position.
    pub fn validate<G: ArcGraph + ?Sized>(&self, g: &G, want: &Validation) -> Result<RouteCheck> {
        let bad = |e: RouteError| Err(e.into());
        if self.nodes.len() != self.steps.len() + 1 {
            return bad(RouteError::NodeCount {
                nodes: self.nodes.len(),
                steps: self.steps.len(),
            });
        }
        let n = g.node_count();
        let m = g.edge_count();
        if let Some((position, &node)) =
            self.nodes.iter().enumerate().find(|(_, &x)| x >= NodeIx(n))
        {
            return bad(RouteError::UnknownNode {
                position,
                node,
                nodes: n,
            });
        }
        let mut counts = vec![0u32; m];
        let mut length_m = 0.0;
        for (i, s) in self.steps.iter().enumerate() {
            if s.edge >= EdgeIx(m) {
                return bad(RouteError::UnknownEdge {
                    step: i,
                    edge: s.edge,
                    edges: m,
                });
            }
            let (u, v) = g.endpoints(s.edge);
            let (a, b) = if s.forward { (u, v) } else { (v, u) };
            if (a, b) != (self.nodes[i], self.nodes[i + 1]) {
                return bad(RouteError::StepMismatch {
                    step: i,
                    edge: s.edge,
                    u,
                    v,
                    forward: s.forward,
                    from: self.nodes[i],
                    to: self.nodes[i + 1],
                });
            }
            counts[s.edge.index()] += 1;
            length_m += g.length_m(s.edge);
        }
        if (length_m - self.length_m).abs() > 1e-9 * length_m.abs() + 1e-6 {
            return bad(RouteError::LengthMismatch {
                stated_m: self.length_m,
                recomputed_m: length_m,
            });
        }
        if let Some(want) = want.start {
            if self.start() != want {
                return bad(RouteError::WrongStart {
                    start: self.start(),
                    want,
                });
            }
        }
        if let Some(want) = want.end {
            if self.end() != want {
                return bad(RouteError::WrongEnd {
                    end: self.end(),
                    want,
                });
            }
        }
        if let Some(req) = want.required {
            let mut missing = (0..m.min(req.len())).filter(|&e| req[e] && counts[e] == 0);
            if let Some(first) = missing.next() {
                return bad(RouteError::MissingRequired {
                    missing: 1 + missing.count(),
                    first: EdgeIx(first),
                });
            }
        }
        let mut distinct = 0;
        let mut repeated = 0;
        let mut repeated_length_m = 0.0;
        for (e, &c) in counts.iter().enumerate() {
            if c > 0 {
                distinct += 1;
                repeated += c as usize - 1;
                repeated_length_m += (c - 1) as f64 * g.length_m(EdgeIx(e));
            }
        }
        Ok(RouteCheck {
            length_m,
            closed: self.is_closed(),
            edge_counts: counts,
            distinct_edges: distinct,
            repeated_traversals: repeated,
            repeated_length_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::MultiGraph;

    fn tri() -> MultiGraph {
        crate::test_triangle()
    }

    #[test]
    fn from_steps_concat_reverse_validate() {
        let g = tri();
        let mut r = Route::from_steps(
            &g,
            NodeIx(0),
            vec![Step {
                edge: EdgeIx(0),
                forward: true,
            }],
        )
        .unwrap();
        let r2 = Route::from_steps(
            &g,
            NodeIx(1),
            vec![
                Step {
                    edge: EdgeIx(1),
                    forward: true,
                },
                Step {
                    edge: EdgeIx(2),
                    forward: true,
                },
            ],
        )
        .unwrap();
        r.concat(&r2).unwrap();
        assert_eq!(r.nodes, vec![0, 1, 2, 0]);
        assert_eq!(r.length_m, 6.0);
        let req = [true, true, true];
        let chk = r
            .validate(
                &g,
                &Validation {
                    start: Some(NodeIx(0)),
                    end: Some(NodeIx(0)),
                    required: Some(&req),
                },
            )
            .unwrap();
        assert!(chk.closed);
        assert_eq!(chk.edge_counts, vec![1, 1, 1]);
        assert_eq!(chk.repeated_traversals, 0);
        let rev = r.reversed();
        assert_eq!(rev.nodes, vec![0, 2, 1, 0]);
        rev.validate(&g, &Validation::default()).unwrap();
        assert!(r.concat(&Route::single(NodeIx(2))).is_err());
    }

    #[test]
    fn validator_names_the_problem() {
        let g = tri();
        let mut r = Route::from_steps(
            &g,
            NodeIx(0),
            vec![Step {
                edge: EdgeIx(0),
                forward: true,
            }],
        )
        .unwrap();
        let e = r
            .validate(
                &g,
                &Validation {
                    end: Some(NodeIx(2)),
                    ..Default::default()
                },
            )
            .unwrap_err();
        assert!(e.to_string().contains("ends at node 1"), "{e}");
        let req = [false, true];
        let e = r
            .validate(
                &g,
                &Validation {
                    required: Some(&req),
                    ..Default::default()
                },
            )
            .unwrap_err();
        assert!(e.to_string().contains("edge 1"), "{e}");
        r.steps[0].forward = false;
        let e = r.validate(&g, &Validation::default()).unwrap_err();
        assert!(e.to_string().contains("step 0"), "{e}");
        assert!(Route::from_steps(
            &g,
            NodeIx(0),
            vec![Step {
                edge: EdgeIx(1),
                forward: true
            }]
        )
        .is_err());
    }
}
