//! What post-processing asks of the physical state it edits: exact ΔE of single cells and of
//! sets of cells, the indecisive test, footprints and a log of flips. Two states give it: the
//! one physical [`Engine`] of a plain scene (one image against one target) and the
//! [`Lightings`] of a scene with light groups (every lighting's image, every channel, one
//! combined error), so the same search joins and removes pieces by the combined ΔE over every
//! lighting and channel without a second engine.

use crate::grid::LayerGrid;
use crate::metrics::{Metrics, ssim};
use crate::render::Engine;
use crate::render::lighting::Lightings;

/// The physical state post-processing works on (see the module documentation). Every ΔE is
/// the exact change of the state's (weighted) squared error.
pub trait Costs: Sync {
    fn layers(&self) -> &[LayerGrid];
    /// Screen pixels `[nx, ny]`.
    fn pixels(&self) -> [usize; 2];
    /// The half-open pixel rectangle every pixel the cell can shade lies in.
    fn footprint_rect(&self, k: usize, cell: usize) -> (usize, usize, usize, usize);
    /// Cell columns and rows whose ΔE can change when cell (c, r) of layer k flips.
    fn neighbourhood(&self, k: usize, c: usize, r: usize) -> ((usize, usize), (usize, usize));
    /// Exact ΔE of flipping one cell alone.
    fn delta(&self, k: usize, cell: usize) -> f64;
    /// Exact ΔE of setting one cell to `to_blocker` (0 when it already is).
    fn delta_to(&self, k: usize, cell: usize, to_blocker: bool) -> f64;
    /// Exact ΔE of setting every listed cell at once, leaving the state as it was.
    fn delta_set(&mut self, k: usize, cells: &[usize], to_blocker: bool) -> f64;
    /// Set every listed cell; returns the exact ΔE.
    fn set_cells(&mut self, k: usize, cells: &[usize], to_blocker: bool) -> f64;
    /// Set every listed (layer, cell) to `to_blocker` in one update of the state (the
    /// wind-down out of time: every layer's unsearched pieces at once).
    fn set_many(&mut self, cells: &[(usize, usize)], to_blocker: bool) {
        let mut by_layer: Vec<Vec<usize>> = vec![Vec::new(); self.layers().len()];
        for &(k, i) in cells {
            by_layer[k].push(i);
        }
        for (k, cells) in by_layer.iter().enumerate() {
            self.set_cells(k, cells, to_blocker);
        }
    }
    /// Whether a ray through the cell carries light past every layer of `sel`.
    fn reached_past(&self, k: usize, cell: usize, sel: &[usize]) -> bool;
    /// The cells flipped since the last call, as (layer, cell).
    fn take_flips(&mut self) -> Vec<(usize, usize)>;
    /// PSNR (dB), SSIM and unweighted squared error of the state against its target(s).
    fn quality(&self) -> (f64, f64, f64);
}

impl Costs for Engine {
    fn layers(&self) -> &[LayerGrid] {
        Engine::layers(self)
    }
    fn pixels(&self) -> [usize; 2] {
        Engine::pixels(self)
    }
    fn footprint_rect(&self, k: usize, cell: usize) -> (usize, usize, usize, usize) {
        Engine::footprint_rect(self, k, cell)
    }
    fn neighbourhood(&self, k: usize, c: usize, r: usize) -> ((usize, usize), (usize, usize)) {
        Engine::neighbourhood(self, k, c, r)
    }
    fn delta(&self, k: usize, cell: usize) -> f64 {
        Engine::delta(self, k, cell)
    }
    fn delta_to(&self, k: usize, cell: usize, to_blocker: bool) -> f64 {
        Engine::delta_to(self, k, cell, to_blocker)
    }
    fn delta_set(&mut self, k: usize, cells: &[usize], to_blocker: bool) -> f64 {
        Engine::delta_set(self, k, cells, to_blocker)
    }
    fn set_cells(&mut self, k: usize, cells: &[usize], to_blocker: bool) -> f64 {
        Engine::set_cells(self, k, cells, to_blocker)
    }
    /// One [`Engine::apply`] of the cells not yet in that state: each pixel of the union of
    /// their footprints is re-counted once (a layer's [`Engine::set_cells`] re-counts the
    /// bounding box of its cells under a printed build, the whole screen for pieces spread
    /// over a layer, and sums every cell's rays otherwise).
    fn set_many(&mut self, cells: &[(usize, usize)], to_blocker: bool) {
        let mut todo: Vec<(usize, usize)> = cells
            .iter()
            .copied()
            .filter(|&(k, i)| self.layers()[k].blocker[i] != to_blocker)
            .collect();
        todo.sort_unstable();
        todo.dedup();
        self.apply(&todo);
    }
    fn reached_past(&self, k: usize, cell: usize, sel: &[usize]) -> bool {
        Engine::reached_past(self, k, cell, sel)
    }
    fn take_flips(&mut self) -> Vec<(usize, usize)> {
        Engine::take_flips(self)
    }
    fn quality(&self) -> (f64, f64, f64) {
        let [w, h] = self.pixels();
        let m = Metrics::compare(&self.brightness(), self.target(), w, h);
        (m.psnr_db, m.ssim, m.energy)
    }
}

impl Costs for Lightings {
    fn layers(&self) -> &[LayerGrid] {
        Lightings::layers(self)
    }
    fn pixels(&self) -> [usize; 2] {
        Lightings::pixels(self)
    }
    fn footprint_rect(&self, k: usize, cell: usize) -> (usize, usize, usize, usize) {
        Lightings::footprint_rect(self, k, cell)
    }
    fn neighbourhood(&self, k: usize, c: usize, r: usize) -> ((usize, usize), (usize, usize)) {
        Lightings::neighbourhood(self, k, c, r)
    }
    fn delta(&self, k: usize, cell: usize) -> f64 {
        Lightings::delta(self, k, cell)
    }
    fn delta_to(&self, k: usize, cell: usize, to_blocker: bool) -> f64 {
        Lightings::delta_to(self, k, cell, to_blocker)
    }
    fn delta_set(&mut self, k: usize, cells: &[usize], to_blocker: bool) -> f64 {
        Lightings::delta_set(self, k, cells, to_blocker)
    }
    fn set_cells(&mut self, k: usize, cells: &[usize], to_blocker: bool) -> f64 {
        Lightings::set_cells(self, k, cells, to_blocker)
    }
    fn reached_past(&self, k: usize, cell: usize, sel: &[usize]) -> bool {
        Lightings::reached_past(self, k, cell, sel)
    }
    fn take_flips(&mut self) -> Vec<(usize, usize)> {
        Lightings::take_flips(self)
    }
    /// The PSNR of the squared error pooled over every lighting and channel (what the
    /// post-processing minimises), the mean SSIM over them and the pooled squared error.
    fn quality(&self) -> (f64, f64, f64) {
        let [w, h] = self.pixels();
        let (mut n, mut s) = (0usize, 0.0);
        for (image, target) in self.channel_images() {
            s += ssim(image, target, w, h);
            n += 1;
        }
        (self.psnr(), s / n.max(1) as f64, self.plain_energy())
    }
}
