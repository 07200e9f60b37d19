//! Test helpers: the paper's 12-node worked example, mission states and a chain-model SLAM.
#![allow(dead_code)]

use arcroute::{EdgeIx, NodeIx};
use arcroute::{Route, Step};
use planner::{MissionState, SlamView};
use roadgraph::{Edge, Node, RoadGraph};

/// Build a road graph from node positions (metres) and edges `(u, v, length_m)`.
pub fn graph(pos: &[(f64, f64)], edges: &[(usize, usize, f64)]) -> RoadGraph {
    let nodes = pos
        .iter()
        .enumerate()
        .map(|(i, &(x, y))| Node {
            osm_id: i as i64 + 1,
            lat: 48.0 + y * 1e-5,
            lon: 11.0 + x * 1e-5,
            x_m: x,
            y_m: y,
        })
        .collect();
    let edges = edges
        .iter()
        .enumerate()
        .map(|(k, &(u, v, len))| Edge {
            u: NodeIx(u),
            v: NodeIx(v),
            length_m: len,
            geometry: vec![[pos[u].0, pos[u].1], [pos[v].0, pos[v].1]],
            osm_way_ids: vec![k as i64 + 1],
            name: None,
            highway: Some("residential".into()),
            oneway: false,
            tags: vec![],
        })
        .collect();
    RoadGraph::new(nodes, edges).expect("valid test graph")
}

/// The paper's worked example (Fig. 3), nodes numbered 1..12 in the paper and 0..11 here
/// (paper node `i` is index `i - 1`). Lengths in metres; chosen so that from node 11 the
/// roads 11→8→7 and 11→12→6→7 are equally long (300 m) and the Rural Postman from 7 over
/// 8–9, 9–10, 10–11 and 12–1 is 7→8→9→10→11→12→1.
pub fn paper_example() -> RoadGraph {
    let pos = [
        (0.0, 0.0),     // 1
        (100.0, 0.0),   // 2
        (200.0, 0.0),   // 3
        (200.0, 100.0), // 4
        (100.0, 100.0), // 5
        (300.0, 100.0), // 6
        (300.0, 200.0), // 7
        (200.0, 250.0), // 8
        (200.0, 400.0), // 9
        (100.0, 400.0), // 10
        (100.0, 250.0), // 11
        (100.0, 180.0), // 12
    ];
    let e = |a: usize, b: usize, l: f64| (a - 1, b - 1, l);
    graph(
        &pos,
        &[
            e(1, 2, 100.0),
            e(2, 3, 100.0),
            e(3, 4, 100.0),
            e(4, 5, 100.0),
            e(5, 2, 100.0),
            e(4, 6, 100.0),
            e(6, 7, 100.0),
            e(7, 8, 150.0),
            e(8, 11, 150.0),
            e(11, 12, 100.0),
            e(12, 6, 100.0),
            e(8, 9, 150.0),
            e(9, 10, 100.0),
            e(10, 11, 150.0),
            e(12, 1, 200.0),
        ],
    )
}

/// Paper node numbers (1-based) to indices.
pub fn ix(paper: &[usize]) -> Vec<usize> {
    paper.iter().map(|&p| p - 1).collect()
}

/// The route through `nodes` (consecutive nodes must be adjacent; the first matching edge).
pub fn route_through(g: &RoadGraph, nodes: &[usize]) -> Route {
    let mut steps = Vec::new();
    for w in nodes.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (k, e) = g
            .edges
            .iter()
            .enumerate()
            .find(|(_, e)| (e.u == a && e.v == b) || (e.u == b && e.v == a))
            .unwrap_or_else(|| panic!("no edge {a}-{b}"));
        steps.push(Step {
            edge: EdgeIx(k),
            forward: e.u == a,
        });
    }
    Route::from_steps(g, NodeIx(nodes[0]), steps).expect("contiguous")
}

/// A SLAM stand-in: an open odometry chain with one keyframe per metre, yaw 0, isotropic
/// noise; the covariance of keyframe i is `q·i` (x, y) and `v·i` (yaw), the cross-covariance
/// of i and j is that of min(i, j).
pub struct ChainSlam {
    pub q: f64,
    pub v: f64,
    pub keyframes: usize,
}

