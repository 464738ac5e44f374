//! The whole pipeline in one call: optimise → post-process → export → report, with every
//! stage's files under one [`FileSet`] in the layout of `softshadow run`.

use crate::atomic::FileSet;
use crate::export::ExportError;
use crate::optimize::{Control, Problem, Step};
use crate::postprocess::{PostError, PostOptions};
use crate::report::file_links;

use crate::input::InputError;

use super::budget::Budget;
use super::estimate::Work;
use super::estimate::{finish_renders, finish_seconds};
use super::inputs::ProblemFiles;
use super::lighting::LightingRun;
use super::requests::{OptimizeRequest, Prepared};
use crate::render::{Engine, Renderer, Shadow};

use super::export::{ExportSettings, Exported, export_with};
use super::optimize::{OptimizeOptions, Optimized, image_renders, search};
use super::postprocess::{PostProcessed, postprocess_on};
use super::report::{report_input_with, tolerance_renders};

/// What each part of a run folder holds, in the order a summary lists them (paths padded to
/// one column).
#[rustfmt::skip]
const RUN_OUTPUTS: [(&str, &str); 9] = [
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
pub(crate) fn run_outputs(stl: bool) -> Vec<(&'static str, &'static str)> {
    RUN_OUTPUTS
        .iter()
        .filter(|(path, _)| {
            stl || !(path.starts_with("export/stl/") || path.starts_with("export/print/"))
        })
        .map(|&(path, what)| match (stl, path.trim_end()) {
            (false, "export/lego/") => (
                path,
                "LEGO build plan and bill (plan.md, plan.json), body.ldr, bricklink.xml",
            ),
            // A build without STL files is film: its export adds the tone-calibration page.
            (false, "export/sheets.pdf") => (
                path,
                "transparency sheets at 1:1 (also sheets.svg, sheets/NN.svg) and the \
                 tone-calibration page (calibration.pdf, calibration.svg)",
            ),
            _ => (path, what),
        })
        .collect()
}

/// The largest share of a run's time limit the report's tolerance study is planned for.
pub(super) const TOLERANCE_SHARE: f64 = 0.25;

/// The share of a limited run's time, after the reserved work, that the optimiser leaves to
/// post-processing's search ([`run`]).
pub(super) const POSTPROCESS_SHARE: f64 = 0.5;

/// What a limited run's optimiser leaves to post-processing's search, in renders: that share of
/// the time left after `later` (the renders reserved for the stages after the optimiser); 0
/// without a limit, and for gray layers, whose post-processing searches nothing.
pub(super) fn postprocess_search_share(budget: &Budget, later: f64, layers: super::Layers) -> f64 {
    if layers != super::Layers::Binary {
        return 0.0;
    }
    budget.left_after(later).map_or(0.0, |left| {
        budget.renders_of(POSTPROCESS_SHARE * left.as_secs_f64())
    })
}

/// Settings of every stage of a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    pub optimize: OptimizeOptions,
    pub postprocess: PostOptions,
    pub export: ExportSettings,
    /// The report's heading.
    pub title: String,
    /// A hard stop for the optimiser's loop alone, on top of `control.time_limit` (which covers
    /// the whole run): what a plain `softshadow run` on the default preset uses. It stops the
    /// loop and does not pace it ([`Control::capped`](crate::optimize::Control::capped)), so a
    /// run that ends inside it is the same run after run.
    pub optimiser_limit: Option<std::time::Duration>,
}

