//! The gray-layer optimiser on a scene with light groups (colour shadows, switched images):
//! the same projected descent as one image's ([`super::optimize`]), on the error summed over
//! every lighting and colour channel, whose exact gradient is the sum over the group models
//! ([`GrayLightings`], docs/colour.md).
//!
//! One level, the full problem (the coarse levels of one image halve one target; a light-group
//! problem starts from a design of its own instead): from `init`, a binary design (the
//! lightings optimiser's, blockers at τ_min and portals clear), or from flat transmittances for
//! an all-portal `init`. Unweighted across lightings (no switched-image balance). At the end
//! the transmittances are quantised to the 256 levels a design stores.

use std::time::Instant;

use super::{GrayOptions, GrayOutcome, Level, Log, quantised, solve_level, start_point};
use crate::grid::LayerGrid;
use crate::optimize::lighting::LightingProblem;
use crate::optimize::{Control, Step};
use crate::render::gray::lighting::GrayLightings;
use crate::render::gray::{GrayModel, check_scene};
use crate::render::{Model, Tables};
use crate::rng::Rng;

/// Optimise every layer of `problem` as gray layers from `init` (one grid per layer; see the
/// module documentation). `options.start`, `coarse_to_fine` and the binary phase's fields do
/// not apply; the algorithm, memory, tolerance, window, iteration cap and report interval do.
///
/// # Panics
/// When the scene cannot hold gray layers ([`check_scene`] says why first), or `init` or the
/// targets do not fit the scene.
pub fn optimize_lightings(
    problem: &LightingProblem,
    init: &[LayerGrid],
    options: &GrayOptions,
    control: &Control,
    on_step: &mut dyn FnMut(&Step),
) -> GrayOutcome {
    if let Err(e) = check_scene(&problem.scene) {
        panic!("{e}");
    }
    let scene = &problem.scene;
    assert_eq!(init.len(), scene.layers.len(), "one start grid per layer");
    let start = Instant::now();
    let lightings = GrayLightings::new(scene, &problem.targets, problem.weight.clone());
    let tau = lightings.tau();
    let mean = lightings.mean_target();
    let fixed = vec![false; scene.layers.len()];
    let level = Level {
        scene: scene.clone(),
        model: GrayModel::new(&Tables::new(scene, Model::of(scene))),
        target: Vec::new(),
        weight: Vec::new(),
        init: init.to_vec(),
        fixed: fixed.clone(),
        lightings: Some(lightings),
    };
    let mut rng = Rng::new(control.seed);
    let t0 = mean
        .max(1e-3)
        .powf(1.0 / scene.layers.len().max(1) as f64)
        .clamp(tau, 1.0);
    let x = start_point(&level, t0, tau, &mut rng);
    let mut log = Log {
        start,
        control,
        options,
        on_step,
        history: Vec::new(),
        iteration: 0,
        last_report: f64::NEG_INFINITY,
        logged: None,
    };
    let limit = control.time_limit.map(|t| t.as_secs_f64());
    let (x, stopped) = solve_level(&level, x, tau, options.tolerance, limit, true, &mut log);
    let (layers, gray) = quantised(scene, &fixed, init, &x, tau);
    GrayOutcome {
        outcome: log.outcome(layers, stopped),
        gray,
        finest_from: Some(0),
        checkpoints: Vec::new(),
    }
}

#[cfg(test)]
mod tests;
