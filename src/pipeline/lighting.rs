//! The optimise stage of a scene with light groups: one target picture per lighting (colour
//! where the lighting's groups are coloured) → [`optimize::lighting`] → a version-4 design.
//!
//! A lighting whose groups all emit gray light (equal R, G, B) takes a gray target, loaded as
//! the single-image path loads one (`--gamma`); a lighting with a coloured group takes a colour
//! target, decoded from sRGB to linear light per channel (a colour picture is sRGB-encoded;
//! `colour::Transfer::Srgb`) and its shadow is written sRGB-encoded.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use serde_json::{Map, Value};

use super::ConvergenceLog;
use super::Exported;
use super::budget::Budget;
use crate::colour::Transfer;
use crate::design::{Design, LightingDesign, LightingImages, LightingTarget};
use crate::imageio::{self, ImageIoError};
use crate::input::{InputError, read_picture};
use crate::optimize::lighting::{self, LightingOptions, LightingProblem};
use crate::optimize::{Control, Step};
use crate::postprocess::lighting::postprocess_lightings;
use crate::postprocess::{PostError, PostOptions, PostReport};
use crate::render::lighting::Picture;
use crate::scene::Scene;

/// The work of `work` on a scene with light groups: one engine per group
/// ([`super::estimate`] counts them).
pub fn estimate(scene: &Scene, work: super::Work) -> super::Estimate {
    super::estimate(scene, work)
}

/// Whether lighting `l` of `scene` is coloured (some group of it emits unequal R, G, B).
pub fn is_colour_lighting(scene: &Scene, l: usize) -> bool {
    scene
        .groups()
        .iter()
        .filter(|g| g.lighting == l)
        .any(|g| g.colour.iter().any(|&c| c != g.colour[0]))
}

/// Load lighting l's target from picture bytes (see the module documentation).
pub fn load_target(
    scene: &Scene,
    l: usize,
    bytes: &[u8],
    gamma: Transfer,
    name: &str,
) -> Result<LightingTarget, ImageIoError> {
    let pixels = scene.screen.pixels;
    let aspect = scene.screen.size[0] / scene.screen.size[1];
    if is_colour_lighting(scene, l) {
        let encoded =
            imageio::load_picture_rgb(bytes, pixels, aspect, Transfer::Srgb, name)?.encoded;
        Ok(LightingTarget {
            colour: true,
            encoded,
            transfer: Transfer::Srgb,
        })
    } else {
        // The gray loader rounds to 8-bit levels of `gamma`'s encoding: keep those levels as
        // the target, so the gray lighting is exactly today's single-image target.
        let v = imageio::load_picture(bytes, pixels, aspect, gamma, name)?;
        Ok(LightingTarget {
            colour: false,
            encoded: v
                .iter()
                .map(|&x| [imageio::level_of(gamma, x); 3])
                .collect(),
            transfer: gamma,
        })
    }
}

/// Read one target per lighting of `scene` from `paths` (in lighting order), refusing another
/// count with one line.
pub fn read_targets(
    scene: &Scene,
    paths: &[PathBuf],
    gamma: Transfer,
) -> Result<Vec<LightingTarget>, InputError> {
    let want = scene.lighting_count();
    if paths.len() != want {
        return Err(InputError::Refused(format!(
            "--target: the scene has {want} lighting{} (light_groups), so give {want} --target picture{} in lighting order, not {}",
            if want == 1 { "" } else { "s" },
            if want == 1 { "" } else { "s" },
            paths.len()
        )));
    }
    paths
        .iter()
        .enumerate()
        .map(|(l, p)| {
            let bytes = read_picture(p)?;
            Ok(load_target(
                scene,
                l,
                &bytes,
                gamma,
                &p.display().to_string(),
            )?)
        })
        .collect()
}

/// A finished optimisation of a scene with light groups.
#[derive(Debug, Clone)]
pub struct LightingOptimized {
    pub design: LightingDesign,
    pub images: LightingImages,
    pub log: ConvergenceLog,
    pub seconds: f64,
    pub iterations: usize,
    pub stopped_early: bool,
}

