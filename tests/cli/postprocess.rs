//! CLI tests: postprocess.
