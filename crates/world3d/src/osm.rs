//! Building a [`World3d`] from a road graph and the OSM features around it.
//!
//! * **Roads**: each edge paints a carriageway band whose width comes from its `width` tag,
//!   else `lanes` × 3.25 m, else its `highway` class; drivable streets (not motorways, trunks
//!   or service roads) get a sidewalk of [`WorldParams::sidewalk_width_m`] on both sides,
//!   raised by the kerb height. The `sidewalk`, `sidewalk:both|left|right` tags override that
//!   (`left`/`right` one side, `no`/`none`/`separate` none). A one-way carriageway beside
//!   which another one-way carriageway runs the other way within
//!   [`WorldParams::median_max_gap_m`] (the two halves of a dual carriageway) gets no
//!   sidewalk on that side unless its tags give one: the median stays unpaved ground (a
//!   verge), not the paved strip two sidewalks would make. Footways and paths are flat
//!   (robots drive them).
//! * **Buildings** (`building=*` ways and multipolygons) are extruded prisms: height from the
//!   `height` tag, else `building:levels` × [`WorldParams::storey_m`], else a seeded uniform
//!   draw from [`WorldParams::default_height_m`].
//! * **Vegetation**: `natural=tree` nodes and tree rows become a trunk and a crown; parks get
//!   a lawn and seeded trees, woods dense trees, scrub low bushes; grass areas a lawn; water a
//!   water surface.
//! * **Barriers**: walls, fences and hedges along their polylines (heights from `height`,
//!   else 2.0, 1.4 and 1.2 m).
//! * **Procedural fill** ([`FillParams`], on by default, switchable): extracts that map few
//!   buildings would leave the LiDAR a featureless plain. Along every drivable edge, every
//!   12–25 m (seeded) on each side, a box building (8–20 m along the road, 8–15 m deep,
//!   6–18 m tall, 2–6 m behind the sidewalk) is placed unless an OSM building lies within
//!   [`FillParams::clearance_m`] of it or its footprint touches a road, a sidewalk or an
//!   earlier box; between boxes a street tree stands with probability
//!   [`FillParams::street_tree_probability`]. Where OSM maps the buildings, the fill adds
//!   nothing.
//!
//! Every OSM coordinate goes through `to_true` first, so the world is the *true* world of the
//! simulator (OSM is offset from it by the simulator's offset field). The offset field bends:
//! a straight OSM segment is a curve in the true world. So every polyline and ring is first
//! densified in the OSM frame ([`ROAD_STEP_M`] for roads, areas and barriers,
//! [`BUILDING_STEP_M`] for building walls) and then mapped point by point; mapping only the
//! end points of a long segment would paint its carriageway beside the true road the
//! simulator measures the robot against: a chord of length `L` strays up to `L² |o''| / 8`
//! from the curve, where `|o''| ≤ A k²` for an offset wave of amplitude `A` and wavenumber `k`
//! (about 9 mm/m² for 5 m at a 150 m wavelength, so metres for a 100 m segment).

use crate::{
    point_in_ring, ring_bbox, Error, Ground, Material, Primitive, Result, SceneBuilder, World3d,
    MAX_GROUND_CELLS,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadgraph::osm::features::{AreaKind, BarrierKind, OsmFeatures};
use roadgraph::RoadGraph;

/// Largest spacing of the OSM-frame points of a road, an area ring or a barrier before they
/// are mapped to the true frame, metres (the chord of a 4 m step strays < 2 cm from the true
/// curve at the default offset field).
pub const ROAD_STEP_M: f64 = 4.0;

/// Largest spacing of a building ring's points before mapping, metres (coarser: each step is
/// a wall primitive the LiDAR must test; a 10 m chord strays about 0.1 m).
pub const BUILDING_STEP_M: f64 = 10.0;

/// `pts` with points inserted so that no step is longer than `max_step_m` (the original
/// points are kept; a non-finite or non-positive step returns `pts` unchanged).
pub fn densify(pts: &[[f64; 2]], max_step_m: f64) -> Vec<[f64; 2]> {
    if !(max_step_m.is_finite() && max_step_m > 0.0) || pts.len() < 2 {
        return pts.to_vec();
    }
    let mut out = Vec::with_capacity(pts.len());
    out.push(pts[0]);
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let d = (b[0] - a[0]).hypot(b[1] - a[1]);
        // At most 10^5 pieces per segment: a corrupt coordinate cannot exhaust memory.
        let n = if d.is_finite() {
            (d / max_step_m).ceil().clamp(1.0, 1e5) as usize
        } else {
            1
        };
        for i in 1..n {
            let t = i as f64 / n as f64;
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
        out.push(b);
    }
    out
}

/// The procedural fill along roads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FillParams {
    /// Whether to fill at all.
    pub enabled: bool,
    /// No fill box within this distance of an OSM building, metres.
    pub clearance_m: f64,
    /// Probability of a street tree in each gap between fill boxes.
    pub street_tree_probability: f64,
}

