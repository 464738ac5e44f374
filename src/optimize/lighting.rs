//! The optimiser of scenes with light groups (colour shadows, switched images): one stack of
//! layers against one target per lighting, by the exact ΔE of [`Lightings`].
//!
//! The method is the exact optimiser's, on the combined state: levels coarse to fine (the
//! same problem at half resolution first, [`super::coarse::coarsen`], upsampled as the start);
//! per level greedy sweeps of exact single flips in a seeded random order, then Metropolis
//! sweeps on a geometric schedule counted in sweeps (start temperature from the level's median
//! uphill ΔE, so it does not depend on the clock), a final descent, and the best design seen.
//! Rays of the next cells are counted in parallel against the same state and used only when no
//! flip since touched the cell's footprint, so results are the same at any thread count.

use std::sync::atomic::Ordering;
use std::time::Instant;

use super::{Control, Problem, Step};
use crate::colour::luminance;
use crate::grid::LayerGrid;
use crate::render::lighting::{Lightings, Picture};
use crate::rng::Rng;
use crate::scene::Scene;

mod balance;
use balance::{balance_weights, reference_errors};

/// What to optimise: the scene (with its groups), one target per lighting, pixel weights.
#[derive(Debug, Clone)]
pub struct LightingProblem {
    pub scene: Scene,
    pub targets: Vec<Picture>,
    pub weight: Option<Vec<f64>>,
}

/// Tuning.
#[derive(Debug, Clone, PartialEq)]
pub struct LightingOptions {
    /// Solve half resolution first.
    pub coarse_to_fine: bool,
    /// Coarsen only while every layer keeps this many cells per axis.
    pub min_coarse_cells: usize,
    /// Annealing work per level in cell visits × screen pixels × group engines; a level gets
    /// `level_work / (cells·pixels·groups)` sweeps, none under `min_sweeps`, at most `max_sweeps`.
    pub level_work: f64,
    pub min_sweeps: usize,
    pub max_sweeps: usize,
    /// Start temperature as a multiple of the median uphill ΔE at the first local minimum.
    pub start_temperature: f64,
    /// Last sweep's temperature as a fraction of the first.
    pub cool_to: f64,
    /// A descent ends when a sweep gains less than this fraction of the energy.
    pub tolerance: f64,
    /// Switched images: the weight λ in [0, 1) of the contrastive term. The error minimised is
    /// `Σ_l ‖I_l − T_l‖² − λ ‖I_l − Ū_l‖²`, `Ū_l` the mean of the other lightings' targets, so
    /// a shadow is also pushed away from the pictures it is not meant to show, where they
    /// differ from its own. That error is `(1 − λ) ‖I_l − T'_l‖²` plus a constant, with
    /// `T'_l = (T_l − λ Ū_l) / (1 − λ)`: the optimiser runs on those targets (equal to `T_l`
    /// where the pictures agree). 0, or one lighting: the plain error.
    pub contrast: f64,
    /// Switched images: after the first descent of every level each lighting's error weight is
    /// multiplied by `(r_l / mean r)^balance`, `r_l` the ratio of its squared error against its
    /// own picture to that against the others' (the goal's margin), so the lighting whose
    /// shadow is least told apart from the others gets more of the layers. 0: unweighted.
    pub balance: f64,
    /// Rounds of reweighing per level (each after a descent), at least 1.
    pub balance_rounds: usize,
    /// Switched images: each reweighing also multiplies lighting l's weight by
    /// `(E_l(own) / mean E(own))^own_balance`, so the shadow furthest from its own picture
    /// gets more of the layers even where the margins are level. 0: the margins alone.
    pub own_balance: f64,
    /// Switched images: each reweighing also multiplies lighting l's weight by
    /// `(g_l / mean g)^(gap_balance·t)`, `g_l = E_l(own) / E*_l` its error relative to what its
    /// picture alone would reach (the goal's gap to the single-image optimum, in linear
    /// terms), with `t` in [0, 1] the room the margins have: 0 while the worst margin is at
    /// most [`LightingOptions::margin_goal_db`], 1 from [`LightingOptions::gap_margin_db`] on,
    /// linear between; `own_balance`'s factor is taken to the power `1 − t`, and margins past
    /// `gap_margin_db` count as that margin in the margin balance (so it levels only margins
    /// that are short). So the lighting furthest from its own optimum gets more of the layers
    /// only while every margin has room to give. `E*_l` is the error of a greedy descent of
    /// lighting l's picture on every light of the scene (no groups) at the coarsest level, a
    /// cheap stand-in for the single-image optimum whose ratios between the pictures are what
    /// the weights use. 0: off (the rule before, bit for bit).
    pub gap_balance: f64,
    /// The worst margin (dB) from which [`LightingOptions::gap_balance`] acts in full.
    pub gap_margin_db: f64,
    /// The worst margin (dB) at or below which [`LightingOptions::gap_balance`] does not act.
    pub margin_goal_db: f64,
}

