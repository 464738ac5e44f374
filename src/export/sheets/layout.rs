//! Page layout: every layer on the shared tile grid, each page's blocker outlines in page
//! millimetres, its marks and its label, handed to the PDF and SVG writers as [`Sheet`]s.

use super::outline::{self, Loop};
use super::tiling::{Tiling, check_options, tiling};
use super::{LEFT_STRIP, Layout, Sheet, SheetOptions, marks, q, text};
use crate::design::Design;
use crate::export::ExportError;

/// Lay every layer out on pages: tiling, outlines and marks.
pub(crate) fn layout(design: &Design, opts: &SheetOptions) -> Result<Layout, ExportError> {
    let [ww, wh] = check_options(opts)?;
    let [pw, ph] = opts.page.size_mm();
    let scene = &design.scene;
    if design.layers.len() != scene.layers.len() {
        return Err(ExportError::Invalid(format!(
            "sheets: the design has {} layer grids for {} scene layers",
            design.layers.len(),
            scene.layers.len()
        )));
    }
    let Tiling {
        trims,
        union,
        rows,
        cols,
        x_start,
        y_top,
        tiles,
    } = tiling(scene, opts, [ww, wh])?;
    let win_u0 = opts.margin_mm + LEFT_STRIP;
    let win_v0 = opts.margin_mm;
    let window = [win_u0, win_v0, win_u0 + ww, win_v0 + wh];
    let registration = marks::registration(union);
    let title = text::title(&opts.name);

    let total = tiles.len();
    // Installation window [x0, y0, x1, y1] of tile (row, column).
    let tile_window = |tr: usize, tc: usize| {
        let x0 = x_start + tc as f64 * (ww - opts.overlap_mm);
        let y1 = y_top - tr as f64 * (wh - opts.overlap_mm);
        [x0, y1 - wh, x0 + ww, y1]
    };

    let mut sheets = Vec::new();
    for &(k, tr, tc) in &tiles {
        let layer = &scene.layers[k];
        let trim = trims[k];
        let [x0, y0, x1, y1] = tile_window(tr, tc);
        let offset = [win_u0 - x0, win_v0 + y1];
        let to_page = |x: f64, y: f64| [q(x + offset[0]), q(offset[1] - y)];
        let [px, py] = layer.pitch();
        let cr = |v: f64, n: usize| (v.max(0.0) as usize).min(n);
        let c0 = cr(((x0 - trim[0]) / px).floor(), layer.cells[0]);
        let c1 = cr(((x1 - trim[0]) / px).ceil(), layer.cells[0]);
        let r0 = cr(((trim[3] - y1) / py).floor(), layer.cells[1]);
        let r1 = cr(((trim[3] - y0) / py).ceil(), layer.cells[1]);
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

        let clipped = marks::clipped(trim, &registration, to_page);
        let mut marks = Vec::new();
        marks::overlap_ticks(
            &mut marks,
            &marks::Seams {
                tile: [tr, tc],
                tiles: [rows, cols],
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
                tiles: [rows, cols],
            },
            [bar_u, bar_v],
            pw,
        );
        sheets.push(Sheet {
            number: sheets.len() + 1,
            layer: k,
            tile: [tr, tc],
            tiles: [rows, cols],
            window: window.map(q),
            offset,
            cells: [c0, r0, c1 - c0, r1 - r0],
            outlines,
            clipped,
            marks,
            scale_x: [[q(bar_u), q(bar_v)], [q(bar_u + 100.0), q(bar_v)]],
            scale_y: [[q(ybar_u), q(ybar_v)], [q(ybar_u), q(ybar_v + 100.0)]],
            square: square.map(q),
            registration: registration
                .iter()
                .map(|&[x, y]| to_page(x, y))
                .filter(|&[u, v]| u > window[0] && u < window[2] && v > window[1] && v < window[3])
                .collect(),
        });
    }
    Ok(Layout {
        page: [pw, ph],
        page_name: opts.page.name(),
        mirror: opts.mirror,
        title,
        sheets,
        halftone: Vec::new(),
    })
}
