//! Fabrication files: STL layer meshes, transparency sheets, a glTF scene, the LEGO frame and plan,
//! the LED patterns and the lamp's sketch.
//!
//! Exporters produce bytes (or write to `impl Write`); the CLI writes them atomically.
//! [`crate::pipeline::export`] runs them all on one design and records what it made in a
//! [`summary::ExportSummary`].
//! [`ExportOptions`] holds every fabrication tolerance as a parameter (thickness, growth, frame,
//! tabs, clearance); [`ExportOptions::check`] refuses the ones the geometry cannot honour before
//! any work starts, so the stages below trust them.

pub mod build;
pub mod frame;
pub mod gltf;
pub mod halftone;
pub mod leds;
pub mod lego;
pub mod mesh;
pub mod print;
pub mod sheets;
pub mod stl;
pub mod summary;

use crate::scene::Scene;

/// A triangle mesh in installation millimetres, vertices welded, triangles wound
/// counter-clockwise seen from outside.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// Why an export was refused.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// An option the geometry cannot honour (growth ≥ half a cell, thickness ≤ 0, a page too
    /// small for any tile, ...). The message names the option and the rule.
    #[error("{0}")]
    Invalid(String),
    /// A mesh broke one of its own invariants (an edge without exactly two faces, cells touching
    /// only at a corner). Never expected; reported instead of writing a broken file.
    #[error("internal mesh error: {0}")]
    Mesh(String),
}

/// Geometry options of the printed layers and of the LEGO frame. Lengths in millimetres.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportOptions {
    /// Printed thickness of every layer (z from 0 to this).
    pub thickness: f64,
    /// How much each blocker square grows on every side, so diagonal neighbours overlap.
    pub growth: f64,
    /// Width of the solid ring around each layer's cell grid.
    pub frame_width: f64,
    /// Width of each tab along its side, in LEGO studs (one tab per side).
    pub tab_studs: usize,
    /// Play per side between printed parts and LEGO (tab width, stud holes).
    pub clearance: f64,
    /// Printer resolution of the halftoned film sheets and calibration page, dots per inch.
    pub dpi: u32,
    /// A measured film tone curve (`--film-curve`) to print with instead of the design's;
    /// its coverage-1 end must agree with the design's `blocker_transmittance`
    /// ([`build::with_film_curve`]).
    pub film_curve: Option<crate::scene::ToneCurve>,
}

impl Default for ExportOptions {
    fn default() -> ExportOptions {
        ExportOptions {
            thickness: 1.2,
            growth: 0.2,
            frame_width: 6.0,
            tab_studs: 2,
            clearance: 0.15,
            dpi: halftone::DEFAULT_DPI,
            film_curve: None,
        }
    }
}

/// Largest clearance per side: beyond it the stud holes would cut through the tab's edge.
pub const MAX_CLEARANCE: f64 = 0.8;

/// Physical ranges of an exported object (docs/reliability.md): every light and every layer
/// corner, frame included, lies within this many mm of the origin on each axis (a 20 m room).
/// Beyond it no loop of the export (LEGO courses, sheet tiles) is bounded by anything useful.
pub const MAX_EXTENT_MM: f64 = 10_000.0;
/// Printed layer thickness range in mm: below 10 µm the mesh's 1 µm lattice cannot hold a
/// sheet, above 100 mm it is a block, not a sheet.
pub const THICKNESS_RANGE_MM: [f64; 2] = [0.01, 100.0];
/// Largest frame ring width in mm.
pub const MAX_FRAME_WIDTH_MM: f64 = 1000.0;

