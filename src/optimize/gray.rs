//! The gray-layer optimiser: every free cell's transmittance in [τ_min, 1], chosen to minimise
//! the weighted squared error of the physical image (docs/gray-film.md).
//!
//! The physical image of gray film is a sum over lights of products of transmittances along
//! each ray ([`GrayModel`]), smooth in every cell, so its exact gradient drives the descent.
//! Three algorithms share the same box-projected line search and can be compared
//! ([`Algorithm`]): projected L-BFGS (the default: a limited-memory quasi-Newton direction on
//! the cells not held at a bound, projected back into the box, Armijo backtracking), projected
//! gradient with Barzilai–Borwein steps (the same with no memory), and the multiplicative
//! updates of non-negative factorisation (Layered 3D), clipped to the box. Levels run coarse
//! to fine (screen, cells and grid lights halved while the layers keep enough cells, the
//! target and weights box-averaged), each level starting from the coarser one's
//! transmittances. At the end the
//! transmittances are quantised to the 256 levels a design stores, and the design is rendered
//! from those levels, so what is written is what is reported.
//!
//! The descent starts from the exact method's binary design or flat, coarse to fine; by
//! default ([`Start::Auto`]) the scene's size chooses (measured in docs/gray-film.md).
//!
//! Deterministic for a seed whatever the thread count: the gradient sums fixed blocks of rows
//! in order, and the seed only jitters the start. No I/O; the clock is read only for
//! `Control::time_limit` and the step times. On a stop (time limit, Ctrl-C) the best
//! transmittances so far are returned.
//!
//! (About 780 lines: the choice of start, the level pyramid and its schedule, the line search
//! and the three algorithms share the state of one level and read best together.)

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use super::exact::{Effort, ExactOptions};
use super::{Control, Outcome, Problem, Step};
use crate::grid::{GrayGrid, LayerGrid};
use crate::render::gray::lighting::GrayLightings;
use crate::render::gray::{ErrorGradient, GrayModel, check_scene};
use crate::render::{Model, Tables};
use crate::rng::Rng;
use crate::scene::Scene;

mod lighting;
pub use lighting::optimize_lightings;

/// How the descent direction is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Algorithm {
    /// Projected limited-memory BFGS with Armijo backtracking (the default).
    #[default]
    Lbfgs,
    /// Projected gradient with Barzilai–Borwein step lengths.
    Projected,
    /// Multiplicative updates (ratio of the negative to the positive part of the gradient).
    Multiplicative,
}

/// Where the descent starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Start {
    /// [`Start::Flat`] on a problem of at least [`GrayOptions::flat_from_rays`] rays (pixels ×
    /// rays per pixel), [`Start::Binary`] on a smaller one (the default). Why: on
    /// `paper-fig10-film` (268 M rays) the binary phase alone takes half of a 180 s limit, and
    /// the flat start, coarse to fine, ended that limit as high (+0.001 and +0.008 dB, two
    /// pictures run side by side) with 95 % of its gain over its flat start reached at 69–77 s;
    /// on `lego-lamp-film` (9.4 M rays; the binary method converges in seconds) the binary
    /// start ended within 0.005 dB of the flat one on two pictures and 0.028 dB above it on
    /// the third, and it never ends below the binary design (docs/gray-film.md, "Speed on
    /// paper-fig10-film").
    #[default]
    Auto,
    /// From the default binary optimiser's design (`optimize::exact`, given half of a time
    /// limit), blockers at τ_min and portals clear, descending on the full problem: the gray
    /// design is then never worse than the binary one it started from.
    Binary,
    /// From every free cell at one transmittance (the n-th root of the mean target for n free
    /// layers, jittered by the seed), coarse to fine.
    Flat,
}

