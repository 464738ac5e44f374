//! The gray optimiser's measurements for docs/halftone.md and docs/gray-film.md: the time of
//! one full-resolution gradient, one optimiser run with its time to 95 % of the gain and to
//! convergence, and the 64² reference scene of the gray-film issue.
//!
//! ```text
//! softshadow-dev gray grad PRESET [REPS]                  image and gradient timings
//! softshadow-dev gray run PICTURE PRESET SECONDS [flat|binary] [SEED]   one gray run
//! softshadow-dev gray ref64 PICTURE SECONDS [SEEDS]        binary vs continuous on 64² pixels
//! ```

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use softshadow::LayerGrid;
use softshadow::imageio::load_picture;
use softshadow::metrics::Metrics;
use softshadow::optimize::{Control, Problem, Step, exact, gray, paper};
use softshadow::render::Renderer;
use softshadow::render::gray::GrayModel;
use softshadow::rng::Rng;
use softshadow::scene::{Lights, Scene, preset};

pub fn run(args: &[String]) -> Result<(), String> {
    match args.first().map(String::as_str) {
        Some("grad") => grad(&args[1..]),
        Some("run") => one_run(&args[1..]),
        Some("ref64") => ref64(&args[1..]),
        _ => Err("usage: softshadow-dev gray grad|run|ref64 ...".into()),
    }
}

/// The preset `name` (shared by the tools that take a preset and a picture).
pub(crate) fn scene_of(name: &str) -> Result<Scene, String> {
    preset(name).ok_or(format!("no preset {name}"))
}

/// `picture` on `scene`'s screen as linear light (values taken as linear).
pub(crate) fn target_of(picture: &str, scene: &Scene) -> Result<Vec<f64>, String> {
    let bytes = std::fs::read(picture).map_err(|e| format!("{picture}: {e}"))?;
    load_picture(
        &bytes,
        scene.screen.pixels,
        scene.screen.size[0] / scene.screen.size[1],
        softshadow::colour::Transfer::Gamma(1.0),
        picture,
    )
    .map_err(|e| e.to_string())
}

fn problem(scene: &Scene, target: Vec<f64>) -> Problem {
    Problem {
        init: scene.layers.iter().map(LayerGrid::open_for).collect(),
        fixed: vec![false; scene.layers.len()],
        scene: scene.clone(),
        target,
        user_importance: None,
    }
}

fn control(seed: u64, seconds: f64) -> Control {
    Control {
        seed,
        time_limit: Some(Duration::from_secs_f64(seconds)),
        stop: Arc::new(AtomicBool::new(false)),
    }
}

/// Times of `REPS` images and gradients of random transmittances on the preset.
fn grad(args: &[String]) -> Result<(), String> {
    let name = args.first().ok_or("usage: gray grad PRESET [REPS]")?;
    let reps: usize = args
        .get(1)
        .map_or(Ok(3), |s| s.parse().map_err(|_| "REPS"))?;
    let scene = scene_of(name)?;
    let t = Instant::now();
    let r = Renderer::new(&scene);
    let model = GrayModel::new(r.tables());
    eprintln!("tables + model: {:.3} s", t.elapsed().as_secs_f64());
    let mut rng = Rng::new(1);
    let tau = model.tau();
    let trans: Vec<Vec<f64>> = (0..scene.layers.len())
        .map(|k| {
            (0..model.cells(k))
                .map(|_| tau + (1.0 - tau) * rng.next_f64())
                .collect()
        })
        .collect();
    let refs: Vec<&[f64]> = trans.iter().map(Vec::as_slice).collect();
    let target: Vec<f64> = (0..scene.pixel_count()).map(|_| rng.next_f64()).collect();
    let all: Vec<usize> = (0..scene.layers.len()).collect();
    let mut sum = 0.0;
    for _ in 0..reps {
        let t = Instant::now();
        let img = model.image(&refs, &all);
        let ti = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let eg = model.energy_gradient(&refs, &target, &[]);
        let tg = t.elapsed().as_secs_f64();
        sum += img[img.len() / 2] + eg.energy;
        println!("{name}\timage {ti:.3} s\tgradient {tg:.3} s");
    }
    eprintln!("checksum {sum:.6}");
    Ok(())
}

/// Time to reach `share` of the gain from the first gray step (the start) to the end.
fn time_to(history: &[Step], from: usize, share: f64) -> f64 {
    let h = &history[from..];
    let (p0, p1) = (h[0].psnr_db, h.last().unwrap().psnr_db);
    let goal = p0 + share * (p1 - p0);
    h.iter()
        .find(|s| s.psnr_db >= goal)
        .map_or(f64::NAN, |s| s.seconds)
}

/// A gray run: from the flat start, or (`binary`) the default start done in two visible
/// phases, the binary method for half the time and the gray descent from its design, so the
/// gray phase's own history is known. Returns the outcome of the gray phase, its metrics and
/// the seconds the binary phase took.
fn gray_run(
    p: &Problem,
    binary: bool,
    seed: u64,
    seconds: f64,
) -> (gray::GrayOutcome, Metrics, f64) {
    let (warm, options, before) = if binary {
        let b = exact::optimize(
            p,
            &exact::ExactOptions::default(),
            &control(seed, seconds * 0.5),
            &mut |_| {},
        );
        let warm = Problem {
            init: b.layers,
            ..p.clone()
        };
        let options = gray::GrayOptions {
            start: gray::Start::Flat,
            coarse_to_fine: false,
            ..gray::GrayOptions::default()
        };
        (warm, options, b.seconds)
    } else {
        let options = gray::GrayOptions {
            start: gray::Start::Flat,
            ..gray::GrayOptions::default()
        };
        (p.clone(), options, 0.0)
    };
    let out = gray::optimize(
        &warm,
        &options,
        &control(seed, seconds - before),
        &mut |_| {},
    );
    let r = Renderer::new(&p.scene);
    let img = r
        .physical_mixed(&out.outcome.layers, &out.gray)
        .brightness();
    let [nx, ny] = p.scene.screen.pixels;
    let m = Metrics::compare(&img, &p.target, nx, ny);
    (out, m, before)
}

