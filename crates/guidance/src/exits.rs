//! Intersection exits: the largest 8-connected component of the skeleton, its convex hull
//! (imageproc's Graham scan on the per-row extreme pixels, which have the same hull), and a
//! sliding time window of the exits seen recently.

use crate::bitimage::BitImage;
use std::collections::VecDeque;

/// The 8-connected components of `img`, each as its pixels, in the row-major order of
/// their first pixel.
pub fn components(img: &BitImage) -> Vec<Vec<(usize, usize)>> {
    let (w, h) = (img.width(), img.height());
    let mut seen = BitImage::new(w, h);
    let mut all: Vec<Vec<(usize, usize)>> = Vec::new();
    let mut stack: Vec<(usize, usize)> = Vec::new();
    for (r, c) in img.ones() {
        if seen.get(r, c) {
            continue;
        }
        let mut cur = Vec::new();
        seen.set(r, c, true);
        stack.push((r, c));
        while let Some((pr, pc)) = stack.pop() {
            cur.push((pr, pc));
            for dr in -1isize..=1 {
                for dc in -1isize..=1 {
                    let (qr, qc) = (pr as isize + dr, pc as isize + dc);
                    if qr < 0 || qc < 0 {
                        continue;
                    }
                    let (qr, qc) = (qr as usize, qc as usize);
                    if img.get(qr, qc) && !seen.get(qr, qc) {
                        seen.set(qr, qc, true);
                        stack.push((qr, qc));
                    }
                }
            }
        }
        all.push(cur);
    }
    all
}

fn to_image(w: usize, h: usize, px: &[(usize, usize)]) -> BitImage {
    let mut out = BitImage::new(w, h);
    for &(r, c) in px {
        out.set(r, c, true);
    }
    out
}

/// Index of the largest of `comps` (ties: the first).
fn largest_index(comps: &[Vec<(usize, usize)>]) -> Option<usize> {
    let mut best = None::<usize>;
    for (i, c) in comps.iter().enumerate() {
        if best.is_none_or(|b| c.len() > comps[b].len()) {
            best = Some(i);
        }
    }
    best
}

/// The largest 8-connected component of `img` (ties: the one found first in row-major
/// order). Returns an empty image when `img` is empty.
pub fn largest_component(img: &BitImage) -> BitImage {
    let comps = components(img);
    match largest_index(&comps) {
        Some(i) => to_image(img.width(), img.height(), &comps[i]),
        None => BitImage::new(img.width(), img.height()),
    }
}

/// The skeleton component of the road the robot is on: among the 8-connected components of
/// `img` with at least `min_px` pixels, the one whose nearest pixel is nearest to the
/// robot's pixel `robot_px` `(row, col)`, when that distance is at most `max_dist_px`;
/// otherwise (no such component) the largest component, as [`largest_component`].
///
/// Two streets that are not connected inside the window (parallel streets, or the two
/// branches of a fork whose junction lies outside the window) give two components; the
/// largest need not be the robot's own street.
pub fn robot_component(
    img: &BitImage,
    robot_px: (f64, f64),
    max_dist_px: f64,
    min_px: usize,
) -> BitImage {
    let comps = components(img);
    let mut best = None::<(usize, f64)>;
    for (i, c) in comps.iter().enumerate() {
        if c.len() < min_px.max(1) {
            continue;
        }
        let d2 = c
            .iter()
            .map(|&(r, q)| (r as f64 - robot_px.0).powi(2) + (q as f64 - robot_px.1).powi(2))
            .fold(f64::INFINITY, f64::min);
        if best.is_none_or(|(_, b)| d2 < b) {
            best = Some((i, d2));
        }
    }
    let pick = match best {
        Some((i, d2)) if d2.sqrt() <= max_dist_px => Some(i),
        _ => largest_index(&comps),
    };
    match pick {
        Some(i) => to_image(img.width(), img.height(), &comps[i]),
        None => BitImage::new(img.width(), img.height()),
    }
}