impl LightingOptimized {
    /// The design folder with `convergence.csv` and `convergence.svg`.
    pub fn files(&self) -> crate::atomic::FileSet {
        let mut files = self.design.files_with(&self.images);
        files.add("convergence.csv", self.log.csv());
        files.add("convergence.svg", self.log.svg());
        files
    }

    /// One line per lighting for people.
    pub fn summary(&self) -> String {
        let early = if self.stopped_early {
            " (stopped early)"
        } else {
            ""
        };
        let mut out = format!(
            "{} iterations in {:.1} s{early}",
            self.iterations, self.seconds
        );
        for (l, m) in self.images.metrics.iter().enumerate() {
            let t = &self.design.targets[l];
            if t.colour {
                out.push_str(&format!(
                    "\nlighting {l}: physical PSNR R {:.2} G {:.2} B {:.2} dB (mean {:.2}), CIEDE2000 mean {:.2}",
                    m.psnr_db[0], m.psnr_db[1], m.psnr_db[2], m.mean_psnr_db, m.ciede2000
                ));
            } else {
                out.push_str(&format!(
                    "\nlighting {l}: physical PSNR {:.2} dB",
                    m.psnr_db[0]
                ));
            }
        }
        out
    }
}

/// Optimise the layers of `scene` for `targets` (one per lighting).
pub fn optimize(
    scene: &Scene,
    targets: Vec<LightingTarget>,
    options: &LightingOptions,
    control: &Control,
    on_step: &mut dyn FnMut(&Step),
) -> LightingOptimized {
    let problem = LightingProblem {
        scene: scene.clone(),
        targets: targets
            .iter()
            .map(LightingTarget::picture)
            .collect::<Vec<Picture>>(),
        weight: None,
    };
    let outcome = lighting::optimize(&problem, options, control, on_step);
    let mut provenance = Map::new();
    provenance.insert("method".into(), "exact-lightings".into());
    provenance.insert("seed".into(), control.seed.into());
    provenance.insert("iterations".into(), outcome.iterations.into());
    provenance.insert(
        "seconds".into(),
        Value::from((outcome.seconds * 1000.0).round() / 1000.0),
    );
    provenance.insert("stopped_early".into(), outcome.stopped_early.into());
    if let Some(w) = &outcome.weights {
        // What the balance ended on: `postprocess` (in `run`, or alone on the saved design)
        // weighs its costs by them, so it does not undo the balance.
        provenance.insert(crate::design::LIGHTING_WEIGHTS_KEY.into(), w.clone().into());
    }
    if let Some(r) = &outcome.references {
        // `gap_balance`'s stand-ins for each picture's single-image error (coarsest level).
        provenance.insert("gap_reference_errors".into(), r.clone().into());
    }
    let mut design = Design::binary(scene.clone(), outcome.layers, None);
    design.provenance = provenance;
    let design = LightingDesign { design, targets };
    let images = design.images();
    LightingOptimized {
        design,
        images,
        log: ConvergenceLog {
            steps: outcome.history,
        },
        seconds: outcome.seconds,
        iterations: outcome.iterations,
        stopped_early: outcome.stopped_early,
    }
}

/// A post-processed design with light groups.
#[derive(Debug, Clone)]
pub struct LightingPostProcessed {
    pub design: LightingDesign,
    pub report: PostReport,
    /// Every lighting's shadow, target and metrics (one combined render).
    pub images: LightingImages,
}

impl LightingPostProcessed {
    /// The design folder (version 4) plus `postprocess.json`.
    pub fn files(&self) -> crate::atomic::FileSet {
        let mut files = self.design.files_with(&self.images);
        files.add("postprocess.json", self.report.to_json().into_bytes());
        files
    }

    /// The stage's summary for people, then one line per lighting of its figures after.
    pub fn summary(&self, before: Option<&LightingImages>) -> String {
        let mut s = super::postprocess_summary(&self.report);
        s.push_str(&lighting_lines(&self.design, &self.images, before));
        s
    }
}

