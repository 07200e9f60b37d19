//! Trajectory metrics exactly as [evo](https://github.com/MichaelGrupp/evo) computes them.
//!
//! * Readers for the TUM (`t x y z qx qy qz qw`), KITTI (12 numbers: the row-major 3×4 pose)
//!   and EuRoC ground-truth CSV (`t_ns, x, y, z, qw, qx, qy, qz, …`) formats, and a TUM writer.
//! * Timestamp association as `evo.core.sync.associate_trajectories` (nearest stamp of the
//!   shorter trajectory in the longer one, binary search on sorted stamps, linear search
//!   otherwise, `max_diff` inclusive, default 0.01 s, offset applied to the second trajectory).
//! * Umeyama alignment (SE(3), Sim(3), scale only) of the estimate onto the reference.
//! * APE and RPE of the translation part with evo's statistics (`rmse`, `mean`, `median`,
//!   `std` (population), `min`, `max`, `sse`).
//!
//! Written here rather than taken from a crate because no Rust crate reproduces evo's exact
//! association and statistics, and matching evo to 1e-6 is the acceptance test.

use crate::{Error, Result};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A sequence of SE(3) poses with optional timestamps (KITTI files have none).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// Timestamps in seconds, one per pose, or empty for a path without time (KITTI).
    pub stamps_s: Vec<f64>,
    /// Positions in metres.
    pub positions_m: Vec<Vector3<f64>>,
    /// Orientations as rotation matrices (body to world).
    pub rotations: Vec<Matrix3<f64>>,
}

impl Trajectory {
    /// Number of poses.
    pub fn len(&self) -> usize {
        self.positions_m.len()
    }

    /// Whether the trajectory has no pose.
    pub fn is_empty(&self) -> bool {
        self.positions_m.is_empty()
    }

    /// Whether every pose carries a timestamp.
    pub fn has_stamps(&self) -> bool {
        !self.stamps_s.is_empty() && self.stamps_s.len() == self.positions_m.len()
    }

    /// Build a planar trajectory from SE(2) poses (z = 0, rotation about z) with the given
    /// stamps (seconds; pass an empty vector for none).
    pub fn from_se2(stamps_s: Vec<f64>, poses: &[alc_types::Pose2]) -> Self {
        let positions_m = poses
            .iter()
            .map(|p| Vector3::new(p.x_m, p.y_m, 0.0))
            .collect();
        let rotations = poses
            .iter()
            .map(|p| {
                let (s, c) = p.yaw_rad.sin_cos();
                Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
            })
            .collect();
        Self {
            stamps_s,
            positions_m,
            rotations,
        }
    }

    /// Keep only the poses at `ids` (in that order).
    pub fn reduce_to_ids(&self, ids: &[usize]) -> Self {
        Self {
            stamps_s: if self.has_stamps() {
                ids.iter().map(|&i| self.stamps_s[i]).collect()
            } else {
                Vec::new()
            },
            positions_m: ids.iter().map(|&i| self.positions_m[i]).collect(),
            rotations: ids.iter().map(|&i| self.rotations[i]).collect(),
        }
    }

    /// Apply `p ↦ s·R·p + t` to every position and `R·Rᵢ` to every orientation.
    pub fn transform(&mut self, r: &Matrix3<f64>, t: &Vector3<f64>, s: f64) {
        for p in &mut self.positions_m {
            *p = r * (*p * s) + t;
        }
        for q in &mut self.rotations {
            *q = r * *q;
        }
    }

    /// Path length in metres (sum of distances between consecutive positions).
    pub fn path_length_m(&self) -> f64 {
        self.positions_m
            .windows(2)
            .map(|w| (w[1] - w[0]).norm())
            .sum()
    }
}

