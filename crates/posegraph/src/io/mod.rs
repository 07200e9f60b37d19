//! Reading and writing pose graphs: g2o (`VERTEX_SE2`, `EDGE_SE2`, `VERTEX_SE3:QUAT`,
//! `EDGE_SE3:QUAT`, `FIX`) and TORO (`VERTEX2`, `EDGE2`, `VERTEX3`, `EDGE3`).
//!
//! Conventions (those of GTSAM's `readG2o`/`load2D`):
//! * g2o `EDGE_SE3:QUAT` information is the upper triangle of a 6×6 matrix in **[t, r]**
//!   order; it is permuted to our internal (GTSAM) **[r, t]** order on reading and back on
//!   writing. Quaternions are normalised on reading.
//! * g2o `EDGE_SE2` information: `I11 I12 I13 I22 I23 I33` (order x, y, θ). TORO `EDGE2`:
//!   `Ixx Ixy Iyy Iθθ Ixθ Iyθ`. TORO `EDGE3` information: upper triangle in
//!   `[x, y, z, roll, pitch, yaw]` order, treated like g2o's [t, r]; `VERTEX3`/`EDGE3`
//!   angles are roll, pitch, yaw with R = Rz(yaw)·Ry(pitch)·Rx(roll).
//! * A file with no vertex lines gets its initial guess by odometry chaining in file order
//!   (an unseen `id1` gets the identity, an unseen `id2` gets `X_id1 · Z`), exactly as
//!   `gtsam.readG2o` does. In a file that has vertex lines, an edge to an undeclared vertex is
//!   an error.
//! * Unknown line types (e.g. TORO `EQUIV`, landmark lines) are skipped and counted in
//!   [`ReadInfo::skipped`]; a known line with missing or non-numeric fields is an error naming
//!   the file and line.

use crate::graph::{check_information, PoseGraph, PoseGraph2, PoseGraph3};
use crate::kernel::RobustKernel;
use crate::lie::{LieGroup, Pose2, Pose3};
use crate::{Error, Result};
use nalgebra::{SMatrix, Vector3};
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::Path;

/// A pose graph read from a file: planar or 3-D.
#[derive(Debug, Clone)]
pub enum Dataset {
    /// SE(2) graph.
    Planar(PoseGraph2),
    /// SE(3) graph.
    Spatial(PoseGraph3),
}

impl Dataset {
    /// Number of poses.
    pub fn len(&self) -> usize {
        match self {
            Dataset::Planar(g) => g.len(),
            Dataset::Spatial(g) => g.len(),
        }
    }
    /// No poses.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Number of between factors.
    pub fn num_edges(&self) -> usize {
        match self {
            Dataset::Planar(g) => g.edges.len(),
            Dataset::Spatial(g) => g.edges.len(),
        }
    }
    /// Whether it is a 3-D graph.
    pub fn is_3d(&self) -> bool {
        matches!(self, Dataset::Spatial(_))
    }
}

/// What the reader saw besides the graph.
#[derive(Debug, Clone, Default)]
pub struct ReadInfo {
    /// Vertex lines read.
    pub vertices: usize,
    /// Edge lines read.
    pub edges: usize,
    /// Poses whose initial value came from odometry chaining (edge-only files).
    pub chained: bool,
    /// Skipped line tags and their counts.
    pub skipped: BTreeMap<String, usize>,
}

/// File format for writing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// g2o.
    G2o,
    /// TORO.
    Toro,
}

/// Read a g2o or TORO file (the line tags decide; both may be mixed as GTSAM allows).
pub fn read(path: impl AsRef<Path>) -> Result<(Dataset, ReadInfo)> {
    let path = path.as_ref();
    let text = std::fs::read(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    let text = String::from_utf8_lossy(&text);
    read_str(&text, &path.display().to_string())
}

/// The raw 2-D or 3-D parse, before graph building.
enum Dim {
    Unknown,
    Two,
    Three,
}

struct Ctx<'a> {
    file: &'a str,
    line: usize,
}

