//! What `default` and `best` add past a level's first local minimum of single flips.
//!
//! **Annealing.** Metropolis sweeps over the exact ΔE of the built model (the same sweeps as
//! the descent, with the ΔE cache and the parallel ray counts, so they are as cheap as a sweep
//! that flips as much). The start temperature is solved for from the level's own ΔE at its
//! local minimum: the τ at which the mean acceptance `exp(−ΔE/τ)` of the uphill flips is
//! `start_acceptance` (`fine_acceptance` for a finest level that the work budget leaves
//! without sweeps and that takes `fine_sweeps` instead), so the schedule does not depend on
//! the picture's contrast or the scene's size. It cools geometrically to `cool_to` of that
//! over a number of sweeps fixed per level, never by the clock, so the same seed gives the
//! same design and log whatever the machine (the clock only cuts a run short).
//!
//! **Swap moves.** After the toggles converge, a blocker/portal pair flips together: each cell
//! with its right and lower neighbour in its layer and with the cell of the next layer on the
//! same ray from the centre of the lights (whose shadows overlap most). The pair is evaluated
//! exactly as two dependent flips: the first cell flips (its rays are not changed by its own
//! flip), the partners' ΔE are counted on that state, and the best pair that lowers the error
//! is kept; otherwise the first flip is undone with the same rays.
//!
//! **Reheats** (`best`, finest level): from the best design so far, anneal again from the
//! temperature solved for at that design, descend, swap, until the time limit.
//!
//! **Restarts and cluster moves** (off at every effort level: measured on `paper-fig10`, neither
//! gained, `docs/optimisers.md`): a restart flips a share of the finest level's best design and
//! descends again, keeping the better; a cluster move flips a cell together with a partner of
//! the same state, through the swap pass.

use super::{Cache, CellRef, Engine, ExactOptions, Run, Sweep};
use crate::grid::LayerGrid;
use crate::optimize::Problem;
use crate::rng::Rng;
use crate::scene::Scene;

use rayon::prelude::*;

/// What a level's search moves: the design, the visiting order, the seeded generator, and the
/// best design seen so far on this level (its energy and layers).
pub(super) struct Walk<'a> {
    pub(super) state: &'a mut Engine,
    pub(super) order: &'a mut [CellRef],
    pub(super) rng: &'a mut Rng,
    pub(super) best: &'a mut (f64, Vec<LayerGrid>),
}

/// Run one level's annealing, swaps and (with `reheat`) reheats, from a local minimum.
/// False when stopped first.
pub(super) fn level(
    run: &mut Run,
    problem: &Problem,
    mut walk: Walk,
    sweeps: usize,
    acceptance: f64,
    reheat: bool,
    coarse: bool,
) -> bool {
    let partners = Partners::new(&problem.scene, &problem.fixed, walk.state, run.log.options);
    // With a time limit a coarse level's annealing ends at its share of the limit, so that the
    // finer levels, where the picture is made, are reached in time (issue 12: on `lego-lamp`
    // under its panel model a 20 s run spent all of it annealing the 48² level).
    let until = (coarse.then_some(run.log.control.time_limit))
        .flatten()
        .map(|t| t.mul_f64(run.log.options.coarse_share));
    if !anneal(run, &mut walk, sweeps, acceptance, until) || !settle(run, &mut walk, &partners) {
        return false;
    }
    keep_best(walk.state, walk.best);
    let options = run.log.options;
    let mut cycle = 0;
    while reheat && (run.log.control.time_limit.is_some() || cycle < options.reheats) {
        if walk.state.energy() > walk.best.0 {
            restore(run, problem, walk.state, walk.best);
            // The ΔE the start temperature is solved from, counted on the restored design.
            if !run.descend(walk.state, walk.order, walk.rng) {
                return false;
            }
        }
        let sweeps = sweeps.max(options.reheat_sweeps);
        if !anneal(run, &mut walk, sweeps, acceptance, None) || !settle(run, &mut walk, &partners) {
            return false;
        }
        keep_best(walk.state, walk.best);
        cycle += 1;
    }
    if walk.state.energy() > walk.best.0 {
        // The best design was passed mid-annealing: return to it and descend from there, so
        // the level still ends at a local minimum of single flips.
        restore(run, problem, walk.state, walk.best);
        if !run.descend(walk.state, walk.order, walk.rng) {
            return false;
        }
        keep_best(walk.state, walk.best);
    }
    if !coarse {
        for _ in 0..options.restarts {
            if !restart(run, problem, &mut walk) {
                return false;
            }
        }
    }
    true
}

