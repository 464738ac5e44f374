//! Unit tests of the parent module.

use super::*;
use crate::render::Renderer;
use crate::scene::{Lights, Scene, preset};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

fn random_layers(scene: &Scene, rng: &mut Rng, p: f64) -> Vec<LayerGrid> {
    crate::testkit::random_layers_with(rng, scene, p)
}

fn points_version(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    s.lights = Lights::Points(scene.light_positions());
    s
}

/// A random small scene (grid or point lights, 1–3 layers, random heights and extents).
fn random_scene(rng: &mut Rng, points: bool) -> Scene {
    use crate::scene::{Layer, LightGrid, Outside, Screen};
    let lz = 300.0 + rng.next_f64() * 700.0;
    let layers = (0..1 + rng.below(3))
        .map(|_| Layer {
            z: lz * (0.05 + 0.85 * rng.next_f64()),
            size: [80.0 + rng.next_f64() * 200.0, 80.0 + rng.next_f64() * 200.0],
            cells: [1 + rng.below(20), 1 + rng.below(20)],
            center: [rng.next_f64() * 20.0 - 10.0, rng.next_f64() * 20.0 - 10.0],
        })
        .collect();
    let grid = LightGrid {
        z: lz,
        size: [10.0 + rng.next_f64() * 200.0, 10.0 + rng.next_f64() * 200.0],
        count: [1 + rng.below(12), 1 + rng.below(12)],
        center: [rng.next_f64() * 20.0 - 10.0, 0.0],
    };
    let mut s = Scene {
        screen: Screen {
            size: [200.0, 150.0 + rng.next_f64() * 100.0],
            pixels: [4 + rng.below(24), 4 + rng.below(24)],
            center: [0.0, 0.0],
        },
        lights: Lights::Grid(grid),
        layers,
        outside: if rng.chance(0.5) {
            Outside::Open
        } else {
            Outside::Blocked
        },
        build: None,
        light_groups: Vec::new(),
        light_model: None,
    };
    if points {
        // Jitter heights so the point path sees a non-separable set of lights.
        let mut p = s.light_positions();
        for l in &mut p {
            l[2] *= 1.0 + 0.5 * rng.next_f64();
            l[0] += rng.next_f64() * 5.0;
        }
        s.lights = Lights::Points(p);
    }
    Scene::new(s).unwrap()
}

#[test]
fn fast_delta_energy_equals_full_recompute() {
    arbtest::arbtest(|u| {
        let mut rng = Rng::new(u.arbitrary()?);
        let points = u.arbitrary()?;
        let scene = random_scene(&mut rng, points);
        let density = rng.next_f64();
        let layers = random_layers(&scene, &mut rng, density);
        let [w, h] = scene.screen.pixels;
        let target: Vec<f64> = (0..w * h).map(|_| rng.next_f64()).collect();
        let renderer = Renderer::new(&scene);
        let geo = Geometry::new(&scene);
        let open = geo.open_sum(&layers);
        let before = metrics::energy(&renderer.fractional(&layers), &target);
        let k = rng.below(layers.len());
        let c = rng.below(layers[k].blocker.len());
        let de = delta_energy(&geo, &layers, &open, &target, &[(k, c)])[0];
        let mut flipped = layers.clone();
        flipped[k].flip(c);
        let after = metrics::energy(&renderer.fractional(&flipped), &target);
        let tol = 1e-9 * (1.0 + before.abs());
        assert!(
            (de - (after - before)).abs() <= tol,
            "layer {k} cell {c}: fast {de} vs full {}",
            after - before
        );
        // The incremental open-ray update agrees with a full recompute too.
        let mut inc = open.clone();
        apply_flip(&geo, &mut inc, k, c, flipped[k].blocker[c]);
        assert_eq!(inc, geo.open_sum(&flipped));
        Ok(())
    })
    .budget_ms(1500);
}

#[test]
fn grid_and_point_paths_give_the_same_delta_energy() {
    let scene = preset("small").unwrap();
    let mut rng = Rng::new(9);
    let layers = random_layers(&scene, &mut rng, 0.3);
    let target: Vec<f64> = (0..scene.pixel_count()).map(|_| rng.next_f64()).collect();
    let free: Vec<(usize, usize)> = (0..3)
        .flat_map(|k| (0..layers[k].blocker.len()).map(move |c| (k, c)))
        .collect();
    let grid = Geometry::new(&scene);
    let point = Geometry::points(&scene);
    let a = delta_energy(&grid, &layers, &grid.open_sum(&layers), &target, &free);
    let b = delta_energy(&point, &layers, &point.open_sum(&layers), &target, &free);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() <= 1e-12 * (1.0 + x.abs()), "{x} vs {y}");
    }
}

#[test]
fn open_sums_match_the_renderer() {
    for scene in [
        preset("small").unwrap(),
        points_version(&preset("small").unwrap()),
    ] {
        for outside in [crate::scene::Outside::Blocked, crate::scene::Outside::Open] {
            let mut scene = scene.clone();
            scene.outside = outside;
            let mut rng = Rng::new(3);
            let layers = random_layers(&scene, &mut rng, 0.4);
            let geo = Geometry::new(&scene);
            let nl = (geo.layer_count() * geo.lights) as f64;
            let frac: Vec<f64> = geo
                .open_sum(&layers)
                .iter()
                .map(|&s| s as f64 / nl)
                .collect();
            assert_eq!(frac, Renderer::new(&scene).fractional(&layers));
        }
    }
}

#[test]
fn runs_converge_and_respect_fixed_layers() {
    let scene = preset("small").unwrap();
    let [w, h] = scene.screen.pixels;
    let target: Vec<f64> = (0..w * h)
        .map(|n| ((n % w) as f64 / w as f64 * 0.8 + 0.1).round() * 0.5 + 0.2)
        .collect();
    let mut rng = Rng::new(5);
    let init = random_layers(&scene, &mut rng, 0.2);
    let problem = Problem {
        scene: scene.clone(),
        target,
        user_importance: None,
        init: init.clone(),
        fixed: vec![false, true, false],
    };
    let control = Control {
        seed: 1,
        time_limit: None,
        stop: Arc::new(AtomicBool::new(false)),
    };
    let out = optimize(&problem, &PaperOptions::default(), &control, &mut |_| {});
    assert_eq!(out.layers[1], init[1], "a fixed layer never changes");
    assert!(!out.stopped_early);
    let first = out.history[0].psnr_db;
    let last = out.history.last().unwrap().psnr_db;
    assert!(last > first + 1.0, "{first} -> {last}");
    assert_eq!(
        out.history.last().unwrap().batch,
        1,
        "ends after batch 1 fails"
    );
}
