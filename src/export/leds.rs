//! The LED plan of a lamp: for each lighting (one switched state of the panel) and each LED, in
//! the order the data line reaches them, the 8-bit colour the controller pushes after the white
//! balance and the current cap; written as `leds/patterns.json` and as a ready Arduino sketch
//! (`leds/lamp/lamp.ino`, from `templates/lamp.ino`) for a WS2812B panel or strip.
//!
//! The input is a list of lightings, each a name and one linear RGB colour per light in the
//! scene's light order ([`Scene::light_positions`]); [`white_lighting`] is today's one lighting
//! (every LED white). A grid of lights is a matrix panel wired row by row, row-major or
//! serpentine, from one of its corners ([`Corner`]); point lights are a strip in the scene's
//! order. WS2812B PWM is linear in its byte, so the linear colours map straight to bytes, no
//! gamma curve.
//!
//! The cap is one integer formula, done here and again by the sketch at start-up (so a maker who
//! edits the sketch's `MAX_CURRENT_MA` or `WHITE_BALANCE` gets a cap that still holds), and both
//! must give the same bytes: balanced = ⌊(design·balance + 127) / 255⌋, then with brightness
//! `b`, pushed = ⌊balanced·b / 255⌋, where `b` is the largest value in 0..=255 whose worst
//! lighting stays under the cap ([`brightness_for`]). Floors only, so the estimate from `b` is
//! an upper bound of the pushed bytes' draw. The bill of materials sizes its supply from the
//! same plan ([`LedPlan::worst_current_a`]).
//!
//! (Just over 600 lines: the plan, its wiring orders, the current cap, `patterns.json` and the
//! sketch's filled template read together; the unit tests are in `leds/tests.rs`.)

use std::fmt::Write as _;
use std::io::Cursor;
use std::str::FromStr;

use serde::Serialize;

use super::ExportError;
use crate::colour::Transfer;
use crate::design::Png;
use crate::grid::LayerGrid;
use crate::render::lighting::{Lightings, Picture};
use crate::scene::{Lights, Scene};

/// Name of lighting `l`'s own shadow in an export of a scene with light groups.
pub fn lighting_shadow_name(l: usize) -> String {
    format!("shadow-L{l}.png")
}

/// Per lighting of a scene with light groups, its physical shadow (the colour sum of its
/// groups, [`Lightings`]) as an sRGB-encoded PNG named [`lighting_shadow_name`]: in colour when
/// one of its groups is coloured (channels unequal), else gray, as the design's own
/// `shadows/NN.png` of a gray or colour target. The export's `shadow.png` is every light at once.
pub fn lighting_shadows(scene: &Scene, layers: &[LayerGrid]) -> Vec<(String, Vec<u8>)> {
    let n = scene.pixel_count();
    let groups = scene.groups();
    let pictures: Vec<Picture> = (0..scene.lighting_count())
        .map(|l| {
            let coloured = groups.iter().any(|g| {
                g.lighting == l && (g.colour[0] != g.colour[1] || g.colour[1] != g.colour[2])
            });
            Picture {
                channels: vec![vec![0.0; n]; if coloured { 3 } else { 1 }],
            }
        })
        .collect();
    let state = Lightings::new(scene, layers.to_vec(), &pictures, None);
    let [w, h] = scene.screen.pixels;
    (0..pictures.len())
        .map(|l| {
            let png = crate::design::encode_channels(w, h, &state.image(l), Transfer::Srgb);
            (lighting_shadow_name(l), png.bytes)
        })
        .collect()
}

/// A WS2812B's draw per colour channel at full (255), in mA: 20 mA (Worldsemi WS2812B
/// datasheet, "LED characteristic" table: 20 mA per R, G, B emitter), 60 mA at full white, so a
/// 16×16 panel draws 256 × 60 mA = 15.4 A, 77 W at 5 V.
pub const MA_PER_CHANNEL: u32 = 20;
/// Each WS2812B's own controller draws about 1 mA even when dark (Adafruit's NeoPixel
/// Überguide, "Powering NeoPixels"); the cap counts it, since 256 of them are a quarter amp.
pub const IDLE_MA_PER_LED: u32 = 1;
/// The supply voltage of WS2812B LEDs.
pub const LED_VOLTS: f64 = 5.0;
/// Default `--max-current`: 4 A, which a common 5 V 5 A supply delivers with 20 % headroom.
pub const DEFAULT_MAX_CURRENT_A: f64 = 4.0;