/// Tuning of the gray optimiser. `Default` gives the project's default behaviour.
#[derive(Debug, Clone, PartialEq)]
pub struct GrayOptions {
    pub algorithm: Algorithm,
    pub start: Start,
    /// Correction pairs kept by L-BFGS.
    pub memory: usize,
    /// Solve half-resolution problems first and start from their transmittances.
    pub coarse_to_fine: bool,
    /// Coarsen only while every layer keeps at least this many cells per axis.
    pub min_coarse_cells: usize,
    /// A level ends when its last `window` iterations lowered the energy by less than this
    /// fraction of it (the finest level; coarser levels stop at ten times it).
    pub tolerance: f64,
    /// Iterations the tolerance is measured over.
    pub window: usize,
    /// Stop after this many iterations in all (None: run to convergence or the time limit).
    pub max_iterations: Option<usize>,
    /// Least seconds between two steps shown to the progress callback (each level's first and
    /// last always are); the history gets every iteration whatever the clock.
    pub report_interval: f64,
    /// The binary phase of [`Start::Binary`]: the exact method at this effort (`Fast`: its
    /// greedy descents only, a quick start counted in work, so as deterministic as the rest).
    pub binary_effort: Effort,
    /// The binary phase of [`Start::Binary`]: at most this share of a time limit.
    pub binary_share: f64,
    /// The binary phase of [`Start::Binary`]: at most this many seconds (`None`: until the
    /// exact method converges or its share of the limit is spent).
    pub binary_seconds: Option<f64>,
    /// Coarse to fine: a level of the finest cells under half the lights before the finest.
    pub half_lights: bool,
    /// Coarse to fine: a level below the finest ends by its tolerance (`coarse_tolerance` times
    /// the finest one's) or when it has used this share of the time left under a limit.
    pub coarse_share: f64,
    /// The tolerance of the levels below the finest, as a multiple of `tolerance`.
    pub coarse_tolerance: f64,
    /// [`Start::Auto`] starts flat on problems of at least this many rays.
    pub flat_from_rays: usize,
    /// Measure the full-resolution PSNR of the transmittances at the end of every coarser
    /// level ([`GrayOutcome::checkpoints`]; one image of the full problem each, for the
    /// time-to-PSNR curves of docs/gray-film.md).
    pub trace_full: bool,
}

impl Default for GrayOptions {
    fn default() -> Self {
        GrayOptions {
            algorithm: Algorithm::Lbfgs,
            start: Start::Auto,
            memory: 8,
            coarse_to_fine: true,
            min_coarse_cells: 16,
            tolerance: 2e-4,
            window: 10,
            max_iterations: None,
            report_interval: 0.05,
            binary_effort: Effort::Default,
            binary_share: 0.5,
            binary_seconds: None,
            half_lights: true,
            coarse_share: 0.3,
            coarse_tolerance: 10.0,
            trace_full: false,
            flat_from_rays: 64 << 20,
        }
    }
}

/// What the gray optimiser returns: the outcome (whose `layers` are the binary views of the
/// gray layers and the fixed layers as given) and, per layer, the gray levels of a free layer
/// (`None` for a fixed layer, which stays binary).
#[derive(Debug, Clone)]
pub struct GrayOutcome {
    pub outcome: Outcome,
    pub gray: Vec<Option<GrayGrid>>,
    /// Index into `outcome.history` of the first step of the finest gray level (steps before
    /// it are the binary phase's or a coarser level's, whose PSNR is of their own problem);
    /// `None` when the run stopped before the finest level.
    pub finest_from: Option<usize>,
    /// With [`GrayOptions::trace_full`]: (seconds, full-resolution PSNR) at the end of every
    /// level below the finest.
    pub checkpoints: Vec<(f64, f64)>,
}

/// Why a problem cannot be optimised with gray layers.
pub fn check(problem: &Problem) -> Result<(), String> {
    check_scene(&problem.scene)
}

