//! Halftoning film layers: each cell's transmittance as toner dots at the printer's
//! resolution (docs/halftone.md).
//!
//! A cell of level `l` (0 = darkest, 255 = clear) should pass `t = τ_min + (1 − τ_min)·l/255`;
//! the film's tone curve ([`ToneCurve::coverage`]) says which fraction of the cell's area the
//! toner must cover for that. The printer's dots form a lattice of pitch `25.4 / dpi` mm laid
//! from the layer's left and top edges; each dot belongs to the cell that holds its centre, so
//! every cell owns a block of whole dots and no cell's toner lands in a neighbour.
//!
//! The screen is a **clustered dot** fitted to each cell: the cell's block is split into
//! `n × m` equal clusters about [`CLUSTER_MM`] wide (`n = round(block width / cluster)`, so no
//! cluster is cut by the cell's edge), each cluster grows a Euclidean dot from its centre
//! (round dots up to half coverage, then round holes), and the cell prints exactly
//! `round(coverage · dots)` of its dots, the ones earliest in that growth order. Why clustered
//! and not error diffusion: laser toner does not hold isolated 42 µm dots (it fuses them into
//! their neighbours or drops them, a large, unrepeatable dot gain), while dots of a few tenths
//! of a millimetre print the same way each time, so the measured tone curve stays valid; the
//! shadow cannot see the difference in texture, since every screen pixel's beam covers a
//! millimetre or more of each layer (docs/halftone.md measures it). Deterministic: no
//! randomness, ties broken by a fixed cluster order.

pub mod calibration;

use std::collections::HashMap;

use crate::design::Design;
use crate::export::ExportError;
use crate::grid::transmittance;
use crate::scene::{Build, Layer, Scene, ToneCurve};

/// The printer resolution `export` uses unless told otherwise (dots per inch).
pub const DEFAULT_DPI: u32 = 600;
/// Fewest printer dots along a cell's side: below it a cell cannot hold a clustered dot with
/// more than a handful of tones.
pub const MIN_DOTS_PER_CELL: f64 = 8.0;
/// Highest resolution taken: what laser and photo printers resolve (beyond it a 1-bit image of
/// a 400 mm layer passes a gigabyte).
pub const MAX_DPI: u32 = 2400;
/// Most printer dots over all film layers of one export (a gigadot ceiling keeps the
/// packed bits, and the render's column sums, within a few hundred megabytes).
pub const MAX_DOTS: u64 = 1 << 30;
/// Target cluster pitch in mm: 8 dots at 600 dpi (75 lines per inch), a dot laser toner
/// holds.
pub const CLUSTER_MM: f64 = 0.34;

/// A 1-bit picture at printer resolution, row-major from the top; `true` = toner.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Raster {
    pub width: usize,
    pub height: usize,
    /// 64-dot words per row.
    words: usize,
    bits: Vec<u64>,
}

impl Raster {
    /// An empty (clear) raster.
    pub fn new(width: usize, height: usize) -> Raster {
        let words = width.div_ceil(64);
        Raster {
            width,
            height,
            words,
            bits: vec![0; words * height],
        }
    }

    /// Whether dot (x, y) holds toner.
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> bool {
        self.bits[y * self.words + x / 64] >> (x % 64) & 1 == 1
    }

    #[inline]
    pub fn set(&mut self, x: usize, y: usize) {
        self.bits[y * self.words + x / 64] |= 1 << (x % 64);
    }

    /// Number of toner dots.
    pub fn count(&self) -> u64 {
        self.bits.iter().map(|w| u64::from(w.count_ones())).sum()
    }

    /// Toner dots of row `y` in columns `[x0, x1)`.
    pub fn count_row(&self, y: usize, x0: usize, x1: usize) -> u32 {
        (x0..x1).filter(|&x| self.get(x, y)).count() as u32
    }

