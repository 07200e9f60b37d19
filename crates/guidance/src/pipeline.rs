//! One guidance frame: grid → closing → opening → Zhang–Suen skeleton → largest component
//! → convex hull → exits (sliding window) → scored choice → smoothed waypoint.

use crate::bitimage::BitImage;
use crate::exits::{hull_vertices, largest_component, prune_spurs, robot_component, ExitWindow};
use crate::grid::Grid;
use crate::morph::{close_with, fill_holes, open_with, MorphScratch, Rect};
use crate::score::{score, ScoreMethod};
use crate::thin::{Thinner, ThinningTable};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Settings of the guidance pipeline (defaults: the authors' values).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GuidanceParams {
    /// Closing footprint (authors: 4 × 4).
    pub close: Rect,
    /// Opening footprint (authors: 5 × 5).
    pub open: Rect,
    /// Thinning table (default: scikit-image's, as the authors ran).
    pub thinning: ThinningTable,
    /// Delete skeleton spurs shorter than this many pixels before the hull (0 = off, the
    /// authors' pipeline).
    pub prune_spurs_px: usize,
    /// Before thinning, fill holes of the opened road image up to this many pixels
    /// ([`crate::morph::fill_holes`]; 0 = off, the authors' pipeline).
    #[serde(default)]
    pub fill_holes_px: usize,
    /// After the closing, clear again the cells of occupied structures at least this many
    /// pixels across (the grid's occupied image opened by this square): the closing then
    /// fills gaps in the road evidence but not ground seen as impassable, such as a verge
    /// between two carriageways, while isolated blocked points (a misclassified point's
    /// splat) still close over. 0 = off (the authors' pipeline).
    #[serde(default)]
    pub keep_occupied_px: usize,
    /// With [`GuidanceParams::keep_occupied_px`]: a cell counts as occupied ground only when
    /// its blocked evidence is at least this many times its road evidence
    /// ([`Grid::blocked_image`]; 1 = the grid's own occupied cells).
    #[serde(default = "default_keep_occupied_dominance")]
    pub keep_occupied_dominance: f32,
    /// A skeleton component smaller than this (pixels) is no road: fall back.
    pub min_skeleton_px: usize,
    /// Take the skeleton component of the robot's own road instead of the largest one:
    /// the component (of at least [`GuidanceParams::min_skeleton_px`]) nearest to the
    /// robot, when it is at most this far from the robot, metres
    /// ([`crate::exits::robot_component`]; 0 = off, the authors' largest component).
    #[serde(default)]
    pub own_road_max_m: f64,
    /// A grid whose known cells are at least this fraction road has no structure: fall back.
    pub all_road_fraction: f64,
    /// Sliding window of exits, seconds (authors: 3).
    pub exit_window_s: f64,
    /// Fall back to the OSM waypoint when the best exit is farther than this from it, metres
    /// (authors: 40).
    pub max_exit_to_osm_m: f64,
    /// Number of recent choices averaged (authors: 5; 1 = no smoothing).
    pub smoothing: usize,
    /// The smoothing history restarts when the OSM waypoint jumps by more than this, metres.
    pub smoothing_reset_m: f64,
    /// Scoring of the candidate exits.
    pub score: ScoreMethod,
}

impl Default for GuidanceParams {
    fn default() -> Self {
        GuidanceParams {
            close: Rect::square(4),
            open: Rect::square(5),
            thinning: ThinningTable::ScikitImage,
            prune_spurs_px: 0,
            fill_holes_px: 0,
            keep_occupied_px: 0,
            keep_occupied_dominance: default_keep_occupied_dominance(),
            min_skeleton_px: 20,
            own_road_max_m: 0.0,
            all_road_fraction: 0.98,
            exit_window_s: 3.0,
            max_exit_to_osm_m: 40.0,
            smoothing: 5,
            smoothing_reset_m: 10.0,
            score: ScoreMethod::released(),
        }
    }
}

fn default_keep_occupied_dominance() -> f32 {
    3.0
}

/// The robot's pose in the world frame: metres, x east, y north, yaw from +x (radians); the
/// one SE(2) pose type of the workspace.
pub use alc_types::Pose2;

/// Where the chosen waypoint came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ChoiceSource {
    /// A scored intersection exit on the observed road (smoothed).
    Exit,
    /// The OSM waypoint itself (bad or uninformative input; see the reason).
    OsmFallback,
}

/// The result of one guidance frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaypointChoice {
    /// The waypoint to steer to (world metres).
    pub waypoint: [f64; 2],
    /// Exit or OSM fallback.
    pub source: ChoiceSource,
    /// Why the OSM waypoint was kept (for [`ChoiceSource::OsmFallback`]).
    pub reason: Option<String>,
    /// The best exit of this frame before smoothing.
    pub raw_exit: Option<[f64; 2]>,
    /// Its score (higher is better).
    pub score: Option<f64>,
    /// The exits of this frame (hull vertices, world metres).
    pub frame_exits: Vec<[f64; 2]>,
    /// Candidates scored (the exits in the sliding window).
    pub candidates: usize,
}