/// The cap when none is given: [`DEFAULT_MAX_CURRENT_A`] for every started 256 LEDs (a 16 × 16
/// panel on a 5 V 5 A supply), so that a large panel is not refused for its idle draw alone;
/// at most [`MAX_CURRENT_A`].
pub fn default_max_current(leds: usize) -> f64 {
    (DEFAULT_MAX_CURRENT_A * leds.div_ceil(256).max(1) as f64).min(MAX_CURRENT_A)
}
/// `--max-current` range in A: at most 200 A (a 5 V kilowatt; beyond it this is no lamp).
pub const MAX_CURRENT_A: f64 = 200.0;
/// Default seconds each lighting is shown before the next.
pub const DEFAULT_CYCLE_SECONDS: f64 = 5.0;
/// `--cycle-seconds` range: 0.05 s (faster than that the panel flickers) to one day.
pub const CYCLE_SECONDS_RANGE: [f64; 2] = [0.05, 86_400.0];
/// The data pin of the sketch (pin 6 is Adafruit's example pin, free on every common board).
pub const DATA_PIN: u32 = 6;
/// The most LEDs the sketch drives: the Adafruit NeoPixel library counts them in 16 bits.
pub const MAX_LEDS: usize = u16::MAX as usize;
/// The format tag of `patterns.json`.
pub const FORMAT: &str = "softshadow-leds/1";

/// The sketch's text, with `{{name}}` placeholders filled by [`LedPlan::sketch`].
const SKETCH: &str = include_str!("../../templates/lamp.ino");

/// How the data line runs through a matrix panel's rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Wiring {
    /// Every row from the same side.
    #[default]
    RowMajor,
    /// Every other row backwards (the usual wiring of a WS2812B matrix panel).
    Serpentine,
}

impl std::fmt::Display for Wiring {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Wiring::RowMajor => "row-major",
            Wiring::Serpentine => "serpentine",
        })
    }
}

/// The corner of a matrix panel where LED 0 (the data input) sits, seen from above the lamp
/// (the panel's back, where the DIN arrow is printed), in the scene's axes: top = +y, left = −x,
/// the way the target picture lies on the screen. Rows run along x.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Corner {
    #[default]
    TopLeft,
    TopRight,
    BottomLeft,
    BottomRight,
}

impl Corner {
    pub const NAMES: [&'static str; 4] = ["top-left", "top-right", "bottom-left", "bottom-right"];
    const ALL: [Corner; 4] = [
        Corner::TopLeft,
        Corner::TopRight,
        Corner::BottomLeft,
        Corner::BottomRight,
    ];
}

impl std::fmt::Display for Corner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let k = Corner::ALL.iter().position(|c| c == self).unwrap_or(0);
        f.write_str(Corner::NAMES[k])
    }
}

impl FromStr for Corner {
    type Err = String;
    fn from_str(s: &str) -> Result<Corner, String> {
        let k = Corner::NAMES
            .iter()
            .position(|n| n.eq_ignore_ascii_case(s))
            .ok_or_else(|| {
                format!(
                    "{s:?} is not a corner: {} (seen from above, top = +y)",
                    Corner::NAMES.join(", ")
                )
            })?;
        Ok(Corner::ALL[k])
    }
}

/// `--white-balance R,G,B`: three numbers (each then checked to be in (0, 1] with the other
/// options).
pub fn parse_white_balance(s: &str) -> Result<[f64; 3], String> {
    let bad = || format!("{s:?} is not three numbers R,G,B (e.g. 1,0.9,0.8)");
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    <[f64; 3]>::try_from(v).map_err(|_| bad())
}

/// How the LEDs are wired and driven.
#[derive(Debug, Clone, PartialEq)]
pub struct LedOptions {
    pub wiring: Wiring,
    pub first: Corner,
    /// The most the LEDs may draw together, in A (`--max-current`); `None` is
    /// [`default_max_current`] for the panel's LED count.
    pub max_current_a: Option<f64>,
    /// Per-channel scale of the white balance, each in (0, 1] (`--white-balance R,G,B`).
    pub white_balance: [f64; 3],
    /// Seconds each lighting is shown (`--cycle-seconds`).
    pub cycle_seconds: f64,
}

