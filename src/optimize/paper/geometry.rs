//! Which cells each pixel's rays cross, stored both ways round, for the fractional potential.
//!
//! Flipping one cell changes the fractional potential Î only in that cell's footprint and by an
//! integer count of rays per pixel. For grid lights the count factorises, `n(c, i)·n(r, j)`, with
//! `n(c, i)` the number of light columns whose ray from pixel column i crosses cell column c, so
//! the squared-error change of every cell comes from two small sparse matrix products per layer
//! (`NYᵀ · R · NX`). Arbitrary point lights keep one sparse list per pixel and per cell instead.
//! Counts are integers, so the open-ray sums here equal the renderer's to the last bit.

use rayon::prelude::*;

use crate::grid::LayerGrid;
use crate::render::grid_maps;
use crate::scene::{Lights, Outside, Scene, crossing};

/// A sparse incidence in both directions: for each "pixel" the (cell, count) pairs and for each
/// cell the (pixel, count) pairs, in compressed rows. Pixel and cell are generic indices.
#[derive(Debug, Clone)]
struct Incidence {
    pix_start: Vec<usize>,
    pix: Vec<(u32, u32)>,
    cell_start: Vec<usize>,
    cell: Vec<(u32, u32)>,
}

impl Incidence {
    /// From per-pixel lists (cells sorted, counts > 0).
    fn from_pixel_lists(lists: Vec<Vec<(u32, u32)>>, n_cells: usize) -> Incidence {
        let mut pix_start = Vec::with_capacity(lists.len() + 1);
        let mut pix = Vec::new();
        let mut per_cell = vec![0usize; n_cells + 1];
        pix_start.push(0);
        for l in &lists {
            for &(c, _) in l {
                per_cell[c as usize + 1] += 1;
            }
            pix.extend_from_slice(l);
            pix_start.push(pix.len());
        }
        for c in 0..n_cells {
            per_cell[c + 1] += per_cell[c];
        }
        let cell_start = per_cell.clone();
        let mut fill = per_cell;
        let mut cell = vec![(0u32, 0u32); pix.len()];
        for (p, l) in lists.iter().enumerate() {
            for &(c, n) in l {
                cell[fill[c as usize]] = (p as u32, n);
                fill[c as usize] += 1;
            }
        }
        Incidence {
            pix_start,
            pix,
            cell_start,
            cell,
        }
    }

    #[inline]
    fn of_pixel(&self, p: usize) -> &[(u32, u32)] {
        &self.pix[self.pix_start[p]..self.pix_start[p + 1]]
    }

    #[inline]
    fn of_cell(&self, c: usize) -> &[(u32, u32)] {
        &self.cell[self.cell_start[c]..self.cell_start[c + 1]]
    }
}

/// Run-length counts of the cell indices in `cells` (−1 = outside, skipped), sorted by cell.
fn counts(cells: &mut Vec<i32>) -> Vec<(u32, u32)> {
    cells.retain(|&c| c >= 0);
    cells.sort_unstable();
    let mut out: Vec<(u32, u32)> = Vec::new();
    for &c in cells.iter() {
        match out.last_mut() {
            Some((last, n)) if *last == c as u32 => *n += 1,
            _ => out.push((c as u32, 1)),
        }
    }
    out
}

/// One axis of one layer for grid lights: pixel columns (or rows) against cell columns (or rows).
#[derive(Debug, Clone)]
struct Axis {
    inc: Incidence,
    /// Per pixel column (row): how many light columns (rows) cross the layer inside its grid.
    inside: Vec<u32>,
}

fn axis(map: &[i32], n_pix: usize, n_lights: usize, n_cells: usize) -> Axis {
    let mut inside = Vec::with_capacity(n_pix);
    let lists = (0..n_pix)
        .map(|i| {
            let mut v = map[i * n_lights..(i + 1) * n_lights].to_vec();
            let l = counts(&mut v);
            inside.push(l.iter().map(|x| x.1).sum());
            l
        })
        .collect();
    Axis {
        inc: Incidence::from_pixel_lists(lists, n_cells),
        inside,
    }
}

