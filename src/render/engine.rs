//! The one physical engine: the physical image of a set of layers under the scene's build
//! model, kept exact cell flip by cell flip, with the exact change of the (weighted) squared
//! error for any flip. Every stage uses it: [`crate::render::Renderer::physical`] (the full
//! image kernel), the exact optimiser (ΔE of single flips and batches), the paper method's
//! physical acceptance (image after a batch) and post-processing (ΔE of setting a set of cells,
//! the indecisive-cell test, footprints and neighbourhoods).
//!
//! **Model.** A ray (pixel, light) meets in each layer the cells of [`super::tables`]; a layer
//! blocks the ray when any of them is a blocker (or housing, when `outside` is blocked). The ray
//! carries `τ^n` of its light, n being the number of layers that block it (`τ = 0` for the ideal
//! plane and printed slabs, the film's blocker transmittance otherwise), and a pixel's value is
//! the sum over lights: brightness = value / L. With τ = 0 the value is the visible-light count,
//! as an exact integer in an `f64`.
//!
//! **Exact ΔE of one flip.** Flipping x in layer k toggles layer k's verdict only for rays that
//! meet x and no other blocker of layer k. Such a ray's value moves by `±(1 − τ)·τ^{n_other}`
//! (n_other = blocking layers besides k), so pixel p moves by `s·m_p/L` with
//! `m_p = (1 − τ)·Σ_rays τ^{n_other}` and `s = +1` for a blocker becoming a portal, and
//! `ΔE = Σ_p w[(R_p + s·m_p/L)² − R_p²]` over the footprint of x, R = I − T. Nothing outside
//! the footprint changes, so the incremental state equals a fresh build.
//!
//! **Fast paths.** Grid lights are evaluated 64 light columns to a word: per layer, sub-slab,
//! cell row and pixel column a word says which light columns see that row open through their
//! column span ([`grid_words`]), and a ray's openness in a layer is the AND of the words of the
//! rows its sub-slabs cover (one word for the ideal plane, so ideal layers keep today's speed).
//! With τ > 0 the number of blocking layers is counted bit-sliced, so film stays word-parallel.
//! Arbitrary point lights take a per-ray path on the same tables.
//!
//! **Gray cells (later).** A cell's transmittance is today "1 or τ"; a layer of gray cells would
//! keep one transmittance level per cell and the words of one bit plane per level (cells of
//! level q block in plane q), so a ray's value becomes the product over layers of the level it
//! meets, counted bit-sliced as the blocking layers are now; binary layers are the case of one
//! plane and keep this speed.
//!
//! **Why one long file.** Every flipping method keeps the same private invariants (the
//! openness words, the per-layer touch lists, the footprints and the image must agree after each
//! call); keeping the state and every method that changes it side by side lets a reader check
//! them together, and keeps those fields private to this file.

use rayon::prelude::*;

use super::tables::{Model, Span, Tables, Weights};
use crate::grid::LayerGrid;
use crate::scene::Scene;

/// One cell: (layer index, cell index = row·cols + col).
pub type CellRef = (usize, usize);

/// A cell row's entry in [`GridLayer::rt`]: (pixel row j, light row b, mask of the sub-slabs
/// whose span holds the row).
type RowRay = (u32, u32, u32);

/// Per-layer cell touch lists of the grid path.
#[derive(Debug, Clone)]
struct GridLayer {
    /// Word rows (sub-slab·(rows + 1) + row, `rows` = housing) per `j·nb + b`:
    /// `row_list[row_start[j·nb + b]..row_start[j·nb + b + 1]]`.
    row_start: Vec<u32>,
    row_list: Vec<u32>,
    /// Per cell column c, entries `ct_start[c]..ct_start[c + 1]`: pixel column `ct_i[e]` and,
    /// per sub-slab, the mask words of the light columns whose span there contains c.
    ct_start: Vec<usize>,
    ct_i: Vec<u32>,
    ct_mask: Vec<u64>,
    /// Per cell row r: `(pixel row j, light row b, mask of the sub-slabs whose span holds r)`,
    /// ascending in j then b.
    rt_start: Vec<usize>,
    rt: Vec<RowRay>,
    /// The same word rows merged across sub-slabs ([`merged_rows`]): a cell row that every
    /// sub-slab of the ray covers is one row of the all-sub-slab plane. Equal to `row_start` /
    /// `row_list` on single-cell models. The layer's verdict for a ray is the AND of these.
    mrow_start: Vec<u32>,
    mrow_list: Vec<u32>,
}

impl GridLayer {
    /// Cell (c, r)'s entries (`ct_start[c]..ct_start[c + 1]`) and its `(j, b, sub-slab mask)`
    /// rows, or `None` when no ray meets column c: the lookup both hot ΔE paths start with,
    /// written once. Always inlined, so those paths compile as they did with it written out.
    #[inline(always)]
    fn cell(&self, c: usize, r: usize) -> Option<(std::ops::Range<usize>, &[RowRay])> {
        let ents = self.ct_start[c]..self.ct_start[c + 1];
        if ents.is_empty() {
            return None;
        }
        Some((ents, &self.rt[self.rt_start[r]..self.rt_start[r + 1]]))
    }
}

#[derive(Debug, Clone)]
struct Grid {
    layers: Vec<GridLayer>,
    /// Openness words per layer, laid out as [`grid_words`]; for slab models followed by the
    /// all-sub-slab plane ([`append_all_plane`]), rows `slabs·(rows + 1) + ρ`.
    words: Vec<Vec<u64>>,
}

/// The physical image of a set of layers against a target, with the exact change of the error
/// for any flip. Build with [`Engine::new`]; change only through its flipping methods.
#[derive(Debug, Clone)]
pub struct Engine {
    t: Tables,
    nx: usize,
    ny: usize,
    lights: usize,
    target: Vec<f64>,
    weight: Option<Vec<f64>>,
    layers: Vec<LayerGrid>,
    offset: Vec<usize>,
    /// Per layer, per cell column / row: the half-open range of pixel columns / rows it shades.
    foot_i: Vec<Vec<(u32, u32)>>,
    foot_j: Vec<Vec<(u32, u32)>>,
    grid: Option<Grid>,
    /// τ^n for n = 0..=layers.
    pow: Vec<f64>,
    lit: Vec<f64>,
    resid: Vec<f64>,
    energy: f64,
    /// Pixels updated incrementally since the last full recompute (bounds float drift).
    updates: usize,
    /// (pixel, m) of the last cell evaluated by [`Engine::try_flip`].
    rays: Vec<(u32, f64)>,
    /// Every cell flipped since the log was last taken.
    flips: Vec<CellRef>,
}

/// Full recompute once incremental updates have touched this many screens' worth of pixels,
/// to bound float drift at a few per cent of extra work.
const REFRESH_SCREENS: usize = 16;
/// Pixels per parallel chunk; fixed so results do not depend on the thread count.
const CHUNK_PIXELS: usize = 512;

impl Engine {
    /// The engine of `layers` (one grid per scene layer) against `target` (one value per screen
    /// pixel) under the scene's build model. The error is `Σ_p w_p (I_p − T_p)²` with
    /// `w = weight` when given, else 1.
    pub fn new(
        scene: &Scene,
        layers: Vec<LayerGrid>,
        target: Vec<f64>,
        weight: Option<Vec<f64>>,
    ) -> Engine {
        Engine::with_tables(Tables::new(scene, Model::of(scene)), layers, target, weight)
    }

    /// The engine on given tables (any model, either path).
    pub fn with_tables(
        t: Tables,
        layers: Vec<LayerGrid>,
        target: Vec<f64>,
        weight: Option<Vec<f64>>,
    ) -> Engine {
        let (nx, ny) = (t.nx, t.ny);
        assert_eq!(layers.len(), t.layers.len(), "one grid per scene layer");
        for (g, l) in layers.iter().zip(&t.layers) {
            assert_eq!(
                [g.cols, g.rows],
                [l.cols, l.rows],
                "grid size matches its layer"
            );
        }
        assert_eq!(target.len(), nx * ny, "one target value per pixel");
        if let Some(w) = &weight {
            assert_eq!(w.len(), nx * ny, "one weight per pixel");
        }
        let mut offset = Vec::with_capacity(layers.len() + 1);
        let mut total = 0;
        for g in &layers {
            offset.push(total);
            total += g.cols * g.rows;
        }
        offset.push(total);
        let (foot_i, foot_j) = footprints(&t);
        let grid = t.grid.then(|| Grid {
            layers: (0..layers.len()).map(|k| grid_layer(&t, k)).collect(),
            words: (0..layers.len())
                .map(|k| {
                    let mut words = grid_words(&t, k, &layers[k]);
                    if !t.model.single_cell() {
                        append_all_plane(&t, layers[k].rows + 1, &mut words);
                    }
                    words
                })
                .collect(),
        });
        let pow = (0..=layers.len() as i32)
            .map(|n| t.model.tau.powi(n))
            .collect();
        let lights = t.na * if t.grid { t.nb } else { 1 };
        let mut e = Engine {
            t,
            nx,
            ny,
            lights,
            target,
            weight,
            layers,
            offset,
            foot_i,
            foot_j,
            grid,
            pow,
            lit: Vec::new(),
            resid: Vec::new(),
            energy: 0.0,
            updates: 0,
            rays: Vec::new(),
            flips: Vec::new(),
        };
        e.recompute();
        e
    }

    /// The current layers.
    pub fn layers(&self) -> &[LayerGrid] {
        &self.layers
    }

    /// Take the layers out.
    pub fn into_layers(self) -> Vec<LayerGrid> {
        self.layers
    }

    /// Light reaching each pixel in units of one unblocked light (the visible-light count when
    /// blockers pass nothing); under a light model the raw weighted sum of the rays, to be
    /// divided by [`Engine::scale`].
    pub fn lit(&self) -> &[f64] {
        &self.lit
    }

    /// The target the error is measured against.
    pub fn target(&self) -> &[f64] {
        &self.target
    }

    /// Number of ray lights: the point lights, or every emitter sample under a light model.
    pub fn light_count(&self) -> usize {
        self.lights
    }

    /// The divisor of brightness: brightness = [`Engine::lit`] / scale. The light count for
    /// ideal lights; under a light model the global maximum of the brightest image the set-up
    /// can make (no layers), so vignetting is part of the picture.
    pub fn scale(&self) -> f64 {
        self.t.scale
    }

    /// The brightest image the set-up can make (no layers), in the units of [`Engine::lit`].
    pub fn brightest(&self) -> Vec<f64> {
        self.t.brightest()
    }