impl Default for FillParams {
    fn default() -> Self {
        FillParams {
            enabled: true,
            clearance_m: 25.0,
            street_tree_probability: 0.5,
        }
    }
}

/// Parameters of [`from_osm`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldParams {
    /// Ground raster cell, metres (coarsened automatically for very large maps).
    pub raster_cell_m: f64,
    /// Margin around the roads' box, metres.
    pub margin_m: f64,
    /// Kerb height (sidewalk above carriageway), metres.
    pub kerb_height_m: f64,
    /// Sidewalk width, metres.
    pub sidewalk_width_m: f64,
    /// Two opposing one-way carriageways whose edges are at most this far apart are the
    /// halves of a dual carriageway (no sidewalk on the median side), metres.
    pub median_max_gap_m: f64,
    /// Storey height for `building:levels`, metres.
    pub storey_m: f64,
    /// Range of the seeded height of buildings without `height` or `building:levels`, metres.
    pub default_height_m: (f64, f64),
    /// Seeded trees per hectare of park.
    pub park_trees_per_ha: f64,
    /// Seeded trees per hectare of wood.
    pub wood_trees_per_ha: f64,
    /// Seeded bushes per hectare of scrub.
    pub scrub_bushes_per_ha: f64,
    /// The procedural fill.
    pub fill: FillParams,
}

impl Default for WorldParams {
    fn default() -> Self {
        WorldParams {
            raster_cell_m: 0.25,
            margin_m: 60.0,
            kerb_height_m: 0.12,
            sidewalk_width_m: 2.0,
            median_max_gap_m: 6.0,
            storey_m: 3.0,
            default_height_m: (6.0, 15.0),
            park_trees_per_ha: 25.0,
            wood_trees_per_ha: 250.0,
            scrub_bushes_per_ha: 150.0,
            fill: FillParams::default(),
        }
    }
}

impl WorldParams {
    /// Checks every parameter, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        let check = |name, value: f64, ok: bool, expected| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(Error::Param {
                    name,
                    value,
                    expected,
                })
            }
        };
        check(
            "raster_cell_m",
            self.raster_cell_m,
            self.raster_cell_m > 0.0,
            "> 0",
        )?;
        check("margin_m", self.margin_m, self.margin_m >= 0.0, ">= 0")?;
        check(
            "kerb_height_m",
            self.kerb_height_m,
            (0.0..1.0).contains(&self.kerb_height_m),
            "0 <= h < 1",
        )?;
        check(
            "sidewalk_width_m",
            self.sidewalk_width_m,
            self.sidewalk_width_m >= 0.0,
            ">= 0",
        )?;
        check(
            "median_max_gap_m",
            self.median_max_gap_m,
            self.median_max_gap_m.is_finite() && (0.0..=100.0).contains(&self.median_max_gap_m),
            "in [0, 100]",
        )?;
        check("storey_m", self.storey_m, self.storey_m > 0.0, "> 0")?;
        let (lo, hi) = self.default_height_m;
        check("default_height_m.0", lo, lo > 0.0, "> 0")?;
        check("default_height_m.1", hi, hi >= lo, ">= default_height_m.0")?;
        for (name, v) in [
            ("park_trees_per_ha", self.park_trees_per_ha),
            ("wood_trees_per_ha", self.wood_trees_per_ha),
            ("scrub_bushes_per_ha", self.scrub_bushes_per_ha),
            ("fill.clearance_m", self.fill.clearance_m),
        ] {
            check(name, v, v >= 0.0, ">= 0")?;
        }
        let p = self.fill.street_tree_probability;
        check(
            "fill.street_tree_probability",
            p,
            (0.0..=1.0).contains(&p),
            "0 <= p <= 1",
        )
    }
}

/// How a road is painted.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Profile {
    /// Half-width of the carriageway, metres.
    half_width_m: f64,
    /// Whether robots and cars drive it (the procedural fill lines these).
    drivable: bool,
    /// Sidewalk on the `[left, right]` of the way's drawing direction.
    sidewalk: [bool; 2],
    /// Whether the sides come from the way's own tags (then kept as they are).
    tagged: bool,
    /// One-way (the road graph draws one-way edges in their direction of travel, reversing
    /// `oneway=-1` ways).
    one_way: bool,
}

/// A road edge in the true frame with its profile.
type TrueRoad = (Vec<[f64; 2]>, Profile);

/// The value of tag `k` of edge `e`.
fn edge_tag<'a>(e: &'a roadgraph::Edge, k: &str) -> Option<&'a str> {
    e.tags
        .iter()
        .find(|(kk, _)| kk == k)
        .map(|(_, v)| v.as_str())
}

