//! The application layer of osm-alc, shared by every front end (the `osm-alc` command line,
//! the ROS 2 node, the Python package): opening a map, the start-node policy, global
//! planning, mission runs, experiments with their statistics, Table 1 and Table 2, and
//! route export.
//!
//! Data flows one way: front ends build a request, call one function here, and print or
//! publish what it returns. Nothing here parses a command line or draws a progress bar;
//! long runs report progress through callbacks.
//!
//! * [`input`]: map input (`FILE`, `FILE@bbox`, GeoJSON/CSV graphs, `synthetic:`).
//! * [`start`]: the one start-node policy (default: the node nearest the nodes' centroid).
//! * [`plan`]: global plans (Chinese Postman circuit, D-optimal circuit search, paper Eq. 5).
//! * [`mission`]: one mapping mission with its files and report.
//! * [`strategies`]: re-planning strategies by name with their tuning.
//! * [`experiment`]: map × strategy × seed runs, [`stats`] and the Table 2 writers in [`table2`].
//! * [`predictive`]: predictive validity of the planner's objective (Spearman ρ against simulation).
//! * [`table1`]: the paper's Table 1 (random vs local circuit search).
//! * [`graph`] and [`route`]: building and describing a road graph; its Chinese Postman tour.
//! * [`output`]: atomic file writes and route export through [`arcroute::io`].
//! * [`eval`] and [`pgo`]: trajectory evaluation (APE/RPE as evo) and pose-graph optimisation.
//! * [`guide`]: one guidance frame with its stage pictures.
//! * [`terrain`]: the terrain-classifier workflows (train, label, evaluate, synthesise).
//! * [`data`]: the data-folder lookup (`--data`, `$OSM_ALC_DATA`, `../shared/data`).
//! * `bench` (feature `bench`): the benchmarks behind `osm-alc bench`.
//! * [`error`]: [`Error`] and its [`ErrorClass`] (exit codes 2, 3, 1).
#![warn(missing_docs)]

#[cfg(feature = "bench")]
pub mod bench;
pub mod data;
pub mod error;
pub mod eval;
pub mod experiment;
pub mod graph;
pub mod guide;
pub mod input;
pub mod mission;
pub mod output;
pub mod pgo;
pub mod plan;
pub mod predictive;
pub mod route;
pub mod start;
pub mod stats;
pub mod strategies;
pub mod table1;
pub mod table2;
pub mod terrain;

pub use error::{Context, Error, ErrorClass, Result};
pub use input::{Components, LoadedMap, MapInput, MapOptions, MapSpec};
pub use start::StartNode;
