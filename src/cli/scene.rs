//! `softshadow scene`: print a preset, or check a scene file.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args as ClapArgs;

#[derive(ClapArgs, Debug)]
#[command(group(clap::ArgGroup::new("what").required(true).args(["preset", "check"])))]
pub struct Args {
    /// Preset to print: paper-fig10, small, lego-lamp, paper-fig10-film or lego-lamp-film.
    #[arg(long)]
    preset: Option<String>,
    /// A scene file to validate and print with every default filled in.
    #[arg(long, value_name = "SCENE.json")]
    check: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<()> {
    let scene = match (&args.preset, &args.check) {
        (Some(name), _) => softshadow::input::preset_scene(name)?,
        (None, Some(path)) => softshadow::input::read_scene(path)?,
        (None, None) => unreachable!("clap requires one"),
    };
    println!("{}", scene.to_json());
    Ok(())
}
