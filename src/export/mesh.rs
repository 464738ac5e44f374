//! Export: mesh.
