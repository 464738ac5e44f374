//! CLI tests: optimize.
