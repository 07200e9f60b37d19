//! Metric road graphs built from OpenStreetMap.
//!
//! A [`RoadGraph`] is an undirected multigraph whose nodes are intersections and dead ends
//! and whose edges are road segments with their full polyline geometry and exact length in
//! metres, in a local metric frame (see [`LocalProjection`]). Every downstream crate plans on
//! this type: arc routing, D-optimality scoring, the mission simulator.
//!
//! Node and edge indices ([`NodeIx`], [`EdgeIx`]) are dense and stable for the lifetime of a
//! graph value: edge `e` is `graph.edges[e]`.

#![warn(missing_docs)]

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub mod build;
pub mod io;
pub mod ops;
pub mod osm;
pub mod profile;
pub mod projection;
pub mod stats;
pub mod synthetic;

pub use profile::{ProfileRules, TagRule};
pub use stats::GraphStats;

/// Dense index of an edge in [`RoadGraph::edges`] (`graph.edge(e)`, `graph.edges[e.index()]`);
/// the newtype of `alc-types`, serialised as the plain integer.
pub use alc_types::EdgeIx;
/// Dense index of a node in [`RoadGraph::nodes`] (`graph.node(n)`, `graph.nodes[n.index()]`);
/// the newtype of `alc-types`, serialised as the plain integer.
pub use alc_types::NodeIx;

/// A road-graph node: an intersection, a dead end or a ring anchor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// OSM node id (or a synthetic id for generated/imported graphs).
    pub osm_id: i64,
    /// WGS84 latitude in degrees, kept for export.
    pub lat: f64,
    /// WGS84 longitude in degrees, kept for export.
    pub lon: f64,
    /// Easting in metres in the graph's local metric frame.
    pub x_m: f64,
    /// Northing in metres in the graph's local metric frame.
    pub y_m: f64,
}

/// A road segment between two nodes, undirected for mapping purposes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    /// First end node (the start of `geometry`).
    pub u: NodeIx,
    /// Second end node (the end of `geometry`).
    pub v: NodeIx,
    /// Exact length of the polyline in metres.
    pub length_m: f64,
    /// Polyline from `u` to `v` in local metres, endpoints included (`[x_m, y_m]`).
    pub geometry: Vec<[f64; 2]>,
    /// OSM way ids merged into this edge, in order along the polyline.
    pub osm_way_ids: Vec<i64>,
    /// `name` tag of the (first) way, if any.
    pub name: Option<String>,
    /// `highway` tag of the (first) way, if any.
    pub highway: Option<String>,
    /// Whether the way is one-way for vehicles in the `u → v` direction (kept as an attribute:
    /// robots map in both directions, so planning treats every edge as undirected).
    pub oneway: bool,
    /// Other tags useful downstream (e.g. `bridge`, `tunnel`, `area`, `surface`), from the first way.
    #[serde(default)]
    pub tags: Vec<(String, String)>,
}

/// An undirected road multigraph in a local metric frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoadGraph {
    /// Nodes, indexed by [`NodeIx`].
    pub nodes: Vec<Node>,
    /// Edges, indexed by [`EdgeIx`]; parallel edges and self-loops are allowed.
    pub edges: Vec<Edge>,
    /// The projection between WGS84 and the local frame of `x_m`/`y_m`.
    pub projection: LocalProjection,
}

/// Projection between WGS84 and the graph's local metric frame: an East-North-Up tangent
/// plane on the WGS84 ellipsoid at the origin (see [`projection`] for its error figures).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LocalProjection {
    /// Latitude of the frame origin, degrees.
    pub origin_lat: f64,
    /// Longitude of the frame origin, degrees.
    pub origin_lon: f64,
}

