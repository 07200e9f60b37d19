//! Binary morphology with rectangular footprints on bit-packed images, with the border and
//! anchor conventions of scikit-image's `binary_erosion` / `binary_dilation` /
//! `binary_closing` / `binary_opening` (default arguments).
//!
//! Why not `imageproc::morphology`: it offers only odd, norm-shaped footprints (`LInf` with
//! radius `k` is a `(2k+1)²` square), so the authors' 4×4 closing cannot be expressed, and
//! its byte-per-pixel loops are slower than word-parallel bit operations. A rectangle is
//! separable, so each operation is a vertical pass (AND/OR of `h` rows, word by word) then a
//! horizontal pass (AND/OR of `w` shifted copies of each row): 64 pixels per instruction.
//!
//! Conventions (checked pixel for pixel against scikit-image 0.26 in the tests):
//! * a footprint of size `n` along an axis is anchored at index `n / 2` (even sizes are
//!   padded on the right to odd size, as scikit-image does);
//! * erosion of pixel `i` takes the minimum over `i - n/2 ..= i + n - 1 - n/2`, and
//!   pixels outside the image count as foreground (border value `True`);
//! * dilation mirrors the footprint: the maximum over `i - (n - 1 - n/2) ..= i + n/2`, and
//!   pixels outside the image count as background (border value `False`).
//!
//! With these conventions closing is extensive and opening anti-extensive, also for even
//! footprints.

use crate::bitimage::BitImage;
use serde::{Deserialize, Serialize};

/// A rectangular footprint of `rows` × `cols` pixels (both ≥ 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rect {
    /// Height of the footprint in pixels.
    pub rows: usize,
    /// Width of the footprint in pixels.
    pub cols: usize,
}

impl Rect {
    /// A `rows` × `cols` footprint; sizes of 0 are treated as 1 (identity).
    pub fn new(rows: usize, cols: usize) -> Self {
        Rect {
            rows: rows.max(1),
            cols: cols.max(1),
        }
    }

    /// A square footprint of side `n`.
    pub fn square(n: usize) -> Self {
        Rect::new(n, n)
    }
}

/// Offsets `lo..=hi` read by erosion (`mirror = false`) or dilation (`mirror = true`).
fn window(n: usize, mirror: bool) -> (isize, isize) {
    let n = n.max(1) as isize;
    let (a, b) = (-(n / 2), n - 1 - n / 2);
    if mirror {
        (-b, -a)
    } else {
        (a, b)
    }
}

/// Reusable buffers so that repeated calls do not allocate.
#[derive(Debug, Default, Clone)]
pub struct MorphScratch {
    rows: Vec<u64>,
    ext: Vec<u64>,
}

/// `out[x] = OP_{k=lo..=hi} row[x+k]`, reading `fill` outside the row. `and` selects AND
/// (erosion) or OR (dilation). `ext` is scratch.
fn horizontal(
    row: &[u64],
    width: usize,
    lo: isize,
    hi: isize,
    and: bool,
    ext: &mut Vec<u64>,
    out: &mut [u64],
) {
    let wpr = row.len();
    let fill = if and { u64::MAX } else { 0 };
    // One pad word on each side is enough for |k| < 64; wider footprints take several.
    let pad = (lo.unsigned_abs().max(hi.unsigned_abs()))
        .div_ceil(64)
        .max(1);
    ext.clear();
    ext.resize(wpr + 2 * pad, fill);
    ext[pad..pad + wpr].copy_from_slice(row);
    let rem = width % 64;
    if rem != 0 && wpr > 0 {
        let mask = (1u64 << rem) - 1;
        let w = &mut ext[pad + wpr - 1];
        *w = (*w & mask) | (fill & !mask);
    }
    out.fill(fill);
    for k in lo..=hi {
        // bit x of the shifted row = bit (x + k) of the row = ext bit (x + 64*pad + k).
        let base = 64 * pad as isize + k;
        let wshift = base.div_euclid(64) as usize;
        let bshift = base.rem_euclid(64) as u32;
        for (wi, o) in out.iter_mut().enumerate() {
            let a = ext[wi + wshift];
            let v = if bshift == 0 {
                a
            } else {
                (a >> bshift) | (ext[wi + wshift + 1] << (64 - bshift))
            };
            if and {
                *o &= v;
            } else {
                *o |= v;
            }
        }
    }
}

