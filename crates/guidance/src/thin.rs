//! Zhang–Suen thinning ("A fast parallel algorithm for thinning digital patterns",
//! T. Y. Zhang and C. Y. Suen, CACM 27(3), 1984), written here because no well-kept Rust
//! crate has it (the `skeletonize` crate is stale and pulls a second `image` version).
//!
//! Each iteration has two parallel sub-iterations. A foreground pixel P1 with neighbours
//! P2 (north), P3, …, P9 (clockwise) is removed in sub-iteration 1 when
//! 2 ≤ B(P1) ≤ 6, A(P1) = 1, P2·P4·P6 = 0 and P4·P6·P8 = 0, and in sub-iteration 2 when
//! the last two are replaced by P2·P4·P8 = 0 and P2·P6·P8 = 0 (B = number of foreground
//! neighbours, A = number of 0→1 transitions around P2…P9, P2). Iteration stops when a whole
//! iteration removes nothing. Pixels outside the image are background.
//!
//! Two decision tables are offered:
//! * [`ThinningTable::Paper`] is computed from the conditions above;
//! * [`ThinningTable::ScikitImage`] reproduces `skimage.morphology.skeletonize(method=
//!   'zhang')`, whose hand-written 256-entry table departs from the paper in 25 of the 256
//!   neighbourhoods (scikit-image issue #6175 records that the table cannot be regenerated
//!   from the paper). We store only those 25 deviations on top of the paper table. This
//!   is the default, because it is what the authors' Python pipeline ran and what the
//!   reference images in `reference/skeleton/` were made with.
//!
//! Speed: the image is bit-packed and each sub-iteration examines only the candidate pixels
//! (the contour at first, then the foreground neighbours of the pixels just removed), each
//! with one look-up of its 3 × 3 window in a 512-entry table; see [`Thinner`]. The result is
//! identical to the straightforward full scan [`zhang_suen_reference`] (property test).

use crate::bitimage::BitImage;
use serde::{Deserialize, Serialize};

/// Which decision table drives the thinning.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ThinningTable {
    /// scikit-image's table (`skeletonize(method='zhang')`), pixel-exact with it.
    #[default]
    ScikitImage,
    /// The table computed from the conditions of Zhang and Suen's paper.
    Paper,
}

// Neighbour bit order of the table index: bit 0 = NW, 1 = N, 2 = NE, 3 = E, 4 = SE, 5 = S,
// 6 = SW, 7 = W (clockwise from the north-west corner, rows growing downwards).
const NW: u8 = 0;
const N: u8 = 1;
const NE: u8 = 2;
const E: u8 = 3;
const SE: u8 = 4;
const S: u8 = 5;
const SW: u8 = 6;
const W: u8 = 7;

/// Table entries (index → removal flags) where scikit-image's table differs from the
/// paper's conditions. Flag bit 0: removable in sub-iteration 1; bit 1: in sub-iteration 2.
const SKIMAGE_DEVIATIONS: [(u8, u8); 25] = [
    (3, 1),
    (6, 1),
    (10, 3),
    (11, 1),
    (12, 1),
    (14, 1),
    (24, 2),
    (26, 2),
    (40, 3),
    (48, 0),
    (56, 2),
    (96, 2),
    (104, 2),
    (108, 2),
    (129, 0),
    (130, 3),
    (131, 1),
    (134, 1),
    (160, 3),
    (161, 1),
    (176, 2),
    (192, 2),
    (194, 1),
    (198, 1),
    (224, 2),
];

/// The 256-entry removal table: for each neighbourhood index, bit 0 = removable in
/// sub-iteration 1, bit 1 = removable in sub-iteration 2.
pub fn table(which: ThinningTable) -> [u8; 256] {
    let mut t = [0u8; 256];
    for (idx, entry) in t.iter_mut().enumerate() {
        let bit = |b: u8| ((idx >> b) & 1) as u8;
        // P2..P9 in the paper's order.
        let p = [
            bit(N),
            bit(NE),
            bit(E),
            bit(SE),
            bit(S),
            bit(SW),
            bit(W),
            bit(NW),
        ];
        let b: u8 = p.iter().sum();
        let a = (0..8).filter(|&k| p[k] == 0 && p[(k + 1) % 8] == 1).count();
        if !(2..=6).contains(&b) || a != 1 {
            continue;
        }
        let (p2, p4, p6, p8) = (p[0], p[2], p[4], p[6]);
        if p2 * p4 * p6 == 0 && p4 * p6 * p8 == 0 {
            *entry |= 1;
        }
        if p2 * p4 * p8 == 0 && p2 * p6 * p8 == 0 {
            *entry |= 2;
        }
    }
    if which == ThinningTable::ScikitImage {
        for (idx, v) in SKIMAGE_DEVIATIONS {
            t[idx as usize] = v;
        }
    }
    t
}

