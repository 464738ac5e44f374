//! Random scenes and layers shared by the property tests (each test binary takes what it needs):
//! a thin re-export of the crate's `testkit`, which unit tests, benches and tools share too.

#![allow(dead_code, unused_imports)]

pub use softshadow::testkit::{
    Bounds, for_seeds, random_build, random_layers, random_light_model, random_scene,
};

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
