//! The acceleration structure: a uniform 2-D grid over the world's footprint, each cell
//! listing the primitives that overlap it, traversed along a ray by a 2-D DDA
//! (Amanatides & Woo 1987) with early exit at the first cell whose far boundary lies beyond
//! the nearest hit.
//!
//! Why a 2-D grid and not a BVH (e.g. the `bvh` crate): a street world is 2.5-D (façades,
//! trunks and crowns standing on a ground raster), so a ray's cost is the number of cells it
//! crosses before it hits something — a few to a few tens — independent of the world's size,
//! and building the grid is one pass over the primitives. The ground is not in the grid: it is
//! intersected analytically (a plane with raised sidewalk cells), only over the part of the
//! ray below the kerb height; where that part lies in 2 m blocks of one ground material at
//! height 0, one plane intersection replaces the walk over the raster cells (same hit). The
//! walk reads a copy of the raster in 8 × 8 tiles (one cache line each). Build O(P·c) for P
//! primitives covering c cells each, plus O(raster cells) for the block map; query O(cells
//! crossed + primitives in them).
//!
//! **Columns** ([`Grid::cast_column`]). The beams of one azimuth step of a spinning LiDAR
//! share their origin and their horizontal direction `u` (the HDL-64E pattern has no
//! per-beam azimuth offsets), so they lie in one vertical half-plane and cross the same grid
//! cells. A column walks the grid once; each primitive it meets is reduced to the run of
//! beams that can hit it (a wall crossed at horizontal distance `s` between heights `z₀` and
//! `z₁` can only be hit by beams of slope `tan θ ∈ [(z₀ − o_z)/s, (z₁ − o_z)/s]`, widened for
//! rounding; likewise a post, a crown or a roof over the stretch of `s` where the column
//! can meet its footprint), found by two binary searches over the beams sorted by slope, and
//! only those beams get the exact 3-D intersection of [`Grid::cast`]. The column's 2-D walk
//! only gathers candidates; every hit is the exact per-ray intersection, so a column gives
//! the hits of [`Grid::cast`] (tests: every HDL-64E ray from poses in a synthetic city, in
//! the Bautzen world and over analytic scenes, and a property test over random columns).

use world3d::{Material, Primitive, World3d};

/// A primitive in `f32`, flattened for the inner loop.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Prim {
    Wall {
        a: [f32; 2],
        b: [f32; 2],
        z0: f32,
        z1: f32,
    },
    Roof {
        start: u32,
        len: u32,
        z: f32,
        /// Footprint box `[min x, min y]`, `[max x, max y]` (for the column gathering).
        lo: [f32; 2],
        hi: [f32; 2],
    },
    Cyl {
        c: [f32; 2],
        r: f32,
        z0: f32,
        z1: f32,
    },
    Sph {
        c: [f32; 3],
        r: f32,
    },
}

/// A ray hit: distance along the unit direction, surface normal, material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance from the origin, metres.
    pub t_m: f32,
    /// Unit surface normal (world frame).
    pub normal: [f32; 3],
    /// Surface material.
    pub material: Material,
}

/// The uniform grid over a world (see the module docs).
#[derive(Debug, Clone)]
pub struct Grid {
    prims: Vec<Prim>,
    mats: Vec<Material>,
    ring_pts: Vec<[f32; 2]>,
    origin: [f32; 2],
    cell: f32,
    nx: usize,
    ny: usize,
    starts: Vec<u32>,
    items: Vec<u32>,
    top: f32,
    // Ground raster (copied in f32 terms).
    g_origin: [f32; 2],
    g_cell: f32,
    /// `1 / g_cell`.
    g_inv_cell: f32,
    g_nx: usize,
    g_ny: usize,
    /// The raster's cells in tiles of [`TILE`] × [`TILE`] (row-major inside a tile, tiles
    /// row-major), so that the few cells a ray walks mostly share one cache line.
    g_cells: Vec<u8>,
    /// Tiles per raster row.
    g_tnx: usize,
    g_kerb: f32,
    g_outside: Material,
    /// Blocks of `GROUND_BLOCK` × `GROUND_BLOCK` raster cells: the material of a block whose
    /// cells all share one material at height 0, else [`MIXED`].
    g_blocks: Vec<u8>,
    /// Per block, how many blocks from it rightwards (itself included, saturating at 255)
    /// are uniform of its material; 0 for a [`MIXED`] block.
    g_block_run: Vec<u8>,
    g_bnx: usize,
    g_bny: usize,
}

/// Most rays [`Grid::cast_column`] resolves together.
pub const COLUMN_MAX_RAYS: usize = 64;

/// Per-thread scratch of [`Grid::cast_column`]: which primitives the current column has
/// met, and the per-ray constants of the last column.
#[derive(Debug, Clone, Default)]
pub struct ColumnScratch {
    seen: Seen,
    consts: Option<Box<ColumnConsts>>,
}

/// A stamp per primitive: the primitives the current column has met, with nothing to clear
/// between columns.
#[derive(Debug, Clone, Default)]
struct Seen {
    marks: Vec<u32>,
    stamp: u32,
}

impl Seen {
    /// Starts a column over `prims` primitives.
    fn begin(&mut self, prims: usize) {
        if self.marks.len() != prims || self.stamp == u32::MAX {
            self.marks.clear();
            self.marks.resize(prims, 0);
            self.stamp = 0;
        }
        self.stamp += 1;
    }

    /// Whether the column meets primitive `id` for the first time (and marks it).
    #[inline]
    fn first_visit(&mut self, id: u32) -> bool {
        let s = &mut self.marks[id as usize];
        let first = *s != self.stamp;
        *s = self.stamp;
        first
    }
}

