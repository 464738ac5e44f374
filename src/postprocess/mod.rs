//! Post-processing for fabrication (§4.3 of the paper): fill indecisive cells, then make every
//! layer one 8-connected piece held by the frame, at the least cost in physical error.
//!
//! Layers are taken from the lights down. For each: (1) every portal cell that no ray reaches
//! unblocked by the layers nearer the lights (or by their housing) becomes a blocker, which
//! leaves the physical image unchanged pixel for pixel; (2) the blocker components that do not
//! touch the frame are taken in descending size and either joined to the main body by the
//! cheapest path of new blockers (petgraph A* over the cells, 8-connected) or removed, whichever
//! changes the physical squared error less at that moment. Every cost is an exact change of
//! Σ (I − T)² of the physical image under the scene's build model, computed incrementally by
//! the one physical engine, [`crate::render::Engine`].
//!
//! A design without a target is measured against its own physical shadow before
//! post-processing, so the costs then keep the shadow as it was designed.
//!
//! No I/O: [`postprocess`] takes a [`Design`] and returns the new design and a [`PostReport`].
//! With a deadline ([`postprocess_until`]) the search stops in time: the pieces not yet searched
//! are removed, so every layer is still one piece.
//!
//! (About 990 lines: the stage, the report types it fills and its search loop, generic over
//! [`costs::Costs`] for one engine or every lighting's, read together; the piece tests are in
//! `pieces.rs`, the unit tests in `tests.rs`, the annealing step in `anneal.rs` and the
//! light-group stage in `lighting.rs`.)

pub mod anneal;
pub mod costs;
pub mod lighting;
pub mod pieces;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use petgraph::algo::astar;
use petgraph::graph::{DiGraph, NodeIndex};
use petgraph::visit::EdgeRef;
use serde::Serialize;

use crate::design::Design;
use crate::grid::LayerGrid;
use crate::metrics::Metrics;
use crate::render::Engine;

pub use costs::Costs;
pub use pieces::{Component, components, floating_pieces, is_one_piece};

/// Tolerances of post-processing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PostOptions {
    /// Width of the frame around each layer's grid, in cells (at least 1). The frame is not
    /// drawn into the grid; it is recorded in the design for export.
    pub frame_width: usize,
    /// Smallest cost of one new path cell (squared-error units, brightness in [0, 1]): keeps
    /// paths short where new blockers cost nothing or even help.
    pub epsilon: f64,
    /// Passes of the final polish: single-cell flips that lower the physical error and keep
    /// every layer one piece (0 for the paper's §4.3 alone).
    pub polish_passes: usize,
}

impl Default for PostOptions {
    fn default() -> Self {
        PostOptions {
            frame_width: 2,
            epsilon: DEFAULT_EPSILON,
            polish_passes: 4,
        }
    }
}

/// Full renders' worth of work post-processing does past its deadline, which a time limit
/// reserves: the one engine update removing every unsearched piece re-counts each pixel of
/// their footprints at most once (pixel by pixel, about a render when the pieces are spread
/// over the screen: 0.4 s at `paper-fig10` × 2, whose render took 0.4–0.9 s beside it), and the
/// one quality figure after it.
pub const WIND_DOWN_RENDERS: f64 = 1.0;

/// Default [`PostOptions::epsilon`]: far below the error change of one ray at one pixel of any
/// preset (≥ 1/L² ≈ 6·10⁻⁸ for 4096 lights is the smallest nonzero change; typical cells cost
/// 10⁻³ or more), so it only breaks ties.
pub const DEFAULT_EPSILON: f64 = 1e-9;

/// Why post-processing was refused.
#[derive(Debug, thiserror::Error)]
pub enum PostError {
    /// An option out of range; the message names it and the rule.
    #[error("{0}")]
    Invalid(String),
    /// The design's layers or target do not match its scene.
    #[error("design: {0}")]
    Inconsistent(String),
}

/// Physical quality after one step.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct StepQuality {
    /// `input`, `indecisive` or `connect`.
    pub step: String,
    /// The layer the step worked on (none for `input`).
    pub layer: Option<usize>,
    pub psnr_db: f64,
    pub ssim: f64,
    /// Σ (I − T)² of the physical image.
    pub energy: f64,
    /// Out of time: the figures are those after the last layer, not after this step alone.
    /// Once the deadline passes, the floating pieces left unsearched in every layer are removed
    /// together, in one update of the state, and measured once (written only when true).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub deferred: bool,
}

