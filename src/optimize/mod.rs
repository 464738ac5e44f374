//! Optimisers: choose blocker/portal states so the physical shadow matches the target.
//!
//! - [`paper`]: the published stochastic algorithm (§4.1–4.2, Algorithm 1), the baseline.
//! - [`exact`]: the default, driven by the exact change of the physical error.
//! - [`gray`]: gray film layers, every cell's transmittance in [τ_min, 1], by exact gradients.
//! - [`importance`]: pixel importance (patch errors, user masks, edges) and gateways.
//!
//! Optimisers do no I/O: they take a [`Problem`] and a [`Control`], report each step through a
//! callback, and return an [`Outcome`].

mod coarse;
pub mod exact;
pub mod gray;
pub mod importance;
pub mod lighting;
pub mod paper;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use crate::grid::LayerGrid;
use crate::scene::Scene;

/// What to optimise.
#[derive(Debug, Clone)]
pub struct Problem {
    pub scene: Scene,
    /// Target brightness per screen pixel in [0, 1].
    pub target: Vec<f64>,
    /// User importance u(k) ≥ 1 per pixel (from a mask and/or edges), if any.
    pub user_importance: Option<Vec<f64>>,
    /// Starting layers, one per scene layer (all portals unless given).
    pub init: Vec<LayerGrid>,
    /// `fixed[k]`: layer k stays exactly as in `init`.
    pub fixed: Vec<bool>,
}

/// How long to run and how to stop.
#[derive(Debug, Clone)]
pub struct Control {
    pub seed: u64,
    /// Stop cleanly after this long, keeping the best design so far.
    pub time_limit: Option<Duration>,
    /// Set from outside (Ctrl-C) to stop cleanly, keeping the best design so far.
    pub stop: Arc<AtomicBool>,
}

/// One row of the convergence log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub iteration: usize,
    pub seconds: f64,
    pub batch: usize,
    /// The energy the method minimises (its own model).
    pub energy: f64,
    /// PSNR of the physical image against the target.
    pub psnr_db: f64,
    /// Temperature of the sweep this row follows (0: greedy); None for methods without one.
    pub temperature: Option<f64>,
    /// Share of the moves that sweep tried that were made; None for methods without sweeps.
    pub acceptance: Option<f64>,
}

/// What an optimiser returns.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub layers: Vec<LayerGrid>,
    pub history: Vec<Step>,
    pub iterations: usize,
    pub seconds: f64,
    /// True when the time limit or a stop request ended the run before convergence.
    pub stopped_early: bool,
}
