//! `softshadow optimize`: flags and files → [`pipeline::optimize`] with a progress bar, Ctrl-C
//! and a time limit → the design folder with its convergence log.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args as ClapArgs;

use softshadow::optimize::exact::ExactOptions;
use softshadow::optimize::paper::{Accept, PaperOptions, Weighting};
use softshadow::pipeline::{
    self, Effort, Layers, Method, OptimizeOptions, ProblemFiles, Work, time_limit,
};

use super::common::{check_out_dir, check_work, commit, control, named, progress, show_step};

#[derive(ClapArgs, Debug)]
#[command(group(clap::ArgGroup::new("setup").required(true).args(["scene", "preset"])))]
pub struct Args {
    /// Scene file.
    #[arg(long, value_name = "S.json")]
    scene: Option<PathBuf>,
    /// A preset scene instead of a file (paper-fig10, small, lego-lamp, paper-fig10-film,
    /// lego-lamp-film).
    #[arg(long, value_name = "NAME")]
    preset: Option<String>,
    /// Target picture (any common format; gray or colour, any size).
    #[arg(long, value_name = "T.png")]
    target: PathBuf,
    /// Output design folder.
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
    /// Optimiser.
    #[arg(long, value_parser = named::<Method>(), default_value = "exact")]
    method: Method,
    /// How long the exact method searches past its first local minimum: fast (the greedy
    /// descents), default (annealing and swap moves on every level), best (then reheats until
    /// --time-limit).
    #[arg(long, value_parser = named::<Effort>(), default_value = "default")]
    effort: Effort,
    /// Layer kind: binary cells, or gray film cells (film builds or none; fixed layers stay
    /// binary).
    #[arg(long, value_parser = named::<Layers>(), default_value = "binary")]
    layers: Layers,
    /// Random seed; the same seed and inputs give byte-identical layer and shadow images.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Stop after this many seconds, keeping the best design so far; the design's images are
    /// made within the limit too.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    time_limit: Option<f64>,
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
    /// Raise target values to this power first (2.2 for sRGB pictures).
    #[arg(long, value_name = "G", default_value_t = 1.0)]
    gamma: f64,
    /// Snap the scene's layer heights to LEGO plate multiples (3.2 mm) before optimising, so
    /// the design is made at the heights the LEGO body holds it at (`export --lego` needs it).
    #[arg(long)]
    lego: bool,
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
    let files = ProblemFiles {
        scene: args.scene,
        preset: args.preset.unwrap_or_default(),
        lego: args.lego,
        target: Some(args.target),
        gamma: args.gamma,
        importance: args.importance,
        importance_max: args.importance_max,
        edges: args.edges,
        fixed_layers: args.fixed_layer,
        init_layers: args.init_layer,
    };
    let options = OptimizeOptions {
        method: args.method,
        layers: args.layers,
        paper: PaperOptions {
            accept: args.accept,
            weighting: args.weighting,
            sigma: args.sigma,
            bottom_up: !args.top_down_only,
            patience: args.patience,
            ..PaperOptions::default()
        },
        exact: ExactOptions::of(args.effort),
        ..OptimizeOptions::default()
    };
    files.check()?;
    options.check().map_err(anyhow::Error::msg)?;
    let control = control(args.seed, time_limit(args.time_limit)?);
    check_out_dir("-o", &args.output, &files.inputs())?;
    let scene = files.read_scene()?;
    options.check_scene(&scene).map_err(anyhow::Error::msg)?;
    check_work(&scene, Work::Optimize)?;
    let problem = files.read_on(scene)?;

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