/// Errors of this crate. Every variant names the file (when there is one) and, for parse
/// errors, the position in it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An input refused before parsing (not a regular file, too large), or an output that
    /// cannot be written safely (see the `outputs` crate).
    #[error(transparent)]
    File(#[from] outputs::Error),
    /// An error about the contents of a file, with the file named.
    #[error("{}: {source}", path.display())]
    InFile {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        #[source]
        source: Box<Error>,
    },
    /// A profile name that is neither built in nor a rules file.
    #[error("unknown profile `{name}` (expected drive, walk, all or a .toml rules file)")]
    UnknownProfile {
        /// The name given.
        name: String,
    },
    /// A numeric option out of its range.
    #[error("{option} must be {expected}, got {value}")]
    BadOption {
        /// The option (e.g. `densify step (m)`).
        option: &'static str,
        /// The value given.
        value: f64,
        /// The valid range, in words.
        expected: &'static str,
    },
    /// An operation would allocate more than its limit.
    #[error("{what} would make {count} {unit} (limit {limit})")]
    TooLarge {
        /// The operation.
        what: String,
        /// How many it would make.
        count: u64,
        /// Of what.
        unit: &'static str,
        /// The limit.
        limit: u64,
    },
    /// Pruning dead ends removed every road.
    #[error(
        "pruning dead ends left no road: the graph ({nodes} nodes, {edges} edges) has no cycle"
    )]
    NoCycle {
        /// Nodes of the graph.
        nodes: usize,
        /// Edges of the graph.
        edges: usize,
    },
    /// A node with a NaN or infinite coordinate.
    #[error("node {index} (osm id {osm_id}) has a non-finite coordinate")]
    NonFiniteNode {
        /// Index of the node.
        index: usize,
        /// Its OSM id.
        osm_id: i64,
    },
    /// An edge whose end node does not exist.
    #[error("edge {edge} ({u} -> {v}) references a node outside 0..{nodes}")]
    EdgeNodeOutOfRange {
        /// Index of the edge.
        edge: usize,
        /// Start node.
        u: usize,
        /// End node.
        v: usize,
        /// Number of nodes.
        nodes: usize,
    },
    /// An edge with a length that is not finite and positive.
    #[error("edge {edge} ({u} -> {v}, osm way {way:?}) has length {length_m} m; lengths must be finite and > 0")]
    BadEdgeLength {
        /// Index of the edge.
        edge: usize,
        /// Start node.
        u: usize,
        /// End node.
        v: usize,
        /// First OSM way of the edge.
        way: Option<i64>,
        /// The length.
        length_m: f64,
    },
    /// An edge geometry with a NaN or infinite point.
    #[error("edge {edge} has a non-finite geometry point")]
    NonFiniteGeometry {
        /// Index of the edge.
        edge: usize,
    },
    /// Parameters of the synthetic city out of range.
    #[error("synthetic city: {0}")]
    SyntheticCity(&'static str),
    /// CSV edge lists need their sibling nodes file, so they cannot be read from memory.
    #[error("{}: CSV edge lists are read from files (they need the sibling nodes file)", path.display())]
    CsvNeedsFiles {
        /// The edges file.
        path: PathBuf,
    },
    /// A graph whose node ids repeat cannot be written as a CSV edge list.
    #[error("{}: node id {id} appears twice in the graph; cannot write a CSV edge list", path.display())]
    DuplicateNodeIdOnWrite {
        /// The output.
        path: PathBuf,
        /// The repeated id.
        id: i64,
    },
    /// An output name with no supported extension.
    #[error("{}: unknown output format (expected .geojson, .nav2.geojson or _edges.csv)", path.display())]
    UnknownOutputFormat {
        /// The output.
        path: PathBuf,
    },
    /// Data spread too far for one local tangent-plane frame.
    #[error("the data reaches {extent_km:.0} km from its centre; one local metric frame holds at most {limit_km:.0} km (crop the input)")]
    ExtentTooLarge {
        /// Largest distance of a point from the frame origin, km.
        extent_km: f64,
        /// The limit, km.
        limit_km: f64,
    },
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file is malformed at a position (`line N, column M` or `byte offset N`).
    #[error("{path}: {position}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// Where in the file, e.g. `line 12, column 5` or `byte offset 4096`.
        position: String,
        /// What is wrong.
        message: String,
    },
    /// The file parsed but holds no road under the profile.
    #[error("{path}: no roads under the `{profile}` profile ({detail})")]
    NoRoads {
        /// The file.
        path: PathBuf,
        /// The profile name.
        profile: String,
        /// What was found instead.
        detail: String,
    },
    /// The file name has no supported extension.
    #[error("{path}: unknown map format (expected .osm, .osm.xml, .osm.gz, .osm.bz2, .osm.pbf, .geojson or *_edges.csv)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
}

