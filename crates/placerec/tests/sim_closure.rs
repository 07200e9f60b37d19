//! Verification on simulated scans: a true revisit is accepted with the right relative pose;
//! a scene-aliased false match (two places 100 m apart on a uniform street) is retrieved by
//! the descriptor but rejected by verification.

use lidar::{Lidar, Noise, Pattern, SensorPose, KITTI_SENSOR_HEIGHT_M};
use placerec::icp::{IcpParams, Target};
use placerec::verify::{assess, verify, Rejection, VerifyParams};
use placerec::{Method, PlaceDatabase, PlaceDescriptor};
use world3d::{Material, SceneBuilder};

fn pose(x: f64, y: f64, yaw: f64) -> SensorPose {
    SensorPose {
        position_m: [x, y, KITTI_SENSOR_HEIGHT_M],
        yaw_rad: yaw,
    }
}

#[path = "common/varied_street.rs"]
mod varied_street;
use varied_street::varied;

/// A uniform street: continuous façades at y = ±8, nothing else.
fn corridor() -> world3d::World3d {
    let mut b = SceneBuilder::new([-300.0, -50.0, 300.0, 50.0], 0.25, Material::Road).unwrap();
    b.aabb([-300.0, 8.0, 300.0, 14.0], 0.0, 10.0, Material::Building);
    b.aabb([-300.0, -14.0, 300.0, -8.0], 0.0, 10.0, Material::Building);
    b.build()
}

fn points(l: &Lidar, p: &SensorPose, frame: u64) -> Vec<[f32; 3]> {
    l.scan(p, frame, 11).points
}

#[test]
fn a_true_revisit_is_accepted_with_its_relative_pose() {
    let w = varied();
    let l = Lidar::new(&w, Pattern::kitti_hdl64e(), Noise::default());
    let a = points(&l, &pose(0.0, 0.0, 0.0), 1);
    // Revisit 1.5 m ahead, 0.6 m aside, turned by 20°.
    let yaw_b = 20.0f64.to_radians();
    let b = points(&l, &pose(1.5, 0.6, yaw_b), 2);
    for m in [Method::ScanContext, Method::Iris] {
        let (d, yaw) = PlaceDescriptor::compute(m, &a, 1.73)
            .distance(&PlaceDescriptor::compute(m, &b, 1.73))
            .unwrap();
        println!(
            "{m:?} revisit distance {d:.3} yaw {:.1} deg",
            yaw.to_degrees()
        );
    }
    // The database holds the revisited place (id 7) and a different place along the street
    // (id 8); the query retrieves the revisit first.
    let elsewhere = points(&l, &pose(60.0, 0.0, 0.0), 3);
    let mut db = PlaceDatabase::new();
    db.insert(7, PlaceDescriptor::compute(Method::Iris, &b, 1.73));
    db.insert(8, PlaceDescriptor::compute(Method::Iris, &elsewhere, 1.73));
    let cands = db.query(&PlaceDescriptor::compute(Method::Iris, &a, 1.73), 2, |_| {
        false
    });
    println!("candidates {cands:?}");
    assert_eq!(cands[0].id, 7);
    let target = Target::new(&b, &IcpParams::default()).unwrap();
    let v = assess(&a, &target, cands[0].yaw_rad, &VerifyParams::default()).unwrap();
    println!(
        "revisit: fitness {:.3} rmse {:.3} xy info eigenvalues {:.3?} pose {:?} rejection {:?}",
        v.icp.fitness,
        v.icp.rmse_m,
        v.icp.xy_information_eigenvalues(),
        v.icp.pose_se2(),
        v.rejection
    );
    let closure = verify(&a, &target, cands[0].yaw_rad, &VerifyParams::default())
        .unwrap()
        .expect("the true revisit must be accepted");
    // Truth: a's sensor in b's frame = inverse of b's pose relative to a.
    let (s, c) = yaw_b.sin_cos();
    let (dx, dy) = (-1.5, -0.6);
    let truth = [c * dx + s * dy, -s * dx + c * dy, -yaw_b];
    let est = closure.relative_pose_se2;
    assert!(
        (est[0] - truth[0]).abs() < 0.2 && (est[1] - truth[1]).abs() < 0.2,
        "{est:?} vs {truth:?}"
    );
    assert!((est[2] - truth[2]).abs() < 0.02, "{est:?} vs {truth:?}");
    // The planar information (x, y, yaw) is positive definite.
    assert!(closure.information_se2.cholesky().is_some());
}

#[test]
fn a_scene_aliased_match_is_rejected() {
    let w = corridor();
    let l = Lidar::new(&w, Pattern::kitti_hdl64e(), Noise::default());
    let a = points(&l, &pose(-50.0, 0.0, 0.0), 1);
    let b = points(&l, &pose(50.0, 0.0, 0.0), 2);
    let (d, yaw) = PlaceDescriptor::compute(Method::Iris, &a, 1.73)
        .distance(&PlaceDescriptor::compute(Method::Iris, &b, 1.73))
        .unwrap();
    let (dsc, _) = PlaceDescriptor::compute(Method::ScanContext, &a, 1.73)
        .distance(&PlaceDescriptor::compute(Method::ScanContext, &b, 1.73))
        .unwrap();
    println!("aliased: iris distance {d:.3}, scan context distance {dsc:.3}");
    // The descriptors cannot tell the two places apart ...
    assert!(d < 0.2 && dsc < 0.1, "{d} {dsc}");
    // ... verification does.
    let target = Target::new(&b, &IcpParams::default()).unwrap();
    let v = assess(&a, &target, yaw, &VerifyParams::default()).unwrap();
    println!(
        "aliased: fitness {:.3} rmse {:.3} xy info eigenvalues {:.3?} rejection {:?}",
        v.icp.fitness,
        v.icp.rmse_m,
        v.icp.xy_information_eigenvalues(),
        v.rejection
    );
    assert_eq!(v.rejection, Some(Rejection::Degenerate));
    assert!(verify(&a, &target, yaw, &VerifyParams::default())
        .unwrap()
        .is_none());
}
