//! Ray tables of the one physical engine: for every ray (pixel, light) and layer, which cells of
//! the layer the ray meets under the scene's build model.
//!
//! A layer is split into `S` sub-slabs along z (`S = 1` for the ideal plane and for film, whose
//! toner lies on the sheet's face at the layer's `z`). In each sub-slab the ray's segment,
//! widened by the blocker growth `g` on each side, covers a range of cell columns and a range of
//! cell rows; the cells the ray meets are the union over sub-slabs of those column × row
//! rectangles. For the ideal plane each range is the single cell [`crate::scene::Layer`]'s
//! lookup gives at [`crate::scene::crossing`], so the ideal model is bit for bit today's.
//! Column `−1`/`cols` and row `−1`/`rows` stand for the housing beyond the grid (one virtual
//! cell per side, open or blocked as `outside` says).
//!
//! For grid lights the column range depends only on (pixel column, light column) and the row
//! range only on (pixel row, light row), so the bit-parallel separable evaluation survives any
//! build: the openness of a cell row seen through a column range is precomputed per (sub-slab,
//! cell row, pixel column) as 64-light-column words, and a ray's openness in a layer is the AND
//! of the words of the rows its sub-slabs cover.

use std::sync::Arc;

use rayon::prelude::*;

use crate::scene::{Build, Layer, LightModel, Lights, Scene, class_key, crossing, grid_ray_lights};

/// Inclusive range of cell indices, `−1` and `cols` (or `rows`) being the housing.
pub type Span = (i32, i32);

/// How the scene's build model shapes rays: transmittance of a blocker and the slab geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    /// What one blocker cell passes (0 for the ideal plane and printed slabs).
    pub tau: f64,
    /// Slab thickness in mm (0 for the ideal plane and film).
    pub thickness: f64,
    /// Blocker growth per side in mm.
    pub growth: f64,
    /// Sub-slabs per layer.
    pub slabs: usize,
}

/// Sub-slabs of a printed layer: enough that the conservative bounding rectangles of the
/// sub-segments match the exact segment-vs-grown-box test to well above 40 dB on the presets
/// (measured in `docs/engine.md`).
pub const PRINTED_SLABS: usize = 2;

impl Model {
    /// The model of a scene's `build` section (the ideal plane when there is none).
    pub fn of(scene: &Scene) -> Model {
        match scene.build {
            None => Model::IDEAL,
            Some(Build::Film(f)) => Model {
                tau: f.blocker_transmittance,
                ..Model::IDEAL
            },
            Some(Build::Printed(p)) => Model {
                tau: 0.0,
                thickness: p.thickness,
                growth: p.growth,
                slabs: PRINTED_SLABS,
            },
        }
    }

    /// Zero-thickness opaque planes of exact cells.
    pub const IDEAL: Model = Model {
        tau: 0.0,
        thickness: 0.0,
        growth: 0.0,
        slabs: 1,
    };

    /// Whether every ray meets exactly one cell (or the housing) of each layer.
    pub fn single_cell(&self) -> bool {
        self.slabs == 1 && self.growth == 0.0
    }
}

/// The cells a widened segment meets along one axis: `u0 ≤ u1` in cell units from the grid's
/// first edge; cell n (`[n, n + 1]`) is met when the open intervals overlap, so a ray grazing a
/// grown edge passes. Clamped to the housing `−1` and `cells`.
#[inline]
fn span_of(u0: f64, u1: f64, cells: usize) -> Span {
    let n = cells as f64;
    (
        u0.floor().clamp(-1.0, n) as i32,
        (u1.ceil() - 1.0).clamp(-1.0, n) as i32,
    )
}

/// Column span of a segment of one layer covering `[x0, x1]` (either order) under `model`.
#[inline]
pub fn column_span(layer: &Layer, model: &Model, x0: f64, x1: f64) -> Span {
    if model.single_cell() {
        let c = layer.column_at(x0).map_or(-1, |c| c as i32);
        return (c, c);
    }
    let left = layer.center[0] - layer.size[0] / 2.0;
    let scale = layer.cells[0] as f64 / layer.size[0];
    let (lo, hi) = (x0.min(x1) - model.growth, x0.max(x1) + model.growth);
    span_of((lo - left) * scale, (hi - left) * scale, layer.cells[0])
}

