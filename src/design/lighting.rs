//! Designs of scenes with light groups (`softshadow-design/4`): one stack of layers and, per
//! lighting, its target (gray or colour), its physical shadow and its metrics.
//!
//! In `design.json` the `lightings` list holds per lighting `target` and `shadow` (paths in the
//! folder, `targets/NN.png`, `shadows/NN.png`), `colour` (three channels or one), `transfer`
//! (how the 8-bit target values map to linear light: `"srgb"` or `{"gamma": g}`) and `metrics`.
//! Every shadow PNG is sRGB-encoded and tagged `sRGB` (RGB for a colour lighting), what an eye
//! or a camera sees; a target PNG is tagged by its transfer (`sRGB`, or the `gAMA` of a gamma).
//! The layers, scene and provenance are read by [`super::read_design`] like every other version.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::{Design, DesignError, FORMAT_V4, Png, layer_path};
use crate::atomic::FileSet;
use crate::colour::{Transfer, mean_ciede2000};
use crate::imageio;
use crate::render::lighting::{Lightings, Picture};

/// The provenance key of the light-group optimiser's final lighting weights (one positive
/// number per lighting, mean 1): the error the design was optimised for weighs lighting l's
/// squared error by the l-th. Absent in a design of one lighting, of an unbalanced optimiser,
/// or written before it was recorded: every weight 1.
pub const LIGHTING_WEIGHTS_KEY: &str = "lighting_weights";

/// One lighting's target as stored: the 8-bit encoded values and how they decode.
#[derive(Debug, Clone, PartialEq)]
pub struct LightingTarget {
    /// Three channels (a colour target) or one (gray, every entry's three values equal).
    pub colour: bool,
    /// 8-bit encoded values per pixel, row-major.
    pub encoded: Vec<[u8; 3]>,
    pub transfer: Transfer,
}

impl LightingTarget {
    /// The linear target the optimiser matches.
    pub fn picture(&self) -> Picture {
        let dec = |v: u8| self.transfer.decode(v as f64 / 255.0);
        let channels = if self.colour { 3 } else { 1 };
        Picture {
            channels: (0..channels)
                .map(|c| self.encoded.iter().map(|p| dec(p[c])).collect())
                .collect(),
        }
    }
}

/// Physical figures of one lighting's shadow against its target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LightingMetrics {
    /// PSNR (dB) per channel of the linear image (one entry for a gray lighting).
    pub psnr_db: [f64; 3],
    /// The mean of the per-channel PSNR.
    pub mean_psnr_db: f64,
    /// Mean CIEDE2000 colour difference (a gray image is compared as its gray colour).
    pub ciede2000: f64,
    /// SSIM of the linear image, the mean over its channels (absent in designs written
    /// before it was recorded).
    #[serde(default)]
    pub ssim: f64,
}

impl LightingMetrics {
    /// Compare an image (one vector per channel, linear) with a target of as many channels.
    pub fn compare(
        image: &[Vec<f64>],
        target: &Picture,
        width: usize,
        height: usize,
    ) -> LightingMetrics {
        let mut psnr_db = [0.0; 3];
        let mut ssim = 0.0;
        for (c, (i, t)) in image.iter().zip(&target.channels).enumerate() {
            psnr_db[c] = crate::metrics::psnr(i, t);
            ssim += crate::metrics::ssim(i, t, width, height);
        }
        let n = image.len().max(1);
        if n == 1 {
            psnr_db = [psnr_db[0]; 3];
        }
        let mean_psnr_db = psnr_db.iter().sum::<f64>() / 3.0;
        let img = Picture {
            channels: image.to_vec(),
        };
        LightingMetrics {
            psnr_db,
            mean_psnr_db,
            ciede2000: mean_ciede2000(&img.rgb(), &target.rgb()),
            ssim: ssim / n as f64,
        }
    }
}

/// A design with one target per lighting.
#[derive(Debug, Clone)]
pub struct LightingDesign {
    /// Scene (with its groups), layers and provenance; `target` is `None`.
    pub design: Design,
    pub targets: Vec<LightingTarget>,
}

/// What [`LightingDesign::images`] renders.
#[derive(Debug, Clone, PartialEq)]
pub struct LightingImages {
    /// Per lighting its physical shadow, sRGB-encoded as every shadow is.
    pub shadows: Vec<Png>,
    pub targets: Vec<Png>,
    pub layers: Vec<Png>,
    pub metrics: Vec<LightingMetrics>,
}

