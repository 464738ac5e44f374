//! SVG writer for the sheet layout: one user unit is one millimetre on the printed page.
//!
//! Each page is one group; `sheets/NN.svg` holds one page at its exact paper size
//! (`width="210mm" height="297mm" viewBox="0 0 210 297"` for A4), `sheets.svg` holds every
//! page, each layer's tiles in their grid, for a quick look or a large-format printer.

use svg::Document;
use svg::node::element::{
    Circle, ClipPath, Group, Image, Line, Path, Rectangle, Text as TextElement, Title,
};

use super::{HAIR, Layout, Mark, Sheet, num};
use crate::export::halftone::PageImage;

/// Gap between pages in the overview.
const GAP: f64 = 10.0;

/// The file name of page `number` (1-based).
pub(crate) fn page_name(number: usize) -> String {
    format!("sheets/{number:02}.svg")
}

/// Path data of rectilinear loops, with H/V steps.
fn path_data(loops: &[Vec<[f64; 2]>]) -> String {
    let mut d = String::new();
    for l in loops {
        d.push_str(&format!("M{} {}", num(l[0][0]), num(l[0][1])));
        for w in l.windows(2) {
            if w[1][1] == w[0][1] {
                d.push_str(&format!("H{}", num(w[1][0])));
            } else if w[1][0] == w[0][0] {
                d.push_str(&format!("V{}", num(w[1][1])));
            } else {
                d.push_str(&format!("L{} {}", num(w[1][0]), num(w[1][1])));
            }
        }
        d.push('Z');
    }
    d
}

/// A gray layer's halftone: its 1-bit PNG at the printer's resolution, shown dot for dot.
fn halftone_image(img: &PageImage) -> Image {
    pixel_image(img.at, img.size, &img.png)
}

/// A PNG placed at `at` (mm) and stretched to `size` (mm), every pixel drawn as a sharp
/// square (no smoothing): how the sheets and the calibration page show printer dots.
pub(crate) fn pixel_image(at: [f64; 2], size: [f64; 2], png: &[u8]) -> Image {
    use base64::Engine;
    Image::new()
        .set("x", num(at[0]))
        .set("y", num(at[1]))
        .set("width", num(size[0]))
        .set("height", num(size[1]))
        .set("preserveAspectRatio", "none")
        .set(
            "style",
            "image-rendering:pixelated;image-rendering:crisp-edges",
        )
        .set(
            "href",
            format!(
                "data:image/png;base64,{}",
                base64::engine::general_purpose::STANDARD.encode(png)
            ),
        )
}

fn marks_group(marks: &[Mark]) -> (Group, Group) {
    let mut strokes = Group::new().set("fill", "none").set("stroke", "#000");
    let mut texts = Group::new()
        .set("fill", "#000")
        .set("font-family", "Helvetica, Arial, sans-serif");
    for m in marks {
        match m {
            Mark::Line { from, to, width } => {
                strokes = strokes.add(
                    Line::new()
                        .set("x1", num(from[0]))
                        .set("y1", num(from[1]))
                        .set("x2", num(to[0]))
                        .set("y2", num(to[1]))
                        .set("stroke-width", num(*width)),
                );
            }
            Mark::Circle {
                center,
                radius,
                width,
            } => {
                strokes = strokes.add(
                    Circle::new()
                        .set("cx", num(center[0]))
                        .set("cy", num(center[1]))
                        .set("r", num(*radius))
                        .set("stroke-width", num(*width)),
                );
            }
            Mark::Rect { at, size, width } => {
                strokes = strokes.add(
                    Rectangle::new()
                        .set("x", num(at[0]))
                        .set("y", num(at[1]))
                        .set("width", num(size[0]))
                        .set("height", num(size[1]))
                        .set("stroke-width", num(*width)),
                );
            }
            Mark::Text { at, size, text } => {
                texts = texts.add(
                    TextElement::new(text.clone())
                        .set("x", num(at[0]))
                        .set("y", num(at[1]))
                        .set("font-size", num(*size)),
                );
            }
        }
    }
    (strokes, texts)
}

/// This layer's cells on the page: the one place a page's cells are drawn.
fn cells_path(s: &Sheet) -> Option<Path> {
    if s.outlines.is_empty() {
        return None;
    }
    Some(
        Path::new()
            .set("d", path_data(&s.outlines))
            .set("fill", "#000")
            .set("fill-rule", "nonzero")
            .set("stroke", "none"),
    )
}

