//! Bit-packed binary images (one bit per pixel, 64 pixels per word), with plain/raw PBM
//! and PNG input/output.
//!
//! Pixel `(row, col)` is bit `col % 64` of word `row * words_per_row + col / 64`. Bits past
//! the image width in the last word of a row are always zero, so word-wise counts and
//! comparisons need no masking. Row 0 is the top row of the picture.

use crate::{Error, Result};

/// A binary image, bit-packed by rows. `true` = foreground (road).
#[derive(Clone, PartialEq, Eq)]
pub struct BitImage {
    width: usize,
    height: usize,
    words_per_row: usize,
    data: Vec<u64>,
}

impl std::fmt::Debug for BitImage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "BitImage {}x{} ({} set)",
            self.width,
            self.height,
            self.count_ones()
        )
    }
}

impl BitImage {
    /// An all-background image of `width` × `height` pixels.
    pub fn new(width: usize, height: usize) -> Self {
        let words_per_row = width.div_ceil(64);
        BitImage {
            width,
            height,
            words_per_row,
            data: vec![0; words_per_row * height],
        }
    }

    /// Build from a row-major slice of booleans (`pixels.len() == width * height`).
    pub fn from_bools(width: usize, height: usize, pixels: &[bool]) -> Result<Self> {
        if pixels.len() != width * height {
            return Err(Error::PixelCount {
                width,
                height,
                needed: width * height,
                got: pixels.len(),
            });
        }
        let mut img = BitImage::new(width, height);
        for (i, &p) in pixels.iter().enumerate() {
            if p {
                img.set(i / width.max(1), i % width.max(1), true);
            }
        }
        Ok(img)
    }

    /// Width in pixels (columns).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels (rows).
    pub fn height(&self) -> usize {
        self.height
    }

    /// Number of 64-bit words per row.
    pub fn words_per_row(&self) -> usize {
        self.words_per_row
    }

    /// The words of row `r`.
    pub fn row(&self, r: usize) -> &[u64] {
        &self.data[r * self.words_per_row..(r + 1) * self.words_per_row]
    }

    /// The words of row `r`, mutable. Callers must keep the bits past the width zero
    /// (or call [`BitImage::clear_padding`]).
    pub fn row_mut(&mut self, r: usize) -> &mut [u64] {
        &mut self.data[r * self.words_per_row..(r + 1) * self.words_per_row]
    }

    /// Mask of the valid bits in the last word of a row.
    pub(crate) fn last_word_mask(&self) -> u64 {
        let rem = self.width % 64;
        if rem == 0 {
            u64::MAX
        } else {
            (1u64 << rem) - 1
        }
    }

    /// Zero the bits past the image width in every row.
    pub fn clear_padding(&mut self) {
        if self.words_per_row == 0 {
            return;
        }
        let mask = self.last_word_mask();
        let wpr = self.words_per_row;
        for r in 0..self.height {
            self.data[r * wpr + wpr - 1] &= mask;
        }
    }

    /// Pixel value; `false` outside the image.
    #[inline]
    pub fn get(&self, r: usize, c: usize) -> bool {
        if r >= self.height || c >= self.width {
            return false;
        }
        (self.data[r * self.words_per_row + c / 64] >> (c % 64)) & 1 == 1
    }

    /// Set a pixel (ignored outside the image).
    #[inline]
    pub fn set(&mut self, r: usize, c: usize, v: bool) {
        if r >= self.height || c >= self.width {
            return;
        }
        let w = &mut self.data[r * self.words_per_row + c / 64];
        let bit = 1u64 << (c % 64);
        if v {
            *w |= bit;
        } else {
            *w &= !bit;
        }
    }

    /// Number of foreground pixels.
    pub fn count_ones(&self) -> usize {
        self.data.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// True when the image has no pixels at all (zero width or height).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Pixels where `self` and `other` differ (both must have the same size).
    pub fn count_diff(&self, other: &BitImage) -> usize {
        assert_eq!((self.width, self.height), (other.width, other.height));
        self.data
            .iter()
            .zip(&other.data)
            .map(|(a, b)| (a ^ b).count_ones() as usize)
            .sum()
    }

    /// Clear every pixel that is set in `other` (`self ∧ ¬other`; both must have the same
    /// size, else `self` is left unchanged and `false` returned).
    pub fn and_not_assign(&mut self, other: &BitImage) -> bool {
        if (self.width, self.height) != (other.width, other.height) {
            return false;
        }
        for (a, b) in self.data.iter_mut().zip(&other.data) {
            *a &= !b;
        }
        true
    }

    /// Foreground pixels as `(row, col)`, in row-major order.
    pub fn ones(&self) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for r in 0..self.height {
            for (wi, &w) in self.row(r).iter().enumerate() {
                let mut w = w;
                while w != 0 {
                    let b = w.trailing_zeros() as usize;
                    out.push((r, wi * 64 + b));
                    w &= w - 1;
                }
            }
        }
        out
    }

