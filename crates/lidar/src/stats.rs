//! Figures for comparing a simulated scan with a real one: range histogram, points per ring
//! and ground fraction. Real KITTI files carry no ring index, so [`hdl64e_ring`] assigns
//! each point the HDL-64E beam nearest to its elevation angle; the same is done for
//! simulated points so both sides are measured alike.

use crate::HDL64E_ELEVATIONS_DEG;

/// The HDL-64E ring (0 = top beam) whose elevation is nearest to the point's.
pub fn hdl64e_ring(p: [f32; 3]) -> usize {
    let el = f64::from(p[2])
        .atan2(f64::from(p[0]).hypot(f64::from(p[1])))
        .to_degrees();
    HDL64E_ELEVATIONS_DEG
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - el).abs().total_cmp(&(b.1 - el).abs()))
        .map_or(0, |(i, _)| i)
}

/// Summary figures of one scan.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanStats {
    /// Points.
    pub points: usize,
    /// Width of a range bin, metres.
    pub bin_m: f64,
    /// Points per range bin (horizontal range; the last bin holds everything beyond).
    pub range_hist: Vec<usize>,
    /// Points per HDL-64E ring (by elevation, see [`hdl64e_ring`]).
    pub points_per_ring: Vec<usize>,
    /// Fraction of points within 0.3 m of the road plane (`z < 0.3 − sensor height`).
    pub ground_fraction: f64,
    /// Median horizontal range, metres.
    pub median_range_m: f64,
}

/// The figures of `points` (sensor frame) for a sensor `sensor_height_m` above the road,
/// range bins of `bin_m` up to `max_m`.
pub fn scan_stats(points: &[[f32; 3]], sensor_height_m: f64, bin_m: f64, max_m: f64) -> ScanStats {
    let nbins = (max_m / bin_m).ceil().max(1.0) as usize;
    let mut range_hist = vec![0usize; nbins];
    let mut rings = vec![0usize; HDL64E_ELEVATIONS_DEG.len()];
    let mut ground = 0usize;
    let mut ranges: Vec<f64> = Vec::with_capacity(points.len());
    for p in points {
        let r = f64::from(p[0]).hypot(f64::from(p[1]));
        ranges.push(r);
        range_hist[((r / bin_m) as usize).min(nbins - 1)] += 1;
        rings[hdl64e_ring(*p)] += 1;
        if f64::from(p[2]) < 0.3 - sensor_height_m {
            ground += 1;
        }
    }
    ranges.sort_by(f64::total_cmp);
    let median_range_m = ranges.get(ranges.len() / 2).copied().unwrap_or(0.0);
    ScanStats {
        points: points.len(),
        bin_m,
        range_hist,
        points_per_ring: rings,
        ground_fraction: if points.is_empty() {
            0.0
        } else {
            ground as f64 / points.len() as f64
        },
        median_range_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rings_and_ground_of_known_points() {
        let top = [10.0f32, 0.0, (2.0f32.to_radians().tan() * 10.0)];
        assert_eq!(hdl64e_ring(top), 0);
        let low = [1.0f32, 0.0, -(24.33f32.to_radians().tan())];
        assert_eq!(hdl64e_ring(low), 63);
        let s = scan_stats(&[top, [5.0, 0.0, -1.7]], 1.73, 10.0, 80.0);
        assert_eq!(s.points, 2);
        assert_eq!(s.range_hist[0], 1);
        assert_eq!(s.range_hist[1], 1);
        assert!((s.ground_fraction - 0.5).abs() < 1e-12);
    }
}
