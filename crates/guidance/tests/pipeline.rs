//! The whole frame: exits on a synthetic T junction, and the bad-input fallbacks.

use guidance::{
    ChoiceSource, Grid, GridParams, Guidance, GuidanceParams, PointClass, Pose2, ScoreMethod,
};

/// A grid around the origin with an east-west road (|y| < 3 m) and a road going north
/// (|x| < 3 m, y > 0); everything else is obstacle.
fn t_junction() -> Grid {
    let mut g = Grid::new(GridParams::default(), [0.0, 0.0]).unwrap();
    g.decay_to(0.0);
    let mut y: f64 = -19.95;
    while y < 20.0 {
        let mut x: f64 = -19.95;
        while x < 20.0 {
            let road = y.abs() < 3.0 || (x.abs() < 3.0 && y > 0.0);
            g.insert(
                [x, y],
                if road {
                    PointClass::Road
                } else {
                    PointClass::Blocked
                },
            );
            x += 0.1;
        }
        y += 0.1;
    }
    g
}

#[test]
fn t_junction_exit_toward_the_osm_waypoint() {
    let grid = t_junction();
    for score in [ScoreMethod::paper(), ScoreMethod::released()] {
        for (osm, want) in [
            ([4.0, 30.0], [0.0, 20.0]),
            ([30.0, 4.0], [20.0, 0.0]),
            ([-30.0, -4.0], [-20.0, 0.0]),
        ] {
            let mut g = Guidance::new(GuidanceParams {
                score,
                ..GuidanceParams::default()
            });
            let robot = Pose2::new(-2.0, -1.0, 0.3);
            let c = g.step(&grid, robot, osm, 0.0);
            assert_eq!(c.source, ChoiceSource::Exit, "{:?}", c.reason);
            let d = (c.waypoint[0] - want[0]).hypot(c.waypoint[1] - want[1]);
            assert!(
                d < 4.0,
                "{score:?} osm {osm:?}: chose {:?}, want near {want:?}",
                c.waypoint
            );
        }
    }
}

#[test]
fn smoothing_averages_recent_choices() {
    let grid = t_junction();
    let mut g = Guidance::new(GuidanceParams {
        smoothing: 5,
        smoothing_reset_m: 100.0,
        ..GuidanceParams::default()
    });
    let robot = Pose2::new(0.0, 0.0, 0.0);
    let a = g.step(&grid, robot, [30.0, 0.0], 0.0);
    // A move of the OSM target (below the reset distance) to the north exit blends the
    // two choices.
    let b = g.step(&grid, robot, [4.0, 30.0], 0.1);
    assert_eq!(a.source, ChoiceSource::Exit, "{:?}", a.reason);
    let raw = b.raw_exit.unwrap();
    let mid = [
        (a.waypoint[0] + raw[0]) / 2.0,
        (a.waypoint[1] + raw[1]) / 2.0,
    ];
    assert!((b.waypoint[0] - mid[0]).abs() < 1e-9 && (b.waypoint[1] - mid[1]).abs() < 1e-9);
}

#[test]
fn bad_input_keeps_the_osm_waypoint() {
    let osm = [5.0, 7.0];
    let robot = Pose2::new(0.0, 0.0, 0.0);
    let mut g = Guidance::new(GuidanceParams::default());

    let empty = Grid::new(GridParams::default(), [0.0, 0.0]).unwrap();
    let c = g.step(&empty, robot, osm, 0.0);
    assert_eq!((c.source, c.waypoint), (ChoiceSource::OsmFallback, osm));
    assert!(c.reason.unwrap().contains("empty grid"));

    let mut blocked = Grid::new(GridParams::default(), [0.0, 0.0]).unwrap();
    blocked.insert([1.0, 1.0], PointClass::Blocked);
    let c = g.step(&blocked, robot, osm, 0.1);
    assert_eq!((c.source, c.waypoint), (ChoiceSource::OsmFallback, osm));
    assert!(c.reason.unwrap().contains("no road in view"));

    let mut all = Grid::new(
        GridParams {
            size_m: 10.0,
            ..GridParams::default()
        },
        [0.0, 0.0],
    )
    .unwrap();
    for r in 0..100 {
        for col in 0..100 {
            all.insert(
                [-5.0 + 0.1 * col as f64 + 0.05, -5.0 + 0.1 * r as f64 + 0.05],
                PointClass::Road,
            );
        }
    }
    let c = g.step(&all, robot, osm, 0.2);
    assert_eq!((c.source, c.waypoint), (ChoiceSource::OsmFallback, osm));
    assert!(c.reason.unwrap().contains("all road"));

    let c = g.step(&t_junction(), Pose2::new(f64::NAN, 0.0, 0.0), osm, 0.3);
    assert_eq!(c.source, ChoiceSource::OsmFallback);

    // Far OSM waypoint: the best exit is > 40 m from it.
    let far = [500.0, 0.0];
    let c = g.step(&t_junction(), robot, far, 0.4);
    assert_eq!((c.source, c.waypoint), (ChoiceSource::OsmFallback, far));
    assert!(c.reason.unwrap().contains("40"));
}

