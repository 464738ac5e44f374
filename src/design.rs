//! The design folder: `design.json`, layer PNGs, target and shadow.
//!
//! [`Design::to_files`] turns a design into bytes (no I/O); [`read_design`] is the one function
//! that reads a folder from disk, and checks that its files agree with its scene.

mod lighting;

/// An image of one or three linear channels as a tagged PNG (the design's `shadows/NN.png`).
pub use lighting::encode as encode_channels;

pub use lighting::{
    LIGHTING_WEIGHTS_KEY, LightingDesign, LightingImages, LightingMetrics, LightingTarget,
    lighting_design_of, read_lighting_design, shadow_path, target_path,
};

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::atomic::FileSet;
use crate::colour::Transfer;
use crate::grid::{GrayGrid, LayerGrid, LayerKind};
use crate::imageio::{self, ImageIoError};
use crate::metrics::Metrics;
use crate::render::{Renderer, Shadow};
use crate::scene::{Scene, SceneError};

/// The format tag written in `design.json` of a design whose layers are all binary: version 2,
/// whose scene may carry a `build`. Such designs are written exactly as before gray layers.
pub const FORMAT: &str = "softshadow-design/2";
/// The format tag of a design with at least one gray layer: version 3 adds `layer_kinds`. A
/// reader that knows only version 2 refuses it instead of reading gray levels as blockers.
pub const FORMAT_V3: &str = "softshadow-design/3";
/// The first version, written before the build model (so its scenes have none and read as the
/// ideal model); still read, and rendered as before. Reading is not stricter than that: a
/// version-1 file whose scene has a build (a hand-made fixture) is read with it.
pub const FORMAT_V1: &str = "softshadow-design/1";
/// The format tag of a design whose scene has light groups: version 4 adds `lightings`, one
/// target and shadow per lighting (colour or gray), and no top-level `target`. A reader that
/// knows only versions 1–3 refuses it instead of comparing one lighting with no target.
pub const FORMAT_V4: &str = "softshadow-design/4";

/// The `provenance` key that says how `target.png`'s 8-bit values decode to linear light:
/// `"srgb"` or a number γ (`v^γ`). A design without it (older ones) stores linear values,
/// γ = 1, and reads as it always did.
pub const GAMMA_KEY: &str = "gamma";

/// Why a design folder could not be read.
#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    /// A file of the design is missing or unreadable.
    #[error("{0}: {1}")]
    Io(String, std::io::Error),
    /// `design.json` is not valid JSON of the design's shape.
    #[error("{0}: {1}")]
    Json(String, String),
    /// The embedded scene is invalid.
    #[error("{0}: {1}")]
    Scene(String, SceneError),
    /// An image of the design is unusable.
    #[error(transparent)]
    Image(#[from] ImageIoError),
    /// The files disagree with the scene (layer count, target size).
    #[error("{0}: {1}")]
    Inconsistent(String, String),
}

/// A design: the scene, one grid per layer, the target and everything said about it.
#[derive(Debug, Clone)]
pub struct Design {
    pub scene: Scene,
    pub layers: Vec<LayerGrid>,
    /// The gray layers: empty when every layer is binary, else one entry per layer, `Some` for
    /// a gray layer (whose `layers[k]` is then its binary view, [`GrayGrid::threshold`], for
    /// stages that know only blocker/portal cells). Renders, metrics and the layer PNGs use the
    /// gray levels.
    pub gray: Vec<Option<GrayGrid>>,
    /// Target brightness per screen pixel in [0, 1] (8-bit levels), if the design has one.
    pub target: Option<Vec<f64>>,
    /// How the design was made (`method`, `seed`, `iterations`, `seconds`, ...).
    pub provenance: Map<String, Value>,
    /// Other top-level keys of `design.json`, kept as they were.
    pub extra: Map<String, Value>,
}

#[derive(Serialize, Deserialize)]
struct DesignFile {
    format: String,
    scene: Value,
    layers: Vec<String>,
    /// Per layer `binary` or `gray` (version 3 only; absent means every layer is binary).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    layer_kinds: Option<Vec<LayerKind>>,
    #[serde(default)]
    target: Option<String>,
    #[serde(default)]
    shadow: Option<String>,
    #[serde(default)]
    metrics: Option<Value>,
    #[serde(default)]
    provenance: Map<String, Value>,
    #[serde(flatten)]
    extra: Map<String, Value>,
}

