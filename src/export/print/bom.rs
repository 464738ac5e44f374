//! The bill of materials of one export: what to print (filament and time per part, from
//! [`super::estimate`]), the film sheets and their paper, the LEGO parts by number, the LED
//! panel with its power supply, and the lamp's final size. Every figure follows from the design
//! and the export's options, so the same design gives the same bill.

use std::fmt::Write as _;

use serde::Serialize;

use super::PrintPlan;
use crate::export::leds::{self, LedPlan};
use crate::export::lego::{Plan, parts};
use crate::scene::{Lights, Scene};

/// The LEDs' volts (the plan's figures: [`crate::export::leds`]).
pub const LED_VOLTS: f64 = leds::LED_VOLTS;
/// Headroom of the supply over the capped draw.
const SUPPLY_HEADROOM: f64 = 1.2;
/// Supply sizes sold at 5 V, in amps.
const SUPPLY_AMPS: [f64; 7] = [2.0, 3.0, 4.0, 5.0, 8.0, 10.0, 20.0];

/// The LED panel and its supply.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LedPanel {
    pub leds: usize,
    pub size_mm: [f64; 2],
    pub volts: f64,
    pub full_white_amps: f64,
    pub full_white_watts: f64,
    /// The sketch's current cap (`--max-current`), A.
    pub max_current_amps: f64,
    /// The brightness the cap leaves (the plan's, over 255).
    pub brightness_cap: f64,
    /// The most any lighting draws at that brightness, A.
    pub capped_amps: f64,
    /// A supply for the capped panel: volts, amps.
    pub supply: [f64; 2],
}

/// The film sheets (every design has them; a film build prints only these).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Film {
    pub pages: usize,
    pub page: String,
}

/// The bill of materials.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bom {
    /// Total filament (g) and print time (h) of the parts on plates.
    pub filament_g: f64,
    pub print_hours: f64,
    pub plates: usize,
    pub film: Film,
    /// (BrickLink/LDraw number, name, count), black.
    pub lego: Vec<(String, String, usize)>,
    pub lego_pieces: usize,
    pub led_panel: Option<LedPanel>,
    /// Width, depth and height of the finished lamp (the wall and its mount).
    pub lamp_size_mm: [f64; 3],
}

/// The bill of `scene`'s export: the print plan (none for film), the sheets' page count and
/// paper, the LEGO plan, and the LED plan whose cap (the sketch's) sizes the supply.
pub fn bom(
    scene: &Scene,
    print: Option<&PrintPlan>,
    pages: usize,
    page: String,
    plan: &Plan,
    led_plan: &LedPlan,
) -> Bom {
    let led_panel = Some(led_panel(scene, led_plan));

    let mut lego_parts = Vec::new();
    let mut pieces = 0;
    for (name, n) in &plan.parts {
        if let Some(p) = parts::by_name(name) {
            lego_parts.push((p.number.to_string(), name.clone(), *n));
            pieces += n;
        }
    }
    let (g, min, plates) = print.map_or((0.0, 0.0, 0), |p| {
        let on_plate: Vec<usize> = p
            .plates
            .iter()
            .flat_map(|pl| pl.placements.iter().map(|q| q.part))
            .collect();
        let g: f64 = on_plate.iter().map(|&i| p.estimates[i].filament_g).sum();
        let m: f64 = on_plate.iter().map(|&i| p.estimates[i].minutes).sum();
        (g, m, p.plates.len())
    });
    let top = plan.mount.as_ref().map_or(plan.wall_top_mm, |m| m.top_mm);
    Bom {
        filament_g: (g * 10.0).round() / 10.0,
        print_hours: (min / 60.0 * 10.0).round() / 10.0,
        plates,
        film: Film { pages, page },
        lego: lego_parts,
        lego_pieces: pieces,
        led_panel,
        lamp_size_mm: [plan.body_outer_mm[0], plan.body_outer_mm[1], top],
    }
}

