//! The installation as a glTF scene: each layer's mesh with its bottom face at the layer's
//! height, the screen textured with the shadow, the light array (emissive squares and a few
//! `KHR_lights_punctual` point lights).

use std::borrow::{Borrow, Cow};

use gltf_json as json;
use json::validation::Checked::Valid;
use json::validation::USize64;

use super::buffers::{Builder, Prim, layer_prim, material};
use super::{GltfOptions, dir_to_gltf, srgb8, to_gltf};
use crate::design::Design;
use crate::export::{ExportError, TriMesh};
use crate::imageio::encode_gray_png;
use crate::render::Shadow;
use crate::scene::Lights;

/// The point lights that stand in for the whole array: an even sub-grid of a light grid, or
/// evenly spaced entries of a point list. Positions in mm.
fn chosen_lights(design: &Design, cap: usize) -> Vec<[f64; 3]> {
    let all = design.scene.light_positions();
    if cap == 0 || all.is_empty() {
        return Vec::new();
    }
    match &design.scene.lights {
        Lights::Grid(g) => {
            let side = ((cap as f64).sqrt().floor() as usize).max(1);
            let (nx, ny) = (g.count[0].min(side), g.count[1].min(side));
            let pick = |k: usize, n: usize, of: usize| {
                (((k as f64 + 0.5) * of as f64 / n as f64) - 0.5).round() as usize
            };
            let mut out = Vec::new();
            for j in 0..ny {
                for i in 0..nx {
                    out.push(all[pick(j, ny, g.count[1]) * g.count[0] + pick(i, nx, g.count[0])]);
                }
            }
            out
        }
        Lights::Points(_) => {
            let n = all.len().min(cap);
            (0..n).map(|k| all[k * all.len() / n]).collect()
        }
    }
}

