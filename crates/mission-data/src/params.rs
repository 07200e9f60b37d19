//! Parameters of the mission models, as plain serialisable values.
//!
//! Every `validate` names the first bad parameter in a [`ParamError`] (class: bad input).
//! Orders: every `[f64; 3]` is x, y, yaw.

use alc_types::{Classify, Cov3, ErrorClass};
use serde::{Deserialize, Serialize};

/// A parameter out of its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{group} parameter {name} = {value} is out of range: {expected}")]
pub struct ParamError {
    /// The parameter group (`odometry`, `loop-closure`, `world`, `mission`).
    pub group: &'static str,
    /// The parameter's name as serialised (e.g. `keyframe_spacing_m`).
    pub name: &'static str,
    /// The value given, printed.
    pub value: String,
    /// The range it must be in.
    pub expected: &'static str,
}

impl Classify for ParamError {
    fn class(&self) -> ErrorClass {
        ErrorClass::BadInput
    }
}

fn check(
    ok: bool,
    group: &'static str,
    name: &'static str,
    value: impl std::fmt::Debug,
    expected: &'static str,
) -> Result<(), ParamError> {
    if ok {
        Ok(())
    } else {
        Err(ParamError {
            group,
            name,
            value: format!("{value:?}"),
            expected,
        })
    }
}

fn pos(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

fn prob(p: f64) -> bool {
    (0.0..=1.0).contains(&p)
}

/// Odometry noise model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OdometryParams {
    /// Standard deviation of the odometry error per √metre driven, order x, y, yaw
    /// (m/√m, m/√m, rad/√m): the variance of one increment is `sigma² · distance`.
    pub sigma_per_sqrt_m: [f64; 3],
    /// Systematic yaw error per metre driven (rad/m), unknown to the back end.
    pub heading_bias_rad_per_m: f64,
    /// Random-walk z drift per √metre (m/√m) for the SE(3) output; 0 keeps z = 0.
    pub z_sigma_per_sqrt_m: f64,
    /// Whether the covariance handed to SLAM includes the terrain multiplier (an odometry
    /// front end that detects its own degradation) or always assumes good terrain.
    pub covariance_knows_terrain: bool,
}

impl Default for OdometryParams {
    fn default() -> Self {
        Self {
            sigma_per_sqrt_m: [0.01, 0.01, 0.001],
            heading_bias_rad_per_m: 1e-5,
            z_sigma_per_sqrt_m: 0.0,
            covariance_knows_terrain: true,
        }
    }
}

impl OdometryParams {
    /// Variances per metre, order x, y, yaw (m²/m, m²/m, rad²/m), on good terrain.
    pub fn var_per_m(&self) -> [f64; 3] {
        self.sigma_per_sqrt_m.map(|s| s * s)
    }

    /// Check the parameters.
    pub fn validate(&self) -> Result<(), ParamError> {
        const G: &str = "odometry";
        check(
            self.sigma_per_sqrt_m.iter().all(|s| pos(*s)),
            G,
            "sigma_per_sqrt_m",
            self.sigma_per_sqrt_m,
            "each finite and > 0",
        )?;
        check(
            self.heading_bias_rad_per_m.is_finite(),
            G,
            "heading_bias_rad_per_m",
            self.heading_bias_rad_per_m,
            "finite",
        )?;
        check(
            self.z_sigma_per_sqrt_m.is_finite() && self.z_sigma_per_sqrt_m >= 0.0,
            G,
            "z_sigma_per_sqrt_m",
            self.z_sigma_per_sqrt_m,
            "finite and ≥ 0",
        )
    }
}

/// Parameters of the loop-closure model (see `sim::loops` for the model).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LoopClosureParams {
    /// Largest true distance at which a revisit can be recognised, metres.
    pub radius_m: f64,
    /// A candidate must be at least this many keyframes older than the current one.
    pub min_age_keyframes: usize,
    /// Detection probability at distance 0 (it falls to 0 at `radius_m`).
    pub detection_probability: f64,
    /// Keyframes after a closure during which no other closure is tried.
    pub cooldown_keyframes: usize,
    /// Standard deviation of the relative-pose measurement, metres (x and y).
    pub sigma_xy_m: f64,
    /// Standard deviation of the relative-pose measurement, radians (yaw).
    pub sigma_yaw_rad: f64,
    /// Probability per keyframe of a false-positive closure.
    pub false_positive_rate: f64,
    /// Scale of the Cauchy kernel on loop edges (whitened units); `None` = no robust kernel.
    /// Used by [`OutlierRejection::Cauchy`].
    pub cauchy_scale: Option<f64>,
    /// How the back end guards against false closures.
    pub outlier_rejection: OutlierRejection,
    /// Fraction of all closures that are injected false ones (robustness studies; 0 = none).
    /// After each true closure a false one is added at the next keyframe with probability
    /// `f / (1 − f)`, so that `f` of the closures are false in expectation; it links that
    /// keyframe to a random old one at least `3 · radius_m` away with a measurement that looks
    /// like a genuine closure (offset within ±radius/2, any heading, the usual noise). The
    /// injection draws from its own random stream (`false_closure_seed`), so the odometry and
    /// the true closures are the same for every fraction.
    pub false_closure_fraction: f64,
    /// Seed of the injection's random stream.
    pub false_closure_seed: u64,
}