    /// Physical brightness per pixel.
    pub fn brightness(&self) -> Vec<f64> {
        let l = self.t.scale;
        self.lit.iter().map(|&n| n / l).collect()
    }

    /// The weighted physical squared error `Σ w (I − T)²`.
    pub fn energy(&self) -> f64 {
        self.energy
    }

    /// The unweighted physical squared error `Σ (I − T)²`.
    pub fn plain_energy(&self) -> f64 {
        self.resid.iter().map(|r| r * r).sum()
    }

    /// PSNR in dB of the physical image against the target (unweighted).
    pub fn psnr(&self) -> f64 {
        let mse = self.plain_energy() / self.resid.len().max(1) as f64;
        if mse <= 1e-10 {
            99.0
        } else {
            (10.0 * (1.0 / mse).log10()).min(99.0)
        }
    }

    /// Screen pixels `[nx, ny]`.
    pub fn pixels(&self) -> [usize; 2] {
        [self.nx, self.ny]
    }

    /// Number of cells of layer k.
    pub fn cells(&self, k: usize) -> usize {
        self.offset[k + 1] - self.offset[k]
    }

    /// The pixel rectangle `(i0, i1, j0, j1)` (half-open) that contains every pixel the cell
    /// can shade: flipping it changes nothing outside, and its ΔE depends on nothing outside.
    pub fn footprint_rect(&self, k: usize, cell: usize) -> (usize, usize, usize, usize) {
        let cols = self.layers[k].cols;
        let (i0, i1) = self.foot_i[k][cell % cols];
        let (j0, j1) = self.foot_j[k][cell / cols];
        (i0 as usize, i1 as usize, j0 as usize, j1 as usize)
    }

    /// Cell columns and rows of layer k (half-open ranges) whose footprints overlap that of cell
    /// (c, r): the cells whose ΔE can change when (c, r) flips.
    pub fn neighbourhood(&self, k: usize, c: usize, r: usize) -> ((usize, usize), (usize, usize)) {
        (
            overlapping(&self.foot_i[k], self.foot_i[k][c]),
            overlapping(&self.foot_j[k], self.foot_j[k][r]),
        )
    }

    /// The cells flipped since the last call, as (layer, cell), in order.
    pub fn take_flips(&mut self) -> Vec<CellRef> {
        std::mem::take(&mut self.flips)
    }

