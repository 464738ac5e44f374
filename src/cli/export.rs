//! `softshadow export`: a design folder in, [`pipeline::export`]'s fabrication files out — one
//! STL per layer, transparency sheets, a glTF scene, the LEGO build plan and `export.json` — in
//! one atomic commit, with a summary on stdout. Thickness and growth follow the design's build.

use std::path::PathBuf;
use std::time::Instant;

use softshadow::format::wrote;
use softshadow::pipeline::{self, ExportRequest, Exported};

use super::common::{prepared, say, warn};
use super::flags::{DesignFolders, ExportFlags};

#[derive(clap::Args, Debug)]
#[command(mut_arg("output",
    |a| a.help("Output folder (every file it writes: docs/fabrication.md#what-it-writes)")))]
pub struct Args {
    #[command(flatten)]
    folders: DesignFolders,
    #[command(flatten)]
    export: ExportFlags,
    /// Build in the LEGO body: refuse layers off plate multiples (snap first: `optimize --lego`).
    #[arg(long)]
    lego: bool,
    /// A measured film tone curve, CSV `coverage,transmittance` (docs/halftone.md#the-tone-curve).
    #[arg(long, value_name = "CURVE.csv")]
    film_curve: Option<PathBuf>,
}

/// The warning (stderr) and summary lines (stdout) of an export.
pub fn print(exported: &Exported) -> std::io::Result<()> {
    warn(exported.summary.floating_warning());
    say(&exported.summary.lines().join("\n"))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let start = Instant::now();
    let request = ExportRequest {
        settings: args.export.settings(args.lego),
        design: args.folders.design,
        output: args.folders.output,
        film_curve: args.film_curve,
    };
    let (design, settings) = prepared(request.prepare())?;
    let exported = pipeline::export(&design, &settings)?;
    print(&exported)?;
    exported.files.commit(&request.output)?;
    let seconds = start.elapsed().as_secs_f64();
    say(&wrote(exported.files.files.len(), &request.output, seconds))?;
    Ok(())
}
