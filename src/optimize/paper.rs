//! The paper's stochastic algorithm (§4.1–4.2, Algorithm 1), the published baseline.
//!
//! Top-down: the change ΔE_i of the squared error (Eq. 2, fractional potential of Eq. 1) for
//! flipping every free cell comes from the separable structure of the rays ([`geometry`]); the
//! merit b = ΔE − min ΔE (Eq. 3) gives Boltzmann probabilities (Eq. 4); a batch of B cells is
//! drawn without replacement and flipped together; the batch is kept if the energy falls, else B
//! and K halve and the bottom-up phase runs again; the run ends when B reaches 0. Bottom-up:
//! patch errors and user importance give q(k) (Eq. 5), the K most significant pixels pass their
//! importance to their gateways, and the cell importance q̂ weights the merit (Eq. 6).
//!
//! Two points the paper leaves open are options: which energy the acceptance test uses
//! ([`Accept`]), and how q̂ enters the probabilities ([`Weighting`]; see there).

pub mod geometry;

use std::sync::atomic::Ordering;
use std::time::Instant;

use rayon::prelude::*;

use super::importance;
use super::{Control, Outcome, Problem, Step};
use crate::grid::LayerGrid;
use crate::metrics;
use crate::render::Engine;
use crate::rng::Rng;
use geometry::Geometry;

/// Which energy decides whether a flipped batch is kept (line 10 of Algorithm 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Accept {
    /// The squared error of the physical image (what an installation shows).
    Physical,
    /// The squared error of the fractional potential Î (the model ΔE is computed in).
    Fractional,
}

/// How the cell importance q̂ changes the selection probabilities.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weighting {
    /// Eq. 6 as printed: b̂ = (ΔE − min ΔE)·q̂ replaces b in Eq. 4. Since a larger merit means a
    /// *smaller* probability, this makes important cells pickier (a lower local temperature)
    /// rather than more likely to be drawn.
    Merit,
    /// The importance multiplies the Boltzmann weight instead: p ∝ q̂·exp(−b/σ), so cells in the
    /// gateways of important pixels are drawn more often. This is the reading of §4.2's intent
    /// ("reflect their importance values for batch sampling").
    Probability,
    /// The K significant pixels weight the squared error that ΔE is computed from (weight
    /// q(k) on them, 1 elsewhere); the merit of Eq. 3 and the probabilities of Eq. 4 are then
    /// taken as printed, and q̂ is not used.
    Energy,
}

/// Settings of the paper's method. `Default` gives the paper's §5 values.
#[derive(Debug, Clone)]
pub struct PaperOptions {
    pub accept: Accept,
    pub weighting: Weighting,
    /// Temperature relative to the spread of merits: σ = `sigma` × the merit of the B-th best
    /// cell (B the current batch size), so the B best cells keep at least e^(−1/sigma) of the
    /// best cell's weight whatever the scale of the energy.
    pub sigma: f64,
    /// Starting batch size as a fraction of the free cells (paper: 5 %).
    pub batch_fraction: f64,
    /// Starting number of significant pixels as a fraction of all pixels (paper: 5 %).
    pub pixel_fraction: f64,
    /// Run the bottom-up (importance) phase; false gives the paper's "top-down only" curve.
    pub bottom_up: bool,
    /// Patch side for d(k); `None` scales 5 px at 256² with the image (paper §5).
    pub patch: Option<usize>,
    /// Rejected batches in a row, each a fresh draw, before B and K halve. The paper halves at
    /// the first rejection (1); larger values are an extension that spends more time.
    pub patience: usize,
}

impl Default for PaperOptions {
    fn default() -> Self {
        PaperOptions {
            accept: Accept::Physical,
            weighting: Weighting::Merit,
            sigma: 1.0,
            batch_fraction: 0.05,
            pixel_fraction: 0.05,
            bottom_up: true,
            patch: None,
            patience: 1,
        }
    }
}

/// ΔE of flipping each of `free` cells from the current open-ray sums (fractional model).
/// Each is exactly E(after) − E(before) for that single flip, up to rounding.
pub fn delta_energy(
    geo: &Geometry,
    layers: &[LayerGrid],
    open: &[u32],
    target: &[f64],
    free: &[(usize, usize)],
) -> Vec<f64> {
    weighted_delta_energy(geo, layers, open, target, free, None)
}

