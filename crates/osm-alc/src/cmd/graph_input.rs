//! The graph-input arguments shared by every command that takes a map.

use std::path::PathBuf;

/// A road graph from a file, with the build options (flattened into each command's args).
#[derive(clap::Args, Debug, Clone)]
pub struct GraphInput {
    /// Map file: .osm, .osm.gz, .osm.bz2, .osm.pbf, .geojson (ours or Nav2), an `*_edges.csv`
    /// edge list, or `synthetic:demo` / `synthetic:SEED:INTERSECTIONS` for the built-in city.
    pub file: PathBuf,
    /// Road profile for OSM input: drive, walk, all, or a TOML rules file.
    #[arg(long, default_value = "drive")]
    pub profile: String,
    /// Crop to MIN_LON,MIN_LAT,MAX_LON,MAX_LAT (degrees) before building.
    #[arg(long, value_delimiter = ',', num_args = 1, allow_hyphen_values = true)]
    pub bbox: Option<Vec<f64>>,
    /// Merge intersections closer than this many metres (single linkage; see docs/roadgraph.md).
    #[arg(long)]
    pub consolidate: Option<f64>,
    /// Split edges into pieces of at most this many metres.
    #[arg(long)]
    pub densify: Option<f64>,
    /// Keep every connected component instead of only the largest.
    #[arg(long)]
    pub all_components: bool,
    /// Remove dead ends repeatedly (keep the 2-core), e.g. the stubs a --bbox crop leaves
    /// where roads leave the box. Applied before --densify.
    #[arg(long)]
    pub prune_dead_ends: bool,
}

impl GraphInput {
    /// The build options these arguments describe.
    pub fn options(&self) -> anyhow::Result<roadgraph::BuildOptions> {
        use anyhow::Context;
        let profile = roadgraph::Profile::parse(&self.profile)
            .with_context(|| format!("reading the road profile `{}`", self.profile))?;
        let mut opts = roadgraph::BuildOptions::with_profile(profile);
        opts.largest_component = !self.all_components;
        opts.consolidate_m = self.consolidate;
        opts.densify_m = self.densify;
        opts.prune_dead_ends = self.prune_dead_ends;
        if let Some(b) = &self.bbox {
            let [w, s, e, n] = <[f64; 4]>::try_from(b.as_slice()).map_err(|_| {
                super::BadInput("--bbox takes four numbers: MIN_LON,MIN_LAT,MAX_LON,MAX_LAT".into())
            })?;
            if !(w < e && s < n && w >= -180.0 && e <= 180.0 && s >= -90.0 && n <= 90.0) {
                return Err(super::BadInput(format!(
                    "--bbox {w},{s},{e},{n} is not MIN_LON,MIN_LAT,MAX_LON,MAX_LAT in degrees with min < max"
                ))
                .into());
            }
            opts.bbox = Some([w, s, e, n]);
        }
        Ok(opts)
    }

    /// Load and build the graph, with the file named in any error.
    pub fn load(&self) -> anyhow::Result<roadgraph::RoadGraph> {
        self.load_with_report().map(|(g, _)| g)
    }

    /// [`GraphInput::load`], also returning what was dropped and merged.
    pub fn load_with_report(
        &self,
    ) -> anyhow::Result<(roadgraph::RoadGraph, roadgraph::BuildReport)> {
        self.load_with_options(&self.options()?)
    }

    /// Load with explicit build options (e.g. [`GraphInput::options`] adjusted by a command).
    pub fn load_with_options(
        &self,
        opts: &roadgraph::BuildOptions,
    ) -> anyhow::Result<(roadgraph::RoadGraph, roadgraph::BuildReport)> {
        use anyhow::Context;
        if let Some(city) = self.synthetic()? {
            let xml = roadgraph::synthetic::generate_osm_xml(&city)?;
            return roadgraph::load_bytes(
                xml.as_bytes(),
                &self.file,
                roadgraph::io::Format::OsmXml,
                opts,
            )
            .with_context(|| format!("building the synthetic city {}", self.file.display()));
        }
        roadgraph::load_with_report(&self.file, opts)
            .with_context(|| format!("loading the graph from {}", self.file.display()))
    }

    /// The synthetic-city parameters when the file is `synthetic:demo` or
    /// `synthetic:SEED:INTERSECTIONS`, `None` for a real file.
    pub fn synthetic(&self) -> anyhow::Result<Option<roadgraph::synthetic::CityParams>> {
        let s = self.file.to_string_lossy();
        let Some(spec) = s.strip_prefix("synthetic:") else {
            return Ok(None);
        };
        if spec == "demo" {
            return Ok(Some(roadgraph::synthetic::CityParams::demo()));
        }
        let parts: Vec<&str> = spec.split(':').collect();
        match parts.as_slice() {
            [seed, n] => {
                let seed: u64 = seed
                    .parse()
                    .map_err(|_| super::BadInput(format!("`{s}`: SEED must be an integer")))?;
                let n: usize = n.parse().map_err(|_| {
                    super::BadInput(format!("`{s}`: INTERSECTIONS must be an integer"))
                })?;
                Ok(Some(roadgraph::synthetic::CityParams::sized(seed, n)))
            }
            _ => Err(super::BadInput(format!(
                "`{s}`: expected synthetic:demo or synthetic:SEED:INTERSECTIONS"
            ))
            .into()),
        }
    }
}
