//! Flag parsing, progress display and writing each command's files. Only this module knows
//! about clap and terminals; it turns raw flags into library requests, whose `prepare` checks
//! and reads the inputs, and calls the stages.

mod common;
mod export;
mod flags;
mod optimize;
mod postprocess;
mod render;
mod run;
mod scene;
mod tolerance;

use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser};

/// Soft shadow art: layers of blocker/portal cells that cast a grayscale picture as a soft
/// shadow under an array of point lights.
#[derive(Parser, Debug)]
#[command(name = "softshadow", version, about, long_about = None)]
enum Cli {
    /// Print a preset scene, or check and print a scene file with its defaults filled in.
    Scene(scene::Args),
    /// Render the shadow of a design, or of a scene and layer images.
    Render(render::Args),
    /// Optimise layers so their physical shadow matches a target picture.
    Optimize(optimize::Args),
    /// Make a design fabrication-ready: indecisive cells filled, every layer one piece.
    Postprocess(postprocess::Args),
    /// Fabrication files: STL layers, transparency sheets, glTF scene, LEGO frame and plan.
    Export(export::Args),
    /// The whole pipeline: optimize, post-process, export and an HTML report in one folder.
    Run(run::Args),
    /// How the shadow's PSNR changes with each layer and the LED panel built slightly off.
    Tolerance(tolerance::Args),
}

/// Run the command line; every user error ends as one line on stderr and exit status 1 (2 for
/// bad flags).
pub fn main() -> ExitCode {
    let result = match parse() {
        Err(e) => return flag_error(e),
        Ok(Cli::Scene(a)) => scene::run(a),
        Ok(Cli::Render(a)) => render::run(a),
        Ok(Cli::Optimize(a)) => optimize::run(a),
        Ok(Cli::Postprocess(a)) => postprocess::run(a),
        Ok(Cli::Export(a)) => export::run(a),
        Ok(Cli::Run(a)) => run::run(a),
        Ok(Cli::Tolerance(a)) => tolerance::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail(&format!("{e:#}"), 1),
    }
}

/// The command line, every flag that takes a value taking a negative number as that value, so
/// that `--seed -1` is refused by the flag's own rule, not as an unknown flag `-1`.
fn parse() -> Result<Cli, clap::Error> {
    let negative = |a: clap::Arg| {
        let takes = a.get_action().takes_values();
        a.allow_negative_numbers(takes)
    };
    let command = Cli::command().mut_subcommands(|c| c.mut_args(negative));
    Cli::from_arg_matches(&command.try_get_matches()?)
}

/// Help and version go to stdout as clap writes them; a bad flag is one line on stderr.
fn flag_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind::*;
    let code = match e.kind() {
        DisplayHelp | DisplayVersion => 0,
        DisplayHelpOnMissingArgumentOrSubcommand => 2,
        _ => {
            // Its first paragraph, so that a list of missing flags on the next lines is named.
            let line = softshadow::format::first_paragraph(&e.to_string());
            let line = line.as_deref().unwrap_or("invalid arguments");
            return fail(&format!("{line} (see softshadow --help)"), 2);
        }
    };
    let _ = e.print();
    ExitCode::from(code)
}

/// The one way a command fails: `message` as one line on stderr, exit status `code`.
fn fail(message: &str, code: u8) -> ExitCode {
    eprintln!("softshadow: error: {}", message.replace('\n', " "));
    ExitCode::from(code)
}
