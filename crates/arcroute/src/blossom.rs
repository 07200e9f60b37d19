//! Our own sparse primal-dual blossom algorithm (Edmonds; the O(n³) form with per-blossom
//! least-slack edges described by Galil, 1986) for a maximum-weight maximum-cardinality
//! matching on an arbitrary graph given as an edge list, **with its LP dual solution**.
//!
//! Why our own: `integer-blossom` (used for the dense case) takes a dense n×n matrix and
//! keeps O(n²) state, and neither it nor any other crate returns the duals. The duals are what
//! lets [`crate::matching`] solve thousands of odd nodes on a sparse candidate graph and still
//! *prove* the result optimal over the complete graph.
//!
//! Integers only: weights are doubled internally and vertex duals are kept at twice their
//! value, so every dual update is an integer (all labelled vertices share one parity, see
//! `docs/arcroute.md`). The solver is jump-started with `u_v = max incident weight / 2`
//! and a greedy matching of tight edges, then runs stages until no augmenting path is left.
//! [`Solution::verify`] independently checks primal feasibility, dual feasibility on every
//! edge, complementary slackness and equality of primal and dual objectives.

// Index loops over parallel arrays are the natural form of this algorithm.
#![allow(clippy::needless_range_loop)]

const NONE: usize = usize::MAX;
const FREE: u8 = 0;
const S: u8 = 1;
const T: u8 = 2;
const MARK: u8 = 4;

/// Result of [`max_weight_matching`]: the matching and its dual certificate.
#[derive(Debug, Clone)]
pub struct Solution {
    /// `mate[v]`: the vertex matched to `v`, or `None`.
    pub mate: Vec<Option<usize>>,
    /// Total weight of the matching.
    pub weight: i64,
    /// Vertex duals at **4×** their value in weight units: `u_v = vertex_dual4[v] / 4`.
    /// Every edge satisfies `u_i + u_j + Σ_{B ∋ i,j} z_B ≥ w_ij` with `z_B ≥ 0`.
    pub vertex_dual4: Vec<i64>,
    /// Non-trivial blossoms with positive dual: `(vertices, z_B × 4)`.
    pub blossoms: Vec<(Vec<usize>, i64)>,
    edges: Vec<(usize, usize, i64)>,
    /// Depth in the blossom forest, 4·Σ z from a node to its root, binary-lifting table.
    depth: Vec<u32>,
    zsum4: Vec<i64>,
    up: Vec<Vec<usize>>,
}

impl Solution {
    /// `4 · Σ z_B` over the blossoms that contain both `i` and `j` (0 for `i == j` or when
    /// no blossom holds both): the blossom part of the pair's dual constraint.
    pub fn common_z4(&self, i: usize, j: usize) -> i64 {
        let n = self.mate.len();
        if i == j || i >= n || j >= n {
            return 0;
        }
        let (mut a, mut b) = (i, j);
        if self.depth[a] < self.depth[b] {
            std::mem::swap(&mut a, &mut b);
        }
        let mut diff = self.depth[a] - self.depth[b];
        let mut k = 0;
        while diff > 0 {
            if diff & 1 == 1 {
                a = self.up[k][a];
            }
            diff >>= 1;
            k += 1;
        }
        if a != b {
            for k in (0..self.up.len()).rev() {
                if self.up[k][a] != self.up[k][b] {
                    a = self.up[k][a];
                    b = self.up[k][b];
                }
            }
            a = self.up[0][a];
            b = self.up[0][b];
            if a != b || a == NONE {
                return 0;
            }
        }
        // `a` is the lowest common ancestor; a vertex has no dual of its own here.
        if a < n {
            0
        } else {
            self.zsum4[a]
        }
    }

    /// Whether every vertex is matched.
    pub fn is_perfect(&self) -> bool {
        self.mate.iter().all(Option::is_some)
    }

