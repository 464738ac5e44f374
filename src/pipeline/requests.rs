//! What each command is asked, as typed requests (`OptimizeRequest`, `RenderRequest`,
//! `ExportRequest`, `PostprocessRequest`, `ToleranceRequest`; `run`'s `RunRequest` builds on the
//! first): the decisions a command makes between its flags and a stage — which optimiser or
//! render a scene with light groups takes, which flags it refuses, how many targets it needs,
//! where each output goes — so that the command line is flag parsing and these calls, and the
//! decisions have unit tests.
//!
//! Each request's `prepare` ([`RenderRequest::read`]) checks the outputs, reads the inputs
//! (through [`ProblemFiles`], [`RenderFiles`] and [`crate::design`]) and estimates the work,
//! returning the estimate's warning; nothing else here reads a file, and nothing writes one.

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::atomic::FileSet;
use crate::colour::Transfer;
use crate::design::{
    Design, LightingDesign, LightingTarget, input_files, lighting_design_of, read_design,
};
use crate::input::{InputError, check_output_dir, check_output_file, read_film_curve};
use crate::optimize::lighting::LightingOptions;
use crate::optimize::{Control, Problem, Step};
use crate::postprocess::{PostError, PostOptions};
use crate::scene::Scene;
use crate::tolerance::{ToleranceOptions, tolerance, tolerance_lightings};

use super::estimate::{Estimate, Work, estimate};
use super::export::ExportSettings;
use super::inputs::{ProblemFiles, RenderFiles, ToleranceDesign, read_tolerance_design};
use super::lighting::{self, is_colour_lighting};
use super::method::{Effort, ErrorSpace, Layers, LightsChoice, Method};
use super::optimize::OptimizeOptions;
use super::render::{Model, render_design};
use super::run::Progress;

/// The error space of `method` when none is asked for: sRGB for the exact method, linear (the
/// only one it takes) for the paper method.
pub fn default_error_space(method: Method) -> ErrorSpace {
    match method {
        Method::Paper => ErrorSpace::Linear,
        Method::Exact => ErrorSpace::Srgb,
    }
}

/// The work of `work` on `scene`, with or without light groups (one engine per group).
pub fn estimate_scene(scene: &Scene, work: Work) -> Estimate {
    if scene.has_groups() {
        lighting::estimate(scene, work)
    } else {
        estimate(scene, work)
    }
}

/// The first flag given (in `files`, `options` and the error space as given) that the
/// optimiser of a scene with light groups does not take: it is the exact method on binary
/// layers at the default effort, measuring linear error, with no importance, given layers or
/// flattening. `optimize` and `run` refuse it.
pub(crate) fn refused_with_groups(
    files: &ProblemFiles,
    options: &OptimizeOptions,
    error_space: Option<ErrorSpace>,
) -> Option<&'static str> {
    let (f, o) = (files, options);
    let refused = [
        (f.importance.is_some(), "--importance"),
        (f.edges, "--edges"),
        (!f.fixed_layers.is_empty(), "--fixed-layer"),
        (!f.init_layers.is_empty(), "--init-layer"),
        (o.method != Method::Exact, "--method paper"),
        (o.layers != Layers::Binary, "--layers gray"),
        (o.exact.effort != Effort::Default, "--effort"),
        (
            error_space.is_some_and(|e| e != ErrorSpace::Linear),
            "--error-space (its optimiser measures linear error)",
        ),
        (f.flatten, "--flatten"),
    ];
    refused
        .iter()
        .find(|(given, _)| *given)
        .map(|(_, flag)| *flag)
}

/// What `export` and `postprocess` do before any work: check the output folder `out` (`-o`)
/// against the design at `path` and the `others` files read with it (`export --film-curve`),
/// then read the design, so that a refused output reads nothing.
pub(crate) fn read_design_into(
    path: &Path,
    others: &[PathBuf],
    out: &Path,
) -> Result<Design, InputError> {
    let mut inputs = input_files(path);
    inputs.extend_from_slice(others);
    check_output_dir("-o", out, &inputs)?;
    Ok(read_design(path)?)
}

/// What `export` is asked: the design (a folder or its `design.json`), the output folder, the
/// film's measured tone curve (`--film-curve`, a CSV file) and the settings.
#[derive(Debug, Clone)]
pub struct ExportRequest {
    pub design: PathBuf,
    pub output: PathBuf,
    pub film_curve: Option<PathBuf>,
    pub settings: ExportSettings,
}

