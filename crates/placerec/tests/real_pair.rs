//! Real-data checks on KITTI / SemanticKITTI / nuScenes scans (shared data): the
//! SemanticKITTI loop pair must rank first for both descriptors among all real scans, and
//! ICP must align it. Run with `--nocapture` to see the figures reported in
//! docs/results/sensor.md.

use placerec::icp::{IcpParams, Target};
use placerec::verify::{assess, VerifyParams};
use placerec::{Method, PlaceDatabase, PlaceDescriptor};

const PAIR: [&str; 2] = [
    "lidar/semantickitti_loop_pair/000720.bin",
    "lidar/semantickitti_loop_pair/001500.bin",
];
const OTHERS: [&str; 8] = [
    "lidar/kitti_odometry_seq00_velodyne/000000.bin",
    "lidar/kitti_odometry_seq00_velodyne/000001.bin",
    "lidar/kitti_odometry_seq00_velodyne/000002.bin",
    "lidar/kitti_odometry_seq00_velodyne/000003.bin",
    "lidar/kitti_odometry_seq00_velodyne/000004.bin",
    "lidar/kitti_odometry_seq00_velodyne/000005.bin",
    "lidar/kitti_object_000008.bin",
    "lidar/nuscenes_n015-2018-07-24-11-22-45+0800__LIDAR_TOP__1532402927647951.pcd.bin",
];

fn load(rel: &str) -> Option<Vec<[f32; 3]>> {
    let path = testdata::data_file(rel)?;
    let cloud = terrain::cloud::read_any(&path).unwrap();
    Some(
        cloud
            .points
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect(),
    )
}

fn short(rel: &str) -> &str {
    rel.rsplit('/').next().unwrap_or(rel)
}

#[test]
fn the_real_revisit_ranks_first_for_both_descriptors() {
    let mut scans = Vec::new();
    for rel in PAIR.iter().chain(OTHERS.iter()) {
        let Some(s) = load(rel) else { return };
        scans.push((*rel, s));
    }
    for method in [Method::ScanContext, Method::Iris] {
        let descs: Vec<PlaceDescriptor> = scans
            .iter()
            .map(|(_, s)| PlaceDescriptor::compute(method, s, 1.73))
            .collect();
        for (q, partner) in [(0usize, 1usize), (1, 0)] {
            let mut ranked: Vec<(f32, f32, &str)> = (0..descs.len())
                .filter(|&i| i != q)
                .map(|i| {
                    let (d, yaw) = descs[q].distance(&descs[i]).unwrap();
                    (d, yaw, short(scans[i].0))
                })
                .collect();
            ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
            println!("{method:?} query {}:", short(scans[q].0));
            for (d, yaw, name) in &ranked {
                println!(
                    "  {name:<70} distance {d:.4} yaw {:.1} deg",
                    yaw.to_degrees()
                );
            }
            let margin = ranked[1].0 - ranked[0].0;
            println!("  margin to the next candidate {margin:.4}");
            assert_eq!(
                ranked[0].2,
                short(scans[partner].0),
                "{method:?}: the revisit must rank first"
            );
            assert!(margin > 0.0);
            // The same through the database (k-d tree retrieval, then re-ranking).
            let mut db = PlaceDatabase::new();
            for (i, d) in descs.iter().enumerate() {
                if i != q {
                    db.insert(i as u64, d.clone());
                }
            }
            let best = db.query(&descs[q], 1, |_| false);
            assert_eq!(best[0].id, partner as u64, "{method:?}: database query");
        }
    }
}