#[derive(Debug, Clone)]
enum Kind {
    /// Per layer: the x axis and the y axis; light columns and rows.
    Grid {
        axes: Vec<(Axis, Axis)>,
        na: usize,
        nb: usize,
    },
    /// Per layer: pixel (row-major) against cell (row-major) incidences.
    Points(Vec<Incidence>),
}

/// Ray incidences of a scene, built once per optimisation.
#[derive(Debug, Clone)]
pub struct Geometry {
    pub nx: usize,
    pub ny: usize,
    pub lights: usize,
    /// Cell columns and rows per layer.
    pub cells: Vec<[usize; 2]>,
    outside_open: bool,
    kind: Kind,
    /// Per layer and cell: Σ_p n_p², the squared footprint that makes ΔE's quadratic term.
    sq: Vec<Vec<f64>>,
}

impl Geometry {
    /// The fast separable tables for grid lights, the general sparse lists for point lights.
    pub fn new(scene: &Scene) -> Geometry {
        match scene.lights {
            Lights::Grid(_) => Geometry::grid(scene),
            Lights::Points(_) => Geometry::points(scene),
        }
    }

    /// The general point-light path, even for a grid scene (tests compare the two).
    pub fn points(scene: &Scene) -> Geometry {
        let [nx, ny] = scene.screen.pixels;
        let lights = scene.light_positions();
        let nl = lights.len();
        let (px, py) = scene.pixel_centers();
        let incs: Vec<Incidence> = scene
            .layers
            .par_iter()
            .map(|layer| {
                let col: Vec<i32> = px
                    .iter()
                    .flat_map(|&x| lights.iter().map(move |q| (x, q)))
                    .map(|(x, q)| idx(layer.column_at(crossing(x, q[0], layer.z, q[2]))))
                    .collect();
                let row: Vec<i32> = py
                    .iter()
                    .flat_map(|&y| lights.iter().map(move |q| (y, q)))
                    .map(|(y, q)| idx(layer.row_at(crossing(y, q[1], layer.z, q[2]))))
                    .collect();
                let cols = layer.cells[0] as i32;
                let mut lists = Vec::with_capacity(nx * ny);
                let mut buf = Vec::with_capacity(nl);
                for j in 0..ny {
                    for i in 0..nx {
                        buf.clear();
                        for l in 0..nl {
                            let (c, r) = (col[i * nl + l], row[j * nl + l]);
                            buf.push(if c < 0 || r < 0 { -1 } else { r * cols + c });
                        }
                        lists.push(counts(&mut buf));
                    }
                }
                Incidence::from_pixel_lists(lists, layer.len())
            })
            .collect();
        let sq = incs
            .iter()
            .zip(&scene.layers)
            .map(|(inc, layer)| {
                (0..layer.len())
                    .map(|c| {
                        inc.of_cell(c)
                            .iter()
                            .map(|&(_, n)| (n as f64) * (n as f64))
                            .sum()
                    })
                    .collect()
            })
            .collect();
        Geometry {
            nx,
            ny,
            lights: nl,
            cells: scene.layers.iter().map(|l| l.cells).collect(),
            outside_open: scene.outside == Outside::Open,
            kind: Kind::Points(incs),
            sq,
        }
    }

