//! `softshadow export`: a design folder in, [`pipeline::export`]'s fabrication files out — one
//! STL per layer, transparency sheets, a glTF scene, the LEGO build plan and `export.json` — in
//! one atomic commit, with a summary on stdout. Thickness and growth follow the design's build.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args as ClapArgs;

use softshadow::design::{input_files, read_design};
use softshadow::export::ExportOptions;
use softshadow::export::build::BuildFlags;
use softshadow::export::sheets::Page;
use softshadow::format::wrote;
use softshadow::input::{check_output_dir, read_film_curve};
use softshadow::pipeline::{self, ExportSettings, Exported};

use super::common::{check_work, commit, say, warn};
use super::flags::{BedFlag, LedFlags};

#[derive(ClapArgs, Debug)]
pub struct Args {
    /// A design folder or its design.json (usually post-processed).
    #[arg(long, value_name = "D.json")]
    design: PathBuf,
    /// Output folder: stl/layer-NN.stl, sheets.pdf, sheets.svg, sheets/NN.svg, sheets.json,
    /// scene.glb, print/layers.3mf, lego/plan.md, lego/plan.json, lego/body.ldr,
    /// lego/bricklink.xml, lego/coupon.stl, leds/patterns.json, leds/lamp/lamp.ino, shadow.png,
    /// export.json; film designs also
    /// calibration.pdf and calibration.svg (the tone-calibration page).
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
    /// Printed thickness of each layer in mm (the sheet spans z to z + thickness). Taken from
    /// the design's build section when it has one (a different value is refused); 1.2 for a
    /// design without one.
    #[arg(long, value_name = "MM", allow_negative_numbers = true)]
    thickness: Option<f64>,
    /// Growth of every blocker square per side in mm, so diagonal neighbours overlap; must be
    /// more than 0 and less than half a cell. Portals shrink by the same amount. Taken from the
    /// design's build section when it has one (a different value is refused); 0.2 without one.
    #[arg(long, value_name = "MM", allow_negative_numbers = true)]
    growth: Option<f64>,
    /// Least width in mm of the solid frame around each layer's cells (more than --growth).
    /// Every frame is solid out to the LEGO body's wall, which clears this width on the largest
    /// layer and every point where a ray to the screen crosses a layer.
    #[arg(long, value_name = "MM", default_value_t = 6.0)]
    frame_width: f64,
    /// Width of each of the four tabs that hold a layer in the LEGO body, in studs (8 mm each).
    #[arg(long, value_name = "STUDS", default_value_t = 2)]
    tab_size: usize,
    /// Play per side between printed parts and LEGO in mm (tab width, stud holes), below 0.8.
    #[arg(long, value_name = "MM", default_value_t = 0.15)]
    clearance: f64,
    /// Build in the LEGO body: every layer must already sit on a plate multiple (3.2 mm) above
    /// the base (snap the scene before optimising: `optimize --lego`, `run --lego`); a design
    /// whose layers would move is refused, since moving them changes its shadow.
    #[arg(long)]
    lego: bool,
    /// Paper of the transparency sheets: a4, a3, letter, or WIDTHxHEIGHT in mm (e.g. 300x400).
    #[arg(long, value_name = "PAGE", default_value = "a4", value_parser = str::parse::<Page>)]
    page: Page,
    /// Mirror the sheets left-right (for film printed with the ink facing the screen).
    #[arg(long)]
    mirror: bool,
    #[command(flatten)]
    bed: BedFlag,
    #[command(flatten)]
    leds: LedFlags,
    /// Printer resolution of the halftoned gray film layers and the calibration page, in dots
    /// per inch; every cell needs at least 8 dots a side.
    #[arg(long, value_name = "DPI", default_value_t = softshadow::export::halftone::DEFAULT_DPI)]
    dpi: u32,
    /// A measured tone curve of the film: CSV lines `coverage,transmittance` (docs/halftone.md),
    /// written into the exported scene and used to halftone; its coverage-1 end must agree
    /// with the design's build.film.blocker_transmittance.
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
    let mut inputs = input_files(&args.design);
    inputs.extend(args.film_curve.clone());
    check_output_dir("-o", &args.output, &inputs)?;
    let design = read_design(&args.design)?;
    // A full render (the export's shadow) and the meshes: the renderer's estimate bounds it.
    check_work(&design.scene, pipeline::Work::Render)?;
    let film_curve = args
        .film_curve
        .as_deref()
        .map(read_film_curve)
        .transpose()?;
    let settings = ExportSettings {
        options: ExportOptions {
            frame_width: args.frame_width,
            tab_studs: args.tab_size,
            clearance: args.clearance,
            dpi: args.dpi,
            film_curve,
            ..ExportOptions::default()
        },
        build_flags: BuildFlags {
            thickness: args.thickness,
            growth: args.growth,
        },
        page: args.page,
        mirror: args.mirror,
        leds: args.leds.options(),
        ..args.bed.settings(args.lego)
    };
    let exported = pipeline::export(&design, &settings)?;
    print(&exported);
    commit(&exported.files, &args.output)?;
    let seconds = start.elapsed().as_secs_f64();
    say(&wrote(exported.files.files.len(), &args.output, seconds));
    Ok(())
}