#[test]
fn tiny_road_and_degenerate_grids_keep_the_osm_waypoint() {
    let osm = [5.0, 7.0];
    let robot = Pose2::new(0.0, 0.0, 0.0);
    let mut g = Guidance::new(GuidanceParams::default());
    // A few road cells among obstacles: the opening erases them, nothing to follow.
    let mut tiny = Grid::new(GridParams::default(), [0.0, 0.0]).unwrap();
    tiny.insert([-10.0, -10.0], PointClass::Blocked);
    tiny.insert([0.05, 0.05], PointClass::Road);
    tiny.insert([0.15, 0.05], PointClass::Road);
    let c = g.step(&tiny, robot, osm, 0.0);
    assert_eq!((c.source, c.waypoint), (ChoiceSource::OsmFallback, osm));
    assert!(c.reason.unwrap().contains("skeleton too small"));

    // A grid of one cell, all road: no panic, fallback.
    let one = Grid::new(
        GridParams {
            size_m: 0.1,
            ..GridParams::default()
        },
        [0.0, 0.0],
    )
    .unwrap();
    let c = g.step(&one, robot, osm, 0.1);
    assert_eq!(c.source, ChoiceSource::OsmFallback);

    // A full-size grid that is all road (the 400 × 400 case).
    let img = image::GrayImage::from_pixel(400, 400, image::Luma([255]));
    let all = Grid::from_gray(&img, 0.1, [0.0, 0.0]).unwrap();
    let c = g.step(&all, robot, osm, 0.2);
    assert_eq!((c.source, c.waypoint), (ChoiceSource::OsmFallback, osm));
    assert!(c.reason.unwrap().contains("all road"));

    // An empty picture is an error, not a panic.
    assert!(Grid::from_gray(&image::GrayImage::new(0, 0), 0.1, [0.0, 0.0]).is_err());

    // A non-finite OSM waypoint or time: kept, with a reason.
    let c = g.step(&all, robot, [f64::NAN, 1.0], 0.3);
    assert_eq!(c.source, ChoiceSource::OsmFallback);
    assert!(c.reason.unwrap().contains("non-finite"));
    let c = g.step(&all, robot, osm, f64::INFINITY);
    assert_eq!(c.source, ChoiceSource::OsmFallback);

    // The clock going backwards on a good grid does not panic and still chooses an exit.
    let t = {
        let img = image::GrayImage::from_fn(400, 400, |x, y| {
            let road = (170..230).contains(&y) || ((170..230).contains(&x) && y < 200);
            image::Luma([if road { 255 } else { 0 }])
        });
        Grid::from_gray(&img, 0.1, [0.0, 0.0]).unwrap()
    };
    let a = g.step(&t, robot, [2.0, 25.0], 5.0);
    let b = g.step(&t, robot, [2.0, 25.0], 1.0);
    assert_eq!(a.source, ChoiceSource::Exit, "{:?}", a.reason);
    assert_eq!(b.source, ChoiceSource::Exit, "{:?}", b.reason);
}

/// Issue 17: `guide clean.pbm --robot 3e8,0` (and `--osm 1e9,0`) spun at 100 % CPU inside
/// the line drawing of `render`: pixel coordinates saturated to 2^31 before drawing. Lines
/// are now clipped to the picture and far markers skipped; the pictures still show the
/// visible part.
#[test]
fn rendering_far_away_poses_finishes_and_draws_the_visible_part() {
    let grid = t_junction();
    for (robot, osm) in [
        ([3e8, 0.0], [0.0, 15.0]),
        ([0.0, 0.0], [1e9, 0.0]),
        ([-3e8, 2e8], [1e9, -1e9]),
    ] {
        let mut g = Guidance::new(GuidanceParams::default());
        let pose = Pose2::new(robot[0], robot[1], 0.3);
        let (choice, stages) = g.step_with_stages(&grid, pose, osm, 0.0);
        let Some(stages) = stages else {
            continue;
        };
        let pics = guidance::render::render(&grid, &stages, &choice, pose, osm);
        assert_eq!(pics.len(), 7);
        assert_eq!(pics[6].1.dimensions(), (400, 400));
    }
    // A robot in the picture and a waypoint 1e9 m east: the chosen-waypoint line is drawn
    // up to the picture's edge.
    let mut g = Guidance::new(GuidanceParams::default());
    let pose = Pose2::new(0.0, 0.0, 0.0);
    let (mut choice, stages) = g.step_with_stages(&grid, pose, [30.0, 0.0], 0.0);
    choice.waypoint = [1e9, 0.0];
    let pics = guidance::render::render(&grid, &stages.unwrap(), &choice, pose, [1e9, 0.0]);
    let way = &pics[6].1;
    let yellow = image::Rgb([240, 220, 0]);
    assert_eq!(*way.get_pixel(399, 200), yellow);
}