impl ExportRequest {
    /// Check the output, read the design, estimate the work (a full render, the export's
    /// shadow, and the meshes: the renderer's estimate bounds it) and read the tone curve.
    /// Returns the design and the settings with the curve, and the estimate's warning, if any.
    #[allow(clippy::type_complexity)]
    pub fn prepare(&self) -> Result<((Design, ExportSettings), Option<String>), InputError> {
        let design = read_design_into(&self.design, self.film_curve.as_slice(), &self.output)?;
        let warning = estimate_scene(&design.scene, Work::Render)
            .checked()
            .map_err(InputError::Refused)?;
        let mut settings = self.settings.clone();
        settings.options.film_curve = self
            .film_curve
            .as_deref()
            .map(read_film_curve)
            .transpose()?;
        Ok(((design, settings), warning))
    }
}

/// What `tolerance` is asked: the design (it must have a target, or one per lighting), where
/// to write the figures as JSON (`-o`, optional) and how far each part is moved.
#[derive(Debug, Clone)]
pub struct ToleranceRequest {
    pub design: PathBuf,
    pub output: Option<PathBuf>,
    pub options: ToleranceOptions,
}

impl ToleranceRequest {
    /// Check the options and the output, read the design and its target (or, for a design
    /// with light groups, every lighting's target) and estimate the work (renders one at a
    /// time, each the renderer's work). Returns them with the estimate's warning, if any.
    pub fn prepare(&self) -> Result<(ToleranceDesign, Option<String>), InputError> {
        self.options.check().map_err(InputError::Refused)?;
        if let Some(p) = &self.output {
            check_output_file("-o", p, &input_files(&self.design))?;
        }
        let design = read_tolerance_design(&self.design)?;
        let scene = match &design {
            ToleranceDesign::Plain(d, _) => &d.scene,
            ToleranceDesign::Lighting(lit) => &lit.design.scene,
        };
        let warning = estimate_scene(scene, Work::Render)
            .checked()
            .map_err(InputError::Refused)?;
        Ok((design, warning))
    }

    /// The study of a prepared design: its JSON bytes and its table.
    pub fn run(&self, design: &ToleranceDesign) -> (Vec<u8>, String) {
        match design {
            ToleranceDesign::Plain(design, target) => {
                let t = tolerance(&design.scene, &design.layers, target, &self.options);
                (t.to_json(), t.table())
            }
            ToleranceDesign::Lighting(lit) => {
                let scene = &lit.design.scene;
                let t =
                    tolerance_lightings(scene, &lit.design.layers, &lit.pictures(), &self.options);
                (t.to_json(), t.table())
            }
        }
    }
}

/// What `postprocess` is asked: the design (a folder or its `design.json`), the output folder,
/// the options and `--time-limit` in seconds as given.
#[derive(Debug, Clone)]
pub struct PostprocessRequest {
    pub design: PathBuf,
    pub output: PathBuf,
    pub options: PostOptions,
    pub time_limit: Option<f64>,
}

/// A [`PostprocessRequest`] checked and read: the design (with every lighting's target for a
/// scene with light groups) and the time limit.
#[derive(Debug, Clone)]
pub enum PostInput {
    Single(Design, Option<Duration>),
    Lightings(LightingDesign, Option<Duration>),
}

impl PostprocessRequest {
    /// Check the options, the time limit and the output, read the design once (a scene with
    /// light groups: with one target per lighting, else refused) and estimate the work.
    /// Returns it with the estimate's warning, if any.
    pub fn prepare(&self) -> Result<(PostInput, Option<String>), InputError> {
        let refuse = InputError::Refused;
        self.options.check().map_err(|e| refuse(e.to_string()))?;
        let limit = super::time_limit(self.time_limit)?;
        let design = read_design_into(&self.design, &[], &self.output)?;
        let groups = design.scene.has_groups();
        if groups && !design.is_lighting() {
            return Err(refuse(format!(
                "{}: a scene with light groups but no target per lighting (not a {} design): optimise it with `softshadow optimize`, one --target per lighting",
                self.design.display(),
                crate::design::FORMAT_V4
            )));
        }
        let warning = estimate_scene(&design.scene, Work::Postprocess)
            .checked()
            .map_err(refuse)?;
        let input = if groups {
            PostInput::Lightings(lighting_design_of(design, &self.design)?, limit)
        } else {
            PostInput::Single(design, limit)
        };
        Ok((input, warning))
    }

