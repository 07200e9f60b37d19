//! The sensor front end of a mission: loop closures from simulated LiDAR scans of the 3-D
//! world, place recognition and ICP verification, instead of the probability model of
//! [`crate::loops`].
//!
//! ```text
//! once per map:  world3d::from_osm(graph, OSM features, seed, OSM→truth offset of World)
//!                lidar::Lidar (acceleration grid, HDL-64E or Mid-360 pattern)
//! per keyframe k (every SensorParams::every_keyframes):
//!     scan      ray-cast at the TRUE pose of k (frame k: reproducible)
//!     describe  Scan Context or LiDAR-Iris of the scan
//!     retrieve  PlaceDatabase::query: the retrieval_k best stored keyframes, excluding the
//!               exclude_recent_keyframes newest (skipped during the cooldown after a closure)
//!     verify    for each candidate j within max_descriptor_distance, best first, until one is
//!               accepted or max_icp_per_keyframe ICP runs are spent: re-cast j's scan
//!               (same pose and frame: the same scan) and build its ICP target, unless
//!               one of the last TARGET_CACHE targets is j's; point-to-plane ICP from
//!               the guess est_j⁻¹ · est_k of the CURRENT ESTIMATE, then the fitness,
//!               residual, offset and conditioning tests of placerec::verify
//!     close     relative pose (x, y, yaw) and covariance Λ⁻¹ + diag(floor²) from ICP's planar
//!               information → loop edge under the back end's robust kernel
//!     store     the descriptor of k
//! ```
//!
//! Only the scans, the estimate and the descriptor distances decide; the true poses serve to
//! cast the scans and, afterwards, to label each candidate true (within
//! [`SensorParams::true_closure_m`]) or false for the record ([`SensorLog`]). False
//! positives and misses therefore come from the scene: aliased streets, occlusions, drift
//! that puts the ICP guess out of reach.
//!
//! Storing descriptors only (a few kB per keyframe) and re-casting a candidate's scan when it
//! must be verified keeps memory flat: a 2 km mission stores 2,000 descriptors instead of
//! 2,000 point clouds.

