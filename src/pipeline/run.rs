//! The whole pipeline in one call: optimise → post-process → export → report, with every
//! stage's files under one [`FileSet`] in the layout of `softshadow run`.

use crate::atomic::FileSet;
use crate::export::ExportError;
use crate::optimize::{Control, Problem, Step};
use crate::postprocess::{PostError, PostOptions};
use crate::report::file_links;

use super::budget::Budget;
use crate::render::{Engine, Renderer, Shadow};

use super::export::{ExportSettings, Exported, export_with};
use super::optimize::{OptimizeOptions, Optimized, image_renders, search};
use super::postprocess::{PostProcessed, postprocess_on};
use super::report::{report_input_with, tolerance_renders};

/// What each part of a run folder holds, in the order a summary lists them (paths padded to
/// one column).
#[rustfmt::skip]
pub const RUN_OUTPUTS: [(&str, &str); 9] = [
    ("report.html        ", "the report: target, shadow, layers, metrics, fabrication"),
    ("optimize/          ", "the optimised design (design.json, layers, shadow, convergence)"),
    ("postprocess/       ", "the fabrication-ready design and postprocess.json"),
    ("export/stl/        ", "one STL per layer"),
    ("export/print/      ", "the print project: layers.3mf with its slicer settings, a plate per bed"),
    ("export/sheets.pdf  ", "transparency sheets at 1:1 (also sheets.svg, sheets/NN.svg)"),
    ("export/scene.glb   ", "the installation as a glTF scene"),
    ("export/lego/       ", "LEGO build plan and bill (plan.md, plan.json), body.ldr, bricklink.xml, a clearance coupon"),
    ("export/leds/       ", "the LED patterns (patterns.json) and the lamp's Arduino sketch (lamp/lamp.ino)"),
];

/// The parts of a run folder that a run with (`stl`) or without STL files (film) writes.
pub fn run_outputs(stl: bool) -> Vec<(&'static str, &'static str)> {
    RUN_OUTPUTS
        .iter()
        .filter(|(path, _)| {
            stl || !(path.starts_with("export/stl/") || path.starts_with("export/print/"))
        })
        .map(
            |&(path, what)| match (stl, path.starts_with("export/lego/")) {
                (false, true) => (
                    path,
                    "LEGO build plan and bill (plan.md, plan.json), body.ldr, bricklink.xml",
                ),
                _ => (path, what),
            },
        )
        .collect()
}

/// Settings of every stage of a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    pub optimize: OptimizeOptions,
    pub postprocess: PostOptions,
    pub export: ExportSettings,
    /// The report's heading.
    pub title: String,
    /// A limit for the optimiser's loop alone, on top of `control.time_limit` (which covers the
    /// whole run): what a plain `softshadow run` on the default preset uses.
    pub optimiser_limit: Option<std::time::Duration>,
}

