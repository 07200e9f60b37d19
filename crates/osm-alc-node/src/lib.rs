//! `osm-alc node`: OSM-guided active loop closure as a ROS 2 node on rmw_zenoh (see
//! docs/ros2.md for topics, frames, units and parameters).
//!
//! * [`params`]: parameters from YAML/TOML, topic remapping.
//! * [`engine`]: the logic — keyframes from `/odom`, our pose graph with loop closures, the
//!   plan follower and the strategy — deterministic and free of middleware.
//! * `run` (feature `zenoh`): the engine on Zenoh (subscriptions, publishers, a worker thread, recording).
//! * [`topics`]: road graph, routes and poses as ROS messages.
//! * [`record`]: a simulated mission as an MCAP recording (for `simulate --record`).
//! * `robot` (feature `zenoh`): the simulator as the robot, talking to a node through the middleware.
#![warn(missing_docs)]

#[cfg(feature = "cli")]
pub mod cli;
pub mod engine;
pub mod params;
pub mod record;
#[cfg(feature = "zenoh")]
pub mod robot;
#[cfg(feature = "zenoh")]
pub mod run;
pub mod topics;

use std::path::PathBuf;

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A parameter file that does not parse.
    #[error("{}: {msg}", path.display())]
    Params {
        /// The file.
        path: PathBuf,
        /// What is wrong (with line and column where the parser gives them).
        msg: String,
    },
    /// A parameter out of range.
    #[error("parameter {what}")]
    Param {
        /// Which and why.
        what: String,
    },
    /// A remapping rule that is not `from:=to` for a known topic.
    #[error("remapping `{rule}`: not FROM:=TO for one of the node's topics")]
    Remap {
        /// The rule.
        rule: String,
    },
    /// The map, start node or plan (the application layer).
    #[error(transparent)]
    App(#[from] mission_engine::Error),
    /// The planner.
    #[error(transparent)]
    Planner(#[from] planner::Error),
    /// The simulator's building blocks.
    #[error(transparent)]
    Sim(#[from] sim::Error),
    /// The middleware.
    #[error(transparent)]
    Zenoh(#[from] zenoh_ros2::Error),
    /// The node (as seen by the simulated robot) did not answer as expected.
    #[error("osm-alc node: {what}")]
    Remote {
        /// What happened.
        what: String,
    },
    /// The recording.
    #[error(transparent)]
    Recording(#[from] recording::Error),
    /// A signal handler could not be installed.
    #[error("installing a signal handler: {0}")]
    Signal(#[source] std::io::Error),
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