/// Optimise the free layers of `problem` as gray layers (see the module documentation). The
/// per-pixel `user_importance`, when given, weights each pixel's squared error as the exact
/// method does: the optimiser minimises `Σ u_p (I_p − T_p)²`; PSNR in the steps is unweighted.
///
/// # Panics
/// When the scene cannot hold gray layers ([`check`] says why first).
pub fn optimize(
    problem: &Problem,
    options: &GrayOptions,
    control: &Control,
    on_step: &mut dyn FnMut(&Step),
) -> GrayOutcome {
    if let Err(e) = check(problem) {
        panic!("{e}");
    }
    let start = Instant::now();
    let mut history = Vec::new();
    let mut proxy = None;
    let mut iteration = 0;
    let warm;
    let flat_options;
    let start_at = match options.start {
        Start::Auto if rays(&problem.scene) >= options.flat_from_rays => Start::Flat,
        Start::Auto => Start::Binary,
        s => s,
    };
    let (problem, options) = match start_at {
        Start::Flat | Start::Auto => (problem, options),
        Start::Binary => {
            // A quick binary design first: at most `binary_share` of a limit and
            // `binary_seconds`.
            let share = control.time_limit.map(|t| t.mul_f64(options.binary_share));
            let cap = options.binary_seconds.map(Duration::from_secs_f64);
            let exact_control = Control {
                time_limit: match (share, cap) {
                    (Some(a), Some(b)) => Some(a.min(b)),
                    (a, b) => a.or(b),
                },
                ..control.clone()
            };
            let out = super::exact::optimize(
                problem,
                &ExactOptions::of(options.binary_effort),
                &exact_control,
                on_step,
            );
            history = out.history;
            proxy = out.proxy;
            iteration = out.iterations;
            warm = Problem {
                init: out.layers,
                ..problem.clone()
            };
            // The binary design is a solution of the full problem: descend there directly.
            flat_options = GrayOptions {
                coarse_to_fine: false,
                ..options.clone()
            };
            (&warm, &flat_options)
        }
    };
    let mut log = Log {
        start,
        control,
        options,
        on_step,
        history,
        iteration,
        last_report: f64::NEG_INFINITY,
        logged: None,
    };
    let levels = pyramid(problem, options);
    let tau = Model::of(&problem.scene).tau;
    let mut rng = Rng::new(control.seed);
    // The start: every free cell at the transmittance whose n-th power is the mean target (n
    // free layers), jittered by the seed; fixed layers as given.
    let mean = problem.target.iter().sum::<f64>() / problem.target.len().max(1) as f64;
    let free_count = problem.fixed.iter().filter(|f| !**f).count().max(1);
    let t0 = mean.max(1e-3).powf(1.0 / free_count as f64).clamp(tau, 1.0);
    let mut x = start_point(&levels[levels.len() - 1], t0, tau, &mut rng);
    let limit = control.time_limit.map(|t| t.as_secs_f64());
    let mut stopped = false;
    let mut finest_from = None;
    let mut checkpoints = Vec::new();
    for (n, level) in levels.iter().enumerate().rev() {
        x = to_level(x, level);
        // Levels end by convergence; under a time limit a coarser level also ends when it has
        // used `coarse_share` of the time left, so the finest always gets the larger part.
        let end = limit.map(|t| {
            if n == 0 {
                t
            } else {
                let now = log.seconds();
                now + options.coarse_share * (t - now).max(0.0)
            }
        });
        let tol = if n == 0 {
            finest_from = Some(log.history.len());
            options.tolerance
        } else {
            options.tolerance * options.coarse_tolerance
        };
        let (best, s) = solve_level(level, x, tau, tol, end, n == 0, &mut log);
        x = best;
        if s || (n > 0 && options.trace_full) {
            let seconds = log.seconds();
            // Bring the best so far up to the full resolution.
            let mut full = x.clone();
            for finer in levels[..n].iter().rev() {
                full = to_level(full, finer);
            }
            if s {
                stopped = true;
                x = full;
                break;
            }
            checkpoints.push((seconds, full_psnr(&levels[0], &full)));
        }
    }
    let (layers, gray) = quantised(&problem.scene, &problem.fixed, &problem.init, &x, tau);
    let outcome = Outcome {
        // The binary start's proxy, when it searched one (its rows lead the history).
        proxy,
        ..log.outcome(layers, stopped)
    };
    GrayOutcome {
        outcome,
        gray,
        finest_from,
        checkpoints,
    }
}

