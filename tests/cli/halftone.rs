//! CLI tests: halftoned film sheets, the calibration page, `--dpi`, `--film-curve`, the render
//! of what is printed, and their bad input (one line each, nothing written).

use std::path::Path;

use softshadow::grid::GrayGrid;
use softshadow::scene::{Build, Film};
use softshadow::{Renderer, testkit};

use crate::{argv, assert_user_error, files_under, ok, run_in};

/// A two-layer film design (the one-page scene on film) whose layer 1 is gray, with a target.
fn gray_film_design(dir: &Path, build: Option<Build>) {
    let mut scene = testkit::one_page_scene();
    scene.build = build;
    let scene = softshadow::Scene::new(scene).unwrap();
    let mut rng = softshadow::rng::Rng::new(5);
    let layers = testkit::random_layers_with(&mut rng, &scene, 0.3);
    let mut d = testkit::design(scene.clone(), layers);
    let l = &scene.layers[1];
    let level = (0..l.len())
        .map(|n| ((n * 37) % 256) as u8)
        .collect::<Vec<u8>>();
    d.set_gray(
        1,
        GrayGrid {
            cols: l.cells[0],
            rows: l.cells[1],
            level,
        },
    );
    let r = Renderer::new(&scene);
    d.target = Some(r.physical_mixed(&d.layers, &d.gray).brightness());
    d.to_files(&r).commit(dir).unwrap();
}

fn film() -> Option<Build> {
    Some(Build::Film(Film::new(0.1, 0.05)))
}

#[test]
fn a_gray_film_layer_prints_as_a_halftone_with_a_calibration_page() {
    let tmp = tempfile::tempdir().unwrap();
    gray_film_design(&tmp.path().join("d"), film());
    ok(&run_in(tmp.path(), &["export", "--design", "d", "-o", "x"]));
    let x = tmp.path().join("x");
    let files = files_under(&x);
    for f in [
        "sheets.pdf",
        "calibration.pdf",
        "calibration.svg",
        "sheets/02.svg",
    ] {
        assert!(files.contains(&f.to_string()), "{f} missing from {files:?}");
    }
    assert!(!files.iter().any(|f| f.ends_with(".stl")), "film: no STL");
    let pdf = std::fs::read(x.join("sheets.pdf")).unwrap();
    let has = |hay: &[u8], s: &str| hay.windows(s.len()).any(|w| w == s.as_bytes());
    assert!(has(&pdf, "/ImageMask true"), "the gray layer's 1-bit image");
    // One image per page of layer 1 (gray); layer 0 is binary (outlines), so its pages have
    // none. With the film frame out to the wall a layer may take more than one page.
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(x.join("sheets.json")).unwrap()).unwrap();
    let pages = manifest["pages"].as_array().unwrap();
    let gray_pages = pages.iter().filter(|p| p["layer"] == 1).count();
    assert!(gray_pages >= 1);
    assert_eq!(
        pdf.windows(10).filter(|w| w == b"/ImageMask").count(),
        gray_pages
    );
    for p in pages {
        let svg = std::fs::read_to_string(x.join(p["svg"].as_str().unwrap())).unwrap();
        let gray = p["layer"] == 1;
        assert_eq!(
            svg.contains("data:image/png;base64,"),
            gray,
            "page {}",
            p["page"]
        );
    }
    let cal = std::fs::read_to_string(x.join("calibration.svg")).unwrap();
    assert!(cal.contains("coverage 0 %") && cal.contains("coverage 100 %"));

    // At 1200 dpi the page's image has twice the dots a side.
    ok(&run_in(
        tmp.path(),
        &["export", "--design", "d", "-o", "y", "--dpi", "1200"],
    ));
    let big = std::fs::read(tmp.path().join("y/sheets.pdf")).unwrap();
    let width = |pdf: &[u8]| -> usize {
        let s = String::from_utf8_lossy(pdf);
        let at = s.find("/ImageMask").unwrap();
        let w = s[..at].rfind("/Width ").unwrap();
        s[w + 7..]
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let (a, b) = (width(&pdf), width(&big));
    assert!(b == 2 * a || b == 2 * a - 1 || b == 2 * a + 1, "{a} vs {b}");
    // export.json records the resolution each export used.
    for (dir, dpi) in [("x", 600), ("y", 1200)] {
        let s: serde_json::Value = serde_json::from_slice(
            &std::fs::read(tmp.path().join(dir).join("export.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(s["options"]["dpi"], dpi, "{dir}");
        assert_eq!(s["options"]["threshold_gray"], serde_json::Value::Null);
    }

    // The render of what is printed: close to the continuous cells.
    let out = ok(&run_in(
        tmp.path(),
        &argv("render --design d --halftone 600 -o p.png", &[]),
    ));
    let get = |k: &str| -> f64 {
        out.lines()
            .find_map(|l| l.strip_prefix(&format!("{k} ")))
            .unwrap_or_else(|| panic!("{k} in {out}"))
            .parse()
            .unwrap()
    };
    assert!((get("psnr_db") - get("cells_psnr_db")).abs() < 0.5, "{out}");
    assert!(tmp.path().join("p.png").is_file());
}

#[test]
fn a_measured_film_curve_is_written_into_the_exported_scene() {
    let tmp = tempfile::tempdir().unwrap();
    gray_film_design(&tmp.path().join("d"), film());
    std::fs::write(
        tmp.path().join("c.csv"),
        "coverage,transmittance\n0,1\n0.5,0.42\n1,0.05\n",
    )
    .unwrap();
    ok(&run_in(
        tmp.path(),
        &argv("export --design d -o x --film-curve c.csv", &[]),
    ));
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("x/export.json")).unwrap()).unwrap();
    assert_eq!(
        s["scene"]["build"]["film"]["tone_curve"],
        serde_json::json!([[0.0, 1.0], [0.5, 0.42], [1.0, 0.05]])
    );
}

/// `--threshold-gray LEVEL` writes the STL of a gray layer's cells below LEVEL as blockers:
/// the same bytes as the binary design of that threshold, and export.json says so.
#[test]
fn a_gray_layer_exports_as_stl_only_thresholded() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    gray_film_design(&t.join("g"), None);
    let d = softshadow::design::read_design(&t.join("g")).unwrap();
    let g = d.gray_layer(1).unwrap().clone();
    for level in [128u8, 40] {
        let mut b = d.clone();
        b.layers[1].blocker = g.level.iter().map(|&l| l < level).collect();
        b.gray = Vec::new();
        let bin = format!("b{level}");
        b.to_files(&Renderer::new(&b.scene))
            .commit(&t.join(&bin))
            .unwrap();
        let out = format!("t{level}");
        let lv = level.to_string();
        ok(&run_in(
            t,
            &[
                "export",
                "--design",
                "g",
                "-o",
                &out,
                "--threshold-gray",
                &lv,
            ],
        ));
        ok(&run_in(
            t,
            &["export", "--design", &bin, "-o", &format!("{bin}x")],
        ));
        let stl = |dir: &str| std::fs::read(t.join(dir).join("stl/layer-01.stl")).unwrap();
        assert_eq!(stl(&out), stl(&format!("{bin}x")), "level {level}");
        let s: serde_json::Value =
            serde_json::from_slice(&std::fs::read(t.join(&out).join("export.json")).unwrap())
                .unwrap();
        assert_eq!(s["options"]["threshold_gray"], level);
    }
    assert_ne!(
        std::fs::read(t.join("t128/stl/layer-01.stl")).unwrap(),
        std::fs::read(t.join("t40/stl/layer-01.stl")).unwrap(),
        "the level matters"
    );
}

