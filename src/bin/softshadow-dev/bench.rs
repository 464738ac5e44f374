//! One optimiser run for `scripts/bench`: optimise a picture on a preset scene with one method
//! and a time limit, print one tab-separated line (picture, preset, method, PSNR, SSIM, seconds,
//! iterations) and, with a fifth argument, write the target and physical shadow side by side there.
//!
//! Usage: `softshadow-dev bench PICTURE PRESET METHOD SECONDS [SHADOW.png]` (METHOD: exact or
//! paper); `BENCH_*` environment variables override the exact method's options for sweeps
//! (`BENCH_EFFORT=fast|default|best` the effort level; `BENCH_PROXY=0` no sampling proxy).

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use softshadow::LayerGrid;
use softshadow::atomic::write_file;
use softshadow::imageio::{encode_gray_png, load_picture};
use softshadow::metrics::Metrics;
use softshadow::optimize::{Control, Problem, exact, paper};
use softshadow::render::{Renderer, to_gray8};
use softshadow::scene::preset;

/// Set `value` from the environment variable `name` when it is set; a value that does not parse
/// is an error, not silently the default (a sweep would measure the wrong setting).
fn override_from_env<T: std::str::FromStr>(name: &str, value: &mut T) -> Result<(), String> {
    if let Ok(v) = std::env::var(name) {
        *value = v
            .parse()
            .map_err(|_| format!("{name}={v:?} does not parse"))?;
    }
    Ok(())
}

