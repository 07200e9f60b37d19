//! Place retrieval and verification: one LiDAR-Iris distance (coarse-aligned, and the
//! exhaustive shift search over 360 columns), one `PlaceDatabase::query` (k = 3: the 22
//! nearest keys re-ranked by the Iris distance) over a database of 300 synthetic places, and
//! on simulated HDL-64E scans the descriptor, an ICP target and the verification of a true
//! revisit and of a false match. Run: `cargo bench -p placerec --bench retrieval`.

use placerec::icp::{IcpParams, Target};
use placerec::iris::Iris;
use placerec::verify::{assess, VerifyParams};
use placerec::{Method, PlaceDatabase, PlaceDescriptor};
use std::sync::{LazyLock, Mutex};

#[path = "../tests/common/varied_street.rs"]
mod varied_street;

/// `n` points over a place whose surface height depends on (range, azimuth) through
/// `place`, turned by `rot` about z (a counter-based generator: reproducible).
fn scene(place: u32, rot: f32, n: usize) -> Vec<[f32; 3]> {
    let mut x = place.wrapping_mul(2_654_435_761).wrapping_add(17);
    let mut rnd = || {
        x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (x >> 8) as f32 / (1u32 << 24) as f32
    };
    let ph = place as f32 * 0.37;
    let (s, c) = rot.sin_cos();
    (0..n)
        .map(|_| {
            let a = rnd() * std::f32::consts::TAU;
            let r = 3.0 + 60.0 * rnd();
            let h = 3.0
                * ((a + ph).sin() + 0.5 * ((2.0 + ph) * a).cos() + (r * 0.2 + ph).cos()).abs()
                - 1.5;
            let (px, py) = (r * a.cos(), r * a.sin());
            [c * px - s * py, s * px + c * py, h]
        })
        .collect()
}

struct Setup {
    /// Behind a mutex: `query` takes `&mut self` (it may fold new keys into the tree).
    db: Mutex<PlaceDatabase>,
    query: PlaceDescriptor,
    other: PlaceDescriptor,
}

static SETUP: LazyLock<Setup> = LazyLock::new(|| {
    let mut db = PlaceDatabase::new();
    for p in 0..300 {
        db.insert(
            u64::from(p),
            PlaceDescriptor::compute(Method::Iris, &scene(p, 0.0, 20_000), 1.73),
        );
    }
    Setup {
        db: Mutex::new(db),
        query: PlaceDescriptor::compute(Method::Iris, &scene(42, 1.0, 20_000), 1.73),
        other: PlaceDescriptor::compute(Method::Iris, &scene(7, 0.0, 20_000), 1.73),
    }
});

#[divan::bench]
fn iris_distance() -> Option<(f32, f32)> {
    let s = &*SETUP;
    divan::black_box(&s.query).distance(divan::black_box(&s.other))
}

#[divan::bench]
fn iris_distance_exhaustive() -> (f32, f32) {
    let s = &*SETUP;
    match (&s.query, &s.other) {
        (PlaceDescriptor::Iris(a), PlaceDescriptor::Iris(b)) => {
            divan::black_box(a).distance_exhaustive(divan::black_box::<&Iris>(b))
        }
        _ => (1.0, 0.0),
    }
}

#[divan::bench]
fn query_k3_of_300() -> usize {
    let s = &*SETUP;
    let mut db = s.db.lock().unwrap_or_else(|e| e.into_inner());
    db.query(divan::black_box(&s.query), 3, |_| false).len()
}

/// Simulated HDL-64E scans (about 120,000 points, as in a mission) of a street with varied
/// buildings: a revisit 1.5 m ahead and turned by 20° (ICP accepts it) and a place 60 m
/// along the street (ICP rejects it).
struct Scans {
    a: Vec<[f32; 3]>,
    revisit: Vec<[f32; 3]>,
    elsewhere: Vec<[f32; 3]>,
}

static SCANS: LazyLock<Scans> = LazyLock::new(|| {
    use lidar::{Lidar, Noise, Pattern, SensorPose, KITTI_SENSOR_HEIGHT_M};
    let w = varied_street::varied();
    let l = Lidar::new(&w, Pattern::kitti_hdl64e(), Noise::default());
    let pose = |x: f64, y: f64, yaw: f64| SensorPose {
        position_m: [x, y, KITTI_SENSOR_HEIGHT_M],
        yaw_rad: yaw,
    };
    let a = l.scan(&pose(0.0, 0.0, 0.0), 1, 11).points;
    let revisit = l.scan(&pose(1.5, 0.6, 20.0f64.to_radians()), 2, 11).points;
    let elsewhere = l.scan(&pose(60.0, 0.0, 0.0), 3, 11).points;
    Scans {
        a,
        revisit,
        elsewhere,
    }
});

/// LiDAR-Iris of one simulated HDL-64E scan.
#[divan::bench]
fn iris_descriptor_sim_scan() -> PlaceDescriptor {
    let s = &*SCANS;
    PlaceDescriptor::compute(Method::Iris, divan::black_box(&s.a), 1.73)
}

/// An ICP target (downsampling, k-d tree, normals) of one simulated scan.
#[divan::bench]
fn icp_target_sim_scan() -> usize {
    let s = &*SCANS;
    Target::new(divan::black_box(&s.revisit), &IcpParams::default())
        .map(|t| t.len())
        .unwrap_or(0)
}

/// Verification of the true revisit (accepted), from the yaw guess −20°, with its target
/// built (a candidate not in the front end's cache).
#[divan::bench]
fn verify_revisit_sim() -> bool {
    let s = &*SCANS;
    let Ok(target) = Target::new(&s.revisit, &IcpParams::default()) else {
        return false;
    };
    let v = assess(
        divan::black_box(&s.a),
        &target,
        -20.0f32.to_radians(),
        &VerifyParams::default(),
    );
    v.map(|v| v.accepted()).unwrap_or(false)
}

/// Verification of a place 60 m away (rejected), with the target built.
#[divan::bench]
fn verify_elsewhere_sim() -> bool {
    let s = &*SCANS;
    let Ok(target) = Target::new(&s.revisit, &IcpParams::default()) else {
        return false;
    };
    let v = assess(
        divan::black_box(&s.elsewhere),
        &target,
        0.0,
        &VerifyParams::default(),
    );
    v.map(|v| v.accepted()).unwrap_or(false)
}

fn main() {
    divan::main();
}
