//! Ray casting against analytic scenes: ranges must match the closed forms.

use super::*;
use proptest::prelude::*;
use world3d::{Primitive, SceneBuilder};

fn flat(fill: Material) -> SceneBuilder {
    SceneBuilder::new([-100.0, -100.0, 100.0, 100.0], 0.25, fill).unwrap()
}

fn down_ray(el_deg: f32, az_deg: f32) -> [f32; 3] {
    let (el, az) = (el_deg.to_radians(), az_deg.to_radians());
    [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()]
}

#[test]
fn a_plane_gives_h_over_sin_elevation() {
    let w = flat(Material::Road).build();
    let g = Grid::new(&w, 2.0);
    let h = 1.73f32;
    for el in [-1.0f32, -2.0, -5.0, -8.83, -15.0, -24.33, -60.0] {
        for az in [0.0f32, 33.0, 90.0, 181.0, 275.0] {
            let d = down_ray(el, az);
            let hit = g.cast([3.0, -7.0, h], d, 1e-3, 500.0).unwrap();
            let expect = h / (-el.to_radians()).sin();
            assert!(
                (hit.t_m - expect).abs() < 1e-3 * expect,
                "el {el} az {az}: {} vs {expect}",
                hit.t_m
            );
            assert_eq!(hit.material, Material::Road);
            assert_eq!(hit.normal, [0.0, 0.0, 1.0]);
        }
    }
    // Upward and horizontal rays miss.
    assert!(g
        .cast([0.0, 0.0, h], down_ray(0.0, 10.0), 1e-3, 500.0)
        .is_none());
    assert!(g
        .cast([0.0, 0.0, h], down_ray(10.0, 10.0), 1e-3, 500.0)
        .is_none());
}

#[test]
fn grass_returns_lie_in_its_loose_layer_and_road_stays_exact() {
    let h = KITTI_SENSOR_HEIGHT_M;
    let pose = SensorPose {
        position_m: [0.0, 0.0, h],
        yaw_rad: 0.0,
    };
    let noise = Noise {
        range_sigma_m: 0.0,
        dropout: 0.0,
        dropout_at_max_range: 0.0,
        ..Noise::default()
    };
    let grass = flat(Material::Grass).build();
    let s = Lidar::new(&grass, Pattern::kitti_hdl64e(), noise).scan(&pose, 0, 5);
    let top = Material::Grass.roughness_m();
    let heights: Vec<f32> = s.points.iter().map(|p| p[2] + h as f32).collect();
    assert!(heights.iter().all(|&z| (-1e-3..=top + 1e-3).contains(&z)));
    let mean = heights.iter().sum::<f32>() / heights.len() as f32;
    assert!((mean - top / 2.0).abs() < 0.01, "mean height {mean}");
    let road = flat(Material::Road).build();
    let s = Lidar::new(&road, Pattern::kitti_hdl64e(), noise).scan(&pose, 0, 5);
    assert!(s.points.iter().all(|p| (p[2] + h as f32).abs() < 1e-3));
}

