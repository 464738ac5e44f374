//! CLI tests: `scene` and `render`, exactness against the ray-by-ray reference, bad input.
//! Over 600 lines on purpose: the two commands' cases share one set of scene, layer and image
//! writers, and each case is short and independent.

use std::path::Path;

use softshadow::atomic::FileSet;
use softshadow::design::{Design, read_design};
use softshadow::imageio;
use softshadow::imageio::light_levels;
use softshadow::render::{Renderer, reference};
use softshadow::scene::{Layer, Lights, Outside, Scene, Screen, preset};
use softshadow::{LayerGrid, rng::Rng, testkit};

use super::{assert_user_error, files_under, ok, run_in};

fn random_layers(scene: &Scene, seed: u64, p: f64) -> Vec<LayerGrid> {
    testkit::random_layers_with(&mut Rng::new(seed), scene, p)
}

fn write_design(dir: &Path, scene: &Scene, layers: Vec<LayerGrid>) {
    let d = Design {
        gray: Vec::new(),
        target: Some(vec![0.5; scene.pixel_count()]),
        ..softshadow::testkit::design(scene.clone(), layers)
    };
    d.to_files(&Renderer::new(scene)).commit(dir).unwrap();
}

/// Uneven layers under arbitrary point lights at different heights, open outside.
fn point_scene() -> Scene {
    let mut rng = Rng::new(11);
    let points = (0..37)
        .map(|_| {
            [
                rng.next_f64() * 200.0 - 100.0,
                rng.next_f64() * 200.0 - 100.0,
                500.0 + rng.next_f64() * 300.0,
            ]
        })
        .collect();
    Scene::new(Scene {
        screen: Screen {
            size: [300.0, 200.0],
            pixels: [45, 30],
            center: [10.0, -5.0],
        },
        lights: Lights::Points(points),
        layers: vec![
            Layer {
                z: 150.0,
                size: [180.0, 120.0],
                cells: [23, 17],
                center: [5.0, 0.0],
            },
            Layer {
                z: 60.0,
                size: [260.0, 150.0],
                cells: [31, 11],
                center: [-3.0, 4.0],
            },
            Layer {
                z: 320.0,
                size: [90.0, 90.0],
                cells: [9, 13],
                center: [0.0, 0.0],
            },
        ],
        outside: Outside::Open,
        build: None,
        light_groups: Vec::new(),
        light_model: None,
    })
    .unwrap()
}

fn read_png(path: &Path) -> Vec<u8> {
    image::open(path).unwrap().to_luma8().into_raw()
}

#[test]
fn scene_prints_presets_that_parse_back() {
    let tmp = tempfile::tempdir().unwrap();
    for name in ["paper-fig10", "small", "lego-lamp"] {
        let out = run_in(tmp.path(), &["scene", "--preset", name]);
        assert!(out.status.success());
        let s = Scene::from_json(std::str::from_utf8(&out.stdout).unwrap()).unwrap();
        assert_eq!(s, preset(name).unwrap());
    }
    assert_user_error(
        &run_in(tmp.path(), &["scene", "--preset", "nope"]),
        "unknown preset",
    );
}

#[test]
fn render_design_equals_reference_for_grid_and_points() {
    let tmp = tempfile::tempdir().unwrap();
    for (n, scene) in [preset("small").unwrap(), point_scene()]
        .into_iter()
        .enumerate()
    {
        let dir = tmp.path().join(format!("d{n}"));
        let layers = random_layers(&scene, n as u64, 0.35);
        write_design(&dir, &scene, layers.clone());
        let out = run_in(
            tmp.path(),
            &[
                "render",
                "--design",
                dir.join("design.json").to_str().unwrap(),
                "-o",
                "out.png",
            ],
        );
        ok(&out);
        let lit = reference::physical(&scene, &layers);
        // Shadow PNGs are sRGB-encoded (docs/format.md).
        let want: Vec<u8> = light_levels(
            &lit.iter()
                .map(|&c| c as f64 / scene.light_count() as f64)
                .collect::<Vec<_>>(),
        );
        assert_eq!(read_png(&tmp.path().join("out.png")), want, "scene {n}");
        assert!(String::from_utf8_lossy(&out.stdout).contains("psnr_db"));

        let frac = run_in(
            tmp.path(),
            &[
                "render",
                "--design",
                dir.to_str().unwrap(),
                "-o",
                "frac.png",
                "--model",
                "fractional",
                "--cumulative",
                "cum",
            ],
        );
        ok(&frac);
        assert_eq!(
            read_png(&tmp.path().join("frac.png")),
            light_levels(&reference::fractional(&scene, &layers))
        );
        assert_eq!(
            files_under(&tmp.path().join("cum"))
                .iter()
                .filter(|f| f.ends_with(".png"))
                .count(),
            scene.layers.len()
        );
        assert_eq!(
            read_png(
                &tmp.path()
                    .join(format!("cum/{:02}.png", scene.layers.len() - 1))
            ),
            want
        );
    }
}

