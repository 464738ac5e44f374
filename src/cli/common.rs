//! Helpers shared by the commands: clap parsers for library enums, the progress display,
//! the commit and writes with the path in every message, and warnings on stderr.

use std::path::Path;

use anyhow::{Context, Result};
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressFinish, ProgressStyle};

use softshadow::Scene;
use softshadow::atomic::FileSet;
use softshadow::optimize::Step;
use softshadow::pipeline::Named;
use softshadow::pipeline::{Work, estimate};

/// A clap parser for a library enum: its names, each with its one-line help.
pub fn named<T: Named + Send + Sync + Clone>() -> impl TypedValueParser<Value = T> {
    let values = T::ALL
        .iter()
        .map(|v| PossibleValue::new(v.name()).help(v.about()));
    PossibleValuesParser::new(values).map(|s| {
        let found = T::ALL.iter().find(|v| v.name() == s);
        *found.expect("clap accepts only listed names")
    })
}

/// A progress bar on stderr that draws only when stderr is a terminal, and clears itself
/// however the command ends, so an error line stands alone.
pub fn progress(template: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr())
        .with_finish(ProgressFinish::AndClear);
    if let Ok(style) = ProgressStyle::with_template(template) {
        bar.set_style(style);
    }
    bar
}

/// Show an optimiser step on `bar`.
pub fn show_step(bar: &ProgressBar, s: &Step) {
    bar.set_position(s.iteration as u64);
    bar.set_message(softshadow::format::step(s));
}

/// Write `files` under `dir` all or nothing, naming `dir` in the error.
pub fn commit(files: &FileSet, dir: &Path) -> Result<()> {
    files
        .commit(dir)
        .with_context(|| format!("{}: cannot write", dir.display()))
}

/// The up-front estimate of `work` on `scene`: refused over the memory cap, a warning with the
/// figures on stderr above the warning levels (`pipeline::estimate`).
pub fn check_work(scene: &Scene, work: Work) -> Result<()> {
    let warning = estimate(scene, work).checked();
    warn(warning.map_err(anyhow::Error::msg)?);
    Ok(())
}

/// A warning, if there is one, on stderr.
pub fn warn(warning: Option<String>) {
    if let Some(w) = warning {
        eprintln!("softshadow: warning: {w}");
    }
}

/// Print `text` on stdout; a closed pipe (`| head`) is not an error of the command.
pub fn say(text: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{text}");
}

/// Write one output file atomically (see `atomic::write_file`), naming it in the error.
pub fn write_out(path: &Path, bytes: &[u8]) -> Result<()> {
    softshadow::atomic::write_file(path, bytes)
        .with_context(|| format!("{}: cannot write", path.display()))
}
