//! The shadow of what is printed: layers as transmittance fields (toner dots at printer
//! resolution, or whole cells), each light-to-pixel **beam** integrated over the pixel's area
//! (docs/halftone.md).
//!
//! Point-sampling a 42 µm halftone with one ray per light and pixel is not physics: on
//! `lego-lamp` the rays of neighbouring pixels cross the top layer 1.3 mm apart, and each
//! would see one dot. The light a pixel gets from a point light is the mean, over the pixel's
//! area, of the product of the layers' transmittances along the ray to each point of it. The
//! rays from one light through a square pixel meet layer `k` in a square **footprint**: the
//! pixel scaled by `1 − z_k / z_light` (similar triangles) about the centre ray's crossing.
//!
//! This module takes, per layer, the **mean over the footprint** (exact: box integrals of a
//! piecewise-constant field from its column prefix sums, fractional edges included) and
//! multiplies the layers' means. The product of means equals the mean of the product when at
//! most one layer varies inside its footprint, or when the layers' variations inside the
//! footprints are uncorrelated; neither holds exactly (a cell edge seen by two layers through
//! the same beam, halftone clusters of different scale), so [`beam_shadow`] splits each pixel
//! into `sub × sub` sub-pixels, each with its own smaller footprints, and averages them: as
//! `sub` grows the product of means converges to the mean of the product. `docs/halftone.md`
//! gives the measured difference between `sub` = 1, 2 and 4.
//!
//! Under a light model (docs/lights.md) the lights are the emitters' samples, as the engine
//! samples them, and each beam carries the engine's per-ray weight taken at its sub-pixel's
//! centre; brightness is divided by the brightest pixel of the same beams with no layers.
//!
//! Cost: per pixel row, light row and layer one pass over the layer's field width (the
//! strip's column sums) and one lookup per pixel column and light column; memory: one u16 per
//! printer dot of every layer (the column prefix sums).

use rayon::prelude::*;

use super::Shadow;
use crate::design::Design;
use crate::export::halftone::{self, Raster, boundaries, dot_mm};
use crate::grid::transmittance;
use crate::scene::{Layer, Lights, Outside, Scene, crossing, grid_light_axes};

/// Column prefix sums of a layer's darkness (1 − transmittance).
#[derive(Debug, Clone)]
enum Prefix {
    /// Toner dots: `rows[y·w + x]` = dots in column x above row y; every dot darkens by
    /// `darkness` (1 − the toner's transmittance).
    Counts { rows: Vec<u16>, darkness: f64 },
    /// Any darkness per texel (whole cells of a continuous design).
    Values(Vec<f64>),
}

/// One layer's transmittance as a field of rectangular texels over its cell area.
#[derive(Debug, Clone)]
pub struct Field {
    /// Installation x of the field's left edge and y of its top edge, in mm.
    origin: [f64; 2],
    /// Texel width and height in mm.
    texel: [f64; 2],
    width: usize,
    height: usize,
    pre: Prefix,
}

impl Field {
    /// The printed halftone of `layer`: every toner dot passes `toner` (the film's τ_min),
    /// the clear film 1. The raster's dot (0, 0) sits at the layer's left, top corner.
    pub fn dots(layer: &Layer, raster: &Raster, dpi: u32, toner: f64) -> Field {
        let (w, h) = (raster.width, raster.height);
        assert!(h < usize::from(u16::MAX), "column counts fit u16");
        let mut rows = vec![0u16; (h + 1) * w];
        for y in 0..h {
            for x in 0..w {
                rows[(y + 1) * w + x] = rows[y * w + x] + u16::from(raster.get(x, y));
            }
        }
        let d = dot_mm(dpi);
        Field {
            origin: left_top(layer),
            texel: [d, d],
            width: w,
            height: h,
            pre: Prefix::Counts {
                rows,
                darkness: 1.0 - toner,
            },
        }
    }

    /// A layer of whole cells passing `transmittance` each (row-major, in [0, 1]): the
    /// continuous design the halftone prints, for comparing like with like.
    pub fn cells(layer: &Layer, transmittance: &[f64]) -> Field {
        let [w, h] = layer.cells;
        assert_eq!(transmittance.len(), w * h);
        let mut rows = vec![0.0; (h + 1) * w];
        for y in 0..h {
            for x in 0..w {
                rows[(y + 1) * w + x] = rows[y * w + x] + (1.0 - transmittance[y * w + x]);
            }
        }
        Field {
            origin: left_top(layer),
            texel: layer.pitch(),
            width: w,
            height: h,
            pre: Prefix::Values(rows),
        }
    }