/// Path of the layer image `k` inside a design folder.
pub fn layer_path(k: usize) -> String {
    format!("layers/{k:02}.png")
}

impl Design {
    /// A design of binary layers.
    pub fn binary(scene: Scene, layers: Vec<LayerGrid>, target: Option<Vec<f64>>) -> Design {
        Design {
            scene,
            layers,
            gray: Vec::new(),
            target,
            provenance: Map::new(),
            extra: Map::new(),
        }
    }

    /// How `target.png` stores the target (linear light in `target`): the provenance's
    /// [`GAMMA_KEY`], γ = 1 when absent (designs made before colour management), and γ = 1 too
    /// for a value that does not parse (which [`read_design`] refuses).
    pub fn target_transfer(&self) -> Transfer {
        transfer_of(&self.provenance)
            .and_then(Result::ok)
            .unwrap_or(Transfer::Gamma(1.0))
    }

    /// The error space the design was optimised in (`provenance.error_space`): later stages
    /// that change cells (post-processing) measure the error in the same space. Linear when
    /// absent (designs made before colour management) or unknown.
    pub fn error_space(&self) -> crate::pipeline::ErrorSpace {
        self.provenance
            .get("error_space")
            .and_then(Value::as_str)
            .and_then(|s| s.parse().ok())
            .unwrap_or_default()
    }

    /// Layer `k` as gray levels, if it is a gray layer.
    pub fn gray_layer(&self, k: usize) -> Option<&GrayGrid> {
        self.gray.get(k).and_then(Option::as_ref)
    }

    /// Whether any layer is gray.
    pub fn has_gray(&self) -> bool {
        self.gray.iter().any(Option::is_some)
    }

    /// Each layer's kind, in scene order.
    pub fn kinds(&self) -> Vec<LayerKind> {
        (0..self.layers.len())
            .map(|k| {
                if self.gray_layer(k).is_some() {
                    LayerKind::Gray
                } else {
                    LayerKind::Binary
                }
            })
            .collect()
    }

    /// Make layer `k` gray with these levels (its binary view follows them).
    pub fn set_gray(&mut self, k: usize, grid: GrayGrid) {
        if self.gray.is_empty() {
            self.gray = vec![None; self.layers.len()];
        }
        self.layers[k] = grid.threshold();
        self.gray[k] = Some(grid);
    }

    /// Physical metrics of the layers against the target, if there is one.
    pub fn metrics(&self, renderer: &Renderer) -> Option<Metrics> {
        let target = self.target.as_ref()?;
        let shadow = renderer
            .physical_mixed(&self.layers, &self.gray)
            .brightness();
        let [w, h] = self.scene.screen.pixels;
        Some(Metrics::compare(&shadow, target, w, h))
    }

    /// The design's pictures as PNG (shadow, cumulative shadows, layers, target) with their
    /// sizes, and its physical metrics, from one fresh render. [`Design::files_with`] writes
    /// them into the design folder; the report embeds the same bytes.
    pub fn images(&self, renderer: &Renderer) -> DesignImages {
        self.images_with(renderer, true)
    }

    /// [`Design::images`]; with `extras` false without the cumulative and ideal images, from
    /// one render instead of one per layer (plus one for a build): what a command whose time
    /// limit leaves no room for them still writes (`docs/reliability.md`).
    pub fn images_with(&self, renderer: &Renderer, extras: bool) -> DesignImages {
        self.images_and_shadow(renderer, extras).0
    }