#[test]
fn a_box_gives_the_face_distance_and_its_roof() {
    let mut b = flat(Material::Road);
    b.aabb([10.0, -5.0, 14.0, 5.0], 0.0, 3.0, Material::Building);
    let w = b.build();
    let g = Grid::new(&w, 2.0);
    let o = [0.0f32, 0.0, 1.0];
    // Straight at the face x = 10.
    let hit = g.cast(o, [1.0, 0.0, 0.0], 1e-3, 100.0).unwrap();
    assert!((hit.t_m - 10.0).abs() < 1e-4, "{}", hit.t_m);
    assert_eq!(hit.material, Material::Building);
    assert_eq!(hit.normal, [-1.0, 0.0, 0.0]);
    // Oblique in azimuth: x = 10 at t = 10 / cos(az) if |y| < 5 there.
    for az in [-20.0f32, -5.0, 12.0, 25.0] {
        let d = down_ray(0.0, az);
        let hit = g.cast(o, d, 1e-3, 100.0).unwrap();
        let expect = 10.0 / az.to_radians().cos();
        assert!(
            (hit.t_m - expect).abs() < 1e-3,
            "az {az}: {} vs {expect}",
            hit.t_m
        );
    }
    // Above the box: a ray from above hits the roof at z = 3.
    let hit = g
        .cast([12.0, 0.0, 10.0], [0.0, 0.0, -1.0], 1e-3, 100.0)
        .unwrap();
    assert!((hit.t_m - 7.0).abs() < 1e-4);
    // Over the front edge, down onto the roof (z = 3 reached at x ≈ 12.9 < 14).
    let d = down_ray(-4.0, 0.0);
    let hit = g.cast([0.0, 0.0, 3.9], d, 1e-3, 200.0).unwrap();
    let expect = 0.9 / 4.0f32.to_radians().sin();
    assert!((hit.t_m - expect).abs() < 1e-3, "{} vs {expect}", hit.t_m);
    // Shallower: over the whole box, onto the ground beyond the raster (outside material).
    let d = down_ray(-2.0, 0.0);
    let hit = g.cast([0.0, 0.0, 3.9], d, 1e-3, 300.0).unwrap();
    let expect = 3.9 / 2.0f32.to_radians().sin();
    assert!(
        (hit.t_m - expect).abs() < 1e-2 * expect,
        "{} vs {expect}",
        hit.t_m
    );
}

#[test]
fn cylinders_spheres_and_kerbs_match_closed_forms() {
    let mut b = flat(Material::Road);
    b.push(Primitive::Cylinder {
        center: [10.0, 0.0],
        radius_m: 0.5,
        z0_m: 0.0,
        z1_m: 3.0,
        material: Material::Trunk,
    });
    b.push(Primitive::Sphere {
        center: [0.0, 20.0, 2.0],
        radius_m: 2.0,
        material: Material::Canopy,
    });
    // A sidewalk band for y < -6 (kerb at y = -6).
    b.ground_mut().paint_ring(
        &[
            [-100.0, -100.0],
            [100.0, -100.0],
            [100.0, -6.0],
            [-100.0, -6.0],
            [-100.0, -100.0],
        ],
        Material::Sidewalk,
        &[],
    );
    let w = b.build();
    let g = Grid::new(&w, 2.0);
    let o = [0.0f32, 0.0, 1.0];
    let hit = g.cast(o, [1.0, 0.0, 0.0], 1e-3, 100.0).unwrap();
    assert!((hit.t_m - 9.5).abs() < 1e-4 && hit.material == Material::Trunk);
    let hit = g
        .cast([0.0, 0.0, 2.0], [0.0, 1.0, 0.0], 1e-3, 100.0)
        .unwrap();
    assert!((hit.t_m - 18.0).abs() < 1e-4 && hit.material == Material::Canopy);
    // Towards the sidewalk: the top at 0.12 m or the kerb face at y = -6.
    let d = down_ray(-10.0, -90.0);
    let hit = g.cast([0.0, 0.0, 1.73], d, 1e-3, 100.0).unwrap();
    let t_top = (1.73 - 0.12) / 10.0f32.to_radians().sin();
    let t_face = 6.0 / 10.0f32.to_radians().cos();
    let z_face = 1.73 - t_face * 10.0f32.to_radians().sin();
    let expect = if z_face > 0.12 { t_top } else { t_face };
    assert!((hit.t_m - expect).abs() < 2e-2, "{} vs {expect}", hit.t_m);
    // A steep ray reaches the road at 0 before the kerb.
    let d = down_ray(-30.0, -90.0);
    let hit = g.cast([0.0, 0.0, 1.73], d, 1e-3, 100.0).unwrap();
    assert_eq!(hit.material, Material::Road);
    // A shallow ray towards the kerb: hits the kerb face (z at y = -6 below 0.12).
    let d = down_ray(-15.5, -90.0);
    let hit = g.cast([0.0, 0.0, 1.73], d, 1e-3, 100.0).unwrap();
    assert_eq!(hit.material, Material::Kerb, "{hit:?}");
    assert!((hit.t_m * d[1].abs() - 6.0).abs() < 0.3);
}

