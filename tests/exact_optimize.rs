//! The exact optimiser on the `small` preset: it beats the paper's method on the physical image
//! within the same time limit, is deterministic for a seed, leaves fixed layers alone, and stops
//! on time; and on `paper-fig10`'s geometry at reduced size `default` beats `fast`.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

mod common;

use common::problem_on;
use softshadow::LayerGrid;
use softshadow::imageio::load_picture;
use softshadow::metrics::psnr;
use softshadow::optimize::{Control, Outcome, Problem, exact, paper};
use softshadow::render::Renderer;
use softshadow::scene::{Scene, preset};

fn problem(picture: &str) -> Problem {
    problem_on(preset("small").unwrap(), picture)
}

fn control(seed: u64, seconds: f64) -> Control {
    Control {
        seed,
        time_limit: Some(Duration::from_secs_f64(seconds)),
        stop: Arc::new(AtomicBool::new(false)),
    }
}

fn physical_psnr(scene: &Scene, outcome: &Outcome, target: &[f64]) -> f64 {
    psnr(
        &Renderer::new(scene).physical(&outcome.layers).brightness(),
        target,
    )
}

#[test]
fn exact_beats_paper_on_small_within_the_same_time_limit() {
    for picture in ["astronaut.png", "horse.png"] {
        let p = problem(picture);
        let c = control(1, 1.5);
        let e = exact::optimize(&p, &exact::ExactOptions::default(), &c, &mut |_| {});
        let q = paper::optimize(&p, &paper::PaperOptions::default(), &c, &mut |_| {});
        let (pe, pq) = (
            physical_psnr(&p.scene, &e, &p.target),
            physical_psnr(&p.scene, &q, &p.target),
        );
        assert!(
            pe > pq + 1.0,
            "{picture}: exact {pe:.2} dB vs paper {pq:.2} dB"
        );
        // The last reported step describes the returned design.
        let last = e.history.last().unwrap();
        assert!((last.psnr_db - pe).abs() < 1e-6 || e.stopped_early);
    }
}

#[test]
fn same_seed_same_design_and_fixed_layers_stay() {
    let mut p = problem("camera.png");
    let mut fixed = LayerGrid::open_for(&p.scene.layers[1]);
    for c in 0..fixed.blocker.len() {
        fixed.blocker[c] = c % 7 == 0;
    }
    p.init[1] = fixed.clone();
    p.fixed[1] = true;
    let options = exact::ExactOptions {
        anneal_sweeps: 5,
        tolerance: 0.0,
        ..exact::ExactOptions::default()
    };
    let a = exact::optimize(&p, &options, &control(7, 30.0), &mut |_| {});
    let b = exact::optimize(&p, &options, &control(7, 30.0), &mut |_| {});
    assert_eq!(a.layers, b.layers);
    assert_eq!(a.layers[1], fixed);
    assert!(!a.stopped_early);
    // Converged means a local minimum: no single free flip lowers the physical error.
    let state = softshadow::render::Engine::new(&p.scene, a.layers.clone(), p.target.clone(), None);
    for k in [0, 2] {
        for c in 0..state.cells(k) {
            assert!(state.delta(k, c) >= -1e-9, "cell {k}/{c} still improves");
        }
    }
}

