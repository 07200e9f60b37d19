//! Real-time figures of `osm-alc node` (docs/ros2.md, "Real time"):
//!
//! ```text
//! cargo bench -p osm-alc-node --bench node            # both parts, the 134-node map
//! OSM_ALC_NODE_BENCH_SECONDS=30 cargo bench -p osm-alc-node --bench node
//! OSM_ALC_NODE_BENCH_MAP=synthetic:1:134 cargo bench -p osm-alc-node --bench node   # another map
//! ```
//!
//! A Zenoh router runs in this process on 127.0.0.1 (free port, no multicast); the node runs
//! as a child process (this binary again), so its CPU time (`/proc/PID/stat` utime + stime)
//! and peak resident memory (`VmHWM`) are its own. The child stops when its stdin closes and
//! prints its run summary (with the per-re-plan timings) as JSON on stdout.
//!
//! 1. **Fastest**: the simulator as the robot (`osm-alc simulate --via-zenoh`) on a
//!    134-node synthetic city with the `paper` strategy, stepping on message receipt:
//!    keyframe round trip; latency from the triggering `/odom` to the new `Path` (median,
//!    95th percentile, max) and where it goes (Zenoh in, queue, keyframe update, decision,
//!    outputs, encoding, publishing, Zenoh out); node CPU and peak memory.
//! 2. **Real time**: `/odom` at 100 Hz and a 10 000-point `/points` cloud at 10 Hz, driving
//!    the plan at 1 m/s for `OSM_ALC_NODE_BENCH_SECONDS` (default 30 s): node CPU share and
//!    peak memory.

use osm_alc_node::params::NodeParams;
use osm_alc_node::robot::{run_robot, RobotOptions};
use osm_alc_node::run::{load_plan, run, RunOptions, RunSummary};
use ros2_msgs::*;
use sim::mission::MissionConfig;
use sim::world::{World, WorldParams};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh_ros2::names::Qos;
use zenoh_ros2::{Connection, Mode, NodeName, RosNode};

/// The default map: a synthetic city of 134 road-graph nodes and 212 edges (the issue's size).
const MAP: &str = "synthetic:80:110";
const CHILD: &str = "OSM_ALC_NODE_BENCH_CHILD";

fn map() -> String {
    std::env::var("OSM_ALC_NODE_BENCH_MAP").unwrap_or_else(|_| MAP.into())
}

fn params(simulator: bool) -> NodeParams {
    NodeParams {
        map: map().into(),
        plan: "cpp".into(),
        strategy: "paper".into(),
        keyframe_per_message: simulator,
        odom_frame_is_map: simulator,
        ..NodeParams::default()
    }
}

fn child_main(spec: &str) {
    let (endpoint, mode) = spec.split_once('|').expect("ENDPOINT|MODE");
    let opts = RunOptions {
        params: params(mode == "sim"),
        connection: Connection {
            connect: vec![endpoint.into()],
            ..Connection::default()
        },
        record: None,
        max_runtime: Some(Duration::from_secs(3600)),
    };
    // Ends when the parent closes our stdin.
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    std::thread::spawn(move || {
        let _ = std::io::copy(&mut std::io::stdin(), &mut std::io::sink());
        flag.store(true, Ordering::Relaxed);
    });
    match run(&opts, stop) {
        Ok(summary) => println!("{}", serde_json::to_string(&summary).expect("summary")),
        Err(e) => eprintln!("node: {e}"),
    }
}

fn spawn_node(endpoint: &str, mode: &str) -> Child {
    Command::new(std::env::current_exe().expect("this binary"))
        .env(CHILD, format!("{endpoint}|{mode}"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("node child")
}

/// Close the node's stdin and read its run summary.
fn stop_node(mut node: Child) -> RunSummary {
    drop(node.stdin.take());
    let out = node.wait_with_output().expect("node child");
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.lines().last().unwrap_or("")).expect("the node's summary")
}

/// CPU seconds (user + system) and peak resident MiB of a live process.
fn usage(pid: u32) -> (f64, f64) {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let after = stat.rsplit_once(')').map(|x| x.1).unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    // Fields 14 and 15 of stat (utime, stime) are 12 and 13 after the command; USER_HZ = 100.
    let ticks: f64 = f.get(11..13).map_or(0.0, |v| {
        v.iter().filter_map(|x| x.parse::<f64>().ok()).sum()
    });
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    let hwm_kib: f64 = status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0);
    (ticks / 100.0, hwm_kib / 1024.0)
}

