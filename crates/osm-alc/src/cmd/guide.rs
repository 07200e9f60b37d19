//! `osm-alc guide`: run one guidance frame on a grid image or a classified scan and write
//! every stage as PNG.

use super::{BadInput, Output};
use anyhow::Context;
use guidance::{
    BitImage, ChoiceSource, Grid, GridParams, Guidance, GuidanceParams, PointClass, Pose2, Rect,
    ScoreMethod, ThinningTable,
};
use std::path::PathBuf;

/// Arguments of `osm-alc guide`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A grid image (PNG/PGM-like grey: white = road, black = occupied, grey = unknown; or a
    /// PBM, 1 = road) or a classified scan (LAS/LAZ with ASPRS classes, or PLY with a
    /// `label` property). Grid images are centred on (0, 0).
    pub input: PathBuf,
    /// Folder for the PNG of each stage (grid, closed, opened, skeleton, hull, exits,
    /// chosen waypoint).
    #[arg(long)]
    pub out: PathBuf,
    /// Cell size of a grid image, metres.
    #[arg(long, default_value_t = 0.1)]
    pub resolution: f64,
    /// Robot position `X,Y` in metres (default: the centre of the grid).
    #[arg(long, value_parser = parse_xy)]
    pub robot: Option<[f64; 2]>,
    /// Robot heading, degrees counter-clockwise from east (90 = up in the pictures).
    #[arg(long, default_value_t = 90.0, allow_hyphen_values = true)]
    pub yaw_deg: f64,
    /// OSM waypoint `X,Y` in metres (default: 15 m ahead of the robot).
    #[arg(long, value_parser = parse_xy)]
    pub osm: Option<[f64; 2]>,
    /// Waypoint score: `released` (the authors' four terms) or `paper`.
    #[arg(long, default_value = "released")]
    pub score: String,
    /// Closing footprint side, pixels.
    #[arg(long, default_value_t = 4)]
    pub close: usize,
    /// Opening footprint side, pixels.
    #[arg(long, default_value_t = 5)]
    pub open: usize,
    /// Thinning table: `skimage` (pixel-exact with scikit-image) or `paper`.
    #[arg(long, default_value = "skimage")]
    pub thinning: String,
}

fn parse_xy(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("`{s}`: {e} (want X,Y in metres)"))?;
    match v.as_slice() {
        [x, y] if x.is_finite() && y.is_finite() => Ok([*x, *y]),
        _ => Err(format!("`{s}`: want two finite numbers X,Y")),
    }
}

#[derive(serde::Serialize)]
struct Report {
    input: String,
    out: String,
    grid_cells: usize,
    road_cells: usize,
    robot: [f64; 3],
    osm_waypoint: [f64; 2],
    waypoint: [f64; 2],
    source: ChoiceSource,
    reason: Option<String>,
    exits: Vec<[f64; 2]>,
    files: Vec<String>,
}

fn load_grid(args: &Args) -> anyhow::Result<Grid> {
    let path = &args.input;
    let name = path.display().to_string();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if !(args.resolution.is_finite() && args.resolution > 0.0) {
        return Err(BadInput(format!("--resolution must be > 0, got {}", args.resolution)).into());
    }
    match ext.as_str() {
        "pbm" => {
            let img = BitImage::read_pbm(path)?;
            let gray = img.to_gray();
            let g = Grid::from_gray(&gray, args.resolution, [0.0, 0.0])
                .with_context(|| format!("{name}: building the grid"))?;
            Ok(g)
        }
        "png" | "pgm" | "jpg" | "jpeg" | "bmp" => {
            let img = image::open(path)
                .map_err(|e| BadInput(format!("{name}: cannot read image: {e}")))?
                .to_luma8();
            Ok(Grid::from_gray(&img, args.resolution, [0.0, 0.0])
                .with_context(|| format!("{name}: building the grid"))?)
        }
        _ => {
            let cloud = terrain::cloud::read_any(path)?;
            let labels = cloud.labels.as_ref().ok_or_else(|| {
                BadInput(format!(
                    "{name}: the scan has no per-point labels (LAS classes or a PLY `label`); classify it first"
                ))
            })?;
            let n = cloud.points.len() as f64;
            let cx = cloud.points.iter().map(|p| p.x).sum::<f64>() / n;
            let cy = cloud.points.iter().map(|p| p.y).sum::<f64>() / n;
            let center = args.robot.unwrap_or([cx, cy]);
            let params = GridParams {
                resolution_m: args.resolution,
                ..GridParams::default()
            };
            let mut g = Grid::new(params, center)?;
            g.insert_all(
                cloud
                    .points
                    .iter()
                    .zip(labels)
                    .map(|(p, &l)| ([p.x, p.y], PointClass::from(l))),
            );
            Ok(g)
        }
    }
}