/// One page as a group in page millimetres; ids inside are prefixed with the page number.
fn page_group(layout: &Layout, s: &Sheet) -> Group {
    let clip_id = format!("window-{:02}", s.number);
    let [u0, v0, u1, v1] = s.window;
    let clip = ClipPath::new().set("id", clip_id.clone()).add(
        Rectangle::new()
            .set("x", num(u0))
            .set("y", num(v0))
            .set("width", num(u1 - u0))
            .set("height", num(v1 - v0)),
    );
    let (clipped_strokes, _) = marks_group(&s.clipped);
    let mut inside = Group::new().set("clip-path", format!("url(#{clip_id})"));
    if let Some(img) = layout.halftone_of(s.number - 1) {
        inside = inside.add(halftone_image(img));
    } else if let Some(cells) = cells_path(s) {
        inside = inside.add(cells);
    }
    if !s.frame.is_empty() {
        // The cut outline under the frame, so the frame's black covers its inner half (as in
        // the PDF).
        inside = inside
            .add(
                Path::new()
                    .set("id", format!("cut-{:02}", s.number))
                    .set("d", path_data(&s.cut))
                    .set("fill", "none")
                    .set("stroke", "#808080")
                    .set("stroke-width", num(HAIR)),
            )
            .add(
                Path::new()
                    .set("id", format!("frame-{:02}", s.number))
                    .set("d", path_data(&s.frame))
                    .set("fill", "#000")
                    .set("fill-rule", "nonzero")
                    .set("stroke", "none"),
            );
    }
    inside = inside.add(clipped_strokes);
    let (strokes, texts) = marks_group(&s.marks);
    let mut g = Group::new()
        .set("id", format!("page-{:02}", s.number))
        .add(clip)
        .add(inside)
        .add(strokes)
        .add(texts);
    if layout.mirror {
        g = g.set(
            "transform",
            format!("matrix(-1 0 0 1 {} 0)", num(s.page[0])),
        );
    }
    g
}

fn document(width: f64, height: f64, title: String) -> Document {
    Document::new()
        .set("width", format!("{}mm", num(width)))
        .set("height", format!("{}mm", num(height)))
        .set("viewBox", format!("0 0 {} {}", num(width), num(height)))
        .add(Title::new(title))
}

fn finish(doc: Document) -> Vec<u8> {
    format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{doc}\n").into_bytes()
}

/// `sheets/NN.svg`: one page at its paper size.
pub(crate) fn page(layout: &Layout, s: &Sheet) -> Vec<u8> {
    let [w, h] = s.page;
    let title = format!(
        "{} - layer {} - page {} of {}",
        layout.title,
        s.layer,
        s.number,
        layout.sheets.len()
    );
    let doc = document(w, h, title)
        .add(
            // A white page, so that viewers that show transparency as black still show marks.
            Rectangle::new()
                .set("width", num(w))
                .set("height", num(h))
                .set("fill", "#fff"),
        )
        .add(page_group(layout, s));
    finish(doc)
}

/// `sheets.svg`: all pages at 1 unit = 1 mm, each layer's tiles in their grid (so a tiled layer
/// appears assembled), layers one below the other; each page at its own size and orientation.
pub(crate) fn overview(layout: &Layout) -> Vec<u8> {
    // Per layer: its tile grid and page size (every page of a layer has the same).
    let mut bands: Vec<([usize; 2], [f64; 2])> = Vec::new();
    for s in &layout.sheets {
        if s.layer >= bands.len() {
            bands.resize(s.layer + 1, ([0, 0], [0.0, 0.0]));
        }
        bands[s.layer] = (s.tiles, s.page);
    }
    let band_w = |&([_, cols], [w, _]): &([usize; 2], [f64; 2])| {
        cols as f64 * w + cols.saturating_sub(1) as f64 * GAP
    };
    let band_h = |&([rows, _], [_, h]): &([usize; 2], [f64; 2])| {
        rows as f64 * h + rows.saturating_sub(1) as f64 * GAP
    };
    let mut tops = Vec::new();
    let mut y = 0.0;
    for b in &bands {
        tops.push(y);
        if band_h(b) > 0.0 {
            y += band_h(b) + GAP;
        }
    }
    let total_w = bands.iter().map(band_w).fold(layout.paper[0], f64::max);
    let total_h = (y - GAP).max(layout.paper[1]);
    let mut doc = document(total_w, total_h, format!("{} - all sheets", layout.title));
    for s in &layout.sheets {
        let [w, h] = s.page;
        let (ox, oy) = (
            s.tile[1] as f64 * (w + GAP),
            tops[s.layer] + s.tile[0] as f64 * (h + GAP),
        );
        doc = doc.add(
            Group::new()
                .set("transform", format!("translate({} {})", num(ox), num(oy)))
                .add(
                    Rectangle::new()
                        .set("width", num(w))
                        .set("height", num(h))
                        .set("fill", "#fff")
                        .set("stroke", "#888")
                        .set("stroke-width", "0.3"),
                )
                .add(page_group(layout, s)),
        );
    }
    finish(doc)
}
