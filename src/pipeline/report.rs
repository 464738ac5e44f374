//! The report stage: the run report's page from the typed results of the other stages.

use crate::format::round3;
use crate::report::{self, ConvergencePoint, FileLink, PrintSize, ReportInput, StlRow};

use super::export::Exported;
use super::optimize::Optimized;
use super::postprocess::PostProcessed;

/// The report's content for a run: the post-processed design's pictures and metrics, the
/// optimiser's provenance and log, the post-processing and fabrication rows. Export paths are
/// given inside the run folder (`export/...`); `files` are the links listed at the end.
pub fn report_input(
    title: &str,
    optimized: &Optimized,
    post: &PostProcessed,
    exported: &Exported,
    files: Vec<FileLink>,
) -> ReportInput {
    report_input_with(title, optimized, post, exported, files, true, None)
}

/// Full renders the report's tolerance section takes: the nominal one, each layer moved both
/// ways along three axes, the panel both ways along two ([`crate::tolerance::tolerance`]).
pub(crate) fn tolerance_renders(scene: &crate::scene::Scene) -> f64 {
    (1 + 6 * scene.layers.len() + 4) as f64
}

/// [`report_input`]; without `tolerance` the tolerance section is left out (a run whose time
/// limit leaves no room for its renders) and says so; `brightest` is the scene's brightest
/// image when a run already has it (from an engine), else it is rendered.
pub(crate) fn report_input_with(
    title: &str,
    optimized: &Optimized,
    post: &PostProcessed,
    exported: &Exported,
    files: Vec<FileLink>,
    tolerance: bool,
    brightest: Option<&crate::render::Shadow>,
) -> ReportInput {
    let mut input = ReportInput::for_design_with(&post.design.scene, &post.images, brightest);
    let p = &optimized.provenance;
    let method = match p.effort {
        Some(e) => format!("{} (effort {e})", p.method_name()),
        None => p.method_name(),
    };
    let run = (p.iterations, p.seconds, &optimized.log);
    optimiser_rows(&mut input, title, Some(method), Some(p.seed), run);
    if let (Some(b), Some(a)) = (optimized.images.metrics, input.metrics) {
        input.postprocess.push((
            "physical PSNR before → after".into(),
            format!("{:.2} → {:.2} dB", b.psnr_db, a.psnr_db),
        ));
        input.postprocess.push((
            "SSIM before → after".into(),
            format!("{:.4} → {:.4}", b.ssim, a.ssim),
        ));
    }
    let design = &post.design;
    for (k, pic) in input.layers.iter_mut().enumerate() {
        if let Some(g) = design.gray_layer(k) {
            // Say what the picture is: film levels, not blocker/portal cells.
            let tau = crate::render::gray::tau_min(&design.scene);
            let mean = g.transmittances(tau).iter().sum::<f64>() / g.level.len().max(1) as f64;
            pic.label = format!("{} · gray film, mean transmittance {:.2}", pic.label, mean);
        }
    }
    if design.has_gray() {
        input.postprocess.push((
            "gray layers".into(),
            "passed through: each film layer is one sheet, nothing to fill or join".into(),
        ));
    }
    // The tolerance study moves binary cells; it does not model gray ones, so a design with a
    // gray layer has none rather than a misleading one.
    if let (true, Some(target)) = (tolerance && !design.has_gray(), &post.design.target) {
        let t = crate::tolerance::tolerance(
            &post.design.scene,
            &post.design.layers,
            target,
            &crate::tolerance::ToleranceOptions::default(),
        );
        input.tolerance = t
            .ranking
            .iter()
            .map(|s| {
                (
                    format!("{} {} ±{:.2} mm", s.part.name(), s.what, s.offset_mm),
                    format!("{:+.2} dB", s.worst_change_db),
                )
            })
            .collect();
    } else if !tolerance && !design.has_gray() && post.design.target.is_some() {
        // Left out for time, and the page says so rather than dropping the table silently.
        input.tolerance = vec![(
            "not measured".into(),
            format!(
                "the time limit left no room for its {} renders; `softshadow tolerance --design \
                 postprocess` measures it",
                tolerance_renders(&post.design.scene)
            ),
        )];
    }
    layer_rows(&mut input, &post.report.layers);
    fabrication(&mut input, &post.design, exported);
    input.lamp = Some(lamp(&input, exported));
    input.files = files;
    input
}

/// The optimiser's part of the report: the title, the method, the seed, and the optimiser's
/// `(iterations, seconds, log)`.
fn optimiser_rows(
    input: &mut ReportInput,
    title: &str,
    method: Option<String>,
    seed: Option<u64>,
    (iterations, seconds, log): (usize, f64, &super::ConvergenceLog),
) {
    input.title = title.to_string();
    input.method = method;
    input.seed = seed;
    input.iterations = Some(iterations as u64);
    input.seconds = Some(round3(seconds));
    input.convergence = log.steps.iter().map(ConvergencePoint::from).collect();
}

