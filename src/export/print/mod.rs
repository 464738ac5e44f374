//! What to print and how: the printed layers (and the clearance coupon) laid out on the beds of
//! a `--bed WxH` printer, one 3MF project per file with PrusaSlicer's settings (a layer height
//! that divides the thickness exactly, 100 % infill, no supports, opaque filament) and the
//! filament and time each part needs, estimated from its volume. No I/O: the 3MF is bytes.
//!
//! A part that fits no bed is listed and left out of the plates (its STL is still written);
//! when even the smallest layer does not fit, the export is refused before any work
//! ([`check`]). Estimates come from the mesh volume alone, so they are the same for the same
//! design; the G-code's own figures come from slicing (`scripts/checks/slice_3mf.py`).

pub mod bom;
pub mod estimate;
pub mod pack;
pub mod threemf;

use std::borrow::Borrow;

use std::str::FromStr;

use serde::Serialize;

use super::lego::{self, Body};
use super::mesh::RectUm;
use super::{ExportError, ExportOptions, TriMesh};
use crate::scene::Scene;

pub use estimate::{Estimate, Material};
pub use pack::{Placement, Plate};

/// The print bed, in mm (width along x, depth along y).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bed {
    pub width_mm: f64,
    pub depth_mm: f64,
}

impl Default for Bed {
    /// 250 × 210 mm: the bed of the common Prusa i3 MK3/MK4 class of printers.
    fn default() -> Bed {
        Bed {
            width_mm: 250.0,
            depth_mm: 210.0,
        }
    }
}

/// Largest bed side accepted, in mm (a 2 m printer is a room, not a bed).
pub const MAX_BED_MM: f64 = 2000.0;

/// `WxH` in mm, e.g. `250x210`.
impl FromStr for Bed {
    type Err = String;
    fn from_str(s: &str) -> Result<Bed, String> {
        let bad = || format!("{s:?} is not WIDTHxDEPTH in mm (e.g. 250x210)");
        let (w, h) = s.to_ascii_lowercase().split_once('x').map_or_else(
            || Err(bad()),
            |(w, h)| Ok((w.trim().to_string(), h.trim().to_string())),
        )?;
        let w: f64 = w.parse().map_err(|_| bad())?;
        let h: f64 = h.parse().map_err(|_| bad())?;
        if !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0) {
            return Err(format!("{s:?}: bed width and depth must be positive"));
        }
        if w > MAX_BED_MM || h > MAX_BED_MM {
            return Err(format!("{s:?}: bed sides must be at most {MAX_BED_MM} mm"));
        }
        Ok(Bed {
            width_mm: w,
            depth_mm: h,
        })
    }
}

impl Bed {
    pub fn name(&self) -> String {
        format!("{}x{} mm", self.width_mm, self.depth_mm)
    }
}

/// Layer heights a slicer is asked for: 0.05 to 0.35 mm in steps of 0.01 mm (what FDM printer
/// profiles offer for a 0.4 mm nozzle).
pub const LAYER_HEIGHT_RANGE_MM: [f64; 2] = [0.05, 0.35];
/// How far the printed slab (layers × height) may differ from the thickness, relative.
pub const LAYER_TOLERANCE: f64 = 0.01;

/// The slicer's layer height for a slab `thickness` mm thick: a multiple of 0.01 mm in
/// [`LAYER_HEIGHT_RANGE_MM`] whose whole number of layers makes the thickness exactly when one
/// does (the nearest to 0.2 mm among those), else the one with the least error within
/// [`LAYER_TOLERANCE`]. The first layer is the same height, so the slab is `layers × height`.
/// Returns (height in mm, layers).
pub fn layer_height(thickness: f64) -> Result<(f64, usize), ExportError> {
    let t_um = (thickness * 1000.0).round() as i64;
    // (error in µm, distance from the usual 0.2 mm in µm, height in µm, layers)
    let mut best: Option<(i64, i64, i64, i64)> = None;
    for h_um in (50..=350).step_by(10) {
        let n = ((t_um as f64 / h_um as f64).round() as i64).max(1);
        let err = (n * h_um - t_um).abs();
        let key = (err, (h_um - 200).abs(), h_um, n);
        if best.is_none_or(|b| (key.0, key.1) < (b.0, b.1)) {
            best = Some(key);
        }
    }
    let (err, _, h_um, n) = best.expect("the range is not empty");
    if err as f64 > LAYER_TOLERANCE * t_um as f64 {
        return Err(ExportError::Invalid(format!(
            "--thickness {} mm: no layer height from {} to {} mm (steps of 0.01 mm) prints it within {} % (the nearest, {} × {} mm, makes {} mm); choose a thickness that is a whole number of printable layers, e.g. {} mm",
            super::show(thickness),
            LAYER_HEIGHT_RANGE_MM[0],
            LAYER_HEIGHT_RANGE_MM[1],
            LAYER_TOLERANCE * 100.0,
            n,
            h_um as f64 / 1000.0,
            (n * h_um) as f64 / 1000.0,
            ((t_um as f64 / 200.0).round().max(1.0) * 0.2 * 1000.0).round() / 1000.0
        )));
    }
    Ok((h_um as f64 / 1000.0, n as usize))
}