/// Each bad input: one line on stderr naming it, and no output folder.
fn refused(dir: &Path, args: &[&str], needle: &str) {
    let out = run_in(dir, args);
    assert_user_error(&out, needle);
    assert!(!dir.join("x").exists(), "{args:?} wrote its output");
}

#[test]
fn bad_halftone_input_is_refused_with_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    gray_film_design(&t.join("d"), film());
    let export = |extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = ["export", "--design", "d", "-o", "x"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let run = |extra: &[&str], needle: &str| {
        let a = export(extra);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        refused(t, &a, needle);
    };
    // Fewer than 8 dots a cell side: 4 mm cells need 51 dpi.
    run(&["--dpi", "40"], "--dpi 51");
    for (name, text, needle) in [
        ("up.csv", "0,1\n0.5,0.3\n0.7,0.4\n1,0.05\n", "not monotone"),
        ("range.csv", "0,1\n0.5,1.3\n1,0.05\n", "out of range"),
        ("dark.csv", "0,1\n1,0.01\n", "blocker_transmittance"),
        ("words.csv", "0,1\nhalf,0.5\n1,0.05\n", "line 2"),
    ] {
        std::fs::write(t.join(name), text).unwrap();
        run(&["--film-curve", name], needle);
    }

    // A gray layer exported as STL slabs.
    gray_film_design(&t.join("g"), None);
    refused(
        t,
        &["export", "--design", "g", "-o", "x"],
        "layer 1 is gray",
    );

    // --threshold-gray where it does nothing or means nothing.
    for (level, needle) in [("0", "--threshold-gray 0"), ("300", "300")] {
        let args = argv("export --design g -o x --threshold-gray {}", &[level]);
        refused(t, &args, needle);
    }
    run(&["--threshold-gray", "128"], "halftoned sheets");
    // `run --dpi` is checked before any work: lego-lamp-film's 2 mm cells need 102 dpi.
    refused(
        t,
        &argv(
            "run --preset lego-lamp-film --layers gray --dpi 40 -o x",
            &[],
        ),
        "--dpi 102",
    );
    // `run --layers gray` on a scene whose export writes STL needs --threshold-gray.
    refused(
        t,
        &["run", "--preset", "small", "--layers", "gray", "-o", "x"],
        "--threshold-gray",
    );

    // `run --threshold-gray` on binary layers is refused before optimising (it took the whole
    // optimisation before): within a few seconds even on a loaded machine.
    let started = std::time::Instant::now();
    refused(
        t,
        &argv("run --preset lego-lamp --threshold-gray 128 -o x", &[]),
        "no gray layer",
    );
    assert!(
        started.elapsed().as_secs_f64() < 20.0,
        "refused only after work"
    );

    // The tolerance study moves binary cells: a design with a gray layer is refused.
    refused(t, &["tolerance", "--design", "d"], "gray film layers");

    // τ_min outside [0, 1) in the design's scene.
    let json = std::fs::read_to_string(t.join("d/design.json")).unwrap();
    for bad in ["1.0", "-0.1"] {
        let b = t.join(format!("b{bad}"));
        std::fs::create_dir_all(&b).unwrap();
        for f in files_under(&t.join("d")) {
            let to = b.join(&f);
            std::fs::create_dir_all(to.parent().unwrap()).unwrap();
            std::fs::copy(t.join("d").join(&f), to).unwrap();
        }
        let edited = json.replace(
            "\"blocker_transmittance\": 0.05",
            &format!("\"blocker_transmittance\": {bad}"),
        );
        assert_ne!(edited, json);
        std::fs::write(b.join("design.json"), edited).unwrap();
        let d = format!("b{bad}");
        refused(
            t,
            &["export", "--design", &d, "-o", "x"],
            "blocker_transmittance",
        );
    }
}
