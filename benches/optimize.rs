//! Exact-optimiser benchmarks (issue 4): the ΔE engine's hot routines on `paper-fig10` with
//! random layers, and a whole run on `small` at each effort level. `scripts/bench` compares
//! methods and levels. The preset carries a printed build; `exact/paper-fig10-ideal` is the
//! same without it, and `delta_sample_layer{k}` (the ΔE of 256 seeded random cells of layer k,
//! a sweep's unit of work, where one centre cell can be unrepresentative) on both gives the
//! printed model's cost against the ideal plane's (docs/engine.md).

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use criterion::{Criterion, criterion_group, criterion_main};
use softshadow::optimize::exact::{self, Effort, ExactOptions};
use softshadow::optimize::{Control, Problem};
use softshadow::render::Engine;
use softshadow::scene::preset;
use softshadow::{LayerGrid, rng::Rng};

fn random_layers(scene: &softshadow::Scene, rng: &mut Rng) -> Vec<LayerGrid> {
    softshadow::testkit::random_layers_with(rng, scene, 0.3)
}

fn bench(c: &mut Criterion) {
    let mut rng = Rng::new(1);
    let scene = preset("paper-fig10").unwrap();
    let layers = random_layers(&scene, &mut rng);
    let target: Vec<f64> = (0..scene.pixel_count()).map(|_| rng.next_f64()).collect();
    let sample: Vec<usize> = (0..256).map(|_| rng.below(128 * 128)).collect();
    for (name, scene) in [
        ("paper-fig10", scene.clone()),
        ("paper-fig10-ideal", scene.ideal()),
    ] {
        let mut g = c.benchmark_group(format!("exact/{name}"));
        g.sample_size(10);
        g.bench_function("engine_new", |b| {
            b.iter(|| Engine::new(&scene, layers.clone(), target.clone(), None))
        });
        let mut state = Engine::new(&scene, layers.clone(), target.clone(), None);
        // One cell of each layer near the centre: counting its rays is the unit of a sweep.
        for k in 0..3 {
            let cell = 64 * 128 + 64;
            g.bench_function(format!("delta_layer{k}"), |b| {
                b.iter(|| state.delta(k, cell))
            });
            g.bench_function(format!("delta_sample_layer{k}"), |b| {
                b.iter(|| sample.iter().map(|&x| state.delta(k, x)).sum::<f64>())
            });
        }
        g.bench_function("try_flip_layer0_twice", |b| {
            b.iter(|| {
                state.try_flip(0, 64 * 128 + 64, |_| true);
                state.try_flip(0, 64 * 128 + 64, |_| true)
            })
        });
        g.finish();
    }

    let small = preset("small").unwrap();
    let target: Vec<f64> = (0..small.pixel_count())
        .map(|p| ((p % 64) as f64 / 63.0 + (p / 64) as f64 / 63.0) / 2.0)
        .collect();
    let problem = Problem {
        init: small.layers.iter().map(LayerGrid::open_for).collect(),
        fixed: vec![false; 3],
        user_importance: None,
        target,
        scene: small,
    };
    let control = Control {
        seed: 1,
        time_limit: None,
        stop: Arc::new(AtomicBool::new(false)),
    };
    let mut g = c.benchmark_group("exact/small");
    g.sample_size(10);
    for effort in [Effort::Fast, Effort::Default] {
        let options = ExactOptions::of(effort);
        g.bench_function(format!("optimize_{effort:?}").to_lowercase(), |b| {
            b.iter(|| exact::optimize(&problem, &options, &control, &mut |_| {}))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
