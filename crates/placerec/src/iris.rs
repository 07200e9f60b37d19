//! LiDAR-Iris (Wang et al., IROS 2020), the descriptor of the paper's system.
//!
//! 1. **Iris image**: the bird's-eye view in polar bins, `rows` range bins (1 m up to 80 m)
//!    × `cols` azimuth bins (1°); each pixel is an 8-bit code whose bit `k` is set when a
//!    point of that bin lies in height band `k` (8 bands of equal width over
//!    `[−sensor height, height_max_m]`).
//! 2. **Log-Gabor features**: each image row (a function of azimuth) is filtered with
//!    `scales` 1-D Log-Gabor filters in the frequency domain,
//!    `G(f) = exp(−(ln(f/f₀))² / (2 (ln σ_f)²))` with `f₀ = 1/λ`, `λ = λ_min · mult^s`
//!    (the reference implementation's 4 scales, λ_min = 18 px, mult = 1.6, σ_f = 0.75); the
//!    signs of the real and imaginary parts of each response give 2 bits per scale
//!    (8 bits per pixel in all), and a **mask** marks the responses too small to carry a sign.
//! 3. **Distance**: the fraction of unmasked bits that differ (normalised Hamming distance),
//!    minimised over circular column shifts — so it is invariant to the sensor's yaw, and
//!    the best shift is the yaw between the scans.
//! 4. **Coarse alignment** of the shift search: as the reference implementation aligns the
//!    two images by FFT before it evaluates the Hamming distance at a few shifts (5 around
//!    the match and 5 around its 180° flip), the shifts are ranked by the circular
//!    cross-correlation `x(s) = Σ_bands Σ_c a_b(c) · b_b(c + s)` of the images' zero-mean column
//!    occupancy (set height bits per column in each band of 8 range rows; the spectra are
//!    kept with the descriptor, so a pair costs one product and one inverse FFT), and the
//!    Hamming distance is evaluated within ±[`IrisParams::coarse_window`] (3) columns of the
//!    [`IrisParams::coarse_peaks`] (6) highest local maxima of `x`: at most 42 of the 360
//!    shifts. When the exhaustive minimum lies in one of those windows — the same place seen
//!    again, whatever the yaw (tests, and the real KITTI revisit) — the distance and yaw are
//!    the exhaustive ones to the bit; otherwise the distance is larger (the best shift was
//!    not evaluated), which can only rank a candidate lower. `coarse_peaks = 0` is the
//!    exhaustive search; [`Iris::distance_exhaustive`] always is.
//!
//! Bits are packed per column (`rows × 8` bits in 64-bit words), so a shift is an index
//! offset and the Hamming distance two contiguous runs (either side of the wrap) of XOR +
//! popcount, O(rows · cols) word operations per evaluated shift; the run is compiled for AVX2, for
//! `popcnt` and portably, and the CPU's best is chosen at run time (integer counts: the same
//! distance from each). The image is binned and the rows filtered in parallel (rayon), with a
//! result independent of the thread count.
//!
//! The retrieval key is the mean bit occupancy of each range band (rotation invariant).

use crate::{Descriptor, KEY_LEN};
use rayon::prelude::*;
use rustfft::num_complex::Complex32;
use rustfft::FftPlanner;

/// Points per parallel chunk when the image is binned.
const POINT_CHUNK: usize = 16_384;

/// LiDAR-Iris parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrisParams {
    /// Range bins.
    pub rows: usize,
    /// Azimuth bins.
    pub cols: usize,
    /// Maximum range, metres.
    pub max_range_m: f32,
    /// Sensor height above the ground, metres.
    pub sensor_height_m: f32,
    /// Top of the highest height band above the sensor, metres.
    pub height_max_m: f32,
    /// Log-Gabor scales (at most 32: 2 bits each, 64 per pixel; more are cut to 32).
    pub scales: usize,
    /// Shortest wavelength, pixels.
    pub min_wavelength_px: f32,
    /// Wavelength multiplier between scales.
    pub mult: f32,
    /// Bandwidth parameter σ_f.
    pub sigma_on_f: f32,
    /// Coarse alignment of the shift search: the Hamming distance is evaluated only within
    /// [`IrisParams::coarse_window`] columns of the `coarse_peaks` highest peaks of the
    /// circular cross-correlation of the two images' column occupancy (per band of 8 range
    /// rows, by FFT). 0: every shift (the exhaustive search).
    pub coarse_peaks: usize,
    /// Half-width of the window around each coarse peak, columns.
    pub coarse_window: usize,
}