    /// Post-process `input` ([`postprocess_within`](super::postprocess_within), or on the error
    /// over every lighting and channel for a scene with light groups): the output design
    /// folder's files and the summary for people.
    /// `on_warning` hears, before the search, of a time limit below the stage's fixed part
    /// ([`postprocess_warned`](super::postprocess_warned)).
    pub fn postprocess(
        &self,
        input: &PostInput,
        on_warning: &mut dyn FnMut(&str),
    ) -> Result<(FileSet, String), PostError> {
        Ok(match input {
            PostInput::Single(design, limit) => {
                let done = super::postprocess_warned(design, &self.options, *limit, on_warning)?;
                (done.files(), super::postprocess_summary(&done.report))
            }
            PostInput::Lightings(design, limit) => {
                let before = design.images();
                let done = lighting::postprocess(design, &self.options, *limit)?;
                (done.files(), done.summary(Some(&before)))
            }
        })
    }
}

/// What `optimize` is asked: the inputs by path (`files.target` unset: the pictures are
/// `targets`), the output folder, the options, and the error space as given (`None`: the
/// method's [`default_error_space`]), which a scene with light groups needs to tell apart.
#[derive(Debug, Clone)]
pub struct OptimizeRequest {
    pub files: ProblemFiles,
    /// Every `--target`, in lighting order.
    pub targets: Vec<PathBuf>,
    pub output: PathBuf,
    pub options: OptimizeOptions,
    pub error_space: Option<ErrorSpace>,
}

/// An [`OptimizeRequest`] checked and read, ready for its optimiser.
#[derive(Debug)]
pub enum Prepared {
    /// One target: [`optimize`](super::optimize).
    Single(Problem),
    /// A scene with light groups and one target per lighting:
    /// [`lighting::optimize`](super::lighting::optimize).
    Lightings(Scene, Vec<LightingTarget>),
}

impl OptimizeRequest {
    /// The request for these inputs and options, with `error_space` as given (`--error-space`;
    /// `None`: the method's [`default_error_space`]) set in the options too, and the options'
    /// `gamma` the target's decode (`files.gamma`, which the provenance records), so each pair
    /// agrees.
    pub fn new(
        files: ProblemFiles,
        targets: Vec<PathBuf>,
        output: PathBuf,
        options: OptimizeOptions,
        error_space: Option<ErrorSpace>,
    ) -> OptimizeRequest {
        let options = OptimizeOptions {
            error_space: error_space.unwrap_or(default_error_space(options.method)),
            gamma: files.gamma,
            ..options
        };
        OptimizeRequest {
            files,
            targets,
            output,
            options,
            error_space,
        }
    }

    /// Read the scene; then, for a scene with light groups, refuse the flags its optimiser does
    /// not take, check the output and the work and read one target per lighting; else check
    /// the options and read the one target's problem ([`ProblemFiles::prepare`]).
    /// Returns it with the estimate's warning, if any.
    pub fn prepare(&self) -> Result<(Prepared, Option<String>), InputError> {
        self.prepare_for(Work::Optimize, |_| Ok(()))
    }

    /// [`prepare`](Self::prepare) for `work`, `optimize`'s or `run`'s: a run takes no target
    /// for a plain scene (the embedded default picture), and `check_groups` refuses what a
    /// scene with light groups does not allow before its work is estimated and its pictures
    /// read (a run's export settings).
    pub(crate) fn prepare_for<E: From<InputError>>(
        &self,
        work: Work,
        check_groups: impl FnOnce(&Scene) -> Result<(), E>,
    ) -> Result<(Prepared, Option<String>), E> {
        let refuse = |m: String| E::from(InputError::Refused(m));
        let scene = self.files.read_scene()?;
        if scene.has_groups() {
            if let Some(flag) = self.refused_with_groups() {
                return Err(refuse(format!(
                    "{flag}: not available for a scene with light groups (its optimiser is the exact one on binary layers)"
                )));
            }
            if self.targets.is_empty() {
                return Err(refuse(format!(
                    "--target: the scene has {} lightings (light_groups): give one --target picture per lighting, in lighting order",
                    scene.lighting_count()
                )));
            }
            let mut inputs = self.targets.clone();
            inputs.extend(self.files.scene.clone());
            check_output_dir("-o", &self.output, &inputs)?;
            check_groups(&scene)?;
            let warning = lighting::estimate(&scene, work).checked().map_err(refuse)?;
            let targets = lighting::read_targets(&scene, &self.targets, self.files.gamma)?;
            return Ok((Prepared::Lightings(scene, targets), warning));
        }
        let target = match (self.targets.as_slice(), work) {
            ([target], _) => Some(target.clone()),
            ([], Work::Run) => None,
            (targets, _) => {
                // `run` names its targets TARGET or --target alike.
                let what = if work == Work::Run { "" } else { "--" };
                return Err(refuse(format!(
                    "--target: the scene has one lighting, so give one {what}target picture, not {} (a scene with light_groups takes one per lighting)",
                    targets.len()
                )));
            }
        };
        self.options.check().map_err(refuse)?;
        let files = ProblemFiles {
            target,
            ..self.files.clone()
        };
        let (problem, warning) = files.prepare(scene, &self.output, work, &self.options)?;
        Ok((Prepared::Single(problem), warning))
    }

