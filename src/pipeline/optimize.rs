//! The optimise stage: run the chosen method on a [`Problem`] and make the design with its
//! [`Provenance`] and [`ConvergenceLog`].

use crate::atomic::FileSet;
use crate::design::{Design, DesignImages};
use crate::optimize::exact::{self, ExactOptions};
use crate::optimize::gray::{self, GrayOptions};
use crate::optimize::paper::{self, PaperOptions};
use crate::optimize::{Control, Problem, Step};
use crate::render::Renderer;

use super::convergence::ConvergenceLog;
use super::method::{Layers, Method};
use super::provenance::Provenance;

/// Which optimiser runs, with the settings of each.
#[derive(Debug, Clone, Default)]
pub struct OptimizeOptions {
    pub method: Method,
    /// Used when `method` is [`Method::Paper`].
    pub paper: PaperOptions,
    /// Used when `method` is [`Method::Exact`].
    pub exact: ExactOptions,
    /// Binary layers (by `method`) or gray film layers.
    pub layers: Layers,
    /// Used when `layers` is [`Layers::Gray`].
    pub gray: GrayOptions,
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
            "{} iterations in {:.1} s{early}, physical PSNR {:.2} dB, SSIM {:.4}",
            p.iterations, p.seconds, m.psnr_db, m.ssim
        ))
    }
}

/// Optimise `problem` with the method of `options`, reporting each step to `on_step`.
pub fn optimize(
    problem: &Problem,
    options: &OptimizeOptions,
    control: &Control,
    on_step: &mut dyn FnMut(&Step),
) -> Optimized {
    let (outcome, gray_layers) = match (options.layers, options.method) {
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
    };
    let provenance = match options.layers {
        Layers::Gray => Provenance::of_gray(control.seed, problem, &outcome),
        Layers::Binary => Provenance::of(
            options.method,
            &options.paper,
            control.seed,
            problem,
            &outcome,
        ),
    };
    let design = Design {
        gray: gray_layers,
        scene: problem.scene.clone(),
        layers: outcome.layers,
        target: Some(problem.target.clone()),
        provenance: provenance.to_map(),
        extra: Default::default(),
    };
    let images = design.images(&Renderer::new(&design.scene));
    Optimized {
        design,
        provenance,
        log: ConvergenceLog {
            steps: outcome.history,
        },
        images,
    }
}