impl Default for LightingOptions {
    fn default() -> Self {
        LightingOptions {
            coarse_to_fine: true,
            min_coarse_cells: 24,
            level_work: 8e8,
            min_sweeps: 8,
            max_sweeps: 200,
            start_temperature: 0.5,
            cool_to: 0.05,
            tolerance: 1e-4,
            // Measured on `lego-lamp-halves` and `-rings` with two picture pairs (docs/colour.md):
            // the contrast cost each shadow more of its own picture than it gained in margin;
            // balance 0.5 over 4 rounds brings the two margins level (1 and 2 in one round
            // overshoot: the last reweighing hands the layers to the other picture). Equal
            // margins leave the harder picture furthest from its own optimum (astronaut beside
            // the horse on the halves: 6.02 dB); own_balance 0.25 hands it a little more, with
            // every margin still ≥ 3 dB on both presets and pairs (0.5 leaves one at 3.02 dB,
            // 1 gives one away on the rings).
            contrast: 0.0,
            balance: 0.5,
            balance_rounds: 4,
            own_balance: 0.25,
            gap_balance: 0.0,
            gap_margin_db: 4.5,
            margin_goal_db: 3.0,
        }
    }
}

/// What the optimiser returns.
#[derive(Debug, Clone)]
pub struct LightingOutcome {
    pub layers: Vec<LayerGrid>,
    pub history: Vec<Step>,
    pub iterations: usize,
    pub seconds: f64,
    pub stopped_early: bool,
    /// The lighting weights the finest level ended with ([`LightingOptions::balance`]; `None`
    /// when unweighted: one lighting, balance 0, or stopped before the first reweighing). The
    /// design's error is this weighted sum, so post-processing weighs its costs by them too.
    pub weights: Option<Vec<f64>>,
    /// [`LightingOptions::gap_balance`]'s reference errors `E*_l` (at the coarsest level),
    /// when it ran.
    pub references: Option<Vec<f64>>,
}

/// Cells counted in parallel before being visited in order.
const SPECULATE: usize = 64;

struct Log<'a> {
    start: Instant,
    control: &'a Control,
    history: Vec<Step>,
    iteration: usize,
    on_step: &'a mut dyn FnMut(&Step),
}

impl Log<'_> {
    fn should_stop(&self) -> bool {
        self.control.stop.load(Ordering::Relaxed)
            || self
                .control
                .time_limit
                .is_some_and(|t| self.start.elapsed() >= t)
    }

    fn step(&mut self, state: &Lightings, flips: usize, tau: f64, tried: usize) {
        let step = Step {
            iteration: self.iteration,
            seconds: self.start.elapsed().as_secs_f64(),
            batch: flips,
            energy: state.energy(),
            psnr_db: state.psnr(),
            temperature: Some(tau),
            acceptance: Some(flips as f64 / tried.max(1) as f64),
        };
        (self.on_step)(&step);
        self.history.push(step);
    }
}

/// Optimise the layers of `problem` for every lighting's target at once.
pub fn optimize(
    problem: &LightingProblem,
    options: &LightingOptions,
    control: &Control,
    on_step: &mut dyn FnMut(&Step),
) -> LightingOutcome {
    let mut log = Log {
        start: Instant::now(),
        control,
        history: Vec::new(),
        iteration: 0,
        on_step,
    };
    let mut rng = Rng::new(control.seed);
    let init = problem
        .scene
        .layers
        .iter()
        .map(LayerGrid::open_for)
        .collect();
    let contrasted = contrast_targets(&problem.targets, options.contrast);
    let levels = Levels {
        run: LightingProblem {
            targets: contrasted,
            ..problem.clone()
        },
        own: problem.targets.clone(),
    };
    let mut references = None;
    let (layers, stopped_early, weights) = solve(
        &levels,
        (init, None),
        &mut references,
        options,
        &mut log,
        &mut rng,
    );
    LightingOutcome {
        layers,
        weights,
        references,
        iterations: log.iteration,
        seconds: log.start.elapsed().as_secs_f64(),
        history: log.history,
        stopped_early,
    }
}

