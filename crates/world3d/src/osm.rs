//! Building a [`World3d`] from a road graph and the OSM features around it.
//!
//! * **Roads**: each edge paints a carriageway band whose width comes from its `width` tag,
//!   else `lanes` × 3.25 m, else its `highway` class; drivable streets (not motorways, trunks
//!   or service roads, and not where `sidewalk=no|none`) get a sidewalk of
//!   [`WorldParams::sidewalk_width_m`] on both sides, raised by the kerb height. Footways and
//!   paths are flat (robots drive them).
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
//! simulator (OSM is offset from it by the simulator's offset field).

use crate::{
    point_in_ring, ring_bbox, Error, Ground, Material, Primitive, Result, SceneBuilder, World3d,
    MAX_GROUND_CELLS,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadgraph::osm::features::{AreaKind, BarrierKind, OsmFeatures};
use roadgraph::RoadGraph;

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

/// A road edge in the true frame with its profile `(half-width m, drivable, sidewalk)`.
type TrueRoad = (Vec<[f64; 2]>, (f64, bool, bool));

/// Half-width of a carriageway, metres, and whether it has sidewalks.
fn road_profile(e: &roadgraph::Edge) -> (f64, bool, bool) {
    let tag = |k: &str| {
        e.tags
            .iter()
            .find(|(kk, _)| kk == k)
            .map(|(_, v)| v.as_str())
    };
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
    let no_sidewalk = matches!(tag("sidewalk"), Some("no" | "none"))
        || matches!(
            hw.trim_end_matches("_link"),
            "motorway" | "trunk" | "service"
        );
    (width / 2.0, drivable, drivable && !no_sidewalk)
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
    let tr = |pts: &[[f64; 2]]| -> Vec<[f64; 2]> { pts.iter().map(|p| to_true(*p)).collect() };
    let roads: Vec<TrueRoad> = graph
        .edges
        .iter()
        .map(|e| (tr(&e.geometry), road_profile(e)))
        .collect();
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
    for (g, (hw, _, sidewalk)) in &roads {
        if *sidewalk {
            let w = hw + params.sidewalk_width_m;
            b.ground_mut().paint_band(g, w, Material::Sidewalk, &[]);
        }
    }
    for (g, (hw, _, _)) in &roads {
        b.ground_mut().paint_band(g, *hw, Material::Road, &[]);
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
        let outer = tr(&bd.outer);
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
            let hole = tr(hole);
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
        for (g, (hw, drivable, sidewalk)) in &roads {
            if !drivable {
                continue;
            }
            let edge_off = hw
                + if *sidewalk {
                    params.sidewalk_width_m
                } else {
                    0.5
                };
            for w in g.windows(2) {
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
                        let ring = [
                            c0,
                            [c0[0] + ux * along, c0[1] + uy * along],
                            [
                                c0[0] + ux * along + nx * depth,
                                c0[1] + uy * along + ny * depth,
                            ],
                            [c0[0] + nx * depth, c0[1] + ny * depth],
                            c0,
                        ];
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
                            let p = [
                                a[0] + ux * s + nx * (edge_off + 1.0),
                                a[1] + uy * s + ny * (edge_off + 1.0),
                            ];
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