/// Vertices `(row, col)` of the convex hull of the foreground pixels, counter-clockwise in
/// image coordinates. One pixel gives one vertex; collinear pixels give the two ends.
pub fn hull_vertices(img: &BitImage) -> Vec<(usize, usize)> {
    // The hull of a pixel set is the hull of each row's leftmost and rightmost pixel.
    let mut pts: Vec<imageproc::point::Point<i32>> = Vec::new();
    for r in 0..img.height() {
        let row = img.row(r);
        let first = row.iter().position(|&w| w != 0);
        let Some(fi) = first else { continue };
        let li = row.iter().rposition(|&w| w != 0).unwrap_or(fi);
        let lo = fi * 64 + row[fi].trailing_zeros() as usize;
        let hi = li * 64 + 63 - row[li].leading_zeros() as usize;
        pts.push(imageproc::point::Point::new(lo as i32, r as i32));
        if hi != lo {
            pts.push(imageproc::point::Point::new(hi as i32, r as i32));
        }
    }
    if pts.len() <= 2 {
        return pts.iter().map(|p| (p.y as usize, p.x as usize)).collect();
    }
    imageproc::geometry::convex_hull(pts)
        .into_iter()
        .map(|p| (p.y as usize, p.x as usize))
        .collect()
}

/// Number of 8-neighbours of `(r, c)` in `img`.
fn degree(img: &BitImage, r: usize, c: usize) -> usize {
    let mut n = 0;
    for dr in -1isize..=1 {
        for dc in -1isize..=1 {
            let (qr, qc) = (r as isize + dr, c as isize + dc);
            if (dr, dc) != (0, 0) && qr >= 0 && qc >= 0 && img.get(qr as usize, qc as usize) {
                n += 1;
            }
        }
    }
    n
}

/// Remove skeleton spurs: every branch from an end point (one neighbour) to a junction
/// (three or more neighbours) shorter than `min_len_px` pixels is deleted, junction kept.
/// Branches that reach no junction (a whole isolated curve) are kept. One pass; not part of
/// the authors' pipeline (off by default), but it stops short diagonal spurs toward the
/// corners of a wide road from becoming hull vertices.
pub fn prune_spurs(img: &BitImage, min_len_px: usize) -> BitImage {
    let mut out = img.clone();
    if min_len_px == 0 {
        return out;
    }
    for (r, c) in img.ones() {
        if degree(img, r, c) != 1 {
            continue;
        }
        let mut path = vec![(r, c)];
        let (mut prev, mut cur) = ((usize::MAX, usize::MAX), (r, c));
        let mut reached_junction = false;
        while path.len() <= min_len_px {
            let mut next = None;
            for dr in -1isize..=1 {
                for dc in -1isize..=1 {
                    let (qr, qc) = (cur.0 as isize + dr, cur.1 as isize + dc);
                    if (dr, dc) == (0, 0) || qr < 0 || qc < 0 {
                        continue;
                    }
                    let q = (qr as usize, qc as usize);
                    if q != prev && !path.contains(&q) && img.get(q.0, q.1) {
                        next = Some(q);
                    }
                }
            }
            let Some(q) = next else { break };
            if degree(img, q.0, q.1) >= 3 {
                reached_junction = true;
                break;
            }
            path.push(q);
            prev = cur;
            cur = q;
        }
        if reached_junction && path.len() < min_len_px {
            for (pr, pc) in path {
                out.set(pr, pc, false);
            }
        }
    }
    out
}

/// The pixel of `comp` nearest to `p` (Euclidean), if `comp` has any pixel.
pub fn nearest_pixel(comp: &BitImage, p: (f64, f64)) -> Option<(usize, usize)> {
    comp.ones().into_iter().min_by(|a, b| {
        let da = (a.0 as f64 - p.0).powi(2) + (a.1 as f64 - p.1).powi(2);
        let db = (b.0 as f64 - p.0).powi(2) + (b.1 as f64 - p.1).powi(2);
        da.total_cmp(&db)
    })
}

