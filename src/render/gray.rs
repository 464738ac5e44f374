//! The physical image of gray layers (and of mixed stacks) under the film build model, and the
//! exact gradient of its weighted squared error (docs/gray-film.md).
//!
//! A gray cell passes a fraction `t ∈ [τ_min, 1]` of the light that reaches it
//! ([`crate::grid::transmittance`]); a binary cell passes τ_min (blocker) or 1 (portal). On film
//! (and on the ideal plane, τ_min = 0) every ray meets exactly one cell or the housing of each
//! layer ([`Model::single_cell`]), so the light a pixel gets is `Σ_r w_r Π_k t_k(cell_k(p, r))`
//! over its rays r, with the cell indices taken from the same ray tables ([`Tables`]) as every
//! other render path. Under ideal lights every weight `w_r` is 1 and the sum is in units of one
//! light; under a light model (docs/lights.md) the rays are the emitters' samples and `w_r` the
//! engine's own per-ray weight (`Tables::weight`), and brightness is the sum over the tables'
//! `scale`, exactly as the binary engine divides. Printed slabs are binary by nature (a
//! printed cell is plastic or air), so gray layers are refused there ([`check_scene`]).
//!
//! Each layer's transmittances are kept in a table padded by one housing cell on every side
//! (τ_min where the housing is blocked, 1 where it is open), so the inner loops do one lookup
//! per ray and layer and no bounds test. Work is split over pixel rows; gradients are summed
//! per fixed block of rows and the blocks added in order, so results do not depend on the
//! number of threads.

use std::sync::Arc;

use rayon::prelude::*;

use super::tables::{Model, Tables, Weights};
use crate::grid::{GrayGrid, LayerGrid};
use crate::scene::{Build, Scene};

pub mod lighting;

/// Why a scene cannot hold gray layers (`None` is fine), in words for the user.
pub fn check_scene(scene: &Scene) -> Result<(), String> {
    match scene.build {
        Some(Build::Printed(_)) => Err(
            "gray layers need a film build (or none): a printed cell is solid or empty, so the \
             scene's \"printed\" build cannot hold them"
                .into(),
        ),
        _ => Ok(()),
    }
}

/// The darkest transmittance of the scene's medium: the film's `blocker_transmittance`, 0 for
/// the ideal plane.
pub fn tau_min(scene: &Scene) -> f64 {
    Model::of(scene).tau
}

/// Per-cell transmittances of a mixed stack: gray layers through their levels, binary layers
/// τ (blocker) or 1 (portal). `gray` is empty (all binary) or one entry per layer.
pub fn stack_transmittances(
    layers: &[LayerGrid],
    gray: &[Option<GrayGrid>],
    tau: f64,
) -> Vec<Vec<f64>> {
    layers
        .iter()
        .enumerate()
        .map(|(k, g)| match gray.get(k).and_then(Option::as_ref) {
            Some(gg) => gg.transmittances(tau),
            None => g
                .blocker
                .iter()
                .map(|&b| if b { tau } else { 1.0 })
                .collect(),
        })
        .collect()
}

/// The error of a transmittance image and its gradient ([`GrayModel::energy_gradient`]).
#[derive(Debug, Clone)]
pub struct ErrorGradient {
    /// `Σ_p u_p (I_p − T_p)²` (u the pixel weights; I = lit / scale).
    pub energy: f64,
    /// `Σ_p (I_p − T_p)²`, unweighted (for PSNR).
    pub sse: f64,
    /// `∂energy/∂t` per layer and cell.
    pub grad: Vec<Vec<f64>>,
}

/// Pixel rows per gradient block: fixed, so the order of the sums is too.
const BLOCK_ROWS: usize = 4;

/// The ray geometry of one single-cell model, arranged for transmittance images.
#[derive(Debug, Clone)]
pub struct GrayModel {
    nx: usize,
    ny: usize,
    na: usize,
    nb: usize,
    grid: bool,
    lights: usize,
    /// The engine's per-ray weights ([`Tables::weight`]), `None` for ideal lights.
    weights: Option<Arc<Weights>>,
    /// The divisor of brightness ([`Tables::scale`]).
    scale: f64,
    /// Transmittance of the housing beyond the grid.
    housing: f64,
    tau: f64,
    layers: Vec<LayerMap>,
}