impl Ctx<'_> {
    fn err(&self, msg: impl Into<String>) -> Error {
        Error::Parse {
            file: self.file.to_string(),
            line: self.line,
            msg: msg.into(),
        }
    }
    fn num(&self, tok: &[&str], k: usize, tag: &str, need: usize) -> Result<f64> {
        let s = tok.get(k).ok_or_else(|| {
            self.err(format!(
                "{tag} needs {need} fields after the tag, found {}",
                tok.len().saturating_sub(1)
            ))
        })?;
        let v: f64 = s
            .parse()
            .map_err(|_| self.err(format!("{tag}: field {k} `{s}` is not a number")))?;
        if !v.is_finite() {
            return Err(Error::NonFinite(format!(
                "{}:{}: {tag}: field {k} is {s}",
                self.file, self.line
            )));
        }
        Ok(v)
    }
    fn id(&self, tok: &[&str], k: usize, tag: &str, need: usize) -> Result<u64> {
        let s = tok.get(k).ok_or_else(|| {
            self.err(format!(
                "{tag} needs {need} fields after the tag, found {}",
                tok.len().saturating_sub(1)
            ))
        })?;
        s.parse::<u64>()
            .map_err(|_| self.err(format!("{tag}: id `{s}` is not a non-negative integer")))
    }
    fn exact(&self, tok: &[&str], tag: &str, need: usize) -> Result<()> {
        if tok.len() - 1 != need {
            return Err(self.err(format!(
                "{tag} needs {need} fields after the tag, found {}",
                tok.len() - 1
            )));
        }
        Ok(())
    }
}

struct RawEdge<P, const D: usize> {
    a: u64,
    b: u64,
    z: P,
    info: SMatrix<f64, D, D>,
    line: usize,
}

/// Permutation between the file's [t, r] order and our internal [r, t] order (an involution).
fn swap_tr(m: &SMatrix<f64, 6, 6>) -> SMatrix<f64, 6, 6> {
    let p = [3usize, 4, 5, 0, 1, 2];
    SMatrix::<f64, 6, 6>::from_fn(|r, c| m[(p[r], p[c])])
}

fn upper_from(vals: &[f64]) -> SMatrix<f64, 6, 6> {
    let mut m = SMatrix::<f64, 6, 6>::zeros();
    let mut k = 0;
    for r in 0..6 {
        for c in r..6 {
            m[(r, c)] = vals[k];
            m[(c, r)] = vals[k];
            k += 1;
        }
    }
    m
}