impl SlamView for ChainSlam {
    fn joint_marginal(&self, a: usize, b: usize) -> Option<[[f64; 6]; 6]> {
        if a >= self.keyframes || b >= self.keyframes {
            return None;
        }
        let d = |i: usize| {
            [
                self.q * i as f64 + 1e-6,
                self.q * i as f64 + 1e-6,
                self.v * i as f64 + 1e-9,
            ]
        };
        let (da, db, dm) = (d(a), d(b), d(a.min(b)));
        let mut m = [[0.0; 6]; 6];
        for k in 0..3 {
            m[k][k] = da[k];
            m[k + 3][k + 3] = db[k];
            m[k][k + 3] = dm[k];
            m[k + 3][k] = dm[k];
        }
        Some(m)
    }
}

/// Everything a mission state borrows.
pub struct Fixture {
    pub graph: RoadGraph,
    pub traversed: Route,
    pub explored: Vec<bool>,
    pub remaining: Route,
    pub keyframe_at_node: Vec<Option<usize>>,
    pub slam: ChainSlam,
    pub end_node: usize,
    pub covariance: [[f64; 3]; 3],
}

impl Fixture {
    /// A mission that drove `traversed` (keyframe every metre) and has `remaining` left.
    pub fn new(graph: RoadGraph, traversed: Route, remaining: Route, sigma_m: f64) -> Self {
        let mut explored = vec![false; graph.edges.len()];
        for s in &traversed.steps {
            explored[s.edge.index()] = true;
        }
        let mut keyframe_at_node = vec![None; graph.nodes.len()];
        let mut s_m = 0.0;
        keyframe_at_node[traversed.nodes[0].index()] = Some(0);
        for (i, st) in traversed.steps.iter().enumerate() {
            s_m += graph.edges[st.edge.index()].length_m;
            keyframe_at_node[traversed.nodes[i + 1].index()] = Some(s_m as usize);
        }
        let keyframes = s_m as usize + 1;
        let end_node = *remaining.nodes.last().unwrap();
        let var = sigma_m * sigma_m;
        Fixture {
            graph,
            traversed,
            explored,
            remaining,
            keyframe_at_node,
            slam: ChainSlam {
                q: var / keyframes as f64,
                v: 1e-6,
                keyframes,
            },
            end_node: end_node.index(),
            covariance: [
                [var, 0.0, 0.0],
                [0.0, var, 0.0],
                [0.0, 0.0, 1e-6 * keyframes as f64],
            ],
        }
    }

    /// The mission state at the arrival at the traversed route's last node.
    pub fn state(&self) -> MissionState<'_> {
        let c = self.covariance;
        let det = c[0][0] * c[1][1] * c[2][2];
        MissionState {
            graph: &self.graph,
            traversed: &self.traversed,
            explored: &self.explored,
            remaining: &self.remaining,
            next_node: *self.traversed.nodes.last().unwrap(),
            end_node: NodeIx(self.end_node),
            travelled_m: self.traversed.length_m,
            estimate: {
                let n = &self.graph.nodes[(*self.traversed.nodes.last().unwrap()).index()];
                alc_types::Pose2::new(n.x_m, n.y_m, 0.0)
            },
            covariance: alc_types::Cov3::from_rows(c),
            uncertainty_dopt: det.cbrt(),
            keyframes: self.slam.keyframes,
            keyframe_at_node: &self.keyframe_at_node,
            odometry_var_per_m: [self.slam.q, self.slam.q, self.slam.v],
            loop_closure_cov: alc_types::Cov3::diag([0.01, 0.01, 1e-4]),
            detector: Some(planner::DetectorModel {
                radius_m: 10.0,
                detection_probability: 0.8,
            }),
            place_closures: &[],
            keyframe_spacing_m: 1.0,
            slam: &self.slam,
        }
    }
}

/// A SLAM stand-in where every old keyframe is well anchored (tiny covariance, independent of
/// the current pose) and the current one has covariance `current`.
pub struct AnchoredSlam {
    pub current: usize,
    pub var_current: f64,
}

impl SlamView for AnchoredSlam {
    fn joint_marginal(&self, a: usize, b: usize) -> Option<[[f64; 6]; 6]> {
        let v = |k: usize| {
            if k == self.current {
                [self.var_current, self.var_current, 1e-4]
            } else {
                [0.01, 0.01, 1e-6]
            }
        };
        let (va, vb) = (v(a), v(b));
        let mut m = [[0.0; 6]; 6];
        for k in 0..3 {
            m[k][k] = va[k];
            m[k + 3][k + 3] = vb[k];
        }
        Some(m)
    }
}
