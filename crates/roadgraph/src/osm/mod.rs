//! OSM readers (XML and PBF) producing the ways kept by a profile and the coordinates of the
//! nodes they reference.
//!
//! Both readers make two passes so that memory grows with the roads kept, not with every
//! node in the file: pass 1 reads the ways, applies the profile and collects the ids of the
//! nodes the kept ways need; pass 2 reads only those nodes' coordinates. (The XML reader
//! decompresses `.gz`/`.bz2` twice; the PBF reader remembers which blobs hold nodes and
//! decodes only those in pass 2, in parallel.)

pub mod features;
pub mod pbf;
pub mod xml;

use crate::io::Format;
use crate::profile::Direction;
use crate::{ProfileRules, Result};
use std::collections::{HashMap, HashSet};
use std::path::Path;

/// A fast hasher for OSM ids (`i64` keys): one multiply and a fold. The std SipHash is
/// DoS-resistant but several times slower, and ids are not attacker-chosen bucket keys here.
#[derive(Default, Clone, Copy)]
pub struct IdHasher(u64);

impl std::hash::Hasher for IdHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(5) ^ u64::from(b)).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
        }
    }
    fn write_i64(&mut self, i: i64) {
        let x = (i as u64 ^ self.0).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = x ^ (x >> 29);
    }
    fn write_u32(&mut self, i: u32) {
        self.write_i64(i64::from(i));
    }
}

/// `BuildHasher` of [`IdHasher`].
pub type IdBuild = std::hash::BuildHasherDefault<IdHasher>;
/// Map keyed by OSM id.
pub type IdMap<V> = HashMap<i64, V, IdBuild>;
/// Set of OSM ids.
pub type IdSet = HashSet<i64, IdBuild>;

/// Way tags copied into [`crate::Edge::tags`] (besides `name`, `highway`, `oneway`).
pub const KEPT_TAGS: &[&str] = &[
    "oneway", "junction", "bridge", "tunnel", "layer", "area", "surface", "service", "access",
    "lanes", "maxspeed", "footway", "sidewalk", "lit", "width", "ref", "leisure", "foot",
];

/// Ways kept by a profile, with the coordinates of the nodes they reference.
#[derive(Debug, Default)]
pub struct RawOsm {
    /// Kept ways, sorted by way id (file order for equal ids).
    pub ways: Vec<RawWay>,
    /// Closed ways that mark hard-terrain areas (`leisure=park`, `place=square`,
    /// `highway=pedestrian` + `area=yes`): `(tag, node refs)`. Edges inside get the tag.
    pub areas: Vec<((String, String), Vec<i64>)>,
    /// `(lat, lon)` in degrees of the nodes the kept ways and areas reference and the file has.
    pub coords: IdMap<(f64, f64)>,
    /// Every way in the file.
    pub ways_seen: usize,
    /// Kept ways with references to nodes missing from the file.
    pub ways_with_missing_nodes: usize,
    /// Missing node references of kept ways.
    pub missing_node_refs: usize,
}

/// A kept way.
#[derive(Debug, Clone, PartialEq)]
pub struct RawWay {
    /// OSM way id.
    pub id: i64,
    /// Node references (consecutive duplicates removed, as OSMnx does).
    pub nodes: Vec<i64>,
    /// Direction of travel under the profile.
    pub dir: Direction,
    /// `highway` tag.
    pub highway: Option<String>,
    /// `name` tag.
    pub name: Option<String>,
    /// The [`KEPT_TAGS`] present on the way.
    pub tags: Vec<(String, String)>,
}

/// What pass 1 decides for one way, from its tags. Shared by both readers.
pub(crate) fn classify(
    rules: &ProfileRules,
    id: i64,
    refs: Vec<i64>,
    tags: &[(&str, &str)],
) -> Classified {
    let get = |k: &str| tags.iter().find(|(kk, _)| *kk == k).map(|(_, v)| *v);
    if rules.accepts(get) {
        let mut nodes = refs;
        nodes.dedup();
        return Classified::Road(RawWay {
            id,
            nodes,
            dir: rules.direction(get),
            highway: get("highway").map(String::from),
            name: get("name").map(String::from),
            tags: tags
                .iter()
                .filter(|(k, _)| KEPT_TAGS.contains(k))
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
        });
    }
    let closed = refs.len() >= 4 && refs.first() == refs.last();
    if closed {
        let tag = if get("leisure") == Some("park") {
            Some(("leisure", "park"))
        } else if get("place") == Some("square") {
            Some(("place", "square"))
        } else if get("highway") == Some("pedestrian") && get("area") == Some("yes") {
            Some(("highway", "pedestrian"))
        } else {
            None
        };
        if let Some((k, v)) = tag {
            return Classified::Area((k.to_string(), v.to_string()), refs);
        }
    }
    Classified::Skip
}

pub(crate) enum Classified {
    Road(RawWay),
    Area((String, String), Vec<i64>),
    Skip,
}

impl RawOsm {
    /// The node ids pass 2 must find.
    pub(crate) fn needed(&self) -> IdSet {
        let mut s = IdSet::default();
        for w in &self.ways {
            s.extend(w.nodes.iter().copied());
        }
        for (_, refs) in &self.areas {
            s.extend(refs.iter().copied());
        }
        s
    }

    pub(crate) fn finish(&mut self) {
        self.ways.sort_by_key(|w| w.id);
        let mut ways = 0;
        let mut refs = 0;
        for w in &self.ways {
            let m = w
                .nodes
                .iter()
                .filter(|n| !self.coords.contains_key(n))
                .count();
            if m > 0 {
                ways += 1;
                refs += m;
            }
        }
        self.ways_with_missing_nodes = ways;
        self.missing_node_refs = refs;
    }
}

/// Read an OSM file (XML, optionally compressed, or PBF) under a profile. A crop box is
/// applied later by the builder (nodes outside are cut like missing nodes).
pub fn read(path: &Path, format: Format, rules: &ProfileRules) -> Result<RawOsm> {
    let mut raw = match format {
        Format::OsmPbf => pbf::read(path, rules)?,
        _ => xml::read(path, rules)?,
    };
    raw.finish();
    Ok(raw)
}

/// [`read`] from bytes in memory; `name` names the source in errors.
pub fn read_bytes(
    bytes: &[u8],
    name: &Path,
    format: Format,
    rules: &ProfileRules,
) -> Result<RawOsm> {
    let mut raw = match format {
        Format::OsmPbf => pbf::read_bytes(bytes, name, rules)?,
        _ => xml::read_source(&xml::BytesSource(bytes, name), rules)?,
    };
    raw.finish();
    Ok(raw)
}