/// A grid around the origin, every 0.1 m cell fed one point: road where `road(x, y)`, else
/// blocked.
fn grid_of(road: impl Fn(f64, f64) -> bool) -> Grid {
    let mut g = Grid::new(GridParams::default(), [0.0, 0.0]).unwrap();
    g.decay_to(0.0);
    for iy in 0..400 {
        for ix in 0..400 {
            let (x, y) = (-19.95 + 0.1 * ix as f64, -19.95 + 0.1 * iy as f64);
            let class = if road(x, y) {
                PointClass::Road
            } else {
                PointClass::Blocked
            };
            g.insert([x, y], class);
        }
    }
    g
}

/// The robot's street (|y| < 3 m, east-west) and, beyond a 5 m strip of obstacle, the other
/// branch of a fork whose junction lies outside the window (8 < y < 14 m, with a side street
/// going north at 2 < x < 8 m): its skeleton is the larger one.
fn fork_outside_the_window() -> Grid {
    grid_of(|x, y| y.abs() < 3.0 || (8.0 < y && y < 14.0) || (y >= 14.0 && (x - 5.0).abs() < 3.0))
}

#[test]
fn the_robot_keeps_its_own_street_when_the_other_branch_is_larger() {
    let grid = fork_outside_the_window();
    let robot = Pose2::new(-8.0, 0.0, 0.0);
    // The OSM waypoint 15 m ahead, 4.5 m off toward the other branch.
    let osm = [7.0, 4.5];
    // The authors' largest component: the other branch, the waypoint leaves the street.
    let mut largest = Guidance::new(GuidanceParams::default());
    let c = largest.step(&grid, robot, osm, 0.0);
    assert_eq!(c.source, ChoiceSource::Exit, "{:?}", c.reason);
    assert!(c.waypoint[1] > 7.0, "largest component: {:?}", c.waypoint);
    // The robot's own road: the exit of its street ahead.
    let mut own = Guidance::new(GuidanceParams {
        own_road_max_m: 6.0,
        ..GuidanceParams::default()
    });
    let c = own.step(&grid, robot, osm, 0.0);
    assert_eq!(c.source, ChoiceSource::Exit, "{:?}", c.reason);
    assert!(
        c.waypoint[1].abs() < 3.0 && c.waypoint[0] > 10.0,
        "own road: {:?}",
        c.waypoint
    );
}

/// Two east-west carriageways (−4 < y < −0.5 and 0.5 < y < 4) with a 1 m strip of impassable
/// ground between them, obstacles beyond, and one misclassified blocked point on the road
/// at (5, −2).
fn two_carriageways() -> Grid {
    grid_of(|x, y| (0.5 < y.abs() && y.abs() < 4.0) && (x - 5.0).hypot(y + 2.0) >= 0.2)
}

#[test]
fn the_closing_does_not_bridge_impassable_ground_between_two_roads() {
    let grid = two_carriageways();
    let robot = Pose2::new(-8.0, -2.0, 0.0);
    let osm = [7.0, -2.0];
    let px = |x: f64, y: f64| grid.cell_of([x, y]).unwrap();
    let lidar = GuidanceParams {
        close: guidance::Rect::square(12),
        open: guidance::Rect::square(11),
        ..GuidanceParams::default()
    };
    // The plain closing (12 px = 1.2 m) fills the 1 m strip: one road, skeleton on the strip.
    let mut plain = Guidance::new(lidar);
    let (_, st) = plain.step_with_stages(&grid, robot, osm, 0.0);
    let st = st.unwrap();
    let (r, c) = px(0.0, 0.0);
    assert!(st.closed.get(r, c), "the plain closing bridges the strip");
    // Keeping occupied structures ≥ 0.7 m: the strip stays, the lone blocked point closes.
    let mut keep = Guidance::new(GuidanceParams {
        keep_occupied_px: 7,
        own_road_max_m: 6.0,
        ..lidar
    });
    let (choice, st) = keep.step_with_stages(&grid, robot, osm, 0.0);
    let st = st.unwrap();
    assert!(!st.closed.get(r, c), "the strip is kept out of the road");
    let (r, c) = px(5.0, -2.0);
    assert!(st.closed.get(r, c), "a lone blocked point is closed over");
    assert_eq!(choice.source, ChoiceSource::Exit, "{:?}", choice.reason);
    // The skeleton of the robot's carriageway runs along its middle (y ≈ −2.25), not on
    // the strip.
    let on_strip = st
        .opened
        .ones()
        .iter()
        .filter(|&&(r, c)| grid.cell_center(r, c)[1].abs() < 0.3)
        .count();
    assert_eq!(on_strip, 0, "no road on the strip");
    assert!(
        choice.waypoint[1] < -0.5,
        "the waypoint stays on the robot's carriageway: {:?}",
        choice.waypoint
    );
}