    /// Check the optimality certificate: the matching is a matching on the given edges with
    /// the stated weight; every edge has non-negative reduced cost (`u_i + u_j + Σ z ≥ w`);
    /// matched edges are tight; a blossom with `z > 0` holds `(|B| − 1) / 2` matched edges;
    /// and `Σ u + Σ z (|B| − 1)/2 = weight`. Together these prove the matching has maximum
    /// weight among **perfect** matchings of any graph on these vertices whose extra edges
    /// satisfy the dual constraint. Returns a description of the first violation.
    pub fn verify(&self) -> Result<(), String> {
        let n = self.mate.len();
        // Primal: symmetric mate, matched pairs are edges, weight adds up.
        let mut best: std::collections::HashMap<(usize, usize), i64> = Default::default();
        for &(i, j, w) in &self.edges {
            let key = (i.min(j), i.max(j));
            let e = best.entry(key).or_insert(w);
            *e = (*e).max(w);
        }
        let mut total = 0i64;
        for v in 0..n {
            if let Some(m) = self.mate[v] {
                if self.mate[m] != Some(v) {
                    return Err(format!("mate of {v} is {m} but not vice versa"));
                }
                if v < m {
                    match best.get(&(v, m)) {
                        Some(&w) => total += w,
                        None => return Err(format!("matched pair ({v}, {m}) is not an edge")),
                    }
                }
            }
        }
        if total != self.weight {
            return Err(format!(
                "matching weight {total} != reported {}",
                self.weight
            ));
        }
        for &(i, j, w) in &self.edges {
            if i == j {
                continue;
            }
            let red = self.vertex_dual4[i] + self.vertex_dual4[j] + self.common_z4(i, j) - 4 * w;
            if red < 0 {
                return Err(format!("edge ({i}, {j}) has negative reduced cost {red}/4"));
            }
            if self.mate[i] == Some(j) && red != 0 && best.get(&(i.min(j), i.max(j))) == Some(&w) {
                return Err(format!("matched edge ({i}, {j}) is not tight ({red}/4)"));
            }
        }
        let mut dual = 0i64;
        for v in 0..n {
            dual += self.vertex_dual4[v];
        }
        // membership stamps: linear in the blossom sizes (nested blossoms can hold thousands)
        let mut stamp = vec![usize::MAX; n];
        for (bi, (vs, z)) in self.blossoms.iter().enumerate() {
            if *z < 0 {
                return Err("negative blossom dual".into());
            }
            for &v in vs {
                stamp[v] = bi;
            }
            let inside = vs
                .iter()
                .filter(|&&v| self.mate[v].is_some_and(|m| stamp[m] == bi))
                .count()
                / 2;
            if *z > 0 && inside != (vs.len() - 1) / 2 {
                return Err(format!(
                    "blossom of {} vertices with z > 0 has {inside} matched edges inside",
                    vs.len()
                ));
            }
            dual += z * ((vs.len() as i64 - 1) / 2);
        }
        if !self.is_perfect() {
            return Err("matching is not perfect".into());
        }
        if dual != 4 * self.weight {
            return Err(format!(
                "dual objective {dual}/4 != primal weight {}",
                self.weight
            ));
        }
        Ok(())
    }
}

/// Maximum-weight matching among the maximum-cardinality matchings of the graph on `n`
/// vertices with edges `(i, j, weight)` (self-loops ignored; parallel edges allowed), with
/// its dual solution. Weights may be any `i64` with `|w| < 2^58`.
pub fn max_weight_matching(n: usize, edges: &[(usize, usize, i64)]) -> Solution {
    let mut s = State::new(n, edges);
    s.solve();
    s.into_solution()
}

struct State {
    n: usize,
    /// Edge ends and internal weight (2× the input weight).
    ei: Vec<usize>,
    ej: Vec<usize>,
    ew: Vec<i64>,
    orig: Vec<(usize, usize, i64)>,
    /// `neigh[v]`: endpoints `p` (edge `p / 2`) whose vertex `vert(p)` is the other end.
    neigh: Vec<Vec<usize>>,
    mate: Vec<usize>,
    label: Vec<u8>,
    labelend: Vec<usize>,
    inblossom: Vec<usize>,
    parent: Vec<usize>,
    childs: Vec<Vec<usize>>,
    endps: Vec<Vec<usize>>,
    base: Vec<usize>,
    bestedge: Vec<usize>,
    bbest: Vec<Option<Vec<usize>>>,
    unused: Vec<usize>,
    dual: Vec<i64>,
    allow: Vec<bool>,
    queue: Vec<usize>,
    scratch: Vec<usize>,
    bestto: Vec<usize>,
}

