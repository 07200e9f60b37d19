//! Issue 17 regressions through the binary: each case exits 2 with a message naming the
//! file (or finishes, for the former hang), and no input is ever overwritten.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_osm-alc"))
}

/// Run with a deadline: a hang is a failure, not a stuck test.
fn run_within(mut cmd: Command, limit: Duration) -> Output {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if t0.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("{cmd:?} did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn fails_with(o: &Output, needles: &[&str]) {
    assert_eq!(o.status.code(), Some(2), "{}", stderr(o));
    let e = stderr(o);
    for n in needles {
        assert!(e.contains(n), "`{n}` not in: {e}");
    }
}

fn skeleton_pbm() -> Option<PathBuf> {
    testdata::data_file("reference/skeleton/clean.pbm")
}

/// `guide clean.pbm --robot 3e8,0` (and `--osm 1e9,0`) spun at 100 % CPU in the drawing.
#[test]
fn guide_with_a_far_robot_or_waypoint_finishes() {
    let Some(pbm) = skeleton_pbm() else { return };
    let dir = tempfile::tempdir().unwrap();
    for (flag, v) in [("--robot", "3e8,0"), ("--osm", "1e9,0")] {
        let mut c = bin();
        c.arg("guide")
            .arg(&pbm)
            .arg("--out")
            .arg(dir.path().join("g"))
            .args([flag, v]);
        let o = run_within(c, Duration::from_secs(60));
        assert!(o.status.success(), "{flag} {v}: {}", stderr(&o));
        assert!(dir.path().join("g/07_waypoint.png").exists());
    }
}

/// A PBM header of 10×10 followed by 400×400 pixels was accepted.
#[test]
fn guide_refuses_a_pbm_whose_header_does_not_match_its_data() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("lie.pbm");
    let mut text = String::from("P1\n10 10\n");
    for _ in 0..400 {
        text += &"0 ".repeat(400);
        text += "\n";
    }
    std::fs::write(&p, text).unwrap();
    let mut c = bin();
    c.arg("guide")
        .arg(&p)
        .arg("--out")
        .arg(dir.path().join("g"));
    fails_with(
        &run_within(c, Duration::from_secs(60)),
        &["lie.pbm", "does not match"],
    );
}

/// `/dev/zero` as a map grew without bound.
#[cfg(unix)]
#[test]
fn a_device_as_map_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["zero.osm", "zero.geojson"] {
        let link = dir.path().join(name);
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let mut c = bin();
        c.arg("graph").arg(&link);
        fails_with(
            &run_within(c, Duration::from_secs(60)),
            &[name, "character device"],
        );
    }
}

/// `terrain synth --height-m NaN` wrote NaN points.
#[test]
fn terrain_synth_refuses_a_nan_height() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.ply");
    let mut c = bin();
    c.args(["terrain", "synth", "--height-m", "NaN", "--out"])
        .arg(&out);
    fails_with(
        &run_within(c, Duration::from_secs(60)),
        &["--height-m", "must be finite"],
    );
    assert!(!out.exists());
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const TINY_OSM: &str = r#"<?xml version="1.0"?>
<osm version="0.6">
 <node id="1" lat="48.0" lon="11.0"/>
 <node id="2" lat="48.001" lon="11.0"/>
 <node id="3" lat="48.001" lon="11.001"/>
 <way id="10"><nd ref="1"/><nd ref="2"/><nd ref="3"/><nd ref="1"/><tag k="highway" v="residential"/></way>
</osm>
"#;

/// Run `args` and expect success.
fn ok(args: &[&std::ffi::OsStr]) {
    let mut c = bin();
    c.args(args);
    let o = run_within(c, Duration::from_secs(120));
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
}

