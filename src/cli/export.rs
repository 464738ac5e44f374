//! `softshadow export`: a design folder in, [`pipeline::export`]'s fabrication files out — one
//! STL per layer, transparency sheets, a glTF scene, the LEGO build plan and `export.json` — in
//! one atomic commit, with a summary on stdout. Thickness and growth follow the design's build.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args as ClapArgs;

use softshadow::format::wrote;
use softshadow::pipeline::{self, ExportRequest, Exported};

use super::common::{commit, prepared, say, warn};
use super::flags::ExportFlags;

#[derive(ClapArgs, Debug)]
pub struct Args {
    /// A design folder or its design.json (usually post-processed).
    #[arg(long, value_name = "D.json")]
    design: PathBuf,
    /// Output folder: STL layers, sheets, scene.glb, print/, lego/, leds/, shadow.png and
    /// export.json (every file: docs/fabrication.md#what-it-writes).
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
    #[command(flatten)]
    export: ExportFlags,
    /// Build in the LEGO body: a design whose layers are not on plate multiples (3.2 mm) is
    /// refused (snap before optimising: `optimize --lego`, `run --lego`).
    #[arg(long)]
    lego: bool,
    /// A measured tone curve of the film, CSV lines `coverage,transmittance`, to halftone with
    /// (docs/halftone.md#the-tone-curve).
    #[arg(long, value_name = "CURVE.csv")]
    film_curve: Option<PathBuf>,
}

/// The warning (stderr) and summary lines (stdout) of an export.
pub fn print(exported: &Exported) {
    warn(exported.summary.floating_warning());
    for line in exported.summary.lines() {
        say(&line);
    }
}

pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let request = ExportRequest {
        settings: args.export.settings(args.lego),
        design: args.design,
        output: args.output,
        film_curve: args.film_curve,
    };
    let (design, settings) = prepared(request.prepare())?;
    let exported = pipeline::export(&design, &settings)?;
    print(&exported);
    commit(&exported.files, &request.output)?;
    let seconds = start.elapsed().as_secs_f64();
    say(&wrote(exported.files.files.len(), &request.output, seconds));
    Ok(())
}
