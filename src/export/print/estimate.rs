//! Filament and time for one printed part, from its mesh volume alone (so the same design gives
//! the same figures): the layers print solid (100 % infill), so the filament is the volume; the
//! time is that volume at a volumetric rate typical of a 0.4 mm nozzle with PrusaSlicer's
//! default speeds, plus a fixed time per layer for travel and layer changes. The G-code's own
//! figures, where PrusaSlicer ran, are in the CI check (`scripts/checks/slice_3mf.py`).

use serde::Serialize;

use super::super::TriMesh;
use super::super::mesh::volume;

/// The filament the 3MF asks for: opaque, because light through translucent plastic would
/// reach the screen where the model says a blocker stops it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Material {
    pub kind: &'static str,
    /// Colour written to the slicer (`filament_colour`).
    pub colour: &'static str,
    pub diameter_mm: f64,
    /// g/cm³.
    pub density: f64,
    pub note: &'static str,
}

impl Default for Material {
    fn default() -> Material {
        Material {
            kind: "PLA",
            colour: "#000000",
            diameter_mm: 1.75,
            density: 1.24,
            note: "opaque black PLA (not translucent or silk: light through the plastic reaches the screen)",
        }
    }
}

/// Average extrusion rate in mm³/s for thin solid parts at a 0.4 mm nozzle and PrusaSlicer's
/// default speeds (perimeters 45–60 mm/s, solid infill 80 mm/s, first layer 30 mm/s at
/// 0.45 × 0.2 mm lines), slowed by the many short lines of a lattice.
pub const RATE_MM3_PER_S: f64 = 1.55;
/// Seconds per slicer layer for the layer change and travel between islands.
pub const SECONDS_PER_LAYER: f64 = 30.0;

/// What one part takes to print.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimate {
    pub part: String,
    pub volume_mm3: f64,
    pub filament_g: f64,
    /// Metres of filament of the material's diameter.
    pub filament_m: f64,
    pub minutes: f64,
}

/// The estimate of `mesh` printed in `material` at `layer_height` mm (as solid).
pub fn estimate(part: &str, mesh: &TriMesh, material: &Material, layer_height: f64) -> Estimate {
    let v = volume(mesh);
    let zmax = mesh
        .vertices
        .iter()
        .map(|p| p[2])
        .fold(f64::NEG_INFINITY, f64::max);
    let zmin = mesh
        .vertices
        .iter()
        .map(|p| p[2])
        .fold(f64::INFINITY, f64::min);
    let layers = ((zmax - zmin) / layer_height).round().max(1.0);
    let area = std::f64::consts::PI * (material.diameter_mm / 2.0).powi(2);
    let round = |x: f64, d: f64| (x * d).round() / d;
    Estimate {
        part: part.to_string(),
        volume_mm3: round(v, 1000.0),
        filament_g: round(v / 1000.0 * material.density, 100.0),
        filament_m: round(v / area / 1000.0, 1000.0),
        minutes: round(
            (v / RATE_MM3_PER_S + layers * SECONDS_PER_LAYER) / 60.0,
            10.0,
        ),
    }
}