use crate::world::World;
use crate::Result;
use alc_types::{Cov3, KeyframeId, Pose2};
use lidar::{Lidar, Noise, Pattern, SensorPose};
use mission_data::{
    CandidateRecord, CandidateRejection, DescriptorKind, ScanPattern, SensorKeyframeRecord,
    SensorLog, SensorParams,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use placerec::icp::{IcpParams, Target};
use placerec::verify::{assess_from, Rejection, VerifyParams};
use placerec::{Method, PlaceDatabase, PlaceDescriptor};
use roadgraph::osm::features::OsmFeatures;
use roadgraph::RoadGraph;
use std::collections::VecDeque;
use std::time::Instant;

/// The 3-D world of a map with a LiDAR in it: built once, shared (`Sync`) by every mission
/// on the same map, world seed and scan pattern.
#[derive(Debug)]
pub struct SensorWorld {
    lidar: Lidar,
    ground: world3d::Ground,
    pattern: ScanPattern,
    /// What the world holds.
    pub stats: world3d::WorldStats,
    /// Wall time of building the world and the grid, seconds.
    pub build_s: f64,
}

impl SensorWorld {
    /// Builds the true 3-D world of `graph` from its OSM `features` (`None`: no features,
    /// e.g. a synthetic city or a GeoJSON graph; the procedural fill then furnishes the
    /// streets), moved onto the true roads by `world`'s OSM-to-truth offset, and a LiDAR
    /// of `pattern` in it. Deterministic for equal inputs.
    pub fn build(
        graph: &RoadGraph,
        world: &World,
        features: Option<&OsmFeatures>,
        pattern: ScanPattern,
        seed: u64,
    ) -> Result<SensorWorld> {
        let t = Instant::now();
        let empty = OsmFeatures::default();
        let w3 = world3d::from_osm(
            graph,
            features.unwrap_or(&empty),
            &world3d::WorldParams::default(),
            seed ^ 0x3d_3011d,
            &|p| world.true_point(p),
        )?;
        let lidar = Lidar::new(&w3, lidar_pattern(pattern), Noise::default());
        Ok(SensorWorld {
            lidar,
            ground: w3.ground,
            pattern,
            stats: w3.stats,
            build_s: t.elapsed().as_secs_f64(),
        })
    }

    /// The ground raster (materials under the robot, for scene-dependent odometry).
    pub fn ground(&self) -> &world3d::Ground {
        &self.ground
    }

    /// The LiDAR (for the guidance scans of [`crate::steer`]).
    pub fn lidar(&self) -> &Lidar {
        &self.lidar
    }

    /// The scan pattern of the LiDAR.
    pub fn pattern(&self) -> ScanPattern {
        self.pattern
    }

    /// The sweep of keyframe `k` at pose `pose` (sensor frame, with intensities and
    /// ground-truth labels): frame `k` of a spinning LiDAR, or frames `k·n … k·n + n − 1` of
    /// the Mid-360 accumulated at the pose. Deterministic: the same keyframe, pose and
    /// seed give the same sweep. In a mission one sweep per keyframe serves place
    /// recognition and steering ([`sweep_seed`]).
    pub fn sweep(&self, p: &SensorParams, k: usize, pose: Pose2, seed: u64) -> lidar::Scan {
        cast_sweep(
            &self.lidar,
            self.pattern,
            p.mid360_frames,
            p.sensor_height_m,
            k,
            pose,
            seed,
        )
    }

    /// The points of [`SensorWorld::sweep`].
    pub fn scan(&self, p: &SensorParams, k: usize, pose: Pose2, seed: u64) -> Vec<[f32; 3]> {
        self.sweep(p, k, pose, seed).points
    }
}

/// The ray pattern of a scan pattern.
pub(crate) fn lidar_pattern(pattern: ScanPattern) -> Pattern {
    match pattern {
        ScanPattern::Hdl64 => Pattern::kitti_hdl64e(),
        ScanPattern::Mid360 => Pattern::livox_mid360(),
    }
}

/// The sweep of keyframe `k` of `lidar` (of `pattern`; the Mid-360 accumulates
/// `mid360_frames` frames) at `pose`, the sensor `sensor_height_m` above the road
/// ([`SensorWorld::sweep`]).
pub(crate) fn cast_sweep(
    lidar: &Lidar,
    pattern: ScanPattern,
    mid360_frames: usize,
    sensor_height_m: f64,
    k: usize,
    pose: Pose2,
    seed: u64,
) -> lidar::Scan {
    let sp = SensorPose {
        position_m: [pose.x_m, pose.y_m, sensor_height_m],
        yaw_rad: pose.yaw_rad,
    };
    let k = k as u64;
    match pattern {
        ScanPattern::Hdl64 => lidar.scan(&sp, k, seed),
        ScanPattern::Mid360 => {
            let n = mid360_frames as u64;
            let mut all = lidar.scan(&sp, k * n, seed);
            for f in 1..n {
                let s = lidar.scan(&sp, k * n + f, seed);
                all.points.extend(s.points);
                all.intensity.extend(s.intensity);
                all.ring.extend(s.ring);
                all.material.extend(s.material);
                all.label.extend(s.label);
                all.rays += s.rays;
            }
            all
        }
    }
}

/// The seed of a mission's sweeps (range noise and dropouts) from the mission's seed: one
/// seed for every sweep of the mission, so that a candidate's re-cast scan is the scan its
/// keyframe had, whichever use cast it.
pub fn sweep_seed(mission_seed: u64) -> u64 {
    mission_seed ^ 0x5ca_77e2
}

/// A closure the front end accepted, for the back end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorClosure {
    /// The older keyframe.
    pub from: usize,
    /// The current keyframe.
    pub to: usize,
    /// Measured `T_from⁻¹ T_to` (ICP).
    pub measured: Pose2,
    /// Its covariance, order x, y, yaw.
    pub covariance: Cov3,
    /// True distance of the two keyframes, metres (evaluation only).
    pub true_distance_m: f64,
    /// Whether the places are truly different (evaluation only).
    pub false_positive: bool,
}

/// The front end of one mission.
pub struct SensorFrontEnd<'w> {
    world: &'w SensorWorld,
    p: SensorParams,
    method: Method,
    verify: VerifyParams,
    db: PlaceDatabase,
    true_poses: Vec<Pose2>,
    seed: u64,
    last_closure: Option<usize>,
    points_total: usize,
    log: SensorLog,
    /// The ICP targets of the last [`TARGET_CACHE`] verified candidates, oldest first.
    targets: VecDeque<(usize, Target)>,
}

/// How many ICP targets (a candidate's downsampled scan with its normals and k-d tree, a few
/// MB each) the front end keeps: along a revisit the same stored keyframe is often the
/// best candidate of several consecutive keyframes, and a cached target saves its re-cast
/// scan and its normals. A target depends only on the keyframe (the scan is deterministic),
/// so the cache changes the time, not the result.
pub const TARGET_CACHE: usize = 8;

fn isometry(p: Pose2) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.x_m, p.y_m, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, p.yaw_rad),
    )
}