/// A component joined to the main body.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Joined {
    /// Blocker cells of the component.
    pub size: usize,
    /// New blocker cells on its path.
    pub path_cells: usize,
    /// Exact change of the squared error made by the path (what was done).
    pub delta_e: f64,
    /// Exact change removing the component would have made.
    pub remove_delta_e: f64,
}

/// A component removed (turned into portals).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Removed {
    pub size: usize,
    /// Exact change of the squared error made by the removal (what was done).
    pub delta_e: f64,
    /// Exact change the cheapest path would have made, and its length.
    pub join_delta_e: f64,
    pub path_cells: usize,
}

/// What post-processing did to one layer.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct LayerReport {
    /// Index in the scene's layer list.
    pub layer: usize,
    pub z: f64,
    pub blockers_before: usize,
    pub blockers_after: usize,
    /// Portals no ray reaches unblocked, turned into blockers.
    pub indecisive_filled: usize,
    /// Components (after filling) that did not touch the frame.
    pub floating_components: usize,
    pub joined: Vec<Joined>,
    pub removed: Vec<Removed>,
    /// Floating components joined for free by another component's path.
    pub merged_by_other_paths: usize,
    /// Floating components removed without a path search, the time limit being reached
    /// (written only when some were).
    #[serde(skip_serializing_if = "is_zero")]
    pub removed_unsearched: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// What the final polish did.
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct PolishReport {
    /// Passes run (it stops early when a pass changes nothing).
    pub passes: usize,
    /// Blockers turned into portals and portals turned into blockers.
    pub cleared: usize,
    pub filled: usize,
    /// Exact change of the squared error, in all (the annealing's included).
    pub delta_e: f64,
    /// Sweeps of the constrained annealing after the greedy passes ([`anneal`]; 0: skipped,
    /// the design being too large for its work budget).
    #[serde(skip_serializing_if = "is_zero")]
    pub anneal_sweeps: usize,
    /// Exact change of the squared error by the annealing and its descent (≤ 0).
    #[serde(skip_serializing_if = "is_zero_f64")]
    pub anneal_delta_e: f64,
}

fn is_zero_f64(x: &f64) -> bool {
    *x == 0.0
}

/// The record of a post-processing run (`postprocess.json`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PostReport {
    pub frame_width: usize,
    pub epsilon: f64,
    /// `design` (the design's target) or `shadow before post-processing` (a design without one).
    pub target: String,
    /// Order in which the layers were processed (from the lights down).
    pub order: Vec<usize>,
    pub before: StepQuality,
    pub after: StepQuality,
    /// Quality after each step, starting with the input.
    pub steps: Vec<StepQuality>,
    pub layers: Vec<LayerReport>,
    pub polish: PolishReport,
    pub seconds: f64,
    /// The time limit was reached (or the command was stopped, Ctrl-C), or a layer used its
    /// share of the time left: floating pieces were removed without a path search (each
    /// layer's `removed_unsearched` says how many) and, past the limit, the polish stopped
    /// (written only when true).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub time_limit_reached: bool,
}

/// What [`stages`] returns: the quality after each step (from the input on), each layer's
/// report, the polish's.
pub(crate) type Staged = (Vec<StepQuality>, Vec<LayerReport>, PolishReport);

impl PostReport {
    /// The report of a search over `order` that ended with `staged`, after `seconds`.
    pub(crate) fn of(
        options: &PostOptions,
        target: &str,
        order: Vec<usize>,
        (steps, layers, polish): Staged,
        seconds: f64,
        time_limit_reached: bool,
    ) -> PostReport {
        PostReport {
            frame_width: options.frame_width,
            epsilon: options.epsilon,
            target: target.into(),
            order,
            before: steps[0].clone(),
            after: steps.last().expect("input step").clone(),
            steps,
            // A layer whose share of the time left was spent removed pieces unsearched before
            // the limit itself was reached.
            time_limit_reached: time_limit_reached
                || layers.iter().any(|l| l.removed_unsearched > 0),
            layers,
            polish,
            seconds,
        }
    }

    /// The report as pretty JSON.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("report serialises");
        s.push('\n');
        s
    }
}

impl PostOptions {
    /// Refuse options out of range (before any work).
    pub fn check(&self) -> Result<(), PostError> {
        if self.frame_width == 0 {
            return Err(PostError::Invalid(
                "frame width 0: must be at least 1 cell (the frame holds each layer together)"
                    .into(),
            ));
        }
        if !(self.epsilon.is_finite() && self.epsilon > 0.0) {
            return Err(PostError::Invalid(format!(
                "epsilon {}: must be a positive finite number",
                self.epsilon
            )));
        }
        Ok(())
    }
}

