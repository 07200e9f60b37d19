//! Terrain-forest labels for the steering sweeps
//! ([`SteeringLabels::Forest`](mission_data::SteeringLabels::Forest)): the terrain crate's
//! voxel sub-map, the paper's four features and a random forest label the points of each
//! steering sweep that feed the guidance grid.
//!
//! ```text
//! once per process and training key (pattern, Mid-360 frames, sensor height, grid range):
//!     world     a fixed synthetic city (roadgraph::synthetic::city, seed TRAINING_CITY_SEED,
//!               not the demo city) → world3d::from_osm with the procedural fill, no OSM
//!               offset; the LiDAR of the mission's pattern in it
//!     drive     TRAINING_STRETCHES stretches spread over the city's edges, each
//!               SWEEPS_PER_STRETCH sweeps TRAINING_SPACING_M apart at 1 m/s, the sensor at
//!               a lateral offset in [−1, 1] m from the centreline; a fresh sub-map per stretch
//!     rows      the grid's points of each sweep (below MAX_POINT_HEIGHT_M, within
//!               max_range_m), fused into the sub-map; every TRAINING_ROW_STRIDE-th point's
//!               features with its ground-truth label
//!     forest    FOREST_TREES trees, depth 12, √features, balanced class weights
//! per steering frame of a mission:
//!     fuse      the grid's points into the mission's sub-map at the actual pose, time t_k
//!               (the sub-map keeps FUSE_S seconds: the last three sweeps at the default
//!               2 m cadence and 1 m/s), features on the fused voxels
//!     label     the forest's class of each point
//! ```
//!
//! Train and test differ: the training city is none of the maps a mission runs on (its
//! seed is not the demo city's and its world has no OSM features), so the forest meets each
//! mission's world for the first time, as a robot's classifier would. The trained forest is
//! cached ([`trained_forest`]): an experiment trains it once, whatever the number of
//! missions. Training runs on a thread of its own with a rayon pool of its own, so a mission
//! that waits for it (inside an experiment's rayon pool) cannot pick up, by work stealing,
//! another mission that waits for the same forest.

use crate::sensor::{cast_sweep, lidar_pattern};
use crate::steer::MAX_POINT_HEIGHT_M;
use crate::{Error, Result};
use alc_types::Pose2;
use lidar::{Lidar, Noise};
use mission_data::{ScanPattern, SensorParams};
use roadgraph::osm::features::OsmFeatures;
use roadgraph::synthetic::CityParams;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock, PoisonError};
use std::time::Instant;
use terrain::forest::{ClassWeight, ForestParams, RandomForest};
use terrain::submap::{pose_xyz_yaw, SubMap, SubMapParams};
use terrain::{Label, Point, VoxelSpec};

/// Seed of the synthetic training city (the demo city's is 7).
pub const TRAINING_CITY_SEED: u64 = 0x7ea1_f0e5;
/// Intersections of the training city.
pub const TRAINING_CITY_INTERSECTIONS: usize = 30;
/// Stretches driven in the training city.
pub const TRAINING_STRETCHES: usize = 16;
/// Sweeps per training stretch.
pub const SWEEPS_PER_STRETCH: usize = 4;
/// Distance between the sweeps of a training stretch, metres (the default steering cadence:
/// a frame every 2 keyframes of 1 m).
pub const TRAINING_SPACING_M: f64 = 2.0;
/// Every this-many-th point of a training sweep gives a training row.
pub const TRAINING_ROW_STRIDE: usize = 20;
/// Trees of the forest.
pub const FOREST_TREES: usize = 10;
/// The sub-map keeps the points of the last this-many seconds.
pub const FUSE_S: f64 = 5.0;

/// What the trained forest depends on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TrainingKey {
    /// Scan pattern (0 HDL-64E, 1 Mid-360).
    pattern: u8,
    /// Mid-360 frames per sweep.
    mid360_frames: usize,
    /// Sensor height (bits of the `f64`, metres).
    sensor_height_bits: u64,
    /// Range of the grid's points (bits of the `f64`, metres).
    max_range_bits: u64,
}