/// `route g.geojson --out g.geojson`, `pgo x.g2o --out x.g2o`, `terrain train x.las --out
/// x.las`, `terrain predict m.rf x.ply --out x.ply`, `plan g.geojson --out g.geojson`
/// destroyed their input (and `graph` one given under another name). Each input is a real,
/// readable file, so without the check the command would do its work and overwrite it. Now
/// exit 2 before any work, the input unchanged.
#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let osm = write(d, "g.osm", TINY_OSM);
    let geojson = d.join("g.geojson");
    ok(&[
        "graph".as_ref(),
        osm.as_ref(),
        "--out".as_ref(),
        geojson.as_ref(),
    ]);
    let g2o = write(
        d,
        "x.g2o",
        "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n",
    );
    // A labelled LAS from the shared data when present; else a file that is not one (the
    // refusal comes before reading either way).
    let las = d.join("x.las");
    match testdata::data_file("lidar/las/pdal_sample_c.las") {
        Some(real) => {
            std::fs::copy(real, &las).unwrap();
        }
        None => {
            std::fs::write(&las, "not really a LAS file").unwrap();
        }
    }
    let ply = d.join("x.ply");
    ok(&[
        "terrain".as_ref(),
        "synth".as_ref(),
        "--out".as_ref(),
        ply.as_ref(),
    ]);
    let model = d.join("m.rf");
    ok(&[
        "terrain".as_ref(),
        "train".as_ref(),
        "--synthetic".as_ref(),
        "1".as_ref(),
        "--trees".as_ref(),
        "2".as_ref(),
        "--out".as_ref(),
        model.as_ref(),
    ]);
    let dotted = |p: &Path| d.join(".").join(p.file_name().unwrap());
    let s = |x: &str| std::ffi::OsString::from(x);
    let cases: Vec<(Vec<std::ffi::OsString>, &PathBuf)> = vec![
        (
            vec![
                s("graph"),
                osm.clone().into(),
                s("--out"),
                dotted(&osm).into(),
            ],
            &osm,
        ),
        (
            vec![
                s("route"),
                geojson.clone().into(),
                s("--out"),
                geojson.clone().into(),
            ],
            &geojson,
        ),
        (
            vec![
                s("plan"),
                geojson.clone().into(),
                s("--out"),
                geojson.clone().into(),
            ],
            &geojson,
        ),
        (
            vec![s("pgo"), g2o.clone().into(), s("--out"), g2o.clone().into()],
            &g2o,
        ),
        (
            vec![
                s("terrain"),
                s("train"),
                las.clone().into(),
                s("--out"),
                las.clone().into(),
            ],
            &las,
        ),
        (
            vec![
                s("terrain"),
                s("predict"),
                model.clone().into(),
                ply.clone().into(),
                s("--out"),
                ply.clone().into(),
            ],
            &ply,
        ),
    ];
    for (args, input) in cases {
        let before = std::fs::read(input).unwrap();
        let mut c = bin();
        c.args(&args);
        let o = run_within(c, Duration::from_secs(120));
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("the same file as the input") && e.contains("refusing to overwrite"),
            "{args:?}: {e}"
        );
        assert_eq!(
            std::fs::read(input).unwrap(),
            before,
            "{args:?} changed its input"
        );
    }
}

/// `pgo` given `/dev/zero` as `.g2o` grew to 23 GB in 60 s.
#[cfg(unix)]
#[test]
fn a_device_as_a_pose_graph_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("zero.g2o");
    std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
    let mut c = bin();
    c.arg("pgo").arg(&link);
    fails_with(
        &run_within(c, Duration::from_secs(60)),
        &["zero.g2o", "character device"],
    );
}

/// A gzip bomb of spaces (2 MB of gzip, 2 GiB of spaces) peaked at 2.1 GB: the XML parser
/// buffered the whole run of text. Here 64 MiB of spaces in 64 KiB of gzip through `graph`:
/// refused at the first 16 MiB without markup, naming the file.
#[test]
fn graph_refuses_a_gzip_bomb_of_spaces() {
    use std::io::{Read, Write};
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bomb.osm.gz");
    let file = std::fs::File::create(&p).unwrap();
    let mut gz = flate2::write::GzEncoder::new(file, flate2::Compression::fast());
    let mut spaces = std::io::repeat(b' ').take(64 << 20);
    gz.write_all(b"<?xml version=\"1.0\"?>\n<osm version=\"0.6\">")
        .and_then(|()| std::io::copy(&mut spaces, &mut gz).map(drop))
        .and_then(|()| gz.write_all(b"</osm>\n"))
        .unwrap();
    gz.finish().unwrap();
    let mut c = bin();
    c.arg("graph").arg(&p);
    fails_with(
        &run_within(c, Duration::from_secs(60)),
        &["bomb.osm.gz", "no XML markup"],
    );
}

