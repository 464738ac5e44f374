//! The ceiling of a continuous colour design (docs/colour.md): on a light-group preset's
//! geometry with layers that hold gray cells, the binary colour design, the gray-layer
//! optimiser's continuous design started from it (the error summed over every channel,
//! `optimize::gray::optimize_lightings`), and the same pair for the luminance (the best gray
//! design under the same lights, then continuous), all four viewed under the preset's coloured
//! lights.
//!
//! ```text
//! softshadow-dev lightings ceiling PRESET PICTURE OUT_DIR [build=ideal|film] [start=binary|flat] [tolerance=f] [iterations=n]
//! ```
//!
//! `start=flat` starts the continuous designs from flat transmittances (jittered by the seed)
//! instead of the binary designs. `build=ideal` (the default) drops the preset's printed build: the zero-thickness plane,
//! cells in [0, 1]; `build=film` puts the layers on the `*-film` presets' film (τ_min 0.05).
//! `tolerance=` and `iterations=` set the gray optimiser's `tolerance` and `max_iterations`.
//! Prints per design the per-channel PSNR of the linear image, their mean, the CIEDE2000 mean
//! and the CPU seconds of the process; writes each shadow (sRGB) and the target to OUT_DIR.

use std::path::Path;

use softshadow::LayerGrid;
use softshadow::colour::{Transfer, luminance};
use softshadow::design::{
    Design, LightingDesign, LightingMetrics, LightingTarget, encode_channels,
};
use softshadow::optimize::gray::{GrayOptions, optimize_lightings};
use softshadow::optimize::lighting::{self as lopt, LightingOptions, LightingProblem};
use softshadow::pipeline::lighting;
use softshadow::render::gray::lighting::GrayLightings;
use softshadow::render::lighting::Picture;
use softshadow::scene::{Build, Film, Scene, preset};

use crate::lightings::{colour_design, control, cpu_seconds};

struct Row {
    name: &'static str,
    metrics: LightingMetrics,
    cpu: f64,
    image: Vec<Vec<f64>>,
}

fn print(preset: &str, r: &Row) {
    let m = r.metrics;
    println!(
        "{preset}: {:<22} PSNR R/G/B {:.2}/{:.2}/{:.2} mean {:.2} dB, CIEDE2000 {:.2}, {:.1} CPU s",
        r.name, m.psnr_db[0], m.psnr_db[1], m.psnr_db[2], m.mean_psnr_db, m.ciede2000, r.cpu
    );
}

/// A binary design viewed under the scene's coloured lights against `colour`.
fn binary(
    name: &'static str,
    scene: &Scene,
    layers: Vec<LayerGrid>,
    colour: &LightingTarget,
    cpu: f64,
) -> Row {
    let d = LightingDesign {
        design: Design::binary(scene.clone(), layers, None),
        targets: vec![colour.clone()],
    };
    Row {
        name,
        metrics: d.images().metrics[0],
        cpu,
        image: d.state().image(0),
    }
}

/// The continuous design optimised on `on` from `init`, viewed against `colour`.
fn continuous(
    name: &'static str,
    scene: &Scene,
    on: Picture,
    colour: &Picture,
    init: &[LayerGrid],
    options: &GrayOptions,
) -> (Row, usize) {
    let t = cpu_seconds();
    let problem = LightingProblem {
        scene: scene.clone(),
        targets: vec![on],
        weight: None,
    };
    let out = optimize_lightings(&problem, init, options, &control(), &mut |_| {});
    let cpu = cpu_seconds() - t;
    let gl = GrayLightings::new(scene, std::slice::from_ref(colour), None);
    let tau = gl.tau();
    let trans: Vec<Vec<f64>> = out
        .gray
        .iter()
        .map(|g| g.as_ref().expect("every layer gray").transmittances(tau))
        .collect();
    let refs: Vec<&[f64]> = trans.iter().map(Vec::as_slice).collect();
    let image = gl.images(&refs).swap_remove(0);
    let [w, h] = scene.screen.pixels;
    let row = Row {
        name,
        metrics: LightingMetrics::compare(&image, colour, w, h),
        cpu,
        image,
    };
    (row, out.outcome.iterations)
}