/// The back end's defence against false loop closures.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutlierRejection {
    /// A Cauchy kernel of scale `cauchy_scale` on loop edges (the authors' choice).
    #[default]
    Cauchy,
    /// Dynamic covariance scaling with this Φ on loop edges (`posegraph::RobustKernel::Dcs`).
    Dcs(f64),
    /// Graduated non-convexity with a truncated-least-squares cost over all loop edges at
    /// every optimisation (`posegraph::GncOptimizer`, GTSAM's defaults, 0.99 inlier
    /// probability).
    Gnc,
    /// Pairwise consistency maximisation: the largest set of mutually consistent loop edges
    /// (cycle residual through the odometry within χ²₃(0.99)) is kept, the rest switched off,
    /// before every optimisation (`sim::slam`).
    Pcm,
}

impl Default for LoopClosureParams {
    fn default() -> Self {
        Self {
            radius_m: 10.0,
            min_age_keyframes: 30,
            detection_probability: 0.8,
            cooldown_keyframes: 10,
            sigma_xy_m: 0.1,
            sigma_yaw_rad: 0.01,
            false_positive_rate: 0.0,
            cauchy_scale: Some(3.0),
            outlier_rejection: OutlierRejection::Cauchy,
            false_closure_fraction: 0.0,
            false_closure_seed: 0,
        }
    }
}

impl LoopClosureParams {
    /// Check the parameters.
    pub fn validate(&self) -> Result<(), ParamError> {
        const G: &str = "loop-closure";
        check(
            self.radius_m.is_finite() && self.radius_m >= 0.0,
            G,
            "radius_m",
            self.radius_m,
            "finite and ≥ 0",
        )?;
        check(
            prob(self.detection_probability),
            G,
            "detection_probability",
            self.detection_probability,
            "in [0, 1]",
        )?;
        check(
            prob(self.false_positive_rate),
            G,
            "false_positive_rate",
            self.false_positive_rate,
            "in [0, 1]",
        )?;
        check(
            pos(self.sigma_xy_m),
            G,
            "sigma_xy_m",
            self.sigma_xy_m,
            "finite and > 0",
        )?;
        check(
            pos(self.sigma_yaw_rad),
            G,
            "sigma_yaw_rad",
            self.sigma_yaw_rad,
            "finite and > 0",
        )?;
        check(
            self.cauchy_scale.is_none_or(pos),
            G,
            "cauchy_scale",
            self.cauchy_scale,
            "none, or finite and > 0",
        )?;
        check(
            (0.0..0.95).contains(&self.false_closure_fraction),
            G,
            "false_closure_fraction",
            self.false_closure_fraction,
            "in [0, 0.95)",
        )?;
        check(
            match self.outlier_rejection {
                OutlierRejection::Dcs(phi) => pos(phi),
                _ => true,
            },
            G,
            "outlier_rejection",
            self.outlier_rejection,
            "dcs needs a finite Φ > 0",
        )
    }

    /// Covariance of a loop-closure measurement (diagonal), order x, y, yaw.
    pub fn covariance(&self) -> Cov3 {
        let v = self.sigma_xy_m * self.sigma_xy_m;
        Cov3::diag([v, v, self.sigma_yaw_rad * self.sigma_yaw_rad])
    }

    /// Detection probability at true distance `d_m`:
    /// `detection_probability · (1 − (d / radius_m)²)` inside the radius, else 0.
    pub fn probability_at(&self, d_m: f64) -> f64 {
        if d_m.is_nan() || d_m > self.radius_m || self.radius_m <= 0.0 {
            return 0.0;
        }
        let r = d_m / self.radius_m;
        self.detection_probability * (1.0 - r * r)
    }
}

/// Parameters of the true world behind a road graph (see `sim::world` for the model).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct WorldParams {
    /// Largest distance between an OSM point and the true road, metres (0 = OSM is exact).
    /// The paper's maps are 0–8 m off; typical offsets are about a third of this bound.
    pub osm_offset_max_m: f64,
    /// Typical wavelength of the offset field, metres (larger = smoother).
    pub osm_offset_wavelength_m: f64,
    /// Factor on the odometry noise standard deviations on hard terrain (≥ 1).
    pub hard_terrain_multiplier: f64,
    /// Whether OSM tags mark hard terrain (see `sim::world` for the tags).
    pub hard_terrain_from_tags: bool,
    /// Number of synthetic hard-terrain discs, centred on seeded random road points.
    pub synthetic_regions: usize,
    /// Radius of each synthetic hard-terrain disc, metres.
    pub synthetic_region_radius_m: f64,
}

