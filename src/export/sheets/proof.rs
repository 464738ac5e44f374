//! The proof of the printed sheets: every layer rebuilt from its rasterised pages, as printed
//! (cells, frame and tabs, with the film's transmittance, open air beyond the cut), placed at
//! its z and rendered through the project's engine, against the design's predicted shadow; and
//! `dark_spans`, which measures where the print is along a line of a page (the tab check).

use super::preview::inside_spans;
use super::verify::{Raster, page_size};
use super::{Manifest, ManifestPage};
use crate::design::Design;

/// What the proof measured: the shadow of the sheets as printed against the design's.
#[derive(Debug, Clone, PartialEq)]
pub struct Proof {
    /// PSNR (dB) and SSIM of the rebuilt lamp's physical shadow against the design's predicted
    /// physical shadow.
    pub psnr_db: f64,
    pub ssim: f64,
    /// Cell pitch of the rebuilt layers (one raster pixel) and their columns and rows.
    pub pitch_mm: f64,
    pub cells: Vec<[usize; 2]>,
    /// Rebuilt cells inside the cut outline, and how many of those are ink.
    pub inside: Vec<usize>,
    pub ink: Vec<usize>,
    /// Whether each layer's sheet carried the film frame.
    pub framed: Vec<bool>,
}

/// Page mm → installation mm through a page's `to_page` [a, 0, 0, d, e, f].
fn to_installation(p: &ManifestPage, [u, v]: [f64; 2]) -> [f64; 2] {
    let [a, _, _, d, e, f] = p.to_page;
    [(u - e) / a, (v - f) / d]
}

/// The proof of the printed sheets: rebuild every layer from its rasterised pages (`dpi`, as
/// printed) as a grid of one cell per raster pixel — ink (gray < 128) inside the cut outline is
/// a blocker with the film's transmittance, everything else (the sheet's clear film, and open air
/// beyond the cut) passes all light —, place it at its layer's z and render the lamp through the
/// project's engine (`Renderer::physical`), with nothing beside the rebuilt sheets
/// (`outside: open`: what is not on the sheet is not in the lamp). Compares that shadow with the
/// design's own physical shadow. Sheets without a cut outline (`softshadow-sheets/1`) are cut at
/// the layer's trim, as their crop marks say.
///
/// The rebuilt scene is not a design: its layers hold one cell per printed pixel, beyond the
/// cell limit a design's scene keeps, so it is assembled here without `Scene::new`; everything
/// else (screen, lights, heights, build) is the design's own, already validated.
pub fn proof(
    design: &Design,
    manifest: &Manifest,
    rasters: &[Raster],
    dpi: f64,
) -> Result<Proof, String> {
    use crate::grid::LayerGrid;
    use crate::render::Renderer;
    use crate::scene::{Build, Layer, Outside, Scene};
    if rasters.len() != manifest.pages.len() {
        return Err(format!(
            "{} rasters for {} pages",
            rasters.len(),
            manifest.pages.len()
        ));
    }
    if !(dpi.is_finite() && (50.0..=2400.0).contains(&dpi)) {
        return Err(format!("proof: {dpi} dpi must be between 50 and 2400"));
    }
    let scene = &design.scene;
    let ppm = dpi / 25.4;
    let pitch = 25.4 / dpi;
    let mut layers = Vec::new();
    let mut grids = Vec::new();
    let mut report = Proof {
        psnr_db: 0.0,
        ssim: 0.0,
        pitch_mm: pitch,
        cells: Vec::new(),
        inside: Vec::new(),
        ink: Vec::new(),
        framed: Vec::new(),
    };
    for (k, layer) in scene.layers.iter().enumerate() {
        let pages: Vec<(&ManifestPage, &Raster)> = manifest
            .pages
            .iter()
            .zip(rasters)
            .filter(|(p, _)| p.layer == k)
            .collect();
        let Some(&(first, _)) = pages.first() else {
            return Err(format!("layer {k} is on no page"));
        };
        for (p, r) in &pages {
            let [pw, ph] = page_size(manifest, p);
            if (r.width as f64 - pw * ppm).abs() > 1.5 || (r.height as f64 - ph * ppm).abs() > 1.5 {
                return Err(format!(
                    "page {}: raster is {}×{} pixels, not a {pw} × {ph} mm page at {dpi} dpi",
                    p.page, r.width, r.height
                ));
            }
        }
        let cut: Vec<Vec<[f64; 2]>> = if first.cut_mm.is_empty() {
            let (x0, x1) = (
                layer.center[0] - layer.size[0] / 2.0,
                layer.center[0] + layer.size[0] / 2.0,
            );
            let (y0, y1) = (
                layer.center[1] - layer.size[1] / 2.0,
                layer.center[1] + layer.size[1] / 2.0,
            );
            vec![vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]]
        } else {
            first
                .cut_mm
                .iter()
                .map(|l| l.iter().map(|&q| to_installation(first, q)).collect())
                .collect()
        };
        let pts = cut.iter().flatten();
        let bx0 = pts.clone().map(|p| p[0]).fold(f64::INFINITY, f64::min);
        let bx1 = pts.clone().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
        let by0 = pts.clone().map(|p| p[1]).fold(f64::INFINITY, f64::min);
        let by1 = pts.map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
        let cols = ((bx1 - bx0) / pitch).ceil().max(1.0) as usize;
        let rows = ((by1 - by0) / pitch).ceil().max(1.0) as usize;
        if cols.saturating_mul(rows) > 400_000_000 {
            return Err(format!(
                "layer {k}: {cols} × {rows} cells at {dpi} dpi is too large a proof; use fewer dpi"
            ));
        }
        let mut g = LayerGrid::open(cols, rows);
        let (mut inside, mut ink) = (0usize, 0usize);
        for r in 0..rows {
            let y = by1 - (r as f64 + 0.5) * pitch;
            for (xa, xb) in inside_spans(&cut, y) {
                let c0 = ((xa - bx0) / pitch - 0.5).ceil().max(0.0) as usize;
                let c1 = (((xb - bx0) / pitch - 0.5).floor() as i64).min(cols as i64 - 1);
                for c in c0 as i64..=c1 {
                    let x = bx0 + (c as f64 + 0.5) * pitch;
                    inside += 1;
                    // The first page whose window shows the point prints it.
                    let mut found = false;
                    for (p, ras) in &pages {
                        let [a, _, _, d, e, f] = p.to_page;
                        let (u, v) = (a * x + e, d * y + f);
                        let w = p.window_mm;
                        if u < w[0] || u > w[2] || v < w[1] || v > w[3] {
                            continue;
                        }
                        let (i, j) = ((u * ppm) as usize, (v * ppm) as usize);
                        let dark =
                            i < ras.width && j < ras.height && ras.gray[j * ras.width + i] < 128;
                        if dark {
                            ink += 1;
                            g.set(c as usize, r, true);
                        }
                        found = true;
                        break;
                    }
                    if !found {
                        return Err(format!(
                            "layer {k}: the point ({x:.2}, {y:.2}) mm inside the cut outline is on no page"
                        ));
                    }
                }
            }
        }
        layers.push(Layer {
            z: layer.z,
            size: [cols as f64 * pitch, rows as f64 * pitch],
            cells: [cols, rows],
            center: [
                bx0 + cols as f64 * pitch / 2.0,
                by1 - rows as f64 * pitch / 2.0,
            ],
        });
        grids.push(g);
        report.cells.push([cols, rows]);
        report.inside.push(inside);
        report.ink.push(ink);
        report.framed.push(first.framed);
    }
    // Film passes its blocker transmittance; any other build's sheets are opaque toner planes.
    let build = match scene.build {
        Some(Build::Film(f)) => Some(Build::Film(f)),
        _ => None,
    };
    let rebuilt = Scene {
        screen: scene.screen.clone(),
        lights: scene.lights.clone(),
        layers,
        outside: Outside::Open,
        build,
        light_groups: Vec::new(),
        light_model: scene.light_model,
    };
    let got = Renderer::new(&rebuilt).physical(&grids).brightness();
    let designed = Renderer::new(scene);
    let want = if build.is_some() {
        designed.physical(&design.layers)
    } else {
        designed.ideal(&design.layers)
    }
    .brightness();
    let [w, h] = scene.screen.pixels;
    report.psnr_db = crate::metrics::psnr(&got, &want);
    report.ssim = crate::metrics::ssim(&got, &want, w, h);
    Ok(report)
}