    /// Parse a PBM image (plain `P1` or raw `P4`); 1 = foreground. `name` names the source
    /// in error messages.
    pub fn from_pbm(bytes: &[u8], name: &str) -> Result<Self> {
        let bad = |message: String| Error::Pbm {
            name: name.to_string(),
            message,
        };
        let mut pos = 0usize;
        // Read one whitespace-separated token, skipping `#` comments.
        let token = |pos: &mut usize| -> Option<(usize, usize)> {
            loop {
                while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
                    *pos += 1;
                }
                if *pos < bytes.len() && bytes[*pos] == b'#' {
                    while *pos < bytes.len() && bytes[*pos] != b'\n' {
                        *pos += 1;
                    }
                    continue;
                }
                break;
            }
            let start = *pos;
            while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() && bytes[*pos] != b'#' {
                *pos += 1;
            }
            (start < *pos).then_some((start, *pos))
        };
        let magic = token(&mut pos).ok_or_else(|| bad("empty file".into()))?;
        let magic = &bytes[magic.0..magic.1];
        let raw = match magic {
            b"P1" => false,
            b"P4" => true,
            _ => return Err(bad("not a PBM file (magic must be P1 or P4)".into())),
        };
        let num = |pos: &mut usize, what: &str| -> Result<usize> {
            let (s, e) = token(pos).ok_or_else(|| bad(format!("missing {what}")))?;
            std::str::from_utf8(&bytes[s..e])
                .ok()
                .and_then(|t| t.parse::<usize>().ok())
                .ok_or_else(|| bad(format!("bad {what} at byte {s}")))
        };
        let width = num(&mut pos, "width")?;
        let height = num(&mut pos, "height")?;
        if width.saturating_mul(height) > 1 << 28 {
            return Err(bad(format!("image {width}x{height} is too large")));
        }
        let mut img = BitImage::new(width, height);
        if raw {
            pos += 1; // the single whitespace after the header
            let row_bytes = width.div_ceil(8);
            if bytes.len() < pos + row_bytes * height {
                return Err(bad(format!(
                    "raw data truncated: need {} bytes after the header, have {}",
                    row_bytes * height,
                    bytes.len().saturating_sub(pos)
                )));
            }
            let end = pos + row_bytes * height;
            if bytes.len() > end {
                return Err(bad(format!(
                    "{} bytes of data after the {width}x{height} image (byte {end} on): the header does not match the data",
                    bytes.len() - end
                )));
            }
            for r in 0..height {
                for c in 0..width {
                    let b = bytes[pos + r * row_bytes + c / 8];
                    if (b >> (7 - c % 8)) & 1 == 1 {
                        img.set(r, c, true);
                    }
                }
            }
        } else {
            let mut i = 0usize;
            while i < width * height {
                while pos < bytes.len() && (bytes[pos].is_ascii_whitespace() || bytes[pos] == b'#')
                {
                    if bytes[pos] == b'#' {
                        while pos < bytes.len() && bytes[pos] != b'\n' {
                            pos += 1;
                        }
                    } else {
                        pos += 1;
                    }
                }
                match bytes.get(pos) {
                    Some(b'0') => {}
                    Some(b'1') => img.set(i / width, i % width, true),
                    Some(&b) => {
                        return Err(bad(format!(
                            "unexpected byte {b:#04x} at byte {pos} (pixel {i})"
                        )))
                    }
                    None => {
                        return Err(bad(format!("truncated: {i} of {} pixels", width * height)))
                    }
                }
                pos += 1;
                i += 1;
            }
            // Only whitespace and comments may follow the pixels.
            while pos < bytes.len() {
                match bytes[pos] {
                    b'#' => {
                        while pos < bytes.len() && bytes[pos] != b'\n' {
                            pos += 1;
                        }
                    }
                    b if b.is_ascii_whitespace() => pos += 1,
                    _ => {
                        return Err(bad(format!(
                            "data after the {width}x{height} pixels at byte {pos}: the header does not match the data"
                        )))
                    }
                }
            }
        }
        Ok(img)
    }

    /// Read a PBM file.
    pub fn read_pbm(path: &std::path::Path) -> Result<Self> {
        // 2^28 pixels as plain PBM is at most 2^29 bytes plus comments.
        let bytes = outputs::read_regular(path, 1 << 30)?;
        Self::from_pbm(&bytes, &path.display().to_string())
    }

    /// Plain PBM (`P1`) text of the image.
    pub fn to_pbm(&self) -> String {
        let mut s = format!("P1\n{} {}\n", self.width, self.height);
        for r in 0..self.height {
            for c in 0..self.width {
                s.push(if self.get(r, c) { '1' } else { '0' });
                s.push(if c + 1 == self.width { '\n' } else { ' ' });
            }
        }
        s
    }

    /// Threshold a grey image: pixels `>= threshold` are foreground.
    pub fn from_gray(img: &image::GrayImage, threshold: u8) -> Self {
        let (w, h) = img.dimensions();
        let mut out = BitImage::new(w as usize, h as usize);
        for (x, y, p) in img.enumerate_pixels() {
            if p.0[0] >= threshold {
                out.set(y as usize, x as usize, true);
            }
        }
        out
    }

    /// Grey image: foreground 255, background 0.
    pub fn to_gray(&self) -> image::GrayImage {
        image::GrayImage::from_fn(self.width as u32, self.height as u32, |x, y| {
            image::Luma([if self.get(y as usize, x as usize) {
                255
            } else {
                0
            }])
        })
    }
}