/// Post-processing's row per layer: cells filled, pieces joined (with their path cells) and
/// removed (searched or, out of time, not).
fn layer_rows(input: &mut ReportInput, layers: &[crate::postprocess::LayerReport]) {
    for l in layers {
        input.postprocess.push((
            format!("layer {} (z {} mm)", l.layer, l.z),
            format!(
                "{} indecisive cells filled, {} pieces joined ({} path cells), {} removed",
                l.indecisive_filled,
                l.joined.len(),
                l.joined.iter().map(|j| j.path_cells).sum::<usize>(),
                l.removed.len() + l.removed_unsearched
            ),
        ));
    }
}

/// The fabrication rows, the LEGO parts, the film sheet and the "Build it" section, from the
/// export of `design`.
fn fabrication(input: &mut ReportInput, design: &crate::design::Design, exported: &Exported) {
    for l in &exported.summary.layers {
        let item = format!("layer {}", l.layer);
        input.stl.push(StlRow {
            file: format!("export/{}", l.file),
            triangles: l.triangles as u64,
            bytes: l.bytes as u64,
        });
        input.print_sizes.push(PrintSize {
            item: item.clone(),
            width_mm: l.print_size_mm[0],
            height_mm: l.print_size_mm[1],
            thickness_mm: Some(l.print_size_mm[2]),
        });
        input
            .open_area_lost
            .push((item, l.open_area_lost_percent / 100.0));
    }
    input.lego_parts = exported
        .plan
        .parts
        .iter()
        .map(|(name, n)| (name.clone(), *n as u64))
        .collect();
    input.sheet = sheet_as_cut(design, exported);
    let mut build = report::build_it::from_export(&exported.summary, &exported.plan);
    build.picture_svg =
        crate::export::lego::picture::body_svg(&exported.plan, &exported.summary.scene, 480.0);
    input.build_it = Some(build);
}

/// The "Lamp" section: each lighting's LED pattern beside its shadow. A plain design has one
/// lighting (every LED white), whose shadow is the design's physical shadow.
fn lamp(input: &ReportInput, exported: &Exported) -> report::lamp::Lamp {
    lamp_with(exported, |_, n| {
        // One shadow per plain design: it is this lighting's only when there is one.
        (n == 1).then(|| input.shadow_png.clone()).flatten()
    })
}

/// The "Lamp" section with `shadow(k, lightings)` as lighting k's predicted shadow.
fn lamp_with(
    exported: &Exported,
    shadow: impl Fn(usize, usize) -> Option<crate::design::Png>,
) -> report::lamp::Lamp {
    let plan = &exported.leds;
    let wiring = match plan.layout {
        crate::export::leds::Layout::Matrix { columns, rows } => format!(
            "a {columns} × {rows} WS2812B panel wired {} from the {} corner (seen from above, +y at the top)",
            plan.wiring, plan.first_led
        ),
        crate::export::leds::Layout::Strip { leds } => {
            format!("a strip of {leds} WS2812B LEDs in the scene's light order")
        }
    };
    let note = format!(
        "The lamp is {wiring}; export/leds/lamp/lamp.ino cycles the lightings every {} s and caps the draw at {} A (brightness {}/255), export/leds/patterns.json lists every LED's colour. Patterns are drawn as the lights lie, seen from above, in the design's colours before the cap.",
        plan.cycle_ms as f64 / 1000.0,
        plan.max_current_ma as f64 / 1000.0,
        plan.brightness
    );
    let lightings = plan
        .lightings
        .iter()
        .enumerate()
        .map(|(k, l)| report::lamp::LampLighting {
            name: l.name.clone(),
            pattern: report::Picture {
                label: format!("LED pattern: {}", l.name),
                png: plan.pattern_png(k),
            },
            shadow: shadow(k, plan.lightings.len()).map(|png| report::Picture {
                label: format!("predicted shadow under {}", l.name),
                png,
            }),
            current_a: l.current_a,
        })
        .collect();
    report::lamp::Lamp { lightings, note }
}

/// Layer 0's film sheet as it will be cut, for a film build (its sheets are the lamp).
fn sheet_as_cut(design: &crate::design::Design, exported: &Exported) -> Option<report::Picture> {
    let s = &exported.summary;
    if s.build.kind != "film" {
        return None;
    }
    let o = &s.options;
    let opts = crate::export::sheets::SheetOptions {
        frame: Some(crate::export::ExportOptions {
            thickness: o.thickness_mm,
            growth: o.growth_mm,
            frame_width: o.frame_width_mm,
            tab_studs: o.tab_studs,
            clearance: o.clearance_mm,
            ..Default::default()
        }),
        ..Default::default()
    };
    let png = crate::export::sheets::cut_preview(design, &opts, 0).ok()?;
    Some(report::Picture {
        label: format!(
            "layer 0 (z {} mm) as cut from its sheet",
            design.scene.layers[0].z
        ),
        png,
    })
}

