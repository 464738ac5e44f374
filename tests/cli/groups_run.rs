//! Light-group designs through `postprocess` and `run` (issue 13): post-processing on the
//! error of every lighting and channel, a version-4 design out, and a run folder whose report
//! shows every lighting (target, predicted shadow, LED pattern, figures).

use std::path::Path;

use softshadow::design::read_lighting_design;
use softshadow::postprocess::is_one_piece;
use softshadow::scene::{GridSelect, LightGroup, Scene, Select, preset};

use super::{assert_user_error, fixtures, json, ok, run_in};

/// `small` with `groups`, written to `dir/NAME.json`.
fn scene_file(dir: &Path, name: &str, groups: Vec<(&str, [f64; 3], usize, GridSelect)>) -> String {
    let mut s = preset("small").unwrap();
    s.light_groups = groups
        .into_iter()
        .map(|(name, colour, lighting, select)| LightGroup {
            name: name.into(),
            colour,
            lighting,
            select: Select::Grid(select),
        })
        .collect();
    let s = Scene::new(s).unwrap();
    let file = format!("{name}.json");
    std::fs::write(dir.join(&file), s.to_json()).unwrap();
    file
}

fn halves(dir: &Path) -> String {
    scene_file(
        dir,
        "halves",
        vec![
            ("left", [1.0; 3], 0, GridSelect::rect([0, 4], [0, 8])),
            ("right", [1.0; 3], 1, GridSelect::rect([4, 8], [0, 8])),
        ],
    )
}

fn rgb(dir: &Path) -> String {
    let third = |c| GridSelect::strided([3, 1], [c, 0]);
    scene_file(
        dir,
        "rgb",
        vec![
            ("red", [1.0, 0.0, 0.0], 0, third(0)),
            ("green", [0.0, 1.0, 0.0], 0, third(1)),
            ("blue", [0.0, 0.0, 1.0], 0, third(2)),
        ],
    )
}

fn picture(name: &str) -> String {
    fixtures().join(name).to_str().unwrap().to_string()
}

#[test]
fn postprocess_of_two_lightings_makes_one_piece_layers_and_keeps_every_lighting() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = halves(tmp.path());
    let (a, b) = (picture("astronaut.png"), picture("horse.png"));
    let args = [
        "optimize", "--scene", &scene, "--target", &a, "--target", &b, "-o", "d",
    ];
    ok(&run_in(tmp.path(), &args));
    let before = read_lighting_design(&tmp.path().join("d")).unwrap();
    assert!(
        before
            .design
            .layers
            .iter()
            .any(|g| softshadow::postprocess::floating_pieces(g) > 0),
        "the optimised layers have floating pieces to join or remove"
    );
    for out in ["p", "q"] {
        let said = ok(&run_in(
            tmp.path(),
            &["postprocess", "--design", "d", "-o", out],
        ));
        assert!(said.contains("every layer is one piece"), "{said}");
        assert!(
            said.contains("lighting 0: physical PSNR")
                && said.contains("lighting 1: physical PSNR"),
            "{said}"
        );
        assert!(said.contains("(before "), "{said}");
    }
    let p = read_lighting_design(&tmp.path().join("p")).unwrap();
    assert!(p.design.layers.iter().all(is_one_piece));
    assert_eq!(p.targets, before.targets, "the targets pass through");
    let d = json(&tmp.path().join("p/design.json"));
    assert_eq!(d["format"], "softshadow-design/4");
    assert_eq!(d["frame"]["width_cells"], 2);
    assert!(d["provenance"]["postprocess"]["psnr_db_after"].is_number());
    for l in 0..2 {
        let m = &d["lightings"][l]["metrics"];
        assert!(m["psnr_db"][0].as_f64().unwrap() > 8.0, "{m}");
        assert!(m["ssim"].is_number(), "{m}");
    }
    let r = json(&tmp.path().join("p/postprocess.json"));
    // The optimiser's balance weighed the two lightings; post-processing weighs its costs by
    // the same weights, which the design keeps in its provenance.
    assert_eq!(
        r["target"],
        "every lighting's target, every channel, weighted by the optimiser's lighting weights"
    );
    let w = d["provenance"]["lighting_weights"].as_array().unwrap();
    assert_eq!(w.len(), 2);
    assert!(w.iter().all(|v| v.as_f64().unwrap() > 0.0), "{w:?}");
    assert_eq!(
        json(&tmp.path().join("d/design.json"))["provenance"]["lighting_weights"],
        d["provenance"]["lighting_weights"]
    );
    // Deterministic: the same design twice gives the same bytes.
    for f in [
        "layers/00.png",
        "layers/01.png",
        "shadows/00.png",
        "shadows/01.png",
    ] {
        assert_eq!(
            std::fs::read(tmp.path().join("p").join(f)).unwrap(),
            std::fs::read(tmp.path().join("q").join(f)).unwrap(),
            "{f}"
        );
    }
    // The tolerance study gives each lighting's PSNR change per move.
    let out = run_in(tmp.path(), &["tolerance", "--design", "p", "-o", "t.json"]);
    let said = String::from_utf8_lossy(&out.stdout);
    ok(&out);
    assert!(
        said.contains("L0 change") && said.contains("L1 change"),
        "{said}"
    );
    let t = json(&tmp.path().join("t.json"));
    assert_eq!(t["nominal_psnr_db"].as_array().unwrap().len(), 2, "{t}");
    let panel = t["displaced"].as_array().unwrap().last().unwrap();
    assert_eq!(panel["part"], "lights");
    assert_eq!(panel["change_db"].as_array().unwrap().len(), 2, "{panel}");
    // The post-processed design renders as its own shadows say.
    ok(&run_in(
        tmp.path(),
        &["render", "--design", "p", "-o", "r.png"],
    ));
    for l in 0..2 {
        assert_eq!(
            std::fs::read(tmp.path().join(format!("r-{l:02}.png"))).unwrap(),
            std::fs::read(tmp.path().join(format!("p/shadows/{l:02}.png"))).unwrap()
        );
    }
}

