//! The exact ΔE engine: for every cell, the exact change of the (weighted) physical squared
//! error if that one cell flips, kept up to date incrementally as batches of cells flip.
//!
//! Flipping cell x of layer k changes the brightness of pixel p by `s·m_xp/L`, where `m_xp` is
//! the number of lights whose ray to p crosses x and is open in every *other* layer, and
//! `s = −1` when x is a portal (it becomes a blocker) or `+1` when it is a blocker. With
//! `R = I − T` and pixel weight `w`, the change of `E = Σ w R²` is
//! `ΔE_x = Σ_p w[(R_p + s·m_xp/L)² − R_p²] = 2s·A_x/L + B_x/L²`, with `A_x = Σ_p w R_p m_xp` and
//! `B_x = Σ_p w m_xp²`. Neither A nor B depends on x's own state, so the engine stores them per
//! cell. Every term belongs to one pixel, so after a batch flips, only the pixels inside the
//! flipped cells' footprints change their terms: the engine subtracts their old terms, flips,
//! and adds their new ones. Nothing else changes, so the result equals a full recompute.
//!
//! Grid lights use the separable tables of [`crate::render::GridMaps`] and the bit-packed
//! openness of [`crate::render::open_words`] (64 light columns to a word): for a pixel and a
//! light row, the AND of the other layers' words is the set of open rays, and a popcount with
//! the mask of light columns that cross one cell column gives m. Arbitrary point lights take a
//! general per-ray path with the same results.

use rayon::prelude::*;

use crate::grid::LayerGrid;
use crate::render::{grid_maps, open_words};
use crate::scene::{Lights, Outside, Scene, crossing};

/// One cell: (layer index, cell index = row·cols + col).
pub type CellRef = (usize, usize);

/// Per-cell run tables of one layer for grid lights.
#[derive(Debug, Clone)]
struct GridLayer {
    cols: usize,
    /// `col_start[i]..col_start[i+1]`: runs of light columns that cross one cell column,
    /// seen from pixel column i (cells ascending).
    col_start: Vec<usize>,
    col_cell: Vec<u32>,
    /// `words` mask words per run.
    col_mask: Vec<u64>,
    /// `row_start[j]..row_start[j+1]`: runs (cell row, first light row, end light row).
    row_start: Vec<usize>,
    row_run: Vec<(u32, u32, u32)>,
    /// Row of the openness table per `j·nb + b` (`rows` = beyond the grid).
    row_of: Vec<u32>,
    /// Per cell column c: every (pixel column i, run index) whose run crosses c.
    runs_of_col: Vec<Vec<(u32, u32)>>,
    /// Per cell row r: every (pixel row j, first light row, end light row) that crosses r.
    runs_of_row: Vec<Vec<(u32, u32, u32)>>,
}

#[derive(Debug, Clone)]
struct GridGeo {
    nb: usize,
    words: usize,
    layers: Vec<GridLayer>,
    /// Openness words per layer, laid out as [`open_words`].
    open: Vec<Vec<u64>>,
}

#[derive(Debug, Clone)]
struct PointGeo {
    lights: usize,
    /// Per layer: cell column per `i·L + l`, cell row per `j·L + l`, −1 beyond the grid.
    col: Vec<Vec<i32>>,
    row: Vec<Vec<i32>>,
}

#[derive(Debug, Clone)]
enum Geo {
    Grid(GridGeo),
    Points(PointGeo),
}

/// The physical image of a set of layers against a target, with the exact single-flip change of
/// the error for every cell. Build with [`PhysicalState::new`]; change only through
/// [`PhysicalState::flip`] and [`PhysicalState::apply`].
#[derive(Debug, Clone)]
pub struct PhysicalState {
    nx: usize,
    ny: usize,
    lights: usize,
    outside_open: bool,
    target: Vec<f64>,
    weight: Option<Vec<f64>>,
    layers: Vec<LayerGrid>,
    /// Offset of each layer's cells in `a` and `b`.
    offset: Vec<usize>,
    /// Per layer, per cell column / row: the half-open range of pixel columns / rows it shades.
    foot_i: Vec<Vec<(u32, u32)>>,
    foot_j: Vec<Vec<(u32, u32)>>,
    geo: Geo,
    lit: Vec<u32>,
    resid: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    energy: f64,
    /// Pixels updated incrementally since the last full recompute (bounds float drift).
    updates: usize,
    /// Whether A and B are kept (else every ΔE is computed on demand from the cell's rays).
    terms: bool,
    /// (pixel, m) of the last cell evaluated by [`PhysicalState::try_flip`].
    rays: Vec<(u32, u32)>,
}

