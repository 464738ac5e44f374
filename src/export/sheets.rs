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
mod tests;
