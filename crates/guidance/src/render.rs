//! Pictures of every stage of a frame, so a person can see why a waypoint was chosen.
//!
//! Colours: road white, occupied black, unknown grey; skeleton blue, its largest component
//! red, hull green, exits orange circles, robot cyan (with a heading tick), OSM waypoint
//! magenta cross, chosen waypoint yellow disc. Row 0 of every picture is north.

use crate::bitimage::BitImage;
use crate::grid::Grid;
use crate::pipeline::{Pose2, Stages, WaypointChoice};
use crate::{Error, Result};
use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_circle_mut, draw_hollow_circle_mut, draw_line_segment_mut};
use std::path::{Path, PathBuf};

const ROAD: Rgb<u8> = Rgb([255, 255, 255]);
const SKEL: Rgb<u8> = Rgb([40, 90, 255]);
const COMP: Rgb<u8> = Rgb([230, 20, 20]);
const HULL: Rgb<u8> = Rgb([0, 170, 0]);
const EXIT: Rgb<u8> = Rgb([255, 140, 0]);
const ROBOT: Rgb<u8> = Rgb([0, 200, 220]);
const OSM: Rgb<u8> = Rgb([220, 0, 220]);
const CHOSEN: Rgb<u8> = Rgb([240, 220, 0]);

fn binary(img: &BitImage) -> RgbImage {
    RgbImage::from_fn(img.width() as u32, img.height() as u32, |x, y| {
        if img.get(y as usize, x as usize) {
            ROAD
        } else {
            Rgb([0, 0, 0])
        }
    })
}

fn dimmed(img: &BitImage) -> RgbImage {
    RgbImage::from_fn(img.width() as u32, img.height() as u32, |x, y| {
        if img.get(y as usize, x as usize) {
            Rgb([90, 90, 90])
        } else {
            Rgb([0, 0, 0])
        }
    })
}

fn paint(canvas: &mut RgbImage, img: &BitImage, c: Rgb<u8>) {
    for (r, col) in img.ones() {
        canvas.put_pixel(col as u32, r as u32, c);
    }
}

fn hull_lines(canvas: &mut RgbImage, hull: &[(usize, usize)]) {
    for i in 0..hull.len() {
        let a = hull[i];
        let b = hull[(i + 1) % hull.len()];
        draw_line_segment_mut(
            canvas,
            (a.1 as f32, a.0 as f32),
            (b.1 as f32, b.0 as f32),
            HULL,
        );
    }
}

/// Pixel (col, row) of a world point, possibly outside the picture.
fn px(grid: &Grid, p: [f64; 2]) -> (i32, i32) {
    let o = grid.origin_m();
    let res = grid.params().resolution_m;
    let n = grid.side_cells() as f64;
    (
        ((p[0] - o[0]) / res).floor() as i32,
        (n - (p[1] - o[1]) / res).floor() as i32,
    )
}

fn marker_radius(grid: &Grid) -> i32 {
    (grid.side_cells() as i32 / 60).max(3)
}

/// The seven pictures of a frame, named `01_grid` … `07_waypoint`.
pub fn render(
    grid: &Grid,
    stages: &Stages,
    choice: &WaypointChoice,
    robot: Pose2,
    osm: [f64; 2],
) -> Vec<(&'static str, RgbImage)> {
    let rad = marker_radius(grid);
    let g = grid.to_gray();
    let grid_rgb = RgbImage::from_fn(g.width(), g.height(), |x, y| {
        let v = g.get_pixel(x, y).0[0];
        Rgb([v, v, v])
    });
    let mut skel = dimmed(&stages.opened);
    paint(&mut skel, &stages.skeleton, SKEL);
    paint(&mut skel, &stages.component, COMP);
    let mut hull = dimmed(&stages.opened);
    paint(&mut hull, &stages.component, COMP);
    hull_lines(&mut hull, &stages.hull);
    let mut exits = hull.clone();
    for &(r, c) in &stages.hull {
        draw_hollow_circle_mut(&mut exits, (c as i32, r as i32), rad, EXIT);
        draw_hollow_circle_mut(&mut exits, (c as i32, r as i32), rad + 1, EXIT);
    }
    let mut way = grid_rgb.clone();
    paint(&mut way, &stages.component, COMP);
    hull_lines(&mut way, &stages.hull);
    for &e in &choice.frame_exits {
        draw_hollow_circle_mut(&mut way, px(grid, e), rad, EXIT);
    }
    let rp = px(grid, [robot.x_m, robot.y_m]);
    let tip = px(
        grid,
        [
            robot.x_m + 3.0 * robot.yaw_rad.cos(),
            robot.y_m + 3.0 * robot.yaw_rad.sin(),
        ],
    );
    draw_filled_circle_mut(&mut way, rp, rad, ROBOT);
    draw_line_segment_mut(
        &mut way,
        (rp.0 as f32, rp.1 as f32),
        (tip.0 as f32, tip.1 as f32),
        ROBOT,
    );
    let op = px(grid, osm);
    let d = rad + 2;
    for k in -1..=1 {
        draw_line_segment_mut(
            &mut way,
            ((op.0 - d) as f32, (op.1 - d + k) as f32),
            ((op.0 + d) as f32, (op.1 + d + k) as f32),
            OSM,
        );
        draw_line_segment_mut(
            &mut way,
            ((op.0 - d) as f32, (op.1 + d + k) as f32),
            ((op.0 + d) as f32, (op.1 - d + k) as f32),
            OSM,
        );
    }
    let cp = px(grid, choice.waypoint);
    draw_line_segment_mut(
        &mut way,
        (rp.0 as f32, rp.1 as f32),
        (cp.0 as f32, cp.1 as f32),
        CHOSEN,
    );
    draw_filled_circle_mut(&mut way, cp, rad, CHOSEN);
    vec![
        ("01_grid", grid_rgb),
        ("02_closed", binary(&stages.closed)),
        ("03_opened", binary(&stages.opened)),
        ("04_skeleton", skel),
        ("05_hull", hull),
        ("06_exits", exits),
        ("07_waypoint", way),
    ]
}

/// Write the pictures of [`render`] as PNG files in `dir` (created if needed); returns
/// the paths written.
pub fn write_pngs<N: AsRef<str>>(dir: &Path, pictures: &[(N, RgbImage)]) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::Io {
        path: dir.display().to_string(),
        source: e,
    })?;
    let mut out = Vec::new();
    for (name, img) in pictures {
        let path = dir.join(format!("{}.png", name.as_ref()));
        img.save(&path).map_err(|e| Error::Io {
            path: path.display().to_string(),
            source: std::io::Error::other(e.to_string()),
        })?;
        out.push(path);
    }
    Ok(out)
}

/// Render a frame ([`render`]) and write its pictures into `dir` as `{prefix}{name}.png`.
pub fn write_frame(
    dir: &Path,
    prefix: &str,
    grid: &Grid,
    stages: &Stages,
    choice: &WaypointChoice,
    robot: Pose2,
    osm: [f64; 2],
) -> Result<Vec<PathBuf>> {
    let pics = render(grid, stages, choice, robot, osm);
    let named: Vec<(String, RgbImage)> = pics
        .into_iter()
        .map(|(n, im)| (format!("{prefix}{n}"), im))
        .collect();
    write_pngs(dir, &named)
}