/// Pixels handled by one accumulation chunk; fixed so results do not depend on the thread count.
const CHUNK_PIXELS: usize = 512;
/// Full recompute of A and B once incremental updates have touched this many screens' worth
/// of pixels, to bound float drift at a few per cent of extra work.
const REFRESH_SCREENS: usize = 16;

impl PhysicalState {
    /// The state of `layers` (one grid per scene layer) against `target` (one value per screen
    /// pixel). The error is `Σ_p w_p (I_p − T_p)²` with `w = weight` when given, else 1.
    pub fn new(
        scene: &Scene,
        layers: Vec<LayerGrid>,
        target: Vec<f64>,
        weight: Option<Vec<f64>>,
    ) -> PhysicalState {
        PhysicalState::build(scene, layers, target, weight, true)
    }

    /// Like [`PhysicalState::new`] but without the per-cell A/B tables: every ΔE is computed on
    /// demand from the cell's own rays (cheap for one cell, and flips then cost only their
    /// footprint). The choice for sequential sweeps that look at one cell at a time.
    pub fn new_on_demand(
        scene: &Scene,
        layers: Vec<LayerGrid>,
        target: Vec<f64>,
        weight: Option<Vec<f64>>,
    ) -> PhysicalState {
        PhysicalState::build(scene, layers, target, weight, false)
    }

