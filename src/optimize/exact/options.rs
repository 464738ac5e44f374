//! The exact optimiser's options: the effort levels and every tuning knob, with their defaults.

/// How much work the exact optimiser spends past the first local minimum of single flips.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Effort {
    /// The method before annealing scaled: greedy descents, annealing only on levels of at
    /// most `anneal_max_cells` free cells (today's speed).
    Fast,
    /// Every level annealed on a schedule counted in sweeps (a finest level the work budget
    /// leaves out gets `fine_sweeps` of its own), recounts screened: what a user waits for.
    /// No swap moves (they cost 2.5× for +0.035 dB on `paper-fig10`).
    #[default]
    Default,
    /// `Default` with more finest-level sweeps and swap moves, then the finest level reheated
    /// from its best design until the time limit (or `reheats` times without one).
    Best,
}

/// Tuning of the exact optimiser. `Default` gives the project's default behaviour; `fast()`,
/// `best()` the other effort levels.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactOptions {
    /// Batch fraction of the first iteration (expected share of the improving cells flipped).
    pub initial_fraction: f64,
    /// Smallest batch fraction tried before falling back to the single best flip.
    pub min_fraction: f64,
    /// Stop after this many iterations (None: run to a local minimum or the time limit).
    pub max_iterations: Option<usize>,
    /// Least seconds between two reported steps (the first and last are always reported).
    pub report_interval: f64,
    /// A descent ends when a sweep lowers the energy by less than this fraction of it (0: only
    /// at a true local minimum, where no single flip improves).
    pub tolerance: f64,
    /// `Fast`: annealing sweeps after the first local minimum (0: none).
    pub anneal_sweeps: usize,
    /// `Fast`: anneal only levels with at most this many free cells.
    pub anneal_max_cells: usize,
    /// Solve a half-resolution problem first and start from its upsampled layers.
    pub coarse_to_fine: bool,
    /// Coarsen only while every layer keeps at least this many cells per axis.
    pub min_coarse_cells: usize,
    /// `Fast`: starting temperature of the annealing, as a multiple of the median positive ΔE
    /// at the first local minimum.
    pub anneal_temperature: f64,
    /// What the time past the first local minimum goes to.
    pub effort: Effort,
    /// `Default`/`Best`: annealing work per level, in cell visits × screen pixels (a visit's
    /// ray count grows with the screen): a level of n free cells and p pixels gets
    /// `level_work / (n·p)` Metropolis sweeps, none when that is under `min_sweeps`, at most
    /// `max_sweeps`. Coarse levels, whose sweeps cost a sixteenth of the next finer one's,
    /// anneal; the schedule is counted in sweeps, never seconds, so it is the same on any
    /// machine.
    pub level_work: f64,
    /// A level anneals only when its share of `level_work` gives at least this many sweeps.
    pub min_sweeps: usize,
    /// Most annealing sweeps of a level.
    pub max_sweeps: usize,
    /// `Best`: Metropolis sweeps of each reheat of the finest level.
    pub reheat_sweeps: usize,
    /// `Default`/`Best`: the mean Metropolis acceptance of the level's uphill flips at the
    /// start temperature (which is solved for from the level's ΔE at its local minimum).
    pub start_acceptance: f64,
    /// `Default`/`Best`: the last sweep's temperature as a fraction of the first (geometric
    /// cooling in between).
    pub cool_to: f64,
    /// `Default`/`Best`: visit cells grouped by footprint class so that parallel ray counts
    /// stay valid ([`colour`]).
    pub colour: bool,
    /// Try swap moves after the toggles of a level converge (on for `Best`: on `small` they
    /// gained 0.01–0.04 dB for about a third more time, on `paper-fig10` 0.035 dB for 2.5×
    /// the time, so `Default` leaves them out).
    pub swaps: bool,
    /// `Best` without a time limit: reheats of the finest level.
    pub reheats: usize,
    /// `Default`/`Best` with a time limit: a coarse level's annealing starts no sweep past
    /// this share of the limit (without a limit the schedule is the sweeps alone).
    pub coarse_share: f64,
    /// `Default`/`Best`: Metropolis sweeps of the finest level when `level_work` gives it
    /// fewer than `min_sweeps` (0: none), from the start acceptance `fine_acceptance`.
    pub fine_sweeps: usize,
    /// `Default`/`Best`: start acceptance of the finest level's `fine_sweeps`.
    pub fine_acceptance: f64,
    /// `Default`/`Best`: screened sweeps (0: off). A cell whose cached ΔE is stale is not
    /// recounted while its last count exceeded `screen` × the level's median uphill ΔE (plus
    /// 7 τ in a Metropolis sweep); a descent ends only after a full sweep.
    pub screen: f64,
    /// `Default`/`Best`, finest level: restarts after the level's search (0: none). Each
    /// flips `restart_fraction` of the free cells of the best design, drawn by the seed, and
    /// descends again; the better design is kept.
    pub restarts: usize,
    /// Share of the free cells a restart flips.
    pub restart_fraction: f64,
    /// `Default`/`Best`: cluster moves, tried where swaps are: a cell flipped together with a
    /// partner (right, lower, or the cell below on the ray from the centre of the lights) of
    /// the *same* state, evaluated exactly as two dependent flips; with `swaps` off only these.
    pub clusters: bool,
    /// A coarse level of a problem with more lights than this gets its light grid halved per
    /// axis (the gray optimiser's `halve_lights`; at least 8 a side are kept): a coarse level
    /// only finds the finer level's start, and at 512² pixels and 128² lights (16 times the
    /// ray work of `paper-fig10`) the coarse levels under all the lights used the whole of a
    /// 400 s limit before the finest level was reached (`docs/optimisers.md`). 4 096 (64²)
    /// leaves every preset as it was.
    pub coarse_max_lights: usize,
    /// Coarse-to-fine in the light sampling (docs/lights.md, "The sampling proxy"): a scene
    /// whose light model samples each emitter more finely than `proxy_samples` per axis is
    /// searched (every level, annealing included) on a proxy of itself with `proxy_samples`,
    /// then finished on its own model from the proxy's design: exact single flips to a local
    /// minimum, `finish_sweeps` Metropolis sweeps before it, and what the effort adds there
    /// (swaps, `Best`'s reheats). 0: off, every level on the scene's own model.
    pub proxy_samples: usize,
    /// With a proxy and a time limit: the share of the limit the proxy's search may use; the
    /// rest is left to the finish (which may also use what the proxy did not). Clamped to
    /// 0–1; not finite: [`DEFAULT_PROXY_SHARE`]. The finish does not start when the whole
    /// limit is spent or the scene's engine, predicted from the proxy's last build, would not
    /// be built before it: the run returns the proxy's design, `stopped_early`. A finish that
    /// runs decides `stopped_early` alone: a proxy cut by its share and a finish that
    /// converged (a local minimum of the scene's own model) is not stopped early.
    pub proxy_share: f64,
    /// Metropolis sweeps of the finish on the scene's own model (from `fine_acceptance`).
    pub finish_sweeps: usize,
}