impl Default for WorldParams {
    fn default() -> Self {
        Self {
            osm_offset_max_m: 4.0,
            osm_offset_wavelength_m: 250.0,
            hard_terrain_multiplier: 3.0,
            hard_terrain_from_tags: true,
            synthetic_regions: 2,
            synthetic_region_radius_m: 60.0,
        }
    }
}

impl WorldParams {
    /// Check the parameters, naming the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        const G: &str = "world";
        check(
            self.osm_offset_max_m.is_finite() && self.osm_offset_max_m >= 0.0,
            G,
            "osm_offset_max_m",
            self.osm_offset_max_m,
            "finite and ≥ 0",
        )?;
        check(
            pos(self.osm_offset_wavelength_m),
            G,
            "osm_offset_wavelength_m",
            self.osm_offset_wavelength_m,
            "finite and > 0",
        )?;
        check(
            self.hard_terrain_multiplier.is_finite() && self.hard_terrain_multiplier >= 1.0,
            G,
            "hard_terrain_multiplier",
            self.hard_terrain_multiplier,
            "finite and ≥ 1",
        )?;
        check(
            self.synthetic_region_radius_m.is_finite() && self.synthetic_region_radius_m >= 0.0,
            G,
            "synthetic_region_radius_m",
            self.synthetic_region_radius_m,
            "finite and ≥ 0",
        )
    }
}

/// Parameters of a mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MissionConfig {
    /// Distance between keyframes along the road, metres (the authors used 1 m).
    pub keyframe_spacing_m: f64,
    /// Robot speed, m/s (gives the keyframe timestamps).
    pub speed_mps: f64,
    /// Odometry noise model.
    pub odometry: OdometryParams,
    /// Loop-closure detection model.
    pub loops: LoopClosureParams,
    /// Standard deviations of the prior on the first pose, order x, y, yaw (m, m, rad).
    pub prior_sigma: [f64; 3],
    /// The mission stops (flagged `truncated`) once the robot has driven this many times the
    /// initial plan's length plus 500 m: a guard against strategies that never finish.
    pub max_travel_factor: f64,
    /// After this many replacements the strategy is no longer consulted.
    pub max_replans: usize,
    /// Where loop closures come from: the probability model of `sim::loops` (default) or
    /// the simulated LiDAR, place recognition and ICP verification (`sim::sensor`).
    pub front_end: FrontEnd,
}

impl Default for MissionConfig {
    fn default() -> Self {
        Self {
            keyframe_spacing_m: 1.0,
            speed_mps: 1.0,
            odometry: OdometryParams::default(),
            loops: LoopClosureParams::default(),
            prior_sigma: [1e-3, 1e-3, 1e-4],
            max_travel_factor: 4.0,
            max_replans: 10_000,
            front_end: FrontEnd::Model,
        }
    }
}

impl MissionConfig {
    /// Check every parameter, naming the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        const G: &str = "mission";
        check(
            pos(self.keyframe_spacing_m),
            G,
            "keyframe_spacing_m",
            self.keyframe_spacing_m,
            "finite and > 0",
        )?;
        check(
            pos(self.speed_mps),
            G,
            "speed_mps",
            self.speed_mps,
            "finite and > 0",
        )?;
        check(
            self.prior_sigma.iter().all(|s| pos(*s)),
            G,
            "prior_sigma",
            self.prior_sigma,
            "each finite and > 0",
        )?;
        check(
            self.max_travel_factor.is_finite() && self.max_travel_factor >= 1.0,
            G,
            "max_travel_factor",
            self.max_travel_factor,
            "finite and ≥ 1",
        )?;
        self.odometry.validate()?;
        self.loops.validate()?;
        match &self.front_end {
            FrontEnd::Model => Ok(()),
            FrontEnd::Sensor(p) => p.validate(),
        }
    }
}

/// The loop-closure front end of a mission. In JSON `"model"` or `{"sensor": {...}}`
/// (externally tagged, not `"kind"`-tagged: the experiment's mission store is postcard, which
/// cannot read an internally tagged enum).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[allow(
    clippy::large_enum_variant,
    reason = "one value per mission configuration, never in a hot collection"
)]
pub enum FrontEnd {
    /// The detection-probability model of `sim::loops` ([`LoopClosureParams`]).
    #[default]
    Model,
    /// LiDAR ray-cast at the true pose over the 3-D world built from the map, a place
    /// descriptor, k-d tree retrieval and ICP verification (`sim::sensor`).
    Sensor(SensorParams),
}

