//! A [`ReportInput`] from a design's typed parts: its pictures with captions, its metrics and
//! the set-up rows of its scene.

use super::{Picture, ReportInput};
use crate::design::DesignImages;
use crate::format::mm_short;
use crate::scene::{Lights, Scene};

impl ReportInput {
    /// The parts a design provides: target, shadow, cumulative shadows and layer images with
    /// captions and metrics from `images` (as [`Design::images`] made them for a design of
    /// `scene`), and the set-up rows of `scene`. The caller adds the title, provenance,
    /// convergence log, fabrication rows and file links.
    ///
    /// [`Design::images`]: crate::design::Design::images
    pub fn for_design(scene: &Scene, images: &DesignImages) -> ReportInput {
        ReportInput::for_design_with(scene, images, None)
    }

    /// [`ReportInput::for_design`] with the scene's brightest image already at hand (an
    /// engine's of the same scene: the same tables, so the same image as
    /// [`Renderer::brightest`](crate::render::Renderer::brightest)), so that a run out of time
    /// does not build a renderer's tables again for it; `None` renders it.
    pub fn for_design_with(
        scene: &Scene,
        images: &DesignImages,
        brightest: Option<&crate::render::Shadow>,
    ) -> ReportInput {
        let order = scene.layers_top_down();
        let cumulative = images
            .cumulative
            .iter()
            .enumerate()
            .map(|(n, png)| {
                let engaged: Vec<String> = order[..=n].iter().map(|k| k.to_string()).collect();
                Picture {
                    label: format!(
                        "layer{} {}",
                        if n == 0 { "" } else { "s" },
                        engaged.join(", ")
                    ),
                    png: png.clone(),
                }
            })
            .collect();
        let layers = layer_pictures(scene, &images.layers);
        ReportInput {
            target_png: images.target_view.clone(),
            shadow_png: Some(images.shadow.clone()),
            ideal_png: images.ideal.clone(),
            brightest_png: scene.light_model.is_some().then(|| {
                let rendered;
                let b = match brightest {
                    Some(b) => b,
                    None => {
                        rendered = crate::render::Renderer::new(scene).brightest();
                        &rendered
                    }
                };
                crate::design::Png::gray(b.width, b.height, b.to_gray8())
            }),
            cumulative,
            layers,
            metrics: images.metrics,
            scene: setup_rows(scene),
            ..ReportInput::default()
        }
    }
}

impl ReportInput {
    /// The parts every design provides, for a design with light groups (whose pictures are
    /// per lighting, [`ReportInput::lightings`]): the layer images with captions and the set-up
    /// rows of `scene`, with the light groups.
    pub fn for_layers(scene: &Scene, layers: &[crate::design::Png]) -> ReportInput {
        let mut rows = setup_rows(scene);
        for g in scene.groups() {
            rows.push((
                format!("group {} (lighting {})", g.name, g.lighting),
                format!(
                    "{} lights, colour {:.2} {:.2} {:.2} (linear RGB)",
                    g.lights.len(),
                    g.colour[0],
                    g.colour[1],
                    g.colour[2]
                ),
            ));
        }
        ReportInput {
            layers: layer_pictures(scene, layers),
            scene: rows,
            ..ReportInput::default()
        }
    }
}

fn layer_pictures(scene: &Scene, pngs: &[crate::design::Png]) -> Vec<Picture> {
    scene
        .layers
        .iter()
        .zip(pngs)
        .enumerate()
        .map(|(k, (l, png))| Picture {
            label: format!(
                "layer {k} · z {} mm · {}×{}",
                mm_short(l.z),
                l.cells[0],
                l.cells[1]
            ),
            png: png.clone(),
        })
        .collect()
}

/// Screen, lights and one row per layer.
fn setup_rows(scene: &Scene) -> Vec<(String, String)> {
    let lights = match &scene.lights {
        Lights::Grid(g) => format!(
            "{} × {} grid, {} × {} mm at z {} mm",
            g.count[0],
            g.count[1],
            mm_short(g.size[0]),
            mm_short(g.size[1]),
            mm_short(g.z)
        ),
        Lights::Points(p) => format!("{} point lights", p.len()),
    };
    let s = &scene.screen;
    let mut setup = vec![
        (
            "Screen".to_string(),
            format!(
                "{} × {} mm, {} × {} px",
                mm_short(s.size[0]),
                mm_short(s.size[1]),
                s.pixels[0],
                s.pixels[1]
            ),
        ),
        ("Lights".to_string(), lights),
    ];
    if let Some(m) = &scene.light_model {
        let emitter = m.emitter.map_or("point emitters".to_string(), |e| {
            format!(
                "{:?} emitters of {} mm, {} × {} samples",
                e.shape,
                mm_short(e.size),
                e.samples,
                e.samples
            )
            .to_lowercase()
        });
        let profile = match m.profile {
            crate::scene::Profile::Isotropic => "isotropic".to_string(),
            crate::scene::Profile::Lambertian => "Lambertian".to_string(),
            crate::scene::Profile::Beam(a) => format!("{a}° beam"),
        };
        let falloff = if m.falloff {
            ", cos θ / r² falloff"
        } else {
            ""
        };
        setup.push((
            "Light model".to_string(),
            format!("{emitter}, {profile}{falloff}"),
        ));
    }
    for (k, l) in scene.layers.iter().enumerate() {
        setup.push((
            format!("Layer {k}"),
            format!(
                "z {} mm, {} × {} mm, {} × {} cells",
                mm_short(l.z),
                mm_short(l.size[0]),
                mm_short(l.size[1]),
                l.cells[0],
                l.cells[1]
            ),
        ));
    }
    setup
}