/// One restart from the best design: flip `restart_fraction` of the free cells (drawn by the
/// seed), descend, and keep the result when it is better; else return to the best design.
/// False when stopped first.
fn restart(run: &mut Run, problem: &Problem, walk: &mut Walk) -> bool {
    if walk.state.energy() > walk.best.0 {
        restore(run, problem, walk.state, walk.best);
    }
    let n = ((walk.order.len() as f64 * run.log.options.restart_fraction).round() as usize)
        .min(walk.order.len());
    let mut pick: Vec<CellRef> = walk.order.to_vec();
    pick.sort_unstable();
    super::shuffle(&mut pick, walk.rng);
    let layers = walk.state.layers().len();
    for k in 0..layers {
        let (mut block, mut open) = (Vec::new(), Vec::new());
        for &(_, c) in pick[..n].iter().filter(|x| x.0 == k) {
            if walk.state.layers()[k].blocker[c] {
                open.push(c)
            } else {
                block.push(c)
            }
        }
        for (cells, to_blocker) in [(block, true), (open, false)] {
            if !cells.is_empty() {
                walk.state.set_cells(k, &cells, to_blocker);
            }
        }
    }
    run.cache = Cache::new(walk.state, &problem.init);
    run.full = true;
    if !run.descend(walk.state, walk.order, walk.rng) {
        return false;
    }
    if walk.state.energy() < walk.best.0 {
        keep_best(walk.state, walk.best);
    } else {
        restore(run, problem, walk.state, walk.best);
    }
    true
}

/// Make `state` the best design so far: set the cells that differ, through the engine's own
/// exact update (as for any flip), and start a fresh ΔE cache, since the ΔE near them changed.
fn restore(run: &mut Run, problem: &Problem, state: &mut Engine, best: &(f64, Vec<LayerGrid>)) {
    for (k, want) in best.1.iter().enumerate() {
        let (mut block, mut open) = (Vec::new(), Vec::new());
        for (c, (&have, &w)) in state.layers()[k]
            .blocker
            .iter()
            .zip(&want.blocker)
            .enumerate()
        {
            if have != w {
                if w { block.push(c) } else { open.push(c) }
            }
        }
        for (cells, to_blocker) in [(block, true), (open, false)] {
            if !cells.is_empty() {
                state.set_cells(k, &cells, to_blocker);
            }
        }
    }
    debug_assert_eq!(state.layers(), &best.1[..]);
    run.cache = Cache::new(state, &problem.init);
}

fn keep_best(state: &Engine, best: &mut (f64, Vec<LayerGrid>)) {
    if state.energy() < best.0 {
        *best = (state.energy(), state.layers().to_vec());
    }
}

/// The temperature at which the mean Metropolis acceptance `exp(−d/τ)` over the uphill ΔE
/// `pos` (all > 0) is `a0` (0 when there are none). The mean grows with τ, so bisect on log τ.
pub(crate) fn start_temperature(pos: &[f64], a0: f64) -> f64 {
    if pos.is_empty() || a0 <= 0.0 {
        return 0.0;
    }
    let mean = |tau: f64| pos.iter().map(|&d| (-d / tau).exp()).sum::<f64>() / pos.len() as f64;
    let lo_hi = pos.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &d| {
        (lo.min(d), hi.max(d))
    });
    let (mut lo, mut hi) = ((lo_hi.0 * 1e-3).ln(), (lo_hi.1 * 1e3).ln());
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if mean(mid.exp()) < a0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0.5 * (lo + hi)).exp()
}