impl TrainingKey {
    /// The key of a front end's parameters.
    pub fn of(p: &SensorParams) -> TrainingKey {
        TrainingKey {
            pattern: match p.pattern {
                ScanPattern::Hdl64 => 0,
                ScanPattern::Mid360 => 1,
            },
            mid360_frames: p.mid360_frames,
            sensor_height_bits: p.sensor_height_m.to_bits(),
            max_range_bits: p.steering.max_range_m.to_bits(),
        }
    }

    fn pattern(&self) -> ScanPattern {
        if self.pattern == 0 {
            ScanPattern::Hdl64
        } else {
            ScanPattern::Mid360
        }
    }

    fn sensor_height_m(&self) -> f64 {
        f64::from_bits(self.sensor_height_bits)
    }

    fn max_range_m(&self) -> f64 {
        f64::from_bits(self.max_range_bits)
    }

    /// The sub-map of the mission and of the training: 0.2 m cubes (the paper's), the
    /// points of the last [`FUSE_S`] s, cropped a little wider than the grid's points.
    pub fn submap_params(&self) -> SubMapParams {
        let h = self.sensor_height_m();
        SubMapParams {
            decay_s: FUSE_S,
            crop_radius_m: self.max_range_m() + 1.0,
            z_below_m: h + 2.0,
            z_above_m: MAX_POINT_HEIGHT_M - h + 0.5,
            ..SubMapParams::for_voxel(VoxelSpec::cube(0.2))
        }
    }
}

/// A trained forest with what its training took.
#[derive(Debug)]
pub struct TrainedForest {
    /// The forest.
    pub forest: RandomForest,
    /// Training rows.
    pub rows: usize,
    /// Wall time of the training (world, sweeps, sub-maps, fit), seconds.
    pub training_s: f64,
}

type Cell = Arc<OnceLock<std::result::Result<Arc<TrainedForest>, String>>>;

/// The forest of `key`, trained on the first call of the process and cached.
pub fn trained_forest(key: TrainingKey) -> Result<Arc<TrainedForest>> {
    static CACHE: OnceLock<Mutex<HashMap<TrainingKey, Cell>>> = OnceLock::new();
    let cell = CACHE
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .entry(key)
        .or_default()
        .clone();
    cell.get_or_init(|| {
        let threads = rayon::current_num_threads();
        std::thread::scope(|s| {
            s.spawn(|| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .map_err(|e| e.to_string())?;
                pool.install(|| train(&key).map_err(|e| e.to_string()))
            })
            .join()
            .unwrap_or_else(|_| Err("the training thread panicked".into()))
        })
        .map(Arc::new)
    })
    .clone()
    .map_err(Error::ForestTraining)
}

/// The point `s` metres along `line` and the heading there.
fn along(line: &[[f64; 2]], s: f64) -> Option<([f64; 2], f64)> {
    let mut left = s;
    for w in line.windows(2) {
        let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
        let l = dx.hypot(dy);
        if l <= 0.0 {
            continue;
        }
        if left <= l {
            let f = left / l;
            return Some(([w[0][0] + f * dx, w[0][1] + f * dy], dy.atan2(dx)));
        }
        left -= l;
    }
    None
}

/// Horizontal edge of the thinning cells of [`grid_points`], metres (the guidance grid's
/// resolution).
pub const THIN_XY_M: f64 = 0.1;
/// Vertical edge of the thinning cells, metres.
pub const THIN_Z_M: f64 = 0.05;