#[test]
fn render_scene_with_layer_images() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = preset("small").unwrap();
    std::fs::write(tmp.path().join("s.json"), scene.to_json()).unwrap();
    let layers = random_layers(&scene, 5, 0.2);
    let mut args = vec!["render".to_string(), "--scene".into(), "s.json".into()];
    for (k, g) in layers.iter().enumerate() {
        std::fs::write(
            tmp.path().join(format!("l{k}.png")),
            imageio::encode_layer(g),
        )
        .unwrap();
        args.extend(["--layer".into(), format!("l{k}.png")]);
    }
    args.extend(["-o".into(), "o.png".into()]);
    let out = super::bin()
        .current_dir(tmp.path())
        .args(&args)
        .output()
        .unwrap();
    ok(&out);
    assert_eq!(
        read_png(&tmp.path().join("o.png")),
        light_levels(&Renderer::new(&scene).physical(&layers).brightness())
    );
}

/// A folder with a valid small scene and layer images, for the bad-input cases.
fn setup() -> (tempfile::TempDir, Scene) {
    let tmp = tempfile::tempdir().unwrap();
    let scene = preset("small").unwrap();
    std::fs::write(tmp.path().join("s.json"), scene.to_json()).unwrap();
    for (k, g) in random_layers(&scene, 1, 0.3).iter().enumerate() {
        std::fs::write(
            tmp.path().join(format!("l{k}.png")),
            imageio::encode_layer(g),
        )
        .unwrap();
    }
    (tmp, scene)
}

fn render_with(dir: &Path, scene: &str, layers: [&str; 3]) -> std::process::Output {
    run_in(
        dir,
        &[
            "render", "--scene", scene, "--layer", layers[0], "--layer", layers[1], "--layer",
            layers[2], "-o", "o.png",
        ],
    )
}

fn assert_nothing_written(dir: &Path) {
    let files = files_under(dir);
    assert!(
        !files
            .iter()
            .any(|f| f.starts_with("o.png") || f.contains(".tmp") || f.contains("staging")),
        "{files:?}"
    );
}

#[test]
fn invalid_scenes_are_refused_naming_the_field() {
    let (tmp, scene) = setup();
    let text = scene.to_json();
    let cases: Vec<(String, &str)> = vec![
        (
            text.replacen("\"z\": 300.0", "\"z\": 1300.0", 1),
            "layers[0].z",
        ),
        (
            text.replacen("\"z\": 300.0", "\"z\": 0.0", 1),
            "layers[0].z",
        ),
        (
            text.replacen("\"cells\": [\n        32,", "\"cells\": [\n        0,", 1),
            "layers[0].cells[0]",
        ),
        (
            text.replacen("\"size\": [\n      400.0", "\"size\": [\n      -400.0", 1),
            "screen.size[0]",
        ),
        (
            text.replacen("\"outside\"", "\"color\": 3, \"outside\"", 1),
            "unknown field",
        ),
        (
            text.replacen("\"pixels\": [\n      64,", "\"pixels\": [\n      60000,", 1)
                .replacen(
                    "64\n    ],\n    \"center\"",
                    "60000\n    ],\n    \"center\"",
                    1,
                ),
            "screen.pixels",
        ),
        (text.replacen("1200.0", "1e999", 1), "scene"),
        ("{ not json".to_string(), "scene"),
    ];
    for (n, (bad, needle)) in cases.iter().enumerate() {
        assert_ne!(bad, &text, "case {n} must change the scene");
        let name = format!("bad{n}.json");
        std::fs::write(tmp.path().join(&name), bad).unwrap();
        let out = render_with(tmp.path(), &name, ["l0.png", "l1.png", "l2.png"]);
        assert_user_error(&out, needle);
        assert_nothing_written(tmp.path());
    }
}

