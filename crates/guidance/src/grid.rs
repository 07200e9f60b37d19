//! The robot-centred occupancy grid built from classified points.
//!
//! A square window (the authors: 40 m × 40 m at 0.1 m, so 400 × 400 cells) follows the
//! robot. Every classified point adds one unit of evidence to its cell: road points to the
//! free evidence, impassable and obstacle points to the occupied evidence. Evidence decays
//! exponentially with time (time constant [`GridParams::decay_time_s`]), so cells not seen
//! again fade back to unknown and moving objects or old misclassifications do not stay.
//! A cell is free when its free evidence reaches [`GridParams::min_evidence`] and exceeds the
//! occupied evidence, occupied when its occupied evidence reaches it and is at least the
//! free evidence, and unknown otherwise.
//!
//! Frames: world coordinates are metres, x east and y north. Cell `(row, col)` has row 0 at
//! the north edge of the window (as in the images written by `osm-alc guide`), so its centre
//! is `(x0 + (col + ½)·res, y0 + (n − row − ½)·res)` with `(x0, y0)` the south-west corner.

use crate::bitimage::BitImage;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Grid geometry and evidence settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GridParams {
    /// Side of the square window around the robot, metres (authors: 40).
    pub size_m: f64,
    /// Cell side, metres (authors: 0.1).
    pub resolution_m: f64,
    /// Time constant of the exponential evidence decay, seconds.
    pub decay_time_s: f64,
    /// Evidence (in points) a cell needs before it counts as free or occupied.
    pub min_evidence: f32,
}

impl Default for GridParams {
    fn default() -> Self {
        GridParams {
            size_m: 40.0,
            resolution_m: 0.1,
            decay_time_s: 5.0,
            min_evidence: 0.5,
        }
    }
}

/// State of one cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Cell {
    /// Never seen, or its evidence has decayed.
    Unknown,
    /// Drivable road.
    Free,
    /// Impassable terrain or an obstacle.
    Occupied,
}

/// What a classified point says about its cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointClass {
    /// A road point (frees its cell).
    Road,
    /// An impassable or obstacle point (occupies its cell).
    Blocked,
}

#[cfg(feature = "terrain")]
impl From<terrain::Label> for PointClass {
    fn from(l: terrain::Label) -> Self {
        match l {
            terrain::Label::Road => PointClass::Road,
            _ => PointClass::Blocked,
        }
    }
}

/// A robot-centred evidence grid (see the module docs).
#[derive(Debug, Clone)]
pub struct Grid {
    params: GridParams,
    n: usize,
    /// Cell index of the south-west corner (world = index · resolution).
    origin_ix: [i64; 2],
    free: Vec<f32>,
    occ: Vec<f32>,
    time_s: Option<f64>,
    /// Points per cell of the batch being splatted ([`Grid::insert_discs`]; all zero
    /// between calls): road points in the low, blocked points in the high 32 bits.
    batch: Vec<u64>,
}

