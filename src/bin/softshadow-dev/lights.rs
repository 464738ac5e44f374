//! The light model's measurements for docs/lights.md (`scripts/lights`):
//!
//! - `lights samples PRESET [NMAX]`: the image with n × n emitter samples against 2n × 2n (N
//!   against 4N samples) and against 16 × 16 (the sampling error alone), with the size of the
//!   weight table the engine stores,
//!   n = 1..NMAX (4), on random layers: the PSNR that chooses the default sample count.
//! - `lights truth PRESET [DENSE] [MIN_DB]`: the engine's prediction under the preset's light
//!   model against the brute-force reference (DENSE × DENSE samples per emitter, exact slab
//!   segments, per-ray radiometry), on random layers; fails below MIN_DB (default 40).
//! - `lights compare PICTURE PRESET SECONDS [flatten]`: optimise on the ideal lights and view
//!   under the real ones, against optimising on the real ones; one TSV line (picture, PSNR
//!   ideal→real, PSNR real, gain, seconds and iterations of each). With `flatten` both match
//!   the target times the real lamp's vignette map. `scripts/lights` checks the gain. With
//!   `ceiling` also the best continuous design (gray cells in [0, 1] on the layers' planes)
//!   under the real lights: the bound of what the real model can gain over binary cells.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use softshadow::LayerGrid;
use softshadow::imageio::load_picture;
use softshadow::metrics::psnr;
use softshadow::optimize::{Control, Problem, exact};
use softshadow::render::Renderer;
use softshadow::render::reference::{self, Slab};
use softshadow::rng::Rng;
use softshadow::scene::{Scene, WS2812B, preset};

pub fn run(args: &[String]) -> Result<(), String> {
    match args.first().map(String::as_str) {
        Some("samples") => samples(&args[1..]),
        Some("truth") => truth(&args[1..]),
        Some("compare") => compare(&args[1..]),
        _ => Err("usage: softshadow-dev lights samples PRESET [NMAX] | truth PRESET [DENSE] [MIN_DB] | compare PICTURE PRESET SECONDS [flatten] [ceiling]".into()),
    }
}

/// The preset with its light model; a `lego-lamp` preset without one gets the panel's
/// ([`WS2812B`]), so `lego-lamp-film` is measured under the same LEDs.
fn modelled(name: &str) -> Result<Scene, String> {
    let mut scene = preset(name).ok_or(format!("no preset {name}"))?;
    if scene.light_model.is_none() {
        if !name.starts_with("lego-lamp") {
            return Err(format!("preset {name} has ideal lights"));
        }
        scene.light_model = Some(WS2812B);
    }
    Ok(scene)
}

fn random_layers(scene: &Scene, seed: u64, p: f64) -> Vec<LayerGrid> {
    softshadow::testkit::random_layers_with(&mut Rng::new(seed), scene, p)
}

fn with_samples(scene: &Scene, n: usize) -> Scene {
    let mut s = scene.clone();
    if let Some(m) = &mut s.light_model
        && let Some(e) = &mut m.emitter
    {
        e.samples = n;
    }
    Scene::new(s).expect("a sample count in range")
}

/// Per-axis samples of the fine image each n is also held against (the sampling error alone:
/// the same engine, the same sub-slab boxes). Even, so that no sample sits at an emitter's
/// centre, whose rays on lego-lamp pass exactly through cell edges (docs/lights.md).
const FINE: usize = 16;

fn samples(args: &[String]) -> Result<(), String> {
    let [name, rest @ ..] = args else {
        return Err("usage: softshadow-dev lights samples PRESET [NMAX]".into());
    };
    let nmax: usize = rest
        .first()
        .map_or(Ok(4), |s| s.parse())
        .map_err(|_| "NMAX")?;
    let scene = modelled(name)?;
    let fine = Renderer::new(&with_samples(&scene, FINE));
    let sets: Vec<Vec<LayerGrid>> = [(1, 0.2), (2, 0.5), (3, 0.8)]
        .iter()
        .map(|&(seed, p)| random_layers(&scene, seed, p))
        .collect();
    let fine_images: Vec<Vec<f64>> = sets.iter().map(|l| fine.physical(l).brightness()).collect();
    for n in 1..=nmax {
        let (a, b) = (
            Renderer::new(&with_samples(&scene, n)),
            Renderer::new(&with_samples(&scene, 2 * n)),
        );
        let (mut worst, mut worst_fine) = (f64::INFINITY, f64::INFINITY);
        for (layers, f) in sets.iter().zip(&fine_images) {
            let ia = a.physical(layers).brightness();
            worst = worst.min(psnr(&ia, &b.physical(layers).brightness()));
            worst_fine = worst_fine.min(psnr(&ia, f));
        }
        let bytes = softshadow::scene::weight_bytes(&a.scene);
        println!(
            "{name}\t{n}x{n} vs {m}x{m}\t{worst:.2} dB\tvs {FINE}x{FINE}\t{worst_fine:.2} dB\tweights {:.1} MB",
            bytes / 1e6,
            m = 2 * n
        );
    }
    Ok(())
}