    fn build(
        scene: &Scene,
        layers: Vec<LayerGrid>,
        target: Vec<f64>,
        weight: Option<Vec<f64>>,
        terms: bool,
    ) -> PhysicalState {
        let [nx, ny] = scene.screen.pixels;
        assert_eq!(layers.len(), scene.layers.len(), "one grid per scene layer");
        for (g, l) in layers.iter().zip(&scene.layers) {
            assert_eq!([g.cols, g.rows], l.cells, "grid size matches its layer");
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

        let (geo, foot_i, foot_j) = match &scene.lights {
            Lights::Grid(_) => build_grid(scene, &layers),
            Lights::Points(_) => build_points(scene, &layers),
        };
        let mut state = PhysicalState {
            nx,
            ny,
            lights: scene.light_count(),
            outside_open: scene.outside == Outside::Open,
            target,
            weight,
            layers,
            offset,
            foot_i,
            foot_j,
            geo,
            lit: vec![0; nx * ny],
            resid: vec![0.0; nx * ny],
            a: vec![0.0; if terms { total } else { 0 }],
            b: vec![0.0; if terms { total } else { 0 }],
            energy: 0.0,
            updates: 0,
            terms,
            rays: Vec::new(),
        };
        state.recompute();
        state
    }

    /// The current layers.
    pub fn layers(&self) -> &[LayerGrid] {
        &self.layers
    }

    /// Visible-light counts per pixel of the current physical image.
    pub fn lit(&self) -> &[u32] {
        &self.lit
    }

    /// Number of point lights.
    pub fn light_count(&self) -> usize {
        self.lights
    }

    /// Physical brightness per pixel.
    pub fn brightness(&self) -> Vec<f64> {
        let l = self.lights as f64;
        self.lit.iter().map(|&n| n as f64 / l).collect()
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

    /// The pixel rectangle `(i0, i1, j0, j1)` (half-open) that contains every pixel the cell
    /// can shade: flipping it changes nothing outside, and its ΔE depends on nothing outside.
    pub fn footprint_rect(&self, k: usize, cell: usize) -> (usize, usize, usize, usize) {
        let cols = self.layers[k].cols;
        let (i0, i1) = self.foot_i[k][cell % cols];
        let (j0, j1) = self.foot_j[k][cell / cols];
        (i0 as usize, i1 as usize, j0 as usize, j1 as usize)
    }

    /// Number of cells of layer k.
    pub fn cells(&self, k: usize) -> usize {
        self.offset[k + 1] - self.offset[k]
    }

    /// Exact change of [`PhysicalState::energy`] if cell `cell` of layer `k` alone flips
    /// (from the A/B tables, or on demand for a state built with `new_on_demand`).
    pub fn delta(&self, k: usize, cell: usize) -> f64 {
        if !self.terms {
            let mut rays = Vec::new();
            self.cell_rays(k, cell, &mut rays);
            return self.delta_of_rays(k, cell, &rays);
        }
        let x = self.offset[k] + cell;
        let l = self.lights as f64;
        let s = if self.layers[k].blocker[cell] {
            1.0
        } else {
            -1.0
        };
        2.0 * s * self.a[x] / l + self.b[x] / (l * l)
    }

    /// [`PhysicalState::delta`] of every cell, per layer.
    pub fn deltas_all(&self) -> Vec<Vec<f64>> {
        (0..self.layers.len())
            .map(|k| (0..self.cells(k)).map(|c| self.delta(k, c)).collect())
            .collect()
    }

    /// Flip one cell and update everything it touches.
    pub fn flip(&mut self, k: usize, cell: usize) {
        self.apply(&[(k, cell)]);
    }

    /// Compute the exact ΔE of flipping one cell from its own rays and flip it when
    /// `accept(ΔE)` says so. Returns ΔE and whether the cell flipped. Without A/B tables the
    /// flip costs only the cell's footprint, reusing the rays just counted.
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

    /// Flip the cell using the rays in `self.rays` (counted on the current state).
    fn flip_with_rays(&mut self, k: usize, cell: usize, d: f64) -> (f64, bool) {
        let rays = std::mem::take(&mut self.rays);
        {
            if self.terms {
                self.apply(&[(k, cell)]);
            } else {
                let s: i64 = if self.layers[k].blocker[cell] { 1 } else { -1 };
                self.toggle(k, cell);
                let l = self.lights as f64;
                for &(p, m) in &rays {
                    let p = p as usize;
                    self.lit[p] = (self.lit[p] as i64 + s * m as i64) as u32;
                    self.resid[p] = self.lit[p] as f64 / l - self.target[p];
                }
                self.energy += d;
                self.updates += rays.len();
                if self.updates >= REFRESH_SCREENS * self.nx * self.ny {
                    // Re-sum the energy so the running total does not drift.
                    self.updates = 0;
                    self.energy = (0..self.resid.len())
                        .map(|p| self.w(p) * self.resid[p] * self.resid[p])
                        .sum();
                }
            }
        }
        self.rays = rays;
        (d, true)
    }

    /// The exact ΔE of flipping one cell and the rays it was counted from, without changing
    /// anything (safe to call from many threads). Pass the result to
    /// [`PhysicalState::flip_counted`] while no other flip has touched the cell's footprint.
    pub(crate) fn count(&self, k: usize, cell: usize) -> (f64, Vec<(u32, u32)>) {
        let mut rays = Vec::new();
        self.cell_rays(k, cell, &mut rays);
        (self.delta_of_rays(k, cell, &rays), rays)
    }

    /// Flip a cell whose rays were counted by [`PhysicalState::count`] on the current state.
    pub(crate) fn flip_counted(&mut self, k: usize, cell: usize, d: f64, rays: Vec<(u32, u32)>) {
        let old = std::mem::replace(&mut self.rays, rays);
        let (_, flipped) = self.flip_with_rays(k, cell, d);
        debug_assert!(flipped);
        self.rays = old;
    }

    /// ΔE of flipping the cell given its (pixel, m) rays.
    fn delta_of_rays(&self, k: usize, cell: usize, rays: &[(u32, u32)]) -> f64 {
        let l = self.lights as f64;
        let s = if self.layers[k].blocker[cell] {
            1.0
        } else {
            -1.0
        };
        rays.iter()
            .map(|&(p, m)| {
                let p = p as usize;
                let d = s * m as f64 / l;
                self.w(p) * d * (2.0 * self.resid[p] + d)
            })
            .sum()
    }

    /// For one cell: every pixel p of its footprint with m_p > 0, the number of lights whose ray
    /// to p crosses the cell and is open in every other layer.
    fn cell_rays(&self, k: usize, cell: usize, out: &mut Vec<(u32, u32)>) {
        out.clear();
        let cols = self.layers[k].cols;
        let (c, r) = (cell % cols, cell / cols);
        let (i0, i1) = self.foot_i[k][c];
        let (j0, j1) = self.foot_j[k][r];
        let nx = self.nx;
        match &self.geo {
            Geo::Grid(g) => {
                let (nb, words) = (g.nb, g.words);
                let layer = &g.layers[k];
                let others: Vec<usize> = (0..g.layers.len()).filter(|&q| q != k).collect();
                let mut base: Vec<usize> = Vec::new();
                for &(j, b0, b1) in &layer.runs_of_row[r] {
                    let j = j as usize;
                    // Start of the openness words of each other layer for each light row.
                    base.clear();
                    for b in b0 as usize..b1 as usize {
                        for &q in &others {
                            base.push(g.layers[q].row_of[j * nb + b] as usize * nx * words);
                        }
                    }
                    for &(i, run) in &layer.runs_of_col[c] {
                        let (i, run) = (i as usize, run as usize);
                        let mut m = 0u32;
                        for w in 0..words {
                            let mask = layer.col_mask[run * words + w];
                            let at = i * words + w;
                            if others.is_empty() {
                                m += (b1 - b0) * mask.count_ones();
                                continue;
                            }
                            for bs in base.chunks_exact(others.len()) {
                                let mut v = mask;
                                for (&q, &o) in others.iter().zip(bs) {
                                    v &= g.open[q][o + at];
                                }
                                m += v.count_ones();
                            }
                        }
                        if m > 0 {
                            out.push(((j * nx + i) as u32, m));
                        }
                    }
                }
            }
            Geo::Points(pg) => {
                let nl = pg.lights;
                for j in j0 as usize..j1 as usize {
                    for i in i0 as usize..i1 as usize {
                        let mut m = 0u32;
                        'light: for l in 0..nl {
                            if pg.col[k][i * nl + l] != c as i32
                                || pg.row[k][j * nl + l] != r as i32
                            {
                                continue;
                            }
                            for q in (0..self.layers.len()).filter(|&q| q != k) {
                                let cq = pg.col[q][i * nl + l];
                                let rq = pg.row[q][j * nl + l];
                                let open = if cq < 0 || rq < 0 {
                                    self.outside_open
                                } else {
                                    !self.layers[q].blocker
                                        [rq as usize * self.layers[q].cols + cq as usize]
                                };
                                if !open {
                                    continue 'light;
                                }
                            }
                            m += 1;
                        }
                        if m > 0 {
                            out.push(((j * nx + i) as u32, m));
                        }
                    }
                }
            }
        }
    }

    /// Flip every cell of `batch` (each at most once) and update exactly what they touch: the
    /// pixels in their footprints and the A/B terms of those pixels.
    pub fn apply(&mut self, batch: &[CellRef]) {
        if batch.is_empty() {
            return;
        }
        let pixels = self.footprint(batch);
        self.updates += pixels.len();
        let screen = self.nx * self.ny;
        if self.updates >= REFRESH_SCREENS * screen || (self.terms && pixels.len() * 2 > screen) {
            for &(k, cell) in batch {
                self.toggle(k, cell);
            }
            self.recompute();
            return;
        }
        let (mut a, mut b) = (std::mem::take(&mut self.a), std::mem::take(&mut self.b));
        if self.terms {
            self.accumulate_into(&pixels, -1.0, &mut a, &mut b);
        }
        for &(k, cell) in batch {
            self.toggle(k, cell);
        }
        let mut d_energy = 0.0;
        let mut scratch = Scratch::default();
        for &p in &pixels {
            let p = p as usize;
            let (i, j) = (p % self.nx, p / self.nx);
            let lit = self.pixel_lit(i, j, &mut scratch);
            let r = lit as f64 / self.lights as f64 - self.target[p];
            let w = self.w(p);
            d_energy += w * (r * r - self.resid[p] * self.resid[p]);
            self.lit[p] = lit;
            self.resid[p] = r;
        }
        self.energy += d_energy;
        if self.terms {
            self.accumulate_into(&pixels, 1.0, &mut a, &mut b);
        }
        self.a = a;
        self.b = b;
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
        let d: f64 = pixels
            .par_chunks(CHUNK_PIXELS)
            .map(|chunk| {
                let mut scratch = Scratch::default();
                chunk
                    .iter()
                    .map(|&p| {
                        let p = p as usize;
                        let lit = self.pixel_lit(p % self.nx, p / self.nx, &mut scratch);
                        let r = lit as f64 / self.lights as f64 - self.target[p];
                        self.w(p) * (r * r - self.resid[p] * self.resid[p])
                    })
                    .sum::<f64>()
            })
            .collect::<Vec<f64>>()
            .into_iter()
            .sum();
        for &(k, cell) in batch {
            self.toggle(k, cell);
        }
        self.energy + d
    }

    /// Recompute the image, the energy and every A/B term from scratch.
    pub fn recompute(&mut self) {
        self.updates = 0;
        let n = self.nx * self.ny;
        let lit: Vec<u32> = (0..n)
            .into_par_iter()
            .map_init(Scratch::default, |scratch, p| {
                self.pixel_lit(p % self.nx, p / self.nx, scratch)
            })
            .collect();
        let l = self.lights as f64;
        self.resid = lit
            .iter()
            .zip(&self.target)
            .map(|(&n, t)| n as f64 / l - t)
            .collect();
        self.lit = lit;
        self.energy = (0..n)
            .map(|p| self.w(p) * self.resid[p] * self.resid[p])
            .sum();
        if !self.terms {
            return;
        }
        let all: Vec<u32> = (0..n as u32).collect();
        let (mut a, mut b) = (vec![0.0; self.a.len()], vec![0.0; self.b.len()]);
        self.accumulate_into(&all, 1.0, &mut a, &mut b);
        self.a = a;
        self.b = b;
    }

    #[inline]
    fn w(&self, p: usize) -> f64 {
        self.weight.as_ref().map_or(1.0, |w| w[p])
    }

    /// Sorted pixel indices inside the footprint of any cell of the batch.
    fn footprint(&self, batch: &[CellRef]) -> Vec<u32> {
        let mut mark = vec![false; self.nx * self.ny];
        for &(k, cell) in batch {
            let cols = self.layers[k].cols;
            let (c, r) = (cell % cols, cell / cols);
            let (i0, i1) = self.foot_i[k][c];
            let (j0, j1) = self.foot_j[k][r];
            for j in j0..j1 {
                let row = j as usize * self.nx;
                mark[row + i0 as usize..row + i1 as usize].fill(true);
            }
        }
        mark.iter()
            .enumerate()
            .filter(|(_, m)| **m)
            .map(|(p, _)| p as u32)
            .collect()
    }

    /// Flip the cell in the layer grid and, for grid lights, in the openness words.
    fn toggle(&mut self, k: usize, cell: usize) {
        self.layers[k].flip(cell);
        if let Geo::Grid(g) = &mut self.geo {
            let layer = &g.layers[k];
            let (c, r) = (cell % layer.cols, cell / layer.cols);
            let words = g.words;
            let (i0, i1) = self.foot_i[k][c];
            for i in i0 as usize..i1 as usize {
                let runs = layer.col_start[i]..layer.col_start[i + 1];
                if let Ok(n) = layer.col_cell[runs.clone()].binary_search(&(c as u32)) {
                    let run = runs.start + n;
                    let dst = (r * self.nx + i) * words;
                    for w in 0..words {
                        g.open[k][dst + w] ^= layer.col_mask[run * words + w];
                    }
                }
            }
        }
    }

    /// Visible-light count of pixel (i, j).
    fn pixel_lit(&self, i: usize, j: usize, scratch: &mut Scratch) -> u32 {
        self.pixel_terms(i, j, scratch, None::<&mut fn(usize, usize, u32)>)
    }

    /// Visible-light count of pixel (i, j); with `visit`, also report for every layer and cell
    /// the number m > 0 of lights through that cell that are open in every other layer.
    fn pixel_terms<F: FnMut(usize, usize, u32)>(
        &self,
        i: usize,
        j: usize,
        scratch: &mut Scratch,
        visit: Option<&mut F>,
    ) -> u32 {
        match &self.geo {
            Geo::Grid(g) => grid_pixel(g, self.nx, i, j, scratch, visit),
            Geo::Points(p) => point_pixel(
                p,
                &self.layers,
                self.outside_open,
                &self.offset,
                i,
                j,
                scratch,
                visit,
            ),
        }
    }

    /// Add `sign ×` the A and B terms of the given pixels (with the current state) to `a`, `b`.
    /// Large sets are split in fixed chunks summed in order, so results do not depend on the
    /// number of threads.
    fn accumulate_into(&self, pixels: &[u32], sign: f64, a: &mut [f64], b: &mut [f64]) {
        let terms = |chunk: &[u32], a: &mut [f64], b: &mut [f64]| {
            let mut scratch = Scratch::default();
            for &p in chunk {
                let p = p as usize;
                let w = sign * self.w(p);
                let wr = w * self.resid[p];
                let offset = &self.offset;
                let mut visit = |k: usize, cell: usize, m: u32| {
                    let x = offset[k] + cell;
                    let m = m as f64;
                    a[x] += wr * m;
                    b[x] += w * m * m;
                };
                self.pixel_terms(p % self.nx, p / self.nx, &mut scratch, Some(&mut visit));
            }
        };
        if pixels.len() <= CHUNK_PIXELS {
            terms(pixels, a, b);
            return;
        }
        let total = a.len();
        // Each chunk needs its own A/B buffers: at most 16 chunks, and fewer for huge layers so
        // the buffers stay under about 256 MiB.
        let chunks = (256usize << 20) / (16 * total.max(1));
        let chunks = chunks.clamp(1, 16);
        let parts: Vec<(Vec<f64>, Vec<f64>)> = pixels
            .par_chunks(CHUNK_PIXELS.max(pixels.len().div_ceil(chunks)))
            .map(|chunk| {
                let mut pa = vec![0.0; total];
                let mut pb = vec![0.0; total];
                terms(chunk, &mut pa, &mut pb);
                (pa, pb)
            })
            .collect();
        for (pa, pb) in parts {
            add_assign(a, &pa);
            add_assign(b, &pb);
        }
    }
}

fn add_assign(a: &mut [f64], b: &[f64]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x += y;
    }
}