/// One gray run; prints PSNR, SSIM, the seconds and when 95 % of the gray phase's gain came.
fn one_run(args: &[String]) -> Result<(), String> {
    let [picture, name, seconds, ..] = args else {
        return Err("usage: gray run PICTURE PRESET SECONDS [flat|binary] [SEED]".into());
    };
    let seconds: f64 = seconds.parse().map_err(|_| "SECONDS")?;
    let binary = args.get(3).map(String::as_str) != Some("flat");
    let seed: u64 = args
        .get(4)
        .map_or(Ok(1), |s| s.parse().map_err(|_| "SEED"))?;
    let scene = scene_of(name)?;
    let p = problem(&scene, target_of(picture, &scene)?);
    let (out, m, before) = gray_run(&p, binary, seed, seconds);
    let h = &out.outcome.history;
    if std::env::var_os("GRAY_HISTORY").is_some() {
        for s in h {
            eprintln!(
                "{:6} {:8.3}s {:8.4} dB trials {}",
                s.iteration, s.seconds, s.psnr_db, s.batch
            );
        }
    }
    let last = h.last().unwrap();
    // Converged: the time after which less than 0.01 dB came.
    let conv = h
        .iter()
        .find(|s| last.psnr_db - s.psnr_db < 0.01)
        .map_or(f64::NAN, |s| s.seconds);
    println!(
        "{picture}\t{name}\t{}\tPSNR {:.3}\tSSIM {:.3}\tbinary phase {before:.2} s\tgray phase {:.2} s\t{}\tgray start {:.3} dB\t95% of the gain at {:.2} s\twithin 0.01 dB at {:.2} s (gray-phase seconds)",
        if binary { "binary start" } else { "flat start" },
        m.psnr_db,
        m.ssim,
        out.outcome.seconds,
        if out.outcome.stopped_early {
            "limit"
        } else {
            "converged"
        },
        h[0].psnr_db,
        time_to(h, 0, 0.95),
        conv,
    );
    Ok(())
}

/// The issue's 64² scene: the paper-fig10 geometry with 64² pixels, 32² cells per layer and
/// 16² lights (every count a quarter of the preset's), ideal planes (τ_min 0) and film.
fn ref64(args: &[String]) -> Result<(), String> {
    let [picture, seconds, ..] = args else {
        return Err("usage: gray ref64 PICTURE SECONDS [SEEDS]".into());
    };
    let seconds: f64 = seconds.parse().map_err(|_| "SECONDS")?;
    let seeds: u64 = args
        .get(2)
        .map_or(Ok(3), |s| s.parse().map_err(|_| "SEEDS"))?;
    for film in [false, true] {
        let mut s = scene_of("paper-fig10-film")?;
        s.screen.pixels = [64, 64];
        for l in &mut s.layers {
            l.cells = [32, 32];
        }
        if let Lights::Grid(g) = &mut s.lights {
            g.count = [16, 16];
        }
        if !film {
            s.build = None;
        }
        let s = Scene::new(s).map_err(|e| e.to_string())?;
        let label = if film { "film" } else { "ideal" };
        let p = problem(&s, target_of(picture, &s)?);
        let r = Renderer::new(&s);
        let [nx, ny] = s.screen.pixels;
        let b = exact::optimize(
            &p,
            &exact::ExactOptions::default(),
            &control(1, seconds),
            &mut |_| {},
        );
        let mb = Metrics::compare(&r.physical(&b.layers).brightness(), &p.target, nx, ny);
        println!(
            "{picture}\t64² {label}\tbinary (exact)\tPSNR {:.3}\tSSIM {:.3}\t{:.2} s",
            mb.psnr_db, mb.ssim, b.seconds
        );
        let pb = paper::optimize(
            &p,
            &paper::PaperOptions::default(),
            &control(1, seconds),
            &mut |_| {},
        );
        let mp = Metrics::compare(&r.physical(&pb.layers).brightness(), &p.target, nx, ny);
        println!(
            "{picture}\t64² {label}\tbinary (paper)\tPSNR {:.3}\tSSIM {:.3}\t{:.2} s",
            mp.psnr_db, mp.ssim, pb.seconds
        );
        let (_, mg, _) = gray_run(&p, true, 1, seconds);
        println!(
            "{picture}\t64² {label}\tgray from binary\tPSNR {:.3}\tSSIM {:.3}\t{:+.3} dB",
            mg.psnr_db,
            mg.ssim,
            mg.psnr_db - mb.psnr_db
        );
        for seed in 1..=seeds {
            let (o, mf, _) = gray_run(&p, false, seed, seconds);
            println!(
                "{picture}\t64² {label}\tgray flat seed {seed}\tPSNR {:.3}\tSSIM {:.3}\t{:+.3} dB\t{:.2} s {}",
                mf.psnr_db,
                mf.ssim,
                mf.psnr_db - mb.psnr_db,
                o.outcome.seconds,
                if o.outcome.stopped_early {
                    "limit"
                } else {
                    "converged"
                }
            );
        }
    }
    Ok(())
}