impl Error {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }
    pub(crate) fn parse(
        path: &Path,
        position: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Parse {
            path: path.to_path_buf(),
            position: position.into(),
            message: message.into(),
        }
    }
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Which ways become roads, and whether one-way tags are honoured.
///
/// `Drive` and `Walk` are exactly OSMnx 2.x's `network_type` filters (see
/// [`ProfileRules::drive`]); `All` keeps every `highway=*` way; `Custom` takes rules from a
/// TOML file ([`ProfileRules::from_toml`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Profile {
    /// OSMnx `network_type='drive'`.
    #[default]
    Drive,
    /// OSMnx `network_type='walk'` (bidirectional: one-way tags ignored).
    Walk,
    /// Every `highway=*` way.
    All,
    /// User rules (e.g. read from TOML).
    Custom(Box<ProfileRules>),
}

impl Profile {
    /// Parse `drive`, `walk`, `all`, or a path to a TOML rules file.
    pub fn parse(s: &str) -> Result<Profile> {
        match s {
            "drive" => Ok(Profile::Drive),
            "walk" => Ok(Profile::Walk),
            "all" => Ok(Profile::All),
            other => {
                let p = Path::new(other);
                if p.extension().is_some_and(|e| e == "toml") || p.exists() {
                    Ok(Profile::Custom(Box::new(ProfileRules::from_toml_file(p)?)))
                } else {
                    Err(Error::UnknownProfile {
                        name: other.to_string(),
                    })
                }
            }
        }
    }

    /// The concrete rules of this profile.
    pub fn rules(&self) -> ProfileRules {
        match self {
            Profile::Drive => ProfileRules::drive(),
            Profile::Walk => ProfileRules::walk(),
            Profile::All => ProfileRules::all(),
            Profile::Custom(r) => (**r).clone(),
        }
    }

    /// Short name for messages (`drive`, `walk`, `all`, or the custom rules' name).
    pub fn name(&self) -> String {
        match self {
            Profile::Drive => "drive".into(),
            Profile::Walk => "walk".into(),
            Profile::All => "all".into(),
            Profile::Custom(r) => r.name.clone(),
        }
    }
}

/// Options of [`load`]: profile, cropping, simplification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct BuildOptions {
    /// Road profile applied to OSM input (ignored for GeoJSON/CSV graphs).
    pub profile: Profile,
    /// Keep only the largest connected component.
    pub largest_component: bool,
    /// Optional crop `[min_lon, min_lat, max_lon, max_lat]`, degrees. OSM ways are cut where
    /// they leave the box (the same rule as for missing nodes); graph files keep the edges
    /// whose both end nodes are inside.
    pub bbox: Option<[f64; 4]>,
    /// Merge intersections closer than this many metres (see [`ops::consolidate`]).
    pub consolidate_m: Option<f64>,
    /// Split edges into pieces of at most this many metres (see [`ops::densify`]).
    pub densify_m: Option<f64>,
    /// Remove dead ends repeatedly, keeping the graph's 2-core (see [`ops::prune_dead_ends`]):
    /// for crops whose roads were cut at the box edge. Applied before densification.
    #[serde(default)]
    pub prune_dead_ends: bool,
    /// Contract degree-2 chains like OSMnx's `simplify_graph` (OSM input only; default on).
    #[serde(default = "yes")]
    pub simplify: bool,
    /// OSM input: edge lengths as OSMnx computes them (haversine on a sphere of
    /// R = 6 371 009 m, summed per segment) instead of the local-frame polyline length.
    /// Off by default; useful to compare with OSMnx figures to the millimetre.
    #[serde(default)]
    pub osmnx_lengths: bool,
}

