//! The mapping mission: robot, loop-closure detection and SLAM in the loop, with a
//! [`Strategy`] consulted at every keyframe.
//!
//! ```text
//! keyframe 0 at the plan's start (prior = true start pose, so the map frame is the true frame)
//! repeat:
//!     ask the strategy (MissionState: traversed route, explored edges, rest of the plan,
//!     current estimate and its covariance, SLAM view) → Continue | Replace(rest of plan)
//!     drive keyframe_spacing_m along the plan on the true roads
//!     odometry (noisy SE(2) increment) → new pose in the graph
//!     loop-closure detection → loop edge (Cauchy kernel) → optimise
//!     current covariance (x, y, yaw) → uncertainty D-opt = det(Σ)^(1/3), trace
//! until the plan's end
//! ```
//!
//! The online APE is the position error of the current estimate at each keyframe, right after
//! that keyframe was processed (what the paper reports); the final APE uses the estimates
//! after the last optimisation. Neither is aligned: the graph is anchored at the true start
//! pose. Errors are the translation part, as `evo_ape` computes them.
//!
//! Everything random comes from the `seed` argument; the same inputs give the same result.

use crate::robot::{KeyframeSensing, Robot, Sensors};
use crate::sensor::{SensorFrontEnd, SensorWorld};
use crate::slam::{uncertainty, Slam};
use crate::steer::GuidanceSteering;
use crate::world::World;
use crate::{Error, Result};
use alc_types::{KeyframeId, Pose2};
use arcroute::Route;
use planner::{Decision, MissionState, Strategy};
use roadgraph::RoadGraph;
use std::time::Instant;
use trajeval::{self as metrics, Align, Stats};

pub use mission_data::{
    FailedReplan, FrontEnd, KeyframeRecord, LoopClosureRecord, MissionConfig, MissionMetrics,
    MissionResult, MissionTimings, Progress, ReplanEvent, SensorLog, SensorParams,
};

/// Run a mission on `graph` in `world`, following `plan` under `strategy`.
///
/// `plan` must be a walk through `graph` (its first node is the start; a plan with no step
/// gives a one-keyframe mission). Errors: invalid configuration or plan, a strategy returning
/// a route that does not start at `next_node` or end at the plan's end, or a failed
/// optimisation. Deterministic for a given `seed`.
pub fn run_mission(
    graph: &RoadGraph,
    world: &World,
    plan: &Route,
    strategy: &mut dyn Strategy,
    config: &MissionConfig,
    seed: u64,
) -> Result<MissionResult> {
    run_mission_observed(graph, world, plan, strategy, config, seed, &mut |_| {})
}

/// [`run_mission`] with a callback after every keyframe (for progress bars).
///
/// With the sensor front end ([`FrontEnd::Sensor`]) the 3-D world is built here from the
/// graph alone (no OSM features: the procedural fill furnishes the streets); use
/// [`run_mission_sensor`] to pass a world built once from the map's features.
pub fn run_mission_observed(
    graph: &RoadGraph,
    world: &World,
    plan: &Route,
    strategy: &mut dyn Strategy,
    config: &MissionConfig,
    seed: u64,
    observer: &mut dyn FnMut(&Progress),
) -> Result<MissionResult> {
    match config.front_end.sensor() {
        None => run_core(graph, world, None, plan, strategy, config, seed, observer),
        Some(p) => {
            config.validate()?;
            let sw = SensorWorld::build(graph, world, None, p.pattern, seed)?;
            run_core(
                graph,
                world,
                Some(&sw),
                plan,
                strategy,
                config,
                seed,
                observer,
            )
        }
    }
}

/// [`run_mission_observed`] with the sensor front end's world built by the caller
/// ([`SensorWorld::build`], shared by the missions of one map and seed). `config` must
/// select [`FrontEnd::Sensor`] with the world's scan pattern.
#[allow(clippy::too_many_arguments)]
pub fn run_mission_sensor(
    graph: &RoadGraph,
    world: &World,
    sensor_world: &SensorWorld,
    plan: &Route,
    strategy: &mut dyn Strategy,
    config: &MissionConfig,
    seed: u64,
    observer: &mut dyn FnMut(&Progress),
) -> Result<MissionResult> {
    let pattern = config.front_end.sensor().map(|p| p.pattern);
    if pattern != Some(sensor_world.pattern()) {
        return Err(Error::Param(mission_data::ParamError {
            group: "sensor",
            name: "pattern",
            value: format!("{pattern:?}"),
            expected: "the sensor front end with the scan pattern of the given sensor world",
        }));
    }
    run_core(
        graph,
        world,
        Some(sensor_world),
        plan,
        strategy,
        config,
        seed,
        observer,
    )
}