/// One line per lighting: its PSNR (per channel for colour), CIEDE2000 mean and SSIM, with the
/// mean PSNR before when `before` is given.
fn lighting_lines(
    design: &LightingDesign,
    images: &LightingImages,
    before: Option<&LightingImages>,
) -> String {
    let mut s = String::new();
    for (l, m) in images.metrics.iter().enumerate() {
        let was = before
            .and_then(|b| b.metrics.get(l))
            .map(|b| format!(" (before {:.2} dB)", b.mean_psnr_db))
            .unwrap_or_default();
        if design.targets[l].colour {
            s.push_str(&format!(
                "lighting {l}: physical PSNR R {:.2} G {:.2} B {:.2} dB, mean {:.2} dB{was}, CIEDE2000 mean {:.2}, SSIM {:.3}\n",
                m.psnr_db[0], m.psnr_db[1], m.psnr_db[2], m.mean_psnr_db, m.ciede2000, m.ssim
            ));
        } else {
            s.push_str(&format!(
                "lighting {l}: physical PSNR {:.2} dB{was}, SSIM {:.3}\n",
                m.psnr_db[0], m.ssim
            ));
        }
    }
    s
}

/// Renders' worth of work of a design with light groups' images: one combined state (each
/// group engine renders its own lights, all of them one render of the panel).
const LIGHTING_IMAGE_RENDERS: f64 = 1.0;

/// Post-process a design with light groups (see [`crate::postprocess::lighting`]) within
/// `time_limit` for the whole stage: the search stops in time for the images, removing the
/// floating pieces it has not reached.
pub fn postprocess(
    design: &LightingDesign,
    options: &PostOptions,
    time_limit: Option<Duration>,
) -> Result<LightingPostProcessed, PostError> {
    options.check()?;
    let budget = Budget::new(&design.design.scene, time_limit);
    // The command commits the design folder after this: its file syncs are reserved too, as
    // the plain `pipeline::postprocess` reserves them.
    let commit = budget.renders_of(super::estimate::design_commit_seconds());
    postprocess_with(design, options, &budget, commit)
}

fn postprocess_with(
    design: &LightingDesign,
    options: &PostOptions,
    budget: &Budget,
    later: f64,
) -> Result<LightingPostProcessed, PostError> {
    let deadline = budget
        .left_after(LIGHTING_IMAGE_RENDERS + crate::postprocess::WIND_DOWN_RENDERS + later)
        .map(|d| Instant::now() + d);
    let (design, report) =
        postprocess_lightings(design, options, deadline, None, budget.stop_flag())?;
    let images = design.images();
    Ok(LightingPostProcessed {
        design,
        report,
        images,
    })
}

/// A finished run of a scene with light groups.
#[derive(Debug, Clone)]
pub struct LightingRun {
    pub optimized: LightingOptimized,
    pub postprocessed: LightingPostProcessed,
    pub exported: Exported,
    /// `optimize/`, `postprocess/`, `export/` and `report.html`.
    pub files: crate::atomic::FileSet,
}

impl LightingRun {
    /// The lines a finished run prints: per lighting its figures after post-processing, and
    /// where each part of the folder `out` is.
    pub fn summary(&self, targets: &str, out: &std::path::Path, seconds: f64) -> Vec<String> {
        let mut lines = vec![format!("softshadow run: {targets} in {seconds:.1} s")];
        let post = &self.postprocessed;
        for line in lighting_lines(&post.design, &post.images, None).lines() {
            lines.push(format!("  {line} (after post-processing)"));
        }
        for (path, what) in super::run_outputs(self.exported.summary.build.stl) {
            lines.push(format!("  {}/{path} {what}", out.display()));
        }
        lines
    }
}