fn check(design: &Design, options: &PostOptions) -> Result<(), PostError> {
    options.check()?;
    let scene = &design.scene;
    if design.layers.len() != scene.layers.len() {
        return Err(PostError::Inconsistent(format!(
            "{} layer grids for a scene of {} layers",
            design.layers.len(),
            scene.layers.len()
        )));
    }
    for (k, (g, l)) in design.layers.iter().zip(&scene.layers).enumerate() {
        if [g.cols, g.rows] != l.cells || g.blocker.len() != g.cols * g.rows {
            return Err(PostError::Inconsistent(format!(
                "layer {k} has {}×{} cells, the scene says {}×{}",
                g.cols, g.rows, l.cells[0], l.cells[1]
            )));
        }
    }
    if let Some(t) = &design.target {
        if t.len() != scene.pixel_count() {
            return Err(PostError::Inconsistent(format!(
                "target has {} values for {} screen pixels",
                t.len(),
                scene.pixel_count()
            )));
        }
        if t.iter().any(|v| !v.is_finite()) {
            return Err(PostError::Inconsistent(
                "target has a value that is not a finite number".into(),
            ));
        }
    }
    Ok(())
}

fn quality<C: Costs>(st: &C, step: &str, layer: Option<usize>) -> StepQuality {
    let (psnr_db, ssim, energy) = st.quality();
    StepQuality {
        step: step.into(),
        layer,
        psnr_db,
        ssim,
        energy,
        deferred: false,
    }
}

/// The quality after a step: the last step's figures when the step flipped no cell (the same
/// image, so the same figures bit for bit, without the SSIM's passes over the screen — at a
/// large screen they cost about a render each), else measured.
fn requality<C: Costs>(
    steps: &[StepQuality],
    unchanged: bool,
    st: &C,
    step: &str,
    layer: Option<usize>,
) -> StepQuality {
    match steps.last() {
        Some(last) if unchanged => StepQuality {
            step: step.into(),
            layer,
            deferred: false,
            ..last.clone()
        },
        _ => quality(st, step, layer),
    }
}

/// [`requality`], or, from the deadline on (`deferred`), a step whose figures are filled in once
/// every layer's unsearched pieces are removed ([`StepQuality::deferred`]).
fn step_after<C: Costs>(
    steps: &[StepQuality],
    unchanged: bool,
    deferred: bool,
    st: &C,
    step: &str,
    layer: Option<usize>,
) -> StepQuality {
    if !deferred {
        return requality(steps, unchanged, st, step, layer);
    }
    let last = steps.last().expect("input step");
    StepQuality {
        step: step.into(),
        layer,
        deferred: true,
        ..last.clone()
    }
}

/// Post-process a design for fabrication: indecisive cells filled, every layer one piece with
/// the frame. Returns the new design (scene and target unchanged; provenance gains a
/// `postprocess` entry and the design a `frame` key) and the report.
pub fn postprocess(
    design: &Design,
    options: &PostOptions,
) -> Result<(Design, PostReport), PostError> {
    postprocess_until(design, options, None)
}

/// [`postprocess`] that stops searching at `deadline`: from then on each layer's remaining
/// floating pieces are removed without a path search (so every layer is still one piece with
/// the frame, at a higher error) and the polish stops; the report says so.
pub fn postprocess_until(
    design: &Design,
    options: &PostOptions,
    deadline: Option<Instant>,
) -> Result<(Design, PostReport), PostError> {
    postprocess_on(design, options, deadline, None).map(|(d, r, _)| (d, r))
}

/// The engine's final image: its raw `lit` and the divisor that makes it brightness.
pub type FinalImage = (Vec<f64>, f64);

/// [`postprocess_until`] on an engine already built for `design` (its layers against its
/// target, weighted for the design's error space), so that a caller who has one does not pay for a second; also returns
/// the engine's final image (`lit` with its divisor `scale`, exact up to float rounding of its incremental updates:
/// the physical image of the returned layers without another render). `engine` is ignored for
/// a design without a target or with gray layers.
pub fn postprocess_on(
    design: &Design,
    options: &PostOptions,
    deadline: Option<Instant>,
    engine: Option<Engine>,
) -> Result<(Design, PostReport, Option<FinalImage>), PostError> {
    postprocess_stoppable(design, options, deadline, None, engine)
}