impl<'w> SensorFrontEnd<'w> {
    /// A front end in `world` with parameters `p` (checked) and the mission's seed.
    pub fn new(world: &'w SensorWorld, p: &SensorParams, seed: u64) -> Result<Self> {
        p.validate()?;
        let i = &p.icp;
        let verify = VerifyParams {
            icp: IcpParams {
                target_voxel_m: i.target_voxel_m as f32,
                source_voxel_m: i.source_voxel_m as f32,
                max_range_m: i.max_range_m as f32,
                normal_neighbours: i.normal_neighbours,
                max_iterations: i.max_iterations,
                max_correspondence_start_m: i.max_correspondence_start_m,
                max_correspondence_end_m: i.max_correspondence_end_m,
                inlier_m: i.inlier_m,
                huber_m: i.huber_m,
                ..IcpParams::default()
            },
            min_fitness: p.min_fitness,
            max_rmse_m: p.max_rmse_m,
            min_xy_information: p.min_xy_information,
            min_xy_ratio: p.min_xy_ratio,
            max_offset_m: p.max_offset_m,
            ..VerifyParams::default()
        };
        Ok(SensorFrontEnd {
            world,
            p: p.clone(),
            method: match p.descriptor {
                DescriptorKind::ScanContext => Method::ScanContext,
                DescriptorKind::Iris => Method::Iris,
            },
            verify,
            db: PlaceDatabase::new(),
            true_poses: Vec::new(),
            seed: sweep_seed(seed),
            last_closure: None,
            points_total: 0,
            targets: VecDeque::with_capacity(TARGET_CACHE),
            log: SensorLog {
                timings: mission_data::SensorTimings {
                    world_s: world.build_s,
                    ..Default::default()
                },
                ..SensorLog::default()
            },
        })
    }

    /// Whether keyframe `k` is a place-recognition keyframe (every
    /// [`SensorParams::every_keyframes`]): [`SensorFrontEnd::process_sweep`] then needs its
    /// sweep.
    pub fn wants_sweep(&self, k: usize) -> bool {
        k % self.p.every_keyframes == 0
    }

    /// Casts the sweep of keyframe `k` at true pose `truth` (timed as this front end's ray
    /// casting).
    pub fn cast(&mut self, k: usize, truth: Pose2) -> lidar::Scan {
        let t = Instant::now();
        let s = self.world.sweep(&self.p, k, truth, self.seed);
        self.log.timings.ray_casting_s += t.elapsed().as_secs_f64();
        s
    }

    /// Processes keyframe `k` (the next one: keyframes come in order from 0) at true pose
    /// `truth`, casting its sweep when it is a place-recognition keyframe;
    /// `estimate(j)` is the back end's current estimate of keyframe `j ≤ k`. Returns the
    /// accepted closure, if any.
    pub fn process(
        &mut self,
        k: usize,
        truth: Pose2,
        estimate: &dyn Fn(usize) -> Pose2,
    ) -> Option<SensorClosure> {
        let sweep = self.wants_sweep(k).then(|| self.cast(k, truth));
        self.process_sweep(k, truth, sweep.as_ref().map(|s| &s.points[..]), estimate)
    }

    /// [`SensorFrontEnd::process`] with the sweep of keyframe `k` cast by the caller
    /// ([`SensorFrontEnd::cast`], or [`SensorWorld::sweep`] with [`sweep_seed`]), shared with
    /// steering. `scan` is ignored off the place-recognition keyframes; on them, `None`
    /// casts it here.
    pub fn process_sweep(
        &mut self,
        k: usize,
        truth: Pose2,
        scan: Option<&[[f32; 3]]>,
        estimate: &dyn Fn(usize) -> Pose2,
    ) -> Option<SensorClosure> {
        debug_assert_eq!(k, self.true_poses.len());
        self.true_poses.push(truth);
        if !self.wants_sweep(k) {
            return None;
        }
        let own;
        let scan = match scan {
            Some(s) => s,
            None => {
                own = self.cast(k, truth).points;
                &own[..]
            }
        };
        let tm = &mut self.log.timings;
        let t = Instant::now();
        let desc = PlaceDescriptor::compute(self.method, scan, self.p.sensor_height_m as f32);
        tm.descriptor_s += t.elapsed().as_secs_f64();
        self.log.scans += 1;
        self.points_total += scan.len();

        let cooling = self
            .last_closure
            .is_some_and(|c| k - c <= self.p.cooldown_keyframes);
        let mut out = None;
        if !cooling && k >= self.p.exclude_recent_keyframes {
            let t = Instant::now();
            let newest = (k - self.p.exclude_recent_keyframes) as u64;
            let cands = self.db.query(&desc, self.p.retrieval_k, |id| id > newest);
            self.log.timings.retrieval_s += t.elapsed().as_secs_f64();
            let mut records = Vec::with_capacity(cands.len());
            let est_k = estimate(k);
            let mut icp_runs = 0;
            for c in &cands {
                let j = c.id as usize;
                let true_distance_m = self.true_poses[j].distance_m(&truth);
                let mut rec = CandidateRecord {
                    from: KeyframeId(j),
                    descriptor_distance: f64::from(c.distance),
                    rejection: None,
                    fitness: None,
                    rmse_m: None,
                    true_distance_m,
                    true_place: true_distance_m <= self.p.true_closure_m,
                };
                if f64::from(c.distance) > self.p.max_distance() {
                    rec.rejection = Some(CandidateRejection::DescriptorDistance);
                } else if out.is_some() || icp_runs >= self.p.max_icp_per_keyframe {
                    rec.rejection = Some(CandidateRejection::NotVerified);
                } else {
                    icp_runs += 1;
                    match self.verify_candidate(scan, j, estimate(j), est_k, &mut rec) {
                        Some((measured, covariance)) => {
                            out = Some(SensorClosure {
                                from: j,
                                to: k,
                                measured,
                                covariance,
                                true_distance_m,
                                false_positive: !rec.true_place,
                            });
                        }
                        None => debug_assert!(rec.rejection.is_some()),
                    }
                }
                self.log.candidates += 1;
                let unverified = rec.rejection == Some(CandidateRejection::NotVerified);
                if rec.rejection.is_some() && rec.true_place && !unverified {
                    self.log.rejected_true += 1;
                }
                records.push(rec);
            }
            if !records.is_empty() {
                self.log.keyframes.push(SensorKeyframeRecord {
                    keyframe: KeyframeId(k),
                    scan_points: scan.len(),
                    candidates: records,
                });
            }
        }
        if let Some(c) = &out {
            self.last_closure = Some(k);
            self.log.accepted += 1;
            if c.false_positive {
                self.log.accepted_false += 1;
            }
        }
        self.db.insert(k as u64, desc);
        out
    }

