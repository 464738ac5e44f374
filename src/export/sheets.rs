//! Transparency sheets: every layer printed 1:1 on film, as PDF and SVG (docs/fabrication.md).
//!
//! [`export`] lays the design out once ([`layout`]) and hands the same page descriptions to two
//! writers, [`pdf`] and [`svg`], so both formats show the same marks at the same place. A page
//! shows a window of the installation plane: every layer uses the same grid of windows over the
//! union of all layers (plus a ring for marks), so registration marks sit at the same place on
//! the page and relative to the layers on every sheet, and a layer larger than the page is tiled
//! over several pages that overlap by [`SheetOptions::overlap_mm`].
//!
//! Page coordinates are millimetres from the page's top-left corner, v growing downwards, before
//! mirroring; the writers mirror the whole page (text included) when [`SheetOptions::mirror`] is
//! set. All numbers are rounded to 1 µm before they are written, so output is deterministic.
//!
//! By concern: `tiling` (page window, tile grid, the size and page-count limits, [`check`]),
//! `layout` (outlines and marks per page), `marks` (crop, registration, overlap ticks, scale
//! bars), `text` (label lines and font metrics), `manifest` (`sheets.json`).

mod layout;
mod manifest;
mod marks;
pub(crate) mod outline;
mod pdf;
pub(crate) use pdf::compress;
mod svg;
mod text;
mod tiling;
/// Checks page rasters against the layers: for the tests and `softshadow-dev check` only.
#[cfg(any(test, feature = "testkit"))]
pub mod verify;

pub(crate) use layout::layout;
pub use manifest::{MANIFEST_FORMAT, Manifest, ManifestPage, ManifestPaper};
pub use tiling::check;

use crate::atomic::FileSet;
use crate::design::Design;
use crate::export::ExportError;
use crate::export::halftone::{self, PageImage};

/// Paper size of the sheets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Page {
    /// ISO A4, 210 × 297 mm (the default).
    A4,
    /// ISO A3, 297 × 420 mm.
    A3,
    /// US Letter, 215.9 × 279.4 mm.
    Letter,
    /// Any portrait page, width × height in mm.
    Custom { width_mm: f64, height_mm: f64 },
}

impl Page {
    /// Width and height in mm.
    pub fn size_mm(&self) -> [f64; 2] {
        match *self {
            Page::A4 => [210.0, 297.0],
            Page::A3 => [297.0, 420.0],
            Page::Letter => [215.9, 279.4],
            Page::Custom {
                width_mm,
                height_mm,
            } => [width_mm, height_mm],
        }
    }

    /// The name printed on labels and in `sheets.json`.
    pub fn name(&self) -> String {
        match self {
            Page::A4 => "A4".into(),
            Page::A3 => "A3".into(),
            Page::Letter => "Letter".into(),
            Page::Custom { .. } => {
                let [w, h] = self.size_mm();
                format!("{} x {} mm", num(w), num(h))
            }
        }
    }
}

/// How the sheets are laid out. Every length is in millimetres.
#[derive(Debug, Clone, PartialEq)]
pub struct SheetOptions {
    /// Paper size (A4 by default).
    pub page: Page,
    /// Mirror every page left-right (text included), for film printed with the ink facing the
    /// screen; the label then reads correctly from the lights' side through the film.
    pub mirror: bool,
    /// Design name printed on each label (ASCII; other characters print as `?` in the PDF).
    pub name: String,
    /// Blank border on every page edge that printers cannot print on (10 mm).
    pub margin_mm: f64,
    /// How far neighbouring tiles of a layer larger than the page overlap (10 mm).
    pub overlap_mm: f64,
    /// Width of the ring around the union of the layers that holds crop and registration
    /// marks (12 mm; crop marks take 7 mm, registration marks 11 mm of it).
    pub mark_ring_mm: f64,
    /// Printer resolution of the halftone of gray film layers, dots per inch (600).
    pub dpi: u32,
}

impl Default for SheetOptions {
    fn default() -> Self {
        SheetOptions {
            page: Page::A4,
            mirror: false,
            name: "softshadow".into(),
            margin_mm: 10.0,
            overlap_mm: 10.0,
            mark_ring_mm: 12.0,
            dpi: crate::export::halftone::DEFAULT_DPI,
        }
    }
}

/// Most pages one export may produce; beyond it the layers are far larger than the paper.
pub const MAX_PAGES: usize = 1000;
/// Largest page side in mm: PDF viewers and printers refuse pages beyond 14 400 pt (200 in).
pub const MAX_PAGE_MM: f64 = 5080.0;