impl State {
    fn new(n: usize, edges: &[(usize, usize, i64)]) -> Self {
        let mut ei = Vec::new();
        let mut ej = Vec::new();
        let mut ew = Vec::new();
        let mut orig = Vec::new();
        for &(i, j, w) in edges {
            if i != j {
                ei.push(i);
                ej.push(j);
                ew.push(2 * w);
                orig.push((i, j, w));
            }
        }
        let mut neigh = vec![Vec::new(); n];
        for k in 0..ei.len() {
            neigh[ei[k]].push(2 * k + 1);
            neigh[ej[k]].push(2 * k);
        }
        let m = ei.len();
        State {
            n,
            ei,
            ej,
            ew,
            orig,
            neigh,
            mate: vec![NONE; n],
            label: vec![FREE; 2 * n],
            labelend: vec![NONE; 2 * n],
            inblossom: (0..n).collect(),
            parent: vec![NONE; 2 * n],
            childs: vec![Vec::new(); 2 * n],
            endps: vec![Vec::new(); 2 * n],
            base: (0..n).chain(std::iter::repeat_n(NONE, n)).collect(),
            bestedge: vec![NONE; 2 * n],
            bbest: vec![None; 2 * n],
            unused: (n..2 * n).rev().collect(),
            dual: vec![0; 2 * n],
            allow: vec![false; m],
            queue: Vec::new(),
            scratch: Vec::new(),
            bestto: vec![NONE; 2 * n],
        }
    }

    #[inline]
    fn vert(&self, p: usize) -> usize {
        if p & 1 == 0 {
            self.ei[p / 2]
        } else {
            self.ej[p / 2]
        }
    }

    #[inline]
    fn slack(&self, k: usize) -> i64 {
        self.dual[self.ei[k]] + self.dual[self.ej[k]] - 2 * self.ew[k]
    }

    fn leaves(&self, b: usize, out: &mut Vec<usize>) {
        out.clear();
        let mut stack = vec![b];
        while let Some(x) = stack.pop() {
            if x < self.n {
                out.push(x);
            } else {
                stack.extend(self.childs[x].iter().copied());
            }
        }
    }

    fn jump_start(&mut self) {
        for v in 0..self.n {
            self.dual[v] = self.neigh[v]
                .iter()
                .map(|&p| self.ew[p / 2])
                .max()
                .unwrap_or(0);
        }
        // Greedy with dual lowering: an unmatched vertex lowers its dual to the least value
        // that keeps every incident edge feasible, and matches a free neighbour that makes
        // the edge tight. Duals stay even (every weight is even), so the parity invariant holds.
        for v in 0..self.n {
            if self.mate[v] != NONE || self.neigh[v].is_empty() {
                continue;
            }
            let best = self.neigh[v]
                .iter()
                .map(|&p| 2 * self.ew[p / 2] - self.dual[self.vert(p)])
                .max()
                .unwrap_or(0);
            self.dual[v] = best;
            // Prefer a free neighbour among the tight ones.
            let mut chosen = NONE;
            for &p in &self.neigh[v] {
                let w = self.vert(p);
                if self.mate[w] == NONE && self.slack(p / 2) == 0 {
                    chosen = p;
                    break;
                }
            }
            if chosen != NONE {
                let w = self.vert(chosen);
                self.mate[v] = chosen;
                self.mate[w] = chosen ^ 1;
            }
        }
    }