#[derive(Debug, Clone)]
struct LayerMap {
    cols: usize,
    rows: usize,
    /// Padded column (c + 1) per (pixel column, light column / light).
    col: Vec<u32>,
    /// Padded row (r + 1) per (pixel row, light row / light).
    row: Vec<u32>,
}

impl LayerMap {
    fn stride(&self) -> usize {
        self.cols + 2
    }
}

impl GrayModel {
    /// The geometry of `tables`, whose model must meet one cell per ray and layer.
    pub fn new(tables: &Tables) -> GrayModel {
        assert!(
            tables.model.single_cell(),
            "gray layers need a single-cell model (film or ideal)"
        );
        let pad = |s: (i32, i32), n: usize| (s.0.clamp(-1, n as i32) + 1) as u32;
        let layers = tables
            .layers
            .iter()
            .map(|l| LayerMap {
                cols: l.cols,
                rows: l.rows,
                col: l.col.iter().map(|&s| pad(s, l.cols)).collect(),
                row: l.row.iter().map(|&s| pad(s, l.rows)).collect(),
            })
            .collect();
        let tau = tables.model.tau;
        GrayModel {
            nx: tables.nx,
            ny: tables.ny,
            na: tables.na,
            nb: tables.nb,
            grid: tables.grid,
            lights: if tables.grid {
                tables.na * tables.nb
            } else {
                tables.na
            },
            weights: tables.weights.clone(),
            scale: tables.scale,
            housing: if tables.outside_open { 1.0 } else { tau },
            tau,
            layers,
        }
    }

