//! LAS header checks that run before the `las` crate: counts that overflow or exceed the file.

use std::path::Path;
use terrain::cloud::{parse, Format};

/// A header whose point count × record length overflows (found by `cargo fuzz run las`; it
/// made `las` 0.9 panic with overflow checks on).
#[test]
fn overflowing_point_count_is_an_error_naming_the_file() {
    let bytes = include_bytes!("fixtures/fuzz_las_count_overflow.las");
    let err = parse(bytes, Format::Las, Path::new("count.las"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("count.las"), "{err}");
}

/// A valid LAS file cut short: the header's points do not fit, and the message says so.
#[test]
fn truncated_las_says_truncated() {
    let mut h = vec![0u8; 227];
    h[..4].copy_from_slice(b"LASF");
    h[24] = 1;
    h[25] = 2;
    h[94..96].copy_from_slice(&227u16.to_le_bytes());
    h[96..100].copy_from_slice(&227u32.to_le_bytes());
    h[104] = 0;
    h[105..107].copy_from_slice(&20u16.to_le_bytes());
    h[107..111].copy_from_slice(&1000u32.to_le_bytes());
    h.extend_from_slice(&[0u8; 40]); // two points of 20 bytes instead of 1000
    let err = parse(&h, Format::Las, Path::new("cut.las"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("cut.las") && err.contains("truncated"),
        "{err}"
    );
}

/// A LAS 1.4 extended VLR claiming petabytes (found by `cargo fuzz run las`: `las` 0.9 tried to
/// allocate it).
#[test]
fn huge_extended_vlr_is_an_error_not_an_allocation() {
    let bytes = include_bytes!("fixtures/fuzz_las_huge_evlr.las");
    let err = parse(bytes, Format::Las, Path::new("evlr.las"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("evlr.las"), "{err}");
}