    /// [`Design::images_with`] and the physical shadow it was made from, so that a later stage
    /// (the export's `shadow.png` and glTF texture) reuses it instead of rendering again.
    pub fn images_and_shadow(&self, renderer: &Renderer, extras: bool) -> (DesignImages, Shadow) {
        // The last cumulative image has every layer engaged: it is the physical shadow, so the
        // scene is rendered once per layer, not once more.
        let mut cumulative = if extras {
            renderer.cumulative_mixed(&self.layers, &self.gray)
        } else {
            vec![renderer.physical_mixed(&self.layers, &self.gray)]
        };
        let shadow = if extras {
            cumulative
                .last()
                .expect("a valid scene has at least one layer")
                .clone()
        } else {
            cumulative.pop().expect("one render")
        };
        let ideal = (extras && self.scene.build.is_some())
            .then(|| renderer.ideal_mixed(&self.layers, &self.gray));
        let images = self.images_of(&shadow, &cumulative, ideal.as_ref());
        (images, shadow)
    }

    /// The design's pictures from renders already made: its physical `shadow`, the
    /// `cumulative` shadows (none to leave them out) and the `ideal` one (none to leave it out).
    /// No render; what [`Design::images_with`] builds once it has rendered.
    pub fn images_of(
        &self,
        shadow: &Shadow,
        cumulative: &[Shadow],
        ideal: Option<&Shadow>,
    ) -> DesignImages {
        let [w, h] = self.scene.screen.pixels;
        let light = |s: &Shadow| Png::light(w, h, &s.brightness());
        let cumulative = cumulative.iter().map(light).collect();
        let layers = (0..self.layers.len())
            .map(|k| match self.gray_layer(k) {
                Some(g) => Png {
                    width: g.cols as u32,
                    height: g.rows as u32,
                    bytes: imageio::encode_gray_layer(g),
                },
                None => {
                    let g = &self.layers[k];
                    Png {
                        width: g.cols as u32,
                        height: g.rows as u32,
                        bytes: imageio::encode_layer(g),
                    }
                }
            })
            .collect();
        let target = self.target.as_ref().map(|t| Png {
            width: w as u32,
            height: h as u32,
            bytes: imageio::encode_target_png(w, h, t, self.target_transfer()),
        });
        let target_view = match self.target_transfer() {
            Transfer::Srgb => target.clone(),
            Transfer::Gamma(_) => self.target.as_ref().map(|t| Png::light(w, h, t)),
        };
        let metrics = self
            .target
            .as_ref()
            .map(|t| Metrics::compare(&shadow.brightness(), t, w, h));
        let ideal = ideal.map(light);
        DesignImages {
            ideal,
            shadow: light(shadow),
            cumulative,
            layers,
            target,
            target_view,
            metrics,
        }
    }

    /// The design folder's files: `design.json`, `layers/NN.png`, `target.png`, `shadow.png`
    /// and `cumulative/NN.png`. Metrics are computed here from a fresh physical render.
    pub fn to_files(&self, renderer: &Renderer) -> FileSet {
        self.files_with(&self.images(renderer))
    }

    /// The design folder's files from images made by [`Design::images`] for this design.
    pub fn files_with(&self, images: &DesignImages) -> FileSet {
        let mut files = FileSet::new();
        files.add("shadow.png", images.shadow.bytes.clone());
        for (n, s) in images.cumulative.iter().enumerate() {
            files.add(format!("cumulative/{n:02}.png"), s.bytes.clone());
        }
        let mut layer_names = Vec::new();
        for (k, g) in images.layers.iter().enumerate() {
            layer_names.push(layer_path(k));
            files.add(layer_path(k), g.bytes.clone());
        }
        if let Some(t) = &images.target {
            files.add("target.png", t.bytes.clone());
        }
        let gray = self.has_gray();
        let file = DesignFile {
            format: if gray { FORMAT_V3 } else { FORMAT }.into(),
            scene: serde_json::to_value(&self.scene).expect("scene serialises"),
            layers: layer_names,
            layer_kinds: gray.then(|| self.kinds()),
            target: self.target.as_ref().map(|_| "target.png".into()),
            shadow: Some("shadow.png".into()),
            metrics: images
                .metrics
                .map(|m| serde_json::to_value(m).expect("metrics serialise")),
            provenance: self.provenance.clone(),
            extra: self.extra.clone(),
        };
        let mut json = serde_json::to_string_pretty(&file).expect("design serialises");
        json.push('\n');
        files.add("design.json", json.into_bytes());
        files
    }
}