impl Default for IrisParams {
    fn default() -> Self {
        IrisParams {
            rows: 80,
            cols: 360,
            max_range_m: 80.0,
            sensor_height_m: 2.0,
            height_max_m: 6.0,
            scales: 4,
            min_wavelength_px: 18.0,
            mult: 1.6,
            sigma_on_f: 0.75,
            coarse_peaks: 6,
            coarse_window: 3,
        }
    }
}

/// A LiDAR-Iris descriptor.
#[derive(Debug, Clone, PartialEq)]
pub struct Iris {
    /// Parameters.
    pub params: IrisParams,
    /// The 8-bit iris image, row-major (`rows × cols`).
    pub image: Vec<u8>,
    /// Feature bits per column: `words` u64 per column.
    bits: Vec<u64>,
    /// Mask bits per column (1 = usable).
    mask: Vec<u64>,
    words: usize,
    /// Spectra (bins `0..=cols/2`) of the zero-mean column occupancy of each band of
    /// [`BAND_ROWS`] range rows: the coarse alignment's input.
    spectrum: Vec<Complex32>,
}

/// Range rows per band of the coarse alignment's occupancy signal.
const BAND_ROWS: usize = 8;

impl Iris {
    /// The descriptor of `points` (sensor frame, metres).
    pub fn new(points: &[[f32; 3]], mut params: IrisParams) -> Iris {
        params.scales = params.scales.min(32);
        let (nr, nc) = (params.rows, params.cols);
        let lo = -params.sensor_height_m;
        let band = (params.height_max_m - lo) / 8.0;
        // Points binned in parallel chunks; a pixel's code is the OR of its points' bands, so
        // the merged image does not depend on the chunking.
        let image = points
            .par_chunks(POINT_CHUNK)
            .map(|chunk| {
                let mut image = vec![0u8; nr * nc];
                for p in chunk {
                    let r = p[0].hypot(p[1]);
                    if r >= params.max_range_m || r < 0.1 || !p.iter().all(|v| v.is_finite()) {
                        continue;
                    }
                    let row = ((r / params.max_range_m) * nr as f32) as usize;
                    let az = p[1].atan2(p[0]).rem_euclid(std::f32::consts::TAU);
                    let col = ((az / std::f32::consts::TAU) * nc as f32) as usize % nc;
                    let k = ((p[2] - lo) / band).floor();
                    if (0.0..8.0).contains(&k) {
                        image[row.min(nr - 1) * nc + col] |= 1 << (k as u32);
                    }
                }
                image
            })
            .reduce(
                || vec![0u8; nr * nc],
                |mut a, b| {
                    for (x, y) in a.iter_mut().zip(b) {
                        *x |= y;
                    }
                    a
                },
            );
        let bits_per_col = nr * params.scales * 2;
        let words = bits_per_col.div_ceil(64);
        let mut bits = vec![0u64; words * nc];
        let mut mask = vec![0u64; words * nc];
        let mut planner = FftPlanner::<f32>::new();
        let fwd = planner.plan_fft_forward(nc);
        let inv = planner.plan_fft_inverse(nc);
        // The filters in the frequency domain (one-sided: negative frequencies zeroed, so the
        // response is analytic and its phase meaningful).
        let filters: Vec<Vec<f32>> = (0..params.scales)
            .map(|s| {
                let wavelength = params.min_wavelength_px * params.mult.powi(s as i32);
                let f0 = 1.0 / wavelength;
                let ls = params.sigma_on_f.ln();
                (0..nc)
                    .map(|i| {
                        let f = i as f32 / nc as f32;
                        if i == 0 || i > nc / 2 {
                            0.0
                        } else {
                            (-(f / f0).ln().powi(2) / (2.0 * ls * ls)).exp()
                        }
                    })
                    .collect()
            })
            .collect();
        // Each row filtered on its own (in parallel): its feature and mask bits per column,
        // then placed in the column words in row order.
        let bits_per_row = params.scales * 2;
        let rows: Vec<Vec<(u64, u64)>> = (0..nr)
            .into_par_iter()
            .map(|r| {
                let mut spec: Vec<Complex32> = (0..nc)
                    .map(|c| Complex32::new(f32::from(image[r * nc + c]), 0.0))
                    .collect();
                fwd.process(&mut spec);
                let mut resp = vec![Complex32::new(0.0, 0.0); nc];
                let mut out = vec![(0u64, 0u64); nc];
                for (s, filt) in filters.iter().enumerate() {
                    for c in 0..nc {
                        resp[c] = spec[c] * filt[c];
                    }
                    inv.process(&mut resp);
                    for c in 0..nc {
                        let z = resp[c] / nc as f32;
                        let usable = z.norm() > 1e-3;
                        for (off, v) in [(0, z.re), (1, z.im)] {
                            let bit = 1u64 << (s * 2 + off);
                            if v > 0.0 {
                                out[c].0 |= bit;
                            }
                            if usable {
                                out[c].1 |= bit;
                            }
                        }
                    }
                }
                out
            })
            .collect();
        for (r, row) in rows.iter().enumerate() {
            for (c, &(f, m)) in row.iter().enumerate() {
                for i in 0..bits_per_row {
                    let b = r * bits_per_row + i;
                    let (w, sh) = (c * words + b / 64, b % 64);
                    bits[w] |= ((f >> i) & 1) << sh;
                    mask[w] |= ((m >> i) & 1) << sh;
                }
            }
        }
        let spectrum = occupancy_spectrum(&image, nr, nc, fwd.as_ref());
        Iris {
            params,
            image,
            bits,
            mask,
            words,
            spectrum,
        }
    }
}