/// Row span (row 0 at the +y edge) of a segment covering `[y0, y1]` under `model`.
#[inline]
pub fn row_span(layer: &Layer, model: &Model, y0: f64, y1: f64) -> Span {
    if model.single_cell() {
        let r = layer.row_at(y0).map_or(-1, |r| r as i32);
        return (r, r);
    }
    let top = layer.center[1] + layer.size[1] / 2.0;
    let scale = layer.cells[1] as f64 / layer.size[1];
    let (lo, hi) = (y0.min(y1) - model.growth, y0.max(y1) + model.growth);
    span_of((top - hi) * scale, (top - lo) * scale, layer.cells[1])
}

/// The spans of the ray from screen coordinate `p` to light coordinate `l` (light plane `lz`)
/// in each sub-slab of `layer`, along one axis.
fn spans(layer: &Layer, model: &Model, p: f64, l: f64, lz: f64, rows: bool) -> Vec<Span> {
    (0..model.slabs)
        .map(|s| {
            let s_count = model.slabs as f64;
            let za = layer.z + model.thickness * s as f64 / s_count;
            let zb = layer.z + model.thickness * (s + 1) as f64 / s_count;
            let (a, b) = (crossing(p, l, za, lz), crossing(p, l, zb, lz));
            if rows {
                row_span(layer, model, a, b)
            } else {
                column_span(layer, model, a, b)
            }
        })
        .collect()
}

/// Ray tables of one layer. Screen positions `u` (pixel columns i or pixel rows j) and lights
/// `v` (light columns a, light rows b, or point lights l) index the spans at
/// `(s·nu + u)·nv + v`.
#[derive(Debug, Clone)]
pub struct LayerTable {
    pub cols: usize,
    pub rows: usize,
    /// Column span per (sub-slab, pixel column, light column / light).
    pub col: Vec<Span>,
    /// Row span per (sub-slab, pixel row, light row / light).
    pub row: Vec<Span>,
}

/// Ray tables of a scene under its build model.
#[derive(Debug, Clone)]
pub struct Tables {
    pub model: Model,
    pub nx: usize,
    pub ny: usize,
    /// Light columns and rows (grid lights), or `[L, L]` for point lights.
    pub na: usize,
    pub nb: usize,
    /// Whether the lights are a grid (separable tables) or points (one entry per light).
    pub grid: bool,
    pub outside_open: bool,
    pub layers: Vec<LayerTable>,
    /// Per-ray weights of the scene's light model (emitter sample × profile × falloff), `None`
    /// for ideal lights (every ray 1); read one with [`Tables::weight`].
    pub weights: Option<Arc<Weights>>,
    /// The divisor of brightness: the global maximum of [`Tables::brightest`] (the light
    /// count for ideal lights, so a plain scene is unchanged).
    pub scale: f64,
}

/// Every ray light of a scene on the point path: each light's emitter samples (the light
/// itself without a light model), light by light, with the sample weight.
pub fn sampled_positions(scene: &Scene) -> Vec<([f64; 3], f64)> {
    let pos = scene.light_positions();
    match &scene.light_model {
        None => pos.into_iter().map(|q| (q, 1.0)).collect(),
        Some(m) => {
            let samples = m.samples();
            pos.iter()
                .flat_map(|q| {
                    samples
                        .iter()
                        .map(move |s| ([q[0] + s.dx, q[1] + s.dy, q[2]], s.weight))
                })
                .collect()
        }
    }
}

