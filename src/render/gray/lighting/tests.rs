use super::*;
use crate::render::lighting::Lightings;
use crate::rng::Rng;
use crate::scene::Build;
use crate::testkit::{
    Bounds, for_seeds, random_build, random_groups, random_layers, random_light_model, random_scene,
};

const BOUNDS: Bounds = Bounds {
    cells: 10,
    points: 24,
    grid: [10, 6],
    pixels: 10,
};

/// A random scene that holds gray layers (film or no build, with or without a light model)
/// with random light groups over one or two lightings.
fn grouped(rng: &mut Rng) -> Scene {
    loop {
        let points = rng.chance(0.3);
        let mut scene = random_scene(rng, points, &BOUNDS);
        scene = random_build(rng, &scene);
        if matches!(scene.build, Some(Build::Printed(_))) {
            continue;
        }
        if rng.chance(0.3) {
            scene = random_light_model(rng, &scene);
        }
        scene.light_groups = random_groups(rng, &scene);
        if let Ok(s) = Scene::new(scene) {
            return s;
        }
    }
}

/// One random target per lighting, colour or gray.
fn targets(rng: &mut Rng, scene: &Scene) -> Vec<Picture> {
    let n = scene.pixel_count();
    (0..scene.lighting_count())
        .map(|_| {
            let channels = if rng.chance(0.5) { 3 } else { 1 };
            Picture {
                channels: (0..channels)
                    .map(|_| (0..n).map(|_| rng.next_f64()).collect())
                    .collect(),
            }
        })
        .collect()
}

fn refs(t: &[Vec<f64>]) -> Vec<&[f64]> {
    t.iter().map(Vec::as_slice).collect()
}

/// The summed gradient is the derivative of the summed error: central differences of the
/// error over every lighting and channel agree, on random light-group scenes.
#[test]
fn summed_gradient_matches_finite_differences() {
    for_seeds(3_000, |seed, rng| {
        let scene = grouped(rng);
        let targets = targets(rng, &scene);
        let n = scene.pixel_count();
        let weight = rng
            .chance(0.5)
            .then(|| (0..n).map(|_| 0.5 + rng.next_f64()).collect::<Vec<f64>>());
        let gl = GrayLightings::new(&scene, &targets, weight);
        let tau = gl.tau();
        let mut trans: Vec<Vec<f64>> = scene
            .layers
            .iter()
            .map(|l| {
                (0..l.cells[0] * l.cells[1])
                    .map(|_| tau + (1.0 - tau) * rng.next_f64())
                    .collect()
            })
            .collect();
        let eg = gl.energy_gradient(&refs(&trans));
        for _ in 0..6 {
            let k = rng.below(trans.len());
            let c = rng.below(trans[k].len());
            let h = 1e-5;
            let keep = trans[k][c];
            trans[k][c] = keep + h;
            let up = gl.energy_gradient(&refs(&trans)).energy;
            trans[k][c] = keep - h;
            let down = gl.energy_gradient(&refs(&trans)).energy;
            trans[k][c] = keep;
            let fd = (up - down) / (2.0 * h);
            let g = eg.grad[k][c];
            assert!(
                (fd - g).abs() <= 1e-6 * (1.0 + fd.abs()),
                "seed {seed}, layer {k} cell {c}: finite difference {fd} vs gradient {g}"
            );
        }
        Ok(())
    });
}

/// Binary layers seen as transmittances (blockers τ, portals 1) give the binary state's
/// images (`Lightings`, the group engines) and its error, on random light-group scenes: the
/// two share one definition of a lighting's image.
#[test]
fn binary_layers_give_the_binary_states_images() {
    for_seeds(3_000, |seed, rng| {
        let scene = grouped(rng);
        let targets = targets(rng, &scene);
        let layers = random_layers(rng, &scene);
        let gl = GrayLightings::new(&scene, &targets, None);
        let tau = gl.tau();
        let trans = super::super::stack_transmittances(&layers, &[], tau);
        let state = Lightings::new(&scene, layers, &targets, None);
        let images = gl.images(&refs(&trans));
        for (l, image) in images.iter().enumerate() {
            for (c, (a, b)) in image.iter().zip(state.image(l)).enumerate() {
                for (p, (x, y)) in a.iter().zip(&b).enumerate() {
                    assert!(
                        (x - y).abs() <= 1e-9,
                        "seed {seed}: lighting {l} channel {c} pixel {p}: {x} vs {y}"
                    );
                }
            }
        }
        let e = gl.energy_gradient(&refs(&trans)).energy;
        assert!(
            (e - state.energy()).abs() <= 1e-9 * (1.0 + e),
            "seed {seed}: energy {e} vs {}",
            state.energy()
        );
        Ok(())
    });
}
