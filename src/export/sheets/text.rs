//! Label text: Helvetica advance widths, so a label line can be shrunk to fit the page, and the
//! ASCII-only form of names that the PDF's standard font can show; the label lines themselves.

use super::{LABEL_SIZE, Mark, SMALL_SIZE, SheetOptions, num, q};
use crate::scene::Layer;

/// Advance widths of Helvetica (and Arial, which matches it) for ASCII 32..=126, in 1/1000 em,
/// from the font's AFM metrics.
const HELVETICA_WIDTHS: [u16; 95] = [
    278, 278, 355, 556, 556, 889, 667, 191, 333, 333, 389, 584, 278, 333, 278, 278, 556, 556, 556,
    556, 556, 556, 556, 556, 556, 556, 278, 278, 584, 584, 584, 556, 1015, 667, 667, 722, 722, 667,
    611, 778, 722, 278, 500, 667, 556, 833, 722, 778, 667, 778, 722, 667, 611, 722, 667, 944, 667,
    667, 611, 278, 278, 278, 469, 556, 333, 556, 556, 500, 556, 556, 278, 556, 556, 222, 222, 500,
    222, 833, 556, 556, 556, 556, 333, 500, 278, 556, 500, 722, 500, 500, 500, 334, 260, 334, 584,
];

/// Width of an ASCII line in em (font sizes).
pub(super) fn text_width_em(s: &str) -> f64 {
    s.bytes()
        .map(|b| {
            HELVETICA_WIDTHS
                .get((b as usize).wrapping_sub(32))
                .copied()
                .unwrap_or(556) as f64
        })
        .sum::<f64>()
        / 1000.0
}

/// Printable ASCII only, so the PDF's standard Helvetica shows every character.
pub(super) fn ascii(s: &str) -> String {
    s.chars()
        .map(|c| if (' '..='~').contains(&c) { c } else { '?' })
        .collect()
}

/// The design name as printed: ASCII, cut at 60 characters so that the label stays legible.
pub(super) fn title(name: &str) -> String {
    let mut title = ascii(name);
    if title.len() > 60 {
        title.truncate(57);
        title.push_str("...");
    }
    title
}

/// What a page's label says about it.
pub(super) struct LabelPage<'a> {
    pub title: &'a str,
    pub layer: usize,
    pub layers: usize,
    pub spec: &'a Layer,
    /// 1-based page number and the page count.
    pub number: usize,
    pub total: usize,
    /// Tile row and column (0-based) and the tile grid's rows and columns.
    pub tile: [usize; 2],
    pub tiles: [usize; 2],
    /// Whether the sheet carries the film frame, and the LEGO course its tabs go through.
    pub framed: bool,
    pub course: Option<usize>,
}

/// The five label lines below the horizontal scale bar starting at (`bar_u`, `bar_v`), each
/// shrunk where it would run past the right margin of a page `page_width` mm wide.
pub(super) fn label(
    marks: &mut Vec<Mark>,
    opts: &SheetOptions,
    p: &LabelPage,
    [bar_u, bar_v]: [f64; 2],
    page_width: f64,
) {
    let LabelPage {
        title,
        layer: k,
        layers,
        spec: layer,
        number,
        total,
        tile: [tr, tc],
        tiles: [rows, cols],
        framed,
        course,
    } = *p;
    let side = if opts.mirror {
        "MIRRORED print: lay the ink side down, away from the lights. This text reads \
                 correctly from the lights' side."
    } else {
        "Ink side up, towards the lights. This text reads correctly from the lights' \
                 side."
    };
    let lines = [
        (
            SMALL_SIZE,
            format!(
                "Scale bars 100 mm across and down, ticks 1 mm. Print at 100 % (no fit \
                         to page) on {}.",
                opts.page.name()
            ),
        ),
        (
            LABEL_SIZE,
            format!(
                "{title} | layer {k} of {} | z = {} mm | page {} of {total}",
                layers,
                num(layer.z),
                number,
            ),
        ),
        (
            SMALL_SIZE,
            format!(
                "layers/{k:02}.png: {} x {} mm, {} x {} cells, centre ({}, {}) mm | \
                         tile row {} of {rows}, column {} of {cols}",
                num(layer.size[0]),
                num(layer.size[1]),
                layer.cells[0],
                layer.cells[1],
                num(layer.center[0]),
                num(layer.center[1]),
                tr + 1,
                tc + 1
            ),
        ),
        (SMALL_SIZE, side.to_string()),
        (
            SMALL_SIZE,
            match (framed, course) {
                (true, Some(c)) => format!(
                    "Cut along the thin outline (frame, tabs, stud holes). The tabs go through \
                     the gaps of LEGO course {c}, their holes over the studs of the course below."
                ),
                (true, None) => "Cut along the thin outline (frame, tabs, stud holes).".into(),
                (false, _) => "Cut at the crop marks.".into(),
            },
        ),
    ];
    let room = page_width - opts.margin_mm - bar_u;
    for (i, (size, text)) in lines.into_iter().enumerate() {
        // Shrink a line that would run past the right margin (a long design name).
        let size = size.min(room / text_width_em(&text));
        marks.push(Mark::Text {
            at: [q(bar_u), q(bar_v + [3.5, 8.0, 11.5, 15.0, 18.5][i])],
            size: (size * 1000.0).floor() / 1000.0,
            text,
        });
    }
}
