//! Map features besides roads, for building a 3-D world: building footprints (closed
//! `building=*` ways and `type=multipolygon` relations) with their `height` /
//! `building:levels`, single trees (`natural=tree`) and tree rows, vegetation and water areas
//! (`landuse`, `leisure`, `natural`), and linear barriers (`barrier=wall|fence|hedge|…`).
//!
//! One pass over the file with the same XML and PBF readers as the road graph (so errors name
//! the file and the line/column or byte offset). Unlike the road readers, this pass keeps the
//! coordinates of every node: feature extraction runs on the small extracts a mission uses,
//! and multipolygon members (often untagged ways) are only known once the relations, stored
//! last, have been read. Geometry is returned in the local metric frame of a
//! [`LocalProjection`] (normally the road graph's, so features and roads line up).

use super::pbf::{check_framing, par_blobs};
use super::xml::{attr, num, FileSource, Pass, Source};
use super::IdMap;
use crate::io::Format;
use crate::{LocalProjection, Result};
use std::io::{Read, Seek};
use std::path::Path;

/// A building footprint.
#[derive(Debug, Clone, PartialEq)]
pub struct Building {
    /// OSM id of the way or relation (relations negated, so ids stay distinct).
    pub osm_id: i64,
    /// Outer ring, local metres, closed (first point repeated last).
    pub outer: Vec<[f64; 2]>,
    /// Inner rings (courtyards), local metres, closed.
    pub holes: Vec<Vec<[f64; 2]>>,
    /// `height` tag, metres (units `m` and `ft` understood).
    pub height_m: Option<f64>,
    /// `building:levels` tag.
    pub levels: Option<f64>,
    /// `building` tag value (`yes`, `house`, `garage`, …).
    pub kind: String,
}

/// Kind of a surface area.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AreaKind {
    /// Low vegetation: `landuse=grass|meadow|village_green|recreation_ground`,
    /// `natural=grassland|heath`, `leisure=pitch|playground`.
    Grass,
    /// `leisure=park|garden`: lawn with scattered trees.
    Park,
    /// `landuse=forest`, `natural=wood`: dense trees.
    Wood,
    /// `natural=scrub`: bushes.
    Scrub,
    /// `natural=water`, `landuse=reservoir|basin`.
    Water,
}

/// A surface area (closed way or multipolygon).
#[derive(Debug, Clone, PartialEq)]
pub struct Area {
    /// What covers it.
    pub kind: AreaKind,
    /// Outer ring, local metres, closed.
    pub outer: Vec<[f64; 2]>,
}

/// Kind of a linear barrier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BarrierKind {
    /// `barrier=wall|city_wall|retaining_wall`.
    Wall,
    /// `barrier=fence|guard_rail`.
    Fence,
    /// `barrier=hedge`.
    Hedge,
}

/// A linear barrier (wall, fence, hedge) along a polyline.
#[derive(Debug, Clone, PartialEq)]
pub struct Barrier {
    /// What it is.
    pub kind: BarrierKind,
    /// Polyline, local metres.
    pub line: Vec<[f64; 2]>,
    /// `height` tag, metres.
    pub height_m: Option<f64>,
}

/// The non-road features of an OSM file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OsmFeatures {
    /// Building footprints.
    pub buildings: Vec<Building>,
    /// Single trees (`natural=tree` nodes) and the points of tree rows (`natural=tree_row`
    /// ways, one tree per node), local metres.
    pub trees: Vec<[f64; 2]>,
    /// Vegetation and water areas.
    pub areas: Vec<Area>,
    /// Walls, fences and hedges.
    pub barriers: Vec<Barrier>,
    /// Features dropped because a node they reference is missing from the file or a
    /// multipolygon's member ways do not join into closed rings.
    pub dropped: usize,
}

/// A length tag (`12`, `12.5 m`, `40 ft`, `12;15` takes the first) in metres.
pub fn parse_length_m(v: &str) -> Option<f64> {
    let first = v.split(';').next()?.trim();
    let (num, factor) = if let Some(n) = first.strip_suffix("ft") {
        (n.trim(), 0.3048)
    } else if let Some(n) = first.strip_suffix('m') {
        (n.trim(), 1.0)
    } else {
        (first, 1.0)
    };
    let x: f64 = num.replace(',', ".").parse().ok()?;
    (x.is_finite() && x > 0.0).then_some(x * factor)
}

/// What a tagged way or relation is.
#[derive(Debug, Clone, PartialEq)]
enum Kind {
    Building {
        height_m: Option<f64>,
        levels: Option<f64>,
        kind: String,
    },
    Area(AreaKind),
    Barrier(BarrierKind, Option<f64>),
    TreeRow,
}

