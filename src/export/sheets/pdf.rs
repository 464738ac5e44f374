//! PDF writer for the sheet layout (pdf-writer, our own path drawing).
//!
//! Each page's content starts with one matrix that turns page millimetres (origin top-left,
//! v down) into PDF points (origin bottom-left, y up), mirrored left-right when asked, so every
//! later coordinate is written in millimetres exactly as in the SVG. Text uses the standard
//! Helvetica font (nothing embedded). The catalog asks viewers not to scale when printing
//! (`/ViewerPreferences << /PrintScaling /None >>`). Content streams are Flate-compressed at a
//! fixed level and no dates or random ids are written, so the bytes depend only on the layout.

use std::io::Write;

use flate2::Compression;
use flate2::write::ZlibEncoder;
use pdf_writer::{Content, Filter, Finish, Name, Pdf, Rect, Ref, Str, TextStr};

use super::{HAIR, Layout, Mark, Sheet, q};
use crate::export::halftone::PageImage;

/// Points per millimetre.
pub(crate) const PT_PER_MM: f64 = 72.0 / 25.4;
/// Bézier handle length of a quarter circle, as a fraction of the radius.
const KAPPA: f64 = 0.552_284_749_8;

fn f(v: f64) -> f32 {
    q(v) as f32
}

fn draw_marks(c: &mut Content, marks: &[Mark]) {
    for m in marks {
        match m {
            Mark::Line { from, to, width } => {
                c.set_line_width(f(*width));
                c.move_to(f(from[0]), f(from[1]));
                c.line_to(f(to[0]), f(to[1]));
                c.stroke();
            }
            Mark::Circle {
                center,
                radius,
                width,
            } => {
                let ([x, y], r) = (*center, *radius);
                let k = r * KAPPA;
                c.set_line_width(f(*width));
                c.move_to(f(x + r), f(y));
                c.cubic_to(f(x + r), f(y + k), f(x + k), f(y + r), f(x), f(y + r));
                c.cubic_to(f(x - k), f(y + r), f(x - r), f(y + k), f(x - r), f(y));
                c.cubic_to(f(x - r), f(y - k), f(x - k), f(y - r), f(x), f(y - r));
                c.cubic_to(f(x + k), f(y - r), f(x + r), f(y - k), f(x + r), f(y));
                c.close_path();
                c.stroke();
            }
            Mark::Rect { at, size, width } => {
                c.set_line_width(f(*width));
                c.rect(f(at[0]), f(at[1]), f(size[0]), f(size[1]));
                c.stroke();
            }
            Mark::Text { at, size, text } => {
                c.begin_text();
                c.set_font(Name(b"F1"), f(*size));
                // The page matrix flips v; flip the text back so it stands upright.
                c.set_text_matrix([1.0, 0.0, 0.0, -1.0, f(at[0]), f(at[1])]);
                c.show(Str(text.as_bytes()));
                c.end_text();
            }
        }
    }
}

/// Fill closed loops with the nonzero rule (holes are wound the other way).
fn fill_loops(c: &mut Content, loops: &[Vec<[f64; 2]>]) {
    if loops.is_empty() {
        return;
    }
    for l in loops {
        c.move_to(f(l[0][0]), f(l[0][1]));
        for p in &l[1..] {
            c.line_to(f(p[0]), f(p[1]));
        }
        c.close_path();
    }
    c.fill_nonzero();
}

/// This layer's cells: the one place a page's cells are drawn.
fn draw_cells(c: &mut Content, s: &Sheet) {
    fill_loops(c, &s.outlines);
}

/// The cut outline, then the film frame and tabs over it: the outline is a hairline at 50 %
/// gray centred on the frame's edge, so the black covers its inner half and only the outer half
/// shows: "cut here", outside the print, never lightening the frame.
fn draw_frame(c: &mut Content, s: &Sheet) {
    if s.frame.is_empty() {
        return;
    }
    c.set_stroke_gray(0.5);
    c.set_line_width(f(HAIR));
    for l in &s.cut {
        c.move_to(f(l[0][0]), f(l[0][1]));
        for p in &l[1..] {
            c.line_to(f(p[0]), f(p[1]));
        }
        c.close_path();
    }
    c.stroke();
    c.set_stroke_gray(0.0);
    fill_loops(c, &s.frame);
}

/// Name of a page's halftone image in its resources.
const HALFTONE: &[u8] = b"Ht";

