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

/// Options for a quick run of the small test problems: a little work a level, 2 to 4 sweeps.
fn quick() -> LightingOptions {
    LightingOptions {
        level_work: 1e6,
        min_sweeps: 2,
        max_sweeps: 4,
        ..LightingOptions::default()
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
    let opts = quick();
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
        balance: 0.0,
        ..quick()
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
        own_balance: 0.0,
        ..quick()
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
    let base = quick();
    let out = optimize(&p, &base, &control(), &mut |_| {});
    let w = out
        .weights
        .expect("a balanced run of two lightings is weighted");
    assert_eq!(w.len(), 2);
    assert!((w.iter().sum::<f64>() / 2.0 - 1.0).abs() < 1e-12, "{w:?}");
    assert!(w[0] != w[1], "the balance moved them: {w:?}");
    let plain = LightingOptions {
        balance: 0.0,
        ..base
    };
    assert_eq!(optimize(&p, &plain, &control(), &mut |_| {}).weights, None);
}

#[test]
fn gap_balance_gives_the_lighting_furthest_from_its_reference_more_weight() {
    let p = two_lightings();
    let state = Lightings::new(
        &p.scene,
        p.scene.layers.iter().map(LayerGrid::open_for).collect(),
        &p.targets,
        None,
    );
    // Margins count as roomy from −99 dB: the gap factor acts in full (t = 1).
    let opts = LightingOptions {
        gap_balance: 1.0,
        margin_goal_db: -100.0,
        gap_margin_db: -99.0,
        ..LightingOptions::default()
    };
    let w =
        |o: &LightingOptions, r: Option<&[f64]>| balance_weights(&state, &p.targets, o, None, r);
    // Lighting 0's picture alone reaches a far lower error: it is further from its optimum.
    let to0 = w(&opts, Some(&[1e-3, 1e3]));
    let to1 = w(&opts, Some(&[1e3, 1e-3]));
    assert!(to0[0] > to0[1] && to1[1] > to1[0], "{to0:?} {to1:?}");
    // Equal references: the gap factor is 1, and with t = 1 the own-error factor is gone.
    let same = w(&opts, Some(&[1.0, 1.0]));
    let no_own = w(
        &LightingOptions {
            own_balance: 0.0,
            ..opts.clone()
        },
        Some(&[1.0, 1.0]),
    );
    for (a, b) in same.iter().zip(&no_own) {
        assert!((a - b).abs() < 1e-12, "{same:?} {no_own:?}");
    }
    // Off, or no references: the rule without it, bit for bit.
    let off = LightingOptions {
        gap_balance: 0.0,
        ..opts.clone()
    };
    assert_eq!(w(&off, Some(&[1e-3, 1e3])), w(&off, None));
    assert_eq!(w(&opts, None), w(&off, None));
    // Margins short of the goal (every margin is under 100 dB): the gap factor does not act.
    let tight = LightingOptions {
        margin_goal_db: 100.0,
        gap_margin_db: 101.0,
        ..opts.clone()
    };
    let plain = LightingOptions {
        gap_margin_db: 101.0,
        ..off
    };
    assert_eq!(w(&tight, Some(&[1e-3, 1e3])), w(&plain, None));
}

#[test]
fn gap_balance_computes_its_references_once() {
    let p = two_lightings();
    let base = quick();
    assert_eq!(
        optimize(
            &p,
            &LightingOptions {
                gap_balance: 0.0,
                ..base.clone()
            },
            &control(),
            &mut |_| {}
        )
        .references,
        None
    );
    let on = optimize(
        &p,
        &LightingOptions {
            gap_balance: 1.0,
            ..base
        },
        &control(),
        &mut |_| {},
    );
    let r = on.references.expect("computed");
    assert_eq!(r.len(), 2);
    assert!(r.iter().all(|&e| e.is_finite() && e > 0.0), "{r:?}");
}
