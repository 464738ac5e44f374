//! The default optimiser, driven by the exact change of the physical error.
//!
//! Every iteration reads the exact single-flip ΔE of every free cell from a [`PhysicalState`],
//! keeps the improving cells as candidates, and proposes nested random batches of them (each
//! candidate drawn with a probability that grows with its gain, scaled by a batch fraction q).
//! Flips in one batch interact where their footprints overlap, so every proposal is scored by
//! the exact physical energy after the whole batch; the best improving proposal is applied and
//! its q becomes the next iteration's centre. When no proposal improves, the single best cell is
//! flipped, which always improves because its ΔE is exact. The run ends at a local minimum: no
//! single flip of a free cell lowers the physical error.

pub mod delta;

pub use delta::{CellRef, PhysicalState};

use std::sync::atomic::Ordering;
use std::time::Instant;

use super::{Control, Outcome, Problem, Step};
use crate::rng::Rng;

/// Tuning of the exact optimiser. `Default` gives the project's default behaviour.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactOptions {
    /// Batch fraction of the first iteration (expected share of the improving cells flipped).
    pub initial_fraction: f64,
    /// Smallest batch fraction tried before falling back to the single best flip.
    pub min_fraction: f64,
    /// Stop after this many iterations (None: run to a local minimum or the time limit).
    pub max_iterations: Option<usize>,
    /// Least seconds between two reported steps (the first and last are always reported).
    pub report_interval: f64,
}

impl Default for ExactOptions {
    fn default() -> Self {
        ExactOptions {
            initial_fraction: 0.1,
            min_fraction: 1e-4,
            max_iterations: None,
            report_interval: 0.05,
        }
    }
}

/// Optimise `problem` by exact physical ΔE (see the module documentation). The per-pixel
/// `user_importance`, when given, weights the squared error of each pixel: the method minimises
/// `Σ u_p (I_p − T_p)²`; PSNR in the steps is always unweighted.
pub fn optimize(
    problem: &Problem,
    options: &ExactOptions,
    control: &Control,
    on_step: &mut dyn FnMut(&Step),
) -> Outcome {
    let start = Instant::now();
    let mut rng = Rng::new(control.seed);
    let mut state = PhysicalState::new(
        &problem.scene,
        problem.init.clone(),
        problem.target.clone(),
        problem.user_importance.clone(),
    );
    let free: Vec<usize> = (0..problem.init.len())
        .filter(|&k| !problem.fixed.get(k).copied().unwrap_or(false))
        .collect();
    let mut history = Vec::new();
    let mut last_report = f64::NEG_INFINITY;
    let mut report = |it: usize, batch: usize, state: &PhysicalState, force: bool| {
        let seconds = start.elapsed().as_secs_f64();
        if force || seconds - last_report >= options.report_interval {
            last_report = seconds;
            let step = Step {
                iteration: it,
                seconds,
                batch,
                energy: state.energy(),
                psnr_db: state.psnr(),
            };
            on_step(&step);
            history.push(step);
        }
    };
    report(0, 0, &state, true);

    let mut q = options.initial_fraction;
    let mut iteration = 0;
    let mut stopped_early = false;
    let mut last_batch = 0;
    loop {
        if control.stop.load(Ordering::Relaxed)
            || control
                .time_limit
                .is_some_and(|t| start.elapsed() >= t)
        {
            stopped_early = true;
            break;
        }
        if options.max_iterations.is_some_and(|m| iteration >= m) {
            break;
        }
        let mut cand: Vec<(f64, CellRef)> = Vec::new();
        for &k in &free {
            for c in 0..state.cells(k) {
                let d = state.delta(k, c);
                if d < -1e-12 {
                    cand.push((d, (k, c)));
                }
            }
        }
        if cand.is_empty() {
            break;
        }
        iteration += 1;
        let total_gain: f64 = cand.iter().map(|c| -c.0).sum();
        let n = cand.len() as f64;
        // One uniform draw per candidate, shared by every proposal, so the proposals are
        // nested and their comparison is not blurred by independent noise.
        let draws: Vec<f64> = cand.iter().map(|_| rng.next_f64()).collect();
        let propose = |f: f64| -> Vec<CellRef> {
            cand.iter()
                .zip(&draws)
                .filter(|((d, _), u)| **u < (f * n * -d / total_gain).min(1.0))
                .map(|(c, _)| c.1)
                .collect()
        };
        let mut best: Option<(f64, f64, Vec<CellRef>)> = None;
        for f in [q * 0.5, q, (q * 2.0).min(1.0)] {
            let batch = propose(f);
            if batch.is_empty() {
                continue;
            }
            let e = state.energy_if(&batch);
            if best.as_ref().is_none_or(|b| e < b.0) {
                best = Some((e, f, batch));
            }
        }
        match best {
            Some((e, f, batch)) if e < state.energy() => {
                q = f.max(options.min_fraction);
                last_batch = batch.len();
                state.apply(&batch);
            }
            _ => {
                q = (q * 0.25).max(options.min_fraction);
                let top = cand
                    .iter()
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .expect("candidates are not empty");
                last_batch = 1;
                state.apply(&[top.1]);
            }
        }
        report(iteration, last_batch, &state, false);
    }
    report(iteration, last_batch, &state, true);
    Outcome {
        layers: state.layers().to_vec(),
        history,
        iterations: iteration,
        seconds: start.elapsed().as_secs_f64(),
        stopped_early,
    }
}