/// The targets the optimiser runs on for a contrast λ ([`LightingOptions::contrast`]):
/// `T'_l = (T_l − λ Ū_l) / (1 − λ)`, `Ū_l` the mean over the other lightings of their target
/// in `T_l`'s channels (a colour picture's luminance for a gray lighting, a gray picture on
/// every channel of a colour one). Unchanged for λ = 0 or one lighting.
pub fn contrast_targets(targets: &[Picture], lambda: f64) -> Vec<Picture> {
    if lambda <= 0.0 || targets.len() < 2 {
        return targets.to_vec();
    }
    assert!(lambda < 1.0, "a contrast weight is under 1");
    let others = (targets.len() - 1) as f64;
    targets
        .iter()
        .enumerate()
        .map(|(l, t)| {
            let mut mean = vec![vec![0.0; t.channels[0].len()]; t.channels.len()];
            for (_, u) in targets.iter().enumerate().filter(|&(m, _)| m != l) {
                let u = in_channels(u, t.channels.len());
                for (mc, uc) in mean.iter_mut().zip(&u.channels) {
                    for (v, x) in mc.iter_mut().zip(uc) {
                        *v += x;
                    }
                }
            }
            Picture {
                channels: t
                    .channels
                    .iter()
                    .zip(&mean)
                    .map(|(tc, mc)| {
                        tc.iter()
                            .zip(mc)
                            .map(|(&v, &u)| (v - lambda * u / others) / (1.0 - lambda))
                            .collect()
                    })
                    .collect(),
            }
        })
        .collect()
}

/// One level's problem: the targets the optimiser runs on (`run`, contrasted) and each
/// lighting's own picture (`own`, what the balance weighs by).
struct Levels {
    run: LightingProblem,
    own: Vec<Picture>,
}

impl Levels {
    fn coarsen(&self, min_cells: usize) -> Option<Levels> {
        let run = coarsen(&self.run, min_cells)?;
        let own = coarsen(
            &LightingProblem {
                targets: self.own.clone(),
                ..self.run.clone()
            },
            min_cells,
        )?
        .targets;
        Some(Levels { run, own })
    }
}

/// `u` with `channels` channels: itself, its luminance, or its gray on every channel.
fn in_channels(u: &Picture, channels: usize) -> Picture {
    if u.channels.len() == channels {
        return u.clone();
    }
    let rgb = u.rgb();
    if channels == 1 {
        Picture::gray(rgb.into_iter().map(luminance).collect())
    } else {
        Picture {
            channels: vec![u.channels[0].clone(); channels],
        }
    }
}

/// The same problem at half resolution, when [`super::coarse::coarsen`] allows it (the lights
/// are kept, so the groups still name the same lights).
fn coarsen(problem: &LightingProblem, min_cells: usize) -> Option<LightingProblem> {
    let half = |target: Vec<f64>, weight: Option<Vec<f64>>| {
        let p = Problem {
            scene: problem.scene.clone(),
            target,
            user_importance: weight,
            init: problem
                .scene
                .layers
                .iter()
                .map(LayerGrid::open_for)
                .collect(),
            fixed: vec![false; problem.scene.layers.len()],
        };
        super::coarse::coarsen(&p, min_cells, false)
    };
    let first = half(
        problem.targets[0].channels[0].clone(),
        problem.weight.clone(),
    )?;
    let targets = problem
        .targets
        .iter()
        .map(|t| Picture {
            channels: t
                .channels
                .iter()
                .map(|c| half(c.clone(), None).map(|p| p.target))
                .collect::<Option<Vec<_>>>()
                .expect("the same scene coarsens the same way"),
        })
        .collect();
    Some(LightingProblem {
        scene: first.scene,
        targets,
        weight: first.user_importance,
    })
}