/// A node id defined twice silently kept the last definition (a 266.9 km edge appeared).
#[test]
fn graph_refuses_a_duplicate_node_id() {
    let p = roadgraph_fixture("duplicate_node.osm");
    let mut c = bin();
    c.arg("graph").arg(&p);
    fails_with(
        &run_within(c, Duration::from_secs(60)),
        &[
            "duplicate_node.osm",
            "line 5",
            "node 2 is defined a second time",
        ],
    );
}

/// A fixture of the roadgraph crate's bad-input tests.
fn roadgraph_fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../roadgraph/tests/fixtures")
        .join(name)
}

/// Every longitude written beside the antimeridian: |lon| in (179.99, 180].
fn assert_beside_the_antimeridian(lons: &[f64], what: &str) {
    assert!(!lons.is_empty(), "{what}: no coordinates");
    for &lon in lons {
        assert!(
            lon.abs() > 179.99 && lon.abs() <= 180.0,
            "{what}: lon {lon}"
        );
    }
}

/// The longitudes of a GeoJSON value (every `[lon, lat]` pair at any depth).
fn geojson_lons(v: &serde_json::Value, out: &mut Vec<f64>) {
    match v {
        serde_json::Value::Array(a) if a.len() >= 2 && a.iter().all(|x| x.is_number()) => {
            out.push(a[0].as_f64().unwrap())
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| geojson_lons(x, out)),
        serde_json::Value::Object(o) => {
            if let Some(c) = o.get("coordinates") {
                geojson_lons(c, out)
            }
            if let Some(f) = o.get("features") {
                geojson_lons(f, out)
            }
            if let Some(g) = o.get("geometry") {
                geojson_lons(g, out)
            }
        }
        _ => {}
    }
}

/// A way across the antimeridian (lon 179.9995 → −179.9995) was projected to the other side
/// of the globe in GeoJSON and GPX output. Now the graph keeps its 217 m and every written
/// point stays beside the antimeridian (graph → GeoJSON, route → GeoJSON and GPX).
#[test]
fn output_across_the_antimeridian_stays_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let osm = roadgraph_fixture("antimeridian.osm");
    let graph = d.join("graph.geojson");
    let mut c = bin();
    c.args(["--json", "graph"])
        .arg(&osm)
        .arg("--out")
        .arg(&graph);
    let o = run_within(c, Duration::from_secs(60));
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let total = v["total_length_m"].as_f64().unwrap();
    assert!((total - 217.2).abs() < 1.0, "{total}");
    // The box is the short one across the antimeridian (RFC 7946 §5.2: west > east), not one
    // around the globe.
    let b: Vec<f64> = v["bbox"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(b[0] > 179.99 && b[2] < -179.99, "{b:?}");
    let mut lons = Vec::new();
    geojson_lons(
        &serde_json::from_str(&std::fs::read_to_string(&graph).unwrap()).unwrap(),
        &mut lons,
    );
    assert_beside_the_antimeridian(&lons, "graph GeoJSON");
    for name in ["route.geojson", "route.gpx"] {
        let out = d.join(name);
        let mut c = bin();
        c.arg("route").arg(&osm).arg("--out").arg(&out);
        let o = run_within(c, Duration::from_secs(60));
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let text = std::fs::read_to_string(&out).unwrap();
        let mut lons = Vec::new();
        if name.ends_with(".gpx") {
            for part in text.split("lon=\"").skip(1) {
                lons.push(part.split('"').next().unwrap().parse().unwrap());
            }
        } else {
            geojson_lons(&serde_json::from_str(&text).unwrap(), &mut lons);
        }
        assert_beside_the_antimeridian(&lons, name);
    }
}

fn tum(dir: &Path, name: &str, rows: &[&str]) -> PathBuf {
    write(dir, name, &(rows.join("\n") + "\n"))
}

