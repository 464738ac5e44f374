//! `softshadow render`: the physical (built or ideal) or fractional shadow of a design or of
//! layer images, or every lighting's of a scene with light groups, made by [`RenderRequest`].

use std::path::PathBuf;

use softshadow::atomic::write_file;
use softshadow::pipeline::{LightsChoice, Model, RenderFiles, RenderRequest};

use super::common::{named, prepared};

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["design", "scene"])))]
pub struct Args {
    /// A design folder or its design.json.
    #[arg(long, value_name = "D.json", conflicts_with_all = ["scene", "layer"])]
    design: Option<PathBuf>,
    /// A scene file, used with one --layer per scene layer.
    #[arg(long, value_name = "S.json", requires = "layer")]
    scene: Option<PathBuf>,
    /// Layer images in the scene's layer order.
    #[arg(long, value_name = "L.png", num_args = 1..)]
    layer: Vec<PathBuf>,
    /// Output PNG (8-bit gray, round(255·I)).
    #[arg(short, long, value_name = "OUT.png")]
    output: PathBuf,
    /// Which image to render.
    #[arg(long, value_parser = named::<Model>(), default_value = "physical")]
    model: Model,
    /// Also write DIR/NN.png: the physical image, layers engaged one by one from the lights down.
    #[arg(long, value_name = "DIR")]
    cumulative: Option<PathBuf>,
    /// Render what the sheets print, at DPI (docs/halftone.md#the-render-of-what-is-printed).
    #[arg(long, value_name = "DPI", requires = "design", conflicts_with_all = ["model", "cumulative"])]
    halftone: Option<u32>,
    /// Sub-pixels per pixel side of the --halftone render (beams per pixel = this squared).
    #[arg(long, value_name = "N", default_value_t = 1, requires = "halftone")]
    subpixels: usize,
    /// The lights: the scene's light_model, or ideal points for comparison (docs/lights.md).
    #[arg(long, value_parser = named::<LightsChoice>(), default_value = "model")]
    lights: LightsChoice,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let request = RenderRequest {
        files: RenderFiles {
            design: args.design,
            scene: args.scene,
            layers: args.layer,
        },
        output: args.output,
        model: args.model,
        cumulative: args.cumulative,
        halftone: args.halftone.map(|dpi| (dpi, args.subpixels)),
        lights: args.lights,
    };
    let input = prepared(request.read())?;
    let out = request.render(&input)?;
    // The folder first: when it cannot be written the images are left as they were.
    if let Some((dir, files)) = &out.cumulative {
        files.commit(dir)?;
    }
    for image in &out.images {
        write_file(&image.path, &image.bytes)?;
        super::common::out(&image.text)?;
    }
    Ok(())
}