impl Grid {
    /// An all-unknown grid centred (to the nearest cell) on `center`.
    pub fn new(params: GridParams, center: [f64; 2]) -> Result<Self> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !ok(params.size_m) || !ok(params.resolution_m) || params.decay_time_s.is_nan() {
            return Err(Error::BadGridParams {
                size_m: params.size_m,
                resolution_m: params.resolution_m,
            });
        }
        let n = (params.size_m / params.resolution_m).round() as usize;
        if n == 0 || n > 8192 {
            return Err(Error::GridSize {
                cells: n as u64,
                limit: 8192,
            });
        }
        if !center[0].is_finite() || !center[1].is_finite() {
            return Err(Error::NonFiniteCentre(center));
        }
        let mut g = Grid {
            params,
            n,
            origin_ix: [0, 0],
            free: vec![0.0; n * n],
            occ: vec![0.0; n * n],
            time_s: None,
            batch: Vec::new(),
        };
        g.origin_ix = g.origin_for(center);
        Ok(g)
    }

    /// A grid whose cells are read from a grey image (row 0 = north): grey ≥ 192 is free
    /// road, ≤ 63 occupied, anything between unknown. The image's centre is placed at
    /// `center`. Non-square images are padded with unknown cells to a square.
    pub fn from_gray(img: &image::GrayImage, resolution_m: f64, center: [f64; 2]) -> Result<Self> {
        let (w, h) = img.dimensions();
        let n = w.max(h) as usize;
        if n == 0 {
            return Err(Error::EmptyImage);
        }
        let params = GridParams {
            size_m: n as f64 * resolution_m,
            resolution_m,
            ..GridParams::default()
        };
        let mut g = Grid::new(params, center)?;
        let (ox, oy) = ((n - w as usize) / 2, (n - h as usize) / 2);
        for (x, y, p) in img.enumerate_pixels() {
            let i = (y as usize + oy) * n + x as usize + ox;
            match p.0[0] {
                192..=255 => g.free[i] = 1.0,
                0..=63 => g.occ[i] = 1.0,
                _ => {}
            }
        }
        Ok(g)
    }

    /// Settings in use.
    pub fn params(&self) -> &GridParams {
        &self.params
    }

    /// Cells per side.
    pub fn side_cells(&self) -> usize {
        self.n
    }

    /// World coordinates of the south-west corner of the window.
    pub fn origin_m(&self) -> [f64; 2] {
        [
            self.origin_ix[0] as f64 * self.params.resolution_m,
            self.origin_ix[1] as f64 * self.params.resolution_m,
        ]
    }

    fn origin_for(&self, center: [f64; 2]) -> [i64; 2] {
        let res = self.params.resolution_m;
        let half = self.n as f64 / 2.0;
        [
            (center[0] / res - half).round() as i64,
            (center[1] / res - half).round() as i64,
        ]
    }

    /// Move the window so that it is centred on `center`, keeping the evidence of cells
    /// that stay inside and clearing the new ones.
    pub fn recenter(&mut self, center: [f64; 2]) {
        if !center[0].is_finite() || !center[1].is_finite() {
            tracing::warn!(?center, "grid: ignoring a non-finite recentre request");
            return;
        }
        let new = self.origin_for(center);
        let (dx, dy) = (new[0] - self.origin_ix[0], new[1] - self.origin_ix[1]);
        if dx == 0 && dy == 0 {
            return;
        }
        let n = self.n as i64;
        if dx.abs() >= n || dy.abs() >= n {
            self.free.fill(0.0);
            self.occ.fill(0.0);
        } else {
            // New cell (row, col) = old cell (row - dy, col + dx) (rows grow southwards).
            let shift = |v: &mut Vec<f32>| {
                let mut out = vec![0.0f32; v.len()];
                for r in 0..n {
                    let or = r - dy;
                    if or < 0 || or >= n {
                        continue;
                    }
                    let c0 = 0.max(-dx);
                    let c1 = n.min(n - dx);
                    if c0 >= c1 {
                        continue;
                    }
                    let dst = (r * n + c0) as usize..(r * n + c1) as usize;
                    let src = (or * n + c0 + dx) as usize;
                    out[dst.clone()].copy_from_slice(&v[src..src + dst.len()]);
                }
                *v = out;
            };
            shift(&mut self.free);
            shift(&mut self.occ);
        }
        self.origin_ix = new;
    }

    /// Decay all evidence to time `time_s` (seconds, monotone; earlier times are ignored).
    pub fn decay_to(&mut self, time_s: f64) {
        if !time_s.is_finite() {
            return;
        }
        let Some(t0) = self.time_s else {
            self.time_s = Some(time_s);
            return;
        };
        let dt = time_s - t0;
        if dt <= 0.0 {
            return;
        }
        self.time_s = Some(time_s);
        if self.params.decay_time_s.is_nan() || self.params.decay_time_s <= 0.0 {
            return; // no decay configured
        }
        let f = (-dt / self.params.decay_time_s).exp() as f32;
        for v in self.free.iter_mut().chain(self.occ.iter_mut()) {
            *v *= f;
        }
    }

    /// The `(row, col)` of the cell holding world point `p`, if inside the window.
    pub fn cell_of(&self, p: [f64; 2]) -> Option<(usize, usize)> {
        let res = self.params.resolution_m;
        let cx = (p[0] / res).floor() as i64 - self.origin_ix[0];
        let cy = (p[1] / res).floor() as i64 - self.origin_ix[1];
        let n = self.n as i64;
        if !(p[0].is_finite() && p[1].is_finite()) || cx < 0 || cy < 0 || cx >= n || cy >= n {
            return None;
        }
        Some(((n - 1 - cy) as usize, cx as usize))
    }

    /// World coordinates of the centre of cell `(row, col)`.
    pub fn cell_center(&self, row: usize, col: usize) -> [f64; 2] {
        let res = self.params.resolution_m;
        [
            (self.origin_ix[0] as f64 + col as f64 + 0.5) * res,
            (self.origin_ix[1] as f64 + (self.n - row) as f64 - 0.5) * res,
        ]
    }

    /// Add one classified point (world coordinates). Points outside the window are ignored.
    #[inline]
    pub fn insert(&mut self, p: [f64; 2], class: PointClass) {
        if let Some((r, c)) = self.cell_of(p) {
            let i = r * self.n + c;
            match class {
                PointClass::Road => self.free[i] += 1.0,
                PointClass::Blocked => self.occ[i] += 1.0,
            }
        }
    }

    /// Add one classified point to every cell within `radius_m` of it (a disc "splat"),
    /// for sparse scans whose points are farther apart than the cell size.
    pub fn insert_disc(&mut self, p: [f64; 2], class: PointClass, radius_m: f64) {
        let res = self.params.resolution_m;
        let k = (radius_m / res).floor().max(0.0) as i64;
        let Some((r0, c0)) = self.cell_of(p) else {
            return;
        };
        let n = self.n as i64;
        let target = match class {
            PointClass::Road => &mut self.free,
            PointClass::Blocked => &mut self.occ,
        };
        for dr in -k..=k {
            for dc in -k..=k {
                if dr * dr + dc * dc > k * k {
                    continue;
                }
                let (r, c) = (r0 as i64 + dr, c0 as i64 + dc);
                if r >= 0 && c >= 0 && r < n && c < n {
                    target[(r * n + c) as usize] += 1.0;
                }
            }
        }
    }

    /// [`Grid::insert_disc`] for many points at once, with the same result float for float:
    /// every cell receives one `+1` per point whose disc covers it, as with one call per
    /// point (the increments of a cell are all equal, so their order does not matter).
    ///
    /// The points are first counted per cell (one increment each), then every cell holding
    /// points adds its count to the cells of its disc, row-major, so the disc updates walk
    /// the grid in memory order instead of jumping across it point by point (a scan's
    /// points come in sweep order). Cells whose disc lies inside the window skip the
    /// bounds checks (precomputed offsets `dr · n + dc`).
    pub fn insert_discs(
        &mut self,
        points: impl IntoIterator<Item = ([f64; 2], PointClass)>,
        radius_m: f64,
    ) {
        let res = self.params.resolution_m;
        let k = (radius_m / res).floor().max(0.0) as i64;
        let n = self.n;
        self.batch.resize(n * n, 0);
        let (mut rmin, mut rmax) = (usize::MAX, 0usize);
        for (p, class) in points {
            if let Some((r, c)) = self.cell_of(p) {
                self.batch[r * n + c] += match class {
                    PointClass::Road => 1,
                    PointClass::Blocked => 1 << 32,
                };
                rmin = rmin.min(r);
                rmax = rmax.max(r);
            }
        }
        if rmin > rmax {
            return;
        }
        let disc: Vec<(i64, i64)> = (-k..=k)
            .flat_map(|dr| (-k..=k).map(move |dc| (dr, dc)))
            .filter(|&(dr, dc)| dr * dr + dc * dc <= k * k)
            .collect();
        let ni = n as i64;
        let offsets: Vec<isize> = disc
            .iter()
            .map(|&(dr, dc)| (dr * ni + dc) as isize)
            .collect();
        let ku = k as usize;
        for r in rmin..=rmax {
            let inner_row = r >= ku && r + ku < n;
            for c in 0..n {
                let i = r * n + c;
                let both = self.batch[i];
                if both == 0 {
                    continue;
                }
                self.batch[i] = 0;
                let counts = [
                    (both & 0xffff_ffff, &mut self.free),
                    (both >> 32, &mut self.occ),
                ];
                for (count, target) in counts {
                    if count == 0 {
                        continue;
                    }
                    if inner_row && c >= ku && c + ku < n {
                        for &o in &offsets {
                            let v = &mut target[(i as isize + o) as usize];
                            for _ in 0..count {
                                *v += 1.0;
                            }
                        }
                    } else {
                        for &(dr, dc) in &disc {
                            let (rr, cc) = (r as i64 + dr, c as i64 + dc);
                            if rr >= 0 && cc >= 0 && rr < ni && cc < ni {
                                let v = &mut target[(rr * ni + cc) as usize];
                                for _ in 0..count {
                                    *v += 1.0;
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    /// Add many classified points (e.g. `(xy, terrain::Label)` pairs).
    pub fn insert_all<C: Into<PointClass>>(
        &mut self,
        pts: impl IntoIterator<Item = ([f64; 2], C)>,
    ) {
        for (p, c) in pts {
            self.insert(p, c.into());
        }
    }

    /// State of cell `(row, col)`.
    #[inline]
    pub fn cell(&self, row: usize, col: usize) -> Cell {
        let i = row * self.n + col;
        let (f, o, m) = (self.free[i], self.occ[i], self.params.min_evidence);
        if f >= m && f > o {
            Cell::Free
        } else if o >= m && o >= f {
            Cell::Occupied
        } else {
            Cell::Unknown
        }
    }

    /// Counts of (free, occupied, unknown) cells.
    pub fn counts(&self) -> (usize, usize, usize) {
        let (mut f, mut o, mut u) = (0, 0, 0);
        for r in 0..self.n {
            for c in 0..self.n {
                match self.cell(r, c) {
                    Cell::Free => f += 1,
                    Cell::Occupied => o += 1,
                    Cell::Unknown => u += 1,
                }
            }
        }
        (f, o, u)
    }

    /// The free (road) cells as a binary image, the input of the image pipeline.
    pub fn road_image(&self) -> BitImage {
        self.road_image_and_occupied().0
    }

    /// The road image and the number of occupied cells, in one pass.
    pub fn road_image_and_occupied(&self) -> (BitImage, usize) {
        let n = self.n;
        let mut img = BitImage::new(n, n);
        let m = self.params.min_evidence;
        let mut occupied = 0usize;
        for r in 0..n {
            let row = img.row_mut(r);
            let free = self.free[r * n..(r + 1) * n].chunks(64);
            let occ = self.occ[r * n..(r + 1) * n].chunks(64);
            // Branch-free, 64 cells per word (noisy grids would mispredict a branch per cell).
            for ((word, free), occ) in row.iter_mut().zip(free).zip(occ) {
                // Cell flags as bytes (a plain element-wise loop, which vectorises), then
                // eight 0/1 bytes at a time packed into a byte of the word by one multiply.
                let mut flags = [0u8; 64];
                for ((t, &f), &o) in flags.iter_mut().zip(free).zip(occ) {
                    let is_free = (f >= m) & (f > o);
                    *t = is_free as u8 | (((o >= m) & !is_free) as u8) << 4;
                }
                let (mut fw, mut ow) = (0u64, 0u64);
                for (b, eight) in flags.chunks_exact(8).enumerate() {
                    let x = u64::from_le_bytes(eight.try_into().unwrap_or([0; 8]));
                    let pack = |x: u64| x.wrapping_mul(0x0102_0408_1020_4080) >> 56;
                    fw |= pack(x & 0x0101_0101_0101_0101) << (8 * b);
                    ow |= pack((x >> 4) & 0x0101_0101_0101_0101) << (8 * b);
                }
                *word = fw;
                occupied += ow.count_ones() as usize;
            }
        }
        (img, occupied)
    }

    /// The cells whose blocked evidence both decides them (at least
    /// [`GridParams::min_evidence`]) and outweighs their road evidence `dominance` times: the
    /// ground a scan clearly sees as impassable or obstacle, not a road cell where a
    /// classifier's errors happen to tie with its road points.
    pub fn blocked_image(&self, dominance: f32) -> BitImage {
        let n = self.n;
        let mut img = BitImage::new(n, n);
        let m = self.params.min_evidence;
        for r in 0..n {
            let (free, occ) = (
                &self.free[r * n..(r + 1) * n],
                &self.occ[r * n..(r + 1) * n],
            );
            for (c, (&f, &o)) in free.iter().zip(occ).enumerate() {
                if o >= m && o >= dominance * f {
                    img.set(r, c, true);
                }
            }
        }
        img
    }

    /// A grey picture of the grid: free 255, occupied 0, unknown 128.
    pub fn to_gray(&self) -> image::GrayImage {
        image::GrayImage::from_fn(self.n as u32, self.n as u32, |x, y| {
            image::Luma([match self.cell(y as usize, x as usize) {
                Cell::Free => 255,
                Cell::Occupied => 0,
                Cell::Unknown => 128,
            }])
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> Grid {
        Grid::new(
            GridParams {
                size_m: 2.0,
                resolution_m: 0.1,
                decay_time_s: 1.0,
                min_evidence: 0.5,
            },
            [10.0, 20.0],
        )
        .unwrap()
    }

    #[test]
    fn blocked_cells_need_to_outweigh_the_road_evidence() {
        let mut g = small();
        g.decay_to(0.0);
        let (a, b, c) = ([10.05, 20.05], [10.35, 20.05], [10.65, 20.05]);
        // a: 1 road, 3 blocked; b: 2 road, 3 blocked; c: 3 blocked alone.
        for _ in 0..3 {
            for p in [a, b, c] {
                g.insert(p, PointClass::Blocked);
            }
        }
        g.insert(a, PointClass::Road);
        g.insert(b, PointClass::Road);
        g.insert(b, PointClass::Road);
        let px = |p: [f64; 2]| g.cell_of(p).unwrap();
        let strict = g.blocked_image(3.0);
        let (ra, ca) = px(a);
        let (rb, cb) = px(b);
        let (rc, cc) = px(c);
        assert!(strict.get(ra, ca), "3 blocked against 1 road");
        assert!(!strict.get(rb, cb), "3 blocked against 2 road");
        assert!(strict.get(rc, cc));
        assert_eq!(strict.count_ones(), 2);
        // Dominance 1 is the grid's own occupied cells.
        let loose = g.blocked_image(1.0);
        assert!(loose.get(rb, cb));
        assert_eq!(g.cell(rb, cb), Cell::Occupied);
    }

    #[test]
    fn cell_geometry_roundtrip() {
        let g = small();
        assert_eq!(g.side_cells(), 20);
        let (r, c) = g.cell_of([10.05, 20.05]).unwrap();
        let p = g.cell_center(r, c);
        assert!(
            (p[0] - 10.05).abs() < 1e-9 && (p[1] - 20.05).abs() < 1e-9,
            "{p:?}"
        );
        // North is row 0.
        assert_eq!(g.cell_of([9.05, 20.95]).unwrap(), (0, 0));
        assert!(g.cell_of([0.0, 0.0]).is_none());
        assert!(g.cell_of([f64::NAN, 20.0]).is_none());
    }

    #[test]
    fn evidence_and_decay() {
        let mut g = small();
        g.decay_to(0.0);
        g.insert([10.0, 20.0], PointClass::Road);
        let (r, c) = g.cell_of([10.0, 20.0]).unwrap();
        assert_eq!(g.cell(r, c), Cell::Free);
        g.insert([10.0, 20.0], PointClass::Blocked);
        g.insert([10.0, 20.0], PointClass::Blocked);
        assert_eq!(g.cell(r, c), Cell::Occupied);
        g.decay_to(2.0); // 2 / e² ≈ 0.27 < 0.5
        assert_eq!(g.cell(r, c), Cell::Unknown);
    }

    #[test]
    fn recenter_keeps_overlap() {
        let mut g = small();
        g.insert([10.55, 20.55], PointClass::Road);
        g.recenter([10.3, 20.2]);
        let (r, c) = g.cell_of([10.55, 20.55]).unwrap();
        assert_eq!(g.cell(r, c), Cell::Free);
        assert_eq!(g.counts().0, 1);
        g.recenter([100.0, 100.0]);
        assert_eq!(g.counts().0, 0);
    }

    #[test]
    fn batched_disc_splats_equal_one_call_per_point() {
        for radius_m in [0.0, 0.05, 0.1, 0.25, 0.3, 0.55, 1.0, 2.0] {
            let (mut a, mut b) = (small(), small());
            // Earlier evidence, decayed to non-integer values.
            for g in [&mut a, &mut b] {
                g.decay_to(0.0);
                g.insert_disc([10.0, 20.0], PointClass::Road, 0.5);
                g.insert_disc([10.3, 20.1], PointClass::Blocked, 0.5);
                g.decay_to(0.37);
            }
            let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
            let mut pts = Vec::new();
            for i in 0..500 {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                // Points over and just outside the 2 m window at (9..11, 19..21), some
                // repeated in one cell.
                let px = 8.8 + (x % 2400) as f64 / 1000.0;
                let py = 18.8 + ((x >> 20) % 2400) as f64 / 1000.0;
                let class = if i % 3 == 0 {
                    PointClass::Blocked
                } else {
                    PointClass::Road
                };
                pts.push(([px, py], class));
                if i % 7 == 0 {
                    pts.push(([px, py], class));
                }
            }
            pts.push(([f64::NAN, 20.0], PointClass::Road));
            for &(p, class) in &pts {
                a.insert_disc(p, class, radius_m);
            }
            b.insert_discs(pts.iter().copied(), radius_m);
            assert_eq!(a.free, b.free, "radius {radius_m}");
            assert_eq!(a.occ, b.occ, "radius {radius_m}");
            assert!(b.batch.iter().all(|&v| v == 0));
            b.insert_discs(std::iter::empty(), radius_m);
            assert_eq!(a.free, b.free);
        }
        // More points in one cell than a 16-bit count holds.
        let (mut a, mut b) = (small(), small());
        let pts = vec![([10.0, 20.0], PointClass::Blocked); 70_000];
        for &(p, class) in &pts {
            a.insert_disc(p, class, 0.1);
        }
        b.insert_discs(pts, 0.1);
        assert_eq!(a.occ, b.occ);
        assert_eq!(a.free, b.free);
    }

    #[test]
    fn bad_params_are_errors() {
        let p = GridParams {
            resolution_m: 0.0,
            ..GridParams::default()
        };
        assert!(Grid::new(p, [0.0, 0.0]).is_err());
        assert!(Grid::new(GridParams::default(), [f64::NAN, 0.0]).is_err());
    }
}
