//! Built-in scenes printed by `softshadow scene --preset NAME`.

use super::{
    Build, Emitter, Film, GridSelect, Layer, LightGrid, LightGroup, LightModel, Lights, Outside,
    Printed, Profile, Scene, Screen, Select, Shape,
};

/// Every preset name, in the order `--help` lists them.
pub const PRESET_NAMES: &[&str] = &[
    "paper-fig10",
    "small",
    "lego-lamp",
    "paper-fig10-film",
    "lego-lamp-film",
    "lego-lamp-bayer",
    "lego-lamp-rgb3",
    "lego-lamp-halves",
    "lego-lamp-rings",
];

/// The printed build of the `lego-lamp` and `paper-fig10` presets: the export's defaults
/// (`softshadow export --thickness 1.2 --growth 0.2`), so a design made on a preset exports
/// with no flags and the STL is the slab the optimiser saw.
pub const PRINTED: Printed = Printed {
    thickness: 1.2,
    growth: 0.2,
};

/// The film build of the `*-film` presets: a 0.1 mm transparency (overhead-projector film is
/// 0.1 mm, 4 mil) whose laser-printed toner has an optical density of 1.3, so a blocker passes
/// 10^−1.3 ≈ 0.05 of the light (docs/build-model.md says where the figures come from).
pub const FILM: Film = Film {
    thickness: 0.1,
    blocker_transmittance: 0.05,
    tone_curve: None,
};

/// The `lego-lamp` presets' LED: a WS2812B in its 5050 package (datasheet: 5.0 × 5.0 mm
/// package, 120° viewing angle). The three dies are tiny but sit in a white reflector cup
/// under a clear encapsulant that fills the package's top face, so the emitting area modelled
/// is that whole 5.0 × 5.0 mm face (the upper bound of the blur; docs/lights.md). A 120° beam
/// (half intensity at 60° off axis) is exactly `cos θ`, Lambertian. The screen receives
/// irradiance, so falloff is on. Sampled at
/// [`DEFAULT_SAMPLES`](super::light_model::DEFAULT_SAMPLES) (2 × 2) for the main job's cost:
/// on the printed `lego-lamp` 2 × 2 is 38.29 dB from 4 × 4, short of the 45 dB sample goal
/// that 5 × 5 meets (49.68 dB from 10 × 10), but 5 × 5 doubled the main job (23 → 47–54 s
/// under load, its 40 s optimiser cap reached one run in three) for 0.01 dB (19.25 dB against
/// the 2 × 2 design's 19.24 dB, both on the 5 × 5 model). A scene that says `"samples": 5`
/// gets it, searched on the exact optimiser's 2 × 2 proxy (docs/lights.md, "The sampling
/// proxy").
pub const WS2812B: LightModel = LightModel {
    emitter: Some(Emitter {
        shape: Shape::Square,
        size: 5.0,
        samples: super::light_model::DEFAULT_SAMPLES,
    }),
    profile: Profile::Lambertian,
    falloff: true,
};

/// The same LED on `lego-lamp-film`, sampled 3 × 3: on film (one plane per layer) 3 × 3 is
/// within 45 dB of 6 × 6 already (49.41 dB; 2 × 2 gives 43.75 dB), and the gray optimiser,
/// which has no proxy, pays for every sample (docs/lights.md).
pub const WS2812B_FILM: LightModel = LightModel {
    emitter: Some(Emitter {
        shape: Shape::Square,
        size: 5.0,
        samples: 3,
    }),
    ..WS2812B
};

fn layer(z: f64, size: f64, cells: usize) -> Layer {
    Layer {
        z,
        size: [size, size],
        cells: [cells, cells],
        center: [0.0, 0.0],
    }
}

