//! The default optimiser, driven by the exact change of the physical error.
//!
//! The free cells are visited in a seeded random order; each one's exact single-flip ΔE is
//! counted from its own rays on the current state ([`Engine::try_flip`]) and the cell
//! flips when that lowers the physical error, so every accepted move is an exact improvement.
//! A cell's ΔE depends only on the pixels of its footprint, so it is cached and reused until a
//! flip touches one of those pixels' tiles; the rays of the next cells are counted in parallel
//! against the same state and used only while still valid, which keeps results independent of
//! the thread count. Levels run coarse to fine (half resolution first, upsampled as the start),
//! small levels are annealed (Metropolis sweeps at a falling temperature), and each level ends
//! with a descent to a local minimum, or until a sweep gains less than the tolerance.

pub use crate::render::{CellRef, Engine};

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::{Control, Outcome, Problem, Step};
use crate::grid::LayerGrid;
use crate::rng::Rng;
use crate::scene::Scene;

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
    /// A descent ends when a sweep lowers the energy by less than this fraction of it (0: only
    /// at a true local minimum, where no single flip improves).
    pub tolerance: f64,
    /// Annealing sweeps after the first local minimum (0: none).
    pub anneal_sweeps: usize,
    /// Anneal only levels with at most this many free cells (annealing a large level costs more
    /// time than it gains).
    pub anneal_max_cells: usize,
    /// Solve a half-resolution problem first and start from its upsampled layers.
    pub coarse_to_fine: bool,
    /// Coarsen only while every layer keeps at least this many cells per axis.
    pub min_coarse_cells: usize,
    /// Starting temperature of the annealing, as a multiple of the median positive ΔE at the
    /// first local minimum.
    pub anneal_temperature: f64,
}

