//! [`ExportSummary`]: what an export made, as a typed value — the options, the scene at the
//! heights used, one [`LayerSummary`] per STL, the shadow's metrics, the LEGO snapping check and
//! the clearance coupon. It is written as `export.json` and read by the run report.

use serde::{Serialize, Serializer};

use crate::metrics::Metrics;
use crate::scene::Scene;

use super::build::UsedBuild;
use super::leds::LedPlan;
use super::lego::Snap;
use super::print::PrintPlan;
use super::print::bom::Bom;

/// The format tag of `export.json`.
pub const FORMAT: &str = "softshadow-export/1";

/// The record of one export (`export.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExportSummary {
    pub format: &'static str,
    pub options: OptionsSummary,
    /// Which build the files make and where its thickness/growth came from.
    pub build: UsedBuild,
    /// The scene as exported.
    pub scene: Scene,
    pub layers: Vec<LayerSummary>,
    /// The design's shadow (the built model).
    pub shadow: &'static str,
    /// That shadow against the design's target, if it has one.
    pub metrics: Option<Metrics>,
    /// The snapping check; written as `{}` when the heights were not snapped.
    #[serde(serialize_with = "empty_when_none")]
    pub lego: Option<LegoSummary>,
    /// The clearance coupon; `null` for film (no STL is written).
    pub coupon: Option<CouponSummary>,
    /// The print (`print/layers.3mf`): bed, layer height, plates, parts too big for the bed,
    /// filament and time per part; `null` for film.
    pub print: Option<PrintPlan>,
    /// The bill of materials: filament and time, film, LEGO parts, LED panel and supply, size.
    pub bom: Bom,
    /// The LED files (`leds/`) and their cap.
    pub leds: LedSummary,
}

/// What `leds/` holds: the plan's wiring, its cap and each lighting's draw.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LedSummary {
    pub patterns: &'static str,
    pub sketch: &'static str,
    pub leds: usize,
    pub wiring: String,
    pub first_led: String,
    pub max_current_a: f64,
    /// The brightness the cap leaves, 0..=255.
    pub brightness: u8,
    /// (name, estimated draw in A) per lighting.
    pub lightings: Vec<(String, f64)>,
}

impl LedSummary {
    /// The summary of `plan`, whose files are `leds/patterns.json` and `leds/lamp/lamp.ino`.
    pub fn of(plan: &LedPlan) -> LedSummary {
        LedSummary {
            patterns: "leds/patterns.json",
            sketch: "leds/lamp/lamp.ino",
            leds: plan.leds,
            wiring: plan.wiring.to_string(),
            first_led: plan.first_led.to_string(),
            max_current_a: plan.max_current_ma as f64 / 1000.0,
            brightness: plan.brightness,
            lightings: plan
                .lightings
                .iter()
                .map(|l| (l.name.clone(), l.current_a))
                .collect(),
        }
    }
}

/// The export's options as written.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptionsSummary {
    pub thickness_mm: f64,
    pub growth_mm: f64,
    pub frame_width_mm: f64,
    pub tab_studs: usize,
    pub clearance_mm: f64,
    pub lego: bool,
    /// The page's name (`A4`, `300x400 mm`, ...).
    pub page: String,
    pub mirror: bool,
    /// The print bed (`250x210 mm`).
    pub bed: String,
    /// The printer resolution of the film sheets' halftones and calibration page, in dots per
    /// inch (`--dpi`; recorded for every export, used where a layer is gray).
    pub dpi: u32,
    /// `--threshold-gray`: the level below which a gray cell was printed as a blocker in the
    /// STL, `null` when not asked.
    pub threshold_gray: Option<u8>,
}