/// Follow the skeleton `comp` (8-connected) from pixel `from` to pixel `to` (both must be
/// pixels of `comp`) and return the pixel `lookahead_px` along that path (path length with
/// diagonal steps of √2), or `to` if the path is shorter. `None` when `to` is not reachable.
/// Steering to this point keeps the robot on the road around corners, where the straight
/// line to a far exit would cut across.
pub fn path_lookahead(
    comp: &BitImage,
    from: (usize, usize),
    to: (usize, usize),
    lookahead_px: f64,
) -> Option<(usize, usize)> {
    if !comp.get(from.0, from.1) || !comp.get(to.0, to.1) {
        return None;
    }
    let w = comp.width();
    let mut parent: std::collections::HashMap<usize, usize> = std::collections::HashMap::new();
    let mut queue = VecDeque::new();
    let key = |p: (usize, usize)| p.0 * w + p.1;
    parent.insert(key(from), usize::MAX);
    queue.push_back(from);
    let mut found = false;
    while let Some(p) = queue.pop_front() {
        if p == to {
            found = true;
            break;
        }
        for dr in -1isize..=1 {
            for dc in -1isize..=1 {
                let (qr, qc) = (p.0 as isize + dr, p.1 as isize + dc);
                if qr < 0 || qc < 0 {
                    continue;
                }
                let q = (qr as usize, qc as usize);
                if comp.get(q.0, q.1) && !parent.contains_key(&key(q)) {
                    parent.insert(key(q), key(p));
                    queue.push_back(q);
                }
            }
        }
    }
    if !found {
        return None;
    }
    let mut path = vec![key(to)];
    while let Some(&pp) = parent.get(path.last()?) {
        if pp == usize::MAX {
            break;
        }
        path.push(pp);
    }
    path.reverse();
    let mut len = 0.0;
    for win in path.windows(2) {
        let (a, b) = (win[0], win[1]);
        let diag = a / w != b / w && a % w != b % w;
        len += if diag { std::f64::consts::SQRT_2 } else { 1.0 };
        if len >= lookahead_px {
            return Some((b / w, b % w));
        }
    }
    Some(to)
}

/// Exits seen within the last `window_s` seconds (the authors: 3 s), in world coordinates.
#[derive(Debug, Clone)]
pub struct ExitWindow {
    window_s: f64,
    items: VecDeque<(f64, [f64; 2])>,
}

impl ExitWindow {
    /// An empty window of `window_s` seconds.
    pub fn new(window_s: f64) -> Self {
        ExitWindow {
            window_s,
            items: VecDeque::new(),
        }
    }

    /// Add the exits of the frame at `time_s` and drop those older than the window. A time
    /// earlier than the newest stored one (a restarted clock) clears the window first.
    pub fn push(&mut self, time_s: f64, exits: &[[f64; 2]]) {
        if let Some(&(t_last, _)) = self.items.back() {
            if time_s < t_last {
                self.items.clear();
            }
        }
        for &e in exits {
            self.items.push_back((time_s, e));
        }
        while let Some(&(t, _)) = self.items.front() {
            if time_s - t > self.window_s {
                self.items.pop_front();
            } else {
                break;
            }
        }
    }

    /// All exits in the window, oldest first.
    pub fn exits(&self) -> Vec<[f64; 2]> {
        self.items.iter().map(|&(_, e)| e).collect()
    }