impl FrontEnd {
    /// The sensor parameters, if this is the sensor front end.
    pub fn sensor(&self) -> Option<&SensorParams> {
        match self {
            FrontEnd::Model => None,
            FrontEnd::Sensor(p) => Some(p),
        }
    }
}

/// The simulated LiDAR's scan pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScanPattern {
    /// Velodyne HDL-64E with the KITTI geometry (128,000 rays per scan).
    #[default]
    Hdl64,
    /// Livox Mid-360 (the paper's sensor), non-repetitive; see
    /// [`SensorParams::mid360_frames`].
    Mid360,
}

impl std::str::FromStr for ScanPattern {
    type Err = ParamError;
    fn from_str(s: &str) -> Result<Self, ParamError> {
        match s {
            "hdl64" | "hdl64e" => Ok(ScanPattern::Hdl64),
            "mid360" => Ok(ScanPattern::Mid360),
            _ => Err(ParamError {
                group: "sensor",
                name: "pattern",
                value: format!("{s:?}"),
                expected: "hdl64 or mid360",
            }),
        }
    }
}

/// The place descriptor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DescriptorKind {
    /// Scan Context (Kim and Kim, IROS 2018).
    ScanContext,
    /// LiDAR-Iris (Wang et al., IROS 2020), the paper's choice.
    #[default]
    Iris,
}

impl DescriptorKind {
    /// The default acceptance threshold on the descriptor distance: the F1-maximising
    /// threshold of the HDL-64E precision–recall run (`docs/results/sensor.md`), rounded up.
    pub fn default_max_distance(self) -> f64 {
        match self {
            DescriptorKind::ScanContext => 0.42,
            DescriptorKind::Iris => 0.38,
        }
    }
}

impl std::str::FromStr for DescriptorKind {
    type Err = ParamError;
    fn from_str(s: &str) -> Result<Self, ParamError> {
        match s {
            "scancontext" | "scan-context" | "sc" => Ok(DescriptorKind::ScanContext),
            "iris" | "lidar-iris" => Ok(DescriptorKind::Iris),
            _ => Err(ParamError {
                group: "sensor",
                name: "descriptor",
                value: format!("{s:?}"),
                expected: "scancontext or iris",
            }),
        }
    }
}

/// ICP parameters of the verification (as `placerec::icp::IcpParams`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct IcpSettings {
    /// Voxel of the candidate (target) cloud, metres.
    pub target_voxel_m: f64,
    /// Voxel of the query (source) cloud, metres.
    pub source_voxel_m: f64,
    /// Points farther than this from the sensor are not used, metres.
    pub max_range_m: f64,
    /// Neighbours for a target normal.
    pub normal_neighbours: usize,
    /// Iterations at most.
    pub max_iterations: usize,
    /// Correspondence distance at the first iteration, metres.
    pub max_correspondence_start_m: f64,
    /// Correspondence distance from the middle iteration on, metres.
    pub max_correspondence_end_m: f64,
    /// A final correspondence within this distance is an inlier, metres.
    pub inlier_m: f64,
    /// Huber threshold on the point-to-plane residual, metres.
    pub huber_m: f64,
}

impl Default for IcpSettings {
    fn default() -> Self {
        Self {
            target_voxel_m: 0.3,
            source_voxel_m: 0.6,
            max_range_m: 60.0,
            normal_neighbours: 10,
            max_iterations: 40,
            max_correspondence_start_m: 5.0,
            max_correspondence_end_m: 1.0,
            inlier_m: 0.5,
            huber_m: 0.2,
        }
    }
}