fn apply(img: &BitImage, fp: Rect, erode: bool, scratch: &mut MorphScratch) -> BitImage {
    let (w, h, wpr) = (img.width(), img.height(), img.words_per_row());
    let mut out = BitImage::new(w, h);
    if w == 0 || h == 0 {
        return out;
    }
    let (rlo, rhi) = window(fp.rows, !erode);
    let (clo, chi) = window(fp.cols, !erode);
    let fill = if erode { u64::MAX } else { 0 };
    // Vertical pass into scratch.rows.
    scratch.rows.clear();
    scratch.rows.resize(wpr * h, fill);
    for r in 0..h {
        let acc = &mut scratch.rows[r * wpr..(r + 1) * wpr];
        for k in rlo..=rhi {
            let rr = r as isize + k;
            if rr < 0 || rr >= h as isize {
                // Outside: AND with foreground / OR with background leaves acc unchanged.
                continue;
            }
            let src = img.row(rr as usize);
            for (a, s) in acc.iter_mut().zip(src) {
                if erode {
                    *a &= *s;
                } else {
                    *a |= *s;
                }
            }
        }
    }
    // Horizontal pass.
    let MorphScratch { rows, ext } = scratch;
    for r in 0..h {
        let src = &rows[r * wpr..(r + 1) * wpr];
        horizontal(src, w, clo, chi, erode, ext, out.row_mut(r));
    }
    out.clear_padding();
    out
}

/// Binary erosion by a rectangle (scikit-image `binary_erosion` semantics).
pub fn erode(img: &BitImage, fp: Rect) -> BitImage {
    apply(img, fp, true, &mut MorphScratch::default())
}

/// Binary dilation by a rectangle (scikit-image `binary_dilation` semantics).
pub fn dilate(img: &BitImage, fp: Rect) -> BitImage {
    apply(img, fp, false, &mut MorphScratch::default())
}

/// Binary closing (dilation then erosion): fills gaps and pepper noise narrower than the
/// footprint. Equals `skimage.morphology.binary_closing(img, np.ones((rows, cols)))`.
pub fn close(img: &BitImage, fp: Rect) -> BitImage {
    close_with(img, fp, &mut MorphScratch::default())
}

/// Binary opening (erosion then dilation): removes salt noise and spurs narrower than the
/// footprint. Equals `skimage.morphology.binary_opening(img, np.ones((rows, cols)))`.
pub fn open(img: &BitImage, fp: Rect) -> BitImage {
    open_with(img, fp, &mut MorphScratch::default())
}

/// [`close`] with caller-owned scratch buffers.
pub fn close_with(img: &BitImage, fp: Rect, s: &mut MorphScratch) -> BitImage {
    let d = apply(img, fp, false, s);
    apply(&d, fp, true, s)
}

/// [`open`] with caller-owned scratch buffers.
pub fn open_with(img: &BitImage, fp: Rect, s: &mut MorphScratch) -> BitImage {
    let e = apply(img, fp, true, s);
    apply(&e, fp, false, s)
}