/// Half-open ranges of screen indices whose table entry equals each cell index.
fn ranges(table: &[i32], per: usize, screen: usize, cells: usize) -> Vec<(u32, u32)> {
    let mut out = vec![(u32::MAX, 0u32); cells];
    for s in 0..screen {
        for &c in &table[s * per..(s + 1) * per] {
            if c >= 0 {
                let e = &mut out[c as usize];
                e.0 = e.0.min(s as u32);
                e.1 = e.1.max(s as u32 + 1);
            }
        }
    }
    for e in &mut out {
        if e.0 == u32::MAX {
            *e = (0, 0);
        }
    }
    out
}

type Footprints = (Geo, Vec<Vec<(u32, u32)>>, Vec<Vec<(u32, u32)>>);

fn build_grid(scene: &Scene, layers: &[LayerGrid]) -> Footprints {
    let maps = grid_maps(scene);
    let [nx, ny] = scene.screen.pixels;
    let (na, nb, words) = (maps.na, maps.nb, maps.words);
    let mut geo_layers = Vec::new();
    let mut foot_i = Vec::new();
    let mut foot_j = Vec::new();
    for (k, map) in maps.layers.iter().enumerate() {
        let (cols, rows) = (layers[k].cols, layers[k].rows);
        let mut col_start = vec![0];
        let mut col_cell = Vec::new();
        let mut col_mask = Vec::new();
        for i in 0..nx {
            let row = &map.col[i * na..(i + 1) * na];
            for (a, &c) in row.iter().enumerate() {
                if c < 0 {
                    continue;
                }
                if col_cell.last() != Some(&(c as u32)) || col_cell.len() == col_start[i] {
                    col_cell.push(c as u32);
                    col_mask.extend(std::iter::repeat_n(0u64, words));
                }
                let run = col_cell.len() - 1;
                col_mask[run * words + a / 64] |= 1u64 << (a % 64);
            }
            col_start.push(col_cell.len());
        }
        let mut row_start = vec![0];
        let mut row_run: Vec<(u32, u32, u32)> = Vec::new();
        for j in 0..ny {
            for b in 0..nb {
                let r = map.row[j * nb + b];
                if r < 0 {
                    continue;
                }
                let fresh = row_run.len() == row_start[j];
                match row_run.last_mut() {
                    Some(last) if !fresh && last.0 == r as u32 => last.2 = b as u32 + 1,
                    _ => row_run.push((r as u32, b as u32, b as u32 + 1)),
                }
            }
            row_start.push(row_run.len());
        }
        let row_of = map
            .row
            .iter()
            .map(|&r| if r < 0 { rows as u32 } else { r as u32 })
            .collect();
        foot_i.push(ranges(&map.col, na, nx, cols));
        foot_j.push(ranges(&map.row, nb, ny, rows));
        let mut runs_of_col = vec![Vec::new(); cols];
        for i in 0..nx {
            for run in col_start[i]..col_start[i + 1] {
                runs_of_col[col_cell[run] as usize].push((i as u32, run as u32));
            }
        }
        let mut runs_of_row = vec![Vec::new(); rows];
        for j in 0..ny {
            for &(r, b0, b1) in &row_run[row_start[j]..row_start[j + 1]] {
                runs_of_row[r as usize].push((j as u32, b0, b1));
            }
        }
        geo_layers.push(GridLayer {
            runs_of_col,
            runs_of_row,
            cols,
            col_start,
            col_cell,
            col_mask,
            row_start,
            row_run,
            row_of,
        });
    }
    let open = (0..layers.len())
        .map(|k| open_words(scene, &maps, k, &layers[k]))
        .collect();
    let geo = GridGeo {
        nb,
        words,
        layers: geo_layers,
        open,
    };
    (Geo::Grid(geo), foot_i, foot_j)
}