impl Default for LedOptions {
    fn default() -> LedOptions {
        LedOptions {
            wiring: Wiring::RowMajor,
            first: Corner::TopLeft,
            max_current_a: None,
            white_balance: [1.0; 3],
            cycle_seconds: DEFAULT_CYCLE_SECONDS,
        }
    }
}

/// The LEDs' arrangement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum Layout {
    /// A matrix panel of `columns` (along x) × `rows` (along y).
    Matrix { columns: usize, rows: usize },
    /// A strip in the scene's light order.
    Strip { leds: usize },
}

/// One lighting of the plan, per LED index (the data line's order).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LightingPlan {
    pub name: String,
    /// The design's colour, 8-bit (linear), before balance and cap.
    pub design: Vec<[u8; 3]>,
    /// What the controller pushes: after white balance and the current cap.
    pub leds: Vec<[u8; 3]>,
    /// The estimated draw of `leds`, idle draw included, in A.
    pub current_a: f64,
}

/// The typed LED plan ([`plan`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LedPlan {
    pub format: &'static str,
    pub layout: Layout,
    pub leds: usize,
    pub wiring: Wiring,
    pub first_led: Corner,
    /// The scene light (index into [`Scene::light_positions`]) at each LED index.
    pub light_of_led: Vec<usize>,
    pub max_current_ma: u32,
    /// The white balance as 8-bit scales (255 = unchanged).
    pub white_balance: [u8; 3],
    /// The brightness the cap allows, 0..=255, applied to every lighting alike.
    pub brightness: u8,
    pub ma_per_channel: u32,
    pub idle_ma_per_led: u32,
    pub volts: f64,
    pub cycle_ms: u32,
    pub data_pin: u32,
    pub lightings: Vec<LightingPlan>,
}

/// Today's one lighting: every light white at full (linear 1, 1, 1), named `white`.
pub fn white_lighting(scene: &Scene) -> Vec<(String, Vec<[f64; 3]>)> {
    let n = scene.light_positions().len();
    vec![("white".to_string(), vec![[1.0; 3]; n])]
}

/// Refuse options no panel can honour; the message names the flag.
pub fn check(scene: &Scene, options: &LedOptions) -> Result<(), ExportError> {
    let bad = |m: String| Err(ExportError::Invalid(m));
    let n = scene.light_positions().len();
    if matches!(scene.lights, Lights::Points(_))
        && (options.wiring != Wiring::RowMajor || options.first != Corner::TopLeft)
    {
        return bad(
            "--serpentine and --led-first need a grid of lights; point lights are a strip in the scene's order"
                .into(),
        );
    }
    if n > MAX_LEDS {
        return bad(format!(
            "{n} lights: the sketch's LED library addresses at most {MAX_LEDS} LEDs"
        ));
    }
    let idle_a = (n as u32 * IDLE_MA_PER_LED) as f64 / 1000.0;
    let a = options.max_current_a.unwrap_or(default_max_current(n));
    if !(a.is_finite() && a > idle_a && a <= MAX_CURRENT_A) {
        return bad(format!(
            "--max-current {a} A must be more than the {n} LEDs' idle draw ({idle_a} A) and at most {MAX_CURRENT_A} A"
        ));
    }
    if let Some(w) = options
        .white_balance
        .iter()
        .find(|w| !(w.is_finite() && **w > 0.0 && **w <= 1.0))
    {
        return bad(format!(
            "--white-balance {w}: each channel's scale must be more than 0 and at most 1"
        ));
    }
    let [c0, c1] = CYCLE_SECONDS_RANGE;
    let c = options.cycle_seconds;
    if !(c.is_finite() && c >= c0 && c <= c1) {
        return bad(format!(
            "--cycle-seconds {c} must be between {c0} and {c1} s"
        ));
    }
    Ok(())
}