/// Width of the strip left of the window holding the vertical scale bar.
const LEFT_STRIP: f64 = 12.0;
/// Height of the band below the window holding the horizontal scale bar and the label.
const BOTTOM_BAND: f64 = 30.0;
/// Hairlines: registration marks.
const HAIR: f64 = 0.1;
/// Crop marks, scale bars and the 10 mm square.
const THIN: f64 = 0.15;
/// Crop marks start this far beyond the trim corner and are this long.
const CROP_GAP: f64 = 2.0;
const CROP_LEN: f64 = 5.0;
/// Registration marks: centre offset beyond the union of the layers, ring radii, cross half-size.
const REG_OFFSET: f64 = 6.0;
const REG_RADII: [f64; 2] = [2.0, 4.0];
const REG_CROSS: f64 = 5.0;
/// Text sizes (cap height is about 0.72 of these for Helvetica).
const LABEL_SIZE: f64 = 3.0;
const SMALL_SIZE: f64 = 2.5;

/// A drawing instruction in page millimetres (v down), before mirroring.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Mark {
    /// A stroked straight line.
    Line {
        from: [f64; 2],
        to: [f64; 2],
        width: f64,
    },
    /// A stroked circle.
    Circle {
        center: [f64; 2],
        radius: f64,
        width: f64,
    },
    /// A stroked rectangle, top-left corner and size.
    Rect {
        at: [f64; 2],
        size: [f64; 2],
        width: f64,
    },
    /// Left-aligned text with its baseline starting at `at`.
    Text {
        at: [f64; 2],
        size: f64,
        text: String,
    },
}

/// One printed page: a window of one layer and its marks.
#[derive(Debug, Clone)]
pub(crate) struct Sheet {
    /// 1-based page number (PDF page, `sheets/NN.svg`).
    pub number: usize,
    pub layer: usize,
    /// Tile row and column (0-based) and the tile grid's rows and columns.
    pub tile: [usize; 2],
    pub tiles: [usize; 2],
    /// The part of the page that shows the installation plane: [u0, v0, u1, v1].
    pub window: [f64; 4],
    /// Installation (x, y) mm → page (u, v) mm: u = x + e, v = −y + f (before mirroring).
    pub offset: [f64; 2],
    /// First cell column and row of the traced window and its size in cells.
    pub cells: [usize; 4],
    /// Blocker outlines in page mm, each loop closed implicitly.
    pub outlines: Vec<Vec<[f64; 2]>>,
    /// Marks clipped to the window (crop and registration marks).
    pub clipped: Vec<Mark>,
    /// Marks outside the window (scale bars, square, overlap ticks, labels).
    pub marks: Vec<Mark>,
    /// End points of the 100 mm scale bars and the 10 mm square [u0, v0, u1, v1].
    pub scale_x: [[f64; 2]; 2],
    pub scale_y: [[f64; 2]; 2],
    pub square: [f64; 4],
    /// Registration mark centres inside the window.
    pub registration: Vec<[f64; 2]>,
}

/// All pages of a design.
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    pub page: [f64; 2],
    pub page_name: String,
    pub mirror: bool,
    pub title: String,
    pub sheets: Vec<Sheet>,
    /// Per sheet (same order), the halftone a gray film layer prints there instead of its
    /// outlines ([`halftone_pages`]); empty when no layer is gray.
    pub halftone: Vec<Option<PageImage>>,
}

impl Layout {
    /// The halftone sheet `n` (0-based) prints, if its layer is gray.
    pub(crate) fn halftone_of(&self, n: usize) -> Option<&PageImage> {
        self.halftone.get(n).and_then(Option::as_ref)
    }
}

/// Cut every gray film layer's halftone at `dpi` into the pages of `layout`.
fn halftone_pages(design: &Design, layout: &Layout, dpi: u32) -> Vec<Option<PageImage>> {
    let rasters = halftone::design_rasters(design, dpi);
    if rasters.iter().all(Option::is_none) {
        return Vec::new();
    }
    layout
        .sheets
        .iter()
        .map(|s| {
            let r = rasters[s.layer].as_ref()?;
            halftone::page_image(&design.scene.layers[s.layer], r, dpi, s.offset, s.window)
        })
        .collect()
}

/// Round to 1 µm so that written numbers do not depend on float noise; never returns −0.
pub(crate) fn q(v: f64) -> f64 {
    let r = (v * 1000.0).round() / 1000.0;
    if r == 0.0 { 0.0 } else { r }
}

