//! CLI tests: scene and render, bad input.
