//! Mapping-mission simulator with SLAM in the loop. Trajectory metrics (evo's APE/RPE) come
//! from the `trajeval` crate.
//!
//! * [`world`]: the true world behind a road graph (OSM geometry plus a smooth offset field,
//!   hard-terrain regions that multiply odometry noise).
//! * [`robot`]: a robot that drives its plan along the true roads and produces noisy SE(2)
//!   odometry between keyframes.
//! * [`loops`]: the loop-closure detection model (range, probability, noisy relative pose,
//!   false positives).
//! * [`sensor`]: the sensor front end (LiDAR over the 3-D world from OSM, place recognition,
//!   ICP verification), selected by [`mission_data::FrontEnd::Sensor`].
//! * [`robustness`]: false loop closures injected with the model front end, replayed through
//!   each outlier-rejection method of the back end.
//! * [`slam`]: the pose-graph back end in the loop, viewed by planners through
//!   [`planner::SlamView`].
//! * [`steer`]: terrain and guidance steering (pure pursuit of the guidance waypoint) inside
//!   a mission with the sensor front end, and shared with [`guidance_loop`].
//! * [`mission`]: the mission loop that ties them together and consults a
//!   [`planner::Strategy`] at every keyframe.
#![warn(missing_docs)]

use alc_types::{EdgeIx, NodeIx};
use std::path::PathBuf;

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The road graph has nothing to drive on.
    #[error("the road graph has no {what}")]
    EmptyGraph {
        /// `node` or `edge`.
        what: &'static str,
    },
    /// A route given to the robot is not a walk through the graph.
    #[error("{what}: {problem}")]
    BadRoute {
        /// Which route (`the plan`, `the replacement of strategy x at keyframe k`).
        what: String,
        /// What is wrong with it.
        problem: RouteProblem,
    },
    /// A strategy's replacement route does not end where the mission ends.
    #[error("strategy `{strategy}` at keyframe {keyframe}: the replacement route ends at node {got:?}, not at the mission's end node {end_node}")]
    ReplacementEnd {
        /// The strategy.
        strategy: String,
        /// Keyframe of the decision.
        keyframe: usize,
        /// The mission's end node.
        end_node: NodeIx,
        /// Where the replacement ends (`None`: an empty route).
        got: Option<NodeIx>,
    },
    /// The pose-graph back end failed (`what`: the operation, e.g. `optimising after the
    /// loop closure 12 → 480`).
    #[error("{what}: {source}")]
    Slam {
        /// The operation.
        what: String,
        /// The back end's error.
        #[source]
        source: posegraph::Error,
    },
    /// Parameters of the LiDAR guidance loop are out of range.
    #[error("guidance loop: parameter {name} = {value} must be finite and > 0")]
    GuidanceParam {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// From the terrain pipeline (guidance loop).
    #[error("guidance loop, terrain: {0}")]
    Terrain(#[from] terrain::Error),
    /// Building the 3-D world of the sensor front end.
    #[error("sensor front end, 3-D world: {0}")]
    World3d(#[from] world3d::Error),
    /// From the guidance pipeline (guidance loop).
    #[error("guidance loop: {0}")]
    Guidance(#[from] guidance::Error),
    /// Training the terrain forest of the steering labels failed.
    #[error("steering: training the terrain forest: {0}")]
    ForestTraining(String),
    /// A malformed trajectory file.
    #[error("{}: line {line}: {msg}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number (0 when the problem is the whole file).
        line: usize,
        /// What is wrong.
        msg: String,
    },
    /// A model or mission parameter is out of range.
    #[error(transparent)]
    Param(#[from] mission_data::ParamError),
    /// A trajectory metric failed (see [`trajeval::Error`]).
    #[error(transparent)]
    Trajectory(#[from] trajeval::Error),
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// What is wrong with a route (see [`Error::BadRoute`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RouteProblem {
    /// The route has no node.
    #[error("the route has no node")]
    NoNode,
    /// Node and step counts do not match.
    #[error("{nodes} nodes for {steps} steps (need steps + 1)")]
    Shape {
        /// Nodes listed.
        nodes: usize,
        /// Steps listed.
        steps: usize,
    },
    /// The route starts elsewhere.
    #[error("starts at node {found} but must start at node {expected}")]
    WrongStart {
        /// Where it starts.
        found: NodeIx,
        /// Where it must start.
        expected: NodeIx,
    },
    /// A node outside the graph.
    #[error("node {node} outside 0..{nodes}")]
    NodeOutOfRange {
        /// The node.
        node: NodeIx,
        /// Nodes in the graph.
        nodes: usize,
    },
    /// A step on an edge outside the graph.
    #[error("step {step} uses edge {edge} outside 0..{edges}")]
    EdgeOutOfRange {
        /// Step index.
        step: usize,
        /// The edge.
        edge: EdgeIx,
        /// Edges in the graph.
        edges: usize,
    },
    /// A step whose edge does not join the listed nodes.
    #[error("step {step} (edge {edge}, {dir}) goes {from} → {to} but the route lists {listed_from} → {listed_to}", dir = direction(.forward))]
    NotContiguous {
        /// Step index.
        step: usize,
        /// The edge.
        edge: EdgeIx,
        /// Travel direction on the edge.
        forward: bool,
        /// Where the edge goes in that direction.
        from: NodeIx,
        /// See `from`.
        to: NodeIx,
        /// What the route lists.
        listed_from: NodeIx,
        /// See `listed_from`.
        listed_to: NodeIx,
    },
}

fn direction(forward: &bool) -> &'static str {
    if *forward {
        "forward"
    } else {
        "backward"
    }
}

impl alc_types::Classify for Error {
    fn class(&self) -> alc_types::ErrorClass {
        use alc_types::ErrorClass::*;
        match self {
            Error::Slam { source, .. } => {
                if source.is_numerical() || matches!(source, posegraph::Error::Factorization(_)) {
                    Numerical
                } else {
                    BadInput
                }
            }
            Error::Trajectory(e) => alc_types::Classify::class(e),
            Error::Io { source, .. } => alc_types::Classify::class(source),
            Error::ReplacementEnd { .. } => Other,
            _ => BadInput,
        }
    }
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub mod forest_labels;
pub mod guidance_loop;
pub mod loops;
pub mod mission;
pub mod robot;
pub mod robustness;
pub mod sensor;
pub mod slam;
pub mod steer;
pub mod world;
