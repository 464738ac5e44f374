//! [`Provenance`]: how an optimised design was made, as a typed value. It becomes the
//! `provenance` object of `design.json` through [`Provenance::to_map`]; the design keeps that
//! object open (`Design::provenance` is a JSON map) because later stages add their own entries
//! to it (post-processing adds `postprocess`) and designs from elsewhere may carry any keys.

use serde_json::{Map, Value, json};

use crate::format::round3;
use crate::optimize::paper::{Accept, PaperOptions, Weighting};
use crate::optimize::{Outcome, Problem, ProxyRun};

use super::method::{Effort, ErrorSpace, Layers, Method};
use crate::colour::Transfer;

/// The record of one optimisation.
#[derive(Debug, Clone, PartialEq)]
pub struct Provenance {
    pub method: Method,
    /// The exact method's effort level; `None` for the paper method.
    pub effort: Option<Effort>,
    pub seed: u64,
    pub iterations: usize,
    /// Wall time of the optimiser, as measured (written rounded to 1 ms).
    pub seconds: f64,
    /// True when a time limit or a stop request ended the run.
    pub stopped_early: bool,
    /// The paper method's settings; `None` for the exact method, which has none of them.
    pub paper: Option<PaperSettings>,
    /// Layers kept exactly as given (`--fixed-layer`).
    pub fixed_layers: Vec<usize>,
    /// Binary layers (by `method`) or gray layers (by the gray optimiser, which then names
    /// the method: `"gray"`).
    pub layers: Layers,
    /// How the target was decoded to linear light (`target.png` is stored in that encoding).
    pub gamma: Transfer,
    /// The space the error was minimised in.
    pub error_space: ErrorSpace,
    /// The exact method's sampling proxy, when it searched one: its samples and how many
    /// convergence rows, from the first, are of the proxy's model.
    pub proxy: Option<ProxyRun>,
}

/// The settings of the paper's method that change its result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperSettings {
    pub accept: Accept,
    pub sigma: f64,
    pub weighting: Weighting,
    pub bottom_up: bool,
    pub patience: usize,
}

impl From<&PaperOptions> for PaperSettings {
    fn from(o: &PaperOptions) -> PaperSettings {
        PaperSettings {
            accept: o.accept,
            sigma: o.sigma,
            weighting: o.weighting,
            bottom_up: o.bottom_up,
            patience: o.patience,
        }
    }
}

impl Provenance {
    /// The record of `outcome`, a run of `method` (with `paper` options when it is the paper's).
    pub fn of(
        method: Method,
        paper: &PaperOptions,
        seed: u64,
        problem: &Problem,
        outcome: &Outcome,
    ) -> Provenance {
        Provenance {
            method,
            effort: None,
            seed,
            iterations: outcome.iterations,
            seconds: outcome.seconds,
            stopped_early: outcome.stopped_early,
            paper: (method == Method::Paper).then(|| PaperSettings::from(paper)),
            fixed_layers: (0..problem.fixed.len())
                .filter(|&k| problem.fixed[k])
                .collect(),
            layers: Layers::Binary,
            gamma: Transfer::Srgb,
            error_space: ErrorSpace::Linear,
            proxy: outcome.proxy,
        }
    }

    /// The record of a run of the gray optimiser.
    pub fn of_gray(seed: u64, problem: &Problem, outcome: &Outcome) -> Provenance {
        Provenance {
            layers: Layers::Gray,
            ..Provenance::of(
                Method::Exact,
                &PaperOptions::default(),
                seed,
                problem,
                outcome,
            )
        }
    }

    /// The name of what made the layers: the binary method's, or `"gray"`.
    pub fn method_name(&self) -> String {
        match self.layers {
            Layers::Binary => self.method.to_string(),
            Layers::Gray => "gray".into(),
        }
    }

    /// The `provenance` object of `design.json`.
    pub fn to_map(&self) -> Map<String, Value> {
        let mut m = Map::new();
        m.insert("method".into(), json!(self.method_name()));
        if let Some(e) = self.effort {
            m.insert("effort".into(), json!(e.to_string()));
        }
        if self.layers == Layers::Gray {
            m.insert("layers".into(), json!("gray"));
        }
        m.insert("seed".into(), json!(self.seed));
        m.insert("iterations".into(), json!(self.iterations));
        m.insert("seconds".into(), json!(round3(self.seconds)));
        m.insert("stopped_early".into(), json!(self.stopped_early));
        if let Some(p) = &self.paper {
            m.insert("accept".into(), json!(p.accept.to_string()));
            m.insert("sigma".into(), json!(p.sigma));
            m.insert("weighting".into(), json!(p.weighting.to_string()));
            m.insert("bottom_up".into(), json!(p.bottom_up));
            m.insert("patience".into(), json!(p.patience));
        }
        m.insert("fixed_layers".into(), json!(self.fixed_layers));
        // `design::GAMMA_KEY`: "srgb", or the power as a number.
        let gamma = match self.gamma {
            Transfer::Srgb => json!("srgb"),
            Transfer::Gamma(g) => json!(g),
        };
        m.insert(crate::design::GAMMA_KEY.into(), gamma);
        m.insert("error_space".into(), json!(self.error_space.to_string()));
        if let Some(p) = self.proxy {
            m.insert(
                "proxy".into(),
                json!({"samples": p.samples, "rows": p.rows}),
            );
        }
        m
    }
}
