//! Exact de-duplication of prediction work: the forest only ever compares a feature with its
//! split thresholds, so the path a row takes through every tree depends only on where each
//! feature value falls among that feature's sorted thresholds (its *bin*). Rows with the same
//! bins on the features the forest uses take the same paths and get bit-identical class
//! probabilities. [`Binning`] maps a row to one `u64` key of its bins; the forest then walks
//! each distinct key once.
//!
//! On a KITTI scan this turns 124 000 walks into a few hundred (0.2 m cubes: only the
//! intensity, 99 distinct values, is used by the LAS-trained forest) or a few tens of
//! thousands (1 m columns). A value's bin is a table lookup on the top bits of its
//! order-preserving integer image followed by a binary search of the few thresholds inside
//! that table cell.

use crate::features::{Row, N_FEATURES};

/// Top bits of the order-preserving image indexing the coarse table (65 537 entries per used
/// feature, 256 KB, built once per forest): sign, exponent and 7 mantissa bits, so a cell
/// spans 1/128 of an octave and rarely holds more than one threshold. (14 bits measured 12 %
/// slower on the 1 m column forest.)
const TABLE_BITS: u32 = 16;

/// A key that no row maps to: rows with a NaN in a used feature (walked individually).
pub(crate) const NO_KEY: u64 = u64::MAX;

/// The thresholds of one feature.
#[derive(Debug, Clone)]
struct FeatureBins {
    feature: usize,
    /// Position of this feature's bin in the key.
    shift: u32,
    /// Distinct split thresholds of the feature over all trees, ascending, `-0.0` folded
    /// into `+0.0`.
    thresholds: Vec<f32>,
    /// `table[c]` = thresholds whose image is below the start of cell `c`
    /// (`2^TABLE_BITS + 1` entries).
    table: Vec<u32>,
}

/// Order-preserving map of a non-NaN `f32` to `u32` (`-inf` → smallest, `+inf` → largest;
/// `-0.0` sorts below `+0.0`, so callers fold it first).
#[inline]
fn ordered(x: f32) -> u32 {
    let b = x.to_bits();
    if b & 0x8000_0000 != 0 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// The bin keys of a forest's rows.
#[derive(Debug, Clone, Default)]
pub(crate) struct Binning {
    feats: Vec<FeatureBins>,
    /// `false` when the bins of the used features do not fit in 63 bits (then nothing is
    /// de-duplicated).
    usable: bool,
}

impl Binning {
    /// From the split thresholds of every internal node, grouped by feature.
    pub(crate) fn new(mut per_feature: [Vec<f32>; N_FEATURES]) -> Binning {
        let mut feats = Vec::new();
        let mut shift = 0u32;
        for (feature, t) in per_feature.iter_mut().enumerate() {
            if t.is_empty() {
                continue; // never split on: it cannot change any path
            }
            for v in t.iter_mut() {
                *v += 0.0; // -0.0 + 0.0 = +0.0: the comparison treats them as equal
            }
            t.sort_unstable_by(f32::total_cmp);
            t.dedup();
            let table: Vec<u32> = (0..=(1u64 << TABLE_BITS))
                .map(|c| {
                    let start = c << (32 - TABLE_BITS);
                    t.partition_point(|&v| (ordered(v) as u64) < start) as u32
                })
                .collect();
            // Bins 0..=len need this many bits.
            let bits = 64 - (t.len() as u64).leading_zeros();
            feats.push(FeatureBins {
                feature,
                shift,
                thresholds: std::mem::take(t),
                table,
            });
            shift += bits;
        }
        Binning {
            feats,
            usable: shift <= 63,
        }
    }

    /// Whether keys are available.
    pub(crate) fn usable(&self) -> bool {
        self.usable
    }

    /// The key of a row, [`NO_KEY`] when a used feature is NaN. Two rows with the same key
    /// satisfy `x[f] > t` for exactly the same thresholds `t` of every used feature `f`.
    #[inline]
    pub(crate) fn key(&self, row: &Row) -> u64 {
        let mut k = 0u64;
        for fb in &self.feats {
            let x = row[fb.feature] + 0.0;
            if x.is_nan() {
                return NO_KEY;
            }
            let c = (ordered(x) >> (32 - TABLE_BITS)) as usize;
            let (lo, hi) = (fb.table[c] as usize, fb.table[c + 1] as usize);
            // Thresholds strictly below x, i.e. those for which `x > t` steps right.
            let bin = lo + fb.thresholds[lo..hi].partition_point(|&t| t < x);
            k |= (bin as u64) << fb.shift;
        }
        k
    }

    /// Indices of the features the forest splits on.
    pub(crate) fn used_features(&self) -> Vec<usize> {
        self.feats.iter().map(|f| f.feature).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ordered_is_monotone() {
        let v = [
            f32::NEG_INFINITY,
            -3.5,
            -1e-30,
            0.0,
            1e-30,
            0.25,
            7.0,
            f32::INFINITY,
        ];
        for w in v.windows(2) {
            assert!(ordered(w[0]) < ordered(w[1]), "{w:?}");
        }
    }

    #[test]
    fn same_key_means_same_comparisons() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut th: [Vec<f32>; N_FEATURES] = Default::default();
        for f in [0usize, 2, 3] {
            th[f] = (0..300).map(|_| rng.random_range(-5.0..5.0f32)).collect();
            th[f].extend([0.0, -0.0, 1e-8, -1e-8, 2.5, 2.5]);
        }
        let all = th.clone();
        let b = Binning::new(th);
        assert!(b.usable());
        assert_eq!(b.used_features(), vec![0, 2, 3]);
        let sig = |r: &Row| -> Vec<bool> {
            (0..N_FEATURES)
                .flat_map(|f| all[f].iter().map(move |&t| r[f] > t))
                .collect()
        };
        let mut rows: Vec<Row> = (0..3000)
            .map(|_| std::array::from_fn(|_| rng.random_range(-6.0..6.0f32)))
            .collect();
        rows.extend([
            [0.0, 9.0, -0.0, 2.5],
            [-0.0, -9.0, 0.0, 2.5000002],
            [1e-8, 0.0, -1e-8, f32::INFINITY],
            [f32::NEG_INFINITY, 0.0, 0.0, 0.0],
        ]);
        let mut by_key = std::collections::HashMap::new();
        for r in &rows {
            let k = b.key(r);
            let s = sig(r);
            assert_eq!(by_key.entry(k).or_insert_with(|| s.clone()), &s, "{r:?}");
        }
        // Feature 1 is never split on: changing it does not change the key.
        assert_eq!(b.key(&[1.0, 5.0, 1.0, 1.0]), b.key(&[1.0, -5.0, 1.0, 1.0]));
        assert_eq!(b.key(&[f32::NAN, 0.0, 0.0, 0.0]), NO_KEY);
        // -0.0 and +0.0 share the key (they compare equal to every threshold).
        assert_eq!(b.key(&[-0.0, 0.0, 0.0, 0.0]), b.key(&[0.0, 0.0, 0.0, 0.0]));
    }
}
