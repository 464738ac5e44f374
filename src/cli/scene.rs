//! `softshadow scene`: print a preset, or check a scene file.

use std::path::PathBuf;

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("what").required(true).args(["preset", "check"])))]
pub struct Args {
    #[arg(long, help = super::flags::presets_help("Preset to print"))]
    preset: Option<String>,
    /// A scene file to validate and print with every default filled in.
    #[arg(long, value_name = "SCENE.json")]
    check: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let scene = match (&args.preset, &args.check) {
        (Some(name), _) => softshadow::input::preset_scene(name)?,
        (None, Some(path)) => softshadow::input::read_scene(path)?,
        (None, None) => unreachable!("clap requires one"),
    };
    super::common::say(&scene.to_json())?;
    Ok(())
}
