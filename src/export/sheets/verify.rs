//! Checks a raster of the printed sheets against the design: used by `scripts/checks/20-sheets.sh`
//! (through `examples/sheet_tool.rs`) and by the tests, with pages rasterised by `pdftoppm`.
//!
//! Nothing here reads files: callers pass the manifest (`sheets.json`), the design and 8-bit gray
//! rasters of the pages. Measurements use darkness-weighted centroids of thin lines, so they are
//! sub-pixel; cell checks allow one pixel at every cell and window edge.

use crate::design::Design;

pub use super::proof::{Proof, dark_spans, proof};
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
pub(super) fn page_size(manifest: &Manifest, p: &ManifestPage) -> [f64; 2] {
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

#[cfg(test)]
mod tests;
