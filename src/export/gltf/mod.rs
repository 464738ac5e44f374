//! A glTF 2.0 scene of the installation (`scene.glb`): the layer meshes at their heights, the
//! screen textured with the simulated shadow, and the light array.
//!
//! The project is z-up in millimetres; glTF is y-up in metres, so every point (x, y, z) becomes
//! (x, z, −y)·0.001. That map is a rotation (determinant +1), so triangle winding and outward
//! normals stay correct without reordering. The light array is drawn as one emissive mesh (a
//! small square per light, facing the screen) plus at most [`GltfOptions::max_point_lights`]
//! `KHR_lights_punctual` point lights spread evenly over the array: real-time viewers slow down
//! or refuse beyond a few dozen lights, and a faithful soft shadow needs a path tracer anyway,
//! which is why the screen carries the physically rendered shadow as its texture.
//!
//! Output is deterministic: buffers are filled in a fixed order, the JSON comes from serde with
//! struct field order, and no dates or tool versions are written.
//!
//! Split by concern: `buffers` packs vertex data, buffer views, accessors, meshes and nodes
//! into the document and its binary chunk; `scene` lays out the installation (layers, screen,
//! lights); this file holds the options and the coordinate change both use.

mod buffers;
mod scene;

pub use scene::{scene_glb, scene_glb_with};

/// Choices for the glTF scene.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfOptions {
    /// Largest number of `KHR_lights_punctual` point lights (16); the rest of the array is
    /// shown only by the emissive light mesh.
    pub max_point_lights: usize,
    /// Illuminance the point lights together give the screen's centre from the array's mean
    /// height, in lux (300, an ordinary room); their candela follow from it.
    pub screen_lux: f64,
    /// Side of each light's emissive square as a fraction of the light pitch (0.4); arbitrary
    /// light points use [`GltfOptions::light_square_mm`].
    pub light_square_fraction: f64,
    /// Side of each emissive square for lights given as points, in mm (4).
    pub light_square_mm: f64,
}

impl Default for GltfOptions {
    fn default() -> Self {
        GltfOptions {
            max_point_lights: 16,
            screen_lux: 300.0,
            light_square_fraction: 0.4,
            light_square_mm: 4.0,
        }
    }
}

/// Project millimetres (z up) to glTF metres (y up).
pub(super) fn to_gltf(p: [f64; 3]) -> [f32; 3] {
    [
        (p[0] * 0.001) as f32,
        (p[2] * 0.001) as f32,
        (-p[1] * 0.001) as f32,
    ]
}

/// The same axis change for directions (no scaling).
pub(super) fn dir_to_gltf(d: [f64; 3]) -> [f32; 3] {
    [d[0] as f32, d[2] as f32, -d[1] as f32]
}