/// One printed layer: its STL file, mesh size, print size, open area and topology.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LayerSummary {
    pub layer: usize,
    /// Path inside the export folder (`stl/layer-NN.stl`).
    pub file: String,
    pub z_mm: f64,
    pub triangles: usize,
    pub vertices: usize,
    pub triangles_without_merging: usize,
    pub bytes: usize,
    pub print_size_mm: [f64; 3],
    pub volume_mm3: f64,
    pub open_area_mm2: f64,
    pub designed_open_area_mm2: f64,
    pub open_area_lost_mm2: f64,
    pub open_area_lost_percent: f64,
    pub bodies: usize,
    pub floating_pieces: usize,
    pub holes: usize,
    pub euler_number: i64,
}

/// The plate course of each layer in the LEGO body (the heights were snapped before
/// optimising, so nothing moves here).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LegoSummary {
    pub snapped: Vec<Snap>,
    /// Every layer sits on a plate multiple (always true: otherwise the export is refused).
    pub on_plates: bool,
}

/// The clearance coupon (`lego/coupon.stl`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CouponSummary {
    pub file: &'static str,
    pub clearances_mm: Vec<f64>,
    pub triangles: usize,
    pub vertices: usize,
    pub bytes: usize,
    pub volume_mm3: f64,
    pub bodies: usize,
    pub euler_number: i64,
}

fn empty_when_none<S: Serializer>(v: &Option<LegoSummary>, s: S) -> Result<S::Ok, S::Error> {
    match v {
        Some(l) => l.serialize(s),
        None => serde_json::Map::new().serialize(s),
    }
}

impl ExportSummary {
    /// `export.json`: pretty JSON with the keys of every object sorted.
    pub fn to_json(&self) -> String {
        // Through a `Value`, whose maps are sorted, so the file lists keys alphabetically.
        let value = serde_json::to_value(self).expect("summary serialises");
        let mut text = serde_json::to_string_pretty(&value).expect("summary serialises");
        text.push('\n');
        text
    }

    /// One line per printed part too big for the bed (left out of the 3MF).
    pub fn bed_warnings(&self) -> Vec<String> {
        self.print
            .as_ref()
            .map(|p| p.warnings())
            .unwrap_or_default()
    }

    /// A warning naming the layers with pieces not joined to their frame, if any.
    pub fn floating_warning(&self) -> Option<String> {
        // A film sheet holds its islands; only printed layers lose them.
        if !self.build.stl {
            return None;
        }
        let floating: Vec<String> = self
            .layers
            .iter()
            .filter(|l| l.floating_pieces > 0)
            .map(|l| {
                let n = l.floating_pieces;
                let noun = if n == 1 { "piece" } else { "pieces" };
                format!("{} ({n} {noun})", l.layer)
            })
            .collect();
        (!floating.is_empty()).then(|| {
            format!(
                "layers with floating pieces that would fall out of a print: {}; exporting anyway (run softshadow postprocess first)",
                floating.join(", ")
            )
        })
    }

    /// The summary for people, a line each: layer moves and the snapped shadow (with `lego`),
    /// then per layer its triangles, bytes, print size and open area lost.
    pub fn lines(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(lego) = &self.lego {
            for s in &lego.snapped {
                out.push(format!(
                    "layer {}: z {:.1} mm on plate course {} (moved {:+.3} mm)",
                    s.layer, s.snapped_z_mm, s.plates, s.moved_mm
                ));
            }
        }
        // A part larger than the bed, one line each (on stdout: on the default bed the paper's
        // 416 mm layers are expected not to fit, and the export goes on).
        out.extend(self.bed_warnings());
        let l = &self.leds;
        out.push(format!(
            "leds: {} LEDs, {} lighting(s), capped at {} A (brightness {}/255): {}, {}",
            l.leds,
            l.lightings.len(),
            l.max_current_a,
            l.brightness,
            l.patterns,
            l.sketch
        ));
        for l in &self.layers {
            out.push(format!(
                "layer {}: {} triangles, {} bytes, print {:.1} × {:.1} × {:.2} mm, open area lost to growth {:.1} %",
                l.layer,
                l.triangles,
                l.bytes,
                l.print_size_mm[0],
                l.print_size_mm[1],
                l.print_size_mm[2],
                l.open_area_lost_percent
            ));
        }
        out
    }
}
