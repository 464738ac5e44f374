//! Checks a raster of the printed sheets against the design: used by `scripts/checks/20-sheets.sh`
//! (through `examples/sheet_tool.rs`) and by the tests, with pages rasterised by `pdftoppm`.
//!
//! Nothing here reads files: callers pass the manifest (`sheets.json`), the design and 8-bit gray
//! rasters of the pages. Measurements use darkness-weighted centroids of thin lines, so they are
//! sub-pixel; cell checks allow one pixel at every cell and window edge.

use crate::design::Design;

use super::preview::inside_spans;
use super::{Manifest, ManifestPage};

/// Scale bars and the square must measure within this of their nominal length.
pub const SCALE_TOLERANCE_MM: f64 = 0.1;
/// The x bar's 0 tick must lie within this of where the manifest puts it: a rasteriser snaps
/// a 0.15 mm stroke by up to a pixel (0.17 mm at 150 dpi), whatever the geometry.
pub const POSITION_TOLERANCE_MM: f64 = 0.2;

/// An 8-bit gray raster of one page.
#[derive(Debug, Clone)]
pub struct Raster {
    pub width: usize,
    pub height: usize,
    /// Row-major from the top row, 0 = black.
    pub gray: Vec<u8>,
}

/// Parse a binary PGM (P5, maxval 255) as `pdftoppm -gray` writes it.
pub fn parse_pgm(bytes: &[u8]) -> Result<Raster, String> {
    if !bytes.starts_with(b"P5") {
        return Err("PGM: expected a binary gray (P5) file".into());
    }
    let image = image::load_from_memory_with_format(bytes, image::ImageFormat::Pnm)
        .map_err(|e| format!("PGM: {e}"))?;
    let gray = match image {
        image::DynamicImage::ImageLuma8(g) => g,
        other => return Err(format!("PGM: expected 8-bit gray, got {:?}", other.color())),
    };
    Ok(Raster {
        width: gray.width() as usize,
        height: gray.height() as usize,
        gray: gray.into_raw(),
    })
}

/// What one page measured.
#[derive(Debug, Clone, PartialEq)]
pub struct PageReport {
    pub page: usize,
    /// Pixels compared with their cell, and how many disagreed.
    pub pixels_checked: usize,
    pub pixels_wrong: usize,
    /// Cell indices (row-major) that had at least one pixel checked.
    pub cells_checked: Vec<usize>,
    /// Distance between the 0 and 100 mm ticks of each scale bar, in mm.
    pub scale_x_mm: f64,
    pub scale_y_mm: f64,
    /// Number of 1 mm ticks found along each bar (101 expected).
    pub ticks: [usize; 2],
    /// Width and height of the 10 mm square (centre to centre of its edges), in mm.
    pub square_mm: [f64; 2],
    /// How far the x bar's 0 tick lies from where the manifest puts it, in mm.
    pub position_error_mm: f64,
}

/// What all pages measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    pub pages: Vec<PageReport>,
    /// Registration marks compared between pages of different layers that share a tile, and
    /// the most ink pixels that differed in one comparison (0 for pdftoppm).
    pub marks_compared: usize,
    pub marks_max_differing_pixels: usize,
}

/// Centroids (in pixels, pixel centres at +0.5) of the dark runs along a row or column.
fn dark_runs(r: &Raster, fixed: usize, range: (usize, usize), horizontal: bool) -> Vec<f64> {
    let at = |i: usize| -> f64 {
        let (x, y) = if horizontal { (i, fixed) } else { (fixed, i) };
        if x >= r.width || y >= r.height {
            0.0
        } else {
            255.0 - r.gray[y * r.width + x] as f64
        }
    };
    let mut out = Vec::new();
    let (mut sum, mut moment) = (0.0, 0.0);
    for i in range.0..=range.1 {
        let d = at(i);
        if d > 24.0 {
            sum += d;
            moment += d * (i as f64 + 0.5);
        } else if sum > 0.0 {
            out.push(moment / sum);
            (sum, moment) = (0.0, 0.0);
        }
    }
    if sum > 0.0 {
        out.push(moment / sum);
    }
    out
}

/// A page's size as printed: its own (`softshadow-sheets/2`) or the paper's.
fn page_size(manifest: &Manifest, p: &ManifestPage) -> [f64; 2] {
    if p.size_mm[0] > 0.0 && p.size_mm[1] > 0.0 {
        p.size_mm
    } else {
        manifest.page.size_mm
    }
}

