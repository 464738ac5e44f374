//! The library pipeline: optimise → post-process → export → report on typed values, one
//! function per stage, each returning its typed result and the files it makes (in memory; the
//! caller writes them with [`FileSet::commit`](crate::atomic::FileSet::commit)).
//!
//! - [`ProblemBuilder`]: a [`Problem`](crate::optimize::Problem) from the bytes of a picture,
//!   a mask and given layers.
//! - [`optimize`] → [`Optimized`] (design, [`Provenance`], [`ConvergenceLog`]).
//! - [`postprocess`] → [`PostProcessed`] (design, [`PostReport`](crate::postprocess::PostReport)).
//! - [`export`] → [`Exported`] ([`ExportSummary`](crate::export::summary::ExportSummary),
//!   LEGO plan, fabrication files).
//! - [`report`] → the HTML page from the three results.
//! - [`run`]: all four in order, files laid out as `softshadow run` writes them.
//! - [`render`] → [`Rendered`]: the physical (built or ideal) or fractional image of layers.
//!   [`render_design`] → [`DesignRender`]: what `softshadow render` makes of a design (that,
//!   or [`render_printed`]'s halftone), with its figures as lines.
//!
//! [`Method`], [`Accept`](crate::optimize::paper::Accept) and
//! [`Weighting`](crate::optimize::paper::Weighting) parse and print their names ([`Named`]).
//! - [`ProblemFiles`], [`read_scene_layers`], [`ToleranceDesign`]: the inputs named by path, checked, listed and
//!   read (through [`crate::input`]); the only functions here that read files, with the
//!   requests built on them.
//! - [`OptimizeRequest`], [`RenderRequest`]: what `optimize` and `render` are asked, with the
//!   decisions between flags and stage (light groups, refused flags, output names).
//!
//! No other function here reads or writes a file, or a clock other than the optimiser's time
//! limit.

mod budget;
mod convergence;
mod estimate;
mod export;
mod inputs;
pub mod lighting;
mod method;
mod optimize;
mod postprocess;
mod problem;
mod provenance;
mod render;
mod report;
mod requests;
mod run;
#[cfg(test)]
mod tests;

pub use convergence::ConvergenceLog;
pub use estimate::{Estimate, MAX_BYTES, WARN_BYTES, WARN_RAY_TESTS, Work, estimate};
pub use export::{ExportSettings, Exported, check as check_export, export};
pub use inputs::{
    DEFAULT_PICTURE, DEFAULT_PICTURE_NAME, DEFAULT_PRESET, DEFAULT_PRESET_SECONDS, ProblemFiles,
    RenderFiles, ToleranceDesign, control, read_scene_layers, time_limit,
};
pub use method::{
    Effort, ErrorSpace, Layers, LightsChoice, Method, Named, UnknownName, parse_named,
};
pub use optimize::{OptimizeOptions, Optimized, optimize, optimize_warned};
pub(crate) use postprocess::summary as postprocess_summary;
pub use postprocess::{PostProcessed, postprocess, postprocess_warned, postprocess_within};
pub use problem::{ProblemBuilder, error_space_weights, layer_spec, weighted};
pub use provenance::{PaperSettings, Provenance};
pub use render::{
    DesignRender, Model, Printed, Rendered, render, render_design, render_mixed, render_printed,
};
pub use report::{report, report_input};
pub use requests::{
    ExportRequest, OptimizeRequest, PostInput, PostprocessRequest, Prepared, RenderInput,
    RenderOutput, RenderRequest, RenderedFile, ToleranceRequest, default_error_space,
    estimate_scene,
};
pub(crate) use run::run_outputs;
pub use run::{Finished, PreparedRun, Progress, Run, RunError, RunOptions, RunRequest, run};