#[test]
fn kitti_pattern_has_64_rings_and_the_table_geometry() {
    let rays = Pattern::kitti_hdl64e().rays(0);
    assert_eq!(rays.len(), 128_000);
    assert!((HDL64E_ELEVATIONS_DEG[0] - 2.0).abs() < 1e-12);
    assert!((HDL64E_ELEVATIONS_DEG[63] + 24.33).abs() < 1e-9);
    let max_ring = rays.iter().map(|r| r.1).max().unwrap();
    assert_eq!(max_ring, 63);
    let livox0 = Pattern::livox_mid360().rays(0);
    let livox1 = Pattern::livox_mid360().rays(1);
    assert_eq!(livox0.len(), 20_000);
    assert_ne!(livox0[0].0, livox1[0].0, "the pattern must not repeat");
    for (d, _) in &livox0 {
        let el = d[2].asin().to_degrees();
        assert!((-7.01..=52.01).contains(&el), "{el}");
    }
}

#[test]
fn scans_are_labelled_reproducible_and_noisy() {
    let mut b = flat(Material::Road);
    b.aabb([10.0, -50.0, 20.0, 50.0], 0.0, 8.0, Material::Building);
    b.ground_mut().paint_ring(
        &[
            [-100.0, -100.0],
            [0.0, -100.0],
            [0.0, 100.0],
            [-100.0, 100.0],
            [-100.0, -100.0],
        ],
        Material::Grass,
        &[],
    );
    let w = b.build();
    let lidar = Lidar::new(&w, Pattern::kitti_hdl64e(), Noise::default());
    let pose = SensorPose {
        position_m: [0.0, 0.0, KITTI_SENSOR_HEIGHT_M],
        yaw_rad: 0.0,
    };
    let s1 = lidar.scan(&pose, 0, 7);
    let s2 = lidar.scan(&pose, 0, 7);
    assert_eq!(s1, s2);
    let s3 = lidar.scan(&pose, 0, 8);
    assert_ne!(s1.points, s3.points);
    for l in Label::ALL {
        assert!(s1.label.contains(&l), "no {l:?} point");
    }
    // Every building point lies on the face x = 10 (±noise) or behind it.
    for (p, m) in s1.points.iter().zip(&s1.material) {
        if *m == Material::Building {
            assert!(p[0] > 9.9, "{p:?}");
        }
    }
    assert!(s1.len() > 100_000 && s1.len() < s1.rays);
}

proptest! {
    /// A ray from anywhere above the plane, pointing down, lands at h / sin(-el).
    #[test]
    fn plane_range_is_exact_everywhere(x in -80.0f32..80.0, y in -80.0f32..80.0,
                                       h in 0.5f32..5.0, el in -80.0f32..-1.0, az in 0.0f32..360.0) {
        let w = flat(Material::Terrain).build();
        let g = Grid::new(&w, 2.0);
        let d = down_ray(el, az);
        let expect = h / (-el.to_radians()).sin();
        let hit = g.cast([x, y, h], d, 1e-3, 1e4).unwrap();
        prop_assert!((hit.t_m - expect).abs() < 2e-3 * expect.max(1.0));
    }
}

/// A ground of patches: sidewalk bands (raised), grass and water squares, on a road, with a
/// box and a post standing on it.
fn patchwork() -> world3d::World3d {
    let mut b = flat(Material::Road);
    let square =
        |x: f64, y: f64, s: f64| vec![[x, y], [x + s, y], [x + s, y + s], [x, y + s], [x, y]];
    b.ground_mut()
        .paint_ring(&square(-30.0, -30.0, 25.0), Material::Grass, &[]);
    b.ground_mut()
        .paint_ring(&square(5.3, -12.1, 9.7), Material::Water, &[]);
    b.ground_mut()
        .paint_ring(&square(-20.0, 4.0, 14.0), Material::Sidewalk, &[]);
    b.ground_mut()
        .paint_ring(&square(8.1, 9.9, 3.1), Material::Sidewalk, &[]);
    box_and_post(&mut b);
    b.build()
}