/// Per-ray weights of a light model.
///
/// Grid lights: a ray's weight is `sample weight × (cos θ)^e`, a function of the sample
/// (its column and row within the emitter), `|dx|` (pixel column × light column) and `|dy|`
/// (pixel row × light row) alone. So the weights are stored by value class: every
/// (pixel column, light column) pair gets the class of its (sample column, `|dx|`), every
/// (pixel row, light row) pair that of its (sample row, `|dy|`), and one table holds the
/// weight of each class pair, computed from exactly the operands the dense table would use,
/// so every weight is bit for bit the same. Why: the dense table is `pixels × rays × 8` bytes
/// (75 MB on lego-lamp at 2 × 2 samples, read ray by ray out of cache by every ΔE), the class
/// table a few MB whose row for one light row stays in L1 while a cell's pixels are summed.
/// Point lights (each with its own height) keep one weight per ray at `p·L + l`.
#[derive(Debug, Clone)]
pub enum Weights {
    Grid {
        /// Per `j·nb + b`: the offset `row class × cols` into `value`.
        row: Vec<u32>,
        /// Per `i·na + a`: the column class.
        col: Vec<u32>,
        /// Weight per (row class, column class).
        value: Vec<f64>,
    },
    Point(Vec<f64>),
}

impl Weights {
    /// The bytes the table holds (its arrays' lengths; `scene::weight_bytes` counts the
    /// same from the scene alone).
    pub fn bytes(&self) -> usize {
        match self {
            Weights::Grid { row, col, value } => {
                (row.len() + col.len()) * std::mem::size_of::<u32>()
                    + value.len() * std::mem::size_of::<f64>()
            }
            Weights::Point(w) => w.len() * std::mem::size_of::<f64>(),
        }
    }
}

/// Class index of each key in `keys`, classes numbered in order of first appearance, and the
/// first position of each class.
fn classes(keys: &[(usize, u64)]) -> (Vec<u32>, Vec<usize>) {
    let mut seen = std::collections::HashMap::new();
    let mut first = Vec::new();
    let ids = keys
        .iter()
        .enumerate()
        .map(|(x, k)| {
            *seen.entry(*k).or_insert_with(|| {
                first.push(x);
                first.len() as u32 - 1
            })
        })
        .collect();
    (ids, first)
}

/// Per-pixel sums of the per-ray weights: `nb` light rows of `na` lights per pixel (grid,
/// `(j, b, i, a)`), or one row of `na` lights (points, `(p, l)`), summed in that order.
fn brightest_of(w: &Weights, nx: usize, ny: usize, na: usize, nb: usize) -> Vec<f64> {
    let (row, col, value) = match w {
        Weights::Point(w) => return w.par_chunks(na).map(|r| r.iter().sum()).collect(),
        Weights::Grid { row, col, value } => (row, col, value),
    };
    let mut out = vec![0.0; nx * ny];
    out.par_chunks_mut(nx).enumerate().for_each(|(j, out_row)| {
        for b in 0..nb {
            let vr = &value[row[j * nb + b] as usize..];
            for (i, o) in out_row.iter_mut().enumerate() {
                *o += col[i * na..(i + 1) * na]
                    .iter()
                    .map(|&c| vr[c as usize])
                    .sum::<f64>();
            }
        }
    });
    out
}

/// The per-ray weights of a scene's light model (see [`Weights`]).
#[allow(clippy::too_many_arguments)]
fn weights(
    scene: &Scene,
    m: &LightModel,
    grid: bool,
    px: &[f64],
    py: &[f64],
    ax: &[f64],
    ay: &[f64],
    lz: &[f64],
) -> Weights {
    let (nx, ny) = (px.len(), py.len());
    if grid {
        let n = m.per_axis();
        let sw: Vec<f64> = m.samples().iter().map(|s| s.weight).collect();
        let (na, nb) = (ax.len(), ay.len());
        let z = lz[0];
        // dx and dy enter the weight only squared, so |dx| (exact) names the same weight.
        let dx: Vec<f64> = (0..nx * na).map(|x| px[x / na] - ax[x % na]).collect();
        let dy: Vec<f64> = (0..ny * nb).map(|x| py[x / nb] - ay[x % nb]).collect();
        // The keys of `scene::weight_bytes`, which counts this table for the scene's check and
        // the up-front estimate.
        let (col, col_first) = classes(
            &(0..nx * na)
                .map(|x| class_key(px, ax, n, x))
                .collect::<Vec<_>>(),
        );
        let (row, row_first) = classes(
            &(0..ny * nb)
                .map(|x| class_key(py, ay, n, x))
                .collect::<Vec<_>>(),
        );
        let cols = col_first.len();
        let mut value = vec![0.0; row_first.len() * cols];
        value
            .par_chunks_mut(cols)
            .zip(&row_first)
            .for_each(|(out, &yb)| {
                let b = yb % nb;
                for (w, &xa) in out.iter_mut().zip(&col_first) {
                    let a = xa % na;
                    *w = sw[(b % n) * n + a % n] * m.ray_weight(dx[xa], dy[yb], z);
                }
            });
        let row = row.into_iter().map(|r| r * cols as u32).collect();
        Weights::Grid { row, col, value }
    } else {
        let sw: Vec<f64> = sampled_positions(scene).iter().map(|q| q.1).collect();
        let nl = ax.len();
        let mut out = vec![0.0; nx * ny * nl];
        out.par_chunks_mut(nl).enumerate().for_each(|(p, row)| {
            let (i, j) = (p % nx, p / nx);
            for (l, w) in row.iter_mut().enumerate() {
                *w = sw[l] * m.ray_weight(px[i] - ax[l], py[j] - ay[l], lz[l]);
            }
        });
        Weights::Point(out)
    }
}