    /// Column prefix `P(v, x)` at fractional row `v` in `[0, height]` (linear between rows:
    /// exact for a field constant on each texel).
    #[inline]
    fn column(&self, v: f64, x: usize) -> f64 {
        let y = (v.floor() as usize).min(self.height);
        let f = v - y as f64;
        let w = self.width;
        let at = |row: usize| match &self.pre {
            Prefix::Counts { rows, .. } => f64::from(rows[row * w + x]),
            Prefix::Values(rows) => rows[row * w + x],
        };
        let a = at(y);
        if f > 0.0 && y < self.height {
            a + f * (at(y + 1) - a)
        } else {
            a
        }
    }

    fn darkness_scale(&self) -> f64 {
        match &self.pre {
            Prefix::Counts { darkness, .. } => *darkness,
            Prefix::Values(_) => 1.0,
        }
    }
}

fn left_top(layer: &Layer) -> [f64; 2] {
    [
        layer.center[0] - layer.size[0] / 2.0,
        layer.center[1] + layer.size[1] / 2.0,
    ]
}

/// The halftone rasters of a design's dot fields are laid on the cell boundaries of
/// [`crate::export::halftone::boundaries`]; a field covers `[0, width]` texels, which for dots
/// may overhang the layer's edge by under half a dot (the last cell's dots), as printed.
pub fn dot_field_extent(layer: &Layer, dpi: u32) -> [usize; 2] {
    let d = dot_mm(dpi);
    let [px, py] = layer.pitch();
    [
        boundaries(layer.cells[0], px, d)[layer.cells[0]],
        boundaries(layer.cells[1], py, d)[layer.cells[1]],
    ]
}

/// Footprint interval of one axis in texel units: `(lo, hi)`, lo ≤ hi.
type Interval = (f64, f64);

