//! The ΔE cache of the exact optimiser: a cell's exact single-flip ΔE depends only on the pixels
//! of its footprint, so once counted it stays exact until some flip touches one of those pixels.
//! Flips stamp the 8 × 8-pixel tiles they touch with a clock value; a cached ΔE is valid while
//! every tile of its footprint is older than it.

use crate::render::Engine;

/// Tile side in pixels of the change stamps.
const TILE: usize = 8;

/// Exact ΔE of every cell as last computed, and whether it is still valid.
pub(super) struct Cache {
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
    pub(super) fn new(state: &Engine, layers: &[crate::grid::LayerGrid]) -> Cache {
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
    pub(super) fn get(&self, state: &Engine, k: usize, c: usize) -> Option<f64> {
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

    /// The cell's last counted ΔE, valid or not (None: never counted).
    pub(super) fn last(&self, k: usize, c: usize) -> Option<f64> {
        let x = self.offset[k] + c;
        (self.seen[x] != 0).then_some(self.delta[x])
    }

    pub(super) fn put(&mut self, k: usize, c: usize, d: f64) {
        let x = self.offset[k] + c;
        self.delta[x] = d;
        self.seen[x] = self.clock;
    }

    /// Record that the cell flipped (its ΔE was `d`, so it is now −d).
    pub(super) fn flipped(&mut self, state: &Engine, k: usize, c: usize, d: f64) {
        self.clock += 1;
        let (t0, t1, u0, u1) = self.tiles(state, k, c);
        for u in u0..u1 {
            self.stamp[u * self.tiles_x + t0..u * self.tiles_x + t1].fill(self.clock);
        }
        self.put(k, c, -d);
    }
}