/// `eval` accepted zero quaternions and reported RPE for them.
#[test]
fn eval_refuses_a_zero_quaternion_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let gt = tum(
        dir.path(),
        "gt.tum",
        &["0 0 0 0 0 0 0 1", "1 1 0 0 0 0 0 1", "2 2 0 0 0 0 0 1"],
    );
    let est = tum(
        dir.path(),
        "est.tum",
        &["0 0 0 0 0 0 0 1", "1 1 0 0 0 0 0 1", "2 2 0 0 0 0 0 0"],
    );
    let mut c = bin();
    c.args(["eval"]).arg(&gt).arg(&est).arg("--rpe");
    fails_with(
        &run_within(c, Duration::from_secs(60)),
        &["est.tum", "line 3", "zero norm"],
    );
}

/// `eval --rpe --delta 100000` reported rmse 0 over 0 values with exit 0.
#[test]
fn eval_refuses_an_rpe_over_zero_values() {
    let dir = tempfile::tempdir().unwrap();
    let gt = tum(
        dir.path(),
        "gt.tum",
        &["0 0 0 0 0 0 0 1", "1 1 0 0 0 0 0 1", "2 2 0 0 0 0 0 1"],
    );
    let mut c = bin();
    c.args(["eval"])
        .arg(&gt)
        .arg(&gt)
        .args(["--rpe", "--delta", "100000"]);
    fails_with(
        &run_within(c, Duration::from_secs(60)),
        &["RPE has no value", "delta 100000"],
    );
}

