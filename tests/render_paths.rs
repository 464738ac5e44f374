//! Property tests: the grid fast path, the general point path and the ray-by-ray reference
//! agree exactly on random scenes and layers, with and without a light model (the reference
//! sampling emitters and weighing rays from first principles).

use softshadow::render::Renderer;
use softshadow::render::reference::{self, Slab};
use softshadow::render::tables::PRINTED_SLABS;
mod common;

use common::{Bounds, random_layers, same};
use softshadow::scene::{Build, Outside, Scene};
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

/// Grid path, point path and the ray-by-ray reference agree on random scenes, layers and
/// builds (none, printed, film); the engine's printed slabs block at least what the exact
/// segment test blocks; the ideal image and the fractional potential ignore the build.
#[test]
fn grid_point_and_reference_paths_agree() {
    common::for_seeds(3000, |seed, rng| {
        let points = rng.chance(0.4);
        let scene = random_scene(rng, points);
        let scene = common::random_build(rng, &scene);
        let scene = if rng.chance(0.4) {
            common::random_light_model(rng, &scene)
        } else {
            scene
        };
        let model = scene.light_model.is_some();
        let layers = random_layers(rng, &scene);
        let boxes = reference::built(&scene, &layers, Slab::Boxes(PRINTED_SLABS));
        let fast = Renderer::new(&scene).physical(&layers);
        let general = Renderer::new_point_path(&scene).physical(&layers);
        // Ideal lights on opaque layers count rays: exact integers on every path.
        if !model && scene.build.is_none_or(|b| b.blocker_transmittance() == 0.0) {
            assert_eq!(fast.lit, boxes, "fast path vs reference, seed {seed}");
            assert_eq!(general.lit, boxes, "point path vs reference, seed {seed}");
        } else {
            same(&fast.lit, &boxes, &format!("film fast path, seed {seed}"));
            same(
                &general.lit,
                &boxes,
                &format!("film point path, seed {seed}"),
            );
        }
        let exact = reference::built(&scene, &layers, Slab::Exact);
        for (e, x) in fast.lit.iter().zip(&exact) {
            assert!(
                *e <= x + 1e-9,
                "printed boxes pass more than the exact slab, seed {seed}"
            );
        }
        if !matches!(scene.build, Some(Build::Printed(_))) {
            same(&fast.lit, &exact, &format!("exact reference, seed {seed}"));
        }
        let scale = reference::scale(&scene);
        same(&[fast.scale], &[scale], &format!("scale, seed {seed}"));
        same(
            &[general.scale],
            &[scale],
            &format!("point scale, seed {seed}"),
        );
        if model {
            let plain = Scene {
                build: None,
                ..scene.clone()
            };
            let ideal = reference::built(&plain, &layers, Slab::Exact);
            same(
                &Renderer::new(&scene).ideal(&layers).lit,
                &ideal,
                &format!("ideal image under the light model, seed {seed}"),
            );
            same(
                &Renderer::new(&scene).brightest().lit,
                &reference::built(&scene, &[], Slab::Exact)[..],
                &format!("brightest image, seed {seed}"),
            );
        } else {
            let ideal: Vec<f64> = reference::physical(&scene, &layers)
                .iter()
                .map(|&n| n as f64)
                .collect();
            assert_eq!(
                Renderer::new(&scene).ideal(&layers).lit,
                ideal,
                "ideal image, seed {seed}"
            );
        }
        let frac = Renderer::new(&scene).fractional(&layers);
        let frac_ref = reference::fractional(&scene, &layers);
        for (a, b) in frac.iter().zip(&frac_ref) {
            assert!((a - b).abs() < 1e-12, "fractional {a} vs {b}, seed {seed}");
        }
        Ok(())
    });
}

