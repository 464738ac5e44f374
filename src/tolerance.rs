//! Building tolerances: how much a design's shadow suffers when the object is not built exactly
//! where its scene says (issue 10, item 5).
//!
//! A maker's layers sit a little high or low, a little to one side, and the LED panel is rarely
//! centred to the millimetre. [`tolerance`] moves one thing at a time — each layer up and down by
//! `layer_mm`, each layer along x and along y by `layer_mm`, the whole light array along x and
//! along y by `panel_mm` — renders the same cells with [`Renderer::physical`] (the model the
//! scene's `build` section asks for) and reports the PSNR against the target beside the nominal
//! one, so a user can see which dimension to build carefully. It is a pure function of the scene,
//! the layers and the target: no I/O, no clock, deterministic.

use serde::Serialize;

use crate::grid::LayerGrid;
use crate::metrics;
use crate::render::Renderer;
use crate::render::lighting::{Lightings, Picture};
use crate::scene::{Lights, Scene};

/// How far each part is moved.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ToleranceOptions {
    /// Offset of a layer, in height and sideways, in mm (the issue asks for 0.5).
    pub layer_mm: f64,
    /// Offset of the LED panel (every light) sideways, in mm (the issue asks for 1).
    pub panel_mm: f64,
}

impl ToleranceOptions {
    /// Refuse offsets that are not positive numbers of mm; the message names the flag.
    pub fn check(&self) -> Result<(), String> {
        for (name, v) in [("--layer-mm", self.layer_mm), ("--panel-mm", self.panel_mm)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name}: {v} must be a positive number of mm"));
            }
        }
        Ok(())
    }
}

impl Default for ToleranceOptions {
    fn default() -> Self {
        ToleranceOptions {
            layer_mm: 0.5,
            panel_mm: 1.0,
        }
    }
}

/// The direction a part is moved in (installation coordinates: z up from the screen).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

/// What is moved: one layer (scene index) or the whole light array.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Part {
    Layer(usize),
    Lights,
}

impl Part {
    /// A name for tables: `layer 0`, `LED panel`.
    pub fn name(&self) -> String {
        match self {
            Part::Layer(k) => format!("layer {k}"),
            Part::Lights => "LED panel".into(),
        }
    }
}

/// One displaced build and what it shows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Displaced {
    pub part: Part,
    pub axis: Axis,
    /// Signed offset in mm along `axis`.
    pub offset_mm: f64,
    /// PSNR of the displaced shadow against the target, `None` when the displaced scene is not
    /// a valid scene (see `note`).
    pub psnr_db: Option<f64>,
    /// `psnr_db` minus the nominal PSNR (negative = worse).
    pub change_db: Option<f64>,
    /// Mean brightness of the displaced shadow.
    pub mean_brightness: Option<f64>,
    /// Why the displacement could not be evaluated (e.g. a layer would touch the next one).
    pub note: Option<String>,
}

/// The worst change over both signs of one displacement: what the ranking is made of.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sensitivity {
    pub part: Part,
    /// `z` for height; `x` and `y` share one entry per part when moved sideways, reported as the
    /// worse of the two.
    pub what: String,
    pub offset_mm: f64,
    /// The most negative `change_db` of this part and direction (0 if it only improves).
    pub worst_change_db: f64,
}

/// The tolerance report of one design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tolerance {
    pub options: ToleranceOptions,
    /// PSNR of the nominal (undisplaced) shadow against the target.
    pub nominal_psnr_db: f64,
    pub nominal_mean_brightness: f64,
    /// Every displacement in a fixed order: per layer z−, z+, x−, x+, y−, y+; then the LED panel
    /// x−, x+, y−, y+.
    pub displaced: Vec<Displaced>,
    /// One entry per part and direction (height, sideways), most sensitive first.
    pub ranking: Vec<Sensitivity>,
}

