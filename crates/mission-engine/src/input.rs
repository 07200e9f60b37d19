//! Opening any map input: an OSM file (`.osm`, `.osm.gz`, `.osm.bz2`, `.osm.pbf`), a
//! `FILE@MIN_LON,MIN_LAT,MAX_LON,MAX_LAT` crop, a GeoJSON or `*_edges.csv` graph, or the
//! built-in city (`synthetic:demo`, `synthetic:SEED:INTERSECTIONS`).

use crate::error::{Context, Error, Result};
use roadgraph::{BuildOptions, BuildReport, RoadGraph};
use std::path::PathBuf;

/// A map argument: the file and an optional crop in degrees.
#[derive(Debug, Clone, PartialEq)]
pub struct MapSpec {
    /// The file, or `synthetic:...`.
    pub file: PathBuf,
    /// Crop `[min_lon, min_lat, max_lon, max_lat]`, degrees.
    pub bbox: Option<[f64; 4]>,
}

/// Check a crop: four finite degrees with min < max. `what` names it in the message.
pub fn check_bbox(b: &[f64], what: &str) -> Result<[f64; 4]> {
    let bad = |reason: String| Error::BadMapSpec {
        spec: what.to_string(),
        reason,
    };
    let [w, s, e, n] = <[f64; 4]>::try_from(b)
        .map_err(|_| bad("the crop takes four numbers MIN_LON,MIN_LAT,MAX_LON,MAX_LAT".into()))?;
    if !(w < e && s < n && w >= -180.0 && e <= 180.0 && s >= -90.0 && n <= 90.0) {
        return Err(bad(format!(
            "the crop {w},{s},{e},{n} is not MIN_LON,MIN_LAT,MAX_LON,MAX_LAT in degrees with min < max"
        )));
    }
    Ok([w, s, e, n])
}

impl std::str::FromStr for MapSpec {
    type Err = Error;

    /// `FILE` or `FILE@MIN_LON,MIN_LAT,MAX_LON,MAX_LAT`.
    fn from_str(s: &str) -> Result<Self> {
        match s.rsplit_once('@') {
            None => Ok(MapSpec {
                file: s.into(),
                bbox: None,
            }),
            Some((f, b)) => {
                let v: Vec<f64> = b
                    .split(',')
                    .map(|x| x.trim().parse::<f64>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| Error::BadMapSpec {
                        spec: s.to_string(),
                        reason:
                            "the crop after @ must be four numbers MIN_LON,MIN_LAT,MAX_LON,MAX_LAT"
                                .into(),
                    })?;
                Ok(MapSpec {
                    file: f.into(),
                    bbox: Some(check_bbox(&v, s)?),
                })
            }
        }
    }
}

impl MapSpec {
    /// File name without the compression and OSM suffixes.
    fn stem(&self) -> String {
        let stem = self
            .file
            .file_name()
            .map(|f| f.to_string_lossy().to_string())
            .unwrap_or_else(|| self.file.display().to_string());
        stem.trim_end_matches(".bz2")
            .trim_end_matches(".gz")
            .trim_end_matches(".pbf")
            .trim_end_matches(".osm")
            .trim_end_matches(".xml")
            .to_string()
    }

    /// Label in tables and reports: the stem, with `@MIN_LON,MIN_LAT` of a crop.
    pub fn label(&self) -> String {
        match self.bbox {
            Some(b) => format!("{}@{:.4},{:.4}", self.stem(), b[0], b[1]),
            None => self.stem(),
        }
    }

    /// Short name (Table 1): the file name up to its first dot.
    pub fn short_name(&self) -> String {
        let s = self
            .file
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        s.split('.').next().unwrap_or(&s).to_string()
    }
}

/// Which connected components of the road network are kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Components {
    /// Only the largest (the default: a mapping mission needs a connected graph).
    #[default]
    Largest,
    /// Every component.
    All,
}

