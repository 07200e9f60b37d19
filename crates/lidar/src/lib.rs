//! Simulated LiDAR over a [`world3d::World3d`]: scan patterns, ray casting on a uniform grid
//! ([`grid`]), range noise, dropouts and an exact label per point.
//!
//! Two patterns ([`Pattern`]):
//! * [`Pattern::kitti_hdl64e`] — the Velodyne HDL-64E as mounted on the KITTI car: 64 beams,
//!   the upper block of 32 from +2.0° down in 1/3° steps, the lower block of 32 from −8.83°
//!   down in 1/2° steps (to −24.33°), 2,000 azimuth steps per revolution (0.18°, 10 Hz), so
//!   128,000 rays per scan; 120 m range; mounted 1.73 m above the road.
//! * [`Pattern::livox_mid360`] — the Livox Mid-360 (the paper's sensor): 360° × −7°…+52°,
//!   200,000 points/s at 10 Hz, a non-repetitive pattern (four lasers whose elevation sweeps
//!   at a frequency incommensurate with the rotation, so successive frames fill the field of
//!   view), 70 m range.
//!
//! A spinning pattern is cast one azimuth column at a time ([`Grid::cast_column`]: one 2-D
//! grid walk per column, each primitive tested only against the beams whose elevation can
//! reach it), with the hits of casting ray by ray; any other pattern ray by ray.
//!
//! Noise ([`Noise`]): Gaussian range noise, a base dropout probability that grows with the
//! square of range, near-total dropout on water, and a minimum range (the vehicle body). The
//! random numbers come from a counter-based generator (SplitMix64 of seed, frame and ray
//! index), so a scan is reproducible and independent of the thread count.
//!
//! Points are in the sensor frame (x forward, y left, z up) with the label of the surface
//! they hit ([`world3d::Material::label`]), as `terrain::Label` (road / impassable /
//! obstacle).
#![warn(missing_docs)]
// Small fixed-size loops over axes read clearer indexed.
#![allow(clippy::needless_range_loop)]

pub mod grid;
pub mod stats;

pub use grid::{Grid, Hit};
use rayon::prelude::*;
use terrain::Label;
use world3d::{Material, World3d};

/// A LiDAR scan pattern.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pattern {
    /// A spinning multi-beam LiDAR with explicit beam elevations.
    Spinning {
        /// Beam elevations, degrees, top beam first (ring 0).
        elevations_deg: &'static [f64],
        /// Azimuth steps per revolution.
        azimuth_steps: usize,
        /// Maximum range, metres.
        max_range_m: f64,
    },
    /// A non-repetitive pattern (Livox Mid-360).
    NonRepetitive {
        /// Points per second.
        points_per_s: f64,
        /// Frame rate, Hz.
        frame_hz: f64,
        /// Lowest elevation, degrees.
        elevation_min_deg: f64,
        /// Highest elevation, degrees.
        elevation_max_deg: f64,
        /// Maximum range, metres.
        max_range_m: f64,
    },
}

const fn hdl64e_table() -> [f64; 64] {
    let mut t = [0.0; 64];
    let mut k = 0;
    while k < 32 {
        t[k] = 2.0 - k as f64 / 3.0;
        t[32 + k] = -8.83 - 0.5 * k as f64;
        k += 1;
    }
    t
}

/// Beam elevations of the HDL-64E (degrees, ring 0 on top), as in the KITTI set-up.
pub static HDL64E_ELEVATIONS_DEG: [f64; 64] = hdl64e_table();

/// Sensor height of the KITTI car's HDL-64E above the road, metres.
pub const KITTI_SENSOR_HEIGHT_M: f64 = 1.73;

impl Pattern {
    /// The HDL-64E with KITTI's geometry (see the crate docs).
    pub fn kitti_hdl64e() -> Pattern {
        Pattern::Spinning {
            elevations_deg: &HDL64E_ELEVATIONS_DEG,
            azimuth_steps: 2000,
            max_range_m: 120.0,
        }
    }

    /// The Livox Mid-360 (see the crate docs).
    pub fn livox_mid360() -> Pattern {
        Pattern::NonRepetitive {
            points_per_s: 200_000.0,
            frame_hz: 10.0,
            elevation_min_deg: -7.0,
            elevation_max_deg: 52.0,
            max_range_m: 70.0,
        }
    }

    /// Maximum range, metres.
    pub fn max_range_m(&self) -> f64 {
        match *self {
            Pattern::Spinning { max_range_m, .. } | Pattern::NonRepetitive { max_range_m, .. } => {
                max_range_m
            }
        }
    }

