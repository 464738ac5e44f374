use super::*;
use crate::render::reference::{self, Slab};
use crate::render::tables::PRINTED_SLABS;
use crate::rng::Rng;
use crate::scene::Lights;
use crate::testkit::{Bounds, random_groups, random_layers, random_scene};

const BOUNDS: Bounds = Bounds {
    cells: 12,
    points: 30,
    grid: [12, 8],
    pixels: 12,
};

/// A random scene with 2–4 random groups over 1–2 lightings.
fn grouped(rng: &mut Rng) -> Scene {
    loop {
        let points = rng.chance(0.3);
        let mut scene = random_scene(rng, points, &BOUNDS);
        scene.light_groups = random_groups(rng, &scene);
        if let Ok(s) = Scene::new(scene) {
            return s;
        }
    }
}

/// The ray-by-ray image of a group: the reference on the full scene's positions of the
/// group's lights as point lights (independent of the sub-grid construction).
fn reference_lit(scene: &Scene, lights: &[usize], layers: &[LayerGrid]) -> Vec<f64> {
    let all = scene.light_positions();
    let mut s = scene.clone();
    s.light_groups.clear();
    s.lights = Lights::Points(lights.iter().map(|&i| all[i]).collect());
    reference::built(&s, layers, Slab::Boxes(PRINTED_SLABS))
}

fn reference_energy(scene: &Scene, layers: &[LayerGrid], targets: &[Picture]) -> f64 {
    weighted_reference_energy(scene, layers, targets, &vec![1.0; targets.len()])
}

/// The reference error with lighting l's share weighed by `weights[l]`.
fn weighted_reference_energy(
    scene: &Scene,
    layers: &[LayerGrid],
    targets: &[Picture],
    weights: &[f64],
) -> f64 {
    let groups = scene.groups();
    let lits: Vec<Vec<f64>> = groups
        .iter()
        .map(|g| reference_lit(scene, &g.lights, layers))
        .collect();
    let mut e = 0.0;
    for (l, t) in targets.iter().enumerate() {
        for (c, tc) in t.channels.iter().enumerate() {
            let a = |g: &crate::scene::Group| {
                if t.is_colour() {
                    g.colour[c]
                } else {
                    luminance(g.colour)
                }
            };
            let d: f64 = groups
                .iter()
                .filter(|g| g.lighting == l)
                .map(|g| a(g) * g.lights.len() as f64)
                .sum();
            let d = if d > 0.0 { d } else { 1.0 };
            for p in 0..tc.len() {
                let v: f64 = groups
                    .iter()
                    .zip(&lits)
                    .filter(|(g, _)| g.lighting == l)
                    .map(|(g, lit)| a(g) * lit[p])
                    .sum::<f64>()
                    / d;
                e += weights[l] * (v - tc[p]).powi(2);
            }
        }
    }
    e
}

#[test]
fn combined_delta_is_recompute_is_reference() {
    let mut rng = Rng::new(13);
    for case in 0..12 {
        let scene = grouped(&mut rng);
        let scene = crate::testkit::random_build(&mut rng, &scene);
        let n = scene.pixel_count();
        let targets: Vec<Picture> = (0..scene.lighting_count())
            .map(|_| {
                let ch = if rng.chance(0.5) { 3 } else { 1 };
                Picture {
                    channels: (0..ch)
                        .map(|_| (0..n).map(|_| rng.next_f64()).collect())
                        .collect(),
                }
            })
            .collect();
        let layers = random_layers(&mut rng, &scene);
        let mut state = Lightings::new(&scene, layers.clone(), &targets, None);
        let e0 = reference_energy(&scene, &layers, &targets);
        assert!(
            (state.energy() - e0).abs() < 1e-9 * (1.0 + e0),
            "case {case}"
        );
        flips_match_reference(
            &mut rng,
            &mut state,
            case,
            |layers| reference_energy(&scene, layers, &targets),
            |state, now| {
                let fresh = Lightings::new(&scene, state.layers().to_vec(), &targets, None);
                assert!((fresh.energy() - state.energy()).abs() < 1e-9 * (1.0 + now));
            },
        );
    }
}

/// Six random flips of `state`, each one's ΔE checked against the change of `reference` (the
/// ray-by-ray error of the layers); `after` then checks more with the state and that error.
fn flips_match_reference(
    rng: &mut Rng,
    state: &mut Lightings,
    case: usize,
    reference: impl Fn(&[LayerGrid]) -> f64,
    after: impl Fn(&Lightings, f64),
) {
    for _ in 0..6 {
        let k = rng.below(state.layers().len());
        let c = rng.below(state.cells(k));
        let before = state.energy();
        let d = state.flip(k, c);
        let now = reference(state.layers());
        assert!(
            (before + d - now).abs() < 1e-9 * (1.0 + now),
            "case {case}: ΔE {d} vs reference {}",
            now - before
        );
        after(state, now);
    }
}

#[test]
fn lighting_weights_weigh_the_energy_and_every_delta() {
    let mut rng = Rng::new(29);
    for case in 0..8 {
        let scene = grouped(&mut rng);
        let n = scene.pixel_count();
        let targets: Vec<Picture> = (0..scene.lighting_count())
            .map(|_| Picture::gray((0..n).map(|_| rng.next_f64()).collect()))
            .collect();
        let weights: Vec<f64> = targets.iter().map(|_| 0.2 + 3.0 * rng.next_f64()).collect();
        let layers = random_layers(&mut rng, &scene);
        let mut state = Lightings::new(&scene, layers, &targets, None);
        let plain = state.energy();
        state.set_lighting_weights(&weights);
        let errors = state.lighting_errors();
        assert!((errors.iter().sum::<f64>() - plain).abs() < 1e-9 * (1.0 + plain));
        let weighted: f64 = errors.iter().zip(&weights).map(|(e, w)| e * w).sum();
        assert!(
            (state.energy() - weighted).abs() < 1e-9 * (1.0 + weighted),
            "case {case}"
        );
        flips_match_reference(
            &mut rng,
            &mut state,
            case,
            |layers| weighted_reference_energy(&scene, layers, &targets, &weights),
            |_, _| {},
        );
    }
}

#[test]
fn no_groups_is_the_single_engine_bit_for_bit() {
    let scene = crate::scene::preset("small").unwrap();
    let mut rng = Rng::new(4);
    let layers = random_layers(&mut rng, &scene);
    let target: Vec<f64> = (0..scene.pixel_count()).map(|_| rng.next_f64()).collect();
    let engine = Engine::new(&scene, layers.clone(), target.clone(), None);
    let state = Lightings::new(&scene, layers, &[Picture::gray(target)], None);
    assert_eq!(state.image(0)[0], engine.brightness());
    assert!((state.energy() - engine.energy()).abs() < 1e-9 * engine.energy());
}