/// Rotation matrix of a quaternion `[w, x, y, z]`, normalised first, computed as
/// `transformations.quaternion_matrix` does (identity for a near-zero quaternion).
pub fn quat_to_matrix(q_wxyz: [f64; 4]) -> Matrix3<f64> {
    let n: f64 = q_wxyz.iter().map(|v| v * v).sum();
    if n < f64::EPSILON * 4.0 {
        return Matrix3::identity();
    }
    let k = (2.0 / n).sqrt();
    let q = [q_wxyz[0] * k, q_wxyz[1] * k, q_wxyz[2] * k, q_wxyz[3] * k];
    let o = |i: usize, j: usize| q[i] * q[j];
    Matrix3::new(
        1.0 - o(2, 2) - o(3, 3),
        o(1, 2) - o(3, 0),
        o(1, 3) + o(2, 0),
        o(1, 2) + o(3, 0),
        1.0 - o(1, 1) - o(3, 3),
        o(2, 3) - o(1, 0),
        o(1, 3) - o(2, 0),
        o(2, 3) + o(1, 0),
        1.0 - o(1, 1) - o(2, 2),
    )
}

/// Quaternion `[w, x, y, z]` (w ≥ 0) of a rotation matrix.
pub fn matrix_to_quat(r: &Matrix3<f64>) -> [f64; 4] {
    let rot = nalgebra::Rotation3::from_matrix_unchecked(*r);
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&rot);
    let mut out = [q.w, q.i, q.j, q.k];
    if out[0] < 0.0 {
        out.iter_mut().for_each(|v| *v = -*v);
    }
    out
}

/// Trajectory file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// `timestamp tx ty tz qx qy qz qw`, space separated, `#` comments.
    Tum,
    /// 12 numbers per line: the row-major 3×4 pose matrix, no timestamps.
    Kitti,
    /// EuRoC ground-truth CSV: `timestamp_ns, px, py, pz, qw, qx, qy, qz, …`.
    Euroc,
}

fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let text = String::from_utf8(bytes).map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        line: 0,
        msg: format!("not UTF-8 text ({e})"),
    })?;
    Ok(text.strip_prefix('\u{feff}').unwrap_or(&text).to_string())
}

/// Parse the numeric rows of a delimited text: lines starting with `#` and blank lines are
/// skipped; each row yields `(line_number, values)`.
fn parse_rows(
    path: &Path,
    text: &str,
    csv: bool,
    min_cols: usize,
    max_cols: Option<usize>,
) -> Result<Vec<(usize, Vec<f64>)>> {
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let trimmed = line.trim();
        if trimmed.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = if csv {
            trimmed.split(',').map(str::trim).collect()
        } else {
            trimmed.split_whitespace().collect()
        };
        let bad_count = fields.len() < min_cols || max_cols.is_some_and(|m| fields.len() != m);
        if bad_count {
            let want = match max_cols {
                Some(m) => format!("{m}"),
                None => format!("at least {min_cols}"),
            };
            return Err(Error::Parse {
                path: path.to_path_buf(),
                line: line_no,
                msg: format!("expected {want} values, found {}", fields.len()),
            });
        }
        let mut vals = Vec::with_capacity(fields.len());
        for (c, f) in fields.iter().enumerate() {
            let v: f64 = f.parse().map_err(|_| Error::Parse {
                path: path.to_path_buf(),
                line: line_no,
                msg: format!("column {}: `{f}` is not a number", c + 1),
            })?;
            if !v.is_finite() {
                return Err(Error::Parse {
                    path: path.to_path_buf(),
                    line: line_no,
                    msg: format!("column {}: `{f}` is not finite", c + 1),
                });
            }
            vals.push(v);
        }
        rows.push((line_no, vals));
    }
    if rows.is_empty() {
        return Err(Error::Parse {
            path: path.to_path_buf(),
            line: 0,
            msg: "no pose in the file".into(),
        });
    }
    Ok(rows)
}

/// Parse TUM text (`t x y z qx qy qz qw`); `path` names the source in errors.
pub fn parse_tum(path: &Path, text: &str) -> Result<Trajectory> {
    let rows = parse_rows(path, text, false, 8, Some(8))?;
    let mut t = Trajectory::default();
    for (_, r) in rows {
        t.stamps_s.push(r[0]);
        t.positions_m.push(Vector3::new(r[1], r[2], r[3]));
        t.rotations.push(quat_to_matrix([r[7], r[4], r[5], r[6]]));
    }
    Ok(t)
}

/// Parse KITTI text (12 values per line, row-major 3×4 `[R | t]`).
pub fn parse_kitti(path: &Path, text: &str) -> Result<Trajectory> {
    let rows = parse_rows(path, text, false, 12, Some(12))?;
    let mut t = Trajectory::default();
    for (_, r) in rows {
        t.positions_m.push(Vector3::new(r[3], r[7], r[11]));
        t.rotations.push(Matrix3::new(
            r[0], r[1], r[2], r[4], r[5], r[6], r[8], r[9], r[10],
        ));
    }
    Ok(t)
}

