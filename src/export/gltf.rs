//! Export: gltf.
