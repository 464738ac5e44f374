//! The one property test of the physical engine: on random scenes (grid and point lights, both
//! `outside` rules), layers, pixel weights and builds (none, printed slabs, film), flip by flip,
//! every ΔE the engine predicts (single flips, batches, sets of one layer's cells) equals the
//! change of the error of the ray-by-ray reference image, and the engine's image after every
//! change equals the reference image of the current layers. Half the scenes carry a random
//! light model (emitter area, profile, falloff), which the reference evaluates from first
//! principles.

use softshadow::render::reference::{self, Slab};
use softshadow::render::tables::PRINTED_SLABS;
use softshadow::render::{CellRef, Engine};
mod common;

use common::{Bounds, random_layers};
use softshadow::scene::Scene;
use softshadow::{LayerGrid, rng::Rng};

// Up to 140 light columns, so masks span several 64-bit words.
const BOUNDS: Bounds = Bounds {
    cells: 20,
    points: 60,
    grid: [140, 8],
    pixels: 16,
};

struct Case {
    scene: Scene,
    layers: Vec<LayerGrid>,
    target: Vec<f64>,
    weight: Option<Vec<f64>>,
}

impl Case {
    fn random(rng: &mut Rng) -> Case {
        let points = rng.chance(0.4);
        let scene = common::random_scene(rng, points, &BOUNDS);
        let scene = common::random_build(rng, &scene);
        let scene = if rng.chance(0.5) {
            common::random_light_model(rng, &scene)
        } else {
            scene
        };
        let layers = random_layers(rng, &scene);
        let n = scene.pixel_count();
        let target = (0..n).map(|_| rng.next_f64()).collect();
        let weight = rng
            .chance(0.5)
            .then(|| (0..n).map(|_| 1.0 + 3.0 * rng.next_f64()).collect());
        Case {
            scene,
            layers,
            target,
            weight,
        }
    }

    /// The reference image (light per pixel, in lights) of `layers`.
    fn image(&self, layers: &[LayerGrid]) -> Vec<f64> {
        reference::built(&self.scene, layers, Slab::Boxes(PRINTED_SLABS))
    }

    /// The weighted squared error of the reference image of `layers`.
    fn energy(&self, layers: &[LayerGrid]) -> f64 {
        let l = reference::scale(&self.scene);
        self.image(layers)
            .iter()
            .zip(&self.target)
            .enumerate()
            .map(|(p, (v, t))| {
                let w = self.weight.as_ref().map_or(1.0, |w| w[p]);
                w * (v / l - t) * (v / l - t)
            })
            .sum()
    }