fn build_points(scene: &Scene, layers: &[LayerGrid]) -> Footprints {
    let lights = scene.light_positions();
    let (px, py) = scene.pixel_centers();
    let (nx, ny) = (px.len(), py.len());
    let n = lights.len();
    let mut col = Vec::new();
    let mut row = Vec::new();
    let mut foot_i = Vec::new();
    let mut foot_j = Vec::new();
    for (k, layer) in scene.layers.iter().enumerate() {
        let c: Vec<i32> = px
            .iter()
            .flat_map(|&x| lights.iter().map(move |q| (x, q)))
            .map(|(x, q)| {
                layer
                    .column_at(crossing(x, q[0], layer.z, q[2]))
                    .map_or(-1, |c| c as i32)
            })
            .collect();
        let r: Vec<i32> = py
            .iter()
            .flat_map(|&y| lights.iter().map(move |q| (y, q)))
            .map(|(y, q)| {
                layer
                    .row_at(crossing(y, q[1], layer.z, q[2]))
                    .map_or(-1, |r| r as i32)
            })
            .collect();
        foot_i.push(ranges(&c, n, nx, layers[k].cols));
        foot_j.push(ranges(&r, n, ny, layers[k].rows));
        col.push(c);
        row.push(r);
    }
    let geo = PointGeo {
        lights: n,
        col,
        row,
    };
    (Geo::Points(geo), foot_i, foot_j)
}

