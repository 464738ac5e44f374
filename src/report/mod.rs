//! The HTML report of a run (`report.html`): one self-contained page that shows the target next
//! to the physical shadow, the shadow layer by layer, the layer images, the convergence plot, the
//! metrics, the fabrication summary and links to every file.
//!
//! [`html`] turns a plain [`ReportInput`] into the page's text; it does no I/O and gives the same
//! bytes for the same input. The page opens offline: images are base64 `data:` URIs, the plots
//! are inline SVG, the CSS is inline, and nothing refers to the network (file links are relative
//! and percent-encoded, so even a path that looks like a URL stays one). The skeleton lives in
//! `templates/report.html`; its `{{name}}` placeholders are filled here with escaped text or with
//! HTML fragments built from escaped text.
//!
//! Files: `input.rs` fills a [`ReportInput`] from a design's typed parts, `page.rs` fills the
//! template (escaping, images, links), `sections.rs` builds each section's fragment; the plots
//! come from [`crate::chart`] and the numbers from [`crate::format`].

pub mod build_it;
mod input;
pub mod lamp;
mod page;
mod sections;
#[cfg(test)]
mod tests;

use crate::atomic::FileSet;
use crate::design::Png;
use crate::metrics::Metrics;

pub use page::html;

/// Everything the report shows. Every part is optional: what a run lacks is left out of the page
/// with a short note saying so.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReportInput {
    /// Page heading, e.g. the name of the target picture.
    pub title: String,
    /// The target as optimised (`target.png`, screen pixels).
    pub target_png: Option<Png>,
    /// The physical shadow (`shadow.png`): the object as built when the scene has a build.
    pub shadow_png: Option<Png>,
    /// The same layers' ideal image (zero thickness), for a scene with a build section.
    pub ideal_png: Option<Png>,
    /// The brightest image the lights can make (no layers), normalised by its maximum: the
    /// light model's vignetting, which the shadow is matched against. `None` for ideal lights.
    pub brightest_png: Option<Png>,
    /// The shadow with layers engaged one by one from the top (`cumulative/NN.png`), captioned.
    pub cumulative: Vec<Picture>,
    /// The layer images (`layers/NN.png`), captioned, e.g. "layer 0 · z 300 mm".
    pub layers: Vec<Picture>,
    /// The optimiser's log, in order; drawn as PSNR and energy against the iteration.
    pub convergence: Vec<ConvergencePoint>,
    /// Physical shadow against the target.
    pub metrics: Option<Metrics>,
    /// Optimisation method, seed, iterations and wall time, as in the design's provenance.
    pub method: Option<String>,
    pub seed: Option<u64>,
    pub iterations: Option<u64>,
    pub seconds: Option<f64>,
    /// Free-form rows describing the set-up (screen, lights, layers), shown with the metrics.
    pub scene: Vec<(String, String)>,
    /// Free-form rows from post-processing (cells changed, components joined, ...).
    pub postprocess: Vec<(String, String)>,
    /// How much PSNR each part built slightly off costs, most sensitive first
    /// ([`crate::tolerance`]).
    pub tolerance: Vec<(String, String)>,
    /// One row per STL file.
    pub stl: Vec<StlRow>,
    /// What to print or cut and how large (layers, sheets, frame parts).
    pub print_sizes: Vec<PrintSize>,
    /// Fraction of the open (portal) area of each layer lost to cell growth, in [0, 1],
    /// by layer label.
    pub open_area_lost: Vec<(String, f64)>,
    /// LEGO parts list: part name and count.
    pub lego_parts: Vec<(String, u64)>,
    /// One film sheet as it will be cut (frame, tabs and stud holes), captioned.
    pub sheet: Option<Picture>,
    /// The "Build it" section: print settings, order, assembly, the body's picture.
    pub build_it: Option<build_it::BuildIt>,
    /// The "Lamp" section: each lighting's LED pattern beside its predicted shadow.
    pub lamp: Option<lamp::Lamp>,
    /// A design with light groups: per lighting its target, predicted shadow, LED pattern and
    /// figures, shown instead of the one target and shadow (empty for a plain design).
    pub lightings: Vec<LightingView>,
    /// Every output file, by path relative to the report's folder.
    pub files: Vec<FileLink>,
}

/// Links to every file of `files` with its size, sorted by path.
pub fn file_links(files: &FileSet) -> Vec<FileLink> {
    let mut links: Vec<FileLink> = files
        .files
        .iter()
        .map(|(path, bytes)| FileLink {
            path: path.clone(),
            bytes: Some(bytes.len() as u64),
        })
        .collect();
    links.sort_by(|a, b| a.path.cmp(&b.path));
    links
}

/// One lighting of a design with light groups, as the report shows it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LightingView {
    /// e.g. "lighting 0 (left)".
    pub name: String,
    pub target: Picture,
    /// The physical shadow under this lighting (colour where the lighting is coloured).
    pub shadow: Picture,
    /// The LEDs lit for it, as they lie ([`crate::export::leds::LedPlan::pattern_png`]).
    pub pattern: Option<Picture>,
    /// The headline figure: PSNR (dB) of the linear image, the mean over its channels.
    pub psnr_db: f64,
    /// Figure rows: PSNR (per channel for colour), SSIM, CIEDE2000 mean.
    pub rows: Vec<(String, String)>,
}

/// A captioned PNG.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Picture {
    pub label: String,
    pub png: Png,
}

/// One point of the convergence log.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ConvergencePoint {
    pub iteration: u64,
    pub seconds: f64,
    /// The energy the method minimises (its own model).
    pub energy: f64,
    /// PSNR of the physical image against the target.
    pub psnr_db: f64,
}

impl From<&crate::optimize::Step> for ConvergencePoint {
    fn from(s: &crate::optimize::Step) -> ConvergencePoint {
        ConvergencePoint {
            iteration: s.iteration as u64,
            seconds: s.seconds,
            energy: s.energy,
            psnr_db: s.psnr_db,
        }
    }
}

/// One STL file of the export.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StlRow {
    /// Path relative to the report (becomes a link).
    pub file: String,
    pub triangles: u64,
    pub bytes: u64,
}

/// The physical size of one thing to fabricate.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PrintSize {
    /// What it is, e.g. "layer 0 (z 300 mm)" or "sheet 1 (A4)".
    pub item: String,
    pub width_mm: f64,
    pub height_mm: f64,
    pub thickness_mm: Option<f64>,
}

/// A link to an output file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FileLink {
    /// Path relative to the report's folder, `/`-separated.
    pub path: String,
    /// File size, shown beside the link when known.
    pub bytes: Option<u64>,
}