/// The spectra (bins `0..=nc/2`) of the zero-mean column occupancy (set height bands) of
/// each band of [`BAND_ROWS`] rows of `image`, band after band.
fn occupancy_spectrum(
    image: &[u8],
    nr: usize,
    nc: usize,
    fwd: &dyn rustfft::Fft<f32>,
) -> Vec<Complex32> {
    let half = nc / 2 + 1;
    let mut out = Vec::with_capacity(nr.div_ceil(BAND_ROWS) * half);
    let mut buf = vec![Complex32::new(0.0, 0.0); nc];
    for r0 in (0..nr).step_by(BAND_ROWS) {
        for (c, b) in buf.iter_mut().enumerate() {
            let occ: u32 = (r0..(r0 + BAND_ROWS).min(nr))
                .map(|r| image[r * nc + c].count_ones())
                .sum();
            *b = Complex32::new(occ as f32, 0.0);
        }
        fwd.process(&mut buf);
        // Zero mean: the constant would raise every shift alike.
        buf[0] = Complex32::new(0.0, 0.0);
        out.extend_from_slice(&buf[..half]);
    }
    out
}

thread_local! {
    /// FFT plans of the coarse alignment (a planner caches its plans per length).
    static PLANNER: std::cell::RefCell<FftPlanner<f32>> = std::cell::RefCell::new(FftPlanner::new());
}

impl Iris {
    /// The column shifts the distance to `other` evaluates, increasing: every shift, or
    /// (coarse alignment) the windows around the highest peaks of the occupancy
    /// cross-correlation `x(s) = Σ_c a(c) · b(c + s)`, summed over the bands.
    fn shifts(&self, other: &Iris) -> Vec<usize> {
        let nc = self.params.cols;
        let (peaks, win) = (self.params.coarse_peaks, self.params.coarse_window);
        let half = nc / 2 + 1;
        if peaks == 0
            || 2 * win + 1 >= nc
            || self.spectrum.len() != other.spectrum.len()
            || !self.spectrum.len().is_multiple_of(half)
        {
            return (0..nc).collect();
        }
        // X(f) = Σ_bands conj(A(f)) B(f); the negative frequencies by Hermitian symmetry.
        let mut x = vec![Complex32::new(0.0, 0.0); nc];
        for (a, b) in self
            .spectrum
            .chunks_exact(half)
            .zip(other.spectrum.chunks_exact(half))
        {
            for f in 0..half {
                x[f] += a[f].conj() * b[f];
            }
        }
        for f in half..nc {
            x[f] = x[nc - f].conj();
        }
        PLANNER.with(|p| p.borrow_mut().plan_fft_inverse(nc).process(&mut x));
        let corr: Vec<f32> = x.iter().map(|z| z.re).collect();
        // Local maxima (circular), highest first; ties by shift.
        let mut maxima: Vec<usize> = (0..nc)
            .filter(|&s| {
                let (l, r) = (corr[(s + nc - 1) % nc], corr[(s + 1) % nc]);
                corr[s] >= l && corr[s] > r
            })
            .collect();
        maxima.sort_by(|&a, &b| corr[b].total_cmp(&corr[a]).then(a.cmp(&b)));
        let mut take = vec![false; nc];
        for &m in maxima.iter().take(peaks) {
            for d in 0..=2 * win {
                take[(m + nc + d - win) % nc] = true;
            }
        }
        if maxima.is_empty() {
            // A flat correlation (an empty image): nothing to align on.
            return (0..nc).collect();
        }
        (0..nc).filter(|&s| take[s]).collect()
    }

