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
    input.title = title.to_string();
    input.method = Some(match p.effort {
        Some(e) => format!("{} (effort {e})", p.method_name()),
        None => p.method_name(),
    });
    input.seed = Some(p.seed);
    input.iterations = Some(p.iterations as u64);
    input.seconds = Some(round3(p.seconds));
    input.convergence = optimized
        .log
        .steps
        .iter()
        .map(ConvergencePoint::from)
        .collect();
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
    for l in &post.report.layers {
        input.postprocess.push((
            format!("layer {} (z {} mm)", l.layer, l.z),
            format!(
                "{} indecisive cells filled, {} pieces joined ({} path cells), {} removed",
                l.indecisive_filled,
                l.joined.len(),
                l.joined.iter().map(|j| j.path_cells).sum::<usize>(),
                l.removed.len()
            ),
        ));
    }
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
    input.sheet = sheet_as_cut(post, exported);
    let mut build = report::build_it::from_export(&exported.summary, &exported.plan);
    build.picture_svg =
        crate::export::lego::picture::body_svg(&exported.plan, &exported.summary.scene, 480.0);
    input.build_it = Some(build);
    input.lamp = Some(lamp(&input, exported));
    input.files = files;
    input
}

/// The "Lamp" section: each lighting's LED pattern beside its shadow. Today one lighting (every
/// LED white), whose shadow is the design's physical shadow.
fn lamp(input: &ReportInput, exported: &Exported) -> report::lamp::Lamp {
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
            // One shadow per design today: it is this lighting's only when there is one.
            shadow: (plan.lightings.len() == 1)
                .then(|| input.shadow_png.clone())
                .flatten()
                .map(|png| report::Picture {
                    label: format!("predicted shadow under {}", l.name),
                    png,
                }),
            current_a: l.current_a,
        })
        .collect();
    report::lamp::Lamp { lightings, note }
}

/// Layer 0's film sheet as it will be cut, for a film build (its sheets are the lamp).
fn sheet_as_cut(post: &PostProcessed, exported: &Exported) -> Option<report::Picture> {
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
    let png = crate::export::sheets::cut_preview(&post.design, &opts, 0).ok()?;
    Some(report::Picture {
        label: format!(
            "layer 0 (z {} mm) as cut from its sheet",
            post.design.scene.layers[0].z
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