/// `sweeps` Metropolis sweeps from the start temperature of the current state, cooling
/// geometrically to `cool_to` of it; no sweep starts once the run's clock reaches `until`.
/// False when stopped first.
fn anneal(
    run: &mut Run,
    walk: &mut Walk,
    sweeps: usize,
    acceptance: f64,
    until: Option<std::time::Duration>,
) -> bool {
    let Walk {
        state,
        order,
        rng,
        best,
    } = walk;
    let options = run.log.options;
    let pos: Vec<f64> = order
        .iter()
        .filter_map(|&(k, c)| run.cache.get(state, k, c))
        .filter(|&d| d > 1e-12)
        .collect();
    let tau0 = start_temperature(&pos, acceptance);
    if tau0 <= 0.0 {
        return true;
    }
    for s in 0..sweeps {
        if until.is_some_and(|u| run.log.start.elapsed() >= u) {
            break;
        }
        let tau = tau0 * options.cool_to.powf(s as f64 / (sweeps.max(2) - 1) as f64);
        run.arrange(order, rng);
        run.full = false;
        if let Sweep::Stopped = run.sweep(state, order, Some(tau), rng) {
            return false;
        }
        keep_best(state, best);
    }
    true
}

/// Descend; then, with swaps on, swap passes each followed by a descent while they gain at
/// least the tolerance. False when stopped first.
fn settle(run: &mut Run, walk: &mut Walk, partners: &Partners) -> bool {
    let Walk {
        state, order, rng, ..
    } = walk;
    if !run.descend(state, order, rng) {
        return false;
    }
    if !run.log.options.swaps && !run.log.options.clusters {
        return true;
    }
    // A few rounds at most: each pass costs about two sweeps of ray counts.
    for _ in 0..4 {
        let before = state.energy();
        match swap_pass(run, state, order, rng, partners) {
            Sweep::Stopped => return false,
            Sweep::Done { flips: 0 } => return true,
            Sweep::Done { .. } => {}
        }
        if !run.descend(state, order, rng) {
            return false;
        }
        if before - state.energy() < run.log.options.tolerance * before {
            return true;
        }
    }
    true
}

/// Each free cell's swap partners: right and lower neighbour in its layer, and the cell of the
/// next layer on the ray from the centre of the lights through its centre; only free cells.
pub(super) struct Partners {
    cols: Vec<usize>,
    rows: Vec<usize>,
    free: Vec<bool>,
    /// Per layer k < last, per cell: the aligned cell of layer k + 1, if the ray meets it.
    below: Vec<Vec<Option<usize>>>,
    /// Which partners a move pairs: of the other state (swaps), of the same (clusters).
    swaps: bool,
    clusters: bool,
}

impl Partners {
    fn new(scene: &Scene, fixed: &[bool], state: &Engine, options: &ExactOptions) -> Partners {
        let lights = scene.light_positions();
        let n = lights.len().max(1) as f64;
        let centre = lights.iter().fold([0.0; 3], |a, l| {
            [a[0] + l[0] / n, a[1] + l[1] / n, a[2] + l[2] / n]
        });
        let layers = &scene.layers;
        let below = (0..layers.len().saturating_sub(1))
            .map(|k| {
                let (from, to) = (&layers[k], &layers[k + 1]);
                // The point at height z on the line from the light centre through x at z_from.
                let t = (centre[2] - to.z) / (centre[2] - from.z);
                (0..from.len())
                    .map(|cell| {
                        let [x, y] = from.cell_center(cell % from.cells[0], cell / from.cells[0]);
                        let px = centre[0] + (x - centre[0]) * t;
                        let py = centre[1] + (y - centre[1]) * t;
                        to.cell_at(px, py).map(|(c, r)| r * to.cells[0] + c)
                    })
                    .collect()
            })
            .collect();
        let k_count = layers.len();
        Partners {
            cols: (0..k_count).map(|k| state.layers()[k].cols).collect(),
            rows: (0..k_count).map(|k| state.layers()[k].rows).collect(),
            free: (0..k_count)
                .map(|k| !fixed.get(k).copied().unwrap_or(false))
                .collect(),
            below,
            swaps: options.swaps,
            clusters: options.clusters,
        }
    }