/// Parse EuRoC CSV text (`timestamp_ns, px, py, pz, qw, qx, qy, qz, …`; stamps ÷ 1e9).
pub fn parse_euroc(path: &Path, text: &str) -> Result<Trajectory> {
    let rows = parse_rows(path, text, true, 8, None)?;
    let mut t = Trajectory::default();
    for (_, r) in rows {
        t.stamps_s.push(r[0] / 1e9);
        t.positions_m.push(Vector3::new(r[1], r[2], r[3]));
        t.rotations.push(quat_to_matrix([r[4], r[5], r[6], r[7]]));
    }
    Ok(t)
}

/// Read a TUM trajectory file.
pub fn read_tum(path: impl AsRef<Path>) -> Result<Trajectory> {
    let p = path.as_ref();
    parse_tum(p, &read_text(p)?)
}

/// Read a KITTI pose file.
pub fn read_kitti(path: impl AsRef<Path>) -> Result<Trajectory> {
    let p = path.as_ref();
    parse_kitti(p, &read_text(p)?)
}

/// Read a EuRoC ground-truth CSV file.
pub fn read_euroc(path: impl AsRef<Path>) -> Result<Trajectory> {
    let p = path.as_ref();
    parse_euroc(p, &read_text(p)?)
}

/// Read a file in the given format.
pub fn read(path: impl AsRef<Path>, format: Format) -> Result<Trajectory> {
    match format {
        Format::Tum => read_tum(path),
        Format::Kitti => read_kitti(path),
        Format::Euroc => read_euroc(path),
    }
}

/// Format a trajectory as TUM text (stamps required; 9 decimals for time, full precision
/// (`{:e}`-free shortest round-trip) for the pose values).
pub fn to_tum_string(traj: &Trajectory) -> Result<String> {
    if !traj.has_stamps() {
        return Err(Error::Invalid(
            "a TUM file needs a timestamp per pose".into(),
        ));
    }
    let mut s = String::with_capacity(traj.len() * 96);
    s.push_str("# timestamp tx ty tz qx qy qz qw\n");
    for i in 0..traj.len() {
        let p = traj.positions_m[i];
        let q = matrix_to_quat(&traj.rotations[i]);
        s.push_str(&format!(
            "{} {} {} {} {} {} {} {}\n",
            traj.stamps_s[i], p.x, p.y, p.z, q[1], q[2], q[3], q[0]
        ));
    }
    Ok(s)
}

/// Write a trajectory as a TUM file.
pub fn write_tum(path: impl AsRef<Path>, traj: &Trajectory) -> Result<()> {
    let p = path.as_ref();
    std::fs::write(p, to_tum_string(traj)?).map_err(|source| Error::Io {
        path: p.to_path_buf(),
        source,
    })
}

/// Indices of matching stamps, as `evo.core.sync.matching_time_indices`: for each stamp of
/// `stamps_1`, the nearest stamp of `stamps_2 + offset_2` if within `max_diff` (inclusive).
pub fn matching_time_indices(
    stamps_1: &[f64],
    stamps_2: &[f64],
    max_diff: f64,
    offset_2: f64,
) -> (Vec<usize>, Vec<usize>) {
    let s2: Vec<f64> = stamps_2.iter().map(|s| s + offset_2).collect();
    let mut m1 = Vec::new();
    let mut m2 = Vec::new();
    if s2.is_empty() {
        return (m1, m2);
    }
    let sorted = s2.windows(2).all(|w| w[1] - w[0] >= 0.0);
    if !sorted {
        for (i1, &t1) in stamps_1.iter().enumerate() {
            // np.argmin: first index of the minimum.
            let mut best = 0;
            let mut best_d = f64::INFINITY;
            for (i2, &t2) in s2.iter().enumerate() {
                let d = (t2 - t1).abs();
                if d < best_d {
                    best_d = d;
                    best = i2;
                }
            }
            if best_d <= max_diff {
                m1.push(i1);
                m2.push(best);
            }
        }
        return (m1, m2);
    }
    let n = s2.len();
    for (i1, &t1) in stamps_1.iter().enumerate() {
        if t1 < s2[0] - max_diff || t1 > s2[n - 1] + max_diff {
            continue;
        }
        // np.searchsorted(side="right"): first index with s2[i] > t1.
        let mut idx = s2.partition_point(|&v| v <= t1);
        if idx >= n {
            idx = n - 1;
        }
        let diff_ub = s2[idx] - t1;
        let diff_lb = if idx > 0 {
            t1 - s2[idx - 1]
        } else {
            f64::INFINITY
        };
        let best = if diff_ub <= max_diff && diff_ub < diff_lb {
            idx
        } else if diff_lb <= max_diff && diff_lb <= diff_ub {
            idx - 1
        } else {
            continue;
        };
        m1.push(i1);
        m2.push(best);
    }
    (m1, m2)
}