fn truth(args: &[String]) -> Result<(), String> {
    let Some(name) = args.first() else {
        return Err("usage: softshadow-dev lights truth PRESET [DENSE] [MIN_DB]".into());
    };
    let dense: usize = args
        .get(1)
        .map_or(Ok(8), |s| s.parse())
        .map_err(|_| "DENSE")?;
    let min_db: f64 = args
        .get(2)
        .map_or(Ok(40.0), |s| s.parse())
        .map_err(|_| "MIN_DB")?;
    let scene = modelled(name)?;
    let r = Renderer::new(&scene);
    let scale = reference::scale_sampled(&scene, dense, 8);
    let mut worst = f64::INFINITY;
    for (seed, p) in [(1, 0.2), (2, 0.5)] {
        let layers = random_layers(&scene, seed, p);
        let got = r.physical(&layers).brightness();
        let want: Vec<f64> = reference::built_sampled(&scene, &layers, Slab::Exact, dense, 8)
            .iter()
            .map(|v| v / scale)
            .collect();
        let db = psnr(&got, &want);
        println!(
            "{name}\tp={p}\tengine vs brute force ({dense}x{dense} samples, exact slabs)\t{db:.2} dB"
        );
        worst = worst.min(db);
    }
    if worst < min_db {
        return Err(format!("{name}: {worst:.2} dB is below {min_db} dB"));
    }
    Ok(())
}

fn compare(args: &[String]) -> Result<(), String> {
    let [picture, name, seconds, ..] = args else {
        return Err(
            "usage: softshadow-dev lights compare PICTURE PRESET SECONDS [flatten] [ceiling]"
                .into(),
        );
    };
    let seconds: f64 = seconds.parse().map_err(|_| "SECONDS is not a number")?;
    let real = modelled(name)?;
    let ideal = real.without_light_model();
    let bytes = std::fs::read(picture).map_err(|e| format!("{picture}: {e}"))?;
    let aspect = real.screen.size[0] / real.screen.size[1];
    let mut target = load_picture(
        &bytes,
        real.screen.pixels,
        aspect,
        softshadow::colour::Transfer::Gamma(1.0),
        picture,
    )
    .map_err(|e| e.to_string())?;
    let viewer = Renderer::new(&real);
    let flat = args.get(3).is_some_and(|a| a == "flatten");
    if flat {
        // `--flatten`: the target as the real lamp's vignetting shades it, for both designs.
        for (t, v) in target.iter_mut().zip(viewer.brightest().brightness()) {
            *t *= v;
        }
    }
    let run = |scene: &Scene| {
        let problem = Problem {
            init: scene.layers.iter().map(LayerGrid::open_for).collect(),
            fixed: vec![false; scene.layers.len()],
            scene: scene.clone(),
            target: target.clone(),
            user_importance: None,
        };
        let control = Control {
            seed: 1,
            time_limit: Some(Duration::from_secs_f64(seconds)),
            stop: Arc::new(AtomicBool::new(false)),
        };
        let options = exact::ExactOptions::of(exact::Effort::default());
        exact::optimize(&problem, &options, &control, &mut |_| {})
    };
    let a = run(&ideal);
    let b = run(&real);
    let db_a = psnr(&viewer.physical(&a.layers).brightness(), &target);
    let db_b = psnr(&viewer.physical(&b.layers).brightness(), &target);
    let stem = std::path::Path::new(picture)
        .file_stem()
        .map_or("?".into(), |s| s.to_string_lossy().into_owned());
    println!(
        "{stem}{}\t{name}\t{db_a:.2}\t{db_b:.2}\t{:.2}\t{:.2}\t{:.2}\t{}\t{}",
        if flat { " (flattened)" } else { "" },
        db_b - db_a,
        a.seconds,
        b.seconds,
        a.iterations,
        b.iterations
    );
    if args[3..].iter().any(|a| a == "ceiling") {
        let (db, seconds, iterations) = continuous_ceiling(&real, &target, seconds);
        println!(
            "{stem}\t{name}\tceiling (gray cells in [0, 1] on ideal planes, real lights)\t{db:.2}\tover ideal-viewed-real {:+.2}\t{seconds:.2} s\t{iterations} iterations",
            db - db_a
        );
    }
    Ok(())
}

/// The best continuous design under `real`'s light model: every cell a transmittance in
/// [0, 1] (gray layers on the layers' planes, no printed build, so τ_min is 0), by the gray
/// optimiser (its default start and effort, the same time limit); its PSNR against `target`
/// under the same lights, with its seconds and iterations. A binary design on the same planes
/// is one point of the continuous problem, so its optimum (as far as the descent finds it: the
/// problem is not convex) is the ceiling of what binary cells can reach under these lights;
/// the printed build's slabs are another, close geometry (docs/lights.md says so beside it).
fn continuous_ceiling(real: &Scene, target: &[f64], seconds: f64) -> (f64, f64, usize) {
    use softshadow::design::Design;
    use softshadow::optimize::gray::{self, GrayOptions};
    let planes = real.ideal();
    let problem = Problem {
        init: planes.layers.iter().map(LayerGrid::open_for).collect(),
        fixed: vec![false; planes.layers.len()],
        scene: planes.clone(),
        target: target.to_vec(),
        user_importance: None,
    };
    let control = Control {
        seed: 1,
        time_limit: Some(Duration::from_secs_f64(seconds)),
        stop: Arc::new(AtomicBool::new(false)),
    };
    let out = gray::optimize(&problem, &GrayOptions::default(), &control, &mut |_| {});
    let mut d = Design::binary(
        planes.clone(),
        out.outcome.layers.clone(),
        Some(target.to_vec()),
    );
    for (k, g) in out.gray.iter().enumerate() {
        if let Some(g) = g {
            d.set_gray(k, g.clone());
        }
    }
    let m = d
        .metrics(&Renderer::new(&planes))
        .expect("a design with a target has metrics");
    (m.psnr_db, out.outcome.seconds, out.outcome.iterations)
}