/// Parse g2o/TORO text; `name` names the source in error messages.
pub fn read_str(text: &str, name: &str) -> Result<(Dataset, ReadInfo)> {
    let mut dim = Dim::Unknown;
    let mut info = ReadInfo::default();
    let mut v2: Vec<(u64, Pose2, usize)> = Vec::new();
    let mut v3: Vec<(u64, Pose3, usize)> = Vec::new();
    let mut e2: Vec<RawEdge<Pose2, 3>> = Vec::new();
    let mut e3: Vec<RawEdge<Pose3, 6>> = Vec::new();
    let mut fixed: Vec<(u64, usize)> = Vec::new();
    for (ln, raw) in text.lines().enumerate() {
        let cx = Ctx {
            file: name,
            line: ln + 1,
        };
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let tok: Vec<&str> = line.split_whitespace().collect();
        let tag = tok[0];
        let mut set_dim = |want3: bool| -> Result<()> {
            match (&dim, want3) {
                (Dim::Unknown, false) => dim = Dim::Two,
                (Dim::Unknown, true) => dim = Dim::Three,
                (Dim::Two, false) | (Dim::Three, true) => {}
                _ => {
                    return Err(cx.err(format!("{tag}: file mixes 2-D and 3-D lines")));
                }
            }
            Ok(())
        };
        match tag {
            "VERTEX_SE2" | "VERTEX2" => {
                set_dim(false)?;
                cx.exact(&tok, tag, 4)?;
                let id = cx.id(&tok, 1, tag, 4)?;
                let p = Pose2::new(
                    cx.num(&tok, 2, tag, 4)?,
                    cx.num(&tok, 3, tag, 4)?,
                    cx.num(&tok, 4, tag, 4)?,
                );
                v2.push((id, p, cx.line));
                info.vertices += 1;
            }
            "EDGE_SE2" | "EDGE2" => {
                set_dim(false)?;
                cx.exact(&tok, tag, 11)?;
                let a = cx.id(&tok, 1, tag, 11)?;
                let b = cx.id(&tok, 2, tag, 11)?;
                let mut v = [0.0; 9];
                for (k, x) in v.iter_mut().enumerate() {
                    *x = cx.num(&tok, 3 + k, tag, 11)?;
                }
                let z = Pose2::new(v[0], v[1], v[2]);
                let m = if tag == "EDGE_SE2" {
                    // I11 I12 I13 I22 I23 I33
                    SMatrix::<f64, 3, 3>::new(v[3], v[4], v[5], v[4], v[6], v[7], v[5], v[7], v[8])
                } else {
                    // TORO: Ixx Ixy Iyy Itt Ixt Iyt
                    SMatrix::<f64, 3, 3>::new(v[3], v[4], v[7], v[4], v[5], v[8], v[7], v[8], v[6])
                };
                check_information(&m, &format!("{name}:{}: {tag}", cx.line))?;
                e2.push(RawEdge {
                    a,
                    b,
                    z,
                    info: m,
                    line: cx.line,
                });
                info.edges += 1;
            }
            "VERTEX_SE3:QUAT" => {
                set_dim(true)?;
                cx.exact(&tok, tag, 8)?;
                let id = cx.id(&tok, 1, tag, 8)?;
                let mut v = [0.0; 7];
                for (k, x) in v.iter_mut().enumerate() {
                    *x = cx.num(&tok, 2 + k, tag, 8)?;
                }
                let qn = (v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]).sqrt();
                if qn < 1e-12 {
                    return Err(cx.err(format!("{tag}: zero quaternion")));
                }
                v3.push((
                    id,
                    Pose3::from_translation_quaternion(
                        [v[0], v[1], v[2]],
                        [v[3], v[4], v[5], v[6]],
                    ),
                    cx.line,
                ));
                info.vertices += 1;
            }
            "VERTEX3" => {
                set_dim(true)?;
                cx.exact(&tok, tag, 7)?;
                let id = cx.id(&tok, 1, tag, 7)?;
                let mut v = [0.0; 6];
                for (k, x) in v.iter_mut().enumerate() {
                    *x = cx.num(&tok, 2 + k, tag, 7)?;
                }
                v3.push((
                    id,
                    Pose3::from_translation_rpy([v[0], v[1], v[2]], v[3], v[4], v[5]),
                    cx.line,
                ));
                info.vertices += 1;
            }
            "EDGE_SE3:QUAT" | "EDGE3" => {
                set_dim(true)?;
                let nmeas = if tag == "EDGE3" { 6 } else { 7 };
                let need = 2 + nmeas + 21;
                cx.exact(&tok, tag, need)?;
                let a = cx.id(&tok, 1, tag, need)?;
                let b = cx.id(&tok, 2, tag, need)?;
                let mut v = vec![0.0; nmeas + 21];
                for (k, x) in v.iter_mut().enumerate() {
                    *x = cx.num(&tok, 3 + k, tag, need)?;
                }
                let z = if tag == "EDGE3" {
                    Pose3::from_translation_rpy([v[0], v[1], v[2]], v[3], v[4], v[5])
                } else {
                    let qn = (v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]).sqrt();
                    if qn < 1e-12 {
                        return Err(cx.err(format!("{tag}: zero quaternion")));
                    }
                    Pose3::from_translation_quaternion([v[0], v[1], v[2]], [v[3], v[4], v[5], v[6]])
                };
                let m = swap_tr(&upper_from(&v[nmeas..]));
                check_information(&m, &format!("{name}:{}: {tag}", cx.line))?;
                e3.push(RawEdge {
                    a,
                    b,
                    z,
                    info: m,
                    line: cx.line,
                });
                info.edges += 1;
            }
            "FIX" => {
                if tok.len() < 2 {
                    return Err(cx.err("FIX needs at least one id"));
                }
                for k in 1..tok.len() {
                    fixed.push((cx.id(&tok, k, tag, 1)?, cx.line));
                }
            }
            other => {
                *info.skipped.entry(other.to_string()).or_insert(0) += 1;
            }
        }
    }
    match dim {
        Dim::Two => {
            let g = build(v2, e2, &fixed, name, &mut info)?;
            Ok((Dataset::Planar(g), info))
        }
        Dim::Three => {
            let g = build(v3, e3, &fixed, name, &mut info)?;
            Ok((Dataset::Spatial(g), info))
        }
        Dim::Unknown => Err(Error::Parse {
            file: name.to_string(),
            line: 0,
            msg: "no pose-graph lines (VERTEX_SE2, EDGE_SE2, VERTEX_SE3:QUAT, EDGE_SE3:QUAT, \
                  VERTEX2, EDGE2, VERTEX3, EDGE3)"
                .into(),
        }),
    }
}