/// Linear brightness to an 8-bit sRGB level, so viewers (which decode base colour textures
/// as sRGB) reflect the simulated linear brightness.
/// The curve is `colour`'s, the one every shadow PNG uses.
pub(super) fn srgb8(v: f64) -> u8 {
    crate::imageio::level_of(crate::colour::Transfer::Srgb, v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::Design;
    use crate::export::TriMesh;
    use crate::grid::LayerGrid;
    use crate::render::Renderer;
    use crate::render::Shadow;
    use crate::scene::preset;

    /// A closed box [x0, x1] × [y0, y1] × [0, t], outward counter-clockwise faces.
    pub(crate) fn box_mesh(x0: f64, x1: f64, y0: f64, y1: f64, t: f64) -> TriMesh {
        let v = vec![
            [x0, y0, 0.0],
            [x1, y0, 0.0],
            [x1, y1, 0.0],
            [x0, y1, 0.0],
            [x0, y0, t],
            [x1, y0, t],
            [x1, y1, t],
            [x0, y1, t],
        ];
        let quads = [
            [0, 3, 2, 1], // bottom, seen from below
            [4, 5, 6, 7], // top
            [0, 1, 5, 4], // −y
            [1, 2, 6, 5], // +x
            [2, 3, 7, 6], // +y
            [3, 0, 4, 7], // −x
        ];
        let triangles = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        TriMesh {
            vertices: v,
            triangles,
        }
    }

    fn design() -> (Design, Vec<TriMesh>, Shadow) {
        let scene = preset("small").unwrap();
        let layers: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
        let meshes = scene
            .layers
            .iter()
            .map(|l| {
                box_mesh(
                    -l.size[0] / 2.0,
                    l.size[0] / 2.0,
                    -l.size[1] / 2.0,
                    l.size[1] / 2.0,
                    2.0,
                )
            })
            .collect();
        let shadow = Renderer::new(&scene).physical(&layers);
        let d = Design::binary(scene, layers, None);
        (d, meshes, shadow)
    }

    fn parse(bytes: &[u8]) -> (serde_json::Value, Vec<u8>) {
        let glb = gltf::binary::Glb::from_slice(bytes).unwrap();
        (
            serde_json::from_slice(&glb.json).unwrap(),
            glb.bin.unwrap().into_owned(),
        )
    }

    /// The scene's glTF parsed, once a second export has given the same bytes.
    fn deterministic_glb(
        d: &Design,
        meshes: &[TriMesh],
        shadow: &Shadow,
    ) -> (serde_json::Value, Vec<u8>) {
        let bytes = scene_glb(d, meshes, shadow).unwrap();
        assert_eq!(
            bytes,
            scene_glb(d, meshes, shadow).unwrap(),
            "deterministic"
        );
        parse(&bytes)
    }

    fn floats(bin: &[u8], doc: &serde_json::Value, accessor: usize) -> Vec<f32> {
        let a = &doc["accessors"][accessor];
        let v = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        let off = v["byteOffset"].as_u64().unwrap_or(0) as usize;
        let len = v["byteLength"].as_u64().unwrap() as usize;
        bin[off..off + len]
            .chunks(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    }

    #[test]
    fn the_scene_has_layers_screen_lights_and_a_texture() {
        let (d, meshes, shadow) = design();
        let (doc, bin) = deterministic_glb(&d, &meshes, &shadow);
        assert_eq!(doc["extensionsUsed"][0], "KHR_lights_punctual");
        // 8×8 lights, at most 16 point lights: a 4×4 sub-grid.
        assert_eq!(
            doc["extensions"]["KHR_lights_punctual"]["lights"]
                .as_array()
                .unwrap()
                .len(),
            16
        );
        assert_eq!(doc["images"][0]["mimeType"], "image/png");
        for v in doc["bufferViews"].as_array().unwrap() {
            assert_eq!(v["byteOffset"].as_u64().unwrap_or(0) % 4, 0);
        }
        assert_eq!(
            doc["buffers"][0]["byteLength"].as_u64().unwrap() as usize,
            bin.len()
        );
        // Layer 0's node sits with its bottom face at z = 300 mm → glTF y = 0.3.
        let t = doc["nodes"][0]["translation"].as_array().unwrap();
        assert!((t[1].as_f64().unwrap() - 0.3).abs() < 1e-6);
        // Its positions: x ∈ ±0.15 m, glTF y ∈ [0, 0.002], glTF z = −y ∈ ±0.15 m.
        let pos = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
            .as_u64()
            .unwrap();
        let acc = &doc["accessors"][pos as usize];
        assert_eq!(acc["max"][1].as_f64().unwrap() as f32, 0.002f32);
        assert!((acc["max"][2].as_f64().unwrap() - 0.15).abs() < 1e-6);
        let p = floats(&bin, &doc, pos as usize);
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for v in p.chunks(3) {
            for a in 0..3 {
                lo[a] = lo[a].min(v[a]);
                hi[a] = hi[a].max(v[a]);
            }
        }
        let want_lo: Vec<f32> = acc["min"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap() as f32)
            .collect();
        assert_eq!(lo.to_vec(), want_lo, "min matches the data");
        // A box has 6 faces × 4 corners after flat shading.
        assert_eq!(acc["count"], 24);
    }

    #[test]
    fn winding_stays_outward_after_the_axis_change() {
        let (d, meshes, shadow) = design();
        let (doc, bin) = parse(&scene_glb(&d, &meshes, &shadow).unwrap());
        let prim = &doc["meshes"][0]["primitives"][0];
        let p = floats(
            &bin,
            &doc,
            prim["attributes"]["POSITION"].as_u64().unwrap() as usize,
        );
        let n = floats(
            &bin,
            &doc,
            prim["attributes"]["NORMAL"].as_u64().unwrap() as usize,
        );
        let ia = &doc["accessors"][prim["indices"].as_u64().unwrap() as usize];
        let iv = &doc["bufferViews"][ia["bufferView"].as_u64().unwrap() as usize];
        let off = iv["byteOffset"].as_u64().unwrap() as usize;
        let idx: Vec<usize> = bin[off..off + iv["byteLength"].as_u64().unwrap() as usize]
            .chunks(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as usize)
            .collect();
        // Signed volume > 0 means counter-clockwise outward faces in a right-handed frame;
        // each face's stored normal agrees with its winding.
        let at = |i: usize| [p[3 * i] as f64, p[3 * i + 1] as f64, p[3 * i + 2] as f64];
        let mut vol = 0.0;
        for t in idx.chunks(3) {
            let (a, b, c) = (at(t[0]), at(t[1]), at(t[2]));
            vol += a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]);
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let cr = [
                u[1] * w[2] - u[2] * w[1],
                u[2] * w[0] - u[0] * w[2],
                u[0] * w[1] - u[1] * w[0],
            ];
            let nn = [
                n[3 * t[0]] as f64,
                n[3 * t[0] + 1] as f64,
                n[3 * t[0] + 2] as f64,
            ];
            assert!(cr[0] * nn[0] + cr[1] * nn[1] + cr[2] * nn[2] > 0.0);
        }
        assert!(vol > 0.0, "volume {vol}");
    }

    #[test]
    fn every_normal_has_unit_length() {
        let (d, meshes, shadow) = design();
        let (doc, bin) = parse(&scene_glb(&d, &meshes, &shadow).unwrap());
        let mut seen = 0;
        for m in doc["meshes"].as_array().unwrap() {
            let a = m["primitives"][0]["attributes"]["NORMAL"].as_u64().unwrap() as usize;
            for n in floats(&bin, &doc, a).chunks(3) {
                let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                assert!((len - 1.0).abs() < 1e-6, "normal {n:?}");
                seen += 1;
            }
        }
        assert!(seen > 0);
    }

    #[test]
    fn bad_inputs_are_refused() {
        let (d, mut meshes, shadow) = design();
        assert!(scene_glb(&d, &meshes[..2], &shadow).is_err());
        meshes[1].triangles.push([0, 1, 99]);
        assert!(scene_glb(&d, &meshes, &shadow).is_err());
        meshes[1].triangles.pop();
        meshes[1].triangles.push([0, 0, 1]);
        assert!(scene_glb(&d, &meshes, &shadow).is_err());
        meshes[1].triangles.pop();
        let mut small = shadow.clone();
        small.width = 3;
        assert!(scene_glb(&d, &meshes, &small).is_err());
        meshes[0].vertices[0][0] = f64::NAN;
        assert!(scene_glb(&d, &meshes, &shadow).is_err());
    }

    #[test]
    fn light_groups_get_one_scene_per_lighting() {
        use crate::scene::{GridSelect, LightGroup, Scene, Select};
        let (plain, meshes, shadow) = design();
        let (one, _) = parse(&scene_glb(&plain, &meshes, &shadow).unwrap());
        assert_eq!(
            one["scenes"].as_array().unwrap().len(),
            1,
            "no groups: one scene"
        );
        // The small preset's 8×8 lights: lighting 0 the red left half, lighting 1 the right
        // half split into a green and a blue group.
        let mut scene = plain.scene.clone();
        let group = |name: &str, colour: [f64; 3], lighting: usize, c: [usize; 2]| LightGroup {
            name: name.into(),
            colour,
            lighting,
            select: Select::Grid(GridSelect::rect(c, [0, 8])),
        };
        scene.light_groups = vec![
            group("red", [0.5, 0.0, 0.0], 0, [0, 4]),
            group("green", [0.0, 1.0, 0.0], 1, [4, 6]),
            group("blue", [0.0, 0.0, 1.0], 1, [6, 8]),
        ];
        let scene = Scene::new(scene).unwrap();
        let d = Design::binary(scene.clone(), plain.layers.clone(), None);
        let (doc, bin) = deterministic_glb(&d, &meshes, &shadow);
        let scenes = doc["scenes"].as_array().unwrap();
        assert_eq!(scenes.len(), 3);
        assert_eq!(doc["scene"], 0, "the default scene is every light at once");
        let name = |n: &serde_json::Value| {
            doc["nodes"][n.as_u64().unwrap() as usize]["name"]
                .as_str()
                .unwrap()
                .to_string()
        };
        let lights = doc["extensions"]["KHR_lights_punctual"]["lights"]
            .as_array()
            .unwrap();
        for (l, (colours, count)) in [
            (vec![[1.0, 0.0, 0.0]], 32),
            (vec![[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], 32),
        ]
        .iter()
        .enumerate()
        {
            let s = &scenes[l + 1];
            assert_eq!(s["name"], format!("lighting {l:02}"));
            let nodes = s["nodes"].as_array().unwrap();
            // The layer nodes are the default scene's own.
            assert_eq!(nodes[..3], scenes[0]["nodes"].as_array().unwrap()[..3]);
            assert!(name(&nodes[3]).starts_with(&format!("screen, lighting {l:02}")));
            // The LED squares: 4 corners per light of the lighting, one node per group, each
            // emissive in its group's colour.
            let mut corners = 0;
            let mut emissive = Vec::new();
            let mut points = 0;
            for n in &nodes[4..] {
                let node = &doc["nodes"][n.as_u64().unwrap() as usize];
                if let Some(m) = node["mesh"].as_u64() {
                    let prim = &doc["meshes"][m as usize]["primitives"][0];
                    let pos = prim["attributes"]["POSITION"].as_u64().unwrap() as usize;
                    corners += floats(&bin, &doc, pos).len() / 3;
                    let mat = &doc["materials"][prim["material"].as_u64().unwrap() as usize];
                    let e: Vec<f64> = mat["emissiveFactor"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|v| v.as_f64().unwrap())
                        .collect();
                    emissive.push(e);
                } else {
                    let light = node["extensions"]["KHR_lights_punctual"]["light"]
                        .as_u64()
                        .unwrap() as usize;
                    let c: Vec<f64> = lights[light]["color"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|v| v.as_f64().unwrap())
                        .collect();
                    assert!(colours.iter().any(|k| k.to_vec() == c), "{c:?}");
                    points += 1;
                }
            }
            assert_eq!(corners, 4 * count);
            let want: Vec<Vec<f64>> = colours.iter().map(|c| c.to_vec()).collect();
            assert_eq!(emissive, want);
            assert_eq!(points, 16, "at most max_point_lights per lighting");
        }
        // Each lighting's screen shows its own shadow, not every light's.
        let image_of = |s: &serde_json::Value| {
            let screen = &doc["nodes"][s["nodes"][3].as_u64().unwrap() as usize];
            let prim = &doc["meshes"][screen["mesh"].as_u64().unwrap() as usize]["primitives"][0];
            let mat = &doc["materials"][prim["material"].as_u64().unwrap() as usize];
            let tex = mat["pbrMetallicRoughness"]["baseColorTexture"]["index"]
                .as_u64()
                .unwrap() as usize;
            doc["textures"][tex]["source"].as_u64().unwrap()
        };
        // The bytes of each scene's screen image: lighting l's are its own shadow PNG.
        let png_of = |s: &serde_json::Value| {
            let view = &doc["bufferViews"][doc["images"][image_of(s) as usize]["bufferView"]
                .as_u64()
                .unwrap() as usize];
            let off = view["byteOffset"].as_u64().unwrap_or(0) as usize;
            let len = view["byteLength"].as_u64().unwrap() as usize;
            bin[off..off + len].to_vec()
        };
        let own = crate::export::leds::lighting_shadows(&scene, &d.layers);
        assert_eq!(own.len(), 2);
        for (l, (_, png)) in own.iter().enumerate() {
            assert_eq!(&png_of(&scenes[l + 1]), png, "lighting {l}'s screen");
        }
        assert_ne!(
            own[0].1, own[1].1,
            "the two lightings cast different shadows"
        );
        assert_ne!(
            png_of(&scenes[0]),
            own[0].1,
            "the default scene shows every light"
        );
    }

    #[test]
    fn srgb_levels() {
        assert_eq!(srgb8(0.0), 0);
        assert_eq!(srgb8(1.0), 255);
        assert_eq!(srgb8(0.5), 188);
    }
}
