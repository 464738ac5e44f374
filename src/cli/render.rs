//! `softshadow render`: the physical (built or ideal) or fractional shadow of a design or of layer images,
//! made by [`pipeline::render`].

use std::path::PathBuf;

use anyhow::Result;
use clap::Args as ClapArgs;

use softshadow::pipeline::{self, LightsChoice, Model, RenderFiles, Work};

use softshadow::input::{check_output_dir, check_output_file};

use super::common::{check_work, commit, named, write_out};

#[derive(ClapArgs, Debug)]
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
    /// Also write DIR/NN.png: the physical image with the layers engaged one by one from the
    /// lights down (Fig. 12 of the paper).
    #[arg(long, value_name = "DIR")]
    cumulative: Option<PathBuf>,
    /// Render what the exported sheets print (a design on film): every gray layer as its
    /// halftone at DPI, dot by dot, each light-to-pixel beam averaged over the pixel's area
    /// (docs/halftone.md). With a target it prints the PSNR and SSIM of that (`psnr_db`), of
    /// the continuous cells with the same beams (`cells_`) and of the optimiser's
    /// point-sampled prediction (`continuous_`).
    #[arg(long, value_name = "DPI", requires = "design", conflicts_with_all = ["model", "cumulative"])]
    halftone: Option<u32>,
    /// Sub-pixels per pixel side of the --halftone render (beams per pixel = this squared).
    #[arg(long, value_name = "N", default_value_t = 1, requires = "halftone")]
    subpixels: usize,
    /// The lights: the scene's light_model, or ideal points (to compare a design's shadow
    /// under both).
    #[arg(long, value_parser = named::<LightsChoice>(), default_value = "model")]
    lights: LightsChoice,
}

pub fn run(args: Args) -> Result<()> {
    let files = RenderFiles {
        design: args.design.clone(),
        scene: args.scene.clone(),
        layers: args.layer.clone(),
    };
    let inputs = files.inputs();
    check_output_file("-o", &args.output, &inputs)?;
    if let Some(dir) = &args.cumulative {
        check_output_dir("--cumulative", dir, &inputs)?;
    }
    let mut d = files.read()?;
    if args.lights == LightsChoice::Ideal {
        d.scene = d.scene.without_light_model();
    }
    check_work(&d.scene, Work::Render)?;
    if d.scene.has_groups() {
        return render_lightings(&args, d);
    }
    let printed = args.halftone.map(|dpi| (dpi, args.subpixels));
    let wanted = args.cumulative.is_some();
    let out = pipeline::render_design(&d, args.model, wanted, printed)?;
    // The folder first: when it cannot be written the image is left as it was.
    if let Some(dir) = &args.cumulative {
        commit(&out.cumulative, dir)?;
    }
    write_out(&args.output, &out.image.bytes)?;
    print!("{}", out.lines);
    Ok(())
}

/// `render` of a scene with light groups: the physical image of every lighting, written as
/// `STEM-NN.png` beside `-o` (colour lightings as sRGB-encoded RGB), with each lighting's
/// metrics when the design has targets.
fn render_lightings(args: &Args, d: softshadow::design::Design) -> Result<()> {
    use softshadow::colour::Transfer;
    use softshadow::design::{LightingDesign, LightingTarget, read_lighting_design};
    use softshadow::pipeline::lighting::is_colour_lighting;
    if args.model != Model::Physical || args.cumulative.is_some() || args.halftone.is_some() {
        anyhow::bail!(
            "a scene with light groups renders only its physical image per lighting (no --model, --cumulative or --halftone)"
        );
    }
    let warning = softshadow::pipeline::lighting::estimate(&d.scene, Work::Render).checked();
    super::common::warn(warning.map_err(anyhow::Error::msg)?);
    let with_targets = d.is_lighting();
    let design = match (&args.design, with_targets) {
        (Some(path), true) => {
            let mut ld = read_lighting_design(path)?;
            ld.design.scene = d.scene;
            ld
        }
        _ => {
            let n = d.scene.pixel_count();
            let targets = (0..d.scene.lighting_count())
                .map(|l| {
                    let colour = is_colour_lighting(&d.scene, l);
                    LightingTarget {
                        colour,
                        encoded: vec![[0; 3]; n],
                        transfer: if colour {
                            Transfer::Srgb
                        } else {
                            Transfer::Gamma(1.0)
                        },
                    }
                })
                .collect();
            LightingDesign { design: d, targets }
        }
    };
    let stem = args
        .output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "shadow".into());
    let dir = args.output.parent().unwrap_or(std::path::Path::new(""));
    let inputs = RenderFiles {
        design: args.design.clone(),
        scene: args.scene.clone(),
        layers: args.layer.clone(),
    }
    .inputs();
    for l in 0..design.design.scene.lighting_count() {
        check_output_file("-o", &dir.join(format!("{stem}-{l:02}.png")), &inputs)?;
    }
    let images = design.images();
    for (l, png) in images.shadows.iter().enumerate() {
        let path = dir.join(format!("{stem}-{l:02}.png"));
        write_out(&path, &png.bytes)?;
        let mut line = format!("lighting {l}: {}", path.display());
        if with_targets {
            let m = &images.metrics[l];
            line.push_str(&format!(
                ", physical PSNR R {:.2} G {:.2} B {:.2} dB (mean {:.2}), CIEDE2000 mean {:.2}",
                m.psnr_db[0], m.psnr_db[1], m.psnr_db[2], m.mean_psnr_db, m.ciede2000
            ));
        }
        println!("{line}");
    }
    Ok(())
}