    /// Exact change of [`Engine::energy`] if cell `cell` of layer `k` alone flips.
    pub fn delta(&self, k: usize, cell: usize) -> f64 {
        thread_local! {
            // The rays of the last cell looked at on this thread, reused so that the many
            // single-cell ΔE of post-processing's searches do not allocate.
            static RAYS: std::cell::RefCell<Vec<(u32, f64)>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        RAYS.with_borrow_mut(|rays| {
            self.cell_rays(k, cell, rays);
            self.delta_of_rays(k, cell, rays)
        })
    }

    /// [`Engine::delta`] of every cell, per layer.
    pub fn deltas_all(&self) -> Vec<Vec<f64>> {
        (0..self.layers.len())
            .map(|k| {
                (0..self.cells(k))
                    .into_par_iter()
                    .map(|c| self.delta(k, c))
                    .collect()
            })
            .collect()
    }

    /// Exact change of the energy if cell `cell` of layer k became a blocker (`to_blocker`) or
    /// a portal; 0 when it already is one.
    pub fn delta_to(&self, k: usize, cell: usize, to_blocker: bool) -> f64 {
        if self.layers[k].blocker[cell] == to_blocker {
            0.0
        } else {
            self.delta(k, cell)
        }
    }

    /// Flip one cell and update everything it touches.
    pub fn flip(&mut self, k: usize, cell: usize) {
        let mut rays = std::mem::take(&mut self.rays);
        self.cell_rays(k, cell, &mut rays);
        let d = self.delta_of_rays(k, cell, &rays);
        self.rays = rays;
        self.flip_with_rays(k, cell, d);
    }

    /// Compute the exact ΔE of flipping one cell from its own rays and flip it when
    /// `accept(ΔE)` says so. Returns ΔE and whether the cell flipped; the flip costs only the
    /// cell's footprint, reusing the rays just counted.
    pub fn try_flip(
        &mut self,
        k: usize,
        cell: usize,
        accept: impl FnOnce(f64) -> bool,
    ) -> (f64, bool) {
        let mut rays = std::mem::take(&mut self.rays);
        self.cell_rays(k, cell, &mut rays);
        let d = self.delta_of_rays(k, cell, &rays);
        self.rays = rays;
        if accept(d) {
            self.flip_with_rays(k, cell, d)
        } else {
            (d, false)
        }
    }

    /// The exact ΔE of flipping one cell and the rays it was counted from, without changing
    /// anything (safe to call from many threads). Pass the result to [`Engine::flip_counted`]
    /// while no other flip has touched the cell's footprint.
    pub fn count(&self, k: usize, cell: usize) -> (f64, Vec<(u32, f64)>) {
        let mut rays = Vec::new();
        self.cell_rays(k, cell, &mut rays);
        (self.delta_of_rays(k, cell, &rays), rays)
    }

    /// Flip a cell whose rays were counted by [`Engine::count`] on the current state.
    pub fn flip_counted(&mut self, k: usize, cell: usize, d: f64, rays: Vec<(u32, f64)>) {
        let old = std::mem::replace(&mut self.rays, rays);
        self.flip_with_rays(k, cell, d);
        self.rays = old;
    }

    /// Flip the cell using the rays in `self.rays` (counted on the current state).
    fn flip_with_rays(&mut self, k: usize, cell: usize, d: f64) -> (f64, bool) {
        let rays = std::mem::take(&mut self.rays);
        let s = if self.layers[k].blocker[cell] {
            1.0
        } else {
            -1.0
        };
        self.toggle(k, cell);
        let l = self.t.scale;
        for &(p, m) in &rays {
            let p = p as usize;
            self.lit[p] += s * m;
            self.resid[p] = self.lit[p] / l - self.target[p];
        }
        self.energy += d;
        self.updates += rays.len();
        if self.updates >= REFRESH_SCREENS * self.nx * self.ny {
            // Re-sum so the running values do not drift (film values are not integers).
            self.recompute();
        }
        self.rays = rays;
        (d, true)
    }

    /// ΔE of flipping the cell given its (pixel, m) rays.
    fn delta_of_rays(&self, k: usize, cell: usize, rays: &[(u32, f64)]) -> f64 {
        let l = self.t.scale;
        let s = if self.layers[k].blocker[cell] {
            1.0
        } else {
            -1.0
        };
        rays.iter()
            .map(|&(p, m)| {
                let p = p as usize;
                let d = s * m / l;
                self.w(p) * d * (2.0 * self.resid[p] + d)
            })
            .sum()
    }

    /// Flip every cell of `batch` (each at most once) and update exactly what they touch.
    pub fn apply(&mut self, batch: &[CellRef]) {
        if batch.is_empty() {
            return;
        }
        let pixels = self.footprint(batch);
        self.updates += pixels.len();
        for &(k, cell) in batch {
            self.toggle(k, cell);
        }
        if self.updates >= REFRESH_SCREENS * self.nx * self.ny {
            self.recompute();
            return;
        }
        let values = self.values_of(&pixels);
        let l = self.t.scale;
        let mut d_energy = 0.0;
        for (&p, v) in pixels.iter().zip(values) {
            let p = p as usize;
            let r = v / l - self.target[p];
            d_energy += self.w(p) * (r * r - self.resid[p] * self.resid[p]);
            self.lit[p] = v;
            self.resid[p] = r;
        }
        self.energy += d_energy;
    }

    /// Exact energy after flipping `batch`, leaving the state as it was.
    pub fn energy_if(&mut self, batch: &[CellRef]) -> f64 {
        if batch.is_empty() {
            return self.energy;
        }
        let pixels = self.footprint(batch);
        for &(k, cell) in batch {
            self.toggle(k, cell);
        }
        let values = self.values_of(&pixels);
        for &(k, cell) in batch {
            self.toggle(k, cell);
        }
        let l = self.t.scale;
        let d: f64 = pixels
            .iter()
            .zip(values)
            .map(|(&p, v)| {
                let p = p as usize;
                let r = v / l - self.target[p];
                self.w(p) * (r * r - self.resid[p] * self.resid[p])
            })
            .sum();
        self.energy + d
    }

    /// The change of each pixel's value if the cells of layer k in `todo` (distinct, each not
    /// yet in that state) became blockers (`to_blocker`) or portals: the pixel bounding box
    /// `(i0, j0, width)` and the changes inside it. When every ray meets one cell of a layer,
    /// the cells' rays are disjoint and their changes add; otherwise the pixels are
    /// re-evaluated with the cells set.
    fn set_change(
        &mut self,
        k: usize,
        todo: &[usize],
        to_blocker: bool,
    ) -> (usize, usize, usize, Vec<f64>) {
        let cols = self.layers[k].cols;
        let (mut i0, mut i1, mut j0, mut j1) = (u32::MAX, 0, u32::MAX, 0);
        for &cell in todo {
            let (fi, fj) = (self.foot_i[k][cell % cols], self.foot_j[k][cell / cols]);
            if fi.0 < fi.1 && fj.0 < fj.1 {
                i0 = i0.min(fi.0);
                i1 = i1.max(fi.1);
                j0 = j0.min(fj.0);
                j1 = j1.max(fj.1);
            }
        }
        if i0 >= i1 {
            return (0, 0, 0, Vec::new());
        }
        let (i0, j0) = (i0 as usize, j0 as usize);
        let w = i1 as usize - i0;
        let h = j1 as usize - j0;
        let mut d = vec![0.0; w * h];
        if self.t.model.single_cell() {
            let sign = if to_blocker { -1.0 } else { 1.0 };
            let mut rays = Vec::new();
            for &cell in todo {
                self.cell_rays(k, cell, &mut rays);
                for &(p, m) in &rays {
                    let (i, j) = (p as usize % self.nx, p as usize / self.nx);
                    d[(j - j0) * w + (i - i0)] += sign * m;
                }
            }
        } else {
            let nx = self.nx;
            let pixels: Vec<u32> = (j0..j0 + h)
                .flat_map(|j| (i0..i0 + w).map(move |i| (j * nx + i) as u32))
                .collect();
            for &cell in todo {
                self.toggle(k, cell);
            }
            let values = self.values_of(&pixels);
            for &cell in todo {
                self.toggle(k, cell);
            }
            for ((dv, &p), v) in d.iter_mut().zip(&pixels).zip(values) {
                *dv = v - self.lit[p as usize];
            }
        }
        (i0, j0, w, d)
    }

    /// ΔE of a rectangle of value changes, summed row by row.
    fn delta_of_change(&self, i0: usize, j0: usize, w: usize, d: &[f64]) -> f64 {
        let l = self.t.scale;
        let mut de = 0.0;
        if w == 0 {
            return de;
        }
        for (jj, drow) in d.chunks_exact(w).enumerate() {
            let base = (j0 + jj) * self.nx + i0;
            for (ii, &dn) in drow.iter().enumerate() {
                if dn != 0.0 {
                    let p = base + ii;
                    // ((n + dn)/L − t)² − (n/L − t)² = (dn/L)·(2(n/L − t) + dn/L)
                    let dv = dn / l;
                    de += self.w(p) * dv * (2.0 * self.resid[p] + dv);
                }
            }
        }
        de
    }

    /// The exact change of the energy if the cells of layer k listed in `cells` became blockers
    /// (`to_blocker`) or portals, all at once. Cells already in that state change nothing.
    pub fn delta_set(&mut self, k: usize, cells: &[usize], to_blocker: bool) -> f64 {
        let todo = pending(&self.layers[k], cells, to_blocker);
        let (i0, j0, w, d) = self.set_change(k, &todo, to_blocker);
        self.delta_of_change(i0, j0, w, &d)
    }

    /// Set the cells of layer k listed in `cells` to blockers (`to_blocker`) or portals and
    /// update the image; returns the exact change of the energy.
    pub fn set_cells(&mut self, k: usize, cells: &[usize], to_blocker: bool) -> f64 {
        let todo = pending(&self.layers[k], cells, to_blocker);
        let (i0, j0, w, d) = self.set_change(k, &todo, to_blocker);
        let de = self.delta_of_change(i0, j0, w, &d);
        for &cell in &todo {
            self.toggle(k, cell);
        }
        let l = self.t.scale;
        if w > 0 {
            for (jj, drow) in d.chunks_exact(w).enumerate() {
                let base = (j0 + jj) * self.nx + i0;
                for (ii, &dn) in drow.iter().enumerate() {
                    if dn != 0.0 {
                        let p = base + ii;
                        self.lit[p] += dn;
                        self.resid[p] = self.lit[p] / l - self.target[p];
                    }
                }
            }
        }
        self.energy += de;
        self.updates += w * d.len().checked_div(w).unwrap_or(0);
        if self.updates >= REFRESH_SCREENS * self.nx * self.ny {
            self.recompute();
        }
        de
    }

    /// Whether any ray through cell `cell` of layer k carries light past every layer in `sel`
    /// (and their housing). With blockers that pass light (film) every ray does. A cell no ray
    /// meets at all is never reached.
    pub fn reached_past(&self, k: usize, cell: usize, sel: &[usize]) -> bool {
        let sel: &[usize] = if self.t.model.tau > 0.0 { &[] } else { sel };
        let cols = self.layers[k].cols;
        let (c, r) = (cell % cols, cell / cols);
        match &self.grid {
            Some(g) => {
                let nw = self.t.words();
                let slabs = self.t.slabs();
                let lt = &g.layers[k];
                let rts = &lt.rt[lt.rt_start[r]..lt.rt_start[r + 1]];
                let ents = lt.ct_start[c]..lt.ct_start[c + 1];
                for &(j, b, smask) in rts {
                    let jb = j as usize * self.t.nb + b as usize;
                    for e in ents.clone() {
                        let i = lt.ct_i[e] as usize;
                        for w in 0..nw {
                            let mut v = touch_word(lt, e, slabs, nw, w, smask);
                            for &q in sel {
                                v &= own_word(&self.t, g, q, jb, i, w);
                            }
                            if v != 0 {
                                return true;
                            }
                        }
                    }
                }
                false
            }
            None => {
                let (i0, i1) = self.foot_i[k][c];
                let (j0, j1) = self.foot_j[k][r];
                for j in j0 as usize..j1 as usize {
                    for i in i0 as usize..i1 as usize {
                        for l in 0..self.lights {
                            if self.point_touches(k, c, r, i, j, l)
                                && sel
                                    .iter()
                                    .all(|&q| !self.point_blocked(q, i, j, l, usize::MAX))
                            {
                                return true;
                            }
                        }
                    }
                }
                false
            }
        }
    }

    /// Recompute the image and the energy from scratch.
    pub fn recompute(&mut self) {
        self.updates = 0;
        let all: Vec<usize> = (0..self.layers.len()).collect();
        let lit = match &self.grid {
            Some(g) => {
                let words: Vec<&[u64]> = g.words.iter().map(|w| w.as_slice()).collect();
                // The merged rows: the same AND in fewer words (the all-sub-slab plane).
                let lists: Vec<(&[u32], &[u32])> = g
                    .layers
                    .iter()
                    .map(|l| (l.mrow_start.as_slice(), l.mrow_list.as_slice()))
                    .collect();
                grid_image(&self.t, &lists, &words, &all)
            }
            None => point_image(&self.t, &self.layers, &all),
        };
        let l = self.t.scale;
        self.resid = lit
            .iter()
            .zip(&self.target)
            .map(|(&n, t)| n / l - t)
            .collect();
        self.lit = lit;
        self.energy = (0..self.resid.len())
            .map(|p| self.w(p) * self.resid[p] * self.resid[p])
            .sum();
    }

    #[inline]
    fn w(&self, p: usize) -> f64 {
        self.weight.as_ref().map_or(1.0, |w| w[p])
    }

    /// Sorted pixel indices inside the footprint of any cell of the batch.
    fn footprint(&self, batch: &[CellRef]) -> Vec<u32> {
        let mut mark = vec![false; self.nx * self.ny];
        for &(k, cell) in batch {
            let (i0, i1, j0, j1) = self.footprint_rect(k, cell);
            for j in j0..j1 {
                mark[j * self.nx + i0..j * self.nx + i1].fill(true);
            }
        }
        mark.iter()
            .enumerate()
            .filter(|(_, m)| **m)
            .map(|(p, _)| p as u32)
            .collect()
    }

    /// Values of the given pixels on the current state, in parallel over fixed chunks.
    fn values_of(&self, pixels: &[u32]) -> Vec<f64> {
        let one = |&p: &u32| {
            let p = p as usize;
            self.pixel_value(p % self.nx, p / self.nx)
        };
        if pixels.len() <= CHUNK_PIXELS {
            return pixels.iter().map(one).collect();
        }
        pixels
            .par_chunks(CHUNK_PIXELS)
            .flat_map_iter(|c| c.iter().map(one))
            .collect()
    }

    /// Flip the cell in the layer grid and, for grid lights, in the openness words.
    fn toggle(&mut self, k: usize, cell: usize) {
        self.layers[k].flip(cell);
        self.flips.push((k, cell));
        let Some(g) = &mut self.grid else { return };
        let t = &self.t;
        let lt = &g.layers[k];
        let layer = &self.layers[k];
        let (c, r) = (cell % layer.cols, cell / layer.cols);
        let (nx, nw, slabs) = (t.nx, t.words(), t.slabs());
        let rows1 = layer.rows + 1;
        let words = &mut g.words[k];
        let single = t.model.single_cell();
        let open = !layer.blocker[cell];
        for e in lt.ct_start[c]..lt.ct_start[c + 1] {
            let i = lt.ct_i[e] as usize;
            for s in 0..slabs {
                let base = ((s * rows1 + r) * nx + i) * nw;
                for w in 0..nw {
                    let mask = lt.ct_mask[(e * slabs + s) * nw + w];
                    if mask == 0 {
                        continue;
                    }
                    let word = &mut words[base + w];
                    if single {
                        if open {
                            *word |= mask;
                        } else {
                            *word &= !mask;
                        }
                    } else {
                        *word = recount_bits(t, k, layer, s, r, i, w, mask, *word, usize::MAX);
                    }
                }
            }
        }
        if single {
            return;
        }
        // The all-sub-slab plane of the cell's row, at every pixel column whose words changed.
        let all = slabs * rows1;
        for e in lt.ct_start[c]..lt.ct_start[c + 1] {
            let i = lt.ct_i[e] as usize;
            for w in 0..nw {
                let mut v = !0u64;
                for s in 0..slabs {
                    v &= words[((s * rows1 + r) * nx + i) * nw + w];
                }
                words[((all + r) * nx + i) * nw + w] = v;
            }
        }
    }

    /// Value of pixel (i, j) on the current state.
    fn pixel_value(&self, i: usize, j: usize) -> f64 {
        if self.t.weights.is_some() {
            return self.pixel_value_weighted(i, j);
        }
        match &self.grid {
            Some(g) => {
                let t = &self.t;
                let (nx, nb, nw, n) = (t.nx, t.nb, t.words(), self.layers.len());
                if t.model.tau == 0.0 && t.model.single_cell() {
                    // One word row per layer and light row: the plane's hot path.
                    let mut lit = 0u32;
                    for b in 0..nb {
                        let jb = j * nb + b;
                        for w in 0..nw {
                            let mut acc = !0u64;
                            for (l, words) in g.layers.iter().zip(&g.words) {
                                let row = l.row_list[l.row_start[jb] as usize] as usize;
                                acc &= words[(row * nx + i) * nw + w];
                            }
                            lit += acc.count_ones();
                        }
                    }
                    return lit as f64;
                }
                if t.model.tau == 0.0 {
                    let mut lit = 0u32;
                    for b in 0..nb {
                        let jb = j * nb + b;
                        for w in 0..nw {
                            let mut acc = !0u64;
                            for k in 0..n {
                                acc &= own_word(t, g, k, jb, i, w);
                            }
                            lit += acc.count_ones();
                        }
                    }
                    return lit as f64;
                }
                let mut counts = vec![0u32; n + 1];
                let mut cnt = vec![0u64; n + 1];
                for b in 0..nb {
                    let jb = j * nb + b;
                    for w in 0..nw {
                        cnt.fill(0);
                        cnt[0] = valid_bits(t.na, w);
                        for k in 0..n {
                            let o = own_word(t, g, k, jb, i, w);
                            for m in (1..=k + 1).rev() {
                                cnt[m] = (cnt[m] & o) | (cnt[m - 1] & !o);
                            }
                            cnt[0] &= o;
                        }
                        for m in 0..=n {
                            counts[m] += cnt[m].count_ones();
                        }
                    }
                }
                self.value_of_counts(&counts)
            }
            None => {
                let n = self.layers.len();
                let mut counts = vec![0u32; n + 1];
                for l in 0..self.lights {
                    let nblk = (0..n)
                        .filter(|&k| self.point_blocked(k, i, j, l, usize::MAX))
                        .count();
                    counts[nblk] += 1;
                }
                self.value_of_counts(&counts)
            }
        }
    }

    /// Σ_n counts[n]·τ^n (the visible-light count when τ = 0).
    fn value_of_counts(&self, counts: &[u32]) -> f64 {
        if self.t.model.tau == 0.0 {
            return counts[0] as f64;
        }
        counts
            .iter()
            .zip(&self.pow)
            .map(|(&c, &p)| c as f64 * p)
            .sum()
    }

    /// Point path: whether layer k blocks the ray (pixel (i, j), light l), cell `exclude` of
    /// layer k counting as a portal.
    fn point_blocked(&self, k: usize, i: usize, j: usize, l: usize, exclude: usize) -> bool {
        let t = &self.t;
        let lt = &t.layers[k];
        let g = &self.layers[k];
        let nl = self.lights;
        (0..t.slabs()).any(|s| {
            let (c0, c1) = lt.col[(s * t.nx + i) * nl + l];
            let (r0, r1) = lt.row[(s * t.ny + j) * nl + l];
            (r0..=r1).any(|r| (c0..=c1).any(|c| cell_blocks(g, t.outside_open, c, r, exclude)))
        })
    }

    /// Point path: whether the ray (pixel (i, j), light l) meets cell (c, r) of layer k.
    fn point_touches(&self, k: usize, c: usize, r: usize, i: usize, j: usize, l: usize) -> bool {
        let t = &self.t;
        let lt = &t.layers[k];
        let nl = self.lights;
        let (c, r) = (c as i32, r as i32);
        (0..t.slabs()).any(|s| {
            let (c0, c1) = lt.col[(s * t.nx + i) * nl + l];
            let (r0, r1) = lt.row[(s * t.ny + j) * nl + l];
            c0 <= c && c <= c1 && r0 <= r && r <= r1
        })
    }

    /// For one cell: every pixel p of its footprint with m_p > 0 (see the module doc).
    fn cell_rays(&self, k: usize, cell: usize, out: &mut Vec<(u32, f64)>) {
        out.clear();
        let cols = self.layers[k].cols;
        let (c, r) = (cell % cols, cell / cols);
        let blocker = self.layers[k].blocker[cell];
        if let (Some(wt), Some(g)) = (GridW::of(&self.t), &self.grid) {
            return self.grid_cell_rays(g, wt, k, c, r, blocker, out);
        }
        let n = self.layers.len();
        let tau = self.t.model.tau;
        let scale = 1.0 - tau;
        // Slot n counts rays with n blocking layers besides k (only slot 0 when τ = 0).
        let slots = if tau > 0.0 { n } else { 1 };
        let to_m = |acc: &[u32]| -> f64 {
            if tau == 0.0 {
                acc[0] as f64
            } else {
                scale
                    * acc
                        .iter()
                        .zip(&self.pow)
                        .map(|(&a, &p)| a as f64 * p)
                        .sum::<f64>()
            }
        };
        match &self.grid {
            Some(g) if self.t.model.single_cell() => {
                self.grid_cell_rays_plane(g, k, c, r, slots, &to_m, out)
            }
            // One layer with τ > 0 has one slot too, but its rays pass (1 − τ): the generic body.
            Some(g) if tau == 0.0 => self.grid_cell_rays_slab(g, k, c, r, blocker, out),
            Some(g) => self.grid_cell_rays(g, Unweighted, k, c, r, blocker, out),
            None => {
                let (i0, i1) = self.foot_i[k][c];
                let (j0, j1) = self.foot_j[k][r];
                // Ray weights of the light model (1 for ideal lights, summed as exact integers).
                let wt = point_weights(&self.t);
                let nl = self.lights;
                let mut acc = vec![0.0f64; slots];
                for j in j0 as usize..j1 as usize {
                    for i in i0 as usize..i1 as usize {
                        acc.fill(0.0);
                        let p = j * self.nx + i;
                        for l in 0..self.lights {
                            if !self.point_touches(k, c, r, i, j, l) {
                                continue;
                            }
                            let exclude = if blocker { cell } else { usize::MAX };
                            if self.point_blocked(k, i, j, l, exclude) {
                                continue;
                            }
                            let others = (0..n)
                                .filter(|&q| q != k && self.point_blocked(q, i, j, l, usize::MAX))
                                .count();
                            if others < slots {
                                acc[others] += wt.map_or(1.0, |w| w[p * nl + l]);
                            }
                        }
                        let m = if tau == 0.0 {
                            acc[0]
                        } else {
                            scale * acc.iter().zip(&self.pow).map(|(a, p)| a * p).sum::<f64>()
                        };
                        if m > 0.0 {
                            out.push(((j * self.nx + i) as u32, m));
                        }
                    }
                }
            }
        }
    }

    /// [`Engine::cell_rays`] for opaque zero-thickness planes, the hot path of the exact
    /// optimiser: a ray meets one cell per layer, so m is a popcount of the cell's light-column
    /// mask ANDed with the other layers' words, light row by light row.
    /// With τ > 0 (film) the other layers' blocking is counted bit-sliced per ray instead.
    #[allow(clippy::too_many_arguments)]
    fn grid_cell_rays_plane(
        &self,
        g: &Grid,
        k: usize,
        c: usize,
        r: usize,
        slots: usize,
        to_m: &dyn Fn(&[u32]) -> f64,
        out: &mut Vec<(u32, f64)>,
    ) {
        let t = &self.t;
        let (nx, nb, nw) = (t.nx, t.nb, t.words());
        let lt = &g.layers[k];
        let ents = lt.ct_start[c]..lt.ct_start[c + 1];
        let rts = &lt.rt[lt.rt_start[r]..lt.rt_start[r + 1]];
        let others: Vec<&[u64]> = (0..self.layers.len())
            .filter(|&q| q != k)
            .map(|q| g.words[q].as_slice())
            .collect();
        let n = self.layers.len();
        // Per distinct light row: its multiplicity, then the word-row start of each other layer.
        let mut base: Vec<usize> = Vec::with_capacity(16 * n);
        let mut acc3: Vec<u32> = Vec::new();
        let stride = n;
        let mut q = 0;
        while q < rts.len() {
            let j = rts[q].0 as usize;
            // Start of the other layers' word rows for each light row meeting cell row r;
            // consecutive light rows that meet the same rows everywhere are counted once, times
            // their number.
            base.clear();
            let mut rows_here = 0;
            while q < rts.len() && rts[q].0 as usize == j {
                let jb = j * nb + rts[q].1 as usize;
                let from = base.len();
                base.push(1);
                for (o, ol) in g.layers.iter().enumerate() {
                    if o != k {
                        base.push(ol.row_list[ol.row_start[jb] as usize] as usize * nx * nw);
                    }
                }
                let same = from >= stride
                    && (1..stride).all(|x| base[from - stride + x] == base[from + x]);
                if same {
                    base.truncate(from);
                    base[from - stride] += 1;
                }
                rows_here += 1;
                q += 1;
            }
            if slots > 1 {
                let mut acc = vec![0u32; slots];
                let mut cnt = vec![0u64; slots + 1];
                for e in ents.clone() {
                    let i = lt.ct_i[e] as usize;
                    acc.fill(0);
                    for w in 0..nw {
                        let mask = lt.ct_mask[e * nw + w];
                        let at = i * nw + w;
                        for bs in base.chunks_exact(stride) {
                            let n = bs[0] as u32;
                            cnt.fill(0);
                            cnt[0] = mask;
                            for (h, (words, &o)) in others.iter().zip(&bs[1..]).enumerate() {
                                let ow = words[o + at];
                                for m in (1..=h + 1).rev() {
                                    cnt[m] = (cnt[m] & ow) | (cnt[m - 1] & !ow);
                                }
                                cnt[0] &= ow;
                            }
                            for (a, c) in acc.iter_mut().zip(&cnt) {
                                *a += n * c.count_ones();
                            }
                        }
                    }
                    let m = to_m(&acc);
                    if m > 0.0 {
                        out.push(((j * nx + i) as u32, m));
                    }
                }
                continue;
            }
            if let ([w0, w1], 1) = (others.as_slice(), nw) {
                // Three layers and at most 64 light columns: the common case, kept tight.
                // Light row by light row over the pixel columns, so each pass reads two word
                // rows in order.
                let (is, masks) = (&lt.ct_i[ents.clone()], &lt.ct_mask[ents.clone()]);
                acc3.clear();
                acc3.resize(is.len(), 0);
                for bs in base.chunks_exact(3) {
                    let (n, r0, r1) =
                        (bs[0] as u32, &w0[bs[1]..bs[1] + nx], &w1[bs[2]..bs[2] + nx]);
                    for ((a, &i), &mask) in acc3.iter_mut().zip(is).zip(masks) {
                        let i = i as usize;
                        *a += n * (mask & r0[i] & r1[i]).count_ones();
                    }
                }
                for (&m, &i) in acc3.iter().zip(is) {
                    if m > 0 {
                        out.push(((j * nx + i as usize) as u32, to_m(&[m])));
                    }
                }
                continue;
            }
            for e in ents.clone() {
                let i = lt.ct_i[e] as usize;
                let mut m = 0u32;
                for w in 0..nw {
                    let mask = lt.ct_mask[e * nw + w];
                    let at = i * nw + w;
                    if others.is_empty() {
                        m += rows_here * mask.count_ones();
                        continue;
                    }
                    for bs in base.chunks_exact(stride) {
                        let mut v = mask;
                        for (words, &o) in others.iter().zip(&bs[1..]) {
                            v &= words[o + at];
                        }
                        m += bs[0] as u32 * v.count_ones();
                    }
                }
                if m > 0 {
                    out.push(((j * nx + i) as u32, to_m(&[m])));
                }
            }
        }
    }

    /// [`Engine::cell_rays`] for opaque slabs (printed layers), the exact optimiser's hot path
    /// with a printed build. A ray through the cell is counted when no other blocker of layer k
    /// and no blocker of another layer stops it: the AND of the cell's touch mask (the light
    /// columns whose span holds the cell in a sub-slab the ray's row span also holds it), the
    /// merged word rows of layer k (the cell's own row recounted without it when it is a
    /// blocker) and those of every other layer. Consecutive light rows of a pixel row that read
    /// the same rows with the same touch mask count the same rays, so they are counted once
    /// times their number; each group is then one pass over the cell's pixel columns
    /// ([`and_count`]). Never inlined, so that `cell_rays` (where the plane's path is inlined)
    /// compiles as it did without it.
    #[inline(never)]
    fn grid_cell_rays_slab(
        &self,
        g: &Grid,
        k: usize,
        c: usize,
        r: usize,
        blocker: bool,
        out: &mut Vec<(u32, f64)>,
    ) {
        let lt = &g.layers[k];
        let Some((ents, rts)) = lt.cell(c, r) else {
            return;
        };
        let t = &self.t;
        let (nx, nb, nw, slabs) = (t.nx, t.nb, t.words(), t.slabs());
        let n_e = ents.len();
        let is = &lt.ct_i[ents.clone()];
        let layer = &self.layers[k];
        let cell = r * layer.cols + c;
        let rows1 = layer.rows + 1;
        let len = nx * nw;
        let mut sc = SLAB_SCRATCH.with_borrow_mut(std::mem::take);
        // Touch masks per entry and word for each set of sub-slabs (`rt`'s mask) that the
        // cell's light rows hold its row in: a few distinct sets (contiguous runs of
        // sub-slabs), each computed once.
        let sets = &mut sc.sets;
        sets.clear();
        for &(_, _, sm) in rts {
            if !sets.contains(&sm) {
                sets.push(sm);
            }
        }
        let tm = &mut sc.tm;
        tm.clear();
        tm.resize(sets.len() * n_e * nw, 0);
        for (si, &sm) in sets.iter().enumerate() {
            for (x, e) in ents.clone().enumerate() {
                for w in 0..nw {
                    tm[(si * n_e + x) * nw + w] = touch_word(lt, e, slabs, nw, w, sm);
                }
            }
        }
        // For a blocker: its row's words with the cell taken out, per sub-slab and for the
        // all-sub-slab plane, laid out as whole rows (only the entries' columns are filled).
        let without = &mut sc.without;
        without.clear();
        if blocker {
            let words_k = &g.words[k];
            let v = &mut *without;
            v.resize((slabs + 1) * len, 0);
            for e in ents.clone() {
                let i = lt.ct_i[e] as usize;
                for w in 0..nw {
                    let mut all = !0u64;
                    for s in 0..slabs {
                        let m = lt.ct_mask[(e * slabs + s) * nw + w];
                        let word = words_k[((s * rows1 + r) * nx + i) * nw + w];
                        let x = recount_bits(t, k, layer, s, r, i, w, m, word, cell);
                        v[s * len + i * nw + w] = x;
                        all &= x;
                    }
                    v[slabs * len + i * nw + w] = all;
                }
            }
        }
        let (sets, tm, without) = (&sc.sets, &sc.tm, &sc.without);
        let rows_of = |q: usize, jb: usize| {
            let l = &g.layers[q];
            &l.mrow_list[l.mrow_start[jb] as usize..l.mrow_start[jb + 1] as usize]
        };
        // Whether light rows jb and jb2 read the same word rows in every layer (compared by
        // hand: the lists are one or two rows, too short for `memcmp`).
        let same_rows = |jb: usize, jb2: usize| {
            g.layers.iter().all(|l| {
                let (a, b) = (l.mrow_start[jb] as usize, l.mrow_start[jb2] as usize);
                let n = l.mrow_start[jb + 1] as usize - a;
                n == l.mrow_start[jb2 + 1] as usize - b
                    && (0..n).all(|x| l.mrow_list[a + x] == l.mrow_list[b + x])
            })
        };
        let (mut acc, mut tmp) = (std::mem::take(&mut sc.acc), std::mem::take(&mut sc.tmp));
        acc.resize(n_e, 0);
        tmp.resize(n_e * nw, 0);
        let mut rows: Vec<&[u64]> = Vec::new();
        // Whether the cell's pixel columns are one run (they are on paper-fig10, not on
        // lego-lamp's sparse lights), so that rows are read as slices.
        let dense = (is[n_e - 1] - is[0] + 1 == n_e as u32).then_some(is[0] as usize);
        // Count the rays of light row jb with touch mask sm, `mult` times.
        let mut count = |jb: usize, sm: u32, mult: u32, acc: &mut [u32]| {
            rows.clear();
            for (q, words) in g.words.iter().enumerate() {
                for &row in rows_of(q, jb) {
                    let row = row as usize;
                    let src = if q == k && blocker && row % rows1 == r {
                        &without[row / rows1 * len..][..len]
                    } else {
                        &words[row * len..][..len]
                    };
                    rows.push(src);
                }
            }
            let si = sets
                .iter()
                .position(|&x| x == sm)
                .expect("a set of the cell's rays");
            let tmk = &tm[si * n_e * nw..(si + 1) * n_e * nw];
            if let (1, Some(i0)) = (nw, dense) {
                // The cell's pixel columns are i0..i0 + n_e: every row is read as one slice.
                for src in rows.iter_mut() {
                    *src = &src[i0..i0 + n_e];
                }
                and_count(tmk, &rows, mult, acc, &mut tmp);
            } else if nw == 1 {
                tmp.copy_from_slice(tmk);
                for src in &rows {
                    for (v, &i) in tmp.iter_mut().zip(is) {
                        *v &= src[i as usize];
                    }
                }
                for (a, v) in acc.iter_mut().zip(&tmp) {
                    *a += mult * v.count_ones();
                }
            } else {
                tmp.copy_from_slice(tmk);
                for src in &rows {
                    for (vs, &i) in tmp.chunks_exact_mut(nw).zip(is) {
                        let i = i as usize;
                        for (v, s) in vs.iter_mut().zip(&src[i * nw..(i + 1) * nw]) {
                            *v &= *s;
                        }
                    }
                }
                for (a, vs) in acc.iter_mut().zip(tmp.chunks_exact(nw)) {
                    *a += mult * vs.iter().map(|v| v.count_ones()).sum::<u32>();
                }
            }
        };
        let mut q = 0;
        while q < rts.len() {
            let j = rts[q].0 as usize;
            acc.fill(0);
            // The current group: its first light row, touch mask and size.
            let mut group: Option<(usize, u32, u32)> = None;
            while q < rts.len() && rts[q].0 as usize == j {
                let (_, b, smask) = rts[q];
                q += 1;
                let (jb, sm) = (j * nb + b as usize, smask);
                match &mut group {
                    Some((jb0, sm0, n)) if *sm0 == sm && same_rows(*jb0, jb) => *n += 1,
                    _ => {
                        if let Some((jb0, sm0, n)) = group {
                            count(jb0, sm0, n, &mut acc);
                        }
                        group = Some((jb, sm, 1));
                    }
                }
            }
            if let Some((jb0, sm0, n)) = group {
                count(jb0, sm0, n, &mut acc);
            }
            for (&m, &i) in acc.iter().zip(is) {
                if m > 0 {
                    out.push(((j * nx + i as usize) as u32, m as f64));
                }
            }
        }
        (sc.acc, sc.tmp) = (acc, tmp);
        SLAB_SCRATCH.with_borrow_mut(|s| *s = sc);
    }
}

impl Engine {
    /// [`Engine::pixel_value`] under a light model: the weighted sum of the pixel's rays.
    fn pixel_value_weighted(&self, i: usize, j: usize) -> f64 {
        let n = self.layers.len();
        match (&self.grid, GridW::of(&self.t)) {
            (Some(g), Some(wt)) => weighted_pixel(&self.t, wt, &self.pow, n, i, j, |h, jb, w| {
                own_word(&self.t, g, h, jb, i, w)
            }),
            _ => {
                let wt = point_weights(&self.t).expect("a light model's ray weights");
                let p = j * self.nx + i;
                let nl = self.lights;
                (0..nl)
                    .map(|l| {
                        let nblk = (0..n)
                            .filter(|&k| self.point_blocked(k, i, j, l, usize::MAX))
                            .count();
                        wt[p * nl + l] * self.pow[nblk]
                    })
                    .sum()
            }
        }
    }

