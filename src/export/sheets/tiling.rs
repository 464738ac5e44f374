//! Where each layer goes on paper: what a sheet must show (its extent: the cut outline of frame
//! and tabs, or the trim and its marks without a frame), the page window in portrait and in
//! landscape, and each layer's own tile grid — one page where the extent fits, else the fewest
//! tiles that overlap by [`SheetOptions::overlap_mm`]. Refuses page sizes and page counts beyond
//! the limits before any page is listed.
//!
//! Layers sit at different heights and are aligned by the lamp's body, not by stacking the
//! sheets, so each layer is laid out on its own. With a frame out to the wall every layer's cut
//! outline is the body's, so every layer still gets the same layout and its registration marks
//! the same place on the page.

use super::{BOTTOM_BAND, CUT_RING, LEFT_STRIP, MAX_PAGE_MM, MAX_PAGES, SheetOptions, num};
use crate::export::frame::{SheetFrame, sheet_frame};
use crate::export::lego::Body;
use crate::export::{ExportError, show};
use crate::scene::{Outside, Scene};

/// A page size as printed and its window, (width, height) each in mm.
pub(super) type PageWindow = ([f64; 2], [f64; 2]);

/// The windows of a portrait page and, when the scale bars fit it, of a landscape one.
pub(super) fn check_options(opts: &SheetOptions) -> Result<Vec<PageWindow>, ExportError> {
    let [w, h] = opts.page.size_mm();
    let in_range = |v: f64| v.is_finite() && v > 0.0 && v <= MAX_PAGE_MM;
    if !in_range(w) || !in_range(h) {
        return Err(ExportError::Invalid(format!(
            "--page {}x{}: page width and height must be more than 0 and at most \
             {MAX_PAGE_MM} mm (PDF's 200 in = 14 400 pt page limit)",
            show(w),
            show(h)
        )));
    }
    for (name, v) in [
        ("margin", opts.margin_mm),
        ("overlap", opts.overlap_mm),
        ("mark ring", opts.mark_ring_mm),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(ExportError::Invalid(format!(
                "sheets: {name} {v} mm must be a finite length ≥ 0"
            )));
        }
    }
    let window = |[w, h]: [f64; 2]| {
        [
            w - 2.0 * opts.margin_mm - LEFT_STRIP,
            h - 2.0 * opts.margin_mm - BOTTOM_BAND,
        ]
    };
    // The scale bar, the square and its caption need 135 mm across; the vertical bar 100 mm.
    let fits = |[ww, wh]: [f64; 2]| ww >= 135.0 && wh >= 105.0;
    let [ww, wh] = window([w, h]);
    if !fits([ww, wh]) {
        return Err(ExportError::Invalid(format!(
            "--page {}: a page with {} mm margins leaves a {} × {} mm window; the 100 mm scale \
             bars need at least 135 × 105 mm",
            opts.page.name(),
            num(opts.margin_mm),
            num(ww),
            num(wh)
        )));
    }
    if opts.overlap_mm * 2.0 >= ww.min(wh) {
        return Err(ExportError::Invalid(format!(
            "sheets: overlap {} mm must be less than half the {} × {} mm window",
            num(opts.overlap_mm),
            num(ww),
            num(wh)
        )));
    }
    let mut out = vec![([w, h], [ww, wh])];
    let land = window([h, w]);
    if w != h && fits(land) && opts.overlap_mm * 2.0 < land[0].min(land[1]) {
        out.push(([h, w], land));
    }
    Ok(out)
}

/// Number of tiles of length `win` overlapping by `overlap` needed to cover `len`.
fn tile_count(len: f64, win: f64, overlap: f64) -> usize {
    if len <= win {
        1
    } else {
        // Saturating: a length beyond any page count must not wrap round to a small one.
        (((len - win) / (win - overlap)).ceil() as usize).saturating_add(1)
    }
}

/// The film frames of every layer, when the sheets carry one: `opts.frame` is set and the scene
/// says `outside: blocked` (with `outside: open` nothing is meant to stop light beside a grid,
/// so no frame is printed and the sheet is cut at the grid).
pub(super) fn frames(
    scene: &Scene,
    opts: &SheetOptions,
) -> Result<Option<Vec<SheetFrame>>, ExportError> {
    let Some(eo) = &opts.frame else {
        return Ok(None);
    };
    if scene.outside == Outside::Open {
        return Ok(None);
    }
    eo.check(scene)?;
    let body = Body::for_scene(scene, eo);
    Ok(Some(
        (0..scene.layers.len())
            .map(|k| sheet_frame(scene, k, &body, eo))
            .collect(),
    ))
}

/// One layer's pages: its page orientation, window and tile grid.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct LayerTiles {
    /// Page size as printed (width, height) and its window.
    pub page: [f64; 2],
    pub window: [f64; 2],
    /// What the sheet must show [x0, y0, x1, y1] (installation mm), before the ring.
    pub extent: [f64; 4],
    /// The ring around the extent kept on the pages (marks live in it).
    pub ring: f64,
    pub rows: usize,
    pub cols: usize,
    /// Installation x of tile column 0's left edge, y of tile row 0's top edge.
    pub x_start: f64,
    pub y_top: f64,
}