/// One part to print: what it is and its footprint on the bed (mm, before any rotation).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Part {
    /// A name that says what the part is and where it goes.
    pub name: String,
    /// The layer it is, or `None` for the coupon.
    pub layer: Option<usize>,
    pub size_mm: [f64; 2],
}

/// The footprint of layer `k` as printed: frame out to the wall and the four tabs, in mm.
pub fn layer_size(scene: &Scene, k: usize, body: &Body, opts: &ExportOptions) -> [f64; 2] {
    let fp = lego::footprint(scene, k, body, opts);
    let mut r: RectUm = fp.frame_outer;
    for t in &fp.tabs {
        r = RectUm {
            x0: r.x0.min(t.x0),
            y0: r.y0.min(t.y0),
            x1: r.x1.max(t.x1),
            y1: r.y1.max(t.y1),
        };
    }
    [(r.x1 - r.x0) as f64 / 1000.0, (r.y1 - r.y0) as f64 / 1000.0]
}

/// Where a layer goes, in words: "top, nearest the lights" … "bottom, nearest the screen".
pub fn layer_name(scene: &Scene, k: usize) -> String {
    let z = scene.layers[k].z;
    let n = scene.layers.len();
    // Rank by height: 1 = nearest the lights.
    let rank = scene.layers.iter().filter(|l| l.z > z).count() + 1;
    let place = if n == 1 {
        String::new()
    } else if rank == 1 {
        " top, nearest the lights".into()
    } else if rank == n {
        " bottom, nearest the screen".into()
    } else {
        format!(" {rank} of {n} from the top")
    };
    format!("layer-{k:02} z={z:.1}mm{place}")
}

/// The parts of an export: every layer, then the coupon.
pub fn parts(scene: &Scene, opts: &ExportOptions) -> Vec<Part> {
    let body = Body::for_scene(scene, opts);
    let mut out: Vec<Part> = (0..scene.layers.len())
        .map(|k| Part {
            name: layer_name(scene, k),
            layer: Some(k),
            size_mm: layer_size(scene, k, &body, opts),
        })
        .collect();
    out.push(Part {
        name: "coupon (clearance test, print first)".into(),
        layer: None,
        size_mm: COUPON_SIZE_MM,
    });
    out
}

/// The clearance coupon's footprint, from the coupon's own outline.
pub use super::lego::COUPON_SIZE_MM;

/// Refuse a thickness no printable layer height makes and a bed given (`Some`) on which no
/// layer fits (both before any work: `run` calls this through `pipeline::check_export`). On the
/// default bed (`None`) a layer too big is only reported ([`PrintPlan::warnings`]), so the
/// paper's 416 mm layers still export their STLs.
pub fn check(scene: &Scene, opts: &ExportOptions, bed: Option<&Bed>) -> Result<(), ExportError> {
    layer_height(opts.thickness)?;
    let Some(bed) = bed else {
        return Ok(());
    };
    let parts = parts(scene, opts);
    let layers: Vec<&Part> = parts.iter().filter(|p| p.layer.is_some()).collect();
    if !layers.iter().any(|p| pack::fits(p.size_mm, bed)) {
        let smallest = layers
            .iter()
            .min_by(|a, b| (a.size_mm[0] * a.size_mm[1]).total_cmp(&(b.size_mm[0] * b.size_mm[1])))
            .expect("a scene has layers");
        return Err(ExportError::Invalid(format!(
            "--bed {}: no layer fits; the smallest, {}, is {:.1} × {:.1} mm with its frame and tabs",
            bed.name(),
            smallest.name,
            smallest.size_mm[0],
            smallest.size_mm[1]
        )));
    }
    Ok(())
}