    fn engine(&self, layers: &[LayerGrid]) -> Engine {
        Engine::new(
            &self.scene,
            layers.to_vec(),
            self.target.clone(),
            self.weight.clone(),
        )
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

fn assert_matches_reference(e: &Engine, case: &Case, layers: &[LayerGrid], what: &str) {
    assert_eq!(e.layers(), layers, "{what}: layers");
    for (a, b) in e.lit().iter().zip(case.image(layers)) {
        assert!(close(*a, b), "{what}: image {a} vs reference {b}");
    }
    let want = case.energy(layers);
    assert!(
        close(e.energy(), want),
        "{what}: energy {} vs {want}",
        e.energy()
    );
}

fn random_cell(rng: &mut Rng, layers: &[LayerGrid]) -> CellRef {
    let k = rng.below(layers.len());
    (k, rng.below(layers[k].blocker.len()))
}

#[test]
fn engine_equals_the_ray_by_ray_reference_flip_by_flip() {
    common::for_seeds(3000, |seed, rng| {
        let case = Case::random(rng);
        let what = |s: &str| {
            format!(
                "seed {seed}, build {:?}, light model {:?}: {s}",
                case.scene.build, case.scene.light_model
            )
        };
        let mut e = case.engine(&case.layers);
        let scale = reference::scale(&case.scene);
        assert!(
            close(e.scale(), scale),
            "{}",
            what(&format!("scale {} vs {scale}", e.scale()))
        );
        let mut layers = case.layers.clone();
        assert_matches_reference(&e, &case, &layers, &what("start"));
        for step in 0..6 {
            let before = case.energy(&layers);
            match step % 3 {
                // One flip: the predicted ΔE, then the flip itself.
                0 => {
                    let (k, c) = random_cell(rng, &layers);
                    let predicted = e.delta(k, c);
                    layers[k].flip(c);
                    let change = case.energy(&layers) - before;
                    assert!(
                        close(predicted, change),
                        "{}",
                        what(&format!("ΔE {predicted} vs {change}"))
                    );
                    let (d, flipped) = e.try_flip(k, c, |_| true);
                    assert!(flipped && close(d, predicted), "{}", what("try_flip ΔE"));
                }
                // A batch over any layers: energy_if, then apply.
                1 => {
                    let mut batch: Vec<CellRef> = (0..1 + rng.below(12))
                        .map(|_| random_cell(rng, &layers))
                        .collect();
                    batch.sort_unstable();
                    batch.dedup();
                    for &(k, c) in &batch {
                        layers[k].flip(c);
                    }
                    let want = case.energy(&layers);
                    let predicted = e.energy_if(&batch);
                    assert!(
                        close(predicted, want),
                        "{}",
                        what(&format!("energy_if {predicted} vs {want}"))
                    );
                    e.apply(&batch);
                }
                // A set of one layer's cells set to one state (post-processing's move).
                _ => {
                    let k = rng.below(layers.len());
                    let to = rng.chance(0.5);
                    let cells: Vec<usize> = (0..1 + rng.below(8))
                        .map(|_| rng.below(layers[k].blocker.len()))
                        .collect();
                    let predicted = e.delta_set(k, &cells, to);
                    for &c in &cells {
                        layers[k].blocker[c] = to;
                    }
                    let change = case.energy(&layers) - before;
                    assert!(
                        close(predicted, change),
                        "{}",
                        what(&format!("set ΔE {predicted} vs {change}"))
                    );
                    let applied = e.set_cells(k, &cells, to);
                    assert!(close(applied, predicted), "{}", what("set_cells ΔE"));
                }
            }
            assert_matches_reference(&e, &case, &layers, &what(&format!("after step {step}")));
            // Every single-flip ΔE of the incremental state equals a fresh engine's.
            let fresh = case.engine(&layers);
            for (a, b) in e
                .deltas_all()
                .iter()
                .flatten()
                .zip(fresh.deltas_all().iter().flatten())
            {
                assert!(
                    close(*a, *b),
                    "{}",
                    what(&format!("incremental ΔE {a} vs fresh {b}"))
                );
            }
        }
        Ok(())
    });
}

/// The indecisive test: a portal that no ray reaches past the layers above can become a
/// blocker without changing the image; a reached one is never reported unreached.
#[test]
fn unreached_cells_change_nothing() {
    common::for_seeds(1500, |seed, rng| {
        let case = Case::random(rng);
        let mut e = case.engine(&case.layers);
        let order = case.scene.layers_top_down();
        for (n, &k) in order.iter().enumerate() {
            let upper = &order[..n];
            for c in 0..e.layers()[k].blocker.len() {
                if !e.layers()[k].blocker[c] && !e.reached_past(k, c, upper) {
                    let lit = e.lit().to_vec();
                    e.set_cells(k, &[c], true);
                    for (a, b) in e.lit().iter().zip(&lit) {
                        assert!(
                            close(*a, *b),
                            "seed {seed}: filling an unreached cell changed the image"
                        );
                    }
                }
            }
        }
        Ok(())
    });
}

/// Flip `steps` random cells of `layers` one after another on an engine of `tables`: each
/// single-flip ΔE equals the change of a fresh engine's energy (its full-image kernel, not the
/// ΔE code), `try_flip` applies that ΔE, and the incremental image equals the fresh one (to
/// rounding; exactly where the counts are integers, τ = 0).
fn deltas_equal_fresh_builds(
    tables: &softshadow::render::Tables,
    layers: &mut [LayerGrid],
    target: &[f64],
    rng: &mut Rng,
    steps: usize,
    what: &str,
) {
    let fresh = |layers: &[LayerGrid]| {
        Engine::with_tables(tables.clone(), layers.to_vec(), target.to_vec(), None)
    };
    let mut e = fresh(layers);
    for step in 0..steps {
        let (k, c) = random_cell(rng, layers);
        let predicted = e.delta(k, c);
        layers[k].flip(c);
        let f = fresh(layers);
        let change = f.energy() - e.energy();
        assert!(
            close(predicted, change),
            "{what} step {step}, cell ({k}, {c}): ΔE {predicted} vs {change}"
        );
        let (d, flipped) = e.try_flip(k, c, |_| true);
        assert!(flipped && d == predicted, "{what} step {step}: try_flip ΔE");
        if tables.model.tau == 0.0 {
            assert_eq!(e.lit(), f.lit(), "{what} step {step}: image after the flip");
        }
        for (a, b) in e.lit().iter().zip(f.lit()) {
            assert!(close(*a, *b), "{what} step {step}: image {a} vs {b}");
        }
    }
}

/// The printed presets' own geometry, which the small random scenes above rarely reach:
/// paper-fig10 (a cell's pixel columns are one run, most rays read three or four word rows:
/// the fused path of the slab ΔE) and lego-lamp with ideal lights (sparse pixel columns, steep
/// rays over two cell rows). Flip after flip, the single-flip ΔE equals the change of a fresh
/// engine's energy (its full-image kernel, not the ΔE code), and the incremental image equals
/// the fresh one exactly (integer counts).
#[test]
fn printed_presets_delta_equals_a_fresh_build() {
    use softshadow::render::{Model, Tables};
    for name in ["paper-fig10", "lego-lamp"] {
        let scene = softshadow::scene::preset(name)
            .expect("a preset")
            .without_light_model();
        assert!(scene.build.is_some(), "{name} carries a printed build");
        let mut rng = Rng::new(5);
        let mut layers = softshadow::testkit::random_layers_with(&mut rng, &scene, 0.3);
        let target: Vec<f64> = (0..scene.pixel_count()).map(|_| rng.next_f64()).collect();
        let tables = Tables::new(&scene, Model::of(&scene));
        deltas_equal_fresh_builds(&tables, &mut layers, &target, &mut rng, 12, name);
    }
}

/// Slabs whose blockers pass light (τ > 0 with several sub-slabs and growth: no build makes
/// them today, but the tables allow it) under a light model (the weighted single-flip ΔE):
/// flip after flip, the single-flip ΔE equals the change of a fresh engine's energy (its
/// full-image kernel, not the ΔE code).
#[test]
fn weighted_slabs_that_pass_light_delta_equals_a_fresh_build() {
    slabs_that_pass_light(true);
}

/// The same under ideal lights (the counted single-flip ΔE). It once failed on one-layer scenes:
/// the dispatch took "one slot" for "opaque" and sent them to the τ = 0 slab path, which
/// drops the (1 − τ) of a blocker that passes light.
#[test]
fn counted_slabs_that_pass_light_delta_equals_a_fresh_build() {
    slabs_that_pass_light(false);
}

fn slabs_that_pass_light(light_model: bool) {
    use softshadow::render::{Model, Tables};
    common::for_seeds(3_000, |seed, rng| {
        let scene = common::random_scene(rng, false, &BOUNDS);
        let scene = if light_model {
            common::random_light_model(rng, &scene)
        } else {
            scene
        };
        let mut layers = random_layers(rng, &scene);
        let target: Vec<f64> = (0..scene.pixel_count()).map(|_| rng.next_f64()).collect();
        let model = Model {
            tau: 0.05 + 0.5 * rng.next_f64(),
            thickness: 0.5 + rng.next_f64(),
            growth: 0.1 * rng.next_f64(),
            slabs: PRINTED_SLABS,
        };
        let tables = Tables::new(&scene, model);
        let what = format!("seed {seed}");
        deltas_equal_fresh_builds(&tables, &mut layers, &target, rng, 6, &what);
        Ok(())
    });
}