#[test]
fn missing_and_non_image_files() {
    let (tmp, _) = setup();
    assert_user_error(
        &render_with(tmp.path(), "missing.json", ["l0.png", "l1.png", "l2.png"]),
        "missing.json",
    );
    assert_user_error(
        &render_with(tmp.path(), "s.json", ["l0.png", "nope.png", "l2.png"]),
        "nope.png",
    );
    std::fs::write(tmp.path().join("text.png"), b"this is not a picture").unwrap();
    assert_user_error(
        &render_with(tmp.path(), "s.json", ["l0.png", "text.png", "l2.png"]),
        "not an image",
    );
    assert_user_error(
        &run_in(
            tmp.path(),
            &["render", "--design", "nowhere/design.json", "-o", "o.png"],
        ),
        "nowhere",
    );
    assert_nothing_written(tmp.path());
}

#[test]
fn wrong_layer_size_and_count() {
    let (tmp, _) = setup();
    std::fs::write(
        tmp.path().join("big.png"),
        imageio::encode_layer(&LayerGrid::open(33, 32)),
    )
    .unwrap();
    assert_user_error(
        &render_with(tmp.path(), "s.json", ["l0.png", "big.png", "l2.png"]),
        "33×32",
    );
    let out = run_in(
        tmp.path(),
        &[
            "render", "--scene", "s.json", "--layer", "l0.png", "--layer", "l1.png", "-o", "o.png",
        ],
    );
    assert_user_error(&out, "3 layers but 2");
    assert_nothing_written(tmp.path());
}

fn write_png(
    path: &Path,
    w: u32,
    h: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    palette: Option<Vec<u8>>,
    data: &[u8],
) {
    let f = std::fs::File::create(path).unwrap();
    let mut e = png::Encoder::new(f, w, h);
    e.set_color(color);
    e.set_depth(depth);
    if let Some(p) = palette {
        e.set_palette(p);
    }
    e.write_header().unwrap().write_image_data(data).unwrap();
}

#[test]
fn odd_png_kinds_accepted_when_unambiguous() {
    let (tmp, scene) = setup();
    let g = random_layers(&scene, 1, 0.3)[1].clone();
    let (w, h) = (g.cols as u32, g.rows as u32);
    let want = Renderer::new(&scene)
        .physical(&random_layers(&scene, 1, 0.3))
        .brightness();
    let want = light_levels(&want);
    // 16-bit gray, opaque gray + alpha, a gray palette: each pixel's bytes for a blocker and a
    // portal.
    use png::{BitDepth, ColorType};
    let kinds = [
        (
            "g16.png",
            ColorType::Grayscale,
            BitDepth::Sixteen,
            None,
            &[0u8, 0][..],
            &[255u8, 255][..],
        ),
        (
            "ga.png",
            ColorType::GrayscaleAlpha,
            BitDepth::Eight,
            None,
            &[0u8, 255][..],
            &[255u8, 255][..],
        ),
        (
            "pal.png",
            ColorType::Indexed,
            BitDepth::Eight,
            Some(vec![0, 0, 0, 255, 255, 255]),
            &[0u8][..],
            &[1u8][..],
        ),
    ];
    for (name, color, depth, palette, blocker, portal) in kinds {
        let data: Vec<u8> = g
            .blocker
            .iter()
            .flat_map(|&b| if b { blocker } else { portal })
            .copied()
            .collect();
        write_png(&tmp.path().join(name), w, h, color, depth, palette, &data);
    }
    for f in ["g16.png", "ga.png", "pal.png"] {
        let out = render_with(tmp.path(), "s.json", ["l0.png", f, "l2.png"]);
        assert!(
            out.status.success(),
            "{f}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(read_png(&tmp.path().join("o.png")), want, "{f}");
    }
}

/// A PNG with only a header of `w`×`h` pixels (encoders refuse to write 0×0, and a huge one
/// need not carry its pixels to be refused).
fn header_only_png(w: u32, h: u32) -> Vec<u8> {
    fn chunk(out: &mut Vec<u8>, kind: &[u8], data: &[u8]) {
        out.extend((data.len() as u32).to_be_bytes());
        let mut c = kind.to_vec();
        c.extend(data);
        out.extend(&c);
        out.extend(crc32(&c).to_be_bytes());
    }
    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFFu32;
        for &b in bytes {
            crc ^= b as u32;
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ 0xEDB8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 0, 0, 0, 0]);
    chunk(&mut out, b"IHDR", &ihdr);
    chunk(
        &mut out,
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    );
    chunk(&mut out, b"IEND", &[]);
    out
}

