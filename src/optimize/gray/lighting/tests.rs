use super::*;
use crate::render::lighting::Picture;
use crate::scene::{Build, Film, GridSelect, LightGroup, Scene, Select, preset};
use crate::testkit::{control, random_layers_with};

/// `small` on film with three colour arrays side by side (columns 0–2 red, 3–4 green, 5–7
/// blue of its 8 × 8 lights) and a smooth colour target.
fn problem() -> LightingProblem {
    let mut s = preset("small").unwrap();
    s.build = Some(Build::Film(Film::new(0.1, 0.05)));
    let group = |name: &str, colour: [f64; 3], columns: [usize; 2]| LightGroup {
        name: name.into(),
        colour,
        lighting: 0,
        select: Select::Grid(GridSelect::rect(columns, [0, 8])),
    };
    s.light_groups = vec![
        group("red", [1.0, 0.0, 0.0], [0, 3]),
        group("green", [0.0, 1.0, 0.0], [3, 5]),
        group("blue", [0.0, 0.0, 1.0], [5, 8]),
    ];
    let scene = Scene::new(s).unwrap();
    let [w, h] = scene.screen.pixels;
    let channel = |f: &dyn Fn(f64, f64) -> f64| {
        (0..w * h)
            .map(|p| f((p % w) as f64 / w as f64, (p / w) as f64 / h as f64))
            .collect()
    };
    let targets = vec![Picture {
        channels: vec![
            channel(&|x, _| 0.2 + 0.6 * x),
            channel(&|_, y| 0.8 - 0.6 * y),
            channel(&|x, y| 0.3 + 0.4 * (x * y)),
        ],
    }];
    LightingProblem {
        scene,
        targets,
        weight: None,
    }
}

fn quick() -> GrayOptions {
    GrayOptions {
        max_iterations: Some(25),
        ..GrayOptions::default()
    }
}

fn energy(p: &LightingProblem, out: &GrayOutcome) -> f64 {
    let gl = GrayLightings::new(&p.scene, &p.targets, None);
    let tau = gl.tau();
    let t: Vec<Vec<f64>> = out
        .gray
        .iter()
        .map(|g| g.as_ref().unwrap().transmittances(tau))
        .collect();
    let refs: Vec<&[f64]> = t.iter().map(Vec::as_slice).collect();
    gl.energy_gradient(&refs).energy
}

/// From a binary design the descent lowers the summed error, and the same seed gives the same
/// levels on one thread and on three.
#[test]
fn descends_from_a_binary_design_and_is_the_same_on_any_thread_count() {
    let p = problem();
    let init = random_layers_with(&mut Rng::new(5), &p.scene, 0.4);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| optimize_lightings(&p, &init, &quick(), &control(3, None), &mut |_| {}))
    };
    let one = run(1);
    let three = run(3);
    assert_eq!(one.gray, three.gray, "the same levels at 1 and 3 threads");
    let gl = GrayLightings::new(&p.scene, &p.targets, None);
    let tau = gl.tau();
    let t = crate::render::gray::stack_transmittances(&init, &[], tau);
    let refs: Vec<&[f64]> = t.iter().map(Vec::as_slice).collect();
    let before = gl.energy_gradient(&refs).energy;
    let after = energy(&p, &one);
    assert!(
        after < 0.8 * before,
        "the error fell from {before} to only {after}"
    );
    assert!(one.outcome.iterations > 0 && one.outcome.iterations <= 25);
}

/// An all-portal start is a flat one, jittered by the seed: another seed, other levels.
#[test]
fn a_flat_start_depends_on_the_seed() {
    let p = problem();
    let init: Vec<LayerGrid> = p.scene.layers.iter().map(LayerGrid::open_for).collect();
    let opts = GrayOptions {
        max_iterations: Some(3),
        ..GrayOptions::default()
    };
    let a = optimize_lightings(&p, &init, &opts, &control(1, None), &mut |_| {});
    let b = optimize_lightings(&p, &init, &opts, &control(2, None), &mut |_| {});
    let a2 = optimize_lightings(&p, &init, &opts, &control(1, None), &mut |_| {});
    assert_eq!(a.gray, a2.gray);
    assert_ne!(a.gray, b.gray);
}
