//! `sheets.json`: what each page shows and where, in final (mirrored) page millimetres, so
//! that a checker can verify the printed pages without parsing PDF or SVG.

use serde::{Deserialize, Serialize};

use super::{Layout, q, svg};

impl Layout {
    /// Page u after mirroring, on a page `width` mm wide.
    pub(crate) fn mirror_u(&self, u: f64, width: f64) -> f64 {
        if self.mirror { q(width - u) } else { u }
    }

    /// `sheets.json`: what is on each page and where, in final (mirrored) page millimetres.
    pub(crate) fn manifest(&self) -> Manifest {
        let pages = self
            .sheets
            .iter()
            .map(|s| {
                let width = s.page[0];
                let m = |p: [f64; 2]| [self.mirror_u(p[0], width), p[1]];
                let span = |a: f64, b: f64| {
                    let (a, b) = (self.mirror_u(a, width), self.mirror_u(b, width));
                    [a.min(b), a.max(b)]
                };
                // u = a·x + e, v = d·y + f maps installation mm to final page mm.
                let (a, e) = if self.mirror {
                    (-1.0, q(width - s.offset[0]))
                } else {
                    (1.0, q(s.offset[0]))
                };
                let [wu0, wu1] = span(s.window[0], s.window[2]);
                let [su0, su1] = span(s.square[0], s.square[2]);
                ManifestPage {
                    page: s.number,
                    svg: svg::page_name(s.number),
                    layer: s.layer,
                    size_mm: s.page,
                    tile: s.tile,
                    tiles: s.tiles,
                    window_mm: [wu0, s.window[1], wu1, s.window[3]],
                    to_page: [a, 0.0, 0.0, -1.0, e, q(s.offset[1])],
                    cells: s.cells,
                    scale_x_mm: [m(s.scale_x[0]), m(s.scale_x[1])],
                    scale_y_mm: [m(s.scale_y[0]), m(s.scale_y[1])],
                    square_mm: [su0, s.square[1], su1, s.square[3]],
                    registration_mm: s.registration.iter().map(|&p| m(p)).collect(),
                    framed: !s.frame.is_empty(),
                    cut_mm: s
                        .cut
                        .iter()
                        .map(|l| l.iter().map(|&p| m(p)).collect())
                        .collect(),
                }
            })
            .collect();
        Manifest {
            format: MANIFEST_FORMAT.into(),
            page: ManifestPaper {
                name: self.page_name.clone(),
                size_mm: self.paper,
            },
            mirror: self.mirror,
            pages,
        }
    }
}

/// The format tag of `sheets.json`.
/// `/2` added each page's size (landscape pages), its film frame and its cut outline.
pub const MANIFEST_FORMAT: &str = "softshadow-sheets/2";

/// `sheets.json`: where everything is on each page, in millimetres from the printed page's
/// top-left corner (v down), after mirroring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub page: ManifestPaper,
    pub mirror: bool,
    pub pages: Vec<ManifestPage>,
}

/// The paper of every page, in portrait (a landscape page is this turned).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestPaper {
    pub name: String,
    pub size_mm: [f64; 2],
}

/// One page of `sheets.pdf` (and `sheets/NN.svg`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestPage {
    /// 1-based page number.
    pub page: usize,
    /// The page's own SVG file.
    pub svg: String,
    /// Scene layer index.
    pub layer: usize,
    /// Width and height of this page as printed (landscape pages are wider than tall); absent
    /// in `softshadow-sheets/1`, whose pages are all the paper's portrait size.
    #[serde(default)]
    pub size_mm: [f64; 2],
    /// Tile row and column (0-based) and the tile grid's rows and columns.
    pub tile: [usize; 2],
    pub tiles: [usize; 2],
    /// The part of the page showing the installation plane: [u0, v0, u1, v1].
    pub window_mm: [f64; 4],
    /// Installation (x, y) mm → page (u, v) mm: u = a·x + c·y + e, v = b·x + d·y + f, as
    /// [a, b, c, d, e, f] (the SVG matrix order).
    pub to_page: [f64; 6],
    /// The cells drawn on this page (clipped to the window): [first column, first row,
    /// columns, rows].
    pub cells: [usize; 4],
    /// End points of the 100 mm scale bars (at their 0 and 100 mm ticks).
    pub scale_x_mm: [[f64; 2]; 2],
    pub scale_y_mm: [[f64; 2]; 2],
    /// The 10 mm square, [u0, v0, u1, v1].
    pub square_mm: [f64; 4],
    /// Centres of the registration marks whose centre lies in the window.
    pub registration_mm: Vec<[f64; 2]>,
    /// Whether the page prints the film frame (opaque out to the wall, with tabs).
    #[serde(default)]
    pub framed: bool,
    /// Where the sheet is cut, as closed loops (outer boundaries and stud holes), whole even
    /// where they run beyond the window; absent in `softshadow-sheets/1`, whose sheets are cut
    /// at the crop marks (the layer's trim).
    #[serde(default)]
    pub cut_mm: Vec<Vec<[f64; 2]>>,
}

impl Manifest {
    /// The manifest as pretty JSON.
    pub fn to_json(&self) -> Vec<u8> {
        let mut text = serde_json::to_string_pretty(self).expect("manifest serialises");
        text.push('\n');
        text.into_bytes()
    }
}
