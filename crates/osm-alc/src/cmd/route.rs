//! `osm-alc route`: the Chinese Postman tour that drives every road at least once, with its
//! figures, written as GeoJSON (visiting order per segment), GPX (`<rte>`) or CSV.

use super::graph_input::GraphInput;
use super::{BadInput, Output};
use anyhow::Context;
use arcroute::cpp::{chinese_postman_with, CppOptions, CppSolution};
use roadgraph::RoadGraph;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `osm-alc route`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    input: GraphInput,
    /// Start (and end) node: a node index, or `osm:ID` for an OSM node id (default: node 0).
    #[arg(long, conflicts_with = "start_near")]
    start: Option<String>,
    /// Start at the node nearest to LAT,LON (degrees).
    #[arg(long, allow_hyphen_values = true, value_name = "LAT,LON")]
    start_near: Option<String>,
    /// Keep only the largest connected component (otherwise a disconnected graph is an error).
    #[arg(long)]
    largest_component: bool,
    /// Use the dense complete-graph matching up to this many odd nodes (sparse certified above).
    #[arg(long, default_value_t = arcroute::matching::MatchingOptions::default().dense_max)]
    dense_max: usize,
    /// Write the route: `.geojson`, `.gpx` (a `<rte>` for GPS devices and phone apps) or `.csv`.
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Debug, Serialize)]
struct Summary {
    file: String,
    nodes: usize,
    edges: usize,
    start_node: usize,
    start_osm_id: i64,
    total_edge_length_m: f64,
    cpp_length_m: f64,
    deadhead_m: f64,
    deadhead_ratio: f64,
    odd_nodes: usize,
    matching_objective_mm: i64,
    matching: arcroute::matching::MatchingMethod,
    steps: usize,
    shortest_paths_s: f64,
    matching_s: f64,
    circuit_s: f64,
    load_s: f64,
    out: Option<String>,
}

/// Load the graph with our own component rule: everything by default (a disconnected graph
/// is then reported by the router with its component count), the largest on request.
fn load(input: &GraphInput, largest: bool) -> anyhow::Result<RoadGraph> {
    let mut opts = input.options()?;
    opts.largest_component = largest;
    if let Some(city) = input.synthetic()? {
        let xml = roadgraph::synthetic::generate_osm_xml(&city)?;
        return Ok(roadgraph::load_bytes(
            xml.as_bytes(),
            &input.file,
            roadgraph::io::Format::OsmXml,
            &opts,
        )
        .with_context(|| format!("building the synthetic city {}", input.file.display()))?
        .0);
    }
    roadgraph::load(&input.file, &opts)
        .with_context(|| format!("loading the graph from {}", input.file.display()))
}

/// Resolve `--start` / `--start-near` to a node index.
fn start_node(
    g: &RoadGraph,
    start: &Option<String>,
    near: &Option<String>,
) -> anyhow::Result<usize> {
    let n = g.nodes.len();
    if let Some(p) = near {
        let parsed: Vec<f64> = p.split(',').filter_map(|x| x.trim().parse().ok()).collect();
        let [lat, lon] = <[f64; 2]>::try_from(parsed.as_slice())
            .map_err(|_| BadInput(format!("--start-near {p}: expected LAT,LON in degrees")))?;
        if !(lat.is_finite() && lon.is_finite() && lat.abs() <= 90.0 && lon.abs() <= 180.0) {
            return Err(BadInput(format!(
                "--start-near {lat},{lon} is not LAT,LON in degrees"
            ))
            .into());
        }
        return g
            .nearest_node(lat, lon)
            .ok_or_else(|| BadInput("--start-near: the graph has no node".into()).into());
    }
    let Some(s) = start else { return Ok(0) };
    if let Some(id) = s.strip_prefix("osm:") {
        let id: i64 = id
            .parse()
            .map_err(|_| BadInput(format!("--start {s}: `{id}` is not an OSM node id")))?;
        return g
            .nodes
            .iter()
            .position(|x| x.osm_id == id)
            .ok_or_else(|| BadInput(format!("--start {s}: no node has OSM id {id}")).into());
    }
    let i: usize = s
        .parse()
        .map_err(|_| BadInput(format!("--start {s}: expected a node index or osm:ID")))?;
    if i >= n {
        return Err(arcroute::Error::UnknownNode {
            what: "start",
            node: i,
            nodes: n,
        })
        .context("--start");
    }
    Ok(i)
}