/// The scene with one part moved, before validation.
fn displaced_scene(scene: &Scene, part: Part, axis: Axis, d: f64) -> Scene {
    let mut s = scene.clone();
    match part {
        Part::Layer(k) => {
            let l = &mut s.layers[k];
            match axis {
                Axis::X => l.center[0] += d,
                Axis::Y => l.center[1] += d,
                Axis::Z => l.z += d,
            }
        }
        Part::Lights => {
            let a = match axis {
                Axis::X => 0,
                Axis::Y => 1,
                Axis::Z => 2,
            };
            match &mut s.lights {
                Lights::Grid(g) => {
                    if a == 2 {
                        g.z += d;
                    } else {
                        g.center[a] += d;
                    }
                }
                Lights::Points(p) => p.iter_mut().for_each(|q| q[a] += d),
            }
        }
    }
    s
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

impl Tolerance {
    /// The figures as pretty JSON with a final newline (`tolerance -o T.json`).
    pub fn to_json(&self) -> Vec<u8> {
        let mut json = serde_json::to_string_pretty(self).expect("tolerance serialises");
        json.push('\n');
        json.into_bytes()
    }

    /// The table for people: the nominal figures, one row per displacement, then the ranking.
    pub fn table(&self) -> String {
        let mut out = String::new();
        out.push_str(&format!(
            "nominal: PSNR {:.2} dB vs target, mean brightness {:.4}\n",
            self.nominal_psnr_db, self.nominal_mean_brightness
        ));
        out.push_str(&format!(
            "{:<10} {:>4} {:>9} {:>10} {:>9} {:>6}\n",
            "part", "axis", "offset", "PSNR", "change", "mean"
        ));
        for r in &self.displaced {
            let axis = match r.axis {
                Axis::X => "x",
                Axis::Y => "y",
                Axis::Z => "z",
            };
            match (r.psnr_db, r.change_db, r.mean_brightness) {
                (Some(p), Some(c), Some(m)) => out.push_str(&format!(
                    "{:<10} {:>4} {:>+6.2} mm {:>7.2} dB {:>+6.2} dB {:>6.4}\n",
                    r.part.name(),
                    axis,
                    r.offset_mm,
                    p,
                    c,
                    m
                )),
                _ => out.push_str(&format!(
                    "{:<10} {:>4} {:>+6.2} mm   not evaluated: {}\n",
                    r.part.name(),
                    axis,
                    r.offset_mm,
                    r.note.as_deref().unwrap_or("invalid scene")
                )),
            }
        }
        out.push_str("most sensitive first (worst loss over both signs):\n");
        for s in &self.ranking {
            out.push_str(&format!(
                "  {:<10} {:<8} ±{:.2} mm: {:+.2} dB\n",
                s.part.name(),
                s.what,
                s.offset_mm,
                s.worst_change_db
            ));
        }
        out
    }
}

/// Every displacement in the fixed order of [`Tolerance::displaced`]: per layer z−, z+, x−, x+,
/// y−, y+; then the light array x−, x+, y−, y+.
fn moves(scene: &Scene, opts: &ToleranceOptions) -> Vec<(Part, Axis, f64)> {
    let mut moves = Vec::new();
    for k in 0..scene.layers.len() {
        for axis in [Axis::Z, Axis::X, Axis::Y] {
            for sign in [-1.0, 1.0] {
                moves.push((Part::Layer(k), axis, sign * opts.layer_mm));
            }
        }
    }
    for axis in [Axis::X, Axis::Y] {
        for sign in [-1.0, 1.0] {
            moves.push((Part::Lights, axis, sign * opts.panel_mm));
        }
    }
    moves
}

/// How the PSNR of `layers`' shadow against `target` changes when each layer is moved by
/// ±`layer_mm` in height and sideways, and the light array by ±`panel_mm` sideways, one at a time.
///
/// `target` is one brightness in [0, 1] per screen pixel. A displacement that makes the scene
/// invalid (a layer pushed into the next one or its build slab) is listed with a note instead of
/// a figure.
pub fn tolerance(
    scene: &Scene,
    layers: &[LayerGrid],
    target: &[f64],
    opts: &ToleranceOptions,
) -> Tolerance {
    assert_eq!(
        target.len(),
        scene.pixel_count(),
        "one target value per pixel"
    );
    let nominal = Renderer::new(scene).physical(layers).brightness();
    let nominal_psnr_db = metrics::psnr(&nominal, target);

    let displaced: Vec<Displaced> = moves(scene, opts)
        .into_iter()
        .map(|(part, axis, d)| {
            let row = |psnr: Option<f64>, mean_b: Option<f64>, note: Option<String>| Displaced {
                part,
                axis,
                offset_mm: d,
                psnr_db: psnr,
                change_db: psnr.map(|p| p - nominal_psnr_db),
                mean_brightness: mean_b,
                note,
            };
            match Scene::new(displaced_scene(scene, part, axis, d)) {
                Ok(s) => {
                    let img = Renderer::new(&s).physical(layers).brightness();
                    row(Some(metrics::psnr(&img, target)), Some(mean(&img)), None)
                }
                Err(e) => row(None, None, Some(e.to_string())),
            }
        })
        .collect();

    let mut ranking: Vec<Sensitivity> = Vec::new();
    for r in &displaced {
        let what = match r.axis {
            Axis::Z => "height",
            Axis::X | Axis::Y => "sideways",
        };
        let change = r.change_db.unwrap_or(0.0).min(0.0);
        match ranking
            .iter_mut()
            .find(|s| s.part == r.part && s.what == what)
        {
            Some(s) => s.worst_change_db = s.worst_change_db.min(change),
            None => ranking.push(Sensitivity {
                part: r.part,
                what: what.into(),
                offset_mm: r.offset_mm.abs(),
                worst_change_db: change,
            }),
        }
    }
    // Most sensitive first; ties keep the fixed order above (stable sort), so the output is
    // deterministic.
    ranking.sort_by(|a, b| a.worst_change_db.total_cmp(&b.worst_change_db));

    Tolerance {
        options: *opts,
        nominal_psnr_db,
        nominal_mean_brightness: mean(&nominal),
        displaced,
        ranking,
    }
}

/// One displaced build of a design with light groups, and what each lighting shows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DisplacedLightings {
    pub part: Part,
    pub axis: Axis,
    /// Signed offset in mm along `axis`.
    pub offset_mm: f64,
    /// Per lighting, the mean per-channel PSNR of its displaced shadow against its target;
    /// empty when the displaced scene is not a valid scene (see `note`).
    pub psnr_db: Vec<f64>,
    /// Per lighting, `psnr_db` minus its nominal PSNR (negative = worse).
    pub change_db: Vec<f64>,
    /// Why the displacement could not be evaluated.
    pub note: Option<String>,
}