/// The print: bed, layer height, plates and the parts that fit none.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PrintPlan {
    pub bed_mm: [f64; 2],
    pub layer_height_mm: f64,
    pub first_layer_height_mm: f64,
    /// Layers of the slicer per part (× layer height = the thickness).
    pub layers_per_part: usize,
    pub thickness_mm: f64,
    pub material: Material,
    /// `print/layers.3mf`, then one file per plate when there is more than one.
    pub files: Vec<String>,
    pub plates: Vec<Plate>,
    /// Parts larger than the bed: left out of the 3MF (their STL is still written).
    pub too_big: Vec<Part>,
    pub estimates: Vec<Estimate>,
}

impl PrintPlan {
    /// One line per part that fits no bed.
    pub fn warnings(&self) -> Vec<String> {
        self.too_big
            .iter()
            .map(|p| {
                format!(
                    "{} is {:.1} × {:.1} mm, larger than the {} × {} mm bed: left out of print/layers.3mf (its STL is written; print it on a larger bed)",
                    p.name, p.size_mm[0], p.size_mm[1], self.bed_mm[0], self.bed_mm[1]
                )
            })
            .collect()
    }
}

/// One file of the print: its path inside the export folder and its bytes.
pub type PrintFile = (String, Vec<u8>);

/// Plan the print and make its 3MF files. `meshes[i]` is part `i` of [`parts`] (layers in
/// order, then the coupon), in the lamp's millimetres.
pub fn plan(
    scene: &Scene,
    opts: &ExportOptions,
    bed: &Bed,
    meshes: &[impl Borrow<TriMesh>],
) -> Result<(PrintPlan, Vec<PrintFile>), ExportError> {
    let (h, n) = layer_height(opts.thickness)?;
    let parts = parts(scene, opts);
    debug_assert_eq!(parts.len(), meshes.len());
    let (plates, too_big) = pack::pack(&parts, bed);
    let material = Material::default();
    let estimates = parts
        .iter()
        .zip(meshes.iter().map(Borrow::borrow))
        .map(|(p, m)| estimate::estimate(&p.name, m, &material, h))
        .collect();
    let settings = threemf::Settings {
        bed: *bed,
        layer_height_mm: h,
        material: material.clone(),
    };
    let mut files = Vec::new();
    let objects: Vec<threemf::Object> = parts
        .iter()
        .zip(meshes.iter().map(Borrow::borrow))
        .map(|(p, m)| threemf::Object {
            name: p.name.clone(),
            mesh: m,
        })
        .collect();
    // The whole print: plate 1 on the bed, each further plate beside it along +x.
    let gap = 20.0;
    let all: Vec<(usize, Placement)> = plates
        .iter()
        .enumerate()
        .flat_map(|(i, pl)| {
            pl.placements.iter().map(move |p| {
                let mut p = p.clone();
                p.x_mm += i as f64 * (bed.width_mm + gap);
                (p.part, p)
            })
        })
        .collect();
    files.push((
        "print/layers.3mf".to_string(),
        threemf::write(&objects, &all, &settings),
    ));
    if plates.len() > 1 {
        for (i, pl) in plates.iter().enumerate() {
            let items: Vec<(usize, Placement)> =
                pl.placements.iter().map(|p| (p.part, p.clone())).collect();
            files.push((
                format!("print/plate-{}.3mf", i + 1),
                threemf::write(&objects, &items, &settings),
            ));
        }
    }
    let plan = PrintPlan {
        bed_mm: [bed.width_mm, bed.depth_mm],
        layer_height_mm: h,
        first_layer_height_mm: h,
        layers_per_part: n,
        thickness_mm: opts.thickness,
        material,
        files: files.iter().map(|f| f.0.clone()).collect(),
        plates,
        too_big,
        estimates,
    };
    Ok((plan, files))
}

#[cfg(test)]
mod tests;
