//! The optimise stage: run the chosen method on a [`Problem`] and make the design with its
//! [`Provenance`] and [`ConvergenceLog`].

use std::time::Duration;

use crate::atomic::FileSet;
use crate::colour::Transfer;
use crate::design::{Design, DesignImages};
use crate::optimize::exact::{self, ExactOptions};
use crate::optimize::gray::{self, GrayOptions};
use crate::optimize::paper::{self, PaperOptions};
use crate::optimize::{Control, Outcome, Problem, Step};
use crate::render::Renderer;

use super::budget::Budget;
use super::convergence::ConvergenceLog;
use super::method::{ErrorSpace, Layers, Method};
use super::problem::weighted;
use super::provenance::Provenance;

/// Which optimiser runs, with the settings of each.
#[derive(Debug, Clone)]
pub struct OptimizeOptions {
    pub method: Method,
    /// Used when `method` is [`Method::Paper`].
    pub paper: PaperOptions,
    /// Used when `method` is [`Method::Exact`]; its `effort` is recorded in the provenance
    /// (`ExactOptions::of` gives each level's options).
    pub exact: ExactOptions,
    /// Binary layers (by `method`) or gray film layers.
    pub layers: Layers,
    /// Used when `layers` is [`Layers::Gray`].
    pub gray: GrayOptions,
    /// How the problem's target was decoded to linear light (the transfer given to
    /// [`ProblemBuilder::new`](super::ProblemBuilder::new)): recorded in the provenance
    /// (`gamma`) and used to store `target.png` in that encoding.
    pub gamma: Transfer,
    /// The space the error is minimised in: the problem's pixels weighted by
    /// [`error_space_weights`](super::problem::error_space_weights) of its target.
    pub error_space: ErrorSpace,
}

impl Default for OptimizeOptions {
    /// The exact method on binary layers, a target decoded from sRGB, the linear error.
    fn default() -> OptimizeOptions {
        OptimizeOptions {
            method: Method::default(),
            paper: PaperOptions::default(),
            exact: ExactOptions::default(),
            layers: Layers::default(),
            gray: GrayOptions::default(),
            gamma: Transfer::Srgb,
            error_space: ErrorSpace::default(),
        }
    }
}

impl OptimizeOptions {
    /// Refuse paper settings out of range (before any work); the message names the flag.
    pub fn check(&self) -> Result<(), String> {
        let p = &self.paper;
        if self.layers == Layers::Gray && self.method == Method::Paper {
            return Err(
                "--layers gray has its own optimiser: --method paper is for binary layers".into(),
            );
        }
        if self.method == Method::Paper
            && self.layers == Layers::Binary
            && self.error_space != ErrorSpace::Linear
        {
            // Its acceptance test renders through an unweighted engine: the weights would only
            // reach its pixel importance, not the error it accepts batches by.
            return Err(format!(
                "--error-space {}: the paper method measures the linear error only; use --method exact",
                self.error_space
            ));
        }
        if !(p.sigma.is_finite() && p.sigma > 0.0) {
            return Err(format!("--sigma {}: must be a positive number", p.sigma));
        }
        if p.patience == 0 {
            return Err("--patience 0: must be at least 1".into());
        }
        Ok(())
    }
}

impl OptimizeOptions {
    /// Refuse layers the scene cannot hold (gray layers on a printed build), before any work.
    pub fn check_scene(&self, scene: &crate::scene::Scene) -> Result<(), String> {
        if self.layers == Layers::Gray {
            crate::render::gray::check_scene(scene).map_err(|e| format!("--layers gray: {e}"))?;
        }
        Ok(())
    }
}

/// A finished optimisation.
#[derive(Debug, Clone)]
pub struct Optimized {
    /// The optimised design; its `provenance` is `provenance.to_map()`.
    pub design: Design,
    pub provenance: Provenance,
    pub log: ConvergenceLog,
    /// The design's pictures and metrics (one render).
    pub images: DesignImages,
}

