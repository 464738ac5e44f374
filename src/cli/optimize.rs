//! `softshadow optimize`: flags and files → [`pipeline::optimize`] with a progress bar, Ctrl-C
//! and a time limit → the design folder with its convergence log.

use std::path::PathBuf;

use anyhow::{Result, anyhow, bail};
use clap::Args as ClapArgs;

use softshadow::optimize::paper::{Accept, PaperOptions, Weighting};
use softshadow::pipeline::{self, Layers, Method, OptimizeOptions, ProblemBuilder, layer_spec};

use super::common::{
    check_gamma, check_not_input, check_out_dir, commit, control, load_scene, named, progress,
    read, show_step, time_limit,
};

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
    /// Layer kind: binary cells, or gray film cells (film builds or none; fixed layers stay
    /// binary).
    #[arg(long, value_parser = named::<Layers>(), default_value = "binary")]
    layers: Layers,
    /// Random seed; the same seed and inputs give byte-identical layer and shadow images.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Stop after this many seconds, keeping the best design so far.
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

/// Read every input file and build the problem, checking each input as it is read.
fn problem(args: &Args) -> Result<softshadow::optimize::Problem> {
    let preset = args.preset.as_deref().unwrap_or("");
    let scene = load_scene(args.scene.as_deref(), preset, args.lego)?;
    let shown = args.target.display().to_string();
    let mut builder = ProblemBuilder::new(scene, &read(&args.target)?, &shown, args.gamma)?;
    if let Some(p) = &args.importance {
        builder = builder.mask(&read(p)?, &p.display().to_string(), args.importance_max)?;
    }
    if args.edges {
        builder = builder.edges(args.importance_max);
    }
    let n = builder.scene().layers.len();
    let mut given = vec![None::<&str>; n];
    for (flag, list, fixed) in [
        ("--fixed-layer", &args.fixed_layer, true),
        ("--init-layer", &args.init_layer, false),
    ] {
        for text in list {
            let (k, path) = layer_spec(text, n).map_err(|e| anyhow!("{flag} {text:?}: {e}"))?;
            let path = PathBuf::from(path);
            if let Some(prev) = given[k] {
                bail!("{flag} {text:?}: layer {k} is already given by {prev}");
            }
            given[k] = Some(flag);
            builder = builder.layer(k, fixed, &read(&path)?, &path.display().to_string())?;
        }
    }
    Ok(builder.build())
}

pub fn run(args: Args) -> Result<()> {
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
        ..OptimizeOptions::default()
    };
    check_gamma(args.gamma)?;
    options.check().map_err(anyhow::Error::msg)?;
    if !(args.importance_max.is_finite() && args.importance_max >= 1.0) {
        bail!(
            "--importance-max {}: must be at least 1",
            args.importance_max
        );
    }
    let control = control(args.seed, time_limit(args.time_limit)?);
    check_out_dir(&args.output)?;
    let layer_files = args.fixed_layer.iter().chain(&args.init_layer);
    let layer_files = layer_files.filter_map(|a| a.split_once('=').map(|(_, p)| PathBuf::from(p)));
    let inputs: Vec<PathBuf> = [&args.scene, &Some(args.target.clone()), &args.importance]
        .into_iter()
        .flatten()
        .cloned()
        .chain(layer_files)
        .collect();
    check_not_input("-o", &args.output, &inputs)?;
    let problem = problem(&args)?;
    options
        .check_scene(&problem.scene)
        .map_err(anyhow::Error::msg)?;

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