/// The light each pixel of `scene`'s screen gets through `fields` (one per scene layer),
/// each beam's footprints averaged per layer, pixels split into `sub × sub` sub-pixels
/// (`sub` ≥ 1). Same units as [`super::Renderer::physical`]: `lit` sums the lights.
pub fn beam_shadow(scene: &Scene, fields: &[Field], sub: usize) -> Shadow {
    assert_eq!(fields.len(), scene.layers.len(), "one field per layer");
    assert!(sub >= 1);
    let s = &scene.screen;
    let [nx, ny] = s.pixels;
    let (vx, vy) = (nx * sub, ny * sub);
    let (pw, ph) = (s.size[0] / vx as f64, s.size[1] / vy as f64);
    // Sub-pixel edges: x left to right, y top to bottom.
    let x_lo: Vec<f64> = (0..vx)
        .map(|i| s.center[0] - s.size[0] / 2.0 + i as f64 * pw)
        .collect();
    let y_hi: Vec<f64> = (0..vy)
        .map(|j| s.center[1] + s.size[1] / 2.0 - j as f64 * ph)
        .collect();
    // Lights as (columns, rows): a grid pairs every column with every row; points pair light
    // l's column l with its row l only. Under a light model the lights are the emitters'
    // samples, laid out as the engine lays them (`render::tables`): for a grid one tensor grid
    // of sample columns `a·n + s` and rows `b·n + s`, for points each light's samples in turn.
    let lm = scene.light_model;
    let (lx, ly, lz, grid, sample_w): (Vec<f64>, Vec<f64>, Vec<f64>, bool, Vec<f64>) =
        match &scene.lights {
            Lights::Grid(g) => {
                let (ax, ay) = grid_light_axes(g);
                let (o, sw) = lm.map_or((vec![0.0], vec![1.0]), |m| {
                    (
                        m.axis_offsets(),
                        m.samples().iter().map(|s| s.weight).collect(),
                    )
                });
                let ax: Vec<f64> = ax
                    .iter()
                    .flat_map(|&x| o.iter().map(move |&d| x + d))
                    .collect();
                let ay: Vec<f64> = ay
                    .iter()
                    .flat_map(|&y| o.iter().map(move |&d| y - d))
                    .collect();
                let n = ax.len().max(ay.len());
                (ax, ay, vec![g.z; n], true, sw)
            }
            Lights::Points(_) => {
                let pos = super::tables::sampled_positions(scene);
                (
                    pos.iter().map(|q| q.0[0]).collect(),
                    pos.iter().map(|q| q.0[1]).collect(),
                    pos.iter().map(|q| q.0[2]).collect(),
                    false,
                    pos.iter().map(|q| q.1).collect(),
                )
            }
        };
    let per_axis = lm.map_or(1, |m| m.per_axis());
    // The weight of the beam from light column a (or light a) and row b to sub-pixel (i, j),
    // taken at the sub-pixel's centre: the engine's per-ray weight (sample weight × profile ×
    // falloff); 1 for ideal lights.
    let beam_weight = |i: usize, j: usize, a: usize, b: usize| -> f64 {
        let Some(m) = lm else { return 1.0 };
        let (cx, cy) = (x_lo[i] + pw / 2.0, y_hi[j] - ph / 2.0);
        if grid {
            let n = per_axis;
            sample_w[(b % n) * n + a % n] * m.ray_weight(cx - lx[a], cy - ly[b], lz[0])
        } else {
            sample_w[a] * m.ray_weight(cx - lx[a], cy - ly[a], lz[a])
        }
    };
    let (na, nb) = (lx.len(), ly.len());
    let open = scene.outside == Outside::Open;
    // Footprint tables per layer: x[(i·na + a)] and y[(j·nb + b)] in texel units (v down).
    let tables: Vec<(Vec<Interval>, Vec<Interval>)> = scene
        .layers
        .iter()
        .zip(fields)
        .map(|(layer, f)| {
            let xt = (0..vx)
                .flat_map(|i| {
                    let x_lo = &x_lo;
                    let (lx, lz) = (&lx, &lz);
                    (0..na).map(move |a| {
                        let z = if grid { lz[0] } else { lz[a] };
                        let u0 = (crossing(x_lo[i], lx[a], layer.z, z) - f.origin[0]) / f.texel[0];
                        let u1 =
                            (crossing(x_lo[i] + pw, lx[a], layer.z, z) - f.origin[0]) / f.texel[0];
                        (u0.min(u1), u0.max(u1))
                    })
                })
                .collect();
            let yt = (0..vy)
                .flat_map(|j| {
                    let y_hi = &y_hi;
                    let (ly, lz) = (&ly, &lz);
                    (0..nb).map(move |b| {
                        let z = if grid { lz[0] } else { lz[b] };
                        let v0 = (f.origin[1] - crossing(y_hi[j], ly[b], layer.z, z)) / f.texel[1];
                        let v1 =
                            (f.origin[1] - crossing(y_hi[j] - ph, ly[b], layer.z, z)) / f.texel[1];
                        (v0.min(v1), v0.max(v1))
                    })
                })
                .collect();
            (xt, yt)
        })
        .collect();

    // Per sub-pixel row: the light it gets and, under a light model, its brightest value (no
    // layers: the weights' sum), whose pixel maximum is the divisor of brightness.
    let rows: Vec<(Vec<f64>, Vec<f64>)> = (0..vy)
        .into_par_iter()
        .map(|j| {
            let mut lit = vec![0.0; vx];
            let mut bright = vec![0.0; if lm.is_some() { vx } else { 0 }];
            let cols = if grid { na } else { 1 };
            let mut acc = vec![1.0; vx * cols];
            let mut strip: Vec<f64> = Vec::new();
            for b in 0..nb {
                acc.fill(1.0);
                for (k, f) in fields.iter().enumerate() {
                    let (xt, yt) = &tables[k];
                    let (v0, v1) = yt[j * nb + b];
                    let (c0, c1) = (
                        v0.clamp(0.0, f.height as f64),
                        v1.clamp(0.0, f.height as f64),
                    );
                    let inside_v = c1 - c0;
                    // Q(x) = darkness integral over columns [0, x) of the strip [c0, c1].
                    strip.clear();
                    strip.push(0.0);
                    if inside_v > 0.0 {
                        let mut q = 0.0;
                        for x in 0..f.width {
                            q += f.column(c1, x) - f.column(c0, x);
                            strip.push(q);
                        }
                    }
                    let scale = f.darkness_scale();
                    let q_at = |u: f64| {
                        let x = (u.floor() as usize).min(f.width);
                        let fr = u - x as f64;
                        if inside_v <= 0.0 {
                            0.0
                        } else if fr > 0.0 && x < f.width {
                            strip[x] + fr * (strip[x + 1] - strip[x])
                        } else {
                            strip[x]
                        }
                    };
                    for i in 0..vx {
                        for a in 0..cols {
                            let la = if grid { a } else { b };
                            let (u0, u1) = xt[i * na + la];
                            let area = (u1 - u0) * (v1 - v0);
                            let (d0, d1) =
                                (u0.clamp(0.0, f.width as f64), u1.clamp(0.0, f.width as f64));
                            let inside = (d1 - d0) * inside_v;
                            let dark = scale * (q_at(d1) - q_at(d0));
                            // Transmitted fraction of the footprint: clear field minus its
                            // darkness, plus the housing beyond the grid when it is open.
                            let passed = inside - dark + if open { area - inside } else { 0.0 };
                            acc[i * cols + a] *= if area > 0.0 {
                                (passed / area).clamp(0.0, 1.0)
                            } else {
                                0.0
                            };
                        }
                    }
                }
                for i in 0..vx {
                    let beams = &acc[i * cols..(i + 1) * cols];
                    if lm.is_none() {
                        lit[i] += beams.iter().sum::<f64>();
                        continue;
                    }
                    for (a, v) in beams.iter().enumerate() {
                        let la = if grid { a } else { b };
                        let w = beam_weight(i, j, la, b);
                        lit[i] += w * v;
                        bright[i] += w;
                    }
                }
            }
            (lit, bright)
        })
        .collect();
    // Average the sub-pixels of each pixel.
    let mut lit = vec![0.0; nx * ny];
    let mut bright = vec![0.0; nx * ny];
    let n = (sub * sub) as f64;
    for (vj, (row, brow)) in rows.iter().enumerate() {
        for (vi, v) in row.iter().enumerate() {
            lit[(vj / sub) * nx + vi / sub] += v / n;
        }
        for (vi, v) in brow.iter().enumerate() {
            bright[(vj / sub) * nx + vi / sub] += v / n;
        }
    }
    // Ideal lights: the light count exactly (as the engine); a light model: the brightest
    // pixel of the same beams with no layers, so a clear stack's brightest pixel is 1.
    let scale = match lm {
        None => scene.light_count() as f64,
        Some(_) => bright.into_iter().fold(0.0, f64::max),
    };
    Shadow {
        width: nx,
        height: ny,
        lights: scene.light_count(),
        scale,
        lit,
    }
}