impl Optimized {
    /// The design folder: the design's files plus `convergence.csv` and `convergence.svg`.
    pub fn files(&self) -> FileSet {
        let mut files = self.design.files_with(&self.images);
        files.add("convergence.csv", self.log.csv());
        files.add("convergence.svg", self.log.svg());
        files
    }

    /// One line for people: iterations, time and the physical quality (if there is a target).
    pub fn summary(&self) -> Option<String> {
        let m = self.images.metrics?;
        let p = &self.provenance;
        let early = if p.stopped_early {
            " (stopped early)"
        } else {
            ""
        };
        Some(format!(
            "{} iterations in {:.1} s{early}, physical {}",
            p.iterations,
            p.seconds,
            m.summary()
        ))
    }
}

/// Optimise `problem` with the method of `options`, reporting each step to `on_step`.
///
/// `control.time_limit` bounds the whole stage: the design's images that follow the optimiser
/// (one render per layer, one more for a build) are reserved out of it, measured by a probe
/// ([`Budget`]); when they do not fit anyway, the cumulative and ideal images are left out.
pub fn optimize(
    problem: &Problem,
    options: &OptimizeOptions,
    control: &Control,
    on_step: &mut dyn FnMut(&Step),
) -> Optimized {
    optimize_warned(problem, options, control, on_step, &mut |_| {})
}

/// [`optimize`], telling `on_warning` before the optimiser starts when the time limit is below
/// the stage's fixed part (the probe, the design's shadow and the commit of its folder, with
/// the figure on this machine now): the optimiser then gets no time and the stage takes about
/// that long, as `softshadow run` warns of its own fixed part.
pub fn optimize_warned(
    problem: &Problem,
    options: &OptimizeOptions,
    control: &Control,
    on_step: &mut dyn FnMut(&Step),
    on_warning: &mut dyn FnMut(&str),
) -> Optimized {
    let budget = Budget::new(&problem.scene, control.time_limit);
    // The command commits the design folder after this: its file syncs are reserved too.
    let commit = super::estimate::design_commit_seconds();
    let later = budget.renders_of(commit);
    let (images, planned) = planned_images(&budget, &problem.scene);
    // (The same test as the search's: its `later` covers the images and the commit.)
    if let Some(w) = budget.fixed_part_warning(
        "command",
        budget.seconds_of(images) + commit,
        "the design's images and the commit",
        "the optimiser is not started",
    ) {
        on_warning(&w);
    }
    let searched = search(
        problem,
        options,
        control,
        on_step,
        &budget,
        images + later,
        None,
    );
    let extras = planned && budget.affords(image_renders(&problem.scene) + later);
    let (images, _) = searched
        .design
        .images_and_shadow(&Renderer::new(&searched.design.scene), extras);
    searched.finish(images)
}

/// The largest share of a time limit the optional images (cumulative and ideal) are planned
/// for: above it they are not reserved, and the optimiser gets their time instead.
pub(crate) const EXTRAS_SHARE: f64 = 0.25;

/// Full renders a design's images take when their extras are planned ([`EXTRAS_SHARE`]),
/// else the one render of the shadow; and whether they are planned.
pub(crate) fn planned_images(budget: &Budget, scene: &crate::scene::Scene) -> (f64, bool) {
    let images = image_renders(scene);
    if budget.within_share(images, EXTRAS_SHARE) {
        (images, true)
    } else {
        (1.0, false)
    }
}

/// Full renders that a design's images take (see [`Design::images`]).
pub(crate) fn image_renders(design_scene: &crate::scene::Scene) -> f64 {
    (design_scene.layers.len() + usize::from(design_scene.build.is_some())) as f64
}

/// Full renders' worth of work the paper method does before its first look at the clock: its
/// geometry (the per-layer ray incidences, about one render) and its engine (one render).
pub(crate) const PAPER_SETUP_RENDERS: f64 = 2.0;

/// An optimised design before its images: what [`optimize`] and a run (which may make
/// the images from post-processing's engine instead of a render) finish differently.
pub(crate) struct Searched {
    pub(crate) design: Design,
    provenance: Provenance,
    steps: Vec<Step>,
    /// Out of time before the optimiser's first step (not started, or the paper method stopped
    /// after its geometry): the log gets one row describing the returned design.
    unstarted: bool,
}