/// Run every stage on a scene with light groups: optimise for one target per lighting,
/// post-process on the combined error, export (the LED plan drives one pattern per lighting)
/// and the report with every lighting. `control.time_limit` covers the whole run: the
/// optimiser keeps the later stages' renders (its images, post-processing's state and images,
/// the export's render); `options.optimiser_limit` caps its loop on top. `options.optimize`
/// is not used: a scene with light groups has its own optimiser (the CLI refuses the flags it
/// does not take).
pub fn run(
    scene: &Scene,
    targets: Vec<LightingTarget>,
    options: &super::RunOptions,
    control: &Control,
    progress: &mut dyn FnMut(super::Progress),
) -> Result<LightingRun, super::RunError> {
    use super::Progress;
    let (_, used) =
        super::export::check(scene, &options.export).map_err(super::RunError::Unexportable)?;
    if let Some(level) = options.export.threshold_gray {
        // A scene with light groups has binary layers only.
        super::export::check_threshold(level, false, &used).map_err(super::RunError::Export)?;
    }
    let budget = Budget::new(scene, control.time_limit).with_stop(control.stop.clone());
    // Images of the optimised design, post-processing's state, its images, the export's render,
    // and the export's, report's and commit's own seconds (as `pipeline::run` reserves them).
    let finish = super::estimate::finish_seconds(scene);
    // The report's tolerance study, planned for as `pipeline::run` plans it: each of its states
    // is one engine per group, about one render of the whole panel.
    let renders = super::report::tolerance_renders(scene);
    let tolerance = budget.within_share(renders, super::run::TOLERANCE_SHARE);
    let planned = if tolerance { renders } else { 0.0 };
    // The export renders the design once and each lighting's shadow (`shadow-L<k>.png`, about
    // one render of the whole panel in all).
    let after_post =
        1.0 + LIGHTING_IMAGE_RENDERS + budget.renders_of(finish.export + finish.report) + planned;
    let later = LIGHTING_IMAGE_RENDERS
        + 1.0
        + crate::postprocess::WIND_DOWN_RENDERS
        + LIGHTING_IMAGE_RENDERS
        + after_post;
    // All of it but the tolerance study and the wind-down (nothing floats in start layers) is
    // the run's fixed part, announced as plain `pipeline::run` announces its own.
    if let Some(w) = budget.fixed_part_warning(
        "run",
        budget.seconds_of(later - planned - crate::postprocess::WIND_DOWN_RENDERS),
        "both designs' images, post-processing's state, the export's renders, the export, \
         the report and the commit",
        "the optimiser stops at its first look at the clock",
    ) {
        progress(Progress::Warning(&w));
    }
    // The budget paces the optimiser; the cap only stops it (`Control::capped`). With a limit,
    // post-processing's search is left its share, as `pipeline::run` leaves it.
    // (Light-group layers are binary.)
    let search_share = super::run::postprocess_search_share(&budget, later, super::Layers::Binary);
    let opt_control = Control {
        time_limit: budget.left_after(later + search_share),
        ..control.clone()
    };
    progress(Progress::Stage {
        number: 1,
        name: "optimize",
    });
    let optimized = opt_control.capped(options.optimiser_limit, |c| {
        optimize(scene, targets, &LightingOptions::default(), c, &mut |s| {
            progress(Progress::Step(s))
        })
    });
    let mut files = crate::atomic::FileSet::new();
    files.merge("optimize", optimized.files());
    progress(Progress::Stage {
        number: 2,
        name: "post-process",
    });
    let postprocessed =
        postprocess_with(&optimized.design, &options.postprocess, &budget, after_post)
            .map_err(super::RunError::Postprocess)?;
    files.merge("postprocess", postprocessed.files());
    progress(Progress::Stage {
        number: 3,
        name: "export",
    });
    let exported = super::export::export(&postprocessed.design.design, &options.export)?;
    files.merge("export", exported.files.clone());
    progress(Progress::Stage {
        number: 4,
        name: "report",
    });
    let input = super::report::lighting_report_input(
        &options.title,
        &optimized,
        &postprocessed,
        &exported,
        crate::report::file_links(&files),
        tolerance && budget.affords(renders),
    );
    files.add("report.html", crate::report::html(&input).into_bytes());
    Ok(LightingRun {
        optimized,
        postprocessed,
        exported,
        files,
    })
}