#[test]
fn ambiguous_pngs_are_refused() {
    let (tmp, scene) = setup();
    let l = &scene.layers[1];
    let (w, h) = (l.cells[0] as u32, l.cells[1] as u32);
    let n = (w * h) as usize;
    let mut da = vec![255u8; n * 2];
    da[1] = 100; // one half-transparent pixel
    write_png(
        &tmp.path().join("alpha.png"),
        w,
        h,
        png::ColorType::GrayscaleAlpha,
        png::BitDepth::Eight,
        None,
        &da,
    );
    let mut dp = vec![0u8; n];
    dp[5] = 1;
    write_png(
        &tmp.path().join("redpal.png"),
        w,
        h,
        png::ColorType::Indexed,
        png::BitDepth::Eight,
        Some(vec![0, 0, 0, 255, 0, 0]),
        &dp,
    );
    std::fs::write(tmp.path().join("empty.png"), header_only_png(0, 0)).unwrap();
    std::fs::write(tmp.path().join("huge.png"), header_only_png(40000, 40000)).unwrap();
    assert_user_error(
        &render_with(tmp.path(), "s.json", ["l0.png", "huge.png", "l2.png"]),
        "40000×40000",
    );
    assert_user_error(
        &render_with(tmp.path(), "s.json", ["l0.png", "alpha.png", "l2.png"]),
        "transparent",
    );
    assert_user_error(
        &render_with(tmp.path(), "s.json", ["l0.png", "redpal.png", "l2.png"]),
        "coloured",
    );
    let out = render_with(tmp.path(), "s.json", ["l0.png", "empty.png", "l2.png"]);
    assert!(!out.status.success());
    assert_user_error(&out, "empty.png");
    assert_nothing_written(tmp.path());
}

#[test]
fn unwritable_output_and_bad_flags() {
    let (tmp, _) = setup();
    let layers = [
        "--layer", "l0.png", "--layer", "l1.png", "--layer", "l2.png",
    ];
    for outputs in [
        &["-o", "no/such/dir/o.png"][..],
        &["-o", "o.png", "--cumulative", "x/y/z"],
    ] {
        let args = [&["render", "--scene", "s.json"][..], &layers, outputs].concat();
        assert_user_error(&run_in(tmp.path(), &args), "does not exist");
    }
    assert_user_error(&run_in(tmp.path(), &["render", "--bogus"]), "--bogus");
    assert_user_error(
        &run_in(
            tmp.path(),
            &["render", "--design", "a", "--model", "nope", "-o", "o.png"],
        ),
        "nope",
    );
    assert_nothing_written(tmp.path());
}

#[test]
fn a_failed_render_keeps_the_good_earlier_output() {
    let (tmp, _) = setup();
    assert!(
        render_with(tmp.path(), "s.json", ["l0.png", "l1.png", "l2.png"])
            .status
            .success()
    );
    let good = std::fs::read(tmp.path().join("o.png")).unwrap();
    std::fs::write(tmp.path().join("text.png"), b"junk").unwrap();
    assert!(
        !render_with(tmp.path(), "s.json", ["l0.png", "text.png", "l2.png"])
            .status
            .success()
    );
    assert_eq!(std::fs::read(tmp.path().join("o.png")).unwrap(), good);
}