/// A length as text with at most three decimals and no trailing zeros.
pub(crate) fn num(v: f64) -> String {
    let s = format!("{:.3}", q(v));
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// The transparency sheets of a design: `sheets.pdf` (every page), `sheets/NN.svg` (one SVG per
/// page, NN = the 1-based PDF page number), `sheets.svg` (every page side by side, one row per
/// layer, in one SVG at 1 unit = 1 mm) and `sheets.json` (what each page shows and where).
pub fn export(design: &Design, opts: &SheetOptions) -> Result<FileSet, ExportError> {
    let mut layout = layout(design, opts)?;
    layout.halftone = halftone_pages(design, &layout, opts.dpi);
    let mut files = FileSet::new();
    files.add("sheets.pdf", pdf::write(&layout));
    for s in &layout.sheets {
        files.add(svg::page_name(s.number), svg::page(&layout, s));
    }
    files.add("sheets.svg", svg::overview(&layout));
    files.add("sheets.json", layout.manifest().to_json());
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::text::text_width_em;
    use super::tiling::{check_options, tiling};
    use super::*;
    use crate::scene::{Scene, preset};
    use crate::testkit::{one_page_scene, random_design};

    #[test]
    fn small_layers_take_one_page_each_and_large_ones_tile() {
        let d = random_design(one_page_scene(), 1);
        let l = layout(&d, &SheetOptions::default()).unwrap();
        assert_eq!(l.sheets.len(), 2);
        assert!(l.sheets.iter().all(|s| s.tiles == [1, 1]));

        let d = random_design(preset("small").unwrap(), 1);
        let l = layout(&d, &SheetOptions::default()).unwrap();
        // 366.7 mm + 2 × 12 mm ring over a 178 × 247 mm A4 window: 3 columns, 2 rows.
        assert_eq!(l.sheets[0].tiles, [2, 3]);
        assert_eq!(l.sheets.len(), 18);
        for s in &l.sheets {
            let [_, _, cols, rows] = s.cells;
            assert!(cols > 0 && rows > 0, "every tile shows part of its layer");
        }
    }

    #[test]
    fn paper_layers_take_two_by_two_a3_pages() {
        let d = random_design(preset("paper-fig10").unwrap(), 1);
        let o = SheetOptions {
            page: Page::A3,
            ..SheetOptions::default()
        };
        let l = layout(&d, &o).unwrap();
        assert_eq!(l.sheets[0].tiles, [2, 2]);
        assert_eq!(l.sheets.len(), 12);
    }

    #[test]
    fn labels_stay_inside_the_page_even_with_a_long_name() {
        let d = random_design(one_page_scene(), 6);
        for page in [Page::A4, Page::Letter] {
            let o = SheetOptions {
                page,
                name: "a very long design name ".repeat(10),
                ..SheetOptions::default()
            };
            let l = layout(&d, &o).unwrap();
            for s in &l.sheets {
                for m in &s.marks {
                    if let Mark::Text { at, size, text } = m {
                        let right = at[0] + size * text_width_em(text);
                        assert!(
                            right <= l.page[0] - o.margin_mm + 1e-6,
                            "{text:?} ends at {right}"
                        );
                        assert!(*size > 0.5, "still legible");
                    }
                }
            }
        }
    }

    #[test]
    fn registration_marks_are_identical_on_every_layer() {
        let d = random_design(one_page_scene(), 2);
        let l = layout(&d, &SheetOptions::default()).unwrap();
        let regs = |s: &Sheet| -> Vec<Mark> {
            s.clipped
                .iter()
                .filter(|m| matches!(m, Mark::Circle { .. }))
                .cloned()
                .collect()
        };
        assert_eq!(regs(&l.sheets[0]).len(), 8);
        assert_eq!(regs(&l.sheets[0]), regs(&l.sheets[1]));
    }

    #[test]
    fn outlines_cover_exactly_the_blocker_cells() {
        arbtest::arbtest(|u| {
            let scene = one_page_scene();
            let layers = crate::testkit::arb_layers(u, &scene)?;
            outlines_cover(&crate::testkit::design(scene, layers));
            Ok(())
        })
        .budget_ms(300);
    }

    fn outlines_cover(d: &Design) {
        let l = layout(d, &SheetOptions::default()).unwrap();
        let s = &l.sheets[0];
        let layer = &d.scene.layers[0];
        // Shoelace area of the loops (v down: positive = blocker) equals the blocker area.
        let area: f64 = s
            .outlines
            .iter()
            .map(|lp| {
                let n = lp.len();
                (0..n)
                    .map(|i| {
                        let (a, b) = (lp[i], lp[(i + 1) % n]);
                        a[0] * b[1] - b[0] * a[1]
                    })
                    .sum::<f64>()
                    / 2.0
            })
            .sum();
        let [px, py] = layer.pitch();
        let want = d.layers[0].blocker_count() as f64 * px * py;
        // Loops are rounded to 1 µm, so allow a thousandth of the area (at least of one cell).
        assert!(
            (area - want).abs() < 1e-3 * want.max(px * py),
            "{area} vs {want}"
        );
    }

    #[test]
    fn bad_options_are_refused() {
        let d = random_design(one_page_scene(), 4);
        let mut o = SheetOptions {
            margin_mm: 60.0,
            ..SheetOptions::default()
        };
        assert!(export(&d, &o).is_err());
        o.margin_mm = f64::NAN;
        assert!(export(&d, &o).is_err());
        o.margin_mm = 10.0;
        o.overlap_mm = 100.0;
        assert!(export(&d, &o).is_err());
        o.overlap_mm = 10.0;
        let mut huge = d.clone();
        huge.scene.layers[1].size = [20_000.0, 20_000.0];
        assert!(export(&huge, &o).is_err(), "too many pages");
        o.page = Page::Custom {
            width_mm: -1.0,
            height_mm: 100.0,
        };
        assert!(export(&d, &o).is_err());
    }

    /// The old full walk over every tile of every layer, the reference for [`tiling`]'s runs.
    fn walk_every_tile(scene: &Scene, opts: &SheetOptions) -> Vec<(usize, usize, usize)> {
        let [ww, wh] = check_options(opts).unwrap();
        let t = tiling(scene, opts, [ww, wh]).unwrap();
        let reach = CROP_GAP + CROP_LEN;
        let mut tiles = Vec::new();
        for (k, trim) in t.trims.iter().enumerate() {
            for tr in 0..t.rows {
                for tc in 0..t.cols {
                    let x0 = t.x_start + tc as f64 * (ww - opts.overlap_mm);
                    let y1 = t.y_top - tr as f64 * (wh - opts.overlap_mm);
                    let (x1, y0) = (x0 + ww, y1 - wh);
                    if x1 > trim[0] - reach
                        && x0 < trim[2] + reach
                        && y1 > trim[1] - reach
                        && y0 < trim[3] + reach
                    {
                        tiles.push((k, tr, tc));
                    }
                }
            }
        }
        tiles
    }

    #[test]
    fn tile_runs_equal_the_full_walk() {
        // Whole millimetres drawn from `u`: a failure shrinks towards small layers at the origin.
        arbtest::arbtest(|u| {
            let mut scene = one_page_scene();
            for l in &mut scene.layers {
                l.center = [
                    f64::from(u.int_in_range(-1000..=1000)?),
                    f64::from(u.int_in_range(-1000..=1000)?),
                ];
                l.size = [
                    f64::from(u.int_in_range(1..=900)?),
                    f64::from(u.int_in_range(1..=900)?),
                ];
            }
            let opts = SheetOptions {
                page: *u.choose(&[Page::A4, Page::A3, Page::Letter])?,
                ..SheetOptions::default()
            };
            let want = walk_every_tile(&scene, &opts);
            let got = tiling(&scene, &opts, check_options(&opts).unwrap())
                .unwrap()
                .tiles;
            assert_eq!(got, want, "{scene:?} on {opts:?}");
            Ok(())
        })
        .budget_ms(300);
    }

    #[test]
    fn far_apart_layers_are_refused_without_walking_the_tiles() {
        // Issue 15: a layer centred at 1e9 mm walked rows × cols (~10¹⁴) tiles first.
        let mut scene = one_page_scene();
        scene.layers[0].center = [1e9, 1e9];
        let t0 = std::time::Instant::now();
        let pages = check(&scene, &SheetOptions::default()).unwrap();
        assert!(t0.elapsed().as_secs_f64() < 1.0);
        // Each layer is smaller than a window, so it needs at most 2 × 2 tiles.
        assert!((2..=8).contains(&pages), "{pages} pages");
        let mut huge = one_page_scene();
        huge.layers[0].size = [1e300, 1e300];
        let e = check(&huge, &SheetOptions::default()).unwrap_err();
        assert!(e.to_string().contains("--page"), "{e}");
        let big = SheetOptions {
            page: Page::Custom {
                width_mm: 5081.0,
                height_mm: 300.0,
            },
            ..SheetOptions::default()
        };
        assert!(
            check(&one_page_scene(), &big)
                .unwrap_err()
                .to_string()
                .contains("5080")
        );
    }

    #[test]
    fn output_is_deterministic() {
        let d = random_design(preset("small").unwrap(), 5);
        let o = SheetOptions {
            mirror: true,
            ..SheetOptions::default()
        };
        let a = export(&d, &o).unwrap();
        let b = export(&d, &o).unwrap();
        assert_eq!(a.files, b.files);
        assert!(a.get("sheets.pdf").unwrap().starts_with(b"%PDF-"));
        assert!(a.get("sheets/18.svg").is_some());
        assert!(a.get("sheets/19.svg").is_none());
    }

    #[test]
    fn numbers_have_fixed_precision() {
        assert_eq!(num(1.0), "1");
        assert_eq!(num(-0.0001), "0");
        assert_eq!(num(2.864583333), "2.865");
        assert_eq!(num(-12.5), "-12.5");
    }
}