fn build<P: LieGroup<D>, const D: usize>(
    verts: Vec<(u64, P, usize)>,
    edges: Vec<RawEdge<P, D>>,
    fixed: &[(u64, usize)],
    name: &str,
    info: &mut ReadInfo,
) -> Result<PoseGraph<P, D>> {
    let mut g = PoseGraph::<P, D>::new();
    let mut idx: HashMap<u64, usize> = HashMap::new();
    let have_vertices = !verts.is_empty();
    for (id, p, line) in verts {
        if idx.contains_key(&id) {
            return Err(Error::Parse {
                file: name.to_string(),
                line,
                msg: format!("vertex id {id} declared twice"),
            });
        }
        idx.insert(id, g.add_pose(id, p));
    }
    for e in edges {
        if e.a == e.b {
            return Err(Error::Parse {
                file: name.to_string(),
                line: e.line,
                msg: format!("edge connects vertex {} to itself", e.a),
            });
        }
        if have_vertices {
            for id in [e.a, e.b] {
                if !idx.contains_key(&id) {
                    return Err(Error::UnknownVertex(format!(
                        "{name}:{}: edge {} -> {} references vertex {id}, which no vertex line \
                         declares",
                        e.line, e.a, e.b
                    )));
                }
            }
        } else {
            info.chained = true;
            idx.entry(e.a)
                .or_insert_with(|| g.add_pose(e.a, P::identity()));
            if !idx.contains_key(&e.b) {
                let xa = g.poses[idx[&e.a]];
                idx.insert(e.b, g.add_pose(e.b, xa.compose(&e.z)));
            }
        }
        let (ia, ib) = (idx[&e.a], idx[&e.b]);
        g.add_between(ia, ib, e.z, e.info, RobustKernel::None);
    }
    for &(id, line) in fixed {
        match idx.get(&id) {
            Some(&k) => g.fixed[k] = true,
            None => {
                return Err(Error::UnknownVertex(format!(
                    "{name}:{line}: FIX references vertex {id}, which does not exist"
                )))
            }
        }
    }
    g.sort_by_id();
    Ok(g)
}

fn fmt_info_upper<const D: usize>(s: &mut String, m: &SMatrix<f64, D, D>) {
    for r in 0..D {
        for c in r..D {
            let _ = write!(s, " {}", m[(r, c)]);
        }
    }
}