fn classify(tags: &[(String, String)]) -> Option<Kind> {
    let get = |k: &str| tags.iter().find(|(kk, _)| kk == k).map(|(_, v)| v.as_str());
    if let Some(b) = get("building").filter(|v| *v != "no") {
        return Some(Kind::Building {
            height_m: get("height").and_then(parse_length_m),
            levels: get("building:levels")
                .and_then(|v| v.trim().parse::<f64>().ok())
                .filter(|l| l.is_finite() && *l > 0.0),
            kind: b.to_string(),
        });
    }
    if let Some(b) = get("barrier") {
        let kind = match b {
            "wall" | "city_wall" | "retaining_wall" => Some(BarrierKind::Wall),
            "fence" | "guard_rail" => Some(BarrierKind::Fence),
            "hedge" => Some(BarrierKind::Hedge),
            _ => None,
        };
        if let Some(k) = kind {
            return Some(Kind::Barrier(k, get("height").and_then(parse_length_m)));
        }
    }
    if get("natural") == Some("tree_row") {
        return Some(Kind::TreeRow);
    }
    let area = match (get("landuse"), get("leisure"), get("natural")) {
        (Some("forest"), _, _) | (_, _, Some("wood")) => Some(AreaKind::Wood),
        (_, Some("park" | "garden"), _) => Some(AreaKind::Park),
        (_, _, Some("scrub")) => Some(AreaKind::Scrub),
        (_, _, Some("water")) | (Some("reservoir" | "basin"), _, _) => Some(AreaKind::Water),
        (Some("grass" | "meadow" | "village_green" | "recreation_ground"), _, _)
        | (_, _, Some("grassland" | "heath"))
        | (_, Some("pitch" | "playground"), _) => Some(AreaKind::Grass),
        _ => None,
    };
    area.map(Kind::Area)
}

/// Elements of one pass, before geometry is resolved.
#[derive(Default)]
struct Collected {
    coords: IdMap<(f64, f64)>,
    tree_nodes: Vec<i64>,
    /// Tagged feature ways.
    ways: Vec<(i64, Kind, Vec<i64>)>,
    /// Refs of every other non-road way (possible multipolygon members).
    member_ways: IdMap<Vec<i64>>,
    /// Multipolygon relations: id, kind, (outer way ids, inner way ids).
    relations: Vec<(i64, Kind, Vec<i64>, Vec<i64>)>,
}

impl Collected {
    fn way(&mut self, id: i64, refs: Vec<i64>, tags: &[(String, String)]) {
        match classify(tags) {
            Some(k) => {
                // A tagged closed way can still be a multipolygon member (e.g. an outer ring).
                self.member_ways.insert(id, refs.clone());
                self.ways.push((id, k, refs));
            }
            None => {
                if !tags.iter().any(|(k, _)| k == "highway") {
                    self.member_ways.insert(id, refs);
                }
            }
        }
    }

    fn relation(&mut self, id: i64, members: Vec<(i64, String)>, tags: &[(String, String)]) {
        let is_mp = tags
            .iter()
            .any(|(k, v)| k == "type" && (v == "multipolygon" || v == "building"));
        if !is_mp {
            return;
        }
        let Some(kind) = classify(tags) else { return };
        if matches!(kind, Kind::Barrier(..) | Kind::TreeRow) {
            return;
        }
        let (mut outer, mut inner) = (Vec::new(), Vec::new());
        for (r, role) in members {
            if role == "inner" {
                inner.push(r);
            } else {
                outer.push(r);
            }
        }
        self.relations.push((id, kind, outer, inner));
    }

    fn merge(&mut self, o: Collected) {
        self.coords.extend(o.coords);
        self.tree_nodes.extend(o.tree_nodes);
        self.ways.extend(o.ways);
        self.member_ways.extend(o.member_ways);
        self.relations.extend(o.relations);
    }