#[allow(clippy::too_many_arguments)]
fn run_core(
    graph: &RoadGraph,
    world: &World,
    sensor_world: Option<&SensorWorld>,
    plan: &Route,
    strategy: &mut dyn Strategy,
    config: &MissionConfig,
    seed: u64,
    observer: &mut dyn FnMut(&Progress),
) -> Result<MissionResult> {
    let t_start = Instant::now();
    config.validate()?;
    if graph.nodes.is_empty() {
        return Err(Error::EmptyGraph { what: "node" });
    }
    let mut sensor = match (sensor_world, config.front_end.sensor()) {
        (Some(sw), Some(p)) => Some(SensorFrontEnd::new(sw, p, seed)?),
        _ => None,
    };
    let mut timings = MissionTimings::default();
    let mut robot = Robot::new(graph, plan.clone())?;
    let end_node = *plan.nodes.last().expect("checked by Robot::new");
    let d = config.keyframe_spacing_m;
    let travel_cap = config.max_travel_factor * plan.length_m + 500.0;
    let loop_cov = config.loops.covariance();
    let var_per_m = config.odometry.var_per_m();

    let mut places = PlaceHistory::new(graph.nodes.len(), PLACE_WINDOW_M);
    let mut closure_cov = ClosureCovariance::new(config.front_end.sensor());
    let mut explored = vec![false; graph.edges.len()];
    if let Some(st) = robot.current_step() {
        explored[st.edge.index()] = true;
    }
    let mut keyframe_at_node: Vec<Option<usize>> = vec![None; graph.nodes.len()];
    keyframe_at_node[plan.nodes[0].index()] = Some(0);

    let t = Instant::now();
    let mut sensors = Sensors::with_detector(&robot, graph, world, config, seed, sensor.is_none())?;
    let true_prev = sensors.true_pose();
    timings.motion_s += t.elapsed().as_secs_f64();

    let t = Instant::now();
    let mut slam = Slam::new(true_prev, config.prior_sigma.map(|s| s * s));
    slam.set_outlier_rejection(config.loops.outlier_rejection);
    timings.slam_s += t.elapsed().as_secs_f64();
    // Terrain and guidance steer the robot (sensor front end with steering on).
    let mut steering = match (sensor_world, config.front_end.sensor()) {
        (Some(sw), Some(p)) if p.steering.enabled => Some(GuidanceSteering::new(
            sw,
            p,
            plan.length_m / d,
            true_prev,
            seed,
        )?),
        _ => None,
    };
    // One sweep per keyframe serves place recognition and steering.
    let sweep = place_recognition_sweep(sensor.as_mut(), 0, true_prev);
    if let Some(st) = steering.as_mut() {
        let ahead = st.params().osm_waypoint_lookahead_m;
        let osm = robot.osm_point_ahead(graph, ahead);
        st.frame(0, true_prev, 0.0, osm, 0.0, sweep.as_ref())?;
    }
    if let Some(fe) = sensor.as_mut() {
        let scan = sweep.as_ref().map(|s| &s.points[..]);
        let _ = fe.process_sweep(0, true_prev, scan, &|j| slam.estimate(j));
    }

    let t = Instant::now();
    let mut cov = slam.current_covariance();
    let (mut dopt, trace) = uncertainty(&cov);
    timings.covariance_s += t.elapsed().as_secs_f64();

    let mut keyframes = vec![KeyframeRecord {
        index: KeyframeId(0),
        time_s: 0.0,
        travelled_m: 0.0,
        true_pose: true_prev,
        online_pose: slam.estimate(0),
        online_error_m: dist(slam.estimate(0), true_prev),
        final_error_m: 0.0,
        uncertainty_dopt: dopt,
        uncertainty_trace: trace,
        terrain_multiplier: robot
            .edge()
            .map(|e| world.noise_multiplier(e, true_prev.position()))
            .unwrap_or(1.0),
        edge: robot.edge(),
        z_m: 0.0,
    }];
    let mut closures: Vec<LoopClosureRecord> = Vec::new();
    let mut replans: Vec<ReplanEvent> = Vec::new();
    let mut failed_replans: Vec<FailedReplan> = Vec::new();
    let (mut decide_calls, mut decide_total, mut decide_max) = (0usize, 0.0f64, 0.0f64);
    let mut truncated = false;

    // Cached traversed / remaining routes, rebuilt when the step or the plan changes.
    let mut cache_key = (usize::MAX, usize::MAX);
    let mut traversed = Route {
        nodes: vec![plan.nodes[0]],
        steps: Vec::new(),
        length_m: 0.0,
    };
    let mut remaining = traversed.clone();

    loop {
        let k = keyframes.len() - 1;
        observer(&Progress {
            keyframes: k + 1,
            travelled_m: robot.travelled_m(),
            plan_m: robot.plan().length_m,
            loop_closures: closures.len(),
            replans: replans.len(),
        });
        if k % 1000 == 0 {
            tracing::debug!(
                keyframe = k,
                travelled_m = robot.travelled_m(),
                plan_m = robot.plan().length_m,
                closures = closures.len(),
                replans = replans.len(),
                "mission progress"
            );
        }
        let finished = robot.step_index() >= robot.plan().steps.len();
        if finished {
            break;
        }
        if robot.travelled_m() > travel_cap {
            truncated = true;
            break;
        }
        // Consult the strategy at this keyframe.
        if replans.len() < config.max_replans {
            let t = Instant::now();
            let key = (robot.step_index(), replans.len());
            if key != cache_key {
                traversed = robot.traversed(graph);
                remaining = robot.remaining(graph);
                cache_key = key;
            }
            let rec = keyframes[k];
            let state = MissionState {
                graph,
                traversed: &traversed,
                explored: &explored,
                remaining: &remaining,
                next_node: robot.next_node(),
                end_node,
                travelled_m: robot.travelled_m(),
                estimate: rec.online_pose,
                covariance: cov,
                uncertainty_dopt: dopt,
                keyframes: k + 1,
                keyframe_at_node: &keyframe_at_node,
                odometry_var_per_m: var_per_m,
                loop_closure_cov: closure_cov.current(loop_cov),
                // Simulator knowledge only with the model front end (docs/sim.md).
                detector: sensor.is_none().then_some(planner::DetectorModel {
                    radius_m: config.loops.radius_m,
                    detection_probability: config.loops.detection_probability,
                }),
                place_closures: places.places(),
                keyframe_spacing_m: d,
                slam: &slam,
            };
            let td = Instant::now();
            let decision = strategy.decide(&state);
            let decide_s = td.elapsed().as_secs_f64();
            decide_calls += 1;
            decide_total += decide_s;
            decide_max = decide_max.max(decide_s);
            let decision = match decision {
                Ok(d) => d,
                Err(e) => {
                    // Keep the plan, but record and count the failure: a broken strategy
                    // must not pass for one that chose not to act.
                    tracing::debug!("strategy `{}` at keyframe {k}: {e}", strategy.name());
                    failed_replans.push(FailedReplan {
                        keyframe: KeyframeId(k),
                        travelled_m: robot.travelled_m(),
                        reason: e.to_string(),
                    });
                    Decision::Continue
                }
            };
            if let Decision::Replace { route, loop_target } = decision {
                if route.nodes.last() != Some(&end_node) {
                    return Err(Error::ReplacementEnd {
                        strategy: strategy.name().to_string(),
                        keyframe: k,
                        end_node,
                        got: route.nodes.last().copied(),
                    });
                }
                let old_remaining_m = remaining.length_m;
                robot
                    .replace_remaining(graph, &route)
                    .map_err(|e| match e {
                        Error::BadRoute { problem, .. } => Error::BadRoute {
                            what: format!(
                                "the replacement of strategy `{}` at keyframe {k}",
                                strategy.name()
                            ),
                            problem,
                        },
                        other => other,
                    })?;
                replans.push(ReplanEvent {
                    keyframe: KeyframeId(k),
                    travelled_m: robot.travelled_m(),
                    decide_s,
                    next_node: robot.next_node(),
                    loop_target,
                    old_remaining_m,
                    new_remaining_m: route.length_m,
                });
            }
            timings.strategy_s += t.elapsed().as_secs_f64();
        }

        // Drive to the next keyframe.
        let t = Instant::now();
        let step_before = robot.step_index();
        let before = steering.as_ref().map(|_| robot.clone());
        let adv = robot.advance(graph, d);
        if let (Some(st), Some(before)) = (steering.as_mut(), before.as_ref()) {
            let (l, psi) = st.drive(before, graph, world, adv.moved_m);
            robot.set_lateral(l, psi);
        }
        if adv.moved_m <= 1e-9 {
            timings.motion_s += t.elapsed().as_secs_f64();
            break;
        }
        let k_new = k + 1;
        for &(n, past) in &adv.crossed {
            if keyframe_at_node[n.index()].is_some() {
                places.revisit(n.index(), robot.travelled_m() - past);
            }
            // The keyframe nearest to the node: this one or the previous one.
            let before = adv.moved_m - past;
            keyframe_at_node[n.index()] = Some(if past <= before { k_new } else { k });
        }
        let plan_now = robot.plan();
        let last = robot
            .step_index()
            .min(plan_now.steps.len().saturating_sub(1));
        for st in plan_now.steps.iter().take(last + 1).skip(step_before) {
            explored[st.edge.index()] = true;
        }
        let KeyframeSensing {
            true_pose: true_k,
            edge,
            terrain_multiplier: mult,
            odometry: meas,
            odometry_var: var,
            z_m: z,
            detection,
        } = match (sensor_world, config.front_end.sensor()) {
            (Some(sw), Some(p)) if p.surface_odometry => {
                let hard = world.params().hard_terrain_multiplier;
                let surface = |q: [f64; 2]| {
                    crate::robot::surface_noise_multiplier(
                        sw.ground().material_at(q[0], q[1]),
                        hard,
                    )
                };
                sensors.keyframe_on(&robot, graph, world, config, adv.moved_m, Some(&surface))
            }
            _ => sensors.keyframe(&robot, graph, world, config, adv.moved_m),
        };
        timings.motion_s += t.elapsed().as_secs_f64();
        let sweep = place_recognition_sweep(sensor.as_mut(), k_new, true_k);
        if let Some(st) = steering.as_mut() {
            let ahead = st.params().osm_waypoint_lookahead_m;
            let osm = robot.osm_point_ahead(graph, ahead);
            let t_s = robot.travelled_m() / config.speed_mps;
            st.frame(k_new, true_k, robot.lateral().0, osm, t_s, sweep.as_ref())?;
        }

        let t = Instant::now();
        let key = slam.add_odometry(meas, var);
        debug_assert_eq!(key, k_new);
        timings.slam_s += t.elapsed().as_secs_f64();
        // The sensor front end: scan at the true pose, recognise, verify from the estimate.
        let detection = match sensor.as_mut() {
            None => detection.map(|d| (d, loop_cov)),
            Some(fe) => {
                let scan = sweep.as_ref().map(|s| &s.points[..]);
                fe.process_sweep(k_new, true_k, scan, &|j| slam.estimate(j))
            }
            .map(|c| {
                (
                    crate::loops::Detection {
                        from: c.from,
                        to: c.to,
                        measured: c.measured,
                        true_distance_m: c.true_distance_m,
                        false_positive: c.false_positive,
                    },
                    c.covariance,
                )
            }),
        };
        let t = Instant::now();
        let mut closure = None;
        if let Some((det, cov)) = detection {
            if sensor.is_some() {
                closure_cov.add(&cov);
            }
            let before = dist(slam.estimate(k_new), true_k);
            slam.add_loop_closure(
                det.from,
                det.to,
                det.measured,
                &cov,
                config.loops.cauchy_scale,
            )?;
            let to = Instant::now();
            let iterations = slam.optimize()?;
            let optimize_s = to.elapsed().as_secs_f64();
            closure = Some(LoopClosureRecord {
                from: KeyframeId(det.from),
                to: KeyframeId(det.to),
                travelled_m: robot.travelled_m(),
                true_distance_m: det.true_distance_m,
                false_positive: det.false_positive,
                optimize_s,
                iterations,
                error_before_m: before,
                error_after_m: dist(slam.estimate(k_new), true_k),
            });
        }
        let online = slam.estimate(k_new);
        timings.slam_s += t.elapsed().as_secs_f64();
        if let Some(c) = &closure {
            places.closure(c.travelled_m);
        }
        places.expire(robot.travelled_m());
        closures.extend(closure);

        let t = Instant::now();
        cov = slam.current_covariance();
        let (dp, tr) = uncertainty(&cov);
        dopt = dp;
        timings.covariance_s += t.elapsed().as_secs_f64();

        keyframes.push(KeyframeRecord {
            index: KeyframeId(k_new),
            time_s: robot.travelled_m() / config.speed_mps,
            travelled_m: robot.travelled_m(),
            true_pose: true_k,
            online_pose: online,
            online_error_m: dist(online, true_k),
            final_error_m: 0.0,
            uncertainty_dopt: dp,
            uncertainty_trace: tr,
            terrain_multiplier: mult,
            edge,
            z_m: z,
        });
    }

    let final_poses = slam.estimates();
    for (rec, p) in keyframes.iter_mut().zip(&final_poses) {
        rec.final_error_m = dist(*p, rec.true_pose);
    }
    let executed = robot.traversed(graph);
    let mut result = MissionResult {
        strategy: strategy.name().to_string(),
        seed,
        config: config.clone(),
        planned: plan.clone(),
        executed,
        keyframes,
        final_poses,
        loop_closures: closures,
        replans,
        failed_replans,
        explored,
        sensor: sensor.map(SensorFrontEnd::finish),
        steering: steering.map(GuidanceSteering::finish),
        metrics: MissionMetrics {
            online_ape: Stats::default(),
            final_ape: Stats::default(),
            final_ape_se3: None,
            rpe: Stats::default(),
            avg_uncertainty_dopt: 0.0,
            max_uncertainty_dopt: 0.0,
            final_uncertainty_dopt: 0.0,
            avg_uncertainty_trace: 0.0,
            max_uncertainty_trace: 0.0,
            length_m: 0.0,
            driven_m: robot.travelled_m(),
            planned_m: plan.length_m,
            keyframes: 0,
            loop_closures: 0,
            false_positive_closures: 0,
            optimizations: slam.optimizations(),
            replans: 0,
            failed_replans: 0,
            decide_calls,
            decide_mean_s: if decide_calls > 0 {
                decide_total / decide_calls as f64
            } else {
                0.0
            },
            decide_max_s: decide_max,
            coverage: 0.0,
            truncated,
        },
        timings,
    };
    result.metrics = compute_metrics(graph, &result)?;
    result.timings.total_s = t_start.elapsed().as_secs_f64();
    Ok(result)
}