/// Sidewalk sides `[left, right]` from a way's `sidewalk*` tags (`None`: the tags say
/// nothing).
fn tagged_sidewalks(e: &roadgraph::Edge) -> Option<[bool; 2]> {
    let tag = |k: &str| edge_tag(e, k);
    let yes = |v: &str| match v {
        "yes" | "both" => Some(true),
        "no" | "none" | "separate" => Some(false),
        _ => None,
    };
    let mut sides = match tag("sidewalk") {
        Some("both" | "yes") => Some([true, true]),
        Some("left") => Some([true, false]),
        Some("right") => Some([false, true]),
        Some("no" | "none" | "separate") => Some([false, false]),
        _ => None,
    };
    if let Some(b) = tag("sidewalk:both").and_then(yes) {
        sides = Some([b, b]);
    }
    for (i, k) in ["sidewalk:left", "sidewalk:right"].iter().enumerate() {
        if let Some(v) = tag(k).and_then(yes) {
            let mut s = sides.unwrap_or([false, false]);
            s[i] = v;
            sides = Some(s);
        }
    }
    sides
}

/// The carriageway's half-width, whether it is drivable, and its sidewalks.
fn road_profile(e: &roadgraph::Edge) -> Profile {
    let tag = |k: &str| edge_tag(e, k);
    let hw = e.highway.as_deref().unwrap_or("road");
    let class_width = match hw.trim_end_matches("_link") {
        "motorway" | "trunk" => 11.0,
        "primary" => 10.0,
        "secondary" => 8.0,
        "tertiary" => 7.0,
        "residential" | "unclassified" | "living_street" | "road" => 6.0,
        "service" => 4.0,
        "pedestrian" => 6.0,
        "track" => 3.0,
        _ => 2.0,
    };
    let width = tag("width")
        .and_then(roadgraph::osm::features::parse_length_m)
        .or_else(|| {
            tag("lanes")
                .and_then(|l| l.trim().parse::<f64>().ok())
                .filter(|l| l.is_finite() && *l > 0.0)
                .map(|l| l * 3.25)
        })
        .unwrap_or(class_width)
        .clamp(1.0, 40.0);
    let drivable = matches!(
        hw.trim_end_matches("_link"),
        "motorway"
            | "trunk"
            | "primary"
            | "secondary"
            | "tertiary"
            | "residential"
            | "unclassified"
            | "living_street"
            | "road"
            | "service"
    );
    let class_sidewalks = drivable
        && !matches!(
            hw.trim_end_matches("_link"),
            "motorway" | "trunk" | "service"
        );
    let tagged = if drivable { tagged_sidewalks(e) } else { None };
    Profile {
        half_width_m: width / 2.0,
        drivable,
        sidewalk: tagged.unwrap_or([class_sidewalks; 2]),
        tagged: tagged.is_some(),
        one_way: e.oneway,
    }
}

/// Removes the default sidewalk on the median side of each half of a dual carriageway: a
/// side of a one-way road along at least half of which (sampled at its segments' midpoints)
/// another one-way road runs the other way (headings more than 143° apart), abreast, with
/// the two carriageway edges at most `max_gap_m` apart. Sides given by tags are kept.
///
/// Segments are bucketed in a uniform hash grid, so this is O(S · k) for S segments with k
/// segments near each.
fn drop_median_sidewalks(roads: &mut [TrueRoad], max_gap_m: f64) {
    const CELL_M: f64 = 10.0;
    let key = |p: [f64; 2]| {
        (
            (p[0] / CELL_M).floor() as i64,
            (p[1] / CELL_M).floor() as i64,
        )
    };
    let unit = |a: [f64; 2], b: [f64; 2]| {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l = dx.hypot(dy);
        (l > 1e-9).then(|| [dx / l, dy / l])
    };
    let mut buckets: std::collections::HashMap<(i64, i64), Vec<(usize, usize)>> =
        std::collections::HashMap::new();
    let mut widest = 0.0f64;
    for (r, (g, pr)) in roads.iter().enumerate() {
        if !pr.one_way || !pr.drivable {
            continue;
        }
        widest = widest.max(pr.half_width_m);
        for (i, w) in g.windows(2).enumerate() {
            let m = [(w[0][0] + w[1][0]) / 2.0, (w[0][1] + w[1][1]) / 2.0];
            buckets.entry(key(m)).or_default().push((r, i));
        }
    }
    let mut drop = vec![[false; 2]; roads.len()];
    for (r, (g, pr)) in roads.iter().enumerate() {
        if !pr.one_way || pr.tagged || !pr.drivable || pr.sidewalk == [false, false] || g.len() < 2
        {
            continue;
        }
        let reach = pr.half_width_m + widest + max_gap_m;
        let span = (reach / CELL_M).ceil() as i64 + 1;
        let mut hits = [0usize; 2];
        let mut samples = 0usize;
        for w in g.windows(2) {
            let Some(t) = unit(w[0], w[1]) else {
                continue;
            };
            samples += 1;
            let p = [(w[0][0] + w[1][0]) / 2.0, (w[0][1] + w[1][1]) / 2.0];
            let n = [-t[1], t[0]];
            let (kx, ky) = key(p);
            let mut side_hit = [false; 2];
            for bx in kx - span..=kx + span {
                for by in ky - span..=ky + span {
                    let Some(list) = buckets.get(&(bx, by)) else {
                        continue;
                    };
                    for &(r2, i2) in list {
                        if r2 == r {
                            continue;
                        }
                        let (g2, pr2) = &roads[r2];
                        let (a, b) = (g2[i2], g2[i2 + 1]);
                        let Some(t2) = unit(a, b) else {
                            continue;
                        };
                        if t[0] * t2[0] + t[1] * t2[1] > -0.8 {
                            continue;
                        }
                        // The point of the other segment nearest to p.
                        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                        let l2 = dx * dx + dy * dy;
                        let u = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0);
                        let v = [a[0] + u * dx - p[0], a[1] + u * dy - p[1]];
                        let along = (v[0] * t[0] + v[1] * t[1]).abs();
                        let lat = v[0] * n[0] + v[1] * n[1];
                        let gap = lat.abs() - pr.half_width_m - pr2.half_width_m;
                        if along <= 2.5 && gap <= max_gap_m {
                            side_hit[usize::from(lat < 0.0)] = true;
                        }
                    }
                }
            }
            for (h, s) in hits.iter_mut().zip(side_hit) {
                *h += usize::from(s);
            }
        }
        for (d, h) in drop[r].iter_mut().zip(hits) {
            *d = samples > 0 && 2 * h >= samples;
        }
    }
    for ((_, pr), d) in roads.iter_mut().zip(drop) {
        for (s, d) in pr.sidewalk.iter_mut().zip(d) {
            *s &= !d;
        }
    }
}

