//! Render benchmarks on the `paper-fig10` preset with random layers: the ideal plane, the
//! built models (printed slabs, film) and the general point path.

use criterion::{Criterion, criterion_group, criterion_main};
use softshadow::scene::{Build, Film, Printed, preset};
use softshadow::{LayerGrid, Renderer, rng::Rng};

fn random_layers(scene: &softshadow::Scene) -> Vec<LayerGrid> {
    softshadow::testkit::random_layers_with(&mut Rng::new(1), scene, 0.3)
}

fn bench(c: &mut Criterion) {
    let scene = preset("paper-fig10").unwrap();
    let layers = random_layers(&scene);
    let r = Renderer::new(&scene);
    let mut g = c.benchmark_group("paper-fig10");
    g.sample_size(20);
    g.bench_function("physical", |b| b.iter(|| r.physical(&layers)));
    g.bench_function("fractional", |b| b.iter(|| r.fractional(&layers)));
    g.bench_function("renderer_setup", |b| b.iter(|| Renderer::new(&scene)));
    g.finish();
    // The built models: printed slabs with the export's defaults, and film.
    let mut g = c.benchmark_group("paper-fig10-built");
    g.sample_size(20);
    for (name, build) in [
        (
            "printed",
            Build::Printed(Printed {
                thickness: 1.2,
                growth: 0.2,
            }),
        ),
        (
            "film",
            Build::Film(Film {
                thickness: 0.1,
                blocker_transmittance: 0.05,
                tone_curve: None,
            }),
        ),
    ] {
        let mut built = scene.clone();
        built.build = Some(build);
        let built = softshadow::Scene::new(built).unwrap();
        let r = Renderer::new(&built);
        g.bench_function(format!("{name}/physical"), |b| {
            b.iter(|| r.physical(&layers))
        });
        g.bench_function(format!("{name}/renderer_setup"), |b| {
            b.iter(|| Renderer::new(&built))
        });
    }
    g.finish();
    let small = preset("small").unwrap();
    let small_layers = random_layers(&small);
    let rp = Renderer::new_point_path(&scene);
    let mut g = c.benchmark_group("paper-fig10-point-path");
    g.sample_size(10);
    g.bench_function("physical", |b| b.iter(|| rp.physical(&layers)));
    g.finish();
    let rs = Renderer::new(&small);
    c.bench_function("small/physical", |b| b.iter(|| rs.physical(&small_layers)));
}

criterion_group!(benches, bench);
criterion_main!(benches);