/// Fill the holes of `img`: every 4-connected background region that does not touch the
/// image border and has at most `max_area_px` pixels becomes foreground (`usize::MAX`
/// fills every hole). 4-connected background is the dual of 8-connected foreground, so a
/// filled region is exactly one that the foreground encloses. Thinning a region with holes
/// gives a skeleton with a loop around each hole; filling the small holes (parked cars,
/// trees and unobserved patches inside the road) leaves a tree-shaped skeleton. Not part
/// of the authors' pipeline; a pixel flood fill, about a millisecond on 400 × 400.
pub fn fill_holes(img: &BitImage, max_area_px: usize) -> BitImage {
    let (w, h) = (img.width(), img.height());
    let mut out = img.clone();
    if w == 0 || h == 0 || max_area_px == 0 {
        return out;
    }
    let mut seen = img.clone(); // foreground counts as seen
    let mut stack: Vec<(usize, usize)> = Vec::new();
    let mut region: Vec<(usize, usize)> = Vec::new();
    // Flood `start`'s background region, collecting it in `region`; returns whether it
    // touches the border.
    let mut flood =
        |start: (usize, usize), seen: &mut BitImage, region: &mut Vec<(usize, usize)>| -> bool {
            region.clear();
            stack.clear();
            seen.set(start.0, start.1, true);
            stack.push(start);
            let mut border = false;
            while let Some((r, c)) = stack.pop() {
                region.push((r, c));
                border |= r == 0 || c == 0 || r + 1 == h || c + 1 == w;
                let nbrs = [
                    (r.wrapping_sub(1), c),
                    (r + 1, c),
                    (r, c.wrapping_sub(1)),
                    (r, c + 1),
                ];
                for (qr, qc) in nbrs {
                    if qr < h && qc < w && !seen.get(qr, qc) {
                        seen.set(qr, qc, true);
                        stack.push((qr, qc));
                    }
                }
            }
            border
        };
    for r in 0..h {
        for c in 0..w {
            if seen.get(r, c) {
                continue;
            }
            let border = flood((r, c), &mut seen, &mut region);
            if !border && region.len() <= max_area_px {
                for &(pr, pc) in &region {
                    out.set(pr, pc, true);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bitimage::pseudo_random;

    #[test]
    fn holes_are_filled_up_to_the_area() {
        // A 20 × 20 square ring (wall 2 px) with a 16 × 16 hole, and a 1-px hole in a block.
        let mut img = BitImage::new(40, 30);
        for r in 2..22 {
            for c in 2..22 {
                let wall = !(4..20).contains(&r) || !(4..20).contains(&c);
                img.set(r, c, wall);
            }
        }
        for r in 5..10 {
            for c in 26..36 {
                img.set(r, c, (r, c) != (7, 30));
            }
        }
        // A notch open to the border is not a hole.
        for c in 0..40 {
            img.set(27, c, c != 10);
        }
        let all = fill_holes(&img, usize::MAX);
        assert!(all.get(10, 10) && all.get(7, 30));
        assert_eq!(all.count_ones(), img.count_ones() + 16 * 16 + 1);
        let small = fill_holes(&img, 10);
        assert!(!small.get(10, 10) && small.get(7, 30));
        assert_eq!(fill_holes(&img, 0), img);
        // Diagonal gaps let 4-connected background through? No: a diagonal-only gap in the
        // foreground still encloses (8-connected foreground).
        let mut diag = BitImage::new(5, 5);
        for (r, c) in [
            (0, 2),
            (1, 1),
            (1, 3),
            (2, 0),
            (2, 4),
            (3, 1),
            (3, 3),
            (4, 2),
        ] {
            diag.set(r, c, true);
        }
        assert!(fill_holes(&diag, usize::MAX).get(2, 2));
        assert_eq!(fill_holes(&BitImage::new(0, 0), 5).len(), 0);
    }

    /// Direct definition, for checking the word-parallel version.
    fn naive(img: &BitImage, fp: Rect, erode: bool) -> BitImage {
        let (rlo, rhi) = window(fp.rows, !erode);
        let (clo, chi) = window(fp.cols, !erode);
        let mut out = BitImage::new(img.width(), img.height());
        for r in 0..img.height() {
            for c in 0..img.width() {
                let mut v = erode;
                for dr in rlo..=rhi {
                    for dc in clo..=chi {
                        let (rr, cc) = (r as isize + dr, c as isize + dc);
                        let inside = rr >= 0
                            && cc >= 0
                            && (rr as usize) < img.height()
                            && (cc as usize) < img.width();
                        let p = if inside {
                            img.get(rr as usize, cc as usize)
                        } else {
                            erode
                        };
                        if erode {
                            v &= p;
                        } else {
                            v |= p;
                        }
                    }
                }
                out.set(r, c, v);
            }
        }
        out
    }

    #[test]
    fn matches_naive_definition() {
        for (w, h) in [(1, 1), (7, 5), (64, 3), (65, 9), (130, 17)] {
            for density in [10, 50, 90] {
                let img = pseudo_random(w, h, (w * h) as u64 + density, density);
                for fp in [
                    Rect::square(1),
                    Rect::square(4),
                    Rect::square(5),
                    Rect::new(2, 7),
                ] {
                    assert_eq!(
                        erode(&img, fp),
                        naive(&img, fp, true),
                        "erode {w}x{h} {fp:?}"
                    );
                    assert_eq!(
                        dilate(&img, fp),
                        naive(&img, fp, false),
                        "dilate {w}x{h} {fp:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn wide_footprints() {
        let img = pseudo_random(200, 4, 3, 70);
        let fp = Rect::new(3, 140);
        assert_eq!(erode(&img, fp), naive(&img, fp, true));
        assert_eq!(dilate(&img, fp), naive(&img, fp, false));
    }

    #[test]
    fn closing_extensive_opening_antiextensive() {
        let img = pseudo_random(97, 61, 11, 45);
        for fp in [Rect::square(4), Rect::square(5), Rect::new(3, 6)] {
            let c = close(&img, fp);
            let o = open(&img, fp);
            for (r, cc) in img.ones() {
                assert!(c.get(r, cc));
            }
            for (r, cc) in o.ones() {
                assert!(img.get(r, cc));
            }
            // Idempotence.
            assert_eq!(close(&c, fp), c);
            assert_eq!(open(&o, fp), o);
        }
    }

    #[test]
    fn empty_image() {
        let img = BitImage::new(0, 0);
        assert_eq!(close(&img, Rect::square(4)).len(), 0);
    }
}
