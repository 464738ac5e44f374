//! The validated physical set-up: screen, lights and occluder layers (docs/format.md).
//!
//! `Scene::from_json` is the only way in from text; every later stage takes `&Scene` and trusts
//! it: sizes are positive and finite, every layer lies strictly between the screen and the lowest
//! light, and the arrays the renderer and optimizer allocate fit in memory.

mod build;
mod groups;
mod json_errors;
mod light_model;
mod presets;

pub use build::{Build, CURVE_END_TOLERANCE, Film, MAX_CURVE_POINTS, Printed, ToneCurve};

pub use groups::{GridSelect, Group, LightGroup, MAX_GROUPS, MAX_LIGHTINGS, Select};
pub(crate) use light_model::class_key;
pub use light_model::{Emitter, LightModel, Profile, Sample, Shape, grid_ray_lights, weight_bytes};
pub use presets::{PRESET_NAMES, WS2812B, WS2812B_FILM, preset};

use serde::{Deserialize, Serialize};

/// Why a scene was refused. Every message names the field and the rule it broke.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The text is not JSON of the scene's shape (unknown field, wrong type, missing field).
    #[error("scene: {0}")]
    Syntax(String),
    /// A field has a value the physics or the machine cannot accept.
    #[error("scene: {field}: {rule}")]
    Invalid { field: String, rule: String },
}

fn invalid(field: impl Into<String>, rule: impl Into<String>) -> SceneError {
    SceneError::Invalid {
        field: field.into(),
        rule: rule.into(),
    }
}

/// What happens to a ray that crosses a layer's plane beyond its cell grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Outside {
    /// The lamp housing or frame stops it (the default).
    #[default]
    Blocked,
    /// Nothing stops it.
    Open,
}

/// The screen plane z = 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Screen {
    /// Extent along x and y in mm.
    pub size: [f64; 2],
    /// Pixel columns and rows.
    pub pixels: [usize; 2],
    #[serde(default)]
    pub center: [f64; 2],
}

/// A rectangular grid of point lights at one height.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightGrid {
    pub z: f64,
    pub size: [f64; 2],
    /// Light columns and rows.
    pub count: [usize; 2],
    #[serde(default)]
    pub center: [f64; 2],
}

/// The light array: a regular grid or arbitrary points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "lowercase")]
pub enum Lights {
    Grid(LightGrid),
    Points(Vec<[f64; 3]>),
}

/// One occluder layer: a plane of blocker/portal cells parallel to the screen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Layer {
    pub z: f64,
    pub size: [f64; 2],
    /// Cell columns and rows.
    pub cells: [usize; 2],
    #[serde(default)]
    pub center: [f64; 2],
}

impl Layer {
    /// Cell pitch along x and y in mm.
    pub fn pitch(&self) -> [f64; 2] {
        [
            self.size[0] / self.cells[0] as f64,
            self.size[1] / self.cells[1] as f64,
        ]
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cells[0] * self.cells[1]
    }

    /// True when the layer has no cells (never, for a validated scene).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The cell (column, row) that contains the point (x, y) of the layer's plane, if any.
    /// Cells are half-open: `[left, right) × (bottom, top]` in y-up terms.
    #[inline]
    pub fn cell_at(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let c = self.column_at(x)?;
        let r = self.row_at(y)?;
        Some((c, r))
    }

    /// Cell column containing x, if inside the grid.
    #[inline]
    pub fn column_at(&self, x: f64) -> Option<usize> {
        let u = (x - (self.center[0] - self.size[0] / 2.0)) * self.cells[0] as f64 / self.size[0];
        if u >= 0.0 && u < self.cells[0] as f64 {
            Some(u as usize)
        } else {
            None
        }
    }

    /// Cell row containing y (row 0 at the +y edge), if inside the grid.
    #[inline]
    pub fn row_at(&self, y: f64) -> Option<usize> {
        let v = ((self.center[1] + self.size[1] / 2.0) - y) * self.cells[1] as f64 / self.size[1];
        if v >= 0.0 && v < self.cells[1] as f64 {
            Some(v as usize)
        } else {
            None
        }
    }

    /// Centre of cell (column, row) in installation coordinates.
    pub fn cell_center(&self, c: usize, r: usize) -> [f64; 2] {
        let [px, py] = self.pitch();
        [
            self.center[0] - self.size[0] / 2.0 + (c as f64 + 0.5) * px,
            self.center[1] + self.size[1] / 2.0 - (r as f64 + 0.5) * py,
        ]
    }
}