    /// The 64 dots of row `y` from column `x` on (columns outside the raster clear), bit i
    /// being column `x + i`.
    #[inline]
    fn word_at(&self, y: usize, x: i64) -> u64 {
        let row = &self.bits[y * self.words..(y + 1) * self.words];
        let word = |i: i64| -> u64 {
            if i < 0 || i >= self.words as i64 {
                0
            } else {
                row[i as usize]
            }
        };
        let (i, s) = (x.div_euclid(64), x.rem_euclid(64) as u32);
        let lo = word(i) >> s;
        let hi = if s == 0 { 0 } else { word(i + 1) << (64 - s) };
        // Bits past the raster's width are padding, always clear.
        lo | hi
    }

    /// The dots of rows `[y0, y0 + h)` and columns `[x0, x0 + w)` (clipped to the raster; the
    /// rest clear), as a new raster of `w × h`.
    pub fn crop(&self, x0: i64, y0: i64, w: usize, h: usize) -> Raster {
        let mut out = Raster::new(w, h);
        for v in 0..h {
            let y = y0 + v as i64;
            if y < 0 || y >= self.height as i64 {
                continue;
            }
            for ow in 0..out.words {
                let mut word = self.word_at(y as usize, x0 + 64 * ow as i64);
                let left = w - 64 * ow;
                if left < 64 {
                    word &= (1u64 << left) - 1;
                }
                out.bits[v * out.words + ow] = word;
            }
        }
        out
    }

    /// Rows packed 8 dots a byte, most significant bit first, each row padded to a whole
    /// byte; toner is a 1 bit when `toner_is_one`, a 0 bit otherwise.
    pub fn packed(&self, toner_is_one: bool) -> Vec<u8> {
        let row_bytes = self.width.div_ceil(8);
        let mut out = Vec::with_capacity(row_bytes * self.height);
        for y in 0..self.height {
            let row = &self.bits[y * self.words..(y + 1) * self.words];
            for b in 0..row_bytes {
                // Column x is bit x % 64 of its word; a byte wants column 8b first (its MSB).
                // Padding bits past the width are clear, so inverted they read as clear too.
                let byte = ((row[b / 8] >> (8 * (b % 8))) as u8).reverse_bits();
                out.push(if toner_is_one { byte } else { !byte });
            }
        }
        out
    }

    /// Rows as PNG's 1-bit gray wants them (1 = white = clear, 0 = black = toner), which is
    /// also what a PDF image mask paints with its default decode (0 = paint).
    pub fn packed_white_is_one(&self) -> Vec<u8> {
        self.packed(false)
    }
}

/// The dot boundaries of a layer along one axis: dot columns `[b[c], b[c + 1])` belong to cell
/// `c` (the cells holding the dots' centres). `pitch` in mm, `dot` in mm.
pub fn boundaries(cells: usize, pitch: f64, dot: f64) -> Vec<usize> {
    (0..=cells)
        .map(|c| ((c as f64 * pitch / dot) - 0.5).ceil().max(0.0) as usize)
        .collect()
}

/// Dot pitch in mm at `dpi`.
pub fn dot_mm(dpi: u32) -> f64 {
    25.4 / f64::from(dpi)
}

/// Refuse a resolution outside `[1, MAX_DPI]` (every film export: the calibration page is
/// printed at it).
pub fn check_dpi_range(dpi: u32) -> Result<(), ExportError> {
    if dpi == 0 || dpi > MAX_DPI {
        return Err(ExportError::Invalid(format!(
            "--dpi {dpi} must be between 1 and {MAX_DPI}"
        )));
    }
    Ok(())
}