/// The scene light at each LED index: row by row from `first`, every other row reversed when
/// serpentine; a strip is the scene's order. The scene's grid order is row 0 at +y, x rising
/// ([`crate::scene::grid_light_axes`]).
pub fn light_of_led(layout: Layout, wiring: Wiring, first: Corner) -> Vec<usize> {
    match layout {
        Layout::Strip { leds } => (0..leds).collect(),
        Layout::Matrix { columns, rows } => {
            let (from_top, from_left) = match first {
                Corner::TopLeft => (true, true),
                Corner::TopRight => (true, false),
                Corner::BottomLeft => (false, true),
                Corner::BottomRight => (false, false),
            };
            (0..columns * rows)
                .map(|p| {
                    let (r, k) = (p / columns, p % columns);
                    // A serpentine row runs back the way the one before came.
                    let forward = wiring == Wiring::RowMajor || r % 2 == 0;
                    let left_to_right = forward == from_left;
                    let row = if from_top { r } else { rows - 1 - r };
                    let col = if left_to_right { k } else { columns - 1 - k };
                    row * columns + col
                })
                .collect()
        }
    }
}

/// An 8-bit balance scale: ⌊w·255 + ½⌋, at least 1.
fn balance_byte(w: f64) -> u8 {
    ((w * 255.0).round() as i64).clamp(1, 255) as u8
}

/// A colour channel after white balance: ⌊(v·w + 127) / 255⌋.
pub fn balanced(v: u8, w: u8) -> u32 {
    (v as u32 * w as u32 + 127) / 255
}

/// A balanced channel at brightness `b`: ⌊v·b / 255⌋.
pub fn dimmed(v: u32, b: u8) -> u8 {
    (v * b as u32 / 255) as u8
}

/// The largest brightness in 0..=255 whose estimated draw stays under `max_ma` for a lighting
/// whose balanced channels sum to `worst_sum` on `leds` LEDs: the largest `b` with
/// `worst_sum·b/255 · MA_PER_CHANNEL/255 + leds·IDLE_MA_PER_LED ≤ max_ma`. The sketch computes
/// the same in 64-bit integers.
pub fn brightness_for(worst_sum: u64, leds: u64, max_ma: u64) -> u8 {
    let idle = leds * IDLE_MA_PER_LED as u64;
    if max_ma <= idle {
        return 0;
    }
    if worst_sum == 0 {
        return 255;
    }
    let b = (max_ma - idle) * 255 * 255 / (MA_PER_CHANNEL as u64 * worst_sum);
    b.min(255) as u8
}

/// The estimated draw in mA of the pushed bytes of one lighting (idle draw included).
pub fn current_ma(leds: &[[u8; 3]]) -> f64 {
    let sum: u64 = leds.iter().flatten().map(|&c| c as u64).sum();
    sum as f64 * MA_PER_CHANNEL as f64 / 255.0 + (leds.len() as u64 * IDLE_MA_PER_LED as u64) as f64
}

/// The LED plan of `scene` for `lightings` (name, one linear RGB per light in the scene's light
/// order). A lighting whose strongest channel is above 1 (groups' colours are relative
/// strengths) is scaled so that channel is full; then values are clamped to [0, 1]. Options
/// are checked first ([`check`]); a lighting with the wrong number of colours is refused.
pub fn plan(
    scene: &Scene,
    lightings: &[(String, Vec<[f64; 3]>)],
    options: &LedOptions,
) -> Result<LedPlan, ExportError> {
    check(scene, options)?;
    let n = scene.light_positions().len();
    let layout = match &scene.lights {
        Lights::Grid(g) => Layout::Matrix {
            columns: g.count[0],
            rows: g.count[1],
        },
        Lights::Points(p) => Layout::Strip { leds: p.len() },
    };
    if lightings.is_empty() {
        return Err(ExportError::Invalid("the LED plan needs a lighting".into()));
    }
    let order = light_of_led(layout, options.wiring, options.first);
    let wb = options.white_balance.map(balance_byte);
    let mut designs = Vec::with_capacity(lightings.len());
    for (name, colours) in lightings {
        if colours.len() != n {
            return Err(ExportError::Invalid(format!(
                "lighting {name:?} has {} colours for {n} lights",
                colours.len()
            )));
        }
        let top = colours
            .iter()
            .flatten()
            .filter(|v| v.is_finite())
            .fold(1.0f64, |a, &v| a.max(v));
        let byte = |v: f64| {
            let v = if v.is_nan() {
                0.0
            } else {
                (v / top).clamp(0.0, 1.0)
            };
            (v * 255.0).round() as u8
        };
        let design: Vec<[u8; 3]> = order.iter().map(|&l| colours[l].map(byte)).collect();
        designs.push((name.clone(), design));
    }
    let worst: u64 = designs
        .iter()
        .map(|(_, d)| {
            d.iter()
                .map(|c| (0..3).map(|k| balanced(c[k], wb[k]) as u64).sum::<u64>())
                .sum::<u64>()
        })
        .max()
        .unwrap_or(0);
    let n_leds = scene.light_positions().len();
    let max_ma =
        (options.max_current_a.unwrap_or(default_max_current(n_leds)) * 1000.0).floor() as u32;
    let brightness = brightness_for(worst, n as u64, max_ma as u64);
    let lightings = designs
        .into_iter()
        .map(|(name, design)| {
            let leds: Vec<[u8; 3]> = design
                .iter()
                .map(|c| [0, 1, 2].map(|k| dimmed(balanced(c[k], wb[k]), brightness)))
                .collect();
            let current_a = round4(current_ma(&leds) / 1000.0);
            LightingPlan {
                name,
                design,
                leds,
                current_a,
            }
        })
        .collect();
    Ok(LedPlan {
        format: FORMAT,
        layout,
        leds: n,
        wiring: options.wiring,
        first_led: options.first,
        light_of_led: order,
        max_current_ma: max_ma,
        white_balance: wb,
        brightness,
        ma_per_channel: MA_PER_CHANNEL,
        idle_ma_per_led: IDLE_MA_PER_LED,
        volts: LED_VOLTS,
        cycle_ms: (options.cycle_seconds * 1000.0).round() as u32,
        data_pin: DATA_PIN,
        lightings,
    })
}

