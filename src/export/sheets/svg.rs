//! SVG writer for the sheet layout: one user unit is one millimetre on the printed page.
//!
//! Each page is one group; `sheets/NN.svg` holds one page at its exact paper size
//! (`width="210mm" height="297mm" viewBox="0 0 210 297"` for A4), `sheets.svg` holds every
//! page, each layer's tiles in their grid, for a quick look or a large-format printer.

use svg::Document;
use svg::node::element::{
    Circle, ClipPath, Group, Image, Line, Path, Rectangle, Text as TextElement, Title,
};

use super::{Layout, Mark, Sheet, num};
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
    use base64::Engine;
    Image::new()
        .set("x", num(img.at[0]))
        .set("y", num(img.at[1]))
        .set("width", num(img.size[0]))
        .set("height", num(img.size[1]))
        .set("preserveAspectRatio", "none")
        .set(
            "style",
            "image-rendering:pixelated;image-rendering:crisp-edges",
        )
        .set(
            "href",
            format!(
                "data:image/png;base64,{}",
                base64::engine::general_purpose::STANDARD.encode(&img.png)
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
    } else if !s.outlines.is_empty() {
        inside = inside.add(
            Path::new()
                .set("d", path_data(&s.outlines))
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
            format!("matrix(-1 0 0 1 {} 0)", num(layout.page[0])),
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
    let [w, h] = layout.page;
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
/// appears assembled), layers one below the other.
pub(crate) fn overview(layout: &Layout) -> Vec<u8> {
    let [w, h] = layout.page;
    let [rows, cols] = layout.sheets.first().map_or([1, 1], |s| s.tiles);
    let layers = layout
        .sheets
        .iter()
        .map(|s| s.layer)
        .max()
        .map_or(0, |m| m + 1);
    let placed: Vec<(&Sheet, usize, usize)> = layout
        .sheets
        .iter()
        .map(|s| (s, s.tile[1], s.layer * rows + s.tile[0]))
        .collect();
    let (nc, nr) = (cols.max(1), (layers * rows).max(1));
    let total_w = nc as f64 * w + (nc - 1) as f64 * GAP;
    let total_h = nr as f64 * h + (nr - 1) as f64 * GAP;
    let mut doc = document(total_w, total_h, format!("{} - all sheets", layout.title));
    for (s, c, r) in placed {
        let (ox, oy) = (c as f64 * (w + GAP), r as f64 * (h + GAP));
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
