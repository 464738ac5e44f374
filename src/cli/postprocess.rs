//! `softshadow postprocess`: a design folder in, a [`PostprocessRequest`]'s fabrication-ready
//! design folder out (§4.3), with `postprocess.json` beside it and a summary on stdout.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args as ClapArgs;

use softshadow::pipeline::PostprocessRequest;
use softshadow::postprocess::{DEFAULT_EPSILON, PostOptions};

use super::common::{commit, prepared, say, warn};

#[derive(ClapArgs, Debug)]
pub struct Args {
    /// The design folder or its design.json.
    #[arg(long, value_name = "D.json")]
    design: PathBuf,
    /// Output design folder (same layout, plus postprocess.json).
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
    /// Width of the solid frame around every layer, in cells (at least 1).
    #[arg(long, value_name = "CELLS", default_value_t = 2)]
    frame_width: usize,
    /// Smallest cost of one new path cell, in squared-error units (brightness in [0, 1]).
    #[arg(long, value_name = "E", default_value_t = DEFAULT_EPSILON)]
    epsilon: f64,
    /// Passes of the final polish (single-cell flips that lower the physical error and keep
    /// every layer one piece); 0 runs the paper's §4.3 alone.
    #[arg(long, value_name = "PASSES", default_value_t = 4)]
    polish: usize,
    /// Stop after about this many seconds: floating pieces not yet searched are removed (every
    /// layer stays one piece) and the polish stops.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    time_limit: Option<f64>,
}

pub fn run(args: Args) -> Result<()> {
    let request = PostprocessRequest {
        options: PostOptions {
            frame_width: args.frame_width,
            epsilon: args.epsilon,
            polish_passes: args.polish,
        },
        design: args.design,
        output: args.output,
        time_limit: args.time_limit,
    };
    let input = prepared(request.prepare())?;
    let (files, summary) = request
        .postprocess(&input, &mut |w| warn(Some(w.to_string())))
        .with_context(|| request.design.display().to_string())?;
    commit(&files, &request.output)?;
    say(&format!("{summary}wrote {}", request.output.display()));
    Ok(())
}