/// A 4 × 5 × 6 m box and a post of radius 0.3 m, 4 m tall.
fn box_and_post(b: &mut SceneBuilder) {
    b.aabb([12.0, -3.0, 16.0, 2.0], 0.0, 6.0, Material::Building);
    b.push(Primitive::Cylinder {
        center: [-4.0, -2.0],
        radius_m: 0.3,
        z0_m: 0.0,
        z1_m: 4.0,
        material: Material::Trunk,
    });
}

#[test]
fn the_uniform_ground_shortcut_gives_the_cell_walks_hits() {
    // Every HDL-64E ray from a few poses over the patchwork, against the walk.
    let w = patchwork();
    let g = Grid::new(&w, GRID_CELL_M);
    let rays = Pattern::kitti_hdl64e().rays(0);
    for (o, yaw) in [
        ([0.0f32, 0.0, 1.73], 0.0f32),
        ([-8.1, -7.7, 1.73], 0.7),
        ([9.0, 11.0, 2.2], 2.0),
    ] {
        let (s, c) = yaw.sin_cos();
        for &(ds, _) in &rays {
            let d = [c * ds[0] - s * ds[1], s * ds[0] + c * ds[1], ds[2]];
            assert_eq!(
                g.cast(o, d, 1e-3, 120.0),
                g.cast_walking(o, d, 1e-3, 120.0),
                "{o:?} {d:?}"
            );
        }
    }
}

proptest! {
    /// Anywhere over the patchwork, in any downward direction, the shortcut and the walk agree
    /// to the bit.
    #[test]
    fn the_uniform_ground_shortcut_agrees_everywhere(x in -60.0f32..60.0, y in -60.0f32..60.0,
                                       h in 0.2f32..4.0, el in -89.0f32..-0.2, az in 0.0f32..360.0,
                                       t_max in 1.0f32..150.0) {
        let w = patchwork();
        let g = Grid::new(&w, GRID_CELL_M);
        let d = down_ray(el, az);
        prop_assert_eq!(g.cast([x, y, h], d, 1e-3, t_max), g.cast_walking([x, y, h], d, 1e-3, t_max));
    }
}

#[test]
fn the_uniform_ground_shortcut_matches_the_walk_in_a_city() {
    // The procedural street furniture of a synthetic grid city: carriageways, sidewalks,
    // lawns, buildings, trees; every HDL-64E ray from poses along the roads.
    let (graph, w) = grid_city();
    let g = Grid::new(&w, GRID_CELL_M);
    let rays = Pattern::kitti_hdl64e().rays(0);
    let mut differ = 0usize;
    for (i, e) in graph.edges.iter().enumerate().take(6) {
        let p = e.geometry[e.geometry.len() / 2];
        let o = [p[0] as f32 + 0.37, p[1] as f32 - 0.21, 1.73];
        let (s, c) = (0.4 * i as f32).sin_cos();
        for &(ds, _) in &rays {
            let d = [c * ds[0] - s * ds[1], s * ds[0] + c * ds[1], ds[2]];
            differ += usize::from(g.cast(o, d, 1e-3, 120.0) != g.cast_walking(o, d, 1e-3, 120.0));
        }
    }
    assert_eq!(differ, 0);
}

/// The hits of every HDL-64E column from `o` at heading `yaw` in `g`, by
/// [`Grid::cast_column`] and ray by ray; returns the number of rays whose hits differ.
fn column_vs_rays(g: &Grid, o: [f32; 3], yaw: f32) -> usize {
    let rays = Pattern::kitti_hdl64e().rays(0);
    let order = column_order(&Pattern::kitti_hdl64e()).unwrap();
    let (s, c) = yaw.sin_cos();
    let mut scratch = grid::ColumnScratch::default();
    let mut differ = 0;
    for chunk in rays.chunks(64) {
        let dirs: Vec<[f32; 3]> = chunk
            .iter()
            .map(|&(ds, _)| [c * ds[0] - s * ds[1], s * ds[0] + c * ds[1], ds[2]])
            .collect();
        let mut hits = vec![None; 64];
        g.cast_column(o, &dirs, &order, 1e-3, 120.0, &mut scratch, &mut hits);
        for (d, h) in dirs.iter().zip(&hits) {
            let want = g.cast(o, *d, 1e-3, 120.0);
            if *h != want {
                differ += 1;
                eprintln!("{o:?} {d:?}: column {h:?}, ray {want:?}");
            }
        }
    }
    differ
}