/// Nearest-rank percentile `q` in `[0, 1]` of `v` (sorted in place); NaN when empty.
fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 * q).ceil() as usize).clamp(1, v.len()) - 1]
}

/// `median / p95 / max` of seconds, in ms.
fn spread_ms(mut v: Vec<f64>) -> String {
    let (m, p, x) = (
        percentile(&mut v, 0.5),
        percentile(&mut v, 0.95),
        percentile(&mut v, 1.0),
    );
    format!("{:.1} / {:.1} / {:.1}", m * 1e3, p * 1e3, x * 1e3)
}

fn fastest(endpoint: &str) {
    let p = params(true);
    let (g, plan) = load_plan(&p).expect("plan");
    let world = World::new(&g, &WorldParams::default(), 1).expect("world");
    let node = spawn_node(endpoint, "sim");
    let opts = RobotOptions {
        connection: Connection {
            connect: vec![endpoint.into()],
            ..Connection::default()
        },
        ..RobotOptions::default()
    };
    let t0 = Instant::now();
    let (cpu0, _) = usage(node.id());
    let r = run_robot(&g, &world, &plan, &MissionConfig::default(), 1, &opts).expect("mission");
    let wall = t0.elapsed().as_secs_f64();
    let (cpu, hwm) = usage(node.id());
    let summary = stop_node(node);
    println!(
        "fastest: {} ({} nodes, {} edges), paper, seed 1: {} keyframes in {wall:.2} s \
         ({:.0} keyframes/s), {} re-plans, {} loop closures",
        map(),
        g.nodes.len(),
        g.edges.len(),
        r.keyframes,
        r.keyframes as f64 / wall,
        r.replans.len(),
        r.loop_closures.len()
    );
    println!(
        "fastest: keyframe round trip mean {:.3} ms, max {:.3} ms; node CPU {:.2} s = {:.2} \
         cores; node peak RSS {hwm:.0} MiB",
        r.round_trip_mean_s * 1e3,
        r.round_trip_max_s * 1e3,
        cpu - cpu0,
        (cpu - cpu0) / wall
    );
    // Join the robot's and the node's view of each re-plan by its stamp.
    let mut stages: Vec<(&str, Vec<f64>)> = [
        "Zenoh in",
        "queue",
        "keyframe update",
        "decision (re-plan)",
        "outputs",
        "encode",
        "publish",
        "Zenoh out",
    ]
    .into_iter()
    .map(|n| (n, Vec::new()))
    .collect();
    let mut total = Vec::new();
    for l in &r.replan_latency {
        total.push(l.latency_s);
        let Some(n) = summary
            .replan_timings
            .iter()
            .find(|t| t.stamp_ns == l.stamp_ns)
        else {
            continue;
        };
        let wire = |a: u64, b: u64| (b as f64 - a as f64) * 1e-9;
        let v = [
            wire(l.odom_sent_unix_ns, n.received_unix_ns),
            n.queue_s,
            n.update_s,
            n.decide_s,
            n.outputs_s,
            n.encode_s,
            n.publish_s,
            wire(n.published_unix_ns, l.path_received_unix_ns),
        ];
        for (s, x) in stages.iter_mut().zip(v) {
            s.1.push(x);
        }
    }
    println!(
        "fastest: trigger -> Path on the wire ({} re-plans), median / p95 / max ms: {}",
        total.len(),
        spread_ms(total)
    );
    for (name, v) in stages {
        println!("fastest:   {name:<20} {}", spread_ms(v));
    }
}

