//! The node on the middleware: Zenoh callbacks decode and check every sample (the
//! message-handling path) and queue it; one worker thread runs the [`Engine`] — pose graph,
//! strategy, re-planning — and publishes what it returns, so a re-plan never blocks the
//! reception of messages (they wait in a bounded queue of 10 000; beyond that they are
//! counted as dropped).

use crate::engine::{Engine, Input, Output};
use crate::params::NodeParams;
use crate::{Error, Result};
use arcroute::Route;
use planner::global::{GlobalSearchParams, SearchKind};
use reliability::{OdometryNoise, RouteGraphParams};
use roadgraph::RoadGraph;
use ros2_msgs::*;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, RecvTimeoutError, SyncSender};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh_ros2::names::Qos;
use zenoh_ros2::{Connection, NodeName, RawSample, RosNode};

/// Load the map and compute the global plan as `osm-alc plan` does with the same settings
/// (`plan: search`: its default noise model, loop weight 100, batch 8192) or as
/// `osm-alc simulate --plan cpp` does (`plan: cpp`). The map and start node go through the
/// application layer, so every command reads them alike.
pub fn load_plan(p: &NodeParams) -> Result<(RoadGraph, Route)> {
    let mut input = mission_engine::input::MapInput::new(mission_engine::input::MapSpec {
        file: p.map.clone(),
        bbox: None,
    });
    input.options.profile = p.profile.clone();
    let g = input.load_roads()?.graph;
    let start: mission_engine::StartNode = p.start.parse()?;
    let start = start.resolve(&g)?;
    if p.plan == "cpp" {
        let route = mission_engine::plan::cpp_plan(&g, start)?.route;
        return Ok((g, route));
    }
    let search: SearchKind = p.plan_search.parse().map_err(|e| Error::Param {
        what: format!("plan_search: {e}"),
    })?;
    let params = GlobalSearchParams {
        attempts: p.plan_attempts,
        seed: p.plan_seed,
        search,
        route_graph: RouteGraphParams {
            odometry: OdometryNoise::PerMetre {
                sigma_xy_m: 0.02,
                sigma_yaw_rad: 0.002,
            },
            loop_weight: 100.0,
            keyframe_spacing_m: None,
            ..Default::default()
        },
        batch: 8192,
        ..Default::default()
    };
    let plan = planner::global::search(&g, start, &params)?;
    Ok((g, plan.route))
}

/// How to run the node.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Parameters.
    pub params: NodeParams,
    /// Zenoh connection.
    pub connection: Connection,
    /// Also record every input and output to this MCAP file.
    pub record: Option<PathBuf>,
    /// Stop after this long (for tests and measurements; default: until `stop`).
    pub max_runtime: Option<Duration>,
}

/// Where the time of one re-plan went on the node (wall clock), from the `/odom` sample whose
/// keyframe triggered it to the new `Path` handed to Zenoh. Seconds unless named otherwise;
/// the stages follow one another without gaps.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReplanTiming {
    /// The triggering input's stamp (the `Path`'s stamp), ns.
    pub stamp_ns: u64,
    /// When the sample reached the node's Zenoh callback, ns since the Unix epoch.
    pub received_unix_ns: u64,
    /// Callback (decode and checks) → the worker takes the sample from the queue.
    pub queue_s: f64,
    /// The keyframe before the decision: pose graph, waiting closures, covariance, state.
    pub update_s: f64,
    /// The strategy's decision (the re-plan itself).
    pub decide_s: f64,
    /// Decision → outputs built (event JSON, `Path` poses).
    pub outputs_s: f64,
    /// Outputs built → the `Path` encoded (CDR), the outputs before it published.
    pub encode_s: f64,
    /// The `Path` recorded (if recording) and handed to Zenoh (`put`).
    pub publish_s: f64,
    /// When that `put` returned, ns since the Unix epoch.
    pub published_unix_ns: u64,
}

/// Now, ns since the Unix epoch (0 before it).
pub fn unix_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
        .unwrap_or(0)
}

/// What a run did.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct RunSummary {
    /// Keyframes created.
    pub keyframes: usize,
    /// Re-plans published.
    pub replans: usize,
    /// Loop closures added to the pose graph.
    pub loop_closures: usize,
    /// Point clouds accepted.
    pub clouds: u64,
    /// Bad inputs by kind.
    pub bad_inputs: std::collections::BTreeMap<String, u64>,
    /// Messages dropped because the queue was full.
    pub dropped: u64,
    /// Messages recorded, if recording.
    pub recorded: u64,
    /// Per re-plan, where its time went.
    pub replan_timings: Vec<ReplanTiming>,
}