/// [`postprocess_on`] that also treats `stop` (a command's Ctrl-C flag) as its deadline: once
/// it is set the search stops the same way, every layer still one piece.
pub fn postprocess_stoppable(
    design: &Design,
    options: &PostOptions,
    deadline: Option<Instant>,
    stop: Option<&AtomicBool>,
    engine: Option<Engine>,
) -> Result<(Design, PostReport, Option<FinalImage>), PostError> {
    check(design, options)?;
    if design.has_gray() {
        let (d, r) = pass_gray(design, options);
        return Ok((d, r, None));
    }
    let late = || {
        deadline.is_some_and(|d| Instant::now() >= d)
            || stop.is_some_and(|s| s.load(Ordering::Relaxed))
    };
    let left = || deadline.map(|d| d.saturating_duration_since(Instant::now()).as_secs_f64());
    let started = Instant::now();
    let scene = &design.scene;
    // The error of the space the design was optimised in (docs/colour-management.md), so the
    // joins and the polish do not undo what the optimiser weighed.
    let weighed = |t: &[f64]| crate::pipeline::error_space_weights(t, design.error_space());
    let (mut st, target_name) = match (&design.target, engine) {
        (Some(_), Some(st)) => (st, "design"),
        (Some(t), None) => (
            Engine::new(scene, design.layers.clone(), t.clone(), weighed(t)),
            "design",
        ),
        (None, _) => {
            let st = Engine::new(
                scene,
                design.layers.clone(),
                vec![0.0; scene.pixel_count()],
                None,
            );
            let target = st.brightness();
            let weights = weighed(&target);
            (
                Engine::new(scene, design.layers.clone(), target, weights),
                "shadow before post-processing",
            )
        }
    };
    debug_assert_eq!(
        st.layers(),
        &design.layers[..],
        "the engine is the design's"
    );
    let order = scene.layers_top_down();
    let (mut steps, reports, mut polish) = stages(&mut st, scene, options, &late, &left);
    if options.polish_passes > 0 {
        // The greedy passes stop at the first constrained local minimum; anneal past it. (On
        // one engine only: a light-group design keeps the greedy result.)
        let a = anneal::anneal(&mut st, &order, &late);
        polish.anneal_sweeps = a.sweeps;
        polish.anneal_delta_e = a.delta_e;
        polish.delta_e += a.delta_e;
        steps.pop();
        let same = polish.cleared + polish.filled == 0 && polish.anneal_delta_e == 0.0;
        steps.push(requality(&steps, same, &st, "polish", None));
    }
    let seconds = started.elapsed().as_secs_f64();
    let staged = (steps, reports, polish);
    let report = PostReport::of(options, target_name, order, staged, seconds, late());
    let lit = (st.lit().to_vec(), st.scale());
    let mut out = design.clone();
    out.layers = st.into_layers();
    record(&mut out, options, &report);
    Ok((out, report, Some(lit)))
}

/// Record a post-processing run in the design: its provenance's `postprocess` entry and the
/// `frame` key.
pub(crate) fn record(out: &mut Design, options: &PostOptions, report: &PostReport) {
    let entry = serde_json::json!({
        "frame_width": options.frame_width,
        "epsilon": options.epsilon,
        "polish_passes": options.polish_passes,
        "target": report.target,
        "indecisive_filled": report.layers.iter().map(|l| l.indecisive_filled).sum::<usize>(),
        "joined": report.layers.iter().map(|l| l.joined.len()).sum::<usize>(),
        "removed": report.layers.iter().map(|l| l.removed.len()).sum::<usize>(),
        "psnr_db_before": report.before.psnr_db,
        "psnr_db_after": report.after.psnr_db,
        "seconds": report.seconds,
    });
    out.provenance.insert("postprocess".into(), entry);
    out.extra.insert(
        "frame".into(),
        serde_json::json!({ "width_cells": options.frame_width }),
    );
}