    /// ICP of the current scan onto candidate `j`'s from the estimate's relative pose; the
    /// closure `(measured, covariance)` when every test passes, else `None` with the reason
    /// in `rec`.
    fn verify_candidate(
        &mut self,
        scan: &[[f32; 3]],
        j: usize,
        est_j: Pose2,
        est_k: Pose2,
        rec: &mut CandidateRecord,
    ) -> Option<(Pose2, Cov3)> {
        self.log.verified += 1;
        let guess = isometry(est_j.between(&est_k));
        let cached = self.targets.iter().position(|(id, _)| *id == j);
        let verdict = match cached {
            Some(i) => {
                let t = Instant::now();
                let v = assess_from(scan, &self.targets[i].1, &guess, &self.verify);
                self.log.timings.icp_s += t.elapsed().as_secs_f64();
                v
            }
            None => {
                let t = Instant::now();
                let target_scan = self.world.scan(&self.p, j, self.true_poses[j], self.seed);
                self.log.timings.ray_casting_s += t.elapsed().as_secs_f64();
                let t = Instant::now();
                let v = Target::new(&target_scan, &self.verify.icp).and_then(|target| {
                    let v = assess_from(scan, &target, &guess, &self.verify);
                    if self.targets.len() == TARGET_CACHE {
                        self.targets.pop_front();
                    }
                    self.targets.push_back((j, target));
                    v
                });
                self.log.timings.icp_s += t.elapsed().as_secs_f64();
                v
            }
        };
        let v = match verdict {
            Ok(v) => v,
            Err(_) => {
                rec.rejection = Some(CandidateRejection::IcpFailed);
                return None;
            }
        };
        rec.fitness = Some(v.icp.fitness);
        rec.rmse_m = Some(v.icp.rmse_m);
        if let Some(r) = v.rejection {
            rec.rejection = Some(match r {
                Rejection::LowFitness => CandidateRejection::LowFitness,
                Rejection::HighResidual => CandidateRejection::HighResidual,
                Rejection::Degenerate => CandidateRejection::Degenerate,
                Rejection::TooFar => CandidateRejection::TooFar,
            });
            return None;
        }
        let [x, y, yaw] = v.icp.pose_se2();
        let info = v.icp.information_se2();
        let Some(cov) = info
            .try_inverse()
            .filter(|c| (0..3).all(|i| c[(i, i)] > 0.0))
        else {
            rec.rejection = Some(CandidateRejection::Degenerate);
            return None;
        };
        let f = self.p.covariance_floor_sigma;
        let c = Cov3::from_rows([0, 1, 2].map(|r| {
            [0, 1, 2].map(|col| {
                let sym = 0.5 * (cov[(r, col)] + cov[(col, r)]);
                if r == col {
                    sym + f[r] * f[r]
                } else {
                    sym
                }
            })
        }));
        Some((Pose2::new(x, y, alc_types::wrap_angle(yaw)), c))
    }

    /// The log so far (mean points per scan filled in).
    pub fn finish(mut self) -> SensorLog {
        self.log.mean_scan_points = if self.log.scans > 0 {
            self.points_total as f64 / self.log.scans as f64
        } else {
            0.0
        };
        self.log
    }
}