/// Paint a gray layer's halftone: a 1-bit image mask at the printer's resolution, filled with
/// the current (black) colour where the toner goes, the clear film left unpainted.
fn draw_halftone(c: &mut Content, img: &PageImage) {
    let ([u, v], [w, h]) = (img.at, img.size);
    c.save_state();
    // Image space's unit square, first row at its top, onto the v-down page millimetres.
    c.transform([w as f32, 0.0, 0.0, -(h as f32), u as f32, (v + h) as f32]);
    c.x_object(Name(HALFTONE));
    c.restore_state();
}

fn write_halftone(pdf: &mut Pdf, id: Ref, img: &PageImage) {
    let r = &img.raster;
    let data = crate::export::halftone::compress_image(&r.packed_white_is_one());
    let mut x = pdf.image_xobject(id, &data);
    x.filter(Filter::FlateDecode);
    x.width(r.width as i32);
    x.height(r.height as i32);
    x.image_mask(true);
    x.bits_per_component(1);
    x.interpolate(false);
}

pub(crate) fn compress(bytes: &[u8]) -> Vec<u8> {
    let mut z = ZlibEncoder::new(Vec::new(), Compression::new(6));
    z.write_all(bytes).expect("writing to memory");
    z.finish().expect("writing to memory")
}

/// `sheets.pdf`: every page of the layout.
pub(crate) fn write(layout: &Layout) -> Vec<u8> {
    let mut pdf = Pdf::new();
    let catalog = Ref::new(1);
    let tree = Ref::new(2);
    let font = Ref::new(3);
    let info = Ref::new(4);
    let page_ref = |n: usize| Ref::new(5 + 2 * n as i32);
    let content_ref = |n: usize| Ref::new(6 + 2 * n as i32);

    {
        let mut cat = pdf.catalog(catalog);
        cat.pages(tree);
        cat.viewer_preferences()
            .pair(Name(b"PrintScaling"), Name(b"None"));
    }
    pdf.pages(tree)
        .kids((0..layout.sheets.len()).map(page_ref))
        .count(layout.sheets.len() as i32);
    pdf.type1_font(font)
        .base_font(Name(b"Helvetica"))
        .encoding_predefined(Name(b"WinAnsiEncoding"));
    pdf.document_info(info)
        .title(TextStr(&format!("{} - transparency sheets", layout.title)))
        .creator(TextStr("softshadow"))
        .producer(TextStr("softshadow (pdf-writer)"));

    for (n, s) in layout.sheets.iter().enumerate() {
        let [w, h] = s.page;
        let media = Rect::new(0.0, 0.0, (w * PT_PER_MM) as f32, (h * PT_PER_MM) as f32);
        let mut c = Content::new();
        let k = PT_PER_MM as f32;
        let (a, e) = if layout.mirror {
            (-k, (w * PT_PER_MM) as f32)
        } else {
            (k, 0.0)
        };
        c.transform([a, 0.0, 0.0, -k, e, (h * PT_PER_MM) as f32]);
        c.set_fill_gray(0.0);
        c.set_stroke_gray(0.0);
        // Blockers and the marks that may cross the window's edge, clipped to the window.
        c.save_state();
        let [u0, v0, u1, v1] = s.window;
        c.rect(f(u0), f(v0), f(u1 - u0), f(v1 - v0));
        c.clip_nonzero();
        c.end_path();
        if let Some(img) = layout.halftone_of(n) {
            draw_halftone(&mut c, img);
        } else {
            draw_cells(&mut c, s);
        }
        draw_frame(&mut c, s);
        draw_marks(&mut c, &s.clipped);
        c.restore_state();
        draw_marks(&mut c, &s.marks);
        let data = compress(&c.finish());

        let mut page = pdf.page(page_ref(n));
        page.media_box(media);
        page.parent(tree);
        page.contents(content_ref(n));
        let image_ref = Ref::new(5 + 2 * layout.sheets.len() as i32 + n as i32);
        {
            let mut res = page.resources();
            res.fonts().pair(Name(b"F1"), font);
            if layout.halftone_of(n).is_some() {
                res.x_objects().pair(Name(HALFTONE), image_ref);
            }
        }
        page.finish();
        pdf.stream(content_ref(n), &data)
            .filter(Filter::FlateDecode);
        if let Some(img) = layout.halftone_of(n) {
            write_halftone(&mut pdf, image_ref, img);
        }
    }
    pdf.finish()
}
