//! `osm-alc graph` end to end: figures, JSON fields, exports, and exit code 2 with a message
//! naming the file and position on bad input (fixtures of the roadgraph crate).

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_osm-alc"))
}

fn fx(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../roadgraph/tests/fixtures")
        .join(name)
}

fn json(args: &[&str]) -> serde_json::Value {
    let o = bin().arg("--json").args(args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn graph_prints_every_field() {
    let v = json(&["graph", fx("tiny_grid.osm").to_str().unwrap()]);
    for k in [
        "nodes",
        "edges",
        "total_length_m",
        "odd_nodes",
        "intersections",
        "components_before",
        "self_loops",
        "bbox",
        "elapsed_s",
    ] {
        assert!(v.get(k).is_some(), "missing {k} in {v}");
    }
    assert_eq!(v["nodes"], 5);
    assert_eq!(v["edges"], 8);
    assert_eq!(v["bbox"].as_array().unwrap().len(), 4);
    // Human output too.
    let o = bin()
        .args(["graph", fx("tiny_grid.osm.pbf").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("nodes 5  edges 8"));
}

#[test]
fn graph_options_and_exports() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("g.geojson");
    let v = json(&[
        "graph",
        "synthetic:demo",
        "--densify",
        "20",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(v["edges"].as_u64().unwrap() > 150);
    let back = json(&["graph", out.to_str().unwrap()]);
    assert_eq!(back["edges"], v["edges"]);
    let csv = dir.path().join("g_edges.csv");
    json(&[
        "graph",
        "synthetic:demo",
        "--profile",
        "walk",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(dir.path().join("g_nodes.csv").exists());
    let nav2 = dir.path().join("g.nav2.geojson");
    let a = json(&[
        "graph",
        "synthetic:demo",
        "--consolidate",
        "15",
        "--out",
        nav2.to_str().unwrap(),
    ]);
    let b = json(&["graph", nav2.to_str().unwrap()]);
    assert_eq!(a["edges"], b["edges"]);
    // Dead-end pruning: fewer nodes and length, no dead end left, the report says what went.
    let full = json(&["graph", "synthetic:demo"]);
    let pruned = json(&["graph", "synthetic:demo", "--prune-dead-ends"]);
    assert_eq!(pruned["dead_ends"], 0);
    let removed = pruned["pruned"]["removed_length_m"].as_f64().unwrap();
    let (lf, lp) = (
        full["total_length_m"].as_f64().unwrap(),
        pruned["total_length_m"].as_f64().unwrap(),
    );
    assert!((lf - removed - lp).abs() < 1e-6, "{lf} - {removed} != {lp}");
    assert!(pruned["nodes"].as_u64() < full["nodes"].as_u64());
    let osm = dir.path().join("city.osm");
    json(&["graph", "synthetic:demo", "--out", osm.to_str().unwrap()]);
    let c = json(&["graph", osm.to_str().unwrap(), "--all-components"]);
    assert_eq!(c["edges"], json(&["graph", "synthetic:demo"])["edges"]);
    // A TOML profile.
    let toml = dir.path().join("rules.toml");
    std::fs::write(&toml, "name = \"footways\"\nrequire = [\"highway\"]\nbidirectional = true\n[include]\nhighway = \"footway\"\n").unwrap();
    let f = json(&[
        "graph",
        osm.to_str().unwrap(),
        "--profile",
        toml.to_str().unwrap(),
        "--all-components",
    ]);
    assert!(f["edges"].as_u64().unwrap() >= 4, "{f}");
}

#[test]
fn bad_input_exits_2_naming_file_and_position() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(String, &str)> = vec![
        (fx("truncated.osm.pbf").display().to_string(), "byte offset"),
        (fx("broken.osm").display().to_string(), "line 18"),
        (fx("empty.osm").display().to_string(), "line 1"),
        (fx("no_roads.osm").display().to_string(), "no roads"),
        (dir.path().display().to_string(), "directory"),
        (fx("map.txt").display().to_string(), "unknown map format"),
        (fx("way_without_nodes.osm").display().to_string(), "way 999"),
        (fx("badlen_edges.csv").display().to_string(), "line 3"),
    ];
    for (file, want) in cases {
        let o = bin().args(["graph", &file]).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{file}: {err}");
        assert!(
            err.contains(&file) || err.contains(file.rsplit('/').next().unwrap()),
            "{file}: {err}"
        );
        assert!(err.contains(want), "{file}: expected `{want}` in: {err}");
    }
    let o = bin()
        .args(["graph", "synthetic:demo", "--bbox", "1,2,3"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = bin()
        .args(["graph", "synthetic:demo", "--profile", "nope"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
