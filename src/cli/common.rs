//! Helpers shared by the commands: clap parsers for library enums, the progress display,
//! warnings on stderr and lines on stdout.

use std::ffi::OsStr;

use clap::builder::{PossibleValue, TypedValueParser};
use clap::{Arg, Command};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressFinish, ProgressStyle};

use softshadow::pipeline::{Named, Progress, UnknownName, parse_named};

/// A clap parser for a library enum: its names, each with its one-line help in `--help`, and a
/// wrong one refused with the library's own message (`"x" is not one of a, b`).
pub fn named<T: Named + Send + Sync + Clone>() -> NamedParser<T> {
    NamedParser(std::marker::PhantomData)
}

#[derive(Clone)]
pub struct NamedParser<T>(std::marker::PhantomData<T>);

impl<T: Named + Send + Sync + Clone> TypedValueParser for NamedParser<T> {
    type Value = T;

    fn parse_ref(&self, cmd: &Command, arg: Option<&Arg>, value: &OsStr) -> clap::error::Result<T> {
        // clap's parser of a `FromStr`-like function words the error as every other flag's.
        let parse: fn(&str) -> Result<T, UnknownName> = parse_named::<T>;
        parse.parse_ref(cmd, arg, value)
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        let values = T::ALL
            .iter()
            .map(|v| PossibleValue::new(v.name()).help(v.about()));
        Some(Box::new(values))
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

/// Show what a run or an optimiser reports on `bar`: a stage as its prefix, a step as its
/// position and message, a warning above the bar.
pub fn show(bar: &ProgressBar, progress: Progress) {
    match progress {
        Progress::Stage { number, name } => {
            bar.set_prefix(format!("[{number}/4] {name}"));
            bar.set_message("");
            bar.tick();
        }
        Progress::Step(s) => {
            bar.set_position(s.iteration as u64);
            bar.set_message(softshadow::format::step(s));
        }
        Progress::Warning(w) => bar.suspend(|| warn(Some(w))),
    }
}

/// A request's prepared input (every `prepare` returns it with the up-front estimate's
/// warning), the warning, if there is one, shown first.
pub fn prepared<T, E>(prepared: Result<(T, Option<String>), E>) -> Result<T, E> {
    let (input, warning) = prepared?;
    warn(warning);
    Ok(input)
}

/// A warning (the up-front estimate's, `pipeline::estimate`), if there is one, on stderr.
pub fn warn(warning: Option<impl std::fmt::Display>) {
    if let Some(w) = warning {
        eprintln!("softshadow: warning: {w}");
    }
}

/// Print `text` and a line end on stdout.
pub fn say(text: &str) -> std::io::Result<()> {
    out(&format!("{text}\n"))
}

/// Write `text` on stdout: a closed pipe (`| head`) is not an error of the command, any other
/// failure (a full disk under `> file`) is.
pub fn out(text: &str) -> std::io::Result<()> {
    use std::io::{ErrorKind, Write};
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        Err(e) if e.kind() == ErrorKind::BrokenPipe => Ok(()),
        r => r.map_err(|e| std::io::Error::new(e.kind(), format!("standard output: {e}"))),
    }
}
