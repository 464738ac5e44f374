//! A tiny greedy optimiser that makes optimised-looking designs for trying post-processing before
//! the real optimisers land: single-cell flips that lower the exact physical error, in a seeded
//! random order, for a few passes. Not an optimiser to use: it stops in the first local minimum.
//!
//! `softshadow-dev greedy-design PRESET TARGET.png PASSES OUT_DIR [SEED]`

use std::path::Path;

use serde_json::{Map, json};
use softshadow::design::Design;
use softshadow::render::Engine;
use softshadow::rng::Rng;
use softshadow::{LayerGrid, Renderer};

/// `args[0]` is the command's name, as `argv[0]` was the example's.
pub fn run(args: &[String]) -> Result<(), String> {
    if args.len() < 5 {
        return Err(
            "usage: softshadow-dev greedy-design PRESET TARGET.png PASSES OUT_DIR [SEED]".into(),
        );
    }
    let scene = super::gray::scene_of(&args[1])?;
    let target = super::gray::target_of(&args[2], &scene)?;
    let passes: usize = args[3].parse().expect("PASSES is a number");
    let seed: u64 = args
        .get(5)
        .map_or(1, |s| s.parse().expect("SEED is a number"));
    let started = std::time::Instant::now();
    let layers = scene.layers.iter().map(LayerGrid::open_for).collect();
    let mut st = Engine::new(&scene, layers, target.clone(), None);
    let mut rng = Rng::new(seed);
    let mut cells: Vec<(usize, usize)> = (0..scene.layers.len())
        .flat_map(|k| (0..scene.layers[k].len()).map(move |i| (k, i)))
        .collect();
    for pass in 0..passes {
        for n in (1..cells.len()).rev() {
            cells.swap(n, rng.below(n + 1));
        }
        let mut flips = 0;
        for &(k, i) in &cells {
            let to = !st.layers()[k].blocker[i];
            if st.delta_to(k, i, to) < 0.0 {
                st.set_cells(k, &[i], to);
                flips += 1;
            }
        }
        eprintln!("pass {pass}: {flips} flips, energy {:.3}", st.energy());
    }
    let seconds = started.elapsed().as_secs_f64();
    let mut provenance = Map::new();
    provenance.insert("method".into(), json!("greedy-example"));
    provenance.insert("seed".into(), json!(seed));
    provenance.insert("iterations".into(), json!(passes));
    provenance.insert("seconds".into(), json!(seconds));
    let design = Design {
        gray: Vec::new(),
        scene: scene.clone(),
        layers: st.into_layers(),
        target: Some(target),
        provenance,
        extra: Map::new(),
    };
    let renderer = Renderer::new(&scene);
    if let Some(m) = design.metrics(&renderer) {
        eprintln!(
            "psnr {:.2} dB, ssim {:.3}, {seconds:.1} s",
            m.psnr_db, m.ssim
        );
    }
    design
        .to_files(&renderer)
        .commit(Path::new(&args[4]))
        .expect("design written");
    Ok(())
}