/// Write a dataset as g2o or TORO text (priors are not written: neither format has them).
pub fn write_string(ds: &Dataset, format: Format) -> String {
    let mut s = String::new();
    match ds {
        Dataset::Planar(g) => {
            let (vt, et) = match format {
                Format::G2o => ("VERTEX_SE2", "EDGE_SE2"),
                Format::Toro => ("VERTEX2", "EDGE2"),
            };
            for (k, p) in g.poses.iter().enumerate() {
                let _ = writeln!(s, "{vt} {} {} {} {}", g.ids[k], p.x_m, p.y_m, p.yaw_rad);
            }
            for e in &g.edges {
                let z = e.measured;
                let _ = write!(
                    s,
                    "{et} {} {} {} {} {}",
                    g.ids[e.from], g.ids[e.to], z.x_m, z.y_m, z.yaw_rad
                );
                let m = &e.information;
                match format {
                    Format::G2o => fmt_info_upper(&mut s, m),
                    Format::Toro => {
                        let _ = write!(
                            s,
                            " {} {} {} {} {} {}",
                            m[(0, 0)],
                            m[(0, 1)],
                            m[(1, 1)],
                            m[(2, 2)],
                            m[(0, 2)],
                            m[(1, 2)]
                        );
                    }
                }
                s.push('\n');
            }
            write_fix(&mut s, &g.ids, &g.fixed, format);
        }
        Dataset::Spatial(g) => {
            for (k, p) in g.poses.iter().enumerate() {
                let t = p.t;
                match format {
                    Format::G2o => {
                        let q = p.quaternion_xyzw();
                        let _ = writeln!(
                            s,
                            "VERTEX_SE3:QUAT {} {} {} {} {} {} {} {}",
                            g.ids[k], t[0], t[1], t[2], q[0], q[1], q[2], q[3]
                        );
                    }
                    Format::Toro => {
                        let r = p.rpy();
                        let _ = writeln!(
                            s,
                            "VERTEX3 {} {} {} {} {} {} {}",
                            g.ids[k], t[0], t[1], t[2], r[0], r[1], r[2]
                        );
                    }
                }
            }
            for e in &g.edges {
                let z = e.measured;
                let t: Vector3<f64> = z.t;
                match format {
                    Format::G2o => {
                        let q = z.quaternion_xyzw();
                        let _ = write!(
                            s,
                            "EDGE_SE3:QUAT {} {} {} {} {} {} {} {} {}",
                            g.ids[e.from], g.ids[e.to], t[0], t[1], t[2], q[0], q[1], q[2], q[3]
                        );
                    }
                    Format::Toro => {
                        let r = z.rpy();
                        let _ = write!(
                            s,
                            "EDGE3 {} {} {} {} {} {} {} {}",
                            g.ids[e.from], g.ids[e.to], t[0], t[1], t[2], r[0], r[1], r[2]
                        );
                    }
                }
                fmt_info_upper(&mut s, &swap_tr(&e.information));
                s.push('\n');
            }
            write_fix(&mut s, &g.ids, &g.fixed, format);
        }
    }
    s
}

fn write_fix(s: &mut String, ids: &[u64], fixed: &[bool], format: Format) {
    if format != Format::G2o {
        return;
    }
    for (k, &f) in fixed.iter().enumerate() {
        if f {
            let _ = writeln!(s, "FIX {}", ids[k]);
        }
    }
}