/// A synthetic 3 × 3 grid city (60 m blocks) and its world with procedural furniture.
fn grid_city() -> (roadgraph::RoadGraph, world3d::World3d) {
    let graph = roadgraph::synthetic::grid(3, 3, 60.0);
    let w = world3d::from_osm(
        &graph,
        &Default::default(),
        &world3d::WorldParams::default(),
        3,
        &|p| p,
    )
    .unwrap();
    (graph, w)
}

#[test]
fn columns_give_the_rays_hits_in_a_city() {
    let (graph, w) = grid_city();
    let g = Grid::new(&w, GRID_CELL_M);
    let mut differ = 0;
    for (i, e) in graph.edges.iter().enumerate().take(8) {
        let p = e.geometry[e.geometry.len() / 3];
        let o = [p[0] as f32 - 0.73, p[1] as f32 + 0.41, 1.73];
        differ += column_vs_rays(&g, o, 0.37 * i as f32);
    }
    assert_eq!(differ, 0);
}

/// A road with a low shed under the sensor's height (its roof is seen from above), a tall
/// box, a crown, a post, a thin wall nearly along the x axis and a sidewalk square.
fn furnished() -> SceneBuilder {
    let mut b = flat(Material::Road);
    b.aabb([-12.0, 6.0, -9.0, 9.0], 0.0, 1.2, Material::Building);
    box_and_post(&mut b);
    b.push(Primitive::Sphere {
        center: [6.0, 6.0, 4.0],
        radius_m: 2.5,
        material: Material::Canopy,
    });
    b.push(Primitive::Wall {
        a: [-40.0, -20.0],
        b: [40.0, -19.9],
        z0_m: 0.0,
        z1_m: 2.0,
        material: Material::Wall,
    });
    b.ground_mut().paint_ring(
        &[
            [-20.0, 4.0],
            [-6.0, 4.0],
            [-6.0, 18.0],
            [-20.0, 18.0],
            [-20.0, 4.0],
        ],
        Material::Sidewalk,
        &[],
    );
    b
}

#[test]
fn columns_give_the_rays_hits_over_boxes_posts_crowns_and_roofs() {
    let w = furnished().build();
    let g = Grid::new(&w, GRID_CELL_M);
    let mut differ = 0;
    for (o, yaw) in [
        ([0.0f32, 0.0, 1.73], 0.0f32),
        ([-8.1, -7.7, 1.73], 0.7),
        ([-10.5, 4.0, 2.2], 2.0),
        ([14.0, -0.5, 3.0], 4.1),
        ([-30.0, -19.0, 1.5], 0.001),
    ] {
        differ += column_vs_rays(&g, o, yaw);
    }
    let w = patchwork();
    let g = Grid::new(&w, GRID_CELL_M);
    for (o, yaw) in [([0.0f32, 0.0, 1.73], 0.3f32), ([9.0, 11.0, 2.2], 5.0)] {
        differ += column_vs_rays(&g, o, yaw);
    }
    assert_eq!(differ, 0);
}

#[test]
fn columns_that_do_not_fit_are_cast_ray_by_ray() {
    let w = patchwork();
    let g = Grid::new(&w, GRID_CELL_M);
    let o = [0.0f32, 0.0, 1.73];
    let mut scratch = grid::ColumnScratch::default();
    // Directions of different azimuths, and an order that does not sort the slopes.
    let dirs = [
        down_ray(-5.0, 10.0),
        down_ray(-9.0, 200.0),
        down_ray(1.0, 95.0),
    ];
    for order in [[0u8, 1, 2], [1, 0, 2], [2, 1, 0]] {
        let mut hits = vec![None; 3];
        g.cast_column(o, &dirs, &order, 1e-3, 120.0, &mut scratch, &mut hits);
        for (d, h) in dirs.iter().zip(&hits) {
            assert_eq!(*h, g.cast(o, *d, 1e-3, 120.0));
        }
    }
    // Mismatched lengths: ray by ray.
    let mut hits = vec![None; 3];
    g.cast_column(o, &dirs, &[0, 1], 1e-3, 120.0, &mut scratch, &mut hits);
    assert_eq!(hits[2], g.cast(o, dirs[2], 1e-3, 120.0));
}