    fn assign_label(&mut self, w: usize, t: u8, p: usize) {
        let b = self.inblossom[w];
        self.label[w] = t;
        self.label[b] = t;
        self.labelend[w] = p;
        self.labelend[b] = p;
        self.bestedge[w] = NONE;
        self.bestedge[b] = NONE;
        if t == S {
            let mut buf = std::mem::take(&mut self.scratch);
            self.leaves(b, &mut buf);
            self.queue.extend_from_slice(&buf);
            self.scratch = buf;
        } else {
            let base = self.base[b];
            let mp = self.mate[base];
            let mv = self.vert(mp);
            self.assign_label(mv, S, mp ^ 1);
        }
    }

    /// Trace back from `v` and `w`; the base of a new blossom, or `NONE` for an augmenting path.
    fn scan_blossom(&mut self, v: usize, w: usize) -> usize {
        let mut path = Vec::new();
        let mut base = NONE;
        let (mut v, mut w) = (v, w);
        while v != NONE || w != NONE {
            if v != NONE {
                let b = self.inblossom[v];
                if self.label[b] & MARK != 0 {
                    base = self.base[b];
                    break;
                }
                path.push(b);
                self.label[b] = S | MARK;
                if self.labelend[b] == NONE {
                    v = NONE;
                } else {
                    let t = self.vert(self.labelend[b]);
                    let bt = self.inblossom[t];
                    v = self.vert(self.labelend[bt]);
                }
            }
            if w != NONE {
                std::mem::swap(&mut v, &mut w);
            }
        }
        for b in path {
            self.label[b] = S;
        }
        base
    }

    fn add_blossom(&mut self, base: usize, k: usize) {
        let (mut v, mut w) = (self.ei[k], self.ej[k]);
        let bb = self.inblossom[base];
        let mut bv = self.inblossom[v];
        let mut bw = self.inblossom[w];
        let b = self.unused.pop().expect("blossom ids exhausted");
        self.base[b] = base;
        self.parent[b] = NONE;
        self.parent[bb] = b;
        let mut childs = Vec::new();
        let mut endps = Vec::new();
        while bv != bb {
            self.parent[bv] = b;
            childs.push(bv);
            endps.push(self.labelend[bv]);
            v = self.vert(self.labelend[bv]);
            bv = self.inblossom[v];
        }
        childs.push(bb);
        childs.reverse();
        endps.reverse();
        endps.push(2 * k);
        while bw != bb {
            self.parent[bw] = b;
            childs.push(bw);
            endps.push(self.labelend[bw] ^ 1);
            w = self.vert(self.labelend[bw]);
            bw = self.inblossom[w];
        }
        self.label[b] = S;
        self.labelend[b] = self.labelend[bb];
        self.dual[b] = 0;
        self.childs[b] = childs.clone();
        self.endps[b] = endps;
        let mut buf = std::mem::take(&mut self.scratch);
        self.leaves(b, &mut buf);
        for &x in &buf {
            if self.label[self.inblossom[x]] == T {
                self.queue.push(x);
            }
            self.inblossom[x] = b;
        }
        // Least-slack edges from the new blossom to every neighbouring S-blossom.
        let mut touched = Vec::new();
        for &c in &childs {
            let list: Vec<usize> = match self.bbest[c].take() {
                Some(l) => l,
                None => {
                    let mut leaves = Vec::new();
                    self.leaves(c, &mut leaves);
                    leaves
                        .iter()
                        .flat_map(|&x| self.neigh[x].iter().map(|&p| p / 2))
                        .collect()
                }
            };
            for k2 in list {
                let (mut i, mut j) = (self.ei[k2], self.ej[k2]);
                if self.inblossom[j] == b {
                    std::mem::swap(&mut i, &mut j);
                }
                let _ = i;
                let bj = self.inblossom[j];
                if bj != b && self.label[bj] == S {
                    let cur = self.bestto[bj];
                    if cur == NONE {
                        touched.push(bj);
                        self.bestto[bj] = k2;
                    } else if self.slack(k2) < self.slack(cur) {
                        self.bestto[bj] = k2;
                    }
                }
            }
            self.bestedge[c] = NONE;
        }
        let mut best_list = Vec::with_capacity(touched.len());
        let mut best = NONE;
        for bj in touched {
            let k2 = self.bestto[bj];
            self.bestto[bj] = NONE;
            if best == NONE || self.slack(k2) < self.slack(best) {
                best = k2;
            }
            best_list.push(k2);
        }
        self.bbest[b] = Some(best_list);
        self.bestedge[b] = best;
        self.scratch = buf;
    }