/// Gray layers (film or no build; printed scenes cannot hold them): the grid path and the
/// point path of `physical_mixed` equal the ray-by-ray product of transmittances, and a stack
/// of binary layers drawn in gray renders as the binary one. (`tests/gray.rs` covers mixed
/// stacks, the ideal and cumulative images and the gradient.)
#[test]
fn gray_layers_agree_on_every_path() {
    use softshadow::grid::GrayGrid;
    use softshadow::render::gray::{stack_transmittances, tau_min};
    common::for_seeds(2000, |seed, rng| {
        let points = rng.chance(0.4);
        let base = random_scene(rng, points);
        let scene = common::random_build(rng, &base);
        if matches!(scene.build, Some(Build::Printed(_))) {
            return Ok(());
        }
        let layers = random_layers(rng, &scene);
        let gray: Vec<Option<GrayGrid>> = layers
            .iter()
            .map(|g| {
                let mut gg = GrayGrid::from_binary(g);
                gg.level.iter_mut().for_each(|v| *v = rng.below(256) as u8);
                Some(gg)
            })
            .collect();
        let want = reference::gray(
            &scene,
            &stack_transmittances(&layers, &gray, tau_min(&scene)),
        );
        same(
            &Renderer::new(&scene).physical_mixed(&layers, &gray).lit,
            &want,
            &format!("gray grid path, seed {seed}"),
        );
        same(
            &Renderer::new_point_path(&scene)
                .physical_mixed(&layers, &gray)
                .lit,
            &want,
            &format!("gray point path, seed {seed}"),
        );
        let as_gray: Vec<Option<GrayGrid>> = layers
            .iter()
            .map(|g| Some(GrayGrid::from_binary(g)))
            .collect();
        same(
            &Renderer::new(&scene).physical_mixed(&layers, &as_gray).lit,
            &Renderer::new(&scene).physical(&layers).lit,
            &format!("binary drawn in gray, seed {seed}"),
        );
        Ok(())
    });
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

/// How close the engine's printed-slab model (sub-slab bounding rectangles) is to the exact
/// segment-vs-grown-box test, on the presets with the export's defaults (1.2 mm slabs, 0.2 mm
/// growth), for random layers and several sub-slab counts. Slow (the exact reference traces
/// every ray): `cargo test --release --test render_paths -- --ignored --nocapture`.
#[test]
#[ignore]
fn printed_boxes_are_close_to_the_exact_slab() {
    use softshadow::render::{Engine, Model, Tables};
    use softshadow::scene::{Printed, preset};
    for name in ["lego-lamp", "paper-fig10"] {
        let mut scene = preset(name).unwrap();
        scene.build = Some(Build::Printed(Printed {
            thickness: 1.2,
            growth: 0.2,
        }));
        let scene = Scene::new(scene).unwrap();
        let l = scene.light_count() as f64;
        for p in [0.2, 0.5] {
            let mut rng = Rng::new(7);
            let layers: Vec<LayerGrid> = scene
                .layers
                .iter()
                .map(|ly| {
                    let mut g = LayerGrid::open_for(ly);
                    g.blocker.iter_mut().for_each(|b| *b = rng.chance(p));
                    g
                })
                .collect();
            let exact: Vec<f64> = reference::built(&scene, &layers, Slab::Exact)
                .iter()
                .map(|v| v / l)
                .collect();
            for slabs in [1, 2, 4, 8] {
                let model = Model {
                    slabs,
                    ..Model::of(&scene)
                };
                let zero = vec![0.0; scene.pixel_count()];
                let e = Engine::with_tables(Tables::new(&scene, model), layers.clone(), zero, None);
                let db = softshadow::metrics::psnr(&e.brightness(), &exact);
                let mean_e =
                    e.brightness().iter().sum::<f64>() / l.max(1.0) / exact.len() as f64 * l;
                let mean_x = exact.iter().sum::<f64>() / exact.len() as f64;
                println!(
                    "{name} p={p} slabs={slabs}: PSNR vs exact {db:.2} dB, mean {mean_e:.4} vs exact {mean_x:.4}"
                );
                if slabs == PRINTED_SLABS {
                    assert!(db >= 40.0, "{name} p={p}: {db:.2} dB");
                }
            }
        }
    }
}

/// The light model's class-stored weights of grid lights (`tables::Weights::Grid`) are, ray by
/// ray, bit for bit the dense formula `sample weight × ray_weight(dx, dy, z)` on the ray's own
/// sample position: the classes only share storage, they never change a weight.
#[test]
fn class_weights_equal_the_dense_formula_bit_for_bit() {
    use softshadow::render::{Model, Tables};
    use softshadow::scene::{Lights, grid_light_axes};
    arbtest::arbtest(|u| {
        let seed: u64 = u.arbitrary()?;
        let mut rng = Rng::new(seed);
        let scene = random_scene(&mut rng, false);
        let scene = common::random_light_model(&mut rng, &scene);
        let (Some(m), Lights::Grid(g)) = (scene.light_model, &scene.lights) else {
            return Ok(());
        };
        let t = Tables::new(&scene, Model::of(&scene));
        let (px, py) = scene.pixel_centers();
        let (lx, ly) = grid_light_axes(g);
        let o = m.axis_offsets();
        let n = o.len();
        let ax: Vec<f64> = lx
            .iter()
            .flat_map(|&x| o.iter().map(move |&d| x + d))
            .collect();
        let ay: Vec<f64> = ly
            .iter()
            .flat_map(|&y| o.iter().map(move |&d| y - d))
            .collect();
        let sw: Vec<f64> = m.samples().iter().map(|s| s.weight).collect();
        let (nx, na, nb) = (px.len(), ax.len(), ay.len());
        assert_eq!((t.nx, t.na, t.nb), (nx, na, nb), "seed {seed}");
        for j in 0..py.len() {
            for b in 0..nb {
                for i in 0..nx {
                    for a in 0..na {
                        let x = ((j * nb + b) * nx + i) * na + a;
                        let want = sw[(b % n) * n + a % n]
                            * m.ray_weight(px[i] - ax[a], py[j] - ay[b], g.z);
                        assert_eq!(
                            t.weight(x).to_bits(),
                            want.to_bits(),
                            "ray ({j}, {b}, {i}, {a}), seed {seed}"
                        );
                    }
                }
            }
        }
        Ok(())
    });
}