/// Run `osm-alc route`.
pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    super::check_outputs(&[&args.input.file], args.out.as_slice())?;
    let t0 = Instant::now();
    let g = load(&args.input, args.largest_component)?;
    let load_s = t0.elapsed().as_secs_f64();
    let start = start_node(&g, &args.start, &args.start_near)?;
    let mut opts = CppOptions::default();
    opts.matching.dense_max = args.dense_max;
    let sol = chinese_postman_with(&g, start, &opts)
        .with_context(|| format!("routing {}", args.input.file.display()))?;
    if let Some(path) = &args.out {
        write_route(&g, &sol, path)?;
    }
    let s = Summary {
        file: args.input.file.display().to_string(),
        nodes: g.nodes.len(),
        edges: g.edges.len(),
        start_node: start,
        start_osm_id: g.nodes.get(start).map(|x| x.osm_id).unwrap_or(0),
        total_edge_length_m: sol.total_edge_length_m,
        cpp_length_m: sol.cpp_length_m,
        deadhead_m: sol.deadhead_m,
        deadhead_ratio: sol.deadhead_m / sol.total_edge_length_m.max(f64::MIN_POSITIVE),
        odd_nodes: sol.odd_nodes.len(),
        matching_objective_mm: sol.matching_objective_mm(),
        matching: sol.method().clone(),
        steps: sol.route.steps.len(),
        shortest_paths_s: sol.timings.shortest_paths_s,
        matching_s: sol.timings.matching_s,
        circuit_s: sol.timings.circuit_s,
        load_s,
        out: args.out.as_ref().map(|p| p.display().to_string()),
    };
    out.emit(&s, || {
        let mut h = format!(
            "{}: {} nodes, {} edges, {:.3} km of road\nChinese Postman tour from node {} (OSM {}): {:.3} km, deadhead {:.3} km ({:.1} %), {} steps\nodd nodes {}  matching {} mm ({})\ntimes: shortest paths {:.3} s, matching {:.3} s, circuit {:.3} s (load {:.3} s)",
            s.file,
            s.nodes,
            s.edges,
            s.total_edge_length_m / 1000.0,
            s.start_node,
            s.start_osm_id,
            s.cpp_length_m / 1000.0,
            s.deadhead_m / 1000.0,
            100.0 * s.deadhead_ratio,
            s.steps,
            s.odd_nodes,
            s.matching_objective_mm,
            match &s.matching {
                arcroute::matching::MatchingMethod::Trivial => "none needed".to_string(),
                arcroute::matching::MatchingMethod::Dense => "dense blossom".to_string(),
                arcroute::matching::MatchingMethod::SparseCertified { rounds, candidate_pairs, .. } =>
                    format!("sparse, certified optimal in {rounds} rounds, {candidate_pairs} candidate pairs"),
            },
            s.shortest_paths_s,
            s.matching_s,
            s.circuit_s,
            s.load_s
        );
        if let Some(o) = &s.out {
            let _ = write!(h, "\nwrote {o}");
        }
        h
    })
}

/// Points `[lat, lon]` along step `i` of the route, in driving order.
fn step_points(g: &RoadGraph, edge: usize, forward: bool) -> Vec<(f64, f64)> {
    let e = &g.edges[edge];
    let mut pts: Vec<(f64, f64)> = if e.geometry.len() >= 2 {
        e.geometry
            .iter()
            .map(|p| g.projection.inverse(p[0], p[1]))
            .collect()
    } else {
        [e.u, e.v]
            .iter()
            .map(|&n| (g.nodes[n].lat, g.nodes[n].lon))
            .collect()
    };
    if !forward {
        pts.reverse();
    }
    pts
}

fn write_route(g: &RoadGraph, sol: &CppSolution, path: &Path) -> anyhow::Result<()> {
    let name = path.to_string_lossy().to_lowercase();
    let text = if name.ends_with(".geojson") || name.ends_with(".json") {
        geojson(g, sol)?
    } else if name.ends_with(".gpx") {
        gpx(g, sol, path)
    } else if name.ends_with(".csv") {
        csv(g, sol)
    } else {
        return Err(BadInput(format!(
            "--out {}: unknown format (use .geojson, .gpx or .csv)",
            path.display()
        ))
        .into());
    };
    Ok(::outputs::write_bytes_atomic(path, text.as_bytes())?)
}

