//! The exact optimiser's sampling proxy (`ExactOptions::proxy_samples`, docs/lights.md): a
//! scene whose emitters are sampled more finely than the proxy is searched on the proxy and
//! finished on its own model. The finish ends at a local minimum of the scene's own model
//! (which the proxy's design alone is not), the run is deterministic for a seed, and a time
//! limit or a stop still holds.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use softshadow::LayerGrid;
use softshadow::imageio::load_picture;
use softshadow::metrics::psnr;
use softshadow::optimize::{Control, Outcome, Problem, exact};
use softshadow::render::{Engine, Renderer};
use softshadow::scene::{Emitter, LightModel, Profile, Scene, Shape, preset};

/// `small` under square emitters of 30 mm sampled `samples` × `samples`, Lambertian, with
/// falloff: wide enough that the proxy's 2 × 2 and the scene's own sampling differ.
fn small_with_samples(samples: usize) -> Scene {
    let mut s = preset("small").unwrap();
    s.light_model = Some(LightModel {
        emitter: Some(Emitter {
            shape: Shape::Square,
            size: 30.0,
            samples,
        }),
        profile: Profile::Lambertian,
        falloff: true,
    });
    Scene::new(s).unwrap()
}

/// `lego-lamp` with its panel sampled 5 × 5, the count that meets the 45 dB sample goal.
fn lego_lamp_5x5() -> Scene {
    let mut s = preset("lego-lamp").unwrap();
    if let Some(e) = s.light_model.as_mut().and_then(|m| m.emitter.as_mut()) {
        e.samples = 5;
    }
    Scene::new(s).unwrap()
}

fn problem_on(scene: Scene, picture: &str) -> Problem {
    let path = format!("{}/fixtures/{picture}", env!("CARGO_MANIFEST_DIR"));
    let target = load_picture(
        &std::fs::read(path).unwrap(),
        scene.screen.pixels,
        1.0,
        softshadow::colour::Transfer::Gamma(1.0),
        picture,
    )
    .unwrap();
    Problem {
        init: scene.layers.iter().map(LayerGrid::open_for).collect(),
        fixed: vec![false; scene.layers.len()],
        user_importance: None,
        target,
        scene,
    }
}

fn control(seed: u64, seconds: Option<f64>) -> Control {
    Control {
        seed,
        time_limit: seconds.map(Duration::from_secs_f64),
        stop: Arc::new(AtomicBool::new(false)),
    }
}

/// Cells of `layers` whose single flip lowers the exact error of `scene`'s own model.
fn improving(scene: &Scene, layers: &[LayerGrid], target: &[f64]) -> usize {
    let state = Engine::new(scene, layers.to_vec(), target.to_vec(), None);
    (0..layers.len())
        .map(|k| {
            (0..state.cells(k))
                .filter(|&c| state.delta(k, c) < -1e-9)
                .count()
        })
        .sum()
}

/// Tolerance 0: a descent ends only where no single flip improves.
fn exact_minimum() -> exact::ExactOptions {
    exact::ExactOptions {
        tolerance: 0.0,
        ..exact::ExactOptions::default()
    }
}

#[test]
fn the_finish_ends_at_a_local_minimum_of_the_scene_s_own_model() {
    let fine = small_with_samples(4);
    let p = problem_on(fine.clone(), "camera.png");
    let out = exact::optimize(&p, &exact_minimum(), &control(2, None), &mut |_| {});
    assert!(!out.stopped_early);
    assert_eq!(improving(&fine, &out.layers, &p.target), 0);
    // The log's last row describes the returned design on the scene's own model.
    let state = Engine::new(&fine, out.layers.clone(), p.target.clone(), None);
    let logged = out.history.last().unwrap().energy;
    assert!(
        (logged - state.energy()).abs() < 1e-6 * state.energy(),
        "logged {logged} vs fresh {}",
        state.energy()
    );
    // What the finish is for: the proxy's own design (the same run on the 2 × 2 scene, which
    // takes no proxy) is not a local minimum of the 4 × 4 model, so a run that skipped the
    // finish would fail the first assertion.
    let proxy = problem_on(small_with_samples(2), "camera.png");
    let alone = exact::optimize(&proxy, &exact_minimum(), &control(2, None), &mut |_| {});
    assert_eq!(improving(&proxy.scene, &alone.layers, &proxy.target), 0);
    let missed = improving(&fine, &alone.layers, &p.target);
    assert!(missed > 0, "the proxy's design is already a fine minimum");
    // And the finish starts there: the run is the proxy's run, then more sweeps.
    assert!(out.iterations > alone.iterations);
}

/// The log without its clock column.
fn rows(o: &Outcome) -> Vec<(usize, usize, u64)> {
    o.history
        .iter()
        .map(|s| (s.iteration, s.batch, s.energy.to_bits()))
        .collect()
}

#[test]
fn the_proxy_run_is_deterministic_for_a_seed_and_differs_from_the_run_without_it() {
    let p = problem_on(small_with_samples(4), "horse.png");
    let run = |options: &exact::ExactOptions, seed| {
        exact::optimize(&p, options, &control(seed, None), &mut |_| {})
    };
    let options = exact::ExactOptions::default();
    let (a, b) = (run(&options, 5), run(&options, 5));
    assert_eq!(a.layers, b.layers);
    assert_eq!(rows(&a), rows(&b));
    // The proxy is really used: with it switched off the search runs on the 4 × 4 model.
    let off = run(
        &exact::ExactOptions {
            proxy_samples: 0,
            ..options.clone()
        },
        5,
    );
    assert_ne!(rows(&a), rows(&off));
    // A scene sampled no finer than the proxy takes no proxy: the same run either way.
    let q = problem_on(small_with_samples(2), "horse.png");
    let on = exact::optimize(&q, &options, &control(5, None), &mut |_| {});
    let without = exact::optimize(
        &q,
        &exact::ExactOptions {
            proxy_samples: 0,
            ..options
        },
        &control(5, None),
        &mut |_| {},
    );
    assert_eq!(on.layers, without.layers);
    assert_eq!(rows(&on), rows(&without));
}

#[test]
fn a_time_limit_and_a_stop_hold_with_the_proxy_and_keep_a_better_design() {
    // lego-lamp's panel sampled 5 × 5 (a scene's `"samples": 5`): its whole search takes far
    // longer than 3 s.
    let scene = lego_lamp_5x5();
    let p = problem_on(scene.clone(), "astronaut.png");
    let open: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
    let r = Renderer::new(&scene);
    let before = psnr(&r.physical(&open).brightness(), &p.target);
    let limit = 3.0;
    let start = Instant::now();
    let out = exact::optimize(
        &p,
        &exact::ExactOptions::default(),
        &control(1, Some(limit)),
        &mut |_| {},
    );
    let took = start.elapsed().as_secs_f64();
    assert!(out.stopped_early);
    // A sweep's chunk and one engine build past the limit at most (the 5 × 5 engine's build
    // is about a second on a loaded 2-core machine).
    assert!(took < limit + 4.0, "{took:.2} s for a {limit} s limit");
    let after = psnr(&r.physical(&out.layers).brightness(), &p.target);
    assert!(after > before + 3.0, "{before:.2} -> {after:.2} dB");
    // A stop set from outside (Ctrl-C) ends the run at once, without a finish.
    let c = control(1, None);
    c.stop.store(true, Ordering::Relaxed);
    let start = Instant::now();
    let out = exact::optimize(&p, &exact::ExactOptions::default(), &c, &mut |_| {});
    assert!(out.stopped_early);
    assert!(start.elapsed() < Duration::from_secs(5));
}