    /// [`Engine::cell_rays`] of the grid path counted by `rw` (see [`RayWeights`]): per ray
    /// meeting the cell, its weight when no other blocker of layer k stops it, times
    /// `τ^{n_other}`. The paths it serves: every build under a light model ([`GridW`]), and
    /// slabs whose blockers pass light under ideal lights ([`Unweighted`]: τ > 0 with several
    /// sub-slabs; no build makes this today, but the tables allow it), the other layers'
    /// blocking counted bit-sliced per ray, as on film planes. One body for both, so the
    /// counted and the weighted ΔE cannot drift apart; monomorphised, so the weighted hot path
    /// pays nothing for the unweighted case.
    #[allow(clippy::too_many_arguments)]
    fn grid_cell_rays<W: RayWeights>(
        &self,
        g: &Grid,
        rw: W,
        k: usize,
        c: usize,
        r: usize,
        blocker: bool,
        out: &mut Vec<(u32, f64)>,
    ) {
        let t = &self.t;
        let (nx, nb, nw, slabs) = (t.nx, t.nb, t.words(), t.slabs());
        let single = t.model.single_cell();
        let lt = &g.layers[k];
        let Some((ents, rts)) = lt.cell(c, r) else {
            return;
        };
        let n_e = ents.len();
        let others: Vec<usize> = (0..self.layers.len()).filter(|&q| q != k).collect();
        let tau = t.model.tau;
        let slots = if tau > 0.0 { self.layers.len() } else { 1 };
        let layer = &self.layers[k];
        let cell = r * layer.cols + c;
        let rows1 = layer.rows + 1;
        // For a blocker: the words of its row with the cell taken out, per (sub-slab, entry),
        // so that "no other blocker of layer k stops the ray" is an AND of words. A plane ray
        // meets only this cell of layer k, so there the layer is open once the cell is.
        let without: Vec<u64> = if blocker && !single {
            let mut v = vec![0u64; slabs * n_e * nw];
            for (x, e) in ents.clone().enumerate() {
                let i = lt.ct_i[e] as usize;
                for s in 0..slabs {
                    for w in 0..nw {
                        let m = lt.ct_mask[(e * slabs + s) * nw + w];
                        let word = g.words[k][((s * rows1 + r) * nx + i) * nw + w];
                        v[(s * n_e + x) * nw + w] =
                            recount_bits(t, k, layer, s, r, i, w, m, word, cell);
                    }
                }
            }
            v
        } else {
            Vec::new()
        };
        let mut acc = vec![0.0f64; n_e * slots];
        let mut cnt = vec![0u64; slots + 1];
        let mut kr: Vec<(usize, usize)> = Vec::new();
        let mut orows: Vec<&[u64]> = Vec::new();
        let words_k = g.words[k].as_slice();
        let mut q = 0;
        while q < rts.len() {
            let j = rts[q].0 as usize;
            acc.fill(0.0);
            while q < rts.len() && rts[q].0 as usize == j {
                let (_, b, smask) = rts[q];
                q += 1;
                let jb = j * nb + b as usize;
                // Layer k's word rows for this light row: (word offset, sub-slab when it is the
                // cell's own row of a blocker, whose words come from `without`).
                kr.clear();
                if !single {
                    own_rows(
                        lt,
                        jb,
                        rows1,
                        if blocker { r } else { usize::MAX },
                        nx * nw,
                        &mut kr,
                    );
                }
                if slots == 1 {
                    other_rows(t, g, &others, jb, &mut orows);
                }
                for (x, e) in ents.clone().enumerate() {
                    let i = lt.ct_i[e] as usize;
                    for w in 0..nw {
                        let tmask = touch_word(lt, e, slabs, nw, w, smask);
                        if tmask == 0 {
                            continue;
                        }
                        // Layer k's own verdict for the rays meeting the cell, the cell itself
                        // counting as a portal (only another blocker can stop them).
                        let mut kc = !0u64;
                        for &(off, s) in &kr {
                            kc &= if s != usize::MAX {
                                without[(s * n_e + x) * nw + w]
                            } else {
                                words_k[off + i * nw + w]
                            };
                        }
                        let base_v = tmask & kc;
                        if base_v == 0 {
                            continue;
                        }
                        let at = rw.at(jb, i, w);
                        if slots == 1 {
                            let mut v = base_v;
                            for o in &orows {
                                v &= o[i * nw + w];
                            }
                            acc[x] += W::weigh(at, v);
                        } else {
                            cnt.fill(0);
                            cnt[0] = base_v;
                            for (h, &o) in others.iter().enumerate() {
                                let ow = own_word(t, g, o, jb, i, w);
                                for m in (1..=h + 1).rev() {
                                    cnt[m] = (cnt[m] & ow) | (cnt[m - 1] & !ow);
                                }
                                cnt[0] &= ow;
                            }
                            for m in 0..slots {
                                acc[x * slots + m] += W::weigh(at, cnt[m]);
                            }
                        }
                    }
                }
            }
            for (x, e) in ents.clone().enumerate() {
                let a = &acc[x * slots..(x + 1) * slots];
                let m = if tau == 0.0 {
                    a[0]
                } else {
                    (1.0 - tau) * a.iter().zip(&self.pow).map(|(v, p)| v * p).sum::<f64>()
                };
                if m > 0.0 {
                    out.push(((j * nx + lt.ct_i[e] as usize) as u32, m));
                }
            }
        }
    }
}

/// The grid path's per-ray weights ([`Weights::Grid`]) as slices.
#[derive(Clone, Copy)]
struct GridW<'a> {
    row: &'a [u32],
    col: &'a [u32],
    value: &'a [f64],
    na: usize,
}