fn geojson(g: &RoadGraph, sol: &CppSolution) -> anyhow::Result<String> {
    let mut passes = vec![0u32; g.edges.len()];
    let mut features = Vec::with_capacity(sol.route.steps.len() + 1);
    let mut along = 0.0;
    for (i, st) in sol.route.steps.iter().enumerate() {
        passes[st.edge] += 1;
        let e = &g.edges[st.edge];
        let coords: Vec<[f64; 2]> = step_points(g, st.edge, st.forward)
            .into_iter()
            .map(|(lat, lon)| [lon, lat])
            .collect();
        features.push(serde_json::json!({
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": coords},
            "properties": {
                "order": i,
                "edge": st.edge,
                "forward": st.forward,
                "pass": passes[st.edge],
                "from_node": sol.route.nodes[i],
                "to_node": sol.route.nodes[i + 1],
                "length_m": e.length_m,
                "start_along_m": along,
                "name": e.name,
                "highway": e.highway,
            }
        }));
        along += e.length_m;
    }
    let s = sol.route.start();
    features.push(serde_json::json!({
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": [g.nodes[s].lon, g.nodes[s].lat]},
        "properties": {"role": "start", "node": s, "osm_id": g.nodes[s].osm_id},
    }));
    let fc = serde_json::json!({
        "type": "FeatureCollection",
        "properties": {
            "cpp_length_m": sol.cpp_length_m,
            "deadhead_m": sol.deadhead_m,
            "odd_nodes": sol.odd_nodes.len(),
            "steps": sol.route.steps.len(),
        },
        "features": features,
    });
    Ok(serde_json::to_string(&fc)?)
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn gpx(g: &RoadGraph, sol: &CppSolution, path: &Path) -> String {
    let title = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "route".into());
    let mut s = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<gpx version=\"1.1\" creator=\"osm-alc\" xmlns=\"http://www.topografix.com/GPX/1/1\">\n<rte>\n",
    );
    let _ = writeln!(
        s,
        "<name>{}</name>\n<desc>Chinese Postman tour, {:.3} km, every road at least once</desc>",
        xml_escape(&title),
        sol.cpp_length_m / 1000.0
    );
    let mut last: Option<(f64, f64)> = None;
    let mut push = |s: &mut String, p: (f64, f64), label: Option<String>| {
        if last == Some(p) {
            return;
        }
        last = Some(p);
        match label {
            Some(l) => {
                let _ = writeln!(
                    s,
                    "<rtept lat=\"{:.7}\" lon=\"{:.7}\"><name>{}</name></rtept>",
                    p.0, p.1, l
                );
            }
            None => {
                let _ = writeln!(s, "<rtept lat=\"{:.7}\" lon=\"{:.7}\"/>", p.0, p.1);
            }
        }
    };
    let st0 = sol.route.start();
    push(
        &mut s,
        (g.nodes[st0].lat, g.nodes[st0].lon),
        Some("start".into()),
    );
    for (i, st) in sol.route.steps.iter().enumerate() {
        let pts = step_points(g, st.edge, st.forward);
        let k = pts.len();
        for (j, p) in pts.into_iter().enumerate() {
            let label = (j + 1 == k).then(|| format!("{}", i + 1));
            push(&mut s, p, label);
        }
    }
    s.push_str("</rte>\n</gpx>\n");
    s
}

fn csv(g: &RoadGraph, sol: &CppSolution) -> String {
    let mut s = String::from(
        "order,edge,forward,from_node,to_node,from_osm_id,to_osm_id,length_m,cumulative_m\n",
    );
    let mut cum = 0.0;
    for (i, st) in sol.route.steps.iter().enumerate() {
        let (a, b) = (sol.route.nodes[i], sol.route.nodes[i + 1]);
        let l = g.edges[st.edge].length_m;
        cum += l;
        let _ = writeln!(
            s,
            "{i},{},{},{a},{b},{},{},{l:.6},{cum:.6}",
            st.edge, st.forward, g.nodes[a].osm_id, g.nodes[b].osm_id
        );
    }
    s
}