    /// `(distance, best shift)` over the given shifts (increasing; the first of equal
    /// distances wins).
    fn search(&self, other: &Iris, shifts: impl Iterator<Item = usize>) -> (f32, usize) {
        let nc = self.params.cols;
        let w = self.words;
        let mut best = (f32::INFINITY, 0usize);
        for shift in shifts {
            // Column c of self against column (c + shift) mod nc of other: with the columns
            // stored contiguously, the wrap splits the pairs into two runs of whole words.
            let split = (nc - shift) * w;
            let (d0, v0) = masked_hamming(
                &self.bits[..split],
                &self.mask[..split],
                &other.bits[shift * w..],
                &other.mask[shift * w..],
            );
            let (d1, v1) = masked_hamming(
                &self.bits[split..],
                &self.mask[split..],
                &other.bits[..shift * w],
                &other.mask[..shift * w],
            );
            let d = hamming_ratio(d0 + d1, v0 + v1);
            if d < best.0 {
                best = (d, shift);
            }
        }
        best
    }

    /// The distance and yaw of the exhaustive search over every column shift (what
    /// [`Descriptor::distance`] gives with `coarse_peaks` = 0).
    pub fn distance_exhaustive(&self, other: &Iris) -> (f32, f32) {
        let nc = self.params.cols;
        if !self.comparable(other) {
            return (1.0, 0.0);
        }
        let best = self.search(other, 0..nc);
        let yaw = best.1 as f32 * std::f32::consts::TAU / nc as f32;
        (best.0, crate::wrap(yaw))
    }

    fn comparable(&self, other: &Iris) -> bool {
        let n = self.params.cols * self.words;
        other.params == self.params
            && self.bits.len() == n
            && other.bits.len() == n
            && other.words == self.words
    }
}

impl Descriptor for Iris {
    fn key(&self) -> [f32; KEY_LEN] {
        let (nr, nc) = (self.params.rows, self.params.cols);
        let mut k = [0.0f32; KEY_LEN];
        let mut n = [0usize; KEY_LEN];
        for r in 0..nr {
            let i = (r * KEY_LEN) / nr;
            let occ: u32 = self.image[r * nc..(r + 1) * nc]
                .iter()
                .map(|v| v.count_ones())
                .sum();
            k[i] += occ as f32 / (8 * nc) as f32;
            n[i] += 1;
        }
        for (v, c) in k.iter_mut().zip(n) {
            if c > 0 {
                *v /= c as f32;
            }
        }
        k
    }

    fn distance(&self, other: &Iris) -> (f32, f32) {
        let nc = self.params.cols;
        if !self.comparable(other) {
            return (1.0, 0.0);
        }
        let best = self.search(other, self.shifts(other).into_iter());
        let yaw = best.1 as f32 * std::f32::consts::TAU / nc as f32;
        (best.0, crate::wrap(yaw))
    }
}

/// The normalised Hamming distance of `diff` differing among `valid` usable bits (1 when
/// none is usable).
fn hamming_ratio(diff: u32, valid: u32) -> f32 {
    if valid == 0 {
        1.0
    } else {
        diff as f32 / valid as f32
    }
}