/// Per-thread buffers of the pixel kernels, reused from pixel to pixel.
#[derive(Debug, Default)]
struct Scratch {
    own: Vec<u64>,
    other: Vec<u64>,
    hits: Vec<usize>,
    cell_of: Vec<usize>,
}

fn grid_pixel<F: FnMut(usize, usize, u32)>(
    g: &GridGeo,
    nx: usize,
    i: usize,
    j: usize,
    scratch: &mut Scratch,
    visit: Option<&mut F>,
) -> u32 {
    let (nb, words) = (g.nb, g.words);
    let n = g.layers.len();
    // Openness words of each layer for every light row: own[(k·nb + b)·words + w].
    let own = &mut scratch.own;
    own.resize(n * nb * words, 0);
    for k in 0..n {
        let layer = &g.layers[k];
        for b in 0..nb {
            let r = layer.row_of[j * nb + b] as usize;
            let src = (r * nx + i) * words;
            own[(k * nb + b) * words..(k * nb + b + 1) * words]
                .copy_from_slice(&g.open[k][src..src + words]);
        }
    }
    let mut lit = 0u32;
    for b in 0..nb {
        for w in 0..words {
            let mut acc = !0u64;
            for k in 0..n {
                acc &= own[(k * nb + b) * words + w];
            }
            lit += acc.count_ones();
        }
    }
    let Some(visit) = visit else {
        return lit;
    };
    let other = &mut scratch.other;
    other.resize(nb * words, 0);
    for k in 0..n {
        let layer = &g.layers[k];
        let rruns = &layer.row_run[layer.row_start[j]..layer.row_start[j + 1]];
        if rruns.is_empty() {
            continue;
        }
        let cruns = layer.col_start[i]..layer.col_start[i + 1];
        if cruns.is_empty() {
            continue;
        }
        other.fill(!0u64);
        for k2 in (0..n).filter(|&k2| k2 != k) {
            for (o, s) in other
                .iter_mut()
                .zip(&own[k2 * nb * words..(k2 + 1) * nb * words])
            {
                *o &= s;
            }
        }
        for &(r, b0, b1) in rruns {
            let base = r as usize * layer.cols;
            for run in cruns.clone() {
                let mut m = 0u32;
                if words == 1 {
                    let mask = layer.col_mask[run];
                    for o in &other[b0 as usize..b1 as usize] {
                        m += (o & mask).count_ones();
                    }
                } else {
                    let mask = &layer.col_mask[run * words..(run + 1) * words];
                    for b in b0 as usize..b1 as usize {
                        for w in 0..words {
                            m += (other[b * words + w] & mask[w]).count_ones();
                        }
                    }
                }
                if m > 0 {
                    visit(k, base + layer.col_cell[run] as usize, m);
                }
            }
        }
    }
    lit
}

