//! CLI tests: postprocess.

use std::path::{Path, PathBuf};

use serde_json::{Map, Value, json};
use softshadow::design::{Design, read_design};
use softshadow::postprocess::is_one_piece;
use softshadow::rng::Rng;
use softshadow::scene::preset;
use softshadow::{LayerGrid, Renderer, testkit};

use crate::{assert_user_error, files_under, ok, run_in};

/// Write a design of the `small` preset with random speckled layers into `dir/name`.
fn write_design(dir: &Path, name: &str, with_target: bool) -> PathBuf {
    let scene = preset("small").unwrap();
    let layers = testkit::random_layers_with(&mut Rng::new(7), &scene, 0.15);
    let [w, h] = scene.screen.pixels;
    let target = with_target.then(|| {
        (0..w * h)
            .map(|p| ((p % w) as f64 / w as f64 * 0.8 + 0.1).min(1.0))
            .collect()
    });
    let mut provenance = Map::new();
    provenance.insert("method".into(), json!("hand"));
    provenance.insert("seed".into(), json!(7));
    let d = Design {
        gray: Vec::new(),
        scene: scene.clone(),
        layers,
        target,
        provenance,
        extra: Map::new(),
    };
    let out = dir.join(name);
    d.to_files(&Renderer::new(&scene)).commit(&out).unwrap();
    out
}

fn postprocess(dir: &Path, design: &str, out: &str, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["postprocess", "--design", design, "-o", out];
    args.extend_from_slice(extra);
    run_in(dir, &args)
}

#[test]
fn writes_a_one_piece_design_folder_with_its_report() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(tmp.path(), "in", true);
    let out = postprocess(tmp.path(), "in/design.json", "out", &["--frame-width", "3"]);
    ok(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("indecisive cells filled"), "{stdout}");
    assert!(stdout.contains("joined"), "{stdout}");
    assert!(stdout.contains("psnr"), "{stdout}");
    let files = files_under(&tmp.path().join("out"));
    for f in [
        "design.json",
        "layers/00.png",
        "layers/01.png",
        "layers/02.png",
        "target.png",
        "shadow.png",
        "cumulative/02.png",
        "postprocess.json",
    ] {
        assert!(files.contains(&f.to_string()), "{f} missing from {files:?}");
    }
    let d = read_design(&tmp.path().join("out/design.json")).unwrap();
    assert!(d.layers.iter().all(is_one_piece));
    // The input's provenance is kept and the post-processing added.
    assert_eq!(d.provenance["method"], "hand");
    assert_eq!(d.provenance["postprocess"]["frame_width"], 3);
    assert_eq!(d.extra["frame"]["width_cells"], 3);
    let report: Value = serde_json::from_str(
        &std::fs::read_to_string(tmp.path().join("out/postprocess.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(report["layers"].as_array().unwrap().len(), 3);
    assert_eq!(report["target"], "design");
    let floating: u64 = report["layers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["floating_components"].as_u64().unwrap())
        .sum();
    assert!(floating > 0, "the test design should need work");
    // The metrics in design.json are those of the written layers (a fresh render).
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("out/design.json")).unwrap())
            .unwrap();
    let psnr = json["metrics"]["psnr_db"].as_f64().unwrap();
    assert!((psnr - report["after"]["psnr_db"].as_f64().unwrap()).abs() < 1e-9);
}

#[test]
fn a_design_without_target_keeps_its_own_shadow() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(tmp.path(), "in", false);
    let out = postprocess(tmp.path(), "in", "out", &[]);
    ok(&out);
    assert!(String::from_utf8_lossy(&out.stdout).contains("shadow before post-processing"));
    let d = read_design(&tmp.path().join("out")).unwrap();
    assert!(d.target.is_none());
    assert!(d.layers.iter().all(is_one_piece));
}

/// A bad run: one line naming the problem, non-zero exit, nothing under `out`.
fn refused(dir: &Path, design: &str, extra: &[&str], needle: &str) {
    let out = postprocess(dir, design, "out", extra);
    assert_user_error(&out, needle);
    assert!(!dir.join("out").exists(), "something was written");
}

#[test]
fn a_missing_design_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    refused(
        tmp.path(),
        "nowhere/design.json",
        &[],
        "nowhere/design.json",
    );
}

#[test]
fn a_missing_layer_image_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(tmp.path(), "in", true);
    std::fs::remove_file(tmp.path().join("in/layers/01.png")).unwrap();
    refused(tmp.path(), "in/design.json", &[], "01.png");
}

#[test]
fn a_missing_target_image_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(tmp.path(), "in", true);
    std::fs::remove_file(tmp.path().join("in/target.png")).unwrap();
    refused(tmp.path(), "in/design.json", &[], "target.png");
}

#[test]
fn a_layer_image_of_the_wrong_size_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(tmp.path(), "in", true);
    let png = softshadow::imageio::encode_layer(&LayerGrid::open(31, 32));
    std::fs::write(tmp.path().join("in/layers/02.png"), png).unwrap();
    refused(tmp.path(), "in/design.json", &[], "02.png");
}

#[test]
fn a_target_of_the_wrong_size_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(tmp.path(), "in", true);
    let png = softshadow::imageio::encode_gray_png(10, 10, &[128; 100]);
    std::fs::write(tmp.path().join("in/target.png"), png).unwrap();
    refused(tmp.path(), "in/design.json", &[], "target");
}

fn edit_design_json(dir: &Path, f: impl FnOnce(&mut Value)) {
    let p = dir.join("in/design.json");
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
}

#[test]
fn a_layer_list_that_disagrees_with_the_scene_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(tmp.path(), "in", true);
    edit_design_json(tmp.path(), |v| {
        v["layers"].as_array_mut().unwrap().pop();
    });
    refused(tmp.path(), "in/design.json", &[], "layer");
}

#[test]
fn an_invalid_scene_in_the_design_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(tmp.path(), "in", true);
    edit_design_json(tmp.path(), |v| {
        v["scene"]["layers"][0]["z"] = json!(5000.0);
    });
    refused(tmp.path(), "in/design.json", &[], "layers[0].z");
}

#[test]
fn a_design_json_that_is_not_json_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(tmp.path(), "in", true);
    std::fs::write(tmp.path().join("in/design.json"), "{ not json").unwrap();
    refused(tmp.path(), "in/design.json", &[], "design.json");
}

#[test]
fn bad_options_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(tmp.path(), "in", true);
    refused(
        tmp.path(),
        "in/design.json",
        &["--frame-width", "0"],
        "frame width",
    );
    refused(tmp.path(), "in/design.json", &["--epsilon", "0"], "epsilon");
    refused(
        tmp.path(),
        "in/design.json",
        &["--epsilon", "nan"],
        "epsilon",
    );
}

#[test]
fn an_unwritable_output_is_refused_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(tmp.path(), "in", true);
    let out = postprocess(tmp.path(), "in/design.json", "no/such/dir", &[]);
    assert_user_error(&out, "does not exist");
    std::fs::write(tmp.path().join("file"), "x").unwrap();
    let out = postprocess(tmp.path(), "in/design.json", "file", &[]);
    assert_user_error(&out, "not a folder");
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("file")).unwrap(),
        "x"
    );
}
