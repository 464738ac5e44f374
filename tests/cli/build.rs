//! CLI tests: the scene's build section through the stages — presets, design format 2,
//! `render --model`, export taking thickness/growth from the design, `--lego` snapping before
//! optimising — and its bad input (one line naming the field, non-zero exit, nothing written).

use std::path::Path;

use serde_json::Value;
use softshadow::scene::{Build, Film, PRESET_NAMES, Printed, Scene, preset};
use softshadow::{Renderer, testkit};

use crate::{argv, assert_user_error, files_under, fixtures, json, ok, run_in};

/// Write a design of `scene` whose layers are frame-joined combs (one piece each).
fn make_design(dir: &Path, scene: &Scene) {
    let design = testkit::design(scene.clone(), testkit::layers_from(scene, testkit::comb));
    design.to_files(&Renderer::new(scene)).commit(dir).unwrap();
}

fn small_with(build: Option<Build>) -> Scene {
    let mut s = preset("small").unwrap();
    s.build = build;
    Scene::new(s).unwrap()
}

fn printed(thickness: f64, growth: f64) -> Option<Build> {
    Some(Build::Printed(Printed { thickness, growth }))
}

fn film() -> Option<Build> {
    Some(Build::Film(Film {
        thickness: 0.1,
        blocker_transmittance: 0.05,
        tone_curve: None,
    }))
}

/// Every file under `dir` that is not an input (not under one of `inputs`).
fn written(dir: &Path, inputs: &[&str]) -> Vec<String> {
    files_under(dir)
        .into_iter()
        .filter(|f| {
            !inputs
                .iter()
                .any(|i| f == i || f.starts_with(&format!("{i}/")))
        })
        .collect()
}

#[test]
fn every_preset_prints_a_scene_that_parses_back() {
    let tmp = tempfile::tempdir().unwrap();
    for name in PRESET_NAMES {
        let out = run_in(tmp.path(), &["scene", "--preset", name]);
        ok(&out);
        let s = Scene::from_json(std::str::from_utf8(&out.stdout).unwrap()).unwrap();
        assert_eq!(s, preset(name).unwrap(), "{name}");
        // And `scene --check` of that text prints it unchanged.
        std::fs::write(tmp.path().join("s.json"), &out.stdout).unwrap();
        let back = run_in(tmp.path(), &["scene", "--check", "s.json"]);
        ok(&back);
        assert_eq!(back.stdout, out.stdout, "{name}");
    }
    let lamp = preset("lego-lamp-film").unwrap();
    assert!(matches!(lamp.build, Some(Build::Film(_))));
    assert!(preset("small").unwrap().build.is_none());
}

/// A scene file whose build is `build` (JSON text) is refused by `optimize`, naming `field`,
/// and nothing is written.
fn scene_refused(build: &str, field: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let text = preset("small").unwrap().to_json();
    let end = text.rfind('}').unwrap();
    let text = format!("{},\n  \"build\": {build}\n}}", text[..end].trim_end());
    std::fs::write(tmp.path().join("s.json"), text).unwrap();
    let target = fixtures().join("horse.png");
    let out = run_in(
        tmp.path(),
        &argv(
            "optimize --scene s.json --target {} -o d",
            &[target.to_str().unwrap()],
        ),
    );
    assert_user_error(&out, field);
    assert!(written(tmp.path(), &["s.json"]).is_empty(), "{build}");
}

