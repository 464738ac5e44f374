//! CLI tests of the kit (issue 16): the buildable default, `print/*.3mf`, `--bed`, the LEGO
//! body as LDraw and a BrickLink list, the bill of materials, and their bad input.

use std::io::Read;
use std::path::Path;

use softshadow::scene::preset;
use softshadow::{Renderer, testkit};

use crate::{assert_user_error, files_under, json, ok, run_in};

fn design_of(dir: &Path, scene: softshadow::Scene) {
    let layers = testkit::layers_from(&scene, testkit::comb);
    let design = testkit::design(scene.clone(), layers);
    design.to_files(&Renderer::new(&scene)).commit(dir).unwrap();
}

fn zip_entry(p: &Path, name: &str) -> String {
    let mut z = zip::ZipArchive::new(std::fs::File::open(p).unwrap()).unwrap();
    let mut s = String::new();
    z.by_name(name).unwrap().read_to_string(&mut s).unwrap();
    s
}

#[test]
fn the_lamp_exports_a_3mf_per_plate_ldraw_bricklink_and_a_bill() {
    let tmp = tempfile::tempdir().unwrap();
    design_of(&tmp.path().join("d"), preset("lego-lamp").unwrap());
    let out = run_in(
        tmp.path(),
        &["export", "--design", "d", "-o", "x", "--lego"],
    );
    ok(&out);
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let x = tmp.path().join("x");
    let files = files_under(&x);
    for f in [
        "print/layers.3mf",
        "print/plate-1.3mf",
        "print/plate-3.3mf",
        "lego/body.ldr",
        "lego/bricklink.xml",
    ] {
        assert!(files.contains(&f.to_string()), "{f} missing from {files:?}");
    }
    let s = json(&x.join("export.json"));
    let print = &s["print"];
    assert_eq!(print["bed_mm"], serde_json::json!([250.0, 210.0]));
    assert_eq!(print["layers_per_part"], 6);
    assert_eq!(print["layer_height_mm"], 0.2);
    assert!(print["too_big"].as_array().unwrap().is_empty());
    // Three 208 mm layers: a plate each; every part on exactly one plate.
    let plates = print["plates"].as_array().unwrap();
    assert_eq!(plates.len(), 3);
    let mut parts: Vec<u64> = plates
        .iter()
        .flat_map(|p| p["placements"].as_array().unwrap())
        .map(|q| q["part"].as_u64().unwrap())
        .collect();
    parts.sort();
    assert_eq!(parts, vec![0, 1, 2, 3]);
    let cfg = zip_entry(&x.join("print/plate-2.3mf"), "Metadata/Slic3r_PE.config");
    for line in [
        "; layer_height = 0.2\n",
        "; first_layer_height = 0.2\n",
        "; fill_density = 100%\n",
        "; support_material = 0\n",
        "; filament_colour = #000000\n",
    ] {
        assert!(cfg.contains(line), "{line} missing from {cfg}");
    }
    let model = zip_entry(&x.join("print/layers.3mf"), "3D/3dmodel.model");
    assert_eq!(model.matches("<item ").count(), 4);
    assert!(model.contains("name=\"layer-02 z=12.8mm bottom, nearest the screen\""));
    // The LDraw model and the BrickLink list count the plan's parts.
    let plan = json(&x.join("lego/plan.json"));
    let ldr = std::fs::read_to_string(x.join("lego/body.ldr")).unwrap();
    let xml = std::fs::read_to_string(x.join("lego/bricklink.xml")).unwrap();
    let lego: u64 = plan["parts"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p[0].as_str().unwrap() != "LED dot-matrix panel")
        .map(|p| p[1].as_u64().unwrap())
        .sum();
    assert_eq!(
        ldr.lines().filter(|l| l.starts_with("1 ")).count() as u64,
        lego
    );
    let ordered: u64 = xml
        .split("<MINQTY>")
        .skip(1)
        .map(|s| s.split('<').next().unwrap().parse::<u64>().unwrap())
        .sum();
    assert_eq!(ordered, lego);
    assert_eq!(s["bom"]["lego_pieces"].as_u64().unwrap(), lego);
    // The bill: filament from the volume, the panel's supply, the lamp's size.
    let bom = &s["bom"];
    let vol: f64 = s["layers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["volume_mm3"].as_f64().unwrap())
        .sum::<f64>()
        + s["coupon"]["volume_mm3"].as_f64().unwrap();
    assert!((bom["filament_g"].as_f64().unwrap() - vol / 1000.0 * 1.24).abs() < 0.1);
    assert_eq!(bom["led_panel"]["leds"], 256);
    assert_eq!(bom["led_panel"]["supply"], serde_json::json!([5.0, 5.0]));
    assert_eq!(bom["lamp_size_mm"][0], 208.0);
    let md = std::fs::read_to_string(x.join("lego/plan.md")).unwrap();
    assert!(md.contains("## Bill of materials") && md.contains("rests LEDs down on a ledge"));
    // Same design, same bytes.
    ok(&run_in(
        tmp.path(),
        &["export", "--design", "d", "-o", "y", "--lego"],
    ));
    for f in &files {
        assert_eq!(
            std::fs::read(x.join(f)).unwrap(),
            std::fs::read(tmp.path().join("y").join(f)).unwrap(),
            "{f} differs between two exports"
        );
    }
}

#[test]
fn layers_too_big_for_the_default_bed_are_reported_on_one_line_each() {
    // `small` has the paper's geometry: 416 mm layers.
    let tmp = tempfile::tempdir().unwrap();
    design_of(&tmp.path().join("d"), preset("small").unwrap());
    let out = run_in(tmp.path(), &["export", "--design", "d", "-o", "x"]);
    ok(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = stdout
        .lines()
        .filter(|l| l.contains("larger than the"))
        .collect();
    assert_eq!(lines.len(), 3, "{stdout}");
    let s = json(&tmp.path().join("x/export.json"));
    assert_eq!(s["print"]["too_big"].as_array().unwrap().len(), 3);
    let model = zip_entry(&tmp.path().join("x/print/layers.3mf"), "3D/3dmodel.model");
    assert_eq!(model.matches("<item ").count(), 1, "only the coupon");
    // On a bed that holds them, they are planned.
    let out = run_in(
        tmp.path(),
        &["export", "--design", "d", "-o", "z", "--bed", "420x420"],
    );
    ok(&out);
    let s = json(&tmp.path().join("z/export.json"));
    assert!(s["print"]["too_big"].as_array().unwrap().is_empty());
    assert!(!String::from_utf8_lossy(&out.stdout).contains("larger than the"));
}

fn refused(scene: softshadow::Scene, extra: &[&str], needle: &str) {
    let tmp = tempfile::tempdir().unwrap();
    design_of(&tmp.path().join("d"), scene);
    let mut args = vec!["export", "--design", "d", "-o", "x"];
    args.extend_from_slice(extra);
    assert_user_error(&run_in(tmp.path(), &args), needle);
    assert!(!tmp.path().join("x").exists(), "nothing may be written");
    assert!(files_under(tmp.path()).iter().all(|f| f.starts_with("d/")));
}

#[test]
fn a_bed_smaller_than_the_smallest_layer_is_refused() {
    refused(
        preset("lego-lamp").unwrap(),
        &["--bed", "200x200"],
        "no layer fits; the smallest",
    );
    // And by `run`, before optimising.
    let tmp = tempfile::tempdir().unwrap();
    assert_user_error(
        &run_in(tmp.path(), &["run", "--bed", "150x300", "-o", "r"]),
        "no layer fits",
    );
    assert!(!tmp.path().join("r").exists());
}

#[test]
fn a_thickness_no_layer_height_divides_is_refused() {
    // `small` has no build, so --thickness sets the slab: 0.04 mm is under one printable layer,
    // 0.123 mm no 0.01 mm step makes within 1 %.
    refused(
        preset("small").unwrap(),
        &["--thickness", "0.04"],
        "no layer height",
    );
    refused(
        preset("small").unwrap(),
        &["--thickness", "0.123"],
        "no layer height",
    );
}

#[test]
fn a_plain_run_builds_the_desk_lamp() {
    let tmp = tempfile::tempdir().unwrap();
    let out = run_in(tmp.path(), &["run", "--time-limit", "3"]);
    ok(&out);
    let dir = tmp.path().join("softshadow-out");
    let design = json(&dir.join("postprocess/design.json"));
    let lamp = serde_json::to_value(preset("lego-lamp").unwrap()).unwrap();
    assert_eq!(design["scene"]["layers"], lamp["layers"]);
    let s = json(&dir.join("export/export.json"));
    assert!(s["print"]["too_big"].as_array().unwrap().is_empty());
    for l in s["layers"].as_array().unwrap() {
        let [w, h] = [
            l["print_size_mm"][0].as_f64().unwrap(),
            l["print_size_mm"][1].as_f64().unwrap(),
        ];
        assert!(w.max(h) <= 250.0 && w.min(h) <= 210.0, "{w} × {h}");
    }
    assert!(dir.join("export/print/layers.3mf").exists());
    assert!(dir.join("export/lego/body.ldr").exists());
}