    fn expand_blossom(&mut self, b: usize, endstage: bool) {
        let childs = std::mem::take(&mut self.childs[b]);
        let endps = std::mem::take(&mut self.endps[b]);
        let mut buf = Vec::new();
        for &s in &childs {
            self.parent[s] = NONE;
            if s < self.n {
                self.inblossom[s] = s;
            } else if endstage && self.dual[s] == 0 {
                self.expand_blossom(s, endstage);
            } else {
                self.leaves(s, &mut buf);
                for &x in &buf {
                    self.inblossom[x] = s;
                }
            }
        }
        if !endstage && self.label[b] == T {
            let l = childs.len();
            let entry = self.inblossom[self.vert(self.labelend[b] ^ 1)];
            let j0 = childs.iter().position(|&c| c == entry).unwrap_or(0);
            let forward = j0 % 2 == 1;
            let mut p = self.labelend[b];
            let mut j = j0;
            while j != 0 {
                let entry_v = self.vert(p ^ 1);
                self.label[entry_v] = FREE;
                self.assign_label(entry_v, T, p);
                let (em, j1) = if forward {
                    (endps[j], (j + 1) % l)
                } else {
                    (endps[j - 1], j - 1)
                };
                self.allow[em / 2] = true;
                let (q, j2) = if forward {
                    (endps[j1], (j1 + 1) % l)
                } else {
                    (endps[j1 - 1] ^ 1, j1 - 1)
                };
                self.allow[q / 2] = true;
                p = q;
                j = j2;
            }
            let bv = childs[0];
            let x = self.vert(p ^ 1);
            self.label[x] = T;
            self.label[bv] = T;
            self.labelend[x] = p;
            self.labelend[bv] = p;
            self.bestedge[bv] = NONE;
            // The children off the path become free, unless reachable by a tight edge.
            let rest: Vec<usize> = if forward {
                (1..j0).collect()
            } else {
                (j0 + 1..l).collect()
            };
            for jj in rest {
                let bv = childs[jj];
                if self.label[bv] == S {
                    continue;
                }
                self.leaves(bv, &mut buf);
                if let Some(&v) = buf.iter().find(|&&v| self.label[v] != FREE) {
                    let le = self.labelend[v];
                    self.label[v] = FREE;
                    self.assign_label(v, T, le);
                }
            }
        }
        self.label[b] = FREE;
        self.labelend[b] = NONE;
        self.base[b] = NONE;
        self.bbest[b] = None;
        self.bestedge[b] = NONE;
        self.unused.push(b);
    }

    fn augment_blossom(&mut self, b: usize, v: usize) {
        let mut t = v;
        while self.parent[t] != b {
            t = self.parent[t];
        }
        if t >= self.n {
            self.augment_blossom(t, v);
        }
        let l = self.childs[b].len();
        let i = self.childs[b].iter().position(|&c| c == t).unwrap_or(0);
        let forward = i % 2 == 1;
        let mut j = i;
        while j != 0 {
            let (j1, j2, q) = if forward {
                let j1 = (j + 1) % l;
                let j2 = (j1 + 1) % l;
                (j1, j2, self.endps[b][j1])
            } else {
                (j - 1, j - 2, self.endps[b][j - 2] ^ 1)
            };
            let c1 = self.childs[b][j1];
            let c2 = self.childs[b][j2];
            if c1 >= self.n {
                let x = self.vert(q);
                self.augment_blossom(c1, x);
            }
            if c2 >= self.n {
                let x = self.vert(q ^ 1);
                self.augment_blossom(c2, x);
            }
            let (a, bq) = (self.vert(q), self.vert(q ^ 1));
            self.mate[a] = q ^ 1;
            self.mate[bq] = q;
            j = j2;
        }
        self.childs[b].rotate_left(i);
        self.endps[b].rotate_left(i);
        self.base[b] = self.base[self.childs[b][0]];
    }