/// The per-ray constants of a column, slot `i` for ray `order[i]`. They depend on the
/// origin's height, the rays' vertical components, `t_min` and `t_max` only (the horizontal
/// length of a unit direction follows from its vertical component up to rounding), so the
/// columns of one scan share them.
#[derive(Debug, Clone)]
struct ColumnConsts {
    key: [f32; 3],
    z: [f32; COLUMN_MAX_RAYS],
    n: usize,
    /// `d_z / |d_xy|`, non-decreasing within 10⁻⁶.
    slope: [f32; COLUMN_MAX_RAYS],
    /// `|d_xy|`.
    h_len: [f32; COLUMN_MAX_RAYS],
    /// The end of the object search ([`Grid::ray_ends`]).
    t_end: [f32; COLUMN_MAX_RAYS],
    /// `t_end · |d_xy|`.
    s_end: [f32; COLUMN_MAX_RAYS],
    /// The floor crossing, NaN for rays that do not point down.
    t_floor: [f32; COLUMN_MAX_RAYS],
    /// The kerb-height crossing ([`Grid::kerb_crossing`]) of rays that point down.
    t_kerb: [f32; COLUMN_MAX_RAYS],
    /// The slot of the largest `|d_xy|`.
    widest: usize,
    /// Largest `s_end`, plus 1 mm.
    s_far: f32,
}

impl ColumnConsts {
    /// The constants of a column's rays, from `cache` when they equal the last column's
    /// (else recomputed into it), or `None` when the column does not fit
    /// [`Grid::cast_column`] (a ray with no horizontal extent, slopes out of `order`).
    fn get<'a>(
        cache: &'a mut Option<Box<ColumnConsts>>,
        grid: &Grid,
        o: [f32; 3],
        dirs: &[[f32; 3]],
        order: &[u8],
        t_min: f32,
        t_max: f32,
    ) -> Option<&'a ColumnConsts> {
        let n = order.len();
        let key = [o[2], t_min, t_max];
        let fresh = cache.as_ref().is_some_and(|k| {
            k.key == key
                && k.n == n
                && order
                    .iter()
                    .enumerate()
                    .all(|(i, &j)| dirs.get(j as usize).is_some_and(|d| d[2] == k.z[i]))
        });
        if !fresh {
            let mut k = Box::new(ColumnConsts {
                key,
                z: [0.0; COLUMN_MAX_RAYS],
                n,
                slope: [0.0; COLUMN_MAX_RAYS],
                h_len: [0.0; COLUMN_MAX_RAYS],
                t_end: [0.0; COLUMN_MAX_RAYS],
                s_end: [0.0; COLUMN_MAX_RAYS],
                t_floor: [f32::NAN; COLUMN_MAX_RAYS],
                t_kerb: [0.0; COLUMN_MAX_RAYS],
                widest: 0,
                s_far: 0.0,
            });
            *cache = None;
            for (i, &j) in order.iter().enumerate() {
                let d = *dirs.get(j as usize)?;
                let h = (d[0] * d[0] + d[1] * d[1]).sqrt();
                if h.is_nan() || h <= 1e-3 {
                    return None;
                }
                let (t_end, t_floor) = grid.ray_ends(o, d, t_max);
                k.z[i] = d[2];
                k.h_len[i] = h;
                k.slope[i] = d[2] / h;
                k.t_end[i] = t_end;
                k.s_end[i] = t_end * h;
                if let Some(tf) = t_floor {
                    k.t_floor[i] = tf;
                    k.t_kerb[i] = grid.kerb_crossing(o, d, t_min);
                }
                if h > k.h_len[k.widest] {
                    k.widest = i;
                }
                if k.slope[i].is_nan() || (i > 0 && k.slope[i] < k.slope[i - 1] - 1e-6) {
                    return None;
                }
                k.s_far = k.s_far.max(k.s_end[i]);
            }
            k.s_far += 1e-3;
            *cache = Some(k);
        }
        cache.as_deref()
    }
}

/// Side of a raster tile of [`Grid`]'s cell copy, cells (8 × 8 one-byte cells: one
/// 64-byte cache line).
const TILE: usize = 8;

/// The cells of a ground raster in tiles of [`TILE`] × [`TILE`] (see [`Grid`]'s `g_cells`).
fn tiled(g: &world3d::Ground) -> Vec<u8> {
    let (tnx, tny) = (g.nx.div_ceil(TILE), g.ny.div_ceil(TILE));
    let mut t = vec![0u8; tnx * tny * TILE * TILE];
    for (iy, row) in g.cells.chunks_exact(g.nx.max(1)).take(g.ny).enumerate() {
        for (tx, part) in row.chunks(TILE).enumerate() {
            let i = ((iy / TILE) * tnx + tx) * TILE * TILE + (iy % TILE) * TILE;
            t[i..i + part.len()].copy_from_slice(part);
        }
    }
    t
}

/// Side of a ground block, raster cells (8 × 0.25 m = 2 m with the default raster).
const GROUND_BLOCK: usize = 8;
/// Most rows of ground blocks the uniform-ground shortcut reads for one ray (one lookup per
/// row: 32 m with the default raster; the below-kerb stretch of a ray 1° under the horizon
/// from the KITTI sensor height is 7 m long).
const GROUND_MAX_BLOCK_ROWS: usize = 16;
/// A ground block with more than one material or a raised cell.
pub(crate) const MIXED: u8 = u8::MAX;
/// Rays whose floor point lies within this distance of a raster cell edge take the cell walk
/// (see [`Grid::ground_uniform`]), metres.
const EDGE_MARGIN_M: f32 = 0.01;

