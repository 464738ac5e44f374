//! The default optimiser, driven by the exact change of the physical error.
//!
//! The free cells are visited in a seeded random order; each one's exact single-flip ΔE is
//! counted from its own rays on the current state ([`Engine::try_flip`]) and the cell
//! flips when that lowers the physical error, so every accepted move is an exact improvement.
//! A cell's ΔE depends only on the pixels of its footprint, so it is cached ([`cache`]) and
//! reused until a flip touches one of those pixels' tiles; the rays of the next cells are
//! counted in parallel against the same state and used only while still valid, which keeps
//! results independent of the thread count. Levels run coarse to fine (half resolution first,
//! upsampled as the start) and each level ends with a descent to a local minimum, or until a
//! sweep gains less than the tolerance.
//!
//! How far past that first local minimum a level goes is the [`Effort`]: `fast` is the method
//! as it was before issue 12 (annealing only on levels of at most 4 096 free cells, a schedule
//! paced by the clock); `default` anneals every level with a schedule counted in sweeps
//! ([`anneal`]: start temperature from the level's ΔE distribution, geometric cooling; a finest
//! level too large for the work budget gets `fine_sweeps` sweeps from a low start acceptance
//! instead of none); `best` does the same with more sweeps, swap moves (pairs of flips evaluated
//! exactly as two dependent flips) and reheats of the finest level until the time limit.
//!
//! `default` and `best` also **screen** their sweeps: on a fine level whose footprints are wide
//! (`paper-fig10`'s top layer: 69² of 256² pixels) almost every cached ΔE is stale after each
//! sweep, so every sweep recounted every cell although a late sweep flips a few dozen. A stale
//! cell whose last count was well uphill (above `screen` × the level's median uphill ΔE, plus
//! 7 τ at temperature τ) is not recounted in a screened sweep; a descent ends only after a full
//! sweep finds no gain, so it still ends at the same kind of local minimum, and every flip made
//! is exact. Which cells are skipped depends only on counts and the seed, never on the clock or
//! the thread count.
//!
//! **Coarse to fine in the light sampling** ([`ExactOptions::proxy_samples`]): a scene whose
//! emitters are sampled more finely than the proxy's count is solved, every level, on a proxy
//! of itself with that count (its rays are a fraction of the scene's), and the proxy's design
//! is then finished on the scene's own model: a level search from it (exact descent to a local
//! minimum, `finish_sweeps`, the effort's swaps and reheats). With a time limit the proxy may
//! use `proxy_share` of it; a stop, the whole limit spent, or a limit the fine engine's
//! predicted build would pass returns the proxy's design. The log's rows up to the hand-over
//! are of the proxy's model (`Outcome::proxy` counts them).

mod anneal;
mod cache;
mod colour;
mod options;
mod proxy;

pub use options::{Effort, ExactOptions};

pub use crate::render::{CellRef, Engine};
/// The annealing's start temperature, shared with post-processing's constrained annealing.
pub(crate) use anneal::start_temperature;

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::{Control, Outcome, Problem, ProxyRun, Step};
use crate::grid::LayerGrid;
use crate::rng::Rng;
use cache::Cache;
use colour::Colouring;
use proxy::{Stage, finish_too_late, proxy_problem};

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
    let proxy = proxy_problem(problem, options.proxy_samples);
    // The proxy's search may use `proxy_share` of a time limit; the finish the rest.
    let proxy_control = Control {
        time_limit: control.time_limit.map(|t| t.mul_f64(options.proxy_share())),
        ..control.clone()
    };
    let mut log = Log {
        start,
        control: if proxy.is_some() {
            &proxy_control
        } else {
            control
        },
        options,
        history: Vec::new(),
        last_report: f64::NEG_INFINITY,
        on_step,
        iteration: 0,
        flips: 0,
        logged: None,
        temperature: None,
        acceptance: None,
        build: Duration::ZERO,
        build_depth: 0,
    };
    let mut handed_over = None;
    let (layers, stopped_early) = match &proxy {
        None => solve(problem, &mut log, &mut rng, 0, Stage::Whole),
        Some(proxy) => {
            let (layers, _) = solve(proxy, &mut log, &mut rng, 0, Stage::Proxy);
            log.control = control;
            handed_over = Some(ProxyRun {
                samples: options.proxy_samples,
                rows: log.history.len(),
            });
            // A stop (Ctrl-C) or the whole time limit spent ends the run with the proxy's
            // design, and so does a limit the fine engine's build would pass; the proxy's own
            // share of a limit only hands over to the finish. A finish that runs says whether
            // the run stopped early: it ends at a local minimum of the scene's own model or not.
            if log.should_stop() || finish_too_late(problem, proxy, &log) {
                (layers, true)
            } else {
                search(problem, layers, &mut log, &mut rng, 0, Stage::Finish)
            }
        }
    };
    Outcome {
        layers,
        iterations: log.iteration,
        seconds: start.elapsed().as_secs_f64(),
        history: log.history,
        stopped_early,
        proxy: handed_over,
    }
}