/// Refuse a resolution the cells of `scene` or the machine cannot take for halftoned layers:
/// outside `[1, MAX_DPI]`, fewer than [`MIN_DOTS_PER_CELL`] dots along the finest cell's side,
/// or more than [`MAX_DOTS`] dots over all layers.
pub fn check_dpi(scene: &Scene, dpi: u32) -> Result<(), ExportError> {
    check_dpi_range(dpi)?;
    let dot = dot_mm(dpi);
    // The finest cell decides: the message names it and the least resolution that serves it.
    let (k, least) = scene
        .layers
        .iter()
        .map(|l| l.pitch()[0].min(l.pitch()[1]))
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("a scene has layers");
    if least / dot < MIN_DOTS_PER_CELL {
        let need = (MIN_DOTS_PER_CELL * 25.4 / least).ceil();
        return Err(ExportError::Invalid(format!(
            "--dpi {dpi}: layer {k}'s {least:.3} mm cells get {:.1} printer dots a side, fewer than the {MIN_DOTS_PER_CELL} a halftoned cell needs; use --dpi {need} or more",
            least / dot
        )));
    }
    // The printed render counts dots per raster column in 16 bits.
    for (k, l) in scene.layers.iter().enumerate() {
        let tall = (l.size[1] / dot).ceil() + 1.0;
        if tall >= f64::from(u16::MAX) {
            return Err(ExportError::Invalid(format!(
                "--dpi {dpi}: layer {k} is {:.0} printer dots tall, more than the {} a halftoned layer may be; lower --dpi",
                tall,
                u16::MAX - 1
            )));
        }
    }
    let total: u64 = scene
        .layers
        .iter()
        .map(|l| ((l.size[0] / dot).ceil() as u64 + 1) * ((l.size[1] / dot).ceil() as u64 + 1))
        .sum();
    if total > MAX_DOTS {
        return Err(ExportError::Invalid(format!(
            "--dpi {dpi}: the layers need {total} printer dots, more than the {MAX_DOTS} one export may hold; lower --dpi"
        )));
    }
    Ok(())
}

/// The film's tone curve and τ_min (the linear default on a scene without film).
pub fn film_curve(scene: &Scene) -> (ToneCurve, f64) {
    match scene.build {
        Some(Build::Film(f)) => (f.curve(), f.blocker_transmittance),
        _ => (ToneCurve::linear(0.0), 0.0),
    }
}

/// Growth order of the dots of one `w × h` block: dot indices `v·w + u`, earliest first.
fn growth_order(w: usize, h: usize, dot: f64) -> Vec<u32> {
    let nx = ((w as f64 * dot / CLUSTER_MM).round() as usize).clamp(1, w);
    let ny = ((h as f64 * dot / CLUSTER_MM).round() as usize).clamp(1, h);
    let (ax, ay) = (w as f64 / nx as f64, h as f64 / ny as f64);
    let mut keyed: Vec<(f64, u32, u32)> = Vec::with_capacity(w * h);
    for v in 0..h {
        let fy = (v as f64 + 0.5) / ay;
        let (cy, ty) = (fy.floor() as u32, fy.fract() * 2.0 - 1.0);
        for u in 0..w {
            let fx = (u as f64 + 0.5) / ax;
            let (cx, tx) = (fx.floor() as u32, fx.fract() * 2.0 - 1.0);
            let (x, y) = (tx.abs(), ty.abs());
            // The Euclidean spot: round dots below half coverage, round holes above.
            let spot = if x + y <= 1.0 {
                x * x + y * y
            } else {
                2.0 - ((1.0 - x).powi(2) + (1.0 - y).powi(2))
            };
            // Among equal spots, clusters take turns in a scattered fixed order, so a ring
            // that is only partly filled is spread over the cell rather than its first rows.
            let cluster = cy * nx as u32 + cx;
            let turn = cluster.wrapping_mul(0x9e37_79b9).rotate_left(13);
            keyed.push((spot, turn, (v * w + u) as u32));
        }
    }
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    keyed.into_iter().map(|k| k.2).collect()
}

/// The halftone of one layer: `coverage` per cell (row-major, in [0, 1]) at `dpi`, over the
/// layer's cell area (dot (0, 0) at its left, top corner).
pub fn screen(layer: &Layer, coverage: &[f64], dpi: u32) -> Raster {
    let [cols, rows] = layer.cells;
    assert_eq!(coverage.len(), cols * rows, "one coverage per cell");
    let dot = dot_mm(dpi);
    let [px, py] = layer.pitch();
    let xb = boundaries(cols, px, dot);
    let yb = boundaries(rows, py, dot);
    let mut out = Raster::new(xb[cols], yb[rows]);
    let mut orders: HashMap<(usize, usize), Vec<u32>> = HashMap::new();
    for r in 0..rows {
        let (y0, h) = (yb[r], yb[r + 1] - yb[r]);
        for c in 0..cols {
            let (x0, w) = (xb[c], xb[c + 1] - xb[c]);
            let n = w * h;
            let k = (coverage[r * cols + c].clamp(0.0, 1.0) * n as f64).round() as usize;
            if k == 0 {
                continue;
            }
            let order = orders
                .entry((w, h))
                .or_insert_with(|| growth_order(w, h, dot));
            for &i in &order[..k] {
                let (u, v) = (i as usize % w, i as usize / w);
                out.set(x0 + u, y0 + v);
            }
        }
    }
    out
}