/// Associate two stamped trajectories as `evo.core.sync.associate_trajectories` does
/// (nearest-time matching starting from the one with fewer poses). Returns the synchronised
/// copies `(traj_1, traj_2)` with equal lengths.
pub fn associate(
    traj_1: &Trajectory,
    traj_2: &Trajectory,
    max_diff_s: f64,
    offset_2_s: f64,
) -> Result<(Trajectory, Trajectory)> {
    if !traj_1.has_stamps() || !traj_2.has_stamps() {
        return Err(Error::Invalid(
            "timestamp association needs stamped trajectories (TUM or EuRoC)".into(),
        ));
    }
    let second_longer = traj_2.len() > traj_1.len();
    let (short, long) = if second_longer {
        (traj_1, traj_2)
    } else {
        (traj_2, traj_1)
    };
    let off = if second_longer {
        offset_2_s
    } else {
        -offset_2_s
    };
    let (ms, ml) = matching_time_indices(&short.stamps_s, &long.stamps_s, max_diff_s, off);
    if ms.is_empty() {
        return Err(Error::Invalid(format!(
            "found no matching timestamps between the trajectories with max. time diff \
             {max_diff_s} s and time offset {offset_2_s} s"
        )));
    }
    let short_r = short.reduce_to_ids(&ms);
    let long_r = long.reduce_to_ids(&ml);
    Ok(if second_longer {
        (short_r, long_r)
    } else {
        (long_r, short_r)
    })
}

/// Alignment of the estimate onto the reference before computing errors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Align {
    /// No alignment (evo's default).
    #[default]
    None,
    /// Rigid SE(3) Umeyama alignment (`evo_ape -a`).
    Se3,
    /// Similarity Sim(3) Umeyama alignment (`evo_ape -a -s`).
    Sim3,
    /// Scale correction only (`evo_ape -s`).
    Scale,
}

/// Result of [`umeyama`]: `y ≈ scale · rotation · x + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Umeyama {
    /// Rotation.
    pub rotation: Matrix3<f64>,
    /// Translation, metres.
    pub translation: Vector3<f64>,
    /// Scale (1 without scale estimation).
    pub scale: f64,
}

/// Least-squares similarity between two registered point sets (Umeyama 1991), as
/// `evo.core.geometry.umeyama_alignment`: `y ≈ c·R·x + t`.
pub fn umeyama(x: &[Vector3<f64>], y: &[Vector3<f64>], with_scale: bool) -> Result<Umeyama> {
    if x.len() != y.len() || x.is_empty() {
        return Err(Error::Invalid(format!(
            "Umeyama alignment needs two equally long, non-empty point sets (got {} and {})",
            x.len(),
            y.len()
        )));
    }
    let n = x.len() as f64;
    let mean_x = x.iter().fold(Vector3::zeros(), |a, p| a + p) / n;
    let mean_y = y.iter().fold(Vector3::zeros(), |a, p| a + p) / n;
    let sigma_x = x.iter().map(|p| (p - mean_x).norm_squared()).sum::<f64>() / n;
    let mut outer = Matrix3::zeros();
    for (px, py) in x.iter().zip(y) {
        outer += (py - mean_y) * (px - mean_x).transpose();
    }
    let cov = outer / n;
    let svd = cov.svd(true, true);
    let (u, vt) = match (svd.u, svd.v_t) {
        (Some(u), Some(v)) => (u, v),
        _ => return Err(Error::Invalid("SVD failed in Umeyama alignment".into())),
    };
    let d = svd.singular_values;
    let nonzero = d.iter().filter(|&&v| v > f64::EPSILON).count();
    if nonzero < 2 {
        return Err(Error::Invalid(
            "degenerate covariance rank, Umeyama alignment is not possible".into(),
        ));
    }
    let mut s = Matrix3::identity();
    if u.determinant() * vt.determinant() < 0.0 {
        s[(2, 2)] = -1.0;
    }
    let r = u * s * vt;
    let c = if with_scale {
        (d[0] * s[(0, 0)] + d[1] * s[(1, 1)] + d[2] * s[(2, 2)]) / sigma_x
    } else {
        1.0
    };
    let t = mean_y - r * mean_x * c;
    Ok(Umeyama {
        rotation: r,
        translation: t,
        scale: c,
    })
}

