//! Missions with the sensor front end (LiDAR over the 3-D world, place recognition, ICP) and
//! the model front end's fixed figures.

use arcroute::Route;
use planner::FollowRoute;
use roadgraph::NodeIx;
use sim::mission::{run_mission, FrontEnd, MissionConfig};
use sim::world::{World, WorldParams};

/// Twice around one block (a 2 × 2 grid, 60 m sides): the second lap revisits the first.
fn two_laps() -> (roadgraph::RoadGraph, Route) {
    let g = roadgraph::synthetic::grid(2, 2, 60.0);
    let lap = arcroute::cpp::chinese_postman(&g, NodeIx(0)).unwrap().route;
    let mut nodes = lap.nodes.clone();
    nodes.extend_from_slice(&lap.nodes[1..]);
    let mut steps = lap.steps.clone();
    steps.extend_from_slice(&lap.steps);
    let plan = Route {
        nodes,
        steps,
        length_m: 2.0 * lap.length_m,
    };
    (g, plan)
}

#[test]
fn a_sensor_mission_accepts_true_closures_on_a_real_revisit() {
    let (g, plan) = two_laps();
    let w = World::new(&g, &WorldParams::default(), 3).unwrap();
    let cfg = MissionConfig {
        front_end: FrontEnd::Sensor(sim::mission::SensorParams {
            every_keyframes: 2,
            ..Default::default()
        }),
        ..MissionConfig::default()
    };
    let r = run_mission(&g, &w, &plan, &mut FollowRoute, &cfg, 7).unwrap();
    let log = r
        .sensor
        .as_ref()
        .expect("the sensor front end keeps its log");
    println!(
        "scans {} (mean {:.0} points), candidates {}, verified {}, accepted {} ({} false), \
         true places rejected {}; rejections {:?}; timings {:?}",
        log.scans,
        log.mean_scan_points,
        log.candidates,
        log.verified,
        log.accepted,
        log.accepted_false,
        log.rejected_true,
        log.rejections(),
        log.timings
    );
    assert!(log.scans >= r.keyframes.len() / 2);
    let true_accepted = log
        .keyframes
        .iter()
        .flat_map(|k| &k.candidates)
        .filter(|c| c.rejection.is_none() && c.true_place)
        .count();
    assert!(true_accepted >= 1, "{log:?}");
    // Every accepted closure is in the back end, flagged false when it is.
    assert_eq!(r.loop_closures.len(), log.accepted);
    assert_eq!(r.metrics.false_positive_closures, log.accepted_false);
    // The closures are between laps, never within the excluded recent keyframes.
    for c in &r.loop_closures {
        assert!(c.to.index() - c.from.index() >= 30, "{c:?}");
    }
    // Deterministic.
    let again = run_mission(&g, &w, &plan, &mut FollowRoute, &cfg, 7).unwrap();
    assert_eq!(again.loop_closures.len(), r.loop_closures.len());
    assert_eq!(again.keyframes, r.keyframes);
}

#[test]
fn bad_front_end_parameters_are_refused_with_the_name() {
    let (g, plan) = two_laps();
    let w = World::new(&g, &WorldParams::default(), 3).unwrap();
    let cfg = MissionConfig {
        front_end: FrontEnd::Sensor(sim::mission::SensorParams {
            min_xy_ratio: 2.0,
            ..Default::default()
        }),
        ..MissionConfig::default()
    };
    let e = run_mission(&g, &w, &plan, &mut FollowRoute, &cfg, 7).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("sensor parameter min_xy_ratio = 2.0") && msg.contains("[0, 1]"),
        "{msg}"
    );
    assert_eq!(
        alc_types::Classify::class(&e),
        alc_types::ErrorClass::BadInput
    );
}
