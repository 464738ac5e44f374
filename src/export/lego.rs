//! The LEGO lamp body: the frame with tabs that every layer carries, layer heights snapped to
//! plate multiples, and a build plan (courses, which course holds which layer, where the LED
//! panel sits, a parts list). LEGO dimensions: docs/fabrication.md. (A little over 600 lines:
//! the body, the frames, the plan and the coupon share one wall geometry.)
//!
//! The body is a rectangular wall of 1-stud-wide bricks standing on the screen plane (z = 0)
//! around all layers. Each layer's frame has one tab per side, `tab_studs` studs wide, that
//! passes through a gap left in the wall's course at the layer's height and rests on the studs of
//! the course below: the tab has a square hole over each of those studs. So a layer's `z` is the
//! bottom face of its sheet, and it sits on a course top, a multiple of the plate height.

use serde::Serialize;

pub use super::frame::{footprint, reach};
use super::mesh::{Footprint, RectUm, cell_edges_um, to_um};
use super::{ExportError, ExportOptions};
use crate::scene::Scene;

pub mod bricklink;
pub mod layout;
pub mod ldraw;
pub mod parts;
pub mod picture;

/// Stud pitch (mm).
pub const STUD: f64 = 8.0;
/// Plate height (mm); a brick is three plates.
pub const PLATE: f64 = 3.2;
/// Brick height (mm).
pub const BRICK: f64 = 9.6;
/// Stud diameter (mm).
pub const STUD_DIAMETER: f64 = 4.8;
/// Stud height (mm).
pub const STUD_HEIGHT: f64 = 1.7;

const STUD_UM: i64 = 8000;

/// The wall around the layers, in micrometres: its inner face is `half` from `center` on each
/// axis and it is one stud thick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Body {
    pub center_um: [i64; 2],
    pub half_um: [i64; 2],
}

impl Body {
    /// The smallest wall that clears every layer's frame by the clearance and puts a stud of
    /// the wall under each tab hole (the inner half size is a multiple of the stud pitch, offset
    /// by half a stud for an odd tab width).
    ///
    /// The wall also clears every layer's [`reach`], so a frame that fills the body out to its
    /// wall (see [`footprint`]) stops every ray that could reach the screen beside the grid:
    /// `outside: blocked` holds for the object, not only for the model.
    pub fn for_scene(scene: &Scene, opts: &ExportOptions) -> Body {
        let f = to_um(opts.frame_width);
        let mut lo = [i64::MAX; 2];
        let mut hi = [i64::MIN; 2];
        for (k, layer) in scene.layers.iter().enumerate() {
            let (ex, ey) = cell_edges_um(layer);
            let r = reach(scene, k, opts.thickness);
            lo[0] = lo[0].min(ex[0] - f).min(r.x0);
            lo[1] = lo[1].min(ey[0] - f).min(r.y0);
            hi[0] = hi[0].max(ex[ex.len() - 1] + f).max(r.x1);
            hi[1] = hi[1].max(ey[ey.len() - 1] + f).max(r.y1);
        }
        let center_um = [(lo[0] + hi[0]).div_euclid(2), (lo[1] + hi[1]).div_euclid(2)];
        let need = |a: usize| (hi[a] - lo[a] + 1) / 2 + to_um(opts.clearance);
        let offset = if opts.tab_studs % 2 == 1 {
            STUD_UM / 2
        } else {
            0
        };
        let snap = |v: i64| {
            let mut k = (v - offset + STUD_UM - 1).div_euclid(STUD_UM);
            if k * STUD_UM + offset < v {
                k += 1;
            }
            k * STUD_UM + offset
        };
        Body {
            center_um,
            half_um: [snap(need(0)), snap(need(1))],
        }
    }

    /// Wall length per side in studs, corners included: (along x, along y).
    pub fn outer_studs(&self) -> [usize; 2] {
        [
            (2 * self.half_um[0] / STUD_UM + 2) as usize,
            (2 * self.half_um[1] / STUD_UM + 2) as usize,
        ]
    }