/// Dark runs along an axis-aligned installation segment on a rasterised page, as installation
/// intervals (mm) along the segment's axis: where the print (frame, tabs, cells) is. The line is
/// sampled once per pixel and each end put half way between the samples either side of it.
pub fn dark_spans(
    p: &ManifestPage,
    r: &Raster,
    dpi: f64,
    from: [f64; 2],
    to: [f64; 2],
) -> Vec<(f64, f64)> {
    let ppm = dpi / 25.4;
    let [a, _, _, d, e, f] = p.to_page;
    let axis = if from[1] == to[1] { 0 } else { 1 };
    let (lo, hi) = (from[axis].min(to[axis]), from[axis].max(to[axis]));
    let step = 1.0 / ppm;
    let n = ((hi - lo) / step).ceil() as usize;
    let mut spans = Vec::new();
    let mut start: Option<f64> = None;
    let mut last = lo;
    for s in 0..=n {
        let t = lo + s as f64 * step;
        let mut pt = from;
        pt[axis] = t;
        let (u, v) = (a * pt[0] + e, d * pt[1] + f);
        let (i, j) = ((u * ppm).floor(), (v * ppm).floor());
        let dark = i >= 0.0
            && j >= 0.0
            && (i as usize) < r.width
            && (j as usize) < r.height
            && r.gray[j as usize * r.width + i as usize] < 128;
        // An edge lies between the last sample on one side and the first on the other.
        let mid = if s == 0 { t } else { (last + t) / 2.0 };
        match (start, dark) {
            (None, true) => start = Some(mid),
            (Some(s0), false) => {
                spans.push((s0, mid));
                start = None;
            }
            _ => {}
        }
        last = t;
    }
    if let Some(s0) = start {
        spans.push((s0, last));
    }
    spans
}