/// The removal table over 3 × 3 windows: index bits 0–2 = the row above (west to east),
/// 3–5 = the pixel's own row, 6–8 = the row below; the entry's bit 0 (bit 1) says the
/// centre pixel (bit 4 of the index) is foreground and removable in sub-iteration 1 (2).
fn window_table(lut: &[u8; 256]) -> [u8; 512] {
    let mut t = [0u8; 512];
    for (idx, e) in t.iter_mut().enumerate() {
        if idx & (1 << 4) == 0 {
            continue;
        }
        let b = |k: usize| (idx >> k) & 1;
        let code = b(0) << NW
            | b(1) << N
            | b(2) << NE
            | b(5) << E
            | b(8) << SE
            | b(7) << S
            | b(6) << SW
            | b(3) << W;
        *e = lut[code];
    }
    t
}

/// Reusable Zhang–Suen thinner (keeps its buffers between calls).
///
/// The image is held bit-packed with a one-pixel background frame (pixel `(r, c)` at bit
/// `c + 1` of padded row `r + 1`). Each sub-iteration tests only the *candidates*: in the
/// first sub-iteration every contour pixel (a foreground pixel with a background
/// 8-neighbour, found word-parallel), afterwards the foreground pixels that are 8-neighbours
/// of pixels removed in the previous two sub-iterations; in the second sub-iteration of the
/// first iteration also the first contour, not yet tested for that sub-iteration. A pixel's
/// test depends only on its 3 × 3 window, so every other pixel would give the answer it
/// gave last time for that sub-iteration (not removable). A candidate's 3 × 3 window is
/// read from the packed rows and looked up in a 512-entry table. Removals are decided on the
/// image as it was at the start of the sub-iteration and applied afterwards (the parallel
/// semantics of Zhang and Suen), so the result equals the full scan of
/// [`zhang_suen_reference`] pixel for pixel (checked by a property test). Candidates and
/// removals are kept as lists of the 64-pixel words that hold any, so the work per
/// sub-iteration is proportional to the contour, not to the image.
#[derive(Debug, Clone)]
pub struct Thinner {
    lut9: [u8; 512],
    img: Vec<u64>,
    cand: Vec<u64>,
    cand_words: Vec<u32>,
    /// Removal masks of the current and the previous sub-iteration, and their word lists.
    rm: [Vec<u64>; 2],
    rm_words: [Vec<u32>; 2],
    /// Iterations (pairs of sub-iterations) a full scan would run, the last one removing
    /// nothing.
    pub last_iterations: usize,
    /// Candidate pixels tested by the last call (a measure of the work done).
    pub last_tests: usize,
}

/// Bit `x` of the result = bit `x − 1` of the padded row (the west neighbour of `x`).
#[inline(always)]
fn west(row: &[u64], i: usize) -> u64 {
    (row[i] << 1) | if i > 0 { row[i - 1] >> 63 } else { 0 }
}

/// Bit `x` of the result = bit `x + 1` of the padded row (the east neighbour of `x`).
#[inline(always)]
fn east(row: &[u64], i: usize) -> u64 {
    (row[i] >> 1)
        | if i + 1 < row.len() {
            row[i + 1] << 63
        } else {
            0
        }
}

/// Bits `j` = 0..=65 hold the padded-image bits `64 k + j − 1` (word `k` with one bit of
/// each neighbouring word), so `(t >> b) & 7` is the 3-pixel window centred on bit `b`.
/// Word `k` is never the first or last word of the buffer (those are guard words).
#[inline(always)]
fn span(px: &[u64], k: usize) -> u128 {
    ((px[k] as u128) << 1) | (px[k - 1] >> 63) as u128 | ((px[k + 1] & 1) as u128) << 65
}

impl Thinner {
    /// A thinner using the given table.
    pub fn new(which: ThinningTable) -> Self {
        Thinner {
            lut9: window_table(&table(which)),
            img: Vec::new(),
            cand: Vec::new(),
            cand_words: Vec::new(),
            rm: [Vec::new(), Vec::new()],
            rm_words: [Vec::new(), Vec::new()],
            last_iterations: 0,
            last_tests: 0,
        }
    }