#[test]
fn each_build_rule_is_refused_naming_its_field() {
    // small: the finest cells are 9.375 mm, so growth must stay below 4.6875 mm; layers are
    // 100 mm apart. Printed: (thickness, growth, the field refused).
    for (t, g, field) in [
        (1.2, 4.7, "growth"),
        (1.2, -0.1, "growth"),
        (0.0, 0.2, "thickness"),
        (100.0, 0.2, "thickness"),
    ] {
        let build = format!(r#"{{"printed": {{"thickness": {t}, "growth": {g}}}}}"#);
        scene_refused(&build, &format!("build.printed.{field}"));
    }
    // Film: (thickness, blocker transmittance, the field refused).
    for (t, tau, field) in [
        (-0.1, 0.05, "thickness"),
        (0.1, 1.0, "blocker_transmittance"),
        (0.1, -0.05, "blocker_transmittance"),
    ] {
        let build = format!(r#"{{"film": {{"thickness": {t}, "blocker_transmittance": {tau}}}}}"#);
        scene_refused(&build, &format!("build.film.{field}"));
    }
}

/// `export` of `scene`'s design with `flags` is refused naming `needle`; nothing is written.
fn export_refused(scene: &Scene, flags: &[&str], needle: &str) {
    let tmp = tempfile::tempdir().unwrap();
    make_design(&tmp.path().join("d"), scene);
    let mut args = vec!["export", "--design", "d", "-o", "x"];
    args.extend_from_slice(flags);
    let out = run_in(tmp.path(), &args);
    assert_user_error(&out, needle);
    assert!(written(tmp.path(), &["d"]).is_empty(), "{flags:?}");
}

#[test]
fn an_export_flag_that_contradicts_the_build_is_refused() {
    let scene = small_with(printed(1.5, 0.25));
    export_refused(&scene, &["--thickness", "1.2"], "build.printed.thickness");
    export_refused(&scene, &["--growth", "0.2"], "build.printed.growth");
    // Film is printed as sheets: slab flags make no sense for it.
    export_refused(&small_with(film()), &["--thickness", "1.2"], "build.film");
}

#[test]
fn export_takes_thickness_and_growth_from_the_design() {
    let tmp = tempfile::tempdir().unwrap();
    make_design(&tmp.path().join("d"), &small_with(printed(1.5, 0.25)));
    // No flags, and flags that agree with the build, give the same files.
    ok(&run_in(tmp.path(), &["export", "--design", "d", "-o", "a"]));
    ok(&run_in(
        tmp.path(),
        &argv("export --design d -o b --thickness 1.5 --growth 0.25", &[]),
    ));
    for f in files_under(&tmp.path().join("a")) {
        assert_eq!(
            std::fs::read(tmp.path().join("a").join(&f)).unwrap(),
            std::fs::read(tmp.path().join("b").join(&f)).unwrap(),
            "{f} differs"
        );
    }
    let s = json(&tmp.path().join("a/export.json"));
    assert_eq!(s["build"]["kind"], "printed");
    assert_eq!(s["build"]["source"], "design");
    assert_eq!(s["options"]["thickness_mm"], 1.5);
    assert_eq!(s["options"]["growth_mm"], 0.25);
    // The STL is the 1.5 mm slab: every z is 0 or 1.5.
    let bytes = std::fs::read(tmp.path().join("a/stl/layer-00.stl")).unwrap();
    let tris = u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as usize;
    let mut seen_top = false;
    for t in 0..tris {
        for v in 0..3 {
            let o = 84 + 50 * t + 12 + 12 * v + 8;
            let z = f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
            assert!(z == 0.0 || z == 1.5, "z = {z}");
            seen_top |= z == 1.5;
        }
    }
    assert!(seen_top);

    // The frame is solid out to the LEGO wall less the clearance (0.15 mm): the slab's corners
    // are there (the tabs are in the middle of the sides), not 6 mm outside the grid.
    let plan = json(&tmp.path().join("a/lego/plan.json"));
    let half = plan["body_inner_mm"][0].as_f64().unwrap() / 2.0 - 0.15;
    let corner = (0..tris * 3).any(|i| {
        let o = 84 + 50 * (i / 3) + 12 + 12 * (i % 3);
        let f = |o: usize| f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap()) as f64;
        (f(o) - half).abs() < 1e-3 && (f(o + 4) + half).abs() < 1e-3
    });
    assert!(corner, "no frame corner at (±{half}, ±{half}) mm");
}

#[test]
fn a_design_without_a_build_exports_as_before_and_records_it() {
    let tmp = tempfile::tempdir().unwrap();
    make_design(&tmp.path().join("d"), &small_with(None));
    ok(&run_in(
        tmp.path(),
        &["export", "--design", "d", "-o", "x", "--thickness", "2"],
    ));
    let s = json(&tmp.path().join("x/export.json"));
    assert_eq!(s["build"]["kind"], "ideal");
    assert_eq!(s["build"]["source"], "export_options");
    assert_eq!(s["build"]["thickness_mm"], 2.0);
    assert_eq!(s["build"]["growth_mm"], 0.2);
    assert!(tmp.path().join("x/stl/layer-02.stl").exists());
}

#[test]
fn a_film_design_exports_sheets_and_no_stl() {
    let tmp = tempfile::tempdir().unwrap();
    make_design(&tmp.path().join("d"), &small_with(film()));
    ok(&run_in(tmp.path(), &["export", "--design", "d", "-o", "x"]));
    let files = files_under(&tmp.path().join("x"));
    assert!(
        files.iter().all(|f| !f.ends_with(".stl")),
        "no STL for film: {files:?}"
    );
    for f in ["sheets.pdf", "sheets.svg", "scene.glb", "export.json"] {
        assert!(files.contains(&f.to_string()), "{f} missing: {files:?}");
    }
    let s = json(&tmp.path().join("x/export.json"));
    assert_eq!(s["build"]["kind"], "film");
    assert_eq!(s["build"]["stl"], false);
    assert_eq!(s["build"]["blocker_transmittance"], 0.05);
    assert_eq!(s["layers"].as_array().unwrap().len(), 0);
}

#[test]
fn designs_are_written_as_version_2_and_version_1_still_renders() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("d");
    make_design(&d, &small_with(printed(1.2, 0.2)));
    let text = std::fs::read_to_string(d.join("design.json")).unwrap();
    assert!(text.contains("\"softshadow-design/2\""), "{text}");
    assert!(text.contains("\"printed\""), "{text}");

    // A version-1 design (no build section) renders as it did: the ideal image.
    let v1 = tmp.path().join("v1");
    make_design(&v1, &small_with(None));
    let mut value = json(&v1.join("design.json"));
    value["format"] = "softshadow-design/1".into();
    std::fs::write(v1.join("design.json"), value.to_string()).unwrap();
    ok(&run_in(
        tmp.path(),
        &["render", "--design", "v1", "-o", "v1.png"],
    ));
    // Same layers, same scene: d's ideal image is exactly the version-1 design's image.
    ok(&run_in(
        tmp.path(),
        &argv("render --design d --model ideal -o ideal.png", &[]),
    ));
    assert_eq!(
        std::fs::read(tmp.path().join("v1.png")).unwrap(),
        std::fs::read(tmp.path().join("ideal.png")).unwrap()
    );
    // And the library's own ideal render gives the same pixels.
    let design = softshadow::design::read_design(&d).unwrap();
    let ideal = Renderer::new(&design.scene.ideal()).physical(&design.layers);
    let png = softshadow::imageio::encode_light_png(64, 64, &ideal.brightness());
    assert_eq!(png, std::fs::read(tmp.path().join("ideal.png")).unwrap());
    // The physical model is the default and is written too.
    ok(&run_in(
        tmp.path(),
        &["render", "--design", "d", "-o", "built.png"],
    ));
    let built = Renderer::new(&design.scene).physical(&design.layers);
    assert_eq!(
        softshadow::imageio::encode_light_png(64, 64, &built.brightness()),
        std::fs::read(tmp.path().join("built.png")).unwrap()
    );
}