/// The start of a level: fixed layers and layers with a blocker as given (blockers at τ,
/// portals clear), every other layer's cells at `t0` jittered by the seed.
fn start_point(level: &Level, t0: f64, tau: f64, rng: &mut Rng) -> Vec<Vec<f64>> {
    level
        .init
        .iter()
        .enumerate()
        .map(|(k, g)| {
            if level.fixed[k] || g.blocker.iter().any(|&b| b) {
                g.blocker
                    .iter()
                    .map(|&b| if b { tau } else { 1.0 })
                    .collect()
            } else {
                (0..g.blocker.len())
                    .map(|_| (t0 + 0.02 * (rng.next_f64() - 0.5)).clamp(tau, 1.0))
                    .collect()
            }
        })
        .collect()
}

/// The transmittances `x` quantised to a design's levels: per layer its binary view and its
/// gray levels (a fixed layer stays as given, binary).
fn quantised(
    scene: &Scene,
    fixed: &[bool],
    init: &[LayerGrid],
    x: &[Vec<f64>],
    tau: f64,
) -> (Vec<LayerGrid>, Vec<Option<GrayGrid>>) {
    let mut layers = Vec::new();
    let mut gray = Vec::new();
    for (k, t) in x.iter().enumerate() {
        let l = &scene.layers[k];
        if fixed[k] {
            layers.push(init[k].clone());
            gray.push(None);
        } else {
            let g = GrayGrid::from_transmittance(l.cells[0], l.cells[1], t, tau);
            layers.push(g.threshold());
            gray.push(Some(g));
        }
    }
    (layers, gray)
}

/// Rays of a scene's physical image: pixels × lights × emitter samples per light.
fn rays(scene: &Scene) -> usize {
    let samples = scene.light_model.as_ref().map_or(1, |m| m.samples().len());
    scene.pixel_count() * scene.light_positions().len() * samples
}

/// The unweighted PSNR of transmittances `x` on the finest level (`level`).
fn full_psnr(level: &Level, x: &[Vec<f64>]) -> f64 {
    let parts: Vec<&[f64]> = x.iter().map(Vec::as_slice).collect();
    let all: Vec<usize> = (0..parts.len()).collect();
    let scale = level.model.scale();
    let sse: f64 = level
        .model
        .image(&parts, &all)
        .iter()
        .zip(&level.target)
        .map(|(l, t)| (l / scale - t).powi(2))
        .sum();
    psnr_of(sse, level.target.len())
}

/// One level of the pyramid: its problem and the ray geometry of its build.
struct Level {
    scene: Scene,
    model: GrayModel,
    target: Vec<f64>,
    weight: Vec<f64>,
    init: Vec<LayerGrid>,
    fixed: Vec<bool>,
    /// A scene with light groups: the error is summed over every lighting and channel of
    /// these group models (`target` and `weight` unused).
    lightings: Option<GrayLightings>,
}

impl Level {
    /// The error at `parts` with its gradient, and the number of values it sums.
    fn error_gradient(&self, parts: &[&[f64]]) -> (ErrorGradient, usize) {
        match &self.lightings {
            Some(gl) => (
                gl.energy_gradient(parts),
                gl.channel_count() * gl.pixel_count(),
            ),
            None => (
                self.model
                    .energy_gradient(parts, &self.target, &self.weight),
                self.target.len(),
            ),
        }
    }

    /// The gradient against all-zero targets (the positive part, for multiplicative updates).
    fn positive_gradient(&self, parts: &[&[f64]]) -> Vec<f64> {
        match &self.lightings {
            Some(gl) => gl.positive_gradient(parts).concat(),
            None => {
                let zero = vec![0.0; self.target.len()];
                self.model
                    .energy_gradient(parts, &zero, &self.weight)
                    .grad
                    .concat()
            }
        }
    }
}

