//! Predictive validity on a real crop (the first Table 2 map): distinct circuits, every
//! mission simulated, ρ defined or explained, the files written. Skips with a notice without
//! `../shared/data`, fails then with `OSM_ALC_REQUIRE_DATA=1`.

use mission_engine::predictive::{run, PredictiveSpec, Predictor};
use mission_engine::{MapOptions, MapSpec};

#[test]
fn predictive_validity_on_a_real_crop() {
    let file = testdata::require_data!("osm/graphhopper_andorra.osm.pbf");
    let spec: MapSpec = format!("{}@1.52984,42.50470,1.53349,42.50741", file.display())
        .parse()
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let s = run(
        &PredictiveSpec {
            maps: vec![spec],
            map_options: MapOptions {
                prune_dead_ends: true,
                ..MapOptions::default()
            },
            circuits: 6,
            seeds: 2,
            sample_seed: 1,
            bootstrap: 200,
            plan_attempts: 200,
            out: dir.path().join("p"),
            resume: false,
        },
        &|| {},
    )
    .unwrap();
    let m = &s.maps[0];
    assert_eq!(m.circuits.len(), 6);
    assert_eq!(s.missions, 7 * 2);
    assert!(m.circuit_length_m > 500.0, "{}", m.circuit_length_m);
    // every circuit has the same length, so Eq. 5 ranks them by D-opt alone; the predictions
    // are finite and positive
    for c in &m.circuits {
        assert!(
            c.predictions.iter().all(|p| p.is_finite() && *p > 0.0),
            "{c:?}"
        );
        assert!(c.ape_mean_m > 0.0 && c.uncertainty_mean > 0.0);
    }
    assert_eq!(m.correlations.len(), Predictor::ALL.len() * 2);
    for c in &m.correlations {
        match &c.rho {
            Some(r) => assert!(r.ci_low <= r.rho && r.rho <= r.ci_high, "{c:?}"),
            None => assert!(c.note.is_some()),
        }
    }
    assert!((0.0..=1.0).contains(&m.plan.eq5_percentile));
    for f in ["predictive.json", "predictive.md", "report.html"] {
        assert!(dir.path().join("p").join(f).is_file(), "{f}");
    }
}

/// A resumed run reads the finished maps instead of running them, and writes the same
/// `predictive.json` as a fresh run; a run with fewer maps reuses them too.
#[test]
fn a_resumed_run_reuses_finished_maps() {
    let dir = tempfile::tempdir().unwrap();
    let spec = |maps: &[&str], resume: bool| PredictiveSpec {
        maps: maps.iter().map(|m| m.parse().unwrap()).collect(),
        map_options: MapOptions {
            prune_dead_ends: true,
            ..MapOptions::default()
        },
        circuits: 4,
        seeds: 2,
        sample_seed: 3,
        bootstrap: 100,
        plan_attempts: 50,
        out: dir.path().join("r"),
        resume,
    };
    let count = std::sync::atomic::AtomicUsize::new(0);
    let tick = || {
        count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    };
    let both = ["synthetic:3:20", "synthetic:4:20"];
    let fresh = run(&spec(&both, false), &tick).unwrap();
    assert_eq!(
        count.load(std::sync::atomic::Ordering::Relaxed),
        fresh.missions
    );
    let json = std::fs::read(dir.path().join("r/predictive.json")).unwrap();
    count.store(0, std::sync::atomic::Ordering::Relaxed);
    let again = run(&spec(&both, true), &tick).unwrap();
    assert_eq!(
        count.load(std::sync::atomic::Ordering::Relaxed),
        0,
        "nothing re-run"
    );
    assert_eq!(again.missions, fresh.missions);
    assert_eq!(
        std::fs::read(dir.path().join("r/predictive.json")).unwrap(),
        json
    );
    // one map of the two: reused, and its figures do not depend on the other map
    let one = run(&spec(&both[1..], true), &tick).unwrap();
    assert_eq!(count.load(std::sync::atomic::Ordering::Relaxed), 0);
    let a = serde_json::to_value(&one.maps[0]).unwrap();
    let b = serde_json::to_value(&fresh.maps[1]).unwrap();
    assert_eq!(a, b);
    // without --resume the store starts over
    run(&spec(&both[1..], false), &tick).unwrap();
    assert_eq!(
        count.load(std::sync::atomic::Ordering::Relaxed),
        one.maps[0].missions
    );
}
