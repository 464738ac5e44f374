//! Property tests: the grid fast path, the general point path and the ray-by-ray reference
//! agree exactly on random scenes and layers.

use softshadow::render::{Renderer, reference};
mod common;

use common::{Bounds, random_layers};
use softshadow::scene::{Outside, Scene};
use softshadow::{LayerGrid, rng::Rng};

const BOUNDS: Bounds = Bounds {
    cells: 40,
    points: 90,
    grid: [70, 12],
    pixels: 24,
};

fn random_scene(rng: &mut Rng, points: bool) -> Scene {
    common::random_scene(rng, points, &BOUNDS)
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
