//! `softshadow run`: flags → [`pipeline::run`] (optimize, post-process, export, report) with one
//! progress display → every stage's files under one folder, written in a single atomic commit.
//!
//! Layout: `DIR/optimize/` (the optimised design), `DIR/postprocess/` (the fabrication-ready
//! design and `postprocess.json`), `DIR/export/` (STL, sheets, glTF, LEGO plan) and
//! `DIR/report.html`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args as ClapArgs;
use indicatif::ProgressBar;

use softshadow::export::print::Bed;
use softshadow::pipeline::{
    self, DEFAULT_PRESET, Effort, ExportSettings, Layers, Method, OptimizeOptions, ProblemFiles,
    Progress, RunOptions, Work, time_limit,
};

use super::common::{check_out_dir, check_work, commit, control, progress, say, show_step};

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
    /// Search effort of the exact method: fast, default or best (best runs to --time-limit).
    #[arg(long, value_name = "LEVEL", value_parser = str::parse::<Effort>, default_value = "default")]
    effort: Effort,
    /// Layer kind: binary (default) or gray film cells (film builds or none).
    #[arg(long, value_name = "KIND", value_parser = str::parse::<Layers>, default_value = "binary")]
    layers: Layers,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Seconds the whole run may take, post-processing included (without it: none, but 40 s
    /// for the optimiser with the default lego-lamp preset).
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    time_limit: Option<f64>,
    /// Raise target values to this power first (2.2 for sRGB pictures).
    #[arg(long, value_name = "G", default_value_t = 1.0)]
    gamma: f64,
    /// Snap the scene's layer heights to LEGO plate multiples before optimising, and export
    /// for the LEGO body.
    #[arg(long)]
    lego: bool,
    /// The printer's bed, WIDTHxDEPTH in mm (see `softshadow export --bed`).
    #[arg(long, value_name = "WxD", value_parser = str::parse::<Bed>)]
    bed: Option<Bed>,
}

/// Show which stage is running on the run's one progress display.
fn stage(bar: &ProgressBar, n: usize, what: &str) {
    bar.set_prefix(format!("[{n}/4] {what}"));
    bar.set_message("");
    bar.tick();
}

pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let files = ProblemFiles {
        scene: args.scene,
        preset: args.preset.unwrap_or(DEFAULT_PRESET.into()),
        lego: args.lego,
        target: args.target,
        gamma: args.gamma,
        ..ProblemFiles::default()
    };
    check_out_dir("-o", &args.output, &files.inputs())?;
    files.check()?;
    let control = control(args.seed, time_limit(args.time_limit)?);
    let scene = files.read_scene()?;
    check_work(&scene, Work::Run)?;
    let problem = files.read_on(scene)?;
    let options = RunOptions {
        optimize: OptimizeOptions {
            method: args.method,
            exact: softshadow::optimize::exact::ExactOptions::of(args.effort),
            layers: args.layers,
            ..OptimizeOptions::default()
        },
        export: ExportSettings {
            lego: args.lego,
            bed: args.bed,
            ..ExportSettings::default()
        },
        title: format!("softshadow: {}", files.target_name()),
        optimiser_limit: files
            .run_default_limit()
            .filter(|_| args.time_limit.is_none()),
        ..RunOptions::default()
    };
    pipeline::check_run(&problem.scene, &options)?;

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
    let seconds = start.elapsed().as_secs_f64();
    say(&done
        .summary(&files.target_name(), &args.output, seconds)
        .join("\n"));
    Ok(())
}
