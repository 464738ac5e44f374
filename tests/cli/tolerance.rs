//! CLI tests: tolerance.

use std::path::Path;

use serde_json::Value;
use softshadow::design::Design;
use softshadow::rng::Rng;
use softshadow::scene::preset;
use softshadow::{Renderer, testkit};

use crate::{assert_user_error, ok, run_in};

/// A `small` design with random layers, with or without a target, written to `dir/name`.
fn write_design(dir: &Path, name: &str, with_target: bool) {
    let scene = preset("small").unwrap();
    let layers = testkit::random_layers_with(&mut Rng::new(3), &scene, 0.25);
    let [w, h] = scene.screen.pixels;
    // 8-bit levels, so the target read back equals the one the metrics were computed on.
    let target = with_target.then(|| {
        (0..w * h)
            .map(|p| ((p % w) * 255 / w) as f64 / 255.0)
            .collect()
    });
    let d = Design {
        gray: Vec::new(),
        target,
        ..testkit::design(scene.clone(), layers)
    };
    d.to_files(&Renderer::new(&scene))
        .commit(&dir.join(name))
        .unwrap();
}

#[test]
fn prints_the_table_and_writes_the_same_figures_as_json() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(tmp.path(), "d", true);
    let out = run_in(
        tmp.path(),
        &["tolerance", "--design", "d/design.json", "-o", "t.json"],
    );
    ok(&out);
    let text = String::from_utf8(out.stdout).unwrap();
    let json: Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("t.json")).unwrap()).unwrap();
    let design: Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("d/design.json")).unwrap()).unwrap();
    let nominal = json["nominal_psnr_db"].as_f64().unwrap();
    assert!((nominal - design["metrics"]["psnr_db"].as_f64().unwrap()).abs() < 1e-9);
    assert!(text.contains(&format!("PSNR {nominal:.2} dB")), "{text}");
    let rows = json["displaced"].as_array().unwrap();
    assert_eq!(rows.len(), 3 * 6 + 4);
    // Every displaced figure of the JSON is a line of the table.
    for r in rows {
        let p = r["psnr_db"].as_f64().unwrap();
        assert!(
            text.contains(&format!("{p:.2} dB")),
            "{p} missing from {text}"
        );
    }
    assert_eq!(text.matches(" mm ").count(), rows.len(), "{text}");
    assert!(text.contains("LED panel"), "{text}");
    assert_eq!(json["ranking"].as_array().unwrap().len(), 3 * 2 + 1);

    // Same inputs, same bytes.
    let again = run_in(tmp.path(), &["tolerance", "--design", "d", "-o", "t2.json"]);
    assert!(again.status.success());
    assert_eq!(
        std::fs::read(tmp.path().join("t.json")).unwrap(),
        std::fs::read(tmp.path().join("t2.json")).unwrap()
    );
}

#[test]
fn refuses_a_design_without_target_and_bad_offsets_writing_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(tmp.path(), "no-target", false);
    write_design(tmp.path(), "d", true);
    let out = run_in(
        tmp.path(),
        &["tolerance", "--design", "no-target", "-o", "t.json"],
    );
    assert_user_error(&out, "no target");
    for (flag, value) in [("--layer-mm", "0"), ("--panel-mm", "NaN")] {
        let args = ["tolerance", "--design", "d", flag, value, "-o", "t.json"];
        assert_user_error(&run_in(tmp.path(), &args), flag);
    }
    let out = run_in(
        tmp.path(),
        &["tolerance", "--design", "d", "-o", "missing/t.json"],
    );
    assert_user_error(&out, "does not exist");
    assert!(!tmp.path().join("t.json").exists());
}