/// ΔE of flipping each of `free` cells for the pixel-weighted error Σ_p w_p·(T_p − Î_p)²
/// (`weights` = None: all weights 1, the paper's Eq. 2).
pub fn weighted_delta_energy(
    geo: &Geometry,
    layers: &[LayerGrid],
    open: &[u32],
    target: &[f64],
    free: &[(usize, usize)],
    weights: Option<&[f64]>,
) -> Vec<f64> {
    let nl = (geo.layer_count() * geo.lights) as f64;
    let mut residual: Vec<f64> = target
        .iter()
        .zip(open)
        .map(|(t, &s)| t - s as f64 / nl)
        .collect();
    if let Some(w) = weights {
        residual.iter_mut().zip(w).for_each(|(r, w)| *r *= w);
    }
    let mut wanted = vec![false; geo.layer_count()];
    for &(k, _) in free {
        wanted[k] = true;
    }
    type Terms = (Vec<f64>, Option<Vec<f64>>);
    let g: Vec<Option<Terms>> = (0..geo.layer_count())
        .into_par_iter()
        .map(|k| {
            wanted[k].then(|| {
                (
                    geo.correlate(k, &residual),
                    weights.map(|w| geo.correlate_squared(k, w)),
                )
            })
        })
        .collect();
    free.iter()
        .map(|&(k, c)| {
            let delta = if layers[k].blocker[c] { 1.0 } else { -1.0 };
            let (gk, sk) = g[k]
                .as_ref()
                .expect("correlated every layer with free cells");
            let sq = sk.as_ref().map_or(geo.footprint_sq(k)[c], |s| s[c]);
            -2.0 * delta * gk[c] / nl + sq / (nl * nl)
        })
        .collect()
}

/// Squared error of the fractional potential given open-ray sums.
pub fn fractional_energy(geo: &Geometry, open: &[u32], target: &[f64]) -> f64 {
    let nl = (geo.layer_count() * geo.lights) as f64;
    target
        .iter()
        .zip(open)
        .map(|(t, &s)| {
            let d = t - s as f64 / nl;
            d * d
        })
        .sum()
}

/// Apply the open-ray change of flipping `cell` of layer k, whose new state is `blocker`.
fn apply_flip(geo: &Geometry, open: &mut [u32], k: usize, cell: usize, blocker: bool) {
    geo.for_each_footprint(k, cell, |p, n| {
        open[p] = if blocker { open[p] - n } else { open[p] + n };
    });
}

