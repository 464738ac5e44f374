//! A command's time limit spent across its stages: the work that follows the optimiser (the
//! design's images, post-processing's engine and images) is reserved out of the limit up front,
//! so that `--time-limit` bounds the whole command, not only the optimiser's loop
//! (`docs/reliability.md`).
//!
//! What one render costs is measured, not guessed: a probe renders the scene at a quarter of
//! its pixels per axis and scales the time up (after an untimed warm-up at an eighth). The
//! probe is counted: the clock starts before it, and it costs about a twelfth of a render.
//!
//! Work that traces no rays (a run's export, report and commit) is estimated in seconds from
//! the scene's sizes ([`super::estimate::finish_seconds`]) and reserved as renders' worth of
//! the probe ([`Budget::renders_of`]), so every stage speaks one unit. A stop flag (Ctrl-C)
//! spends the budget at once: from then on nothing more is afforded and the stages that follow
//! take their out-of-time paths, as if the limit had passed.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::grid::LayerGrid;
use crate::render::Renderer;
use crate::scene::Scene;

/// Pixels per axis of the probe: the scene's divided by this (at least 8).
const PROBE_DIVISOR: usize = 4;

/// The time limit of one command, its start and the measured cost of one full render.
#[derive(Debug, Clone)]
pub(crate) struct Budget {
    start: Instant,
    limit: Option<Duration>,
    /// Estimated seconds of one full render of the scene (tables included); 0 without a limit.
    render: f64,
    /// Set from outside (Ctrl-C): the budget is spent.
    stop: Option<Arc<AtomicBool>>,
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
            stop: None,
        }
    }

    /// The same budget, spent as soon as `stop` is set (the command's Ctrl-C flag).
    pub(crate) fn with_stop(self, stop: Arc<AtomicBool>) -> Budget {
        Budget {
            stop: Some(stop),
            ..self
        }
    }

    /// The stop flag, if any (for a stage that looks at it while it works).
    pub(crate) fn stop_flag(&self) -> Option<&AtomicBool> {
        self.stop.as_deref()
    }

    /// Whether the stop flag is set.
    pub(crate) fn stopped(&self) -> bool {
        self.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst))
    }

    /// The time left after keeping `renders` full renders' worth for later work, at least a
    /// millisecond (so the stage stops at its first check); none without a limit (unless
    /// stopped: then the millisecond).
    pub(crate) fn left_after(&self, renders: f64) -> Option<Duration> {
        let floor = Duration::from_millis(1);
        if self.stopped() {
            return Some(floor);
        }
        let limit = self.limit?.as_secs_f64();
        let left = limit - self.start.elapsed().as_secs_f64() - renders * self.render;
        Some(Duration::from_secs_f64(left.max(1e-3)))
    }

    /// Whether `renders` more full renders fit in the time left (always, without a limit,
    /// unless stopped).
    pub(crate) fn affords(&self, renders: f64) -> bool {
        !self.stopped()
            && self.limit.is_none_or(|l| {
                self.start.elapsed().as_secs_f64() + renders * self.render <= l.as_secs_f64()
            })
    }

    /// Whether `renders` full renders take at most `share` of the limit (always without a
    /// limit, never when stopped): whether optional work is worth planning for at all.
    pub(crate) fn within_share(&self, renders: f64, share: f64) -> bool {
        !self.stopped()
            && self
                .limit
                .is_none_or(|l| renders * self.render <= share * l.as_secs_f64())
    }

    /// Seconds that `renders` full renders are estimated to take (0 without a limit).
    pub(crate) fn seconds_of(&self, renders: f64) -> f64 {
        renders * self.render
    }

    /// Seconds since the budget started.
    pub(crate) fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// The limit in seconds, if any.
    pub(crate) fn limit_seconds(&self) -> Option<f64> {
        self.limit.map(|l| l.as_secs_f64())
    }

    /// The warning of a run whose limit is below its fixed part — the work no limit can
    /// shorten, `fixed` seconds from now, made of `parts` — with the figure on this machine at
    /// this moment; `optimiser` says what the optimiser then does. None without a limit or
    /// when the limit is above it.
    /// `of` names what the limit bounds ("run", "command").
    pub(crate) fn fixed_part_warning(
        &self,
        of: &str,
        fixed: f64,
        parts: &str,
        optimiser: &str,
    ) -> Option<String> {
        let limit = self.limit_seconds()?;
        let fixed = self.elapsed() + fixed;
        (fixed > limit).then(|| {
            format!(
                "--time-limit {limit} s is below this {of}'s fixed part, about {fixed:.2} s on \
                 this machine now ({parts}): {optimiser} and the {of} takes about that long"
            )
        })
    }

    /// `seconds` of work that traces no rays as renders' worth of this budget (0 without a
    /// limit: nothing is reserved then).
    pub(crate) fn renders_of(&self, seconds: f64) -> f64 {
        if self.render > 0.0 {
            seconds / self.render
        } else {
            0.0
        }
    }
}