/// The intermediate images of a frame (for `osm-alc guide` and debugging).
#[derive(Debug, Clone)]
pub struct Stages {
    /// Free road cells of the grid.
    pub road: BitImage,
    /// After the closing.
    pub closed: BitImage,
    /// After the opening (and the hole filling, when [`GuidanceParams::fill_holes_px`] > 0).
    pub opened: BitImage,
    /// Zhang–Suen skeleton.
    pub skeleton: BitImage,
    /// Largest skeleton component.
    pub component: BitImage,
    /// Hull vertices `(row, col)` of the component (the exits of the frame, in pixels).
    pub hull: Vec<(usize, usize)>,
}

/// Guidance state carried between frames (exit window, smoothing history, buffers).
#[derive(Debug, Clone)]
pub struct Guidance {
    params: GuidanceParams,
    thinner: Thinner,
    scratch: MorphScratch,
    window: ExitWindow,
    history: VecDeque<[f64; 2]>,
    last_osm: Option<[f64; 2]>,
}

impl Guidance {
    /// A new guidance state.
    pub fn new(params: GuidanceParams) -> Self {
        Guidance {
            params,
            thinner: Thinner::new(params.thinning),
            scratch: MorphScratch::default(),
            window: ExitWindow::new(params.exit_window_s),
            history: VecDeque::new(),
            last_osm: None,
        }
    }

    /// Settings in use.
    pub fn params(&self) -> &GuidanceParams {
        &self.params
    }

    /// Forget the exit window and the smoothing history.
    pub fn reset(&mut self) {
        self.window.clear();
        self.history.clear();
        self.last_osm = None;
    }

    /// Run the image stages on a road image (no state is changed except buffers), keeping
    /// the largest skeleton component.
    pub fn stages(&mut self, road: BitImage) -> Stages {
        self.stages_at(road, None)
    }

    /// [`Guidance::stages`] for a robot at pixel `robot_px` `(row, col)` of the image: with
    /// [`GuidanceParams::own_road_max_m`] > 0 the kept component is the robot's road
    /// ([`robot_component`]; `res_m` is the pixel size, metres).
    pub fn stages_at(&mut self, road: BitImage, robot_px: Option<((f64, f64), f64)>) -> Stages {
        self.stages_masked(road, None, robot_px)
    }

    /// [`Guidance::stages_at`] with the grid's `occupied` image ([`Grid::blocked_image`]):
    /// with
    /// [`GuidanceParams::keep_occupied_px`] > 0 its structures that wide are cleared from
    /// the closed image (an image of another size is ignored).
    pub fn stages_masked(
        &mut self,
        road: BitImage,
        occupied: Option<&BitImage>,
        robot_px: Option<((f64, f64), f64)>,
    ) -> Stages {
        let mut closed = close_with(&road, self.params.close, &mut self.scratch);
        if let (Some(occ), k) = (occupied, self.params.keep_occupied_px) {
            if k > 0 {
                let solid = open_with(occ, Rect::square(k), &mut self.scratch);
                closed.and_not_assign(&solid);
            }
        }
        let mut opened = open_with(&closed, self.params.open, &mut self.scratch);
        if self.params.fill_holes_px > 0 {
            opened = fill_holes(&opened, self.params.fill_holes_px);
        }
        let skeleton = self.thinner.thin(&opened);
        let pruned;
        let thin = if self.params.prune_spurs_px > 0 {
            pruned = prune_spurs(&skeleton, self.params.prune_spurs_px);
            &pruned
        } else {
            &skeleton
        };
        let component = match robot_px {
            Some((px, res_m)) if self.params.own_road_max_m > 0.0 && res_m > 0.0 => {
                robot_component(
                    thin,
                    px,
                    self.params.own_road_max_m / res_m,
                    self.params.min_skeleton_px,
                )
            }
            _ => largest_component(thin),
        };
        let hull = hull_vertices(&component);
        Stages {
            road,
            closed,
            opened,
            skeleton,
            component,
            hull,
        }
    }

    fn fallback(
        &self,
        osm: [f64; 2],
        reason: String,
        stages_exits: Vec<[f64; 2]>,
    ) -> WaypointChoice {
        tracing::info!(%reason, "guidance: keeping the OSM waypoint");
        WaypointChoice {
            waypoint: osm,
            source: ChoiceSource::OsmFallback,
            reason: Some(reason),
            raw_exit: None,
            score: None,
            frame_exits: stages_exits,
            candidates: 0,
        }
    }

