//! The `resistance` strategy decides by predicted benefit.

mod common;
use arcroute::NodeIx;
use common::*;
use planner::alc::resistance::{ResistanceAlc, ResistanceParams};
use planner::{Decision, MissionState, Strategy};

fn with_slam<'a>(f: &'a Fixture, slam: &'a AnchoredSlam) -> MissionState<'a> {
    let mut st = f.state();
    st.slam = slam;
    st.covariance = alc_types::Cov3::diag([slam.var_current, slam.var_current, 1e-4]);
    st
}

#[test]
fn detours_to_an_anchored_place_when_the_plan_closes_no_loop_soon() {
    let (f, slam) = wasteful_rest();
    let st = with_slam(&f, &slam);
    let mut s = ResistanceAlc::default();
    match s.decide(&st).unwrap() {
        Decision::Replace { route, loop_target } => {
            // 11→12→6 reaches the visited node 6 first (200 m).
            assert_eq!(loop_target, Some(NodeIx(5)));
            assert_eq!(&route.nodes[..3], &ix(&[11, 12, 6])[..]);
            assert_eq!(route.nodes.last(), Some(&NodeIx(0)));
        }
        Decision::Continue => panic!("expected a detour: {:?}", s.replans()),
    }
    let rec = &s.replans()[0];
    assert_eq!(rec.chosen, Some(NodeIx(5)));
    assert!(rec.score > 0.0 && rec.extra_m < 0.0, "{rec:?}");
}

#[test]
fn keeps_the_plan_when_it_revisits_a_place_as_soon() {
    let g = paper_example();
    let r1 = route_through(&g, &ix(&[1, 2, 3, 4, 5, 2, 3, 4, 6, 7, 8, 11]));
    // The plan itself goes 11→12→6 first: the same closure as the best detour.
    let rest = route_through(
        &g,
        &ix(&[11, 12, 6, 12, 1, 12, 11, 10, 9, 8, 9, 10, 11, 12, 1]),
    );
    let f = Fixture::new(g, r1, rest, 6.0);
    let slam = AnchoredSlam {
        current: f.slam.keyframes - 1,
        var_current: 36.0,
    };
    let st = with_slam(&f, &slam);
    let mut s = ResistanceAlc::default();
    assert_eq!(s.decide(&st).unwrap(), Decision::Continue);
}

#[test]
fn small_uncertainty_does_not_pay_for_a_detour() {
    let g = paper_example();
    let r1 = route_through(&g, &ix(&[1, 2, 3, 4, 5, 2, 3, 4, 6, 7, 8, 11]));
    let rest = route_through(&g, &ix(&[11, 10, 9, 8, 11, 12, 6, 12, 1]));
    let f = Fixture::new(g, r1, rest, 0.01);
    let slam = AnchoredSlam {
        current: f.slam.keyframes - 1,
        var_current: 1e-4,
    };
    let st = with_slam(&f, &slam);
    let mut s = ResistanceAlc::default();
    assert_eq!(s.decide(&st).unwrap(), Decision::Continue);
}

/// At node 11 of the worked example with a wasteful rest that revisits nothing for 450 m, every
/// old keyframe well anchored and the current pose 6 m uncertain.
fn wasteful_rest() -> (Fixture, AnchoredSlam) {
    let g = paper_example();
    let r1 = route_through(&g, &ix(&[1, 2, 3, 4, 5, 2, 3, 4, 6, 7, 8, 11]));
    let rest = route_through(&g, &ix(&[11, 10, 9, 8, 7, 8, 11, 12, 6, 12, 1]));
    let f = Fixture::new(g, r1, rest, 6.0);
    let slam = AnchoredSlam {
        current: f.slam.keyframes - 1,
        var_current: 36.0,
    };
    (f, slam)
}

#[test]
fn a_detector_that_rarely_recognises_places_makes_detours_pay_less() {
    let (f, slam) = wasteful_rest();
    let st = with_slam(&f, &slam);
    let mut sure = ResistanceAlc::default();
    assert!(matches!(
        sure.decide(&st).unwrap(),
        Decision::Replace { .. }
    ));
    let saving_sure = sure.replans()[0].score;
    // A detector that almost never fires: the expected benefit p × benefit vanishes.
    let model = |p: f64| {
        Some(planner::DetectorModel {
            radius_m: 10.0,
            detection_probability: p,
        })
    };
    let never = MissionState {
        detector: model(1e-4),
        ..st
    };
    let mut s = ResistanceAlc::default();
    assert_eq!(s.decide(&never).unwrap(), Decision::Continue);
    // A weak one (about one passage in three): a detour may still pay, but less.
    let weak = MissionState {
        detector: model(0.03),
        ..st
    };
    let mut s = ResistanceAlc::default();
    if let Decision::Replace { .. } = s.decide(&weak).unwrap() {
        assert!(s.replans()[0].score < saving_sure);
    }
}

#[test]
fn no_detour_beyond_the_length_budget_or_without_a_clear_saving() {
    let (f, slam) = wasteful_rest();
    let st = with_slam(&f, &slam);
    // The wasteful rest is longer than the detour's: a budget of 0 still allows it (extra < 0).
    let mut s = ResistanceAlc::new(ResistanceParams {
        length_budget: 0.0,
        ..ResistanceParams::default()
    });
    assert!(matches!(s.decide(&st).unwrap(), Decision::Replace { .. }));
    assert!(s.replans()[0].extra_m <= 0.0);
    // Asking for a net saving of 100 × the plan's error integral (the net includes the
    // shorter rest's length credit, so 1 × is reachable here): never.
    let mut s = ResistanceAlc::new(ResistanceParams {
        min_saving: 100.0,
        ..ResistanceParams::default()
    });
    assert_eq!(s.decide(&st).unwrap(), Decision::Continue);
    assert_eq!(s.replans().len(), 1, "evaluated, declined");
    assert_eq!(s.replans()[0].chosen, None);
}