/// A seeded pseudo-random image with about `density` % foreground (test helper).
#[cfg(test)]
pub(crate) fn pseudo_random(w: usize, h: usize, seed: u64, density: u64) -> BitImage {
    let mut s = seed;
    let mut img = BitImage::new(w, h);
    for r in 0..h {
        for c in 0..w {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            if (s >> 33) % 100 < density {
                img.set(r, c, true);
            }
        }
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 17: a PBM header of 10×10 with 400×400 data was accepted.
    #[test]
    fn pbm_header_smaller_than_the_data_is_an_error() {
        let big = BitImage::new(400, 400);
        let plain = big.to_pbm().replacen("400 400", "10 10", 1);
        let e = BitImage::from_pbm(plain.as_bytes(), "clean.pbm").unwrap_err();
        assert!(matches!(e, Error::Pbm { .. }), "{e}");
        let s = e.to_string();
        assert!(
            s.contains("clean.pbm") && s.contains("does not match"),
            "{s}"
        );
        let mut raw = b"P4\n10 10\n".to_vec();
        raw.extend(std::iter::repeat_n(0u8, 50 * 400));
        let s = BitImage::from_pbm(&raw, "raw.pbm").unwrap_err().to_string();
        assert!(
            s.contains("raw.pbm") && s.contains("bytes of data after"),
            "{s}"
        );
        // Trailing whitespace and comments after plain pixels are fine.
        let ok = format!("{}\n# end\n\n", BitImage::new(3, 2).to_pbm());
        assert_eq!(
            BitImage::from_pbm(ok.as_bytes(), "ok").unwrap(),
            BitImage::new(3, 2)
        );
    }

    #[cfg(unix)]
    #[test]
    fn a_device_is_not_read_as_pbm() {
        let e = BitImage::read_pbm(std::path::Path::new("/dev/zero")).unwrap_err();
        assert!(e.to_string().contains("character device"), "{e}");
    }

    #[test]
    fn pbm_roundtrip_plain_and_raw() {
        let mut img = BitImage::new(70, 3);
        img.set(0, 0, true);
        img.set(1, 64, true);
        img.set(2, 69, true);
        let txt = img.to_pbm();
        let back = BitImage::from_pbm(txt.as_bytes(), "t").unwrap();
        assert_eq!(back, img);
        // Raw P4 of a 10x2 image: rows padded to 2 bytes.
        let raw = [
            b"P4\n10 2\n".as_slice(),
            &[0b1000_0000, 0b0100_0000, 0, 0b1100_0000],
        ]
        .concat();
        let r = BitImage::from_pbm(&raw, "raw").unwrap();
        assert!(r.get(0, 0) && r.get(0, 9) && r.get(1, 8) && r.get(1, 9));
        assert_eq!(r.count_ones(), 4);
    }

    #[test]
    fn pbm_errors_name_the_source() {
        for bad in [
            &b""[..],
            b"P2\n1 1\n0",
            b"P1\n2 2\n1 0 1",
            b"P1\nx 2\n",
            b"P1\n1 1\n7",
        ] {
            let e = BitImage::from_pbm(bad, "bad.pbm").unwrap_err().to_string();
            assert!(e.starts_with("bad.pbm:"), "{e}");
        }
    }

    #[test]
    fn ones_and_counts() {
        let img = BitImage::from_bools(3, 2, &[true, false, true, false, true, false]).unwrap();
        assert_eq!(img.ones(), vec![(0, 0), (0, 2), (1, 1)]);
        assert_eq!(img.count_ones(), 3);
        assert!(BitImage::from_bools(3, 2, &[true]).is_err());
    }
}