/// Check one rasterised page against its layer and the manifest.
pub fn check_page(
    design: &Design,
    manifest: &Manifest,
    p: &ManifestPage,
    r: &Raster,
    dpi: f64,
) -> Result<PageReport, String> {
    let px_per_mm = dpi / 25.4;
    let [pw, ph] = page_size(manifest, p);
    let want = [
        (pw * px_per_mm).round() as i64,
        (ph * px_per_mm).round() as i64,
    ];
    if (r.width as i64 - want[0]).abs() > 1 || (r.height as i64 - want[1]).abs() > 1 {
        return Err(format!(
            "page {}: raster is {}×{} pixels, a {} × {} mm page at {dpi} dpi is {}×{}",
            p.page, r.width, r.height, pw, ph, want[0], want[1]
        ));
    }
    let layer = design
        .scene
        .layers
        .get(p.layer)
        .ok_or(format!("page {}: no layer {}", p.page, p.layer))?;
    let grid = &design.layers[p.layer];
    let [a, _, _, d, e, f] = p.to_page;
    let left = layer.center[0] - layer.size[0] / 2.0;
    let top = layer.center[1] + layer.size[1] / 2.0;
    let (nx, ny) = (layer.cells[0] as f64, layer.cells[1] as f64);
    let win = p.window_mm.map(|v| v * px_per_mm);
    let mut report = PageReport {
        page: p.page,
        pixels_checked: 0,
        pixels_wrong: 0,
        cells_checked: Vec::new(),
        scale_x_mm: 0.0,
        scale_y_mm: 0.0,
        ticks: [0, 0],
        square_mm: [0.0, 0.0],
        position_error_mm: 0.0,
    };
    let mut first_wrong = None;
    let [c0, r0, cols, rows] = p.cells;
    for row in r0..r0 + rows {
        for col in c0..c0 + cols {
            let x0 = left + col as f64 * layer.size[0] / nx;
            let x1 = left + (col + 1) as f64 * layer.size[0] / nx;
            let y1 = top - row as f64 * layer.size[1] / ny;
            let y0 = top - (row + 1) as f64 * layer.size[1] / ny;
            let (ua, ub) = (a * x0 + e, a * x1 + e);
            let (va, vb) = (d * y1 + f, d * y0 + f);
            // Pixel centres at least one pixel inside both the cell and the window.
            let lo_u = (ua.min(ub) * px_per_mm).max(win[0]) + 1.0;
            let hi_u = (ua.max(ub) * px_per_mm).min(win[2]) - 1.0;
            let lo_v = (va.min(vb) * px_per_mm).max(win[1]) + 1.0;
            let hi_v = (va.max(vb) * px_per_mm).min(win[3]) - 1.0;
            if lo_u > hi_u || lo_v > hi_v {
                continue;
            }
            let blocker = grid.get(col, row);
            let mut any = false;
            let (i0, i1) = ((lo_u - 0.5).ceil() as i64, (hi_u - 0.5).floor() as i64);
            let (j0, j1) = ((lo_v - 0.5).ceil() as i64, (hi_v - 0.5).floor() as i64);
            for j in j0.max(0)..=j1.min(r.height as i64 - 1) {
                for i in i0.max(0)..=i1.min(r.width as i64 - 1) {
                    any = true;
                    report.pixels_checked += 1;
                    let dark = r.gray[j as usize * r.width + i as usize] < 128;
                    if dark != blocker {
                        report.pixels_wrong += 1;
                        first_wrong.get_or_insert((col, row, i, j, blocker));
                    }
                }
            }
            if any {
                report.cells_checked.push(row * layer.cells[0] + col);
            }
        }
    }
    if let Some((col, row, i, j, blocker)) = first_wrong {
        return Err(format!(
            "page {}: {} of {} pixels disagree with layer {}; first at pixel ({i}, {j}) in cell \
             ({col}, {row}), a {}",
            p.page,
            report.pixels_wrong,
            report.pixels_checked,
            p.layer,
            if blocker { "blocker" } else { "portal" }
        ));
    }

    // The horizontal bar: its ticks rise from the baseline (v decreasing).
    let px = |mm: f64| (mm * px_per_mm).max(0.0) as usize;
    let [[xu0, xv], [xu1, _]] = p.scale_x_mm;
    let (lo, hi) = (px(xu0.min(xu1) - 2.0), px(xu0.max(xu1) + 2.0));
    let tens = dark_runs(r, px(xv - 3.25), (lo, hi), true);
    let ones = dark_runs(r, px(xv - 0.75), (lo, hi), true);
    // The vertical bar: its ticks point away from the page edge it sits next to.
    let [[yu, yv0], [_, yv1]] = p.scale_y_mm;
    let out = if manifest.mirror { 1.0 } else { -1.0 };
    let (lo_v, hi_v) = (px(yv0.min(yv1) - 2.0), px(yv0.max(yv1) + 2.0));
    let tens_y = dark_runs(r, px(yu + out * 3.25), (lo_v, hi_v), false);
    let ones_y = dark_runs(r, px(yu + out * 0.75), (lo_v, hi_v), false);
    for (name, t, o) in [("x", &tens, &ones), ("y", &tens_y, &ones_y)] {
        if t.len() != 11 || o.len() != 101 {
            return Err(format!(
                "page {}: the {name} scale bar shows {} 10 mm and {} 1 mm ticks, expected 11 and 101",
                p.page,
                t.len(),
                o.len()
            ));
        }
        // Rasterisers snap thin strokes to the pixel grid: one tick may sit a pixel off.
        let step_tolerance = 1.0 / px_per_mm + 0.05;
        for w in o.windows(2) {
            let step = (w[1] - w[0]) / px_per_mm;
            if (step - 1.0).abs() > step_tolerance {
                return Err(format!(
                    "page {}: {name} scale bar ticks {step:.3} mm apart",
                    p.page
                ));
            }
        }
    }
    report.scale_x_mm = (tens[10] - tens[0]) / px_per_mm;
    report.scale_y_mm = (tens_y[10] - tens_y[0]) / px_per_mm;
    report.ticks = [ones.len(), ones_y.len()];
    let bar_start = if manifest.mirror { tens[10] } else { tens[0] };
    report.position_error_mm = (bar_start / px_per_mm - xu0).abs();

    let [su0, sv0, su1, sv1] = p.square_mm;
    let across = dark_runs(
        r,
        px((sv0 + sv1) / 2.0),
        (px(su0 - 1.0), px(su1 + 1.0)),
        true,
    );
    let down = dark_runs(
        r,
        px((su0 + su1) / 2.0),
        (px(sv0 - 1.0), px(sv1 + 1.0)),
        false,
    );
    if across.len() != 2 || down.len() != 2 {
        return Err(format!(
            "page {}: the 10 mm square shows {} and {} edges, expected 2 and 2",
            p.page,
            across.len(),
            down.len()
        ));
    }
    report.square_mm = [
        (across[1] - across[0]) / px_per_mm,
        (down[1] - down[0]) / px_per_mm,
    ];
    for (what, v, nominal) in [
        ("x scale bar", report.scale_x_mm, 100.0),
        ("y scale bar", report.scale_y_mm, 100.0),
        ("square width", report.square_mm[0], 10.0),
        ("square height", report.square_mm[1], 10.0),
    ] {
        if (v - nominal).abs() > SCALE_TOLERANCE_MM {
            return Err(format!(
                "page {}: the {what} measures {v:.3} mm, not {nominal} ± {SCALE_TOLERANCE_MM} mm",
                p.page
            ));
        }
    }
    if report.position_error_mm > POSITION_TOLERANCE_MM {
        return Err(format!(
            "page {}: the x scale bar starts {:.3} mm from where it should",
            p.page, report.position_error_mm
        ));
    }
    Ok(report)
}

