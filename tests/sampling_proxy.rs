//! The exact optimiser's sampling proxy (`ExactOptions::proxy_samples`, docs/lights.md): a
//! scene whose emitters are sampled more finely than the proxy is searched on the proxy and
//! finished on its own model. The finish ends at a local minimum of the scene's own model
//! (which the proxy's design alone is not), the run is deterministic for a seed, and a time
//! limit or a stop still holds.

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

mod common;

use common::{control, problem_on};
use softshadow::LayerGrid;
use softshadow::metrics::psnr;
use softshadow::optimize::{Outcome, Problem, exact};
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
/// The default run of `p` under a time limit of `limit` seconds, and the seconds it took.
fn limited(p: &Problem, limit: f64) -> (Outcome, f64) {
    let start = Instant::now();
    let control = control(1, Some(limit));
    let out = exact::optimize(p, &exact::ExactOptions::default(), &control, &mut |_| {});
    (out, start.elapsed().as_secs_f64())
}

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
    let (out, took) = limited(&p, limit);
    assert!(out.stopped_early);
    // The limit holds, with a margin for a loaded machine (whether the finish started is the
    // next test's check, by the log's rows).
    assert!(took < limit + 5.0, "{took:.2} s for a {limit} s limit");
    let after = psnr(&r.physical(&out.layers).brightness(), &p.target);
    assert!(after > before + 3.0, "{before:.2} -> {after:.2} dB");
    // A stop set from outside (Ctrl-C) ends the run at once, without a finish: the log is the
    // proxy's alone, as long as the same stopped run on the 2 × 2 scene (which takes no proxy).
    let stopped = || {
        let c = control(1, None);
        c.stop.store(true, Ordering::Relaxed);
        c
    };
    let start = Instant::now();
    let out = exact::optimize(&p, &exact::ExactOptions::default(), &stopped(), &mut |_| {});
    assert!(out.stopped_early);
    assert!(start.elapsed() < Duration::from_secs(5));
    let proxy = out.proxy.expect("searched on the proxy");
    assert_eq!((proxy.samples, proxy.rows), (2, out.history.len()));
    let q = problem_on(preset("lego-lamp").unwrap(), "astronaut.png");
    let alone = exact::optimize(&q, &exact::ExactOptions::default(), &stopped(), &mut |_| {});
    assert_eq!(alone.proxy, None);
    assert_eq!(out.iterations, alone.iterations);
    assert_eq!(rows(&out), rows(&alone));
}

#[test]
fn a_limit_the_proxy_spends_on_its_coarse_levels_leaves_the_fine_engine_unbuilt() {
    // So short that the proxy stops before its finest level: building the 5 × 5 engine at
    // full resolution (25 times the proxy's last build) would pass the limit by far.
    let p = problem_on(lego_lamp_5x5(), "astronaut.png");
    let limit = 0.3;
    let (out, took) = limited(&p, limit);
    assert!(out.stopped_early);
    assert_eq!(out.proxy.map(|x| x.rows), Some(out.history.len()));
    assert!(took < limit + 5.0, "{took:.2} s for a {limit} s limit");
}

#[test]
fn fast_finishes_with_its_descent_alone() {
    // `fast`'s clock-paced annealing is the proxy's; the finish after it only descends, so
    // every row after the hand-over is greedy.
    let p = problem_on(small_with_samples(4), "camera.png");
    let options = exact::ExactOptions::of(exact::Effort::Fast);
    let out = exact::optimize(&p, &options, &control(3, None), &mut |_| {});
    let rows = out.proxy.expect("searched on the proxy").rows;
    assert!(out.history.len() > rows);
    let hot: Vec<_> = out.history[rows..]
        .iter()
        .filter(|s| s.temperature.is_some_and(|t| t > 0.0))
        .collect();
    assert!(hot.is_empty(), "annealed in the finish: {hot:?}");
    // The proxy did anneal (so the test would see a finish that did).
    assert!(
        out.history[..rows]
            .iter()
            .any(|s| s.temperature.is_some_and(|t| t > 0.0))
    );
}

#[test]
fn a_share_that_is_not_a_number_is_the_default_share() {
    let p = problem_on(small_with_samples(4), "horse.png");
    let run = |share| {
        let options = exact::ExactOptions {
            proxy_share: share,
            ..exact::ExactOptions::default()
        };
        exact::optimize(&p, &options, &control(4, Some(60.0)), &mut |_| {})
    };
    let nan = run(f64::NAN);
    let default = run(exact::ExactOptions::default().proxy_share);
    assert_eq!(nan.layers, default.layers);
    assert_eq!(rows(&nan), rows(&default));
    let _ = run(f64::INFINITY);
}