/// The tolerance report of a design with light groups: [`Tolerance`] with one PSNR per
/// lighting (the mean over its channels, as the design's metrics give it).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LightingTolerance {
    pub options: ToleranceOptions,
    /// Per lighting, the PSNR of the nominal shadow against its target.
    pub nominal_psnr_db: Vec<f64>,
    /// Every displacement in the order of [`Tolerance::displaced`].
    pub displaced: Vec<DisplacedLightings>,
    /// One entry per part and direction, most sensitive first: the worst change over both
    /// signs and every lighting.
    pub ranking: Vec<LightingSensitivity>,
}

/// [`Sensitivity`] of a design with light groups: the worst change over every lighting, and
/// each lighting's own.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LightingSensitivity {
    pub part: Part,
    pub what: String,
    pub offset_mm: f64,
    /// The most negative change of any lighting (0 if none loses).
    pub worst_change_db: f64,
    /// Per lighting, its most negative change over both signs (0 if it only improves).
    pub lighting_change_db: Vec<f64>,
}

/// Per lighting of `state`, the mean over its channels of the PSNR against its target.
fn lighting_psnr(state: &Lightings, targets: &[Picture]) -> Vec<f64> {
    targets
        .iter()
        .enumerate()
        .map(|(l, t)| {
            let image = state.image(l);
            let sum: f64 = image
                .iter()
                .zip(&t.channels)
                .map(|(i, c)| metrics::psnr(i, c))
                .sum();
            sum / image.len().max(1) as f64
        })
        .collect()
}

