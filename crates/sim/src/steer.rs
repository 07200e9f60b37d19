//! Terrain and guidance steering: pure pursuit of the guidance waypoint, shared by the
//! mission ([`GuidanceSteering`], with the sensor front end) and the separate closed loop of
//! [`crate::guidance_loop`].
//!
//! In a mission the robot keeps its progress along the plan (OSM arc length, so keyframes,
//! node crossings and re-plans are those of the unsteered robot) and carries a lateral state:
//! the signed offset `l` from the true road centreline (left of the direction of travel > 0)
//! and the heading `ψ` relative to the road ([`crate::robot::Robot::set_lateral`]).
//!
//! ```text
//! every SteeringParams::every_keyframes keyframes k, at the ACTUAL pose P_k:
//!     scan      one LiDAR sweep of the 3-D world at P_k (the front end's pattern)
//!     labels    the ray caster's ground truth per point, each replaced by another class
//!               with probability label_noise; points higher than MAX_POINT_HEIGHT_M above
//!               the ground or farther than max_range_m are dropped
//!     grid      guidance::Grid recentred on P_k, decayed to t_k = travelled / speed, every
//!               point marks the cells within splat_m (road frees, the rest occupies)
//!     waypoint  guidance::Guidance::step with the OSM point osm_waypoint_lookahead_m ahead
//!               on the plan; the target is the point path_lookahead_m along the skeleton
//!               toward the chosen exit (or the waypoint itself, when the skeleton point
//!               lies behind the robot, more than 90° off its heading, and the waypoint not)
//!     turn      when |α| > 90° (α: bearing of the target in the robot frame) and no
//!               turn-around is under way, one starts to the side with more free road
//!               (turn_around_side on the frame's opened road image)
//! between keyframes, in steps of step_m of plan arc length s:
//!     κ = clamp(2 sin α / L, ±max_curvature)        pure pursuit (L: the target's distance);
//!                                                    ±max_curvature toward the target's
//!                                                    side when |α| > 90°;
//!                                                    ±max_curvature toward the turn-around's
//!                                                    side until |α| ≤ TURN_AROUND_EXIT_RAD
//!     yaw ← yaw + κ·ds,  position ← position + ds·(cos, sin)(yaw at mid-step)
//!     (l, ψ) ← the new position and yaw relative to the road pose at s + ds
//! ```
//!
//! The robot's centre is off the road while `|l|` exceeds
//! [`SteeringParams::road_half_width_m`]; the mission's off-road fraction is that distance
//! over the distance driven ([`SteeringLog`]).