/// Parameters of the sensor front end (see `sim::sensor`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SensorParams {
    /// Scan pattern.
    pub pattern: ScanPattern,
    /// Place descriptor.
    pub descriptor: DescriptorKind,
    /// Mid-360 frames (0.1 s each) accumulated into one keyframe scan (the pattern is
    /// non-repetitive: one frame is sparse).
    pub mid360_frames: usize,
    /// Sensor height above the road, metres.
    pub sensor_height_m: f64,
    /// Run place recognition at every this-many keyframes (1: every keyframe). Default 2 (a
    /// scan every 2 m): on the two-lap test (`sim/tests/sensor_mission.rs`) it accepts 21
    /// true closures against 23 at every keyframe, none false in either, with a final APE
    /// RMSE of 0.196 m against 0.329 m, for half the ray casting, descriptors and
    /// retrieval (docs/results/sensor.md).
    pub every_keyframes: usize,
    /// Candidates retrieved from the place database per query.
    pub retrieval_k: usize,
    /// ICP verifications at most per keyframe (the best candidates within the descriptor
    /// threshold first); the others are recorded as not verified.
    pub max_icp_per_keyframe: usize,
    /// The most recent keyframes are not candidates (the robot has not left them).
    pub exclude_recent_keyframes: usize,
    /// Keyframes after an accepted closure during which no query is made.
    pub cooldown_keyframes: usize,
    /// Candidates farther than this in descriptor distance are rejected before ICP
    /// (`None`: [`DescriptorKind::default_max_distance`]).
    pub max_descriptor_distance: Option<f64>,
    /// Least ICP fitness.
    pub min_fitness: f64,
    /// Largest inlier point-to-plane RMSE, metres.
    pub max_rmse_m: f64,
    /// Least smallest eigenvalue of the planar (x, y) information, 1/m².
    pub min_xy_information: f64,
    /// Least ratio of the smallest to the largest (x, y) information eigenvalue.
    pub min_xy_ratio: f64,
    /// Largest horizontal distance between the aligned sensors, metres.
    pub max_offset_m: f64,
    /// ICP.
    pub icp: IcpSettings,
    /// Standard deviations added (as variances) to the covariance of each ICP closure,
    /// order x, y, yaw (m, m, rad): ICP's information treats every point as independent
    /// and is optimistic.
    pub covariance_floor_sigma: [f64; 3],
    /// An accepted closure is recorded as true when the two true poses are within this
    /// distance, metres (evaluation only; the robot never sees it).
    pub true_closure_m: f64,
    /// Terrain and guidance steering the robot (`sim::steer`).
    pub steering: SteeringParams,
    /// Scene-dependent odometry: the odometry noise also follows the ground of the 3-D
    /// world under the robot (unpaved: the world's `hard_terrain_multiplier`), the larger
    /// of that and the tag/region multiplier applying. Off: the tag/region model alone
    /// (the model front end's).
    pub surface_odometry: bool,
}

/// Where the guidance grid's point labels come from (`sim::steer`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SteeringLabels {
    /// The ray caster's ground-truth label of each point, flipped with probability
    /// [`SteeringParams::label_noise`] (to a uniformly drawn other class).
    Truth,
    /// The default: the terrain crate's random forest on the paper's four features of the
    /// fused voxel sub-map, trained once per process on simulated sweeps of a fixed synthetic
    /// city that is not the mission's world (`sim::forest_labels`), road above
    /// [`SteeringParams::forest_road_min_probability`]; `label_noise` does not apply.
    #[default]
    Forest,
}

impl std::str::FromStr for SteeringLabels {
    type Err = ParamError;
    fn from_str(s: &str) -> Result<Self, ParamError> {
        match s {
            "truth" => Ok(SteeringLabels::Truth),
            "forest" => Ok(SteeringLabels::Forest),
            _ => Err(ParamError {
                group: "steering",
                name: "labels",
                value: format!("{s:?}"),
                expected: "truth or forest",
            }),
        }
    }
}

/// Terrain and guidance steering inside a mission with the sensor front end (`sim::steer`):
/// the robot keeps its progress along the plan and gains a lateral offset from the true
/// road centreline and a heading relative to the road, both set by pure pursuit of the
/// guidance waypoint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SteeringParams {
    /// Whether guidance steers the robot (off: the robot drives the true centreline, as
    /// with the model front end).
    pub enabled: bool,
    /// Run a guidance frame (scan → grid → waypoint) every this-many keyframes (≥ 1).
    pub every_keyframes: usize,
    /// Point labels.
    pub labels: SteeringLabels,
    /// Probability that a point's label is replaced by another class, in [0, 0.5] (ground-truth
    /// labels only).
    pub label_noise: f64,
    /// Forest labels only: a point is *road* when the forest's road probability (the mean of
    /// its trees' leaf frequencies) is at least this, in (0, 1]; otherwise the more probable of
    /// impassable and obstacle. Above ½ it trades road recall for road precision: a verge
    /// the forest half believes to be road stays out of the free region
    /// (`docs/results/guidance.md`, "Terrain-forest labels").
    pub forest_road_min_probability: f64,
    /// Distance of the OSM waypoint ahead on the plan, metres (OSM arc length).
    pub osm_waypoint_lookahead_m: f64,
    /// Pursuit distance along the road skeleton toward the chosen exit, metres.
    pub path_lookahead_m: f64,
    /// Each labelled point marks the grid cells within this radius, metres (the far
    /// field of a scan is sparser than the grid).
    pub splat_m: f64,
    /// Only points within this horizontal range feed the grid, metres.
    pub max_range_m: f64,
    /// Impassable or obstacle ground at least this wide stays out of the road image when the
    /// closing fills its gaps (`guidance::GuidanceParams::keep_occupied_px`), metres (0 =
    /// off). Wider than a misclassified point's splat (2 × `splat_m` would be the bound for
    /// one point alone), narrower than a verge between two carriageways.
    pub keep_occupied_m: f64,
    /// With `keep_occupied_m`: ground counts as impassable there only where its blocked
    /// evidence is at least this many times its road evidence (the terrain forest, at its
    /// road threshold, calls a third of the road's points impassable; a verge it calls
    /// impassable nearly throughout).
    pub keep_occupied_dominance: f64,
    /// Holes of the opened road image up to this area are filled before thinning
    /// (`guidance::GuidanceParams::fill_holes_px`), square metres (0 = off): a tree trunk or
    /// a misclassified patch inside the road, which [`SteeringParams::keep_occupied_m`]
    /// no longer lets the closing fill, would otherwise bend the skeleton around it.
    pub fill_holes_m2: f64,
    /// Pure-pursuit integration step, metres of plan arc length.
    pub step_m: f64,
    /// Largest path curvature, 1/m (the robot's turning limit: 1 m radius, a small
    /// skid-steered ground robot).
    pub max_curvature_per_m: f64,
    /// Off-road threshold: the robot's centre is off the road when its lateral offset from
    /// the true centreline exceeds this, metres (half the 6 m residential carriageway of
    /// `world3d`; the sidewalks beyond it count as off-road).
    pub road_half_width_m: f64,
    /// Scans kept in the result for the report (evenly spread over the mission).
    pub report_scans: usize,
    /// Points kept per reported scan (evenly decimated).
    pub report_scan_points: usize,
}