/// The LEDs and their supply, from the plan the sketch drives: the supply delivers the worst
/// lighting's capped draw with headroom, so the bill and the sketch share one cap.
fn led_panel(scene: &Scene, led_plan: &LedPlan) -> LedPanel {
    let size_mm = match &scene.lights {
        Lights::Grid(g) => g.size,
        // A strip: the extent of its lights.
        Lights::Points(p) => {
            let span = |k: usize| {
                let lo = p.iter().map(|q| q[k]).fold(f64::INFINITY, f64::min);
                let hi = p.iter().map(|q| q[k]).fold(f64::NEG_INFINITY, f64::max);
                hi - lo
            };
            [span(0), span(1)]
        }
    };
    let full = led_plan.full_white_a();
    let capped = led_plan.worst_current_a();
    let need = capped * SUPPLY_HEADROOM;
    let amps = SUPPLY_AMPS
        .iter()
        .copied()
        .find(|&a| a >= need)
        .unwrap_or(need.ceil());
    let r = |x: f64| (x * 100.0).round() / 100.0;
    LedPanel {
        leds: led_plan.leds,
        size_mm,
        volts: LED_VOLTS,
        full_white_amps: r(full),
        full_white_watts: r(full * LED_VOLTS),
        max_current_amps: led_plan.max_current_ma as f64 / 1000.0,
        brightness_cap: (led_plan.brightness as f64 / 255.0 * 1000.0).round() / 1000.0,
        capped_amps: r(capped),
        supply: [LED_VOLTS, amps],
    }
}

impl Bom {
    /// The bill as a Markdown section (appended to `lego/plan.md`).
    pub fn to_markdown(&self, print: Option<&PrintPlan>) -> String {
        let mut m = String::from("\n## Bill of materials\n\n");
        let [w, d, h] = self.lamp_size_mm;
        let _ = writeln!(m, "Finished lamp: {w:.0} × {d:.0} mm, {h:.1} mm tall.\n");
        if let Some(p) = print {
            let _ = writeln!(
                m,
                "**Print** ({} plate(s) of {} × {} mm, `print/layers.3mf`): {} layers of {} mm (first layer the same), 100 % infill, no supports, {}.\n",
                self.plates,
                p.bed_mm[0],
                p.bed_mm[1],
                p.layers_per_part,
                p.layer_height_mm,
                p.material.note
            );
            let _ = writeln!(
                m,
                "| part | filament (g) | filament (m) | time (min, estimate) |"
            );
            let _ = writeln!(m, "|---|---|---|---|");
            for e in &p.estimates {
                let _ = writeln!(
                    m,
                    "| {} | {:.1} | {:.2} | {:.0} |",
                    e.part, e.filament_g, e.filament_m, e.minutes
                );
            }
            let _ = writeln!(
                m,
                "\nOn the plates: {:.1} g, about {:.1} h (from the volume; the slicer's own figure may differ).\n",
                self.filament_g, self.print_hours
            );
            for t in &p.too_big {
                let _ = writeln!(
                    m,
                    "- **{}** ({:.1} × {:.1} mm) does not fit the bed: not in the 3MF.",
                    t.name, t.size_mm[0], t.size_mm[1]
                );
            }
        }
        let _ = writeln!(
            m,
            "**Film sheets:** {} page(s) of {} (`sheets.pdf`, print at 100 %).\n",
            self.film.pages, self.film.page
        );
        let _ = writeln!(
            m,
            "**LEGO:** {} pieces, all black (`bricklink.xml` is the wanted list).\n",
            self.lego_pieces
        );
        if let Some(l) = &self.led_panel {
            let _ = writeln!(
                m,
                "**LED panel:** {} WS2812B LEDs, {:.0} × {:.0} mm. At full white it draws {:.1} A at {} V ({:.0} W); the sketch (`leds/lamp/lamp.ino`) caps it at {} A, {:.0} % brightness, {:.2} A at most: a {} V {} A supply.",
                l.leds,
                l.size_mm[0],
                l.size_mm[1],
                l.full_white_amps,
                l.volts,
                l.full_white_watts,
                l.max_current_amps,
                l.brightness_cap * 100.0,
                l.capped_amps,
                l.supply[0],
                l.supply[1]
            );
        }
        m
    }
}
