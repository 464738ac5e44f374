//! One sheet as it will be cut, as a small gray picture for the run report, and the film part
//! of the LEGO build plan: which sheet goes into which course and how its tabs sit.
//!
//! The picture is drawn from the same geometry as the pages (the layer's cells, the film frame
//! and its cut outline from `export::frame`), not from a raster of the PDF: white is what is cut
//! away, light gray the clear film, black the print.

use std::fmt::Write;

use super::tiling::{extents, frames, tiling};
use super::{SheetOptions, num};
use crate::design::{Design, Png};
use crate::export::ExportError;
use crate::export::lego::Plan;

/// Installation x intervals inside `loops` (nonzero rule) along the line y.
pub(crate) fn inside_spans(loops: &[Vec<[f64; 2]>], y: f64) -> Vec<(f64, f64)> {
    let mut cross: Vec<(f64, i32)> = Vec::new();
    for l in loops {
        for i in 0..l.len() {
            let (a, b) = (l[i], l[(i + 1) % l.len()]);
            // Half-open in y, so a vertex on the line counts once.
            if (a[1] <= y) != (b[1] <= y) {
                let x = a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                cross.push((x, if b[1] > a[1] { 1 } else { -1 }));
            }
        }
    }
    cross.sort_by(|p, q| p.0.total_cmp(&q.0));
    let mut spans = Vec::new();
    let mut w = 0;
    let mut start = 0.0;
    for (x, d) in cross {
        let was = w != 0;
        w += d;
        match (was, w != 0) {
            (false, true) => start = x,
            (true, false) => spans.push((start, x)),
            _ => {}
        }
    }
    spans
}

/// Largest side of the preview in pixels.
const PREVIEW_MAX_PX: f64 = 480.0;

/// Layer `k`'s sheet as cut, at up to 4 pixels per mm (at most 480 pixels a side).
pub fn cut_preview(design: &Design, opts: &SheetOptions, k: usize) -> Result<Png, ExportError> {
    let scene = &design.scene;
    let (Some(layer), Some(grid)) = (scene.layers.get(k), design.layers.get(k)) else {
        return Err(ExportError::Invalid(format!("sheets: no layer {k}")));
    };
    let frames = frames(scene, opts)?;
    let e = extents(scene, frames.as_deref())[k];
    let mm = |l: &Vec<[i64; 2]>| -> Vec<[f64; 2]> {
        l.iter()
            .map(|p| [p[0] as f64 / 1000.0, p[1] as f64 / 1000.0])
            .collect()
    };
    type Loops = Vec<Vec<[f64; 2]>>;
    let (cut, print): (Loops, Loops) = match &frames {
        Some(f) => (
            f[k].cut.iter().map(mm).collect(),
            f[k].print.iter().map(mm).collect(),
        ),
        None => (
            vec![vec![[e[0], e[1]], [e[2], e[1]], [e[2], e[3]], [e[0], e[3]]]],
            Vec::new(),
        ),
    };
    let margin = 2.0;
    let (w_mm, h_mm) = (e[2] - e[0] + 2.0 * margin, e[3] - e[1] + 2.0 * margin);
    let ppm = (PREVIEW_MAX_PX / w_mm.max(h_mm)).min(4.0);
    let (w, h) = ((w_mm * ppm).ceil() as usize, (h_mm * ppm).ceil() as usize);
    let trim = [
        layer.center[0] - layer.size[0] / 2.0,
        layer.center[1] + layer.size[1] / 2.0,
    ];
    let [px, py] = layer.pitch();
    let mut pixels = vec![255u8; w * h];
    for j in 0..h {
        let y = e[3] + margin - (j as f64 + 0.5) / ppm;
        let x_of = |i: usize| e[0] - margin + (i as f64 + 0.5) / ppm;
        let printed = inside_spans(&print, y);
        for (xa, xb) in inside_spans(&cut, y) {
            for i in 0..w {
                let x = x_of(i);
                if x < xa || x > xb {
                    continue;
                }
                let (c, r) = ((x - trim[0]) / px, (trim[1] - y) / py);
                let cell = c >= 0.0
                    && r >= 0.0
                    && (c as usize) < grid.cols
                    && (r as usize) < grid.rows
                    && grid.get(c as usize, r as usize);
                let ink = cell || printed.iter().any(|&(a, b)| x >= a && x <= b);
                pixels[j * w + i] = if ink { 0 } else { 210 };
            }
        }
    }
    Ok(Png::gray(w, h, pixels))
}

/// The film sheets' part of the LEGO build plan (Markdown): for every layer the pages that
/// print it, the course its tabs go through and how they sit.
pub fn plan_section(
    design: &Design,
    opts: &SheetOptions,
    plan: &Plan,
) -> Result<String, ExportError> {
    let scene = &design.scene;
    let frames = frames(scene, opts)?;
    let tiles = tiling(scene, opts, frames.as_deref())?;
    let mut m = String::new();
    let _ = writeln!(m, "\n## Film sheets (sheets.pdf)\n");
    let Some(frames) = frames else {
        let _ = writeln!(
            m,
            "The scene says `outside: open`: the sheets carry no frame; cut each at its crop marks."
        );
        return Ok(m);
    };
    let _ = writeln!(
        m,
        "Every sheet is printed black from its cell grid out to the wall, with a {}-stud tab in the middle of each side and a square hole over each stud under the tab. Cut each sheet along its thin gray outline, the tabs' holes included. A layer printed on more than one page: overlap its tiles by {} mm, matching the ticks at the page edges and the registration marks, and tape them before cutting.\n",
        plan.tab_studs,
        num(opts.overlap_mm)
    );
    let _ = writeln!(m, "| layer | z (mm) | pages | course | how it sits |");
    let _ = writeln!(m, "|---|---|---|---|---|");
    let mut first = 1;
    for (k, lt) in tiles.iter().enumerate() {
        let n = lt.pages();
        let pages = if n == 1 {
            format!("{first}")
        } else {
            format!("{first}–{}", first + n - 1)
        };
        first += n;
        let course = plan.courses.iter().find(|c| c.holds_layer == Some(k));
        let sit = match course {
            Some(c) => format!(
                "build the wall up to z = {:.1} mm; lay the sheet {} with its four tabs in the {}-stud gaps of course {} and the tab holes over the studs of course {}; course {} bridges the gaps",
                c.bottom_mm,
                if opts.mirror {
                    "ink side down"
                } else {
                    "ink side up"
                },
                plan.tab_studs,
                c.number,
                c.number.saturating_sub(1),
                c.number + 1
            ),
            None => "no course holds this layer (see the notes)".into(),
        };
        let fp = &frames[k].footprint;
        let _ = writeln!(
            m,
            "| {k} | {} | {pages} | {} | {sit}; sheet {} × {} mm over the tabs |",
            num(scene.layers[k].z),
            course.map_or("–".into(), |c| c.number.to_string()),
            num((fp.tabs.iter().map(|t| t.x1).max().unwrap_or(0)
                - fp.tabs.iter().map(|t| t.x0).min().unwrap_or(0)) as f64
                / 1000.0),
            num((fp.tabs.iter().map(|t| t.y1).max().unwrap_or(0)
                - fp.tabs.iter().map(|t| t.y0).min().unwrap_or(0)) as f64
                / 1000.0),
        );
    }
    Ok(m)
}