/// Align `est` onto `reference` in place, as `PoseTrajectory3D.align` does; returns the
/// transformation used (identity for [`Align::None`]).
pub fn align(est: &mut Trajectory, reference: &Trajectory, how: Align) -> Result<Umeyama> {
    let ident = Umeyama {
        rotation: Matrix3::identity(),
        translation: Vector3::zeros(),
        scale: 1.0,
    };
    match how {
        Align::None => Ok(ident),
        Align::Se3 | Align::Sim3 | Align::Scale => {
            let with_scale = how != Align::Se3;
            let u = umeyama(&est.positions_m, &reference.positions_m, with_scale)?;
            if how == Align::Scale {
                est.transform(&Matrix3::identity(), &Vector3::zeros(), u.scale);
                Ok(Umeyama {
                    scale: u.scale,
                    ..ident
                })
            } else {
                est.transform(&u.rotation, &u.translation, u.scale);
                Ok(u)
            }
        }
    }
}

/// Error statistics as evo reports them (population standard deviation, numpy's median).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Stats {
    /// Root mean square error.
    pub rmse: f64,
    /// Mean error.
    pub mean: f64,
    /// Median error (mean of the two middle values for an even count).
    pub median: f64,
    /// Population standard deviation.
    pub std: f64,
    /// Smallest error.
    pub min: f64,
    /// Largest error.
    pub max: f64,
    /// Sum of squared errors.
    pub sse: f64,
    /// Number of errors the statistics are over.
    pub count: usize,
}

/// Neumaier-compensated sum (stable for long error series).
fn sum(values: impl Iterator<Item = f64>) -> f64 {
    let mut s = 0.0f64;
    let mut c = 0.0f64;
    for v in values {
        let t = s + v;
        if s.abs() >= v.abs() {
            c += (s - t) + v;
        } else {
            c += (v - t) + s;
        }
        s = t;
    }
    s + c
}

impl Stats {
    /// Statistics of a series of errors; all zeros (count 0) for an empty series.
    pub fn from_errors(errors: &[f64]) -> Self {
        if errors.is_empty() {
            return Self::default();
        }
        let n = errors.len() as f64;
        let sse = sum(errors.iter().map(|e| e * e));
        let mean = sum(errors.iter().copied()) / n;
        let var = sum(errors.iter().map(|e| (e - mean) * (e - mean))) / n;
        let mut sorted = errors.to_vec();
        sorted.sort_by(f64::total_cmp);
        let m = sorted.len();
        let median = if m % 2 == 1 {
            sorted[m / 2]
        } else {
            0.5 * (sorted[m / 2 - 1] + sorted[m / 2])
        };
        Self {
            rmse: (sse / n).sqrt(),
            mean,
            median,
            std: var.sqrt(),
            min: sorted[0],
            max: sorted[m - 1],
            sse,
            count: errors.len(),
        }
    }
}

/// Translation errors of two synchronised trajectories: `‖p_est,i − p_ref,i‖`.
pub fn ape_errors(reference: &Trajectory, est: &Trajectory) -> Result<Vec<f64>> {
    if reference.len() != est.len() {
        return Err(Error::Invalid(format!(
            "APE needs trajectories with the same number of poses ({} vs {})",
            reference.len(),
            est.len()
        )));
    }
    Ok(reference
        .positions_m
        .iter()
        .zip(&est.positions_m)
        .map(|(r, e)| (e - r).norm())
        .collect())
}