fn round4(x: f64) -> f64 {
    (x * 10_000.0).round() / 10_000.0
}

impl LedPlan {
    /// The most any lighting draws as pushed, in A (idle draw included): the figure the bill of
    /// materials sizes the supply from.
    pub fn worst_current_a(&self) -> f64 {
        self.lightings
            .iter()
            .map(|l| l.current_a)
            .fold(0.0, f64::max)
    }

    /// The panel's draw at full white with no cap, in A.
    pub fn full_white_a(&self) -> f64 {
        (self.leds as u64 * (3 * MA_PER_CHANNEL + IDLE_MA_PER_LED) as u64) as f64 / 1000.0
    }

    /// `leds/patterns.json`: pretty JSON, fields in a fixed order, one LED's colour a line.
    pub fn patterns_json(&self) -> String {
        // Serde writes every `[r, g, b]` over five lines when pretty; the LED lists are written
        // by hand, one colour a line, so a 256-LED lighting stays readable.
        let mut head = serde_json::to_value(self).expect("plan serialises");
        let obj = head.as_object_mut().expect("an object");
        obj.remove("lightings");
        obj.remove("light_of_led");
        let mut out = String::from("{\n");
        for (k, v) in obj.iter() {
            let _ = writeln!(out, "  {}: {},", json(k), v);
        }
        let order: Vec<String> = self.light_of_led.iter().map(|l| l.to_string()).collect();
        let _ = writeln!(out, "  \"light_of_led\": [{}],", order.join(", "));
        out.push_str("  \"lightings\": [\n");
        for (i, l) in self.lightings.iter().enumerate() {
            let _ = writeln!(out, "    {{");
            let _ = writeln!(out, "      \"name\": {},", json(&l.name));
            let _ = writeln!(
                out,
                "      \"current_a\": {},",
                serde_json::json!(l.current_a)
            );
            for (key, list, last) in [("design", &l.design, false), ("leds", &l.leds, true)] {
                let _ = writeln!(out, "      {}: [", json(key));
                for (p, c) in list.iter().enumerate() {
                    let comma = if p + 1 < list.len() { "," } else { "" };
                    let _ = writeln!(out, "        [{}, {}, {}]{comma}", c[0], c[1], c[2]);
                }
                let _ = writeln!(out, "      ]{}", if last { "" } else { "," });
            }
            let comma = if i + 1 < self.lightings.len() {
                ","
            } else {
                ""
            };
            let _ = writeln!(out, "    }}{comma}");
        }
        out.push_str("  ]\n}\n");
        out
    }

