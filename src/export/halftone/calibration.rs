//! The tone-calibration page of every film export (`calibration.pdf`, `calibration.svg`):
//! patches of known toner coverage, halftoned with the same screen, cells and resolution as
//! the layers, each labelled with its coverage, and a 100 mm bar to check the print's scale.
//! Printed on the same film, printer and settings as the layers, its patches give the film's
//! tone curve (`--film-curve`, docs/halftone.md says how to measure it).

use pdf_writer::{Content, Filter, Finish, Name, Pdf, Rect, Ref, Str, TextStr};
use svg::Document;
use svg::node::element::{Line, Rectangle, Text, Title};

use super::{Raster, png_1bit, screen};
use crate::scene::{Layer, Scene};

/// The coverages printed, one patch each.
pub const PATCHES: [f64; 12] = [0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0];
/// Patch side in mm (wide enough for a phone camera to average a region well inside it).
const PATCH_MM: f64 = 30.0;
const COLUMNS: usize = 4;
const GAP_MM: f64 = 12.0;
const LEFT_MM: f64 = 18.0;
const TOP_MM: f64 = 40.0;
const PT_PER_MM: f64 = 72.0 / 25.4;

struct Patch {
    coverage: f64,
    at: [f64; 2],
    size: [f64; 2],
    raster: Raster,
}

/// The patches for `scene`'s finest layer (its cells, so each patch is screened as the cells
/// are) at `dpi`, laid out on the page.
fn patches(scene: &Scene, dpi: u32) -> Vec<Patch> {
    let finest = scene
        .layers
        .iter()
        .min_by(|a, b| {
            let (pa, pb) = (a.pitch(), b.pitch());
            pa[0].min(pa[1]).total_cmp(&pb[0].min(pb[1]))
        })
        .expect("a scene has layers");
    let [px, py] = finest.pitch();
    let (nx, ny) = (
        ((PATCH_MM / px).floor() as usize).max(1),
        ((PATCH_MM / py).floor() as usize).max(1),
    );
    let cell = Layer {
        z: finest.z,
        size: [nx as f64 * px, ny as f64 * py],
        cells: [nx, ny],
        center: [0.0, 0.0],
    };
    PATCHES
        .iter()
        .enumerate()
        .map(|(n, &c)| {
            let (col, row) = (n % COLUMNS, n / COLUMNS);
            Patch {
                coverage: c,
                at: [
                    LEFT_MM + col as f64 * (PATCH_MM + GAP_MM),
                    TOP_MM + row as f64 * (PATCH_MM + GAP_MM),
                ],
                size: cell.size,
                raster: screen(&cell, &vec![c; nx * ny], dpi),
            }
        })
        .collect()
}

fn label(c: f64) -> String {
    format!("coverage {} %", (c * 100.0).round())
}

fn lines(dpi: u32) -> [String; 3] {
    [
        "softshadow tone calibration".into(),
        format!(
            "Print on the layers' film, printer and settings at 100 % scale ({dpi} dpi); the bar below must measure 100 mm."
        ),
        "Per patch write coverage,transmittance (clear film = 1) in a CSV for --film-curve (docs/halftone.md).".into(),
    ]
}

/// Vertical position of the scale bar.
fn bar_v() -> f64 {
    TOP_MM + PATCHES.len().div_ceil(COLUMNS) as f64 * (PATCH_MM + GAP_MM) + 6.0
}

/// `calibration.pdf`: one page of `page` mm (width, height).
pub fn pdf(scene: &Scene, dpi: u32, page: [f64; 2]) -> Vec<u8> {
    let ps = patches(scene, dpi);
    let mut pdf = Pdf::new();
    let (catalog, tree, font, page_id, content) = (
        Ref::new(1),
        Ref::new(2),
        Ref::new(3),
        Ref::new(4),
        Ref::new(5),
    );
    let image = |n: usize| Ref::new(6 + n as i32);
    {
        let mut cat = pdf.catalog(catalog);
        cat.pages(tree);
        cat.viewer_preferences()
            .pair(Name(b"PrintScaling"), Name(b"None"));
    }
    pdf.pages(tree).kids([page_id]).count(1);
    pdf.type1_font(font)
        .base_font(Name(b"Helvetica"))
        .encoding_predefined(Name(b"WinAnsiEncoding"));
    let [w, h] = page;
    let k = PT_PER_MM as f32;
    let mut c = Content::new();
    c.transform([k, 0.0, 0.0, -k, 0.0, (h * PT_PER_MM) as f32]);
    c.set_fill_gray(0.0);
    c.set_stroke_gray(0.0);
    let text = |c: &mut Content, u: f64, v: f64, size: f32, s: &str| {
        c.begin_text();
        c.set_font(Name(b"F1"), size);
        c.set_text_matrix([1.0, 0.0, 0.0, -1.0, u as f32, v as f32]);
        // WinAnsi: the text is ASCII.
        c.show(Str(s.as_bytes()));
        c.end_text();
    };
    for (n, l) in lines(dpi).iter().enumerate() {
        text(
            &mut c,
            LEFT_MM,
            18.0 + 6.0 * n as f64,
            if n == 0 { 5.0 } else { 3.0 },
            l,
        );
    }
    for (n, p) in ps.iter().enumerate() {
        let ([u, v], [pw, ph]) = (p.at, p.size);
        c.save_state();
        c.transform([pw as f32, 0.0, 0.0, -(ph as f32), u as f32, (v + ph) as f32]);
        c.x_object(Name(format!("P{n}").as_bytes()));
        c.restore_state();
        // A hairline frame 1 mm outside the patch, so the clear patch can be found.
        c.set_line_width(0.1);
        c.rect(
            (u - 1.0) as f32,
            (v - 1.0) as f32,
            (pw + 2.0) as f32,
            (ph + 2.0) as f32,
        );
        c.stroke();
        text(&mut c, u, v + ph + 6.0, 3.0, &label(p.coverage));
    }
    let bv = bar_v();
    c.set_line_width(0.3);
    c.move_to(LEFT_MM as f32, bv as f32);
    c.line_to((LEFT_MM + 100.0) as f32, bv as f32);
    for t in [0.0, 100.0] {
        c.move_to((LEFT_MM + t) as f32, (bv - 2.0) as f32);
        c.line_to((LEFT_MM + t) as f32, (bv + 2.0) as f32);
    }
    c.stroke();
    text(&mut c, LEFT_MM + 104.0, bv + 1.0, 3.0, "100 mm");
    let data = super::super::sheets::compress(&c.finish());
    {
        let mut pg = pdf.page(page_id);
        pg.media_box(Rect::new(
            0.0,
            0.0,
            (w * PT_PER_MM) as f32,
            (h * PT_PER_MM) as f32,
        ));
        pg.parent(tree);
        pg.contents(content);
        let mut res = pg.resources();
        res.fonts().pair(Name(b"F1"), font);
        let mut xo = res.x_objects();
        for n in 0..ps.len() {
            xo.pair(Name(format!("P{n}").as_bytes()), image(n));
        }
        xo.finish();
    }
    pdf.stream(content, &data).filter(Filter::FlateDecode);
    for (n, p) in ps.iter().enumerate() {
        let bytes = super::compress_image(&p.raster.packed_white_is_one());
        let mut x = pdf.image_xobject(image(n), &bytes);
        x.filter(Filter::FlateDecode);
        x.width(p.raster.width as i32);
        x.height(p.raster.height as i32);
        x.image_mask(true);
        x.bits_per_component(1);
        x.interpolate(false);
    }
    pdf.document_info(Ref::new(6 + ps.len() as i32))
        .title(TextStr("softshadow - tone calibration"))
        .creator(TextStr("softshadow"));
    pdf.finish()
}

