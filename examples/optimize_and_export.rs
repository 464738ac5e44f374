//! Optimise a picture for a preset scene, post-process and export it, and write the whole run
//! (design folders, fabrication files, report.html) into a folder — all from the library.
//!
//! `cargo run --release --example optimize_and_export -- [PICTURE] [OUT_DIR]`
//! (defaults: `fixtures/horse.png`, `horse-out`).

use std::path::Path;
use std::time::Duration;

use softshadow::optimize::Control;
use softshadow::pipeline::{self, ProblemBuilder, RunOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let picture = args.next().unwrap_or_else(|| "fixtures/horse.png".into());
    let out = args.next().unwrap_or_else(|| "horse-out".into());

    let scene = softshadow::scene::preset("small").ok_or("no preset 'small'")?;
    let problem = ProblemBuilder::new(
        scene,
        &std::fs::read(&picture)?,
        &picture,
        softshadow::colour::Transfer::Gamma(1.0),
    )?
    .build();
    let control = Control {
        seed: 1,
        time_limit: Some(Duration::from_secs(10)),
        stop: Default::default(),
    };
    let run = pipeline::run(&problem, &RunOptions::default(), &control, &mut |_| {})?;
    run.files.commit(Path::new(&out))?;

    if let Some(m) = run.postprocessed.images.metrics {
        println!(
            "{out}: physical PSNR {:.2} dB, SSIM {:.4}",
            m.psnr_db, m.ssim
        );
    }
    for layer in &run.exported.summary.layers {
        println!("  {} ({} triangles)", layer.file, layer.triangles);
    }
    Ok(())
}