impl Default for SteeringParams {
    fn default() -> Self {
        Self {
            enabled: true,
            every_keyframes: 2,
            labels: SteeringLabels::Forest,
            label_noise: 0.05,
            forest_road_min_probability: 0.8,
            osm_waypoint_lookahead_m: 15.0,
            path_lookahead_m: 6.0,
            splat_m: 0.3,
            max_range_m: 20.0,
            keep_occupied_m: 0.7,
            keep_occupied_dominance: 3.0,
            fill_holes_m2: 4.0,
            step_m: 0.25,
            max_curvature_per_m: 1.0,
            road_half_width_m: 3.0,
            report_scans: 4,
            report_scan_points: 1500,
        }
    }
}

impl SteeringParams {
    /// Check the parameters, naming the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        const G: &str = "steering";
        check(
            (1..=1000).contains(&self.every_keyframes),
            G,
            "every_keyframes",
            self.every_keyframes,
            "1..=1000",
        )?;
        check(
            (0.0..=0.5).contains(&self.label_noise),
            G,
            "label_noise",
            self.label_noise,
            "in [0, 0.5]",
        )?;
        check(
            self.forest_road_min_probability > 0.0 && self.forest_road_min_probability <= 1.0,
            G,
            "forest_road_min_probability",
            self.forest_road_min_probability,
            "in (0, 1]",
        )?;
        for (name, v) in [
            ("osm_waypoint_lookahead_m", self.osm_waypoint_lookahead_m),
            ("path_lookahead_m", self.path_lookahead_m),
            ("splat_m", self.splat_m),
            ("max_range_m", self.max_range_m),
            ("step_m", self.step_m),
            ("max_curvature_per_m", self.max_curvature_per_m),
            ("road_half_width_m", self.road_half_width_m),
        ] {
            check(pos(v) && v <= 1000.0, G, name, v, "finite, > 0 and ≤ 1000")?;
        }
        check(
            self.keep_occupied_m.is_finite() && (0.0..=10.0).contains(&self.keep_occupied_m),
            G,
            "keep_occupied_m",
            self.keep_occupied_m,
            "in [0, 10] m",
        )?;
        check(
            self.keep_occupied_dominance.is_finite()
                && (1.0..=1000.0).contains(&self.keep_occupied_dominance),
            G,
            "keep_occupied_dominance",
            self.keep_occupied_dominance,
            "in [1, 1000]",
        )?;
        check(
            self.fill_holes_m2.is_finite() && (0.0..=400.0).contains(&self.fill_holes_m2),
            G,
            "fill_holes_m2",
            self.fill_holes_m2,
            "in [0, 400] m²",
        )?;
        check(
            self.splat_m <= 2.0,
            G,
            "splat_m",
            self.splat_m,
            "at most 2 m",
        )?;
        check(
            self.report_scans <= 100 && self.report_scan_points <= 1_000_000,
            G,
            "report_scans",
            [self.report_scans, self.report_scan_points],
            "at most 100 scans of 1,000,000 points",
        )
    }
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            pattern: ScanPattern::Hdl64,
            descriptor: DescriptorKind::Iris,
            mid360_frames: 5,
            sensor_height_m: 1.73,
            every_keyframes: 2,
            retrieval_k: 3,
            max_icp_per_keyframe: 1,
            exclude_recent_keyframes: 30,
            cooldown_keyframes: 10,
            max_descriptor_distance: None,
            min_fitness: 0.5,
            max_rmse_m: 0.2,
            min_xy_information: 1e3,
            min_xy_ratio: 0.02,
            max_offset_m: 15.0,
            icp: IcpSettings::default(),
            covariance_floor_sigma: [0.05, 0.05, 0.005],
            true_closure_m: 5.0,
            steering: SteeringParams::default(),
            surface_odometry: true,
        }
    }
}