/// The levels, finest first: the problem itself, then halvings while they are exact to set up
/// (even sizes, no fixed layer, an all-portal start, enough cells left).
fn pyramid(problem: &Problem, options: &GrayOptions) -> Vec<Level> {
    let level = |p: &Problem| Level {
        scene: p.scene.clone(),
        model: GrayModel::new(&Tables::new(&p.scene, Model::of(&p.scene))),
        target: p.target.clone(),
        weight: p.user_importance.clone().unwrap_or_default(),
        init: p.init.clone(),
        fixed: p.fixed.clone(),
        lightings: None,
    };
    let mut out = vec![level(problem)];
    if !options.coarse_to_fine {
        return out;
    }
    // The finest cells under half the lights first: a quarter of the rays, nearly the same
    // optimum, so the finest level starts close to its end.
    if options.half_lights
        && let Some(q) = fewer_lights(problem)
    {
        out.push(level(&q));
    }
    let mut p = problem.clone();
    while let Some(c) = super::coarse::coarsen(&p, options.min_coarse_cells, true) {
        out.push(level(&c));
        p = c;
    }
    out
}

/// The same problem under a grid of half as many lights per axis over the same panel, while
/// at least 8 per axis are left (`None` for point lights).
fn fewer_lights(problem: &Problem) -> Option<Problem> {
    let mut scene = problem.scene.clone();
    match &mut scene.lights {
        crate::scene::Lights::Grid(g) if g.count.iter().all(|&c| c % 2 == 0 && c / 2 >= 8) => {
            g.count = [g.count[0] / 2, g.count[1] / 2];
        }
        _ => return None,
    }
    Some(Problem {
        scene: Scene::new(scene).ok()?,
        ..problem.clone()
    })
}

/// Transmittances of the previous level on this level's cells (upsampled where they are
/// coarser, as they are where the level only has more lights).
fn to_level(x: Vec<Vec<f64>>, level: &Level) -> Vec<Vec<f64>> {
    x.into_iter()
        .zip(&level.scene.layers)
        .map(|(t, l)| {
            if t.len() == l.cells[0] * l.cells[1] {
                t
            } else {
                upsample(&t, l.cells)
            }
        })
        .collect()
}

/// Each coarse cell's transmittance to the 2×2 fine cells covering it (`fine` = [cols, rows]).
fn upsample(t: &[f64], fine: [usize; 2]) -> Vec<f64> {
    let [cols, rows] = fine;
    let half = cols / 2;
    (0..rows)
        .flat_map(|r| (0..cols).map(move |c| t[(r / 2) * half + c / 2]))
        .collect()
}

enum Halt {
    No,
    Level,
    Run,
}

struct Log<'a> {
    start: Instant,
    control: &'a Control,
    options: &'a GrayOptions,
    on_step: &'a mut dyn FnMut(&Step),
    history: Vec<Step>,
    iteration: usize,
    last_report: f64,
    /// The iteration of the history's last row (`None`: a level starts, its first row is due).
    logged: Option<usize>,
}

impl Log<'_> {
    fn seconds(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// The run's outcome: `layers`, and this log's iterations, seconds and history.
    fn outcome(self, layers: Vec<LayerGrid>, stopped_early: bool) -> Outcome {
        Outcome {
            layers,
            iterations: self.iteration,
            seconds: self.seconds(),
            history: self.history,
            stopped_early,
            proxy: None,
        }
    }

    /// The history gets one row per iteration (and a level's first), so it is the same for the
    /// same inputs whatever the clock, as the exact method's (reliability.md); only the progress
    /// callback is paced by `report_interval` (`force`: shown now).
    fn report(&mut self, eval: &Eval, trials: usize, force: bool) {
        let seconds = self.seconds();
        let sampled = self.logged != Some(self.iteration);
        let shown = force || seconds - self.last_report >= self.options.report_interval;
        if !(sampled || shown) {
            return;
        }
        let step = Step {
            iteration: self.iteration,
            seconds,
            batch: trials,
            energy: eval.energy,
            psnr_db: eval.psnr,
            temperature: None,
            acceptance: None,
        };
        if shown {
            self.last_report = seconds;
            (self.on_step)(&step);
        }
        if sampled {
            self.logged = Some(self.iteration);
            self.history.push(step);
        }
    }

    /// Whether a stop request, the iteration cap or the time limit ends the run, or only
    /// this level's share of the time (`end`, seconds since the start) ends.
    fn halt(&self, end: Option<f64>, finest: bool) -> Halt {
        let capped = self
            .options
            .max_iterations
            .is_some_and(|m| self.iteration >= m);
        if self.control.stop.load(Ordering::Relaxed) || capped {
            return Halt::Run;
        }
        match end {
            Some(e) if self.seconds() >= e => {
                if finest {
                    Halt::Run
                } else {
                    Halt::Level
                }
            }
            _ => Halt::No,
        }
    }
}