fn yes() -> bool {
    true
}

impl Default for BuildOptions {
    fn default() -> Self {
        Self {
            profile: Profile::Drive,
            largest_component: true,
            bbox: None,
            consolidate_m: None,
            densify_m: None,
            prune_dead_ends: false,
            simplify: true,
            osmnx_lengths: false,
        }
    }
}

impl BuildOptions {
    /// Defaults with another profile.
    pub fn with_profile(profile: Profile) -> Self {
        Self {
            profile,
            ..Self::default()
        }
    }
}

/// What [`load_with_report`] did besides returning the graph.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BuildReport {
    /// Connected components before the largest one was kept.
    pub components_before: usize,
    /// Nodes dropped with the smaller components.
    pub dropped_nodes: usize,
    /// Edges dropped with the smaller components.
    pub dropped_edges: usize,
    /// Road length dropped with the smaller components, metres.
    pub dropped_length_m: f64,
    /// OSM ways kept by the profile (0 for graph files).
    pub ways_kept: usize,
    /// Ways that referenced nodes missing from the file (cut at those nodes).
    pub ways_with_missing_nodes: usize,
    /// Node references missing from the file.
    pub missing_node_refs: usize,
    /// Nodes merged away by consolidation.
    pub consolidated_nodes: usize,
    /// What dead-end pruning removed (all zero unless [`BuildOptions::prune_dead_ends`]).
    #[serde(default)]
    pub pruned: ops::PruneReport,
    /// OSM nodes on kept road segments before the largest component and simplification.
    pub raw_nodes: usize,
    /// Undirected OSM way segments (consecutive node pairs) before the largest component.
    pub raw_segments: usize,
}

/// Load a road graph from any supported file (`.osm`, `.osm.gz`, `.osm.bz2`, `.osm.pbf`,
/// `.geojson`, `*_edges.csv`), chosen by extension.
pub fn load(path: impl AsRef<Path>, opts: &BuildOptions) -> Result<RoadGraph> {
    load_with_report(path, opts).map(|(g, _)| g)
}

/// [`load`], also returning what was dropped and merged on the way.
pub fn load_with_report(
    path: impl AsRef<Path>,
    opts: &BuildOptions,
) -> Result<(RoadGraph, BuildReport)> {
    let path = path.as_ref();
    let format = io::Format::detect(path)?;
    build_from(path, format, None, opts)
}

/// Build a graph from file contents already in memory (`name` names them in errors and
/// `format` says how to parse them) — e.g. the synthetic city's XML, or fuzzing input.
pub fn load_bytes(
    bytes: &[u8],
    name: &Path,
    format: io::Format,
    opts: &BuildOptions,
) -> Result<(RoadGraph, BuildReport)> {
    build_from(name, format, Some(bytes), opts)
}