pub fn run(args: &[String]) -> Result<(), String> {
    let [picture, preset_name, method, seconds, ..] = args else {
        return Err(
            "usage: softshadow-dev bench PICTURE PRESET METHOD SECONDS [SHADOW.png]".into(),
        );
    };
    let seconds: f64 = seconds
        .parse()
        .map_err(|_| format!("SECONDS {seconds:?} is not a number"))?;
    let scene = preset(preset_name).ok_or(format!("no preset {preset_name}"))?;
    let bytes = std::fs::read(picture).map_err(|e| format!("{picture}: {e}"))?;
    let aspect = scene.screen.size[0] / scene.screen.size[1];
    let target = load_picture(
        &bytes,
        scene.screen.pixels,
        aspect,
        softshadow::colour::Transfer::Gamma(1.0),
        picture,
    )
    .map_err(|e| e.to_string())?;
    // BENCH_MASK=M.png: importance 1 (black) to 8 (white), and the PSNR inside (> 0.5) printed.
    let mask: Option<Vec<f64>> = match std::env::var("BENCH_MASK") {
        Ok(path) => {
            let b = std::fs::read(&path).map_err(|e| format!("{path}: {e}"))?;
            Some(
                load_picture(
                    &b,
                    scene.screen.pixels,
                    aspect,
                    softshadow::colour::Transfer::Gamma(1.0),
                    &path,
                )
                .map_err(|e| e.to_string())?,
            )
        }
        Err(_) => None,
    };
    let problem = Problem {
        init: scene
            .layers
            .iter()
            .map(|l| match std::env::var("BENCH_INIT").as_deref() {
                Ok("solid") => LayerGrid::solid(l.cells[0], l.cells[1]),
                _ => LayerGrid::open_for(l),
            })
            .collect(),
        fixed: vec![false; scene.layers.len()],
        scene: scene.clone(),
        target: target.clone(),
        user_importance: mask
            .as_ref()
            .map(|m| m.iter().map(|&v| 1.0 + 7.0 * v).collect()),
    };
    let control = Control {
        seed: {
            let mut seed = 1;
            override_from_env("BENCH_SEED", &mut seed)?;
            seed
        },
        time_limit: Some(Duration::from_secs_f64(seconds)),
        stop: Arc::new(AtomicBool::new(false)),
    };
    let verbose = std::env::var_os("BENCH_VERBOSE").is_some();
    let mut on_step = |s: &softshadow::optimize::Step| {
        if verbose {
            eprintln!(
                "{:6} {:8.3}s batch {:6} E {:10.4} {:6.2} dB",
                s.iteration, s.seconds, s.batch, s.energy, s.psnr_db
            );
        }
    };
    let outcome = match method.as_str() {
        "exact" => {
            let mut effort = exact::Effort::default();
            override_from_env("BENCH_EFFORT", &mut effort)?;
            let mut options = exact::ExactOptions::of(effort);
            override_from_env("BENCH_Q", &mut options.initial_fraction)?;
            override_from_env("BENCH_SWEEPS", &mut options.anneal_sweeps)?;
            override_from_env("BENCH_COARSE", &mut options.min_coarse_cells)?;
            override_from_env("BENCH_TOL", &mut options.tolerance)?;
            override_from_env("BENCH_ANNEAL_CELLS", &mut options.anneal_max_cells)?;
            override_from_env("BENCH_TAU", &mut options.anneal_temperature)?;
            override_from_env("BENCH_LEVEL_WORK", &mut options.level_work)?;
            override_from_env("BENCH_MIN_SWEEPS", &mut options.min_sweeps)?;
            override_from_env("BENCH_REHEAT_SWEEPS", &mut options.reheat_sweeps)?;
            override_from_env("BENCH_ACCEPT0", &mut options.start_acceptance)?;
            override_from_env("BENCH_COOL", &mut options.cool_to)?;
            override_from_env("BENCH_SWAPS", &mut options.swaps)?;
            override_from_env("BENCH_COLOUR", &mut options.colour)?;
            override_from_env("BENCH_REHEATS", &mut options.reheats)?;
            override_from_env("BENCH_PROXY", &mut options.proxy_samples)?;
            override_from_env("BENCH_PROXY_SHARE", &mut options.proxy_share)?;
            override_from_env("BENCH_FINISH_SWEEPS", &mut options.finish_sweeps)?;
            exact::optimize(&problem, &options, &control, &mut on_step)
        }
        "paper" => paper::optimize(
            &problem,
            &paper::PaperOptions::default(),
            &control,
            &mut on_step,
        ),
        other => return Err(format!("unknown method {other} (exact or paper)")),
    };
    if std::env::var_os("BENCH_HISTORY").is_some() {
        // The log rows (one per sweep, the same for the same seed), with the annealing's state.
        for s in &outcome.history {
            eprintln!(
                "{:6} {:8.3}s flips {:6} E {:10.4} {:6.2} dB tau {:10.3e} acc {:.4}",
                s.iteration,
                s.seconds,
                s.batch,
                s.energy,
                s.psnr_db,
                s.temperature.unwrap_or(f64::NAN),
                s.acceptance.unwrap_or(f64::NAN)
            );
        }
    }
    let renderer = Renderer::new(&scene);
    let img = renderer.physical(&outcome.layers).brightness();
    let [nx, ny] = scene.screen.pixels;
    let m = Metrics::compare(&img, &target, nx, ny);
    if let Some(mask) = &mask {
        let inside: Vec<usize> = (0..mask.len()).filter(|&p| mask[p] > 0.5).collect();
        let mse = inside
            .iter()
            .map(|&p| (img[p] - target[p]).powi(2))
            .sum::<f64>()
            / inside.len().max(1) as f64;
        eprintln!("PSNR inside the mask: {:.2} dB", 10.0 * (1.0 / mse).log10());
    }
    let name = std::path::Path::new(picture)
        .file_stem()
        .map_or("?".into(), |s| s.to_string_lossy().into_owned());
    println!(
        "{name}\t{preset_name}\t{method}\t{:.2}\t{:.3}\t{:.2}\t{}\t{}",
        m.psnr_db,
        m.ssim,
        outcome.seconds,
        outcome.iterations,
        if outcome.stopped_early {
            "limit"
        } else {
            "converged"
        }
    );
    if let Some(out) = args.get(4) {
        // Target and shadow side by side, enlarged to about 256 pixels high so they can be seen.
        let z = (256 / ny).max(1);
        let (t8, s8) = (to_gray8(&target), to_gray8(&img));
        let (w, h) = (2 * nx * z + z, ny * z);
        let mut pix = vec![128u8; w * h];
        for y in 0..h {
            for x in 0..nx * z {
                let src = (y / z) * nx + x / z;
                pix[y * w + x] = t8[src];
                pix[y * w + nx * z + z + x] = s8[src];
            }
        }
        write_file(std::path::Path::new(out), &encode_gray_png(w, h, &pix))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}