/// Run `osm-alc guide`.
pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let score = ScoreMethod::from_name(&args.score).ok_or_else(|| {
        BadInput(format!(
            "--score must be `released` or `paper`, got `{}`",
            args.score
        ))
    })?;
    let thinning = match args.thinning.as_str() {
        "skimage" => ThinningTable::ScikitImage,
        "paper" => ThinningTable::Paper,
        t => {
            return Err(BadInput(format!(
                "--thinning must be `skimage` or `paper`, got `{t}`"
            ))
            .into())
        }
    };
    // Before any work: no picture may overwrite the input, and the folder must be ours.
    let pngs: Vec<PathBuf> = guidance::render::STAGES
        .iter()
        .map(|n| args.out.join(format!("{n}.png")))
        .collect();
    ::outputs::refuse_same_file(&[&args.input], &pngs)?;
    let mut dir = ::outputs::OutDir::create(
        &args.out,
        ::outputs::RunInfo::this_process(None),
        &[args.input.as_path()],
    )?;
    let grid = load_grid(&args)?;
    let o = grid.origin_m();
    let half = grid.side_cells() as f64 * grid.params().resolution_m / 2.0;
    let center = [o[0] + half, o[1] + half];
    let rxy = args.robot.unwrap_or(center);
    let yaw = args.yaw_deg.to_radians();
    let robot = Pose2::new(rxy[0], rxy[1], yaw);
    let osm = args
        .osm
        .unwrap_or([rxy[0] + 15.0 * yaw.cos(), rxy[1] + 15.0 * yaw.sin()]);
    let params = GuidanceParams {
        close: Rect::square(args.close),
        open: Rect::square(args.open),
        thinning,
        score,
        ..GuidanceParams::default()
    };
    let mut g = Guidance::new(params);
    let (choice, stages) = g.step_with_stages(&grid, robot, osm, 0.0);
    // Rejected frames still get their pictures (the stages run on whatever road there is).
    let stages = stages.unwrap_or_else(|| g.stages(grid.road_image()));
    let pics = guidance::render::render(&grid, &stages, &choice, robot, osm);
    let files = guidance::render::write_pngs(&args.out, &pics)
        .with_context(|| format!("writing the stage pictures to {}", args.out.display()))?;
    for n in guidance::render::STAGES {
        dir.record(&format!("{n}.png"))?;
    }
    dir.finish()?;
    let report = Report {
        input: args.input.display().to_string(),
        out: args.out.display().to_string(),
        grid_cells: grid.side_cells(),
        road_cells: stages.road.count_ones(),
        robot: [robot.x_m, robot.y_m, robot.yaw_rad],
        osm_waypoint: osm,
        waypoint: choice.waypoint,
        source: choice.source,
        reason: choice.reason.clone(),
        exits: choice.frame_exits.clone(),
        files: files.iter().map(|p| p.display().to_string()).collect(),
    };
    out.emit(&report, || {
        let mut s = format!(
            "{}: {}×{} grid, {} road cells, {} exits\nrobot ({:.1}, {:.1}) heading {:.0}°, OSM waypoint ({:.1}, {:.1})\n",
            report.input,
            report.grid_cells,
            report.grid_cells,
            report.road_cells,
            report.exits.len(),
            rxy[0],
            rxy[1],
            args.yaw_deg,
            osm[0],
            osm[1]
        );
        match &choice.reason {
            None => s += &format!(
                "chosen waypoint ({:.1}, {:.1}) from an exit\n",
                choice.waypoint[0], choice.waypoint[1]
            ),
            Some(r) => s += &format!("kept the OSM waypoint: {r}\n"),
        }
        s += &format!("wrote {} pictures to {}", report.files.len(), report.out);
        s
    })
}
