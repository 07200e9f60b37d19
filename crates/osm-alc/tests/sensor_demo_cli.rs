//! `osm-alc demo --front-end sensor`: a short steered mission end to end, and its report's
//! scans, closures and guidance waypoints; the steering options' validation.

use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_osm-alc"))
}

fn run(cmd: &mut Command) -> Output {
    let out = cmd.output().expect("run osm-alc");
    if !out.status.success() {
        eprintln!("stderr: {}", String::from_utf8_lossy(&out.stderr));
    }
    out
}

#[test]
fn a_short_sensor_demo_reports_scans_closures_and_guidance_waypoints() {
    let dir = tempfile::tempdir().unwrap();
    // Place recognition every 10 keyframes keeps the test short.
    let cfg = dir.path().join("cfg.json");
    std::fs::write(
        &cfg,
        r#"{"mission": {"front_end": {"sensor": {"every_keyframes": 10}}}}"#,
    )
    .unwrap();
    let out_dir = dir.path().join("demo");
    let out = run(bin()
        .args([
            "--json",
            "demo",
            "--front-end",
            "sensor",
            "--strategies",
            "none",
        ])
        .args(["--cpp", "--max-distance", "120", "--offset-max", "3"])
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(&out_dir));
    assert!(out.status.success());
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    for want in [
        "Simulated scans of `none`",
        "id=\"scans_none\"",
        "guidance waypoint",
        "candidate rejected by ICP verification",
        "loop closure (black = false positive)",
        "Terrain and guidance steering",
        "Sensor front end",
    ] {
        assert!(html.contains(want), "report lacks {want:?}");
    }
    assert!(out_dir.join("plots/scans_none.png").is_file());
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("none/metrics.json")).unwrap())
            .unwrap();
    let st = &m["steering"];
    assert!(st["frames"].as_u64().unwrap() > 10, "{st}");
    assert!(!st["waypoints"].as_array().unwrap().is_empty());
    assert!(st["offroad_fraction"].as_f64().unwrap() < 0.05, "{st}");
    assert!(m["sensor"]["scans"].as_u64().unwrap() >= 10);
}

#[test]
fn steering_options_are_validated_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&[&str], &str); 6] = [
        (
            &["--front-end", "sensor", "--steering", "maybe"],
            "on or off",
        ),
        (&["--steering", "on"], "need --front-end sensor"),
        (
            &["--front-end", "sensor", "--steering-every", "0"],
            "every_keyframes",
        ),
        (
            &["--front-end", "sensor", "--max-distance=-5"],
            "--max-distance",
        ),
        (
            &["--front-end", "sensor", "--steering-labels", "guess"],
            "truth or forest",
        ),
        (&["--steering-labels", "forest"], "need --front-end sensor"),
    ];
    for (args, want) in cases {
        let out = run(bin()
            .arg("demo")
            .args(args)
            .arg("--out")
            .arg(dir.path().join("x")));
        assert!(!out.status.success(), "{args:?} was accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(want), "{args:?}: {err}");
    }
}