/// The uniform-block map of a ground raster (see [`Grid`]'s `g_blocks`): O(raster cells).
fn ground_blocks(g: &world3d::Ground) -> (Vec<u8>, usize, usize) {
    let (bnx, bny) = (g.nx / GROUND_BLOCK, g.ny / GROUND_BLOCK);
    let mut blocks = vec![MIXED; bnx * bny];
    for by in 0..bny {
        for bx in 0..bnx {
            let mut m: Option<Material> = None;
            let mut uniform = true;
            'cells: for iy in by * GROUND_BLOCK..(by + 1) * GROUND_BLOCK {
                for ix in bx * GROUND_BLOCK..(bx + 1) * GROUND_BLOCK {
                    // As Grid::ground_at reads a cell.
                    let c = Material::from_index(g.cells[iy * g.nx + ix]).unwrap_or(g.outside);
                    if c == Material::Sidewalk || m.is_some_and(|m| m != c) {
                        uniform = false;
                        break 'cells;
                    }
                    m = Some(c);
                }
            }
            if let (true, Some(m)) = (uniform, m) {
                blocks[by * bnx + bx] = m as u8;
            }
        }
    }
    (blocks, bnx, bny)
}

/// The run lengths of a block map (see [`Grid`]'s `g_block_run`): O(blocks).
pub(crate) fn block_runs(blocks: &[u8], bnx: usize) -> Vec<u8> {
    let mut run = vec![0u8; blocks.len()];
    for (b, r) in blocks.chunks(bnx.max(1)).zip(run.chunks_mut(bnx.max(1))) {
        for bx in (0..b.len()).rev() {
            r[bx] = match b[bx] {
                MIXED => 0,
                m if bx + 1 < b.len() && b[bx + 1] == m => r[bx + 1].saturating_add(1),
                _ => 1,
            };
        }
    }
    run
}

/// `v.floor()` without the libm call that baseline x86-64 makes of it (SSE2 has no
/// rounding instruction): the same value for every `f32` (±0 aside, which index alike).
#[inline]
pub(crate) fn floor_f32(v: f32) -> f32 {
    // From 2²³ on every f32 is an integer; NaN and ±∞ fail the test and pass through.
    if v.abs() < 8_388_608.0 {
        let t = v as i32 as f32;
        if t > v {
            t - 1.0
        } else {
            t
        }
    } else {
        v
    }
}