/// The error and its gradient at one point.
struct Eval {
    energy: f64,
    psnr: f64,
    grad: Vec<f64>,
}

/// Flattened variables of a level: each layer's cells after the previous layer's.
struct Vars {
    offsets: Vec<usize>,
    lo: f64,
    /// Whether each variable may move (cells of fixed layers may not).
    free: Vec<bool>,
}

impl Vars {
    fn split<'a>(&self, x: &'a [f64]) -> Vec<&'a [f64]> {
        self.offsets.windows(2).map(|w| &x[w[0]..w[1]]).collect()
    }

    fn eval(&self, level: &Level, x: &[f64]) -> Eval {
        let parts = self.split(x);
        let (eg, count) = level.error_gradient(&parts);
        let energy = eg.energy;
        let psnr = psnr_of(eg.sse, count);
        let mut grad: Vec<f64> = eg.grad.concat();
        for (g, f) in grad.iter_mut().zip(&self.free) {
            if !f {
                *g = 0.0;
            }
        }
        Eval { energy, psnr, grad }
    }

    /// Whether variable i is held at a bound by its gradient (or fixed).
    fn held(&self, x: &[f64], g: &[f64], i: usize) -> bool {
        !self.free[i] || (x[i] <= self.lo && g[i] > 0.0) || (x[i] >= 1.0 && g[i] < 0.0)
    }

    fn project(&self, v: f64) -> f64 {
        v.clamp(self.lo, 1.0)
    }
}