/// Where the ray from light `l` to screen point `p` (z = 0) crosses the plane z.
/// Both renderers call this one function, so they agree to the last bit.
#[inline]
pub fn crossing(p: f64, l: f64, z: f64, lz: f64) -> f64 {
    p + (l - p) * (z / lz)
}

/// A validated scene. Construct with [`Scene::from_json`] or [`Scene::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub screen: Screen,
    pub lights: Lights,
    pub layers: Vec<Layer>,
    #[serde(default)]
    pub outside: Outside,
    /// How the layers are made; `None` is the ideal model (zero-thickness opaque planes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub build: Option<Build>,
    /// Named groups of lights with a colour and a lighting number ([`groups`]); empty is one
    /// white group of every light in lighting 0 (and is not written).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub light_groups: Vec<LightGroup>,
    /// What the lights really are (emitter area, profile, falloff); `None` is ideal points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub light_model: Option<LightModel>,
}

/// Largest number of pixels, cells or lights in one scene; beyond it the optimizer's
/// arrays would not fit in this machine's memory.
pub const MAX_PIXELS: usize = 16 << 20;
/// Largest total number of cells over all layers.
pub const MAX_CELLS: usize = 16 << 20;
/// Largest number of point lights.
pub const MAX_LIGHTS: usize = 1 << 16;
/// Largest number of ray-layer tests (pixels × lights × layers) one render may need.
pub const MAX_RAY_TESTS: f64 = 2.0e11;

impl Scene {
    /// Parse and validate scene JSON.
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        let scene: Scene = serde_json::from_str(text).map_err(|e| {
            // serde reads a fixed-size array element by element, so a 3-number size says only
            // "trailing characters at column N"; name the field instead where we can.
            json_errors::non_finite(text)
                .or_else(|| json_errors::wrong_length(text))
                .or_else(|| json_errors::light_kind(text))
                .map(|(field, rule)| invalid(field, rule))
                .unwrap_or_else(|| SceneError::Syntax(e.to_string()))
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// Validate a scene built in code.
    pub fn new(scene: Scene) -> Result<Scene, SceneError> {
        scene.validate()?;
        Ok(scene)
    }

    /// The same scene with the ideal layers of the paper: no `build` section (zero-thickness,
    /// exact, opaque cells). Still valid: dropping the build only removes rules.
    pub fn ideal(&self) -> Scene {
        Scene {
            build: None,
            ..self.clone()
        }
    }

    /// The same scene with ideal point lights (no `light_model`): `--lights ideal`.
    pub fn without_light_model(&self) -> Scene {
        Scene {
            light_model: None,
            ..self.clone()
        }
    }

    /// The scene as pretty JSON with every default filled in.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a scene always serialises")
    }

    /// Number of screen pixels.
    pub fn pixel_count(&self) -> usize {
        self.screen.pixels[0] * self.screen.pixels[1]
    }

    /// Number of point lights.
    pub fn light_count(&self) -> usize {
        match &self.lights {
            Lights::Grid(g) => g.count[0] * g.count[1],
            Lights::Points(p) => p.len(),
        }
    }

    /// Centres of screen pixel columns (x) and rows (y).
    pub fn pixel_centers(&self) -> (Vec<f64>, Vec<f64>) {
        let s = &self.screen;
        let xs = (0..s.pixels[0])
            .map(|i| {
                s.center[0] - s.size[0] / 2.0 + (i as f64 + 0.5) * s.size[0] / s.pixels[0] as f64
            })
            .collect();
        let ys = (0..s.pixels[1])
            .map(|j| {
                s.center[1] + s.size[1] / 2.0 - (j as f64 + 0.5) * s.size[1] / s.pixels[1] as f64
            })
            .collect();
        (xs, ys)
    }

    /// Every point light, row by row from the +y edge for a grid (index = row·columns + column).
    pub fn light_positions(&self) -> Vec<[f64; 3]> {
        match &self.lights {
            Lights::Points(p) => p.clone(),
            Lights::Grid(g) => {
                let (xs, ys) = grid_light_axes(g);
                let mut out = Vec::with_capacity(xs.len() * ys.len());
                for &y in &ys {
                    for &x in &xs {
                        out.push([x, y, g.z]);
                    }
                }
                out
            }
        }
    }

    /// Indices of the layers ordered from the lights down (decreasing z; ties keep file order).
    pub fn layers_top_down(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.layers.len()).collect();
        order.sort_by(|&a, &b| self.layers[b].z.total_cmp(&self.layers[a].z));
        order
    }