/// Solve one level (`depth` 0 is the problem itself, 1 its half resolution, …): first the next
/// coarser level (when the problem allows one), upsampled as the start; then exact descent and
/// what the effort adds past it. Returns the layers and whether a stop or the time limit cut
/// it short.
fn solve(
    problem: &Problem,
    log: &mut Log,
    rng: &mut Rng,
    depth: usize,
    stage: Stage,
) -> (Vec<LayerGrid>, bool) {
    let options = log.options;
    let mut init = problem.init.clone();
    if options.coarse_to_fine
        && let Some(coarse) = super::coarse::coarsen(
            problem,
            options.min_coarse_cells,
            problem.scene.light_count() > options.coarse_max_lights,
        )
    {
        let (layers, stopped) = solve(&coarse, log, rng, depth + 1, stage);
        init = layers.iter().map(super::coarse::upsample).collect();
        // A level's engine costs about 4 times the coarser one's (4 times the pixels): one
        // that would not be built before the time limit is not started (issue 15).
        let next = log.start.elapsed() + log.build * 4;
        if stopped || log.control.time_limit.is_some_and(|t| next > t) {
            return (init, true);
        }
    }
    search(problem, init, log, rng, depth, stage)
}

/// One level's search from `init`: exact descent to a local minimum of single flips, then what
/// the effort adds past it (at `Stage::Finish`: `finish_sweeps` of annealing, swaps, reheats).
/// Returns the best layers it passed and whether a stop or the time limit cut it short.
fn search(
    problem: &Problem,
    init: Vec<LayerGrid>,
    log: &mut Log,
    rng: &mut Rng,
    depth: usize,
    stage: Stage,
) -> (Vec<LayerGrid>, bool) {
    let options = log.options;
    let built = Instant::now();
    let mut state = Engine::new(
        &problem.scene,
        init,
        problem.target.clone(),
        problem.user_importance.clone(),
    );
    log.build = built.elapsed();
    log.build_depth = depth;
    let cells: Vec<CellRef> = (0..problem.init.len())
        .filter(|&k| !problem.fixed.get(k).copied().unwrap_or(false))
        .flat_map(|k| (0..state.cells(k)).map(move |c| (k, c)))
        .collect();
    let colouring =
        (options.effort != Effort::Fast && options.colour).then(|| Colouring::new(&state));
    let mut run = Run {
        cache: Cache::new(&state, &problem.init),
        log,
        colouring,
        screen: None,
        full: true,
    };
    run.log.report(&state, true);
    let mut order = cells.clone();
    let mut stopped_early = !run.descend(&mut state, &mut order, rng);
    let mut best = (state.energy(), state.layers().to_vec());
    if !stopped_early {
        stopped_early = match options.effort {
            // The finish of `fast` is its descent: the legacy schedule is the proxy's.
            Effort::Fast if stage == Stage::Finish => false,
            Effort::Fast => !run.legacy_anneal(&mut state, &mut order, rng, &mut best),
            Effort::Default | Effort::Best => {
                let [nx, ny] = problem.scene.screen.pixels;
                let share = options.level_work / (cells.len().max(1) * nx * ny) as f64;
                let (sweeps, acceptance) = if stage == Stage::Finish {
                    (options.finish_sweeps, options.fine_acceptance)
                } else if share >= options.min_sweeps as f64 {
                    (
                        (share as usize).min(options.max_sweeps),
                        options.start_acceptance,
                    )
                } else if depth == 0 {
                    (options.fine_sweeps, options.fine_acceptance)
                } else {
                    (0, options.start_acceptance)
                };
                // With a proxy, the finish reheats (on the scene's own model), not the proxy.
                let reheat = options.effort == Effort::Best && depth == 0 && stage != Stage::Proxy;
                let walk = anneal::Walk {
                    state: &mut state,
                    order: &mut order,
                    rng,
                    best: &mut best,
                };
                !anneal::level(
                    &mut run,
                    problem,
                    walk,
                    sweeps,
                    acceptance,
                    reheat,
                    depth > 0,
                )
            }
        };
    }
    if state.energy() > best.0 {
        // Annealing ended above the best design it passed and the final descent did not get
        // back below it: return that design, and let the last log row describe it.
        state = Engine::new(
            &problem.scene,
            best.1,
            problem.target.clone(),
            problem.user_importance.clone(),
        );
    }
    run.log.report(&state, true);
    (state.layers().to_vec(), stopped_early)
}

