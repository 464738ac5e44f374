//! Light groups through the CLI: a colour shadow (`--target colour.png` on R, G, B groups), two
//! switched images (`--target a --target b`), `render` of every lighting, and the refusals.

use std::path::Path;

use softshadow::scene::{GridSelect, LightGroup, Scene, Select, preset};

use super::{assert_user_error, fixtures, json, ok, run_in};

fn group(name: &str, colour: [f64; 3], lighting: usize, select: GridSelect) -> LightGroup {
    LightGroup {
        name: name.into(),
        colour,
        lighting,
        select: Select::Grid(select),
    }
}

/// `small` with groups, written to `dir/NAME.json`.
fn scene_file(dir: &Path, name: &str, groups: Vec<LightGroup>) -> String {
    let mut s = preset("small").unwrap();
    s.light_groups = groups;
    let s = Scene::new(s).unwrap();
    let file = format!("{name}.json");
    std::fs::write(dir.join(&file), s.to_json()).unwrap();
    file
}

fn rgb(dir: &Path) -> String {
    let third = |c: usize| GridSelect {
        columns: None,
        rows: None,
        stride: [3, 1],
        offset: [c, 0],
    };
    scene_file(
        dir,
        "rgb",
        vec![
            group("red", [1.0, 0.0, 0.0], 0, third(0)),
            group("green", [0.0, 1.0, 0.0], 0, third(1)),
            group("blue", [0.0, 0.0, 1.0], 0, third(2)),
        ],
    )
}

fn halves(dir: &Path) -> String {
    scene_file(
        dir,
        "halves",
        vec![
            group("left", [1.0; 3], 0, GridSelect::rect([0, 4], [0, 8])),
            group("right", [1.0; 3], 1, GridSelect::rect([4, 8], [0, 8])),
        ],
    )
}

#[test]
fn a_colour_target_gives_a_colour_design_the_same_for_a_seed() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = rgb(tmp.path());
    let picture = fixtures().join("astronaut-colour.png");
    let picture = picture.to_str().unwrap();
    for out in ["a", "b"] {
        let args = [
            "optimize", "--scene", &scene, "--target", picture, "-o", out,
        ];
        let said = ok(&run_in(tmp.path(), &args));
        assert!(said.contains("CIEDE2000 mean"), "{said}");
    }
    let d = json(&tmp.path().join("a/design.json"));
    assert_eq!(d["format"], "softshadow-design/4");
    let l = &d["lightings"][0];
    assert_eq!(l["colour"], true);
    assert_eq!(l["transfer"], "srgb");
    let psnr = l["metrics"]["psnr_db"].as_array().unwrap();
    assert!(psnr.iter().all(|v| v.as_f64().unwrap() > 10.0), "{psnr:?}");
    // The shadow is RGB (colour type 2 in the PNG header).
    let shadow = std::fs::read(tmp.path().join("a/shadows/00.png")).unwrap();
    assert_eq!(shadow[25], 2, "colour type of the shadow PNG");
    for f in [
        "layers/00.png",
        "layers/01.png",
        "shadows/00.png",
        "targets/00.png",
    ] {
        let a = std::fs::read(tmp.path().join("a").join(f)).unwrap();
        let b = std::fs::read(tmp.path().join("b").join(f)).unwrap();
        assert_eq!(a, b, "{f} differs between two runs of one seed");
    }
}

#[test]
fn two_targets_on_two_lightings_and_render_renders_both() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = halves(tmp.path());
    let a = fixtures().join("astronaut.png");
    let b = fixtures().join("horse.png");
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());
    let args = [
        "optimize", "--scene", &scene, "--target", a, "--target", b, "-o", "d",
    ];
    let said = ok(&run_in(tmp.path(), &args));
    assert!(said.contains("lighting 1: physical PSNR"), "{said}");
    let d = json(&tmp.path().join("d/design.json"));
    assert_eq!(d["lightings"].as_array().unwrap().len(), 2);
    let said = ok(&run_in(
        tmp.path(),
        &["render", "--design", "d", "-o", "r.png"],
    ));
    assert!(
        said.contains("lighting 0: r-00.png") && said.contains("lighting 1: r-01.png"),
        "{said}"
    );
    // render's images are the design's shadows.
    for l in 0..2 {
        assert_eq!(
            std::fs::read(tmp.path().join(format!("r-{l:02}.png"))).unwrap(),
            std::fs::read(tmp.path().join(format!("d/shadows/{l:02}.png"))).unwrap()
        );
    }
}

#[test]
fn refusals_are_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = halves(tmp.path());
    let a = fixtures().join("astronaut.png");
    let a = a.to_str().unwrap();
    let out = run_in(
        tmp.path(),
        &["optimize", "--scene", &scene, "--target", a, "-o", "x"],
    );
    assert_user_error(&out, "2 lightings");
    let out = run_in(
        tmp.path(),
        &[
            "optimize", "--preset", "small", "--target", a, "--target", a, "-o", "x",
        ],
    );
    assert_user_error(&out, "one lighting");
    let args = [
        "optimize", "--scene", &scene, "--target", a, "--target", a, "--edges", "-o", "x",
    ];
    assert_user_error(&run_in(tmp.path(), &args), "--edges");
    // The lightings optimiser measures linear error and takes no vignette map.
    for (flag, value) in [("--error-space", Some("srgb")), ("--flatten", None)] {
        let mut args = vec!["optimize", "--scene", &scene, "--target", a, "--target", a];
        args.push(flag);
        args.extend(value);
        args.extend(["-o", "x"]);
        assert_user_error(&run_in(tmp.path(), &args), flag);
    }
    // `render` never writes a lighting's STEM-NN.png over an input.
    let layers: Vec<String> = (0..3).map(|k| format!("L-{k:02}.png")).collect();
    for l in &layers {
        let g = softshadow::LayerGrid::open_for(&preset("small").unwrap().layers[0]);
        std::fs::write(tmp.path().join(l), softshadow::imageio::encode_layer(&g)).unwrap();
    }
    let mut args = vec!["render", "--scene", &scene];
    for l in &layers {
        args.extend(["--layer", l.as_str()]);
    }
    args.extend(["-o", "L.png"]);
    assert_user_error(&run_in(tmp.path(), &args), "-o");
    assert_eq!(
        std::fs::read(tmp.path().join("L-00.png")).unwrap(),
        softshadow::imageio::encode_layer(&softshadow::LayerGrid::open_for(
            &preset("small").unwrap().layers[0]
        ))
    );
    // `run` takes one target per lighting too (tests/cli/groups_run.rs runs it).
    let out = run_in(tmp.path(), &["run", a, "--scene", &scene, "-o", "x"]);
    assert_user_error(&out, "2 lightings");
    // A bad group is refused by the scene reader, naming the field.
    let text = std::fs::read_to_string(tmp.path().join(&scene))
        .unwrap()
        .replace("\"lighting\": 1", "\"lighting\": 2");
    std::fs::write(tmp.path().join("bad.json"), text).unwrap();
    let out = run_in(tmp.path(), &["scene", "--check", "bad.json"]);
    assert_user_error(&out, "lighting 1 has no group");
}
