//! `softshadow postprocess`: a design folder in, [`pipeline::postprocess`]'s fabrication-ready
//! design folder out (§4.3), with `postprocess.json` beside it and a summary on stdout.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args as ClapArgs;

use softshadow::pipeline::{self, Work, postprocess_summary, read_design_into, time_limit};
use softshadow::postprocess::{DEFAULT_EPSILON, PostOptions};

use super::common::{check_work, commit, say};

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
    let options = PostOptions {
        frame_width: args.frame_width,
        epsilon: args.epsilon,
        polish_passes: args.polish,
    };
    options.check()?;
    let limit = time_limit(args.time_limit)?;
    let design = read_design_into(&args.design, &[], &args.output)?;
    if design.scene.has_groups() {
        return run_lightings(&args, &design, &options, limit);
    }
    check_work(&design.scene, Work::Postprocess)?;
    let done = pipeline::postprocess_within(&design, &options, limit)
        .with_context(|| args.design.display().to_string())?;
    commit(&done.files(), &args.output)?;
    say(&format!(
        "{}wrote {}",
        postprocess_summary(&done.report),
        args.output.display()
    ));
    Ok(())
}

/// `postprocess` of a design with light groups: costs from the error over every lighting and
/// channel, a version-4 design out.
fn run_lightings(
    args: &Args,
    design: &softshadow::design::Design,
    options: &PostOptions,
    limit: Option<std::time::Duration>,
) -> Result<()> {
    if !design.is_lighting() {
        anyhow::bail!(
            "{}: a scene with light groups but no target per lighting (not a {} design): optimise it with `softshadow optimize`, one --target per lighting",
            args.design.display(),
            softshadow::design::FORMAT_V4
        );
    }
    pipeline::lighting::estimate(&design.scene, Work::Postprocess)
        .checked()
        .map_err(anyhow::Error::msg)
        .map(super::common::warn)?;
    let ld = softshadow::design::read_lighting_design(&args.design)?;
    let before = ld.images();
    let done = pipeline::lighting::postprocess(&ld, options, limit)
        .with_context(|| args.design.display().to_string())?;
    commit(&done.files(), &args.output)?;
    say(&format!(
        "{}wrote {}",
        done.summary(Some(&before)),
        args.output.display()
    ));
    Ok(())
}
