//! The simulator as the robot (`osm-alc simulate --via-zenoh`): world, robot, odometry and
//! loop-closure detection run here, exactly as in [`sim::mission::run_mission`] (both draw
//! from [`sim::robot::Sensors`], so the same seed gives the same measurements), and every
//! decision comes from a running `osm-alc node` through its topics only.
//!
//! Per keyframe `k` (stamp = mission time, `travelled_m / speed_mps`):
//! 1. publish the loop closure detected at `k` (if any) on the loop-closure topic, then the
//!    dead-reckoned pose on `/odom` (`nav_msgs/Odometry`, odometry frame = map frame, pose
//!    variance = the sum of the increments' variances, ROS order x, y, z, rotX, rotY, rotZ);
//! 2. wait for the node's `/osm_alc/goal` stamped `k` — the node publishes it last for every
//!    keyframe, after its decision — collecting `/osm_alc/events` on the way; a `replan`
//!    event carries the new rest of the plan, which the robot then follows (the `Path` on
//!    `/osm_alc/global_path` shows the same route as poses);
//! 3. drive `keyframe_spacing_m` along the plan.
//!
//! Stepping on message receipt, never on wall time, makes the run deterministic: the same
//! seed gives the same route, re-plans and loop closures as the in-process mission, when the
//! node runs with `keyframe_per_message` and `odom_frame_is_map` (`osm-alc node --simulator`)
//! on the same map, start node and plan.

use crate::params::Topics;
use crate::{topics, Error, Result};
use alc_types::Pose2;
use arcroute::Route;
use roadgraph::RoadGraph;
use ros2_msgs::*;
use serde::Serialize;
use sim::mission::MissionConfig;
use sim::robot::{Robot, Sensors};
use sim::world::World;
use std::path::PathBuf;
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh_ros2::names::Qos;
use zenoh_ros2::{Connection, NodeName, RawSample, RosNode};

/// How the simulated robot reaches the node.
#[derive(Debug, Clone)]
pub struct RobotOptions {
    /// Zenoh connection of the robot's session.
    pub connection: Connection,
    /// ROS domain id.
    pub domain_id: u32,
    /// The node's topics (as remapped there).
    pub topics: Topics,
    /// Longest wait for the node (its appearance, and each keyframe's answer).
    pub timeout: Duration,
    /// Record what the robot sent and received, with ground truth, to this MCAP file.
    pub record: Option<PathBuf>,
}

impl Default for RobotOptions {
    fn default() -> Self {
        Self {
            connection: Connection::default(),
            domain_id: 0,
            topics: Topics::default(),
            timeout: Duration::from_secs(60),
            record: None,
        }
    }
}

/// One re-plan the node sent.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RemoteReplan {
    /// Keyframe at which the node decided.
    pub keyframe: usize,
    /// The node the new route starts at.
    pub next_node: alc_types::NodeIx,
    /// The loop target, if any.
    pub loop_target: Option<usize>,
    /// Length of the new rest of the plan, metres.
    pub new_remaining_m: f64,
}

/// What a mission through the middleware did.
#[derive(Debug, Clone, Serialize)]
pub struct RobotRun {
    /// Keyframes driven (keyframe 0 included).
    pub keyframes: usize,
    /// The route driven (nodes in order).
    pub executed_nodes: Vec<alc_types::NodeIx>,
    /// Road distance driven, metres.
    pub travelled_m: f64,
    /// Re-plans, in order.
    pub replans: Vec<RemoteReplan>,
    /// Loop closures sent (from, to keyframe).
    pub loop_closures: Vec<(usize, usize)>,
    /// Stopped by the travel cap (`max_travel_factor`).
    pub truncated: bool,
    /// Events the node published, decoded (JSON).
    pub events: usize,
    /// Wall time per keyframe round trip (odometry out → goal in), seconds: mean and max.
    pub round_trip_mean_s: f64,
    /// Longest round trip, seconds.
    pub round_trip_max_s: f64,
    /// Per re-plan: when the triggering `/odom` went out and the new `Path` came in.
    pub replan_latency: Vec<ReplanLatency>,
}

/// One re-plan's latency as the robot sees it (wall clock).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReplanLatency {
    /// The keyframe's stamp (of the `/odom` and of the `Path`), ns.
    pub stamp_ns: u64,
    /// When the `/odom` was handed to Zenoh, ns since the Unix epoch.
    pub odom_sent_unix_ns: u64,
    /// When the `Path` arrived, ns since the Unix epoch.
    pub path_received_unix_ns: u64,
    /// `/odom` handed to Zenoh → `Path` received, seconds.
    pub latency_s: f64,
}

