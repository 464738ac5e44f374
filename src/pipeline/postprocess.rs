//! The post-process stage: a design made fabrication-ready (§4.3) with its [`PostReport`], and
//! the report's text summary.

use std::time::{Duration, Instant};

use crate::atomic::FileSet;
use crate::design::{Design, DesignImages};
use crate::postprocess::{self, PostError, PostOptions, PostReport, StepQuality};
use crate::render::{Engine, Renderer, Shadow};

use super::budget::Budget;
use super::optimize::{image_renders, planned_images};

/// A post-processed design.
#[derive(Debug, Clone)]
pub struct PostProcessed {
    pub design: Design,
    pub report: PostReport,
    /// The design's pictures and metrics (one render).
    pub images: DesignImages,
    /// The physical shadow `images` were made from (the export reuses it).
    pub shadow: Shadow,
}

impl PostProcessed {
    /// The design folder plus `postprocess.json`.
    pub fn files(&self) -> FileSet {
        let mut files = self.design.files_with(&self.images);
        files.add("postprocess.json", self.report.to_json().into_bytes());
        files
    }
}

/// Fill indecisive cells and make every layer one piece with its frame.
pub fn postprocess(design: &Design, options: &PostOptions) -> Result<PostProcessed, PostError> {
    postprocess_within(design, options, None)
}

/// [`postprocess`] within `time_limit` for the whole stage: the search stops in time for the
/// design's images (measured by a probe, [`Budget`]), removing the floating pieces it has not
/// reached, so the design is still one piece per layer; the cumulative and ideal images are
/// left out when they do not fit.
pub fn postprocess_within(
    design: &Design,
    options: &PostOptions,
    time_limit: Option<Duration>,
) -> Result<PostProcessed, PostError> {
    postprocess_warned(design, options, time_limit, &mut |_| {})
}

/// [`postprocess_within`], telling `on_warning` before the search starts when the time limit
/// is below the stage's fixed part (the probe, post-processing's engine and indecisive test,
/// its wind-down, the design's shadow and the commit, with the figure on this machine now):
/// the floating pieces are then removed without a search and the stage takes about that long.
pub fn postprocess_warned(
    design: &Design,
    options: &PostOptions,
    time_limit: Option<Duration>,
    on_warning: &mut dyn FnMut(&str),
) -> Result<PostProcessed, PostError> {
    options.check()?;
    let budget = Budget::new(&design.scene, time_limit);
    // The command commits the design folder after this: its file syncs are reserved too.
    let seconds = super::estimate::design_commit_seconds();
    let commit = budget.renders_of(seconds);
    // The engine and indecisive test (about two renders), the wind-down and the shadow.
    let fixed = 2.0 + crate::postprocess::WIND_DOWN_RENDERS + 1.0;
    if let Some(w) = budget.fixed_part_warning(
        "command",
        budget.seconds_of(fixed) + seconds,
        "post-processing's engine, its wind-down, the design's shadow and the commit",
        "floating pieces are removed without a search",
    ) {
        on_warning(&w);
    }
    postprocess_with(design, options, &budget, commit)
}

/// Post-process within `budget` (shared with the stages before it in a run), keeping `later`
/// renders' worth of time for the stages after it.
pub(crate) fn postprocess_with(
    design: &Design,
    options: &PostOptions,
    budget: &Budget,
    later: f64,
) -> Result<PostProcessed, PostError> {
    let planned = planned_images(budget, &design.scene).1;
    postprocess_on(design, options, budget, later, None, planned)
}

/// [`postprocess_with`] on `engine`, post-processing's engine already built for `design` (a
/// run builds it once for the optimised design's images and this stage). The images are
/// rendered afresh when the budget affords them (the same bytes as without a limit); when it
/// does not, they come from the engine's final image, so the stage does not render again.
/// `planned`: whether the cumulative and ideal images are planned for (reserved) at all; when
/// not, nothing is reserved for the images and they come from the engine's image.
pub(crate) fn postprocess_on(
    design: &Design,
    options: &PostOptions,
    budget: &Budget,
    later: f64,
    engine: Option<Engine>,
    planned: bool,
) -> Result<PostProcessed, PostError> {
    let images = if planned {
        image_renders(&design.scene)
    } else {
        0.0
    };
    // The wind-down past the deadline is kept too (about a render; a run cut short nearly
    // always has one: its optimiser leaves post-processing little search time).
    let deadline = budget
        .left_after(images + postprocess::WIND_DOWN_RENDERS + later)
        .map(|d| Instant::now() + d);
    let (design, report, lit) =
        postprocess::postprocess_stoppable(design, options, deadline, budget.stop_flag(), engine)?;
    let extras = planned && budget.affords(images + later);
    let (images, shadow) = match lit {
        Some((lit, scale)) if !extras => {
            let [width, height] = design.scene.screen.pixels;
            let shadow = Shadow {
                width,
                height,
                lights: design.scene.light_count(),
                scale,
                lit,
            };
            (design.images_of(&shadow, &[], None), shadow)
        }
        _ => design.images_and_shadow(&Renderer::new(&design.scene), extras),
    };
    Ok(PostProcessed {
        design,
        report,
        images,
        shadow,
    })
}