/// Path of lighting l's target and shadow in a design folder.
pub fn target_path(l: usize) -> String {
    format!("targets/{l:02}.png")
}

/// Path of lighting l's shadow.
pub fn shadow_path(l: usize) -> String {
    format!("shadows/{l:02}.png")
}

pub fn encode(width: usize, height: usize, channels: &[Vec<f64>], t: Transfer) -> Png {
    let q = |v: f64| (t.encode(v) * 255.0).round().clamp(0.0, 255.0) as u8;
    let bytes = if channels.len() == 3 {
        let px: Vec<[u8; 3]> = (0..width * height)
            .map(|p| [q(channels[0][p]), q(channels[1][p]), q(channels[2][p])])
            .collect();
        encode_rgb_tagged(width, height, &px, t)
    } else {
        let px: Vec<u8> = channels[0].iter().map(|&v| q(v)).collect();
        imageio::encode_gray_png_tagged(width, height, &px, imageio::PngTag::Light(t))
    };
    Png {
        width: width as u32,
        height: height as u32,
        bytes,
    }
}

/// An 8-bit RGB PNG tagged as the gray ones are ([`imageio::PngTag::Light`]): `sRGB` with its
/// `gAMA` for sRGB-encoded values, `gAMA` = 1/γ for a gamma curve, so that a viewer that
/// manages colour shows the colours meant.
fn encode_rgb_tagged(width: usize, height: usize, px: &[[u8; 3]], t: Transfer) -> Vec<u8> {
    assert_eq!(px.len(), width * height);
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width as u32, height as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    match t {
        Transfer::Srgb => {
            encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
            // The gAMA a reader that knows no sRGB chunk should use (PNG spec, 11.3.3.5).
            encoder.set_source_gamma(png::ScaledFloat::from_scaled(45_455));
        }
        Transfer::Gamma(g) => {
            let scaled = (100_000.0 / g).round().clamp(1.0, u32::MAX as f64) as u32;
            encoder.set_source_gamma(png::ScaledFloat::from_scaled(scaled));
        }
    }
    let raw: Vec<u8> = px.iter().flatten().copied().collect();
    let mut writer = encoder.write_header().expect("valid PNG header");
    writer
        .write_image_data(&raw)
        .expect("encoding into memory cannot fail");
    writer.finish().expect("encoding into memory cannot fail");
    out
}

fn transfer_json(t: Transfer) -> Value {
    match t {
        Transfer::Srgb => Value::from("srgb"),
        Transfer::Gamma(g) => serde_json::json!({ "gamma": g }),
    }
}

fn transfer_of(v: &Value) -> Option<Transfer> {
    if v.as_str() == Some("srgb") {
        return Some(Transfer::Srgb);
    }
    let g = v.get("gamma")?.as_f64()?;
    (g.is_finite() && g > 0.0).then_some(Transfer::Gamma(g))
}

impl LightingDesign {
    /// The linear targets, one per lighting.
    pub fn pictures(&self) -> Vec<Picture> {
        self.targets.iter().map(LightingTarget::picture).collect()
    }

    /// The optimiser's final lighting weights from the provenance's [`LIGHTING_WEIGHTS_KEY`]:
    /// `Ok(None)` when absent, else one number in [0.001, 1000] per lighting (the range the
    /// optimiser clamps its weights to, so no weight can overflow an error) or why not.
    pub fn lighting_weights(&self) -> Result<Option<Vec<f64>>, String> {
        let Some(v) = self.design.provenance.get(LIGHTING_WEIGHTS_KEY) else {
            return Ok(None);
        };
        let bad = || {
            format!(
                "provenance.{LIGHTING_WEIGHTS_KEY} must list one number in [0.001, 1000] per \
                 lighting ({})",
                self.targets.len()
            )
        };
        let list = v.as_array().ok_or_else(bad)?;
        let w: Vec<f64> = list
            .iter()
            .map(|x| x.as_f64().filter(|x| (1e-3..=1e3).contains(x)))
            .collect::<Option<_>>()
            .ok_or_else(bad)?;
        if w.len() != self.targets.len() {
            return Err(bad());
        }
        Ok(Some(w))
    }

    /// The combined physical state of the layers against the targets.
    pub fn state(&self) -> Lightings {
        Lightings::new(
            &self.design.scene,
            self.design.layers.clone(),
            &self.pictures(),
            None,
        )
    }

