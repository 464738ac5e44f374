//! Helpers shared by the commands: clap parsers for library enums, Ctrl-C, the progress display,
//! and the output checks and commit with the path in every message.

use std::io;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::{Context, Result, anyhow};
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressFinish, ProgressStyle};

use softshadow::atomic::FileSet;
use softshadow::optimize::{Control, Step};
use softshadow::pipeline::Named;
use softshadow::pipeline::{Work, estimate};
use softshadow::{Scene, input};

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

/// The optimiser's control: the seed, the time limit and a stop flag set by Ctrl-C.
pub fn control(seed: u64, time_limit: Option<Duration>) -> Control {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    // A second handler cannot be installed in one process; the first one is enough.
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    Control {
        seed,
        time_limit,
        stop,
    }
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
    let psnr = s.psnr_db;
    bar.set_message(format!(
        "iteration {} batch {} PSNR {psnr:.2} dB",
        s.iteration, s.batch
    ));
}

/// Write `files` under `dir` all or nothing, naming `dir` in the error.
pub fn commit(files: &FileSet, dir: &Path) -> Result<()> {
    files
        .commit(dir)
        .with_context(|| format!("{}: cannot write", dir.display()))
}

/// Check an output folder before any work: it can be made or replaced
/// (`atomic::check_out_dir`: its parent exists; it is new, empty or softshadow's own; not a link
/// or a mount point), and it neither is nor holds one of `inputs`. `flag` names it.
pub fn check_out_dir(flag: &str, dir: &Path, inputs: &[PathBuf]) -> Result<()> {
    let ready = softshadow::atomic::check_out_dir(dir).map(|_| ());
    check_out(flag, dir, ready, inputs)
}

/// Check an output file before any work: it can be written (`atomic::check_out_file`) and is
/// not one of `inputs`. `flag` names it.
pub fn check_out_file(flag: &str, path: &Path, inputs: &[PathBuf]) -> Result<()> {
    check_out(flag, path, softshadow::atomic::check_out_file(path), inputs)
}

fn check_out(flag: &str, out: &Path, ready: io::Result<()>, inputs: &[PathBuf]) -> Result<()> {
    ready.map_err(|e| anyhow!("{}: cannot write output, {e}", out.display()))?;
    input::check_not_input(out, inputs).map_err(|e| anyhow!("{flag} {e}"))
}

/// The up-front estimate of `work` on `scene`: refused over the memory cap, a warning with the
/// figures on stderr above the warning levels (`pipeline::estimate`).
pub fn check_work(scene: &Scene, work: Work) -> Result<()> {
    let e = estimate(scene, work);
    e.check().map_err(anyhow::Error::msg)?;
    if let Some(w) = e.warning() {
        eprintln!("softshadow: warning: {w}");
    }
    Ok(())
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