#[test]
fn run_on_a_colour_scene_reports_every_channel_and_the_leds() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = rgb(tmp.path());
    let c = picture("astronaut-colour.png");
    let said = ok(&run_in(
        tmp.path(),
        &["run", "--scene", &scene, &c, "-o", "r", "--seed", "3"],
    ));
    assert!(said.contains("lighting 0: physical PSNR R"), "{said}");
    for f in [
        "report.html",
        "optimize/design.json",
        "postprocess/design.json",
        "postprocess/postprocess.json",
        "postprocess/shadows/00.png",
        "export/leds/patterns.json",
        "export/leds/lamp/lamp.ino",
        "export/stl/layer-00.stl",
    ] {
        assert!(tmp.path().join("r").join(f).is_file(), "{f}");
    }
    let page = std::fs::read_to_string(tmp.path().join("r/report.html")).unwrap();
    for needle in [
        "Lighting 0 (red + green + blue)",
        "PSNR R, linear",
        "PSNR B, linear",
        "Mean CIEDE2000",
        "SSIM, linear (mean of R, G, B)",
        "LEDs lit for lighting 0",
        "predicted physical shadow under lighting 0",
        "PSNR lighting 0",
    ] {
        assert!(page.contains(needle), "the report lacks {needle:?}");
    }
    // The figures on the page are the post-processed design's.
    let d = json(&tmp.path().join("r/postprocess/design.json"));
    let g = d["lightings"][0]["metrics"]["psnr_db"][1].as_f64().unwrap();
    assert!(
        page.contains(&format!("{g:.2} dB")),
        "PSNR G {g:.2} on the page"
    );
    let p = read_lighting_design(&tmp.path().join("r/postprocess")).unwrap();
    assert!(p.design.layers.iter().all(is_one_piece));
}

#[test]
fn run_with_two_targets_shows_both_lightings_and_refuses_what_it_does_not_take() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = halves(tmp.path());
    let (a, b) = (picture("astronaut.png"), picture("horse.png"));
    let args = [
        "run", "--scene", &scene, "--target", &a, "--target", &b, "-o", "r",
    ];
    let said = ok(&run_in(tmp.path(), &args));
    assert!(said.contains("lighting 1: physical PSNR"), "{said}");
    let page = std::fs::read_to_string(tmp.path().join("r/report.html")).unwrap();
    assert!(page.contains("Lighting 0 (left)") && page.contains("Lighting 1 (right)"));
    assert!(page.contains("predicted physical shadow under lighting 1"));
    // The lamp section pairs each lighting's pattern with its own shadow.
    assert!(
        page.contains("predicted shadow under left")
            && page.contains("predicted shadow under right")
    );
    let patterns = json(&tmp.path().join("r/export/leds/patterns.json"));
    assert_eq!(patterns["lightings"].as_array().unwrap().len(), 2);
    // The tolerance study with each lighting's loss (no time limit: it is planned for).
    assert!(
        page.contains("Build tolerances") && page.contains("L1 "),
        "no per-lighting tolerance"
    );
    // One shadow per lighting beside the all-lights one; lighting l's is the design's own.
    for l in 0..2 {
        assert_eq!(
            std::fs::read(tmp.path().join(format!("r/export/shadow-L{l}.png"))).unwrap(),
            std::fs::read(tmp.path().join(format!("r/postprocess/shadows/{l:02}.png"))).unwrap(),
            "shadow-L{l}.png"
        );
    }
    assert!(tmp.path().join("r/export/shadow.png").is_file());
    // `postprocess` alone on the run's optimised design reads the same lighting weights from
    // its provenance and gives the run's post-processed layers.
    ok(&run_in(
        tmp.path(),
        &["postprocess", "--design", "r/optimize", "-o", "alone"],
    ));
    for f in ["layers/00.png", "layers/01.png"] {
        assert_eq!(
            std::fs::read(tmp.path().join("alone").join(f)).unwrap(),
            std::fs::read(tmp.path().join("r/postprocess").join(f)).unwrap(),
            "{f}"
        );
    }
    for (args, needle) in [
        (vec!["--method", "paper"], "--method paper"),
        (vec!["--layers", "gray"], "--layers gray"),
    ] {
        let mut all = vec![
            "run", "--scene", &scene, "--target", &a, "--target", &b, "-o", "x",
        ];
        all.extend(args);
        assert_user_error(&run_in(tmp.path(), &all), needle);
    }
    let out = run_in(
        tmp.path(),
        &[
            "run", "--preset", "small", "--target", &a, "--target", &b, "-o", "x",
        ],
    );
    assert_user_error(&out, "one lighting");
    assert!(!tmp.path().join("x").exists());
}