/// The grid's points of `scan` (sensor frame) as terrain points, and their indices in the
/// scan: below [`MAX_POINT_HEIGHT_M`] above the ground, within `max_range_m`, and the first
/// point of each thinning cell ([`THIN_XY_M`] × [`THIN_XY_M`] × [`THIN_Z_M`], sensor frame):
/// near the sensor a sweep puts dozens of points in one 0.1 m grid cell, which neither the
/// grid (each point marks a 0.3 m disc) nor the voxel features (0.2 m cubes, fused over
/// sweeps) need.
pub fn grid_points(
    scan: &lidar::Scan,
    sensor_height_m: f64,
    max_range_m: f64,
) -> (Vec<Point>, Vec<u32>) {
    let zmax = (MAX_POINT_HEIGHT_M - sensor_height_m) as f32;
    let zmin = zmax - (128.0 * THIN_Z_M) as f32;
    let r2 = (max_range_m * max_range_m) as f32;
    let side = (2.0 * max_range_m / THIN_XY_M).ceil() as usize + 1;
    let mut seen = vec![0u128; side * side];
    let cell = |v: f32| (((f64::from(v) + max_range_m) / THIN_XY_M) as usize).min(side - 1);
    let mut pts = Vec::new();
    let mut idx = Vec::new();
    for (i, (q, &int)) in scan.points.iter().zip(&scan.intensity).enumerate() {
        if q[2] > zmax || q[0] * q[0] + q[1] * q[1] > r2 {
            continue;
        }
        let bit = 1u128 << ((f64::from(q[2] - zmin.min(q[2])) / THIN_Z_M) as u32).min(127);
        let c = &mut seen[cell(q[0]) * side + cell(q[1])];
        if *c & bit != 0 {
            continue;
        }
        *c |= bit;
        pts.push(Point::new(q[0].into(), q[1].into(), q[2].into(), int));
        idx.push(i as u32);
    }
    (pts, idx)
}

fn train(key: &TrainingKey) -> Result<TrainedForest> {
    let t = Instant::now();
    let city = CityParams {
        seed: TRAINING_CITY_SEED,
        intersections: TRAINING_CITY_INTERSECTIONS,
        ..CityParams::demo()
    };
    let g = roadgraph::synthetic::city(&city)
        .map_err(|e| Error::ForestTraining(format!("the training city: {e}")))?;
    let w3 = world3d::from_osm(
        &g,
        &OsmFeatures::default(),
        &world3d::WorldParams::default(),
        TRAINING_CITY_SEED ^ 0x3d,
        &|p| p,
    )?;
    let lidar = Lidar::new(&w3, lidar_pattern(key.pattern()), Noise::default());
    let h = key.sensor_height_m();
    let span = TRAINING_SPACING_M * (SWEEPS_PER_STRETCH - 1) as f64;
    let long: Vec<_> = g
        .edges
        .iter()
        .filter(|e| e.length_m > span + 10.0)
        .collect();
    if long.is_empty() {
        return Err(Error::ForestTraining(
            "the training city has no edge long enough".into(),
        ));
    }
    let (mut x, mut y) = (Vec::new(), Vec::new());
    let mut frame = 0usize;
    for i in 0..TRAINING_STRETCHES {
        let e = long[i * long.len() / TRAINING_STRETCHES];
        let mut submap = SubMap::new(key.submap_params())?;
        let s0 = 0.5 * (e.length_m - span);
        let lateral = (i % 5) as f64 * 0.5 - 1.0;
        for j in 0..SWEEPS_PER_STRETCH {
            let s = s0 + j as f64 * TRAINING_SPACING_M;
            let Some((c, yaw)) = along(&e.geometry, s) else {
                continue;
            };
            let pose = Pose2::new(c[0] - lateral * yaw.sin(), c[1] + lateral * yaw.cos(), yaw);
            let scan = cast_sweep(
                &lidar,
                key.pattern(),
                key.mid360_frames,
                h,
                frame,
                pose,
                TRAINING_CITY_SEED ^ 0x5eed,
            );
            frame += 1;
            let (pts, idx) = grid_points(&scan, h, key.max_range_m());
            if pts.is_empty() {
                continue;
            }
            let iso = pose_xyz_yaw(pose.x_m, pose.y_m, h, pose.yaw_rad);
            // At 1 m/s: the time of the sweep in seconds is its distance in metres.
            let f = submap.insert(&pts, &iso, s)?;
            for (n, (r, &src)) in f.rows.iter().zip(&f.source_index).enumerate() {
                if (n + j) % TRAINING_ROW_STRIDE == 0 {
                    x.push(*r);
                    y.push(scan.label[idx[src as usize] as usize]);
                }
            }
        }
    }
    let params = ForestParams {
        n_trees: FOREST_TREES,
        class_weight: ClassWeight::Balanced,
        seed: TRAINING_CITY_SEED,
        ..ForestParams::default()
    };
    let forest = RandomForest::fit(&x, &y, &params)?;
    Ok(TrainedForest {
        forest,
        rows: x.len(),
        training_s: t.elapsed().as_secs_f64(),
    })
}