/// The page of [`report_input`].
pub fn report(
    title: &str,
    optimized: &Optimized,
    post: &PostProcessed,
    exported: &Exported,
    files: Vec<FileLink>,
) -> String {
    report::html(&report_input(title, optimized, post, exported, files))
}

/// The report's content for a run on a scene with light groups: per lighting its target,
/// predicted shadow (colour where coloured), LED pattern and figures (PSNR per channel for
/// colour, SSIM, CIEDE2000 mean); the optimiser's log; post-processing's figures before and
/// after per lighting; the fabrication rows and the lamp with every lighting's shadow; with
/// `tolerance`, the tolerance study with each lighting's loss
/// ([`crate::tolerance::tolerance_lightings`]), else a line saying it was left out for time.
pub(crate) fn lighting_report_input(
    title: &str,
    optimized: &super::lighting::LightingOptimized,
    post: &super::lighting::LightingPostProcessed,
    exported: &Exported,
    files: Vec<FileLink>,
    tolerance: bool,
) -> ReportInput {
    let design = &post.design;
    let scene = &design.design.scene;
    let mut input = ReportInput::for_layers(scene, &post.images.layers);
    let prov = &optimized.design.design.provenance;
    let method = prov
        .get("method")
        .and_then(|m| m.as_str())
        .map(String::from);
    let seed = prov.get("seed").and_then(|v| v.as_u64());
    let run = (optimized.iterations, optimized.seconds, &optimized.log);
    optimiser_rows(&mut input, title, method, seed, run);
    let groups = scene.groups();
    let plan = &exported.leds;
    for (l, m) in post.images.metrics.iter().enumerate() {
        let names: Vec<&str> = groups
            .iter()
            .filter(|g| g.lighting == l)
            .map(|g| g.name.as_str())
            .collect();
        let name = format!("Lighting {l} ({})", names.join(" + "));
        let colour = design.targets[l].colour;
        let mut rows = Vec::new();
        if colour {
            for (c, ch) in ["R", "G", "B"].iter().enumerate() {
                rows.push((
                    format!("PSNR {ch}, linear"),
                    format!("{:.2} dB", m.psnr_db[c]),
                ));
            }
            rows.push((
                "PSNR, mean of R, G, B".into(),
                format!("{:.2} dB", m.mean_psnr_db),
            ));
        } else {
            rows.push(("PSNR, linear".into(), format!("{:.2} dB", m.psnr_db[0])));
        }
        rows.push((
            if colour {
                "SSIM, linear (mean of R, G, B)"
            } else {
                "SSIM, linear"
            }
            .into(),
            format!("{:.4}", m.ssim),
        ));
        rows.push((
            if colour {
                "Mean CIEDE2000"
            } else {
                "Mean CIEDE2000 (as grays)"
            }
            .into(),
            format!("{:.2}", m.ciede2000),
        ));
        if let Some(b) = optimized.images.metrics.get(l) {
            rows.push((
                "PSNR before → after post-processing".into(),
                format!("{:.2} → {:.2} dB", b.mean_psnr_db, m.mean_psnr_db),
            ));
        }
        let kind = if colour { "colour" } else { "gray" };
        input.lightings.push(report::LightingView {
            name,
            target: report::Picture {
                label: format!("target {l} ({kind})"),
                png: post.images.targets[l].clone(),
            },
            shadow: report::Picture {
                label: format!("predicted physical shadow under lighting {l}"),
                png: post.images.shadows[l].clone(),
            },
            pattern: (l < plan.lightings.len()).then(|| report::Picture {
                label: format!("LEDs lit for lighting {l}, as they lie seen from above"),
                png: plan.pattern_png(l),
            }),
            psnr_db: m.mean_psnr_db,
            rows,
        });
    }
    let r = &post.report;
    input.postprocess.push((
        "PSNR over every lighting and channel before → after".into(),
        format!("{:.2} → {:.2} dB", r.before.psnr_db, r.after.psnr_db),
    ));
    input.postprocess.push((
        "joins and removals weighed by".into(),
        "the exact change of the error summed over every lighting and channel".into(),
    ));
    layer_rows(&mut input, &r.layers);
    input.tolerance = if tolerance {
        let t = crate::tolerance::tolerance_lightings(
            scene,
            &design.design.layers,
            &design.pictures(),
            &crate::tolerance::ToleranceOptions::default(),
        );
        t.ranking
            .iter()
            .map(|s| {
                (
                    format!("{} {} ±{:.2} mm", s.part.name(), s.what, s.offset_mm),
                    format!("{:+.2} dB ({})", s.worst_change_db, s.per_lighting()),
                )
            })
            .collect()
    } else {
        vec![(
            "not measured".into(),
            format!(
                "the time limit left no room for its {} renders; `softshadow tolerance --design \
                 postprocess` measures it",
                tolerance_renders(scene)
            ),
        )]
    };
    fabrication(&mut input, &design.design, exported);
    let shadows = &post.images.shadows;
    input.lamp = Some(lamp_with(exported, |k, _| shadows.get(k).cloned()));
    input.files = files;
    input
}