/// The stages on any physical state ([`Costs`]): per layer from the lights down the indecisive
/// fill and the joins or removals, then the polish; the quality after each step.
///
/// `left` is the time left to the deadline in seconds (`None`: no deadline; `late()` is then
/// only a stop request). With a deadline, each layer's search for its floating pieces ends when
/// it has used its share of the time left: its blockers' share of the blockers of it and the
/// layers after it in the order (the last layer gets all that is left), so a few small pieces
/// near the lights cannot spend the time that the layer holding the picture needs; its pieces
/// not searched by then are removed at once and the next layer goes on. Without a deadline
/// nothing changes.
pub(crate) fn stages<C: Costs>(
    st: &mut C,
    scene: &crate::scene::Scene,
    options: &PostOptions,
    late: &dyn Fn() -> bool,
    left: &dyn Fn() -> Option<f64>,
) -> Staged {
    let order = scene.layers_top_down();
    let mut steps = vec![quality(st, "input", None)];
    let mut reports = Vec::new();
    // Out of time, the floating pieces left unsearched, in this layer and every one after it,
    // are removed together at the end: one update of the state (each removal alone re-counted
    // its piece's pixels, and a layer's union its whole bounding box) and one quality figure
    // for the steps from the deadline on (each step's SSIM is a pass over the screen).
    let mut unsearched: Vec<(usize, usize)> = Vec::new();
    for (n, &k) in order.iter().enumerate() {
        let blockers_before = st.layers()[k].blocker_count();
        // Past the deadline nothing more is searched or filled, so the state's pending
        // removals in the layers above cannot change a decision here.
        let late_now = !unsearched.is_empty();
        let late: &dyn Fn() -> bool = if late_now { &|| true } else { late };
        // Filling only helps the search (more blockers, fewer pieces): past the deadline the
        // pieces are removed anyway, so it is skipped.
        let filled = fill_indecisive_until(st, k, &order[..n], late);
        steps.push(step_after(
            &steps,
            filled == 0,
            late_now,
            st,
            "indecisive",
            Some(k),
        ));
        let share = search_share(st, &order[n..]);
        let layer_end = (!late_now).then(left).flatten().map(|l| l * (1.0 - share));
        let layer_late = || late() || layer_end.is_some_and(|e| left().is_some_and(|l| l <= e));
        let (mut rep, rest) = connect_layer(st, k, options.epsilon, &layer_late);
        let same = rep.joined.is_empty() && rep.removed.is_empty() && rep.removed_unsearched == 0;
        if !late_now && !late() && !rest.is_empty() {
            // Only this layer's share is spent: its rest goes now, and the layers after it
            // are searched on the state as it will be.
            let cells: Vec<(usize, usize)> = rest.into_iter().map(|i| (k, i)).collect();
            st.set_many(&cells, false);
        } else {
            unsearched.extend(rest.into_iter().map(|i| (k, i)));
        }
        let deferred = !unsearched.is_empty();
        steps.push(step_after(&steps, same, deferred, st, "connect", Some(k)));
        rep.indecisive_filled = filled;
        rep.blockers_before = blockers_before;
        rep.z = scene.layers[k].z;
        reports.push(rep);
    }
    if !unsearched.is_empty() {
        st.set_many(&unsearched, false);
        let end = quality(st, "connect", None);
        for s in steps.iter_mut().filter(|s| s.deferred) {
            (s.psnr_db, s.ssim, s.energy) = (end.psnr_db, end.ssim, end.energy);
        }
    }
    for rep in &mut reports {
        rep.blockers_after = st.layers()[rep.layer].blocker_count();
        debug_assert!(is_one_piece(&st.layers()[rep.layer]));
    }
    let changed = st.take_flips();
    let polish = polish(st, &order, options.polish_passes, changed, late);
    if options.polish_passes > 0 {
        let same = polish.cleared + polish.filled == 0;
        steps.push(requality(&steps, same, st, "polish", None));
    }
    (steps, reports, polish)
}

/// The share of the search time left that the first layer of `order` gets: its blockers over
/// the blockers of every layer in `order` (1 when there are none).
fn search_share<C: Costs>(st: &C, order: &[usize]) -> f64 {
    let count = |k: &usize| st.layers()[*k].blocker_count() as f64;
    let all: f64 = order.iter().map(count).sum();
    match order.first() {
        Some(k) if all > 0.0 && order.len() > 1 => count(k) / all,
        _ => 1.0,
    }
}

/// A design with gray layers is film: each layer is printed on one transparent sheet, so it is
/// one piece whatever its cells, and there is nothing to fill or join (filling an indecisive
/// gray cell would change nothing either, and the binary engine does not model gray cells).
/// The design passes through unchanged; the report says so with its quality before and after
/// (the same) and no layer steps.
fn pass_gray(design: &Design, options: &PostOptions) -> (Design, PostReport) {
    let scene = &design.scene;
    let [w, h] = scene.screen.pixels;
    let renderer = crate::render::Renderer::new(scene);
    let shadow = renderer
        .physical_mixed(&design.layers, &design.gray)
        .brightness();
    let (target, target_name) = match &design.target {
        Some(t) => (t.clone(), "design"),
        None => (shadow.clone(), "shadow before post-processing"),
    };
    let m = Metrics::compare(&shadow, &target, w, h);
    let input = StepQuality {
        step: "input".into(),
        layer: None,
        psnr_db: m.psnr_db,
        ssim: m.ssim,
        energy: m.energy,
        deferred: false,
    };
    let report = PostReport {
        frame_width: options.frame_width,
        epsilon: options.epsilon,
        target: target_name.into(),
        order: scene.layers_top_down(),
        before: input.clone(),
        after: input.clone(),
        steps: vec![input],
        layers: Vec::new(),
        polish: PolishReport::default(),
        seconds: 0.0,
        time_limit_reached: false,
    };
    let mut out = design.clone();
    out.provenance.insert(
        "postprocess".into(),
        serde_json::json!({
            "frame_width": options.frame_width,
            "gray_layers": "passed through: each film layer is one sheet, nothing to join",
            "target": report.target,
            "psnr_db_before": report.before.psnr_db,
            "psnr_db_after": report.after.psnr_db,
        }),
    );
    out.extra.insert(
        "frame".into(),
        serde_json::json!({ "width_cells": options.frame_width }),
    );
    (out, report)
}