fn seg_hits_box(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> bool {
    // Liang–Barsky clip of the segment against the box.
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let d = [b[0] - a[0], b[1] - a[1]];
    for k in 0..2 {
        if d[k].abs() < 1e-12 {
            if a[k] < lo[k] || a[k] > hi[k] {
                return false;
            }
        } else {
            let (mut u, mut v) = ((lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]);
            if u > v {
                std::mem::swap(&mut u, &mut v);
            }
            t0 = t0.max(u);
            t1 = t1.min(v);
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

impl Grid {
    /// Builds the grid over `world` with square cells of `cell_m` metres.
    pub fn new(world: &World3d, cell_m: f64) -> Grid {
        let cell_m = if cell_m.is_finite() && cell_m > 0.0 {
            cell_m
        } else {
            2.0
        };
        let bb = world.bbox();
        let nx = ((bb[2] - bb[0]) / cell_m).ceil().max(1.0) as usize;
        let ny = ((bb[3] - bb[1]) / cell_m).ceil().max(1.0) as usize;
        let mut prims = Vec::with_capacity(world.primitives.len());
        let mut mats = Vec::with_capacity(world.primitives.len());
        let mut ring_pts = Vec::new();
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        let cell_range = |lo: f64, hi: f64, o: f64, n: usize| {
            let a = ((lo - o) / cell_m).floor().max(0.0) as usize;
            let b = (((hi - o) / cell_m).floor().max(0.0) as usize).min(n.saturating_sub(1));
            (a.min(n), b)
        };
        for p in &world.primitives {
            let id = prims.len() as u32;
            let fp = match p {
                Primitive::Wall {
                    a, b, z0_m, z1_m, ..
                } => Prim::Wall {
                    a: [a[0] as f32, a[1] as f32],
                    b: [b[0] as f32, b[1] as f32],
                    z0: *z0_m as f32,
                    z1: *z1_m as f32,
                },
                Primitive::Roof { ring, z_m, .. } => {
                    let start = ring_pts.len() as u32;
                    ring_pts.extend(ring.iter().map(|q| [q[0] as f32, q[1] as f32]));
                    let bx = p.bbox_xy();
                    Prim::Roof {
                        start,
                        len: ring.len() as u32,
                        z: *z_m as f32,
                        lo: [bx[0] as f32, bx[1] as f32],
                        hi: [bx[2] as f32, bx[3] as f32],
                    }
                }
                Primitive::Cylinder {
                    center,
                    radius_m,
                    z0_m,
                    z1_m,
                    ..
                } => Prim::Cyl {
                    c: [center[0] as f32, center[1] as f32],
                    r: *radius_m as f32,
                    z0: *z0_m as f32,
                    z1: *z1_m as f32,
                },
                Primitive::Sphere {
                    center, radius_m, ..
                } => Prim::Sph {
                    c: [center[0] as f32, center[1] as f32, center[2] as f32],
                    r: *radius_m as f32,
                },
            };
            prims.push(fp);
            mats.push(p.material());
            let b = p.bbox_xy();
            let (x0, x1) = cell_range(b[0], b[2], bb[0], nx);
            let (y0, y1) = cell_range(b[1], b[3], bb[1], ny);
            for iy in y0..=y1.min(ny - 1) {
                for ix in x0..=x1.min(nx - 1) {
                    if let Primitive::Wall { a, b, .. } = p {
                        let lo = [bb[0] + ix as f64 * cell_m, bb[1] + iy as f64 * cell_m];
                        let hi = [lo[0] + cell_m, lo[1] + cell_m];
                        if !seg_hits_box(*a, *b, lo, hi) {
                            continue;
                        }
                    }
                    lists[iy * nx + ix].push(id);
                }
            }
        }
        let mut starts = Vec::with_capacity(nx * ny + 1);
        let mut items = Vec::new();
        starts.push(0);
        for l in &lists {
            items.extend_from_slice(l);
            starts.push(items.len() as u32);
        }
        let g = &world.ground;
        let (g_blocks, g_bnx, g_bny) = ground_blocks(g);
        let g_block_run = block_runs(&g_blocks, g_bnx);
        Grid {
            prims,
            mats,
            ring_pts,
            origin: [bb[0] as f32, bb[1] as f32],
            cell: cell_m as f32,
            nx,
            ny,
            starts,
            items,
            top: world.top_m() as f32,
            g_origin: [g.origin[0] as f32, g.origin[1] as f32],
            g_cell: g.cell_m as f32,
            g_inv_cell: (1.0 / g.cell_m) as f32,
            g_nx: g.nx,
            g_ny: g.ny,
            g_cells: tiled(g),
            g_tnx: g.nx.div_ceil(TILE),
            g_kerb: g.kerb_height_m as f32,
            g_outside: g.outside,
            g_blocks,
            g_block_run,
            g_bnx,
            g_bny,
        }
    }

    /// Number of (cell, primitive) entries: the grid's memory in `u32`s.
    pub fn entries(&self) -> usize {
        self.items.len()
    }

    /// The nearest hit of the ray `o + t·d` (`d` a unit vector) with `t_min < t < t_max`.
    pub fn cast(&self, o: [f32; 3], d: [f32; 3], t_min: f32, t_max: f32) -> Option<Hit> {
        self.cast_with(o, d, t_min, t_max, true)
    }

    /// [`Grid::cast`] with the ground always walked cell by cell (no uniform-block
    /// shortcut): the reference of the shortcut's tests.
    #[cfg(test)]
    pub(crate) fn cast_walking(
        &self,
        o: [f32; 3],
        d: [f32; 3],
        t_min: f32,
        t_max: f32,
    ) -> Option<Hit> {
        self.cast_with(o, d, t_min, t_max, false)
    }

    fn cast_with(
        &self,
        o: [f32; 3],
        d: [f32; 3],
        t_min: f32,
        t_max: f32,
        blocks: bool,
    ) -> Option<Hit> {
        let (t_end, t_floor) = self.ray_ends(o, d, t_max);
        let mut best: Option<Hit> = None;
        self.march_objects(o, d, t_min, t_end, &mut best);
        self.finish_ground(o, d, t_min, t_max, t_floor, blocks, &mut best);
        best
    }

    /// Where a ray's object search ends (the top of the world, the floor or `t_max`) and its
    /// floor crossing, if it points down.
    #[inline]
    fn ray_ends(&self, o: [f32; 3], d: [f32; 3], t_max: f32) -> (f32, Option<f32>) {
        let mut t_end = t_max;
        if d[2] > 1e-6 {
            t_end = t_end.min(((self.top - o[2]) / d[2]).max(0.0));
        }
        let t_floor = if d[2] < -1e-6 {
            Some(-o[2] / d[2])
        } else {
            None
        };
        if let Some(tf) = t_floor {
            t_end = t_end.min(tf.max(0.0));
        }
        (t_end, t_floor)
    }

    /// Where a downward ray starts its ground search: its kerb-height crossing (clamped to
    /// `t_min` and 0).
    #[inline]
    fn kerb_crossing(&self, o: [f32; 3], d: [f32; 3], t_min: f32) -> f32 {
        ((o[2] - self.g_kerb) / -d[2]).max(t_min).max(0.0)
    }

    /// The ground part of a cast, after the objects gave `best`.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn finish_ground(
        &self,
        o: [f32; 3],
        d: [f32; 3],
        t_min: f32,
        t_max: f32,
        t_floor: Option<f32>,
        blocks: bool,
        best: &mut Option<Hit>,
    ) {
        if let Some(tf) = t_floor {
            let t_stop = best.map_or(t_max, |h| h.t_m).min(tf);
            let t_start = self.kerb_crossing(o, d, t_min);
            self.march_ground(o, d, t_min, t_start, t_stop, tf, t_max, blocks, best);
        }
    }

    /// The nearest hits of a *column* of rays from one origin whose horizontal directions
    /// agree (the beams of one azimuth step of a spinning LiDAR): `hits[k]` is
    /// [`Grid::cast`]`(o, dirs[k], t_min, t_max)`, up to the rounding of which grid cells a
    /// ray grazing a cell corner visits.
    ///
    /// `order` lists the indices of `dirs` by ascending elevation (a permutation; a column
    /// whose slopes do not follow it, whose horizontal directions disagree by more than
    /// 10⁻⁶ rad, or with more than [`COLUMN_MAX_RAYS`] rays, is cast ray by ray).
    ///
    /// The 2-D grid is walked once along the column's horizontal direction `u`. Each
    /// primitive met is bounded in the column's vertical half-plane: the horizontal
    /// distances `s ∈ [s_a, s_b]` at which the 2-D ray can meet its footprint (the crossing
    /// of a wall, the extent of a circle along `u`, the ray's stretch through a roof's box),
    /// widened by 1 mm + 10⁻⁴·s, and its heights `[z_lo, z_hi]`. A ray of slope
    /// `m = d_z / |d_xy|` (height `o_z + m·s` at distance `s`) can meet it only if
    /// `m ∈ [min (z_lo − o_z)/s, max (z_hi − o_z)/s]` over `s ∈ [s_a, s_b]`; with the rays
    /// sorted by slope that is one contiguous run of rays (two binary searches), and only
    /// the rays of the run that are still searching get the exact 3-D test of
    /// [`Grid::cast`]. A ray stops searching after the cell whose far edge lies 1 mm beyond
    /// its nearest hit or its end, as in [`Grid::cast`]; the ground is then resolved ray by
    /// ray as there.
    #[allow(clippy::too_many_arguments)]
    pub fn cast_column(
        &self,
        o: [f32; 3],
        dirs: &[[f32; 3]],
        order: &[u8],
        t_min: f32,
        t_max: f32,
        scratch: &mut ColumnScratch,
        hits: &mut [Option<Hit>],
    ) {
        let n = dirs.len();
        let per_ray = |hits: &mut [Option<Hit>]| {
            for (h, &d) in hits.iter_mut().zip(dirs) {
                *h = self.cast(o, d, t_min, t_max);
            }
        };
        if n == 0 || n > COLUMN_MAX_RAYS || order.len() != n || hits.len() != n {
            per_ray(hits);
            return;
        }
        // Per ray, in slope order (slot i holds ray order[i]): constants shared by the
        // columns of a scan, computed at its first column.
        scratch.seen.begin(self.prims.len());
        let ColumnScratch { seen, consts } = scratch;
        let Some(k) = ColumnConsts::get(consts, self, o, dirs, order, t_min, t_max) else {
            per_ray(hits);
            return;
        };
        let (slope, h_len, t_end, s_end) = (&k.slope, &k.h_len, &k.t_end, &k.s_end);
        let dw = dirs[order[k.widest] as usize];
        let hw = (dw[0] * dw[0] + dw[1] * dw[1]).sqrt();
        let u = [dw[0] / hw, dw[1] / hw];
        for i in 0..n {
            let d = dirs[order[i] as usize];
            if (u[0] * d[1] - u[1] * d[0]).abs() > 1e-6 * h_len[i] {
                per_ray(hits);
                return;
            }
        }
        let mut best: [Option<Hit>; COLUMN_MAX_RAYS] = [None; COLUMN_MAX_RAYS];
        let mut active: u64 = if n == 64 { u64::MAX } else { (1u64 << n) - 1 };
        // Per slot, the horizontal distance where its search may stop (its nearest hit or
        // its end; +∞ once stopped), and the least of them.
        let mut s_stop = *s_end;
        let mut next_stop = s_stop[..n].iter().copied().fold(f32::INFINITY, f32::min);
        self.walk_2d(o, u, k.s_far, |c, s_exit| {
            let (a, e) = (self.starts[c] as usize, self.starts[c + 1] as usize);
            for &id in &self.items[a..e] {
                if !seen.first_visit(id) {
                    continue;
                }
                let Some((m_lo, m_hi)) = self.column_slopes(id as usize, o, u) else {
                    continue;
                };
                let i0 = slope[..n].partition_point(|&m| m < m_lo);
                let i1 = slope[..n].partition_point(|&m| m <= m_hi);
                if i0 >= i1 {
                    continue;
                }
                let run =
                    (if i1 == 64 { u64::MAX } else { (1u64 << i1) - 1 }) & !((1u64 << i0) - 1);
                let mut m = run & active;
                while m != 0 {
                    let i = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let d = dirs[order[i] as usize];
                    let limit = best[i].map_or(t_end[i], |h| h.t_m);
                    if let Some((t, nrm)) = self.hit_prim(id as usize, o, d, t_min, limit) {
                        best[i] = Some(Hit {
                            t_m: t,
                            normal: nrm,
                            material: self.mats[id as usize],
                        });
                        s_stop[i] = s_stop[i].min(t * h_len[i]);
                        next_stop = next_stop.min(s_stop[i]);
                    }
                }
            }
            // A slot stops after the cell whose far edge lies 1 mm beyond its stop.
            let thr = s_exit - 1e-3;
            if next_stop <= thr {
                next_stop = f32::INFINITY;
                for (i, s) in s_stop[..n].iter_mut().enumerate() {
                    if *s <= thr {
                        active &= !(1u64 << i);
                        *s = f32::INFINITY;
                    }
                    next_stop = next_stop.min(*s);
                }
            }
            active != 0
        });
        for i in 0..n {
            let j = order[i] as usize;
            let mut b = best[i];
            if !k.t_floor[i].is_nan() {
                // As Grid::finish_ground.
                let t_stop = b.map_or(t_max, |h| h.t_m).min(k.t_floor[i]);
                self.march_ground(
                    o,
                    dirs[j],
                    t_min,
                    k.t_kerb[i],
                    t_stop,
                    k.t_floor[i],
                    t_max,
                    true,
                    &mut b,
                );
            }
            hits[j] = b;
        }
    }

    /// The 2-D DDA over the grid cells along `o + s·u` (`u` the horizontal part of a
    /// direction; `s` is then the ray parameter) for `0 ≤ s ≤ s_far`, clipped to the grid:
    /// `visit(cell index, s at the cell's far edge)` in order until it returns `false`.
    fn walk_2d(
        &self,
        o: [f32; 3],
        u: [f32; 2],
        s_far: f32,
        mut visit: impl FnMut(usize, f32) -> bool,
    ) {
        let lo = self.origin;
        let hi = [
            lo[0] + self.nx as f32 * self.cell,
            lo[1] + self.ny as f32 * self.cell,
        ];
        let inv = [1.0 / u[0], 1.0 / u[1]];
        let (mut s0, mut s1) = (0.0f32, s_far);
        for k in 0..2 {
            if u[k].abs() < 1e-9 {
                if o[k] < lo[k] || o[k] > hi[k] {
                    return;
                }
            } else {
                let (mut a, mut b) = ((lo[k] - o[k]) * inv[k], (hi[k] - o[k]) * inv[k]);
                if a > b {
                    std::mem::swap(&mut a, &mut b);
                }
                s0 = s0.max(a);
                s1 = s1.min(b);
            }
        }
        if s0 > s1 {
            return;
        }
        let p = [o[0] + u[0] * s0, o[1] + u[1] * s0];
        let mut ix = (((p[0] - lo[0]) / self.cell) as isize).clamp(0, self.nx as isize - 1);
        let mut iy = (((p[1] - lo[1]) / self.cell) as isize).clamp(0, self.ny as isize - 1);
        let step = [
            if u[0] >= 0.0 { 1isize } else { -1 },
            if u[1] >= 0.0 { 1isize } else { -1 },
        ];
        let next_boundary = |i: isize, k: usize| -> f32 {
            if u[k].abs() < 1e-9 {
                return f32::INFINITY;
            }
            let edge = lo[k] + (i + if step[k] > 0 { 1 } else { 0 }) as f32 * self.cell;
            (edge - o[k]) * inv[k]
        };
        let mut s_next = [next_boundary(ix, 0), next_boundary(iy, 1)];
        let delta = [0, 1].map(|k| {
            if u[k].abs() < 1e-9 {
                f32::INFINITY
            } else {
                self.cell * inv[k].abs()
            }
        });
        loop {
            let s_exit = s_next[0].min(s_next[1]);
            if !visit(iy as usize * self.nx + ix as usize, s_exit) || s_exit >= s1 {
                return;
            }
            if s_next[0] < s_next[1] {
                ix += step[0];
                s_next[0] += delta[0];
                if ix < 0 || ix >= self.nx as isize {
                    return;
                }
            } else {
                iy += step[1];
                s_next[1] += delta[1];
                if iy < 0 || iy >= self.ny as isize {
                    return;
                }
            }
        }
    }

    /// The slopes `d_z / |d_xy|` of the rays along the horizontal direction `u` from `o` that
    /// can meet primitive `id` (see [`Grid::cast_column`]), or `None` if none can.
    #[inline]
    fn column_slopes(&self, id: usize, o: [f32; 3], u: [f32; 2]) -> Option<(f32, f32)> {
        let margin = |s: f32| 1e-3 + 1e-4 * s.abs();
        let (sa, sb, z_lo, z_hi) = match self.prims[id] {
            Prim::Wall { a, b, z0, z1 } => {
                let e = [b[0] - a[0], b[1] - a[1]];
                let len = (e[0] * e[0] + e[1] * e[1]).sqrt();
                let den = u[0] * e[1] - u[1] * e[0];
                if den.is_nan() || den.abs() <= 0.02 * len {
                    // Nearly parallel (or degenerate): every ray may meet it.
                    (0.0, f32::INFINITY, z0, z1)
                } else {
                    let w = [a[0] - o[0], a[1] - o[1]];
                    let s = (w[0] * e[1] - w[1] * e[0]) / den;
                    let q = (w[0] * u[1] - w[1] * u[0]) / den;
                    let mq = margin(s) / len;
                    if q < -mq || q > 1.0 + mq {
                        return None;
                    }
                    (s, s, z0, z1)
                }
            }
            Prim::Cyl { c, r, z0, z1 } => {
                let w = [c[0] - o[0], c[1] - o[1]];
                let sc = w[0] * u[0] + w[1] * u[1];
                let off = u[0] * w[1] - u[1] * w[0];
                if off.abs() > r + margin(sc) {
                    return None;
                }
                (sc - r, sc + r, z0, z1)
            }
            Prim::Sph { c, r } => {
                let w = [c[0] - o[0], c[1] - o[1]];
                let sc = w[0] * u[0] + w[1] * u[1];
                let off = u[0] * w[1] - u[1] * w[0];
                if off.abs() > r + margin(sc) {
                    return None;
                }
                (sc - r, sc + r, c[2] - r, c[2] + r)
            }
            Prim::Roof { z, lo, hi, .. } => {
                let (mut s0, mut s1) = (f32::NEG_INFINITY, f32::INFINITY);
                for k in 0..2 {
                    let (l, h) = (lo[k] - 1e-3, hi[k] + 1e-3);
                    if u[k].abs() < 1e-9 {
                        if o[k] < l || o[k] > h {
                            return None;
                        }
                    } else {
                        let (mut a, mut b) = ((l - o[k]) / u[k], (h - o[k]) / u[k]);
                        if a > b {
                            std::mem::swap(&mut a, &mut b);
                        }
                        s0 = s0.max(a);
                        s1 = s1.min(b);
                    }
                }
                if s0 > s1 {
                    return None;
                }
                (s0, s1, z, z)
            }
        };
        let sb = sb + margin(sb);
        if sb < 0.0 {
            return None;
        }
        let sa = (sa - margin(sa)).max(0.0);
        let (dl, dh) = (z_lo - o[2], z_hi - o[2]);
        // (z − o_z)/s is monotone in s for fixed z: the extremes lie at the ends.
        let m_lo = if sa < 1e-3 {
            if dl < 0.0 {
                f32::NEG_INFINITY
            } else {
                dl / sb
            }
        } else {
            (dl / sa).min(dl / sb)
        };
        let m_hi = if sa < 1e-3 {
            if dh > 0.0 {
                f32::INFINITY
            } else {
                dh / sb
            }
        } else {
            (dh / sa).max(dh / sb)
        };
        Some((
            m_lo - 1e-5 * (1.0 + m_lo.abs()),
            m_hi + 1e-5 * (1.0 + m_hi.abs()),
        ))
    }

    fn march_objects(
        &self,
        o: [f32; 3],
        d: [f32; 3],
        t_min: f32,
        t_end: f32,
        best: &mut Option<Hit>,
    ) {
        self.walk_2d(o, [d[0], d[1]], t_end, |c, t_exit| {
            let (s, e) = (self.starts[c] as usize, self.starts[c + 1] as usize);
            for &id in &self.items[s..e] {
                let limit = best.map_or(t_end, |h| h.t_m);
                if let Some((t, n)) = self.hit_prim(id as usize, o, d, t_min, limit) {
                    *best = Some(Hit {
                        t_m: t,
                        normal: n,
                        material: self.mats[id as usize],
                    });
                }
            }
            !best.is_some_and(|h| h.t_m <= t_exit)
        });
    }

    #[inline]
    fn hit_prim(
        &self,
        id: usize,
        o: [f32; 3],
        d: [f32; 3],
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, [f32; 3])> {
        match self.prims[id] {
            Prim::Wall { a, b, z0, z1 } => {
                // Ray (xy) against the segment: o + t d = a + s (b - a).
                let e = [b[0] - a[0], b[1] - a[1]];
                let den = d[0] * e[1] - d[1] * e[0];
                if den.abs() < 1e-12 {
                    return None;
                }
                let w = [a[0] - o[0], a[1] - o[1]];
                let t = (w[0] * e[1] - w[1] * e[0]) / den;
                if t <= t_min || t >= t_max {
                    return None;
                }
                let s = (w[0] * d[1] - w[1] * d[0]) / den;
                if !(0.0..=1.0).contains(&s) {
                    return None;
                }
                let z = o[2] + t * d[2];
                if z < z0 || z > z1 {
                    return None;
                }
                let l = e[0].hypot(e[1]);
                let mut n = [e[1] / l, -e[0] / l, 0.0];
                if n[0] * d[0] + n[1] * d[1] > 0.0 {
                    n = [-n[0], -n[1], 0.0];
                }
                Some((t, n))
            }
            Prim::Roof { start, len, z, .. } => {
                if d[2].abs() < 1e-9 {
                    return None;
                }
                let t = (z - o[2]) / d[2];
                if t <= t_min || t >= t_max {
                    return None;
                }
                let p = [o[0] + t * d[0], o[1] + t * d[1]];
                let ring = &self.ring_pts[start as usize..(start + len) as usize];
                let mut inside = false;
                for w in ring.windows(2) {
                    let (a, b) = (w[0], w[1]);
                    if (a[1] > p[1]) != (b[1] > p[1]) {
                        let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                        if p[0] < x {
                            inside = !inside;
                        }
                    }
                }
                inside.then_some((t, [0.0, 0.0, if d[2] < 0.0 { 1.0 } else { -1.0 }]))
            }
            Prim::Cyl { c, r, z0, z1 } => {
                let (ox, oy) = (o[0] - c[0], o[1] - c[1]);
                let qa = d[0] * d[0] + d[1] * d[1];
                if qa < 1e-12 {
                    return None;
                }
                let qb = ox * d[0] + oy * d[1];
                let qc = ox * ox + oy * oy - r * r;
                let disc = qb * qb - qa * qc;
                if disc < 0.0 {
                    return None;
                }
                let sq = disc.sqrt();
                for t in [(-qb - sq) / qa, (-qb + sq) / qa] {
                    if t > t_min && t < t_max {
                        let z = o[2] + t * d[2];
                        if z >= z0 && z <= z1 {
                            let n = [(ox + t * d[0]) / r, (oy + t * d[1]) / r, 0.0];
                            return Some((t, n));
                        }
                    }
                }
                None
            }
            Prim::Sph { c, r } => {
                let oc = [o[0] - c[0], o[1] - c[1], o[2] - c[2]];
                let qb = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
                let qc = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - r * r;
                let disc = qb * qb - qc;
                if disc < 0.0 {
                    return None;
                }
                let sq = disc.sqrt();
                for t in [-qb - sq, -qb + sq] {
                    if t > t_min && t < t_max {
                        let n = [
                            (oc[0] + t * d[0]) / r,
                            (oc[1] + t * d[1]) / r,
                            (oc[2] + t * d[2]) / r,
                        ];
                        return Some((t, n));
                    }
                }
                None
            }
        }
    }

    fn ground_at(&self, ix: isize, iy: isize) -> Material {
        if ix < 0 || iy < 0 || ix >= self.g_nx as isize || iy >= self.g_ny as isize {
            return self.g_outside;
        }
        let (ix, iy) = (ix as usize, iy as usize);
        let i =
            ((iy / TILE) * self.g_tnx + ix / TILE) * TILE * TILE + (iy % TILE) * TILE + ix % TILE;
        Material::from_index(self.g_cells[i]).unwrap_or(self.g_outside)
    }

    fn height(&self, m: Material) -> f32 {
        if m == Material::Sidewalk {
            self.g_kerb
        } else {
            0.0
        }
    }

    /// The ground walk's answer in one plane intersection, when the ray's stretch from the
    /// kerb-height crossing (`p`, at `t_start`) to the floor or `t_stop` lies in uniform
    /// ground blocks of one material at height 0: `Some(hit at the floor if t_floor ≤
    /// t_stop)`; `None` when the cell walk must decide (mixed or raised blocks, the edge of
    /// the raster, more than [`GROUND_MAX_BLOCK_ROWS`] rows of blocks, or a floor point within
    /// [`EDGE_MARGIN_M`] of a cell edge, where the walk's rounding may see a kerb face). In uniform blocks the walk
    /// meets no kerb face and stops in the cell that holds the floor point, so both give the
    /// same hit; the cells it may visit lie in the index box of the two ends widened by one
    /// cell, which is what is tested.
    fn ground_uniform(
        &self,
        o: [f32; 3],
        d: [f32; 3],
        p: [f32; 2],
        t_start: f32,
        t_stop: f32,
        t_floor: f32,
    ) -> Option<Option<Hit>> {
        if t_start > t_floor {
            return None;
        }
        // Raster coordinates (cells) of the floor point, the kerb crossing and the end.
        let ic = self.g_inv_cell;
        let f = [o[0] + d[0] * t_floor, o[1] + d[1] * t_floor];
        let uf = [
            (f[0] - self.g_origin[0]) * ic,
            (f[1] - self.g_origin[1]) * ic,
        ];
        let (x0, y0) = (
            floor_f32((p[0] - self.g_origin[0]) * ic),
            floor_f32((p[1] - self.g_origin[1]) * ic),
        );
        let (x1, y1) = if t_stop >= t_floor {
            (floor_f32(uf[0]), floor_f32(uf[1]))
        } else {
            let q = [o[0] + d[0] * t_stop, o[1] + d[1] * t_stop];
            (
                floor_f32((q[0] - self.g_origin[0]) * ic),
                floor_f32((q[1] - self.g_origin[1]) * ic),
            )
        };
        let (lx, hx) = (x0.min(x1) - 1.0, x0.max(x1) + 1.0);
        let (ly, hy) = (y0.min(y1) - 1.0, y0.max(y1) + 1.0);
        let b = GROUND_BLOCK as f32;
        if !(lx >= 0.0 && ly >= 0.0 && hx < (self.g_bnx as f32) * b && hy < (self.g_bny as f32) * b)
        {
            return None;
        }
        let (bx0, bx1) = ((lx / b) as usize, (hx / b) as usize);
        let (by0, by1) = ((ly / b) as usize, (hy / b) as usize);
        if by1 - by0 >= GROUND_MAX_BLOCK_ROWS {
            return None;
        }
        let m = self.g_blocks[by0 * self.g_bnx + bx0];
        if m == MIXED {
            return None;
        }
        // Every row of the box: its first block of material m and a run covering the row.
        for by in by0..=by1 {
            let i = by * self.g_bnx + bx0;
            if self.g_blocks[i] != m || usize::from(self.g_block_run[i]) < bx1 - bx0 + 1 {
                return None;
            }
        }
        // The floor point away from cell edges: every cell the walk enters before the floor
        // cell is entered well above the floor.
        let margin = EDGE_MARGIN_M * ic;
        for u in uf {
            let frac = u - floor_f32(u);
            if frac < margin || frac > 1.0 - margin {
                return None;
            }
        }
        let material = Material::from_index(m)?;
        Some((t_floor <= t_stop).then_some(Hit {
            t_m: t_floor,
            normal: [0.0, 0.0, 1.0],
            material,
        }))
    }

    /// The ground between the ray's kerb-height crossing `t_start` ([`Grid::kerb_crossing`])
    /// and `t_stop` (the floor or the nearest object): raster cells walked by a DDA; sidewalk tops at the kerb height, kerb
    /// faces where the ray enters a raised cell below its top.
    #[allow(clippy::too_many_arguments)]
    fn march_ground(
        &self,
        o: [f32; 3],
        d: [f32; 3],
        t_min: f32,
        t_start: f32,
        t_stop: f32,
        t_floor: f32,
        t_max: f32,
        blocks: bool,
        best: &mut Option<Hit>,
    ) {
        let up = [0.0, 0.0, 1.0];
        if t_start > t_stop || t_floor > t_max {
            return;
        }
        let c = self.g_cell;
        let p = [o[0] + d[0] * t_start, o[1] + d[1] * t_start];
        if let Some(hit) = blocks
            .then(|| self.ground_uniform(o, d, p, t_start, t_stop, t_floor))
            .flatten()
        {
            if let Some(hit) = hit.filter(|h| h.t_m > t_min && h.t_m <= t_max) {
                *best = Some(hit);
            }
            return;
        }
        let mut ix = floor_f32((p[0] - self.g_origin[0]) / c) as isize;
        let mut iy = floor_f32((p[1] - self.g_origin[1]) / c) as isize;
        let step = [
            if d[0] >= 0.0 { 1isize } else { -1 },
            if d[1] >= 0.0 { 1isize } else { -1 },
        ];
        let nb = |i: isize, k: usize, org: f32| -> f32 {
            if d[k].abs() < 1e-9 {
                return f32::INFINITY;
            }
            let edge = org + (i + if step[k] > 0 { 1 } else { 0 }) as f32 * c;
            (edge - o[k]) / d[k]
        };
        let mut t_next = [nb(ix, 0, self.g_origin[0]), nb(iy, 1, self.g_origin[1])];
        let delta = [
            if d[0].abs() < 1e-9 {
                f32::INFINITY
            } else {
                c / d[0].abs()
            },
            if d[1].abs() < 1e-9 {
                f32::INFINITY
            } else {
                c / d[1].abs()
            },
        ];
        let mut t_enter = t_start;
        let mut first = true;
        let mut last_axis = 0;
        // Where the ray reaches a cell's top, for the two heights a cell has (0 and the kerb).
        let t_top = [(o[2] - 0.0) / -d[2], (o[2] - self.g_kerb) / -d[2]];
        // At most a few hundred cells (the part of the ray below the kerb height).
        for _ in 0..100_000 {
            let m = self.ground_at(ix, iy);
            let h = self.height(m);
            let z_enter = o[2] + d[2] * t_enter;
            if !first && z_enter <= h && t_enter < t_stop {
                // Entered a raised cell below its top: the kerb face.
                let n = if last_axis == 0 {
                    [-(step[0] as f32), 0.0, 0.0]
                } else {
                    [0.0, -(step[1] as f32), 0.0]
                };
                *best = Some(Hit {
                    t_m: t_enter,
                    normal: n,
                    material: Material::Kerb,
                });
                return;
            }
            first = false;
            let t_exit = t_next[0].min(t_next[1]);
            let t_h = t_top[usize::from(m == Material::Sidewalk)];
            if t_h >= t_enter && t_h <= t_exit {
                if t_h <= t_stop && t_h > t_min && t_h <= t_max {
                    *best = Some(Hit {
                        t_m: t_h,
                        normal: up,
                        material: m,
                    });
                }
                return;
            }
            if t_exit >= t_stop {
                return;
            }
            t_enter = t_exit;
            if t_next[0] < t_next[1] {
                ix += step[0];
                t_next[0] += delta[0];
                last_axis = 0;
            } else {
                iy += step[1];
                t_next[1] += delta[1];
                last_axis = 1;
            }
        }
    }
}
