//! Fabrication files: STL layer meshes, transparency sheets, a glTF scene, the LEGO frame and plan.
//!
//! Exporters produce bytes (or write to `impl Write`); the CLI writes them atomically.

pub mod gltf;
pub mod lego;
pub mod mesh;
pub mod sheets;
pub mod stl;

/// A triangle mesh in installation millimetres, vertices welded, triangles wound
/// counter-clockwise seen from outside.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// Why an export was refused.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// An option the geometry cannot honour (growth ≥ half a cell, thickness ≤ 0, a page too
    /// small for any tile, ...). The message names the option and the rule.
    #[error("{0}")]
    Invalid(String),
}