/// A decoded sample on the queue: the input, its CDR bytes and topic (for the recording), and
/// when the callback got it (monotonic and Unix ns).
type Queued = (Input, Vec<u8>, String, (Instant, u64));

fn decode<T: Message>(s: &RawSample, wrap: fn(T) -> Input) -> Input {
    if !s.is::<T>() {
        return Input::Bad {
            topic: s.topic.clone(),
            kind: "wrong_type",
            detail: format!(
                "{} {} published, {} expected",
                s.dds_type,
                s.type_hash,
                T::TYPE
            ),
        };
    }
    match T::decode(&s.payload) {
        Ok(m) => wrap(m),
        Err(e) => Input::Bad {
            topic: s.topic.clone(),
            kind: "malformed_cdr",
            detail: e.to_string(),
        },
    }
}

/// Run the node until `stop` is set (or `max_runtime` passes).
pub fn run(opts: &RunOptions, stop: Arc<AtomicBool>) -> Result<RunSummary> {
    opts.params.validate()?;
    let (graph, plan) = load_plan(&opts.params)?;
    run_engine(Engine::new(graph, plan, opts.params.clone())?, opts, stop)
}

/// Run a prepared engine (its parameters are `opts.params`) until `stop` is set.
pub fn run_engine(
    mut engine: Engine,
    opts: &RunOptions,
    stop: Arc<AtomicBool>,
) -> Result<RunSummary> {
    let p = &opts.params;
    // Before the node appears: the first re-plan then costs no more than the later ones.
    engine.prepare()?;
    let node = RosNode::open(
        &opts.connection,
        NodeName {
            domain_id: p.domain_id,
            namespace: p.namespace.clone(),
            name: p.node_name.clone(),
        },
    )?;
    let t = &p.topics;
    let latched = Qos::latched();
    let pub_path = node.publisher::<Path>(&t.global_path, latched)?;
    let pub_goal = node.publisher::<PoseStamped>(&t.goal, Qos::default())?;
    let pub_unc = node.publisher::<Float64>(&t.uncertainty, Qos::default())?;
    let pub_ev = node.publisher::<StringMsg>(
        &t.events,
        Qos {
            depth: 100,
            ..Qos::default()
        },
    )?;
    let pub_graph = node.publisher::<MarkerArray>(&t.road_graph, latched)?;

    let (tx, rx) = sync_channel::<Queued>(10_000);
    let dropped = Arc::new(AtomicU64::new(0));
    let mut subs = Vec::new();
    macro_rules! sub {
        ($topic:expr, $ty:ty, $variant:path, $qos:expr) => {{
            let tx: SyncSender<Queued> = tx.clone();
            let dropped = dropped.clone();
            subs.push(
                node.subscribe($topic, <$ty>::TYPE, $qos, move |s: RawSample| {
                    let received = (Instant::now(), unix_ns());
                    let input = decode::<$ty>(&s, $variant);
                    if tx.try_send((input, s.payload, s.topic, received)).is_err() {
                        dropped.fetch_add(1, Ordering::Relaxed);
                    }
                })?,
            );
        }};
    }
    sub!(&t.odom, Odometry, Input::Odom, Qos::default());
    sub!(
        &t.slam_pose,
        PoseWithCovarianceStamped,
        Input::SlamPose,
        Qos::default()
    );
    sub!(&t.loop_closure, LoopClosure, Input::Loop, Qos::default());
    sub!(&t.gps, NavSatFix, Input::Gps, Qos::sensor_data());
    sub!(&t.points, PointCloud2, Input::Points, Qos::sensor_data());
    drop(tx);

    let mut rec = match &opts.record {
        Some(path) => Some(recording::Recorder::create(path)?),
        None => None,
    };
    // Returns when the Path (if any) was encoded and when its put returned.
    let publish = |outs: Vec<Output>,
                   rec: &mut Option<recording::Recorder>|
     -> Result<Option<(Instant, Instant)>> {
        let mut path_clock = None;
        for o in outs {
            let (topic, ty, stamp, cdr) = match &o {
                Output::Path(m) => (
                    &t.global_path,
                    Path::TYPE,
                    m.header.stamp.as_nanos(),
                    m.encode(),
                ),
                Output::Goal(m) => (
                    &t.goal,
                    PoseStamped::TYPE,
                    m.header.stamp.as_nanos(),
                    m.encode(),
                ),
                Output::Uncertainty(m, s) => (&t.uncertainty, Float64::TYPE, *s, m.encode()),
                Output::Event(m, s) => (&t.events, StringMsg::TYPE, *s, m.encode()),
                Output::Markers(m) => (&t.road_graph, MarkerArray::TYPE, 0, m.encode()),
                Output::Estimate(m) => {
                    if let Some(r) = rec.as_mut() {
                        r.write("/osm_alc/estimate", m.header.stamp.as_nanos(), m)?;
                    }
                    continue;
                }
            };
            let encoded = Instant::now();
            if let Some(r) = rec.as_mut() {
                r.write_raw(topic, ty, stamp, &cdr)?;
            }
            match &o {
                Output::Path(_) => {
                    pub_path.publish_cdr(cdr)?;
                    path_clock = Some((encoded, Instant::now()));
                }
                Output::Goal(_) => pub_goal.publish_cdr(cdr)?,
                Output::Uncertainty(..) => pub_unc.publish_cdr(cdr)?,
                Output::Event(..) => pub_ev.publish_cdr(cdr)?,
                Output::Markers(_) => pub_graph.publish_cdr(cdr)?,
                Output::Estimate(_) => {}
            }
        }
        Ok(path_clock)
    };
    publish(engine.start(), &mut rec)?;
    let mut replan_timings = Vec::new();
    let t0 = std::time::Instant::now();
    loop {
        if stop.load(Ordering::Relaxed) || opts.max_runtime.is_some_and(|m| t0.elapsed() >= m) {
            break;
        }
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok((input, payload, topic, (received, received_unix_ns))) => {
                let taken = Instant::now();
                if let Some(r) = rec.as_mut() {
                    let ty = match &input {
                        Input::Odom(_) => Some(Odometry::TYPE),
                        Input::SlamPose(_) => Some(PoseWithCovarianceStamped::TYPE),
                        Input::Loop(_) => Some(LoopClosure::TYPE),
                        Input::Gps(_) => Some(NavSatFix::TYPE),
                        Input::Points(_) => Some(PointCloud2::TYPE),
                        Input::Bad { .. } => None,
                    };
                    if let Some(ty) = ty {
                        let stamp = engine_stamp(&input);
                        r.write_raw(&topic, ty, stamp, &payload)?;
                    }
                }
                let stamp_ns = engine_stamp(&input);
                let outs = engine.handle(input);
                let built = Instant::now();
                let clock = engine.take_replan_clock();
                let path_clock = publish(outs, &mut rec)?;
                if let (Some((d0, d1)), Some((encoded, sent))) = (clock, path_clock) {
                    let s = |a: Instant, b: Instant| (b - a).as_secs_f64();
                    replan_timings.push(ReplanTiming {
                        stamp_ns,
                        received_unix_ns,
                        queue_s: s(received, taken),
                        update_s: s(taken, d0),
                        decide_s: s(d0, d1),
                        outputs_s: s(d1, built),
                        encode_s: s(built, encoded),
                        publish_s: s(encoded, sent),
                        published_unix_ns: unix_ns(),
                    });
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
    }
    drop(subs);
    let recorded = match rec {
        Some(r) => r.finish()?.topics.values().map(|v| v.1).sum(),
        None => 0,
    };
    Ok(RunSummary {
        keyframes: engine.keyframes(),
        replans: engine.replans(),
        loop_closures: engine.loop_closures(),
        clouds: engine.clouds(),
        bad_inputs: engine.counters().clone(),
        dropped: dropped.load(Ordering::Relaxed),
        recorded,
        replan_timings,
    })
}

fn engine_stamp(i: &Input) -> u64 {
    match i {
        Input::Odom(m) => m.header.stamp.as_nanos(),
        Input::SlamPose(m) => m.header.stamp.as_nanos(),
        Input::Loop(m) => m.header.stamp.as_nanos(),
        Input::Gps(m) => m.header.stamp.as_nanos(),
        Input::Points(m) => m.header.stamp.as_nanos(),
        Input::Bad { .. } => 0,
    }
}
