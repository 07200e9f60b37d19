//! `osm-alc graph`: build the metric road graph of a map and print its figures.

use super::graph_input::GraphInput;
use super::Output;
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `osm-alc graph`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    input: GraphInput,
    /// Write the graph: .geojson (nodes + edges), .nav2.geojson (Nav2 Route Server graph),
    /// *_edges.csv (+ sibling _nodes.csv), or .osm (synthetic input only: the generated XML).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Use OSMnx's great-circle edge lengths (sphere R = 6 371 009 m) instead of the
    /// local-frame polyline lengths, to compare with OSMnx to the millimetre.
    #[arg(long)]
    osmnx_lengths: bool,
}

/// The figures `osm-alc graph` prints.
#[derive(Debug, Serialize)]
struct Figures {
    file: String,
    profile: String,
    nodes: usize,
    edges: usize,
    total_length_m: f64,
    odd_nodes: usize,
    intersections: usize,
    dead_ends: usize,
    components_before: usize,
    self_loops: usize,
    parallel_extra_edges: usize,
    bbox: [f64; 4],
    dropped_nodes: usize,
    dropped_edges: usize,
    dropped_length_m: f64,
    ways_kept: usize,
    ways_with_missing_nodes: usize,
    missing_node_refs: usize,
    consolidated_nodes: usize,
    pruned: roadgraph::ops::PruneReport,
    projection_origin: [f64; 2],
    written: Vec<String>,
    elapsed_s: f64,
}

/// Run `osm-alc graph`.
pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    super::check_outputs(&[&args.input.file], args.out.as_slice())?;
    let t0 = std::time::Instant::now();
    let mut opts = args.input.options()?;
    opts.osmnx_lengths = args.osmnx_lengths;
    let (g, report) = args.input.load_with_options(&opts)?;
    let elapsed_s = t0.elapsed().as_secs_f64();
    let mut written = Vec::new();
    if let Some(path) = &args.out {
        let is_osm = path.extension().is_some_and(|e| e == "osm");
        if is_osm {
            let city = args.input.synthetic()?.ok_or_else(|| {
                super::BadInput(format!(
                    "--out {}: .osm output is only for synthetic:... input (the generated city)",
                    path.display()
                ))
            })?;
            let xml = roadgraph::synthetic::generate_osm_xml(&city)?;
            ::outputs::write_bytes_atomic(path, xml.as_bytes())?;
            written.push(path.display().to_string());
        } else {
            for p in roadgraph::io::write(&g, path)? {
                written.push(p.display().to_string());
            }
        }
    }
    let s = g.stats();
    let f = Figures {
        file: args.input.file.display().to_string(),
        profile: args.input.profile.clone(),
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
        written,
        elapsed_s,
    };
    out.emit(&f, || {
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
                f.pruned.removed_nodes, f.pruned.removed_edges, f.pruned.removed_length_m, f.pruned.merged_nodes
            );
        }
        for w in &f.written {
            h += &format!("\n  wrote {w}");
        }
        h += &format!("\n  built in {:.3} s", f.elapsed_s);
        h
    })
}