    /// Thin `img` to a skeleton.
    pub fn thin(&mut self, img: &BitImage) -> BitImage {
        let (w, h) = (img.width(), img.height());
        self.last_iterations = 0;
        self.last_tests = 0;
        if w == 0 || h == 0 {
            return BitImage::new(w, h);
        }
        let wp = (w + 2).div_ceil(64);
        let hp = h + 2;
        let Thinner {
            lut9,
            img: px,
            cand,
            cand_words,
            rm,
            rm_words,
            ..
        } = self;
        let [rm0, rm1] = rm;
        // One guard word before and after the padded rows, so that the windows of the
        // padding rows' end words stay inside the buffer. Word `k` of the buffer is word
        // `k - 1` of the padded rows.
        for v in [&mut *px, &mut *cand, rm0, rm1] {
            v.clear();
            v.resize(wp * hp + 2, 0);
        }
        let row = |r: usize| 1 + r * wp..1 + (r + 1) * wp;
        cand_words.clear();
        // Load, shifted one pixel right and down.
        let wpr = img.words_per_row();
        for r in 0..h {
            let src = img.row(r);
            let dst = &mut px[row(r + 1)];
            for (i, d) in dst.iter_mut().enumerate() {
                let cur = if i < wpr { src[i] << 1 } else { 0 };
                let carry = if i >= 1 && i - 1 < wpr {
                    src[i - 1] >> 63
                } else {
                    0
                };
                *d = cur | carry;
            }
        }
        // First candidates: the contour (foreground with a background 8-neighbour).
        for r in 1..=h {
            let (n, m, s) = (&px[row(r - 1)], &px[row(r)], &px[row(r + 1)]);
            for i in 0..wp {
                if m[i] == 0 {
                    continue;
                }
                let all3 = |row: &[u64]| row[i] & west(row, i) & east(row, i);
                let contour = m[i] & !(all3(n) & all3(m) & all3(s));
                if contour != 0 {
                    let k = row(r).start + i;
                    cand[k] = contour;
                    cand_words.push(k as u32);
                }
            }
        }
        let mut tests = 0usize;
        let mut last_removal: Option<usize> = None;
        // Word lists are pre-sized buffers with explicit lengths, filled without branches:
        // `push` writes the word and advances the length only if it is to be kept.
        let mut nc = cand_words.len();
        let mut nr = [0usize; 2];
        #[inline(always)]
        fn reserve(v: &mut Vec<u32>, need: usize) {
            if v.len() < need {
                v.resize(need, 0);
            }
        }
        #[inline(always)]
        fn push(v: &mut [u32], n: &mut usize, x: usize, keep: bool) {
            v[*n] = x as u32;
            *n += keep as usize;
        }
        let mut sub = 0usize;
        loop {
            let flag = 1u8 << (sub & 1);
            let (cur, prev) = (sub & 1, (sub + 1) & 1);
            // Decide on the image as it is at the start of the sub-iteration. In the first
            // sub-iteration the contour stays a candidate for the second one. `cand` marks
            // changed neighbourhoods; the candidates are its foreground pixels.
            let rm_cur = &mut rm[cur];
            let rw_cur = &mut rm_words[cur];
            reserve(rw_cur, nc);
            for &k in &cand_words[..nc] {
                let k = k as usize;
                let mut c = cand[k] & px[k];
                if sub != 0 {
                    cand[k] = 0;
                }
                // (Also skips the padding rows, whose windows would leave the buffer.)
                if c == 0 {
                    continue;
                }
                tests += c.count_ones() as usize;
                let (u, m, d) = (px[k - wp], px[k], px[k + wp]);
                let mut out = 0u64;
                while c != 0 {
                    let b = c.trailing_zeros();
                    let idx = if b.wrapping_sub(1) < 62 {
                        // Bits 1..=62: the window lies inside the word.
                        let s = b - 1;
                        ((u >> s) & 7 | ((m >> s) & 7) << 3 | ((d >> s) & 7) << 6) as usize
                    } else {
                        // First or last bit: the window takes a bit of the word beside.
                        let w3 = |k: usize| (span(px, k) >> b) as usize & 7;
                        w3(k - wp) | w3(k) << 3 | w3(k + wp) << 6
                    };
                    out |= ((lut9[idx] & flag != 0) as u64) << b;
                    c &= c - 1;
                }
                rm_cur[k] = out;
                push(rw_cur, &mut nr[cur], k, out != 0);
            }
            if sub != 0 {
                nc = 0;
            }
            // Apply.
            if nr[cur] != 0 {
                last_removal = Some(sub);
                for &k in &rw_cur[..nr[cur]] {
                    px[k as usize] &= !rm_cur[k as usize];
                }
            }
            if sub >= 1 && nr[0] == 0 && nr[1] == 0 {
                break;
            }
            // Next candidates: 8-neighbours of the last two sub-iterations' removals (a
            // word's removals reach its own column of words and, through its first and last
            // bit, the words beside it, in the rows above and below).
            reserve(cand_words, nc + 9 * (nr[0] + nr[1]));
            for side in 0..2 {
                for &k in &rm_words[side][..nr[side]] {
                    let k = k as usize;
                    let v = rm[side][k];
                    let mut mark = |q: usize, m: u64| {
                        let was = cand[q];
                        cand[q] = was | m;
                        push(cand_words, &mut nc, q, was == 0);
                    };
                    let centre = v | (v << 1) | (v >> 1);
                    for t in [k - wp, k, k + wp] {
                        mark(t, centre);
                    }
                    // Rare: removals in the first or last bit reach the words beside.
                    if v & 1 != 0 {
                        for t in [k - wp - 1, k - 1, k + wp - 1] {
                            mark(t, v << 63);
                        }
                    }
                    if v >> 63 != 0 {
                        for t in [k - wp + 1, k + 1, k + wp + 1] {
                            mark(t, v >> 63);
                        }
                    }
                }
            }
            // The previous sub-iteration's removals have now been used twice: forget them.
            for &k in &rm_words[prev][..nr[prev]] {
                rm[prev][k as usize] = 0;
            }
            nr[prev] = 0;
            sub += 1;
        }
        self.last_tests = tests;
        // A full scan runs up to and including the first whole iteration without removals.
        self.last_iterations = match last_removal {
            None => 1,
            Some(s) => s / 2 + 2,
        };
        // Unpack.
        let mut out = BitImage::new(w, h);
        for r in 0..h {
            let src = &self.img[row(r + 1)];
            let dst = out.row_mut(r);
            for (i, d) in dst.iter_mut().enumerate() {
                *d = east(src, i);
            }
        }
        out.clear_padding();
        out
    }
}