/// Seconds one full render of `scene` takes, from a render at a quarter of the pixels per axis
/// (of all-portal layers: a render's cost hardly depends on what the cells hold) scaled by the
/// pixel ratio. That counts a render's fixed part (tables, threads) sixteen times, an
/// overestimate on purpose: a low estimate would let a stage overrun the limit, a high one
/// only stops it early. (A line fitted through two probe sizes was tried: on a loaded
/// machine it fell to a tenth of the render.) A first, untimed render at an eighth of the
/// pixels starts the thread pool, which otherwise counted sixteen times as well.
fn probe(scene: &Scene) -> f64 {
    let layers: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
    let [nx, ny] = scene.screen.pixels;
    // Seconds of one probe at `divisor`, and the pixel ratio that scales it to the render.
    let at = |divisor: usize| {
        let mut small = scene.clone();
        small.screen.pixels = [nx, ny].map(|v| (v / divisor).clamp(v.min(8), v));
        let [sx, sy] = small.screen.pixels;
        let t = Instant::now();
        let _ = Renderer::new(&small).physical(&layers);
        (
            t.elapsed().as_secs_f64(),
            (nx * ny) as f64 / (sx * sy) as f64,
        )
    };
    let _ = at(2 * PROBE_DIVISOR);
    let (mut seconds, ratio) = at(PROBE_DIVISOR);
    // A probe of a few ms is at the mercy of one time slice of a loaded machine (a 10 ms
    // slice would make it reserve many times too much): such a cheap one is taken twice more
    // and the fastest kept.
    if seconds < CHEAP_PROBE {
        for _ in 0..2 {
            seconds = seconds.min(at(PROBE_DIVISOR).0);
        }
    }
    seconds * ratio
}

/// Seconds under which a probe is repeated ([`probe`]).
const CHEAP_PROBE: f64 = 0.01;

#[cfg(test)]
impl Budget {
    /// A budget of `limit` seconds started now, with one render costing `render` seconds (no
    /// probe): the arithmetic alone, for tests.
    pub(crate) fn fixed(limit: Option<f64>, render: f64) -> Budget {
        Budget {
            start: Instant::now(),
            limit: limit.map(Duration::from_secs_f64),
            render,
            stop: None,
        }
    }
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

    #[test]
    fn the_time_left_is_the_limit_less_the_elapsed_and_the_reserved_renders() {
        // 100 s, 2 s a render: keeping 10 renders leaves 80 s (less the few µs elapsed).
        let b = Budget::fixed(Some(100.0), 2.0);
        let left = b.left_after(10.0).unwrap().as_secs_f64();
        assert!(left <= 80.0 && left > 79.9, "{left}");
        assert!(b.affords(49.9) && !b.affords(50.0));
        // Reserving more than the limit leaves the 1 ms floor: the stage stops at its first
        // look at the clock instead of getting no limit at all.
        assert_eq!(b.left_after(51.0), Some(Duration::from_millis(1)));
        // Renders that cost nothing always fit a limit not yet reached.
        let free = Budget::fixed(Some(1.0), 0.0);
        assert!(free.affords(1e9));
        // No limit: nothing reserved, everything affordable whatever a render costs.
        let none = Budget::fixed(None, 5.0);
        assert!(none.left_after(1e9).is_none() && none.affords(1e9));
    }

    #[test]
    fn a_spent_limit_affords_nothing_but_free_work() {
        let b = Budget::fixed(Some(1e-6), 1.0);
        std::thread::sleep(Duration::from_millis(2));
        assert!(!b.affords(0.0) && !b.affords(1.0));
        assert_eq!(b.left_after(0.0), Some(Duration::from_millis(1)));
    }

    #[test]
    fn a_stop_spends_the_budget_with_or_without_a_limit() {
        let stop = Arc::new(AtomicBool::new(false));
        for limit in [None, Some(100.0)] {
            let b = Budget::fixed(limit, 1.0).with_stop(stop.clone());
            stop.store(false, Ordering::SeqCst);
            assert!(b.affords(1.0) && !b.stopped());
            stop.store(true, Ordering::SeqCst);
            assert!(b.stopped() && !b.affords(0.0), "{limit:?}");
            assert_eq!(b.left_after(0.0), Some(Duration::from_millis(1)));
        }
        // A share of the limit: 4 renders of 1 s are a quarter of 16 s, not of 15 s.
        assert!(Budget::fixed(Some(16.0), 1.0).within_share(4.0, 0.25));
        assert!(!Budget::fixed(Some(15.0), 1.0).within_share(4.0, 0.25));
        assert!(Budget::fixed(None, 1.0).within_share(1e9, 0.25));
        // Seconds as renders: 0.5 s at 0.25 s a render is two; nothing without a limit.
        assert_eq!(Budget::fixed(Some(1.0), 0.25).renders_of(0.5), 2.0);
        assert_eq!(Budget::fixed(None, 0.0).renders_of(0.5), 0.0);
    }

    #[test]
    fn renders_are_turned_into_seconds_and_the_limit_read_back() {
        let b = Budget::fixed(Some(10.0), 0.5);
        assert_eq!(b.seconds_of(3.0), 1.5);
        assert_eq!(b.limit_seconds(), Some(10.0));
        assert!(b.elapsed() < 1.0);
        let none = Budget::fixed(None, 0.0);
        assert_eq!((none.seconds_of(3.0), none.limit_seconds()), (0.0, None));
    }

    #[test]
    fn the_probe_costs_a_small_part_of_the_render_it_estimates() {
        // paper-fig10 at 2x: the probe renders 1/64 + 1/16 of the pixels.
        let mut s = preset("paper-fig10").unwrap();
        s.screen.pixels = [512, 512];
        let t = Instant::now();
        let b = Budget::new(&s, Some(Duration::from_secs(100)));
        let probe = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let layers: Vec<LayerGrid> = s.layers.iter().map(LayerGrid::open_for).collect();
        let _ = Renderer::new(&s).physical(&layers);
        let render = t.elapsed().as_secs_f64();
        // Loose on purpose (a shared machine): the estimate not far below the render it stands
        // for (it counts the fixed part 16 times, so it is rather above), the probe under a
        // render or two.
        assert!(
            b.render > render / 3.0 && b.render < 32.0 * render,
            "{} vs {render}",
            b.render
        );
        assert!(
            probe < 2.0 * render + 0.05,
            "probe {probe} s, render {render} s"
        );
    }
}
