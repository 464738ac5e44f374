//! Unit tests of the light-group optimiser.

use super::*;
use crate::scene::{GridSelect, LightGroup, Select, preset};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

fn two_lightings() -> LightingProblem {
    let mut scene = preset("small").unwrap();
    let half = |c: [usize; 2], l: usize, name: &str| LightGroup {
        name: name.into(),
        colour: [1.0; 3],
        lighting: l,
        select: Select::Grid(GridSelect::rect(c, [0, 8])),
    };
    scene.light_groups = vec![half([0, 4], 0, "left"), half([4, 8], 1, "right")];
    let scene = Scene::new(scene).unwrap();
    let n = scene.pixel_count();
    let [nx, _] = scene.screen.pixels;
    let a = (0..n)
        .map(|p| if p % nx < nx / 2 { 0.9 } else { 0.2 })
        .collect();
    let b = (0..n)
        .map(|p| if p / nx < nx / 2 { 0.8 } else { 0.1 })
        .collect();
    LightingProblem {
        scene,
        targets: vec![Picture::gray(a), Picture::gray(b)],
        weight: None,
    }
}

fn control() -> Control {
    Control {
        seed: 3,
        time_limit: None,
        stop: Arc::new(AtomicBool::new(false)),
    }
}

#[test]
fn lowers_the_error_and_is_deterministic_at_any_thread_count() {
    let p = two_lightings();
    let opts = LightingOptions {
        level_work: 1e6,
        min_sweeps: 2,
        max_sweeps: 4,
        ..LightingOptions::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| optimize(&p, &opts, &control(), &mut |_| {}))
    };
    let a = run(1);
    let b = run(3);
    assert_eq!(a.layers, b.layers);
    let open = Lightings::new(
        &p.scene,
        p.scene.layers.iter().map(LayerGrid::open_for).collect(),
        &p.targets,
        None,
    );
    let done = Lightings::new(&p.scene, a.layers, &p.targets, None);
    assert!(
        done.energy() < 0.5 * open.energy(),
        "{} vs {}",
        done.energy(),
        open.energy()
    );
}

#[test]
fn contrast_targets_push_away_only_where_the_pictures_differ() {
    let a = Picture::gray(vec![0.5, 0.2, 0.9]);
    let b = Picture::gray(vec![0.5, 0.8, 0.9]);
    let t = contrast_targets(&[a.clone(), b.clone()], 0.25);
    // (T − λU)/(1 − λ): equal pixels stay, others move away from the other picture.
    assert_eq!(t[0].channels[0][0], 0.5);
    assert!((t[0].channels[0][1] - (0.2 - 0.25 * 0.8) / 0.75).abs() < 1e-15);
    assert!(t[0].channels[0][1] < 0.2 && t[1].channels[0][1] > 0.8);
    assert_eq!(contrast_targets(&[a.clone(), b], 0.0)[0], a);
    assert_eq!(contrast_targets(std::slice::from_ref(&a), 0.5)[0], a);
}

#[test]
fn balance_raises_the_worst_margin() {
    let p = two_lightings();
    let margins = |opts: &LightingOptions| {
        let out = optimize(&p, opts, &control(), &mut |_| {});
        let state = Lightings::new(&p.scene, out.layers, &p.targets, None);
        (0..2)
            .map(|l| {
                let img = &state.image(l)[0];
                let own = crate::metrics::psnr(img, &p.targets[l].channels[0]);
                let other = crate::metrics::psnr(img, &p.targets[1 - l].channels[0]);
                own - other
            })
            .fold(f64::INFINITY, f64::min)
    };
    let base = LightingOptions {
        level_work: 1e6,
        min_sweeps: 2,
        max_sweeps: 4,
        balance: 0.0,
        ..LightingOptions::default()
    };
    let plain = margins(&base);
    let balanced = margins(&LightingOptions {
        balance: 0.5,
        balance_rounds: 4,
        ..base.clone()
    });
    assert!(
        balanced > plain,
        "worst margin {balanced:.3} dB vs {plain:.3} dB"
    );
}

#[test]
fn own_balance_raises_the_worst_own_picture() {
    let p = two_lightings();
    let worst_own = |opts: &LightingOptions| {
        let out = optimize(&p, opts, &control(), &mut |_| {});
        let state = Lightings::new(&p.scene, out.layers, &p.targets, None);
        (0..2)
            .map(|l| crate::metrics::psnr(&state.image(l)[0], &p.targets[l].channels[0]))
            .fold(f64::INFINITY, f64::min)
    };
    let base = LightingOptions {
        level_work: 1e6,
        min_sweeps: 2,
        max_sweeps: 4,
        own_balance: 0.0,
        ..LightingOptions::default()
    };
    let margins_only = worst_own(&base);
    let with_own = worst_own(&LightingOptions {
        own_balance: 1.0,
        ..base.clone()
    });
    assert!(
        with_own > margins_only,
        "worst own PSNR {with_own:.3} dB vs {margins_only:.3} dB"
    );
}

#[test]
fn the_outcome_carries_the_final_lighting_weights() {
    let p = two_lightings();
    let base = LightingOptions {
        level_work: 1e6,
        min_sweeps: 2,
        max_sweeps: 4,
        ..LightingOptions::default()
    };
    let out = optimize(&p, &base, &control(), &mut |_| {});
    let w = out.weights.expect("a balanced run of two lightings is weighted");
    assert_eq!(w.len(), 2);
    assert!((w.iter().sum::<f64>() / 2.0 - 1.0).abs() < 1e-12, "{w:?}");
    assert!(w[0] != w[1], "the balance moved them: {w:?}");
    let plain = LightingOptions {
        balance: 0.0,
        ..base
    };
    assert_eq!(optimize(&p, &plain, &control(), &mut |_| {}).weights, None);
}