impl Run<'_, '_> {
    /// `Fast`'s annealing, as before issue 12: on levels of at most `anneal_max_cells` free
    /// cells, `anneal_sweeps` Metropolis sweeps from 0.3 × the median positive ΔE, cooling as
    /// (1 − progress)² where progress is the larger of the sweep share and (with a time limit)
    /// the share of 85 % of it; then a descent. False when stopped first.
    fn legacy_anneal(
        &mut self,
        state: &mut Engine,
        order: &mut [CellRef],
        rng: &mut Rng,
        best: &mut (f64, Vec<LayerGrid>),
    ) -> bool {
        let options = self.log.options;
        if options.anneal_sweeps == 0 || order.len() > options.anneal_max_cells {
            return true;
        }
        let mut pos: Vec<f64> = order
            .iter()
            .filter_map(|&(k, c)| self.cache.get(state, k, c))
            .filter(|&d| d > 1e-12)
            .collect();
        pos.sort_by(f64::total_cmp);
        let tau0 = pos.get(pos.len() / 2).copied().unwrap_or(0.0) * options.anneal_temperature;
        let start = self.log.start;
        let begin = start.elapsed().as_secs_f64();
        // With a time limit, annealing ends at 85 % of it, leaving time for the final descent.
        let end = self.log.control.time_limit.map(|t| t.as_secs_f64() * 0.85);
        for s in 0..options.anneal_sweeps {
            let mut progress = s as f64 / options.anneal_sweeps as f64;
            if let Some(end) = end {
                let now = start.elapsed().as_secs_f64();
                progress = progress.max((now - begin) / (end - begin).max(1e-9));
            }
            if progress >= 1.0 || tau0 <= 0.0 {
                break;
            }
            let tau = tau0 * (1.0 - progress) * (1.0 - progress);
            shuffle(order, rng);
            if let Sweep::Stopped = self.sweep(state, order, Some(tau), rng) {
                return false;
            }
            if state.energy() < best.0 {
                *best = (state.energy(), state.layers().to_vec());
            }
        }
        self.descend(state, order, rng)
    }
}

pub(super) enum Sweep {
    Stopped,
    Done { flips: usize },
}

/// A cell's exact ΔE with the (pixel, m) rays it was counted from.
type Counted = (f64, Vec<(u32, f64)>);

/// Cells whose rays are counted in parallel before being visited in order.
pub(super) const SPECULATE: usize = 64;

/// One level's sweeps: its ΔE cache and the run's log.
struct Run<'a, 'b> {
    cache: Cache,
    log: &'a mut Log<'b>,
    /// `Default`/`Best`: sweeps visit cells grouped by footprint class ([`colour`]).
    colouring: Option<Colouring>,
    /// With `screen` on: the level's screening threshold, set after its first full sweep.
    screen: Option<f64>,
    /// The next sweep counts every stale cell (no screening).
    full: bool,
}