/// What a run ([`RunRequest::run`]) or an optimiser ([`OptimizeRequest::optimize`]: steps and
/// warnings) reports while it works.
#[derive(Debug, Clone, Copy)]
pub enum Progress<'a> {
    /// Stage `number` of 4 starts.
    Stage { number: usize, name: &'static str },
    /// The optimiser made a step.
    Step(&'a Step),
    /// Something the user should know before the run goes on (one line, no `warning:`
    /// prefix): a time limit below the run's fixed part.
    Warning(&'a str),
}

impl Progress<'static> {
    /// The last part of stage 4, which the caller does: writing the run's files
    /// ([`FileSet::commit`]).
    pub const WRITING: Progress<'static> = Progress::Stage {
        number: 4,
        name: "writing",
    };
}

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// [`RunRequest::prepare`]: an input or flag refused.
    #[error(transparent)]
    Input(#[from] InputError),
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
pub(crate) fn check_run(scene: &crate::scene::Scene, options: &RunOptions) -> Result<(), RunError> {
    options
        .optimize
        .check_scene(scene)
        .map_err(RunError::Unoptimisable)?;
    let (_, used) = super::export::check(scene, &options.export).map_err(RunError::Unexportable)?;
    // Gray layers: halftoned on film (the dpi must serve the cells), thresholded only when
    // asked where the export writes STL; the threshold flag only for gray layers in STL.
    let gray = options.optimize.layers == super::Layers::Gray;
    if let Some(level) = options.export.threshold_gray {
        super::export::check_threshold(level, gray, &used).map_err(RunError::Export)?;
    }
    if gray {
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

/// What `softshadow run` is asked: the optimiser's request (its `targets` may be empty for a
/// plain scene: the embedded default picture), the export's settings, and whether a time limit
/// was given (without one, [`ProblemFiles::run_default_limit`] caps the optimiser). The command
/// line fills it, and [`prepare`](Self::prepare) and [`run`](Self::run) make the run, a plain
/// one or one with light groups.
#[derive(Debug, Clone)]
pub struct RunRequest {
    pub optimize: OptimizeRequest,
    pub export: ExportSettings,
    pub limited: bool,
}

/// A [`RunRequest`] checked and read: its inputs and every stage's settings.
#[derive(Debug)]
pub struct PreparedRun {
    pub inputs: Prepared,
    pub options: RunOptions,
}

/// A finished run, plain or with light groups.
#[derive(Debug, Clone)]
pub enum Finished {
    // Boxed, both: each is a few kilobytes of typed results.
    Single(Box<Run>),
    Lightings(Box<LightingRun>),
}

impl Finished {
    /// The export stage's result (its warning and summary lines).
    pub fn exported(&self) -> &Exported {
        match self {
            Finished::Single(r) => &r.exported,
            Finished::Lightings(r) => &r.exported,
        }
    }

    /// Every file of the run folder.
    pub fn files(&self) -> &FileSet {
        match self {
            Finished::Single(r) => &r.files,
            Finished::Lightings(r) => &r.files,
        }
    }
}

impl RunRequest {
    /// Everything before any work: the flags, the output folder, the scene (a plain one's
    /// optimiser and export settings, [`check_run`]; a scene with light groups: the flags its
    /// optimiser refuses, one target per lighting, the export settings), the work's estimate
    /// and the pictures. Returns the run ready to go, with the estimate's warning if any.
    pub fn prepare(&self) -> Result<(PreparedRun, Option<String>), RunError> {
        let request = &self.optimize;
        request.files.check()?;
        let (inputs, warning) = request.prepare_for(Work::Run, |scene| {
            super::export::check(scene, &self.export)
                .map(drop)
                .map_err(RunError::Export)
        })?;
        let mut options = self.single_files().run_options(
            request.options.clone(),
            self.export.clone(),
            self.limited,
        );
        match &inputs {
            Prepared::Single(problem) => check_run(&problem.scene, &options)?,
            Prepared::Lightings(..) => options.title = format!("softshadow: {}", self.names(" + ")),
        }
        Ok((PreparedRun { inputs, options }, warning))
    }

    /// Run every stage of `prepared`, reporting to `progress`.
    pub fn run(
        &self,
        prepared: PreparedRun,
        control: &Control,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<Finished, RunError> {
        let options = &prepared.options;
        Ok(match prepared.inputs {
            Prepared::Single(problem) => {
                Finished::Single(Box::new(run(&problem, options, control, progress)?))
            }
            Prepared::Lightings(scene, targets) => Finished::Lightings(Box::new(
                super::lighting::run(&scene, targets, options, control, progress)?,
            )),
        })
    }

    /// The lines a finished run prints for people: what was made from which targets in
    /// `seconds`, its physical quality and where each part of the output folder is.
    pub fn summary(&self, done: &Finished, seconds: f64) -> Vec<String> {
        let out = &self.optimize.output;
        match done {
            Finished::Single(r) => r.summary(&self.single_files().target_name(), out, seconds),
            Finished::Lightings(r) => r.summary(&self.names(", "), out, seconds),
        }
    }

    /// The inputs of a plain scene's run: its one target, if given, names the run.
    fn single_files(&self) -> ProblemFiles {
        ProblemFiles {
            target: self.optimize.targets.first().cloned(),
            ..self.optimize.files.clone()
        }
    }

    /// The target pictures' paths, joined by `sep`.
    fn names(&self, sep: &str) -> String {
        let names: Vec<String> = self
            .optimize
            .targets
            .iter()
            .map(|t| t.display().to_string())
            .collect();
        names.join(sep)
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
    stage(progress, 1, "optimize");
    // The time limit covers the whole run: the optimiser keeps what the later stages need —
    // post-processing's engine and indecisive test (about two renders), its images and the
    // report's tolerance section — and post-processing keeps the last. The final design is
    // rendered once: the export reuses post-processing's shadow (unless `--film-curve` changes
    // the printed scene, then it renders its own, kept too).
    // The export, the report and the commit trace no rays: their seconds, estimated from the
    // scene's sizes, are reserved as renders' worth too. Ctrl-C spends the budget: the later
    // stages then take their out-of-time paths.
    let scene = &problem.scene;
    let budget = Budget::new(scene, control.time_limit).with_stop(control.stop.clone());
    let images = image_renders(scene);
    let finish = finish_seconds(scene);
    let report_share = budget.renders_of(finish.report) + finish_renders(scene);
    // The export renders its own shadow when it changes the printed layers or scene.
    let export_render = f64::from(u8::from(
        options.export.options.film_curve.is_some() || options.export.threshold_gray.is_some(),
    ));
    // Optional work is planned (reserved) only when it takes at most a share of the limit;
    // reserving more would starve the optimiser for files that are then left out anyway:
    // the report's tolerance study (23 renders at three layers) within a quarter, and the
    // cumulative and ideal images of both designs (one render per layer and build, twice)
    // within a quarter. Without them the optimised design's shadow and post-processing's
    // images come from post-processing's engine, built once, so the run renders nothing but
    // that engine after the optimiser.
    let tolerance = budget.within_share(tolerance_renders(scene), TOLERANCE_SHARE);
    let planned = if tolerance {
        tolerance_renders(scene)
    } else {
        0.0
    };
    let extras = budget.within_share(2.0 * images, super::optimize::EXTRAS_SHARE);
    let after_post = export_render + budget.renders_of(finish.export) + report_share + planned;
    // Post-processing's engine and indecisive test (about two renders), and with the extras
    // its images and the optimised design's.
    // Its wind-down past its deadline (one engine update removing the unsearched pieces) too.
    let later = 2.0
        + crate::postprocess::WIND_DOWN_RENDERS
        + after_post
        + if extras { 2.0 * images } else { 0.0 };
    // The part of the run no limit can shorten: post-processing's engine and the run's own
    // export, report and commit (the optional work above is already left out).
    if let Some(w) = budget.fixed_part_warning(
        "run",
        budget.seconds_of(2.0 + export_render + finish_renders(scene))
            + finish.export
            + finish.report,
        "post-processing's engine, the export, the report and the commit",
        "the optimiser is not started",
    ) {
        progress(Progress::Warning(&w));
    }
    // Post-processing's search (joining each floating piece to its frame) cannot be sized
    // before the design exists, and out of time it removes the pieces it has not searched,
    // which can lose more than the optimiser gained: `run --preset paper-fig10 --time-limit 30`
    // on a held-out picture gave 23.9 dB optimised and 9.9–12.3 dB post-processed (two runs),
    // where 11.6 s of `optimize` and 14.0 s of `postprocess` gave 23.7 dB, complete (17 Dec,
    // load 1.5–5). So with a limit the optimiser leaves a share of the time after the reserved
    // work to post-processing.
    let search_share = postprocess_search_share(&budget, later, options.optimize.layers);
    let searched = search(
        problem,
        &options.optimize,
        control,
        &mut |s| progress(Progress::Step(s)),
        &budget,
        later + search_share,
        options.optimiser_limit,
    );
    let in_time = extras && budget.affords(later);
    let (optimized, engine) = if in_time || searched.design.has_gray() {
        let d = &searched.design;
        let (images, _) = d.images_and_shadow(&Renderer::new(&d.scene), in_time);
        (searched.finish(images), None)
    } else {
        // No room for the images' renders (or not planned): post-processing's engine, built
        // now, gives the optimised design's shadow (the same kernel and tables as a render,
        // so the same image) and post-processing starts from it instead of building its own.
        let d = &searched.design;
        let weights = super::error_space_weights(&problem.target, d.error_space());
        let engine = Engine::new(scene, d.layers.clone(), problem.target.clone(), weights);
        let shadow = engine_shadow(scene, &engine, engine.lit().to_vec());
        let images = d.images_of(&shadow, &[], None);
        (searched.finish(images), Some(engine))
    };
    // Out of time, the report's vignette map under a light model comes from that engine's
    // tables (the same image as a renderer's), not from a renderer built for it (about a
    // render under a light model).
    let brightest = engine
        .as_ref()
        .filter(|_| scene.light_model.is_some())
        .map(|e| engine_shadow(scene, e, e.brightest()));
    let mut files = FileSet::new();
    files.merge("optimize", optimized.files());

    stage(progress, 2, "post-process");
    let postprocessed = postprocess_on(
        &optimized.design,
        &options.postprocess,
        &budget,
        after_post,
        engine,
        extras,
    )
    .map_err(RunError::Postprocess)?;
    files.merge("postprocess", postprocessed.files());

    stage(progress, 3, "export");
    let exported = export_with(
        &postprocessed.design,
        &options.export,
        Some(&postprocessed.shadow),
    )?;
    files.merge("export", exported.files.clone());

    stage(progress, 4, "report");
    let page = crate::report::html(&report_input_with(
        &options.title,
        &optimized,
        &postprocessed,
        &exported,
        file_links(&files),
        tolerance && budget.affords(tolerance_renders(scene) + report_share),
        brightest.as_ref(),
    ));
    files.add("report.html", page.into_bytes());
    Ok(Run {
        optimized,
        postprocessed,
        exported,
        files,
    })
}

/// Tell `progress` that stage `number` of 4, `name`, starts.
fn stage(progress: &mut dyn FnMut(Progress), number: usize, name: &'static str) {
    progress(Progress::Stage { number, name });
}

/// An image of `engine` on `scene` (its light sums `lit`) as a renderer's [`Shadow`]: the same
/// tables and kernel, so the same bytes.
fn engine_shadow(scene: &crate::scene::Scene, engine: &Engine, lit: Vec<f64>) -> Shadow {
    let [width, height] = scene.screen.pixels;
    Shadow {
        width,
        height,
        lights: scene.light_count(),
        scale: engine.scale(),
        lit,
    }
}

#[cfg(test)]
mod tests;