impl Default for ExactOptions {
    fn default() -> Self {
        ExactOptions {
            initial_fraction: 0.1,
            min_fraction: 1e-4,
            max_iterations: None,
            report_interval: 0.05,
            tolerance: 1e-4,
            anneal_sweeps: 60,
            anneal_temperature: 0.3,
            anneal_max_cells: 4096,
            coarse_to_fine: true,
            min_coarse_cells: 24,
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
    let mut log = Log {
        start,
        control,
        options,
        history: Vec::new(),
        last_report: f64::NEG_INFINITY,
        on_step,
        iteration: 0,
        flips: 0,
        logged: None,
        build: Duration::ZERO,
    };
    let (layers, stopped_early) = solve(problem, &mut log, &mut rng);
    Outcome {
        layers,
        iterations: log.iteration,
        seconds: start.elapsed().as_secs_f64(),
        history: log.history,
        stopped_early,
    }
}

/// Solve one level: first the next coarser level (when the problem allows one), upsampled as
/// the start; then exact descent, annealing (on small enough levels) and a final descent.
/// Returns the layers and whether a stop or the time limit cut it short.
fn solve(problem: &Problem, log: &mut Log, rng: &mut Rng) -> (Vec<LayerGrid>, bool) {
    let options = log.options;
    let mut init = problem.init.clone();
    if options.coarse_to_fine
        && let Some(coarse) = coarsen(problem, options.min_coarse_cells)
    {
        let (layers, stopped) = solve(&coarse, log, rng);
        init = layers.iter().map(upsample).collect();
        // A level's engine costs about 4 times the coarser one's (4 times the pixels): one
        // that would not be built before the time limit is not started (issue 15).
        let next = log.start.elapsed() + log.build * 4;
        if stopped || log.control.time_limit.is_some_and(|t| next > t) {
            return (init, true);
        }
    }
    let built = Instant::now();
    let mut state = Engine::new(
        &problem.scene,
        init,
        problem.target.clone(),
        problem.user_importance.clone(),
    );
    log.build = built.elapsed();
    let cells: Vec<CellRef> = (0..problem.init.len())
        .filter(|&k| !problem.fixed.get(k).copied().unwrap_or(false))
        .flat_map(|k| (0..state.cells(k)).map(move |c| (k, c)))
        .collect();
    let mut run = Run {
        cache: Cache::new(&state, &problem.init),
        log,
    };
    run.log.report(&state, true);
    let mut order = cells.clone();
    let mut stopped_early = !run.descend(&mut state, &mut order, rng);
    let mut best = (state.energy(), state.layers().to_vec());
    let anneal = options.anneal_sweeps > 0 && cells.len() <= options.anneal_max_cells;
    if !stopped_early && anneal {
        let mut pos: Vec<f64> = cells
            .iter()
            .filter_map(|&(k, c)| run.cache.get(&state, k, c))
            .filter(|&d| d > 1e-12)
            .collect();
        pos.sort_by(f64::total_cmp);
        let tau0 = pos.get(pos.len() / 2).copied().unwrap_or(0.0) * options.anneal_temperature;
        let start = run.log.start;
        let begin = start.elapsed().as_secs_f64();
        // With a time limit, annealing ends at 85 % of it, leaving time for the final descent.
        let end = run.log.control.time_limit.map(|t| t.as_secs_f64() * 0.85);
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
            shuffle(&mut order, rng);
            if let Sweep::Stopped = run.sweep(&mut state, &order, Some(tau), rng) {
                stopped_early = true;
                break;
            }
            if state.energy() < best.0 {
                best = (state.energy(), state.layers().to_vec());
            }
        }
        if !stopped_early {
            stopped_early = !run.descend(&mut state, &mut order, rng);
        }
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

/// The same problem at half the resolution (screen pixels and every layer's cells halved, the
/// target and weights box-averaged), when that is exact to set up: even sizes, no fixed layer,
/// an all-portal start, and at least `min_cells` cells per axis left on every layer.
fn coarsen(problem: &Problem, min_cells: usize) -> Option<Problem> {
    let scene = &problem.scene;
    let [nx, ny] = scene.screen.pixels;
    let even = |v: usize| v.is_multiple_of(2);
    if !even(nx) || !even(ny) || problem.fixed.iter().any(|&f| f) {
        return None;
    }
    if problem.init.iter().any(|g| g.blocker.iter().any(|&b| b)) {
        return None;
    }
    if scene.layers.iter().any(|l| {
        !even(l.cells[0]) || !even(l.cells[1]) || l.cells[0].min(l.cells[1]) / 2 < min_cells
    }) {
        return None;
    }
    let mut coarse = scene.clone();
    coarse.screen.pixels = [nx / 2, ny / 2];
    for l in &mut coarse.layers {
        l.cells = [l.cells[0] / 2, l.cells[1] / 2];
    }
    let coarse = Scene::new(coarse).ok()?;
    let half = |v: &[f64]| -> Vec<f64> {
        (0..ny / 2)
            .flat_map(|j| (0..nx / 2).map(move |i| (i, j)))
            .map(|(i, j)| {
                let at = |di: usize, dj: usize| v[(2 * j + dj) * nx + 2 * i + di];
                (at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1)) / 4.0
            })
            .collect()
    };
    Some(Problem {
        init: coarse.layers.iter().map(LayerGrid::open_for).collect(),
        fixed: vec![false; coarse.layers.len()],
        target: half(&problem.target),
        user_importance: problem.user_importance.as_deref().map(half),
        scene: coarse,
    })
}

/// Each coarse cell becomes the 2×2 fine cells that cover the same area.
fn upsample(g: &LayerGrid) -> LayerGrid {
    let mut fine = LayerGrid::open(g.cols * 2, g.rows * 2);
    for r in 0..fine.rows {
        for c in 0..fine.cols {
            fine.set(c, r, g.get(c / 2, r / 2));
        }
    }
    fine
}

enum Sweep {
    Stopped,
    Done { flips: usize },
}

/// A cell's exact ΔE with the (pixel, m) rays it was counted from.
type Counted = (f64, Vec<(u32, f64)>);

/// Cells whose rays are counted in parallel before being visited in order.
const SPECULATE: usize = 64;

/// Tile side in pixels of the change stamps.
const TILE: usize = 8;

/// Exact ΔE of every cell as last computed, and whether it is still valid: a cell's ΔE depends
/// only on the pixels of its footprint, so it stays exact until some flip touches a tile of it.
struct Cache {
    tiles_x: usize,
    /// Clock value of the last flip that touched each tile.
    stamp: Vec<u64>,
    clock: u64,
    /// Per layer offset into `delta` / `seen`.
    offset: Vec<usize>,
    delta: Vec<f64>,
    /// Clock value at which `delta` was computed (0: never).
    seen: Vec<u64>,
}

impl Cache {
    fn new(state: &Engine, layers: &[crate::grid::LayerGrid]) -> Cache {
        let [nx, ny] = state.pixels();
        let tiles_x = nx.div_ceil(TILE);
        let mut offset = vec![0];
        for g in layers {
            offset.push(offset.last().unwrap() + g.blocker.len());
        }
        let total = *offset.last().unwrap();
        Cache {
            tiles_x,
            stamp: vec![1; tiles_x * ny.div_ceil(TILE)],
            clock: 1,
            offset,
            delta: vec![0.0; total],
            seen: vec![0; total],
        }
    }

    fn tiles(&self, state: &Engine, k: usize, c: usize) -> (usize, usize, usize, usize) {
        let (i0, i1, j0, j1) = state.footprint_rect(k, c);
        (i0 / TILE, i1.div_ceil(TILE), j0 / TILE, j1.div_ceil(TILE))
    }

    /// The cached ΔE of the cell if no flip has touched its footprint since it was computed.
    fn get(&self, state: &Engine, k: usize, c: usize) -> Option<f64> {
        let x = self.offset[k] + c;
        let seen = self.seen[x];
        if seen == 0 {
            return None;
        }
        let (t0, t1, u0, u1) = self.tiles(state, k, c);
        for u in u0..u1 {
            let row = &self.stamp[u * self.tiles_x + t0..u * self.tiles_x + t1];
            if row.iter().any(|&s| s > seen) {
                return None;
            }
        }
        Some(self.delta[x])
    }

    fn put(&mut self, k: usize, c: usize, d: f64) {
        let x = self.offset[k] + c;
        self.delta[x] = d;
        self.seen[x] = self.clock;
    }

    /// Record that the cell flipped (its ΔE was `d`, so it is now −d).
    fn flipped(&mut self, state: &Engine, k: usize, c: usize, d: f64) {
        self.clock += 1;
        let (t0, t1, u0, u1) = self.tiles(state, k, c);
        for u in u0..u1 {
            self.stamp[u * self.tiles_x + t0..u * self.tiles_x + t1].fill(self.clock);
        }
        self.put(k, c, -d);
    }
}

/// One level's sweeps: its ΔE cache and the run's log.
struct Run<'a, 'b> {
    cache: Cache,
    log: &'a mut Log<'b>,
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
    /// How long the last level's engine took to build.
    build: Duration,
}

impl Log<'_> {
    fn should_stop(&self) -> bool {
        self.control.stop.load(Ordering::Relaxed)
            || self
                .control
                .time_limit
                .is_some_and(|t| self.start.elapsed() >= t)
    }

    /// The history gets one row per sweep (the first report after each completed sweep, plus
    /// the forced first and last), so it is the same for the same inputs whatever the clock or
    /// thread count (issue 15); only the progress callback is paced by the clock.
    fn report(&mut self, state: &Engine, force: bool) {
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
    fn descend(&mut self, state: &mut Engine, order: &mut [CellRef], rng: &mut Rng) -> bool {
        loop {
            shuffle(order, rng);
            let before = state.energy();
            match self.sweep(state, order, None, rng) {
                Sweep::Stopped => return false,
                Sweep::Done { flips: 0 } => return true,
                Sweep::Done { .. } => {}
            }
            if before - state.energy() < self.log.options.tolerance * before {
                return true;
            }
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

    /// One pass over `order`: flip each cell whose exact ΔE is negative, or, at temperature
    /// `tau`, with the Metropolis probability exp(−ΔE/τ).
    fn sweep(
        &mut self,
        state: &mut Engine,
        order: &[CellRef],
        tau: Option<f64>,
        rng: &mut Rng,
    ) -> Sweep {
        let mut flips = 0;
        for chunk in order.chunks(SPECULATE) {
            if self.log.should_stop() {
                return Sweep::Stopped;
            }
            self.log.report(state, false);
            // Count the rays of every cell whose cached ΔE is stale, in parallel against the
            // same state; a count stays usable while no flip touches that cell's footprint,
            // which the cache checks before each use.
            let stale: Vec<CellRef> = chunk
                .iter()
                .copied()
                .filter(|&(k, c)| self.cache.get(state, k, c).is_none())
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
                    Some(t) => d < 0.0 || rng.next_f64() < (-d / t).exp(),
                };
                let (d, flipped) = match self.cache.get(state, k, c) {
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
        self.log.iteration += 1;
        Sweep::Done { flips }
    }
}

/// Fisher–Yates shuffle driven by the run's seeded generator.
fn shuffle<T>(v: &mut [T], rng: &mut Rng) {
    for i in (1..v.len()).rev() {
        let j = rng.below(i + 1);
        v.swap(i, j);
    }
}