    /// Run the optimiser that `prepared` needs, reporting to `progress` as a run does
    /// ([`RunRequest::run`](super::RunRequest::run)): each step, and before the search a time
    /// limit below the stage's fixed part. Returns the design folder's files (with the
    /// convergence log) and the summary, a line per lighting.
    pub fn optimize(
        &self,
        prepared: Prepared,
        control: &Control,
        progress: &mut dyn FnMut(Progress),
    ) -> (FileSet, String) {
        match prepared {
            Prepared::Single(problem) => {
                // One listener behind both callbacks: each borrow lasts one call, and neither
                // callback calls the other.
                let progress = RefCell::new(progress);
                let o = super::optimize::optimize_warned(
                    &problem,
                    &self.options,
                    control,
                    &mut |s| (*progress.borrow_mut())(Progress::Step(s)),
                    &mut |w| (*progress.borrow_mut())(Progress::Warning(w)),
                );
                (o.files(), o.summary().unwrap_or_default())
            }
            Prepared::Lightings(scene, targets) => {
                let options = LightingOptions::default();
                let on_step = &mut |s: &Step| progress(Progress::Step(s));
                let o = lighting::optimize(&scene, targets, &options, control, on_step);
                (o.files(), o.summary())
            }
        }
    }

    /// The first flag given that the optimiser of a scene with light groups does not take
    /// ([`refused_with_groups`]).
    pub(crate) fn refused_with_groups(&self) -> Option<&'static str> {
        refused_with_groups(&self.files, &self.options, self.error_space)
    }
}

/// What `render` is asked: the inputs, the output image, which image, the cumulative folder,
/// the printed (halftone) render and the lights.
#[derive(Debug, Clone)]
pub struct RenderRequest {
    pub files: RenderFiles,
    /// `-o`; a scene with light groups writes `STEM-NN.png` beside it instead
    /// ([`lighting_output`]).
    pub output: PathBuf,
    pub model: Model,
    /// `--cumulative DIR`.
    pub cumulative: Option<PathBuf>,
    /// `--halftone DPI` with `--subpixels`.
    pub halftone: Option<(u32, usize)>,
    pub lights: LightsChoice,
}

/// What [`RenderRequest::read`] read: a design, or a design of a scene with light groups with
/// its targets (blank ones when it has none, `with_targets` false).
#[derive(Debug, Clone)]
pub enum RenderInput {
    Design(Design),
    Lightings {
        design: LightingDesign,
        with_targets: bool,
    },
}

impl RenderInput {
    /// The scene rendered.
    pub fn scene(&self) -> &Scene {
        match self {
            RenderInput::Design(d) => &d.scene,
            RenderInput::Lightings { design, .. } => &design.design.scene,
        }
    }
}

/// One image `render` writes, and the text it prints after writing it.
#[derive(Debug, Clone)]
pub struct RenderedFile {
    pub path: PathBuf,
    pub bytes: Vec<u8>,
    pub text: String,
}

/// Everything `render` writes: the cumulative folder (when asked for), then the images.
#[derive(Debug, Clone)]
pub struct RenderOutput {
    pub cumulative: Option<(PathBuf, FileSet)>,
    pub images: Vec<RenderedFile>,
}

