//! Building a road graph and describing it (`osm-alc graph`), with its export.

use crate::error::{Error, Result};
use crate::input::MapInput;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The figures of a built road graph.
#[derive(Debug, Serialize)]
pub struct GraphFigures {
    /// The input file.
    pub file: String,
    /// The road profile.
    pub profile: String,
    /// Nodes.
    pub nodes: usize,
    /// Edges.
    pub edges: usize,
    /// Total road length, metres.
    pub total_length_m: f64,
    /// Nodes of odd degree.
    pub odd_nodes: usize,
    /// Nodes of degree ≥ 3.
    pub intersections: usize,
    /// Nodes of degree 1.
    pub dead_ends: usize,
    /// Connected components before keeping the largest.
    pub components_before: usize,
    /// Self-loops.
    pub self_loops: usize,
    /// Parallel edges beyond the first.
    pub parallel_extra_edges: usize,
    /// `[west_lon, min_lat, east_lon, max_lat]`, degrees (west > east across the antimeridian).
    pub bbox: [f64; 4],
    /// OSM nodes dropped with the smaller components.
    pub dropped_nodes: usize,
    /// Segments dropped with them.
    pub dropped_edges: usize,
    /// Road length dropped with them, metres.
    pub dropped_length_m: f64,
    /// Ways kept.
    pub ways_kept: usize,
    /// Ways cut at missing node references.
    pub ways_with_missing_nodes: usize,
    /// Missing node references.
    pub missing_node_refs: usize,
    /// Nodes merged by consolidation.
    pub consolidated_nodes: usize,
    /// What dead-end pruning removed.
    pub pruned: roadgraph::ops::PruneReport,
    /// Origin of the local frame `[lat, lon]`.
    pub projection_origin: [f64; 2],
    /// Files written.
    pub written: Vec<String>,
    /// Build time, seconds.
    pub elapsed_s: f64,
}

impl GraphFigures {
    /// The human summary.
    pub fn human(&self) -> String {
        let f = self;
        let mut h = format!(
            "{} ({} profile)\n  nodes {}  edges {}  total length {:.3} km\n  intersections (deg>=3) {}  dead ends {}  odd nodes {}  self-loops {}  parallel extra {}\n  components before {}; dropped {} OSM nodes / {} segments / {:.1} m with the smaller ones\n  bbox [{:.6}, {:.6}, {:.6}, {:.6}]  local ENU origin {:.6}, {:.6}",
            f.file, f.profile, f.nodes, f.edges, f.total_length_m / 1000.0, f.intersections, f.dead_ends,
            f.odd_nodes, f.self_loops, f.parallel_extra_edges, f.components_before, f.dropped_nodes,
            f.dropped_edges, f.dropped_length_m, f.bbox[0], f.bbox[1], f.bbox[2], f.bbox[3],
            f.projection_origin[0], f.projection_origin[1]
        );
        if f.ways_kept > 0 {
            h += &format!(
                "\n  {} ways kept; {} cut at {} missing node references",
                f.ways_kept, f.ways_with_missing_nodes, f.missing_node_refs
            );
        }
        if f.consolidated_nodes > 0 {
            h += &format!("\n  {} nodes merged by consolidation", f.consolidated_nodes);
        }
        if f.pruned.removed_nodes > 0 {
            h += &format!(
                "\n  {} dead-end nodes / {} edges / {:.1} m pruned, {} bends merged",
                f.pruned.removed_nodes,
                f.pruned.removed_edges,
                f.pruned.removed_length_m,
                f.pruned.merged_nodes
            );
        }
        for w in &f.written {
            h += &format!("\n  wrote {w}");
        }
        h += &format!("\n  built in {:.3} s", f.elapsed_s);
        h
    }
}

/// Build the graph of `map`, optionally write it to `out` (`.geojson`, `.nav2.geojson`,
/// `*_edges.csv`, or `.osm` for synthetic input: the generated XML), and describe it.
pub fn build(map: &MapInput, out: Option<&Path>) -> Result<GraphFigures> {
    let t0 = std::time::Instant::now();
    if let Some(o) = out {
        crate::output::refuse_same_file(&map.spec.file, o)?;
    }
    let is_osm = out.is_some_and(|p| p.extension().is_some_and(|e| e == "osm"));
    let city = map.synthetic()?;
    if let (true, Some(p), None) = (is_osm, out, &city) {
        return Err(Error::option(
            format!("--out {}", p.display()),
            ".osm output is only for synthetic:... input (the generated city)",
        ));
    }
    let loaded = map.load()?;
    let (g, report) = (loaded.graph, loaded.report);
    let elapsed_s = t0.elapsed().as_secs_f64();
    let mut written: Vec<PathBuf> = Vec::new();
    match (out, city) {
        (Some(path), Some(city)) if is_osm => {
            let xml = roadgraph::synthetic::generate_osm_xml(&city)?;
            crate::output::write_file(path, xml.as_bytes())?;
            written.push(path.to_path_buf());
        }
        (Some(path), _) => written.extend(roadgraph::io::write(&g, path)?),
        (None, _) => {}
    }
    let s = g.stats();
    Ok(GraphFigures {
        file: map.spec.file.display().to_string(),
        profile: map.options.profile.clone(),
        nodes: s.nodes,
        edges: s.edges,
        total_length_m: s.total_length_m,
        odd_nodes: s.odd_nodes,
        intersections: s.intersections,
        dead_ends: s.dead_ends,
        components_before: report.components_before,
        self_loops: s.self_loops,
        parallel_extra_edges: s.parallel_extra_edges,
        bbox: s.bbox,
        dropped_nodes: report.dropped_nodes,
        dropped_edges: report.dropped_edges,
        dropped_length_m: report.dropped_length_m,
        ways_kept: report.ways_kept,
        ways_with_missing_nodes: report.ways_with_missing_nodes,
        missing_node_refs: report.missing_node_refs,
        consolidated_nodes: report.consolidated_nodes,
        pruned: report.pruned,
        projection_origin: [g.projection.origin_lat, g.projection.origin_lon],
        written: written.iter().map(|p| p.display().to_string()).collect(),
        elapsed_s,
    })
}