/// Translation part of the relative error for consecutive pairs `(i, i + delta)` (evo's
/// `--delta N --delta_unit f`): `‖trans((Qᵢ⁻¹Qⱼ)⁻¹ (Pᵢ⁻¹Pⱼ))‖`, Q the reference, P the estimate.
pub fn rpe_errors(reference: &Trajectory, est: &Trajectory, delta: usize) -> Result<Vec<f64>> {
    if reference.len() != est.len() {
        return Err(Error::Invalid(format!(
            "RPE needs trajectories with the same number of poses ({} vs {})",
            reference.len(),
            est.len()
        )));
    }
    if delta == 0 {
        return Err(Error::Invalid("RPE delta must be at least 1 frame".into()));
    }
    let rel = |t: &Trajectory, i: usize, j: usize| {
        let ri_t = t.rotations[i].transpose();
        (
            ri_t * t.rotations[j],
            ri_t * (t.positions_m[j] - t.positions_m[i]),
        )
    };
    let ids: Vec<usize> = (0..reference.len()).step_by(delta).collect();
    Ok(ids
        .windows(2)
        .map(|w| {
            let (rq, tq) = rel(reference, w[0], w[1]);
            let (_, tp) = rel(est, w[0], w[1]);
            (rq.transpose() * (tp - tq)).norm()
        })
        .collect())
}

/// Options of [`evaluate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EvalOptions {
    /// Alignment applied to the estimate.
    pub align: Align,
    /// Maximum stamp difference for association, seconds (evo `--t_max_diff`, 0.01).
    pub t_max_diff_s: f64,
    /// Offset added to the estimate's stamps, seconds (evo `--t_offset`, 0).
    pub t_offset_s: f64,
    /// RPE frame delta (evo `--delta`, 1).
    pub rpe_delta: usize,
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            align: Align::None,
            t_max_diff_s: 0.01,
            t_offset_s: 0.0,
            rpe_delta: 1,
        }
    }
}

/// APE and RPE of one estimate against a reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Poses matched by the association (or all poses for unstamped paths).
    pub matched_poses: usize,
    /// APE of the translation part, metres.
    pub ape: Stats,
    /// RPE of the translation part for the given delta, metres.
    pub rpe: Stats,
    /// Alignment used.
    pub align: Align,
    /// Scale of the alignment (1 without scale).
    pub scale: f64,
}

/// Synchronise (stamped inputs) or pair by index (unstamped, equal lengths required), as
/// evo's command-line tools do.
pub fn synchronise(
    reference: &Trajectory,
    est: &Trajectory,
    opts: &EvalOptions,
) -> Result<(Trajectory, Trajectory)> {
    if reference.has_stamps() && est.has_stamps() {
        associate(reference, est, opts.t_max_diff_s, opts.t_offset_s)
    } else if reference.len() == est.len() && !reference.is_empty() {
        Ok((reference.clone(), est.clone()))
    } else {
        Err(Error::Invalid(format!(
            "unstamped trajectories must have the same number of poses ({} vs {})",
            reference.len(),
            est.len()
        )))
    }
}

/// Associate, align, and compute APE and RPE (translation part) as `evo_ape`/`evo_rpe` do.
pub fn evaluate(
    reference: &Trajectory,
    est: &Trajectory,
    opts: &EvalOptions,
) -> Result<Evaluation> {
    let (r, mut e) = synchronise(reference, est, opts)?;
    let u = align(&mut e, &r, opts.align)?;
    let ape = Stats::from_errors(&ape_errors(&r, &e)?);
    let rpe = Stats::from_errors(&rpe_errors(&r, &e, opts.rpe_delta)?);
    Ok(Evaluation {
        matched_poses: r.len(),
        ape,
        rpe,
        align: opts.align,
        scale: u.scale,
    })
}

/// APE statistics (translation part) after association and alignment.
pub fn ape(reference: &Trajectory, est: &Trajectory, how: Align) -> Result<Stats> {
    let opts = EvalOptions {
        align: how,
        ..EvalOptions::default()
    };
    Ok(evaluate(reference, est, &opts)?.ape)
}

