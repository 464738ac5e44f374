//! Optimisers: choose blocker/portal states so the physical shadow matches the target.
//!
//! - [`paper`]: the published stochastic algorithm (§4.1–4.2, Algorithm 1), the baseline.
//! - [`exact`]: the default, driven by the exact change of the physical error.
//! - [`gray`]: gray film layers, every cell's transmittance in [τ_min, 1], by exact gradients.
//! - [`importance`]: pixel importance (patch errors, user masks, edges) and gateways.
//!
//! Optimisers do no I/O: they take a [`Problem`] and a [`Control`], report each step through a
//! callback, and return an [`Outcome`].

mod coarse;
pub mod exact;
pub mod gray;
pub mod importance;
pub mod lighting;
pub mod paper;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use crate::grid::LayerGrid;
use crate::scene::Scene;

/// What to optimise.
#[derive(Debug, Clone)]
pub struct Problem {
    pub scene: Scene,
    /// Target brightness per screen pixel in [0, 1].
    pub target: Vec<f64>,
    /// User importance u(k) ≥ 1 per pixel (from a mask and/or edges), if any.
    pub user_importance: Option<Vec<f64>>,
    /// Starting layers, one per scene layer (all portals unless given).
    pub init: Vec<LayerGrid>,
    /// `fixed[k]`: layer k stays exactly as in `init`.
    pub fixed: Vec<bool>,
}

/// How long to run and how to stop.
#[derive(Debug, Clone)]
pub struct Control {
    pub seed: u64,
    /// Stop cleanly after this long, keeping the best design so far.
    pub time_limit: Option<Duration>,
    /// Set from outside (Ctrl-C) to stop cleanly, keeping the best design so far.
    pub stop: Arc<AtomicBool>,
}

impl Control {
    /// Run `f` under this control with `cap` as a hard stop: after `cap` the stop flag `f`
    /// sees is set, as Ctrl-C sets it (the optimiser keeps its best design), while
    /// `time_limit` is left as it is. The optimisers pace their levels by `time_limit`, so a
    /// cap given as a time limit would make a run depend on the machine's speed even when it
    /// ends well inside the cap; as a stop it only cuts a run that reaches it. Ctrl-C on this
    /// control still stops `f` (within a few milliseconds).
    pub fn capped<T>(&self, cap: Option<Duration>, f: impl FnOnce(&Control) -> T) -> T {
        use std::sync::atomic::Ordering::Relaxed;
        /// Ends the watcher however `f` ends: a panic in `f` must not leave the scope waiting.
        struct Done<'a>(&'a AtomicBool);
        impl Drop for Done<'_> {
            fn drop(&mut self) {
                self.0.store(true, Relaxed);
            }
        }
        let Some(cap) = cap else {
            return f(self);
        };
        let start = std::time::Instant::now();
        let stop = Arc::new(AtomicBool::new(self.stop.load(Relaxed)));
        let capped = Control {
            stop: stop.clone(),
            ..self.clone()
        };
        let done = AtomicBool::new(false);
        std::thread::scope(|s| {
            s.spawn(|| {
                while !done.load(Relaxed) {
                    if self.stop.load(Relaxed) || start.elapsed() >= cap {
                        stop.store(true, Relaxed);
                    }
                    std::thread::sleep(Duration::from_millis(5));
                }
            });
            let _done = Done(&done);
            f(&capped)
        })
    }
}

/// One row of the convergence log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub iteration: usize,
    pub seconds: f64,
    pub batch: usize,
    /// The energy the method minimises (its own model).
    pub energy: f64,
    /// PSNR of the physical image against the target.
    pub psnr_db: f64,
    /// Temperature of the sweep this row follows (0: greedy); None for methods without one.
    pub temperature: Option<f64>,
    /// Share of the moves that sweep tried that were made; None for methods without sweeps.
    pub acceptance: Option<f64>,
}

/// What an optimiser returns.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub layers: Vec<LayerGrid>,
    pub history: Vec<Step>,
    pub iterations: usize,
    pub seconds: f64,
    /// True when the time limit or a stop request ended the run before convergence.
    pub stopped_early: bool,
    /// The exact method's sampling proxy, when the run searched one.
    pub proxy: Option<ProxyRun>,
}

/// A run searched on a sampling proxy (`exact::ExactOptions::proxy_samples`) before the
/// hand-over to the scene's own model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProxyRun {
    /// The proxy's samples per emitter axis.
    pub samples: usize,
    /// How many rows of the history, from the first, are of the proxy's model.
    pub rows: usize,
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::Ordering::Relaxed;
    use std::time::Instant;

    use super::*;

    use crate::testkit::control;

    /// Spin until the stop flag `f` sees is set, at most `most`; the time it took.
    fn until_stopped(c: &Control, most: Duration) -> Duration {
        let start = Instant::now();
        while !c.stop.load(Relaxed) && start.elapsed() < most {
            std::thread::sleep(Duration::from_millis(1));
        }
        start.elapsed()
    }

    #[test]
    fn a_cap_stops_without_becoming_a_time_limit() {
        for seconds in [None, Some(7.0)] {
            let c = control(1, seconds);
            let limit = seconds.map(Duration::from_secs_f64);
            // The time limit the optimiser paces itself by is the control's own, cap or not.
            assert_eq!(
                c.capped(Some(Duration::from_secs(100)), |c| c.time_limit),
                limit
            );
            // The cap sets the stop `f` sees, and not the caller's flag.
            let start = Instant::now();
            c.capped(Some(Duration::from_millis(30)), |c| {
                until_stopped(c, Duration::from_secs(5))
            });
            let took = start.elapsed();
            assert!(took >= Duration::from_millis(30) && took < Duration::from_secs(5));
            assert!(!c.stop.load(Relaxed), "the caller's stop flag stays clear");
        }
    }

    #[test]
    fn without_a_cap_f_runs_under_the_control_itself_and_a_stop_reaches_a_capped_run() {
        let c = control(1, None);
        assert!(c.capped(None, |inner| Arc::ptr_eq(&inner.stop, &c.stop)));
        let stop = c.stop.clone();
        let took = c.capped(Some(Duration::from_secs(60)), |inner| {
            stop.store(true, Relaxed);
            until_stopped(inner, Duration::from_secs(5))
        });
        assert!(
            took < Duration::from_secs(5),
            "Ctrl-C on the caller stops the capped run"
        );
    }

    #[test]
    fn a_panic_in_a_capped_run_comes_out_as_a_panic() {
        let c = control(1, None);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            c.capped(Some(Duration::from_secs(60)), |_| panic!("inside"))
        }));
        assert!(
            r.is_err(),
            "the panic reaches the caller (no hang, no swallowed panic)"
        );
    }

    #[test]
    fn a_stop_set_before_a_capped_run_is_seen_at_once() {
        let c = control(1, None);
        c.stop.store(true, Relaxed);
        assert!(c.capped(Some(Duration::from_secs(60)), |inner| {
            inner.stop.load(Relaxed)
        }));
    }
}
