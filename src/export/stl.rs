//! Export: stl.