impl<'a> GridW<'a> {
    /// The grid weights of a light model, `None` for ideal lights or the point path.
    fn of(t: &'a Tables) -> Option<GridW<'a>> {
        match t.weights.as_deref() {
            Some(Weights::Grid { row, col, value }) => Some(GridW {
                row,
                col,
                value,
                na: t.na,
            }),
            _ => None,
        }
    }

    /// For light row `jb = j·nb + b`: its row of class weights, and the column classes of the
    /// light columns of word w at pixel column i.
    #[inline(always)]
    fn at(&self, jb: usize, i: usize, w: usize) -> (&'a [f64], &'a [u32]) {
        (
            &self.value[self.row[jb] as usize..],
            &self.col[i * self.na + w * 64..(i + 1) * self.na],
        )
    }
}

/// The cells of `cells` not yet in the state `to_blocker` in `layer`, each once, in order:
/// what setting a set of cells flips (an engine's, and every group engine's of
/// [`super::Lightings`]).
pub(super) fn pending(layer: &LayerGrid, cells: &[usize], to_blocker: bool) -> Vec<usize> {
    let mut todo: Vec<usize> = cells
        .iter()
        .copied()
        .filter(|&c| layer.blocker[c] != to_blocker)
        .collect();
    todo.sort_unstable();
    todo.dedup();
    todo
}

/// How [`Engine::grid_cell_rays`] counts a word of rays meeting a cell: by number (ideal
/// lights, [`Unweighted`]) or by the light model's per-ray weights ([`GridW`]).
trait RayWeights: Copy {
    /// What one word's weights need, looked up once per word (light row `jb`, pixel column
    /// `i`, word `w`) and shared by its bit-sliced counts.
    type At: Copy;
    fn at(&self, jb: usize, i: usize, w: usize) -> Self::At;
    /// The weight of the rays of the set bits of `word`.
    fn weigh(at: Self::At, word: u64) -> f64;
}

/// Every ray weighs 1: the sum is a popcount, an exact integer in an `f64`.
#[derive(Clone, Copy)]
struct Unweighted;

impl RayWeights for Unweighted {
    type At = ();
    #[inline(always)]
    fn at(&self, _: usize, _: usize, _: usize) {}
    #[inline(always)]
    fn weigh(_: (), word: u64) -> f64 {
        word.count_ones() as f64
    }
}

impl<'a> RayWeights for GridW<'a> {
    type At = (&'a [f64], &'a [u32]);
    #[inline(always)]
    fn at(&self, jb: usize, i: usize, w: usize) -> Self::At {
        GridW::at(self, jb, i, w)
    }
    #[inline(always)]
    fn weigh((vr, cls): Self::At, word: u64) -> f64 {
        weigh(word, vr, cls)
    }
}

/// The point path's per-ray weights (`p·L + l`), `None` for ideal lights or the grid path.
fn point_weights(t: &Tables) -> Option<&[f64]> {
    match t.weights.as_deref() {
        Some(Weights::Point(w)) => Some(w),
        _ => None,
    }
}

/// Σ of the weights of the set bits of `word`, in ascending bit order: bit a weighs
/// `vr[cls[a]]` (one light row's class weights, one word's column classes).
#[inline]
fn weigh(mut word: u64, vr: &[f64], cls: &[u32]) -> f64 {
    let mut s = 0.0;
    while word != 0 {
        s += vr[cls[word.trailing_zeros() as usize] as usize];
        word &= word - 1;
    }
    s
}

/// One pixel's weighted value on the grid path: Σ over rays of weight × τ^(blocking layers),
/// `word(h, jb, w)` giving layer h's (of n) openness word w for light row `jb = j·nb + b`.
#[allow(clippy::too_many_arguments)]
fn weighted_pixel(
    t: &Tables,
    wt: GridW,
    pow: &[f64],
    n: usize,
    i: usize,
    j: usize,
    word: impl Fn(usize, usize, usize) -> u64,
) -> f64 {
    let (na, nb, nw) = (t.na, t.nb, t.words());
    let tau = t.model.tau;
    let mut v = 0.0;
    let mut cnt = vec![0u64; n + 1];
    for b in 0..nb {
        let jb = j * nb + b;
        for w in 0..nw {
            let (vr, cls) = wt.at(jb, i, w);
            if tau == 0.0 {
                let mut acc = valid_bits(na, w);
                for h in 0..n {
                    acc &= word(h, jb, w);
                }
                v += weigh(acc, vr, cls);
            } else {
                cnt.fill(0);
                cnt[0] = valid_bits(na, w);
                for h in 0..n {
                    let o = word(h, jb, w);
                    for m in (1..=h + 1).rev() {
                        cnt[m] = (cnt[m] & o) | (cnt[m - 1] & !o);
                    }
                    cnt[0] &= o;
                }
                for (m, &c) in cnt.iter().enumerate() {
                    v += pow[m] * weigh(c, vr, cls);
                }
            }
        }
    }
    v
}

/// Scratch buffers of [`Engine::grid_cell_rays_slab`], one set per thread, so that the many
/// counts of a sweep do not allocate.
#[derive(Default)]
struct SlabScratch {
    sets: Vec<u32>,
    tm: Vec<u64>,
    without: Vec<u64>,
    acc: Vec<u32>,
    tmp: Vec<u64>,
}

thread_local! {
    static SLAB_SCRATCH: std::cell::RefCell<SlabScratch> = std::cell::RefCell::new(SlabScratch::default());
}

/// `acc[x] += mult · popcount(tm[x] & rows[0][x] & rows[1][x] & …)` over equal-length
/// slices: the inner loop of the slab ΔE. Three and four rows (most rays through 1.2 mm slabs
/// in three layers) are one fused pass; others go through `tmp`.
#[inline]
fn and_count(tm: &[u64], rows: &[&[u64]], mult: u32, acc: &mut [u32], tmp: &mut [u64]) {
    let n = tm.len();
    let acc = &mut acc[..n];
    match rows {
        [a, b, c] => {
            let (a, b, c) = (&a[..n], &b[..n], &c[..n]);
            for x in 0..n {
                acc[x] += mult * (tm[x] & a[x] & b[x] & c[x]).count_ones();
            }
        }
        [a, b, c, d] => {
            let (a, b, c, d) = (&a[..n], &b[..n], &c[..n], &d[..n]);
            for x in 0..n {
                acc[x] += mult * (tm[x] & a[x] & b[x] & c[x] & d[x]).count_ones();
            }
        }
        _ => {
            let tmp = &mut tmp[..n];
            tmp.copy_from_slice(tm);
            for src in rows {
                for (v, s) in tmp.iter_mut().zip(&src[..n]) {
                    *v &= *s;
                }
            }
            for (a, v) in acc.iter_mut().zip(tmp.iter()) {
                *a += mult * v.count_ones();
            }
        }
    }
}

/// Layer k's word rows for light row `jb` of a ray bundle meeting cell row `r`: per row its word
/// offset (`row · row_words`) and the sub-slab when it is the cell's own row (whose words come
/// from the cell's `without` words), `usize::MAX` otherwise. Shared by the counted and the
/// weighted single-flip ΔE.
#[inline(always)]
fn own_rows(
    lt: &GridLayer,
    jb: usize,
    rows1: usize,
    r: usize,
    row_words: usize,
    kr: &mut Vec<(usize, usize)>,
) {
    for &row in &lt.row_list[lt.row_start[jb] as usize..lt.row_start[jb + 1] as usize] {
        let row = row as usize;
        let s = if row % rows1 == r {
            row / rows1
        } else {
            usize::MAX
        };
        kr.push((row * row_words, s));
    }
}

/// The merged word rows (each `nx · words` long) of the layers in `others` for light row `jb`,
/// all in one list: a ray is open in every one of those layers iff it is open in all of these
/// rows. The weighted single-flip ΔE ANDs these: the words of every layer fit in L2 (about
/// 150 KB a layer on lego-lamp), where a per-ray verdict table would not (2.4 MB a layer).
#[inline(always)]
fn other_rows<'a>(t: &Tables, g: &'a Grid, others: &[usize], jb: usize, out: &mut Vec<&'a [u64]>) {
    let len = t.nx * t.words();
    out.clear();
    for &o in others {
        let ol = &g.layers[o];
        for &row in &ol.mrow_list[ol.mrow_start[jb] as usize..ol.mrow_start[jb + 1] as usize] {
            let off = row as usize * len;
            out.push(&g.words[o][off..off + len]);
        }
    }
}