#[test]
fn stops_at_the_time_limit_with_the_best_so_far() {
    let mut p = problem("astronaut.png");
    p.scene = preset("paper-fig10").unwrap();
    let bytes = std::fs::read(format!(
        "{}/fixtures/astronaut.png",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    p.target = load_picture(
        &bytes,
        p.scene.screen.pixels,
        1.0,
        softshadow::colour::Transfer::Gamma(1.0),
        "t",
    )
    .unwrap();
    p.init = p.scene.layers.iter().map(LayerGrid::open_for).collect();
    let start = std::time::Instant::now();
    let out = exact::optimize(
        &p,
        &exact::ExactOptions::default(),
        &control(1, 0.5),
        &mut |_| {},
    );
    assert!(out.stopped_early);
    assert!(
        start.elapsed() < Duration::from_secs(3),
        "{:?}",
        start.elapsed()
    );
    let open: Vec<LayerGrid> = p.scene.layers.iter().map(LayerGrid::open_for).collect();
    let r = Renderer::new(&p.scene);
    assert!(
        psnr(&r.physical(&out.layers).brightness(), &p.target)
            > psnr(&r.physical(&open).brightness(), &p.target)
    );
}

#[test]
fn point_light_scenes_take_the_general_path_to_a_local_minimum() {
    let mut p = problem("camera.png");
    let grid = p.scene.light_positions();
    // Every other light of the 8×8 grid, listed as points: the general path.
    p.scene.lights = softshadow::scene::Lights::Points(grid.into_iter().step_by(2).collect());
    p.scene = Scene::new(p.scene).unwrap();
    let options = exact::ExactOptions {
        tolerance: 0.0,
        anneal_sweeps: 3,
        ..exact::ExactOptions::default()
    };
    let out = exact::optimize(&p, &options, &control(3, 30.0), &mut |_| {});
    assert!(!out.stopped_early);
    let r = Renderer::new(&p.scene);
    let open: Vec<LayerGrid> = p.scene.layers.iter().map(LayerGrid::open_for).collect();
    let (before, after) = (
        psnr(&r.physical(&open).brightness(), &p.target),
        psnr(&r.physical(&out.layers).brightness(), &p.target),
    );
    assert!(after > before + 5.0, "{before} -> {after}");
    let state =
        softshadow::render::Engine::new(&p.scene, out.layers.clone(), p.target.clone(), None);
    for k in 0..3 {
        for c in 0..state.cells(k) {
            assert!(state.delta(k, c) >= -1e-9, "cell {k}/{c} still improves");
        }
    }
}

/// The run with `threads` worker threads.
fn on_threads(threads: usize, f: impl FnOnce() -> Outcome + Send) -> Outcome {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// The log without its clock column.
fn rows(o: &Outcome) -> Vec<softshadow::optimize::Step> {
    o.history
        .iter()
        .map(|s| softshadow::optimize::Step { seconds: 0.0, ..*s })
        .collect()
}

#[test]
fn every_effort_gives_the_same_layers_and_log_at_any_thread_count() {
    let p = problem("astronaut.png");
    let no_limit = Control {
        time_limit: None,
        ..control(5, 1.0)
    };
    // The last case gives the level no work-budget sweeps, so it anneals by `fine_sweeps` at
    // the low start acceptance, with screened sweeps throughout.
    for (effort, work) in [
        (exact::Effort::Fast, None),
        (exact::Effort::Default, None),
        (exact::Effort::Best, None),
        (exact::Effort::Default, Some(0.0)),
    ] {
        let of = exact::ExactOptions::of(effort);
        let options = exact::ExactOptions {
            reheats: 1,
            level_work: work.unwrap_or(of.level_work),
            ..of
        };
        let one = on_threads(1, || exact::optimize(&p, &options, &no_limit, &mut |_| {}));
        let two = on_threads(2, || exact::optimize(&p, &options, &no_limit, &mut |_| {}));
        let four = on_threads(4, || exact::optimize(&p, &options, &no_limit, &mut |_| {}));
        assert_eq!(one.layers, two.layers, "{effort:?}");
        assert_eq!(one.layers, four.layers, "{effort:?}");
        assert_eq!(rows(&one), rows(&two), "{effort:?}");
        assert_eq!(rows(&one), rows(&four), "{effort:?}");
        assert!(!one.stopped_early);
        if effort != exact::Effort::Fast {
            // Annealing sweeps are logged with their temperature and acceptance.
            assert!(
                one.history
                    .iter()
                    .any(|s| s.temperature.is_some_and(|t| t > 0.0))
            );
            assert!(
                one.history
                    .iter()
                    .all(|s| s.acceptance.is_none_or(|a| (0.0..=1.0).contains(&a)))
            );
        }
    }
}

/// Least PSNR gain of `default` over `fast` on [`small_paper`]: measured +0.026 dB (camera) and
/// +0.070 dB (astronaut) through the CLI on the same scene (docs/optimisers.md); the margin
/// leaves room for another platform's libm taking another descent path.
const MARGIN: f64 = 0.01;

/// `paper-fig10`'s geometry at a sixteenth of its ray work: 128² pixels, 32² lights, 3 × 64²
/// cells (two levels, 32² then 64²; the finest gets no work-budget sweeps, as on the preset).
fn small_paper(picture: &str) -> Problem {
    let mut scene = preset("paper-fig10").unwrap();
    scene.screen.pixels = [128, 128];
    if let softshadow::scene::Lights::Grid(g) = &mut scene.lights {
        g.count = [32, 32];
    }
    for l in &mut scene.layers {
        l.cells = [64, 64];
    }
    problem_on(Scene::from_json(&scene.to_json()).unwrap(), picture)
}

#[test]
fn default_beats_fast_on_a_reduced_paper_scene() {
    let no_limit = Control {
        time_limit: None,
        ..control(1, 1.0)
    };
    let mut gains = Vec::new();
    for picture in ["astronaut.png", "camera.png"] {
        let p = small_paper(picture);
        let run = |effort| {
            let o = exact::optimize(&p, &exact::ExactOptions::of(effort), &no_limit, &mut |_| {});
            assert!(!o.stopped_early);
            physical_psnr(&p.scene, &o, &p.target)
        };
        let (fast, default) = (run(exact::Effort::Fast), run(exact::Effort::Default));
        println!("{picture}: fast {fast:.3} dB, default {default:.3} dB");
        gains.push(default - fast);
    }
    // What the fine level's low-temperature annealing measurably buys (see docs/optimisers.md).
    assert!(gains.iter().all(|&g| g > MARGIN), "{gains:?}");
}

#[test]
fn default_and_best_end_at_a_local_minimum_with_exact_bookkeeping_and_best_is_no_worse() {
    let p = problem("horse.png");
    let no_limit = Control {
        time_limit: None,
        ..control(2, 1.0)
    };
    let mut energies = Vec::new();
    for effort in [exact::Effort::Default, exact::Effort::Best] {
        // Tolerance 0: descents end only where no single flip improves.
        let options = exact::ExactOptions {
            reheats: 2,
            tolerance: 0.0,
            ..exact::ExactOptions::of(effort)
        };
        let out = exact::optimize(&p, &options, &no_limit, &mut |_| {});
        let state =
            softshadow::render::Engine::new(&p.scene, out.layers.clone(), p.target.clone(), None);
        // The running energy after every flip, swap and undone swap equals a fresh build.
        let logged = out.history.last().unwrap().energy;
        assert!(
            (logged - state.energy()).abs() < 1e-6 * state.energy(),
            "{effort:?}: logged {logged} vs fresh {}",
            state.energy()
        );
        for k in 0..3 {
            for c in 0..state.cells(k) {
                assert!(
                    state.delta(k, c) >= -1e-9,
                    "{effort:?}: cell {k}/{c} improves"
                );
            }
        }
        energies.push(state.energy());
    }
    // Best runs default's schedule first and keeps the best design it finds after it.
    assert!(energies[1] <= energies[0] + 1e-9, "{energies:?}");
}

#[test]
fn best_stops_at_the_time_limit_with_its_best_design() {
    let p = problem("camera.png");
    let start = std::time::Instant::now();
    let out = exact::optimize(
        &p,
        &exact::ExactOptions::of(exact::Effort::Best),
        &control(1, 3.0),
        &mut |_| {},
    );
    let took = start.elapsed();
    // Best runs until the limit (it checks the clock between chunks of a sweep).
    assert!(out.stopped_early);
    assert!(took < Duration::from_secs(6), "{took:?}");
    // Its first descent (0.3 s on a quiet machine) is done well within the limit.
    let pe = physical_psnr(&p.scene, &out, &p.target);
    assert!(pe > 19.0, "{pe}");
}

/// What a colouring of cells by footprint could run in parallel: per layer of each preset, the
/// cells whose footprints overlap a centre cell's (they must not be evaluated together), and
/// so about how many cells of the layer could be evaluated at once. Prints; run with
/// `cargo test --release --test exact_optimize footprint -- --ignored --nocapture`.
#[test]
#[ignore]
fn footprint_overlap_per_layer() {
    for name in ["small", "lego-lamp", "paper-fig10"] {
        let scene = preset(name).unwrap();
        let layers: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
        let state =
            softshadow::render::Engine::new(&scene, layers, vec![0.5; scene.pixel_count()], None);
        for (k, l) in scene.layers.iter().enumerate() {
            let [cols, rows] = l.cells;
            let ((c0, c1), (r0, r1)) = state.neighbourhood(k, cols / 2, rows / 2);
            let (w, h) = (c1 - c0, r1 - r0);
            println!(
                "{name} layer {k}: {cols}×{rows} cells, footprint overlaps {w}×{h} cells, \
                 about {} footprint-disjoint cells at once",
                cols.div_ceil(w) * rows.div_ceil(h)
            );
        }
    }
}

/// `coarse_max_lights`: on [`small_paper`] (32² lights) a cap of 256 gives its 32²-cell level
/// 16² lights. The finest level still descends under all the lights to a local minimum, as
/// good as from the all-lights start to within `COARSE_LIGHTS_MARGIN`, and the run is the same
/// at any thread count.
#[test]
fn coarse_levels_under_fewer_lights_end_as_well_and_thread_independent() {
    let no_limit = Control {
        time_limit: None,
        ..control(1, 1.0)
    };
    let p = small_paper("astronaut.png");
    let all = exact::ExactOptions::of(exact::Effort::Fast);
    let fewer = exact::ExactOptions {
        coarse_max_lights: 256,
        ..all.clone()
    };
    let a = exact::optimize(&p, &all, &no_limit, &mut |_| {});
    let one = on_threads(1, || exact::optimize(&p, &fewer, &no_limit, &mut |_| {}));
    let two = on_threads(2, || exact::optimize(&p, &fewer, &no_limit, &mut |_| {}));
    assert_eq!(one.layers, two.layers);
    assert_eq!(rows(&one), rows(&two));
    assert!(!one.stopped_early && !a.stopped_early);
    // The coarse level was solved under other lights: its first row (all portals) differs.
    assert_ne!(one.history[0].energy, a.history[0].energy);
    let (pa, pf) = (
        physical_psnr(&p.scene, &a, &p.target),
        physical_psnr(&p.scene, &one, &p.target),
    );
    println!("all lights {pa:.3} dB, coarse level under 16² lights {pf:.3} dB");
    assert!(pf > pa - COARSE_LIGHTS_MARGIN, "{pf} vs {pa}");
}

/// Measured: see the test's printed line (docs/optimisers.md, "At 512² pixels").
const COARSE_LIGHTS_MARGIN: f64 = 0.1;