enum Heard {
    Goal(PoseStamped),
    Event(String),
    Path(Path),
    Uncertainty(f64),
}

fn stamp_ns(travelled_m: f64, speed_mps: f64, prev: Option<u64>) -> u64 {
    let ns = (travelled_m / speed_mps * 1e9).round().max(0.0) as u64;
    match prev {
        Some(p) if ns <= p => p + 1,
        _ => ns,
    }
}

fn odometry_msg(p: Pose2, var: [f64; 3], stamp: u64) -> Odometry {
    let cov = [[var[0], 0.0, 0.0], [0.0, var[1], 0.0], [0.0, 0.0, var[2]]];
    let mut m = topics::odometry(p.to_array(), &cov, Time::from_nanos(stamp), "map");
    // Unobserved z, rotX, rotY: zero (the node reads x, y, rotZ only).
    for i in [14, 21, 28] {
        m.pose.covariance.0[i] = 0.0;
    }
    m
}

/// Wait until the node's subscriptions on `odom` and `loop` are visible (liveliness).
fn wait_for_node(node: &RosNode, domain: u32, t: &Topics, timeout: Duration) -> Result<()> {
    let needles = [
        zenoh_ros2::names::mangle(&zenoh_ros2::names::qualify(&t.odom, "/")?),
        zenoh_ros2::names::mangle(&zenoh_ros2::names::qualify(&t.loop_closure, "/")?),
    ];
    let t0 = Instant::now();
    loop {
        let replies = node
            .session()
            .liveliness()
            .get(format!("@ros2_lv/{domain}/**"))
            .timeout(Duration::from_millis(500))
            .wait()
            .map_err(|source| zenoh_ros2::Error::Zenoh {
                what: "querying liveliness tokens".into(),
                source,
            })?;
        let mut seen = [false; 2];
        while let Ok(r) = replies.recv() {
            if let Ok(s) = r.result() {
                let key = s.key_expr().as_str();
                if let Ok(e) = zenoh_ros2::names::Entity::parse(key) {
                    if e.kind == zenoh_ros2::names::EntityKind::Subscription {
                        let topic = e.topic.as_ref().map(|x| zenoh_ros2::names::mangle(&x.0));
                        for (i, n) in needles.iter().enumerate() {
                            seen[i] |= topic.as_deref() == Some(n.as_str());
                        }
                    }
                }
            }
        }
        if seen.iter().all(|s| *s) {
            return Ok(());
        }
        if t0.elapsed() > timeout {
            return Err(Error::Remote {
                what: format!(
                    "no node subscribes to {} and {} after {:.0} s",
                    t.odom,
                    t.loop_closure,
                    timeout.as_secs_f64()
                ),
            });
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Run a mission on `graph` in `world` following `plan`, with the decisions of the node.
pub fn run_robot(
    graph: &RoadGraph,
    world: &World,
    plan: &Route,
    config: &MissionConfig,
    seed: u64,
    opts: &RobotOptions,
) -> Result<RobotRun> {
    config.validate().map_err(sim::Error::from)?;
    let node = RosNode::open(
        &opts.connection,
        NodeName {
            domain_id: opts.domain_id,
            namespace: "/".into(),
            name: "osm_alc_simulator".into(),
        },
    )?;
    let t = &opts.topics;
    let pub_odom = node.publisher::<Odometry>(&t.odom, Qos::default())?;
    let pub_loop = node.publisher::<LoopClosure>(&t.loop_closure, Qos::default())?;
    let (tx, rx) = channel::<Heard>();
    let mut subs = Vec::new();
    {
        let tx = tx.clone();
        subs.push(node.subscribe(
            &t.goal,
            PoseStamped::TYPE,
            Qos::default(),
            move |s: RawSample| {
                if let Ok(m) = PoseStamped::decode(&s.payload) {
                    let _ = tx.send(Heard::Goal(m));
                }
            },
        )?);
    }
    {
        let tx = tx.clone();
        let qos = Qos {
            depth: 100,
            ..Qos::default()
        };
        subs.push(
            node.subscribe(&t.events, StringMsg::TYPE, qos, move |s: RawSample| {
                if let Ok(m) = StringMsg::decode(&s.payload) {
                    let _ = tx.send(Heard::Event(m.data));
                }
            })?,
        );
    }
    {
        let tx = tx.clone();
        subs.push(node.subscribe(
            &t.global_path,
            Path::TYPE,
            Qos::latched(),
            move |s: RawSample| {
                if let Ok(m) = Path::decode(&s.payload) {
                    let _ = tx.send(Heard::Path(m));
                }
            },
        )?);
    }
    {
        let tx = tx.clone();
        subs.push(node.subscribe(
            &t.uncertainty,
            Float64::TYPE,
            Qos::default(),
            move |s: RawSample| {
                if let Ok(m) = Float64::decode(&s.payload) {
                    let _ = tx.send(Heard::Uncertainty(m.data));
                }
            },
        )?);
    }
    drop(tx);
    wait_for_node(&node, opts.domain_id, t, opts.timeout)?;
    check_plan(&rx, graph, plan, opts.timeout)?;
    let mut rec = match &opts.record {
        Some(p) => Some(recording::Recorder::create(p)?),
        None => None,
    };
    if let Some(r) = rec.as_mut() {
        r.write(
            "/osm_alc/road_graph",
            0,
            &topics::road_markers(graph, Time::default(), "map"),
        )?;
    }

    let mut robot = Robot::new(graph, plan.clone())?;
    let d = config.keyframe_spacing_m;
    let travel_cap = config.max_travel_factor * plan.length_m + 500.0;
    let loop_cov = config.loops.covariance();
    let mut sensors = Sensors::new(&robot, graph, world, config, seed)?;
    let mut true_prev = sensors.true_pose();
    let mut odom = true_prev;
    let mut var = [0.0; 3];
    let mut stamps: Vec<u64> = vec![0];
    let mut detection = None;
    let mut run = RobotRun {
        keyframes: 1,
        executed_nodes: Vec::new(),
        travelled_m: 0.0,
        replans: Vec::new(),
        loop_closures: Vec::new(),
        truncated: false,
        events: 0,
        round_trip_mean_s: 0.0,
        round_trip_max_s: 0.0,
        replan_latency: Vec::new(),
    };
    let mut rt_total = 0.0;
    let mut true_path = vec![true_prev];
    loop {
        let k = stamps.len() - 1;
        let stamp = stamps[k];
        let t_send = Instant::now();
        if let Some(det) = detection.take() {
            let det: sim::loops::Detection = det;
            let m = LoopClosure {
                header: Header {
                    stamp: Time::from_nanos(stamp),
                    frame_id: "map".into(),
                },
                from_stamp: Time::from_nanos(stamps[det.from]),
                to_stamp: Time::from_nanos(stamps[det.to]),
                relative_pose: PoseWithCovariance {
                    pose: Pose::from_se2(det.measured.to_array(), 0.0),
                    covariance: Cov6::from_se2(&loop_cov.0, 0.0),
                },
            };
            if let Some(r) = rec.as_mut() {
                r.write(&t.loop_closure, stamp, &m)?;
            }
            pub_loop.publish(&m)?;
            run.loop_closures.push((det.from, det.to));
        }
        let m = odometry_msg(odom, var, stamp);
        if let Some(r) = rec.as_mut() {
            r.write(&t.odom, stamp, &m)?;
            let truth = topics::odometry(
                true_prev.to_array(),
                &[[0.0; 3]; 3],
                Time::from_nanos(stamp),
                "map",
            );
            r.write("/ground_truth/odom", stamp, &truth)?;
        }
        let sent = (Instant::now(), crate::run::unix_ns());
        pub_odom.publish(&m)?;
        let replan = await_answer(&rx, stamp, k, sent, opts.timeout, &mut run, rec.as_mut(), t)?;
        let rt = t_send.elapsed().as_secs_f64();
        rt_total += rt;
        run.round_trip_max_s = run.round_trip_max_s.max(rt);

        if robot.step_index() >= robot.plan().steps.len() {
            break;
        }
        if robot.travelled_m() > travel_cap {
            run.truncated = true;
            break;
        }
        if let Some((route, rp)) = replan {
            robot
                .replace_remaining(graph, &route)
                .map_err(|e| Error::Remote {
                    what: format!("the node's re-plan at keyframe {k} is not drivable: {e}"),
                })?;
            run.replans.push(RemoteReplan {
                next_node: robot.next_node(),
                ..rp
            });
        }
        let adv = robot.advance(graph, d);
        if adv.moved_m <= 1e-9 {
            break;
        }
        let sensed = sensors.keyframe(&robot, graph, world, config, adv.moved_m);
        let true_k = sensed.true_pose;
        detection = sensed.detection;
        odom = odom.compose(&sensed.odometry);
        var = [0, 1, 2].map(|i| var[i] + sensed.odometry_var[i]);
        stamps.push(stamp_ns(
            robot.travelled_m(),
            config.speed_mps,
            stamps.last().copied(),
        ));
        true_prev = true_k;
        true_path.push(true_k);
    }
    run.keyframes = stamps.len();
    run.executed_nodes = robot.traversed(graph).nodes;
    run.travelled_m = robot.travelled_m();
    run.round_trip_mean_s = rt_total / stamps.len() as f64;
    drop(subs);
    if let Some(mut r) = rec {
        let end = *stamps.last().unwrap_or(&0);
        let header = Header {
            stamp: Time::from_nanos(end),
            frame_id: "map".into(),
        };
        let truth = Path {
            header: header.clone(),
            poses: true_path
                .iter()
                .map(|p| PoseStamped {
                    header: header.clone(),
                    pose: Pose::from_se2(p.to_array(), 0.0),
                })
                .collect(),
        };
        r.write("/ground_truth/path", end, &truth)?;
        r.finish()?;
    }
    Ok(run)
}

/// The node's latched first Path must be our plan (same map, start node and plan kind).
fn check_plan(
    rx: &Receiver<Heard>,
    graph: &RoadGraph,
    plan: &Route,
    timeout: Duration,
) -> Result<()> {
    let want = topics::route_points(graph, plan);
    let deadline = Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(Heard::Path(p)) => {
                let same = p.poses.len() == want.len()
                    && p.poses.iter().zip(&want).all(|(a, b)| {
                        (a.pose.position.x - b[0]).hypot(a.pose.position.y - b[1]) < 1e-6
                    });
                return if same {
                    Ok(())
                } else {
                    Err(Error::Remote {
                        what: format!(
                            "the node follows another plan ({} poses, ours {}): give it the \
                             same map, --start and --plan",
                            p.poses.len(),
                            want.len()
                        ),
                    })
                };
            }
            Ok(_) => {}
            Err(_) => {
                return Err(Error::Remote {
                    what: "the node published no global path".into(),
                })
            }
        }
    }
}

/// Wait for keyframe `k`'s goal (its `/odom` was sent at `sent`: monotonic, Unix ns); return
/// the re-plan decided at `k`, if any.
#[allow(clippy::too_many_arguments)]
fn await_answer(
    rx: &Receiver<Heard>,
    stamp: u64,
    k: usize,
    sent: (Instant, u64),
    timeout: Duration,
    run: &mut RobotRun,
    mut rec: Option<&mut recording::Recorder>,
    t: &Topics,
) -> Result<Option<(Route, RemoteReplan)>> {
    let deadline = Instant::now() + timeout;
    let mut replan = None;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let heard = match rx.recv_timeout(left) {
            Ok(h) => h,
            Err(RecvTimeoutError::Timeout) => {
                return Err(Error::Remote {
                    what: format!(
                        "no goal from the node for keyframe {k} within {:.0} s",
                        timeout.as_secs_f64()
                    ),
                })
            }
            Err(RecvTimeoutError::Disconnected) => {
                return Err(Error::Remote {
                    what: "the subscriptions closed".into(),
                })
            }
        };
        match heard {
            Heard::Goal(g) => {
                if let Some(r) = rec.as_deref_mut() {
                    r.write(&t.goal, stamp, &g)?;
                }
                if g.header.stamp.as_nanos() == stamp {
                    return Ok(replan);
                }
            }
            Heard::Path(p) => {
                if p.header.stamp.as_nanos() == stamp && replan.is_some() {
                    run.replan_latency.push(ReplanLatency {
                        stamp_ns: stamp,
                        odom_sent_unix_ns: sent.1,
                        path_received_unix_ns: crate::run::unix_ns(),
                        latency_s: sent.0.elapsed().as_secs_f64(),
                    });
                }
                if let Some(r) = rec.as_deref_mut() {
                    r.write(&t.global_path, p.header.stamp.as_nanos(), &p)?;
                }
            }
            Heard::Uncertainty(u) => {
                if let Some(r) = rec.as_deref_mut() {
                    r.write(&t.uncertainty, stamp, &Float64 { data: u })?;
                }
            }
            Heard::Event(text) => {
                run.events += 1;
                if let Some(r) = rec.as_deref_mut() {
                    r.write(&t.events, stamp, &StringMsg { data: text.clone() })?;
                }
                let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
                if v["event"] == "replan" && v["keyframe"].as_u64() == Some(k as u64) {
                    let route: Route =
                        serde_json::from_value(v["route"].clone()).map_err(|e| Error::Remote {
                            what: format!("re-plan event at keyframe {k}: {e}"),
                        })?;
                    let rp = RemoteReplan {
                        keyframe: k,
                        next_node: alc_types::NodeIx(v["next_node"].as_u64().unwrap_or(0) as usize),
                        loop_target: v["chosen_target"].as_u64().map(|x| x as usize),
                        new_remaining_m: route.length_m,
                    };
                    replan = Some((route, rp));
                }
            }
        }
    }
}