    fn resolve(self, proj: &LocalProjection) -> OsmFeatures {
        let mut out = OsmFeatures::default();
        let pt = |id: &i64| {
            self.coords
                .get(id)
                .map(|&(lat, lon)| proj.forward(lat, lon))
        };
        let line = |refs: &[i64]| -> Option<Vec<[f64; 2]>> { refs.iter().map(pt).collect() };
        for id in &self.tree_nodes {
            if let Some(p) = pt(id) {
                out.trees.push(p);
            }
        }
        let closed = |r: &[i64]| r.len() >= 4 && r.first() == r.last();
        for (id, kind, refs) in &self.ways {
            let geom = line(refs);
            let Some(g) = geom else {
                out.dropped += 1;
                continue;
            };
            match kind {
                Kind::TreeRow => out.trees.extend(g),
                Kind::Barrier(k, h) if g.len() >= 2 => out.barriers.push(Barrier {
                    kind: *k,
                    line: g,
                    height_m: *h,
                }),
                Kind::Building { .. } | Kind::Area(_) if closed(refs) => {
                    push_polygon(&mut out, *id, kind, g, Vec::new());
                }
                _ => {}
            }
        }
        for (id, kind, outer, inner) in &self.relations {
            let rings = |ids: &[i64]| -> Option<Vec<Vec<[f64; 2]>>> {
                let parts: Option<Vec<&Vec<i64>>> =
                    ids.iter().map(|w| self.member_ways.get(w)).collect();
                let joined = join_rings(&parts?)?;
                joined.iter().map(|r| line(r)).collect()
            };
            match (rings(outer), rings(inner)) {
                (Some(outers), Some(holes)) if !outers.is_empty() => {
                    for o in outers {
                        push_polygon(&mut out, -id, kind, o, holes.clone());
                    }
                }
                _ => out.dropped += 1,
            }
        }
        out
    }
}

fn push_polygon(
    out: &mut OsmFeatures,
    osm_id: i64,
    kind: &Kind,
    outer: Vec<[f64; 2]>,
    holes: Vec<Vec<[f64; 2]>>,
) {
    match kind {
        Kind::Building {
            height_m,
            levels,
            kind,
        } => out.buildings.push(Building {
            osm_id,
            outer,
            holes,
            height_m: *height_m,
            levels: *levels,
            kind: kind.clone(),
        }),
        Kind::Area(k) => out.areas.push(Area { kind: *k, outer }),
        Kind::Barrier(..) | Kind::TreeRow => {}
    }
}

/// Joins way node lists end to end into closed rings (ways may be reversed). `None` when a
/// chain cannot be closed.
fn join_rings(parts: &[&Vec<i64>]) -> Option<Vec<Vec<i64>>> {
    let mut left: Vec<Vec<i64>> = parts
        .iter()
        .filter(|p| p.len() >= 2)
        .map(|p| p.to_vec())
        .collect();
    let mut rings = Vec::new();
    while let Some(mut ring) = left.pop() {
        while ring.first() != ring.last() {
            let end = *ring.last()?;
            let pos = left
                .iter()
                .position(|p| p.first() == Some(&end) || p.last() == Some(&end))?;
            let mut next = left.swap_remove(pos);
            if next.first() != Some(&end) {
                next.reverse();
            }
            ring.extend_from_slice(&next[1..]);
        }
        if ring.len() < 4 {
            return None;
        }
        rings.push(ring);
    }
    Some(rings)
}

/// Reads the features of an OSM XML (plain, `.gz`, `.bz2`) or PBF file into the local frame
/// of `proj`.
pub fn read(path: &Path, format: Format, proj: &LocalProjection) -> Result<OsmFeatures> {
    let c = match format {
        Format::OsmPbf => {
            let open = || {
                std::fs::File::open(path)
                    .map(|f| std::io::BufReader::with_capacity(1 << 16, f))
                    .map_err(|e| crate::Error::io(path, e))
            };
            read_pbf(path, open)?
        }
        _ => read_xml(&FileSource(path))?,
    };
    Ok(c.resolve(proj))
}

/// [`read`] from bytes in memory (`name` names them in errors).
pub fn read_bytes(
    bytes: &[u8],
    name: &Path,
    format: Format,
    proj: &LocalProjection,
) -> Result<OsmFeatures> {
    let c = match format {
        Format::OsmPbf => read_pbf(name, || Ok(std::io::Cursor::new(bytes)))?,
        _ => read_xml(&super::xml::BytesSource(bytes, name))?,
    };
    Ok(c.resolve(proj))
}

/// The element being read: its children (`nd`, `tag`, `member`) follow its start tag.
enum Open {
    None,
    Node(i64),
    Way(i64, Vec<i64>, Vec<(String, String)>),
    Relation(i64, Vec<(i64, String)>, Vec<(String, String)>),
}

fn close(c: &mut Collected, open: &mut Open) {
    match std::mem::replace(open, Open::None) {
        Open::Way(id, refs, tags) => c.way(id, refs, &tags),
        Open::Relation(id, members, tags) => c.relation(id, members, &tags),
        Open::Node(_) | Open::None => {}
    }
}

