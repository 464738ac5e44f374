//! Export: sheets.