#[test]
fn inconsistent_design_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = preset("small").unwrap();
    write_design(tmp.path(), &scene, random_layers(&scene, 2, 0.3));
    std::fs::write(
        tmp.path().join("layers/01.png"),
        imageio::encode_layer(&LayerGrid::open(8, 8)),
    )
    .unwrap();
    assert_user_error(
        &run_in(
            tmp.path(),
            &["render", "--design", "design.json", "-o", "o.png"],
        ),
        "8×8",
    );
    let _ = FileSet::new();
    let _ = read_design;
}

/// Every command's flags, `FLAG=DEFAULT` where `--help` shows a default (`[default: …]`, clap's
/// or the help's own words for one the library works out), as it named them before its texts
/// were shortened (`--error-space` then said its default without the brackets); each must stay
/// named, with its default, in an entry of its own.
const FLAGS: &[(&str, &str)] = &[
    ("scene", "--preset, --check"),
    (
        "render",
        "--design, --scene, --layer, --output, --model=physical, --cumulative, --halftone, \
         --subpixels=1, --lights=model",
    ),
    (
        "optimize",
        "--target, --output, --scene, --preset, --method=exact, --effort=default, \
         --layers=binary, --seed=1, --time-limit, --gamma=srgb, \
         --error-space=srgb; --method paper takes only linear, --lego, --lights=model, \
         --flatten, --importance, --importance-max=8, --edges, --fixed-layer, \
         --init-layer, --accept=physical, --sigma=1, --weighting=merit, --top-down-only, \
         --patience=1",
    ),
    (
        "postprocess",
        "--design, --output, --frame-width=2, --epsilon=0.000000001, --polish=4, --time-limit",
    ),
    ("export", "--design, --output, --lego, --film-curve"),
    (
        "run",
        "--target, --output=softshadow-out, --scene, --preset, --method=exact, \
         --effort=default, --layers=binary, --seed=1, --time-limit, --gamma=srgb, \
         --error-space=srgb; --method paper takes only linear, --lego, --lights=model, \
         --flatten",
    ),
    (
        "tolerance",
        "--design, --output, --layer-mm=0.5, --panel-mm=1",
    ),
];

/// The export's flags, which `export` and `run` both take.
const EXPORT_FLAGS: &str = "--thickness, --growth, --frame-width=6, --tab-size=2, \
    --clearance=0.15, --page=a4, --mirror, --bed, --serpentine, --led-first=top-left, \
    --max-current=4 A per started 256 LEDs, --white-balance=1,1,1, --cycle-seconds=5, \
    --dpi=600, --threshold-gray";

#[test]
fn help_names_every_flag_with_its_default() {
    let tmp = tempfile::tempdir().unwrap();
    for (command, own) in FLAGS {
        let help = ok(&run_in(tmp.path(), &[command, "--help"]));
        // One entry per flag: the lines from its name to the next flag's.
        let mut entries: Vec<String> = Vec::new();
        for line in help.lines() {
            let t = line.trim_start();
            if t.starts_with("--") || t.starts_with("-o, ") || t.starts_with("-h, ") {
                entries.push(String::new());
            }
            if let Some(e) = entries.last_mut() {
                e.push_str(line);
                e.push('\n');
            }
        }
        let export = matches!(*command, "export" | "run").then_some(EXPORT_FLAGS);
        let flags: Vec<&str> = [*own]
            .into_iter()
            .chain(export)
            .flat_map(|l| l.split(", "))
            .collect();
        // Every flag is listed, and nothing else but --help.
        assert_eq!(entries.len(), flags.len() + 1, "{command} --help:\n{help}");
        for flag in flags {
            let (name, default) = match flag.split_once('=') {
                Some((name, default)) => (name, Some(default)),
                None => (flag, None),
            };
            let entry = entries
                .iter()
                .find(|e| e.split_whitespace().find(|w| w.starts_with("--")) == Some(name))
                .unwrap_or_else(|| panic!("{command} --help does not name {name}:\n{help}"));
            let shown = entry
                .split_once("[default: ")
                .map(|(_, rest)| rest.split(']').next().unwrap());
            assert_eq!(shown, default, "{command} {name}:\n{entry}");
        }
    }
}
