//! Fuzz the flat float readers (KITTI `.bin`, nuScenes `.pcd.bin`) and the PLY reader:
//! any bytes must give a cloud or an error, never a panic. A KITTI cloud that parses then
//! goes through the rest of the pipeline (batch features on both grids, two sub-map inserts,
//! prediction), and the de-duplicated prediction must equal the row-by-row walk.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use std::sync::OnceLock;
use terrain::cloud::{parse, Format};
use terrain::submap::{SubMap, SubMapParams};
use terrain::{features, ForestParams, Label, RandomForest, VoxelSpec};

/// A small fixed forest splitting on every feature.
fn forest() -> &'static RandomForest {
    static F: OnceLock<RandomForest> = OnceLock::new();
    F.get_or_init(|| {
        let x: Vec<[f32; 4]> = (0..600)
            .map(|i| {
                let v = i as f32;
                [
                    v % 7.0 * 0.1,
                    v % 5.0 * 0.01,
                    v % 3.0 * 0.2,
                    v % 11.0 * 0.09,
                ]
            })
            .collect();
        let y: Vec<Label> = (0..600).map(|i| Label::ALL[i % 3]).collect();
        let p = ForestParams {
            n_trees: 4,
            max_depth: Some(6),
            ..Default::default()
        };
        RandomForest::fit(&x, &y, &p).expect("toy forest")
    })
}

fuzz_target!(|data: &[u8]| {
    if let Ok(c) = parse(data, Format::KittiBin, Path::new("fuzz.bin")) {
        for voxel in [VoxelSpec::cube(0.2), VoxelSpec::column(1.0)] {
            if let Ok(f) = features(&c.points, &voxel) {
                assert_eq!(forest().predict(&f.rows), forest().predict_each(&f.rows));
            }
            let mut m = SubMap::new(SubMapParams::for_voxel(voxel)).expect("params");
            let pose = terrain::submap::pose_xyz_yaw(0.0, 0.0, 0.0, 0.0);
            for t in [0.0, 0.1, 2.5] {
                if let Ok(fr) = m.insert(&c.points, &pose, t) {
                    assert_eq!(fr.rows.len(), fr.points.len());
                    let _ = forest().predict(&fr.rows);
                }
            }
        }
    }
    let _ = parse(data, Format::NuscenesBin, Path::new("fuzz.pcd.bin"));
    let _ = parse(data, Format::Ply, Path::new("fuzz.ply"));
});