/// An encoded PNG with its size in pixels (so no one needs to read its header back).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Png {
    pub width: u32,
    pub height: u32,
    pub bytes: Vec<u8>,
}

impl Png {
    /// An 8-bit gray PNG of `width` × `height` pixels, untagged (values that are not light).
    pub fn gray(width: usize, height: usize, pixels: Vec<u8>) -> Png {
        Png {
            width: width as u32,
            height: height as u32,
            bytes: imageio::encode_gray_png(width, height, &pixels),
        }
    }

    /// Linear light (a shadow) as an eye sees it: sRGB-encoded 8-bit gray, tagged `sRGB`.
    pub fn light(width: usize, height: usize, linear: &[f64]) -> Png {
        Png {
            width: width as u32,
            height: height as u32,
            bytes: imageio::encode_light_png(width, height, linear),
        }
    }
}

/// What [`Design::images`] renders: the pictures of a design folder and its metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignImages {
    /// The physical shadow (`shadow.png`).
    pub shadow: Png,
    /// The shadow with the layers engaged one by one from the lights down (`cumulative/NN.png`).
    pub cumulative: Vec<Png>,
    /// One image per layer (`layers/NN.png`), a pixel per cell.
    pub layers: Vec<Png>,
    /// The target (`target.png`), if the design has one, in its stored encoding.
    pub target: Option<Png>,
    /// The target as viewed, sRGB-encoded like the shadows (what the report shows beside them):
    /// the same bytes as `target` when it is stored sRGB-encoded.
    pub target_view: Option<Png>,
    /// The physical shadow against the target.
    pub metrics: Option<Metrics>,
    /// For a scene with a build section, the same layers' ideal image (zero thickness, exact
    /// opaque cells), shown beside the built one; `None` for an ideal scene (it would be the
    /// same image).
    pub ideal: Option<Png>,
}

/// The provenance's [`GAMMA_KEY`]: `None` when absent, else the transfer or why it is not one.
fn transfer_of(provenance: &Map<String, Value>) -> Option<Result<Transfer, String>> {
    let v = provenance.get(GAMMA_KEY)?;
    let text = match v {
        Value::String(s) => s.clone(),
        Value::Number(n) => n.to_string(),
        other => other.to_string(),
    };
    Some(text.parse::<Transfer>())
}

/// The folder holding a design, given either the folder or its `design.json`.
pub fn design_dir(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.to_path_buf()
    } else {
        path.parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."))
    }
}

/// The files [`read_design`] reads for `path` (its `design.json` and the images it names, as
/// far as they can be found), so that a command can refuse an output that would replace one.
pub fn input_files(path: &Path) -> Vec<PathBuf> {
    let json_path = if path.is_dir() {
        path.join("design.json")
    } else {
        path.to_path_buf()
    };
    let dir = design_dir(path);
    let mut out = vec![json_path.clone()];
    let listed = crate::input::read_capped(&json_path, crate::input::MAX_DESIGN_JSON_BYTES)
        .ok()
        .and_then(|b| serde_json::from_slice::<Value>(&b).ok());
    if let Some(v) = listed {
        let names = v["layers"]
            .as_array()
            .into_iter()
            .flatten()
            .chain(std::iter::once(&v["target"]));
        out.extend(names.filter_map(Value::as_str).map(|r| dir.join(r)));
        let lightings = v["lightings"].as_array().into_iter().flatten();
        out.extend(
            lightings
                .filter_map(|l| l["target"].as_str())
                .map(|r| dir.join(r)),
        );
    }
    out
}