/// `calibration.svg`: the same page, 1 unit = 1 mm.
pub fn svg(scene: &Scene, dpi: u32, page: [f64; 2]) -> Vec<u8> {
    let num = super::super::sheets::num;
    let [w, h] = page;
    let mut doc = Document::new()
        .set("width", format!("{}mm", num(w)))
        .set("height", format!("{}mm", num(h)))
        .set("viewBox", format!("0 0 {} {}", num(w), num(h)))
        .add(Title::new("softshadow - tone calibration"))
        .add(
            Rectangle::new()
                .set("width", num(w))
                .set("height", num(h))
                .set("fill", "#fff"),
        );
    let text = |u: f64, v: f64, size: f64, s: &str| {
        Text::new(s)
            .set("x", num(u))
            .set("y", num(v))
            .set("font-size", num(size))
            .set("font-family", "Helvetica, Arial, sans-serif")
    };
    for (n, l) in lines(dpi).iter().enumerate() {
        doc = doc.add(text(
            LEFT_MM,
            18.0 + 6.0 * n as f64,
            if n == 0 { 5.0 } else { 3.0 },
            l,
        ));
    }
    for p in patches(scene, dpi) {
        let ([u, v], [pw, ph]) = (p.at, p.size);
        let png = png_1bit(&p.raster, dpi);
        doc = doc
            .add(crate::export::sheets::pixel_image([u, v], [pw, ph], &png))
            .add(
                Rectangle::new()
                    .set("x", num(u - 1.0))
                    .set("y", num(v - 1.0))
                    .set("width", num(pw + 2.0))
                    .set("height", num(ph + 2.0))
                    .set("fill", "none")
                    .set("stroke", "#000")
                    .set("stroke-width", "0.1"),
            )
            .add(text(u, v + ph + 6.0, 3.0, &label(p.coverage)));
    }
    let bv = bar_v();
    for (a, b) in [
        ([LEFT_MM, bv], [LEFT_MM + 100.0, bv]),
        ([LEFT_MM, bv - 2.0], [LEFT_MM, bv + 2.0]),
        ([LEFT_MM + 100.0, bv - 2.0], [LEFT_MM + 100.0, bv + 2.0]),
    ] {
        doc = doc.add(
            Line::new()
                .set("x1", num(a[0]))
                .set("y1", num(a[1]))
                .set("x2", num(b[0]))
                .set("y2", num(b[1]))
                .set("stroke", "#000")
                .set("stroke-width", "0.3"),
        );
    }
    doc = doc.add(text(LEFT_MM + 104.0, bv + 1.0, 3.0, "100 mm"));
    format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{doc}\n").into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::preset;

    #[test]
    fn patches_print_their_coverage_and_fit_the_page() {
        let s = preset("paper-fig10-film").unwrap();
        let ps = patches(&s, 600);
        assert_eq!(ps.len(), PATCHES.len());
        for p in &ps {
            let n = (p.raster.width * p.raster.height) as f64;
            let got = p.raster.count() as f64 / n;
            assert!((got - p.coverage).abs() < 0.002, "{} vs {got}", p.coverage);
            assert!(p.at[0] + p.size[0] <= 210.0 - 10.0 && p.at[1] + p.size[1] < 297.0 - 10.0);
        }
        assert!(bar_v() < 287.0);
        let a = pdf(&s, 600, [210.0, 297.0]);
        assert!(a.starts_with(b"%PDF-") && a == pdf(&s, 600, [210.0, 297.0]));
        let v = String::from_utf8(svg(&s, 600, [210.0, 297.0])).unwrap();
        assert!(v.contains("coverage 50 %") && v.contains("data:image/png;base64,"));
    }
}