    /// Number of stored exits.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when no exit is stored.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Forget every exit.
    pub fn clear(&mut self) {
        self.items.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn largest_component_picks_biggest() {
        let mut img = BitImage::new(20, 10);
        for c in 0..5 {
            img.set(1, c, true);
        }
        for c in 8..18 {
            img.set(5, c, true); // 10 pixels
        }
        img.set(6, 18, true); // diagonal neighbour joins it
        let l = largest_component(&img);
        assert_eq!(l.count_ones(), 11);
        assert!(!l.get(1, 0));
        assert_eq!(largest_component(&BitImage::new(3, 3)).count_ones(), 0);
    }

    #[test]
    fn hull_of_cross() {
        let mut img = BitImage::new(21, 21);
        for i in 0..21 {
            img.set(10, i, true);
            img.set(i, 10, true);
        }
        let mut h = hull_vertices(&img);
        h.sort();
        assert_eq!(h, vec![(0, 10), (10, 0), (10, 20), (20, 10)]);
        let mut one = BitImage::new(4, 4);
        one.set(2, 3, true);
        assert_eq!(hull_vertices(&one), vec![(2, 3)]);
        assert!(hull_vertices(&BitImage::new(4, 4)).is_empty());
    }

    #[test]
    fn lookahead_follows_the_corner() {
        // An L: down column 5 from row 0 to row 20, then right along row 20.
        let mut img = BitImage::new(40, 30);
        for r in 0..=20 {
            img.set(r, 5, true);
        }
        for c in 5..40 {
            img.set(20, c, true);
        }
        let p = path_lookahead(&img, (2, 5), (20, 39), 10.0).unwrap();
        assert_eq!(p, (12, 5)); // still on the vertical leg, not cutting to the exit
        let q = path_lookahead(&img, (2, 5), (20, 39), 1000.0).unwrap();
        assert_eq!(q, (20, 39));
        assert!(path_lookahead(&img, (0, 0), (20, 39), 5.0).is_none());
        assert_eq!(nearest_pixel(&img, (21.0, 30.2)), Some((20, 30)));
    }

    #[test]
    fn the_robot_component_is_the_street_under_the_robot() {
        // Two parallel streets: a short one under the robot (row 10), a longer one at
        // row 60 (the largest component).
        let mut img = BitImage::new(200, 80);
        for c in 20..120 {
            img.set(10, c, true);
        }
        for c in 0..200 {
            img.set(60, c, true);
        }
        let robot = (12.0, 50.0);
        let own = robot_component(&img, robot, 30.0, 20);
        assert!(own.get(10, 50) && !own.get(60, 50));
        // Too far from every component, or the near one too small: the largest.
        let far = robot_component(&img, (35.0, 50.0), 10.0, 20);
        assert_eq!(far, largest_component(&img));
        let small = robot_component(&img, robot, 30.0, 150);
        assert_eq!(small, largest_component(&img));
        assert_eq!(
            robot_component(&BitImage::new(5, 5), robot, 30.0, 1).count_ones(),
            0
        );
    }

    #[test]
    fn spurs_are_pruned_main_branches_kept() {
        let mut img = BitImage::new(40, 20);
        for c in 0..40 {
            img.set(10, c, true); // main line
        }
        for k in 1..4 {
            img.set(10 - k, 20 + k, true); // 3-pixel diagonal spur
        }
        let p = prune_spurs(&img, 5);
        // The spur's root (9, 21) touches the main line and counts as the junction.
        assert!(!p.get(7, 23) && !p.get(8, 22));
        assert_eq!(p.count_ones(), 41);
        assert!(p.get(10, 0) && p.get(10, 39));
        assert_eq!(prune_spurs(&img, 0), img);
    }

    #[test]
    fn window_expires() {
        let mut w = ExitWindow::new(3.0);
        w.push(0.0, &[[0.0, 0.0]]);
        w.push(2.0, &[[1.0, 0.0]]);
        assert_eq!(w.len(), 2);
        w.push(3.5, &[]);
        assert_eq!(w.exits(), vec![[1.0, 0.0]]);
        w.push(1.0, &[[5.0, 5.0]]); // clock went back
        assert_eq!(w.exits(), vec![[5.0, 5.0]]);
    }
}
