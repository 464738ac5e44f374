//! CLI tests: export (STL layers, LEGO plan, summary) and its bad input.

use std::path::Path;

use serde_json::Value;
use softshadow::scene::preset;
use softshadow::{Renderer, testkit};

use crate::{assert_user_error, files_under, ok, run_in};

/// Write a `small`-preset design whose layers come from `cell(k, c, r)`.
fn make_design(dir: &Path, cell: impl Fn(usize, usize, usize) -> bool) {
    make_design_of(dir, preset("small").unwrap(), cell)
}

/// Write a design of `scene` whose layers come from `cell(k, c, r)`.
fn make_design_of(
    dir: &Path,
    scene: softshadow::Scene,
    cell: impl Fn(usize, usize, usize) -> bool,
) {
    let layers = testkit::layers_from(&scene, cell);
    let design = testkit::design(scene.clone(), layers);
    design.to_files(&Renderer::new(&scene)).commit(dir).unwrap();
}

/// One piece per layer: a frame-joined comb of blockers with random teeth.
fn one_piece(dir: &Path) {
    make_design(dir, testkit::comb);
}

fn summary(dir: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(dir.join("export.json")).unwrap()).unwrap()
}

#[test]
fn export_writes_stl_lego_and_summary() {
    let tmp = tempfile::tempdir().unwrap();
    one_piece(&tmp.path().join("d"));
    let out = run_in(tmp.path(), &["export", "--design", "d", "-o", "x"]);
    ok(&out);
    assert!(out.stderr.is_empty(), "no warning for a one-piece design");
    let files = files_under(&tmp.path().join("x"));
    for f in [
        "export.json",
        "lego/plan.json",
        "lego/plan.md",
        "shadow.png",
        "stl/layer-00.stl",
        "stl/layer-01.stl",
        "stl/layer-02.stl",
    ] {
        assert!(files.contains(&f.to_string()), "{f} missing from {files:?}");
    }
    let s = summary(&tmp.path().join("x"));
    for l in s["layers"].as_array().unwrap() {
        let bytes = std::fs::read(tmp.path().join("x").join(l["file"].as_str().unwrap())).unwrap();
        let tris = l["triangles"].as_u64().unwrap() as usize;
        assert_eq!(bytes.len(), 84 + 50 * tris);
        assert_eq!(
            u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as usize,
            tris
        );
        assert_eq!(l["bodies"], 1);
        assert!(l["open_area_lost_mm2"].as_f64().unwrap() > 0.0);
        // Printed flat: every z is 0 or the thickness.
        for t in 0..tris {
            for v in 0..3 {
                let o = 84 + 50 * t + 12 + 12 * v + 8;
                let z = f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
                assert!(z == 0.0 || z == 1.2, "z = {z}");
            }
        }
    }
    let plan = std::fs::read_to_string(tmp.path().join("x/lego/plan.md")).unwrap();
    assert!(plan.contains("Parts list") && plan.contains("LED panel"));
}

#[test]
fn export_is_deterministic() {
    let tmp = tempfile::tempdir().unwrap();
    one_piece(&tmp.path().join("d"));
    for o in ["a", "b"] {
        assert!(
            run_in(tmp.path(), &["export", "--design", "d", "-o", o])
                .status
                .success()
        );
    }
    for f in files_under(&tmp.path().join("a")) {
        assert_eq!(
            std::fs::read(tmp.path().join("a").join(&f)).unwrap(),
            std::fs::read(tmp.path().join("b").join(&f)).unwrap(),
            "{f} differs"
        );
    }
}

#[test]
fn floating_pieces_warn_and_still_export() {
    let tmp = tempfile::tempdir().unwrap();
    // Layer 1 has a lone blocker in the middle; layers 0 and 2 are all portals.
    make_design(&tmp.path().join("d"), |k, c, r| {
        k == 1 && c == 16 && r == 16
    });
    let out = run_in(tmp.path(), &["export", "--design", "d", "-o", "x"]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning") && err.contains("floating") && err.contains("1 (1 piece)"),
        "{err}"
    );
    assert!(!err.contains("0 (") && !err.contains("2 ("), "{err}");
    assert_eq!(summary(&tmp.path().join("x"))["layers"][1]["bodies"], 2);
}

#[test]
fn lego_export_needs_layers_on_plates() {
    let tmp = tempfile::tempdir().unwrap();
    // small's heights snapped before optimising (what `optimize --lego` does).
    let (scene, _) = softshadow::export::lego::snap_scene(&preset("small").unwrap()).unwrap();
    make_design_of(&tmp.path().join("d"), scene, testkit::comb);
    let out = run_in(
        tmp.path(),
        &["export", "--design", "d", "-o", "x", "--lego"],
    );
    ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("moved"), "{text}");
    let s = summary(&tmp.path().join("x"));
    for snap in s["lego"]["snapped"].as_array().unwrap() {
        let z = snap["snapped_z_mm"].as_f64().unwrap();
        assert!((z / 3.2 - (z / 3.2).round()).abs() < 1e-9, "z = {z}");
        assert_eq!(snap["moved_mm"].as_f64().unwrap(), 0.0);
    }
    for l in s["scene"]["layers"].as_array().unwrap() {
        let z = l["z"].as_f64().unwrap();
        assert!((z / 3.2 - (z / 3.2).round()).abs() < 1e-9);
    }
}