    /// Every lighting's shadow, the targets, the layers and the metrics, from one render.
    pub fn images(&self) -> LightingImages {
        let [w, h] = self.design.scene.screen.pixels;
        let state = self.state();
        let pictures = self.pictures();
        let mut shadows = Vec::new();
        let mut targets = Vec::new();
        let mut metrics = Vec::new();
        for (l, t) in self.targets.iter().enumerate() {
            let image = state.image(l);
            shadows.push(encode(w, h, &image, Transfer::Srgb));
            targets.push(encode(w, h, &pictures[l].channels, t.transfer));
            metrics.push(LightingMetrics::compare(&image, &pictures[l], w, h));
        }
        let layers = self
            .design
            .layers
            .iter()
            .map(|g| Png {
                width: g.cols as u32,
                height: g.rows as u32,
                bytes: imageio::encode_layer(g),
            })
            .collect();
        LightingImages {
            shadows,
            targets,
            layers,
            metrics,
        }
    }

    /// The design folder: `design.json` (version 4), `layers/NN.png`, `targets/NN.png`,
    /// `shadows/NN.png`.
    pub fn files_with(&self, images: &LightingImages) -> FileSet {
        let mut files = FileSet::new();
        let mut names = Vec::new();
        for (k, g) in images.layers.iter().enumerate() {
            names.push(layer_path(k));
            files.add(layer_path(k), g.bytes.clone());
        }
        let mut lightings = Vec::new();
        for (l, t) in self.targets.iter().enumerate() {
            files.add(target_path(l), images.targets[l].bytes.clone());
            files.add(shadow_path(l), images.shadows[l].bytes.clone());
            lightings.push(serde_json::json!({
                "target": target_path(l),
                "shadow": shadow_path(l),
                "colour": t.colour,
                "transfer": transfer_json(t.transfer),
                "metrics": images.metrics[l],
            }));
        }
        let mut doc = serde_json::Map::new();
        doc.insert("format".into(), FORMAT_V4.into());
        doc.insert(
            "scene".into(),
            serde_json::to_value(&self.design.scene).expect("scene serialises"),
        );
        doc.insert("layers".into(), names.into());
        doc.insert("lightings".into(), lightings.into());
        doc.insert(
            "provenance".into(),
            Value::Object(self.design.provenance.clone()),
        );
        for (k, v) in &self.design.extra {
            if k != "lightings" {
                doc.insert(k.clone(), v.clone());
            }
        }
        let mut json = serde_json::to_string_pretty(&Value::Object(doc)).expect("serialises");
        json.push('\n');
        files.add("design.json", json.into_bytes());
        files
    }
}

impl Design {
    /// Whether the design has one target per lighting (`softshadow-design/4`, a scene with
    /// light groups): stages that compare one image with one target refuse it.
    pub fn is_lighting(&self) -> bool {
        self.extra.contains_key("lightings")
    }
}

/// Read a version-4 design (its layers through [`super::read_design`], then every lighting's
/// target), checking one entry per lighting of its scene.
pub fn read_lighting_design(path: &Path) -> Result<LightingDesign, DesignError> {
    lighting_design_of(super::read_design(path)?, path)
}