/// What a run reports while it works.
#[derive(Debug, Clone, Copy)]
pub enum Progress<'a> {
    /// Stage `number` of 4 starts.
    Stage { number: usize, name: &'static str },
    /// The optimiser made a step.
    Step(&'a Step),
}

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Post-processing refused the optimised design (kept as the message, not a source, so a
    /// chain printer does not repeat it).
    #[error("post-processing: {0}")]
    Postprocess(PostError),
    #[error(transparent)]
    Export(#[from] ExportError),
    /// [`check_run`]: the scene does not allow the export's settings.
    #[error("run exports with export's default flags, which this scene does not allow")]
    Unexportable(#[source] ExportError),
    /// [`check_run`]: the scene does not allow the optimiser's settings.
    #[error("{0}")]
    Unoptimisable(String),
}

/// Refuse a run whose optimiser or export the scene does not allow, before any work (rather
/// than after optimising).
pub fn check_run(scene: &crate::scene::Scene, options: &RunOptions) -> Result<(), RunError> {
    options
        .optimize
        .check_scene(scene)
        .map_err(RunError::Unoptimisable)?;
    let (_, used) = super::export::check(scene, &options.export).map_err(RunError::Unexportable)?;
    // Gray layers: halftoned on film (the dpi must serve the cells), thresholded only when
    // asked where the export writes STL.
    if options.optimize.layers == super::Layers::Gray {
        if used.kind == "film" {
            crate::export::halftone::check_dpi(scene, options.export.options.dpi)
                .map_err(RunError::Export)?;
        } else if used.stl && options.export.threshold_gray.is_none() {
            return Err(RunError::Unoptimisable(format!(
                "--layers gray: the {} build is exported as STL slabs, whose cells are solid or open; give --threshold-gray LEVEL to print the gray layers thresholded, or use a film build",
                used.kind
            )));
        }
    }
    Ok(())
}

/// A finished run: each stage's typed result, and every file.
#[derive(Debug, Clone)]
pub struct Run {
    pub optimized: Optimized,
    pub postprocessed: PostProcessed,
    pub exported: Exported,
    /// `optimize/`, `postprocess/`, `export/` and `report.html`.
    pub files: FileSet,
}

impl Run {
    /// The lines a finished run prints for people: what was made, its physical quality and
    /// where each part of the folder `out` is.
    pub fn summary(&self, target_name: &str, out: &std::path::Path, seconds: f64) -> Vec<String> {
        let mut lines = vec![format!("softshadow run: {target_name} in {seconds:.1} s")];
        if let Some(m) = self.postprocessed.images.metrics {
            lines.push(format!(
                "  physical shadow: {} (after post-processing)",
                m.summary()
            ));
        }
        for (path, what) in run_outputs(self.exported.summary.build.stl) {
            lines.push(format!("  {}/{path} {what}", out.display()));
        }
        lines
    }
}

/// Run every stage on `problem`; `control.time_limit` covers the whole run, post-processing
/// included (`docs/reliability.md`).
pub fn run(
    problem: &Problem,
    options: &RunOptions,
    control: &Control,
    progress: &mut dyn FnMut(Progress),
) -> Result<Run, RunError> {
    progress(Progress::Stage {
        number: 1,
        name: "optimize",
    });
    // The time limit covers the whole run: the optimiser keeps what the later stages need —
    // post-processing's engine and indecisive test (about two renders), its images and the
    // report's tolerance section — and post-processing keeps the last. The final design is
    // rendered once: the export reuses post-processing's shadow (unless `--film-curve` changes
    // the printed scene, then it renders its own, kept too).
    let scene = &problem.scene;
    let budget = Budget::new(scene, control.time_limit);
    let images = image_renders(scene);
    let export_render = f64::from(u8::from(options.export.options.film_curve.is_some()));
    let after_post = export_render + tolerance_renders(scene);
    let later = 2.0 + images + after_post;
    let searched = search(
        problem,
        &options.optimize,
        control,
        &mut |s| progress(Progress::Step(s)),
        &budget,
        later,
        options.optimiser_limit,
    );
    let (optimized, engine) = if budget.affords(images + later) || searched.design.has_gray() {
        let d = &searched.design;
        let extras = budget.affords(images + later);
        let (images, _) = d.images_and_shadow(&Renderer::new(&d.scene), extras);
        (searched.finish(images), None)
    } else {
        // No room for the images' renders: post-processing's engine, built now, gives the
        // optimised design's shadow (the same kernel and tables as a render, so the same
        // image) and post-processing starts from it instead of building its own.
        let d = &searched.design;
        let weights = super::error_space_weights(&problem.target, d.error_space());
        let engine = Engine::new(scene, d.layers.clone(), problem.target.clone(), weights);
        let [width, height] = scene.screen.pixels;
        let shadow = Shadow {
            width,
            height,
            lights: scene.light_count(),
            scale: engine.scale(),
            lit: engine.lit().to_vec(),
        };
        let images = d.images_of(&shadow, &[], None);
        (searched.finish(images), Some(engine))
    };
    let mut files = FileSet::new();
    files.merge("optimize", optimized.files());

    progress(Progress::Stage {
        number: 2,
        name: "post-process",
    });
    let postprocessed = postprocess_on(
        &optimized.design,
        &options.postprocess,
        &budget,
        after_post,
        engine,
    )
    .map_err(RunError::Postprocess)?;
    files.merge("postprocess", postprocessed.files());

    progress(Progress::Stage {
        number: 3,
        name: "export",
    });
    let exported = export_with(
        &postprocessed.design,
        &options.export,
        Some(&postprocessed.shadow),
    )?;
    files.merge("export", exported.files.clone());

    progress(Progress::Stage {
        number: 4,
        name: "report",
    });
    let page = crate::report::html(&report_input_with(
        &options.title,
        &optimized,
        &postprocessed,
        &exported,
        file_links(&files),
        budget.affords(tolerance_renders(&problem.scene)),
    ));
    files.add("report.html", page.into_bytes());
    Ok(Run {
        optimized,
        postprocessed,
        exported,
        files,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::preset;

    #[test]
    fn the_engine_of_a_design_gives_its_render_bit_for_bit() {
        // A run out of time takes the optimised design's shadow from post-processing's engine
        // instead of a render: the same tables and kernel, so the same bytes, on every build
        // model and both paths (grid lights; the points path of `small` with points).
        let mut points = preset("small").unwrap();
        points.lights = crate::scene::Lights::Points(points.light_positions());
        for scene in [
            preset("small").unwrap(),
            preset("lego-lamp").unwrap(),
            preset("paper-fig10-film").unwrap(),
            points,
        ] {
            let mut rng = crate::rng::Rng::new(3);
            let layers = crate::testkit::random_layers(&mut rng, &scene);
            let target = vec![0.5; scene.pixel_count()];
            let engine = Engine::new(&scene, layers.clone(), target, None);
            let shadow = Renderer::new(&scene).physical(&layers);
            assert_eq!(engine.lit(), &shadow.lit[..]);
            assert_eq!(engine.scale(), shadow.scale);
        }
    }
}