fn read_xml(src: &dyn Source) -> Result<Collected> {
    let mut c = Collected::default();
    let mut open = Open::None;
    let mut p = Pass::new(src)?;
    p.run(|p, kind, e, at| {
        let name = e.name();
        match (kind, name.as_ref()) {
            (0 | 1, "node") => {
                close(&mut c, &mut open);
                let id: i64 = num(p, e, "id", at)?;
                let lat: f64 = num(p, e, "lat", at)?;
                let lon: f64 = num(p, e, "lon", at)?;
                if !(lat.is_finite() && lon.is_finite() && lat.abs() <= 90.0 && lon.abs() <= 180.0)
                {
                    return Err(p.err(
                        at,
                        format!("node {id} has lat/lon {lat},{lon} out of range"),
                    ));
                }
                c.coords.insert(id, (lat, lon));
                if kind == 0 {
                    open = Open::Node(id);
                }
            }
            (0 | 1, "way") => {
                close(&mut c, &mut open);
                open = Open::Way(num(p, e, "id", at)?, Vec::new(), Vec::new());
                if kind == 1 {
                    close(&mut c, &mut open);
                }
            }
            (0 | 1, "relation") => {
                close(&mut c, &mut open);
                open = Open::Relation(num(p, e, "id", at)?, Vec::new(), Vec::new());
            }
            (0 | 1, "nd") => {
                if let Open::Way(_, refs, _) = &mut open {
                    refs.push(num(p, e, "ref", at)?);
                }
            }
            (0 | 1, "member") => {
                if let Open::Relation(_, members, _) = &mut open {
                    let is_way = attr(p, e, "type", at)?.is_some_and(|t| t == "way");
                    if is_way {
                        let r: i64 = num(p, e, "ref", at)?;
                        let role = attr(p, e, "role", at)?
                            .map(|r| r.into_owned())
                            .unwrap_or_default();
                        members.push((r, role));
                    }
                }
            }
            (0 | 1, "tag") => {
                let k = attr(p, e, "k", at)?.ok_or_else(|| p.err(at, "<tag> without `k`"))?;
                let v = attr(p, e, "v", at)?.ok_or_else(|| p.err(at, "<tag> without `v`"))?;
                match &mut open {
                    Open::Node(id) => {
                        if k == "natural" && v == "tree" {
                            c.tree_nodes.push(*id);
                        }
                    }
                    Open::Way(_, _, tags) | Open::Relation(_, _, tags) => {
                        tags.push((k.into_owned(), v.into_owned()))
                    }
                    Open::None => {}
                }
            }
            (2, "way") => close(&mut c, &mut open),
            _ => {}
        }
        Ok(false)
    })?;
    close(&mut c, &mut open);
    Ok(c)
}

fn read_pbf<R: Read + Seek + Send>(path: &Path, open: impl Fn() -> Result<R>) -> Result<Collected> {
    let offsets = check_framing(path, open()?)?;
    let parts = par_blobs(path, open()?, &offsets, |off, block| {
        let mut c = Collected::default();
        let mut push = |id: i64, lat: f64, lon: f64, tree: bool| -> Result<()> {
            if !(lat.is_finite() && lon.is_finite() && lat.abs() <= 90.0 && lon.abs() <= 180.0) {
                return Err(crate::Error::parse(
                    path,
                    format!("byte offset {off} (node {id})"),
                    format!("lat/lon {lat},{lon} out of range"),
                ));
            }
            c.coords.insert(id, (lat, lon));
            if tree {
                c.tree_nodes.push(id);
            }
            Ok(())
        };
        for g in block.groups() {
            for n in g.dense_nodes() {
                let tree = n.tags().any(|(k, v)| k == "natural" && v == "tree");
                push(n.id(), n.lat(), n.lon(), tree)?;
            }
            for n in g.nodes() {
                let tree = n.tags().any(|(k, v)| k == "natural" && v == "tree");
                push(n.id(), n.lat(), n.lon(), tree)?;
            }
        }
        for g in block.groups() {
            for w in g.ways() {
                let tags: Vec<(String, String)> = w
                    .tags()
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .collect();
                c.way(w.id(), w.refs().collect(), &tags);
            }
            for r in g.relations() {
                let tags: Vec<(String, String)> = r
                    .tags()
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .collect();
                let members = r
                    .members()
                    .filter(|m| m.member_type == osmpbf::RelMemberType::Way)
                    .map(|m| (m.member_id, m.role().unwrap_or("").to_string()))
                    .collect();
                c.relation(r.id(), members, &tags);
            }
        }
        Ok(c)
    })?;
    let mut all = Collected::default();
    for (_, c) in parts {
        all.merge(c);
    }
    Ok(all)
}