/// Zhang–Suen thinning of `img` with the given table (allocates; see [`Thinner`] for
/// repeated use).
pub fn zhang_suen(img: &BitImage, which: ThinningTable) -> BitImage {
    Thinner::new(which).thin(img)
}

/// The straightforward implementation: every sub-iteration scans every pixel of the image,
/// decides on a copy and then deletes. Slow (a full image scan per sub-iteration); kept as
/// the test oracle of [`Thinner`], which must give the same skeleton pixel for pixel.
pub fn zhang_suen_reference(img: &BitImage, which: ThinningTable) -> BitImage {
    let lut = table(which);
    let (w, h) = (img.width(), img.height());
    let mut cur = img.clone();
    loop {
        let mut any = false;
        for pass in 0..2u8 {
            let mut next = cur.clone();
            for r in 0..h {
                for c in 0..w {
                    if !cur.get(r, c) {
                        continue;
                    }
                    let g = |dr: isize, dc: isize| {
                        let (rr, cc) = (r as isize + dr, c as isize + dc);
                        (rr >= 0 && cc >= 0 && cur.get(rr as usize, cc as usize)) as usize
                    };
                    let idx = g(-1, -1)
                        | g(-1, 0) << 1
                        | g(-1, 1) << 2
                        | g(0, 1) << 3
                        | g(1, 1) << 4
                        | g(1, 0) << 5
                        | g(1, -1) << 6
                        | g(0, -1) << 7;
                    if lut[idx] & (1 << pass) != 0 {
                        next.set(r, c, false);
                        any = true;
                    }
                }
            }
            cur = next;
        }
        if !any {
            return cur;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_table_basics() {
        let t = table(ThinningTable::Paper);
        assert_eq!(t[0], 0); // isolated pixel stays
        assert_eq!(t[255], 0); // interior stays
        assert_eq!(t[1 << N], 0); // end point (B = 1) stays
                                  // A pixel on a north-facing edge (neighbours W, SW, S, SE, E): P4·P6·P8 = 1 blocks
                                  // sub-iteration 1; P2 = 0 lets sub-iteration 2 remove it.
        let south_half = (1 << W) | (1 << SW) | (1 << S) | (1 << SE) | (1 << E);
        assert_eq!(t[south_half], 2);
        let skim = table(ThinningTable::ScikitImage);
        let differ = (0..256).filter(|&i| t[i] != skim[i]).count();
        assert_eq!(differ, SKIMAGE_DEVIATIONS.len());
    }

    #[test]
    fn candidate_list_equals_full_scan() {
        for size in [5usize, 17, 40] {
            let img = random_image(size, size + 3, 70, size as u64);
            for which in [ThinningTable::ScikitImage, ThinningTable::Paper] {
                assert_eq!(zhang_suen(&img, which), zhang_suen_reference(&img, which));
            }
        }
    }

    fn random_image(w: usize, h: usize, density: u32, seed: u64) -> BitImage {
        crate::bitimage::pseudo_random(w, h, seed, density as u64)
    }

    /// Filled discs and rectangles on noise: thick shapes need many iterations, and sizes
    /// around 64 and 128 columns exercise the word boundaries of the packed rows.
    fn blobs(w: usize, h: usize, seed: u64, shapes: &[(usize, usize, usize, bool)]) -> BitImage {
        let mut img = random_image(w, h, 3, seed);
        for &(r0, c0, k, disc) in shapes {
            for r in 0..h {
                for c in 0..w {
                    let (dr, dc) = (r as i64 - r0 as i64, c as i64 - c0 as i64);
                    let inside = if disc {
                        dr * dr + dc * dc <= (k * k) as i64
                    } else {
                        dr.unsigned_abs() as usize <= k && dc.unsigned_abs() as usize <= 2 * k
                    };
                    if inside {
                        img.set(r, c, true);
                    }
                }
            }
        }
        img
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig {
            cases: 64,
            ..proptest::prelude::ProptestConfig::default()
        })]

        /// The fast thinner equals the straightforward full scan on random images.
        #[test]
        fn fast_equals_reference_on_random_images(
            w in 1usize..140,
            h in 1usize..70,
            density in 0u32..=100,
            seed in proptest::prelude::any::<u64>(),
            paper in proptest::prelude::any::<bool>(),
        ) {
            let table = if paper { ThinningTable::Paper } else { ThinningTable::ScikitImage };
            let img = random_image(w, h, density, seed);
            proptest::prop_assert_eq!(zhang_suen(&img, table), zhang_suen_reference(&img, table));
        }

        /// Same on thick blobs (many iterations) placed anywhere, also across the border.
        #[test]
        fn fast_equals_reference_on_blobs(
            w in prop_oneof_sizes(),
            h in 20usize..80,
            seed in proptest::prelude::any::<u64>(),
            shapes in proptest::collection::vec(
                (0usize..80, 0usize..140, 1usize..20, proptest::prelude::any::<bool>()), 1..4),
            paper in proptest::prelude::any::<bool>(),
        ) {
            let table = if paper { ThinningTable::Paper } else { ThinningTable::ScikitImage };
            let img = blobs(w, h, seed, &shapes);
            let mut th = Thinner::new(table);
            let fast = th.thin(&img);
            proptest::prop_assert_eq!(&fast, &zhang_suen_reference(&img, table));
            // The thinner is reusable: a second call on another image is also exact.
            let other = random_image(w, h, 60, seed ^ 1);
            proptest::prop_assert_eq!(th.thin(&other), zhang_suen_reference(&other, table));
        }
    }

    fn prop_oneof_sizes() -> impl proptest::strategy::Strategy<Value = usize> {
        proptest::prop_oneof![62usize..=66, 126usize..=130, 1usize..140]
    }

    #[test]
    fn iteration_count_matches_a_full_scan() {
        // A 1-pixel line: nothing is removable, one iteration.
        let mut line = BitImage::new(10, 3);
        for c in 0..10 {
            line.set(1, c, true);
        }
        let mut th = Thinner::new(ThinningTable::ScikitImage);
        assert_eq!(th.thin(&line), line);
        assert_eq!(th.last_iterations, 1);
        assert_eq!(th.thin(&BitImage::new(5, 5)).count_ones(), 0);
        assert_eq!(th.last_iterations, 1);
        assert_eq!(th.thin(&BitImage::new(0, 7)).len(), 0);
    }

    #[test]
    fn window_table_agrees_with_the_neighbour_table() {
        for which in [ThinningTable::ScikitImage, ThinningTable::Paper] {
            // Every 3 × 3 image, thinned by one full scan vs the fast thinner.
            for bits in 0u32..512 {
                let mut img = BitImage::new(3, 3);
                for k in 0..9 {
                    img.set(k as usize / 3, k as usize % 3, bits >> k & 1 == 1);
                }
                assert_eq!(zhang_suen(&img, which), zhang_suen_reference(&img, which));
            }
        }
    }

    #[test]
    fn bar_thins_to_line() {
        let mut img = BitImage::new(30, 9);
        for r in 2..7 {
            for c in 3..27 {
                img.set(r, c, true);
            }
        }
        let sk = zhang_suen(&img, ThinningTable::ScikitImage);
        assert!(sk.count_ones() >= 18, "{}", sk.count_ones());
        for c in 0..30 {
            assert!((0..9).filter(|&r| sk.get(r, c)).count() <= 1);
        }
    }
}