#[test]
fn column_scans_equal_ray_by_ray_scans() {
    let (graph, w) = grid_city();
    let by_column = Lidar::new(&w, Pattern::kitti_hdl64e(), Noise::default());
    assert!(by_column.column_order.is_some());
    let mut by_ray = by_column.clone();
    by_ray.column_order = None;
    for (i, e) in graph.edges.iter().enumerate().take(3) {
        let p = e.geometry[0];
        let pose = SensorPose {
            position_m: [p[0] + 0.3, p[1] - 0.2, KITTI_SENSOR_HEIGHT_M],
            yaw_rad: 0.9 * i as f64,
        };
        assert_eq!(by_column.scan(&pose, 4, 9), by_ray.scan(&pose, 4, 9));
    }
}

proptest! {
    /// Random columns (any origin, heading and set of elevations) over the furnished road
    /// give the rays' hits.
    #[test]
    fn columns_agree_with_rays_everywhere(x in -60.0f32..60.0, y in -60.0f32..60.0,
                                          h in 0.2f32..9.0, az in 0.0f32..360.0,
                                          mut els in proptest::collection::vec(-60.0f32..40.0, 1..64),
                                          t_max in 1.0f32..150.0) {
        let g = Grid::new(&furnished().build(), GRID_CELL_M);
        els.sort_by(f32::total_cmp);
        let dirs: Vec<[f32; 3]> = els.iter().map(|&e| down_ray(e, az)).collect();
        let order: Vec<u8> = (0..dirs.len() as u8).collect();
        let mut hits = vec![None; dirs.len()];
        g.cast_column([x, y, h], &dirs, &order, 1e-3, t_max,
                      &mut grid::ColumnScratch::default(), &mut hits);
        for (d, hit) in dirs.iter().zip(&hits) {
            prop_assert_eq!(*hit, g.cast([x, y, h], *d, 1e-3, t_max));
        }
    }
}

proptest! {
    /// The libm-free floor agrees with `f32::floor`.
    #[test]
    fn floor_f32_is_floor(v in proptest::num::f32::ANY) {
        let (a, b) = (grid::floor_f32(v), v.floor());
        prop_assert!(a == b || (a.is_nan() && b.is_nan()), "{} {} {}", v, a, b);
    }
}

#[test]
fn columns_give_the_rays_hits_in_bautzen() {
    // The real OSM world of the speed figures (shared data; skipped when absent).
    let Some(path) = testdata::data_file("osm/graphhopper_bautzen.osm") else {
        return;
    };
    let graph = roadgraph::load(&path, &roadgraph::BuildOptions::default()).unwrap();
    let feats =
        roadgraph::osm::features::read(&path, roadgraph::io::Format::OsmXml, &graph.projection)
            .unwrap();
    let w = world3d::from_osm(&graph, &feats, &world3d::WorldParams::default(), 1, &|p| p).unwrap();
    let g = Grid::new(&w, GRID_CELL_M);
    let mut differ = 0;
    for k in 0..6 {
        let p = graph.edges[(k * 7) % graph.edges.len()].geometry[0];
        differ += column_vs_rays(&g, [p[0] as f32, p[1] as f32, 1.73], 0.1 * k as f32);
    }
    assert_eq!(differ, 0);
}

#[test]
fn block_runs_count_equal_uniform_blocks_rightwards() {
    let m = grid::MIXED;
    let blocks = [3, 3, m, 3, 5, 5, 5, 3];
    assert_eq!(grid::block_runs(&blocks, 4), [2, 1, 0, 1, 3, 2, 1, 1]);
}
