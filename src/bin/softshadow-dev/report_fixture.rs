//! Writes a complete report from fixture data, for the browser check (scripts/checks/40-report.sh)
//! and for looking at the page while working on it.
//!
//! `softshadow-dev report-fixture OUT_DIR [ITERATIONS]` loads
//! `fixtures/horse.png` as the target of the `small` preset, improves all-portal layers by a few
//! thousand greedy random flips (a real, if crude, optimisation, so the pictures, metrics and the
//! convergence log are measured), writes the design folder and `report.html` into OUT_DIR.
//! The fabrication rows other than the print sizes are sample values, and the page says so.

use std::path::PathBuf;
use std::time::Instant;

use serde_json::{Map, Value, json};
use softshadow::design::Design;
use softshadow::metrics::{energy, psnr};
use softshadow::report::{self, ConvergencePoint, PrintSize, ReportInput, StlRow};
use softshadow::rng::Rng;
use softshadow::{LayerGrid, Renderer, imageio, scene};

pub fn run(args: &[String]) -> Result<(), String> {
    let Some(out) = args.first().map(PathBuf::from) else {
        return Err("usage: softshadow-dev report-fixture OUT_DIR [ITERATIONS]".into());
    };
    let iterations: usize = match args.get(1).map(|a| a.parse()) {
        None => 4000,
        Some(Ok(n)) => n,
        Some(Err(_)) => return Err("ITERATIONS must be a whole number".into()),
    };
    let fixtures = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let bytes = std::fs::read(fixtures.join("horse.png"))
        .map_err(|e| format!("fixtures/horse.png: {e}"))?;
    let scene = scene::preset("small").expect("the small preset exists");
    let [w, h] = scene.screen.pixels;
    let aspect = scene.screen.size[0] / scene.screen.size[1];
    let target = imageio::load_picture(
        &bytes,
        [w, h],
        aspect,
        softshadow::colour::Transfer::Gamma(1.0),
        "horse.png",
    )
    .expect("the fixture decodes");
    let renderer = Renderer::new(&scene);

    // Greedy random flips on the physical error: keep a flip only if it lowers the error.
    let seed = 7;
    let mut rng = Rng::new(seed);
    let start = Instant::now();
    let mut layers: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
    let mut best = energy(&renderer.physical(&layers).brightness(), &target);
    let mut history = Vec::new();
    for it in 0..=iterations {
        if it % 50 == 0 {
            let shadow = renderer.physical(&layers).brightness();
            history.push(ConvergencePoint {
                iteration: it as u64,
                seconds: start.elapsed().as_secs_f64(),
                energy: best,
                psnr_db: psnr(&shadow, &target),
            });
        }
        if it == iterations {
            break;
        }
        let k = rng.below(layers.len());
        let i = rng.below(layers[k].blocker.len());
        layers[k].flip(i);
        let e = energy(&renderer.physical(&layers).brightness(), &target);
        if e < best {
            best = e;
        } else {
            layers[k].flip(i);
        }
    }
    let seconds = start.elapsed().as_secs_f64();

    let mut provenance = Map::new();
    provenance.insert("method".into(), json!("greedy-fixture"));
    provenance.insert("seed".into(), json!(seed));
    provenance.insert("iterations".into(), json!(iterations));
    provenance.insert("seconds".into(), Value::from(seconds));
    let design = Design {
        gray: Vec::new(),
        scene: scene.clone(),
        layers,
        target: Some(target),
        provenance,
        extra: Map::new(),
    };
    let images = design.images(&renderer);
    let mut files = design.files_with(&images);
    let mut input = ReportInput::for_design(&scene, &images);
    input.method = Some("greedy-fixture".into());
    input.seed = Some(seed);
    input.iterations = Some(iterations as u64);
    input.seconds = Some(seconds);
    input.files = report::file_links(&files);
    input.title = "Horse — report fixture".into();
    input.convergence = history;
    input.postprocess = vec![("Note".into(), "sample rows below (fixture)".into())];
    input.stl = (0..scene.layers.len())
        .map(|k| StlRow {
            file: format!("stl/layer-{k:02}.stl"),
            triangles: 4000 + 500 * k as u64,
            bytes: 84 + 50 * (4000 + 500 * k as u64),
        })
        .collect();
    input.print_sizes = scene
        .layers
        .iter()
        .enumerate()
        .map(|(k, l)| PrintSize {
            item: format!("layer {k}"),
            width_mm: l.size[0],
            height_mm: l.size[1],
            thickness_mm: Some(1.5),
        })
        .collect();
    input.open_area_lost = (0..scene.layers.len())
        .map(|k| (format!("layer {k} (sample)"), 0.02 + 0.01 * k as f64))
        .collect();
    input.lego_parts = vec![
        ("Brick 1 × 2 (sample)".into(), 48),
        ("Plate 2 × 4 (sample)".into(), 12),
        ("Technic beam 1 × 8 (sample)".into(), 4),
    ];
    files.add("report.html", report::html(&input).into_bytes());
    files.commit(&out).map_err(|e| e.to_string())?;
    if let Some(m) = input.metrics {
        println!(
            "{}: PSNR {:.2} dB, SSIM {:.3}, {iterations} flips in {seconds:.2} s",
            out.join("report.html").display(),
            m.psnr_db,
            m.ssim
        );
    }
    Ok(())
}