fn point_pixel<F: FnMut(usize, usize, u32)>(
    p: &PointGeo,
    layers: &[LayerGrid],
    outside_open: bool,
    offset: &[usize],
    i: usize,
    j: usize,
    scratch: &mut Scratch,
    visit: Option<&mut F>,
) -> u32 {
    let n = layers.len();
    let nl = p.lights;
    let mut lit = 0u32;
    // Cells (global index) that carry a ray open in every other layer, one entry per ray.
    let hits = &mut scratch.hits;
    hits.clear();
    let want = visit.is_some();
    let cell_of = &mut scratch.cell_of;
    cell_of.clear();
    cell_of.resize(n, usize::MAX);
    for l in 0..nl {
        let mut closed = 0usize;
        let mut closed_k = 0usize;
        for k in 0..n {
            let c = p.col[k][i * nl + l];
            let r = p.row[k][j * nl + l];
            let open = if c < 0 || r < 0 {
                cell_of[k] = usize::MAX;
                outside_open
            } else {
                let cell = r as usize * layers[k].cols + c as usize;
                cell_of[k] = cell;
                !layers[k].blocker[cell]
            };
            if !open {
                closed += 1;
                closed_k = k;
            }
        }
        if closed == 0 {
            lit += 1;
        }
        if want {
            match closed {
                0 => hits.extend(
                    (0..n)
                        .filter(|&k| cell_of[k] != usize::MAX)
                        .map(|k| offset[k] + cell_of[k]),
                ),
                1 if cell_of[closed_k] != usize::MAX => {
                    hits.push(offset[closed_k] + cell_of[closed_k])
                }
                _ => {}
            }
        }
    }
    if let Some(visit) = visit {
        hits.sort_unstable();
        let mut s = 0;
        while s < hits.len() {
            let mut e = s + 1;
            while e < hits.len() && hits[e] == hits[s] {
                e += 1;
            }
            let x = hits[s];
            let k = offset.partition_point(|&o| o <= x) - 1;
            visit(k, x - offset[k], (e - s) as u32);
            s = e;
        }
    }
    lit
}