#[test]
fn lego_export_of_layers_off_plates_is_refused() {
    // small's layers at 100, 200, 300 mm are not plate multiples.
    refused(&["--lego"], "not on a plate");
}

fn refused(extra: &[&str], needle: &str) {
    let tmp = tempfile::tempdir().unwrap();
    one_piece(&tmp.path().join("d"));
    let mut args = vec!["export", "--design", "d", "-o", "x"];
    args.extend_from_slice(extra);
    let out = run_in(tmp.path(), &args);
    assert_user_error(&out, needle);
    assert!(!tmp.path().join("x").exists(), "nothing may be written");
    assert_eq!(
        files_under(tmp.path())
            .iter()
            .filter(|f| !f.starts_with("d/"))
            .count(),
        0
    );
}

#[test]
fn growth_of_half_a_cell_is_refused() {
    // small preset: the finest layer has 9.375 mm cells.
    refused(&["--growth", "4.7"], "--growth");
    refused(&["--growth", "0"], "--growth");
}

#[test]
fn non_positive_thickness_is_refused() {
    refused(&["--thickness", "0"], "--thickness");
    refused(&["--thickness=-1"], "--thickness");
}

#[test]
fn bad_frame_and_clearance_are_refused() {
    refused(&["--frame-width", "0.1"], "--frame-width");
    refused(&["--clearance", "0.9"], "--clearance");
    refused(&["--tab-size", "0"], "--tab-size");
}

#[test]
fn missing_design_is_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let out = run_in(tmp.path(), &["export", "--design", "nope", "-o", "x"]);
    assert_user_error(&out, "nope");
    assert!(!tmp.path().join("x").exists());
}

#[test]
fn page_too_small_for_any_tile_is_refused() {
    refused(&["--page", "30x30"], "page");
    refused(&["--page", "a5"], "a5");
}

#[test]
fn sheets_and_gltf_come_with_the_export() {
    let tmp = tempfile::tempdir().unwrap();
    one_piece(&tmp.path().join("d"));
    let out = run_in(
        tmp.path(),
        &[
            "export", "--design", "d", "-o", "x", "--page", "letter", "--mirror",
        ],
    );
    ok(&out);
    let files = files_under(&tmp.path().join("x"));
    assert!(files.contains(&"sheets.pdf".to_string()), "{files:?}");
    assert!(files.contains(&"sheets.svg".to_string()), "{files:?}");
    let glb = std::fs::read(tmp.path().join("x/scene.glb")).unwrap();
    assert_eq!(&glb[0..4], b"glTF");
    let s = summary(&tmp.path().join("x"));
    assert_eq!(s["options"]["page"], "Letter");
    assert_eq!(s["options"]["mirror"], true);
}

#[test]
fn film_sheets_carry_the_frame_one_a3_page_per_layer_and_the_plan_says_where_they_go() {
    let tmp = tempfile::tempdir().unwrap();
    make_design_of(
        &tmp.path().join("d"),
        preset("lego-lamp-film").unwrap(),
        testkit::comb,
    );
    for (page, pages) in [("a3", 3), ("a4", 6)] {
        let out_dir = format!("x-{page}");
        let out = run_in(
            tmp.path(),
            &["export", "--design", "d", "-o", &out_dir, "--page", page],
        );
        ok(&out);
        let dir = tmp.path().join(&out_dir);
        let m: Value =
            serde_json::from_slice(&std::fs::read(dir.join("sheets.json")).unwrap()).unwrap();
        assert_eq!(m["format"], "softshadow-sheets/2");
        let ps = m["pages"].as_array().unwrap();
        assert_eq!(ps.len(), pages, "{page}");
        for p in ps {
            assert_eq!(p["framed"], true);
            // The outline of frame and tabs plus a square hole per stud under the four tabs.
            assert_eq!(p["cut_mm"].as_array().unwrap().len(), 1 + 4 * 2);
        }
        if page == "a3" {
            assert!(ps.iter().all(|p| p["tiles"] == serde_json::json!([1, 1])));
        }
        let plan = std::fs::read_to_string(dir.join("lego/plan.md")).unwrap();
        assert!(plan.contains("## Film sheets"), "{plan}");
        // Layer 0 at z = 64 mm: its tabs go through course 9 (bottom 64.0 mm).
        assert!(plan.contains("| 0 | 64 |"), "{plan}");
        assert!(plan.contains("gaps of course 9"), "{plan}");
    }
}