/// Turn every portal of layer k that no ray reaches unblocked by the layers in `upper` (those
/// nearer the lights) into a blocker; returns how many. Cells no ray reaches at all count too.
/// The image is unchanged: each such cell only ever meets rays that are already stopped, and
/// the decision for one cell of layer k does not depend on the other cells of layer k.
pub fn fill_indecisive<C: Costs>(st: &mut C, k: usize, upper: &[usize]) -> usize {
    fill_indecisive_until(st, k, upper, &|| false)
}

/// Cells per clock check of the passes over a whole layer: small enough that one chunk is a
/// small part of one render (a cell's test looks at the rays of its footprint), large enough to
/// keep every core busy. Fixed, so the result does not depend on the thread count.
const CHUNK_CELLS: usize = 4096;

/// [`fill_indecisive`] that stops at the first chunk of [`CHUNK_CELLS`] cells that starts once
/// `late()` says the time limit is reached: the cells found so far are filled (each one alone
/// leaves the image unchanged, so any subset does too).
fn fill_indecisive_until<C: Costs>(
    st: &mut C,
    k: usize,
    upper: &[usize],
    late: &dyn Fn() -> bool,
) -> usize {
    use rayon::prelude::*;
    let g = &st.layers()[k];
    let mut cells: Vec<usize> = Vec::new();
    for start in (0..g.blocker.len()).step_by(CHUNK_CELLS) {
        if late() {
            break;
        }
        let end = (start + CHUNK_CELLS).min(g.blocker.len());
        cells.extend(
            (start..end)
                .into_par_iter()
                .filter(|&i| !g.blocker[i] && !st.reached_past(k, i, upper))
                .collect::<Vec<usize>>(),
        );
    }
    let de = st.set_cells(k, &cells, true);
    debug_assert!(
        de.abs() < 1e-9,
        "filling indecisive cells changed the image"
    );
    cells.len()
}

/// The 8-neighbour graph of a `cols × rows` grid plus one node for the frame, reached from
/// every border cell. Edge costs are looked up when searching, from the layer's current state.
fn grid_graph(cols: usize, rows: usize) -> DiGraph<(), ()> {
    let n = cols * rows;
    let mut g = DiGraph::with_capacity(n + 1, n * 8 + 2 * (cols + rows));
    for _ in 0..=n {
        g.add_node(());
    }
    let frame = NodeIndex::new(n);
    for i in 0..n {
        for j in pieces::neighbours(cols, rows, i) {
            g.add_edge(NodeIndex::new(i), NodeIndex::new(j), ());
        }
        if pieces::on_border(cols, rows, i) {
            g.add_edge(NodeIndex::new(i), frame, ());
        }
    }
    g
}

