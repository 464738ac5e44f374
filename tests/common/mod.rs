//! Random scenes and layers shared by the property tests (each test binary takes what it needs):
//! a thin re-export of the crate's `testkit`, which unit tests, benches and tools share too.

#![allow(dead_code, unused_imports)]

pub use softshadow::testkit::{
    Bounds, random_build, random_layers, random_light_model, random_scene,
};