    /// The centre in mm.
    pub fn center_mm(&self) -> [f64; 2] {
        self.center_um.map(|v| v as f64 / 1000.0)
    }

    /// Half the inner size in mm.
    pub fn half_mm(&self) -> [f64; 2] {
        self.half_um.map(|v| v as f64 / 1000.0)
    }
}

/// How far one layer moved when its height was snapped to a plate multiple.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Snap {
    pub layer: usize,
    pub z_mm: f64,
    pub snapped_z_mm: f64,
    pub moved_mm: f64,
    /// Plates from the base (z = 0) to the course top the sheet rests on.
    pub plates: usize,
}

/// Snap every layer's height (the bottom of its sheet) to the nearest plate multiple above the
/// base, keeping the layers on distinct plates with room for the sheet below the next one and
/// below the lights. Returns the snapped scene and how far each layer moved.
pub fn snap_heights(
    scene: &Scene,
    opts: &ExportOptions,
) -> Result<(Scene, Vec<Snap>), ExportError> {
    let lowest_light = scene
        .light_positions()
        .iter()
        .map(|l| l[2])
        .fold(f64::INFINITY, f64::min);
    // A sheet occupies its plate course; the next layer must start at least one plate higher,
    // and more if the sheet is thicker than a plate.
    let gap = (opts.thickness / PLATE).ceil().max(1.0) as usize;
    let mut order: Vec<usize> = (0..scene.layers.len()).collect();
    order.sort_by(|&a, &b| scene.layers[a].z.total_cmp(&scene.layers[b].z));
    let mut plates = vec![0usize; scene.layers.len()];
    let mut next_free = 1usize;
    for &k in &order {
        let want = (scene.layers[k].z / PLATE).round().max(1.0) as usize;
        let p = want.max(next_free);
        plates[k] = p;
        next_free = p + gap;
    }
    let mut out = scene.clone();
    let mut snaps = Vec::new();
    for (k, layer) in out.layers.iter_mut().enumerate() {
        // 32·n / 10 is the double nearest to n·3.2 (n·3.2 itself can be off by an ulp).
        let z = (plates[k] * 32) as f64 / 10.0;
        if z + opts.thickness >= lowest_light {
            return Err(ExportError::Invalid(format!(
                "--lego: layer {k} snapped to z = {z:.1} mm does not fit below the lights at z = {lowest_light} mm"
            )));
        }
        snaps.push(Snap {
            layer: k,
            z_mm: layer.z,
            snapped_z_mm: z,
            moved_mm: ((z - layer.z) * 1e6).round() / 1e6,
            plates: plates[k],
        });
        layer.z = z;
    }
    let out = Scene::new(out).map_err(|e| ExportError::Invalid(format!("--lego: {e}")))?;
    Ok((out, snaps))
}

/// [`snap_heights`] with the thickness of the scene's own build (the export's default 1.2 mm for
/// a scene without one): what `optimize --lego` and `run --lego` do to the scene *before*
/// optimising, so the design is made at the heights the LEGO body holds it at.
pub fn snap_scene(scene: &Scene) -> Result<(Scene, Vec<Snap>), ExportError> {
    let opts = ExportOptions {
        thickness: scene
            .build
            .map_or(ExportOptions::default().thickness, |b| b.thickness()),
        ..ExportOptions::default()
    };
    snap_heights(scene, &opts)
}