#[test]
fn lego_heights_are_snapped_before_optimising() {
    let tmp = tempfile::tempdir().unwrap();
    // small's layers (100, 200, 300 mm) are not on plates: export --lego refuses, writes nothing.
    export_refused(&small_with(None), &["--lego"], "--lego");

    let target = fixtures().join("horse.png");
    let target = target.to_str().unwrap();
    ok(&run_in(
        tmp.path(),
        &argv(
            "optimize --preset small --target {} -o d --lego --time-limit 1",
            &[target],
        ),
    ));
    let d = softshadow::design::read_design(&tmp.path().join("d")).unwrap();
    for l in &d.scene.layers {
        let plates = l.z / 3.2;
        assert!((plates - plates.round()).abs() < 1e-9, "z = {}", l.z);
    }
    let out = run_in(
        tmp.path(),
        &["export", "--design", "d", "-o", "x", "--lego"],
    );
    ok(&out);
    let s = json(&tmp.path().join("x/export.json"));
    for snap in s["lego"]["snapped"].as_array().unwrap() {
        assert_eq!(snap["moved_mm"], 0.0);
    }
    assert_eq!(
        s["scene"]["layers"],
        serde_json::to_value(&d.scene.layers).unwrap()
    );
}

/// The glTF document of an export folder.
fn glb_json(dir: &Path) -> Value {
    let bytes = std::fs::read(dir.join("scene.glb")).unwrap();
    let glb = gltf::binary::Glb::from_slice(&bytes).unwrap();
    serde_json::from_slice(&glb.json).unwrap()
}

#[test]
fn scene_glb_shows_the_layers_as_built() {
    for (name, build, thickness) in [("printed", printed(1.5, 0.25), 1.5), ("film", film(), 0.1)] {
        let tmp = tempfile::tempdir().unwrap();
        let scene = small_with(build);
        make_design(&tmp.path().join("d"), &scene);
        ok(&run_in(tmp.path(), &["export", "--design", "d", "-o", "x"]));
        let doc = glb_json(&tmp.path().join("x"));
        let plan = json(&tmp.path().join("x/lego/plan.json"));
        let inner = plan["body_inner_mm"][0].as_f64().unwrap();
        for (k, layer) in scene.layers.iter().enumerate() {
            // Node k lifts layer k's mesh so that its bottom face is at z (glTF y, metres).
            let t = &doc["nodes"][k]["translation"];
            let y = t.get(1).and_then(Value::as_f64).unwrap_or(0.0);
            assert!(
                (y - layer.z / 1000.0).abs() < 1e-6,
                "{name} layer {k}: y {y}"
            );
            let pos = doc["meshes"][k]["primitives"][0]["attributes"]["POSITION"]
                .as_u64()
                .unwrap() as usize;
            let acc = &doc["accessors"][pos];
            // The slab's thickness, and the frame out to the wall (less the 0.15 mm clearance)
            // with the tabs through it: wider than the wall's inside.
            let (lo, hi) = (&acc["min"], &acc["max"]);
            let thick = hi[1].as_f64().unwrap() - lo[1].as_f64().unwrap();
            assert!((thick - thickness / 1000.0).abs() < 1e-6, "{name}: {thick}");
            let width = (hi[0].as_f64().unwrap() - lo[0].as_f64().unwrap()) * 1000.0;
            assert!(
                width > inner,
                "{name} layer {k}: {width} mm vs wall {inner} mm"
            );
        }
    }
}