/// Make layer k one piece with the frame (see the module doc). The report's counters other than
/// the component lists are filled in by the caller. Returns the cells of the pieces left
/// unsearched, the time limit being reached: the layer is one piece once the caller removes
/// them (together with those of the other layers, [`Costs::set_many`]).
fn connect_layer<C: Costs>(
    st: &mut C,
    k: usize,
    epsilon: f64,
    late: &dyn Fn() -> bool,
) -> (LayerReport, Vec<usize>) {
    let (cols, rows) = (st.layers()[k].cols, st.layers()[k].rows);
    let n = cols * rows;
    let comps = components(&st.layers()[k]);
    let mut main = vec![false; n];
    let mut floating: Vec<&Component> = Vec::new();
    for c in &comps {
        if c.touches_border {
            c.cells.iter().for_each(|&i| main[i] = true);
        } else {
            floating.push(c);
        }
    }
    // Descending size; equal sizes keep their (deterministic) scan order.
    floating.sort_by_key(|c| std::cmp::Reverse(c.cells.len()));
    let mut rep = LayerReport {
        layer: k,
        z: 0.0,
        blockers_before: 0,
        blockers_after: 0,
        indecisive_filled: 0,
        floating_components: floating.len(),
        joined: Vec::new(),
        removed: Vec::new(),
        merged_by_other_paths: 0,
        removed_unsearched: 0,
    };
    if floating.is_empty() {
        return (rep, Vec::new());
    }
    // Past the deadline not even the graph is built (for a 4096² layer it is gigabytes).
    let graph = (!late()).then(|| grid_graph(cols, rows));
    let frame = NodeIndex::new(n);
    // Cost of turning each portal into a blocker, computed when a search first needs it and
    // forgotten when a flip changes pixels in its footprint. (Computing all of them up front
    // in parallel was tried: the searches need fewer than that, so it cost more CPU time.)
    let mut cost = vec![f64::NAN; n];
    // Out of time: the pieces not yet searched are removed (by the caller, all in one change
    // of the state), which keeps the layer one piece without a search.
    let mut unsearched = Vec::new();
    for comp in floating {
        if main[comp.cells[0]] {
            rep.merged_by_other_paths += 1;
            continue;
        }
        let Some(graph) = graph.as_ref().filter(|_| unsearched.is_empty() && !late()) else {
            unsearched.extend_from_slice(&comp.cells);
            rep.removed_unsearched += 1;
            continue;
        };
        let remove_de = st.delta_set(k, &comp.cells, false);
        // The search looks at the clock at every node it settles: one search can compute the
        // ΔE of thousands of cells (each a walk of its footprint) and ran seconds past the
        // deadline on a start design of `paper-fig10`. Out of time, it stops where it is and
        // the piece goes with the unsearched ones.
        let mut aborted = false;
        let found = {
            let stref: &C = st;
            let blocker = &stref.layers()[k].blocker;
            astar(
                graph,
                NodeIndex::new(comp.cells[0]),
                |v| {
                    if v == frame || main[v.index()] {
                        return true;
                    }
                    aborted = late();
                    aborted
                },
                |e| {
                    let v = e.target().index();
                    if v == n || blocker[v] {
                        0.0
                    } else {
                        if cost[v].is_nan() {
                            cost[v] = stref.delta_to(k, v, true).max(epsilon);
                        }
                        cost[v]
                    }
                },
                |_| 0.0,
            )
        };
        let (_, path) = found.expect("the frame is reachable from every cell");
        if aborted {
            unsearched.extend_from_slice(&comp.cells);
            rep.removed_unsearched += 1;
            continue;
        }
        let path_cells: Vec<usize> = path
            .iter()
            .map(|v| v.index())
            .filter(|&v| v < n && !st.layers()[k].blocker[v])
            .collect();
        let join_de = st.delta_set(k, &path_cells, true);
        let flipped: &[usize] = if join_de <= remove_de {
            st.set_cells(k, &path_cells, true);
            mark_main(&st.layers()[k], &mut main, &path_cells, comp.cells[0]);
            rep.joined.push(Joined {
                size: comp.cells.len(),
                path_cells: path_cells.len(),
                delta_e: join_de,
                remove_delta_e: remove_de,
            });
            &path_cells
        } else {
            st.set_cells(k, &comp.cells, false);
            rep.removed.push(Removed {
                size: comp.cells.len(),
                delta_e: remove_de,
                join_delta_e: join_de,
                path_cells: path_cells.len(),
            });
            &comp.cells
        };
        for &i in flipped {
            let ((c0, c1), (r0, r1)) = st.neighbourhood(k, i % cols, i / cols);
            for r in r0..r1 {
                for c in c0..c1 {
                    cost[r * cols + c] = f64::NAN;
                }
            }
        }
    }
    (rep, unsearched)
}