fn real_time(endpoint: &str, seconds: f64) {
    let p = params(false);
    let (g, plan) = load_plan(&p).expect("plan");
    let pts = osm_alc_node::topics::route_points(&g, &plan);
    let node = spawn_node(endpoint, "rt");
    let ros = RosNode::open(
        &Connection {
            connect: vec![endpoint.into()],
            ..Connection::default()
        },
        NodeName {
            domain_id: 0,
            namespace: "/".into(),
            name: "bench_robot".into(),
        },
    )
    .expect("robot node");
    let odom_pub = ros
        .publisher::<Odometry>("/odom", Qos::default())
        .expect("odom");
    let cloud_pub = ros
        .publisher::<PointCloud2>("/points", Qos::sensor_data())
        .expect("points");
    std::thread::sleep(Duration::from_secs(3)); // the node has loaded and subscribed
    let field = |name: &str, offset: u32| PointField {
        name: name.into(),
        offset,
        datatype: POINT_FIELD_FLOAT32,
        count: 1,
    };
    let n_pts = 10_000u32;
    let cloud = PointCloud2 {
        height: 1,
        width: n_pts,
        fields: vec![
            field("x", 0),
            field("y", 4),
            field("z", 8),
            field("intensity", 12),
        ],
        point_step: 16,
        row_step: 16 * n_pts,
        data: (0..n_pts * 16).map(|i| (i % 251) as u8).collect(),
        is_dense: true,
        ..PointCloud2::default()
    };
    // Position along the plan's polyline at distance s.
    let at = |s: f64| -> [f64; 3] {
        let mut left = s;
        for w in pts.windows(2) {
            let l = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            let yaw = (w[1][1] - w[0][1]).atan2(w[1][0] - w[0][0]);
            if left <= l {
                let f = if l > 0.0 { left / l } else { 0.0 };
                return [
                    w[0][0] + f * (w[1][0] - w[0][0]),
                    w[0][1] + f * (w[1][1] - w[0][1]),
                    yaw,
                ];
            }
            left -= l;
        }
        let e = pts[pts.len() - 1];
        [e[0], e[1], 0.0]
    };
    let (cpu0, _) = usage(node.id());
    let t0 = Instant::now();
    let mut i = 0u64;
    while t0.elapsed().as_secs_f64() < seconds {
        let t = i as f64 * 0.01;
        let stamp = Time::from_secs(1.0 + t);
        let mut m = osm_alc_node::topics::odometry(
            at(t),
            &[[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-6]],
            stamp.clone(),
            "odom",
        );
        m.header.stamp = stamp.clone();
        odom_pub.publish(&m).expect("publish odom");
        if i % 10 == 0 {
            let mut c = cloud.clone();
            c.header = Header {
                stamp,
                frame_id: "base_link".into(),
            };
            cloud_pub.publish(&c).expect("publish points");
        }
        i += 1;
        let next = Duration::from_secs_f64(i as f64 * 0.01);
        if let Some(d) = next.checked_sub(t0.elapsed()) {
            std::thread::sleep(d);
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    std::thread::sleep(Duration::from_millis(500));
    let (cpu, hwm) = usage(node.id());
    let summary = stop_node(node);
    println!(
        "real time: {}, paper, {wall:.0} s of /odom at 100 Hz ({i} messages) and a {n_pts}-point \
         /points at 10 Hz: node CPU {:.2} s = {:.1} % of one core; node peak RSS {hwm:.0} MiB; \
         {} keyframes, {} clouds, {} dropped",
        map(),
        cpu - cpu0,
        100.0 * (cpu - cpu0) / wall,
        summary.keyframes,
        summary.clouds,
        summary.dropped
    );
}

fn main() {
    if let Ok(spec) = std::env::var(CHILD) {
        child_main(&spec);
        return;
    }
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port");
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let _router = zenoh_ros2::open_session(&Connection {
        config_file: None,
        mode: Mode::Router,
        connect: Vec::new(),
        listen: vec![endpoint.clone()],
    })
    .expect("router");
    let seconds = std::env::var("OSM_ALC_NODE_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(30.0);
    fastest(&endpoint);
    real_time(&endpoint, seconds);
}