use crate::forest_labels::{grid_points, ForestLabeller};
use crate::robot::{offset_pose, Robot};
use crate::sensor::{sweep_seed, SensorWorld};
use crate::world::World;
use crate::{Error, Result};
use alc_types::Pose2;
use guidance::exits::{nearest_pixel, path_lookahead};
use guidance::score::wrap_angle;
use guidance::{ChoiceSource, Grid, GridParams, Guidance, GuidanceParams, PointClass};
use lidar::Scan;
use mission_data::{
    ForestLabelLog, SensorParams, SteeringLabels, SteeringLog, SteeringParams, SteeringScan,
    SteeringWaypoint,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadgraph::RoadGraph;
use std::f64::consts::FRAC_PI_2;
use std::time::Instant;
use terrain::Label;

/// Scan points higher than this above the ground do not feed the grid, metres (canopies
/// and awnings over a road do not block it).
pub const MAX_POINT_HEIGHT_M: f64 = 2.5;

/// Curvature of the pure-pursuit arc from `pose` `[x, y, yaw]` through `target`:
/// `2 sin α / L` with `L` floored at 1 m.
pub fn pure_pursuit_curvature(pose: [f64; 3], target: [f64; 2]) -> f64 {
    let ld = (target[0] - pose[0]).hypot(target[1] - pose[1]).max(1.0);
    2.0 * target_bearing(pose, target).sin() / ld
}

/// Bearing of `target` in the frame of `pose` `[x, y, yaw]`, radians in (−π, π] (left > 0).
pub fn target_bearing(pose: [f64; 3], target: [f64; 2]) -> f64 {
    wrap_angle((target[1] - pose[1]).atan2(target[0] - pose[0]) - pose[2])
}

/// A turn-around ends when the target's bearing is within this of the heading, radians
/// (30°). Ending it at 90°, where pure pursuit takes over, would leave the robot across the
/// road on an arc of radius `L / 2` (`L` the target's distance), which carries it metres to
/// the side of a 6 m road before it is aligned.
pub const TURN_AROUND_EXIT_RAD: f64 = std::f64::consts::FRAC_PI_6;

/// The mission's steering law: pure pursuit clamped to `±max_curvature`, and the tightest
/// turn toward a target more than 90° off the heading (plain pure pursuit turns ever more
/// slowly as the target falls behind, `sin α → 0`). During a turn-around (`turn_side`
/// `+1` left, `−1` right; see [`GuidanceSteering`]) the tightest turn to that side.
pub fn steering_curvature(
    pose: [f64; 3],
    target: [f64; 2],
    max_curvature: f64,
    turn_side: Option<f64>,
) -> f64 {
    let alpha = target_bearing(pose, target);
    if let Some(side) = turn_side {
        max_curvature.copysign(side)
    } else if alpha.abs() > FRAC_PI_2 {
        max_curvature.copysign(alpha)
    } else {
        pure_pursuit_curvature(pose, target).clamp(-max_curvature, max_curvature)
    }
}

/// Free road to the left and to the right of the robot at `pose` `[x, y, yaw]` in `road`
/// (a road image of `grid`): the distance along each normal to the first cell that is not
/// road, `[left, right]` in metres, at most `max_m` (the grid's edge counts as not road).
pub fn lateral_clearance_m(
    grid: &Grid,
    road: &guidance::BitImage,
    pose: [f64; 3],
    max_m: f64,
) -> [f64; 2] {
    let res = grid.params().resolution_m;
    let (s, c) = pose[2].sin_cos();
    let n = (max_m / res).ceil().max(0.0) as usize;
    [1.0, -1.0].map(|side: f64| {
        let (nx, ny) = (-s * side, c * side);
        for i in 1..=n {
            let d = i as f64 * res;
            let free = grid
                .cell_of([pose[0] + d * nx, pose[1] + d * ny])
                .is_some_and(|(r, cc)| road.get(r, cc));
            if !free {
                return (d - res).max(0.0);
            }
        }
        max_m
    })
}

/// The side of a turn-around (`+1` left, `−1` right) for the robot at `pose` on `road`: the
/// side with more free road, since a turn of radius `R` at the tightest curvature sweeps the
/// robot `2R` to its side (left on a tie).
pub fn turn_around_side(grid: &Grid, road: &guidance::BitImage, pose: [f64; 3]) -> f64 {
    let [left, right] = lateral_clearance_m(grid, road, pose, 10.0);
    if right > left {
        -1.0
    } else {
        1.0
    }
}

/// The point `path_lookahead_m` along the skeleton `comp` from the robot at `pose` toward
/// `goal`; `None` when the robot is farther than `road_width_m` from the skeleton or the
/// skeleton does not connect them.
pub fn follow_skeleton(
    grid: &Grid,
    comp: &guidance::BitImage,
    pose: [f64; 3],
    goal: [f64; 2],
    road_width_m: f64,
    path_lookahead_m: f64,
) -> Option<[f64; 2]> {
    let res = grid.params().resolution_m;
    let (rr, rc) = grid.cell_of([pose[0], pose[1]])?;
    let from = nearest_pixel(comp, (rr as f64, rc as f64))?;
    if ((from.0 as f64 - rr as f64).hypot(from.1 as f64 - rc as f64)) * res > road_width_m {
        return None; // the robot is not on the skeleton's road
    }
    // The goal may lie just outside the window (an exit on its edge, smoothed): its
    // fractional cell coordinates, not `cell_of`, which has none for it.
    let c00 = grid.cell_center(0, 0);
    let goal_rc = ((c00[1] - goal[1]) / res, (goal[0] - c00[0]) / res);
    let to = nearest_pixel(comp, goal_rc)?;
    let q = path_lookahead(comp, from, to, path_lookahead_m / res)?;
    Some(grid.cell_center(q.0, q.1))
}

/// One guidance frame on `grid`: the waypoint guidance chooses for the robot at `pose` with
/// the OSM waypoint `osm` at time `t_s`, and the point to pursue (along the skeleton toward
/// it when guidance found an exit and the robot is on the skeleton's road).
pub fn guidance_target(
    guide: &mut Guidance,
    grid: &Grid,
    pose: [f64; 3],
    osm: [f64; 2],
    t_s: f64,
    road_width_m: f64,
    path_lookahead_m: f64,
) -> (guidance::WaypointChoice, Option<guidance::Stages>, [f64; 2]) {
    let robot = guidance::Pose2::new(pose[0], pose[1], pose[2]);
    let (choice, stages) = guide.step_with_stages(grid, robot, osm, t_s);
    let mut target = choice.waypoint;
    if choice.source != ChoiceSource::OsmFallback {
        if let Some(st) = &stages {
            target = follow_skeleton(
                grid,
                &st.component,
                pose,
                choice.waypoint,
                road_width_m,
                path_lookahead_m,
            )
            .unwrap_or(choice.waypoint);
        }
    }
    (choice, stages, target)
}

/// The guidance settings of a LiDAR-fed grid: the larger closing and opening and the spur
/// pruning of `docs/results/guidance.md` (sparse far returns, holes behind parked cars).
pub fn lidar_guidance_params(
    close_px: usize,
    open_px: usize,
    prune_spurs_px: usize,
) -> GuidanceParams {
    GuidanceParams {
        close: guidance::Rect::square(close_px),
        open: guidance::Rect::square(open_px),
        prune_spurs_px,
        ..GuidanceParams::default()
    }
}

fn class_index(l: Label) -> u8 {
    match l {
        Label::Road => 0,
        Label::Impassable => 1,
        Label::Obstacle => 2,
    }
}

/// Guidance steering of one mission (see the module docs).
pub struct GuidanceSteering<'w> {
    world: &'w SensorWorld,
    sensor: SensorParams,
    p: SteeringParams,
    grid: Grid,
    guide: Guidance,
    target: Option<[f64; 2]>,
    /// The side of the turn-around in progress (`+1` left, `−1` right): chosen by the free
    /// road when a frame's target falls behind the robot, kept until it is ahead again.
    turn_side: Option<f64>,
    rng: ChaCha8Rng,
    seed: u64,
    forest: Option<ForestLabeller>,
    forest_log: ForestLabelLog,
    /// Keyframes at which a scan is kept for the report (filled as the mission goes).
    report_every: usize,
    log: SteeringLog,
    sum_abs_l: f64,
    sum_osm: f64,
}