/// Check that every layer already sits on a plate (snapping would move none of them); `export
/// --lego` refuses otherwise, because moving a layer after optimising changes the shadow the
/// design was optimised for. Returns the (zero) snaps.
pub fn check_on_plates(scene: &Scene, opts: &ExportOptions) -> Result<Vec<Snap>, ExportError> {
    let (_, snaps) = snap_heights(scene, opts)?;
    if let Some(s) = snaps.iter().find(|s| s.moved_mm != 0.0) {
        return Err(ExportError::Invalid(format!(
            "--lego: layer {} at z = {} mm is not on a plate (snapping moves it {:+.3} mm to {:.1} mm), and moving it after optimising changes the shadow: snap the scene before optimising (softshadow optimize --lego or run --lego) and re-optimise",
            s.layer, s.z_mm, s.moved_mm, s.snapped_z_mm
        )));
    }
    Ok(snaps)
}

/// One course of the wall.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Course {
    /// 1-based from the base.
    pub number: usize,
    pub kind: &'static str,
    pub bottom_mm: f64,
    pub top_mm: f64,
    /// The layer whose tabs pass through gaps in this course, if any.
    pub holds_layer: Option<usize>,
    /// Parts of this course: (name, count).
    pub parts: Vec<(String, usize)>,
}

/// The build plan: courses, the LED panel and the parts list.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    pub body_inner_mm: [f64; 2],
    pub body_outer_mm: [f64; 2],
    pub body_center_mm: [f64; 2],
    pub courses: Vec<Course>,
    /// Height of the LED plane (the lights) and of the wall's top.
    pub led_z_mm: f64,
    pub wall_top_mm: f64,
    /// What to shim: with a panel, the spacer between its back and the cross-beams; with point
    /// lights, how far the lowest light is above the wall's top.
    pub led_gap_mm: f64,
    pub led_panel_mm: Option<[f64; 2]>,
    pub tab_studs: usize,
    pub clearance_mm: f64,
    /// (part name, count): the tally of `bricks`, and the LED panel.
    pub parts: Vec<(String, usize)>,
    /// How the LED panel is held (grid lights only).
    pub mount: Option<layout::Mount>,
    /// Every LEGO part placed: what `lego/body.ldr` draws.
    pub bricks: Vec<layout::Brick>,
    pub notes: Vec<String>,
}

fn add_part(parts: &mut Vec<(String, usize)>, name: String, count: usize) {
    if let Some(p) = parts.iter_mut().find(|p| p.0 == name) {
        p.1 += count;
    } else {
        parts.push((name, count));
    }
}