/// Solve one level (after the coarser ones) from its start layers and lighting weights (None:
/// all 1); returns the layers, whether stopped, and the lighting weights it ended with (None
/// when unweighted). `references`: [`LightingOptions::gap_balance`]'s errors, computed at the
/// coarsest level and used by every finer one.
fn solve(
    levels: &Levels,
    (mut init, mut weights): (Vec<LayerGrid>, Option<Vec<f64>>),
    references: &mut Option<Vec<f64>>,
    options: &LightingOptions,
    log: &mut Log,
    rng: &mut Rng,
) -> (Vec<LayerGrid>, bool, Option<Vec<f64>>) {
    let problem = &levels.run;
    if options.coarse_to_fine
        && let Some(coarse) = levels.coarsen(options.min_coarse_cells)
    {
        let open = coarse
            .run
            .scene
            .layers
            .iter()
            .map(LayerGrid::open_for)
            .collect();
        let (layers, stopped, w) = solve(&coarse, (open, weights), references, options, log, rng);
        init = layers.iter().map(super::coarse::upsample).collect();
        weights = w;
        if stopped {
            return (init, true, weights);
        }
    }
    let balanced = options.balance > 0.0 && levels.own.len() > 1;
    if balanced && options.gap_balance > 0.0 && references.is_none() {
        *references = reference_errors(levels, log.control, log.control.seed);
    }
    let mut state = Lightings::new(
        &problem.scene,
        init,
        &problem.targets,
        problem.weight.clone(),
    );
    if let Some(w) = &weights {
        state.set_lighting_weights(w);
    }
    let mut order: Vec<(usize, usize)> = (0..problem.scene.layers.len())
        .flat_map(|k| (0..state.cells(k)).map(move |c| (k, c)))
        .collect();
    let mut best = (state.energy(), state.layers().to_vec());
    let mut stopped = !descend(&mut state, &mut order, log, rng);
    let balanced = !stopped && balanced;
    if balanced {
        // Rounds of reweighing and descending: each measures the margins the last weights
        // gave, so the weights home in on equal margins instead of overshooting in one step.
        for round in 0..options.balance_rounds.max(1) {
            if round > 0 && !descend(&mut state, &mut order, log, rng) {
                stopped = true;
                break;
            }
            let w = balance_weights(
                &state,
                &levels.own,
                options,
                weights.as_deref(),
                references.as_deref(),
            );
            state.set_lighting_weights(&w);
            weights = Some(w);
            // A new weighing is a new energy: the best so far is measured on it from here.
            best = (state.energy(), state.layers().to_vec());
        }
    }
    if !stopped {
        let groups = problem.scene.groups().len();
        let share =
            options.level_work / (order.len().max(1) * problem.scene.pixel_count() * groups) as f64;
        let sweeps = if share >= options.min_sweeps as f64 {
            (share as usize).min(options.max_sweeps)
        } else {
            0
        };
        if sweeps > 0 {
            let mut uphill: Vec<f64> = state
                .count_many(&order)
                .into_iter()
                .map(|(d, _)| d)
                .filter(|&d| d > 1e-12)
                .collect();
            uphill.sort_by(f64::total_cmp);
            let t0 =
                uphill.get(uphill.len() / 2).copied().unwrap_or(0.0) * options.start_temperature;
            best = (state.energy(), state.layers().to_vec());
            for s in 0..sweeps {
                if t0 <= 0.0 {
                    break;
                }
                let tau = t0 * options.cool_to.powf(s as f64 / (sweeps - 1).max(1) as f64);
                shuffle(&mut order, rng);
                if !sweep(&mut state, &order, Some(tau), log, rng) {
                    stopped = true;
                    break;
                }
                if state.energy() < best.0 {
                    best = (state.energy(), state.layers().to_vec());
                }
            }
            if !stopped {
                stopped = !descend(&mut state, &mut order, log, rng);
            }
        } else if balanced {
            stopped = !descend(&mut state, &mut order, log, rng);
        }
    }
    if state.energy() > best.0 {
        return (best.1, stopped, weights);
    }
    (state.into_layers(), stopped, weights)
}

/// Greedy sweeps until a sweep gains less than the tolerance; false when stopped.
fn descend(
    state: &mut Lightings,
    order: &mut [(usize, usize)],
    log: &mut Log,
    rng: &mut Rng,
) -> bool {
    loop {
        shuffle(order, rng);
        let before = state.energy();
        if !sweep(state, order, None, log, rng) {
            return false;
        }
        if before - state.energy() <= 1e-4 * before.max(1e-300) {
            return true;
        }
    }
}

/// One pass over `order`; false when stopped first.
fn sweep(
    state: &mut Lightings,
    order: &[(usize, usize)],
    tau: Option<f64>,
    log: &mut Log,
    rng: &mut Rng,
) -> bool {
    let mut flips = 0;
    for chunk in order.chunks(SPECULATE) {
        if log.should_stop() {
            return false;
        }
        let mut counted: Vec<Option<_>> = state.count_many(chunk).into_iter().map(Some).collect();
        let mut touched: Vec<(usize, usize, usize, usize)> = Vec::new();
        for (n, &(k, c)) in chunk.iter().enumerate() {
            let rect = state.footprint_rect(k, c);
            let valid = !touched.iter().any(|t| overlap(*t, rect));
            let (d, rays) = if valid {
                counted[n].take().expect("counted once")
            } else {
                state.count(k, c)
            };
            let accept = match tau {
                None => d < -1e-12,
                Some(t) => d < -1e-12 || (d > 1e-12 && rng.next_f64() < (-d / t).exp()),
            };
            if accept {
                state.flip_counted(k, c, d, rays);
                touched.push(rect);
                flips += 1;
            }
        }
    }
    log.iteration += 1;
    log.step(state, flips, tau.unwrap_or(0.0), order.len());
    true
}

fn overlap(a: (usize, usize, usize, usize), b: (usize, usize, usize, usize)) -> bool {
    a.0 < b.1 && b.0 < a.1 && a.2 < b.3 && b.2 < a.3
}

fn shuffle<T>(v: &mut [T], rng: &mut Rng) {
    for i in (1..v.len()).rev() {
        let j = rng.below(i + 1);
        v.swap(i, j);
    }
}

#[cfg(test)]
mod tests;