impl SensorParams {
    /// The descriptor-distance threshold in use.
    pub fn max_distance(&self) -> f64 {
        self.max_descriptor_distance
            .unwrap_or_else(|| self.descriptor.default_max_distance())
    }

    /// Check the parameters, naming the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        const G: &str = "sensor";
        check(
            (1..=50).contains(&self.mid360_frames),
            G,
            "mid360_frames",
            self.mid360_frames,
            "1..=50",
        )?;
        check(
            self.sensor_height_m.is_finite() && (0.1..=10.0).contains(&self.sensor_height_m),
            G,
            "sensor_height_m",
            self.sensor_height_m,
            "in [0.1, 10] m",
        )?;
        check(
            self.every_keyframes >= 1,
            G,
            "every_keyframes",
            self.every_keyframes,
            "≥ 1",
        )?;
        check(
            (1..=100).contains(&self.retrieval_k),
            G,
            "retrieval_k",
            self.retrieval_k,
            "1..=100",
        )?;
        check(
            (1..=100).contains(&self.max_icp_per_keyframe),
            G,
            "max_icp_per_keyframe",
            self.max_icp_per_keyframe,
            "1..=100",
        )?;
        check(
            self.exclude_recent_keyframes >= 1,
            G,
            "exclude_recent_keyframes",
            self.exclude_recent_keyframes,
            "≥ 1",
        )?;
        check(
            self.max_descriptor_distance
                .is_none_or(|d| d.is_finite() && (0.0..=1.0).contains(&d)),
            G,
            "max_descriptor_distance",
            self.max_descriptor_distance,
            "none, or in [0, 1]",
        )?;
        check(
            prob(self.min_fitness),
            G,
            "min_fitness",
            self.min_fitness,
            "in [0, 1]",
        )?;
        check(
            pos(self.max_rmse_m),
            G,
            "max_rmse_m",
            self.max_rmse_m,
            "finite and > 0",
        )?;
        check(
            self.min_xy_information.is_finite() && self.min_xy_information >= 0.0,
            G,
            "min_xy_information",
            self.min_xy_information,
            "finite and ≥ 0",
        )?;
        check(
            prob(self.min_xy_ratio),
            G,
            "min_xy_ratio",
            self.min_xy_ratio,
            "in [0, 1]",
        )?;
        check(
            pos(self.max_offset_m),
            G,
            "max_offset_m",
            self.max_offset_m,
            "finite and > 0",
        )?;
        check(
            self.covariance_floor_sigma
                .iter()
                .all(|s| s.is_finite() && *s >= 0.0),
            G,
            "covariance_floor_sigma",
            self.covariance_floor_sigma,
            "each finite and ≥ 0",
        )?;
        check(
            pos(self.true_closure_m),
            G,
            "true_closure_m",
            self.true_closure_m,
            "finite and > 0",
        )?;
        let i = &self.icp;
        for (name, v) in [
            ("icp.target_voxel_m", i.target_voxel_m),
            ("icp.source_voxel_m", i.source_voxel_m),
            ("icp.max_range_m", i.max_range_m),
            (
                "icp.max_correspondence_start_m",
                i.max_correspondence_start_m,
            ),
            ("icp.max_correspondence_end_m", i.max_correspondence_end_m),
            ("icp.inlier_m", i.inlier_m),
            ("icp.huber_m", i.huber_m),
        ] {
            check(pos(v), G, name, v, "finite and > 0")?;
        }
        check(
            i.target_voxel_m <= 5.0 && i.source_voxel_m <= 5.0,
            G,
            "icp.voxel_m",
            [i.target_voxel_m, i.source_voxel_m],
            "at most 5 m",
        )?;
        check(
            (3..=100).contains(&i.normal_neighbours),
            G,
            "icp.normal_neighbours",
            i.normal_neighbours,
            "3..=100",
        )?;
        check(
            (1..=1000).contains(&i.max_iterations),
            G,
            "icp.max_iterations",
            i.max_iterations,
            "1..=1000",
        )?;
        self.steering.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        MissionConfig::default().validate().unwrap();
        WorldParams::default().validate().unwrap();
    }

    #[test]
    fn first_bad_parameter_is_named() {
        let mut c = MissionConfig {
            keyframe_spacing_m: f64::NAN,
            ..Default::default()
        };
        let e = c.validate().unwrap_err();
        assert_eq!((e.group, e.name), ("mission", "keyframe_spacing_m"));
        assert_eq!(e.class(), ErrorClass::BadInput);
        c.keyframe_spacing_m = 1.0;
        c.loops.detection_probability = 1.5;
        let e = c.validate().unwrap_err();
        assert_eq!((e.group, e.name), ("loop-closure", "detection_probability"));
        assert!(e.to_string().contains("1.5"), "{e}");
        c.loops.detection_probability = 0.8;
        c.odometry.sigma_per_sqrt_m[2] = 0.0;
        assert_eq!(c.validate().unwrap_err().name, "sigma_per_sqrt_m");
        let w = WorldParams {
            hard_terrain_multiplier: 0.5,
            ..Default::default()
        };
        assert_eq!(w.validate().unwrap_err().name, "hard_terrain_multiplier");
    }

    #[test]
    fn detection_probability_falls_to_zero_at_the_radius() {
        let p = LoopClosureParams::default();
        assert_eq!(p.probability_at(0.0), 0.8);
        assert!((p.probability_at(5.0) - 0.8 * 0.75).abs() < 1e-15);
        assert_eq!(p.probability_at(10.5), 0.0);
        assert_eq!(p.probability_at(f64::NAN), 0.0);
    }

    #[test]
    fn bad_sensor_parameters_are_named() {
        let mut p = SensorParams::default();
        p.validate().unwrap();
        let c = MissionConfig {
            front_end: FrontEnd::Sensor(SensorParams {
                retrieval_k: 0,
                ..SensorParams::default()
            }),
            ..MissionConfig::default()
        };
        let e = c.validate().unwrap_err();
        assert_eq!((e.group, e.name), ("sensor", "retrieval_k"));
        assert!(e.to_string().contains("1..=100"), "{e}");
        p.icp.max_correspondence_end_m = f64::NAN;
        assert_eq!(
            p.validate().unwrap_err().name,
            "icp.max_correspondence_end_m"
        );
        p = SensorParams {
            max_descriptor_distance: Some(1.5),
            ..SensorParams::default()
        };
        assert_eq!(p.validate().unwrap_err().name, "max_descriptor_distance");
        p = SensorParams {
            min_fitness: -0.1,
            ..SensorParams::default()
        };
        assert_eq!(p.validate().unwrap_err().name, "min_fitness");
        let e = "velodyne".parse::<ScanPattern>().unwrap_err();
        assert!(e.to_string().contains("hdl64 or mid360"), "{e}");
        assert!("orb".parse::<DescriptorKind>().is_err());
        assert_eq!(
            "sc".parse::<DescriptorKind>(),
            Ok(DescriptorKind::ScanContext)
        );
    }

    #[test]
    fn front_end_reads_from_json() {
        let c: MissionConfig = serde_json::from_str(
            r#"{"front_end": {"sensor": {"pattern": "mid360", "retrieval_k": 5}}}"#,
        )
        .unwrap();
        let p = c.front_end.sensor().unwrap();
        assert_eq!((p.pattern, p.retrieval_k), (ScanPattern::Mid360, 5));
        assert_eq!(p.descriptor, DescriptorKind::Iris);
        // Files written before the front end existed read as the model.
        let old: MissionConfig = serde_json::from_str(r#"{"keyframe_spacing_m": 2.0}"#).unwrap();
        assert_eq!(old.front_end, FrontEnd::Model);
        let model: MissionConfig = serde_json::from_str(r#"{"front_end": "model"}"#).unwrap();
        assert_eq!(model.front_end, FrontEnd::Model);
    }

    #[test]
    fn front_end_survives_the_postcard_store() {
        // The experiment stores every finished mission (its config included) as postcard.
        for c in [
            MissionConfig::default(),
            MissionConfig {
                front_end: FrontEnd::Sensor(SensorParams::default()),
                ..MissionConfig::default()
            },
        ] {
            let bytes = postcard::to_stdvec(&c).unwrap();
            let back: MissionConfig = postcard::from_bytes(&bytes).unwrap();
            assert_eq!(back, c);
        }
    }

    #[test]
    fn serialised_names_are_stable() {
        // results.json files written before the move must still read.
        let j = serde_json::to_value(MissionConfig::default()).unwrap();
        for k in [
            "keyframe_spacing_m",
            "speed_mps",
            "odometry",
            "loops",
            "prior_sigma",
            "max_travel_factor",
            "max_replans",
        ] {
            assert!(j.get(k).is_some(), "{k}");
        }
        let back: MissionConfig = serde_json::from_value(j).unwrap();
        assert_eq!(back, MissionConfig::default());
    }
}