    /// `leds/lamp/lamp.ino`: `templates/lamp.ino` with this plan's constants and patterns (the
    /// design colours; the sketch balances and caps them itself, by the same integer formulas).
    pub fn sketch(&self) -> String {
        let mut patterns = String::new();
        for (i, l) in self.lightings.iter().enumerate() {
            let _ = writeln!(
                patterns,
                "  // lighting {i}: {} (cap: {:.3} A)",
                c_string(&l.name),
                l.current_a
            );
            patterns.push_str("  {");
            for (p, c) in l.design.iter().enumerate() {
                if p % 8 == 0 {
                    patterns.push_str("\n    ");
                } else {
                    patterns.push(' ');
                }
                let _ = write!(patterns, "{}, {}, {},", c[0], c[1], c[2]);
            }
            patterns.push_str("\n  },\n");
        }
        let names: Vec<String> = self
            .lightings
            .iter()
            .map(|l| format!("\"{}\"", c_string(&l.name)))
            .collect();
        let layout = match self.layout {
            Layout::Matrix { columns, rows } => format!(
                "a {columns} × {rows} matrix, {} from the {} corner (seen from above)",
                self.wiring, self.first_led
            ),
            Layout::Strip { leds } => format!("a strip of {leds} in the scene's light order"),
        };
        let [r, g, b] = self.white_balance;
        let slots: [(&str, String); 12] = [
            ("layout", layout),
            ("leds", self.leds.to_string()),
            ("lightings", self.lightings.len().to_string()),
            ("data_pin", self.data_pin.to_string()),
            ("cycle_ms", self.cycle_ms.to_string()),
            ("max_current_ma", self.max_current_ma.to_string()),
            ("ma_per_channel", self.ma_per_channel.to_string()),
            ("idle_ma_per_led", self.idle_ma_per_led.to_string()),
            ("white_balance", format!("{r}, {g}, {b}")),
            ("brightness", self.brightness.to_string()),
            ("names", names.join(", ")),
            ("patterns", patterns),
        ];
        let mut out = SKETCH.to_string();
        for (name, value) in slots {
            out = out.replace(&format!("{{{{{name}}}}}"), &value);
        }
        out
    }

    /// The files of the plan, paths inside the export folder.
    pub fn files(&self) -> Vec<(&'static str, Vec<u8>)> {
        vec![
            ("leds/patterns.json", self.patterns_json().into_bytes()),
            ("leds/lamp/lamp.ino", self.sketch().into_bytes()),
        ]
    }

    /// Lighting `k`'s design colours as a small RGB picture laid out as the lights are (a
    /// matrix as seen from above, top = +y; a strip as one row in its order), for the report:
    /// each LED a 4 × 4 pixel square in a 6 × 6 cell of dark panel, so dark LEDs still show.
    pub fn pattern_png(&self, k: usize) -> Png {
        const CELL: usize = 6;
        const DOT: usize = 4;
        const PANEL: [u8; 3] = [32, 33, 36];
        let l = &self.lightings[k];
        let (w, h) = match self.layout {
            Layout::Matrix { columns, rows } => (columns, rows),
            Layout::Strip { leds } => (leds, 1),
        };
        let (pw, ph) = (w * CELL, h * CELL);
        let mut rgb: Vec<u8> = PANEL.iter().copied().cycle().take(pw * ph * 3).collect();
        let edge = (CELL - DOT) / 2;
        for (p, &light) in self.light_of_led.iter().enumerate() {
            let (cx, cy) = ((light % w) * CELL + edge, (light / w) * CELL + edge);
            // A dark LED is drawn a shade lighter than the panel, so the grid stays visible.
            let c = match l.design[p] {
                [0, 0, 0] => [56, 58, 64],
                c => c,
            };
            for y in cy..cy + DOT {
                for x in cx..cx + DOT {
                    let i = (y * pw + x) * 3;
                    rgb[i..i + 3].copy_from_slice(&c);
                }
            }
        }
        let img =
            image::RgbImage::from_raw(pw as u32, ph as u32, rgb).expect("buffer size matches");
        let mut bytes = Vec::new();
        img.write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Png)
            .expect("encoding into memory cannot fail");
        Png {
            width: pw as u32,
            height: ph as u32,
            bytes,
        }
    }
}

fn json(s: &str) -> String {
    serde_json::to_string(s).expect("a string serialises")
}

/// `s` safe inside a C string literal and a `//` comment: printable ASCII without `"`, `\`
/// (a comment ending in it would swallow the next line) or `?` (trigraphs).
fn c_string(s: &str) -> String {
    s.chars()
        .map(|c| {
            if (c.is_ascii_graphic() || c == ' ') && !matches!(c, '"' | '\\' | '?') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests;