impl Searched {
    /// The stage's result with the design's `images` (made for `self.design`).
    pub(crate) fn finish(self, images: DesignImages) -> Optimized {
        let mut steps = self.steps;
        if let (true, Some(m)) = (self.unstarted, images.metrics) {
            // The one row of an optimiser out of time before its first step describes the
            // design it returns.
            steps.push(Step {
                iteration: 0,
                seconds: 0.0,
                batch: 0,
                energy: m.energy,
                psnr_db: m.psnr_db,
                temperature: None,
                acceptance: None,
            });
        }
        Optimized {
            design: self.design,
            provenance: self.provenance,
            log: ConvergenceLog { steps },
            images,
        }
    }
}

/// The optimiser's part of [`optimize`] and of a run within `budget`: the design, without its
/// images. `later` is every render's worth of work after the optimiser (its design's images
/// included); `cap` stops the optimiser's loop alone on top of that (a stop, not a time limit:
/// [`Control::capped`]).
pub(crate) fn search(
    problem: &Problem,
    options: &OptimizeOptions,
    control: &Control,
    on_step: &mut dyn FnMut(&Step),
    budget: &Budget,
    later: f64,
    cap: Option<Duration>,
) -> Searched {
    // The budget paces the optimiser (its time limit); the cap only stops it (see
    // `Control::capped`), so a plain run that ends inside its cap does not depend on the clock.
    let limited = Control {
        time_limit: budget.left_after(later),
        ..control.clone()
    };
    let control = &limited;
    // When the later stages alone use up the limit, even the optimiser's first engine (a
    // render of its coarsest level) is not built: the design is the start layers. (Giving it a
    // minimum share of the limit anyway was tried: at `paper-fig10` a tenth of a 1 s limit
    // made no iteration, only a speckled coarse design whose pieces post-processing then
    // removed without a search, 1–2 s of engine updates on the loaded machine.) The paper
    // method builds its geometry and engine at full size before it first looks at the clock,
    // so it also needs room for those.
    let setup = match (options.layers, options.method) {
        (Layers::Binary, Method::Paper) => PAPER_SETUP_RENDERS,
        _ => 0.0,
    };
    let skipped = !budget.affords(later + setup);
    let target = problem;
    let problem = &*weighted(problem, options.error_space);
    let (outcome, gray_layers) =
        control.capped(cap, |control| match (options.layers, options.method) {
            _ if skipped => (
                Outcome {
                    layers: problem.init.clone(),
                    history: Vec::new(),
                    iterations: 0,
                    seconds: 0.0,
                    stopped_early: true,
                    proxy: None,
                },
                Vec::new(),
            ),
            (Layers::Gray, _) => {
                let g = gray::optimize(problem, &options.gray, control, on_step);
                (g.outcome, g.gray)
            }
            (Layers::Binary, Method::Paper) => (
                paper::optimize(problem, &options.paper, control, on_step),
                Vec::new(),
            ),
            (Layers::Binary, Method::Exact) => (
                exact::optimize(problem, &options.exact, control, on_step),
                Vec::new(),
            ),
        });
    let mut provenance = match options.layers {
        Layers::Gray => Provenance::of_gray(control.seed, problem, &outcome),
        Layers::Binary => Provenance::of(
            options.method,
            &options.paper,
            control.seed,
            problem,
            &outcome,
        ),
    };
    provenance.effort = (options.layers == Layers::Binary && options.method == Method::Exact)
        .then_some(options.exact.effort);
    provenance.gamma = options.gamma;
    provenance.error_space = options.error_space;
    let design = Design {
        gray: gray_layers,
        scene: problem.scene.clone(),
        layers: outcome.layers,
        target: Some(target.target.clone()),
        provenance: provenance.to_map(),
        extra: Default::default(),
    };
    let unstarted = skipped || (outcome.stopped_early && outcome.history.is_empty());
    Searched {
        design,
        provenance,
        steps: outcome.history,
        unstarted,
    }
}
