//! The export stage: every fabrication file of a design in memory — one STL per layer,
//! transparency sheets, a glTF scene, the LEGO plan and clearance coupon, the shadow — and its
//! [`ExportSummary`]. Thickness and growth follow the design's build section
//! ([`crate::export::build::resolve`]), so the STL is the object the shadow was predicted for.

use std::str::FromStr;

use crate::atomic::FileSet;
use crate::design::Design;
use crate::export::build::{self, BuildFlags};
use crate::export::leds::{self, LedOptions, LedPlan};
use crate::export::lego::{self, Plan};
use crate::export::mesh::volume;
use crate::export::print::{self, Bed};
use crate::export::sheets::{self, Page, SheetOptions};
use crate::export::summary::{
    CouponSummary, ExportSummary, FORMAT, LayerSummary, LedSummary, LegoSummary, OptionsSummary,
};
use crate::export::{ExportError, ExportOptions, TriMesh, gltf, halftone, stl};
use crate::imageio;
use crate::metrics::Metrics;
use crate::render::{Renderer, Shadow};
use crate::scene::Scene;

/// What to export and how.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportSettings {
    /// Frame, tabs and clearance; thickness and growth here are used only for a design without
    /// a build section, and only when `build_flags` leaves them unset.
    pub options: ExportOptions,
    /// `--thickness`/`--growth` as given (checked against the design's build).
    pub build_flags: BuildFlags,
    /// Build for the LEGO body: every layer must already sit on a plate multiple (the scene is
    /// snapped before optimising), and the plan says which course holds it.
    pub lego: bool,
    /// Paper of the transparency sheets.
    pub page: Page,
    /// Mirror the sheets left-right.
    pub mirror: bool,
    /// The printer's bed: `print/` lays the printed parts out on it. `None` is the default
    /// 250 × 210 mm bed, on which layers that do not fit are reported and left out; a bed given
    /// (`--bed`) that no layer fits is refused.
    pub bed: Option<Bed>,
    /// The LED panel's wiring, current cap, white balance and cycle (`leds/`).
    pub leds: LedOptions,
    /// `--threshold-gray LEVEL`: a design with gray layers exported as STL slabs (a build that
    /// prints solid cells) has every gray cell below `LEVEL` made a blocker and the rest
    /// portals; without it such an export is refused (a printed cell is solid or empty).
    pub threshold_gray: Option<u8>,
}

impl Default for ExportSettings {
    fn default() -> Self {
        ExportSettings {
            options: ExportOptions::default(),
            build_flags: BuildFlags::default(),
            lego: false,
            page: Page::A4,
            mirror: false,
            bed: None,
            leds: LedOptions::default(),
            threshold_gray: None,
        }
    }
}

/// A finished export: its summary, the LEGO plan and every file (paths inside the export
/// folder).
#[derive(Debug, Clone)]
pub struct Exported {
    pub summary: ExportSummary,
    pub plan: Plan,
    /// The LED plan (`leds/`): per lighting, per LED the colour pushed.
    pub leds: LedPlan,
    pub files: FileSet,
}

/// `a4`, `a3`, `letter` (any case) or `WIDTHxHEIGHT` in mm, e.g. `300x400`.
impl FromStr for Page {
    type Err = String;
    fn from_str(s: &str) -> Result<Page, String> {
        match s.to_ascii_lowercase().as_str() {
            "a4" => Ok(Page::A4),
            "a3" => Ok(Page::A3),
            "letter" => Ok(Page::Letter),
            other => {
                let bad = || format!("{s:?} is not a4, a3, letter or WIDTHxHEIGHT in mm");
                let (w, h) = other.split_once('x').ok_or_else(bad)?;
                let w: f64 = w.trim().parse().map_err(|_| bad())?;
                let h: f64 = h.trim().parse().map_err(|_| bad())?;
                if !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0) {
                    return Err(format!("{s:?}: page width and height must be positive"));
                }
                Ok(Page::Custom {
                    width_mm: w,
                    height_mm: h,
                })
            }
        }
    }
}

