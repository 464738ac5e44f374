//! The last step of post-processing: Metropolis annealing of every layer under the one-piece
//! constraint, then a constrained descent (issue 12).
//!
//! The greedy polish only looks where the joins and removals changed things, and only takes
//! flips that lower the error, so it stops in the first local minimum of the constrained
//! problem: the design the optimiser left, with the §4.3 repairs patched in. The optimiser's
//! own annealing never saw the constraint, so the repaired design is usually far from the
//! best one-piece design nearby. Here every cell of every layer is a candidate move when the
//! move keeps its layer one piece with the frame ([`pieces::can_fill`],
//! [`pieces::can_clear_exactly`]), each move's ΔE is exact ([`Engine::try_flip`]), and the
//! schedule is the optimiser's: the start temperature at which the mean acceptance of the
//! uphill moves is [`START_ACCEPTANCE`], geometric cooling to [`COOL_TO`] of it. Every state
//! visited is one piece per layer, so the best one seen, which is returned, is too.
//!
//! The work is bounded like the optimiser's levels: [`WORK`] / (cells × pixels) sweeps, at most
//! [`MAX_SWEEPS`], none under [`MIN_SWEEPS`], so it runs on `small`-sized designs and costs
//! nothing on large ones, whose repairs lose little anyway. The generator is seeded with a
//! constant, so the same design gives the same result. The sweeps look at the clock every
//! [`CLOCK_CELLS`] cells and stop once `late()` says the time limit is reached, keeping the best
//! design seen.

use super::{MIN_GAIN, pieces};
use crate::grid::LayerGrid;
use crate::optimize::exact::start_temperature;
use crate::render::Engine;
use crate::rng::Rng;

use rayon::prelude::*;

/// Annealing work, in cell visits × screen pixels (one visit's ray count grows with both):
/// 200 sweeps on `small` (3 072 cells, 64² pixels), 14 on `lego-lamp`, which are skipped.
pub const WORK: f64 = 2.5e9;
/// Fewest sweeps worth running; below, the annealing is skipped (on `lego-lamp` 47 sweeps
/// took 29 s under load and gained 0.02 dB, where the repairs cost nothing to begin with).
pub const MIN_SWEEPS: usize = 20;
/// Most sweeps (on `small`'s astronaut 60 sweeps left a 0.50 dB loss, 200 0.46 dB, 600 0.36 dB
/// in 3 times the time).
pub const MAX_SWEEPS: usize = 200;
/// Mean acceptance of the uphill moves at the start temperature.
pub const START_ACCEPTANCE: f64 = 0.3;
/// Last sweep's temperature as a fraction of the first.
pub const COOL_TO: f64 = 0.02;
/// Cells between two looks at the clock within a sweep.
pub const CLOCK_CELLS: usize = 256;
/// The seed of the moves' order and acceptance draws.
const SEED: u64 = 0x005e_ed0f_1ece;

/// What the constrained annealing did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AnnealReport {
    /// Metropolis sweeps run (0: skipped, the design was too large for [`WORK`]).
    pub sweeps: usize,
    /// Exact change of the squared error, start to end (≤ 0: the best state is kept).
    pub delta_e: f64,
}

fn allowed(g: &LayerGrid, i: usize) -> bool {
    if g.blocker[i] {
        pieces::can_clear_exactly(g, i)
    } else {
        pieces::can_fill(g, i)
    }
}

/// Anneal, then descend, keeping every layer one piece (the layers must be one piece each on
/// entry); returns to the best design seen. `order` lists the layers (from the lights down).
pub fn anneal(st: &mut Engine, order: &[usize], late: &dyn Fn() -> bool) -> AnnealReport {
    let mut cells: Vec<(usize, usize)> = order
        .iter()
        .flat_map(|&k| (0..st.layers()[k].blocker.len()).map(move |i| (k, i)))
        .collect();
    let [nx, ny] = st.pixels();
    let share = WORK / (cells.len().max(1) * nx * ny) as f64;
    if share < MIN_SWEEPS as f64 || late() {
        return AnnealReport::default();
    }
    let sweeps = (share as usize).min(MAX_SWEEPS);
    let start = st.energy();
    let uphill: Vec<f64> = {
        let shared: &Engine = st;
        cells
            .par_iter()
            .filter(|&&(k, i)| allowed(&shared.layers()[k], i))
            .map(|&(k, i)| shared.delta(k, i))
            .filter(|&d| d > MIN_GAIN)
            .collect()
    };
    let tau0 = start_temperature(&uphill, START_ACCEPTANCE);
    let mut rng = Rng::new(SEED);
    let mut best = (start, st.layers().to_vec());
    let mut run = 0;
    for s in 0..sweeps {
        if tau0 <= 0.0 || late() {
            break;
        }
        let tau = tau0 * COOL_TO.powf(s as f64 / (sweeps.max(2) - 1) as f64);
        shuffle(&mut cells, &mut rng);
        for (n, &(k, i)) in cells.iter().enumerate() {
            // A sweep of a large design is long next to a time limit: look at the clock.
            if n % CLOCK_CELLS == 0 && late() {
                break;
            }
            if !allowed(&st.layers()[k], i) {
                continue;
            }
            // A move that changes nothing (no open ray meets the cell) is no move.
            st.try_flip(k, i, |d| {
                d < -MIN_GAIN || (d > MIN_GAIN && rng.next_f64() < (-d / tau).exp())
            });
        }
        run += 1;
        if st.energy() < best.0 {
            best = (st.energy(), st.layers().to_vec());
        }
    }
    if st.energy() > best.0 {
        restore(st, &best.1);
    }
    // Descend to a local minimum of the constrained single flips (or until the clock).
    loop {
        if late() {
            break;
        }
        shuffle(&mut cells, &mut rng);
        let mut flips = 0;
        for (n, &(k, i)) in cells.iter().enumerate() {
            if n % CLOCK_CELLS == 0 && late() {
                break;
            }
            if allowed(&st.layers()[k], i) && st.try_flip(k, i, |d| d < -MIN_GAIN).1 {
                flips += 1;
            }
        }
        if flips == 0 {
            break;
        }
    }
    if st.energy() > best.0 {
        restore(st, &best.1);
    }
    // The flips are not "changes since the optimiser" for any later step.
    st.take_flips();
    AnnealReport {
        sweeps: run,
        delta_e: st.energy() - start,
    }
}

/// Set the cells that differ from `want` through the engine's exact update. The states in
/// between may not be one piece; the end state is.
fn restore(st: &mut Engine, want: &[LayerGrid]) {
    for (k, want) in want.iter().enumerate() {
        let (mut block, mut open) = (Vec::new(), Vec::new());
        for (c, (&have, &w)) in st.layers()[k].blocker.iter().zip(&want.blocker).enumerate() {
            if have != w {
                if w { block.push(c) } else { open.push(c) }
            }
        }
        for (cells, to_blocker) in [(block, true), (open, false)] {
            if !cells.is_empty() {
                st.set_cells(k, &cells, to_blocker);
            }
        }
    }
}

/// Fisher–Yates shuffle driven by the seeded generator.
fn shuffle<T>(v: &mut [T], rng: &mut Rng) {
    for i in (1..v.len()).rev() {
        let j = rng.below(i + 1);
        v.swap(i, j);
    }
}