/// The alternative screen, kept for the measurement that chose [`screen`] (docs/halftone.md):
/// Floyd–Steinberg error diffusion inside each cell's block (serpentine rows, the error never
/// carried into a neighbouring cell, so dots stay in their cell as with [`screen`]).
pub fn screen_error_diffusion(layer: &Layer, coverage: &[f64], dpi: u32) -> Raster {
    let [cols, rows] = layer.cells;
    let dot = dot_mm(dpi);
    let [px, py] = layer.pitch();
    let xb = boundaries(cols, px, dot);
    let yb = boundaries(rows, py, dot);
    let mut out = Raster::new(xb[cols], yb[rows]);
    for r in 0..rows {
        let (y0, h) = (yb[r], yb[r + 1] - yb[r]);
        for c in 0..cols {
            let (x0, w) = (xb[c], xb[c + 1] - xb[c]);
            let want = coverage[r * cols + c].clamp(0.0, 1.0);
            let mut err = vec![0.0f64; (w + 2) * (h + 1)];
            let at = |u: usize, v: usize| v * (w + 2) + u + 1;
            for v in 0..h {
                let forward = v % 2 == 0;
                for n in 0..w {
                    let u = if forward { n } else { w - 1 - n };
                    let value = want + err[at(u, v)];
                    let on = value >= 0.5;
                    if on {
                        out.set(x0 + u, y0 + v);
                    }
                    let e = value - if on { 1.0 } else { 0.0 };
                    let (ahead, behind) = if forward {
                        (at(u + 1, v), at(u, v + 1) - 1)
                    } else {
                        (at(u, v) - 1, at(u, v + 1) + 1)
                    };
                    err[ahead] += e * 7.0 / 16.0;
                    err[behind] += e * 3.0 / 16.0;
                    err[at(u, v + 1)] += e * 5.0 / 16.0;
                    let diagonal = if forward {
                        at(u, v + 1) + 1
                    } else {
                        at(u, v + 1) - 1
                    };
                    err[diagonal] += e / 16.0;
                }
            }
        }
    }
    out
}

/// Toner-to-clear edges between 4-neighbours per toner dot: the length of toner boundary a
/// printer must hold, which sets how much a print's dot gain varies (a lone dot: 4).
pub fn edges_per_dot(r: &Raster) -> f64 {
    let mut edges = 0u64;
    for y in 0..r.height {
        for x in 0..r.width {
            if r.get(x, y) {
                let n = [
                    x > 0 && r.get(x - 1, y),
                    x + 1 < r.width && r.get(x + 1, y),
                    y > 0 && r.get(x, y - 1),
                    y + 1 < r.height && r.get(x, y + 1),
                ];
                edges += n.iter().filter(|b| !**b).count() as u64;
            }
        }
    }
    edges as f64 / r.count().max(1) as f64
}

/// The coverage per cell that prints gray `levels` on `scene`'s film.
pub fn coverages(scene: &Scene, levels: &[u8]) -> Vec<f64> {
    let (curve, tau) = film_curve(scene);
    levels
        .iter()
        .map(|&l| curve.coverage(transmittance(l, tau)))
        .collect()
}

/// The halftone of layer `k` of `scene` printing gray `levels` (one per cell) at `dpi`.
pub fn layer_raster(scene: &Scene, k: usize, levels: &[u8], dpi: u32) -> Raster {
    screen(&scene.layers[k], &coverages(scene, levels), dpi)
}

/// The halftone of every gray layer of a film design at `dpi` (`None` for a binary layer,
/// which the sheets draw as outlines; every layer `None` when the design is not on film).
pub fn design_rasters(design: &Design, dpi: u32) -> Vec<Option<Raster>> {
    let film = matches!(design.scene.build, Some(Build::Film(_)));
    (0..design.layers.len())
        .map(|k| {
            let g = design.gray_layer(k).filter(|_| film)?;
            Some(layer_raster(&design.scene, k, &g.level, dpi))
        })
        .collect()
}

