//! Transparency sheets: every layer printed 1:1 on film, as PDF and SVG (docs/fabrication.md).
//!
//! [`export`] lays the design out once ([`layout`]) and hands the same page descriptions to two
//! writers, [`pdf`] and [`svg`], so both formats show the same marks at the same place. A page
//! shows a window of the installation plane. Each sheet carries the film frame of its layer
//! (`export::frame`, the same frame and tabs as the printed layer's STL): opaque from the grid
//! out to the lamp's wall, a tab through the wall's gap on each side, and a thin cut outline
//! around frame, tabs and stud holes. Each layer is laid out on its own (`tiling`): on one page
//! where it fits, portrait or landscape, else on the fewest tiles, which overlap by
//! [`SheetOptions::overlap_mm`] and carry overlap ticks and registration marks.
//!
//! Page coordinates are millimetres from the page's top-left corner, v growing downwards, before
//! mirroring; the writers mirror the whole page (text included) when [`SheetOptions::mirror`] is
//! set. All numbers are rounded to 1 µm before they are written, so output is deterministic.
//!
//! By concern: `tiling` (extents, page windows, each layer's tile grid, the size and page-count
//! limits, [`check`]), `layout` (outlines, frame, cut outline and marks per page), `marks` (crop, registration, overlap ticks, scale
//! bars), `text` (label lines and font metrics), `manifest` (`sheets.json`), `preview` (one
//! sheet as cut for the report, the film part of the LEGO plan).

mod layout;
mod manifest;
mod marks;
pub(crate) mod outline;
mod pdf;
mod preview;
#[cfg(any(test, feature = "testkit"))]
mod proof;
pub(crate) use pdf::compress;
pub(crate) use svg::pixel_image;
mod svg;
mod text;
mod tiling;
/// Checks page rasters against the layers: for the tests and `softshadow-dev check` only.
#[cfg(any(test, feature = "testkit"))]
pub mod verify;

pub(crate) use layout::layout;
pub use manifest::{MANIFEST_FORMAT, Manifest, ManifestPage, ManifestPaper};
pub use preview::{cut_preview, plan_section};
pub use tiling::check;

use crate::atomic::FileSet;
use crate::design::Design;
use crate::export::halftone::{self, PageImage};
use crate::export::{ExportError, ExportOptions};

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
    /// Width of the ring around a sheet's extent (its cut outline, or its trim without a
    /// frame) that holds crop and registration marks (12 mm; crop marks take 7 mm,
    /// registration marks 11 mm of it). A framed layer that fits one page only without it gets
    /// a 3 mm ring and no registration marks (its cut outline places it).
    pub mark_ring_mm: f64,
    /// The frame the sheets carry: the export's frame, tab and clearance options (and the
    /// sheet's thickness, which sets how far rays cross it). `None` prints the cells and crop
    /// marks only, as the sheets were before the frame (cut at the crop marks, light passes
    /// beside the grid).
    pub frame: Option<ExportOptions>,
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
            frame: Some(ExportOptions::default()),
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
/// Height of the band below the window holding the horizontal scale bar and the label's five
/// lines.
const BOTTOM_BAND: f64 = 34.0;
/// Hairlines: registration marks and the cut outline.
const HAIR: f64 = 0.1;
/// The ring kept around a framed sheet's cut outline when the full mark ring does not fit.
const CUT_RING: f64 = 3.0;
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
    /// Page width and height as printed (landscape pages are wider than tall).
    pub page: [f64; 2],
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
    /// The printed film frame and tabs (opaque, holes wound the other way), in page mm.
    pub frame: Vec<Vec<[f64; 2]>>,
    /// Where the sheet is cut (frame and tabs with their stud holes, or the trim without a
    /// frame), in page mm; the whole outline, also where it runs beyond this tile's window.
    pub cut: Vec<Vec<[f64; 2]>>,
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
    /// The paper in portrait (each sheet has its own orientation).
    pub paper: [f64; 2],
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
    export_counted(design, opts).map(|(files, _)| files)
}

/// [`export`], with the number of pages printed (for the bill of materials).
pub fn export_counted(
    design: &Design,
    opts: &SheetOptions,
) -> Result<(FileSet, usize), ExportError> {
    let mut layout = layout(design, opts)?;
    layout.halftone = halftone_pages(design, &layout, opts.dpi);
    let pages = layout.sheets.len();
    let mut files = FileSet::new();
    files.add("sheets.pdf", pdf::write(&layout));
    for s in &layout.sheets {
        files.add(svg::page_name(s.number), svg::page(&layout, s));
    }
    files.add("sheets.svg", svg::overview(&layout));
    files.add("sheets.json", layout.manifest().to_json());
    Ok((files, pages))
}