/// Whether virtual or real cell (c, r) of a layer blocks, `exclude` counting as a portal.
#[inline]
fn cell_blocks(g: &LayerGrid, outside_open: bool, c: i32, r: i32, exclude: usize) -> bool {
    if c < 0 || r < 0 || c as usize >= g.cols || r as usize >= g.rows {
        !outside_open
    } else {
        let x = r as usize * g.cols + c as usize;
        x != exclude && g.blocker[x]
    }
}

/// Whether cell row `rho` (`rows` = housing) is open across the column span.
#[inline]
fn span_open(g: &LayerGrid, outside_open: bool, span: Span, rho: usize, exclude: usize) -> bool {
    if rho == g.rows {
        return outside_open;
    }
    (span.0..=span.1).all(|c| !cell_blocks(g, outside_open, c, rho as i32, exclude))
}

/// Word w of row (sub-slab s, cell row r, pixel column i) with the bits in `mask` recounted
/// from the layer (cell `exclude` counting as a portal) and the others kept from `word`.
#[allow(clippy::too_many_arguments)]
fn recount_bits(
    t: &Tables,
    k: usize,
    g: &LayerGrid,
    s: usize,
    r: usize,
    i: usize,
    w: usize,
    mask: u64,
    word: u64,
    exclude: usize,
) -> u64 {
    let lt = &t.layers[k];
    let na = t.na;
    let mut out = word & !mask;
    let mut bits = mask;
    while bits != 0 {
        let a = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        let span = lt.col[(s * t.nx + i) * na + w * 64 + a];
        if span_open(g, t.outside_open, span, r, exclude) {
            out |= 1u64 << a;
        }
    }
    out
}

