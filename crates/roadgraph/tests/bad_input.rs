//! Bad input fails with a typed error naming the file and the position; good tiny fixtures
//! in every format load to the same graph.

use roadgraph::{load, BuildOptions, Error, Profile};
use std::path::PathBuf;

fn fx(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn err(name: &str) -> String {
    let e = load(fx(name), &BuildOptions::default()).expect_err(name);
    let s = e.to_string();
    assert!(s.contains(name), "message does not name the file: {s}");
    s
}

#[test]
fn tiny_grid_in_every_osm_format() {
    for f in ["tiny_grid.osm", "tiny_grid.osm.gz", "tiny_grid.osm.pbf"] {
        let g = load(fx(f), &BuildOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        // 3 x 3 grid: corners have degree 2 and are contracted: 5 nodes, 8 edges
        // (4 of them bend around a corner).
        assert_eq!((g.nodes.len(), g.edges.len()), (5, 8), "{f}");
        let total = g.total_length_m();
        assert!(
            (total - 6.0 * 100.1 - 6.0 * 96.9).abs() < 5.0,
            "{f}: {total}"
        );
    }
}

#[test]
fn broken_xml_names_line() {
    let s = err("broken.osm");
    assert!(s.contains("line 18"), "{s}");
}

#[test]
fn truncated_xml() {
    let s = err("truncated.osm");
    assert!(s.contains("truncated") && s.contains("line "), "{s}");
}

#[test]
fn empty_file() {
    let s = err("empty.osm");
    assert!(s.contains("empty file") && s.contains("line 1"), "{s}");
}

#[test]
fn no_roads_under_profile() {
    let e = load(fx("no_roads.osm"), &BuildOptions::default()).unwrap_err();
    assert!(matches!(e, Error::NoRoads { .. }), "{e}");
    assert!(e.to_string().contains("no_roads.osm"));
    assert!(load(
        fx("no_roads.osm"),
        &BuildOptions::with_profile(Profile::Walk)
    )
    .is_err());
}

#[test]
fn way_without_nodes() {
    let s = err("way_without_nodes.osm");
    assert!(s.contains("way 999") && s.contains("line "), "{s}");
}

#[test]
fn bad_number() {
    let s = err("bad_number.osm");
    assert!(s.contains("4x.137") && s.contains("line 3"), "{s}");
}

#[test]
fn missing_node_cuts_the_way() {
    let (g, r) =
        roadgraph::load_with_report(fx("missing_node.osm"), &BuildOptions::default()).unwrap();
    assert_eq!(r.ways_with_missing_nodes, 1);
    assert_eq!(r.missing_node_refs, 1);
    assert_eq!(
        g.edges.len(),
        8,
        "both segments touching node 777 are dropped"
    );
}

#[test]
fn truncated_pbf_names_byte_offset() {
    let s = err("truncated.osm.pbf");
    assert!(s.contains("truncated") && s.contains("byte offset"), "{s}");
    let s = err("garbage.osm.pbf");
    assert!(s.contains("byte offset 0"), "{s}");
}

#[test]
fn directory_and_unknown_extension() {
    let e = load(fx(""), &BuildOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("directory") && e.contains("fixtures"), "{e}");
    let e = load(fx("map.txt"), &BuildOptions::default()).unwrap_err();
    assert!(
        matches!(e, Error::UnknownFormat { .. }) && e.to_string().contains("map.txt"),
        "{e}"
    );
    let e = load(fx("does_not_exist.osm"), &BuildOptions::default()).unwrap_err();
    assert!(
        matches!(e, Error::File(outputs::Error::Io { .. }))
            && e.to_string().contains("does_not_exist.osm"),
        "{e}"
    );
}

#[test]
fn csv_and_geojson_errors() {
    let s = err("badlen_edges.csv");
    assert!(s.contains("line 3") && s.contains("length_m"), "{s}");
    let s = err("broken.geojson");
    assert!(s.contains("line 4"), "{s}");
    let g = load(fx("tiny_edges.csv"), &BuildOptions::default()).unwrap();
    assert_eq!((g.nodes.len(), g.edges.len()), (4, 3));
    assert!((g.total_length_m() - 294.0).abs() < 1e-9);
}

#[test]
fn round_trip_through_every_export() {
    let g = load(fx("tiny_grid.osm"), &BuildOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for name in ["g.geojson", "g.nav2.geojson", "g_edges.csv"] {
        let p = dir.path().join(name);
        roadgraph::io::write(&g, &p).unwrap();
        let h = load(&p, &BuildOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(h.nodes.len(), g.nodes.len(), "{name}");
        assert_eq!(h.edges.len(), g.edges.len(), "{name}");
        assert!(
            (h.total_length_m() - g.total_length_m()).abs() < 1e-3 * g.edges.len() as f64,
            "{name}"
        );
        let mut a: Vec<i64> = g.nodes.iter().map(|n| n.osm_id).collect();
        let mut b: Vec<i64> = h.nodes.iter().map(|n| n.osm_id).collect();
        a.sort();
        b.sort();
        assert_eq!(a, b, "{name}");
        if name != "g_edges.csv" {
            // Geometry survives (to the projection's round-trip precision).
            for (e, f) in g.edges.iter().zip(&h.edges) {
                assert_eq!(e.geometry.len(), f.geometry.len(), "{name}");
            }
        }
    }
}

#[test]
fn nodes_after_ways_still_load() {
    // Non-standard order: the ways first, the nodes at the end (the reader must not stop
    // pass 2 at the first <way> then).
    let text = std::fs::read_to_string(fx("tiny_grid.osm")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let (head, body): (Vec<&str>, Vec<&str>) =
        (lines[..2].to_vec(), lines[2..lines.len() - 1].to_vec());
    let (nodes, ways): (Vec<&str>, Vec<&str>) =
        body.into_iter().partition(|l| l.starts_with(" <node"));
    let mut out = head.join("\n") + "\n";
    out += &(ways.join("\n") + "\n" + &nodes.join("\n") + "\n</osm>\n");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("unsorted.osm");
    std::fs::write(&p, out).unwrap();
    let g = load(&p, &BuildOptions::default()).unwrap();
    assert_eq!((g.nodes.len(), g.edges.len()), (5, 8));
}

/// Issue 17: `/dev/zero` given as `.osm`, `.osm.gz`, `.osm.pbf`, `.geojson` or a CSV edge
/// list grew without bound; every reader now refuses a non-regular file before reading.
#[cfg(unix)]
#[test]
fn a_device_is_refused_by_every_reader() {
    let d = tempfile::tempdir().unwrap();
    for name in [
        "zero.osm",
        "zero.osm.gz",
        "zero.osm.pbf",
        "zero.geojson",
        "zero_edges.csv",
    ] {
        let link = d.path().join(name);
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let e = load(&link, &BuildOptions::default()).unwrap_err();
        assert!(
            matches!(e, Error::File(outputs::Error::NotRegular { .. })),
            "{name}: {e}"
        );
        let s = e.to_string();
        assert!(s.contains(name) && s.contains("character device"), "{s}");
    }
    // The format readers called directly refuse it too.
    let link = d.path().join("zero.geojson");
    assert!(roadgraph::io::geojson::read(&link).is_err());
    let rules = Profile::Drive.rules();
    let osm = d.path().join("zero.osm");
    let e = roadgraph::osm::read(&osm, roadgraph::io::Format::OsmXml, &rules).unwrap_err();
    assert!(e.to_string().contains("character device"), "{e}");
}

/// Issue 17: 2 MB of gzip (2 GiB of spaces) peaked at 2.1 GB: the XML parser buffers a
/// whole text run. A run of more than 16 MiB without markup is now an error, long before
/// the stream ends (here 64 MiB of spaces in 64 KiB of gzip).
#[test]
fn a_gzip_bomb_of_spaces_is_refused_early() {
    use std::io::Write;
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("bomb.osm.gz");
    let mut gz = flate2::write::GzEncoder::new(
        std::fs::File::create(&p).unwrap(),
        flate2::Compression::fast(),
    );
    gz.write_all(b"<?xml version=\"1.0\"?>\n<osm version=\"0.6\">")
        .unwrap();
    let spaces = vec![b' '; 1 << 20];
    for _ in 0..64 {
        gz.write_all(&spaces).unwrap();
    }
    gz.write_all(b"</osm>\n").unwrap();
    gz.finish().unwrap();
    assert!(std::fs::metadata(&p).unwrap().len() < 1 << 20);
    let e = load(&p, &BuildOptions::default()).unwrap_err().to_string();
    assert!(
        e.contains("bomb.osm.gz") && e.contains("no XML markup"),
        "{e}"
    );
    // The place named is where the guard fired (past the 16 MiB of spaces), not the XML
    // reader's position before the text it was buffering ("line 1, column 1").
    assert!(!e.contains("line 1, column 1"), "{e}");
    let at: u64 = e
        .split("byte offset ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no byte offset in {e}"));
    assert!(at > roadgraph::osm::xml::MAX_MARKUP_GAP, "{e}");
}

fn write(dir: &std::path::Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Issue 17: a node id defined twice kept the last definition silently (a 266.9 km edge
/// appeared). Now an error naming the node and its position.
#[test]
fn a_duplicate_node_id_is_an_error() {
    let e = load(fx("duplicate_node.osm"), &BuildOptions::default()).unwrap_err();
    assert!(matches!(e, Error::Parse { .. }), "{e}");
    let s = e.to_string();
    assert!(
        s.contains("duplicate_node.osm")
            && s.contains("line 5")
            && s.contains("node 2 is defined a second time"),
        "{s}"
    );
}

/// The same for PBF: the node blob of `tiny_grid.osm.pbf` appended a second time.
#[test]
fn a_duplicate_node_id_in_pbf_is_an_error() {
    let bytes = std::fs::read(fx("tiny_grid.osm.pbf")).unwrap();
    // Skip the OSMHeader blob: 4-byte length, BlobHeader, then `datasize` bytes.
    let hlen = u32::from_be_bytes(bytes[..4].try_into().unwrap()) as usize;
    let header = &bytes[4..4 + hlen];
    let datasize = blob_datasize(header);
    let first_end = 4 + hlen + datasize;
    let mut dup = bytes.clone();
    dup.extend_from_slice(&bytes[first_end..]);
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("dup.osm.pbf");
    std::fs::write(&p, &dup).unwrap();
    let s = load(&p, &BuildOptions::default()).unwrap_err().to_string();
    assert!(
        s.contains("dup.osm.pbf")
            && s.contains("byte offset")
            && s.contains("defined a second time"),
        "{s}"
    );
}

/// `datasize` (field 3) of a serialized `BlobHeader`.
fn blob_datasize(h: &[u8]) -> usize {
    fn varint(h: &[u8], i: &mut usize) -> u64 {
        let mut v = 0;
        for shift in (0..64).step_by(7) {
            let b = h[*i];
            *i += 1;
            v |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                break;
            }
        }
        v
    }
    let mut i = 0;
    while i < h.len() {
        let key = varint(h, &mut i);
        match (key >> 3, key & 7) {
            (3, 0) => return varint(h, &mut i) as usize,
            (_, 0) => {
                varint(h, &mut i);
            }
            (_, 2) => {
                let l = varint(h, &mut i) as usize;
                i += l;
            }
            _ => panic!("unexpected wire type"),
        }
    }
    panic!("no datasize")
}

/// Issue 17: a way crossing the antimeridian (lon 179.9995 → −179.9995) was projected to
/// the other side of the globe. The frame is now centred on the shortest arc of longitudes.
#[test]
fn a_way_across_the_antimeridian_keeps_its_length_and_side() {
    let p = fx("antimeridian.osm");
    let mut opts = BuildOptions::default();
    opts.simplify = false;
    let g = load(&p, &opts).unwrap();
    // 0.001° of longitude at 16.8° S is 106.6 m; 0.001° of latitude 110.6 m.
    let total = g.total_length_m();
    assert!((total - 217.2).abs() < 1.0, "{total}");
    assert!(g.projection.origin_lon.abs() > 179.99, "{:?}", g.projection);
    // Exported coordinates stay beside the antimeridian, in range.
    let v = roadgraph::io::geojson::to_value(&g);
    let text = v.to_string();
    let back =
        roadgraph::io::geojson::from_slice(&p.with_extension("geojson"), text.as_bytes()).unwrap();
    assert!((back.total_length_m() - total).abs() < 1e-6);
    for f in v["features"].as_array().unwrap() {
        let c = &f["geometry"]["coordinates"];
        let pts: Vec<&serde_json::Value> = match c[0].as_array() {
            Some(_) if c[0][0].is_array() => c.as_array().unwrap().iter().collect(),
            Some(_) => c.as_array().unwrap().iter().collect(),
            None => vec![c],
        };
        for q in pts {
            let lon = q[0].as_f64().unwrap();
            assert!(lon.abs() > 179.99 && lon.abs() <= 180.0, "{lon} in {text}");
        }
    }
}

/// Data reaching farther than 1000 km from its centre cannot share one tangent plane.
#[test]
fn a_map_too_large_for_one_frame_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "wide.osm",
        r#"<?xml version="1.0"?>
<osm version="0.6">
 <node id="1" lat="0.0" lon="0.0"/>
 <node id="2" lat="0.0" lon="30.0"/>
 <way id="10"><nd ref="1"/><nd ref="2"/><tag k="highway" v="residential"/></way>
</osm>
"#,
    );
    let s = load(&p, &BuildOptions::default()).unwrap_err().to_string();
    assert!(
        s.contains("wide.osm") && s.contains("one local metric frame"),
        "{s}"
    );
}