/// Book-keeping shared by every level of one run: clock, stop checks and step reports.
struct Log<'a> {
    start: Instant,
    control: &'a Control,
    options: &'a ExactOptions,
    history: Vec<Step>,
    last_report: f64,
    on_step: &'a mut dyn FnMut(&Step),
    /// Completed sweeps.
    iteration: usize,
    /// Flips since the last history row.
    flips: usize,
    /// The sweep count of the last history row.
    logged: Option<usize>,
    /// Temperature of the last completed sweep (0: greedy; None before the first).
    temperature: Option<f64>,
    /// Share of the moves tried in the last completed sweep that were made.
    acceptance: Option<f64>,
    /// How long the last level's engine took to build.
    build: Duration,
    /// The level (`depth`) of that engine: 0 the finest.
    build_depth: usize,
}

impl Log<'_> {
    /// Count a completed sweep (or swap pass) at temperature `tau` that made `made` of `tried`
    /// moves; the next history row carries both.
    fn end_sweep(&mut self, tau: f64, made: usize, tried: usize) {
        self.iteration += 1;
        self.temperature = Some(tau);
        self.acceptance = Some(made as f64 / tried.max(1) as f64);
    }

    pub(super) fn should_stop(&self) -> bool {
        self.control.stop.load(Ordering::Relaxed)
            || self
                .control
                .time_limit
                .is_some_and(|t| self.start.elapsed() >= t)
    }

    /// The history gets one row per sweep (the first report after each completed sweep, plus
    /// the forced first and last), so it is the same for the same inputs whatever the clock or
    /// thread count (issue 15); only the progress callback is paced by the clock.
    pub(super) fn report(&mut self, state: &Engine, force: bool) {
        let seconds = self.start.elapsed().as_secs_f64();
        let sampled = force || self.logged != Some(self.iteration);
        let shown = force || seconds - self.last_report >= self.options.report_interval;
        if !(sampled || shown) {
            return;
        }
        let step = Step {
            iteration: self.iteration,
            seconds,
            batch: self.flips,
            energy: state.energy(),
            psnr_db: state.psnr(),
            temperature: self.temperature,
            acceptance: self.acceptance,
        };
        if shown {
            self.last_report = seconds;
            (self.on_step)(&step);
        }
        if sampled {
            self.logged = Some(self.iteration);
            self.flips = 0;
            self.history.push(step);
        }
    }
}

impl Run<'_, '_> {
    /// Greedy sweeps until no single flip improves, or a sweep gains less than the tolerance;
    /// false when stopped first.
    pub(super) fn descend(
        &mut self,
        state: &mut Engine,
        order: &mut [CellRef],
        rng: &mut Rng,
    ) -> bool {
        loop {
            self.arrange(order, rng);
            let before = state.energy();
            let flips = match self.sweep(state, order, None, rng) {
                Sweep::Stopped => return false,
                Sweep::Done { flips } => flips,
            };
            let done = flips == 0 || before - state.energy() < self.log.options.tolerance * before;
            if done {
                // A screened sweep skipped cells: only a full sweep may end the descent.
                if self.full || self.screen.is_none() {
                    return true;
                }
                self.full = true;
                continue;
            }
            self.full = false;
            if self
                .log
                .options
                .max_iterations
                .is_some_and(|m| self.log.iteration >= m)
            {
                return true;
            }
        }
    }

    /// Shuffle the order of the next sweep (grouped by footprint class with a colouring).
    pub(super) fn arrange(&self, order: &mut [CellRef], rng: &mut Rng) {
        shuffle(order, rng);
        if let Some(c) = &self.colouring {
            c.arrange(order, rng);
        }
    }