fn psnr_of(sse: f64, n: usize) -> f64 {
    let mse = sse / n.max(1) as f64;
    if mse <= 1e-10 {
        99.0
    } else {
        (10.0 * (1.0 / mse).log10()).min(99.0)
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Descend on one level from `x` (per layer transmittances) until the tolerance, the time
/// `end` (seconds since the start) or a stop; returns the best point and whether it stopped
/// before converging.
fn solve_level(
    level: &Level,
    x: Vec<Vec<f64>>,
    tau: f64,
    tolerance: f64,
    end: Option<f64>,
    finest: bool,
    log: &mut Log,
) -> (Vec<Vec<f64>>, bool) {
    let mut offsets = vec![0];
    for t in &x {
        offsets.push(offsets.last().unwrap() + t.len());
    }
    let free: Vec<bool> = x
        .iter()
        .enumerate()
        .flat_map(|(k, t)| std::iter::repeat_n(!level.fixed[k], t.len()))
        .collect();
    let vars = Vars {
        offsets,
        lo: tau,
        free,
    };
    let mut x: Vec<f64> = x.concat();
    let mut cur = vars.eval(level, &x);
    log.logged = None;
    log.report(&cur, 0, true);
    let mut history = vec![cur.energy];
    let mut best = (cur.energy, x.clone());
    let mut pairs: Vec<(Vec<f64>, Vec<f64>, f64)> = Vec::new();
    let n = x.len();
    let mut stopped = false;
    let options = log.options;
    loop {
        match log.halt(end, finest) {
            Halt::No => {}
            Halt::Level => break,
            Halt::Run => {
                stopped = true;
                break;
            }
        }
        let w = options.window;
        if history.len() > w {
            let old = history[history.len() - 1 - w];
            if old - cur.energy <= tolerance * old {
                break;
            }
        }
        log.iteration += 1;
        let (next, trials) = match options.algorithm {
            Algorithm::Multiplicative => {
                let positive = level.positive_gradient(&vars.split(&x));
                let xn: Vec<f64> = (0..n)
                    .map(|i| {
                        if !vars.free[i] || positive[i] <= 0.0 {
                            return x[i];
                        }
                        // grad = P − N with P the positive part: x ← x·N/P.
                        let negative = positive[i] - cur.grad[i];
                        vars.project(x[i] * negative.max(0.0) / positive[i])
                    })
                    .collect();
                let e = vars.eval(level, &xn);
                (Some((xn, e)), 1)
            }
            Algorithm::Lbfgs | Algorithm::Projected => {
                let mask: Vec<bool> = (0..n).map(|i| !vars.held(&x, &cur.grad, i)).collect();
                let mut q: Vec<f64> = (0..n)
                    .map(|i| if mask[i] { cur.grad[i] } else { 0.0 })
                    .collect();
                let memory = if options.algorithm == Algorithm::Lbfgs {
                    options.memory
                } else {
                    0
                };
                let mut alphas = Vec::new();
                for (s, y, rho) in pairs.iter().rev() {
                    let a = rho * dot(s, &q);
                    for i in 0..n {
                        q[i] -= a * y[i];
                    }
                    alphas.push(a);
                }
                let gamma = match pairs.last() {
                    Some((s, y, _)) => dot(s, y) / dot(y, y).max(1e-300),
                    None => {
                        // First step: move the largest free cell by at most 0.1.
                        let gmax = q.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                        if gmax > 0.0 { 0.1 / gmax } else { 0.0 }
                    }
                };
                for v in q.iter_mut() {
                    *v *= gamma;
                }
                for ((s, y, rho), a) in pairs.iter().zip(alphas.iter().rev()) {
                    let b = rho * dot(y, &q);
                    for i in 0..n {
                        q[i] += s[i] * (a - b);
                    }
                }
                let mut d: Vec<f64> = (0..n).map(|i| if mask[i] { -q[i] } else { 0.0 }).collect();
                if dot(&d, &cur.grad) >= 0.0 {
                    // Not a descent direction: restart from the scaled gradient.
                    pairs.clear();
                    let gmax = cur.grad.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    let scale = if gmax > 0.0 { 0.1 / gmax } else { 0.0 };
                    d = (0..n)
                        .map(|i| if mask[i] { -scale * cur.grad[i] } else { 0.0 })
                        .collect();
                }
                let mut alpha = 1.0;
                let mut found = None;
                let mut trials = 0;
                for _ in 0..20 {
                    trials += 1;
                    let xn: Vec<f64> = (0..n).map(|i| vars.project(x[i] + alpha * d[i])).collect();
                    let decrease: f64 = (0..n).map(|i| cur.grad[i] * (xn[i] - x[i])).sum();
                    let e = vars.eval(level, &xn);
                    if e.energy <= cur.energy + 1e-4 * decrease && e.energy < cur.energy {
                        found = Some((xn, e));
                        break;
                    }
                    alpha *= 0.25;
                }
                if let Some((xn, e)) = &found {
                    let s: Vec<f64> = (0..n).map(|i| xn[i] - x[i]).collect();
                    let y: Vec<f64> = (0..n).map(|i| e.grad[i] - cur.grad[i]).collect();
                    let sy = dot(&s, &y);
                    if sy > 1e-12 * dot(&y, &y).sqrt() * dot(&s, &s).sqrt() && sy > 0.0 {
                        pairs.push((s, y, 1.0 / sy));
                        if pairs.len() > memory.max(1) {
                            pairs.remove(0);
                        }
                    }
                }
                (found, trials)
            }
        };
        let Some((xn, e)) = next else { break };
        // Multiplicative steps need not descend: the best point is kept apart.
        if e.energy < best.0 {
            best = (e.energy, xn.clone());
        }
        x = xn;
        cur = e;
        history.push(best.0);
        log.report(&cur, trials, false);
    }
    log.report(&cur, 0, true);
    let out = vars.split(&best.1).iter().map(|s| s.to_vec()).collect();
    (out, stopped)
}