/// Single-cell flips that lower the physical error and keep every layer one piece with the
/// frame ([`pieces::can_fill`], [`pieces::can_clear`]), where post-processing changed things:
/// a cell is looked at when its footprint meets a pixel whose count changed, or a cell next to
/// it flipped, since it was last looked at. (Elsewhere nothing it depends on has changed, so
/// the design is as its optimiser left it.) `changed` lists the flips so far, as (layer, cell).
/// Each pass finds the candidates of a layer in parallel, then re-checks each one exactly
/// against the current state before flipping it, so every flip is an exact improvement. No pass
/// starts once `late()` says the time limit is reached.
pub fn polish<C: Costs>(
    st: &mut C,
    order: &[usize],
    passes: usize,
    changed: Vec<(usize, usize)>,
    late: &dyn Fn() -> bool,
) -> PolishReport {
    use rayon::prelude::*;
    let mut rep = PolishReport::default();
    let allowed = |g: &LayerGrid, i: usize| {
        if g.blocker[i] {
            pieces::can_clear_exactly(g, i)
        } else {
            pieces::can_fill(g, i)
        }
    };
    let mut recent = changed;
    while rep.passes < passes && !recent.is_empty() && !late() {
        rep.passes += 1;
        let dirty = DirtyPixels::new(st, &recent);
        let mut near: Vec<Vec<bool>> = st
            .layers()
            .iter()
            .map(|g| vec![false; g.blocker.len()])
            .collect();
        for &(k, i) in &recent {
            let g = &st.layers()[k];
            near[k][i] = true;
            for j in pieces::neighbours(g.cols, g.rows, i) {
                near[k][j] = true;
            }
        }
        for &k in order {
            let stref: &C = st;
            let g = &stref.layers()[k];
            // In chunks, so that a pass over a large layer stops at the clock; the candidates
            // found so far are still checked and flipped one by one below.
            let mut candidates: Vec<usize> = Vec::new();
            for start in (0..g.blocker.len()).step_by(CHUNK_CELLS) {
                if late() {
                    break;
                }
                let end = (start + CHUNK_CELLS).min(g.blocker.len());
                candidates.extend(
                    (start..end)
                        .into_par_iter()
                        .filter(|&i| {
                            (near[k][i] || {
                                let (i0, i1, j0, j1) = stref.footprint_rect(k, i);
                                dirty.any(i0, i1, j0, j1)
                            }) && (g.blocker[i] || pieces::can_fill(g, i))
                                && stref.delta(k, i) < -MIN_GAIN
                                && allowed(g, i)
                        })
                        .collect::<Vec<usize>>(),
                );
            }
            for i in candidates {
                // Each check can walk the layer (`can_clear_exactly`): thousands of candidates
                // after a short optimisation took past 10 s beyond the deadline at paper-fig10.
                // The ones not reached are left as they are (every flip is optional).
                if late() {
                    break;
                }
                let g = &st.layers()[k];
                let to = !g.blocker[i];
                if allowed(g, i) && st.delta(k, i) < -MIN_GAIN {
                    rep.delta_e += st.set_cells(k, &[i], to);
                    if to {
                        rep.filled += 1;
                    } else {
                        rep.cleared += 1;
                    }
                }
            }
        }
        recent = st.take_flips();
    }
    rep
}

/// The least error decrease the polish acts on: below it a "gain" may be rounding alone (the
/// same change summed in another order), and acting on it could flip a cell back and forth.
const MIN_GAIN: f64 = 1e-12;

/// Pixels whose visible-light count may have changed, with a summed-area table so that "does
/// this rectangle hold one" is answered in constant time.
struct DirtyPixels {
    nx: usize,
    sums: Vec<u32>,
}

impl DirtyPixels {
    fn new<C: Costs>(st: &C, flips: &[(usize, usize)]) -> DirtyPixels {
        let [nx, ny] = st.pixels();
        let mut mark = vec![0u32; nx * ny];
        for &(k, i) in flips {
            let (i0, i1, j0, j1) = st.footprint_rect(k, i);
            for j in j0..j1 {
                mark[j * nx + i0..j * nx + i1].fill(1);
            }
        }
        let mut sums = vec![0u32; (nx + 1) * (ny + 1)];
        for j in 0..ny {
            for i in 0..nx {
                sums[(j + 1) * (nx + 1) + i + 1] =
                    mark[j * nx + i] + sums[j * (nx + 1) + i + 1] + sums[(j + 1) * (nx + 1) + i]
                        - sums[j * (nx + 1) + i];
            }
        }
        DirtyPixels { nx, sums }
    }

    /// Whether the half-open pixel rectangle holds a dirty pixel (false when it is empty).
    fn any(&self, i0: usize, i1: usize, j0: usize, j1: usize) -> bool {
        if i0 >= i1 || j0 >= j1 {
            return false;
        }
        let w = self.nx + 1;
        self.sums[j1 * w + i1] + self.sums[j0 * w + i0]
            > self.sums[j0 * w + i1] + self.sums[j1 * w + i0]
    }
}

/// After a join: flood the main-body mark over every blocker connected to the new path.
fn mark_main(g: &LayerGrid, main: &mut [bool], path: &[usize], start: usize) {
    let mut stack: Vec<usize> = path.iter().copied().chain([start]).collect();
    for &i in &stack {
        main[i] = true;
    }
    while let Some(i) = stack.pop() {
        for j in pieces::neighbours(g.cols, g.rows, i) {
            if g.blocker[j] && !main[j] {
                main[j] = true;
                stack.push(j);
            }
        }
    }
}

#[cfg(test)]
mod tests;