/// Lighting `l`'s image for the output `-o STEM.png`: `STEM-NN.png` beside it.
pub(crate) fn lighting_output(output: &Path, l: usize) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "shadow".into());
    let dir = output.parent().unwrap_or(Path::new(""));
    dir.join(format!("{stem}-{l:02}.png"))
}

impl RenderRequest {
    /// Check the outputs against the inputs, read the design (the scene without its light
    /// model for `--lights ideal`); for a scene with light groups, refuse what it does not
    /// render, read the design's targets and check every lighting's output.
    /// Returns it with the work's estimate's warning, if any (refused over the memory cap).
    pub fn read(&self) -> Result<(RenderInput, Option<String>), InputError> {
        let input = self.read_input()?;
        let warning = estimate_scene(input.scene(), Work::Render)
            .checked()
            .map_err(InputError::Refused)?;
        Ok((input, warning))
    }

    fn read_input(&self) -> Result<RenderInput, InputError> {
        let inputs = self.files.inputs();
        check_output_file("-o", &self.output, &inputs)?;
        if let Some(dir) = &self.cumulative {
            check_output_dir("--cumulative", dir, &inputs)?;
        }
        let mut d = self.files.read()?;
        if self.lights == LightsChoice::Ideal {
            d.scene = d.scene.without_light_model();
        }
        if !d.scene.has_groups() {
            return Ok(RenderInput::Design(d));
        }
        if self.model != Model::Physical || self.cumulative.is_some() || self.halftone.is_some() {
            return Err(InputError::Refused(
                "a scene with light groups renders only its physical image per lighting (no --model, --cumulative or --halftone)".into(),
            ));
        }
        let with_targets = d.is_lighting();
        let design = match (&self.files.design, with_targets) {
            // The design read above (its scene as `--lights` asks), with its targets.
            (Some(path), true) => lighting_design_of(d, path)?,
            _ => blank_targets(d),
        };
        for l in 0..design.design.scene.lighting_count() {
            check_output_file("-o", &lighting_output(&self.output, l), &inputs)?;
        }
        Ok(RenderInput::Lightings {
            design,
            with_targets,
        })
    }

    /// Render what [`read`](Self::read) read: the image of the chosen model (or the printed
    /// one) with its figures as lines, or every lighting's physical image with its metrics
    /// when the design has targets.
    pub fn render(&self, input: &RenderInput) -> Result<RenderOutput, InputError> {
        let (design, with_targets) = match input {
            RenderInput::Design(d) => {
                let wanted = self.cumulative.is_some();
                let out = render_design(d, self.model, wanted, self.halftone)?;
                return Ok(RenderOutput {
                    cumulative: self.cumulative.clone().map(|dir| (dir, out.cumulative)),
                    images: vec![RenderedFile {
                        path: self.output.clone(),
                        bytes: out.image.bytes,
                        text: out.lines,
                    }],
                });
            }
            RenderInput::Lightings {
                design,
                with_targets,
            } => (design, *with_targets),
        };
        let images = design.images();
        let files = images.shadows.iter().enumerate().map(|(l, png)| {
            let path = lighting_output(&self.output, l);
            let mut text = format!("lighting {l}: {}", path.display());
            if with_targets {
                let m = &images.metrics[l];
                text.push_str(&format!(
                    ", physical PSNR R {:.2} G {:.2} B {:.2} dB (mean {:.2}), CIEDE2000 mean {:.2}",
                    m.psnr_db[0], m.psnr_db[1], m.psnr_db[2], m.mean_psnr_db, m.ciede2000
                ));
            }
            text.push('\n');
            RenderedFile {
                path,
                bytes: png.bytes.clone(),
                text,
            }
        });
        Ok(RenderOutput {
            cumulative: None,
            images: files.collect(),
        })
    }
}

/// A design of a scene with light groups but no targets: black ones, each coloured lighting's
/// sRGB, each gray one's linear, so that its images can be made (their metrics mean nothing).
fn blank_targets(design: Design) -> LightingDesign {
    let n = design.scene.pixel_count();
    let targets = (0..design.scene.lighting_count())
        .map(|l| {
            let colour = is_colour_lighting(&design.scene, l);
            LightingTarget {
                colour,
                encoded: vec![[0; 3]; n],
                transfer: if colour {
                    Transfer::Srgb
                } else {
                    Transfer::Gamma(1.0)
                },
            }
        })
        .collect();
    LightingDesign { design, targets }
}

#[cfg(test)]
mod tests;