impl LayerTiles {
    pub fn pages(&self) -> usize {
        self.rows.saturating_mul(self.cols)
    }

    /// Installation window [x0, y0, x1, y1] of tile (row, column).
    pub fn tile_window(&self, tr: usize, tc: usize, overlap: f64) -> [f64; 4] {
        let [ww, wh] = self.window;
        let x0 = self.x_start + tc as f64 * (ww - overlap);
        let y1 = self.y_top - tr as f64 * (wh - overlap);
        [x0, y1 - wh, x0 + ww, y1]
    }
}

/// The fewest pages for one extent: over portrait and landscape and over the full mark ring
/// (registration marks) or, where only that makes the layer fit one page, the thin ring around
/// the cut outline. Ties keep the marks, then portrait.
fn plan_layer(extent: [f64; 4], windows: &[PageWindow], rings: &[f64], overlap: f64) -> LayerTiles {
    let mut best: Option<LayerTiles> = None;
    for &ring in rings {
        for &(page, [ww, wh]) in windows {
            let (aw, ah) = (
                extent[2] - extent[0] + 2.0 * ring,
                extent[3] - extent[1] + 2.0 * ring,
            );
            let cols = tile_count(aw, ww, overlap);
            let rows = tile_count(ah, wh, overlap);
            let t = LayerTiles {
                page,
                window: [ww, wh],
                extent,
                ring,
                rows,
                cols,
                x_start: 0.0,
                y_top: 0.0,
            };
            if best.as_ref().is_none_or(|b| t.pages() < b.pages()) {
                best = Some(t);
            }
        }
    }
    let mut t = best.expect("at least one window and one ring");
    // The tile grid is centred on the extent.
    let span_x = t.cols as f64 * t.window[0] - (t.cols - 1) as f64 * overlap;
    let span_y = t.rows as f64 * t.window[1] - (t.rows - 1) as f64 * overlap;
    t.x_start = (extent[0] + extent[2]) / 2.0 - span_x / 2.0;
    t.y_top = (extent[1] + extent[3]) / 2.0 + span_y / 2.0;
    t
}

/// Each layer's extent: the bounding box of its cut outline, or its trim without a frame.
pub(super) fn extents(scene: &Scene, frames: Option<&[SheetFrame]>) -> Vec<[f64; 4]> {
    scene
        .layers
        .iter()
        .enumerate()
        .map(|(k, l)| match frames {
            Some(f) => {
                let pts = f[k].cut.iter().flatten();
                let mm = |v: i64| v as f64 / 1000.0;
                [
                    mm(pts.clone().map(|p| p[0]).min().unwrap_or(0)),
                    mm(pts.clone().map(|p| p[1]).min().unwrap_or(0)),
                    mm(pts.clone().map(|p| p[0]).max().unwrap_or(0)),
                    mm(pts.map(|p| p[1]).max().unwrap_or(0)),
                ]
            }
            None => [
                l.center[0] - l.size[0] / 2.0,
                l.center[1] - l.size[1] / 2.0,
                l.center[0] + l.size[0] / 2.0,
                l.center[1] + l.size[1] / 2.0,
            ],
        })
        .collect()
}

/// Every layer's tile grid; refuses more than [`MAX_PAGES`] pages before listing any.
pub(super) fn tiling(
    scene: &Scene,
    opts: &SheetOptions,
    frames: Option<&[SheetFrame]>,
) -> Result<Vec<LayerTiles>, ExportError> {
    let windows = check_options(opts)?;
    // Crop marks need the full ring; a framed sheet's cut line needs only a thin one.
    let rings: Vec<f64> = if frames.is_some() {
        vec![opts.mark_ring_mm, CUT_RING.min(opts.mark_ring_mm)]
    } else {
        vec![opts.mark_ring_mm]
    };
    let layers: Vec<LayerTiles> = extents(scene, frames)
        .into_iter()
        .map(|e| plan_layer(e, &windows, &rings, opts.overlap_mm))
        .collect();
    let total = layers
        .iter()
        .fold(0usize, |a, t| a.saturating_add(t.pages()));
    if total > MAX_PAGES {
        let t = &layers[0];
        return Err(ExportError::Invalid(format!(
            "--page {}: the layers would need {} pages ({} × {} for layer 0); use a larger page \
             (the limit is {MAX_PAGES})",
            opts.page.name(),
            if total == usize::MAX {
                "too many".to_string()
            } else {
                total.to_string()
            },
            t.rows,
            t.cols
        )));
    }
    Ok(layers)
}

/// Check the sheet options against a scene before any export work: the page size, the frame
/// and the number of pages the layers need. Returns that number of pages.
pub fn check(scene: &Scene, opts: &SheetOptions) -> Result<usize, ExportError> {
    let frames = frames(scene, opts)?;
    Ok(tiling(scene, opts, frames.as_deref())?
        .iter()
        .map(LayerTiles::pages)
        .sum())
}
