//! `osm-alc experiment` end to end on a small synthetic city: the Table 2 files, their rows,
//! the paired comparison, and exit code 2 on an unknown strategy.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_osm-alc"))
}

#[test]
fn experiment_writes_table2_and_results() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t2");
    let o = bin()
        .args([
            "experiment",
            "synthetic:3:20",
            "--prune-dead-ends",
            "--seeds",
            "2",
            "--strategies",
            "none,paper,resistance",
            "--plan-attempts",
            "200",
            "--no-report",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("table2.md")).unwrap();
    assert!(
        md.contains("| paper |") && md.contains("| resistance − paper |"),
        "{md}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(v["missions"], 6);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "one row per ALC strategy on the one map");
    for r in rows {
        let (w, wo) = (
            r["length_with_m"]["mean"].as_f64().unwrap(),
            r["length_without_m"]["mean"].as_f64().unwrap(),
        );
        // a re-planned mission still covers the whole plan: never much shorter than without
        assert!(w > 0.9 * wo, "{r}");
        assert!(r["ape_with_m"]["mean"].as_f64().unwrap().is_finite());
        assert_eq!(r["ape_with_m"]["n"], 2);
    }
    assert_eq!(v["paired"][0]["strategy"], "resistance");
}

#[test]
fn unknown_strategy_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let o = bin()
        .args([
            "experiment",
            "synthetic:3:20",
            "--strategies",
            "nope",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown strategy `nope`"));
}