    fn augment_matching(&mut self, k: usize) {
        for (s0, p0) in [(self.ei[k], 2 * k + 1), (self.ej[k], 2 * k)] {
            let (mut s, mut p) = (s0, p0);
            loop {
                let bs = self.inblossom[s];
                if bs >= self.n {
                    self.augment_blossom(bs, s);
                }
                self.mate[s] = p;
                if self.labelend[bs] == NONE {
                    break;
                }
                let t = self.vert(self.labelend[bs]);
                let bt = self.inblossom[t];
                let le = self.labelend[bt];
                s = self.vert(le);
                let j = self.vert(le ^ 1);
                if bt >= self.n {
                    self.augment_blossom(bt, j);
                }
                self.mate[j] = le;
                p = le ^ 1;
            }
        }
    }

    fn solve(&mut self) {
        let n = self.n;
        if n == 0 {
            return;
        }
        self.jump_start();
        let greedy = self.mate.iter().filter(|&&m| m != NONE).count();
        let (mut stages, mut deltas) = (0usize, [0usize; 5]);
        loop {
            stages += 1;
            // New stage.
            self.label.fill(FREE);
            self.bestedge.fill(NONE);
            for b in n..2 * n {
                self.bbest[b] = None;
            }
            self.allow.fill(false);
            self.queue.clear();
            for v in 0..n {
                if self.mate[v] == NONE && self.label[self.inblossom[v]] == FREE {
                    self.assign_label(v, S, NONE);
                }
            }
            let mut augmented = false;
            loop {
                while let Some(v) = self.queue.pop() {
                    for idx in 0..self.neigh[v].len() {
                        let p = self.neigh[v][idx];
                        let k = p / 2;
                        let w = self.vert(p);
                        if self.inblossom[v] == self.inblossom[w] {
                            continue;
                        }
                        let mut kslack = 0;
                        if !self.allow[k] {
                            kslack = self.slack(k);
                            if kslack <= 0 {
                                self.allow[k] = true;
                            }
                        }
                        let bw = self.inblossom[w];
                        if self.allow[k] {
                            if self.label[bw] == FREE {
                                self.assign_label(w, T, p ^ 1);
                            } else if self.label[bw] == S {
                                let base = self.scan_blossom(v, w);
                                if base != NONE {
                                    self.add_blossom(base, k);
                                } else {
                                    self.augment_matching(k);
                                    augmented = true;
                                    break;
                                }
                            } else if self.label[w] == FREE {
                                self.label[w] = T;
                                self.labelend[w] = p ^ 1;
                            }
                        } else if self.label[bw] == S {
                            let b = self.inblossom[v];
                            if self.bestedge[b] == NONE || kslack < self.slack(self.bestedge[b]) {
                                self.bestedge[b] = k;
                            }
                        } else if self.label[w] == FREE
                            && (self.bestedge[w] == NONE || kslack < self.slack(self.bestedge[w]))
                        {
                            self.bestedge[w] = k;
                        }
                    }
                    if augmented {
                        break;
                    }
                }
                if augmented {
                    break;
                }
                // Dual update.
                let mut dtype = 0u8;
                let mut delta = i64::MAX;
                let mut dedge = NONE;
                let mut dblossom = NONE;
                for v in 0..n {
                    if self.label[self.inblossom[v]] == FREE && self.bestedge[v] != NONE {
                        let d = self.slack(self.bestedge[v]);
                        if d < delta {
                            delta = d;
                            dtype = 2;
                            dedge = self.bestedge[v];
                        }
                    }
                }
                for b in 0..2 * n {
                    if self.parent[b] == NONE
                        && self.label[b] == S
                        && self.bestedge[b] != NONE
                        && (b < n || self.base[b] != NONE)
                    {
                        let sl = self.slack(self.bestedge[b]);
                        debug_assert!(sl % 2 == 0, "odd S-S slack");
                        let d = sl / 2;
                        if d < delta {
                            delta = d;
                            dtype = 3;
                            dedge = self.bestedge[b];
                        }
                    }
                }
                for b in n..2 * n {
                    if self.base[b] != NONE
                        && self.parent[b] == NONE
                        && self.label[b] == T
                        && self.dual[b] / 2 < delta
                    {
                        delta = self.dual[b] / 2;
                        dtype = 4;
                        dblossom = b;
                    }
                }
                deltas[dtype as usize] += 1;
                if dtype == 0 {
                    // No augmenting path can be found any more: maximum cardinality reached.
                    break;
                }
                for v in 0..n {
                    match self.label[self.inblossom[v]] {
                        S => self.dual[v] -= delta,
                        T => self.dual[v] += delta,
                        _ => {}
                    }
                }
                for b in n..2 * n {
                    if self.base[b] != NONE && self.parent[b] == NONE {
                        match self.label[b] {
                            S => self.dual[b] += 2 * delta,
                            T => self.dual[b] -= 2 * delta,
                            _ => {}
                        }
                    }
                }
                match dtype {
                    2 | 3 => {
                        self.allow[dedge] = true;
                        let (mut i, j) = (self.ei[dedge], self.ej[dedge]);
                        if self.label[self.inblossom[i]] == FREE {
                            i = j;
                        }
                        self.queue.push(i);
                    }
                    _ => self.expand_blossom(dblossom, false),
                }
            }
            if !augmented {
                break;
            }
            for b in n..2 * n {
                if self.parent[b] == NONE
                    && self.base[b] != NONE
                    && self.label[b] == S
                    && self.dual[b] == 0
                {
                    self.expand_blossom(b, true);
                }
            }
        }
        tracing::debug!(
            n,
            edges = self.ei.len(),
            greedy,
            stages,
            ?deltas,
            "blossom solved"
        );
    }