/// Write a dataset to `path` (format from the extension: `.graph`/`.toro` → TORO, else g2o).
pub fn write(path: impl AsRef<Path>, ds: &Dataset) -> Result<()> {
    let path = path.as_ref();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let format = if ext == "graph" || ext == "toro" {
        Format::Toro
    } else {
        Format::G2o
    };
    std::fs::write(path, write_string(ds, format)).map_err(|e| Error::Io {
        path: path.display().to_string(),
        source: e,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const G2O_2D: &str = "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0.1\nVERTEX_SE2 2 2 0.1 0.2\n\
EDGE_SE2 0 1 1 0 0.1 10 1 0 20 0 30\nEDGE_SE2 1 2 1 0.1 0.1 10 0 0 10 0 10\nEDGE_SE2 0 2 2 0.1 0.2 5 0 0 5 0 5\nFIX 0\n";

    #[test]
    fn g2o_2d_roundtrip() {
        let (ds, info) = read_str(G2O_2D, "t.g2o").unwrap();
        assert_eq!(info.vertices, 3);
        let Dataset::Planar(g) = &ds else { panic!() };
        assert!(g.fixed[0]);
        assert_eq!(g.edges[0].information[(0, 1)], 1.0);
        assert_eq!(g.edges[0].information[(1, 1)], 20.0);
        let text = write_string(&ds, Format::G2o);
        let (ds2, _) = read_str(&text, "w.g2o").unwrap();
        let Dataset::Planar(g2) = &ds2 else { panic!() };
        assert_eq!(g2.poses, g.poses);
        assert_eq!(g2.edges[2].information, g.edges[2].information);
        assert!(g2.fixed[0]);
        // TORO round trip keeps the information layout
        let toro = write_string(&ds, Format::Toro);
        assert!(toro.starts_with("VERTEX2 0"));
        let (ds3, _) = read_str(&toro, "w.graph").unwrap();
        let Dataset::Planar(g3) = &ds3 else { panic!() };
        assert_eq!(g3.edges[0].information, g.edges[0].information);
    }

    #[test]
    fn g2o_3d_info_order_matches_gtsam() {
        // Same edge as in the gtsam 4.3 check: g2o [t, r] upper triangle → GTSAM [r, t].
        let txt = "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE3:QUAT 1 1 0 0 0.1 0.2 0.3 0.9\n\
EDGE_SE3:QUAT 0 1 1 0 0 0.1 0.2 0.3 0.9 1 0.1 0.2 0.3 0.4 0.5 2 0 0 0 0 3 0 0 0 4 0 0 5 0 6\n";
        let (ds, _) = read_str(txt, "t.g2o").unwrap();
        let Dataset::Spatial(g) = &ds else { panic!() };
        let m = g.edges[0].information;
        assert_eq!(m[(0, 0)], 4.0);
        assert_eq!(m[(3, 3)], 1.0);
        assert_eq!(m[(0, 3)], 0.3);
        assert_eq!(m[(1, 3)], 0.4);
        assert_eq!(m[(3, 4)], 0.1);
        assert!((g.poses[1].rot.determinant() - 1.0).abs() < 1e-12);
        let back = read_str(&write_string(&ds, Format::G2o), "w").unwrap().0;
        let Dataset::Spatial(g2) = &back else {
            panic!()
        };
        assert!((g2.edges[0].information - m).amax() < 1e-12);
        assert!((g2.poses[1].rot - g.poses[1].rot).amax() < 1e-12);
        let toro = read_str(&write_string(&ds, Format::Toro), "w").unwrap().0;
        let Dataset::Spatial(g3) = &toro else {
            panic!()
        };
        assert!((g3.poses[1].rot - g.poses[1].rot).amax() < 1e-12);
    }

    #[test]
    fn edge_only_files_chain_odometry() {
        let txt = "EDGE_SE2 0 1 1 0 0.5 1 0 0 1 0 1\nEDGE_SE2 1 2 1 0 0.5 1 0 0 1 0 1\n";
        let (ds, info) = read_str(txt, "c.g2o").unwrap();
        assert!(info.chained);
        let Dataset::Planar(g) = &ds else { panic!() };
        let want = Pose2::new(1.0, 0.0, 0.5).compose(&Pose2::new(1.0, 0.0, 0.5));
        assert!((g.poses[2].x_m - want.x_m).abs() < 1e-15);
    }

    #[test]
    fn bad_input_is_reported_with_file_and_line() {
        let e = read_str("VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 1 1 0\n", "bad.g2o").unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("bad.g2o:2"), "{msg}");
        let e = read_str("VERTEX_SE2 0 0 0 x\n", "bad.g2o").unwrap_err();
        assert!(e.to_string().contains("bad.g2o:1"), "{e}");
        let e = read_str(
            "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 0 0 0\nEDGE_SE2 0 1 1 0 0 -1 0 0 1 0 1\n",
            "npd.g2o",
        )
        .unwrap_err();
        assert!(matches!(e, Error::NotPositiveDefinite(_)), "{e}");
        assert!(e.to_string().contains("npd.g2o:3"), "{e}");
        let e = read_str(
            "VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 5 1 0 0 1 0 0 1 0 1\n",
            "u.g2o",
        )
        .unwrap_err();
        assert!(matches!(e, Error::UnknownVertex(_)), "{e}");
        assert!(e.to_string().contains("u.g2o:2"), "{e}");
        let e = read_str("VERTEX_SE2 0 NaN 0 0\n", "n.g2o").unwrap_err();
        assert!(matches!(e, Error::NonFinite(_)), "{e}");
        let e = read_str(
            "VERTEX_SE2 0 0 0 0\nVERTEX_SE3:QUAT 1 0 0 0 0 0 0 1\n",
            "m.g2o",
        )
        .unwrap_err();
        assert!(e.to_string().contains("m.g2o:2"), "{e}");
        assert!(read_str("# nothing\n", "e.g2o").is_err());
        let e = read_str("VERTEX_SE2 -3 0 0 0\n", "neg.g2o").unwrap_err();
        assert!(e.to_string().contains("neg.g2o:1"));
    }
}
