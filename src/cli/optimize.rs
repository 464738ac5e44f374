//! `softshadow optimize`: flags and files → [`pipeline::optimize`] with a progress bar, Ctrl-C
//! and a time limit → the design folder with its convergence log.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args as ClapArgs;

use softshadow::optimize::paper::{Accept, PaperOptions, Weighting};
use softshadow::pipeline::{self, OptimizeOptions, ProblemFiles, Work};

use super::common::{commit, named, progress, show_step, warn};
use super::flags::SearchFlags;

#[derive(ClapArgs, Debug)]
#[command(group(clap::ArgGroup::new("setup").required(true).args(["scene", "preset"])))]
pub struct Args {
    /// Scene file.
    #[arg(long, value_name = "S.json")]
    scene: Option<PathBuf>,
    /// A preset scene instead of a file (paper-fig10, small, lego-lamp, paper-fig10-film,
    /// lego-lamp-film; with light groups lego-lamp-bayer, lego-lamp-rgb3, lego-lamp-halves).
    #[arg(long, value_name = "NAME")]
    preset: Option<String>,
    /// Target picture (any common format; gray or colour, any size). A scene with light
    /// groups takes one per lighting, in lighting order (repeat the flag); a coloured lighting
    /// takes a colour picture (sRGB).
    #[arg(long, value_name = "T.png", required = true)]
    target: Vec<PathBuf>,
    /// Output design folder.
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
    #[command(flatten)]
    search: SearchFlags,
    /// Gray importance mask with the target's aspect ratio: black = 1, white = --importance-max.
    #[arg(long, value_name = "MASK.png")]
    importance: Option<PathBuf>,
    /// The user importance u(k) of a white mask pixel or an edge pixel.
    #[arg(long, value_name = "U", default_value_t = 8.0)]
    importance_max: f64,
    /// Raise the importance of the target's edges (Canny-style detector).
    #[arg(long)]
    edges: bool,
    /// Keep layer K exactly as drawn in PNG (repeatable).
    #[arg(long, value_name = "K=PNG")]
    fixed_layer: Vec<String>,
    /// Start layer K from PNG (repeatable); other layers start all portals.
    #[arg(long, value_name = "K=PNG")]
    init_layer: Vec<String>,
    /// Energy of the acceptance test (paper method).
    #[arg(long, value_parser = named::<Accept>(), default_value = "physical")]
    accept: Accept,
    /// Temperature relative to the spread of merits: σ = SIGMA × the merit of the B-th best cell.
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    sigma: f64,
    /// How cell importance weights the selection (paper method).
    #[arg(long, value_parser = named::<Weighting>(), default_value = "merit")]
    weighting: Weighting,
    /// Skip the bottom-up (importance) phase: the paper's "top-down only" variant.
    #[arg(long)]
    top_down_only: bool,
    /// Rejected batches in a row before B and K halve (the paper: 1).
    #[arg(long, value_name = "N", default_value_t = 1)]
    patience: usize,
}

pub fn run(args: Args) -> Result<()> {
    let scene_files = ProblemFiles {
        scene: args.scene.clone(),
        preset: args.preset.clone().unwrap_or_default(),
        lego: args.search.lego,
        target: None,
        gamma: args.search.gamma,
        importance: None,
        importance_max: args.importance_max,
        edges: false,
        fixed_layers: Vec::new(),
        init_layers: Vec::new(),
        lights: args.search.lights,
        flatten: false,
    };
    let scene = scene_files.read_scene()?;
    if scene.has_groups() {
        return run_lightings(args, scene);
    }
    if args.target.len() != 1 {
        anyhow::bail!(
            "--target: the scene has one lighting, so give one --target picture, not {} (a scene with light_groups takes one per lighting)",
            args.target.len()
        );
    }
    let files = ProblemFiles {
        scene: args.scene,
        preset: args.preset.unwrap_or_default(),
        lego: args.search.lego,
        target: args.target.into_iter().next(),
        gamma: args.search.gamma,
        importance: args.importance,
        importance_max: args.importance_max,
        edges: args.edges,
        fixed_layers: args.fixed_layer,
        init_layers: args.init_layer,
        lights: args.search.lights,
        flatten: args.search.flatten,
    };
    let options = OptimizeOptions {
        paper: PaperOptions {
            accept: args.accept,
            weighting: args.weighting,
            sigma: args.sigma,
            bottom_up: !args.top_down_only,
            patience: args.patience,
            ..PaperOptions::default()
        },
        ..args.search.options()
    };
    options.check().map_err(anyhow::Error::msg)?;
    let control = args.search.control()?;
    let (problem, warning) = files.prepare(&args.output, Work::Optimize, &options)?;
    warn(warning);

    // No known length: the run ends when the batch has halved down to 0, so show the batch.
    let bar = progress("{spinner} {elapsed_precise} iteration {pos} {msg}");
    let optimized = pipeline::optimize(&problem, &options, &control, &mut |s| show_step(&bar, s));
    bar.finish_and_clear();
    commit(&optimized.files(), &args.output)?;
    if let Some(line) = optimized.summary() {
        eprintln!("{}: {line}", args.output.display());
    }
    Ok(())
}

/// `optimize` on a scene with light groups: one target per lighting, the lightings optimiser,
/// a version-4 design. Flags of the single-image optimiser that it does not take are refused.
fn run_lightings(args: Args, scene: softshadow::scene::Scene) -> Result<()> {
    use softshadow::input::check_output_dir;
    use softshadow::optimize::lighting::LightingOptions;
    use softshadow::pipeline::{Effort, ErrorSpace, Layers, Method, lighting};
    let unsupported = [
        (args.importance.is_some(), "--importance"),
        (args.edges, "--edges"),
        (!args.fixed_layer.is_empty(), "--fixed-layer"),
        (!args.init_layer.is_empty(), "--init-layer"),
        (args.search.method != Method::Exact, "--method paper"),
        (args.search.layers != Layers::Binary, "--layers gray"),
        (args.search.effort != Effort::Default, "--effort"),
        (
            args.search
                .error_space
                .is_some_and(|e| e != ErrorSpace::Linear),
            "--error-space (its optimiser measures linear error)",
        ),
        (args.search.flatten, "--flatten"),
    ];
    if let Some((_, flag)) = unsupported.iter().find(|(given, _)| *given) {
        anyhow::bail!(
            "{flag}: not available for a scene with light groups (its optimiser is the exact one on binary layers)"
        );
    }
    let mut inputs = args.target.clone();
    inputs.extend(args.scene.clone());
    check_output_dir("-o", &args.output, &inputs)?;
    lighting::estimate(&scene, Work::Optimize)
        .checked()
        .map_err(anyhow::Error::msg)
        .map(warn)?;
    let targets = lighting::read_targets(&scene, &args.target, args.search.gamma)?;
    let control = args.search.control()?;
    let bar = progress("{spinner} {elapsed_precise} iteration {pos} {msg}");
    let optimized = lighting::optimize(
        &scene,
        targets,
        &LightingOptions::default(),
        &control,
        &mut |s| show_step(&bar, s),
    );
    bar.finish_and_clear();
    commit(&optimized.files(), &args.output)?;
    for line in optimized.summary().lines() {
        eprintln!("{}: {line}", args.output.display());
    }
    Ok(())
}