    /// One frame: choose the waypoint to steer to. `time_s` is the frame time (seconds,
    /// for the exit window). Never panics: bad input keeps `osm_waypoint` with a reason.
    pub fn step(
        &mut self,
        grid: &Grid,
        robot: Pose2,
        osm_waypoint: [f64; 2],
        time_s: f64,
    ) -> WaypointChoice {
        self.step_with_stages(grid, robot, osm_waypoint, time_s).0
    }

    /// [`Guidance::step`] that also returns the intermediate images (`None` when the frame
    /// was rejected before the image stages ran).
    pub fn step_with_stages(
        &mut self,
        grid: &Grid,
        robot: Pose2,
        osm: [f64; 2],
        time_s: f64,
    ) -> (WaypointChoice, Option<Stages>) {
        let finite = [robot.x_m, robot.y_m, robot.yaw_rad, osm[0], osm[1], time_s]
            .iter()
            .all(|v| v.is_finite());
        if !finite {
            let r =
                format!("non-finite input (robot {robot:?}, OSM waypoint {osm:?}, time {time_s})");
            return (self.fallback(osm, r, vec![]), None);
        }
        // Smoothing restarts when the OSM target jumps.
        if let Some(prev) = self.last_osm {
            if (prev[0] - osm[0]).hypot(prev[1] - osm[1]) > self.params.smoothing_reset_m {
                self.history.clear();
            }
        }
        self.last_osm = Some(osm);

        let (road, n_occ) = grid.road_image_and_occupied();
        let occ_img = (self.params.keep_occupied_px > 0)
            .then(|| grid.blocked_image(self.params.keep_occupied_dominance));
        let n_road = road.count_ones();
        let total = road.len();
        if total == 0 {
            return (
                self.fallback(osm, "empty grid (no cells)".into(), vec![]),
                None,
            );
        }
        if n_road == 0 {
            let r = if n_occ == 0 {
                "empty grid: no classified cell in view".to_string()
            } else {
                format!("no road in view ({n_occ} occupied cells, 0 road)")
            };
            return (self.fallback(osm, r, vec![]), None);
        }
        let known = n_road + n_occ;
        if n_road as f64 >= self.params.all_road_fraction * known as f64
            && known as f64 >= 0.9 * total as f64
        {
            let r = format!(
                "grid is all road ({n_road} of {known} known cells): no structure to follow"
            );
            return (self.fallback(osm, r, vec![]), None);
        }
        let robot_px = grid
            .cell_of([robot.x_m, robot.y_m])
            .map(|(r, c)| ((r as f64, c as f64), grid.params().resolution_m));
        let st = self.stages_masked(road, occ_img.as_ref(), robot_px);
        let frame_exits: Vec<[f64; 2]> = st
            .hull
            .iter()
            .map(|&(r, c)| grid.cell_center(r, c))
            .collect();
        let n_comp = st.component.count_ones();
        if n_comp < self.params.min_skeleton_px {
            let r = format!(
                "road skeleton too small ({n_comp} px < {} px)",
                self.params.min_skeleton_px
            );
            return (self.fallback(osm, r, frame_exits), Some(st));
        }
        self.window.push(time_s, &frame_exits);
        let cands = self.window.exits();
        let pose = robot.to_array();
        let Some((best, best_score, _)) = score(&self.params.score, &cands, pose, osm) else {
            let r = "no scorable exit".to_string();
            return (self.fallback(osm, r, frame_exits), Some(st));
        };
        let e = cands[best];
        let d = (e[0] - osm[0]).hypot(e[1] - osm[1]);
        if d > self.params.max_exit_to_osm_m {
            let r = format!(
                "best exit is {d:.1} m from the OSM waypoint (> {} m)",
                self.params.max_exit_to_osm_m
            );
            return (self.fallback(osm, r, frame_exits), Some(st));
        }
        self.history.push_back(e);
        while self.history.len() > self.params.smoothing.max(1) {
            self.history.pop_front();
        }
        let k = self.history.len() as f64;
        let sx: f64 = self.history.iter().map(|p| p[0]).sum();
        let sy: f64 = self.history.iter().map(|p| p[1]).sum();
        let choice = WaypointChoice {
            waypoint: [sx / k, sy / k],
            source: ChoiceSource::Exit,
            reason: None,
            raw_exit: Some(e),
            score: Some(best_score),
            frame_exits,
            candidates: cands.len(),
        };
        (choice, Some(st))
    }
}

/// One guidance frame (the cross-crate entry point): see [`Guidance::step`].
pub fn guide_step(
    state: &mut Guidance,
    grid: &Grid,
    robot: Pose2,
    osm_waypoint: [f64; 2],
    time_s: f64,
) -> WaypointChoice {
    state.step(grid, robot, osm_waypoint, time_s)
}