impl Tables {
    /// The tables of `scene` under `model`, for its own kind of lights.
    pub fn new(scene: &Scene, model: Model) -> Tables {
        Tables::build(scene, model, matches!(scene.lights, Lights::Grid(_)))
    }

    /// The general per-light tables even for a grid scene (tests compare the two paths).
    pub fn new_point_path(scene: &Scene, model: Model) -> Tables {
        Tables::build(scene, model, false)
    }

    fn build(scene: &Scene, model: Model, grid: bool) -> Tables {
        let (px, py) = scene.pixel_centers();
        let lm = scene.light_model;
        let (ax, ay, lz): (Vec<f64>, Vec<f64>, Vec<f64>) = match (&scene.lights, grid) {
            (Lights::Grid(g), true) => {
                let (lx, ly) = grid_ray_lights(g, lm.as_ref());
                let n = lx.len().max(ly.len());
                (lx, ly, vec![g.z; n])
            }
            _ => {
                let pos = sampled_positions(scene);
                (
                    pos.iter().map(|q| q.0[0]).collect(),
                    pos.iter().map(|q| q.0[1]).collect(),
                    pos.iter().map(|q| q.0[2]).collect(),
                )
            }
        };
        let (na, nb) = (ax.len(), ay.len());
        let layers = scene
            .layers
            .iter()
            .map(|layer| {
                let table = |ps: &[f64], ls: &[f64], rows: bool| {
                    let n = ps.len() * ls.len();
                    let mut out = vec![(0, 0); model.slabs * n];
                    for (u, &p) in ps.iter().enumerate() {
                        for (v, &l) in ls.iter().enumerate() {
                            for (s, span) in spans(layer, &model, p, l, lz[v], rows)
                                .into_iter()
                                .enumerate()
                            {
                                out[s * n + u * ls.len() + v] = span;
                            }
                        }
                    }
                    out
                };
                LayerTable {
                    cols: layer.cells[0],
                    rows: layer.cells[1],
                    col: table(&px, &ax, false),
                    row: table(&py, &ay, true),
                }
            })
            .collect();
        let weights = lm.map(|m| Arc::new(weights(scene, &m, grid, &px, &py, &ax, &ay, &lz)));
        let scale = match &weights {
            None => (na * if grid { nb } else { 1 }) as f64,
            Some(w) => brightest_of(w, px.len(), py.len(), na, nb)
                .into_iter()
                .fold(0.0, f64::max),
        };
        Tables {
            model,
            nx: px.len(),
            ny: py.len(),
            na,
            nb,
            grid,
            outside_open: scene.outside == crate::scene::Outside::Open,
            layers,
            weights,
            scale,
        }
    }

    /// The brightest image the set-up can make (no layers in the way), in the units of the
    /// engine's `lit`: the light count everywhere for ideal lights.
    pub fn brightest(&self) -> Vec<f64> {
        match &self.weights {
            None => vec![self.scale; self.nx * self.ny],
            Some(w) => brightest_of(w, self.nx, self.ny, self.na, self.nb),
        }
    }

