//! The render stage: the image of a design's layers under its scene — physical (what the
//! installation as built shows, or the ideal layers') or the paper's fractional potential — with the cumulative images and the
//! metrics against a target.

use crate::atomic::FileSet;
use crate::design::Png;
use crate::grid::{GrayGrid, LayerGrid};
use crate::metrics::Metrics;
use crate::render::Renderer;
use crate::scene::Scene;

/// Which image [`render`] makes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Model {
    /// What the installation as built shows: the fraction of light reaching each pixel through
    /// the layers as the scene's `build` section makes them (slabs, grown blockers, film).
    #[default]
    Physical,
    /// The same with the ideal layers of the paper (zero thickness, exact opaque cells), as if
    /// the scene had no `build` section.
    Ideal,
    /// The paper's fractional potential (for inspecting the optimizer's view only).
    Fractional,
}

/// What [`render`] made.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// The image of the chosen model (8-bit gray, round(255·I)).
    pub image: Png,
    /// `NN.png`: the physical image with the layers engaged one by one from the lights down
    /// (Fig. 12 of the paper); empty unless asked for.
    pub cumulative: FileSet,
    /// The physical image against `target`, if one was given.
    pub metrics: Option<Metrics>,
}

/// Render `layers` under `scene` with `model`; `cumulative` adds the cumulative images.
pub fn render(
    scene: &Scene,
    layers: &[LayerGrid],
    target: Option<&[f64]>,
    model: Model,
    cumulative: bool,
) -> Rendered {
    render_mixed(scene, layers, &[], target, model, cumulative)
}

/// [`render`] of a stack whose layers may be gray (`gray` as in `Design::gray`: empty, or
/// `Some` for each gray layer). The fractional potential is a binary notion (the paper's
/// count of open layers); it is computed on the gray layers' binary view.
pub fn render_mixed(
    scene: &Scene,
    layers: &[LayerGrid],
    gray: &[Option<GrayGrid>],
    target: Option<&[f64]>,
    model: Model,
    cumulative: bool,
) -> Rendered {
    // `Ideal` renders the scene without its build section; the other models use it as it is.
    let ideal;
    let scene = match model {
        Model::Ideal => {
            ideal = scene.ideal();
            &ideal
        }
        Model::Physical | Model::Fractional => scene,
    };
    let renderer = Renderer::new(scene);
    let [w, h] = scene.screen.pixels;
    let physical = renderer.physical_mixed(layers, gray);
    let light = match model {
        Model::Physical | Model::Ideal => physical.brightness(),
        Model::Fractional => renderer.fractional(layers),
    };
    let mut files = FileSet::new();
    if cumulative {
        for (n, s) in renderer.cumulative_mixed(layers, gray).iter().enumerate() {
            files.add(
                format!("{n:02}.png"),
                Png::light(w, h, &s.brightness()).bytes,
            );
        }
    }
    Rendered {
        image: Png::light(w, h, &light),
        cumulative: files,
        metrics: target.map(|t| Metrics::compare(&physical.brightness(), t, w, h)),
    }
}

/// What [`render_printed`] made: the shadow of a film design's sheets as printed.
#[derive(Debug, Clone)]
pub struct Printed {
    /// The printed shadow (8-bit gray, round(255·I)).
    pub image: Png,
    /// Against the design's target, if it has one: the printed shadow, the continuous cells
    /// under the same beams, and the optimiser's point-sampled prediction (one ray per light to
    /// each pixel centre).
    pub metrics: Option<[Metrics; 3]>,
}

/// The shadow of what the exported sheets print (`render --halftone`): every gray layer of a
/// film design as its halftone at `dpi`, dot by dot, each light-to-pixel beam averaged over
/// the pixel's area split into `subpixels`² parts (docs/halftone.md).
pub fn render_printed(
    design: &crate::design::Design,
    dpi: u32,
    subpixels: usize,
) -> Result<Printed, crate::export::ExportError> {
    use crate::export::ExportError;
    use crate::render::halftone::{beam_shadow, cell_fields, printed_fields};
    if !matches!(design.scene.build, Some(crate::scene::Build::Film(_))) {
        return Err(ExportError::Invalid(
            "--halftone: the design is not built on film (no build.film section), so nothing is halftoned"
                .into(),
        ));
    }
    if !(1..=8).contains(&subpixels) {
        return Err(ExportError::Invalid(format!(
            "--subpixels {subpixels} must be between 1 and 8"
        )));
    }
    crate::export::halftone::check_dpi(&design.scene, dpi)?;
    let scene = &design.scene;
    let shadow = beam_shadow(scene, &printed_fields(design, dpi), subpixels);
    let [w, h] = scene.screen.pixels;
    let metrics = design.target.as_ref().map(|t| {
        let cells = beam_shadow(scene, &cell_fields(design), subpixels);
        let point = Renderer::new(scene)
            .physical_mixed(&design.layers, &design.gray)
            .brightness();
        [&shadow.brightness(), &cells.brightness(), &point]
            .map(|img| Metrics::compare(img, t, w, h))
    });
    Ok(Printed {
        image: Png::light(w, h, &shadow.brightness()),
        metrics,
    })
}

/// What `softshadow render` makes of a design: one image, the cumulative images (when asked
/// for) and the figures against the target as `name value` lines (empty without a target).
#[derive(Debug, Clone)]
pub struct DesignRender {
    pub image: Png,
    pub cumulative: FileSet,
    pub lines: String,
}

/// A design's image: with `printed` (`Some((dpi, subpixels))`), [`render_printed`]; else
/// [`render_mixed`] with `model`, the cumulative images with `cumulative`.
pub fn render_design(
    design: &crate::design::Design,
    model: Model,
    cumulative: bool,
    printed: Option<(u32, usize)>,
) -> Result<DesignRender, crate::export::ExportError> {
    use crate::format::{metrics_lines, printed_metrics_lines};
    if let Some((dpi, subpixels)) = printed {
        let p = render_printed(design, dpi, subpixels)?;
        return Ok(DesignRender {
            image: p.image,
            cumulative: FileSet::new(),
            lines: p
                .metrics
                .as_ref()
                .map_or(String::new(), printed_metrics_lines),
        });
    }
    let d = design;
    let target = d.target.as_deref();
    let r = render_mixed(&d.scene, &d.layers, &d.gray, target, model, cumulative);
    Ok(DesignRender {
        image: r.image,
        cumulative: r.cumulative,
        lines: r.metrics.as_ref().map_or(String::new(), metrics_lines),
    })
}