/// `(Σ popcount((a ⊕ b) ∧ ma ∧ mb), Σ popcount(ma ∧ mb))` over equally long word runs: the
/// differing and the usable bits of one column shift. Integer counts, so the result does not
/// depend on which of the two implementations below runs.
fn masked_hamming(a: &[u64], ma: &[u64], b: &[u64], mb: &[u64]) -> (u32, u32) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("popcnt")
        {
            // SAFETY: the CPU supports both features the function enables.
            return unsafe { masked_hamming_avx2(a, ma, b, mb) };
        }
        if std::arch::is_x86_feature_detected!("popcnt") {
            // SAFETY: the CPU supports `popcnt`, the only feature the function enables.
            return unsafe { masked_hamming_popcnt(a, ma, b, mb) };
        }
    }
    masked_hamming_portable(a, ma, b, mb)
}

#[inline(always)]
fn masked_hamming_portable(a: &[u64], ma: &[u64], b: &[u64], mb: &[u64]) -> (u32, u32) {
    let n = a.len().min(ma.len()).min(b.len()).min(mb.len());
    let (a, ma, b, mb) = (&a[..n], &ma[..n], &b[..n], &mb[..n]);
    let (mut diff, mut valid) = (0u32, 0u32);
    for i in 0..n {
        let m = ma[i] & mb[i];
        diff += ((a[i] ^ b[i]) & m).count_ones();
        valid += m.count_ones();
    }
    (diff, valid)
}

/// [`masked_hamming_portable`] compiled with the `popcnt` instruction (the portable build of
/// x86_64 counts bits with a dozen shifts and masks instead).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "popcnt")]
unsafe fn masked_hamming_popcnt(a: &[u64], ma: &[u64], b: &[u64], mb: &[u64]) -> (u32, u32) {
    masked_hamming_portable(a, ma, b, mb)
}