    fn validate(&self) -> Result<(), SceneError> {
        let s = &self.screen;
        check_size("screen.size", s.size)?;
        check_center("screen.center", s.center)?;
        check_count("screen.pixels", s.pixels)?;
        let pixels = (s.pixels[0] as u128) * (s.pixels[1] as u128);
        if pixels > MAX_PIXELS as u128 {
            return Err(invalid(
                "screen.pixels",
                format!(
                    "{}×{} pixels is more than the {MAX_PIXELS} this machine can hold",
                    s.pixels[0], s.pixels[1]
                ),
            ));
        }

        let lowest_light = match &self.lights {
            Lights::Grid(g) => {
                check_size("lights.grid.size", g.size)?;
                check_center("lights.grid.center", g.center)?;
                check_count("lights.grid.count", g.count)?;
                check_finite("lights.grid.z", g.z)?;
                if g.z <= 0.0 {
                    return Err(invalid(
                        "lights.grid.z",
                        format!("{} must be above the screen (z > 0)", g.z),
                    ));
                }
                if (g.count[0] as u128) * (g.count[1] as u128) > MAX_LIGHTS as u128 {
                    return Err(invalid(
                        "lights.grid.count",
                        format!("more than {MAX_LIGHTS} lights"),
                    ));
                }
                g.z
            }
            Lights::Points(points) => {
                if points.is_empty() {
                    return Err(invalid("lights.points", "must list at least one light"));
                }
                if points.len() > MAX_LIGHTS {
                    return Err(invalid(
                        "lights.points",
                        format!("more than {MAX_LIGHTS} lights"),
                    ));
                }
                let mut lowest = f64::INFINITY;
                for (n, p) in points.iter().enumerate() {
                    for (a, v) in p.iter().enumerate() {
                        check_finite(&format!("lights.points[{n}][{a}]"), *v)?;
                    }
                    if p[2] <= 0.0 {
                        return Err(invalid(
                            format!("lights.points[{n}][2]"),
                            format!("{} must be above the screen (z > 0)", p[2]),
                        ));
                    }
                    lowest = lowest.min(p[2]);
                }
                lowest
            }
        };

        if self.layers.is_empty() {
            return Err(invalid("layers", "must list at least one layer"));
        }
        let mut cells: u128 = 0;
        for (k, layer) in self.layers.iter().enumerate() {
            let f = |name: &str| format!("layers[{k}].{name}");
            check_finite(&f("z"), layer.z)?;
            if layer.z <= 0.0 {
                return Err(invalid(
                    f("z"),
                    format!("{} must be above the screen (z > 0)", layer.z),
                ));
            }
            if layer.z >= lowest_light {
                return Err(invalid(
                    f("z"),
                    format!(
                        "{} must be below every light (lowest light at z = {lowest_light})",
                        layer.z
                    ),
                ));
            }
            check_size(&f("size"), layer.size)?;
            check_center(&f("center"), layer.center)?;
            check_count(&f("cells"), layer.cells)?;
            cells += (layer.cells[0] as u128) * (layer.cells[1] as u128);
        }
        if cells > MAX_CELLS as u128 {
            return Err(invalid(
                "layers",
                format!("{cells} cells in all is more than the {MAX_CELLS} this machine can hold"),
            ));
        }
        if let Some(build) = &self.build {
            self.validate_build(build, lowest_light)?;
        }
        self.validate_groups()?;
        if let Some(m) = &self.light_model {
            m.check(|| light_model::weight_bytes(self))?;
        }
        let tests = pixels as f64 * self.light_count() as f64 * self.layers.len() as f64;
        if tests > MAX_RAY_TESTS {
            return Err(invalid(
                "screen.pixels",
                format!(
                    "pixels × lights × layers = {tests:.3e} ray tests is more than the {MAX_RAY_TESTS:.0e} one render may take"
                ),
            ));
        }
        Ok(())
    }
}

