//! `osm-alc node`: the ROS 2 node on rmw_zenoh (arguments and logic in the `osm-alc-node`
//! crate, feature `cli`). It is part of the binary when it is built with the `ros2` feature
//! (`cargo build --release --features ros2`), which brings in the Zenoh tree; the default build
//! leaves it out and says so when the command is used.

use super::Output;

#[cfg(feature = "ros2")]
pub use osm_alc_node::cli::Args;

/// The arguments of `osm-alc node` in a build without the `ros2` feature: accepted, so that
/// the command can say how to get it.
#[cfg(not(feature = "ros2"))]
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The node's arguments (see docs/ros2.md).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub args: Vec<String>,
}

/// The error of a ROS 2 command in a build without the `ros2` feature.
#[cfg(not(feature = "ros2"))]
pub fn not_built(what: &str) -> anyhow::Error {
    anyhow::anyhow!(
        "`osm-alc {what}` needs the ROS 2 node, which this binary was built without; \
         build it with `cargo build --release --features ros2` (see docs/ros2.md)"
    )
}

/// Run `osm-alc node`.
#[cfg(feature = "ros2")]
pub fn run(a: Args, out: Output) -> anyhow::Result<()> {
    use anyhow::Context;
    use osm_alc_node::cli;
    let opts = cli::options(&a)?;
    let summary = cli::run(&opts)
        .with_context(|| format!("running the node on {}", opts.params.map.display()))?;
    out.emit(&summary, || cli::human(&summary))
}

/// Run `osm-alc node` in a build without the `ros2` feature: a clear error.
#[cfg(not(feature = "ros2"))]
pub fn run(_a: Args, _out: Output) -> anyhow::Result<()> {
    Err(not_built("node"))
}

/// `osm-alc simulate --via-zenoh`: the simulator as the robot of a running `osm-alc node`.
#[cfg(feature = "ros2")]
pub fn simulate_via_zenoh(v: osm_alc_node::cli::ViaZenoh, out: Output) -> anyhow::Result<()> {
    use anyhow::Context;
    use osm_alc_node::cli;
    let run = cli::simulate_via_zenoh(&v)
        .with_context(|| format!("simulating through the node at {}", v.endpoint))?;
    out.emit(&run, || cli::via_human(&v, &run))
}