fn build_from(
    path: &Path,
    format: io::Format,
    bytes: Option<&[u8]>,
    opts: &BuildOptions,
) -> Result<(RoadGraph, BuildReport)> {
    let mut report = BuildReport::default();
    let mut g = match format {
        io::Format::OsmXml | io::Format::OsmPbf => {
            let rules = opts.profile.rules();
            let raw = match bytes {
                Some(b) => osm::read_bytes(b, path, format, &rules)?,
                None => osm::read(path, format, &rules)?,
            };
            report.ways_kept = raw.ways.len();
            report.ways_with_missing_nodes = raw.ways_with_missing_nodes;
            report.missing_node_refs = raw.missing_node_refs;
            if raw.ways.is_empty() {
                return Err(Error::NoRoads {
                    path: path.to_path_buf(),
                    profile: opts.profile.name(),
                    detail: format!("{} ways in the file, none passes the filter", raw.ways_seen),
                });
            }
            build::build(&raw, opts, &mut report).map_err(|e| relabel(e, path))?
        }
        io::Format::GeoJson => match bytes {
            Some(b) => io::geojson::from_slice(path, b)?,
            None => io::geojson::read(path)?,
        },
        io::Format::Csv => match bytes {
            Some(_) => {
                return Err(Error::CsvNeedsFiles {
                    path: path.to_path_buf(),
                })
            }
            None => io::csv::read(path)?,
        },
    };
    if !matches!(format, io::Format::OsmXml | io::Format::OsmPbf) {
        if let Some(b) = opts.bbox {
            g = ops::crop(&g, b);
        }
        if opts.largest_component {
            let (lcc, r) = ops::largest_component(&g);
            report.components_before = r.components_before;
            report.dropped_nodes = r.dropped_nodes;
            report.dropped_edges = r.dropped_edges;
            report.dropped_length_m = r.dropped_length_m;
            g = lcc;
        } else {
            report.components_before = ops::components(&g).1;
        }
    }
    if let Some(tol) = opts.consolidate_m {
        let before = g.nodes.len();
        g = ops::consolidate(&g, tol)?;
        report.consolidated_nodes = before - g.nodes.len();
    }
    if opts.prune_dead_ends && !g.edges.is_empty() {
        let (p, r) = ops::prune_dead_ends(&g).map_err(|e| relabel(e, path))?;
        report.pruned = r;
        g = p;
    }
    if let Some(max) = opts.densify_m {
        g = ops::densify(&g, max)?;
    }
    if g.edges.is_empty() {
        return Err(Error::NoRoads {
            path: path.to_path_buf(),
            profile: opts.profile.name(),
            detail: "the graph has no edges after building".into(),
        });
    }
    Ok((g, report))
}

/// Name the file in errors that do not already name one.
fn relabel(e: Error, path: &Path) -> Error {
    match e {
        e @ (Error::File(_)
        | Error::InFile { .. }
        | Error::Io { .. }
        | Error::Parse { .. }
        | Error::NoRoads { .. }
        | Error::UnknownFormat { .. }
        | Error::CsvNeedsFiles { .. }
        | Error::DuplicateNodeIdOnWrite { .. }
        | Error::UnknownOutputFormat { .. }) => e,
        other => Error::InFile {
            path: path.to_path_buf(),
            source: Box::new(other),
        },
    }
}

impl RoadGraph {
    /// Node `n` (panics when `n` is not a node of the graph, like slice indexing).
    #[inline]
    pub fn node(&self, n: NodeIx) -> &Node {
        &self.nodes[n.index()]
    }

    /// Edge `e` (panics when `e` is not an edge of the graph, like slice indexing).
    #[inline]
    pub fn edge(&self, e: EdgeIx) -> &Edge {
        &self.edges[e.index()]
    }

    /// Node `n`, or `None` when it is not a node of the graph.
    #[inline]
    pub fn get_node(&self, n: NodeIx) -> Option<&Node> {
        self.nodes.get(n.index())
    }

    /// Edge `e`, or `None` when it is not an edge of the graph.
    #[inline]
    pub fn get_edge(&self, e: EdgeIx) -> Option<&Edge> {
        self.edges.get(e.index())
    }

    /// All node indices, in order.
    pub fn node_ixs(&self) -> impl ExactSizeIterator<Item = NodeIx> + Clone {
        (0..self.nodes.len()).map(NodeIx)
    }

    /// All edge indices, in order.
    pub fn edge_ixs(&self) -> impl ExactSizeIterator<Item = EdgeIx> + Clone {
        (0..self.edges.len()).map(EdgeIx)
    }

