//! Export benchmarks on the `paper-fig10` preset (issue 6): meshing and STL bytes of all three
//! layers, random (worst case) and smooth layers.

use criterion::{Criterion, criterion_group, criterion_main};
use softshadow::export::{ExportOptions, stl};
use softshadow::scene::preset;
use softshadow::{LayerGrid, rng::Rng};

fn layers(scene: &softshadow::Scene, p: f64) -> Vec<LayerGrid> {
    let mut rng = Rng::new(1);
    scene
        .layers
        .iter()
        .map(|l| {
            let mut g = LayerGrid::open_for(l);
            g.blocker.iter_mut().for_each(|b| *b = rng.chance(p));
            g
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let scene = preset("paper-fig10").unwrap();
    let opts = ExportOptions::default();
    let mut g = c.benchmark_group("paper-fig10-export");
    g.sample_size(10);
    for (name, p) in [("random", 0.5), ("mostly-open", 0.1)] {
        let grids = layers(&scene, p);
        g.bench_function(format!("stl_layers/{name}"), |b| {
            b.iter(|| stl::layers(&scene, &grids, &opts).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