    /// Rays of frame `frame`: unit directions in the sensor frame and the ring (beam) index
    /// (the laser index 0–3 for the non-repetitive pattern).
    pub fn rays(&self, frame: u64) -> Vec<([f32; 3], u16)> {
        let dir = |az: f64, el: f64| {
            let (se, ce) = el.sin_cos();
            let (sa, ca) = az.sin_cos();
            [(ce * ca) as f32, (ce * sa) as f32, se as f32]
        };
        match *self {
            Pattern::Spinning {
                elevations_deg,
                azimuth_steps,
                ..
            } => {
                let mut v = Vec::with_capacity(elevations_deg.len() * azimuth_steps);
                for a in 0..azimuth_steps {
                    let az = std::f64::consts::TAU * a as f64 / azimuth_steps as f64;
                    for (ring, el) in elevations_deg.iter().enumerate() {
                        v.push((dir(az, el.to_radians()), ring as u16));
                    }
                }
                v
            }
            Pattern::NonRepetitive {
                points_per_s,
                frame_hz,
                elevation_min_deg,
                elevation_max_deg,
                ..
            } => {
                let n = (points_per_s / frame_hz).round().max(1.0) as u64;
                let (lo, hi) = (
                    elevation_min_deg.to_radians(),
                    elevation_max_deg.to_radians(),
                );
                let f_el = frame_hz * 97.0 * std::f64::consts::SQRT_2;
                (0..n)
                    .map(|k| {
                        let laser = k % 4;
                        let tau = (frame * n + k) as f64 / points_per_s;
                        let az =
                            std::f64::consts::TAU * (tau * frame_hz * 1.0 + laser as f64 * 0.25);
                        let ph = (tau * f_el + laser as f64 * 0.31).fract();
                        let tri = if ph < 0.5 { 2.0 * ph } else { 2.0 - 2.0 * ph };
                        (dir(az, lo + (hi - lo) * tri), laser as u16)
                    })
                    .collect()
            }
        }
    }
}

/// Range noise and dropouts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Standard deviation of the range noise, metres (HDL-64E: < 2 cm).
    pub range_sigma_m: f64,
    /// Dropout probability near the sensor.
    pub dropout: f64,
    /// Extra dropout probability at maximum range (grows with range²).
    pub dropout_at_max_range: f64,
    /// Dropout probability on water.
    pub water_dropout: f64,
    /// Returns nearer than this are dropped (the vehicle), metres.
    pub min_range_m: f64,
    /// Scale of the loose ground layer ([`world3d::Material::roughness_m`]): 1 as the
    /// materials state, 0 for exact analytic surfaces.
    pub roughness_scale: f64,
    /// Relative standard deviation of the intensity within one material.
    pub intensity_spread: f64,
}

impl Default for Noise {
    fn default() -> Self {
        Noise {
            range_sigma_m: 0.02,
            dropout: 0.02,
            dropout_at_max_range: 0.3,
            water_dropout: 0.9,
            min_range_m: 2.5,
            roughness_scale: 1.0,
            intensity_spread: INTENSITY_SPREAD,
        }
    }
}

impl Noise {
    /// No noise and no dropouts (for exact tests); minimum range 0.
    pub fn none() -> Noise {
        Noise {
            range_sigma_m: 0.0,
            dropout: 0.0,
            dropout_at_max_range: 0.0,
            water_dropout: 0.0,
            min_range_m: 0.0,
            roughness_scale: 0.0,
            intensity_spread: 0.0,
        }
    }
}

/// A simulated scan (sensor frame).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scan {
    /// Points `[x, y, z]`, metres, sensor frame.
    pub points: Vec<[f32; 3]>,
    /// Reflectance in [0, 1].
    pub intensity: Vec<f32>,
    /// Ring (beam) index of each point.
    pub ring: Vec<u16>,
    /// Surface material of each point.
    pub material: Vec<Material>,
    /// Ground-truth label of each point.
    pub label: Vec<Label>,
    /// Rays cast (points + misses + dropouts).
    pub rays: usize,
}

impl Scan {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the scan is empty.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The points as `terrain::Point`s (for the terrain pipeline).
    pub fn terrain_points(&self) -> Vec<terrain::Point> {
        self.points
            .iter()
            .zip(&self.intensity)
            .map(|(p, &i)| terrain::Point::new(p[0].into(), p[1].into(), p[2].into(), i))
            .collect()
    }
}