    /// Build a graph from nodes and edges, checking that every edge's end nodes exist, its
    /// length is finite and positive, its geometry (if given) is finite, and every node's
    /// coordinates are finite. An edge with fewer than two geometry points gets the straight
    /// segment between its end nodes. The projection origin is the centre of the nodes'
    /// lat/lon box.
    pub fn new(nodes: Vec<Node>, edges: Vec<Edge>) -> Result<RoadGraph> {
        let projection = LocalProjection::centred_on_points(nodes.iter().map(|n| (n.lat, n.lon)))
            .unwrap_or(LocalProjection::new(0.0, 0.0));
        Self::with_projection(nodes, edges, projection)
    }

    /// [`RoadGraph::new`] with a given projection (the frame of the nodes' `x_m`/`y_m`).
    pub fn with_projection(
        nodes: Vec<Node>,
        mut edges: Vec<Edge>,
        projection: LocalProjection,
    ) -> Result<RoadGraph> {
        for (i, n) in nodes.iter().enumerate() {
            if !(n.x_m.is_finite() && n.y_m.is_finite() && n.lat.is_finite() && n.lon.is_finite()) {
                return Err(Error::NonFiniteNode {
                    index: i,
                    osm_id: n.osm_id,
                });
            }
        }
        let n = nodes.len();
        for (i, e) in edges.iter_mut().enumerate() {
            if e.u >= NodeIx(n) || e.v >= NodeIx(n) {
                return Err(Error::EdgeNodeOutOfRange {
                    edge: i,
                    u: e.u.index(),
                    v: e.v.index(),
                    nodes: n,
                });
            }
            if !(e.length_m.is_finite() && e.length_m > 0.0) {
                return Err(Error::BadEdgeLength {
                    edge: i,
                    u: e.u.index(),
                    v: e.v.index(),
                    way: e.osm_way_ids.first().copied(),
                    length_m: e.length_m,
                });
            }
            if e.geometry
                .iter()
                .any(|p| !(p[0].is_finite() && p[1].is_finite()))
            {
                return Err(Error::NonFiniteGeometry { edge: i });
            }
            if e.geometry.len() < 2 {
                e.geometry = vec![
                    [nodes[e.u.index()].x_m, nodes[e.u.index()].y_m],
                    [nodes[e.v.index()].x_m, nodes[e.v.index()].y_m],
                ];
            }
        }
        Ok(RoadGraph {
            nodes,
            edges,
            projection,
        })
    }

    /// Sum of all edge lengths, metres (self-loops and parallel edges included).
    pub fn total_length_m(&self) -> f64 {
        self.edges.iter().map(|e| e.length_m).sum()
    }

    /// Degree of every node (a self-loop adds 2).
    pub fn degrees(&self) -> Vec<usize> {
        let mut d = vec![0; self.nodes.len()];
        for e in &self.edges {
            d[e.u.index()] += 1;
            d[e.v.index()] += 1;
        }
        d
    }

    /// Incident edges of every node as `(edge, other end)`; a self-loop appears twice.
    pub fn adjacency(&self) -> Vec<Vec<(EdgeIx, NodeIx)>> {
        let mut adj = vec![Vec::new(); self.nodes.len()];
        for (i, e) in self.edges.iter().enumerate() {
            adj[e.u.index()].push((EdgeIx(i), e.v));
            adj[e.v.index()].push((EdgeIx(i), e.u));
        }
        adj
    }

    /// The node closest (in the local frame) to a WGS84 position, if the graph has nodes.
    pub fn nearest_node(&self, lat: f64, lon: f64) -> Option<NodeIx> {
        let [x, y] = self.projection.forward(lat, lon);
        self.nearest_node_xy(x, y)
    }

