//! `softshadow run`: flags → [`pipeline::run`] (optimize, post-process, export, report) with one
//! progress display → every stage's files under one folder, written in a single atomic commit.
//!
//! Layout: `DIR/optimize/` (the optimised design), `DIR/postprocess/` (the fabrication-ready
//! design and `postprocess.json`), `DIR/export/` (STL, sheets, glTF, LEGO plan) and
//! `DIR/report.html`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args as ClapArgs;
use indicatif::ProgressBar;

use softshadow::pipeline::{
    self, ExportSettings, Layers, Method, OptimizeOptions, ProblemBuilder, Progress, RunOptions,
};

use super::common::{
    check_gamma, check_out_dir, commit, control, load_scene, progress, read, show_step, time_limit,
};

/// The picture `softshadow run` uses when given none: the NASA portrait of astronaut Eileen
/// Collins (public domain), as shipped in `fixtures/`.
const DEFAULT_PICTURE: &[u8] = include_bytes!("../../fixtures/astronaut.png");
const DEFAULT_PICTURE_NAME: &str = "astronaut.png (embedded default)";
/// The preset of a plain `softshadow run`, and the time it may spend optimising (seconds), so
/// the whole run stays within a minute on a 2-core machine.
const DEFAULT_PRESET: &str = "paper-fig10";
const DEFAULT_TIME_LIMIT: f64 = 40.0;

#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Target picture (any common format). Without one, an embedded portrait is used.
    #[arg(value_name = "TARGET")]
    target: Option<PathBuf>,
    /// Preset scene (paper-fig10, small, lego-lamp, paper-fig10-film, lego-lamp-film).
    #[arg(long, value_name = "NAME", conflicts_with = "scene")]
    preset: Option<String>,
    /// A scene file instead of a preset.
    #[arg(long, value_name = "S.json")]
    scene: Option<PathBuf>,
    /// Output folder.
    #[arg(short, long, value_name = "DIR", default_value = "softshadow-out")]
    output: PathBuf,
    /// Optimiser: exact (default) or paper.
    #[arg(long, value_name = "METHOD", value_parser = str::parse::<Method>, default_value = "exact")]
    method: Method,
    /// Layer kind: binary (default) or gray film cells (film builds or none).
    #[arg(long, value_name = "KIND", value_parser = str::parse::<Layers>, default_value = "binary")]
    layers: Layers,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Seconds the optimiser may take (default: 40 with the paper-fig10 preset, none otherwise).
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    time_limit: Option<f64>,
    /// Raise target values to this power first (2.2 for sRGB pictures).
    #[arg(long, value_name = "G", default_value_t = 1.0)]
    gamma: f64,
    /// Snap the scene's layer heights to LEGO plate multiples before optimising, and export
    /// for the LEGO body.
    #[arg(long)]
    lego: bool,
}

/// Show which stage is running on the run's one progress display.
fn stage(bar: &ProgressBar, n: usize, what: &str) {
    bar.set_prefix(format!("[{n}/4] {what}"));
    bar.set_message("");
    bar.tick();
}

pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    check_out_dir(&args.output)?;
    check_gamma(args.gamma)?;
    let preset = args.preset.as_deref().unwrap_or(DEFAULT_PRESET);
    let default_limit =
        (args.scene.is_none() && preset == DEFAULT_PRESET).then_some(DEFAULT_TIME_LIMIT);
    let control = control(args.seed, time_limit(args.time_limit.or(default_limit))?);
    let scene = load_scene(args.scene.as_deref(), preset, args.lego)?;
    let (target, target_name) = match &args.target {
        Some(t) => (read(t)?, t.display().to_string()),
        None => (DEFAULT_PICTURE.to_vec(), DEFAULT_PICTURE_NAME.to_string()),
    };
    let problem = ProblemBuilder::new(scene, &target, &target_name, args.gamma)?.build();
    let options = RunOptions {
        optimize: OptimizeOptions {
            method: args.method,
            layers: args.layers,
            ..OptimizeOptions::default()
        },
        export: ExportSettings {
            lego: args.lego,
            ..ExportSettings::default()
        },
        title: format!("softshadow: {target_name}"),
        ..RunOptions::default()
    };
    options
        .optimize
        .check_scene(&problem.scene)
        .map_err(anyhow::Error::msg)?;
    // The export's flags and ranges are checked against the scene now, not after optimising.
    pipeline::check_export(&problem.scene, &options.export)
        .context("run exports with export's default flags, which this scene does not allow")?;

    // One display across the stages (drawn only when stderr is a terminal).
    let bar = progress("{spinner} {elapsed_precise} {prefix} {msg}");
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let done = pipeline::run(&problem, &options, &control, &mut |p| match p {
        Progress::Stage { number, name } => stage(&bar, number, name),
        Progress::Step(s) => show_step(&bar, s),
    })?;
    super::export::print(&done.exported);
    stage(&bar, 4, "writing");
    let committed = commit(&done.files, &args.output);
    bar.finish_and_clear();
    committed?;

    let out = args.output.display();
    println!(
        "softshadow run: {target_name} in {:.1} s",
        start.elapsed().as_secs_f64()
    );
    if let Some(m) = done.postprocessed.images.metrics {
        println!(
            "  physical shadow: PSNR {:.2} dB, SSIM {:.4} (after post-processing)",
            m.psnr_db, m.ssim
        );
    }
    for (path, what) in pipeline::run_outputs(done.exported.summary.build.stl) {
        println!("  {out}/{path} {what}");
    }
    Ok(())
}
