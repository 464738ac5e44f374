//! Page layout: every layer on its own tile grid (`tiling`), each page's blocker outlines, its
//! film frame and cut outline in page millimetres, its marks and its label, handed to the PDF
//! and SVG writers as [`Sheet`]s.

use super::outline::{self, Loop};
use super::tiling::{frames, tiling};
use super::{LEFT_STRIP, Layout, Sheet, SheetOptions, marks, q, text};
use crate::design::Design;
use crate::export::ExportError;
use crate::export::frame::LoopUm;

/// Lay every layer out on pages: tiling, outlines, frame and marks.
pub(crate) fn layout(design: &Design, opts: &SheetOptions) -> Result<Layout, ExportError> {
    let scene = &design.scene;
    if design.layers.len() != scene.layers.len() {
        return Err(ExportError::Invalid(format!(
            "sheets: the design has {} layer grids for {} scene layers",
            design.layers.len(),
            scene.layers.len()
        )));
    }
    let frames = frames(scene, opts)?;
    let tiles = tiling(scene, opts, frames.as_deref())?;
    let title = text::title(&opts.name);
    let total: usize = tiles.iter().map(|t| t.pages()).sum();
    let courses = frames.as_ref().and_then(|_| {
        let eo = opts.frame.as_ref()?;
        let body = crate::export::lego::Body::for_scene(scene, eo);
        Some(crate::export::lego::plan(scene, &body, eo).courses)
    });

    let mut sheets = Vec::new();
    for (k, lt) in tiles.iter().enumerate() {
        let layer = &scene.layers[k];
        let l = &scene.layers[k];
        let trim = [
            l.center[0] - l.size[0] / 2.0,
            l.center[1] - l.size[1] / 2.0,
            l.center[0] + l.size[0] / 2.0,
            l.center[1] + l.size[1] / 2.0,
        ];
        let [pw, ph] = lt.page;
        let [ww, wh] = lt.window;
        let win_u0 = opts.margin_mm + LEFT_STRIP;
        let win_v0 = opts.margin_mm;
        let window = [win_u0, win_v0, win_u0 + ww, win_v0 + wh];
        let e = lt.extent;
        // Registration marks around the extent where the ring holds them: with a frame every
        // layer's extent is the body's, so they sit at the same place on every layer's sheet.
        let registration: Vec<[f64; 2]> = if lt.ring >= opts.mark_ring_mm && opts.mark_ring_mm > 0.0
        {
            marks::registration(e).to_vec()
        } else {
            Vec::new()
        };
        let frame = frames.as_ref().map(|f| &f[k]);
        let course = courses
            .as_ref()
            .and_then(|cs| cs.iter().find(|c| c.holds_layer == Some(k)))
            .map(|c| c.number);
        for tr in 0..lt.rows {
            for tc in 0..lt.cols {
                let [x0, y0, x1, y1] = lt.tile_window(tr, tc, opts.overlap_mm);
                let offset = [win_u0 - x0, win_v0 + y1];
                let to_page = |x: f64, y: f64| [q(x + offset[0]), q(offset[1] - y)];
                let um_loops = |loops: &[LoopUm]| -> Vec<Vec<[f64; 2]>> {
                    loops
                        .iter()
                        .map(|l| {
                            l.iter()
                                .map(|p| to_page(p[0] as f64 / 1000.0, p[1] as f64 / 1000.0))
                                .collect()
                        })
                        .collect()
                };
                let [px, py] = layer.pitch();
                let cr = |v: f64, n: usize| (v.max(0.0) as usize).min(n);
                let c0 = cr(((x0 - trim[0]) / px).floor(), layer.cells[0]);
                let c1 = cr(((x1 - trim[0]) / px).ceil(), layer.cells[0]).max(c0);
                let r0 = cr(((trim[3] - y1) / py).floor(), layer.cells[1]);
                let r1 = cr(((trim[3] - y0) / py).ceil(), layer.cells[1]).max(r0);
                let loops: Vec<Loop> = if c1 > c0 && r1 > r0 {
                    outline::trace_window(&design.layers[k], c0, r0, c1 - c0, r1 - r0)
                } else {
                    Vec::new()
                };
                let (nx, ny) = (layer.cells[0] as f64, layer.cells[1] as f64);
                let outlines = loops
                    .iter()
                    .map(|l| {
                        l.iter()
                            .map(|&[c, r]| {
                                // docs/format.md's cell corners: x = cx − w/2 + c·w/nx, y = cy + h/2 − r·h/ny.
                                let x = trim[0] + (c0 + c as usize) as f64 * layer.size[0] / nx;
                                let y = trim[3] - (r0 + r as usize) as f64 * layer.size[1] / ny;
                                to_page(x, y)
                            })
                            .collect()
                    })
                    .collect();
                // Without a frame the sheet is cut at the crop marks: the trim rectangle.
                let (frame_loops, cut) = match frame {
                    Some(f) => (um_loops(&f.print), um_loops(&f.cut)),
                    None => (
                        Vec::new(),
                        vec![vec![
                            to_page(trim[0], trim[1]),
                            to_page(trim[2], trim[1]),
                            to_page(trim[2], trim[3]),
                            to_page(trim[0], trim[3]),
                        ]],
                    ),
                };
                let clipped = marks::clipped(
                    if frame.is_some() { None } else { Some(trim) },
                    &registration,
                    to_page,
                );
                let mut marks = Vec::new();
                marks::overlap_ticks(
                    &mut marks,
                    &marks::Seams {
                        tile: [tr, tc],
                        tiles: [lt.rows, lt.cols],
                        area: [x0, y0, x1, y1],
                        overlap: opts.overlap_mm,
                        offset,
                        window,
                    },
                );
                let marks::Scale {
                    bar: [bar_u, bar_v],
                    ybar: [ybar_u, ybar_v],
                    square,
                } = marks::scale_bars(&mut marks, window, opts.margin_mm);
                text::label(
                    &mut marks,
                    opts,
                    &text::LabelPage {
                        title: &title,
                        layer: k,
                        layers: scene.layers.len(),
                        spec: layer,
                        number: sheets.len() + 1,
                        total,
                        tile: [tr, tc],
                        tiles: [lt.rows, lt.cols],
                        framed: frame.is_some(),
                        course,
                    },
                    [bar_u, bar_v],
                    pw,
                );
                sheets.push(Sheet {
                    number: sheets.len() + 1,
                    layer: k,
                    page: [pw, ph],
                    tile: [tr, tc],
                    tiles: [lt.rows, lt.cols],
                    window: window.map(q),
                    offset,
                    cells: [c0, r0, c1 - c0, r1 - r0],
                    outlines,
                    frame: frame_loops,
                    cut,
                    clipped,
                    marks,
                    scale_x: [[q(bar_u), q(bar_v)], [q(bar_u + 100.0), q(bar_v)]],
                    scale_y: [[q(ybar_u), q(ybar_v)], [q(ybar_u), q(ybar_v + 100.0)]],
                    square: square.map(q),
                    registration: registration
                        .iter()
                        .map(|&[x, y]| to_page(x, y))
                        .filter(|&[u, v]| {
                            u > window[0] && u < window[2] && v > window[1] && v < window[3]
                        })
                        .collect(),
                });
            }
        }
    }
    Ok(Layout {
        paper: opts.page.size_mm(),
        page_name: opts.page.name(),
        mirror: opts.mirror,
        title,
        sheets,
        halftone: Vec::new(),
    })
}
