//! The gray optimiser's measurements for docs/halftone.md and docs/gray-film.md: the time of
//! one full-resolution gradient, one optimiser run with its time to 95 % of the gain and to
//! convergence, and the 64² reference scene of the gray-film issue.
//!
//! ```text
//! softshadow-dev gray grad PRESET [REPS]                  image and gradient timings
//! softshadow-dev gray run PICTURE PRESET SECONDS [key=value ...]   one gray run
//! softshadow-dev gray ref64 PICTURE SECONDS [SEEDS]        binary vs continuous on 64² pixels
//! ```

use std::time::Instant;

use softshadow::imageio::load_picture;
use softshadow::metrics::Metrics;
use softshadow::optimize::{Outcome, Problem, exact, gray, paper};
use softshadow::render::Renderer;
use softshadow::render::gray::GrayModel;
use softshadow::rng::Rng;
use softshadow::scene::{Lights, Scene, preset};
use softshadow::testkit::{control, open_problem};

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

/// The metrics of a gray run's physical image against its problem's target.
fn gray_metrics(p: &Problem, out: &gray::GrayOutcome) -> Metrics {
    let img = Renderer::new(&p.scene)
        .physical_mixed(&out.outcome.layers, &out.gray)
        .brightness();
    let [nx, ny] = p.scene.screen.pixels;
    Metrics::compare(&img, &p.target, nx, ny)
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
            &control(seed, Some(seconds * 0.5)),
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
        &control(seed, Some(seconds - before)),
        &mut |_| {},
    );
    let m = gray_metrics(p, &out);
    (out, m, before)
}

/// One gray run of the library's optimiser; options as `key=value` after the seconds
/// (`start=auto|binary|flat effort=fast|default binary=S share=F half=0|1 c2f=0|1 coarse=F ctol=F
/// tol=T mem=N algo=lbfgs|projected seed=N`). `SECONDS` is the time limit (0: none). Prints the time-to-PSNR
/// curve (full-resolution steps and checkpoints), PSNR and SSIM of the quantised design, and
/// the convergence figures.
fn one_run(args: &[String]) -> Result<(), String> {
    let [picture, name, seconds, rest @ ..] = args else {
        return Err("usage: gray run PICTURE PRESET SECONDS [key=value ...]".into());
    };
    let seconds: f64 = seconds.parse().map_err(|_| "SECONDS")?;
    let mut options = gray::GrayOptions {
        trace_full: true,
        ..gray::GrayOptions::default()
    };
    let mut seed = 1;
    for kv in rest {
        let (k, v) = kv.split_once('=').ok_or(format!("{kv}: key=value"))?;
        let f = || v.parse::<f64>().map_err(|_| format!("{kv}: a number"));
        match k {
            "start" => {
                options.start = match v {
                    "flat" => gray::Start::Flat,
                    "binary" => gray::Start::Binary,
                    "auto" => gray::Start::Auto,
                    _ => return Err(kv.to_string()),
                }
            }
            "binary" => options.binary_seconds = Some(f()?).filter(|s| *s > 0.0),
            "share" => options.binary_share = f()?,
            "effort" => {
                options.binary_effort = match v {
                    "fast" => exact::Effort::Fast,
                    "default" => exact::Effort::Default,
                    _ => return Err(kv.to_string()),
                }
            }
            "mem" => options.memory = f()? as usize,
            "half" => options.half_lights = v == "1",
            "c2f" => options.coarse_to_fine = v == "1",
            "coarse" => options.coarse_share = f()?,
            "ctol" => options.coarse_tolerance = f()?,
            "tol" => options.tolerance = f()?,
            "algo" => {
                options.algorithm = match v {
                    "lbfgs" => gray::Algorithm::Lbfgs,
                    "projected" => gray::Algorithm::Projected,
                    _ => return Err(kv.to_string()),
                }
            }
            "seed" => seed = f()? as u64,
            _ => return Err(format!("{kv}: unknown key")),
        }
    }
    let scene = scene_of(name)?;
    let p = open_problem(&scene, target_of(picture, &scene)?);
    let c = control(seed, (seconds > 0.0).then_some(seconds));
    let out = gray::optimize(&p, &options, &c, &mut |_| {});
    let m = gray_metrics(&p, &out);
    // The curve: the checkpoints of the coarser levels, then every step of the finest.
    let h = &out.outcome.history;
    let mut curve: Vec<(f64, f64)> = out.checkpoints.clone();
    if let Some(f) = out.finest_from {
        curve.extend(h[f..].iter().map(|s| (s.seconds, s.psnr_db)));
    }
    for (t, q) in &curve {
        eprintln!("curve {t:8.2} s {q:8.4} dB");
    }
    let total = out.outcome.seconds;
    let at = |t: f64| {
        curve
            .iter()
            .rev()
            .find(|(s, _)| *s <= t)
            .map_or(f64::NAN, |c| c.1)
    };
    let last = curve.last().map_or(f64::NAN, |c| c.1);
    let first = curve.first().map_or(f64::NAN, |c| c.1);
    let t95 = curve
        .iter()
        .find(|c| c.1 >= first + 0.95 * (last - first))
        .map_or(f64::NAN, |c| c.0);
    let marks: Vec<String> = [15.0, 30.0, 60.0, 90.0, 120.0, 180.0, 240.0, 300.0]
        .iter()
        .filter(|t| **t <= total)
        .map(|t| format!("{t:.0}s {:.3}", at(*t)))
        .collect();
    println!(
        "{picture}\t{name}\t{}\tPSNR {:.3}\tSSIM {:.3}\t{total:.1} s {}\tfirst full-res {first:.3} dB at {:.1} s\t95% of the gain from it at {t95:.1} s\tlast 10% of the time gained {:.4} dB\tcurve {}",
        rest.join(" "),
        m.psnr_db,
        m.ssim,
        if out.outcome.stopped_early {
            "limit"
        } else {
            "converged"
        },
        curve.first().map_or(f64::NAN, |c| c.0),
        last - at(0.9 * total),
        marks.join(", "),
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
        let p = open_problem(&s, target_of(picture, &s)?);
        let r = Renderer::new(&s);
        let [nx, ny] = s.screen.pixels;
        // Each binary method from open layers: its line, and its metrics for the gray runs'.
        let binary = |method: &str, o: Outcome| {
            let m = Metrics::compare(&r.physical(&o.layers).brightness(), &p.target, nx, ny);
            println!(
                "{picture}\t64² {label}\tbinary ({method})\tPSNR {:.3}\tSSIM {:.3}\t{:.2} s",
                m.psnr_db, m.ssim, o.seconds
            );
            m
        };
        let c = control(1, Some(seconds));
        let mb = binary(
            "exact",
            exact::optimize(&p, &exact::ExactOptions::default(), &c, &mut |_| {}),
        );
        binary(
            "paper",
            paper::optimize(&p, &paper::PaperOptions::default(), &c, &mut |_| {}),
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