    /// The node closest to local `(x_m, y_m)`, if the graph has nodes.
    pub fn nearest_node_xy(&self, x_m: f64, y_m: f64) -> Option<NodeIx> {
        self.nodes
            .iter()
            .enumerate()
            .map(|(i, n)| (i, (n.x_m - x_m).powi(2) + (n.y_m - y_m).powi(2)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| NodeIx(i))
    }

    /// `[west_lon, min_lat, east_lon, max_lat]` of the nodes, degrees (zeros for an empty
    /// graph): the shortest interval of longitudes that holds every node, so a graph across
    /// the antimeridian has `west_lon > east_lon` (the convention of RFC 7946 §5.2) instead of
    /// a box around the globe; elsewhere `west_lon` and `east_lon` are the least and greatest
    /// longitude.
    pub fn bbox(&self) -> [f64; 4] {
        latlon_bbox(&self.nodes)
    }

    /// Figures of the graph (counts, degrees, length).
    pub fn stats(&self) -> GraphStats {
        GraphStats::of(self)
    }

    /// The local point at distance `s_m` along edge `e`, from `u` when `forward`, from `v`
    /// otherwise. `s_m` is clamped to `[0, length_m]` and mapped proportionally onto the
    /// polyline, so it stays exact when `length_m` is the polyline length and stays smooth
    /// when `length_m` was given independently (e.g. an imported CSV length).
    ///
    /// # Panics
    /// If `e` is out of range.
    pub fn point_at(&self, e: EdgeIx, forward: bool, s_m: f64) -> [f64; 2] {
        let (p, _) = self.locate(e, forward, s_m);
        p
    }

    /// Heading of edge `e` at distance `s_m` (same convention as [`RoadGraph::point_at`]) in
    /// radians, counter-clockwise from East (`atan2(dy, dx)` in the local frame), in the
    /// direction of travel.
    ///
    /// # Panics
    /// If `e` is out of range.
    pub fn edge_heading_at(&self, e: EdgeIx, forward: bool, s_m: f64) -> f64 {
        let (_, h) = self.locate(e, forward, s_m);
        h
    }

    fn locate(&self, e: EdgeIx, forward: bool, s_m: f64) -> ([f64; 2], f64) {
        let edge = &self.edges[e.index()];
        let g = &edge.geometry;
        let poly = polyline_length(g);
        let frac = if edge.length_m > 0.0 && s_m.is_finite() {
            (s_m / edge.length_m).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let target = if forward {
            frac * poly
        } else {
            (1.0 - frac) * poly
        };
        let mut acc = 0.0;
        let mut last_heading = None;
        for w in g.windows(2) {
            let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
            let len = dx.hypot(dy);
            if len <= 0.0 {
                continue;
            }
            let h = dy.atan2(dx);
            last_heading = Some(h);
            if acc + len >= target {
                let t = ((target - acc) / len).clamp(0.0, 1.0);
                let p = [w[0][0] + t * dx, w[0][1] + t * dy];
                return (p, orient(h, forward));
            }
            acc += len;
        }
        let p = *g.last().unwrap_or(&[0.0, 0.0]);
        let p = if forward || g.is_empty() {
            p
        } else if frac >= 1.0 {
            g[0]
        } else {
            p
        };
        (p, orient(last_heading.unwrap_or(0.0), forward))
    }
}

fn orient(h: f64, forward: bool) -> f64 {
    if forward {
        h
    } else {
        let r = h + std::f64::consts::PI;
        if r > std::f64::consts::PI {
            r - 2.0 * std::f64::consts::PI
        } else {
            r
        }
    }
}

/// Length of a local polyline, metres.
pub fn polyline_length(g: &[[f64; 2]]) -> f64 {
    g.windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

fn latlon_bbox(nodes: &[Node]) -> [f64; 4] {
    if nodes.is_empty() {
        return [0.0; 4];
    }
    let (mut lat_min, mut lat_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for n in nodes {
        lat_min = lat_min.min(n.lat);
        lat_max = lat_max.max(n.lat);
    }
    let [west, east] = lon_interval(nodes.iter().map(|n| n.lon));
    [west, lat_min, east, lat_max]
}

/// The shortest interval `[west, east]` of longitudes (degrees, in [−180, 180]) holding all of
/// `lons`, walking east from `west`: the complement of the widest gap between neighbouring
/// longitudes on the circle. `west > east` when it crosses the antimeridian. O(n log n).
fn lon_interval(lons: impl Iterator<Item = f64>) -> [f64; 2] {
    let mut v: Vec<f64> = lons.filter(|l| l.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let (Some(&lo), Some(&hi)) = (v.first(), v.last()) else {
        return [0.0, 0.0];
    };
    // The gap across the antimeridian, from the greatest longitude east to the least.
    let (mut gap, mut west, mut east) = (lo + 360.0 - hi, lo, hi);
    for w in v.windows(2) {
        if w[1] - w[0] > gap {
            (gap, west, east) = (w[1] - w[0], w[1], w[0]);
        }
    }
    [west, east]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_longitude_interval_is_the_shortest_one_and_crosses_the_antimeridian_when_shorter() {
        let i = |l: &[f64]| lon_interval(l.iter().copied());
        assert_eq!(i(&[10.0, 10.5, 10.2]), [10.0, 10.5]);
        assert_eq!(i(&[179.9995, -179.9995]), [179.9995, -179.9995]);
        assert_eq!(i(&[170.0, -170.0, 179.0, -175.0]), [170.0, -170.0]);
        // Half the globe either way: the plain interval.
        assert_eq!(i(&[-90.0, 90.0]), [-90.0, 90.0]);
        assert_eq!(i(&[5.0]), [5.0, 5.0]);
        assert_eq!(i(&[]), [0.0, 0.0]);
    }

    #[test]
    fn new_rejects_bad_edges() {
        let g = synthetic::grid(2, 2, 10.0);
        let mut edges = g.edges.clone();
        edges[1].length_m = f64::NAN;
        let err = RoadGraph::new(g.nodes.clone(), edges)
            .unwrap_err()
            .to_string();
        assert!(err.contains("edge 1"), "{err}");
        let mut edges = g.edges.clone();
        edges[0].v = NodeIx(99);
        let err = RoadGraph::new(g.nodes.clone(), edges)
            .unwrap_err()
            .to_string();
        assert!(err.contains("edge 0"), "{err}");
        let mut edges = g.edges.clone();
        edges[2].length_m = 0.0;
        assert!(RoadGraph::new(g.nodes, edges).is_err());
    }

    #[test]
    fn point_at_and_heading_follow_the_polyline() {
        let nodes = vec![
            Node {
                osm_id: 1,
                lat: 0.0,
                lon: 0.0,
                x_m: 0.0,
                y_m: 0.0,
            },
            Node {
                osm_id: 2,
                lat: 0.0,
                lon: 0.0,
                x_m: 10.0,
                y_m: 10.0,
            },
        ];
        let e = Edge {
            u: NodeIx(0),
            v: NodeIx(1),
            length_m: 20.0,
            geometry: vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]],
            osm_way_ids: vec![],
            name: None,
            highway: None,
            oneway: false,
            tags: vec![],
        };
        let g = RoadGraph::with_projection(nodes, vec![e], LocalProjection::new(0.0, 0.0)).unwrap();
        assert_eq!(g.point_at(EdgeIx(0), true, 5.0), [5.0, 0.0]);
        assert_eq!(g.point_at(EdgeIx(0), true, 15.0), [10.0, 5.0]);
        assert_eq!(g.point_at(EdgeIx(0), false, 5.0), [10.0, 5.0]);
        assert_eq!(g.point_at(EdgeIx(0), false, 20.0), [0.0, 0.0]);
        assert_eq!(g.point_at(EdgeIx(0), true, 99.0), [10.0, 10.0]);
        assert!((g.edge_heading_at(EdgeIx(0), true, 5.0) - 0.0).abs() < 1e-12);
        assert!(
            (g.edge_heading_at(EdgeIx(0), true, 15.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12
        );
        assert!((g.edge_heading_at(EdgeIx(0), false, 15.0) - std::f64::consts::PI).abs() < 1e-12);
        assert!(
            (g.edge_heading_at(EdgeIx(0), false, 5.0) + std::f64::consts::FRAC_PI_2).abs() < 1e-12
        );
    }
}