/// The version-4 design of `design`, as [`super::read_design`] read it from `path`: every
/// lighting's target read beside it and checked, so a caller that has the design already
/// (`postprocess`, `render`) does not read its `design.json` again.
pub fn lighting_design_of(mut design: Design, path: &Path) -> Result<LightingDesign, DesignError> {
    let dir = super::design_dir(path);
    let shown = if path.is_dir() {
        path.join("design.json")
    } else {
        path.to_path_buf()
    }
    .display()
    .to_string();
    let bad = |m: String| DesignError::Inconsistent(shown.clone(), m);
    let Some(list) = design.extra.remove("lightings") else {
        return Err(bad(format!(
            "is not a design with light groups (format {FORMAT_V4:?})"
        )));
    };
    let list = list
        .as_array()
        .ok_or_else(|| bad("\"lightings\" must be a list".into()))?;
    let want = design.scene.lighting_count();
    if list.len() != want {
        return Err(bad(format!(
            "lists {} lightings for a scene of {want}",
            list.len()
        )));
    }
    let mut targets = Vec::new();
    for (l, entry) in list.iter().enumerate() {
        let field = |f: &str| format!("lightings[{l}].{f}");
        let rel = entry["target"]
            .as_str()
            .ok_or_else(|| bad(format!("{} must name a file", field("target"))))?;
        let colour = entry["colour"]
            .as_bool()
            .ok_or_else(|| bad(format!("{} must be true or false", field("colour"))))?;
        let transfer = transfer_of(&entry["transfer"]).ok_or_else(|| {
            bad(format!(
                "{} must be \"srgb\" or {{\"gamma\": g > 0}}",
                field("transfer")
            ))
        })?;
        let p = crate::input::confined(&dir, rel, &field("target")).map_err(&bad)?;
        let bytes = crate::input::read_capped(&p, crate::input::MAX_IMAGE_BYTES)
            .map_err(|e| DesignError::Io(p.display().to_string(), e))?;
        let (w, h, encoded) = imageio::decode_rgb8(&bytes, &p.display().to_string())?;
        if [w, h] != design.scene.screen.pixels {
            return Err(DesignError::Inconsistent(
                p.display().to_string(),
                format!(
                    "target is {w}×{h} pixels, the screen has {}×{}",
                    design.scene.screen.pixels[0], design.scene.screen.pixels[1]
                ),
            ));
        }
        targets.push(LightingTarget {
            colour,
            encoded,
            transfer,
        });
    }
    design
        .extra
        .insert("lightings".into(), Value::Array(list.clone()));
    Ok(LightingDesign { design, targets })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::LayerGrid;
    use crate::scene::{GridSelect, LightGroup, Scene, Select, preset};

    #[test]
    fn a_colour_and_a_gray_lighting_round_trip_through_a_folder() {
        let mut scene = preset("small").unwrap();
        scene.light_groups = vec![
            LightGroup {
                name: "red".into(),
                colour: [1.0, 0.0, 0.0],
                lighting: 0,
                select: Select::Grid(GridSelect::strided([2, 1], [0, 0])),
            },
            LightGroup {
                name: "cyan".into(),
                colour: [0.0, 1.0, 1.0],
                lighting: 0,
                select: Select::Grid(GridSelect::strided([2, 1], [1, 0])),
            },
            LightGroup {
                name: "all".into(),
                colour: [1.0; 3],
                lighting: 1,
                select: Select::Grid(GridSelect::strided([1, 1], [0, 0])),
            },
        ];
        let scene = Scene::new(scene).unwrap();
        let n = scene.pixel_count();
        let mut layers: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
        layers[0].set(3, 3, true);
        let d = LightingDesign {
            design: Design::binary(scene, layers, None),
            targets: vec![
                LightingTarget {
                    colour: true,
                    encoded: (0..n).map(|p| [(p % 251) as u8, 40, 200]).collect(),
                    transfer: Transfer::Srgb,
                },
                LightingTarget {
                    colour: false,
                    encoded: (0..n).map(|p| [(p % 7 * 30) as u8; 3]).collect(),
                    transfer: Transfer::Gamma(1.0),
                },
            ],
        };
        let images = d.images();
        // Every shadow and the colour target are tagged sRGB with its fallback gAMA (1/2.2,
        // PNG spec 11.3.3.5), colour ones as RGB; the gray linear target by a gAMA of 1 alone.
        // (colour type, sRGB chunk, gAMA value) read from the chunks themselves.
        let tags = |png: &Png| {
            let b = &png.bytes;
            let (mut at, mut srgb, mut gama) = (8, false, None);
            while at + 8 <= b.len() {
                let len = u32::from_be_bytes(b[at..at + 4].try_into().unwrap()) as usize;
                let data = &b[at + 8..at + 8 + len];
                match &b[at + 4..at + 8] {
                    b"sRGB" => srgb = true,
                    b"gAMA" => gama = Some(u32::from_be_bytes(data[..4].try_into().unwrap())),
                    _ => {}
                }
                at += 12 + len;
            }
            (b[25], srgb, gama)
        };
        assert_eq!(tags(&images.shadows[0]), (2, true, Some(45_455)));
        assert_eq!(tags(&images.targets[0]), (2, true, Some(45_455)));
        assert_eq!(tags(&images.shadows[1]), (0, true, Some(45_455)));
        assert_eq!(tags(&images.targets[1]), (0, false, Some(100_000)));
        assert!(
            images
                .metrics
                .iter()
                .all(|m| m.ssim > -1.0 && m.ssim <= 1.0)
        );
        let tmp = tempfile::tempdir().unwrap();
        d.files_with(&images).commit(tmp.path()).unwrap();
        let back = read_lighting_design(tmp.path()).unwrap();
        assert_eq!(back.targets, d.targets);
        assert_eq!(back.design.layers, d.design.layers);
        assert!(back.design.is_lighting());
        assert_eq!(back.images(), images);
        // The old reader reads the layers but never a target for a lighting design.
        assert!(
            super::super::read_design(tmp.path())
                .unwrap()
                .target
                .is_none()
        );
    }
}