/// Bits of word w that stand for real light columns.
#[inline]
fn valid_bits(na: usize, w: usize) -> u64 {
    let left = na - w * 64;
    if left >= 64 { !0 } else { (1u64 << left) - 1 }
}

/// Mask word w of the light columns of entry e whose ray meets the cell in a sub-slab of
/// `smask`.
#[inline]
fn touch_word(lt: &GridLayer, e: usize, slabs: usize, nw: usize, w: usize, smask: u32) -> u64 {
    if slabs == 1 {
        return lt.ct_mask[e * nw + w];
    }
    let mut v = 0;
    let mut s_bits = smask;
    while s_bits != 0 {
        let s = s_bits.trailing_zeros() as usize;
        s_bits &= s_bits - 1;
        v |= lt.ct_mask[(e * slabs + s) * nw + w];
    }
    v
}

/// Layer k's openness word w for light row `jb = j·nb + b` at pixel column i: the AND of its
/// merged word rows.
#[inline(always)]
fn own_word(t: &Tables, g: &Grid, k: usize, jb: usize, i: usize, w: usize) -> u64 {
    let lt = &g.layers[k];
    let (nx, nw) = (t.nx, t.words());
    let mut v = !0u64;
    for &row in &lt.mrow_list[lt.mrow_start[jb] as usize..lt.mrow_start[jb + 1] as usize] {
        v &= g.words[k][(row as usize * nx + i) * nw + w];
    }
    v
}

/// Append the all-sub-slab plane to a slab layer's words (`rows1` = cell rows + housing): per
/// cell row ρ, pixel column and word, the AND of the row's words over the sub-slabs. A ray
/// whose every sub-slab covers row ρ reads this one word instead of one per sub-slab; on
/// 1.2 mm slabs that is most rows of most rays.
fn append_all_plane(t: &Tables, rows1: usize, words: &mut Vec<u64>) {
    let plane = rows1 * t.nx * t.words();
    let mut all = words[..plane].to_vec();
    for s in 1..t.slabs() {
        for (a, w) in all.iter_mut().zip(&words[s * plane..(s + 1) * plane]) {
            *a &= *w;
        }
    }
    words.extend(all);
}

/// The word rows of [`row_lists`] merged across sub-slabs, per light row: a cell row ρ that
/// every sub-slab covers becomes the one row `slabs·rows1 + ρ` of the all-sub-slab plane, the
/// others stay as they are. The AND over the list is the same; it has fewer words.
fn merged_rows(slabs: usize, rows1: usize, start: &[u32], list: &[u32]) -> (Vec<u32>, Vec<u32>) {
    assert!(slabs <= 32, "sub-slab masks are 32 bits");
    let full = if slabs == 32 {
        u32::MAX
    } else {
        (1u32 << slabs) - 1
    };
    let rows1 = rows1 as u32;
    let mut mstart = Vec::with_capacity(start.len());
    let mut mlist = Vec::with_capacity(list.len());
    let mut marks: Vec<(u32, u32)> = Vec::new();
    mstart.push(0);
    for jb in 0..start.len() - 1 {
        marks.clear();
        for &row in &list[start[jb] as usize..start[jb + 1] as usize] {
            let (s, rho) = (row / rows1, row % rows1);
            match marks.iter_mut().find(|m| m.0 == rho) {
                Some(m) => m.1 |= 1 << s,
                None => marks.push((rho, 1 << s)),
            }
        }
        for &(rho, sm) in &marks {
            if sm == full {
                mlist.push(slabs as u32 * rows1 + rho);
            } else {
                mlist.extend(
                    (0..slabs as u32)
                        .filter(|s| sm >> s & 1 == 1)
                        .map(|s| s * rows1 + rho),
                );
            }
        }
        mstart.push(mlist.len() as u32);
    }
    (mstart, mlist)
}

/// Openness words of layer k: entry `((s·(rows + 1) + ρ)·nx + i)·words + w` has bit a%64 of
/// word a/64 set when, in sub-slab s, the ray from light column a to pixel column i sees cell
/// row ρ open across its whole column span (`ρ = rows`: the housing beyond the grid's rows).
pub fn grid_words(t: &Tables, k: usize, grid: &LayerGrid) -> Vec<u64> {
    let lt = &t.layers[k];
    let (nx, na, nw) = (t.nx, t.na, t.words());
    let rows1 = grid.rows + 1;
    let mut out = vec![0u64; t.slabs() * rows1 * nx * nw];
    let single = t.model.single_cell();
    out.par_chunks_mut(nx * nw)
        .enumerate()
        .for_each(|(sr, chunk)| {
            let (s, rho) = (sr / rows1, sr % rows1);
            // Blockers of row ρ before each column, for the slab path's span test.
            let mut prefix = vec![0u32; grid.cols + 1];
            if !single && rho < grid.rows {
                for c in 0..grid.cols {
                    prefix[c + 1] = prefix[c] + grid.blocker[rho * grid.cols + c] as u32;
                }
            }
            for i in 0..nx {
                let spans = &lt.col[(s * nx + i) * na..(s * nx + i + 1) * na];
                let dst = &mut chunk[i * nw..(i + 1) * nw];
                if single {
                    // One cell per ray: its openness (or the housing's) directly.
                    let row = &grid.blocker[rho.min(grid.rows - 1) * grid.cols..][..grid.cols];
                    for (a, &(c, _)) in spans.iter().enumerate() {
                        let open = if rho == grid.rows || c < 0 {
                            t.outside_open
                        } else {
                            !row[c as usize]
                        };
                        if open {
                            dst[a / 64] |= 1u64 << (a % 64);
                        }
                    }
                    continue;
                }
                for (a, &(c0, c1)) in spans.iter().enumerate() {
                    // Open when the span holds no blocker (prefix counts) and no closed housing.
                    let housing = c0 < 0 || c1 >= grid.cols as i32 || rho == grid.rows;
                    let open = if housing && !t.outside_open {
                        false
                    } else if rho == grid.rows {
                        true
                    } else {
                        let (lo, hi) = (c0.max(0) as usize, (c1 + 1).min(grid.cols as i32));
                        hi as usize <= lo || prefix[hi as usize] == prefix[lo]
                    };
                    if open {
                        dst[a / 64] |= 1u64 << (a % 64);
                    }
                }
            }
        });
    out
}

/// Word rows of layer k per light row `j·nb + b`: start offsets and the flat list.
pub fn row_lists(t: &Tables, k: usize) -> (Vec<u32>, Vec<u32>) {
    let lt = &t.layers[k];
    let (ny, nb) = (t.ny, t.nb);
    let rows = lt.rows as i32;
    let rows1 = lt.rows as u32 + 1;
    let mut start = Vec::with_capacity(ny * nb + 1);
    let mut list = Vec::new();
    start.push(0);
    for jb in 0..ny * nb {
        for s in 0..t.slabs() {
            let (r0, r1) = lt.row[s * ny * nb + jb];
            let base = s as u32 * rows1;
            if r0 < 0 || r1 >= rows {
                list.push(base + rows as u32);
            }
            for r in r0.max(0)..=r1.min(rows - 1) {
                list.push(base + r as u32);
            }
        }
        start.push(list.len() as u32);
    }
    (start, list)
}