    /// The divisor of brightness: the light count for ideal lights, the brightest image's
    /// maximum under a light model (the engine's [`Tables::scale`]).
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The weights of the rays of pixel row `j` and light row `b` (grid lights: `nx · na`
    /// of them, pixel by pixel, copied out of the engine's class table into `scratch`, a buffer
    /// the caller keeps from row to row, so no row allocates) or of pixel row `j` (point
    /// lights: `nx · L`, borrowed); `None` for ideal lights. The copy is read contiguously by
    /// the image's and the gradient's inner loops.
    fn row_weights<'a>(
        &'a self,
        j: usize,
        b: usize,
        scratch: &'a mut Vec<f64>,
    ) -> Option<&'a [f64]> {
        let n = self.nx * self.na;
        match self.weights.as_deref()? {
            Weights::Point(w) => Some(&w[j * n..(j + 1) * n]),
            Weights::Grid { row, col, value } => {
                let v = &value[row[j * self.nb + b] as usize..];
                scratch.clear();
                scratch.extend(col[..n].iter().map(|&c| v[c as usize]));
                Some(scratch)
            }
        }
    }

    /// The medium's darkest transmittance.
    pub fn tau(&self) -> f64 {
        self.tau
    }

    /// Number of lights (rays per pixel: emitter samples count as lights under a light
    /// model).
    pub fn lights(&self) -> usize {
        self.lights
    }

    /// Screen pixels `[nx, ny]`.
    pub fn pixels(&self) -> [usize; 2] {
        [self.nx, self.ny]
    }

    /// Cells per layer.
    pub fn cells(&self, k: usize) -> usize {
        self.layers[k].cols * self.layers[k].rows
    }

    /// Each layer's transmittances padded by the housing (inactive layers: all clear).
    fn padded(&self, trans: &[&[f64]], active: &[usize]) -> Vec<Vec<f64>> {
        self.layers
            .iter()
            .enumerate()
            .map(|(k, l)| {
                let st = l.stride();
                if !active.contains(&k) {
                    return vec![1.0; st * (l.rows + 2)];
                }
                assert_eq!(trans[k].len(), l.cols * l.rows, "one value per cell");
                let mut p = vec![self.housing; st * (l.rows + 2)];
                for r in 0..l.rows {
                    p[(r + 1) * st + 1..(r + 1) * st + 1 + l.cols]
                        .copy_from_slice(&trans[k][r * l.cols..(r + 1) * l.cols]);
                }
                p
            })
            .collect()
    }

    /// Light per pixel (units of one light, row-major) with per-cell transmittances `trans`
    /// and only the layers in `active` present.
    pub fn image(&self, trans: &[&[f64]], active: &[usize]) -> Vec<f64> {
        let padded = self.padded(trans, active);
        let mut lit = vec![0.0; self.nx * self.ny];
        lit.par_chunks_mut(self.nx)
            .enumerate()
            .for_each_init(Vec::new, |scratch, (j, out)| {
                self.row_image(&padded, active, j, out, scratch)
            });
        lit
    }

    fn row_image(
        &self,
        padded: &[Vec<f64>],
        active: &[usize],
        j: usize,
        out: &mut [f64],
        scratch: &mut Vec<f64>,
    ) {
        let (na, nb) = (self.na, self.nb);
        out.fill(0.0);
        if !self.grid {
            let nl = na;
            let w = self.row_weights(j, 0, scratch);
            for (i, o) in out.iter_mut().enumerate() {
                let mut s = 0.0;
                for l in 0..nl {
                    let mut t = w.map_or(1.0, |w| w[i * nl + l]);
                    for &k in active {
                        let m = &self.layers[k];
                        let c = m.col[i * nl + l] as usize;
                        let r = m.row[j * nl + l] as usize;
                        t *= padded[k][r * m.stride() + c];
                    }
                    s += t;
                }
                *o = s;
            }
            return;
        }
        // One padded row of each active layer per light row (grid lights: a ray's row index
        // depends only on the pixel row and the light row).
        let row_of = |k: usize, b: usize| {
            let l = &self.layers[k];
            let r = l.row[j * nb + b] as usize;
            &padded[k][r * l.stride()..(r + 1) * l.stride()]
        };
        if let [k0, k1, k2] = *active {
            // Three layers (every preset): the same sum, unrolled, weighted or not.
            let (m0, m1, m2) = (&self.layers[k0], &self.layers[k1], &self.layers[k2]);
            for b in 0..nb {
                let (r0, r1, r2) = (row_of(k0, b), row_of(k1, b), row_of(k2, b));
                let w = self.row_weights(j, b, scratch);
                for (i, o) in out.iter_mut().enumerate() {
                    let span = i * na..(i + 1) * na;
                    let (c0, c1, c2) = (
                        &m0.col[span.clone()],
                        &m1.col[span.clone()],
                        &m2.col[span.clone()],
                    );
                    let ray =
                        |a: usize| r0[c0[a] as usize] * r1[c1[a] as usize] * r2[c2[a] as usize];
                    *o += match w {
                        None => (0..na).map(ray).sum::<f64>(),
                        Some(w) => {
                            let w = &w[span];
                            (0..na).map(|a| w[a] * ray(a)).sum::<f64>()
                        }
                    };
                }
            }
            return;
        }
        let mut rows: Vec<&[f64]> = Vec::with_capacity(active.len());
        for b in 0..nb {
            rows.clear();
            rows.extend(active.iter().map(|&k| row_of(k, b)));
            let w = self.row_weights(j, b, scratch);
            for (i, o) in out.iter_mut().enumerate() {
                let base = i * na;
                let mut s = 0.0;
                for a in 0..na {
                    let mut t = w.map_or(1.0, |w| w[base + a]);
                    for (row, &k) in rows.iter().zip(active) {
                        t *= row[self.layers[k].col[base + a] as usize];
                    }
                    s += t;
                }
                *o += s;
            }
        }
    }

    /// The weighted squared error `E = Σ_p u_p (I_p − T_p)²` of the brightness
    /// `I = lit / scale` with every layer present, and its exact gradient with respect to
    /// every cell's transmittance (`grad[k][cell]`). `weight` (the pixel weights u) is empty
    /// for uniform weights.
    pub fn energy_gradient(
        &self,
        trans: &[&[f64]],
        target: &[f64],
        weight: &[f64],
    ) -> ErrorGradient {
        let l = self.scale;
        let (energy, sse, grad) = self.blocks(trans, true, |j, row, g, e, sse| {
            for i in 0..self.nx {
                let p = j * self.nx + i;
                let w = if weight.is_empty() { 1.0 } else { weight[p] };
                let d = row[i] / l - target[p];
                *e += w * d * d;
                *sse += d * d;
                g[i] = 2.0 * w * d / l;
            }
        });
        ErrorGradient { energy, sse, grad }
    }

    /// The exact gradient of `Σ_p coef_p · lit_p` (raw light, every layer present) with
    /// respect to every cell's transmittance: the chain rule's last factor when the error is
    /// a function of this model's image among others (the light groups of
    /// [`lighting::GrayLightings`], whose `coef` is `∂E/∂lit` of this group).
    pub fn gradient_of(&self, trans: &[&[f64]], coef: &[f64]) -> Vec<Vec<f64>> {
        assert_eq!(coef.len(), self.nx * self.ny, "one coefficient per pixel");
        self.blocks(trans, false, |j, _, g, _, _| {
            g.copy_from_slice(&coef[j * self.nx..(j + 1) * self.nx]);
        })
        .2
    }

    /// The gradient's pass: per fixed block of pixel rows (in parallel), `per_row(j, image
    /// row, g, energy, sse)` fills `g` with `∂E/∂lit` of row j (the image row is computed
    /// only when `needs_image`) and adds that row's error to the block's sums; `g` is scattered to the cells
    /// through every ray. The blocks are added in order, so the sums do not depend on the
    /// thread count. Returns (energy, sse, gradient per layer and cell).
    fn blocks<F>(
        &self,
        trans: &[&[f64]],
        needs_image: bool,
        per_row: F,
    ) -> (f64, f64, Vec<Vec<f64>>)
    where
        F: Fn(usize, &[f64], &mut [f64], &mut f64, &mut f64) + Sync,
    {
        let all: Vec<usize> = (0..self.layers.len()).collect();
        let padded = self.padded(trans, &all);
        let blocks: Vec<(f64, f64, Vec<Vec<f64>>)> = (0..self.ny.div_ceil(BLOCK_ROWS))
            .into_par_iter()
            .map(|blk| {
                let mut grads: Vec<Vec<f64>> = self
                    .layers
                    .iter()
                    .map(|m| vec![0.0; m.stride() * (m.rows + 2)])
                    .collect();
                let mut e = 0.0;
                let mut sse = 0.0;
                let mut row = vec![0.0; self.nx];
                let mut g = vec![0.0; self.nx];
                let mut scratch = Vec::new();
                for j in blk * BLOCK_ROWS..((blk + 1) * BLOCK_ROWS).min(self.ny) {
                    if needs_image {
                        self.row_image(&padded, &all, j, &mut row, &mut scratch);
                    }
                    per_row(j, &row, &mut g, &mut e, &mut sse);
                    self.row_scatter(&padded, j, &g, &mut grads, &mut scratch);
                }
                (e, sse, grads)
            })
            .collect();
        let mut energy = 0.0;
        let mut sse = 0.0;
        let mut total: Vec<Vec<f64>> = self
            .layers
            .iter()
            .map(|m| vec![0.0; m.stride() * (m.rows + 2)])
            .collect();
        for (e, q, g) in blocks {
            energy += e;
            sse += q;
            for (t, s) in total.iter_mut().zip(g) {
                for (a, b) in t.iter_mut().zip(s) {
                    *a += b;
                }
            }
        }
        let grads = self
            .layers
            .iter()
            .zip(total)
            .map(|(m, t)| {
                let st = m.stride();
                (0..m.rows)
                    .flat_map(|r| t[(r + 1) * st + 1..(r + 1) * st + 1 + m.cols].to_vec())
                    .collect()
            })
            .collect();
        (energy, sse, grads)
    }

    /// Add `g_i · ∂lit_i/∂t` of pixel row `j` into the padded gradients (the housing cells
    /// collect some too; they are dropped). A ray's share carries its weight.
    fn row_scatter(
        &self,
        padded: &[Vec<f64>],
        j: usize,
        g: &[f64],
        grads: &mut [Vec<f64>],
        scratch: &mut Vec<f64>,
    ) {
        let n = self.layers.len();
        let (na, nb) = (self.na, self.nb);
        let mut val = vec![0.0; n];
        let mut idx = vec![0usize; n];
        let mut pre = vec![0.0; n + 1];
        if !self.grid {
            let nl = na;
            let w = self.row_weights(j, 0, scratch);
            for (i, &gi) in g.iter().enumerate() {
                if gi == 0.0 {
                    continue;
                }
                for l in 0..nl {
                    for (k, m) in self.layers.iter().enumerate() {
                        idx[k] =
                            m.row[j * nl + l] as usize * m.stride() + m.col[i * nl + l] as usize;
                        val[k] = padded[k][idx[k]];
                    }
                    let gw = w.map_or(gi, |w| gi * w[i * nl + l]);
                    scatter_ray(gw, &val, &idx, &mut pre, grads);
                }
            }
            return;
        }
        for b in 0..nb {
            let rbase: Vec<usize> = self
                .layers
                .iter()
                .map(|m| m.row[j * nb + b] as usize * m.stride())
                .collect();
            let w = self.row_weights(j, b, scratch);
            if let ([m0, m1, m2], [p0, p1, p2], [g0, g1, g2]) =
                (&self.layers[..], padded, &mut grads[..])
            {
                // Three layers (every preset): the same products, unrolled.
                let (p0, p1, p2) = (&p0[rbase[0]..], &p1[rbase[1]..], &p2[rbase[2]..]);
                let (g0, g1, g2) = (
                    &mut g0[rbase[0]..],
                    &mut g1[rbase[1]..],
                    &mut g2[rbase[2]..],
                );
                for (i, &gi) in g.iter().enumerate() {
                    if gi == 0.0 {
                        continue;
                    }
                    let span = i * na..(i + 1) * na;
                    let (c0, c1, c2) = (
                        &m0.col[span.clone()],
                        &m1.col[span.clone()],
                        &m2.col[span.clone()],
                    );
                    let wi = w.map(|w| &w[span]);
                    // Neighbouring rays of one pixel and light row cross each layer at
                    // neighbouring points, so they often meet the same cell: their shares are
                    // summed in a register and added to the cell when the ray moves on (no
                    // chain of read-modify-writes on one address).
                    let mut at = [c0[0] as usize, c1[0] as usize, c2[0] as usize];
                    let mut sum = [0.0f64; 3];
                    for a in 0..na {
                        let gw = wi.map_or(gi, |w| gi * w[a]);
                        let x = [c0[a] as usize, c1[a] as usize, c2[a] as usize];
                        let (t0, t1, t2) = (p0[x[0]], p1[x[1]], p2[x[2]]);
                        let share = [gw * t1 * t2, gw * t0 * t2, gw * t0 * t1];
                        if x[0] != at[0] {
                            g0[at[0]] += sum[0];
                            (at[0], sum[0]) = (x[0], 0.0);
                        }
                        if x[1] != at[1] {
                            g1[at[1]] += sum[1];
                            (at[1], sum[1]) = (x[1], 0.0);
                        }
                        if x[2] != at[2] {
                            g2[at[2]] += sum[2];
                            (at[2], sum[2]) = (x[2], 0.0);
                        }
                        sum[0] += share[0];
                        sum[1] += share[1];
                        sum[2] += share[2];
                    }
                    g0[at[0]] += sum[0];
                    g1[at[1]] += sum[1];
                    g2[at[2]] += sum[2];
                }
                continue;
            }
            for (i, &gi) in g.iter().enumerate() {
                if gi == 0.0 {
                    continue;
                }
                for a in 0..na {
                    for (k, m) in self.layers.iter().enumerate() {
                        idx[k] = rbase[k] + m.col[i * na + a] as usize;
                        val[k] = padded[k][idx[k]];
                    }
                    let gw = w.map_or(gi, |w| gi * w[i * na + a]);
                    scatter_ray(gw, &val, &idx, &mut pre, grads);
                }
            }
        }
    }
}

/// One ray's share of the gradient: `∂(Π t)/∂t_k = Π_{k' ≠ k} t_k'`, by prefix and suffix
/// products (no division, so a zero transmittance is fine).
#[inline]
fn scatter_ray(g: f64, val: &[f64], idx: &[usize], pre: &mut [f64], grads: &mut [Vec<f64>]) {
    let n = val.len();
    pre[0] = 1.0;
    for k in 0..n {
        pre[k + 1] = pre[k] * val[k];
    }
    let mut suf = g;
    for k in (0..n).rev() {
        grads[k][idx[k]] += pre[k] * suf;
        suf *= val[k];
    }
}