/// Check every export setting against `scene` before any work: the build flags against its
/// build, the physical ranges, the sheet layout (`run` calls it before optimising). Returns the
/// options as resolved from the build and the build the files will make.
pub fn check(
    scene: &Scene,
    settings: &ExportSettings,
) -> Result<(ExportOptions, build::UsedBuild), ExportError> {
    let printed = printed_scene(scene, settings)?;
    let scene = &printed;
    let (options, used_build) = build::resolve(scene, settings.build_flags, &settings.options)?;
    options.check(scene)?;
    leds::check(scene, &settings.leds)?;
    // Printed parts must fit the bed and be a whole number of printable layers (film prints
    // none).
    if used_build.stl {
        print::check(scene, &options, settings.bed.as_ref())?;
    }
    sheets::check(
        scene,
        &SheetOptions {
            page: settings.page,
            frame: Some(options.clone()),
            ..SheetOptions::default()
        },
    )?;
    Ok((options, used_build))
}

/// The scene the export prints: the design's, with `--film-curve`'s measured tone curve
/// written into its film when one is given ([`build::with_film_curve`]).
fn printed_scene(scene: &Scene, settings: &ExportSettings) -> Result<Scene, ExportError> {
    match &settings.options.film_curve {
        Some(c) => build::with_film_curve(scene, c),
        None => Ok(scene.clone()),
    }
}

/// Build every fabrication file of `design` (nothing is written). Options the geometry cannot
/// honour are refused before any work.
pub fn export(design: &Design, settings: &ExportSettings) -> Result<Exported, ExportError> {
    export_with(design, settings, None)
}

/// [`export`] reusing `shadow`, the design's physical shadow rendered by an earlier stage (the
/// post-processed design's images), so that a run renders its final design once. It is used
/// only when the printed scene is the design's own (no `--film-curve`); otherwise the export
/// renders its scene as [`export`] does.
pub(crate) fn export_with(
    design: &Design,
    settings: &ExportSettings,
    shadow: Option<&Shadow>,
) -> Result<Exported, ExportError> {
    let (options, used_build) = check(&design.scene, settings)?;
    if let Some(level) = settings.threshold_gray {
        let thresholded = threshold_gray(design, &used_build, level)?;
        // The shadow rendered earlier is the gray design's, not the slabs'.
        return export_from(&thresholded, settings, &options, used_build, None);
    }
    export_from(design, settings, &options, used_build, shadow)
}

/// `--threshold-gray`: the design with every gray layer made binary at `level` (a cell of a
/// lower level is a blocker), for an export that writes STL slabs; refused where it would do
/// nothing (no gray layer, or film, whose gray layers are halftoned) or `level` is 0.
/// Refuse `--threshold-gray LEVEL` where it cannot apply: level 0, a design without gray
/// layers (`has_gray`), or a build that writes no STL. `run` asks before optimising.
pub(crate) fn check_threshold(
    level: u8,
    has_gray: bool,
    used: &build::UsedBuild,
) -> Result<(), ExportError> {
    if level == 0 {
        return Err(ExportError::Invalid(
            "--threshold-gray 0 would make every cell a portal; give a level from 1 to 255 (a cell below it is a blocker)".into(),
        ));
    }
    if !has_gray {
        return Err(ExportError::Invalid(
            "--threshold-gray: the design has no gray layer to threshold".into(),
        ));
    }
    if !used.stl {
        return Err(ExportError::Invalid(format!(
            "--threshold-gray: the design's {} build prints its gray layers as halftoned sheets, not STL; drop the flag",
            used.kind
        )));
    }
    Ok(())
}

fn threshold_gray(
    design: &Design,
    used: &build::UsedBuild,
    level: u8,
) -> Result<Design, ExportError> {
    check_threshold(level, design.has_gray(), used)?;
    let mut d = design.clone();
    for (k, g) in design.gray.iter().enumerate() {
        if let Some(g) = g {
            d.layers[k].blocker = g.level.iter().map(|&l| l < level).collect();
        }
    }
    d.gray = Vec::new();
    Ok(d)
}