    /// The weight of ray `x` (1 for ideal lights). Grid lights: `x = ((j·nb + b)·nx + i)·na
    /// + a`, the layout of the engine's per-ray words; point lights: `x = p·L + l`.
    pub fn weight(&self, x: usize) -> f64 {
        match self.weights.as_deref() {
            None => 1.0,
            Some(Weights::Point(w)) => w[x],
            Some(Weights::Grid { row, col, value }) => {
                let (jb, ia) = (x / (self.nx * self.na), x % (self.nx * self.na));
                let (j, b) = (jb / self.nb, jb % self.nb);
                value[row[j * self.nb + b] as usize + col[ia] as usize]
            }
        }
    }

    /// The bytes of the tables: every layer's spans and the weights (the arrays the up-front
    /// estimate counts as this renderer's or engine's tables).
    pub fn bytes(&self) -> usize {
        let spans: usize = self.layers.iter().map(|l| l.col.len() + l.row.len()).sum();
        spans * std::mem::size_of::<Span>() + self.weights.as_ref().map_or(0, |w| w.bytes())
    }

    /// Sub-slabs per layer.
    pub fn slabs(&self) -> usize {
        self.model.slabs
    }

    /// 64-bit words per row of light columns.
    pub fn words(&self) -> usize {
        self.na.div_ceil(64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::{Work, estimate};
    use crate::scene::{WS2812B, preset, weight_bytes};

    /// `paper-fig10` under the lego-lamp panel's LED model (2 × 2 samples): the dense table
    /// would be 8 GiB, the class table the engine stores tens of MB.
    fn fig10_panel() -> Scene {
        let mut s = preset("paper-fig10").unwrap();
        s.light_model = Some(WS2812B);
        Scene::new(s).unwrap()
    }

    #[test]
    fn the_scene_counts_the_weight_table_the_engine_stores_exactly() {
        let mut points = preset("lego-lamp").unwrap();
        points.screen.pixels = [24, 24];
        points.lights = Lights::Points(points.light_positions());
        let points = Scene::new(points).unwrap();
        for scene in [
            preset("lego-lamp").unwrap(),
            preset("lego-lamp-film").unwrap(),
            fig10_panel(),
            points,
        ] {
            let t = Tables::new(&scene, Model::of(&scene));
            let stored = t.weights.as_ref().unwrap().bytes();
            let [nx, ny] = scene.screen.pixels;
            let dense = (nx * ny * scene.light_count()) as f64 * 8.0 * {
                let n = scene.light_model.unwrap().per_axis() as f64;
                n * n
            };
            eprintln!(
                "{nx}×{ny} pixels, {} lights: weights {stored} B stored, dense {dense:.3e} B",
                scene.light_count()
            );
            assert_eq!(weight_bytes(&scene), stored as f64);
        }
        assert_eq!(weight_bytes(&preset("small").unwrap()), 0.0);
    }

    #[test]
    fn the_estimate_is_within_a_factor_of_the_tables_the_renderer_allocates() {
        // Scenes with a light model, whose tables (the weights among them) are most of the
        // estimate; without one the per-pixel arrays the estimate adds dominate (plain
        // paper-fig10: 4.1×), which this does not hold.
        for scene in [preset("lego-lamp").unwrap(), fig10_panel()] {
            // A renderer of a built scene holds the built tables and the ideal plane's.
            let mut actual = Tables::new(&scene, Model::of(&scene)).bytes();
            if scene.build.is_some() {
                actual += Tables::new(&scene, Model::IDEAL).bytes();
            }
            let est = estimate(&scene, Work::Render).bytes;
            let ratio = est / actual as f64;
            eprintln!(
                "{}: estimate {est:.3e} B, tables {actual} B, ratio {ratio:.3}",
                scene.screen.pixels[0]
            );
            // The estimate adds the per-pixel and per-cell arrays and counts the built tables
            // twice (a little over on the ideal plane's one sub-slab): over, by under 2×
            // (measured 1.68× on lego-lamp, 1.09× on paper-fig10 under the panel model).
            assert!((1.0..2.0).contains(&ratio), "{ratio}");
        }
    }
}