/// [`tolerance`] for a scene with light groups: every displacement of [`tolerance`] (a light
/// group moves with the panel it is part of), each lighting's physical image (the colour sum
/// of its groups, [`Lightings`]) against its own target (`targets`, one per lighting).
pub fn tolerance_lightings(
    scene: &Scene,
    layers: &[LayerGrid],
    targets: &[Picture],
    opts: &ToleranceOptions,
) -> LightingTolerance {
    let psnr_of =
        |s: &Scene| lighting_psnr(&Lightings::new(s, layers.to_vec(), targets, None), targets);
    let nominal = psnr_of(scene);
    let displaced: Vec<DisplacedLightings> = moves(scene, opts)
        .into_iter()
        .map(|(part, axis, d)| {
            let (psnr_db, note) = match Scene::new(displaced_scene(scene, part, axis, d)) {
                Ok(s) => (psnr_of(&s), None),
                Err(e) => (Vec::new(), Some(e.to_string())),
            };
            DisplacedLightings {
                part,
                axis,
                offset_mm: d,
                change_db: psnr_db.iter().zip(&nominal).map(|(p, n)| p - n).collect(),
                psnr_db,
                note,
            }
        })
        .collect();
    let mut ranking: Vec<LightingSensitivity> = Vec::new();
    for r in &displaced {
        let what = match r.axis {
            Axis::Z => "height",
            Axis::X | Axis::Y => "sideways",
        };
        let s = match ranking
            .iter_mut()
            .position(|s| s.part == r.part && s.what == what)
        {
            Some(k) => &mut ranking[k],
            None => {
                ranking.push(LightingSensitivity {
                    part: r.part,
                    what: what.into(),
                    offset_mm: r.offset_mm.abs(),
                    worst_change_db: 0.0,
                    lighting_change_db: vec![0.0; nominal.len()],
                });
                ranking.last_mut().expect("just pushed")
            }
        };
        for (w, c) in s.lighting_change_db.iter_mut().zip(&r.change_db) {
            *w = w.min(*c);
        }
        s.worst_change_db = s.lighting_change_db.iter().copied().fold(0.0, f64::min);
    }
    ranking.sort_by(|a, b| a.worst_change_db.total_cmp(&b.worst_change_db));
    LightingTolerance {
        options: *opts,
        nominal_psnr_db: nominal,
        displaced,
        ranking,
    }
}

impl LightingSensitivity {
    /// Each lighting's worst change, for tables: `L0 −0.20 dB, L1 −0.15 dB`.
    pub fn per_lighting(&self) -> String {
        self.lighting_change_db
            .iter()
            .enumerate()
            .map(|(l, c)| format!("L{l} {c:+.2} dB"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl LightingTolerance {
    /// The figures as pretty JSON with a final newline (`tolerance -o T.json`).
    pub fn to_json(&self) -> Vec<u8> {
        let mut json = serde_json::to_string_pretty(self).expect("tolerance serialises");
        json.push('\n');
        json.into_bytes()
    }

    /// The table for people: the nominal PSNR per lighting, one row per displacement with each
    /// lighting's PSNR change, then the ranking.
    pub fn table(&self) -> String {
        let mut out = String::from("nominal: PSNR vs each lighting's target:");
        for (l, p) in self.nominal_psnr_db.iter().enumerate() {
            out.push_str(&format!(" L{l} {p:.2} dB"));
        }
        out.push('\n');
        out.push_str(&format!("{:<10} {:>4} {:>9}", "part", "axis", "offset"));
        for l in 0..self.nominal_psnr_db.len() {
            out.push_str(&format!(" {:>10}", format!("L{l} change")));
        }
        out.push('\n');
        for r in &self.displaced {
            let axis = match r.axis {
                Axis::X => "x",
                Axis::Y => "y",
                Axis::Z => "z",
            };
            out.push_str(&format!(
                "{:<10} {:>4} {:>+6.2} mm",
                r.part.name(),
                axis,
                r.offset_mm
            ));
            match &r.note {
                None => r
                    .change_db
                    .iter()
                    .for_each(|c| out.push_str(&format!(" {c:>+7.2} dB"))),
                Some(n) => out.push_str(&format!("   not evaluated: {n}")),
            }
            out.push('\n');
        }
        out.push_str("most sensitive first (worst loss over both signs and every lighting):\n");
        for s in &self.ranking {
            out.push_str(&format!(
                "  {:<10} {:<8} ±{:.2} mm: {:+.2} dB ({})\n",
                s.part.name(),
                s.what,
                s.offset_mm,
                s.worst_change_db,
                s.per_lighting()
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests;