    fn grid(scene: &Scene) -> Geometry {
        let [nx, ny] = scene.screen.pixels;
        let maps = grid_maps(scene);
        let axes: Vec<(Axis, Axis)> = maps
            .layers
            .iter()
            .zip(&scene.layers)
            .map(|(m, l)| {
                (
                    axis(&m.col, nx, maps.na, l.cells[0]),
                    axis(&m.row, ny, maps.nb, l.cells[1]),
                )
            })
            .collect();
        let sq = axes
            .iter()
            .zip(&scene.layers)
            .map(|((x, y), l)| {
                let s = |a: &Axis, c: usize| -> f64 {
                    a.inc
                        .of_cell(c)
                        .iter()
                        .map(|&(_, n)| (n as f64) * (n as f64))
                        .sum()
                };
                let sx: Vec<f64> = (0..l.cells[0]).map(|c| s(x, c)).collect();
                let sy: Vec<f64> = (0..l.cells[1]).map(|r| s(y, r)).collect();
                let mut out = Vec::with_capacity(l.len());
                for &b in &sy {
                    for &a in &sx {
                        out.push(a * b);
                    }
                }
                out
            })
            .collect();
        Geometry {
            nx,
            ny,
            lights: maps.na * maps.nb,
            cells: scene.layers.iter().map(|l| l.cells).collect(),
            outside_open: scene.outside == Outside::Open,
            kind: Kind::Grid {
                axes,
                na: maps.na,
                nb: maps.nb,
            },
            sq,
        }
    }

    /// Number of layers N.
    pub fn layer_count(&self) -> usize {
        self.cells.len()
    }

    /// Σ over layers of the number of lights each pixel sees through that layer alone; the
    /// fractional potential is this divided by N·L.
    pub fn open_sum(&self, layers: &[LayerGrid]) -> Vec<u32> {
        let mut sum = vec![0u32; self.nx * self.ny];
        for (k, g) in layers.iter().enumerate() {
            let open = self.layer_open(k, g);
            for (s, o) in sum.iter_mut().zip(open) {
                *s += o;
            }
        }
        sum
    }

    fn layer_open(&self, k: usize, g: &LayerGrid) -> Vec<u32> {
        let (nx, ny) = (self.nx, self.ny);
        let outside = self.outside_open;
        match &self.kind {
            Kind::Grid { axes, na, nb } => {
                let (ax, ay) = &axes[k];
                let rows = g.rows;
                // P[r][i]: open rays through cell row r from pixel column i, per light row.
                let mut p = vec![0u32; rows * nx];
                p.par_chunks_mut(nx).enumerate().for_each(|(r, out)| {
                    let row = &g.blocker[r * g.cols..(r + 1) * g.cols];
                    for (i, o) in out.iter_mut().enumerate() {
                        *o = ax
                            .inc
                            .of_pixel(i)
                            .iter()
                            .filter(|&&(c, _)| !row[c as usize])
                            .map(|&(_, n)| n)
                            .sum();
                    }
                });
                let mut out = vec![0u32; nx * ny];
                out.par_chunks_mut(nx).enumerate().for_each(|(j, o)| {
                    for &(r, n) in ay.inc.of_pixel(j) {
                        let src = &p[r as usize * nx..(r as usize + 1) * nx];
                        for (v, s) in o.iter_mut().zip(src) {
                            *v += n * s;
                        }
                    }
                    if outside {
                        let iy = ay.inside[j];
                        for (i, v) in o.iter_mut().enumerate() {
                            *v += (na * nb) as u32 - ax.inside[i] * iy;
                        }
                    }
                });
                out
            }
            Kind::Points(incs) => {
                let inc = &incs[k];
                let l = self.lights as u32;
                (0..nx * ny)
                    .into_par_iter()
                    .map(|p| {
                        let mut inside = 0;
                        let mut open = 0;
                        for &(c, n) in inc.of_pixel(p) {
                            inside += n;
                            if !g.blocker[c as usize] {
                                open += n;
                            }
                        }
                        if outside { open + l - inside } else { open }
                    })
                    .collect()
            }
        }
    }

    /// For layer k: `G[cell] = Σ_p n_p(cell)·R_p`, the correlation of the residual `R` (per
    /// pixel) with every cell's footprint.
    pub fn correlate(&self, k: usize, residual: &[f64]) -> Vec<f64> {
        self.correlate_by(k, residual, |n| n as f64)
    }

    /// For layer k: `Σ_p n_p(cell)²·v_p` per cell (the quadratic term of a pixel-weighted ΔE).
    pub fn correlate_squared(&self, k: usize, values: &[f64]) -> Vec<f64> {
        self.correlate_by(k, values, |n| (n as f64) * (n as f64))
    }

