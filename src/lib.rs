//! softshadow: layered blocker/portal occluders that cast a grayscale picture as a soft shadow
//! under an array of point lights (after *Soft Shadow Art*, CAe 2017).
//!
//! The modules follow the pipeline: [`scene`] (validated set-up) → [`render`] (physics) →
//! `optimize` → `postprocess` → `export`; [`pipeline`] runs those stages on typed values and is
//! where a program using the library starts. See ARCHITECTURE.md and docs/library.md.

pub mod atomic;
pub(crate) mod chart;
pub mod colour;
pub mod design;
pub mod export;
pub mod format;
pub mod grid;
pub mod imageio;
pub mod input;
pub mod metrics;
pub mod optimize;
pub mod pipeline;
pub mod postprocess;
pub mod render;
pub mod report;
pub mod rng;
pub mod scene;
/// Random scenes, layers and designs for tests, benches and the developer tools.
#[cfg(any(test, feature = "testkit"))]
pub mod testkit;
pub mod tolerance;

pub use grid::LayerGrid;
pub use render::{Renderer, Shadow};
pub use scene::Scene;