/// [`masked_hamming_portable`] vectorised with AVX2 (the compiler counts bits in 256-bit
/// lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
unsafe fn masked_hamming_avx2(a: &[u64], ma: &[u64], b: &[u64], mb: &[u64]) -> (u32, u32) {
    masked_hamming_portable(a, ma, b, mb)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` points drawn at random over a place whose surface height is a function of
    /// (range, azimuth) — `place` selects the function — rotated by `rot` about z.
    fn scene(place: u32, rot: f32, seed: u32, n: usize) -> Vec<[f32; 3]> {
        let mut pts = Vec::new();
        let mut x = seed;
        let mut rnd = || {
            x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (x >> 8) as f32 / (1u32 << 24) as f32
        };
        let ph = place as f32;
        for _ in 0..n {
            let a = rnd() * std::f32::consts::TAU;
            let r = 5.0 + 40.0 * rnd();
            // Height depends on the place (azimuth pattern), not on the noise draw.
            let h = 3.0
                * ((a + ph).sin() + 0.5 * ((2.0 + ph) * a + 1.0).cos() + (r * 0.2 + ph).cos())
                    .abs()
                - 1.5;
            pts.push([r * a.cos(), r * a.sin(), h + 0.05 * rnd()]);
        }
        let (s, c) = rot.sin_cos();
        pts.iter()
            .map(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]])
            .collect()
    }

    #[test]
    fn iris_is_yaw_invariant_and_finds_the_yaw() {
        let p = IrisParams::default();
        // As many points as one HDL-64E scan.
        let n = 120_000;
        let a = Iris::new(&scene(0, 0.0, 1, n), p);
        let rot = 100.0f32.to_radians();
        let b = Iris::new(&scene(0, rot, 2, n), p);
        let other = Iris::new(&scene(1, 0.0, 3, n), p);
        let (d, yaw) = a.distance(&b);
        let (d_other, _) = a.distance(&other);
        let (d_self, _) = a.distance(&a);
        println!("same place {d}, other place {d_other}, yaw {yaw}");
        assert_eq!(d_self, 0.0);
        // Hamming distances of LiDAR-Iris are not small in absolute terms (about 0.33 for the
        // real KITTI revisit, 0.4–0.45 between different real places); what matters is
        // that the same place, resampled and turned, is clearly nearer than another place.
        assert!(d + 0.1 < d_other, "same place {d}, other place {d_other}");
        assert!(
            (crate::wrap(yaw - rot)).abs() < 3.0f32.to_radians(),
            "{yaw}"
        );
    }

    #[test]
    fn a_sparse_resampling_stays_nearer_than_another_place() {
        // 20 000 points: about 1.4 points per occupied pixel, so the pixels' occupancy
        // itself is random and the distance of the same place rises (≈ 0.36); the ranking
        // must still hold.
        let p = IrisParams::default();
        let a = Iris::new(&scene(0, 0.0, 1, 20_000), p);
        let b = Iris::new(&scene(0, 0.5, 2, 20_000), p);
        let other = Iris::new(&scene(1, 0.0, 3, 20_000), p);
        let (d, _) = a.distance(&b);
        let (d_other, _) = a.distance(&other);
        println!("sparse: same place {d}, other place {d_other}");
        assert!(d < d_other, "same place {d}, other place {d_other}");
    }

    /// The shift search written plainly (every shift, every column modulo `cols`, one
    /// word at a time): the reference of the split-run, vectorised search.
    fn distance_reference(a: &Iris, b: &Iris) -> (f32, f32) {
        let (nc, w) = (a.params.cols, a.words);
        let mut best = (f32::INFINITY, 0usize);
        for shift in 0..nc {
            let (mut diff, mut valid) = (0u32, 0u32);
            for c in 0..nc {
                let cb = (c + shift) % nc;
                for i in 0..w {
                    let m = a.mask[c * w + i] & b.mask[cb * w + i];
                    diff += ((a.bits[c * w + i] ^ b.bits[cb * w + i]) & m).count_ones();
                    valid += m.count_ones();
                }
            }
            let d = hamming_ratio(diff, valid);
            if d < best.0 {
                best = (d, shift);
            }
        }
        (
            best.0,
            crate::wrap(best.1 as f32 * std::f32::consts::TAU / nc as f32),
        )
    }

    #[test]
    fn the_fast_shift_search_is_the_plain_one() {
        let p = IrisParams::default();
        let descs: Vec<Iris> = (0..4)
            .map(|k| Iris::new(&scene(k % 2, 0.7 * k as f32, 10 + k, 30_000), p))
            .collect();
        for a in &descs {
            for b in &descs {
                let (d, y) = a.distance_exhaustive(b);
                let (dr, yr) = distance_reference(a, b);
                assert_eq!((d.to_bits(), y.to_bits()), (dr.to_bits(), yr.to_bits()));
                let n = a.bits.len();
                assert_eq!(
                    masked_hamming_portable(&a.bits, &a.mask, &b.bits, &b.mask),
                    masked_hamming(&a.bits[..n], &a.mask[..n], &b.bits[..n], &b.mask[..n])
                );
            }
        }
    }

    #[test]
    fn the_coarse_alignment_finds_the_exhaustive_minimum_of_a_revisit() {
        // The same place resampled and turned by several yaws: the coarse search evaluates
        // a few windows of shifts and must find the exhaustive minimum to the bit; between
        // different places it may only be higher (fewer shifts evaluated).
        let p = IrisParams::default();
        let a = Iris::new(&scene(0, 0.0, 1, 60_000), p);
        for (k, deg) in [7.0f32, 95.0, 181.0, 300.0].into_iter().enumerate() {
            let b = Iris::new(&scene(0, deg.to_radians(), 20 + k as u32, 60_000), p);
            let (d, y) = a.distance(&b);
            let (de, ye) = a.distance_exhaustive(&b);
            assert_eq!(
                (d.to_bits(), y.to_bits()),
                (de.to_bits(), ye.to_bits()),
                "{deg}"
            );
            assert!(a.shifts(&b).len() <= p.coarse_peaks * (2 * p.coarse_window + 1));
        }
        let other = Iris::new(&scene(1, 0.0, 3, 60_000), p);
        assert!(a.distance(&other).0 >= a.distance_exhaustive(&other).0);
        // coarse_peaks = 0 is the exhaustive search.
        let full = IrisParams {
            coarse_peaks: 0,
            ..p
        };
        let (fa, fo) = (
            Iris::new(&scene(0, 0.0, 1, 60_000), full),
            Iris::new(&scene(1, 0.0, 3, 60_000), full),
        );
        assert_eq!(fa.shifts(&fo).len(), p.cols);
        assert_eq!(fa.distance(&fo), fa.distance_exhaustive(&fo));
    }

    #[test]
    fn the_parallel_image_and_features_do_not_depend_on_the_threads() {
        let p = IrisParams::default();
        let pts = scene(0, 0.3, 5, 50_000);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| Iris::new(&pts, p));
        let many = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap()
            .install(|| Iris::new(&pts, p));
        assert_eq!(one, many);
    }
}
