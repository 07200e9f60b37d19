//! MCAP round trip through independent readers: Python `mcap` + `mcap-ros2-support` and
//! `rosbags` decode the recording, and counts and contents must equal what was written.
//! Needs `$OSM_ALC_PYTHON` with those packages (`.ci/run` provides it); without it the test
//! prints SKIPPED, unless `OSM_ALC_REQUIRE_DATA=1`, where it fails.

use recording::Recorder;
use ros2_msgs::*;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::process::Command;

fn python() -> Option<String> {
    testdata::python_with(
        "mcap, mcap_ros2, rosbags",
        "mcap, mcap-ros2-support and rosbags",
    )
}

fn header(t: f64, frame: &str) -> Header {
    Header {
        stamp: Time::from_secs(t),
        frame_id: frame.into(),
    }
}
fn j_time(t: &Time) -> Value {
    json!({"sec": t.sec, "nanosec": t.nanosec})
}
fn j_header(h: &Header) -> Value {
    json!({"stamp": j_time(&h.stamp), "frame_id": h.frame_id})
}
fn j_pose(p: &Pose) -> Value {
    json!({"position": {"x": p.position.x, "y": p.position.y, "z": p.position.z},
           "orientation": {"x": p.orientation.x, "y": p.orientation.y,
                           "z": p.orientation.z, "w": p.orientation.w}})
}

