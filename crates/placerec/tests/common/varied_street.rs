//! The simulated street shared by the place-recognition tests and benches (included with
//! `#[path]` by `tests/sim_closure.rs` and `benches/retrieval.rs`).

use world3d::{Material, SceneBuilder};

/// A street with buildings of varied sizes and gaps and a few trees.
pub fn varied() -> world3d::World3d {
    let mut b = SceneBuilder::new([-150.0, -150.0, 150.0, 150.0], 0.25, Material::Road).unwrap();
    let mut x = -120.0;
    let mut k = 0u32;
    while x < 120.0 {
        let len = 8.0 + (k * 7 % 11) as f64;
        let depth = 6.0 + (k * 5 % 7) as f64;
        let h = 5.0 + (k * 3 % 9) as f64;
        let side = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
        let y0 = side * (9.0 + (k % 3) as f64);
        let (ya, yb) = if side > 0.0 {
            (y0, y0 + depth)
        } else {
            (y0 - depth, y0)
        };
        b.aabb([x, ya, x + len, yb], 0.0, h, Material::Building);
        if k.is_multiple_of(3) {
            b.tree([x + 2.0, -side * 6.5], 2.5, 2.0);
        }
        x += len + 3.0 + (k % 4) as f64;
        k += 1;
    }
    b.build()
}