/// The sweep of keyframe `k` at the true pose when it is a place-recognition keyframe
/// (cast once, then shared by steering and place recognition); steering casts its own on
/// the other keyframes it needs.
fn place_recognition_sweep(
    sensor: Option<&mut SensorFrontEnd>,
    k: usize,
    truth: Pose2,
) -> Option<lidar::Scan> {
    sensor
        .filter(|fe| fe.wants_sweep(k))
        .map(|fe| fe.cast(k, truth))
}

/// A revisit of a place counts as closed when a loop closure is accepted within this road
/// distance of the arrival, metres (the same window as `gated`'s learned closure chance).
pub const PLACE_WINDOW_M: f64 = 20.0;

/// The robot's record of its revisits per road-graph node ([`planner::PlaceClosures`]).
struct PlaceHistory {
    places: Vec<planner::PlaceClosures>,
    /// Revisits not yet resolved: (node, road distance at the arrival).
    open: Vec<(usize, f64)>,
    last_closure_m: f64,
    window_m: f64,
}

impl PlaceHistory {
    fn new(nodes: usize, window_m: f64) -> Self {
        PlaceHistory {
            places: vec![planner::PlaceClosures::default(); nodes],
            open: Vec::new(),
            last_closure_m: f64::NEG_INFINITY,
            window_m,
        }
    }