impl ExportOptions {
    /// Refuse options the geometry of `scene` cannot honour; the message names the option.
    pub fn check(&self, scene: &Scene) -> Result<(), ExportError> {
        let bad = |m: String| Err(ExportError::Invalid(m));
        let [t0, t1] = THICKNESS_RANGE_MM;
        if !(self.thickness.is_finite() && self.thickness >= t0 && self.thickness <= t1) {
            return bad(format!(
                "--thickness {} mm must be between {t0} and {t1} mm",
                show(self.thickness)
            ));
        }
        if !(self.frame_width.is_finite()
            && self.frame_width > 0.0
            && self.frame_width <= MAX_FRAME_WIDTH_MM)
        {
            return bad(format!(
                "--frame-width {} mm must be more than 0 and at most {MAX_FRAME_WIDTH_MM} mm",
                show(self.frame_width)
            ));
        }
        check_extent(scene, self.frame_width)?;
        // The cells' own rule (8 dots a side) binds only a design with gray layers
        // ([`crate::pipeline::export`] checks it there); binary film prints outlines.
        halftone::check_dpi_range(self.dpi)?;
        if !(self.growth.is_finite() && mesh::to_um(self.growth) >= 1) {
            return bad(format!(
                "--growth {} must be at least 0.001 mm: without growth diagonal blockers touch only at a corner and the mesh is not manifold",
                self.growth
            ));
        }
        let g = mesh::to_um(self.growth);
        for (k, layer) in scene.layers.iter().enumerate() {
            let min_cell = mesh::min_cell_um(layer);
            if 2 * g >= min_cell {
                return bad(format!(
                    "--growth {} mm must be less than half a cell: layer {k} has cells {:.3} mm wide (growth < {:.3} mm)",
                    self.growth,
                    min_cell as f64 / 1000.0,
                    min_cell as f64 / 2000.0
                ));
            }
        }
        if !(self.frame_width.is_finite() && mesh::to_um(self.frame_width) > g) {
            return bad(format!(
                "--frame-width {} mm must be larger than --growth {} mm",
                self.frame_width, self.growth
            ));
        }
        if self.tab_studs == 0 || self.tab_studs > 64 {
            return bad(format!(
                "--tab-size {} must be between 1 and 64 studs",
                self.tab_studs
            ));
        }
        if !(self.clearance.is_finite() && self.clearance >= 0.0 && self.clearance < MAX_CLEARANCE)
        {
            return bad(format!(
                "--clearance {} mm must be at least 0 and less than {MAX_CLEARANCE} mm",
                self.clearance
            ));
        }
        Ok(())
    }
}

/// A number for a message: plain when it is of a sensible size, in exponent form when not
/// (`1e308`, not 309 digits).
pub(crate) fn show(v: f64) -> String {
    if v.is_finite() && (v == 0.0 || (1e-6..1e7).contains(&v.abs())) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Refuse a scene whose lights or framed layers reach beyond [`MAX_EXTENT_MM`]; run before any
/// other check so that later arithmetic (µm integers, cell widths) cannot overflow.
fn check_extent(scene: &Scene, frame_width: f64) -> Result<(), ExportError> {
    let m = MAX_EXTENT_MM;
    let out = |field: String, v: f64| {
        Err(ExportError::Invalid(format!(
            "scene: {field} reaches {} mm; an exported object must lie within {m} mm of the origin on every axis",
            show(v)
        )))
    };
    for (n, l) in scene.light_positions().iter().enumerate() {
        // Grid lights are reported by the grid's fields, so the message names a scene field.
        let name = |a: usize| match &scene.lights {
            crate::scene::Lights::Grid(_) => [
                "lights.grid (center[0] ± size[0]/2)",
                "lights.grid (center[1] ± size[1]/2)",
                "lights.grid.z",
            ][a]
                .to_string(),
            crate::scene::Lights::Points(_) => format!("lights.points[{n}][{a}]"),
        };
        for (a, v) in l.iter().enumerate() {
            if v.abs() > m {
                return out(name(a), *v);
            }
        }
    }
    for (k, l) in scene.layers.iter().enumerate() {
        for a in 0..2 {
            let reach = l.center[a].abs() + l.size[a] / 2.0 + frame_width;
            if reach.is_nan() || reach > m {
                let field = format!("layers[{k}] (center[{a}] ± size[{a}]/2 + --frame-width)");
                return out(field, reach);
            }
        }
    }
    Ok(())
}
