//! The sampling proxy of the exact optimiser (`ExactOptions::proxy_samples`, docs/lights.md,
//! "The sampling proxy"): the stage a level's search belongs to, the proxy problem itself, and
//! whether the finish on the scene's own model can still be built within the time limit.

use super::Log;
use crate::optimize::Problem;

/// Which part of a run a level's search is: a level of a run on the scene's own model, a
/// level of the sampling proxy, or the finish on the scene's own model after the proxy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Stage {
    Whole,
    Proxy,
    Finish,
}

/// The same problem with every emitter sampled `samples` × `samples` (the sampling proxy),
/// when its light model samples more finely than that and `samples` > 0.
pub(super) fn proxy_problem(problem: &Problem, samples: usize) -> Option<Problem> {
    let mut scene = problem.scene.clone();
    let emitter = scene.light_model.as_mut()?.emitter.as_mut()?;
    if samples == 0 || emitter.samples <= samples {
        return None;
    }
    emitter.samples = samples;
    Some(Problem {
        scene: crate::scene::Scene::new(scene).ok()?,
        ..problem.clone()
    })
}

/// Whether the finish's engine, predicted from the proxy's last build (× the ratio of the
/// scene's rays to the proxy's, × 4 per level the proxy skipped), would not be built before
/// `log`'s time limit.
pub(super) fn finish_too_late(problem: &Problem, proxy: &Problem, log: &Log) -> bool {
    let Some(limit) = log.control.time_limit else {
        return false;
    };
    let samples = |p: &Problem| {
        let model = p.scene.light_model.as_ref();
        model
            .and_then(|m| m.emitter.as_ref())
            .map_or(1, |e| e.samples) as f64
    };
    let factor = (samples(problem) / samples(proxy)).powi(2) * 4f64.powi(log.build_depth as i32);
    log.start.elapsed() + log.build.mul_f64(factor) > limit
}