/// [`export_with`] once `--threshold-gray` is resolved.
fn export_from(
    design: &Design,
    settings: &ExportSettings,
    options: &crate::export::ExportOptions,
    used_build: build::UsedBuild,
    shadow: Option<&Shadow>,
) -> Result<Exported, ExportError> {
    let options = options.clone();
    build::check_stl_layers(design, &used_build)?;
    if design.has_gray() && used_build.kind == "film" {
        halftone::check_dpi(&design.scene, options.dpi)?;
    }
    let opts = &options;
    // Heights are snapped on the scene before optimising, never here: with `lego` every layer
    // must already be on its plate (`lego::check_on_plates`).
    let scene = printed_scene(&design.scene, settings)?;
    let design = &Design {
        scene: scene.clone(),
        ..design.clone()
    };
    let snaps = if settings.lego {
        lego::check_on_plates(&scene, opts)?
    } else {
        Vec::new()
    };
    let layers = stl::layers(&scene, &design.layers, opts)?;
    let placed = design.clone();
    let name = design
        .provenance
        .get("method")
        .and_then(|m| m.as_str())
        .map(|m| format!("softshadow {m}"))
        .unwrap_or_else(|| "softshadow".into());
    let sheet_options = SheetOptions {
        page: settings.page,
        mirror: settings.mirror,
        name,
        frame: Some(opts.clone()),
        dpi: opts.dpi,
        ..SheetOptions::default()
    };
    let mut files = FileSet::new();
    let (sheet_files, pages) = sheets::export_counted(&placed, &sheet_options)?;
    files.merge("", sheet_files);
    // Film: the tone-calibration page, screened as the layers are.
    if used_build.kind == "film" {
        let page = settings.page.size_mm();
        files.add(
            "calibration.pdf",
            halftone::calibration::pdf(&scene, opts.dpi, page),
        );
        files.add(
            "calibration.svg",
            halftone::calibration::svg(&scene, opts.dpi, page),
        );
    }
    let shadow = match shadow {
        Some(s) if settings.options.film_curve.is_none() => s.clone(),
        _ => Renderer::new(&scene).physical_mixed(&design.layers, &design.gray),
    };
    let [w, h] = scene.screen.pixels;
    files.add(
        "shadow.png",
        imageio::encode_light_png(w, h, &shadow.brightness()),
    );
    // Light groups: `shadow.png` is every light at once; each lighting's own shadow beside it.
    let lightings = (scene.has_groups() && !design.has_gray())
        .then(|| leds::lighting_shadows(&scene, &design.layers));
    for (name, bytes) in lightings.iter().flatten() {
        files.add(name.clone(), bytes.clone());
    }
    let metrics = design
        .target
        .as_ref()
        .map(|t| Metrics::compare(&shadow.brightness(), t, w, h));

    // The glTF shows the meshes as built: slab [z, z + thickness], grown blockers, the frame
    // out to the wall and the tabs (film: sheets of the film's thickness).
    let meshes: Vec<&TriMesh> = layers.iter().map(|l| &l.mesh.mesh).collect();
    // (The per-lighting scenes reuse the shadows just made: one render of the panel, not two.)
    let glb = gltf::scene_glb_with(
        &placed,
        &meshes,
        &shadow,
        &gltf::GltfOptions::default(),
        lightings.as_deref(),
    )?;
    files.add("scene.glb", glb);

    // Every layer is on its plate already (checked above): nothing moved, the shadow is the
    // design's own.
    let lego_summary = settings.lego.then(|| LegoSummary {
        snapped: snaps.clone(),
        on_plates: true,
    });
    let body = lego::Body::for_scene(&scene, opts);
    let plan = lego::plan(&scene, &body, opts);
    files.add("lego/plan.json", plan.to_json().into_bytes());
    files.add("lego/body.ldr", lego::ldraw::body_ldr(&plan).into_bytes());
    files.add(
        "lego/bricklink.xml",
        lego::bricklink::wanted_list(&plan).into_bytes(),
    );
    // The clearance coupon is a print at the layers' thickness: none for film.
    let mut coupon_summary = None;
    let mut print_plan = None;
    if used_build.stl {
        let coupon = lego::coupon(opts)?;
        // The 3MF: every layer and the coupon laid out on the bed, with the slicer settings.
        let mut meshes = meshes.clone();
        meshes.push(&coupon.mesh);
        let (pp, print_files) =
            print::plan(&scene, opts, &settings.bed.unwrap_or_default(), &meshes)?;
        for (path, bytes) in print_files {
            files.add(path, bytes);
        }
        print_plan = Some(pp);
        let coupon_stl = stl::stl_bytes(&coupon.mesh);
        coupon_summary = Some(CouponSummary {
            file: "lego/coupon.stl",
            clearances_mm: lego::COUPON_CLEARANCES.to_vec(),
            triangles: coupon.mesh.triangles.len(),
            vertices: coupon.mesh.vertices.len(),
            bytes: coupon_stl.len(),
            volume_mm3: volume(&coupon.mesh),
            bodies: 1,
            euler_number: 2 * (1 - lego::COUPON_CLEARANCES.len() as i64),
        });
        files.add("lego/coupon.stl", coupon_stl);
    }
    // The LEDs: today one lighting, every LED white. A design with light groups passes its
    // lightings here instead (one linear RGB per light, in `Scene::light_positions` order).
    // A scene with light groups drives one pattern per lighting.
    let lightings = if scene.light_groups.is_empty() {
        leds::white_lighting(&scene)
    } else {
        scene.lighting_colours()
    };
    let led_plan = leds::plan(&scene, &lightings, &settings.leds)?;
    for (path, bytes) in led_plan.files() {
        files.add(path, bytes);
    }
    let bill = print::bom::bom(
        &scene,
        print_plan.as_ref(),
        pages,
        settings.page.name(),
        &plan,
        &led_plan,
    );
    let mut plan_md = plan.to_markdown(&snaps);
    // A film lamp is built from the sheets: say which sheet goes into which course.
    if used_build.kind == "film" {
        plan_md.push_str(&sheets::plan_section(&placed, &sheet_options, &plan)?);
    }
    plan_md.push_str(&bill.to_markdown(print_plan.as_ref()));
    files.add("lego/plan.md", plan_md.into_bytes());

    let mut layer_summaries = Vec::new();
    // Film is printed as sheets: its layers are meshed for the glTF only, never written as STL.
    let stl_layers = if used_build.stl { layers } else { Vec::new() };
    for l in stl_layers {
        let file = format!("stl/layer-{:02}.stl", l.layer);
        let m = &l.mesh;
        let lost = m.ideal_open_mm2 - m.open_mm2;
        layer_summaries.push(LayerSummary {
            layer: l.layer,
            file: file.clone(),
            z_mm: scene.layers[l.layer].z,
            triangles: m.mesh.triangles.len(),
            vertices: m.mesh.vertices.len(),
            triangles_without_merging: m.unmerged_triangles,
            bytes: l.stl.len(),
            print_size_mm: m.size_mm,
            volume_mm3: volume(&m.mesh),
            open_area_mm2: m.open_mm2,
            designed_open_area_mm2: m.ideal_open_mm2,
            open_area_lost_mm2: lost,
            open_area_lost_percent: if m.ideal_open_mm2 > 0.0 {
                100.0 * lost / m.ideal_open_mm2
            } else {
                0.0
            },
            bodies: l.topology.bodies,
            floating_pieces: l.topology.floating,
            holes: l.topology.holes,
            euler_number: l.topology.euler(),
        });
        files.add(file, l.stl);
    }

    let summary = ExportSummary {
        format: FORMAT,
        options: OptionsSummary {
            thickness_mm: opts.thickness,
            growth_mm: opts.growth,
            frame_width_mm: opts.frame_width,
            tab_studs: opts.tab_studs,
            clearance_mm: opts.clearance,
            lego: settings.lego,
            page: settings.page.name(),
            mirror: settings.mirror,
            bed: settings.bed.unwrap_or_default().name(),
            dpi: opts.dpi,
            threshold_gray: settings.threshold_gray,
        },
        build: used_build,
        scene,
        layers: layer_summaries,
        shadow: "shadow.png",
        metrics,
        lego: lego_summary,
        coupon: coupon_summary,
        print: print_plan,
        bom: bill,
        leds: LedSummary::of(&led_plan),
    };
    files.add("export.json", summary.to_json().into_bytes());
    Ok(Exported {
        summary,
        plan,
        leds: led_plan,
        files,
    })
}
