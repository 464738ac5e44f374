//! `softshadow postprocess`: a design folder in, a [`PostprocessRequest`]'s fabrication-ready
//! design folder out (§4.3), with `postprocess.json` beside it and a summary on stdout.

use anyhow::Context;

use softshadow::pipeline::PostprocessRequest;
use softshadow::postprocess::{DEFAULT_EPSILON, PostOptions};

use super::common::{prepared, say, warn};
use super::flags::DesignFolders;

#[derive(clap::Args, Debug)]
#[command(mut_arg("output",
    |a| a.help("Output design folder (same layout, plus postprocess.json)")))]
pub struct Args {
    #[command(flatten)]
    folders: DesignFolders,
    /// Width of the solid frame around every layer, in cells (at least 1).
    #[arg(long, value_name = "CELLS", default_value_t = 2)]
    frame_width: usize,
    /// Smallest cost of one new path cell, in squared-error units (brightness in [0, 1]).
    #[arg(long, value_name = "E", default_value_t = DEFAULT_EPSILON)]
    epsilon: f64,
    /// Passes of the final polish (flips keeping every layer one piece); 0: the paper's §4.3 alone.
    #[arg(long, value_name = "PASSES", default_value_t = 4)]
    polish: usize,
    /// Stop after about this many seconds: pieces not yet searched are removed, the polish stops.
    #[arg(long, value_name = "SECONDS")]
    time_limit: Option<f64>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let request = PostprocessRequest {
        options: PostOptions {
            frame_width: args.frame_width,
            epsilon: args.epsilon,
            polish_passes: args.polish,
        },
        design: args.folders.design,
        output: args.folders.output,
        time_limit: args.time_limit,
    };
    let input = prepared(request.prepare())?;
    let (files, summary) = request
        .postprocess(&input, &mut |w| warn(Some(w)))
        .with_context(|| request.design.display().to_string())?;
    files.commit(&request.output)?;
    say(&format!("{summary}wrote {}", request.output.display()))?;
    Ok(())
}