/// The preset called `name`, if there is one.
pub fn preset(name: &str) -> Option<Scene> {
    let scene = match name {
        // The paper's Fig. 10: 64×64 lights over 320 mm at 1200 mm; layers at 300, 200, 100 mm,
        // each sized to cover the 400 mm screen as seen from the centre light position.
        "paper-fig10" => paper_geometry(256, 128, 64, Some(Build::Printed(PRINTED))),
        // The same geometry on transparency film.
        "paper-fig10-film" => paper_geometry(256, 128, 64, Some(Build::Film(FILM))),
        // The same geometry, small enough for tests and quick runs; ideal layers, so the tests
        // that use it keep the zero-thickness model.
        "small" => paper_geometry(64, 32, 8, None),
        // A LEGO lamp lit by a 16×16 WS2812B LED matrix panel (160×160 mm, 10 mm pitch), each
        // LED modelled as it is ([`WS2812B`]: emitting area, Lambertian profile, falloff).
        // Heights are plate multiples (3.2 mm) above the table, layer sizes multiples of the
        // 8 mm stud pitch; docs/format.md, "Presets", for why this geometry gives a usable picture.
        // Sized for a desk and a 250 × 210 mm print bed: the body is 192 mm inside, so every
        // printed layer with its tabs is 208 × 208 mm (`softshadow run`'s default preset).
        "lego-lamp" => lego_lamp(Build::Printed(PRINTED), Some(WS2812B)),
        // The same lamp with layers printed on transparency film (the paper's own Lego lamp),
        // under the same LEDs as they are (gray layers and the halftone render weigh their
        // rays as the engine does; docs/halftone.md, "Under a light model", for the figures).
        "lego-lamp-film" => lego_lamp(Build::Film(FILM), Some(WS2812B_FILM)),
        // The colour and switched presets keep ideal lights for now: their figures
        // (docs/colour.md) were measured so, and each group engine would pay the light model's
        // cost again.
        // The lamp's RGB panel lit as a Bayer mosaic: per 2×2 block of LEDs one red, two green
        // (one group each: the two are different strided sub-grids) and one blue, all in one
        // lighting; the open image is white (docs/colour.md).
        "lego-lamp-bayer" => with_groups(
            lego_lamp(Build::Printed(PRINTED), None),
            vec![
                group("red", [1.0, 0.0, 0.0], 0, strided([2, 2], [0, 0])),
                group("green-a", [0.0, 1.0, 0.0], 0, strided([2, 2], [1, 0])),
                group("green-b", [0.0, 1.0, 0.0], 0, strided([2, 2], [0, 1])),
                group("blue", [0.0, 0.0, 1.0], 0, strided([2, 2], [1, 1])),
            ],
        ),
        // The same panel as three separate single-colour arrays side by side: columns 0–4 red,
        // 5–10 green, 11–15 blue (each colour's shadow is cast from its own place, so the
        // layers can send each colour somewhere else).
        "lego-lamp-rgb3" => with_groups(
            lego_lamp(Build::Printed(PRINTED), None),
            vec![
                group("red", [1.0, 0.0, 0.0], 0, rect([0, 5], [0, 16])),
                group("green", [0.0, 1.0, 0.0], 0, rect([5, 11], [0, 16])),
                group("blue", [0.0, 0.0, 1.0], 0, rect([11, 16], [0, 16])),
            ],
        ),
        // Switched images: the panel's left half (lighting 0) and right half (lighting 1),
        // white, one picture each (`--target a.png --target b.png`).
        "lego-lamp-halves" => with_groups(
            lego_lamp(Build::Printed(PRINTED), None),
            vec![
                group("left", [1.0; 3], 0, rect([0, 8], [0, 16])),
                group("right", [1.0; 3], 1, rect([8, 16], [0, 16])),
            ],
        ),
        // Switched images from the centre and the rim: the panel's middle 8 × 8 LEDs
        // (lighting 0) and the ring of 192 around them (lighting 1, four strips: the groups
        // stay grid rectangles). The rim casts each cell's shadow in a ring around the centre's,
        // so the two pictures are told apart better than the halves' (docs/colour.md).
        "lego-lamp-rings" => with_groups(
            lego_lamp(Build::Printed(PRINTED), None),
            vec![
                group("centre", [1.0; 3], 0, rect([4, 12], [4, 12])),
                group("rim-top", [1.0; 3], 1, rect([0, 16], [0, 4])),
                group("rim-bottom", [1.0; 3], 1, rect([0, 16], [12, 16])),
                group("rim-left", [1.0; 3], 1, rect([0, 4], [4, 12])),
                group("rim-right", [1.0; 3], 1, rect([12, 16], [4, 12])),
            ],
        ),
        _ => return None,
    };
    Some(Scene::new(scene).expect("presets are valid"))
}

fn lego_lamp(build: Build, light_model: Option<LightModel>) -> Scene {
    Scene {
        screen: Screen {
            size: [192.0, 192.0],
            pixels: [96, 96],
            center: [0.0, 0.0],
        },
        lights: Lights::Grid(LightGrid {
            z: 192.0,
            size: [160.0, 160.0],
            count: [16, 16],
            center: [0.0, 0.0],
        }),
        layers: vec![
            layer(64.0, 128.0, 64), // 20 plates, 16 studs
            layer(32.0, 160.0, 80), // 10 plates, 20 studs
            // 4 plates, 22 studs: 176 mm at z = 12.8 covers 179 of the 192 mm screen from the
            // panel's centre, and its 6 mm frame stays inside the 192 mm wall the rays' reach
            // needs anyway. The earlier 184 mm layer at z = 9.6 made the wall 208 mm inside and
            // every print 224 mm, too big for a 210 mm bed (docs/format.md, "Presets").
            layer(12.8, 176.0, 88),
        ],
        outside: Outside::Blocked,
        build: Some(build),
        light_groups: Vec::new(),
        light_model,
    }
}

fn paper_geometry(pixels: usize, cells: usize, lights: usize, build: Option<Build>) -> Scene {
    Scene {
        screen: Screen {
            size: [400.0, 400.0],
            pixels: [pixels, pixels],
            center: [0.0, 0.0],
        },
        lights: Lights::Grid(LightGrid {
            z: 1200.0,
            size: [320.0, 320.0],
            count: [lights, lights],
            center: [0.0, 0.0],
        }),
        layers: vec![
            layer(300.0, 300.0, cells),
            layer(200.0, 333.3333, cells),
            layer(100.0, 366.6667, cells),
        ],
        outside: Outside::Blocked,
        build,
        light_groups: Vec::new(),
        light_model: None,
    }
}

fn with_groups(scene: Scene, light_groups: Vec<LightGroup>) -> Scene {
    Scene {
        light_groups,
        ..scene
    }
}

fn group(name: &str, colour: [f64; 3], lighting: usize, select: Select) -> LightGroup {
    LightGroup {
        name: name.into(),
        colour,
        lighting,
        select,
    }
}

fn strided(stride: [usize; 2], offset: [usize; 2]) -> Select {
    Select::Grid(GridSelect::strided(stride, offset))
}

fn rect(columns: [usize; 2], rows: [usize; 2]) -> Select {
    Select::Grid(GridSelect::rect(columns, rows))
}
