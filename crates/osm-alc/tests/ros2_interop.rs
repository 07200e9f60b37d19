//! `osm-alc node` driven by an independent ROS 2 peer: Python `eclipse-zenoh` + `rosbags`
//! (tests/ros2_interop.py) run a Zenoh router on 127.0.0.1, publish /odom, /gps/fix, /points
//! and bad inputs as a ROS 2 node would, decode everything the node publishes with ROS 2 Jazzy
//! definitions, check the Path against the plan and parse the liveliness tokens.
//! The plan is the one `osm-alc plan --out plan.csv` writes (edges and directions): the
//! node's Path must equal its road geometry to 1e-9 m. Needs `$OSM_ALC_PYTHON` with eclipse-zenoh and rosbags (`.ci/run`);
//! without it prints SKIPPED, with `OSM_ALC_REQUIRE_DATA=1` it fails.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const MAP: &str = "osm/planet_10.068_48.135_10.071_48.137.osm";
const ATTEMPTS: &str = "2000";

fn python() -> Option<String> {
    testdata::python_with(
        "zenoh, zenoh.ext, rosbags, numpy, mcap, mcap_ros2",
        "eclipse-zenoh, rosbags, numpy, mcap and mcap-ros2-support",
    )
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port on 127.0.0.1")
}

#[test]
fn node_interoperates_with_a_python_ros2_peer() {
    let Some(py) = python() else { return };
    let Some(map) = testdata::data_file(MAP) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let exe = env!("CARGO_BIN_EXE_osm-alc");

    // The plan of `osm-alc plan` (its CSV names every edge and direction), as points on the
    // graph; the node must publish exactly these.
    let params = osm_alc_node::params::NodeParams {
        map: map.clone(),
        plan_attempts: ATTEMPTS.parse().unwrap(),
        ..Default::default()
    };
    let (g, route) = osm_alc_node::run::load_plan(&params).unwrap();
    let start = route.nodes[0];
    let csv = dir.path().join("plan.csv");
    let st = Command::new(exe)
        .arg("plan")
        .arg(&map)
        .args(["--attempts", ATTEMPTS, "--json", "--out"])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut planned = arcroute::Route {
        nodes: vec![start],
        steps: Vec::new(),
        length_m: 0.0,
    };
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        planned.steps.push(arcroute::Step {
            edge: f[1].parse().unwrap(),
            forward: f[2] == "true",
        });
        planned.nodes.push(f[4].parse().unwrap());
    }
    assert_eq!(
        planned.steps, route.steps,
        "osm-alc plan and the node's plan differ"
    );
    let points = osm_alc_node::topics::route_points(&g, &planned);
    let (lat, lon) = g
        .projection
        .inverse(g.nodes[start.index()].x_m, g.nodes[start.index()].y_m);
    let expected = dir.path().join("expected.json");
    std::fs::write(
        &expected,
        serde_json::json!({"points": points, "start_lat": lat, "start_lon": lon}).to_string(),
    )
    .unwrap();

    let port = free_port();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/ros2_interop.py");
    let mut peer = Command::new(&py)
        .arg(script)
        .arg(port.to_string())
        .arg(&expected)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(peer.stdout.take().unwrap()).lines();
    let first = lines.next().and_then(|l| l.ok()).unwrap_or_default();
    assert_eq!(first, "READY", "the Python peer did not start");

    let mcap = dir.path().join("node.mcap");
    let node = Command::new(exe)
        .arg("node")
        .arg(&map)
        .args(["--attempts", ATTEMPTS])
        .args([
            "--connect",
            &format!("tcp/127.0.0.1:{port}"),
            "--duration-s",
            "40",
            "--json",
        ])
        .arg("--record")
        .arg(&mcap)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();

    let t0 = Instant::now();
    let mut out = Vec::new();
    for l in lines.map_while(Result::ok) {
        out.push(l);
        if t0.elapsed() > Duration::from_secs(120) {
            break;
        }
    }
    let peer_status = peer.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut peer.stderr.take().unwrap(), &mut err).unwrap();
    let node_out = node.wait_with_output().unwrap();
    let node_err = String::from_utf8_lossy(&node_out.stderr);
    assert!(
        peer_status.success() && out.iter().any(|l| l == "interop ok"),
        "Python peer failed:\n{}\n{err}\nnode stderr:\n{node_err}",
        out.join("\n")
    );
    println!("{}", out.join("\n"));
    assert!(node_out.status.success(), "node failed: {node_err}");
    let summary: serde_json::Value = serde_json::from_slice(&node_out.stdout).unwrap();
    for kind in [
        "malformed_cdr",
        "wrong_type",
        "nan_covariance",
        "stamp_backwards",
        "gps_far_from_map",
        "points_fields",
    ] {
        assert!(
            summary["bad_inputs"][kind].as_u64() >= Some(1),
            "{kind}: {summary}"
        );
    }
    assert!(summary["keyframes"].as_u64() >= Some(15), "{summary}");
    // The node's recording, read back by independent readers (tests/mcap_summary.py).
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/mcap_summary.py");
    let o = Command::new(&py).arg(script).arg(&mcap).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rec: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let keyframes = &summary["keyframes"];
    assert_eq!(&rec["/osm_alc/uncertainty"]["count"], keyframes, "{rec}");
    assert_eq!(&rec["/osm_alc/goal"]["count"], keyframes);
    assert_eq!(&rec["/osm_alc/estimate"]["count"], keyframes);
    assert_eq!(rec["/osm_alc/global_path"]["count"], 1);
    assert_eq!(rec["/osm_alc/road_graph"]["count"], 1);
    let recorded: u64 = rec
        .as_object()
        .unwrap()
        .values()
        .map(|t| t["count"].as_u64().unwrap())
        .sum();
    assert_eq!(Some(recorded), summary["recorded"].as_u64());
    // Inputs as received: every decodable /odom (the NaN-covariance one and the one with the
    // stamp going backwards included), /gps/fix and /points.
    assert!(rec["/odom"]["count"].as_u64() >= Some(42), "{rec}");
    assert_eq!(rec["/gps/fix"]["count"], 5);
    assert_eq!(rec["/points"]["count"], 5);
}