#[cfg(test)]
mod tests {
    use super::text::text_width_em;
    use super::tiling::{check_options, frames, tiling};
    use super::*;
    use crate::scene::preset;
    use crate::testkit::{one_page_scene, random_design};

    /// The sheets as they were before the frame: cells and crop marks only.
    fn unframed() -> SheetOptions {
        SheetOptions {
            frame: None,
            ..SheetOptions::default()
        }
    }

    fn film(page: Page) -> SheetOptions {
        SheetOptions {
            page,
            frame: Some(ExportOptions {
                thickness: 0.1,
                ..ExportOptions::default()
            }),
            ..SheetOptions::default()
        }
    }

    fn pages_per_layer(l: &Layout, layers: usize) -> Vec<usize> {
        (0..layers)
            .map(|k| l.sheets.iter().filter(|s| s.layer == k).count())
            .collect()
    }

    #[test]
    fn small_layers_take_one_page_each_and_large_ones_tile() {
        let d = random_design(one_page_scene(), 1);
        let l = layout(&d, &unframed()).unwrap();
        assert_eq!(l.sheets.len(), 2);
        assert!(l.sheets.iter().all(|s| s.tiles == [1, 1]));

        let d = random_design(preset("small").unwrap(), 1);
        let l = layout(&d, &unframed()).unwrap();
        // 300, 333 and 367 mm + 2 × 12 mm ring: on A4 (178 × 243 mm portrait window, 265 ×
        // 156 mm landscape) 324 mm takes 2 × 2 tiles, 357 and 391 mm take 3 × 2 (portrait) or
        // 2 × 3 (landscape), portrait first on a tie.
        assert_eq!(pages_per_layer(&l, 3), [4, 6, 6]);
        assert!(l.sheets.iter().all(|s| s.page == [210.0, 297.0]));
        for s in &l.sheets {
            let [_, _, cols, rows] = s.cells;
            assert!(cols > 0 && rows > 0, "every tile shows part of its layer");
        }
    }

    #[test]
    fn lego_lamp_film_sheets_take_one_a3_page_or_two_a4_tiles_per_layer() {
        let d = random_design(preset("lego-lamp-film").unwrap(), 1);
        // With the frame out to the 192 mm wall and the tabs through it, a sheet is 208 mm.
        let l = layout(&d, &film(Page::A3)).unwrap();
        assert_eq!(pages_per_layer(&l, 3), [1, 1, 1]);
        let l4 = layout(&d, &film(Page::A4)).unwrap();
        assert_eq!(pages_per_layer(&l4, 3), [2, 2, 2]);
        // Two A4 tiles: 208 mm fits neither the portrait window (178 mm across) nor the
        // landscape one (156 mm high), so portrait wins the tie, one tile above the other.
        assert!(
            l4.sheets
                .iter()
                .all(|s| s.page == [210.0, 297.0] && s.tiles == [1, 2]),
            "{:?}",
            l4.sheets
                .iter()
                .map(|s| (s.page, s.tiles))
                .collect::<Vec<_>>()
        );
        let l = layout(&d, &film(Page::Letter)).unwrap();
        assert_eq!(pages_per_layer(&l, 3), [2, 2, 2]);
        // Before the frame: a 128 mm layer fits one A4 page on its own.
        let before = layout(
            &d,
            &SheetOptions {
                frame: None,
                ..film(Page::A4)
            },
        )
        .unwrap();
        assert_eq!(pages_per_layer(&before, 3), [1, 2, 2]);
    }

    #[test]
    fn paper_layers_take_two_by_two_a3_pages() {
        let d = random_design(preset("paper-fig10-film").unwrap(), 1);
        let l = layout(&d, &film(Page::A3)).unwrap();
        assert_eq!(l.sheets[0].tiles, [2, 2]);
        assert_eq!(l.sheets.len(), 12);
        let l = layout(&d, &film(Page::A4)).unwrap();
        assert_eq!(l.sheets.len(), 18);
    }