/// Plan the wall for a scene whose layer heights are plate multiples (see [`snap_heights`]).
/// Layers not on a plate multiple are planned at the plate below and listed in `notes`.
/// Every part is placed ([`layout`]); each course's parts and the plan's parts list are the
/// tally of those placements.
pub fn plan(scene: &Scene, body: &Body, opts: &ExportOptions) -> Plan {
    let lights = scene.light_positions();
    let led_z = lights.iter().map(|l| l[2]).fold(f64::INFINITY, f64::min);
    let led_panel = match &scene.lights {
        crate::scene::Lights::Grid(g) => Some(g.size),
        crate::scene::Lights::Points(_) => None,
    };
    let mut notes = Vec::new();
    // Course boundaries in plates: each layer's course starts where its sheet rests.
    let mut holds: Vec<(usize, usize)> = Vec::new();
    for (k, layer) in scene.layers.iter().enumerate() {
        let p = (layer.z / PLATE + 1e-6).floor() as usize;
        if ((p as f64) * PLATE - layer.z).abs() > 1e-6 {
            notes.push(format!(
                "layer {k} at z = {:.3} mm is not on a plate multiple; planned at {:.1} mm (run with --lego to snap it)",
                layer.z,
                p as f64 * PLATE
            ));
        }
        holds.push((p, k));
    }
    holds.sort();
    // A panel's back is a panel's thickness above the LED faces, whether it rests on a ledge
    // inside the wall or hangs under cross-beams on its top: the wall rises to the first plate
    // at or above that, so it hides the panel or carries the beams. Point lights are
    // mounted by the maker: the wall stops at the last plate below the lowest light.
    let top_plates = if led_panel.is_some() {
        ((led_z + layout::PANEL_THICKNESS_MM) / PLATE - 1e-6).ceil() as usize
    } else {
        (led_z / PLATE + 1e-6).floor() as usize
    };
    // The panel rests on a ledge where one fits (layout::choose_ledge): its course must lie
    // above every layer's course and the bridge course over it.
    let panel = layout::Panel::of(scene);
    let lowest = holds.iter().map(|h| h.0 + 2).max().unwrap_or(0);
    let ledge = panel
        .as_ref()
        .and_then(|pn| layout::choose_ledge(body, pn, lowest, top_plates));
    let ledge_plates: Vec<usize> = ledge
        .iter()
        .flat_map(|l| [l.course_plate, l.course_plate + 1])
        .collect();
    let mut courses = Vec::new();
    let mut bricks = Vec::new();
    let mut p = 0usize;
    let gap = opts.tab_studs;
    let mut below_was_gap = false;
    while p < top_plates {
        let holds_layer = holds.iter().find(|h| h.0 == p).map(|h| h.1);
        let next_boundary = holds
            .iter()
            .map(|h| h.0)
            .chain(ledge_plates.iter().copied())
            .filter(|&b| b > p)
            .min()
            .unwrap_or(top_plates)
            .min(top_plates);
        let brick = next_boundary - p >= 3;
        let kind = if brick { "brick" } else { "plate" };
        let number = courses.len() + 1;
        let middle = if holds_layer.is_some() {
            layout::Middle::Gap(gap)
        } else if below_was_gap {
            layout::Middle::Bridge(gap)
        } else if let Some(l) = ledge.as_ref().filter(|l| l.course_plate == p) {
            layout::Middle::Ledge { x: l.x, y: l.y }
        } else {
            layout::Middle::Plain
        };
        let first = bricks.len();
        let bridged = layout::course(body, number, kind, p as f64 * PLATE, middle, &mut bricks);
        if !bridged {
            notes.push(format!(
                "course {number}: no standard {kind} spans the {gap}-stud tab gaps below with a stud to spare on each side; bridge them with longer parts"
            ));
        }
        let mut cparts = Vec::new();
        for b in &bricks[first..] {
            add_part(&mut cparts, b.part.clone(), 1);
        }
        let h = if brick { 3 } else { 1 };
        courses.push(Course {
            number,
            kind,
            bottom_mm: p as f64 * PLATE,
            top_mm: (p + h) as f64 * PLATE,
            holds_layer,
            parts: cparts,
        });
        below_was_gap = holds_layer.is_some();
        p += h;
    }
    if below_was_gap {
        notes.push("the top course holds a layer: nothing bridges its tab gaps".into());
    }
    if opts.thickness > PLATE {
        notes.push(format!(
            "sheets are {:.2} mm thick, more than a plate: a layer's course is a plate course only when the next layer is a plate higher; make the sheets thinner",
            opts.thickness
        ));
    }
    let wall_top = p as f64 * PLATE;
    let inner = body.half_mm().map(|h| 2.0 * h);
    if let Some(s) = led_panel
        && (s[0] > inner[0] + 2.0 * STUD || s[1] > inner[1] + 2.0 * STUD)
    {
        notes.push(format!(
            "the LED panel ({:.0}×{:.0} mm) is larger than the body's outer size; it overhangs the wall",
            s[0], s[1]
        ));
    }
    let number = courses.len() + 1;
    let mount = match (&ledge, &panel) {
        (Some(l), Some(pn)) => Some(layout::ledge(body, l, pn, number, wall_top, &mut bricks)),
        _ => led_panel.map(|s| layout::beams(body, number, s, wall_top, led_z, &mut bricks)),
    };
    if led_panel.is_none() {
        notes.push(format!(
            "point lights: the wall ends at {wall_top:.1} mm, below the lowest light ({led_z:.1} mm); mount the lights at their positions yourself"
        ));
    }
    let mut parts: Vec<(String, usize)> = Vec::new();
    for b in &bricks {
        add_part(&mut parts, b.part.clone(), 1);
    }
    add_part(&mut parts, "LED dot-matrix panel".into(), 1);
    Plan {
        body_inner_mm: inner,
        body_outer_mm: [inner[0] + 2.0 * STUD, inner[1] + 2.0 * STUD],
        body_center_mm: body.center_mm(),
        courses,
        led_z_mm: led_z,
        wall_top_mm: wall_top,
        led_gap_mm: mount.as_ref().map_or(led_z - wall_top, |m| m.spacer_mm),
        led_panel_mm: led_panel,
        tab_studs: opts.tab_studs,
        clearance_mm: opts.clearance,
        parts,
        mount,
        bricks,
        notes,
    }
}