/// Check every page: each page against its layer, every cell of every layer seen on some page,
/// and registration marks pixel-identical on the pages of different layers that share a tile.
pub fn check_all(
    design: &Design,
    manifest: &Manifest,
    rasters: &[Raster],
    dpi: f64,
) -> Result<Report, String> {
    if rasters.len() != manifest.pages.len() {
        return Err(format!(
            "{} rasters for {} pages",
            rasters.len(),
            manifest.pages.len()
        ));
    }
    let mut reports = Vec::new();
    let mut seen: Vec<Vec<bool>> = design
        .layers
        .iter()
        .map(|g| vec![false; g.blocker.len()])
        .collect();
    for (p, r) in manifest.pages.iter().zip(rasters) {
        let rep = check_page(design, manifest, p, r, dpi)?;
        for &c in &rep.cells_checked {
            seen[p.layer][c] = true;
        }
        reports.push(rep);
    }
    for (k, s) in seen.iter().enumerate() {
        if let Some(c) = s.iter().position(|v| !v) {
            return Err(format!("layer {k}: cell {c} appears on no page"));
        }
    }
    let px_per_mm = dpi / 25.4;
    let half = (6.0 * px_per_mm) as i64;
    let mut marks_checked = 0;
    let mut max_differ = 0;
    for (i, p) in manifest.pages.iter().enumerate() {
        for (j, o) in manifest.pages.iter().enumerate().skip(i + 1) {
            // Layers are laid out each on its own; marks are compared where two layers' pages
            // put them at the same place (every framed layer: its extent is the body's).
            if o.layer == p.layer
                || o.registration_mm != p.registration_mm
                || page_size(manifest, o) != page_size(manifest, p)
            {
                continue;
            }
            for &[u, v] in &p.registration_mm {
                let (cu, cv) = ((u * px_per_mm) as i64, (v * px_per_mm) as i64);
                let (mut ink, mut differ) = (0usize, 0usize);
                for y in (cv - half).max(0)..(cv + half).min(rasters[i].height as i64) {
                    for x in (cu - half).max(0)..(cu + half).min(rasters[i].width as i64) {
                        let n = y as usize * rasters[i].width + x as usize;
                        let (a, b) = (rasters[i].gray[n] < 128, rasters[j].gray[n] < 128);
                        ink += a as usize;
                        differ += (a != b) as usize;
                    }
                }
                if ink == 0 {
                    return Err(format!(
                        "page {}: no registration mark printed at ({u}, {v}) mm",
                        p.page
                    ));
                }
                // pdftoppm gives identical pixels; browsers anti-alias a hairline slightly
                // differently from page to page, so allow a few edge pixels there.
                if differ * 20 > ink {
                    return Err(format!(
                        "pages {} and {}: the registration marks at ({u}, {v}) mm differ in {differ} \
                         of {ink} ink pixels",
                        p.page, o.page
                    ));
                }
                max_differ = max_differ.max(differ);
                marks_checked += 1;
            }
        }
    }
    Ok(Report {
        pages: reports,
        marks_compared: marks_checked,
        marks_max_differing_pixels: max_differ,
    })
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::sheets::{SheetOptions, export};
    use crate::testkit::{one_page_scene, random_design};

    /// Rasterise `sheets.pdf` with pdftoppm when it is installed (scripts/setup installs it);
    /// `None` when it is not, which fails the test when CI is set.
    fn rasterise(pdf: &[u8], dpi: u32) -> Option<Vec<Raster>> {
        let tmp = tempfile::tempdir().unwrap();
        std::fs::write(tmp.path().join("s.pdf"), pdf).unwrap();
        let status = std::process::Command::new("pdftoppm")
            .args(["-r", &dpi.to_string(), "-gray", "s.pdf", "p"])
            .current_dir(tmp.path())
            .status();
        match status {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                crate::testkit::tool_missing("pdftoppm", "the PDF raster check");
                return None;
            }
            // Installed but failing is a broken PDF or tool, never a reason to skip.
            Err(e) => panic!("pdftoppm: {e}"),
            Ok(s) => assert!(s.success(), "pdftoppm failed on sheets.pdf: {s}"),
        }
        let mut names: Vec<_> = std::fs::read_dir(tmp.path())
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "pgm"))
            .collect();
        names.sort();
        Some(
            names
                .iter()
                .map(|p| parse_pgm(&std::fs::read(p).unwrap()).unwrap())
                .collect(),
        )
    }

    #[test]
    fn pdf_pages_match_their_layers_and_a_wrong_cell_is_caught() {
        let d = random_design(one_page_scene(), 11);
        for mirror in [false, true] {
            let opts = SheetOptions {
                mirror,
                frame: None,
                ..SheetOptions::default()
            };
            let files = export(&d, &opts).unwrap();
            let manifest: Manifest =
                serde_json::from_slice(files.get("sheets.json").unwrap()).unwrap();
            let Some(rasters) = rasterise(files.get("sheets.pdf").unwrap(), 150) else {
                return;
            };
            let report = check_all(&d, &manifest, &rasters, 150.0).unwrap();
            assert_eq!(report.pages.len(), 2);
            for p in &report.pages {
                assert!((p.scale_x_mm - 100.0).abs() <= SCALE_TOLERANCE_MM);
                assert!((p.scale_y_mm - 100.0).abs() <= SCALE_TOLERANCE_MM);
            }
            // The same rasters against a design with one cell flipped must fail.
            let mut wrong = d.clone();
            wrong.layers[1].flip(17);
            assert!(check_all(&wrong, &manifest, &rasters, 150.0).is_err());
        }
    }

    fn film(page: crate::export::sheets::Page) -> SheetOptions {
        SheetOptions {
            page,
            frame: Some(crate::export::ExportOptions {
                thickness: 0.1,
                ..crate::export::ExportOptions::default()
            }),
            ..SheetOptions::default()
        }
    }

    #[test]
    fn framed_pages_match_their_layers_and_their_marks_agree() {
        let d = random_design(crate::scene::preset("lego-lamp-film").unwrap(), 12);
        let files = export(&d, &film(crate::export::sheets::Page::A4)).unwrap();
        let manifest: Manifest = serde_json::from_slice(files.get("sheets.json").unwrap()).unwrap();
        let Some(rasters) = rasterise(files.get("sheets.pdf").unwrap(), 100) else {
            return;
        };
        let report = check_all(&d, &manifest, &rasters, 100.0).unwrap();
        assert_eq!(report.pages.len(), 6);
        assert!(
            report.marks_compared > 0,
            "every framed layer has the body's extent"
        );
    }

    #[test]
    fn the_printed_lamp_casts_the_designed_shadow_only_with_its_frame() {
        let d = random_design(crate::scene::preset("lego-lamp-film").unwrap(), 13);
        let dpi = 300;
        let mut psnr = Vec::new();
        for frame in [true, false] {
            let mut opts = film(crate::export::sheets::Page::A3);
            if !frame {
                opts.frame = None;
            }
            let files = export(&d, &opts).unwrap();
            let manifest: Manifest =
                serde_json::from_slice(files.get("sheets.json").unwrap()).unwrap();
            let Some(rasters) = rasterise(files.get("sheets.pdf").unwrap(), dpi) else {
                return;
            };
            let p = proof(&d, &manifest, &rasters, dpi as f64).unwrap();
            assert_eq!(p.framed, vec![frame; 3]);
            psnr.push(p.psnr_db);
        }
        assert!(psnr[0] >= 35.0, "framed sheets: {} dB", psnr[0]);
        assert!(
            psnr[1] < 25.0,
            "sheets cut at the grid leak light: {} dB",
            psnr[1]
        );
    }

    #[test]
    fn each_cut_tab_matches_the_stl_tab_within_a_tenth_of_a_millimetre() {
        use crate::export::frame::footprint;
        use crate::export::lego::Body;
        let d = random_design(crate::scene::preset("lego-lamp-film").unwrap(), 14);
        let opts = film(crate::export::sheets::Page::A3);
        let eo = opts.frame.clone().unwrap();
        let files = export(&d, &opts).unwrap();
        let manifest: Manifest = serde_json::from_slice(files.get("sheets.json").unwrap()).unwrap();
        let dpi = 600.0;
        let Some(rasters) = rasterise(files.get("sheets.pdf").unwrap(), dpi as u32) else {
            return;
        };
        let body = Body::for_scene(&d.scene, &eo);
        let meshes = crate::export::stl::layers(&d.scene, &d.layers, &eo).unwrap();
        let mut worst: f64 = 0.0;
        for (k, m) in meshes.iter().enumerate() {
            let fp = footprint(&d.scene, k, &body, &eo);
            let (page, raster) = manifest
                .pages
                .iter()
                .zip(&rasters)
                .find(|(p, _)| p.layer == k)
                .unwrap();
            let mm = |v: i64| v as f64 / 1000.0;
            let fo = fp.frame_outer;
            for (side, t) in fp.tabs.iter().enumerate() {
                // Along: the tab's outward axis; its frame edge, its outer end and direction.
                let (a, edge, end, dir) = match side {
                    0 => (0, mm(fo.x1), mm(t.x1), 1.0),
                    1 => (0, mm(fo.x0), mm(t.x0), -1.0),
                    2 => (1, mm(fo.y1), mm(t.y1), 1.0),
                    _ => (1, mm(fo.y0), mm(t.y0), -1.0),
                };
                let b = 1 - a;
                let (lo, hi) = if a == 0 {
                    (mm(t.y0), mm(t.y1))
                } else {
                    (mm(t.x0), mm(t.x1))
                };
                // The STL's tab: its vertices beyond the frame edge.
                let beyond: Vec<&[f64; 3]> = m
                    .mesh
                    .mesh
                    .vertices
                    .iter()
                    .filter(|v| (v[a] - edge) * dir > 1e-3)
                    .collect();
                let stl_end = beyond.iter().map(|v| v[a] * dir).fold(f64::MIN, f64::max) * dir;
                let stl_lo = beyond.iter().map(|v| v[b]).fold(f64::MAX, f64::min);
                let stl_hi = beyond.iter().map(|v| v[b]).fold(f64::MIN, f64::max);
                assert!((stl_end - end).abs() < 1e-6 && (stl_lo - lo).abs() < 1e-6);
                assert!(
                    (stl_hi - hi).abs() < 1e-6,
                    "the STL is meshed from the footprint"
                );
                let pt = |along: f64, across: f64| {
                    let mut p = [0.0; 2];
                    p[a] = along;
                    p[b] = across;
                    p
                };
                // Along the tab's centre line (between its stud holes) the print ends at the tab's end
                // (the scan stops short of the registration mark 1 mm beyond it).
                let mid = (lo + hi) / 2.0;
                let spans = dark_spans(
                    page,
                    raster,
                    dpi,
                    pt(edge - 3.0 * dir, mid),
                    pt(end + 0.8 * dir, mid),
                );
                let printed_end = if dir > 0.0 {
                    spans.last().unwrap().1
                } else {
                    spans.first().unwrap().0
                };
                // Across the tab just beyond the frame, before the holes: its width.
                let at = edge + 0.8 * dir;
                let across = dark_spans(page, raster, dpi, pt(at, lo - 3.0), pt(at, hi + 3.0));
                assert_eq!(across.len(), 1, "layer {k} tab {side}: {across:?}");
                for (what, got, want) in [
                    ("end", printed_end, stl_end),
                    ("side", across[0].0, stl_lo),
                    ("side", across[0].1, stl_hi),
                ] {
                    assert!(
                        (got - want).abs() <= 0.1,
                        "layer {k} tab {side} {what}: printed {got:.3} mm, STL {want:.3} mm"
                    );
                    worst = worst.max((got - want).abs());
                }
            }
            // Each stud hole: along the hole's centre line the print stops at its edges.
            for h in &fp.holes {
                let (x0, x1, y0, y1) = (mm(h.x0), mm(h.x1), mm(h.y0), mm(h.y1));
                let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
                // Holes of the ±x tabs lie farther from the body's centre in x than in y.
                let [bx, by] = body.center_um.map(mm);
                let (from, to, want) = if (cx - bx).abs() > (cy - by).abs() {
                    ([x0 - 1.0, cy], [x1 + 1.0, cy], (x0, x1))
                } else {
                    ([cx, y0 - 1.0], [cx, y1 + 1.0], (y0, y1))
                };
                let spans = dark_spans(page, raster, dpi, from, to);
                assert_eq!(
                    spans.len(),
                    2,
                    "a hole between two printed parts: {spans:?}"
                );
                for (got, want) in [(spans[0].1, want.0), (spans[1].0, want.1)] {
                    assert!((got - want).abs() <= 0.1, "hole edge {got:.3} vs {want:.3}");
                    worst = worst.max((got - want).abs());
                }
            }
        }
        assert!(worst > 0.0, "something was measured");
    }

    #[test]
    fn pgm_headers_are_parsed() {
        let r = parse_pgm(b"P5\n# c\n2 1\n255\n\x00\xff").unwrap();
        assert_eq!((r.width, r.height, r.gray), (2, 1, vec![0, 255]));
        assert!(parse_pgm(b"P6\n2 1\n255\n").is_err());
        assert!(parse_pgm(b"P5\n2 2\n255\n\x00").is_err());
    }
}
