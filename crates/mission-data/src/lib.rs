//! The data of a mapping mission, as plain values (no behaviour beyond validation and the
//! closed-form formulas of the models).
//!
//! Data flows one way: a producer (the simulator in `sim`, a ROS 2 node) fills a
//! [`MissionResult`]; sinks (the `report` crate's HTML and plots, Table 2 writers) read it.
//! Sinks depend on this crate only, never on the engine that produced the data.
//!
//! * [`params`]: the odometry, loop-closure and world models' parameters and the
//!   [`MissionConfig`], each with `validate` returning a typed [`ParamError`].
//! * [`result`]: per-keyframe records, loop closures, re-plans (and failed ones), the mission's
//!   figures ([`MissionMetrics`]) and the whole [`MissionResult`], with its trajectories as
//!   [`trajeval::Trajectory`] for evaluation.
//! * [`world`]: [`WorldView`], what a plot needs of the true world (true road geometry, hard
//!   terrain), without the offset model that made it.
//!
//! Orders at this boundary: poses are `(x_m, y_m, yaw_rad)` ([`alc_types::Pose2`]); every
//! `[f64; 3]` of standard deviations or variances is in the order x, y, yaw.
#![warn(missing_docs)]

pub mod params;
pub mod result;
pub mod world;

pub use params::{
    DescriptorKind, FrontEnd, IcpSettings, LoopClosureParams, MissionConfig, OdometryParams,
    OutlierRejection, ParamError, ScanPattern, SensorParams, SteeringLabels, SteeringParams,
    WorldParams,
};
pub use result::{
    CandidateRecord, CandidateRejection, FailedReplan, ForestLabelLog, KeyframeRecord,
    LoopClosureRecord, MissionMetrics, MissionResult, MissionTimings, Progress, ReplanEvent,
    SensorKeyframeRecord, SensorLog, SensorTimings, SteeringLog, SteeringScan, SteeringWaypoint,
};
pub use world::{HardRegion, WorldView};