    fn places(&self) -> &[planner::PlaceClosures] {
        &self.places
    }

    /// An arrival at the mapped node `n` at road distance `at_m`.
    fn revisit(&mut self, n: usize, at_m: f64) {
        self.places[n].revisits += 1;
        if at_m - self.last_closure_m <= self.window_m {
            self.places[n].closed += 1;
        } else {
            self.open.push((n, at_m));
        }
    }

    /// A closure accepted at road distance `at_m`.
    fn closure(&mut self, at_m: f64) {
        self.last_closure_m = at_m;
        let (w, places) = (self.window_m, &mut self.places);
        self.open.retain(|&(n, a)| {
            let hit = (at_m - a).abs() <= w;
            if hit {
                places[n].closed += 1;
            }
            !hit
        });
    }

    /// Revisits older than the window stay unclosed.
    fn expire(&mut self, now_m: f64) {
        let w = self.window_m;
        self.open.retain(|&(_, a)| now_m - a <= w);
    }
}

/// The loop-closure covariance a strategy sees: the model's with the model front end; with
/// the sensor front end the mean of the closures accepted so far (before any, the
/// covariance floor), which the robot knows from its own ICP.
struct ClosureCovariance {
    sensor: Option<[f64; 3]>,
    sum: [[f64; 3]; 3],
    n: usize,
}

