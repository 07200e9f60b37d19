//! Route following on the real road (paper §IV-C): OSM waypoints are often metres off the
//! road, so the robot classifies its surroundings, builds a local occupancy grid, cleans it
//! with morphology, thins the road to a skeleton and takes the convex-hull vertices of the
//! skeleton as candidate intersection exits; the exit that best continues the OSM route is
//! the waypoint the robot steers to.
//!
//! Stages, each in its own module:
//! * [`grid`]: the robot-centred 40 m × 40 m, 0.1 m evidence grid with decay;
//! * [`morph`]: closing then opening by rectangles, bit-packed, equal to scikit-image;
//! * [`thin`]: Zhang–Suen thinning, equal to scikit-image's `skeletonize(method='zhang')`;
//! * [`exits`]: largest skeleton component, convex hull, sliding window of exits;
//! * [`score`]: the paper's score and the authors' released four-term variant;
//! * [`pipeline`]: [`Guidance`] ties them together frame by frame ([`guide_step`]).
//!
//! What we wrote ourselves and why: morphology (imageproc has only odd, norm-shaped
//! footprints and byte-per-pixel loops; the authors' 4×4 closing needs an even rectangle),
//! and thinning (no maintained crate). The convex hull is imageproc's.
#![warn(missing_docs)]

pub mod bitimage;
pub mod exits;
pub mod grid;
pub mod morph;
pub mod pipeline;
pub mod render;
pub mod score;
pub mod thin;

pub use bitimage::BitImage;
pub use grid::{Cell, Grid, GridParams, PointClass};
pub use morph::Rect;
pub use pipeline::{
    guide_step, ChoiceSource, Guidance, GuidanceParams, Pose2, Stages, WaypointChoice,
};
pub use score::ScoreMethod;
pub use thin::ThinningTable;

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Invalid input, with a message naming what and where.
    #[error("{0}")]
    Invalid(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