impl Plan {
    /// The plan as JSON (the twin of [`Plan::to_markdown`]).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("plan serialises");
        s.push('\n');
        s
    }

    /// The plan as a Markdown page for the builder.
    pub fn to_markdown(&self, snaps: &[Snap]) -> String {
        use std::fmt::Write;
        let mut m = String::new();
        let _ = writeln!(m, "# LEGO lamp build plan\n");
        let _ = writeln!(
            m,
            "Body: a wall of 1-stud-wide bricks, inner {:.1} × {:.1} mm, outer {:.1} × {:.1} mm, centred at ({:.1}, {:.1}) mm, standing on the screen (z = 0).",
            self.body_inner_mm[0],
            self.body_inner_mm[1],
            self.body_outer_mm[0],
            self.body_outer_mm[1],
            self.body_center_mm[0],
            self.body_center_mm[1]
        );
        let _ = writeln!(
            m,
            "Each layer's sheet has a {}-stud tab in the middle of every side; the tab passes through a {}-stud gap in its course and rests on the studs of the course below (its square holes go over them). The course above bridges each gap with one longer brick that overlaps it on both sides (listed in its parts). Clearance {:.2} mm per side.\n",
            self.tab_studs, self.tab_studs, self.clearance_mm
        );
        if !snaps.is_empty() {
            let _ = writeln!(m, "## Layer heights snapped to plates\n");
            let _ = writeln!(
                m,
                "| layer | designed z (mm) | snapped z (mm) | moved (mm) | plates |"
            );
            let _ = writeln!(m, "|---|---|---|---|---|");
            for s in snaps {
                let _ = writeln!(
                    m,
                    "| {} | {:.3} | {:.1} | {:+.3} | {} |",
                    s.layer, s.z_mm, s.snapped_z_mm, s.moved_mm, s.plates
                );
            }
            let _ = writeln!(m);
        }
        let _ = writeln!(m, "## Courses (bottom up)\n");
        let _ = writeln!(
            m,
            "| course | kind | from z (mm) | to z (mm) | holds | parts |"
        );
        let _ = writeln!(m, "|---|---|---|---|---|---|");
        for c in &self.courses {
            let parts: Vec<String> = c.parts.iter().map(|(n, k)| format!("{k}× {n}")).collect();
            let _ = writeln!(
                m,
                "| {} | {} | {:.1} | {:.1} | {} | {} |",
                c.number,
                c.kind,
                c.bottom_mm,
                c.top_mm,
                c.holds_layer
                    .map(|k| format!("layer {k} (tabs in a gap)"))
                    .unwrap_or_default(),
                parts.join(", ")
            );
        }
        let _ = writeln!(m, "\n## LED panel\n");
        match &self.mount {
            Some(mount) if mount.kind == "ledge" => {
                let _ = writeln!(
                    m,
                    "The lights are at z = {:.1} mm; the wall ends at {:.1} mm. Mount: {}.",
                    self.led_z_mm, self.wall_top_mm, mount.how
                );
            }
            Some(mount) => {
                let _ = writeln!(
                    m,
                    "The lights are at z = {:.1} mm; the wall ends at {:.1} mm. Two cross-beams (two staggered layers of 2-wide plates, at y = {}) span the wall's top: {}.",
                    self.led_z_mm,
                    self.wall_top_mm,
                    mount
                        .beam_y_mm
                        .iter()
                        .map(|y| format!("{y:.0} mm"))
                        .collect::<Vec<_>>()
                        .join(" and "),
                    mount.how
                );
            }
            None => {
                let _ = writeln!(
                    m,
                    "The lights are at z = {:.1} mm and up; the wall ends at {:.1} mm, {:.1} mm below the lowest. Hold each light at its position above the wall.",
                    self.led_z_mm, self.wall_top_mm, self.led_gap_mm
                );
            }
        }
        if let Some(s) = self.led_panel_mm {
            let _ = writeln!(m, "Panel light area: {:.0} × {:.0} mm.", s[0], s[1]);
        }
        let _ = writeln!(
            m,
            "\n## Parts list\n\nAll black (LDraw colour 0, BrickLink colour 11); `body.ldr` places every one, `bricklink.xml` orders them.\n"
        );
        for (n, k) in &self.parts {
            match parts::by_name(n) {
                Some(p) => {
                    let _ = writeln!(m, "- {k}× {n} (part {})", p.number);
                }
                None => {
                    let _ = writeln!(m, "- {k}× {n}");
                }
            }
        }
        if !self.notes.is_empty() {
            let _ = writeln!(m, "\n## Notes\n");
            for n in &self.notes {
                let _ = writeln!(m, "- {n}");
            }
        }
        m
    }
}

