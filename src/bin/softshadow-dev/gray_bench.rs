//! Measures the gray optimiser against the default binary one on one preset and picture: the
//! physical PSNR and SSIM of each (same build, same τ_min) and the gray run's PSNR over time, for
//! docs/gray-film.md's tables.
//!
//! `softshadow-dev gray-bench PRESET TARGET.png [--seconds S] [--seed N]
//!  [--algorithm lbfgs|projected|multiplicative] [--start binary|flat] [--tolerance T]
//!  [--no-binary] [--flat] [--trace]`
//!
//! `--no-binary` skips the separate binary run; `--flat` turns coarse-to-fine off. Prints one line per run and, for the gray run, `trace SECONDS PSNR` rows
//! (PSNR of the continuous image of the level being solved).

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use softshadow::LayerGrid;
use softshadow::design::Design;
use softshadow::optimize::exact::{self, ExactOptions};
use softshadow::optimize::gray::{self, Algorithm, GrayOptions, Start};
use softshadow::optimize::{Control, Problem};
use softshadow::render::Renderer;

/// `args[0]` is the command's name, as `argv[0]` was the example's.
pub fn run(args: &[String]) -> Result<(), String> {
    if args.len() < 3 {
        return Err("usage: softshadow-dev gray-bench PRESET TARGET.png [flags]".into());
    }
    let flag = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .map(|i| args[i + 1].clone())
    };
    let has = |name: &str| args.iter().any(|a| a == name);
    let scene = super::gray::scene_of(&args[1])?;
    let target = super::gray::target_of(&args[2], &scene)?;
    let seed: u64 = flag("--seed").map_or(1, |s| s.parse().unwrap());
    let seconds: Option<f64> = flag("--seconds").map(|s| s.parse().unwrap());
    let control = Control {
        seed,
        time_limit: seconds.map(Duration::from_secs_f64),
        stop: Arc::new(AtomicBool::new(false)),
    };
    let problem = Problem {
        scene: scene.clone(),
        target: target.clone(),
        user_importance: None,
        init: scene.layers.iter().map(LayerGrid::open_for).collect(),
        fixed: vec![false; scene.layers.len()],
    };
    let r = Renderer::new(&scene);
    if !has("--no-binary") {
        let t = std::time::Instant::now();
        let out = exact::optimize(&problem, &ExactOptions::default(), &control, &mut |_| {});
        let d = Design::binary(scene.clone(), out.layers.clone(), Some(target.clone()));
        let m = d.metrics(&r).unwrap();
        println!(
            "binary exact: psnr {:.3} dB ssim {:.4} in {:.1} s",
            m.psnr_db,
            m.ssim,
            t.elapsed().as_secs_f64()
        );
        let _ = out;
    }
    let mut options = GrayOptions {
        coarse_to_fine: !has("--flat"),
        ..GrayOptions::default()
    };
    if let Some(a) = flag("--algorithm") {
        options.algorithm = match a.as_str() {
            "lbfgs" => Algorithm::Lbfgs,
            "projected" => Algorithm::Projected,
            "multiplicative" => Algorithm::Multiplicative,
            _ => panic!("unknown algorithm {a}"),
        };
    }
    if let Some(s) = flag("--start") {
        options.start = match s.as_str() {
            "binary" => Start::Binary,
            "flat" => Start::Flat,
            _ => panic!("unknown start {s}"),
        };
    }
    if let Some(t) = flag("--tolerance") {
        options.tolerance = t.parse().unwrap();
    }
    let gp = problem.clone();
    let t = std::time::Instant::now();
    let mut trace = Vec::new();
    let out = gray::optimize(&gp, &options, &control, &mut |s| {
        trace.push((s.seconds, s.psnr_db))
    });
    let mut d = Design::binary(
        scene.clone(),
        out.outcome.layers.clone(),
        Some(target.clone()),
    );
    for (k, g) in out.gray.iter().enumerate() {
        if let Some(g) = g {
            d.set_gray(k, g.clone());
        }
    }
    let m = d.metrics(&r).unwrap();
    println!(
        "gray {:?}: psnr {:.3} dB ssim {:.4} in {:.1} s, {} iterations{}",
        options.algorithm,
        m.psnr_db,
        m.ssim,
        t.elapsed().as_secs_f64(),
        out.outcome.iterations,
        if out.outcome.stopped_early {
            " (stopped)"
        } else {
            ""
        }
    );
    if has("--trace") {
        for (s, p) in trace {
            println!("trace {s:.2} {p:.3}");
        }
    }
    Ok(())
}
