//! `softshadow optimize`: flags → an [`OptimizeRequest`] → its optimiser (the lightings' one for
//! a scene with light groups) with a progress bar, Ctrl-C and a time limit → the design folder
//! with its convergence log.

use std::path::PathBuf;

use softshadow::optimize::paper::{Accept, PaperOptions, Weighting};
use softshadow::pipeline::ProblemFiles;

use super::common::{named, prepared, progress, show};
use super::flags::SearchFlags;

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("setup").required(true).args(["scene", "preset"])))]
pub struct Args {
    /// Target picture, any common format (docs/format.md#target-pictures); a scene with light
    /// groups takes one per lighting, in lighting order (repeat the flag; docs/colour.md).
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

pub fn run(args: Args) -> anyhow::Result<()> {
    let mut request = args.search.request(args.target, args.output);
    request.files = ProblemFiles {
        importance: args.importance,
        importance_max: args.importance_max,
        edges: args.edges,
        fixed_layers: args.fixed_layer,
        init_layers: args.init_layer,
        ..request.files
    };
    request.options.paper = PaperOptions {
        accept: args.accept,
        weighting: args.weighting,
        sigma: args.sigma,
        bottom_up: !args.top_down_only,
        patience: args.patience,
        ..PaperOptions::default()
    };
    let control = args.search.control()?;
    let input = prepared(request.prepare())?;
    // No known length: the run ends when the batch has halved down to 0, so show the batch.
    let bar = progress("{spinner} {elapsed_precise} iteration {pos} {msg}");
    let (files, summary) = request.optimize(input, &control, &mut |p| show(&bar, p));
    bar.finish_and_clear();
    files.commit(&request.output)?;
    for line in summary.lines() {
        eprintln!("{}: {line}", request.output.display());
    }
    Ok(())
}