/// Each cell's transmittance in layer `k` of `design`: its gray level's, or τ_min (film) / 0
/// for a blocker and 1 for a portal.
pub fn cell_transmittance(design: &Design, k: usize) -> Vec<f64> {
    let tau = design
        .scene
        .build
        .map_or(0.0, |b| b.blocker_transmittance());
    match design.gray_layer(k) {
        Some(g) => g.level.iter().map(|&l| transmittance(l, tau)).collect(),
        None => design.layers[k]
            .blocker
            .iter()
            .map(|&b| if b { tau } else { 1.0 })
            .collect(),
    }
}

/// The layers of `design` as printed at `dpi`: every gray film layer as its halftone
/// ([`crate::export::halftone::design_rasters`], each toner dot passing τ_min: the nominal dots
/// of the linear tone curve; a measured curve's dot gain is not modelled dot by dot), binary
/// layers as their cells (the sheets draw them as exact outlines).
pub fn printed_fields(design: &Design, dpi: u32) -> Vec<Field> {
    let tau = design
        .scene
        .build
        .map_or(0.0, |b| b.blocker_transmittance());
    halftone::design_rasters(design, dpi)
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let layer = &design.scene.layers[k];
            match r {
                Some(r) => Field::dots(layer, r, dpi, tau),
                None => Field::cells(layer, &cell_transmittance(design, k)),
            }
        })
        .collect()
}

/// The layers of `design` as continuous cells (what the optimiser predicted), for the same
/// beam integration.
pub fn cell_fields(design: &Design) -> Vec<Field> {
    (0..design.layers.len())
        .map(|k| Field::cells(&design.scene.layers[k], &cell_transmittance(design, k)))
        .collect()
}

#[cfg(test)]
mod tests;
