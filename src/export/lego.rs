//! Export: lego.
