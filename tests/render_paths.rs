//! Property tests: the grid fast path, the general point path and the ray-by-ray reference
//! agree exactly on random scenes and layers.

use softshadow::render::{Renderer, reference};
use softshadow::scene::{Layer, LightGrid, Lights, Outside, Scene, Screen};
use softshadow::{LayerGrid, rng::Rng};

fn random_scene(rng: &mut Rng, points: bool) -> Scene {
    let lz = 200.0 + rng.next_f64() * 800.0;
    let n_layers = 1 + rng.below(4);
    let layers = (0..n_layers)
        .map(|_| {
            let z = lz * (0.05 + 0.9 * rng.next_f64());
            Layer {
                z,
                size: [50.0 + rng.next_f64() * 300.0, 50.0 + rng.next_f64() * 300.0],
                cells: [1 + rng.below(40), 1 + rng.below(40)],
                center: [rng.next_f64() * 40.0 - 20.0, rng.next_f64() * 40.0 - 20.0],
            }
        })
        .collect();
    let lights = if points {
        let n = 1 + rng.below(90);
        Lights::Points(
            (0..n)
                .map(|_| {
                    [
                        rng.next_f64() * 300.0 - 150.0,
                        rng.next_f64() * 300.0 - 150.0,
                        lz * (1.0 + rng.next_f64()),
                    ]
                })
                .collect(),
        )
    } else {
        Lights::Grid(LightGrid {
            z: lz,
            size: [10.0 + rng.next_f64() * 300.0, 10.0 + rng.next_f64() * 300.0],
            count: [1 + rng.below(70), 1 + rng.below(12)],
            center: [rng.next_f64() * 20.0 - 10.0, 0.0],
        })
    };
    Scene::new(Scene {
        screen: Screen {
            size: [
                100.0 + rng.next_f64() * 300.0,
                100.0 + rng.next_f64() * 300.0,
            ],
            pixels: [1 + rng.below(24), 1 + rng.below(24)],
            center: [0.0, 5.0],
        },
        lights,
        layers,
        outside: if rng.chance(0.5) {
            Outside::Open
        } else {
            Outside::Blocked
        },
    })
    .unwrap()
}

fn random_layers(rng: &mut Rng, scene: &Scene) -> Vec<LayerGrid> {
    let p = rng.next_f64();
    scene
        .layers
        .iter()
        .map(|l| {
            let mut g = LayerGrid::open_for(l);
            for b in g.blocker.iter_mut() {
                *b = rng.chance(p);
            }
            g
        })
        .collect()
}

#[test]
fn grid_point_and_reference_paths_agree() {
    arbtest::arbtest(|u| {
        let seed: u64 = u.arbitrary()?;
        let mut rng = Rng::new(seed);
        let points = rng.chance(0.4);
        let scene = random_scene(&mut rng, points);
        let layers = random_layers(&mut rng, &scene);
        let want = reference::physical(&scene, &layers);
        let fast = Renderer::new(&scene).physical(&layers);
        assert_eq!(fast.lit, want, "fast path vs reference, seed {seed}");
        let general = Renderer::new_point_path(&scene).physical(&layers);
        assert_eq!(general.lit, want, "point path vs reference, seed {seed}");
        let frac = Renderer::new(&scene).fractional(&layers);
        let frac_ref = reference::fractional(&scene, &layers);
        for (a, b) in frac.iter().zip(&frac_ref) {
            assert!((a - b).abs() < 1e-12, "fractional {a} vs {b}, seed {seed}");
        }
        Ok(())
    })
    .budget_ms(3000);
}

#[test]
fn cumulative_last_equals_full_render() {
    let mut rng = Rng::new(3);
    let scene = random_scene(&mut rng, false);
    let layers = random_layers(&mut rng, &scene);
    let r = Renderer::new(&scene);
    let cum = r.cumulative(&layers);
    assert_eq!(cum.len(), scene.layers.len());
    assert_eq!(cum.last().unwrap(), &r.physical(&layers));
}

#[test]
fn shadow_basis_of_a_cell_matches_a_single_blocker_render() {
    let mut scene = softshadow::scene::preset("small").unwrap();
    scene.outside = Outside::Open;
    let scene = Scene::new(scene).unwrap();
    let mut layers: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
    layers[2].set(10, 12, true);
    let basis = softshadow::render::shadow_basis(&scene, 2, 10, 12);
    let img = Renderer::new(&scene).physical(&layers).brightness();
    for (a, b) in basis.iter().zip(&img) {
        assert!((a - b).abs() < 1e-12);
    }
    assert!(basis.iter().any(|&v| v < 1.0));
}