/// The forest labeller of one mission: the cached forest and the mission's sub-map.
pub struct ForestLabeller {
    trained: Arc<TrainedForest>,
    submap: SubMap,
    sensor_height_m: f64,
    max_range_m: f64,
    road_min_probability: f32,
}

/// The label of a point with the forest's class probabilities `p` (road, impassable,
/// obstacle): road when `p[road] ≥ road_min_probability`, else the more probable of the other
/// two (impassable on a tie) — [`mission_data::SteeringParams::forest_road_min_probability`].
pub fn label_from_probabilities(p: [f32; Label::COUNT], road_min_probability: f32) -> Label {
    if p[0] >= road_min_probability {
        Label::Road
    } else if p[1] >= p[2] {
        Label::Impassable
    } else {
        Label::Obstacle
    }
}

impl ForestLabeller {
    /// The labeller of a front end's parameters (trains the forest on the process's first
    /// call for these parameters).
    pub fn new(p: &SensorParams) -> Result<ForestLabeller> {
        let key = TrainingKey::of(p);
        let trained = trained_forest(key)?;
        let mut submap = SubMap::new(key.submap_params())?;
        submap.set_min_eigenvalue(trained.forest.used_features().contains(&1));
        Ok(ForestLabeller {
            trained,
            submap,
            sensor_height_m: p.sensor_height_m,
            max_range_m: p.steering.max_range_m,
            road_min_probability: p.steering.forest_road_min_probability as f32,
        })
    }

    /// The trained forest.
    pub fn trained(&self) -> &TrainedForest {
        &self.trained
    }

    /// Labels the grid's points of `scan` (cast at `pose`, time `t_s`, non-decreasing):
    /// their indices in the scan and the forest's labels.
    pub fn label(
        &mut self,
        scan: &lidar::Scan,
        pose: Pose2,
        t_s: f64,
    ) -> Result<(Vec<u32>, Vec<Label>)> {
        let (pts, idx) = grid_points(scan, self.sensor_height_m, self.max_range_m);
        if pts.is_empty() {
            return Ok((Vec::new(), Vec::new()));
        }
        let iso = pose_xyz_yaw(pose.x_m, pose.y_m, self.sensor_height_m, pose.yaw_rad);
        let f = self.submap.insert(&pts, &iso, t_s)?;
        let tau = self.road_min_probability;
        let labels = self
            .trained
            .forest
            .predict_proba(&f.rows)
            .into_iter()
            .map(|p| label_from_probabilities(p, tau))
            .collect();
        let kept = f.source_index.iter().map(|&s| idx[s as usize]).collect();
        Ok((kept, labels))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn road_needs_the_road_probability_and_the_rest_goes_to_the_likelier_class() {
        let l = |p, t| label_from_probabilities(p, t);
        assert_eq!(l([0.7, 0.2, 0.1], 0.7), Label::Road);
        // The argmax would say road; the threshold does not.
        assert_eq!(l([0.6, 0.3, 0.1], 0.7), Label::Impassable);
        assert_eq!(l([0.6, 0.1, 0.3], 0.7), Label::Obstacle);
        assert_eq!(l([0.5, 0.25, 0.25], 0.7), Label::Impassable);
        // At ½ or below, a point may be road without being the most probable class.
        assert_eq!(l([0.4, 0.6, 0.0], 0.4), Label::Road);
        assert_eq!(l([1.0, 0.0, 0.0], 1.0), Label::Road);
    }

    #[test]
    fn along_walks_a_polyline() {
        let l = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]];
        let (p, yaw) = along(&l, 5.0).unwrap();
        assert_eq!(p, [5.0, 0.0]);
        assert_eq!(yaw, 0.0);
        let (p, yaw) = along(&l, 15.0).unwrap();
        assert!((p[0] - 10.0).abs() < 1e-12 && (p[1] - 5.0).abs() < 1e-12);
        assert!((yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(along(&l, 25.0).is_none());
    }
}