    /// For layer k: `Σ_p w(n_p(cell))·v_p` per cell. A grid's incidence is the product of its
    /// axes' (`n = n_x·n_y`), and so is `w` of it for the two weights above (`n`, `n²`).
    fn correlate_by(&self, k: usize, values: &[f64], w: impl Fn(u32) -> f64 + Sync) -> Vec<f64> {
        let (nx, ny) = (self.nx, self.ny);
        let [cols, rows] = self.cells[k];
        match &self.kind {
            Kind::Grid { axes, .. } => {
                let (ax, ay) = &axes[k];
                // M = V · W(NX) (pixel rows × cell columns), then G = W(NY)ᵀ · M.
                let mut m = vec![0.0f64; ny * cols];
                m.par_chunks_mut(cols).enumerate().for_each(|(j, out)| {
                    let vrow = &values[j * nx..(j + 1) * nx];
                    for (c, o) in out.iter_mut().enumerate() {
                        *o = ax
                            .inc
                            .of_cell(c)
                            .iter()
                            .map(|&(i, n)| w(n) * vrow[i as usize])
                            .sum();
                    }
                });
                let mut g = vec![0.0f64; rows * cols];
                g.par_chunks_mut(cols).enumerate().for_each(|(r, out)| {
                    for &(j, n) in ay.inc.of_cell(r) {
                        let src = &m[j as usize * cols..(j as usize + 1) * cols];
                        let n = w(n);
                        for (o, s) in out.iter_mut().zip(src) {
                            *o += n * s;
                        }
                    }
                });
                g
            }
            Kind::Points(incs) => {
                let inc = &incs[k];
                (0..rows * cols)
                    .into_par_iter()
                    .map(|c| {
                        inc.of_cell(c)
                            .iter()
                            .map(|&(p, n)| w(n) * values[p as usize])
                            .sum()
                    })
                    .collect()
            }
        }
    }

    /// Σ_p n_p(cell)² per cell of layer k.
    pub fn footprint_sq(&self, k: usize) -> &[f64] {
        &self.sq[k]
    }

    /// Call `f(pixel, count)` for every pixel whose rays cross `cell` of layer k, with the
    /// number of such rays.
    pub fn for_each_footprint(&self, k: usize, cell: usize, mut f: impl FnMut(usize, u32)) {
        match &self.kind {
            Kind::Grid { axes, .. } => {
                let (ax, ay) = &axes[k];
                let cols = self.cells[k][0];
                let (c, r) = (cell % cols, cell / cols);
                for &(j, ny) in ay.inc.of_cell(r) {
                    for &(i, nx) in ax.inc.of_cell(c) {
                        f(j as usize * self.nx + i as usize, nx * ny);
                    }
                }
            }
            Kind::Points(incs) => {
                for &(p, n) in incs[k].of_cell(cell) {
                    f(p as usize, n);
                }
            }
        }
    }

    /// Call `f(cell)` for every cell of layer k that a ray from `pixel` to some light crosses
    /// (the pixel's gateway in that layer).
    pub fn for_each_gateway(&self, k: usize, pixel: usize, mut f: impl FnMut(usize)) {
        match &self.kind {
            Kind::Grid { axes, .. } => {
                let (ax, ay) = &axes[k];
                let cols = self.cells[k][0];
                let (i, j) = (pixel % self.nx, pixel / self.nx);
                for &(r, _) in ay.inc.of_pixel(j) {
                    for &(c, _) in ax.inc.of_pixel(i) {
                        f(r as usize * cols + c as usize);
                    }
                }
            }
            Kind::Points(incs) => {
                for &(c, _) in incs[k].of_pixel(pixel) {
                    f(c as usize);
                }
            }
        }
    }
}

fn idx(v: Option<usize>) -> i32 {
    v.map_or(-1, |c| c as i32)
}