/// `line` moved `d_m` to its left (negative: right), each vertex along the mean of its
/// segments' normals.
fn offset_line(line: &[[f64; 2]], d_m: f64) -> Vec<[f64; 2]> {
    let normal = |a: [f64; 2], b: [f64; 2]| {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l = dx.hypot(dy);
        if l > 1e-9 {
            [-dy / l, dx / l]
        } else {
            [0.0, 0.0]
        }
    };
    (0..line.len())
        .map(|i| {
            let n0 = if i > 0 {
                normal(line[i - 1], line[i])
            } else {
                [0.0, 0.0]
            };
            let n1 = if i + 1 < line.len() {
                normal(line[i], line[i + 1])
            } else {
                [0.0, 0.0]
            };
            let (nx, ny) = (n0[0] + n1[0], n0[1] + n1[1]);
            let l = nx.hypot(ny);
            let n = if l > 1e-9 {
                [nx / l, ny / l]
            } else {
                [0.0, 0.0]
            };
            [line[i][0] + d_m * n[0], line[i][1] + d_m * n[1]]
        })
        .collect()
}

/// A coarse occupancy grid of footprints (for the fill's clearance and overlap checks).
struct Occupancy {
    origin: [f64; 2],
    cell_m: f64,
    nx: usize,
    ny: usize,
    cells: Vec<bool>,
}

impl Occupancy {
    fn new(bbox: [f64; 4], cell_m: f64) -> Occupancy {
        let nx = ((bbox[2] - bbox[0]) / cell_m).ceil().max(1.0) as usize;
        let ny = ((bbox[3] - bbox[1]) / cell_m).ceil().max(1.0) as usize;
        Occupancy {
            origin: [bbox[0], bbox[1]],
            cell_m,
            nx,
            ny,
            cells: vec![false; nx * ny],
        }
    }
    fn range(&self, b: [f64; 4]) -> (usize, usize, usize, usize) {
        let f =
            |v: f64, o: f64, n: usize| (((v - o) / self.cell_m).floor().max(0.0) as usize).min(n);
        (
            f(b[0], self.origin[0], self.nx),
            f(b[1], self.origin[1], self.ny),
            (f(b[2], self.origin[0], self.nx) + 1).min(self.nx),
            (f(b[3], self.origin[1], self.ny) + 1).min(self.ny),
        )
    }
    fn mark(&mut self, b: [f64; 4]) {
        let (x0, y0, x1, y1) = self.range(b);
        for y in y0..y1 {
            for x in x0..x1 {
                self.cells[y * self.nx + x] = true;
            }
        }
    }
    fn any(&self, b: [f64; 4]) -> bool {
        let (x0, y0, x1, y1) = self.range(b);
        (y0..y1).any(|y| (x0..x1).any(|x| self.cells[y * self.nx + x]))
    }
}

fn grow(b: [f64; 4], d: f64) -> [f64; 4] {
    [b[0] - d, b[1] - d, b[2] + d, b[3] + d]
}

fn intersects(a: [f64; 4], b: [f64; 4]) -> bool {
    a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
}