/// The default [`ExactOptions::proxy_share`].
pub const DEFAULT_PROXY_SHARE: f64 = 0.75;

impl ExactOptions {
    /// [`Self::proxy_share`] as used: in 0–1, [`DEFAULT_PROXY_SHARE`] when not finite.
    pub fn proxy_share(&self) -> f64 {
        if self.proxy_share.is_finite() {
            self.proxy_share.clamp(0.0, 1.0)
        } else {
            DEFAULT_PROXY_SHARE
        }
    }
}

impl Default for ExactOptions {
    fn default() -> Self {
        ExactOptions {
            initial_fraction: 0.1,
            min_fraction: 1e-4,
            max_iterations: None,
            report_interval: 0.05,
            tolerance: 1e-4,
            anneal_sweeps: 60,
            anneal_temperature: 0.3,
            anneal_max_cells: 4096,
            coarse_to_fine: true,
            min_coarse_cells: 24,
            effort: Effort::Default,
            level_work: 8e8,
            min_sweeps: 8,
            max_sweeps: 200,
            reheat_sweeps: 8,
            start_acceptance: 0.3,
            cool_to: 0.05,
            swaps: false,
            colour: true,
            reheats: 4,
            coarse_share: 0.1,
            fine_sweeps: 20,
            fine_acceptance: 0.1,
            screen: 0.3,
            restarts: 0,
            restart_fraction: 0.01,
            clusters: false,
            coarse_max_lights: 4096,
            proxy_samples: 2,
            proxy_share: DEFAULT_PROXY_SHARE,
            finish_sweeps: 0,
        }
    }
}

impl ExactOptions {
    /// The options of an effort level.
    pub fn of(effort: Effort) -> ExactOptions {
        ExactOptions {
            effort,
            swaps: effort == Effort::Best,
            fine_sweeps: if effort == Effort::Best { 60 } else { 20 },
            ..ExactOptions::default()
        }
    }
}