#[cfg(test)]
mod tests {
    use super::*;

    const XML: &str = r#"<?xml version="1.0"?>
<osm version="0.6">
  <node id="1" lat="48.0000" lon="11.0000"/>
  <node id="2" lat="48.0000" lon="11.0002"/>
  <node id="3" lat="48.0002" lon="11.0002"/>
  <node id="4" lat="48.0002" lon="11.0000"/>
  <node id="5" lat="48.0001" lon="11.0001"><tag k="natural" v="tree"/></node>
  <node id="6" lat="48.0010" lon="11.0000"/>
  <node id="7" lat="48.0010" lon="11.0005"/>
  <node id="8" lat="48.0015" lon="11.0005"/>
  <node id="9" lat="48.0015" lon="11.0000"/>
  <way id="10"><nd ref="1"/><nd ref="2"/><nd ref="3"/><nd ref="4"/><nd ref="1"/>
    <tag k="building" v="yes"/><tag k="height" v="12.5 m"/></way>
  <way id="11"><nd ref="6"/><nd ref="7"/><nd ref="8"/></way>
  <way id="12"><nd ref="6"/><nd ref="9"/><nd ref="8"/></way>
  <way id="13"><nd ref="1"/><nd ref="6"/><tag k="barrier" v="fence"/></way>
  <way id="14"><nd ref="2"/><nd ref="7"/><tag k="highway" v="residential"/></way>
  <relation id="20"><member type="way" ref="11" role="outer"/>
    <member type="way" ref="12" role="outer"/>
    <tag k="type" v="multipolygon"/><tag k="building" v="apartments"/>
    <tag k="building:levels" v="5"/></relation>
  <relation id="21"><member type="way" ref="99" role="outer"/>
    <tag k="type" v="multipolygon"/><tag k="leisure" v="park"/></relation>
</osm>"#;

    fn proj() -> LocalProjection {
        LocalProjection::new(48.0, 11.0)
    }

    #[test]
    fn reads_buildings_trees_barriers_and_multipolygons() {
        let f = read_bytes(XML.as_bytes(), Path::new("t.osm"), Format::OsmXml, &proj()).unwrap();
        assert_eq!(f.buildings.len(), 2, "{f:?}");
        let b = f.buildings.iter().find(|b| b.osm_id == 10).unwrap();
        assert_eq!(b.height_m, Some(12.5));
        assert_eq!(b.outer.len(), 5);
        // 0.0002° of longitude at 48° N is about 14.9 m.
        assert!((b.outer[1][0] - 14.9).abs() < 0.2, "{:?}", b.outer);
        let mp = f.buildings.iter().find(|b| b.osm_id == -20).unwrap();
        assert_eq!(mp.levels, Some(5.0));
        assert_eq!(mp.kind, "apartments");
        assert_eq!(mp.outer.first(), mp.outer.last());
        assert_eq!(mp.outer.len(), 5);
        assert_eq!(f.trees.len(), 1);
        assert_eq!(f.barriers.len(), 1);
        assert_eq!(f.barriers[0].kind, BarrierKind::Fence);
        // The park relation references a way that is not in the file.
        assert_eq!(f.dropped, 1);
        assert!(f.areas.is_empty());
    }

    #[test]
    fn lengths_parse_with_units() {
        assert_eq!(parse_length_m("12"), Some(12.0));
        assert_eq!(parse_length_m("7,5 m"), Some(7.5));
        assert!((parse_length_m("10ft").unwrap() - 3.048).abs() < 1e-9);
        assert_eq!(parse_length_m("12;15"), Some(12.0));
        assert_eq!(parse_length_m("tall"), None);
        assert_eq!(parse_length_m("-3"), None);
    }

    #[test]
    fn rings_join_reversed_parts_and_reject_open_chains() {
        let a = vec![1, 2, 3];
        let b = vec![1, 4, 3];
        let r = join_rings(&[&a, &b]).unwrap();
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].first(), r[0].last());
        let c = vec![5, 6];
        assert!(join_rings(&[&a, &c]).is_none());
    }

    #[test]
    fn truncated_xml_is_an_error_with_a_position() {
        let cut = &XML[..XML.len() / 2];
        let e = read_bytes(
            cut.as_bytes(),
            Path::new("cut.osm"),
            Format::OsmXml,
            &proj(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("cut.osm") && e.contains("line"), "{e}");
    }
}