/// A sensor pose in the world: position and yaw (x forward, z up; roll and pitch 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorPose {
    /// Position `[x, y, z]`, metres, world frame.
    pub position_m: [f64; 3],
    /// Heading, radians, counter-clockwise from the world x axis.
    pub yaw_rad: f64,
}

/// A LiDAR in a world: the acceleration grid and the pattern.
#[derive(Debug, Clone)]
pub struct Lidar {
    grid: Grid,
    /// The rays of a repeating pattern, computed once.
    fixed_rays: Option<Vec<([f32; 3], u16)>>,
    /// A spinning pattern's beams by ascending elevation (the slot order of
    /// [`Grid::cast_column`]); `None` casts ray by ray.
    column_order: Option<Vec<u8>>,
    /// Scan pattern.
    pub pattern: Pattern,
    /// Noise model.
    pub noise: Noise,
}

/// One return of one ray.
#[derive(Clone, Copy)]
struct Return {
    p: [f32; 3],
    intensity: f32,
    ring: u16,
    material: Material,
}

#[inline]
fn splitmix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

#[inline]
fn unit(x: u64) -> f32 {
    (x >> 40) as f32 / (1u64 << 24) as f32
}

/// Default relative standard deviation of the intensity within one material (see
/// [`Noise::intensity_spread`]).
pub const INTENSITY_SPREAD: f64 = 0.3;

/// Default acceleration-grid cell, metres. Measured over the Bautzen world
/// (`cargo run --release -p lidar --example scan_timing`, docs/results/sensor.md): CPU time
/// per HDL-64E scan falls from 2 m to 4 m cells (fewer cells crossed per ray) and is flat
/// beyond (more primitives tested per cell).
pub const GRID_CELL_M: f64 = 4.0;

/// The beams of a spinning pattern by ascending elevation, when it has at most
/// [`grid::COLUMN_MAX_RAYS`] beams of finite elevation (else `None`: ray by ray).
fn column_order(pattern: &Pattern) -> Option<Vec<u8>> {
    let Pattern::Spinning { elevations_deg, .. } = *pattern else {
        return None;
    };
    if elevations_deg.is_empty()
        || elevations_deg.len() > grid::COLUMN_MAX_RAYS
        || elevations_deg.iter().any(|e| !e.is_finite())
    {
        return None;
    }
    let mut order: Vec<u8> = (0..elevations_deg.len() as u8).collect();
    order.sort_by(|&a, &b| elevations_deg[a as usize].total_cmp(&elevations_deg[b as usize]));
    Some(order)
}

impl Lidar {
    /// A LiDAR in `world` (builds the grid: O(primitives)).
    pub fn new(world: &World3d, pattern: Pattern, noise: Noise) -> Lidar {
        Lidar::with_grid_cell(world, pattern, noise, GRID_CELL_M)
    }

    /// As [`Lidar::new`] with grid cells of `cell_m` metres.
    pub fn with_grid_cell(world: &World3d, pattern: Pattern, noise: Noise, cell_m: f64) -> Lidar {
        let fixed_rays = matches!(pattern, Pattern::Spinning { .. }).then(|| pattern.rays(0));
        Lidar {
            grid: Grid::new(world, cell_m),
            fixed_rays,
            column_order: column_order(&pattern),
            pattern,
            noise,
        }
    }

