//! The optimise stage of a scene with light groups: one target picture per lighting (colour
//! where the lighting's groups are coloured) → [`optimize::lighting`] → a version-4 design.
//!
//! A lighting whose groups all emit gray light (equal R, G, B) takes a gray target, loaded as
//! the single-image path loads one (`--gamma`); a lighting with a coloured group takes a colour
//! target, decoded from sRGB to linear light per channel (a colour picture is sRGB-encoded;
//! `colour::Transfer::Srgb`) and its shadow is written sRGB-encoded.

use std::path::PathBuf;

use serde_json::{Map, Value};

use super::ConvergenceLog;
use crate::colour::Transfer;
use crate::design::{Design, LightingDesign, LightingImages, LightingTarget};
use crate::imageio::{self, ImageIoError};
use crate::input::{InputError, read_picture};
use crate::optimize::lighting::{self, LightingOptions, LightingProblem};
use crate::optimize::{Control, Step};
use crate::render::lighting::Picture;
use crate::scene::Scene;

/// The work of `work` on a scene with light groups: one engine per group, so the sum of each
/// group scene's estimate (each counts the screen's own arrays again: a little over, never
/// under).
pub fn estimate(scene: &Scene, work: super::Work) -> super::Estimate {
    scene
        .groups()
        .iter()
        .map(|g| super::estimate(&g.scene, work))
        .fold(
            super::Estimate {
                ray_tests: 0.0,
                bytes: 0.0,
            },
            |a, b| super::Estimate {
                ray_tests: a.ray_tests + b.ray_tests,
                bytes: a.bytes + b.bytes,
            },
        )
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