/// The part of a layer's halftone one page shows, placed in page millimetres.
#[derive(Debug, Clone, PartialEq)]
pub struct PageImage {
    /// Page position (u, v) of the image's top-left corner and its size, in mm.
    pub at: [f64; 2],
    pub size: [f64; 2],
    pub dpi: u32,
    pub raster: Raster,
    /// The raster as a 1-bit PNG ([`png_1bit`]), made once: the SVG page and the overview
    /// both embed it.
    pub png: Vec<u8>,
}

/// The dots of `raster` (the halftone of `layer`) inside the page `window` [u0, v0, u1, v1],
/// where installation (x, y) is page (x + offset[0], offset[1] − y). Whole dots, so the image's
/// edges fall on the layer's own dot lattice; `None` when the window misses the layer.
pub fn page_image(
    layer: &Layer,
    raster: &Raster,
    dpi: u32,
    offset: [f64; 2],
    window: [f64; 4],
) -> Option<PageImage> {
    let d = dot_mm(dpi);
    let ul = layer.center[0] - layer.size[0] / 2.0 + offset[0];
    let vt = offset[1] - (layer.center[1] + layer.size[1] / 2.0);
    let x0 = (((window[0] - ul) / d).floor() as i64).max(0);
    let y0 = (((window[1] - vt) / d).floor() as i64).max(0);
    let x1 = (((window[2] - ul) / d).ceil() as i64).min(raster.width as i64);
    let y1 = (((window[3] - vt) / d).ceil() as i64).min(raster.height as i64);
    if x1 <= x0 || y1 <= y0 {
        return None;
    }
    let (w, h) = ((x1 - x0) as usize, (y1 - y0) as usize);
    let raster = raster.crop(x0, y0, w, h);
    Some(PageImage {
        at: [ul + x0 as f64 * d, vt + y0 as f64 * d],
        size: [w as f64 * d, h as f64 * d],
        dpi,
        png: png_1bit(&raster, dpi),
        raster,
    })
}

/// A 1-bit gray PNG of `raster` (toner black, clear white) whose `pHYs` chunk records `dpi`,
/// so an image program shows it at true size.
pub fn png_1bit(raster: &Raster, dpi: u32) -> Vec<u8> {
    let mut out = Vec::new();
    let mut e = png::Encoder::new(&mut out, raster.width as u32, raster.height as u32);
    e.set_color(png::ColorType::Grayscale);
    e.set_depth(png::BitDepth::One);
    let ppm = (f64::from(dpi) / 0.0254).round() as u32;
    e.set_pixel_dims(Some(png::PixelDimensions {
        xppu: ppm,
        yppu: ppm,
        unit: png::Unit::Meter,
    }));
    // A fixed deflate level and no filter: the bytes depend on the raster alone.
    e.set_deflate_compression(png::DeflateCompression::Level(IMAGE_LEVEL as u8));
    e.set_filter(png::Filter::NoFilter);
    let packed = raster.packed_white_is_one();
    let row = raster.width.div_ceil(8);
    let mut w = e
        .write_header()
        .expect("a raster of at least one dot encodes into memory");
    w.write_image_data(&packed[..row * raster.height])
        .expect("the packed rows are the image's size");
    w.finish().expect("writing to memory");
    out
}

/// Deflate level of the halftone images: clustered dots compress to a few per cent at the
/// fastest level already, and the higher ones cost several times the time (a page is
/// 25 million dots at 600 dpi).
pub const IMAGE_LEVEL: u32 = 1;

/// `bytes` zlib-compressed at [`IMAGE_LEVEL`] (deterministic: a fixed level, no dictionary).
pub fn compress_image(bytes: &[u8]) -> Vec<u8> {
    use flate2::Compression;
    use flate2::write::ZlibEncoder;
    use std::io::Write;
    let mut z = ZlibEncoder::new(Vec::new(), Compression::new(IMAGE_LEVEL));
    z.write_all(bytes).expect("writing to memory");
    z.finish().expect("writing to memory")
}

#[cfg(test)]
mod tests;