#[test]
fn mcap_reads_back_in_python() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("rec.mcap");
    let mut rec = Recorder::create(&file).unwrap();
    let mut expected: BTreeMap<String, Vec<Value>> = BTreeMap::new();
    for k in 0..20u32 {
        let t = 0.1 * f64::from(k);
        let ns = (t * 1e9).round() as u64;
        let pose = Pose::from_se2(
            [f64::from(k) * 1.25, -0.5 * f64::from(k), 0.1 * f64::from(k)],
            0.0,
        );
        let cov = Cov6::from_se2(&[[0.1, 0.01, 0.0], [0.01, 0.2, 0.0], [0.0, 0.0, 0.03]], 1e3);
        let odom = Odometry {
            header: header(t, "odom"),
            child_frame_id: "base_link".into(),
            pose: PoseWithCovariance {
                pose: pose.clone(),
                covariance: cov,
            },
            twist: TwistWithCovariance::default(),
        };
        rec.write("/odom", ns, &odom).unwrap();
        expected.entry("/odom".into()).or_default().push(json!({
            "header": j_header(&odom.header), "child_frame_id": "base_link",
            "pose": {"pose": j_pose(&pose), "covariance": cov.0.to_vec()}}));
        let u = Float64 {
            data: 1e-3 * f64::from(k * k),
        };
        rec.write("/osm_alc/uncertainty", ns, &u).unwrap();
        expected
            .entry("/osm_alc/uncertainty".into())
            .or_default()
            .push(json!({"data": u.data}));
        if k % 5 == 0 {
            let ev = StringMsg {
                data: format!("{{\"event\":\"replan\",\"keyframe\":{k}}}"),
            };
            rec.write("/osm_alc/events", ns, &ev).unwrap();
            expected
                .entry("/osm_alc/events".into())
                .or_default()
                .push(json!({"data": ev.data}));
            let path = Path {
                header: header(t, "map"),
                poses: (0..k)
                    .map(|i| PoseStamped {
                        header: header(t, "map"),
                        pose: Pose::from_se2([f64::from(i), 2.0 * f64::from(i), 0.0], 0.0),
                    })
                    .collect(),
            };
            rec.write("/osm_alc/global_path", ns, &path).unwrap();
            expected.entry("/osm_alc/global_path".into()).or_default().push(json!({
                "header": j_header(&path.header),
                "poses": path.poses.iter().map(|p| json!({"header": j_header(&p.header), "pose": j_pose(&p.pose)})).collect::<Vec<_>>()}));
            let fix = NavSatFix {
                header: header(t, "gps"),
                status: NavSatStatus {
                    status: 0,
                    service: 1,
                },
                latitude: 48.1 + 1e-6 * f64::from(k),
                longitude: 11.5,
                altitude: 520.0,
                position_covariance: [4.0, 0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 9.0],
                position_covariance_type: 2,
            };
            rec.write("/gps/fix", ns, &fix).unwrap();
            expected.entry("/gps/fix".into()).or_default().push(json!({
                "header": j_header(&fix.header), "status": {"status": 0, "service": 1},
                "latitude": fix.latitude, "longitude": 11.5, "altitude": 520.0,
                "position_covariance": fix.position_covariance.to_vec(),
                "position_covariance_type": 2}));
            let data: Vec<u8> = (0..k * 12).map(|b| (b % 251) as u8).collect();
            let cloud = PointCloud2 {
                header: header(t, "base_link"),
                height: 1,
                width: k,
                fields: ["x", "y", "z"]
                    .iter()
                    .enumerate()
                    .map(|(i, n)| PointField {
                        name: (*n).into(),
                        offset: 4 * i as u32,
                        datatype: POINT_FIELD_FLOAT32,
                        count: 1,
                    })
                    .collect(),
                is_bigendian: false,
                point_step: 12,
                row_step: 12 * k,
                data: data.clone(),
                is_dense: true,
            };
            rec.write("/points", ns, &cloud).unwrap();
            expected.entry("/points".into()).or_default().push(json!({
                "header": j_header(&cloud.header), "height": 1, "width": k,
                "fields": cloud.fields.iter().map(|f| json!({"name": f.name, "offset": f.offset, "datatype": 7, "count": 1})).collect::<Vec<_>>(),
                "is_bigendian": false, "point_step": 12, "row_step": 12 * k, "data": data, "is_dense": true}));
            let markers = MarkerArray {
                markers: vec![Marker {
                    header: header(t, "map"),
                    ns: "roads".into(),
                    id: k as i32,
                    r#type: 5,
                    pose: Pose::from_se2([0.0, 0.0, 0.0], 0.0),
                    scale: Vector3 {
                        x: 0.5,
                        y: 0.0,
                        z: 0.0,
                    },
                    color: ColorRGBA {
                        r: 0.25,
                        g: 0.5,
                        b: 1.0,
                        a: 1.0,
                    },
                    points: vec![
                        Point {
                            x: 0.0,
                            y: 0.0,
                            z: 0.0,
                        },
                        Point {
                            x: 10.0,
                            y: f64::from(k),
                            z: 0.0,
                        },
                    ],
                    ..Marker::default()
                }],
            };
            rec.write("/osm_alc/road_graph", ns, &markers).unwrap();
            expected.entry("/osm_alc/road_graph".into()).or_default().push(json!({
                "markers": [{"header": j_header(&markers.markers[0].header), "ns": "roads",
                             "id": k, "type": 5, "action": 0,
                             "scale": {"x": 0.5, "y": 0.0, "z": 0.0},
                             "color": {"r": 0.25, "g": 0.5, "b": 1.0, "a": 1.0},
                             "points": [{"x": 0.0, "y": 0.0, "z": 0.0}, {"x": 10.0, "y": f64::from(k), "z": 0.0}]}]}));
            let lc = LoopClosure {
                header: header(t, "odom"),
                from_stamp: Time::from_secs(0.1),
                to_stamp: Time::from_secs(t),
                relative_pose: PoseWithCovariance {
                    pose: Pose::from_se2([0.5, 0.25, 0.01], 0.0),
                    covariance: cov,
                },
            };
            rec.write("/slam/loop_closure", ns, &lc).unwrap();
            expected.entry("/slam/loop_closure".into()).or_default().push(json!({
                "header": j_header(&lc.header), "from_stamp": j_time(&lc.from_stamp),
                "to_stamp": j_time(&lc.to_stamp),
                "relative_pose": {"pose": j_pose(&lc.relative_pose.pose), "covariance": cov.0.to_vec()}}));
        }
    }
    let summary = rec.finish().unwrap();
    assert_eq!(summary.topics["/odom"].1, 20);
    let exp = dir.path().join("expected.json");
    std::fs::write(&exp, json!({ "messages": expected }).to_string()).unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/readback.py");
    let out = Command::new(py)
        .arg(script)
        .arg(&file)
        .arg(&exp)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "readback.py failed:\n{stdout}\n{stderr}"
    );
    assert!(
        stdout.contains("readback ok: 64 messages on 8 topics"),
        "{stdout}"
    );
}
