//! One call per LiDAR frame: fuse it into the sub-map, compute its features on the fused
//! voxels and classify its points with the forest.

use crate::cloud::Point;
use crate::features::Row;
use crate::forest::RandomForest;
use crate::submap::{SubMap, SubMapParams};
use crate::{Label, Result};
use nalgebra::Isometry3;

/// A classified frame: kept points in the world frame with their labels.
#[derive(Debug, Clone, Default)]
pub struct ClassifiedFrame {
    /// Kept points (cropped by the sub-map), world frame.
    pub points: Vec<Point>,
    /// Index of each kept point in the input frame.
    pub source_index: Vec<u32>,
    /// Feature rows (f1 is 0 when the forest never splits on it: it is then not computed).
    pub rows: Vec<Row>,
    /// Predicted label of each kept point.
    pub labels: Vec<Label>,
}

/// Sub-map + forest.
#[derive(Debug, Clone)]
pub struct TerrainPipeline {
    /// The fused sub-map.
    pub submap: SubMap,
    /// The classifier.
    pub forest: RandomForest,
}

impl TerrainPipeline {
    /// A pipeline with an empty sub-map. The sub-map's voxel grid should be the one the forest
    /// was trained on (`forest.meta.voxel`); when the model records one, it overrides
    /// `params.voxel`.
    pub fn new(forest: RandomForest, mut params: SubMapParams) -> Result<TerrainPipeline> {
        if let Some(v) = forest.meta.voxel {
            if v != params.voxel {
                params = SubMapParams { voxel: v, ..params };
                params.max_points_per_voxel = SubMapParams::for_voxel(v).max_points_per_voxel;
            }
        }
        Ok(TerrainPipeline {
            submap: SubMap::new(params)?,
            forest,
        })
    }

    /// Fuses one frame (sensor frame points, sensor pose, time) and classifies its points.
    pub fn process(
        &mut self,
        points: &[Point],
        sensor_to_world: &Isometry3<f64>,
        time_s: f64,
    ) -> Result<ClassifiedFrame> {
        // f1 costs an eigen-decomposition per voxel: skip it when no tree splits on it.
        self.submap
            .set_min_eigenvalue(self.forest.used_features().contains(&1));
        let f = self.submap.insert(points, sensor_to_world, time_s)?;
        let labels = self.forest.predict(&f.rows);
        Ok(ClassifiedFrame {
            points: f.points,
            source_index: f.source_index,
            rows: f.rows,
            labels,
        })
    }

    /// Classifies every point of the current sub-map (e.g. for an occupancy grid).
    pub fn classify_map(&self) -> (Vec<Point>, Vec<Label>) {
        let (pts, rows) = self.submap.points_with_features();
        let labels = self.forest.predict(&rows);
        (pts, labels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::VoxelSpec;
    use crate::forest::ForestParams;
    use rand::{Rng, SeedableRng};

    fn frame(seed: u64) -> Vec<Point> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..4000)
            .map(|_| {
                let x: f64 = rng.random_range(-4.0..4.0);
                let y: f64 = rng.random_range(-4.0..4.0);
                let z = if x > 1.0 {
                    rng.random_range(0.0..1.5)
                } else {
                    0.02 * y
                };
                Point::new(x, y, z, rng.random_range(0.0..1.0))
            })
            .collect()
    }

    /// A forest that never splits on f1 lets the pipeline skip the eigenvalues; the labels
    /// equal those of the full features.
    #[test]
    fn skipping_an_unused_feature_keeps_the_labels() {
        let params = SubMapParams::for_voxel(VoxelSpec::cube(0.2));
        let mut m = SubMap::new(params).unwrap();
        let id = Isometry3::identity();
        let f = m.insert(&frame(1), &id, 0.0).unwrap();
        let labels: Vec<Label> = f
            .points
            .iter()
            .map(|p| {
                if p.z > 0.1 {
                    Label::Obstacle
                } else {
                    Label::Road
                }
            })
            .collect();
        let mut rows = f.rows.clone();
        for r in &mut rows {
            r[1] = 0.0;
        }
        let forest = RandomForest::fit(&rows, &labels, &ForestParams::default()).unwrap();
        assert!(!forest.used_features().contains(&1));
        let mut pipe = TerrainPipeline::new(forest.clone(), params).unwrap();
        let mut full = SubMap::new(params).unwrap();
        for (i, seed) in [2u64, 3, 4].into_iter().enumerate() {
            let pts = frame(seed);
            let t = 0.1 * i as f64;
            let a = pipe.process(&pts, &id, t).unwrap();
            let b = full.insert(&pts, &id, t).unwrap();
            assert!(a.rows.iter().all(|r| r[1] == 0.0));
            assert!(b.rows.iter().any(|r| r[1] > 0.0));
            assert_eq!(a.labels, forest.predict(&b.rows));
            assert_eq!(a.source_index, b.source_index);
        }
    }
}
