//! `softshadow render`: the physical (built or ideal) or fractional shadow of a design or of layer images,
//! made by [`pipeline::render`].

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args as ClapArgs;

use softshadow::atomic::write_file;
use softshadow::design::{input_files, read_design};
use softshadow::imageio;
use softshadow::pipeline::{self, Model};

use super::common::{
    check_not_input, check_out_dir, check_out_file, commit, named, read, read_scene,
};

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
}

/// `--halftone`: the printed shadow of a film design, beam-integrated.
fn printed(args: &Args, design: &softshadow::design::Design, dpi: u32) -> Result<()> {
    use softshadow::render::halftone::{beam_shadow, cell_fields, printed_fields};
    if !matches!(design.scene.build, Some(softshadow::scene::Build::Film(_))) {
        bail!(
            "--halftone: the design is not built on film (no build.film section), so nothing is halftoned"
        );
    }
    if !(1..=8).contains(&args.subpixels) {
        bail!("--subpixels {} must be between 1 and 8", args.subpixels);
    }
    softshadow::export::halftone::check_dpi(&design.scene, dpi)?;
    let shadow = beam_shadow(&design.scene, &printed_fields(design, dpi), args.subpixels);
    let [w, h] = design.scene.screen.pixels;
    write_file(
        &args.output,
        &softshadow::design::Png::gray(w, h, shadow.to_gray8()).bytes,
    )
    .with_context(|| format!("{}: cannot write", args.output.display()))?;
    if let Some(t) = &design.target {
        let cells = beam_shadow(&design.scene, &cell_fields(design), args.subpixels);
        let m = softshadow::metrics::Metrics::compare(&shadow.brightness(), t, w, h);
        let c = softshadow::metrics::Metrics::compare(&cells.brightness(), t, w, h);
        // The optimiser's own prediction: one ray per light to each pixel centre.
        let point = softshadow::Renderer::new(&design.scene)
            .physical_mixed(&design.layers, &design.gray)
            .brightness();
        let p = softshadow::metrics::Metrics::compare(&point, t, w, h);
        println!(
            "psnr_db {:.4}\nssim {:.4}\ncells_psnr_db {:.4}\ncells_ssim {:.4}\ncontinuous_psnr_db {:.4}\ncontinuous_ssim {:.4}",
            m.psnr_db, m.ssim, c.psnr_db, c.ssim, p.psnr_db, p.ssim
        );
    }
    Ok(())
}

pub fn run(args: Args) -> Result<()> {
    check_out_file(&args.output)?;
    if let Some(dir) = &args.cumulative {
        check_out_dir(dir)?;
    }
    let mut inputs: Vec<PathBuf> = args.design.iter().flat_map(|d| input_files(d)).collect();
    inputs.extend(args.scene.iter().chain(&args.layer).cloned());
    check_not_input("-o", &args.output, &inputs)?;
    if let Some(dir) = &args.cumulative {
        check_not_input("--cumulative", dir, &inputs)?;
    }
    let (scene, layers, gray, target) = if let Some(d) = &args.design {
        let design = read_design(d)?;
        if let Some(dpi) = args.halftone {
            return printed(&args, &design, dpi);
        }
        (design.scene, design.layers, design.gray, design.target)
    } else {
        let path = args
            .scene
            .as_ref()
            .expect("clap requires --design or --scene");
        let scene = read_scene(path)?;
        if args.layer.len() != scene.layers.len() {
            bail!(
                "{}: the scene has {} layers but {} --layer images were given",
                path.display(),
                scene.layers.len(),
                args.layer.len()
            );
        }
        let mut layers = Vec::new();
        for (p, l) in args.layer.iter().zip(&scene.layers) {
            let shown = p.display().to_string();
            layers.push(imageio::decode_layer(&read(p)?, l.cells, &shown)?);
        }
        (scene, layers, Vec::new(), None)
    };
    let wanted = args.cumulative.is_some();
    let out = pipeline::render_mixed(
        &scene,
        &layers,
        &gray,
        target.as_deref(),
        args.model,
        wanted,
    );
    // The folder first: when it cannot be written the image is left as it was.
    if let Some(dir) = &args.cumulative {
        commit(&out.cumulative, dir)?;
    }
    write_file(&args.output, &out.image.bytes)
        .with_context(|| format!("{}: cannot write", args.output.display()))?;
    if let Some(m) = out.metrics {
        println!(
            "psnr_db {:.4}\nssim {:.4}\nenergy {:.4}",
            m.psnr_db, m.ssim, m.energy
        );
    }
    Ok(())
}