    fn into_solution(self) -> Solution {
        let n = self.n;
        let mate: Vec<Option<usize>> = (0..n)
            .map(|v| (self.mate[v] != NONE).then(|| self.vert(self.mate[v])))
            .collect();
        let mut weight = 0;
        for v in 0..n {
            let p = self.mate[v];
            if p != NONE && v < self.vert(p) {
                weight += self.ew[p / 2] / 2;
            }
        }
        // Internal scale: slack = U_i + U_j + Σ Zd − 2·(2w) with U = 4u, Zd = 4z.
        let mut blossoms = Vec::new();
        let mut buf = Vec::new();
        for b in n..2 * n {
            if self.base[b] != NONE && self.dual[b] > 0 {
                self.leaves(b, &mut buf);
                blossoms.push((buf.clone(), self.dual[b]));
            }
        }
        let mut zdual4 = vec![0; 2 * n];
        for b in n..2 * n {
            if self.base[b] != NONE {
                zdual4[b] = self.dual[b];
            }
        }
        // Depth and z sums from the roots down (memoised walk up).
        let tot = 2 * n;
        let mut depth = vec![u32::MAX; tot];
        let mut zsum4 = vec![0i64; tot];
        let mut chain = Vec::new();
        for x in 0..tot {
            if depth[x] != u32::MAX || (x >= n && self.base[x] == NONE) {
                continue;
            }
            chain.clear();
            let mut y = x;
            while y != NONE && depth[y] == u32::MAX {
                chain.push(y);
                y = self.parent[y];
            }
            let (mut d, mut z) = if y == NONE {
                (0u32, 0i64)
            } else {
                (depth[y] + 1, zsum4[y])
            };
            for &c in chain.iter().rev() {
                z += zdual4[c];
                depth[c] = d;
                zsum4[c] = z;
                d += 1;
            }
            // Depth counts from the root: fix so that depth[root] = 0.
            let _ = d;
        }
        let mut up = vec![self.parent.clone()];
        let maxd = depth
            .iter()
            .filter(|&&d| d != u32::MAX)
            .max()
            .copied()
            .unwrap_or(0);
        let mut span = 1u32;
        while span < maxd.max(1) {
            let prev = up.last().unwrap();
            let next: Vec<usize> = (0..tot)
                .map(|x| if prev[x] == NONE { NONE } else { prev[prev[x]] })
                .collect();
            up.push(next);
            span *= 2;
        }
        for d in depth.iter_mut() {
            if *d == u32::MAX {
                *d = 0;
            }
        }
        Solution {
            mate,
            weight,
            vertex_dual4: self.dual[..n].to_vec(),
            blossoms,
            edges: self.orig,
            depth,
            zsum4,
            up,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(n: usize, edges: &[(usize, usize, i64)]) -> Option<i64> {
        // Max weight perfect matching by recursion (n ≤ 12).
        fn rec(used: u32, n: usize, w: &[Vec<Option<i64>>]) -> Option<i64> {
            let i = (0..n).find(|&i| used & (1 << i) == 0)?;
            let mut best: Option<i64> = None;
            for j in i + 1..n {
                if used & (1 << j) == 0 {
                    if let Some(wij) = w[i][j] {
                        let rest = if (used | 1 << i | 1 << j).count_ones() as usize == n {
                            Some(0)
                        } else {
                            rec(used | 1 << i | 1 << j, n, w)
                        };
                        if let Some(r) = rest {
                            best = Some(best.map_or(r + wij, |b: i64| b.max(r + wij)));
                        }
                    }
                }
            }
            best
        }
        let mut w = vec![vec![None; n]; n];
        for &(i, j, x) in edges {
            if i != j {
                let (a, b) = (i.min(j), i.max(j));
                w[a][b] = Some(w[a][b].map_or(x, |y: i64| y.max(x)));
            }
        }
        if n == 0 {
            return Some(0);
        }
        rec(0, n, &w)
    }

    #[test]
    fn small_cases_match_brute_force_and_verify() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for case in 0..3000 {
            let n = 2 * rng.random_range(1..=5usize);
            let dens = rng.random_range(0.2..1.0);
            let mut edges = Vec::new();
            for i in 0..n {
                for j in i + 1..n {
                    if rng.random_bool(dens) {
                        edges.push((i, j, rng.random_range(1..30i64)));
                    }
                }
            }
            let sol = max_weight_matching(n, &edges);
            let want = brute(n, &edges);
            match want {
                Some(w) => {
                    assert!(sol.is_perfect(), "case {case}: {edges:?}");
                    assert_eq!(sol.weight, w, "case {case}: {edges:?}");
                    sol.verify()
                        .unwrap_or_else(|e| panic!("case {case}: {e}: {edges:?}"));
                }
                None => assert!(!sol.is_perfect(), "case {case}"),
            }
        }
    }

    #[test]
    fn complete_graphs_agree_with_integer_blossom() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..40 {
            let n = 2 * rng.random_range(1..=40usize);
            let pts: Vec<(f64, f64)> = (0..n)
                .map(|_| (rng.random_range(0.0..1000.0), rng.random_range(0.0..1000.0)))
                .collect();
            let mut cost = vec![0i64; n * n];
            let mut edges = Vec::new();
            for i in 0..n {
                for j in 0..n {
                    let d =
                        ((pts[i].0 - pts[j].0).hypot(pts[i].1 - pts[j].1) * 1000.0).round() as i64;
                    cost[i * n + j] = d;
                    if i < j {
                        edges.push((i, j, 10_000_000 - d));
                    }
                }
            }
            let mate = integer_blossom::min_weight_perfect_matching(&cost, n);
            let want: i64 = (0..n)
                .filter(|&i| i < mate[i])
                .map(|i| cost[i * n + mate[i]])
                .sum();
            let sol = max_weight_matching(n, &edges);
            sol.verify().unwrap();
            assert_eq!(10_000_000 * (n as i64 / 2) - sol.weight, want);
        }
    }
}
