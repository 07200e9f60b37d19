//! `--front-end` and the sensor front end's options, shared by `simulate`, `experiment` and
//! `demo`.

/// Loop-closure front end options.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct FrontEndArgs {
    /// Loop-closure front end: `model` (the detection-probability model, default) or
    /// `sensor` (LiDAR over the 3-D world from the map, place recognition, ICP; docs/sim.md).
    #[arg(long, value_name = "model|sensor")]
    pub front_end: Option<String>,
    /// Sensor front end: scan pattern `hdl64` (default) or `mid360`.
    #[arg(long, value_name = "hdl64|mid360")]
    pub scan_pattern: Option<String>,
    /// Sensor front end: place descriptor `iris` (default) or `scancontext`.
    #[arg(long, value_name = "iris|scancontext")]
    pub descriptor: Option<String>,
    /// Sensor front end: candidates retrieved per keyframe (default 3).
    #[arg(long)]
    pub retrieval_k: Option<usize>,
    /// Sensor front end: largest descriptor distance of a candidate worth verifying
    /// (default: 0.38 for iris, 0.42 for scancontext).
    #[arg(long)]
    pub max_descriptor_distance: Option<f64>,
    /// Sensor front end: terrain and guidance steer the robot along the true road (`on`,
    /// default) or it drives the true centreline (`off`); docs/sim.md.
    #[arg(long, value_name = "on|off")]
    pub steering: Option<String>,
    /// Sensor front end: a guidance frame (scan → grid → waypoint) every N keyframes
    /// (default 2).
    #[arg(long, value_name = "N")]
    pub steering_every: Option<usize>,
    /// Sensor front end: where the guidance grid's point labels come from: `truth` (the ray
    /// caster's, with --label-noise) or `forest` (default: the terrain forest on the fused
    /// voxel sub-map, trained on another world; docs/sim.md).
    #[arg(long, value_name = "truth|forest")]
    pub steering_labels: Option<String>,
    /// Sensor front end: probability that a scan point's label is replaced by another class
    /// before it feeds the guidance grid, in [0, 0.5] (default 0.05).
    #[arg(long, value_name = "P")]
    pub label_noise: Option<f64>,
}

impl FrontEndArgs {
    /// The front end these options select, starting from `current` (a config file's).
    pub fn resolve(
        &self,
        current: &sim::mission::FrontEnd,
    ) -> anyhow::Result<sim::mission::FrontEnd> {
        let fe = mission_engine::mission::front_end_from(
            current,
            self.front_end.as_deref(),
            self.scan_pattern.as_deref(),
            self.descriptor.as_deref(),
            self.retrieval_k,
            self.max_descriptor_distance,
        )?;
        Ok(mission_engine::mission::steering_from(
            fe,
            self.steering.as_deref(),
            self.steering_every,
            self.steering_labels.as_deref(),
            self.label_noise,
        )?)
    }
}
