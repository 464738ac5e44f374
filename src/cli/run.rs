//! `softshadow run`: flags → [`pipeline::run`] (optimize, post-process, export, report) with one
//! progress display → every stage's files under one folder, written in a single atomic commit.
//!
//! Layout: `DIR/optimize/` (the optimised design), `DIR/postprocess/` (the fabrication-ready
//! design and `postprocess.json`), `DIR/export/` (STL, sheets, glTF, LEGO plan) and
//! `DIR/report.html`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use clap::Args as ClapArgs;
use indicatif::ProgressBar;

use softshadow::atomic::FileSet;
use softshadow::pipeline::{self, DEFAULT_PRESET, Exported, ProblemFiles, Progress, Work};

use super::common::{commit, progress, say, show_step, warn};
use super::flags::{ExportFlags, SearchFlags};

// Where `run` differs from `optimize` in the shared flags: its limit covers every stage.
#[derive(ClapArgs, Debug)]
#[command(mut_arg("time_limit", |a| a.help("Seconds the whole run may take, post-processing \
    included (without it: none, but 40 s for the optimiser with the default lego-lamp preset)")))]
pub struct Args {
    /// Target picture (any common format). Without one, an embedded portrait is used.
    #[arg(value_name = "TARGET")]
    target: Option<PathBuf>,
    /// A target picture per lighting of a scene with light groups, in lighting order (repeat
    /// the flag; a coloured lighting takes a colour picture). For a plain scene, the same as
    /// TARGET.
    #[arg(long = "target", value_name = "T.png")]
    targets: Vec<PathBuf>,
    /// Preset scene (paper-fig10, small, lego-lamp, paper-fig10-film, lego-lamp-film).
    #[arg(long, value_name = "NAME", conflicts_with = "scene")]
    preset: Option<String>,
    /// A scene file instead of a preset.
    #[arg(long, value_name = "S.json")]
    scene: Option<PathBuf>,
    /// Output folder.
    #[arg(short, long, value_name = "DIR", default_value = "softshadow-out")]
    output: PathBuf,
    #[command(flatten)]
    search: SearchFlags,
    #[command(flatten)]
    export: ExportFlags,
}

/// Run the stages in `go` under one progress display (drawn only when stderr is a terminal),
/// then print the export's lines and commit the run's files (`parts`: its export and files)
/// to `out`.
fn staged<T>(
    out: &Path,
    go: impl FnOnce(&mut dyn FnMut(Progress)) -> Result<T>,
    parts: impl Fn(&T) -> (&Exported, &FileSet),
) -> Result<T> {
    let bar = progress("{spinner} {elapsed_precise} {prefix} {msg}");
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let done = go(&mut |p| match p {
        Progress::Stage { number, name } => stage(&bar, number, name),
        Progress::Step(s) => show_step(&bar, s),
        Progress::Warning(w) => bar.suspend(|| warn(Some(w.to_string()))),
    })?;
    let (exported, files) = parts(&done);
    super::export::print(exported);
    stage(&bar, 4, "writing");
    let committed = commit(files, out);
    bar.finish_and_clear();
    committed?;
    Ok(done)
}

/// Show which stage is running on the run's one progress display.
fn stage(bar: &ProgressBar, n: usize, what: &str) {
    bar.set_prefix(format!("[{n}/4] {what}"));
    bar.set_message("");
    bar.tick();
}

pub fn run(mut args: Args) -> Result<()> {
    let start = Instant::now();
    // TARGET and --target name the targets alike, in order.
    let mut targets: Vec<PathBuf> = args.target.take().into_iter().collect();
    targets.append(&mut args.targets);
    let preset = args.preset.clone().unwrap_or(DEFAULT_PRESET.into());
    let files = args.search.files(args.scene.clone(), preset);
    files.check()?;
    let scene = files.read_scene()?;
    if scene.has_groups() {
        return run_lightings(args, files, scene, targets, start);
    }
    if targets.len() > 1 {
        anyhow::bail!(
            "--target: the scene has one lighting, so give one target picture, not {} (a scene with light_groups takes one per lighting)",
            targets.len()
        );
    }
    let files = ProblemFiles {
        target: targets.pop(),
        ..files
    };
    let control = args.search.control()?;
    let export = args.export.settings(args.search.lego, None);
    let limited = args.search.time_limit.is_some();
    let options = files.run_options(args.search.options(), export, limited);
    options.optimize.check().map_err(anyhow::Error::msg)?;
    let (problem, warning) = files.prepare(&args.output, Work::Run, &options.optimize)?;
    warn(warning);
    pipeline::check_run(&problem.scene, &options)?;

    let done = staged(
        &args.output,
        |p| Ok(pipeline::run(&problem, &options, &control, p)?),
        |d| (&d.exported, &d.files),
    )?;
    let seconds = start.elapsed().as_secs_f64();
    say(&done
        .summary(&files.target_name(), &args.output, seconds)
        .join("\n"));
    Ok(())
}

/// `run` on a scene with light groups: one target per lighting, the lightings optimiser, the
/// post-processing on the combined error, the export (one LED pattern per lighting) and a
/// report of every lighting. Flags of the single-image optimiser it does not take are refused.
fn run_lightings(
    args: Args,
    files: ProblemFiles,
    scene: softshadow::scene::Scene,
    targets: Vec<PathBuf>,
    start: Instant,
) -> Result<()> {
    use softshadow::input::check_output_dir;
    use softshadow::pipeline::lighting;
    let s = &args.search;
    if let Some(flag) = pipeline::refused_with_groups(&files, &s.options(), s.error_space) {
        anyhow::bail!(
            "{flag}: not available for a scene with light groups (its optimiser is the exact one on binary layers)"
        );
    }
    if targets.is_empty() {
        anyhow::bail!(
            "--target: the scene has {} lightings (light_groups): give one --target picture per lighting, in lighting order",
            scene.lighting_count()
        );
    }
    let mut inputs = targets.clone();
    inputs.extend(args.scene.clone());
    check_output_dir("-o", &args.output, &inputs)?;
    let control = s.control()?;
    let export = args.export.settings(s.lego, None);
    let limited = s.time_limit.is_some();
    let mut options = files.run_options(s.options(), export, limited);
    let names: Vec<String> = targets.iter().map(|t| t.display().to_string()).collect();
    options.title = format!("softshadow: {}", names.join(" + "));
    pipeline::check_export(&scene, &options.export)?;
    warn(
        lighting::estimate(&scene, Work::Run)
            .checked()
            .map_err(anyhow::Error::msg)?,
    );
    let pictures = lighting::read_targets(&scene, &targets, s.gamma)?;
    let done = staged(
        &args.output,
        |p| Ok(lighting::run(&scene, pictures, &options, &control, p)?),
        |d| (&d.exported, &d.files),
    )?;
    say(&done
        .summary(
            &names.join(", "),
            &args.output,
            start.elapsed().as_secs_f64(),
        )
        .join("\n"));
    Ok(())
}