/// How a map file becomes a road graph (every command that takes a map uses these).
#[derive(Debug, Clone, PartialEq)]
pub struct MapOptions {
    /// Road profile for OSM input: `drive`, `walk`, `all`, or a TOML rules file.
    pub profile: String,
    /// Merge intersections closer than this, metres.
    pub consolidate_m: Option<f64>,
    /// Split edges into pieces of at most this, metres.
    pub densify_m: Option<f64>,
    /// Components kept.
    pub components: Components,
    /// Remove dead ends repeatedly (keep the 2-core).
    pub prune_dead_ends: bool,
    /// OSMnx's great-circle edge lengths instead of local-frame polylines.
    pub osmnx_lengths: bool,
}

impl Default for MapOptions {
    fn default() -> Self {
        Self {
            profile: "drive".into(),
            consolidate_m: None,
            densify_m: None,
            components: Components::Largest,
            prune_dead_ends: false,
            osmnx_lengths: false,
        }
    }
}

/// A map to open: what and how.
#[derive(Debug, Clone, PartialEq)]
pub struct MapInput {
    /// The file and crop.
    pub spec: MapSpec,
    /// The build options.
    pub options: MapOptions,
}

/// A road graph with what building it dropped and merged.
#[derive(Debug, Clone)]
pub struct LoadedMap {
    /// The graph.
    pub graph: RoadGraph,
    /// What was dropped and merged.
    pub report: BuildReport,
}

impl MapInput {
    /// A map with the default options.
    pub fn new(spec: MapSpec) -> Self {
        Self {
            spec,
            options: MapOptions::default(),
        }
    }

    /// The `roadgraph` build options these describe (checked).
    pub fn build_options(&self) -> Result<BuildOptions> {
        let o = &self.options;
        let profile = roadgraph::Profile::parse(&o.profile)
            .with_context(|| format!("reading the road profile `{}`", o.profile))?;
        if let Some(c) = o.consolidate_m {
            if !(c.is_finite() && c >= 0.0) {
                return Err(Error::option(
                    "--consolidate",
                    format!("must be a finite distance ≥ 0 m, got {c}"),
                ));
            }
        }
        if let Some(d) = o.densify_m {
            if !(d.is_finite() && d > 0.0) {
                return Err(Error::option(
                    "--densify",
                    format!("must be a finite distance > 0 m, got {d}"),
                ));
            }
        }
        let mut opts = BuildOptions::with_profile(profile);
        opts.largest_component = o.components == Components::Largest;
        opts.consolidate_m = o.consolidate_m;
        opts.densify_m = o.densify_m;
        opts.prune_dead_ends = o.prune_dead_ends;
        opts.osmnx_lengths = o.osmnx_lengths;
        opts.bbox = self.spec.bbox;
        Ok(opts)
    }

    /// Load and build the graph; errors name the file.
    pub fn load(&self) -> Result<LoadedMap> {
        let opts = self.build_options()?;
        let file = &self.spec.file;
        let (graph, report) = if let Some(city) = self.synthetic()? {
            let xml = roadgraph::synthetic::generate_osm_xml(&city)?;
            roadgraph::load_bytes(xml.as_bytes(), file, roadgraph::io::Format::OsmXml, &opts)
                .with_context(|| format!("building the synthetic city {}", file.display()))?
        } else {
            roadgraph::load_with_report(file, &opts)
                .with_context(|| format!("loading the graph from {}", file.display()))?
        };
        Ok(LoadedMap { graph, report })
    }

    /// The OSM features (buildings, trees, areas, barriers) of the map in the frame of
    /// `graph` (built from this input), for the sensor front end's 3-D world; `None` for
    /// formats without them (GeoJSON, CSV).
    pub fn features(
        &self,
        graph: &RoadGraph,
    ) -> Result<Option<roadgraph::osm::features::OsmFeatures>> {
        use roadgraph::io::Format;
        use roadgraph::osm::features;
        let file = &self.spec.file;
        if let Some(city) = self.synthetic()? {
            let xml = roadgraph::synthetic::generate_osm_xml(&city)?;
            let f = features::read_bytes(xml.as_bytes(), file, Format::OsmXml, &graph.projection)
                .with_context(|| format!("reading the OSM features of {}", file.display()))?;
            return Ok(Some(f));
        }
        let format = Format::detect(file)
            .with_context(|| format!("reading the OSM features of {}", file.display()))?;
        match format {
            Format::OsmXml | Format::OsmPbf => Ok(Some(
                features::read(file, format, &graph.projection)
                    .with_context(|| format!("reading the OSM features of {}", file.display()))?,
            )),
            _ => Ok(None),
        }
    }