/// Stud-hole clearances of the calibration coupon, left (−x) to right (+x), in mm.
pub const COUPON_CLEARANCES: [f64; 5] = [0.05, 0.10, 0.15, 0.20, 0.25];

/// The coupon's solid outline (µm): five studs by 12 mm, 0.1 mm in from the stud grid.
const COUPON_OUTLINE: RectUm = RectUm {
    x0: 100,
    y0: 100,
    x1: COUPON_CLEARANCES.len() as i64 * STUD_UM - 100,
    y1: 12_000,
};

/// The coupon's footprint (mm): what the print layout packs (the one source of its size).
pub const COUPON_SIZE_MM: [f64; 2] = [
    (COUPON_OUTLINE.x1 - COUPON_OUTLINE.x0) as f64 / 1000.0,
    (COUPON_OUTLINE.y1 - COUPON_OUTLINE.y0) as f64 / 1000.0,
];

/// A calibration coupon: a 5-stud strip as thick as the layers, with one square stud hole per
/// clearance of [`COUPON_CLEARANCES`], to press onto a brick and pick `--clearance` before
/// printing the layers. Built by the same mesher as the layers.
pub fn coupon(opts: &ExportOptions) -> Result<super::mesh::LayerMesh, ExportError> {
    // The mesher wants a cell grid: one blocker cell in a solid band beside the holes.
    let layer = crate::scene::Layer {
        z: 1.0,
        size: [4.0, 2.0],
        cells: [1, 1],
        center: [4.0, 10.0],
    };
    let grid = crate::grid::LayerGrid::solid(1, 1);
    let holes = COUPON_CLEARANCES
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            let (x, y) = (STUD_UM / 2 + i as i64 * STUD_UM, STUD_UM / 2);
            let h = to_um(STUD_DIAMETER) / 2 + to_um(c);
            RectUm {
                x0: x - h,
                x1: x + h,
                y0: y - h,
                y1: y + h,
            }
        })
        .collect();
    let fp = Footprint {
        frame_outer: COUPON_OUTLINE,
        tabs: Vec::new(),
        holes,
    };
    let coupon_opts = ExportOptions {
        growth: opts.growth.min(0.5),
        ..opts.clone()
    };
    super::mesh::layer_mesh(&layer, &grid, &fp, &coupon_opts)
}

#[cfg(test)]
mod tests;