/// Seeded points inside a ring at `per_ha` per hectare (at most 5,000 per ring).
fn scatter(ring: &[[f64; 2]], per_ha: f64, rng: &mut ChaCha8Rng) -> Vec<[f64; 2]> {
    let b = ring_bbox(ring);
    let area_ha = ring_area(ring).abs() / 10_000.0;
    let n = ((area_ha * per_ha).round() as usize).min(5_000);
    let mut out = Vec::with_capacity(n);
    let mut tries = 0;
    while out.len() < n && tries < 20 * n + 20 {
        tries += 1;
        let p = [rng.random_range(b[0]..=b[2]), rng.random_range(b[1]..=b[3])];
        if point_in_ring(ring, p) {
            out.push(p);
        }
    }
    out
}

/// Signed area of a closed ring (shoelace), m².
pub fn ring_area(ring: &[[f64; 2]]) -> f64 {
    ring.windows(2)
        .map(|w| w[0][0] * w[1][1] - w[1][0] * w[0][1])
        .sum::<f64>()
        / 2.0
}

fn tree(b: &mut SceneBuilder, at: [f64; 2], rng: &mut ChaCha8Rng) {
    let trunk = rng.random_range(2.0..3.5);
    let crown = rng.random_range(1.5..3.0);
    b.tree(at, trunk, crown);
}