fn grid_layer(t: &Tables, k: usize) -> GridLayer {
    let lt = &t.layers[k];
    let (nx, ny, na, nb, nw, slabs) = (t.nx, t.ny, t.na, t.nb, t.words(), t.slabs());
    let (row_start, row_list) = row_lists(t, k);
    // Column side: per cell column, per pixel column, per sub-slab, the light-column masks.
    let mut per_col: Vec<Vec<(u32, Vec<u64>)>> = vec![Vec::new(); lt.cols];
    for i in 0..nx {
        let mut here: Vec<(usize, Vec<u64>)> = Vec::new();
        for s in 0..slabs {
            for a in 0..na {
                let (c0, c1) = lt.col[(s * nx + i) * na + a];
                for c in c0.max(0)..=c1.min(lt.cols as i32 - 1) {
                    let c = c as usize;
                    let pos = match here.iter().position(|(x, _)| *x == c) {
                        Some(p) => p,
                        None => {
                            here.push((c, vec![0u64; slabs * nw]));
                            here.len() - 1
                        }
                    };
                    here[pos].1[s * nw + a / 64] |= 1u64 << (a % 64);
                }
            }
        }
        for (c, m) in here {
            per_col[c].push((i as u32, m));
        }
    }
    let mut ct_start = vec![0];
    let mut ct_i = Vec::new();
    let mut ct_mask = Vec::new();
    for entries in per_col {
        for (i, m) in entries {
            ct_i.push(i);
            ct_mask.extend(m);
        }
        ct_start.push(ct_i.len());
    }
    // Row side: per cell row, the (j, b) whose span holds it in some sub-slab.
    let mut per_row: Vec<Vec<(u32, u32, u32)>> = vec![Vec::new(); lt.rows];
    for j in 0..ny {
        for b in 0..nb {
            let mut marks: Vec<(usize, u32)> = Vec::new();
            for s in 0..slabs {
                let (r0, r1) = lt.row[(s * ny + j) * nb + b];
                for r in r0.max(0)..=r1.min(lt.rows as i32 - 1) {
                    let r = r as usize;
                    match marks.iter_mut().find(|(x, _)| *x == r) {
                        Some(m) => m.1 |= 1 << s,
                        None => marks.push((r, 1 << s)),
                    }
                }
            }
            for (r, sm) in marks {
                per_row[r].push((j as u32, b as u32, sm));
            }
        }
    }
    let mut rt_start = vec![0];
    let mut rt = Vec::new();
    for entries in per_row {
        rt.extend(entries);
        rt_start.push(rt.len());
    }
    let (mrow_start, mrow_list) = if t.model.single_cell() {
        (row_start.clone(), row_list.clone())
    } else {
        merged_rows(slabs, lt.rows + 1, &row_start, &row_list)
    };
    GridLayer {
        mrow_start,
        mrow_list,
        row_start,
        row_list,
        ct_start,
        ct_i,
        ct_mask,
        rt_start,
        rt,
    }
}

/// Per layer, per cell column / row: the half-open pixel range whose rays meet it.
type Footprints = (Vec<Vec<(u32, u32)>>, Vec<Vec<(u32, u32)>>);

fn footprints(t: &Tables) -> Footprints {
    let axis = |spans: &[Span], screen: usize, per: usize, cells: usize| {
        let mut out = vec![(u32::MAX, 0u32); cells];
        for (x, &(c0, c1)) in spans.iter().enumerate() {
            let u = (x / per) % screen;
            for c in c0.max(0)..=c1.min(cells as i32 - 1) {
                let e = &mut out[c as usize];
                e.0 = e.0.min(u as u32);
                e.1 = e.1.max(u as u32 + 1);
            }
        }
        for e in &mut out {
            if e.0 == u32::MAX {
                *e = (0, 0);
            }
        }
        out
    };
    let nb = if t.grid { t.nb } else { t.na };
    let fi = t
        .layers
        .iter()
        .map(|l| axis(&l.col, t.nx, t.na, l.cols))
        .collect();
    let fj = t
        .layers
        .iter()
        .map(|l| axis(&l.row, t.ny, nb, l.rows))
        .collect();
    (fi, fj)
}

/// The indices whose (half-open) range in `ranges` overlaps `r`, as one half-open range
/// (footprints grow with the cell index, so the overlapping cells are contiguous).
fn overlapping(ranges: &[(u32, u32)], r: (u32, u32)) -> (usize, usize) {
    let (mut lo, mut hi) = (usize::MAX, 0);
    if r.0 >= r.1 {
        return (0, 0);
    }
    for (n, q) in ranges.iter().enumerate() {
        if q.0 < q.1 && q.0 < r.1 && r.0 < q.1 {
            lo = lo.min(n);
            hi = hi.max(n + 1);
        }
    }
    if lo == usize::MAX { (0, 0) } else { (lo, hi) }
}

/// The full image kernel of the grid path: per pixel, Σ over lights of τ^(blocking layers)
/// among the layers in `active`, given each layer's openness words and row lists.
pub fn grid_image(
    t: &Tables,
    lists: &[(&[u32], &[u32])],
    words: &[&[u64]],
    active: &[usize],
) -> Vec<f64> {
    let (nx, ny, nb, nw) = (t.nx, t.ny, t.nb, t.words());
    let lights = (t.na * t.nb) as f64;
    let tau = t.model.tau;
    if let Some(wt) = GridW::of(t) {
        if active.is_empty() {
            return t.brightest();
        }
        let n = active.len();
        let pow: Vec<f64> = (0..=n as i32).map(|m| tau.powi(m)).collect();
        let mut lit = vec![0.0; nx * ny];
        lit.par_chunks_mut(nx).enumerate().for_each(|(j, out)| {
            for (i, o) in out.iter_mut().enumerate() {
                *o = weighted_pixel(t, wt, &pow, n, i, j, |h, jb, w| {
                    let (start, list) = lists[active[h]];
                    let mut v = !0u64;
                    for &row in &list[start[jb] as usize..start[jb + 1] as usize] {
                        v &= words[active[h]][(row as usize * nx + i) * nw + w];
                    }
                    v
                });
            }
        });
        return lit;
    }
    let mut lit = vec![0.0; nx * ny];
    if active.is_empty() {
        lit.fill(lights);
        return lit;
    }
    let n = active.len();
    let pow: Vec<f64> = (0..=n as i32).map(|m| tau.powi(m)).collect();
    lit.par_chunks_mut(nx).enumerate().for_each(|(j, out)| {
        let row_words =
            |k: usize, row: u32| &words[k][row as usize * nx * nw..(row as usize + 1) * nx * nw];
        if tau == 0.0 {
            // Lit = open in every row of every layer: one AND over all of them.
            let mut acc = vec![0u64; nx * nw];
            let mut counts = vec![0u32; nx];
            for b in 0..nb {
                let jb = j * nb + b;
                let mut first = true;
                for &k in active {
                    let (start, list) = lists[k];
                    for &row in &list[start[jb] as usize..start[jb + 1] as usize] {
                        let src = row_words(k, row);
                        if first {
                            acc.copy_from_slice(src);
                            first = false;
                        } else {
                            for (a, s) in acc.iter_mut().zip(src) {
                                *a &= *s;
                            }
                        }
                    }
                }
                if nw == 1 {
                    for (o, a) in counts.iter_mut().zip(&acc) {
                        *o += a.count_ones();
                    }
                } else {
                    for (i, o) in counts.iter_mut().enumerate() {
                        *o += acc[i * nw..(i + 1) * nw]
                            .iter()
                            .map(|w| w.count_ones())
                            .sum::<u32>();
                    }
                }
            }
            for (o, &c) in out.iter_mut().zip(&counts) {
                *o = c as f64;
            }
            return;
        }
        // Film: count the blocking layers of every ray bit-sliced, cnt[m·X + x] (X = nx·words)
        // holding the rays of word x blocked by exactly m layers so far. One plane per count
        // (not the counts of one word side by side) so that each update is a straight loop
        // over the row's words, which the compiler vectorises.
        let slots = n + 1;
        let len = nx * nw;
        let mut own = vec![0u64; len];
        let mut cnt = vec![0u64; len * slots];
        let mut counts = vec![0u32; nx * slots];
        let valid: Vec<u64> = (0..len).map(|x| valid_bits(t.na, x % nw)).collect();
        for b in 0..nb {
            let jb = j * nb + b;
            cnt[..len].copy_from_slice(&valid);
            cnt[len..].fill(0);
            for (h, &k) in active.iter().enumerate() {
                let (start, list) = lists[k];
                let rows = &list[start[jb] as usize..start[jb + 1] as usize];
                let layer_words: &[u64] = if rows.len() == 1 {
                    row_words(k, rows[0])
                } else {
                    own.copy_from_slice(row_words(k, rows[0]));
                    for &row in &rows[1..] {
                        for (d, s) in own.iter_mut().zip(row_words(k, row)) {
                            *d &= *s;
                        }
                    }
                    &own
                };
                for m in (1..=h + 1).rev() {
                    let (lo, hi) = cnt.split_at_mut(m * len);
                    let prev = &lo[(m - 1) * len..];
                    for ((c, &p), &o) in hi[..len].iter_mut().zip(prev).zip(layer_words) {
                        *c = (*c & o) | (p & !o);
                    }
                }
                for (c, &o) in cnt[..len].iter_mut().zip(layer_words) {
                    *c &= o;
                }
            }
            for (m, plane) in cnt.chunks_exact(len).enumerate() {
                let out = &mut counts[m * nx..(m + 1) * nx];
                if nw == 1 {
                    for (o, w) in out.iter_mut().zip(plane) {
                        *o += w.count_ones();
                    }
                } else {
                    for (o, ws) in out.iter_mut().zip(plane.chunks_exact(nw)) {
                        *o += ws.iter().map(|w| w.count_ones()).sum::<u32>();
                    }
                }
            }
        }
        for (i, o) in out.iter_mut().enumerate() {
            *o = (0..slots)
                .map(|m| counts[m * nx + i])
                .zip(&pow)
                .map(|(c, &p)| c as f64 * p)
                .sum();
        }
    });
    lit
}

/// The full image kernel of the point path (see [`grid_image`]).
pub fn point_image(t: &Tables, layers: &[LayerGrid], active: &[usize]) -> Vec<f64> {
    let (nx, ny, nl) = (t.nx, t.ny, t.na);
    let tau = t.model.tau;
    let n = active.len();
    let pow: Vec<f64> = (0..=n as i32).map(|m| tau.powi(m)).collect();
    let wt = point_weights(t);
    let mut lit = vec![0.0; nx * ny];
    lit.par_chunks_mut(nx).enumerate().for_each(|(j, out)| {
        let mut counts = vec![0u32; n + 1];
        for (i, o) in out.iter_mut().enumerate() {
            counts.fill(0);
            let mut weighted = 0.0;
            for l in 0..nl {
                let mut blocked = 0;
                for &k in active {
                    let lt = &t.layers[k];
                    let g = &layers[k];
                    let hit = (0..t.slabs()).any(|s| {
                        let (c0, c1) = lt.col[(s * nx + i) * nl + l];
                        let (r0, r1) = lt.row[(s * ny + j) * nl + l];
                        (r0..=r1).any(|r| {
                            (c0..=c1).any(|c| cell_blocks(g, t.outside_open, c, r, usize::MAX))
                        })
                    });
                    if hit {
                        blocked += 1;
                        if tau == 0.0 {
                            break;
                        }
                    }
                }
                counts[blocked] += 1;
                if let Some(w) = wt {
                    weighted += w[(j * nx + i) * nl + l] * pow[blocked];
                }
            }
            *o = if wt.is_some() {
                weighted
            } else if tau == 0.0 {
                counts[0] as f64
            } else {
                counts.iter().zip(&pow).map(|(&c, &p)| c as f64 * p).sum()
            };
        }
    });
    lit
}