fn line(q: &StepQuality, what: &str) -> String {
    let deferred = if q.deferred {
        " (figures after every layer: out of time, measured once)"
    } else {
        ""
    };
    format!(
        "  psnr {:6.2} dB  ssim {:.3}  {what}{deferred}\n",
        q.psnr_db, q.ssim
    )
}

/// A summary for people: per layer the cells filled, components joined (with path lengths) and
/// removed, and the physical quality after each step.
pub fn summary(r: &PostReport) -> String {
    let mut s = format!(
        "postprocess: frame {} cells, epsilon {:e}, target: {}\n",
        r.frame_width, r.epsilon, r.target
    );
    let mut steps = r.steps.iter();
    if let Some(q) = steps.next() {
        s += &line(q, "input");
    }
    for l in &r.layers {
        let name = format!("layer {} (z {})", l.layer, l.z);
        if let Some(q) = steps.next() {
            s += &line(
                q,
                &format!("{name}: {} indecisive cells filled", l.indecisive_filled),
            );
        }
        if let Some(q) = steps.next() {
            let cells: usize = l.joined.iter().map(|j| j.path_cells).sum();
            let longest = l.joined.iter().map(|j| j.path_cells).max().unwrap_or(0);
            let unsearched = match l.removed_unsearched {
                0 => String::new(),
                n => format!(
                    " ({n} without a search, the time limit or this layer's share of it being reached)"
                ),
            };
            s += &line(
                q,
                &format!(
                    "{name}: {} floating pieces: {} joined by paths ({cells} cells, longest {longest}), \
                     {} joined on the way, {} removed{unsearched}",
                    l.floating_components,
                    l.joined.len(),
                    l.merged_by_other_paths,
                    l.removed.len() + l.removed_unsearched
                ),
            );
        }
    }
    if let Some(q) = steps.next() {
        let p = &r.polish;
        s += &line(
            q,
            &format!(
                "polish ({} passes): {} blockers cleared, {} filled{}",
                p.passes,
                p.cleared,
                p.filled,
                match p.anneal_sweeps {
                    0 => String::new(),
                    n => format!(", then {n} annealing sweeps in one piece"),
                }
            ),
        );
    }
    s += &format!(
        "result: psnr {:.2} -> {:.2} dB ({:+.2} dB), ssim {:.3} -> {:.3}, {:.1} s; \
         every layer is one piece with its frame\n",
        r.before.psnr_db,
        r.after.psnr_db,
        r.after.psnr_db - r.before.psnr_db,
        r.before.ssim,
        r.after.ssim,
        r.seconds
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::preset;

    #[test]
    fn an_engine_handed_over_gives_the_same_design_report_and_images() {
        // A run out of time hands post-processing the engine it built for the optimised
        // design's shadow: the result must be the one post-processing gets on its own.
        for name in ["small", "lego-lamp"] {
            let scene = preset(name).unwrap();
            let mut d = crate::testkit::random_design(scene.clone(), 5);
            d.target = Some(vec![0.4; scene.pixel_count()]);
            let opts = PostOptions::default();
            let budget = Budget::new(&scene, None);
            let own = postprocess_with(&d, &opts, &budget, 0.0).unwrap();
            let target = d.target.clone().unwrap();
            let engine = Engine::new(&scene, d.layers.clone(), target, None);
            let given = postprocess_on(&d, &opts, &budget, 0.0, Some(engine), true).unwrap();
            assert_eq!(own.design.layers, given.design.layers, "{name}");
            assert_eq!(own.report.steps, given.report.steps, "{name}");
            assert_eq!(own.images.shadow.bytes, given.images.shadow.bytes, "{name}");
            assert_eq!(own.shadow.lit, given.shadow.lit, "{name}");
        }
    }

    #[test]
    fn out_of_time_the_images_come_from_the_engine_and_match_a_render() {
        // A spent budget: no search, the floating pieces removed, the images made from the
        // engine's image, which equals a fresh render of the returned layers up to rounding.
        let scene = preset("small").unwrap();
        let mut d = crate::testkit::random_design(scene.clone(), 9);
        d.target = Some(vec![0.4; scene.pixel_count()]);
        let budget = Budget::fixed(Some(1e-9), 1.0);
        let p = postprocess_with(&d, &PostOptions::default(), &budget, 0.0).unwrap();
        assert!(p.report.time_limit_reached);
        assert!(p.design.layers.iter().all(crate::postprocess::is_one_piece));
        assert!(p.images.cumulative.is_empty(), "no room for the extras");
        let fresh = Renderer::new(&scene).physical(&p.design.layers);
        for (a, b) in p.shadow.lit.iter().zip(&fresh.lit) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
    }
}
