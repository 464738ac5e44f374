//! A command's time limit spent across its stages: the work that follows the optimiser (the
//! design's images, post-processing's engine and images) is reserved out of the limit up front,
//! so that `--time-limit` bounds the whole command, not only the optimiser's loop
//! (`docs/reliability.md`).
//!
//! What one render costs is measured, not guessed: a probe renders the scene at a quarter of
//! its pixels per axis (a sixteenth of the ray tests; the tables scale the same way) and scales
//! the time up. The probe's own cost is the "one render time" of slack the limit allows, and
//! only a sixteenth of it.

use std::time::{Duration, Instant};

use crate::grid::LayerGrid;
use crate::render::Renderer;
use crate::scene::Scene;

/// Pixels per axis of the probe: the scene's divided by this (at least 8).
const PROBE_DIVISOR: usize = 4;

/// The time limit of one command, its start and the measured cost of one full render.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Budget {
    start: Instant,
    limit: Option<Duration>,
    /// Estimated seconds of one full render of the scene (tables included); 0 without a limit.
    render: f64,
}

impl Budget {
    /// Start the clock for `limit` on `scene`; with a limit, time the probe.
    pub(crate) fn new(scene: &Scene, limit: Option<Duration>) -> Budget {
        let start = Instant::now();
        let render = if limit.is_some() { probe(scene) } else { 0.0 };
        Budget {
            start,
            limit,
            render,
        }
    }

    /// The time left after keeping `renders` full renders' worth for later work, at least a
    /// millisecond (so the stage stops at its first check); none without a limit.
    pub(crate) fn left_after(&self, renders: f64) -> Option<Duration> {
        let limit = self.limit?.as_secs_f64();
        let left = limit - self.start.elapsed().as_secs_f64() - renders * self.render;
        Some(Duration::from_secs_f64(left.max(1e-3)))
    }

    /// Whether `renders` more full renders fit in the time left (always, without a limit).
    pub(crate) fn affords(&self, renders: f64) -> bool {
        self.limit.is_none_or(|l| {
            self.start.elapsed().as_secs_f64() + renders * self.render <= l.as_secs_f64()
        })
    }
}

/// Seconds one full render of `scene` takes, from a render at a quarter of the pixels per axis
/// (of all-portal layers: a render's cost hardly depends on what the cells hold).
fn probe(scene: &Scene) -> f64 {
    let layers: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
    let [nx, ny] = scene.screen.pixels;
    let mut small = scene.clone();
    small.screen.pixels = [nx, ny].map(|v| (v / PROBE_DIVISOR).clamp(v.min(8), v));
    let [sx, sy] = small.screen.pixels;
    let t = Instant::now();
    let _ = Renderer::new(&small).physical(&layers);
    t.elapsed().as_secs_f64() * (nx * ny) as f64 / (sx * sy) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::preset;

    #[test]
    fn without_a_limit_nothing_is_probed_or_reserved() {
        let s = preset("small").unwrap();
        let b = Budget::new(&s, None);
        assert_eq!(b.render, 0.0);
        assert!(b.left_after(1e9).is_none() && b.affords(1e9));
        let b = Budget::new(&s, Some(Duration::from_secs(100)));
        assert!(b.render > 0.0);
        assert!(b.affords(1.0) && !b.affords(1e12));
        assert_eq!(b.left_after(1e12), Some(Duration::from_millis(1)));
        assert!(b.left_after(0.0).unwrap() > Duration::from_secs(99));
    }
}