    /// The partners of `(k, cell)` that a move pairs it with, in a fixed order: those whose
    /// state differs from it (a swap; with `swaps`), those of its state (a cluster flipped
    /// together; with `clusters`).
    fn of(&self, state: &Engine, (k, cell): CellRef) -> Vec<CellRef> {
        let g = state.layers();
        let here = g[k].blocker[cell];
        let (c, r) = (cell % self.cols[k], cell / self.cols[k]);
        let mut out = Vec::with_capacity(3);
        if c + 1 < self.cols[k] {
            out.push((k, cell + 1));
        }
        if r + 1 < self.rows[k] {
            out.push((k, cell + self.cols[k]));
        }
        if let Some(b) = self.below.get(k).and_then(|v| v[cell])
            && self.free[k + 1]
        {
            out.push((k + 1, b));
        }
        out.retain(|&(q, x)| {
            if g[q].blocker[x] != here {
                self.swaps
            } else {
                self.clusters
            }
        });
        out
    }
}

/// One pass of swap moves over `order`. Each cell that has a partner of the other state flips
/// (rays counted in parallel ahead, used only while still valid, as in a sweep); its partners'
/// ΔE are counted on that state (in parallel: they share it); the pair with the lowest total
/// is kept when it lowers the error, else the first flip is undone with the same rays.
fn swap_pass(
    run: &mut Run,
    state: &mut Engine,
    order: &mut [CellRef],
    rng: &mut Rng,
    partners: &Partners,
) -> Sweep {
    run.arrange(order, rng);
    let (mut made, mut tried) = (0, 0);
    for chunk in run.chunks(order) {
        if run.log.should_stop() {
            return Sweep::Stopped;
        }
        run.log.report(state, false);
        let counted: Vec<(f64, Vec<(u32, f64)>)> = {
            let shared: &Engine = state;
            chunk.par_iter().map(|&(k, c)| shared.count(k, c)).collect()
        };
        for (&(k, c), cnt) in chunk.iter().zip(&counted) {
            run.cache.put(k, c, cnt.0);
        }
        for (&a, cnt) in chunk.iter().zip(counted) {
            let with = partners.of(state, a);
            if with.is_empty() {
                continue;
            }
            tried += with.len();
            // Still valid when no flip touched a's footprint since the chunk was counted.
            let (da, rays) = match run.cache.get(state, a.0, a.1) {
                Some(_) => cnt,
                None => state.count(a.0, a.1),
            };
            state.flip_counted(a.0, a.1, da, rays.clone());
            let pair: Vec<(f64, Vec<(u32, f64)>)> = {
                let shared: &Engine = state;
                with.par_iter().map(|&(k, c)| shared.count(k, c)).collect()
            };
            let pick = pair
                .into_iter()
                .zip(&with)
                .min_by(|x, y| x.0.0.total_cmp(&y.0.0));
            match pick {
                Some(((db, rb), &b)) if da + db < -1e-12 => {
                    state.flip_counted(b.0, b.1, db, rb);
                    run.cache.flipped(state, a.0, a.1, da);
                    run.cache.flipped(state, b.0, b.1, db);
                    run.log.flips += 2;
                    made += 1;
                }
                _ => {
                    // Undo: a's own flip left its rays unchanged, and its ΔE back is −da.
                    state.flip_counted(a.0, a.1, -da, rays);
                }
            }
        }
    }
    run.log.end_sweep(0.0, made, tried);
    Sweep::Done { flips: made }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn start_temperature_gives_the_asked_mean_acceptance() {
        let pos: Vec<f64> = (1..=500)
            .map(|i| (i as f64 * 0.37).powi(2) * 1e-3)
            .collect();
        for a0 in [0.01, 0.1, 0.5] {
            let tau = start_temperature(&pos, a0);
            let mean = pos.iter().map(|&d| (-d / tau).exp()).sum::<f64>() / pos.len() as f64;
            assert!((mean - a0).abs() < 1e-6 * a0.max(1e-3), "{a0}: {mean}");
        }
        assert_eq!(start_temperature(&[], 0.1), 0.0);
    }
}