/// Builds the true 3-D world around `graph` from its OSM `features` (see the module docs).
/// `to_true` maps an OSM point (graph frame) to the true world (identity when OSM is exact).
/// Deterministic for equal inputs.
pub fn from_osm(
    graph: &RoadGraph,
    features: &OsmFeatures,
    params: &WorldParams,
    seed: u64,
    to_true: &dyn Fn([f64; 2]) -> [f64; 2],
) -> Result<World3d> {
    params.validate()?;
    if graph.edges.is_empty() {
        return Err(Error::NoRoads);
    }
    let trs = |pts: &[[f64; 2]], step_m: f64| -> Vec<[f64; 2]> {
        densify(pts, step_m).into_iter().map(to_true).collect()
    };
    let tr = |pts: &[[f64; 2]]| trs(pts, ROAD_STEP_M);
    let mut roads: Vec<TrueRoad> = graph
        .edges
        .iter()
        .map(|e| (tr(&e.geometry), road_profile(e)))
        .collect();
    drop_median_sidewalks(&mut roads, params.median_max_gap_m);
    let mut bbox = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for (g, _) in &roads {
        let b = ring_bbox(g);
        bbox = [
            bbox[0].min(b[0]),
            bbox[1].min(b[1]),
            bbox[2].max(b[2]),
            bbox[3].max(b[3]),
        ];
    }
    let bbox = grow(bbox, params.margin_m);
    let mut cell = params.raster_cell_m;
    while ((bbox[2] - bbox[0]) / cell).ceil() * ((bbox[3] - bbox[1]) / cell).ceil()
        > MAX_GROUND_CELLS as f64
    {
        cell *= 2.0;
    }
    let mut b = SceneBuilder::new(bbox, cell, Material::Terrain)?;
    b.ground_mut().kerb_height_m = params.kerb_height_m;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);

    // Ground: areas first, then sidewalks, then carriageways on top.
    let mut veg_rings = Vec::new();
    for a in &features.areas {
        let ring = tr(&a.outer);
        if !intersects(ring_bbox(&ring), bbox) {
            continue;
        }
        let m = match a.kind {
            AreaKind::Grass | AreaKind::Park => Material::Grass,
            AreaKind::Wood | AreaKind::Scrub => Material::Terrain,
            AreaKind::Water => Material::Water,
        };
        b.ground_mut().paint_ring(&ring, m, &[]);
        veg_rings.push((a.kind, ring));
    }
    for (g, pr) in &roads {
        let w = pr.half_width_m + params.sidewalk_width_m;
        match pr.sidewalk {
            [true, true] => b.ground_mut().paint_band(g, w, Material::Sidewalk, &[]),
            [false, false] => {}
            [left, _] => {
                // One side: a band from the centreline to the sidewalk's outer edge (the
                // carriageway painted next covers its inner part).
                let side = if left { 1.0 } else { -1.0 };
                let line = offset_line(g, side * w / 2.0);
                b.ground_mut()
                    .paint_band(&line, w / 2.0, Material::Sidewalk, &[]);
            }
        }
    }
    for (g, pr) in &roads {
        b.ground_mut()
            .paint_band(g, pr.half_width_m, Material::Road, &[]);
    }
    let paved = |g: &Ground, p: [f64; 2]| {
        matches!(
            g.material_at(p[0], p[1]),
            Material::Road | Material::Sidewalk
        )
    };

    // Buildings.
    let mut occ = Occupancy::new(bbox, 4.0);
    for bd in &features.buildings {
        let outer = trs(&bd.outer, BUILDING_STEP_M);
        let bb = ring_bbox(&outer);
        if !intersects(bb, bbox) {
            continue;
        }
        let mut brng = ChaCha8Rng::seed_from_u64(
            seed ^ (bd.osm_id as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        let (lo, hi) = params.default_height_m;
        let h = bd
            .height_m
            .or(bd.levels.map(|l| l * params.storey_m))
            .unwrap_or_else(|| brng.random_range(lo..=hi))
            .clamp(2.0, 300.0);
        b.prism(&outer, 0.0, h, Material::Building);
        for hole in &bd.holes {
            let hole = trs(hole, BUILDING_STEP_M);
            for w in hole.windows(2) {
                b.push(Primitive::Wall {
                    a: w[0],
                    b: w[1],
                    z0_m: 0.0,
                    z1_m: h,
                    material: Material::Building,
                });
            }
        }
        occ.mark(bb);
        b.stats_mut().osm_buildings += 1;
    }

    // Barriers.
    for br in &features.barriers {
        let line = tr(&br.line);
        if !intersects(ring_bbox(&line), bbox) {
            continue;
        }
        let (m, h) = match br.kind {
            BarrierKind::Wall => (Material::Wall, 2.0),
            BarrierKind::Fence => (Material::Fence, 1.4),
            BarrierKind::Hedge => (Material::Hedge, 1.2),
        };
        let h = br.height_m.unwrap_or(h).clamp(0.3, 20.0);
        for w in line.windows(2) {
            b.push(Primitive::Wall {
                a: w[0],
                b: w[1],
                z0_m: 0.0,
                z1_m: h,
                material: m,
            });
            b.stats_mut().barrier_segments += 1;
        }
    }

    // Vegetation.
    for t in &features.trees {
        let p = to_true(*t);
        if intersects([p[0], p[1], p[0], p[1]], bbox) {
            tree(&mut b, p, &mut rng);
        }
    }
    for (kind, ring) in &veg_rings {
        let (per_ha, bush) = match kind {
            AreaKind::Park => (params.park_trees_per_ha, false),
            AreaKind::Wood => (params.wood_trees_per_ha, false),
            AreaKind::Scrub => (params.scrub_bushes_per_ha, true),
            AreaKind::Grass | AreaKind::Water => continue,
        };
        for p in scatter(ring, per_ha, &mut rng) {
            if paved(b.ground(), p) || occ.any([p[0], p[1], p[0], p[1]]) {
                continue;
            }
            if bush {
                let r = rng.random_range(0.4..0.8);
                b.push(Primitive::Sphere {
                    center: [p[0], p[1], 0.5 * r],
                    radius_m: r,
                    material: Material::Bush,
                });
            } else {
                tree(&mut b, p, &mut rng);
            }
        }
    }

    // Procedural fill.
    if params.fill.enabled {
        let osm_near = Occupancy {
            cells: occ.cells.clone(),
            ..Occupancy::new(bbox, 4.0)
        };
        // The boxes are laid out in the OSM frame along each edge's own segments (as many
        // draws as the road has segments, whatever the densification) and their corners
        // mapped to the true frame, where they line the true road.
        for (e, (_, pr)) in graph.edges.iter().zip(&roads) {
            if !pr.drivable {
                continue;
            }
            let edge_off = pr.half_width_m
                + if pr.sidewalk.contains(&true) {
                    params.sidewalk_width_m
                } else {
                    0.5
                };
            for w in e.geometry.windows(2) {
                let (a, c) = (w[0], w[1]);
                let (dx, dy) = (c[0] - a[0], c[1] - a[1]);
                let len = dx.hypot(dy);
                if len < 1.0 {
                    continue;
                }
                let (ux, uy) = (dx / len, dy / len);
                for side in [-1.0f64, 1.0] {
                    let (nx, ny) = (-uy * side, ux * side);
                    let mut s = rng.random_range(0.0..12.0);
                    while s < len {
                        let along = rng.random_range(8.0..20.0);
                        let depth = rng.random_range(8.0..15.0);
                        let setback = rng.random_range(2.0..6.0);
                        let height = rng.random_range(6.0..18.0);
                        let gap = rng.random_range(12.0..25.0);
                        let off = edge_off + setback;
                        let c0 = [a[0] + ux * s + nx * off, a[1] + uy * s + ny * off];
                        let osm_ring = [
                            c0,
                            [c0[0] + ux * along, c0[1] + uy * along],
                            [
                                c0[0] + ux * along + nx * depth,
                                c0[1] + uy * along + ny * depth,
                            ],
                            [c0[0] + nx * depth, c0[1] + ny * depth],
                            c0,
                        ];
                        let ring = osm_ring.map(to_true);
                        let bb = ring_bbox(&ring);
                        let probe = ring[..4].iter().copied().chain([
                            [
                                (ring[0][0] + ring[2][0]) / 2.0,
                                (ring[0][1] + ring[2][1]) / 2.0,
                            ],
                            [
                                (ring[0][0] + ring[1][0]) / 2.0,
                                (ring[0][1] + ring[1][1]) / 2.0,
                            ],
                        ]);
                        let clear = !osm_near.any(grow(bb, params.fill.clearance_m))
                            && !occ.any(bb)
                            && probe.clone().all(|p| !paved(b.ground(), p))
                            && intersects(bb, bbox);
                        if clear {
                            b.prism(&ring, 0.0, height, Material::FillBuilding);
                            occ.mark(bb);
                            b.stats_mut().fill_buildings += 1;
                        } else if !osm_near.any(grow(bb, params.fill.clearance_m))
                            && rng.random_bool(params.fill.street_tree_probability)
                        {
                            let p = to_true([
                                a[0] + ux * s + nx * (edge_off + 1.0),
                                a[1] + uy * s + ny * (edge_off + 1.0),
                            ]);
                            if !paved(b.ground(), p) && !occ.any([p[0], p[1], p[0], p[1]]) {
                                tree(&mut b, p, &mut rng);
                            }
                        }
                        s += along + gap;
                    }
                }
            }
        }
    }
    Ok(b.build())
}

#[cfg(test)]
mod tests {
    use super::*;
    use roadgraph::{Edge, Node, NodeIx};

    fn node(i: usize, x: f64, y: f64) -> Node {
        Node {
            osm_id: i as i64,
            lat: 0.0,
            lon: 0.0,
            x_m: x,
            y_m: y,
        }
    }

    fn edge(
        u: usize,
        v: usize,
        geometry: Vec<[f64; 2]>,
        oneway: bool,
        tags: &[(&str, &str)],
    ) -> Edge {
        Edge {
            u: NodeIx(u),
            v: NodeIx(v),
            length_m: roadgraph::polyline_length(&geometry),
            geometry,
            osm_way_ids: vec![u as i64],
            name: None,
            highway: Some("primary".into()),
            oneway,
            tags: tags
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
        }
    }

    /// No fill, so the ground shows the roads alone.
    fn params() -> WorldParams {
        WorldParams {
            fill: FillParams {
                enabled: false,
                ..FillParams::default()
            },
            ..WorldParams::default()
        }
    }

    #[test]
    fn densify_keeps_the_points_and_bounds_the_step() {
        let pts = [[0.0, 0.0], [10.0, 0.0], [10.0, 1.0]];
        let d = densify(&pts, 4.0);
        assert_eq!(d.first(), Some(&pts[0]));
        assert_eq!(d.last(), Some(&pts[2]));
        assert!(d.contains(&pts[1]));
        assert_eq!(d.len(), 5, "10 m in three steps, 1 m in one: {d:?}");
        for w in d.windows(2) {
            assert!((w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) <= 4.0 + 1e-12);
        }
        assert_eq!(densify(&pts, 0.0), pts.to_vec());
        assert_eq!(densify(&pts, f64::NAN), pts.to_vec());
        assert_eq!(densify(&pts[..1], 1.0), pts[..1].to_vec());
        // A non-finite coordinate gives one step, not an endless loop.
        let bad = densify(&[[0.0, 0.0], [f64::INFINITY, 0.0]], 1.0);
        assert_eq!(bad.len(), 2);
    }

    proptest::proptest! {
        /// Densifying keeps every input point, in order, and no step is longer than asked.
        #[test]
        fn densify_bounds_every_step(
            pts in proptest::collection::vec((-500.0f64..500.0, -500.0f64..500.0), 0..12),
            step in 0.1f64..50.0,
        ) {
            let pts: Vec<[f64; 2]> = pts.into_iter().map(|(x, y)| [x, y]).collect();
            let d = densify(&pts, step);
            let mut it = d.iter();
            for p in &pts {
                proptest::prop_assert!(it.any(|q| q == p), "{p:?} kept in order");
            }
            for w in d.windows(2) {
                let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
                proptest::prop_assert!(len <= step * (1.0 + 1e-9) + 1e-9, "step {len} > {step}");
            }
        }
    }

    /// A straight 200 m OSM road whose true line bends (an offset field of 5 m amplitude and
    /// 150 m wavelength across it): the carriageway is painted on the bent line, where the
    /// simulator measures the robot, not on the chord between the mapped end points.
    #[test]
    fn a_straight_osm_road_is_painted_along_its_bent_true_line() {
        let g = RoadGraph::new(
            vec![node(0, 0.0, 0.0), node(1, 200.0, 0.0)],
            vec![edge(
                0,
                1,
                vec![[0.0, 0.0], [200.0, 0.0]],
                false,
                &[("lanes", "2")],
            )],
        )
        .unwrap();
        let k = std::f64::consts::TAU / 150.0;
        let bend = move |p: [f64; 2]| [p[0], p[1] + 5.0 * (k * p[0]).sin()];
        let w = from_osm(&g, &OsmFeatures::default(), &params(), 1, &bend).unwrap();
        let mut chord_misses = 0;
        for i in 0..=200 {
            let x = i as f64;
            let truth = bend([x, 0.0]);
            assert_eq!(
                w.ground.material_at(truth[0], truth[1]),
                Material::Road,
                "the true centreline at x = {x} m"
            );
            // The chord between the mapped end points strays from the true line by metres.
            let (a, b) = (bend([0.0, 0.0]), bend([200.0, 0.0]));
            let chord_y = a[1] + (b[1] - a[1]) * x / 200.0;
            if w.ground.material_at(x, chord_y) != Material::Road {
                chord_misses += 1;
            }
        }
        assert!(
            chord_misses > 50,
            "the set-up bends the road: {chord_misses}"
        );
    }

    /// Two opposing one-way carriageways 14 m apart (3 lanes each, 9.75 m): the median
    /// between them stays unpaved, the outer sides get their sidewalks; a two-way road and
    /// a tagged way keep theirs.
    #[test]
    fn a_dual_carriageway_has_no_sidewalk_on_its_median() {
        let nodes = vec![
            node(0, 0.0, 0.0),
            node(1, 200.0, 0.0),
            node(2, 200.0, 14.0),
            node(3, 0.0, 14.0),
        ];
        let dual = |tags: &[(&str, &str)]| {
            RoadGraph::new(
                nodes.clone(),
                vec![
                    // Eastbound (the median on its left, +y) and westbound (median on its
                    // left, −y).
                    edge(
                        0,
                        1,
                        vec![[0.0, 0.0], [200.0, 0.0]],
                        true,
                        &[("lanes", "3")],
                    ),
                    edge(2, 3, vec![[200.0, 14.0], [0.0, 14.0]], true, tags),
                ],
            )
            .unwrap()
        };
        let w = from_osm(
            &dual(&[("lanes", "3")]),
            &OsmFeatures::default(),
            &params(),
            1,
            &|p| p,
        )
        .unwrap();
        let at = |w: &World3d, y: f64| w.ground.material_at(100.0, y);
        assert_eq!(at(&w, 7.0), Material::Terrain, "the median");
        assert_eq!(
            at(&w, 5.5),
            Material::Terrain,
            "no sidewalk beside the eastbound lanes"
        );
        assert_eq!(at(&w, 0.0), Material::Road);
        assert_eq!(at(&w, 14.0), Material::Road);
        assert_eq!(
            at(&w, -5.8),
            Material::Sidewalk,
            "the eastbound outer sidewalk"
        );
        assert_eq!(
            at(&w, 19.8),
            Material::Sidewalk,
            "the westbound outer sidewalk"
        );

        // `sidewalk=both` on the westbound way keeps its median sidewalk.
        let w = from_osm(
            &dual(&[("lanes", "3"), ("sidewalk", "both")]),
            &OsmFeatures::default(),
            &params(),
            1,
            &|p| p,
        )
        .unwrap();
        assert_eq!(
            at(&w, 8.2),
            Material::Sidewalk,
            "the tagged median sidewalk"
        );
        assert_eq!(
            at(&w, 5.5),
            Material::Terrain,
            "the untagged side still has none"
        );

        // Two-way roads side by side keep both sidewalks (no dual carriageway).
        let mut g = dual(&[("lanes", "3")]);
        for e in &mut g.edges {
            e.oneway = false;
        }
        let w = from_osm(&g, &OsmFeatures::default(), &params(), 1, &|p| p).unwrap();
        assert_eq!(at(&w, 5.5), Material::Sidewalk);
    }

    #[test]
    fn sidewalk_tags_pick_the_sides() {
        let g = |tags: &[(&str, &str)]| {
            RoadGraph::new(
                vec![node(0, 0.0, 0.0), node(1, 100.0, 0.0)],
                vec![edge(0, 1, vec![[0.0, 0.0], [100.0, 0.0]], false, tags)],
            )
            .unwrap()
        };
        let sides = |tags: &[(&str, &str)]| {
            let w = from_osm(&g(tags), &OsmFeatures::default(), &params(), 1, &|p| p).unwrap();
            // A primary road: 10 m, so the sidewalks lie between 5 and 7 m from the centre.
            [
                w.ground.material_at(50.0, 6.0) == Material::Sidewalk,
                w.ground.material_at(50.0, -6.0) == Material::Sidewalk,
            ]
        };
        assert_eq!(sides(&[]), [true, true]);
        assert_eq!(sides(&[("sidewalk", "left")]), [true, false]);
        assert_eq!(sides(&[("sidewalk", "right")]), [false, true]);
        assert_eq!(sides(&[("sidewalk", "separate")]), [false, false]);
        assert_eq!(sides(&[("sidewalk", "no")]), [false, false]);
        assert_eq!(
            sides(&[("sidewalk:left", "yes"), ("sidewalk:right", "no")]),
            [true, false]
        );
        assert_eq!(sides(&[("sidewalk:both", "separate")]), [false, false]);
    }
}