    /// The acceleration grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Casts frame `frame` from `pose`; `seed` drives noise and dropouts. Parallel over rays
    /// (rayon); deterministic for equal inputs. A spinning pattern of at most
    /// [`grid::COLUMN_MAX_RAYS`] beams is cast one azimuth column at a time
    /// ([`Grid::cast_column`]), any other ray by ray ([`Grid::cast`]).
    pub fn scan(&self, pose: &SensorPose, frame: u64, seed: u64) -> Scan {
        let frame_rays;
        let rays = match &self.fixed_rays {
            Some(r) => r,
            None => {
                frame_rays = self.pattern.rays(frame);
                &frame_rays
            }
        };
        let (s, c) = (pose.yaw_rad.sin() as f32, pose.yaw_rad.cos() as f32);
        let o = pose.position_m.map(|v| v as f32);
        let max_r = self.pattern.max_range_m() as f32;
        let base = splitmix(seed ^ splitmix(frame));
        let rotate = |ds: [f32; 3]| [c * ds[0] - s * ds[1], s * ds[0] + c * ds[1], ds[2]];
        let results: Vec<Option<Return>> = match &self.column_order {
            Some(order)
                if self.fixed_rays.is_some()
                    && !order.is_empty()
                    && rays.len() % order.len() == 0 =>
            {
                let nb = order.len();
                let mut results: Vec<Option<Return>> = vec![None; rays.len()];
                results
                    .par_chunks_mut(nb)
                    .zip(rays.par_chunks(nb))
                    .enumerate()
                    .with_min_len(16)
                    .for_each_init(
                        || (grid::ColumnScratch::default(), Vec::new(), Vec::new()),
                        |(scratch, dirs, hits), (col, (out, chunk))| {
                            dirs.clear();
                            dirs.extend(chunk.iter().map(|&(ds, _)| rotate(ds)));
                            hits.clear();
                            hits.resize(nb, None);
                            self.grid
                                .cast_column(o, dirs, order, 1e-3, max_r, scratch, hits);
                            for (j, slot) in out.iter_mut().enumerate() {
                                let (ds, ring) = chunk[j];
                                *slot = hits[j].and_then(|h| {
                                    self.ret(base, col * nb + j, ds, ring, dirs[j], h, max_r)
                                });
                            }
                        },
                    );
                results
            }
            _ => rays
                .par_iter()
                .enumerate()
                .with_min_len(2048)
                .map(|(k, &(ds, ring))| {
                    let d = rotate(ds);
                    let hit = self.grid.cast(o, d, 1e-3, max_r)?;
                    self.ret(base, k, ds, ring, d, hit, max_r)
                })
                .collect(),
        };
        let mut out = Scan {
            rays: rays.len(),
            ..Scan::default()
        };
        let n = results.iter().flatten().count();
        out.points.reserve(n);
        out.intensity.reserve(n);
        out.ring.reserve(n);
        out.material.reserve(n);
        out.label.reserve(n);
        for r in results.into_iter().flatten() {
            out.points.push(r.p);
            out.intensity.push(r.intensity);
            out.ring.push(r.ring);
            out.material.push(r.material);
            out.label.push(r.material.label());
        }
        out
    }

    /// The return of ray `k` (sensor-frame direction `ds`, world direction `d`) that hit
    /// `hit`: dropouts, range noise, the loose ground layer, intensity.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn ret(
        &self,
        base: u64,
        k: usize,
        ds: [f32; 3],
        ring: u16,
        d: [f32; 3],
        hit: Hit,
        max_r: f32,
    ) -> Option<Return> {
        let nz = self.noise;
        let r0 = splitmix(base ^ (k as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93));
        let r1 = splitmix(r0);
        let r2 = splitmix(r1);
        let r3 = splitmix(r2);
        let frac = hit.t_m / max_r;
        let mut p_drop = nz.dropout + nz.dropout_at_max_range * f64::from(frac * frac);
        if hit.material == Material::Water {
            p_drop = p_drop.max(nz.water_dropout);
        }
        if f64::from(unit(r0)) < p_drop {
            return None;
        }
        // Box–Muller: two independent normal draws, for the range and the intensity.
        let (u1, u2) = (unit(r1).max(1e-7), unit(r2));
        let rad = (-2.0 * u1.ln()).sqrt();
        let (sin2, cos2) = (std::f32::consts::TAU * u2).sin_cos();
        let (g, g2) = (rad * cos2, rad * sin2);
        // A loose ground layer (grass blades, clods) returns from anywhere between the
        // soil and its top: the ray stops earlier by height / |d_z|.
        let rough = hit.material.roughness_m() * nz.roughness_scale as f32;
        let t_hit = if rough > 0.0 && hit.normal[2] > 0.9 && d[2] < -1e-3 {
            (hit.t_m - rough * unit(r3) / -d[2]).max(0.5 * hit.t_m)
        } else {
            hit.t_m
        };
        let r = t_hit + nz.range_sigma_m as f32 * g;
        if r < nz.min_range_m as f32 || r >= max_r {
            return None;
        }
        let cos = (hit.normal[0] * d[0] + hit.normal[1] * d[1] + hit.normal[2] * d[2]).abs();
        // KITTI intensities depend little on incidence (a mild falloff) and vary
        // much within a surface class (texture, wetness, paint): a multiplicative
        // spread of 30 % (the road ahead in KITTI seq 00 spans 0.07–0.34 around its
        // median 0.26, 10–90 %).
        let refl = (hit.material.reflectance()
            * (0.8 + 0.2 * cos)
            * (1.0 + nz.intensity_spread as f32 * g2))
            .clamp(0.0, 1.0);
        Some(Return {
            p: [ds[0] * r, ds[1] * r, ds[2] * r],
            intensity: refl,
            ring,
            material: hit.material,
        })
    }
}

#[cfg(test)]
mod tests;
