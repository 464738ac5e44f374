//! The smallest library use: optimise the bundled portrait for the `small` preset with the
//! default (exact) optimiser and measure the physical shadow against the target. The README's
//! library example is the body of `main`, statement for statement.
//!
//! `cargo run --release --example minimal` (from the repository root).

use softshadow::colour::Transfer;
use softshadow::optimize::{Control, Problem, exact};
use softshadow::{LayerGrid, Renderer, imageio, metrics::Metrics, scene};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene = scene::preset("small").ok_or("no such preset")?;
    let [w, h] = scene.screen.pixels;
    let aspect = scene.screen.size[0] / scene.screen.size[1];
    let bytes = std::fs::read("fixtures/astronaut.png")?;
    let target = imageio::load_picture(
        &bytes,
        [w, h],
        aspect,
        Transfer::Gamma(1.0),
        "astronaut.png",
    )?;
    let problem = Problem {
        init: scene.layers.iter().map(LayerGrid::open_for).collect(),
        fixed: vec![false; scene.layers.len()],
        user_importance: None,
        target: target.clone(),
        scene: scene.clone(),
    };
    let control = Control {
        seed: 1,
        time_limit: None,
        stop: Default::default(),
    };
    let options = exact::ExactOptions::default();
    let outcome = exact::optimize(&problem, &options, &control, &mut |_step| {});
    let shadow = Renderer::new(&scene).physical(&outcome.layers).brightness();
    let m = Metrics::compare(&shadow, &target, w, h);
    println!("PSNR {:.2} dB, SSIM {:.3}", m.psnr_db, m.ssim); // PSNR 20.36 dB, SSIM 0.750
    Ok(())
}