impl Scene {
    /// The build section's rules: a slab fits between its layer and the next one up (and the
    /// lowest light), growth leaves every portal some open space, film passes less through a
    /// blocker than through a portal.
    fn validate_build(&self, build: &Build, lowest_light: f64) -> Result<(), SceneError> {
        let (name, t) = match build {
            Build::Printed(p) => ("build.printed", p.thickness),
            Build::Film(f) => ("build.film", f.thickness),
        };
        let field = |f: &str| format!("{name}.{f}");
        check_finite(&field("thickness"), t)?;
        if t <= 0.0 {
            return Err(invalid(field("thickness"), format!("{t} must be positive")));
        }
        for (k, layer) in self.layers.iter().enumerate() {
            // Two planes at one height are one plane in the ideal model, but two slabs or
            // sheets cannot be in one place: "the gap above" one of them is the other's slab.
            if let Some(m) = (k + 1..self.layers.len()).find(|&m| self.layers[m].z == layer.z) {
                return Err(invalid(
                    format!("layers[{m}].z"),
                    format!(
                        "{} is the height of layers[{k}] too; with a build each layer needs a height of its own, more than its {t} mm thickness from the next",
                        layer.z
                    ),
                ));
            }
            let above = self
                .layers
                .iter()
                .map(|l| l.z)
                .filter(|&z| z > layer.z)
                .fold(lowest_light, f64::min);
            if layer.z + t >= above {
                return Err(invalid(
                    field("thickness"),
                    format!(
                        "{t} mm is thicker than the gap above layers[{k}] (z = {} to {above})",
                        layer.z
                    ),
                ));
            }
        }
        match build {
            Build::Printed(p) => {
                check_finite(&field("growth"), p.growth)?;
                let half = self
                    .layers
                    .iter()
                    .flat_map(|l| l.pitch())
                    .fold(f64::INFINITY, f64::min)
                    / 2.0;
                if p.growth < 0.0 || p.growth >= half {
                    return Err(invalid(
                        field("growth"),
                        format!(
                            "{} must be at least 0 and less than half the smallest cell ({half} mm)",
                            p.growth
                        ),
                    ));
                }
            }
            Build::Film(f) => {
                let tau = f.blocker_transmittance;
                check_finite(&field("blocker_transmittance"), tau)?;
                if !(0.0..1.0).contains(&tau) {
                    return Err(invalid(
                        field("blocker_transmittance"),
                        format!("{tau} must be at least 0 and less than 1"),
                    ));
                }
                if let Some(curve) = &f.tone_curve {
                    curve
                        .check(tau)
                        .map_err(|rule| invalid(field("tone_curve"), rule))?;
                }
            }
        }
        Ok(())
    }
}

/// Light x centres (columns) and y centres (rows, from +y) of a grid.
pub fn grid_light_axes(g: &LightGrid) -> (Vec<f64>, Vec<f64>) {
    let xs = (0..g.count[0])
        .map(|a| g.center[0] - g.size[0] / 2.0 + (a as f64 + 0.5) * g.size[0] / g.count[0] as f64)
        .collect();
    let ys = (0..g.count[1])
        .map(|b| g.center[1] + g.size[1] / 2.0 - (b as f64 + 0.5) * g.size[1] / g.count[1] as f64)
        .collect();
    (xs, ys)
}

fn check_finite(field: &str, v: f64) -> Result<(), SceneError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, format!("{v} is not a finite number")))
    }
}

fn check_size(field: &str, v: [f64; 2]) -> Result<(), SceneError> {
    for (a, x) in v.iter().enumerate() {
        check_finite(&format!("{field}[{a}]"), *x)?;
        if *x <= 0.0 {
            return Err(invalid(
                format!("{field}[{a}]"),
                format!("{x} must be positive"),
            ));
        }
    }
    Ok(())
}

fn check_center(field: &str, v: [f64; 2]) -> Result<(), SceneError> {
    for (a, x) in v.iter().enumerate() {
        check_finite(&format!("{field}[{a}]"), *x)?;
    }
    Ok(())
}

fn check_count(field: &str, v: [usize; 2]) -> Result<(), SceneError> {
    for (a, n) in v.iter().enumerate() {
        if *n == 0 {
            return Err(invalid(format!("{field}[{a}]"), "must be at least 1"));
        }
        if *n > 1 << 16 {
            return Err(invalid(
                format!("{field}[{a}]"),
                format!("{n} is more than {}", 1 << 16),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