pub fn ceiling(name: &str, picture: &Path, out: &Path, words: &[&str]) -> Result<(), String> {
    let mut build = "ideal".to_string();
    let mut flat = false;
    let mut options = GrayOptions::default();
    for w in words {
        let (k, v) = w
            .split_once('=')
            .ok_or_else(|| format!("{w}: expected key=value"))?;
        match k {
            "build" => build = v.into(),
            "start" => flat = v == "flat",
            "tolerance" => options.tolerance = v.parse().map_err(|e| format!("{w}: {e}"))?,
            "iterations" => {
                options.max_iterations = Some(v.parse().map_err(|e| format!("{w}: {e}"))?)
            }
            _ => return Err(format!("{w}: unknown key")),
        }
    }
    let base = preset(name).ok_or_else(|| format!("no preset {name}"))?;
    let scene = match build.as_str() {
        "ideal" => base.ideal(),
        "film" => Scene::new(Scene {
            build: Some(Build::Film(Film::new(0.1, 0.05))),
            ..base
        })
        .map_err(|e| e.to_string())?,
        b => return Err(format!("build={b}: ideal or film")),
    };
    let bytes = std::fs::read(picture).map_err(|e| format!("{}: {e}", picture.display()))?;
    let target = lighting::load_target(&scene, 0, &bytes, Transfer::Gamma(1.0), "picture")
        .map_err(|e| e.to_string())?;
    let colour = target.picture();
    let lum = Picture::gray(colour.rgb().into_iter().map(luminance).collect());
    let tag = format!("{name} ({build}{})", if flat { ", flat start" } else { "" });

    let t = cpu_seconds();
    let col = colour_design(&scene, &target);
    let b_colour = binary(
        "colour, binary",
        &scene,
        col.design.design.layers.clone(),
        &target,
        cpu_seconds() - t,
    );
    // The continuous designs start from the binary ones, or flat (an all-portal start).
    let open: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
    let start = |binary: &[LayerGrid]| if flat { open.clone() } else { binary.to_vec() };
    let (c_colour, ci) = continuous(
        "colour, continuous",
        &scene,
        colour.clone(),
        &colour,
        &start(&col.design.design.layers),
        &options,
    );
    let t = cpu_seconds();
    let same = lopt::optimize(
        &LightingProblem {
            scene: scene.clone(),
            targets: vec![lum.clone()],
            weight: None,
        },
        &LightingOptions::default(),
        &control(),
        &mut |_| {},
    );
    let b_gray = binary(
        "gray, binary",
        &scene,
        same.layers.clone(),
        &target,
        cpu_seconds() - t,
    );
    let (c_gray, gi) = continuous(
        "gray, continuous",
        &scene,
        lum,
        &colour,
        &start(&same.layers),
        &options,
    );
    for r in [&b_colour, &c_colour, &b_gray, &c_gray] {
        print(&tag, r);
    }
    println!("{tag}: L-BFGS iterations: colour {ci}, gray {gi}");
    let d = |a: &Row, b: &Row| {
        format!(
            "{:+.2} dB mean PSNR, {:+.2} CIEDE2000",
            a.metrics.mean_psnr_db - b.metrics.mean_psnr_db,
            a.metrics.ciede2000 - b.metrics.ciede2000
        )
    };
    println!(
        "{tag}: continuous colour − binary colour: {}",
        d(&c_colour, &b_colour)
    );
    println!(
        "{tag}: continuous colour − binary gray: {}",
        d(&c_colour, &b_gray)
    );
    println!(
        "{tag}: continuous colour − continuous gray: {}",
        d(&c_colour, &c_gray)
    );
    println!(
        "{tag}: binary colour − binary gray: {}",
        d(&b_colour, &b_gray)
    );
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let [w, h] = scene.screen.pixels;
    let mut files = vec![("target-colour.png".to_string(), colour.channels.clone())];
    for (r, file) in [
        (&b_colour, "colour-binary"),
        (&c_colour, "colour-continuous"),
        (&b_gray, "gray-binary"),
        (&c_gray, "gray-continuous"),
    ] {
        let start = if flat { "-flat" } else { "" };
        files.push((format!("{name}-{build}{start}-{file}.png"), r.image.clone()));
    }
    for (file, channels) in files {
        let png = encode_channels(w, h, &channels, Transfer::Srgb);
        let path = out.join(file);
        std::fs::write(&path, &png.bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}