/// RPE statistics (translation part, consecutive frames `delta` apart) after association
/// and alignment.
pub fn rpe(reference: &Trajectory, est: &Trajectory, how: Align, delta: usize) -> Result<Stats> {
    let opts = EvalOptions {
        align: how,
        rpe_delta: delta,
        ..EvalOptions::default()
    };
    Ok(evaluate(reference, est, &opts)?.rpe)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("mem")
    }

    #[test]
    fn stats_match_numpy_conventions() {
        let s = Stats::from_errors(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.median, 2.5);
        assert!((s.mean - 2.5).abs() < 1e-15);
        assert!((s.std - 1.25f64.sqrt()).abs() < 1e-15);
        assert!((s.rmse - 7.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(s.sse, 30.0);
        assert_eq!((s.min, s.max, s.count), (1.0, 4.0, 4));
        assert_eq!(Stats::from_errors(&[]).count, 0);
    }

    #[test]
    fn association_picks_nearest_within_tolerance() {
        let a = [0.0, 1.0, 2.0, 3.0];
        let b = [0.004, 0.996, 2.02, 2.5, 3.01];
        let (m1, m2) = matching_time_indices(&a, &b, 0.01, 0.0);
        assert_eq!(m1, vec![0, 1, 3]);
        assert_eq!(m2, vec![0, 1, 4]);
        // Unsorted input falls back to the linear search with the same answer.
        let b2 = [0.996, 0.004, 2.02, 2.5, 3.01];
        let (m1, m2) = matching_time_indices(&a, &b2, 0.01, 0.0);
        assert_eq!(m1, vec![0, 1, 3]);
        assert_eq!(m2, vec![1, 0, 4]);
    }

    #[test]
    fn umeyama_recovers_a_similarity() {
        let x: Vec<Vector3<f64>> = (0..20)
            .map(|i| {
                let f = i as f64;
                Vector3::new(f.sin() * 3.0, f.cos() * 2.0 + f * 0.1, (f * 0.7).sin())
            })
            .collect();
        let r = *nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 1.1).matrix();
        let t = Vector3::new(1.0, -2.0, 0.5);
        let y: Vec<Vector3<f64>> = x.iter().map(|p| r * p * 2.5 + t).collect();
        let u = umeyama(&x, &y, true).unwrap();
        assert!((u.rotation - r).norm() < 1e-9);
        assert!((u.translation - t).norm() < 1e-9);
        assert!((u.scale - 2.5).abs() < 1e-9);
        assert!(umeyama(&x[..1], &y[..1], false).is_err());
    }

    #[test]
    fn readers_reject_bad_rows_with_line_numbers() {
        let e = parse_tum(p(), "# c\n0 1 2 3 0 0 0 1\n1 2 3\n").unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
        let e = parse_tum(p(), "0 1 2 3 0 0 0 nan\n").unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
        assert!(parse_tum(p(), "# only comments\n").is_err());
        assert!(parse_kitti(p(), "1 0 0 0 0 1 0 0 0 0 1\n").is_err());
        let k = parse_kitti(p(), "1 0 0 5 0 1 0 6 0 0 1 7\n").unwrap();
        assert_eq!(k.positions_m[0], Vector3::new(5.0, 6.0, 7.0));
        let e = parse_euroc(p(), "#h\n1000000000,1,2,3,1,0,0,0,9\n").unwrap();
        assert_eq!(e.stamps_s, vec![1.0]);
    }

    #[test]
    fn tum_round_trip_and_rpe_of_identical_is_zero() {
        let poses: Vec<alc_types::Pose2> = (0..10)
            .map(|i| alc_types::Pose2::new(i as f64, (i * i) as f64 * 0.1, 0.1 * i as f64))
            .collect();
        let t = Trajectory::from_se2((0..10).map(|i| i as f64).collect(), &poses);
        let text = to_tum_string(&t).unwrap();
        let back = parse_tum(p(), &text).unwrap();
        for i in 0..10 {
            assert!((back.positions_m[i] - t.positions_m[i]).norm() < 1e-12);
            assert!((back.rotations[i] - t.rotations[i]).norm() < 1e-12);
        }
        let ev = evaluate(&t, &back, &EvalOptions::default()).unwrap();
        assert_eq!(ev.matched_poses, 10);
        assert!(ev.ape.rmse < 1e-12 && ev.rpe.rmse < 1e-12);
    }
}