    /// The chunks of `order` whose rays are counted in parallel: `SPECULATE` cells, and with a
    /// colouring never across a class boundary.
    fn chunks<'o>(&self, order: &'o [CellRef]) -> Vec<&'o [CellRef]> {
        let Some(col) = &self.colouring else {
            return order.chunks(SPECULATE).collect();
        };
        let mut out = Vec::new();
        let mut start = 0;
        for n in 1..=order.len() {
            let end = n == order.len()
                || n - start == SPECULATE
                || col.class(order[n]) != col.class(order[start]);
            if end {
                out.push(&order[start..n]);
                start = n;
            }
        }
        out
    }

    /// One pass over `order`: flip each cell whose exact ΔE is negative, or, at temperature
    /// `tau`, with the Metropolis probability exp(−ΔE/τ).
    pub(super) fn sweep(
        &mut self,
        state: &mut Engine,
        order: &[CellRef],
        tau: Option<f64>,
        rng: &mut Rng,
    ) -> Sweep {
        let mut flips = 0;
        let legacy = self.log.options.effort == Effort::Fast;
        for chunk in self.chunks(order) {
            if self.log.should_stop() {
                return Sweep::Stopped;
            }
            self.log.report(state, false);
            // Count the rays of every cell whose cached ΔE is stale, in parallel against the
            // same state; a count stays usable while no flip touches that cell's footprint,
            // which the cache checks before each use.
            let skip = (!self.full)
                .then_some(self.screen)
                .flatten()
                .map(|m| m + 7.0 * tau.unwrap_or(0.0));
            let screened = |cache: &Cache, k: usize, c: usize| {
                skip.is_some_and(|m| cache.last(k, c).is_some_and(|d| d > m))
            };
            let stale: Vec<CellRef> = chunk
                .iter()
                .copied()
                .filter(|&(k, c)| {
                    self.cache.get(state, k, c).is_none() && !screened(&self.cache, k, c)
                })
                .collect();
            let counted: Vec<Counted> = {
                let shared: &Engine = state;
                stale.par_iter().map(|&(k, c)| shared.count(k, c)).collect()
            };
            let mut counted: Vec<Option<Counted>> = counted.into_iter().map(Some).collect();
            for (&(k, c), cnt) in stale.iter().zip(&counted) {
                self.cache.put(k, c, cnt.as_ref().expect("just counted").0);
            }
            for &(k, c) in chunk {
                let mut accept = |d: f64| match tau {
                    None => d < -1e-12,
                    Some(t) if legacy => d < 0.0 || rng.next_f64() < (-d / t).exp(),
                    // A flip that changes nothing (a cell no open ray meets) is no move: it
                    // would only invalidate its neighbours' cached ΔE, and count as accepted.
                    Some(t) => d < -1e-12 || (d > 1e-12 && rng.next_f64() < (-d / t).exp()),
                };
                let cached = self.cache.get(state, k, c);
                if cached.is_none() && screened(&self.cache, k, c) {
                    continue;
                }
                let (d, flipped) = match cached {
                    Some(d) if !accept(d) => continue,
                    Some(d) => {
                        let rays = stale
                            .iter()
                            .position(|&x| x == (k, c))
                            .and_then(|n| counted[n].take());
                        match rays {
                            Some((_, rays)) => {
                                state.flip_counted(k, c, d, rays);
                                (d, true)
                            }
                            None => state.try_flip(k, c, |_| true),
                        }
                    }
                    None => state.try_flip(k, c, accept),
                };
                if flipped {
                    self.cache.flipped(state, k, c, d);
                    flips += 1;
                    self.log.flips += 1;
                } else {
                    self.cache.put(k, c, d);
                }
            }
        }
        self.log.end_sweep(tau.unwrap_or(0.0), flips, order.len());
        if self.full && self.screen.is_none() && self.log.options.screen > 0.0 && !legacy {
            // Every cell has a count now: the level's scale of uphill ΔE.
            let mut pos: Vec<f64> = order
                .iter()
                .filter_map(|&(k, c)| self.cache.last(k, c))
                .filter(|&d| d > 1e-12)
                .collect();
            if !pos.is_empty() {
                let mid = pos.len() / 2;
                let (_, m, _) = pos.select_nth_unstable_by(mid, f64::total_cmp);
                self.screen = Some(*m * self.log.options.screen);
            }
        }
        Sweep::Done { flips }
    }
}

/// Fisher–Yates shuffle driven by the run's seeded generator.
pub(super) fn shuffle<T>(v: &mut [T], rng: &mut Rng) {
    for i in (1..v.len()).rev() {
        let j = rng.below(i + 1);
        v.swap(i, j);
    }
}
