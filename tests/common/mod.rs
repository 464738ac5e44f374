//! Random scenes and layers shared by the property tests (each test binary takes what it needs):
//! a thin re-export of the crate's `testkit`, which unit tests, benches and tools share too.

#![allow(dead_code, unused_imports)]

pub use softshadow::testkit::{
    Bounds, control, for_seeds, random_build, random_layers, random_light_model, random_scene,
};

use softshadow::LayerGrid;
use softshadow::optimize::Problem;
use softshadow::scene::Scene;

/// `fixtures/PICTURE` (linear) as the target of `scene`, every layer open and free.
pub fn problem_on(scene: Scene, picture: &str) -> Problem {
    let path = format!("{}/fixtures/{picture}", env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(path).unwrap();
    let linear = softshadow::colour::Transfer::Gamma(1.0);
    let pixels = scene.screen.pixels;
    let target = softshadow::imageio::load_picture(&bytes, pixels, 1.0, linear, picture).unwrap();
    Problem {
        init: scene.layers.iter().map(LayerGrid::open_for).collect(),
        fixed: vec![false; scene.layers.len()],
        user_importance: None,
        target,
        scene,
    }
}

/// Two images are the same within rounding: equal lengths and every value within 1e-9
/// (relative above 1); `what` names the comparison in the failure.
pub fn same(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert!(
            (x - y).abs() <= 1e-9 * (1.0 + y.abs()),
            "{what}: {x} vs {y}"
        );
    }
}