#[test]
fn icp_aligns_the_real_pair() {
    let (Some(a), Some(b)) = (load(PAIR[0]), load(PAIR[1])) else {
        return;
    };
    let da = PlaceDescriptor::compute(Method::Iris, &a, 1.73);
    let db = PlaceDescriptor::compute(Method::Iris, &b, 1.73);
    let (_, yaw) = da.distance(&db).unwrap();
    let p = VerifyParams::default();
    let target = Target::new(&b, &IcpParams::default()).unwrap();
    let v = assess(&a, &target, yaw, &p).unwrap();
    let t = v.icp.transform;
    let (r, pi, y) = t.rotation.euler_angles();
    println!(
        "ICP 000720 -> 001500: init yaw {:.2} deg; fitness {:.3}, rmse {:.3} m, inliers {}, iterations {}, converged {}",
        yaw.to_degrees(),
        v.icp.fitness,
        v.icp.rmse_m,
        v.icp.inliers,
        v.icp.iterations,
        v.icp.converged
    );
    println!(
        "  translation [{:.3}, {:.3}, {:.3}] m, roll {:.2} pitch {:.2} yaw {:.2} deg",
        t.translation.x,
        t.translation.y,
        t.translation.z,
        r.to_degrees(),
        pi.to_degrees(),
        y.to_degrees()
    );
    println!("  information (x, y, yaw):\n{}", v.icp.information_se2());
    println!(
        "  xy information eigenvalues {:.1?} 1/m^2; verdict {:?}",
        v.icp.xy_information_eigenvalues(),
        v.rejection
    );
    assert!(v.accepted(), "{:?}", v.rejection);
}

/// The coarse-to-fine ICP schedule (a quarter of the source points while the correspondence
/// distance shrinks) with on-demand normals and the early stop gives the real pair the
/// alignment of the plain schedule (every point at every iteration, every normal computed,
/// no early stop), and the coarse-aligned LiDAR-Iris distance is the exhaustive one.
#[test]
fn the_fast_paths_keep_the_real_pair() {
    let (Some(a), Some(b)) = (load(PAIR[0]), load(PAIR[1])) else {
        return;
    };
    let (PlaceDescriptor::Iris(da), PlaceDescriptor::Iris(db)) = (
        PlaceDescriptor::compute(Method::Iris, &a, 1.73),
        PlaceDescriptor::compute(Method::Iris, &b, 1.73),
    ) else {
        unreachable!("Method::Iris gives an Iris descriptor")
    };
    use placerec::Descriptor;
    let (d, yaw) = da.distance(&db);
    let (de, yawe) = da.distance_exhaustive(&db);
    println!(
        "Iris distance coarse {d:.4} (yaw {:.1} deg), exhaustive {de:.4} (yaw {:.1} deg)",
        yaw.to_degrees(),
        yawe.to_degrees()
    );
    assert_eq!((d.to_bits(), yaw.to_bits()), (de.to_bits(), yawe.to_bits()));
    let fast = VerifyParams::default();
    let plain = VerifyParams {
        icp: IcpParams {
            coarse_stride: 1,
            ..IcpParams::default()
        },
        abandon_fraction: 0.0,
        ..VerifyParams::default()
    };
    let vf = assess(&a, &Target::new(&b, &fast.icp).unwrap(), yaw, &fast).unwrap();
    let vp = assess(&a, &Target::new(&b, &plain.icp).unwrap(), yaw, &plain).unwrap();
    let diff = vp.icp.transform.inverse() * vf.icp.transform;
    println!(
        "fast: fitness {:.4} rmse {:.4} m, {} iterations; plain: fitness {:.4} rmse {:.4} m, {} iterations; difference {:.4} m, {:.4} deg",
        vf.icp.fitness,
        vf.icp.rmse_m,
        vf.icp.iterations,
        vp.icp.fitness,
        vp.icp.rmse_m,
        vp.icp.iterations,
        diff.translation.vector.norm(),
        diff.rotation.angle().to_degrees()
    );
    assert!(vf.accepted() && vp.accepted());
    assert!(diff.translation.vector.norm() < 0.02, "{diff:?}");
    assert!(diff.rotation.angle() < 0.05f64.to_radians());
    assert!((vf.icp.fitness - vp.icp.fitness).abs() < 0.01);
    assert!((vf.icp.rmse_m - vp.icp.rmse_m).abs() < 0.005);
}
