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
