//! The bill of materials of one export: what to print (filament and time per part, from
//! [`super::estimate`]), the film sheets and their paper, the LEGO parts by number, the LED
//! panel with its power supply, and the lamp's final size. Every figure follows from the design
//! and the export's options, so the same design gives the same bill.

use std::fmt::Write as _;

use serde::Serialize;

use super::PrintPlan;
use crate::export::lego::{Plan, parts};
use crate::scene::{Lights, Scene};

/// A WS2812B LED draws up to 20 mA per colour, 60 mA at full white (datasheet), at 5 V.
pub const LED_FULL_WHITE_A: f64 = 0.060;
pub const LED_VOLTS: f64 = 5.0;
/// The brightness a sketch should cap the panel at (64 of 255, FastLED's `setBrightness(64)`):
/// a 16×16 panel at full white draws about 77 W, more than a desk lamp's supply and enough to
/// heat the panel; the shadow needs uniform light, not maximum light.
pub const BRIGHTNESS_CAP: f64 = 64.0 / 255.0;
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
    pub brightness_cap: f64,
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
/// paper, the LEGO plan.
pub fn bom(
    scene: &Scene,
    print: Option<&PrintPlan>,
    pages: usize,
    page: String,
    plan: &Plan,
) -> Bom {
    let led_panel = match &scene.lights {
        Lights::Grid(g) => {
            let leds = g.count[0] * g.count[1];
            let full = leds as f64 * LED_FULL_WHITE_A;
            let capped = full * BRIGHTNESS_CAP;
            let need = capped * SUPPLY_HEADROOM;
            let amps = SUPPLY_AMPS
                .iter()
                .copied()
                .find(|&a| a >= need)
                .unwrap_or(need.ceil());
            let r = |x: f64| (x * 100.0).round() / 100.0;
            Some(LedPanel {
                leds,
                size_mm: g.size,
                volts: LED_VOLTS,
                full_white_amps: r(full),
                full_white_watts: r(full * LED_VOLTS),
                brightness_cap: r(BRIGHTNESS_CAP),
                capped_amps: r(capped),
                supply: [LED_VOLTS, amps],
            })
        }
        Lights::Points(_) => None,
    };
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
                "**LED panel:** {} WS2812B LEDs, {:.0} × {:.0} mm. At full white it draws {:.1} A at {} V ({:.0} W); capped at {:.0} % brightness {:.1} A: a {} V {} A supply.",
                l.leds,
                l.size_mm[0],
                l.size_mm[1],
                l.full_white_amps,
                l.volts,
                l.full_white_watts,
                l.brightness_cap * 100.0,
                l.capped_amps,
                l.supply[0],
                l.supply[1]
            );
        }
        m
    }
}