    /// [`MapInput::load`], refusing a graph without edges.
    pub fn load_roads(&self) -> Result<LoadedMap> {
        let m = self.load()?;
        if m.graph.edges.is_empty() {
            return Err(Error::EmptyGraph {
                map: self.spec.file.display().to_string(),
                what: "edge",
            });
        }
        Ok(m)
    }

    /// The synthetic-city parameters of `synthetic:demo` or `synthetic:SEED:INTERSECTIONS`,
    /// `None` for a real file.
    pub fn synthetic(&self) -> Result<Option<roadgraph::synthetic::CityParams>> {
        let s = self.spec.file.to_string_lossy();
        let Some(spec) = s.strip_prefix("synthetic:") else {
            return Ok(None);
        };
        if spec == "demo" {
            return Ok(Some(roadgraph::synthetic::CityParams::demo()));
        }
        let bad = |reason: &str| Error::BadMapSpec {
            spec: s.to_string(),
            reason: reason.into(),
        };
        match spec.split(':').collect::<Vec<_>>().as_slice() {
            [seed, n] => {
                let seed: u64 = seed.parse().map_err(|_| bad("SEED must be an integer"))?;
                let n: usize = n
                    .parse()
                    .map_err(|_| bad("INTERSECTIONS must be an integer"))?;
                Ok(Some(roadgraph::synthetic::CityParams::sized(seed, n)))
            }
            _ => Err(bad(
                "expected synthetic:demo or synthetic:SEED:INTERSECTIONS",
            )),
        }
    }
}

/// The maps of a multi-map command (`experiment`, `predictive`): the specs parsed from
/// `FILE[@BBOX]` strings, and the build options they share (largest component, no
/// densification).
pub fn multi_map(
    maps: &[String],
    profile: String,
    consolidate_m: Option<f64>,
    prune_dead_ends: bool,
) -> Result<(Vec<MapSpec>, MapOptions)> {
    let specs = maps.iter().map(|s| s.parse()).collect::<Result<_>>()?;
    let options = MapOptions {
        profile,
        consolidate_m,
        densify_m: None,
        components: Components::Largest,
        prune_dead_ends,
        osmnx_lengths: false,
    };
    Ok((specs, options))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_spec_with_and_without_crop() {
        let m: MapSpec = "a/b.osm.pbf@1,2,3,4".parse().unwrap();
        assert_eq!(m.file, PathBuf::from("a/b.osm.pbf"));
        assert_eq!(m.bbox, Some([1.0, 2.0, 3.0, 4.0]));
        assert_eq!(m.label(), "b@1.0000,2.0000");
        assert_eq!(m.short_name(), "b");
        let m: MapSpec = "x.osm.gz".parse().unwrap();
        assert_eq!(m.bbox, None);
        assert_eq!(m.label(), "x");
    }

    #[test]
    fn bad_crops_are_bad_input() {
        for s in [
            "a.osm@1,2,3",
            "a.osm@3,2,1,4",
            "a.osm@x,2,3,4",
            "a.osm@1,2,NaN,4",
        ] {
            let e = s.parse::<MapSpec>().unwrap_err();
            assert_eq!(e.class(), crate::ErrorClass::BadInput, "{s}");
            assert!(e.to_string().contains(s), "{e}");
        }
    }

    #[test]
    fn synthetic_specs() {
        let m = MapInput::new("synthetic:3:25".parse().unwrap());
        assert!(m.synthetic().unwrap().is_some());
        let g = m.load_roads().unwrap().graph;
        assert!(!g.edges.is_empty());
        let m = MapInput::new("synthetic:x:25".parse().unwrap());
        assert!(m.synthetic().is_err());
        let mut m = MapInput::new("synthetic:demo".parse().unwrap());
        m.options.densify_m = Some(f64::NAN);
        assert!(m.build_options().is_err());
    }
}