    #[test]
    fn the_frame_is_the_stl_frame_and_is_printed_on_every_tile() {
        let d = random_design(preset("lego-lamp-film").unwrap(), 3);
        let o = film(Page::A4);
        let eo = o.frame.clone().unwrap();
        let body = crate::export::lego::Body::for_scene(&d.scene, &eo);
        let fr = frames(&d.scene, &o).unwrap().unwrap();
        for (k, f) in fr.iter().enumerate() {
            assert_eq!(
                f.footprint,
                crate::export::frame::footprint(&d.scene, k, &body, &eo),
                "the sheet's frame is the STL's footprint"
            );
        }
        let l = layout(&d, &o).unwrap();
        for s in &l.sheets {
            assert!(!s.frame.is_empty(), "page {} prints its frame", s.number);
            assert_eq!(s.cut.len(), 1 + fr[s.layer].footprint.holes.len());
        }
        // `outside: open`: nothing is meant to stop light beside a grid, so no frame.
        let mut open = d.clone();
        open.scene.outside = crate::scene::Outside::Open;
        let l = layout(&open, &o).unwrap();
        assert!(
            l.sheets
                .iter()
                .all(|s| s.frame.is_empty() && s.cut.len() == 1)
        );
    }

    #[test]
    fn each_layer_gets_the_fewest_pages_that_cover_it() {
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
                frame: None,
                ..SheetOptions::default()
            };
            let windows = check_options(&opts).unwrap();
            let t = tiling(&scene, &opts, None).unwrap();
            for (k, lt) in t.iter().enumerate() {
                let e = lt.extent;
                let ring = lt.ring;
                let want = [e[0] - ring, e[1] - ring, e[2] + ring, e[3] + ring];
                // The tiles cover the extent and its ring; the last ones still overlap it.
                let first = lt.tile_window(0, 0, opts.overlap_mm);
                let last = lt.tile_window(lt.rows - 1, lt.cols - 1, opts.overlap_mm);
                assert!(
                    first[0] <= want[0] + 1e-9 && first[3] >= want[3] - 1e-9,
                    "layer {k}"
                );
                assert!(
                    last[2] >= want[2] - 1e-9 && last[1] <= want[1] + 1e-9,
                    "layer {k}"
                );
                assert!(
                    last[0] < want[2] && last[3] > want[1],
                    "layer {k}: a tile shows nothing"
                );
                // No orientation takes fewer pages.
                for &(_, [ww, wh]) in &windows {
                    let n = |len: f64, win: f64| {
                        if len <= win {
                            1
                        } else {
                            ((len - win) / (win - opts.overlap_mm)).ceil() as usize + 1
                        }
                    };
                    let other = n(want[2] - want[0], ww) * n(want[3] - want[1], wh);
                    assert!(
                        lt.pages() <= other,
                        "layer {k}: {} pages, {other} turned",
                        lt.pages()
                    );
                }
            }
            Ok(())
        })
        .budget_ms(300);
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
            assert!(o.frame.is_some());
            let l = layout(&d, &o).unwrap();
            for s in &l.sheets {
                for m in &s.marks {
                    if let Mark::Text { at, size, text } = m {
                        let right = at[0] + size * text_width_em(text);
                        assert!(
                            right <= s.page[0] - o.margin_mm + 1e-6,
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
        // With the frame out to the wall every layer's extent is the body's.
        let d = random_design(preset("lego-lamp-film").unwrap(), 2);
        let l = layout(&d, &film(Page::A3)).unwrap();
        let regs = |s: &Sheet| -> Vec<Mark> {
            s.clipped
                .iter()
                .filter(|m| matches!(m, Mark::Circle { .. }))
                .cloned()
                .collect()
        };
        assert_eq!(regs(&l.sheets[0]).len(), 8);
        assert_eq!(regs(&l.sheets[0]), regs(&l.sheets[1]));
        assert_eq!(regs(&l.sheets[0]), regs(&l.sheets[2]));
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
        let l = layout(d, &unframed()).unwrap();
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

    #[test]
    fn far_apart_layers_are_refused_without_walking_the_tiles() {
        // Issue 15: a layer centred at 1e9 mm walked rows × cols (~10¹⁴) tiles first.
        let mut scene = one_page_scene();
        scene.layers[0].center = [1e9, 1e9];
        // A frame out to a wall round both is refused: beyond the 10 m export range.
        assert!(check(&scene, &SheetOptions::default()).is_err());
        let t0 = std::time::Instant::now();
        let pages = check(&scene, &unframed()).unwrap();
        assert!(t0.elapsed().as_secs_f64() < 1.0);
        // Each layer is laid out on its own and fits one page.
        assert_eq!(pages, 2);
        let mut huge = one_page_scene();
        huge.layers[0].size = [1e300, 1e300];
        let e = check(&huge, &unframed()).unwrap_err();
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