/// The run manifest `simulate` keeps in its folder.
fn manifest(dir: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("osm-alc-run.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// The visible files under a folder (not the lock, not temporary files: names starting with
/// a dot), as `/`-separated relative paths, with their inodes.
#[cfg(unix)]
fn files_with_inodes(dir: &Path) -> std::collections::BTreeMap<String, u64> {
    use std::os::unix::fs::MetadataExt;
    let mut out = std::collections::BTreeMap::new();
    let mut todo = vec![(dir.to_path_buf(), String::new())];
    while let Some((d, prefix)) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap().filter_map(|e| e.ok()) {
            let name = e.file_name().to_string_lossy().into_owned();
            let meta = e.metadata().unwrap();
            if name.starts_with('.') {
                continue;
            }
            if meta.is_dir() {
                todo.push((e.path(), format!("{prefix}{name}/")));
            } else {
                out.insert(format!("{prefix}{name}"), meta.ino());
            }
        }
    }
    out
}

fn simulate(out: &Path, seed: &str, extra: &[&str]) -> Command {
    let mut c = bin();
    c.args([
        "simulate",
        "synthetic:3:20",
        "--strategy",
        "none",
        "--seed",
        seed,
    ])
    .args(extra)
    .arg("--out")
    .arg(out);
    c
}

/// Start `cmd` and wait until the folder's manifest names a run other than `previous` and
/// satisfies `ready`; returns the running child (or the finished one, if it was faster).
fn start_until(
    mut cmd: Command,
    out: &Path,
    previous: Option<&str>,
    ready: impl Fn(&serde_json::Value) -> bool,
) -> std::process::Child {
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        if let Some(m) = manifest(out) {
            if m["run_id"].as_str() != previous && ready(&m) {
                return child;
            }
        }
        if child.try_wait().unwrap().is_some() {
            return child;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "{cmd:?} never took the folder"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// A condition on a run manifest.
type ManifestTest = fn(&serde_json::Value) -> bool;

/// `simulate` killed while writing left a mixed folder (new `groundtruth.tum`/`online.tum`
/// beside an older run's `metrics.json`). Now the new run removes the old run's files before
/// its work and lists its own in the manifest as they land: wherever it is killed, no file of
/// the previous run is left, and a re-run leaves exactly its own files.
#[cfg(unix)]
#[test]
fn a_killed_simulate_never_leaves_a_mixed_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    // Kill as soon as the new run owns the folder (during its work), and as soon as it has
    // written its first file.
    let kill_points: [(&str, ManifestTest); 2] = [
        ("during the work", |_| true),
        ("after the first file", |m| {
            m["files"].as_array().is_some_and(|f| !f.is_empty())
        }),
    ];
    for (when, ready) in kill_points {
        let o = run_within(simulate(&out, "1", &[]), Duration::from_secs(120));
        assert!(o.status.success(), "{}", stderr(&o));
        let first = manifest(&out).unwrap();
        assert_eq!(first["complete"], true);
        let old = files_with_inodes(&out);
        assert!(old.contains_key("metrics.json") && old.contains_key("report.html"));
        let mut child = start_until(
            simulate(&out, "2", &[]),
            &out,
            first["run_id"].as_str(),
            ready,
        );
        let _ = child.kill();
        child.wait().unwrap();
        let now = files_with_inodes(&out);
        for (name, ino) in &now {
            assert!(
                old.get(name) != Some(ino),
                "killed {when}: {name} of the previous run is still there beside the new run's files {now:?}"
            );
        }
        let m = manifest(&out).unwrap();
        assert_ne!(m["run_id"], first["run_id"], "killed {when}");
        let listed: Vec<&str> = m["files"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f.as_str().unwrap())
            .collect();
        for name in now.keys() {
            assert!(
                name == "osm-alc-run.json" || listed.contains(&name.as_str()),
                "killed {when}: {name} is not in the manifest {listed:?}"
            );
        }
    }
    // A complete re-run after the killed one: exactly its own files.
    let o = run_within(simulate(&out, "3", &[]), Duration::from_secs(120));
    assert!(o.status.success(), "{}", stderr(&o));
    let m = manifest(&out).unwrap();
    assert_eq!(m["complete"], true);
    let mut listed: Vec<String> = m["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap().to_string())
        .collect();
    listed.push("osm-alc-run.json".into());
    listed.sort();
    let present: Vec<String> = files_with_inodes(&out).into_keys().collect();
    assert_eq!(present, listed);
}

/// A `--no-report` re-run left the previous run's `report.html` and `summary.json` beside
/// the new metrics.
#[test]
fn a_no_report_rerun_removes_the_previous_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = run_within(simulate(&out, "1", &[]), Duration::from_secs(120));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("report.html").is_file() && out.join("summary.json").is_file());
    let o = run_within(
        simulate(&out, "2", &["--no-report"]),
        Duration::from_secs(120),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("metrics.json").is_file());
    for f in ["report.html", "summary.json"] {
        assert!(
            !out.join(f).exists(),
            "{f} of the previous run is still there"
        );
    }
    assert_eq!(manifest(&out).unwrap()["seed"], 2);
}

/// `simulate`, `experiment` and `demo` did all the work before finding that `--out` was
/// unusable. Now the folder is taken first: with a map that does not exist (which would be
/// the first thing the work reads), the error is the folder's, not the map's.
#[test]
fn an_unusable_out_is_found_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let blocker = write(dir.path(), "a_file", "not a folder");
    let out = blocker.join("run");
    let missing = dir.path().join("missing.osm");
    let cases: Vec<Vec<std::ffi::OsString>> = vec![
        vec!["simulate".into(), missing.clone().into()],
        vec![
            "experiment".into(),
            missing.clone().into(),
            "--seeds".into(),
            "1".into(),
        ],
        vec!["demo".into()],
    ];
    for args in cases {
        let mut c = bin();
        c.args(&args).arg("--out").arg(&out);
        let o = run_within(c, Duration::from_secs(120));
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("cannot write here") && e.contains("a_file"),
            "{args:?}: {e}"
        );
        assert!(
            !e.contains("missing.osm"),
            "{args:?}: the map was read first: {e}"
        );
    }
}

/// Two `simulate` runs into the same `--out` both exited 0 and one run's results were lost.
/// Now the second is refused (exit 2, naming the folder and the holder) while the first
/// holds the folder, and the first finishes with all its files.
#[test]
fn a_second_concurrent_simulate_into_one_folder_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    // A map large enough that the first run is still working when the second starts.
    let mut first = bin();
    first
        .args(["simulate", "synthetic:3:30", "--strategy", "none", "--out"])
        .arg(&out);
    let child = start_until(first, &out, None, |m| m["complete"] == false);
    let o = run_within(simulate(&out, "2", &[]), Duration::from_secs(120));
    let first_done = child.wait_with_output().unwrap();
    assert!(first_done.status.success(), "{}", stderr(&first_done));
    fails_with(&o, &["another run is writing into this folder", "run"]);
    let m = manifest(&out).unwrap();
    assert_eq!(m["complete"], true);
    assert_eq!(m["seed"], 1);
    for f in ["groundtruth.tum", "online.tum", "final.tum", "metrics.json"] {
        assert!(out.join(f).is_file(), "{f} of the first run missing");
    }
}