impl<'w> GuidanceSteering<'w> {
    /// Steering with the LiDAR of `world` and the front end `sensor` (its pattern, height and
    /// Mid-360 accumulation), for a mission of about `keyframes` keyframes starting at
    /// `start`, mission seed `seed` (its sweeps are those of the front end:
    /// [`sweep_seed`]). With [`SteeringLabels::Forest`] this trains the terrain forest on
    /// the process's first call ([`crate::forest_labels`]).
    pub fn new(
        world: &'w SensorWorld,
        sensor: &SensorParams,
        keyframes: f64,
        start: Pose2,
        seed: u64,
    ) -> Result<Self> {
        let p = sensor.steering;
        p.validate().map_err(Error::Param)?;
        let gp = GridParams::default();
        let grid = Grid::new(gp, [start.x_m, start.y_m])?;
        let frames = (keyframes / p.every_keyframes as f64).max(1.0) as usize;
        let mut forest_log = ForestLabelLog::default();
        let forest = match p.labels {
            SteeringLabels::Truth => None,
            SteeringLabels::Forest => {
                let t = Instant::now();
                let f = ForestLabeller::new(sensor)?;
                forest_log.training_s = t.elapsed().as_secs_f64();
                forest_log.training_rows = f.trained().rows;
                Some(f)
            }
        };
        Ok(GuidanceSteering {
            world,
            sensor: sensor.clone(),
            p,
            grid,
            guide: Guidance::new(GuidanceParams {
                own_road_max_m: 2.0 * p.road_half_width_m,
                keep_occupied_px: (p.keep_occupied_m / gp.resolution_m).round() as usize,
                keep_occupied_dominance: p.keep_occupied_dominance as f32,
                fill_holes_px: (p.fill_holes_m2 / (gp.resolution_m * gp.resolution_m)).round()
                    as usize,
                ..lidar_guidance_params(12, 11, 40)
            }),
            target: None,
            turn_side: None,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x0005_7ee7),
            seed: sweep_seed(seed),
            forest,
            forest_log,
            report_every: frames
                .checked_div(p.report_scans)
                .map_or(usize::MAX, |v| v.max(1)),
            log: SteeringLog::default(),
            sum_abs_l: 0.0,
            sum_osm: 0.0,
        })
    }

    /// The settings.
    pub fn params(&self) -> &SteeringParams {
        &self.p
    }

    /// Whether keyframe `k` is a guidance frame (every
    /// [`SteeringParams::every_keyframes`]).
    pub fn wants_frame(&self, k: usize) -> bool {
        k % self.p.every_keyframes == 0
    }

    /// The guidance frame of keyframe `k` at the actual pose `pose` (lateral offset
    /// `lateral_m`), time `t_s`, with the OSM waypoint `osm` (runs only every
    /// [`SteeringParams::every_keyframes`] keyframes). `sweep` is the keyframe's sweep when
    /// place recognition cast it ([`crate::sensor::SensorFrontEnd::cast`]: the same pose,
    /// pattern and seed); `None` casts it here.
    #[allow(clippy::too_many_arguments)]
    pub fn frame(
        &mut self,
        k: usize,
        pose: Pose2,
        lateral_m: f64,
        osm: [f64; 2],
        t_s: f64,
        sweep: Option<&Scan>,
    ) -> Result<()> {
        if !self.wants_frame(k) {
            return Ok(());
        }
        let own;
        let scan = match sweep {
            Some(s) => {
                self.log.shared_sweeps += 1;
                s
            }
            None => {
                let t = Instant::now();
                own = self.world.sweep(&self.sensor, k, pose, self.seed);
                self.log.casting_s += t.elapsed().as_secs_f64();
                self.log.own_sweeps += 1;
                &own
            }
        };
        // The points the grid uses and their labels.
        let (idx, labels): (Vec<u32>, Vec<Label>) = match self.forest.as_mut() {
            Some(f) => {
                let t = Instant::now();
                let (idx, labels) = f.label(scan, pose, t_s)?;
                let fl = &mut self.forest_log;
                fl.labelling_s += t.elapsed().as_secs_f64();
                for (&i, &l) in idx.iter().zip(&labels) {
                    fl.confusion[scan.label[i as usize].index()][l.index()] += 1;
                }
                fl.points += idx.len() as u64;
                (idx, labels)
            }
            None => {
                let (_, idx) = grid_points(scan, self.sensor.sensor_height_m, self.p.max_range_m);
                let labels = idx
                    .iter()
                    .map(|&i| {
                        let l = scan.label[i as usize];
                        if self.p.label_noise > 0.0 && self.rng.random_bool(self.p.label_noise) {
                            let others: Vec<Label> =
                                Label::ALL.iter().copied().filter(|&o| o != l).collect();
                            others[self.rng.random_range(0..others.len())]
                        } else {
                            l
                        }
                    })
                    .collect();
                (idx, labels)
            }
        };
        let t = Instant::now();
        let (s, c) = pose.yaw_rad.sin_cos();
        let keep =
            self.log.frames % self.report_every == 0 && self.log.scans.len() < self.p.report_scans;
        let stride = (scan.points.len() / self.p.report_scan_points.max(1)).max(1);
        let mut kept = SteeringScan {
            keyframe: k,
            pose: pose.to_array(),
            points: Vec::new(),
            labels: Vec::new(),
        };
        self.grid.recenter([pose.x_m, pose.y_m]);
        self.grid.decay_to(t_s);
        let mut splats = Vec::with_capacity(idx.len());
        for (&i, &l) in idx.iter().zip(&labels) {
            let q = scan.points[i as usize];
            let (x, y) = (f64::from(q[0]), f64::from(q[1]));
            let w = [pose.x_m + c * x - s * y, pose.y_m + s * x + c * y];
            splats.push((w, PointClass::from(l)));
            if keep && i as usize % stride == 0 {
                kept.points.push([w[0] as f32, w[1] as f32]);
                kept.labels.push(class_index(l));
            }
        }
        self.grid.insert_discs(splats, self.p.splat_m);
        if keep {
            self.log.scans.push(kept);
        }
        let pa = pose.to_array();
        let (choice, stages, target) = guidance_target(
            &mut self.guide,
            &self.grid,
            pa,
            osm,
            t_s,
            2.0 * self.p.road_half_width_m,
            self.p.path_lookahead_m,
        );
        // On a young grid (the first sweeps of the mission, less than one decay time), a
        // skeleton path that would turn the robot around while the chosen waypoint lies
        // ahead is a backward branch of a skeleton built from too few points: pursue the
        // waypoint. Later such a path is the road's own (past a junction's centre, say),
        // and the straight line to the waypoint would cut the corner. (The separate closed
        // loop of `guidance_loop`, whose pursuit has no turn-around, keeps the skeleton
        // point.)
        let young = t_s < self.grid.params().decay_time_s;
        let target = if young
            && target_bearing(pa, target).abs() > FRAC_PI_2
            && target_bearing(pa, choice.waypoint).abs() <= FRAC_PI_2
        {
            choice.waypoint
        } else {
            target
        };
        let fallback = choice.source == ChoiceSource::OsmFallback;
        self.log.frames += 1;
        self.log.fallbacks += usize::from(fallback);
        self.target = Some(target);
        let alpha = target_bearing(pa, target).abs();
        if alpha > FRAC_PI_2 && self.turn_side.is_none() {
            self.turn_side = stages
                .as_ref()
                .map(|st| turn_around_side(&self.grid, &st.opened, pa));
        } else if alpha <= TURN_AROUND_EXIT_RAD {
            self.turn_side = None;
        }
        self.log.waypoints.push(SteeringWaypoint {
            keyframe: k,
            robot: pa,
            osm,
            waypoint: choice.waypoint,
            target,
            fallback,
            lateral_m,
        });
        self.log.guidance_s += t.elapsed().as_secs_f64();
        Ok(())
    }

    /// Drive `robot` (standing where the last advance started: its plan position is the
    /// start of the stretch) `moved_m` metres of plan arc length under pure pursuit of the
    /// current target; returns the lateral state `(l, ψ)` at the end of the stretch, to be
    /// set on the robot after its advance. Accumulates the off-road distance.
    pub fn drive(
        &mut self,
        robot: &Robot,
        graph: &RoadGraph,
        world: &World,
        moved_m: f64,
    ) -> (f64, f64) {
        let (mut l, mut psi) = robot.lateral();
        if moved_m <= 0.0 {
            return (l, psi);
        }
        let n = (moved_m / self.p.step_m).ceil().max(1.0) as usize;
        let ds = moved_m / n as f64;
        let kmax = self.p.max_curvature_per_m;
        let mut road = robot.road_pose_ahead(graph, world, 0.0);
        for i in 0..n {
            let p = offset_pose(road, l, psi);
            let kappa = match self.target {
                Some(t) => {
                    let pa = p.to_array();
                    if self.turn_side.is_some()
                        && target_bearing(pa, t).abs() <= TURN_AROUND_EXIT_RAD
                    {
                        self.turn_side = None; // the turn-around is done
                    }
                    steering_curvature(pa, t, kmax, self.turn_side)
                }
                None => 0.0,
            };
            let yaw_mid = p.yaw_rad + 0.5 * kappa * ds;
            let (x, y) = (p.x_m + ds * yaw_mid.cos(), p.y_m + ds * yaw_mid.sin());
            let yaw = p.yaw_rad + kappa * ds;
            let next = robot.road_pose_ahead(graph, world, (i + 1) as f64 * ds);
            let (sn, cn) = next.yaw_rad.sin_cos();
            l = -sn * (x - next.x_m) + cn * (y - next.y_m);
            psi = wrap_angle(yaw - next.yaw_rad);
            let off = l.abs() > self.p.road_half_width_m;
            self.log.driven_m += ds;
            if off {
                self.log.offroad_m += ds;
            }
            let m = self.world.ground().material_at(x, y);
            if m != world3d::Material::Road {
                self.log.off_carriageway_m += ds;
            }
            if m.label() != Label::Road {
                self.log.off_paved_m += ds;
            }
            self.sum_abs_l += l.abs() * ds;
            self.log.max_abs_lateral_m = self.log.max_abs_lateral_m.max(l.abs());
            let osm = robot.osm_point_ahead(graph, (i + 1) as f64 * ds);
            let osm_off = (osm[0] - next.x_m).hypot(osm[1] - next.y_m);
            self.sum_osm += osm_off * ds;
            self.log.max_osm_offset_m = self.log.max_osm_offset_m.max(osm_off);
            road = next;
        }
        (l, psi)
    }

    /// The log (fractions and means filled in).
    pub fn finish(mut self) -> SteeringLog {
        if self.forest.is_some() {
            self.log.forest = Some(self.forest_log);
        }
        let d = self.log.driven_m;
        if d > 0.0 {
            self.log.offroad_fraction = self.log.offroad_m / d;
            self.log.off_carriageway_fraction = self.log.off_carriageway_m / d;
            self.log.off_paved_fraction = self.log.off_paved_m / d;
            self.log.mean_abs_lateral_m = self.sum_abs_l / d;
            self.log.mean_osm_offset_m = self.sum_osm / d;
        }
        self.log
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::WorldParams;
    use arcroute::{Route, Step};
    use roadgraph::{EdgeIx, NodeIx};

    /// A straight 300 m road whose true line lies metres beside its OSM line (a field of
    /// 6 m bound and 20 km wavelength: nearly a rigid shift); the robot starts `l0` off the
    /// true centreline. Returns the steering log and the final lateral offset.
    fn drive_straight(l0: f64, seed: u64) -> (SteeringLog, f64, f64) {
        let g = roadgraph::synthetic::grid(1, 4, 100.0);
        let wp = WorldParams {
            osm_offset_max_m: 6.0,
            osm_offset_wavelength_m: 20_000.0,
            synthetic_regions: 0,
            ..WorldParams::default()
        };
        let world = World::new(&g, &wp, seed).unwrap();
        let steps: Vec<Step> = (0..3)
            .map(|e| Step {
                edge: EdgeIx(e),
                forward: g.edges[e].u == NodeIx(e),
            })
            .collect();
        let plan = Route {
            nodes: (0..4).map(NodeIx).collect(),
            steps,
            length_m: 300.0,
        };
        crate::robot::check_route(&g, &plan, NodeIx(0), "plan").unwrap();
        let sp = SensorParams::default();
        let sw = SensorWorld::build(&g, &world, None, sp.pattern, seed).unwrap();
        let mut robot = Robot::new(&g, plan).unwrap();
        robot.set_lateral(l0, 0.0);
        let start = robot.true_pose(&g, &world);
        let mut st = GuidanceSteering::new(&sw, &sp, 300.0, start, seed).unwrap();
        let ahead = sp.steering.osm_waypoint_lookahead_m;
        let osm0 = robot.osm_point_ahead(&g, 0.0);
        let road0 = robot.road_pose(&g, &world);
        let osm_offset = (osm0[0] - road0.x_m).hypot(osm0[1] - road0.y_m);
        st.frame(0, start, l0, robot.osm_point_ahead(&g, ahead), 0.0, None)
            .unwrap();
        let mut k = 0;
        while robot.travelled_m() < 280.0 {
            let before = robot.clone();
            let adv = robot.advance(&g, 1.0);
            let (l, psi) = st.drive(&before, &g, &world, adv.moved_m);
            robot.set_lateral(l, psi);
            k += 1;
            let pose = robot.true_pose(&g, &world);
            let osm = robot.osm_point_ahead(&g, ahead);
            st.frame(k, pose, l, osm, robot.travelled_m() / 3.0, None)
                .unwrap();
        }
        (st.finish(), robot.lateral().0, osm_offset)
    }

    #[test]
    fn a_robot_off_a_straight_road_with_an_osm_offset_converges_to_the_road() {
        for (l0, seed) in [(2.5, 1), (-2.5, 3)] {
            let (log, l_end, osm_offset) = drive_straight(l0, seed);
            println!(
                "l0 {l0}: OSM offset {osm_offset:.2} m, final l {l_end:.2} m, mean |l| {:.2}, \
                 max |l| {:.2}, off-road {:.2} %, fallbacks {}/{}",
                log.mean_abs_lateral_m,
                log.max_abs_lateral_m,
                100.0 * log.offroad_fraction,
                log.fallbacks,
                log.frames
            );
            assert!(
                osm_offset > 0.5,
                "the set-up has an OSM offset: {osm_offset}"
            );
            assert!(l_end.abs() < 0.75, "converged to the road: {l_end}");
            // Converged within the first 40 m: the last 200 m stay near the centreline.
            let late: Vec<f64> = log
                .waypoints
                .iter()
                .filter(|w| w.keyframe >= 60)
                .map(|w| w.lateral_m.abs())
                .collect();
            assert!(!late.is_empty());
            assert!(late.iter().all(|l| *l < 1.5), "{late:?}");
            assert_eq!(log.offroad_fraction, 0.0);
            assert!(log.frames >= 140 && log.fallbacks * 10 < log.frames);
        }
    }

    #[test]
    fn lateral_offset_moves_the_true_pose_to_the_left() {
        let g = roadgraph::synthetic::grid(1, 2, 100.0);
        let wp = WorldParams {
            osm_offset_max_m: 0.0,
            ..WorldParams::default()
        };
        let world = World::new(&g, &wp, 1).unwrap();
        let plan = Route {
            nodes: vec![NodeIx(0), NodeIx(1)],
            steps: vec![Step {
                edge: EdgeIx(0),
                forward: g.edges[0].u == NodeIx(0),
            }],
            length_m: 100.0,
        };
        let mut robot = Robot::new(&g, plan).unwrap();
        let road = robot.true_pose(&g, &world);
        robot.set_lateral(2.0, 0.1);
        let p = robot.true_pose(&g, &world);
        let (s, c) = road.yaw_rad.sin_cos();
        assert!((p.x_m - (road.x_m - 2.0 * s)).abs() < 1e-12);
        assert!((p.y_m - (road.y_m + 2.0 * c)).abs() < 1e-12);
        assert!((alc_types::wrap_angle(p.yaw_rad - road.yaw_rad) - 0.1).abs() < 1e-12);
        assert_eq!(robot.road_pose(&g, &world), road);
        let ahead = robot.road_pose_ahead(&g, &world, 30.0);
        assert!(
            (ahead.position()[0] - road.x_m).hypot(ahead.position()[1] - road.y_m) - 30.0 < 1e-6
        );
        // Past the plan's end: its last pose.
        let end = robot.road_pose_ahead(&g, &world, 1e6);
        assert!((end.x_m - road.x_m).hypot(end.y_m - road.y_m) > 99.0);
    }

    #[test]
    fn pure_pursuit_turns_toward_the_target() {
        assert!(pure_pursuit_curvature([0.0, 0.0, 0.0], [5.0, 1.0]) > 0.0);
        assert!(pure_pursuit_curvature([0.0, 0.0, 0.0], [5.0, -1.0]) < 0.0);
        assert_eq!(pure_pursuit_curvature([0.0, 0.0, 0.0], [5.0, 0.0]), 0.0);
        // A target 90° to the left at distance L: the circle of radius L/2.
        let k = pure_pursuit_curvature([0.0, 0.0, 0.0], [0.0, 4.0]);
        assert!((k - 0.5).abs() < 1e-12);
        // A target behind: the tightest turn toward its side.
        assert_eq!(
            steering_curvature([0.0, 0.0, 0.0], [-5.0, 0.1], 1.0, None),
            1.0
        );
        assert_eq!(
            steering_curvature([0.0, 0.0, 0.0], [-5.0, -0.1], 1.0, None),
            -1.0
        );
        assert_eq!(
            steering_curvature([0.0, 0.0, 0.0], [5.0, 5.0], 0.1, None),
            0.1
        );
        // A turn-around turns tightly to its side, whatever the target's side.
        assert_eq!(
            steering_curvature([0.0, 0.0, 0.0], [-5.0, -0.1], 1.0, Some(1.0)),
            1.0
        );
        assert_eq!(
            steering_curvature([0.0, 0.0, 0.0], [5.0, 1.0], 0.5, Some(-1.0)),
            -0.5
        );
        assert!(
            (target_bearing([1.0, 1.0, 0.5], [1.0, 3.0]) - 1.070_796_326_794_896_6).abs() < 1e-12
        );
    }

    /// A 6 m road along x (rows of free cells from y = −3 to 3 m) in a 20 m grid of 0.1 m
    /// cells centred on the origin, the rest occupied.
    fn road_band_grid() -> (Grid, guidance::BitImage) {
        let params = GridParams {
            size_m: 20.0,
            resolution_m: 0.1,
            ..GridParams::default()
        };
        let mut grid = Grid::new(params, [0.0, 0.0]).unwrap();
        for i in 0..200 {
            for j in 0..200 {
                let p = [
                    -10.0 + (i as f64 + 0.5) * 0.1,
                    -10.0 + (j as f64 + 0.5) * 0.1,
                ];
                let class = if p[1].abs() < 3.0 {
                    PointClass::Road
                } else {
                    PointClass::Blocked
                };
                for _ in 0..4 {
                    grid.insert(p, class);
                }
            }
        }
        let road = grid.road_image();
        (grid, road)
    }

    /// The ground log: a robot starting 5.5 m beside the centreline of a 6 m street stands on
    /// bare ground beyond the 2 m sidewalk, so part of its distance is off paved ground, and
    /// ground off paved is also off the carriageway.
    #[test]
    fn a_robot_starting_beside_the_sidewalk_is_logged_off_paved_ground() {
        let (log, _, _) = drive_straight(5.5, 1);
        println!(
            "off carriageway {:.2} m, off paved {:.2} m of {:.1} m",
            log.off_carriageway_m, log.off_paved_m, log.driven_m
        );
        assert!(log.off_paved_m > 0.0, "{log:?}");
        assert!(log.off_paved_m <= log.off_carriageway_m + 1e-9);
        assert!(log.off_carriageway_m <= log.driven_m + 1e-9);
        assert!((log.off_paved_fraction - log.off_paved_m / log.driven_m).abs() < 1e-12);
    }

    #[test]
    fn the_skeleton_is_followed_toward_a_goal_outside_the_window() {
        // A straight skeleton along y = 0 across the 20 m window; the robot at its middle.
        let (grid, _) = road_band_grid();
        let (row, _) = grid.cell_of([0.0, 0.0]).unwrap();
        let mut comp = guidance::BitImage::new(200, 200);
        for c in 0..200 {
            comp.set(row, c, true);
        }
        let pose = [0.0, 0.0, 0.0];
        // A goal inside the window, and one just beyond its east edge (x > 10 m, where
        // `Grid::cell_of` has no cell): both give the point 6 m along the skeleton.
        for goal in [[9.0, 0.5], [10.4, 0.5], [25.0, -3.0]] {
            let t = follow_skeleton(&grid, &comp, pose, goal, 6.0, 6.0)
                .unwrap_or_else(|| panic!("goal {goal:?}"));
            assert!(
                (t[0] - 6.0).abs() < 0.15 && t[1].abs() < 0.1,
                "{goal:?} → {t:?}"
            );
        }
        // A robot more than a road width from the skeleton does not follow it.
        assert!(follow_skeleton(&grid, &comp, [0.0, 7.0, 0.0], [9.0, 0.0], 6.0, 6.0).is_none());
    }

    #[test]
    fn lateral_clearance_measures_the_free_road_on_each_side() {
        let (grid, road) = road_band_grid();
        // Heading +x, 1 m right of the centre: 4 m free on the left, 2 m on the right.
        let [left, right] = lateral_clearance_m(&grid, &road, [0.0, -1.0, 0.0], 10.0);
        assert!((left - 3.9).abs() < 0.11, "{left}");
        assert!((right - 1.9).abs() < 0.11, "{right}");
        assert_eq!(turn_around_side(&grid, &road, [0.0, -1.0, 0.0]), 1.0);
        // Heading −x the sides swap: the wider side is now the robot's right.
        assert_eq!(
            turn_around_side(&grid, &road, [0.0, -1.0, std::f64::consts::PI]),
            -1.0
        );
        // Capped at max_m; off the grid counts as not road.
        let [l, r] =
            lateral_clearance_m(&grid, &road, [0.0, 0.0, std::f64::consts::FRAC_PI_2], 30.0);
        assert!(l < 10.1 && r < 10.1 && l > 9.0 && r > 9.0, "{l} {r}");
        assert_eq!(
            lateral_clearance_m(&grid, &road, [0.0, 0.0, 0.0], 1.5),
            [1.5, 1.5]
        );
        // Outside the road: no clearance.
        assert_eq!(
            lateral_clearance_m(&grid, &road, [0.0, 5.0, 0.0], 10.0)[1],
            0.0
        );
    }

    #[test]
    fn a_turn_around_toward_the_wider_side_stays_on_the_road() {
        // The robot 1 m right of the centre of a 6 m road, heading +x, its target straight
        // behind on the centreline: turning left (the wider side) sweeps it to 1 m left of
        // the centre; turning right would leave the road (3 m right).
        let (grid, road) = road_band_grid();
        let side = turn_around_side(&grid, &road, [0.0, -1.0, 0.0]);
        for (s, expect_on) in [(Some(side), true), (Some(-side), false)] {
            let mut p = [0.0, -1.0, 0.0];
            let target = [-8.0, -1.01];
            let mut max_abs_y: f64 = 0.0;
            let mut s = s;
            for _ in 0..400 {
                if target_bearing(p, target).abs() <= TURN_AROUND_EXIT_RAD {
                    s = None;
                }
                let k = steering_curvature(p, target, 1.0, s);
                let ds = 0.05;
                let ym = p[2] + 0.5 * k * ds;
                p = [p[0] + ds * ym.cos(), p[1] + ds * ym.sin(), p[2] + k * ds];
                max_abs_y = max_abs_y.max(p[1].abs());
            }
            assert_eq!(max_abs_y < 3.0, expect_on, "{s:?}: {max_abs_y}");
        }
    }
}