/// One emissive square per light at `lights` (mm), facing the screen.
fn light_squares(lights: &[[f64; 3]], side: f64) -> Prim {
    let mut panel = Prim::default();
    let down = dir_to_gltf([0.0, 0.0, -1.0]);
    for l in lights {
        let h = side / 2.0;
        let base = panel.positions.len() as u32;
        // Counter-clockwise seen from below (−z), so the front faces the screen.
        for [dx, dy] in [[-h, -h], [-h, h], [h, h], [h, -h]] {
            panel.positions.push(to_gltf([l[0] + dx, l[1] + dy, l[2]]));
            panel.normals.push(down);
        }
        panel
            .indices
            .extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    panel
}

/// The lights' material: black base, emissive in `colour` (its largest channel 1).
fn glow_material(name: &str, colour: [f32; 3]) -> json::Material {
    let mut glow = material(name, [0.0, 0.0, 0.0, 1.0], 1.0, true);
    glow.emissive_factor = json::material::EmissiveFactor(colour);
    // The update fills extension fields that other gltf-json features may add.
    #[allow(clippy::needless_update)]
    let extensions = json::extensions::material::Material {
        emissive_strength: Some(json::extensions::material::EmissiveStrength {
            emissive_strength: json::extensions::material::EmissiveStrengthFactor(4.0),
        }),
        ..Default::default()
    };
    glow.extensions = Some(extensions);
    glow
}

/// `KHR_lights_punctual` point lights at the given positions (mm) and colours, which together
/// give the screen `screen_lux` from their mean height; their nodes, named with `prefix`.
fn point_lights(
    b: &mut Builder,
    chosen: &[([f64; 3], [f32; 3])],
    screen_lux: f64,
    prefix: &str,
) -> Vec<json::Index<json::Node>> {
    let mean_z_m = chosen.iter().map(|p| p.0[2]).sum::<f64>() / chosen.len() as f64 * 0.001;
    let each_cd = screen_lux * mean_z_m * mean_z_m / chosen.len() as f64;
    let mut nodes = Vec::new();
    for (i, (p, colour)) in chosen.iter().enumerate() {
        let light = b
            .root
            .push(json::extensions::scene::khr_lights_punctual::Light {
                color: *colour,
                extensions: None,
                extras: Default::default(),
                intensity: each_cd as f32,
                name: Some(format!("{prefix}point-{i:02}")),
                range: None,
                spot: None,
                type_: Valid(json::extensions::scene::khr_lights_punctual::Type::Point),
            });
        let node = b.root.push(json::Node {
            name: Some(format!("{prefix}point light {i:02}")),
            translation: Some(to_gltf(*p)),
            extensions: Some(json::extensions::scene::Node {
                khr_lights_punctual: Some(
                    json::extensions::scene::khr_lights_punctual::KhrLightsPunctual { light },
                ),
            }),
            ..Default::default()
        });
        nodes.push(node);
    }
    nodes
}

/// A group colour as an emissive colour: scaled so its largest channel is 1 (None when black).
fn emissive(colour: [f64; 3]) -> Option<[f32; 3]> {
    let m = colour.iter().copied().fold(0.0, f64::max);
    (m > 0.0).then(|| colour.map(|c| (c / m) as f32))
}

/// Per lighting of a scene with light groups, a scene named `lighting NN` holding the layer
/// nodes (shared with the default scene), a screen textured with that lighting's own shadow
/// (in colour where a group is coloured, as `shadow-L<k>.png`), one emissive node per group of
/// its LEDs in the group's colour, and up to `max_point_lights` point lights of its LEDs in
/// their colours. The default scene stays every light at once.
fn lighting_scenes(
    b: &mut Builder,
    design: &Design,
    layer_nodes: &[json::Index<json::Node>],
    sampler: json::Index<json::texture::Sampler>,
    side: f64,
    opts: &GltfOptions,
    shadows: &[(String, Vec<u8>)],
) {
    let scene = &design.scene;
    let groups = scene.groups();
    let all = scene.light_positions();
    for (l, (_, png)) in shadows.iter().enumerate() {
        let mut nodes = layer_nodes.to_vec();
        let view = b.view(png, None);
        nodes.push(screen_node(
            b,
            scene,
            view,
            sampler,
            &format!(", lighting {l:02}"),
        ));
        // The lighting's LEDs in their colours, and the point lights that stand in for them.
        let mut lit: Vec<(usize, [f32; 3])> = Vec::new();
        for g in groups.iter().filter(|g| g.lighting == l) {
            let Some(colour) = emissive(g.colour) else {
                continue;
            };
            let positions: Vec<[f64; 3]> = g.lights.iter().map(|&i| all[i]).collect();
            let glow = b
                .root
                .push(glow_material(&format!("light, {}", g.name), colour));
            let mesh = b.mesh(
                &format!("lights, lighting {l:02}, {}", g.name),
                &light_squares(&positions, side),
                glow,
            );
            nodes.push(b.node(
                format!("lighting {l:02}: {} ({} lights)", g.name, positions.len()),
                Some(mesh),
                [0.0; 3],
            ));
            lit.extend(g.lights.iter().map(|&i| (i, colour)));
        }
        // Evenly spaced over the lighting's LEDs in the scene's light order.
        lit.sort_by_key(|&(i, _)| i);
        let n = lit.len().min(opts.max_point_lights);
        if n > 0 {
            let chosen: Vec<_> = (0..n)
                .map(|k| {
                    let (i, colour) = lit[k * lit.len() / n];
                    (all[i], colour)
                })
                .collect();
            let prefix = format!("lighting {l:02} ");
            nodes.extend(point_lights(b, &chosen, opts.screen_lux, &prefix));
        }
        b.root.push(json::Scene {
            extensions: None,
            extras: Default::default(),
            name: Some(format!("lighting {l:02}")),
            nodes,
        });
    }
}

/// The screen at z = 0 textured with the PNG in buffer view `png`: its image and texture named
/// `shadow{label}`, its material and mesh `screen{label}`, its node `screen{label} (z = 0)`.
/// The default scene's screen has no label, each lighting's is `, lighting NN`.
fn screen_node(
    b: &mut Builder,
    scene: &crate::scene::Scene,
    png: json::Index<json::buffer::View>,
    sampler: json::Index<json::texture::Sampler>,
    label: &str,
) -> json::Index<json::Node> {
    let image = b.root.push(json::Image {
        buffer_view: Some(png),
        mime_type: Some(json::image::MimeType("image/png".into())),
        name: Some(format!("shadow{label}")),
        uri: None,
        extensions: None,
        extras: Default::default(),
    });
    let texture = b.root.push(json::Texture {
        name: Some(format!("shadow{label}")),
        sampler: Some(sampler),
        source: image,
        extensions: None,
        extras: Default::default(),
    });
    let mut screen_mat = material(&format!("screen{label}"), [1.0; 4], 1.0, true);
    screen_mat.pbr_metallic_roughness.base_color_texture = Some(json::texture::Info {
        index: texture,
        tex_coord: 0,
        extensions: None,
        extras: Default::default(),
    });
    let screen_mat = b.root.push(screen_mat);
    let screen_mesh = b.mesh(&format!("screen{label}"), &screen_prim(scene), screen_mat);
    b.node(
        format!("screen{label} (z = 0)"),
        Some(screen_mesh),
        [0.0; 3],
    )
}

/// The screen quad (z = 0), counter-clockwise seen from above so its front faces the lights,
/// with image row 0 at the +y edge (glTF's v = 0).
fn screen_prim(scene: &crate::scene::Scene) -> Prim {
    let s = &scene.screen;
    let (x0, x1) = (s.center[0] - s.size[0] / 2.0, s.center[0] + s.size[0] / 2.0);
    let (y0, y1) = (s.center[1] - s.size[1] / 2.0, s.center[1] + s.size[1] / 2.0);
    let up = dir_to_gltf([0.0, 0.0, 1.0]);
    Prim {
        positions: [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
            .iter()
            .map(|&[x, y]| to_gltf([x, y, 0.0]))
            .collect(),
        normals: vec![up; 4],
        uvs: vec![[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]],
        indices: vec![0, 1, 2, 0, 2, 3],
    }
}

/// [`scene_glb_with`] with the default [`GltfOptions`].
pub fn scene_glb(
    design: &Design,
    meshes: &[impl Borrow<TriMesh>],
    shadow: &Shadow,
) -> Result<Vec<u8>, ExportError> {
    scene_glb_with(design, meshes, shadow, &GltfOptions::default(), None)
}

/// The installation as a binary glTF: `meshes[k]` is layer k's mesh (installation mm, printed
/// flat with z ∈ [0, thickness]); it is placed with its bottom face at the layer's height, so it
/// spans `[z, z + thickness]` as the scene's build section says. The
/// screen (z = 0) is textured with `shadow`, the physical render of the design.
///
/// With light groups, `lightings` are each lighting's shadow PNGs as
/// [`leds::lighting_shadows`](crate::export::leds::lighting_shadows) makes them, when the
/// caller has them already (the export writes them beside `scene.glb`); `None` renders them.
pub fn scene_glb_with(
    design: &Design,
    meshes: &[impl Borrow<TriMesh>],
    shadow: &Shadow,
    opts: &GltfOptions,
    lightings: Option<&[(String, Vec<u8>)]>,
) -> Result<Vec<u8>, ExportError> {
    let scene = &design.scene;
    if meshes.len() != scene.layers.len() {
        return Err(ExportError::Invalid(format!(
            "glTF: {} layer meshes for {} scene layers",
            meshes.len(),
            scene.layers.len()
        )));
    }
    let [sw, sh] = scene.screen.pixels;
    if [shadow.width, shadow.height] != [sw, sh]
        || shadow.lit.len() != sw * sh
        || shadow.lights == 0
    {
        return Err(ExportError::Invalid(format!(
            "glTF: the shadow is {}×{} pixels, the screen has {sw}×{sh}",
            shadow.width, shadow.height
        )));
    }
    let positive = |v: f64| v.is_finite() && v > 0.0;
    if !positive(opts.screen_lux)
        || !positive(opts.light_square_fraction)
        || !positive(opts.light_square_mm)
    {
        return Err(ExportError::Invalid(
            "glTF: screen_lux, light_square_fraction and light_square_mm must be positive".into(),
        ));
    }

    let mut b = Builder {
        root: json::Root {
            asset: json::Asset {
                generator: Some("softshadow".into()),
                ..Default::default()
            },
            ..Default::default()
        },
        bin: Vec::new(),
    };
    let mut nodes = Vec::new();

    // Layers.
    let layer_mat = b
        .root
        .push(material("layer", [0.06, 0.06, 0.07, 1.0], 0.7, false));
    for (k, (layer, m)) in scene
        .layers
        .iter()
        .zip(meshes.iter().map(Borrow::borrow))
        .enumerate()
    {
        let prim = layer_prim(k, m)?;
        // The mesh's bottom face goes at the layer's z: the slab spans [z, z + thickness], the
        // scene's build convention (and the face that rests on the LEGO course).
        let lo = m
            .vertices
            .iter()
            .map(|v| v[2])
            .fold(f64::INFINITY, f64::min);
        let bottom = if lo.is_finite() { lo } else { 0.0 };
        let name = format!("layer-{k:02} (z = {} mm)", layer.z);
        let mesh = if prim.indices.is_empty() {
            None
        } else {
            Some(b.mesh(&format!("layer-{k:02}"), &prim, layer_mat))
        };
        let lift = to_gltf([0.0, 0.0, layer.z - bottom]);
        nodes.push(b.node(name, mesh, lift));
    }

    // Screen with the shadow texture (image row 0 is the +y edge, like glTF's v = 0).
    let gray: Vec<u8> = shadow.brightness().into_iter().map(srgb8).collect();
    let png = encode_gray_png(sw, sh, &gray);
    let png_view = b.view(&png, None);
    let sampler = b.root.push(json::texture::Sampler {
        mag_filter: Some(Valid(json::texture::MagFilter::Linear)),
        min_filter: Some(Valid(json::texture::MinFilter::Linear)),
        wrap_s: Valid(json::texture::WrappingMode::ClampToEdge),
        wrap_t: Valid(json::texture::WrappingMode::ClampToEdge),
        ..Default::default()
    });
    nodes.push(screen_node(&mut b, scene, png_view, sampler, ""));

    // The light array: one emissive square per light, facing the screen.
    let lights = scene.light_positions();
    let side = match &scene.lights {
        Lights::Grid(g) => {
            let pitch = (g.size[0] / g.count[0] as f64).min(g.size[1] / g.count[1] as f64);
            pitch * opts.light_square_fraction
        }
        Lights::Points(_) => opts.light_square_mm,
    };
    let glow = b.root.push(glow_material("light", [1.0, 1.0, 1.0]));
    let panel_mesh = b.mesh("lights", &light_squares(&lights, side), glow);
    nodes.push(b.node(
        format!("light array ({} lights)", lights.len()),
        Some(panel_mesh),
        [0.0; 3],
    ));

    // A few point lights that together give the screen `screen_lux`.
    let chosen = chosen_lights(design, opts.max_point_lights);
    if !chosen.is_empty() {
        let white: Vec<([f64; 3], [f32; 3])> = chosen.iter().map(|&p| (p, [1.0; 3])).collect();
        nodes.extend(point_lights(&mut b, &white, opts.screen_lux, ""));
        b.root.extensions_used.push("KHR_lights_punctual".into());
    }
    b.root
        .extensions_used
        .push("KHR_materials_emissive_strength".into());

    let layer_nodes = nodes[..scene.layers.len()].to_vec();
    let scene_index = b.root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: Some("softshadow installation".into()),
        nodes,
    });
    b.root.scene = Some(scene_index);
    // Light groups: one more scene per lighting, so a viewer can switch the panel's states.
    if scene.has_groups() && !design.has_gray() {
        // (Its point lights exist only when the default scene's do, which declared the
        // extension.)
        let rendered;
        let shadows = match lightings {
            Some(s) => s,
            None => {
                rendered = crate::export::leds::lighting_shadows(scene, &design.layers);
                &rendered
            }
        };
        lighting_scenes(&mut b, design, &layer_nodes, sampler, side, opts, shadows);
    }
    while !b.bin.len().is_multiple_of(4) {
        b.bin.push(0);
    }
    b.root.push(json::Buffer {
        byte_length: USize64(b.bin.len() as u64),
        name: None,
        uri: None,
        extensions: None,
        extras: Default::default(),
    });
    let text = json::serialize::to_vec(&b.root)
        .map_err(|e| ExportError::Invalid(format!("glTF: cannot serialise the document: {e}")))?;
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length: 0, // to_vec computes the real length
        },
        json: Cow::Owned(text),
        bin: Some(Cow::Owned(b.bin)),
    };
    glb.to_vec()
        .map_err(|e| ExportError::Invalid(format!("glTF: cannot write the binary: {e}")))
}