impl ClosureCovariance {
    fn new(sensor: Option<&mission_data::SensorParams>) -> Self {
        ClosureCovariance {
            sensor: sensor.map(|p| p.covariance_floor_sigma),
            sum: [[0.0; 3]; 3],
            n: 0,
        }
    }

    fn add(&mut self, c: &alc_types::Cov3) {
        for (sum, row) in self.sum.iter_mut().zip(c.rows()) {
            for (s, v) in sum.iter_mut().zip(row) {
                *s += v;
            }
        }
        self.n += 1;
    }

    fn current(&self, model: alc_types::Cov3) -> alc_types::Cov3 {
        match self.sensor {
            None => model,
            Some(f) if self.n == 0 => alc_types::Cov3::diag(f.map(|s| s * s)),
            Some(_) => {
                let n = self.n as f64;
                alc_types::Cov3::from_rows(self.sum.map(|row| row.map(|v| v / n)))
            }
        }
    }
}

fn dist(a: Pose2, b: Pose2) -> f64 {
    a.distance_m(&b)
}

/// Recompute the figures of a mission from its records (evo conventions).
pub fn compute_metrics(graph: &RoadGraph, r: &MissionResult) -> Result<MissionMetrics> {
    let truth = r.true_trajectory();
    let fin = r.final_trajectory();
    let online: Vec<f64> = r.keyframes.iter().map(|k| k.online_error_m).collect();
    let final_ape = Stats::from_errors_or_empty(&metrics::ape_errors(&truth, &fin)?);
    let final_ape_se3 = {
        let mut f = fin.clone();
        match metrics::align(&mut f, &truth, Align::Se3) {
            Ok(_) => Some(Stats::from_errors_or_empty(&metrics::ape_errors(
                &truth, &f,
            )?)),
            Err(_) => None,
        }
    };
    let rpe = Stats::from_errors_or_empty(&metrics::rpe_errors(&truth, &fin, 1)?);
    let n = r.keyframes.len().max(1) as f64;
    let total_len: f64 = graph.total_length_m();
    let covered: f64 = r
        .explored
        .iter()
        .enumerate()
        .filter(|(_, &x)| x)
        .map(|(e, _)| graph.edges[e].length_m)
        .sum();
    let m = &r.metrics;
    Ok(MissionMetrics {
        online_ape: Stats::from_errors_or_empty(&online),
        final_ape,
        final_ape_se3,
        rpe,
        avg_uncertainty_dopt: r.keyframes.iter().map(|k| k.uncertainty_dopt).sum::<f64>() / n,
        max_uncertainty_dopt: r
            .keyframes
            .iter()
            .map(|k| k.uncertainty_dopt)
            .fold(0.0, f64::max),
        final_uncertainty_dopt: r
            .keyframes
            .last()
            .map(|k| k.uncertainty_dopt)
            .unwrap_or(0.0),
        avg_uncertainty_trace: r.keyframes.iter().map(|k| k.uncertainty_trace).sum::<f64>() / n,
        max_uncertainty_trace: r
            .keyframes
            .iter()
            .map(|k| k.uncertainty_trace)
            .fold(0.0, f64::max),
        length_m: truth.path_length_m(),
        driven_m: m.driven_m,
        planned_m: m.planned_m,
        keyframes: r.keyframes.len(),
        loop_closures: r.loop_closures.len(),
        false_positive_closures: r.loop_closures.iter().filter(|c| c.false_positive).count(),
        optimizations: m.optimizations,
        replans: r.replans.len(),
        failed_replans: r.failed_replans.len(),
        decide_calls: m.decide_calls,
        decide_mean_s: m.decide_mean_s,
        decide_max_s: m.decide_max_s,
        coverage: if total_len > 0.0 {
            covered / total_len
        } else {
            0.0
        },
        truncated: m.truncated,
    })
}
