//! Property tests of the exact ΔE engine: the predicted change of a single flip, and the state
//! after a batch, equal a full physical render on random grid and point-light scenes (both
//! `outside` rules, with and without pixel weights).

use softshadow::optimize::exact::{CellRef, PhysicalState};
use softshadow::render::Renderer;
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

fn random_scene(rng: &mut Rng, points: bool) -> Scene {
    common::random_scene(rng, points, &BOUNDS)
}

fn weighted_energy(
    scene: &Scene,
    layers: &[LayerGrid],
    target: &[f64],
    w: &Option<Vec<f64>>,
) -> f64 {
    let img = Renderer::new(scene).physical(layers).brightness();
    img.iter()
        .zip(target)
        .enumerate()
        .map(|(p, (i, t))| w.as_ref().map_or(1.0, |w| w[p]) * (i - t) * (i - t))
        .sum()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

struct Case {
    scene: Scene,
    layers: Vec<LayerGrid>,
    target: Vec<f64>,
    weight: Option<Vec<f64>>,
}

fn random_case(rng: &mut Rng) -> Case {
    let points = rng.chance(0.4);
    let scene = random_scene(rng, points);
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

fn random_cell(rng: &mut Rng, layers: &[LayerGrid]) -> CellRef {
    let k = rng.below(layers.len());
    (k, rng.below(layers[k].blocker.len()))
}

fn assert_matches_fresh(state: &PhysicalState, case: &Case, layers: &[LayerGrid], what: &str) {
    assert_eq!(state.layers(), layers, "{what}: layers");
    let render = Renderer::new(&case.scene).physical(layers);
    assert_eq!(state.lit(), &render.lit[..], "{what}: image");
    let e = weighted_energy(&case.scene, layers, &case.target, &case.weight);
    assert!(
        close(state.energy(), e),
        "{what}: energy {} vs {e}",
        state.energy()
    );
    let fresh = PhysicalState::new(
        &case.scene,
        layers.to_vec(),
        case.target.clone(),
        case.weight.clone(),
    );
    for (a, b) in state
        .deltas_all()
        .iter()
        .flatten()
        .zip(fresh.deltas_all().iter().flatten())
    {
        assert!(close(*a, *b), "{what}: incremental ΔE {a} vs fresh {b}");
    }
}

#[test]
fn single_flip_delta_equals_full_render_change() {
    arbtest::arbtest(|u| {
        let seed: u64 = u.arbitrary()?;
        let mut rng = Rng::new(seed);
        let case = random_case(&mut rng);
        let mut state = PhysicalState::new(
            &case.scene,
            case.layers.clone(),
            case.target.clone(),
            case.weight.clone(),
        );
        let mut lazy = PhysicalState::new_on_demand(
            &case.scene,
            case.layers.clone(),
            case.target.clone(),
            case.weight.clone(),
        );
        let mut layers = case.layers.clone();
        assert_matches_fresh(&state, &case, &layers, "start");
        for _ in 0..4 {
            let (k, c) = random_cell(&mut rng, &layers);
            let before = weighted_energy(&case.scene, &layers, &case.target, &case.weight);
            let predicted = state.delta(k, c);
            layers[k].flip(c);
            let after = weighted_energy(&case.scene, &layers, &case.target, &case.weight);
            assert!(
                close(predicted, after - before),
                "seed {seed}: ΔE {predicted} vs render change {}",
                after - before
            );
            state.flip(k, c);
            assert_matches_fresh(&state, &case, &layers, "after flip");
            let (d, flipped) = lazy.try_flip(k, c, |_| true);
            assert!(
                flipped && close(d, predicted),
                "seed {seed}: on-demand ΔE {d} vs {predicted}"
            );
            assert_eq!(lazy.layers(), &layers[..]);
            assert_eq!(lazy.lit(), state.lit(), "seed {seed}: on-demand image");
            assert!(
                close(lazy.energy(), state.energy()),
                "seed {seed}: on-demand energy"
            );
        }
        Ok(())
    })
    .budget_ms(1500);
}

#[test]
fn batch_energy_equals_full_recompute() {
    arbtest::arbtest(|u| {
        let seed: u64 = u.arbitrary()?;
        let mut rng = Rng::new(seed);
        let case = random_case(&mut rng);
        let mut state = PhysicalState::new(
            &case.scene,
            case.layers.clone(),
            case.target.clone(),
            case.weight.clone(),
        );
        let mut layers = case.layers.clone();
        for _ in 0..3 {
            let mut batch: Vec<CellRef> = (0..1 + rng.below(12))
                .map(|_| random_cell(&mut rng, &layers))
                .collect();
            batch.sort_unstable();
            batch.dedup();
            for &(k, c) in &batch {
                layers[k].flip(c);
            }
            let e = weighted_energy(&case.scene, &layers, &case.target, &case.weight);
            let predicted = state.energy_if(&batch);
            assert!(
                close(predicted, e),
                "seed {seed}: energy_if {predicted} vs {e}"
            );
            state.apply(&batch);
            assert_matches_fresh(&state, &case, &layers, "after batch");
        }
        Ok(())
    })
    .budget_ms(1500);
}