/// Uniform in (0, 1), never 0 (for logarithms).
fn open_unit(rng: &mut Rng) -> f64 {
    ((rng.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
}

/// Run Algorithm 1 on `problem`. Reports a [`Step`] after the start and after every iteration.
pub fn optimize(
    problem: &Problem,
    options: &PaperOptions,
    control: &Control,
    on_step: &mut dyn FnMut(&Step),
) -> Outcome {
    let start = Instant::now();
    let scene = &problem.scene;
    let [w, h] = scene.screen.pixels;
    let target = &problem.target;
    let out_of_time = || {
        control.stop.load(Ordering::Relaxed)
            || control.time_limit.is_some_and(|t| start.elapsed() >= t)
    };
    // The geometry and the engine are each about a render at full size: the clock is read
    // after each, so a limit shorter than them costs at most one of them, and the start layers
    // are returned (the best design so far) with no step logged.
    let geo = Geometry::new(scene);
    let unstarted = || Outcome {
        layers: problem.init.clone(),
        history: Vec::new(),
        iterations: 0,
        seconds: start.elapsed().as_secs_f64(),
        stopped_early: true,
        proxy: None,
    };
    if out_of_time() {
        return unstarted();
    }
    let mut layers = problem.init.clone();

    let free: Vec<(usize, usize)> = layers
        .iter()
        .enumerate()
        .filter(|(k, _)| !problem.fixed[*k])
        .flat_map(|(k, g)| (0..g.blocker.len()).map(move |c| (k, c)))
        .collect();
    let mut batch = if free.is_empty() {
        0
    } else {
        ((options.batch_fraction * free.len() as f64).round() as usize).max(1)
    };
    let mut k_pixels = (options.pixel_fraction * (w * h) as f64).round() as usize;
    let patch = options
        .patch
        .unwrap_or_else(|| importance::patch_size(w, h));

    let mut open = geo.open_sum(&layers);
    let mut engine = Engine::new(scene, layers.clone(), target.clone(), None);
    if out_of_time() {
        return unstarted();
    }
    let mut physical = engine.brightness();
    let mut e_frac = fractional_energy(&geo, &open, target);
    let mut e_phys = metrics::energy(&physical, target);
    let energy_of = |frac: f64, phys: f64| match options.accept {
        Accept::Physical => phys,
        Accept::Fractional => frac,
    };
    let psnr_of = |e: f64| metrics_psnr_from_energy(e, w * h);

    let mut history = Vec::new();
    let mut log = |s: Step, history: &mut Vec<Step>| {
        on_step(&s);
        history.push(s);
    };
    log(
        Step {
            iteration: 0,
            seconds: start.elapsed().as_secs_f64(),
            batch,
            energy: energy_of(e_frac, e_phys),
            psnr_db: psnr_of(e_phys),
            temperature: None,
            acceptance: None,
        },
        &mut history,
    );

    let mut rng = Rng::new(control.seed);
    let mut iteration = 0usize;
    let mut stopped_early = false;
    let should_stop = out_of_time;
    let mut log_q = vec![0.0f64; free.len()];
    let mut keys = vec![0.0f64; free.len()];
    let mut order: Vec<usize> = (0..free.len()).collect();
    let mut rejections = 0usize;
    let mut pixel_weights: Option<Vec<f64>>;

    'outer: while batch > 0 {
        // Bottom-up phase (lines 2–4): pixel importance, K significant pixels, their gateways.
        log_q.fill(0.0);
        pixel_weights = None;
        if options.bottom_up && k_pixels > 0 {
            let image: Vec<f64> = match options.accept {
                Accept::Physical => physical.clone(),
                Accept::Fractional => {
                    let nl = (geo.layer_count() * geo.lights) as f64;
                    open.iter().map(|&s| s as f64 / nl).collect()
                }
            };
            let d = importance::patch_errors(&image, target, w, h, patch);
            let q = importance::pixel_importance(&d, problem.user_importance.as_deref());
            let top = importance::most_significant(&q, k_pixels);
            let per_layer: Vec<Option<Vec<f64>>> = (0..layers.len())
                .into_par_iter()
                .map(|k| {
                    if problem.fixed[k] {
                        return None;
                    }
                    // log q̂ = Σ log q(k) over the gateways the cell lies in (a product).
                    let mut acc = vec![0.0f64; layers[k].blocker.len()];
                    for &p in &top {
                        let lq = q[p].ln();
                        geo.for_each_gateway(k, p, |c| acc[c] += lq);
                    }
                    Some(acc)
                })
                .collect();
            for (n, &(k, c)) in free.iter().enumerate() {
                log_q[n] = per_layer[k].as_ref().map_or(0.0, |a| a[c]);
            }
            let mut wts = vec![1.0f64; w * h];
            for &p in &top {
                wts[p] = q[p];
            }
            pixel_weights = Some(wts);
        }

        // Top-down phase (lines 5–17).
        loop {
            if should_stop() {
                stopped_early = true;
                break 'outer;
            }
            iteration += 1;
            let weights = match options.weighting {
                Weighting::Energy => pixel_weights.as_deref(),
                _ => None,
            };
            let de = weighted_delta_energy(&geo, &layers, &open, target, &free, weights);
            let min = de.iter().cloned().fold(f64::INFINITY, f64::min);
            let merit: Vec<f64> = match options.weighting {
                Weighting::Merit => de
                    .iter()
                    .zip(&log_q)
                    .map(|(e, lq)| {
                        let b = e - min;
                        if b <= 0.0 { 0.0 } else { b * lq.exp() }
                    })
                    .collect(),
                Weighting::Probability | Weighting::Energy => de.iter().map(|e| e - min).collect(),
            };
            let sigma = options.sigma * merit_scale(&merit, batch);
            for (n, key) in keys.iter_mut().enumerate() {
                // Gumbel-top-B: the B largest of log-weight + Gumbel noise are a draw of B
                // items without replacement with probabilities ∝ weight (Eq. 4).
                let gumbel = -(-open_unit(&mut rng).ln()).ln();
                let log_w = match options.weighting {
                    Weighting::Merit | Weighting::Energy => -merit[n] / sigma,
                    Weighting::Probability => log_q[n] - merit[n] / sigma,
                };
                *key = if log_w.is_nan() {
                    f64::NEG_INFINITY
                } else {
                    log_w + gumbel
                };
            }
            let take = batch.min(free.len());
            let cmp = |a: &usize, b: &usize| keys[*b].total_cmp(&keys[*a]).then(a.cmp(b));
            if take < order.len() {
                order.select_nth_unstable_by(take - 1, cmp);
            }
            let mut chosen: Vec<usize> = order[..take].to_vec();
            chosen.sort_unstable();

            let mut cand_open = open.clone();
            for &n in &chosen {
                let (k, c) = free[n];
                layers[k].flip(c);
                apply_flip(&geo, &mut cand_open, k, c, layers[k].blocker[c]);
            }
            let cand_frac = fractional_energy(&geo, &cand_open, target);
            let flipped: Vec<(usize, usize)> = chosen.iter().map(|&n| free[n]).collect();
            let (cand_phys_img, cand_phys) = match options.accept {
                Accept::Physical => {
                    let img = physical_after(&mut engine, &flipped);
                    let e = metrics::energy(&img, target);
                    (Some(img), e)
                }
                Accept::Fractional => (None, f64::NAN),
            };
            let accepted = match options.accept {
                Accept::Physical => cand_phys < e_phys,
                Accept::Fractional => cand_frac < e_frac,
            };
            if accepted {
                open = cand_open;
                e_frac = cand_frac;
                physical = match cand_phys_img {
                    Some(img) => img,
                    None => physical_after(&mut engine, &flipped),
                };
                e_phys = metrics::energy(&physical, target);
                rejections = 0;
            } else {
                rejections += 1;
                for &(k, c) in &flipped {
                    layers[k].flip(c);
                }
                if cand_phys_img.is_some() {
                    // Put the cache back in step with the restored layers.
                    physical_after(&mut engine, &flipped);
                }
            }
            log(
                Step {
                    iteration,
                    seconds: start.elapsed().as_secs_f64(),
                    batch: take,
                    energy: energy_of(e_frac, e_phys),
                    psnr_db: psnr_of(e_phys),
                    temperature: None,
                    acceptance: None,
                },
                &mut history,
            );
            if !accepted && rejections >= options.patience.max(1) {
                rejections = 0;
                batch /= 2;
                k_pixels /= 2;
                break;
            }
        }
    }
    // Only improvements are kept, so the current state is the best one by the acceptance
    // energy (with fractional acceptance that need not be the best physical one seen).
    Outcome {
        layers,
        history,
        iterations: iteration,
        seconds: start.elapsed().as_secs_f64(),
        stopped_early,
        proxy: None,
    }
}

/// The physical brightness after the cells `flipped` have flipped in `layers` (the engine
/// flips its own copy of them and recomputes only their footprints).
fn physical_after(engine: &mut Engine, flipped: &[(usize, usize)]) -> Vec<f64> {
    engine.apply(flipped);
    engine.brightness()
}

/// PSNR (peak 1) from a squared-error sum over `n` pixels, as [`metrics::psnr`] computes it.
fn metrics_psnr_from_energy(energy: f64, n: usize) -> f64 {
    let mse = energy / n.max(1) as f64;
    if mse <= 1e-10 {
        99.0
    } else {
        (10.0 * (1.0 / mse).log10()).min(99.0)
    }
}

/// The temperature's unit: the merit of the B-th best cell, or failing that the smallest
/// positive merit, or 1 when every merit is zero.
fn merit_scale(merit: &[f64], batch: usize) -> f64 {
    let mut finite: Vec<f64> = merit.iter().cloned().filter(|m| m.is_finite()).collect();
    if finite.is_empty() {
        return 1.0;
    }
    let at = batch.clamp(1, finite.len()) - 1;
    finite.select_nth_unstable_by(at, f64::total_cmp);
    let v = finite[at];
    if v > 0.0 {
        return v;
    }
    let smallest = merit
        .iter()
        .cloned()
        .filter(|m| m.is_finite() && *m > 0.0)
        .fold(f64::INFINITY, f64::min);
    if smallest.is_finite() { smallest } else { 1.0 }
}

#[cfg(test)]
mod tests;
