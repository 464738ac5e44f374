//! A colouring of cells by footprint, so that the cells counted in parallel ahead of a sweep
//! do not invalidate each other.
//!
//! A sweep counts the rays of the next cells in parallel against one state and uses each count
//! only while no flip has touched that cell's footprint. In a random order a flip early in a
//! chunk spoils the counts of the later cells whose footprints overlap it (on `paper-fig10` a
//! top-layer footprint spans a large part of the screen), which are then recounted one by one.
//! Cells of one layer whose columns differ by a multiple of W and rows by a multiple of H (W, H
//! the widest overlap ranges of [`Engine::neighbourhood`]) have disjoint footprints, so a chunk
//! drawn from one such class stays valid whatever flips in it. The order of a sweep is a seeded
//! shuffle, grouped class by class in a seeded order of classes: the same for any thread count.

use super::{CellRef, Engine};
use crate::rng::Rng;

/// Per layer: column and row periods of the colouring, and the layer's columns.
pub(super) struct Colouring {
    period: Vec<(usize, usize)>,
    cols: Vec<usize>,
    /// First class index of each layer.
    first: Vec<usize>,
}

impl Colouring {
    pub(super) fn new(state: &Engine) -> Colouring {
        let layers = state.layers();
        let mut period = Vec::new();
        let mut first = vec![0];
        for (k, g) in layers.iter().enumerate() {
            let (cr, rr) = (g.cols / 2, g.rows / 2);
            // The widest overlap range along one axis: columns on the middle row, rows on the
            // middle column.
            let widest = |n: usize, span: &dyn Fn(usize) -> (usize, usize)| {
                (0..n)
                    .map(|i| {
                        let (lo, hi) = span(i);
                        hi - lo
                    })
                    .max()
                    .unwrap_or(1)
                    .max(1)
            };
            let w = widest(g.cols, &|c| state.neighbourhood(k, c, rr).0);
            let h = widest(g.rows, &|r| state.neighbourhood(k, cr, r).1);
            period.push((w, h));
            first.push(first.last().unwrap() + w * h);
        }
        Colouring {
            period,
            cols: layers.iter().map(|g| g.cols).collect(),
            first,
        }
    }

    /// The class of a cell: cells of one class have pairwise disjoint footprints.
    pub(super) fn class(&self, (k, cell): CellRef) -> usize {
        let (w, h) = self.period[k];
        let (c, r) = (cell % self.cols[k], cell / self.cols[k]);
        self.first[k] + (r % h) * w + c % w
    }

    /// Shuffle `order` (already shuffled by the caller) into class groups, classes in a seeded
    /// random order, the cells of a class keeping their shuffled order.
    pub(super) fn arrange(&self, order: &mut [CellRef], rng: &mut Rng) {
        let n = *self.first.last().unwrap();
        let mut rank: Vec<usize> = (0..n).collect();
        super::shuffle(&mut rank, rng);
        order.sort_by_key(|&x| rank[self.class(x)]);
    }
}