/// Read a design from `path` (its `design.json`, or the folder holding it) and check that its
/// layer images and target agree with its scene.
pub fn read_design(path: &Path) -> Result<Design, DesignError> {
    let json_path = if path.is_dir() {
        path.join("design.json")
    } else {
        path.to_path_buf()
    };
    let dir = design_dir(path);
    let shown = json_path.display().to_string();
    let bytes = crate::input::read_capped(&json_path, crate::input::MAX_DESIGN_JSON_BYTES)
        .map_err(|e| DesignError::Io(shown.clone(), e))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| DesignError::Json(shown.clone(), "not a UTF-8 text file".into()))?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let file: DesignFile =
        serde_json::from_str(text).map_err(|e| DesignError::Json(shown.clone(), e.to_string()))?;
    if ![FORMAT, FORMAT_V1, FORMAT_V3, FORMAT_V4].contains(&file.format.as_str()) {
        return Err(DesignError::Json(
            shown,
            format!(
                "format is {:?}, expected {FORMAT_V4:?}, {FORMAT_V3:?}, {FORMAT:?} or {FORMAT_V1:?}",
                file.format
            ),
        ));
    }
    if file.layer_kinds.is_some() != (file.format == FORMAT_V3) {
        return Err(DesignError::Json(
            shown,
            format!("\"layer_kinds\" is given exactly when the format is {FORMAT_V3:?}"),
        ));
    }
    let scene = Scene::from_json(&file.scene.to_string())
        .map_err(|e| DesignError::Scene(shown.clone(), e))?;
    if (file.format == FORMAT_V4) != file.extra.contains_key("lightings") {
        return Err(DesignError::Json(
            shown,
            format!("\"lightings\" is given exactly when the format is {FORMAT_V4:?}"),
        ));
    }
    if file.layers.len() != scene.layers.len() {
        return Err(DesignError::Inconsistent(
            shown,
            format!(
                "lists {} layer images for a scene of {} layers",
                file.layers.len(),
                scene.layers.len()
            ),
        ));
    }
    let kinds = file
        .layer_kinds
        .clone()
        .unwrap_or_else(|| vec![LayerKind::Binary; file.layers.len()]);
    if kinds.len() != file.layers.len() {
        return Err(DesignError::Inconsistent(
            shown,
            format!(
                "gives {} layer kinds for {} layer images",
                kinds.len(),
                file.layers.len()
            ),
        ));
    }
    if kinds.contains(&LayerKind::Gray)
        && let Err(e) = crate::render::gray::check_scene(&scene)
    {
        return Err(DesignError::Inconsistent(shown, e));
    }
    let mut layers = Vec::new();
    let mut gray = Vec::new();
    // Paths in design.json stay inside the design folder; only capped regular files are read.
    let inside = |rel: &str, field: &str| {
        crate::input::confined(&dir, rel, field)
            .map_err(|e| DesignError::Inconsistent(shown.clone(), e))
    };
    let read = |p: &Path| {
        crate::input::read_capped(p, crate::input::MAX_IMAGE_BYTES)
            .map_err(|e| DesignError::Io(p.display().to_string(), e))
    };
    for (k, rel) in file.layers.iter().enumerate() {
        let p = inside(rel, &format!("layers[{k}]"))?;
        let bytes = read(&p)?;
        let what = p.display().to_string();
        match kinds[k] {
            LayerKind::Binary => {
                layers.push(imageio::decode_layer(&bytes, scene.layers[k].cells, &what)?);
                gray.push(None);
            }
            LayerKind::Gray => {
                let g = imageio::decode_gray_layer(&bytes, scene.layers[k].cells, &what)?;
                layers.push(g.threshold());
                gray.push(Some(g));
            }
        }
    }
    if file.layer_kinds.is_none() {
        gray.clear();
    }
    let transfer = match transfer_of(&file.provenance) {
        None => Transfer::Gamma(1.0),
        Some(Ok(t)) => t,
        Some(Err(e)) => {
            return Err(DesignError::Json(
                shown,
                format!("provenance.{GAMMA_KEY}: {e}"),
            ));
        }
    };
    let target = match &file.target {
        None => None,
        Some(rel) => {
            let p = inside(rel, "target")?;
            let bytes = read(&p)?;
            let (w, h, v) = imageio::decode_target(&bytes, transfer, &p.display().to_string())?;
            if [w, h] != scene.screen.pixels {
                return Err(DesignError::Inconsistent(
                    p.display().to_string(),
                    format!(
                        "target is {w}×{h} pixels, the screen has {}×{}",
                        scene.screen.pixels[0], scene.screen.pixels[1]
                    ),
                ));
            }
            Some(v)
        }
    };
    Ok(Design {
        scene,
        layers,
        gray,
        target,
        provenance: file.provenance,
        extra: file.extra,
    })
}

#[cfg(test)]
mod tests;
