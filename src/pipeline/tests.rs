//! Tests of the pipeline: the typed results agree with the files written from them.

use std::time::Duration;

use serde_json::Value;

use super::*;
use crate::optimize::paper::{Accept, PaperOptions, Weighting};
use crate::optimize::{Control, Outcome, Problem};
use crate::scene::preset;

/// The `small` preset with a left-to-right gradient target (no file involved).
fn problem() -> Problem {
    let scene = preset("small").unwrap();
    let [w, h] = scene.screen.pixels;
    let gray: Vec<u8> = (0..w * h).map(|p| (p % w * 255 / w) as u8).collect();
    let png = crate::imageio::encode_gray_png(w, h, &gray);
    ProblemBuilder::new(scene, &png, "gradient", crate::colour::Transfer::Gamma(1.0))
        .unwrap()
        .build()
}

/// A limit far above what `small` needs (it converges in a few seconds), so that under a loaded
/// test machine the optimiser still makes its steps: with a limit, post-processing is left half
/// the free time (`POSTPROCESS_SHARE`), and at 5 s a busy machine once got no step at all.
fn control() -> Control {
    Control {
        seed: 1,
        time_limit: Some(Duration::from_secs(30)),
        stop: Default::default(),
    }
}

fn json(bytes: &[u8]) -> Value {
    serde_json::from_slice(bytes).unwrap()
}

#[test]
fn provenance_records_paper_settings_only_for_the_paper_method() {
    let p = problem();
    let outcome = Outcome {
        layers: p.init.clone(),
        history: Vec::new(),
        iterations: 12,
        seconds: 1.23456,
        stopped_early: true,
        proxy: None,
    };
    let paper = PaperOptions {
        accept: Accept::Fractional,
        weighting: Weighting::Energy,
        ..PaperOptions::default()
    };
    let exact = Provenance::of(Method::Exact, &paper, 3, &p, &outcome).to_map();
    let keys: Vec<&str> = exact.keys().map(String::as_str).collect();
    assert_eq!(
        keys,
        [
            "error_space",
            "fixed_layers",
            "gamma",
            "iterations",
            "method",
            "seconds",
            "seed",
            "stopped_early"
        ]
    );
    assert_eq!(
        (&exact["gamma"], &exact["error_space"]),
        (&"srgb".into(), &"linear".into())
    );
    assert_eq!(exact["seconds"], 1.235);
    let by_paper = Provenance::of(Method::Paper, &paper, 3, &p, &outcome).to_map();
    assert_eq!(by_paper["method"], "paper");
    assert_eq!(by_paper["accept"], "fractional");
    assert_eq!(by_paper["weighting"], "energy");
    assert_eq!(by_paper["patience"], 1);
    assert_eq!(by_paper.len(), 13);
    // A run on a sampling proxy records the hand-over; one without has no key.
    let proxied = Outcome {
        proxy: Some(crate::optimize::ProxyRun {
            samples: 2,
            rows: 7,
        }),
        ..outcome
    };
    let with = Provenance::of(Method::Exact, &paper, 3, &p, &proxied).to_map();
    assert_eq!(with["proxy"], serde_json::json!({"samples": 2, "rows": 7}));
    assert_eq!(with.len(), exact.len() + 1);
}

#[test]
fn a_run_lays_out_its_folder_and_reports_from_the_typed_results() {
    let mut stages = Vec::new();
    let mut steps = 0;
    let run = run(
        &problem(),
        &RunOptions::default(),
        &control(),
        &mut |p| match p {
            Progress::Stage { name, .. } => stages.push(name),
            Progress::Step(_) => steps += 1,
            Progress::Warning(w) => panic!("no limit, no warning: {w}"),
        },
    )
    .unwrap();
    assert_eq!(stages, ["optimize", "post-process", "export", "report"]);
    // The log keeps one row per sweep (deterministic); progress is paced by the clock.
    assert!(steps > 0 && !run.optimized.log.steps.is_empty());
    for path in [
        "optimize/design.json",
        "optimize/convergence.csv",
        "optimize/convergence.svg",
        "postprocess/design.json",
        "postprocess/postprocess.json",
        "export/export.json",
        "export/stl/layer-02.stl",
        "report.html",
    ] {
        assert!(run.files.get(path).is_some(), "{path}");
    }
    // design.json is written from the typed provenance and images.
    let design = json(run.files.get("optimize/design.json").unwrap());
    assert_eq!(
        design["provenance"],
        Value::Object(run.optimized.provenance.to_map())
    );
    assert!(design["provenance"].get("accept").is_none());
    let m = run.optimized.images.metrics.unwrap();
    assert_eq!(design["metrics"]["psnr_db"], m.psnr_db);
    assert_eq!(
        run.files.get("optimize/shadow.png").unwrap(),
        run.optimized.images.shadow.bytes
    );
    // export.json is the typed summary, keys sorted, `lego` empty when not snapped.
    let summary = &run.exported.summary;
    let export = json(run.files.get("export/export.json").unwrap());
    assert_eq!(export["lego"], Value::Object(Default::default()));
    assert_eq!(
        export["layers"].as_array().unwrap().len(),
        summary.layers.len()
    );
    let text = String::from_utf8(run.files.get("export/export.json").unwrap().to_vec()).unwrap();
    assert!(text.find("\"coupon\"").unwrap() < text.find("\"format\"").unwrap());
    for l in &summary.layers {
        let stl = run.files.get(&format!("export/{}", l.file)).unwrap();
        assert_eq!(stl.len(), l.bytes);
    }
    // The report's rows come from the same values.
    let links = crate::report::file_links(&run.files);
    let input = report_input(
        "t",
        &run.optimized,
        &run.postprocessed,
        &run.exported,
        links,
    );
    assert_eq!(input.method.as_deref(), Some("exact (effort default)"));
    assert_eq!(
        input.iterations,
        Some(run.optimized.provenance.iterations as u64)
    );
    assert_eq!(input.metrics, run.postprocessed.images.metrics);
    assert_eq!(input.stl.len(), summary.layers.len());
    assert_eq!(input.stl[0].file, "export/stl/layer-00.stl");
    let parts: u64 = input.lego_parts.iter().map(|(_, n)| n).sum();
    let plan = json(run.files.get("export/lego/plan.json").unwrap());
    let planned: u64 = plan["parts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p[1].as_u64().unwrap())
        .sum();
    assert_eq!(parts, planned);
    assert_eq!(input.convergence.len(), run.optimized.log.steps.len());
}

#[test]
fn a_wrong_layer_spec_says_what_is_wrong() {
    assert_eq!(layer_spec("1=a.png", 3), Ok((1, "a.png")));
    for (text, needle) in [
        ("a.png", "expected K=PNG"),
        ("x=a.png", "is not a layer index"),
        (
            "3=a.png",
            "layer 3 does not exist, the scene has 3 layers (0..=2)",
        ),
        ("0=", "the image path is empty"),
    ] {
        let e = layer_spec(text, 3).unwrap_err();
        assert!(e.contains(needle), "{text}: {e}");
    }
}

#[test]
fn a_film_run_lists_the_calibration_page_and_no_stl() {
    let film = super::run_outputs(false);
    let sheets = film
        .iter()
        .find(|(p, _)| p.starts_with("export/sheets.pdf"));
    assert!(sheets.unwrap().1.contains("calibration.pdf"), "{film:?}");
    assert!(!film.iter().any(|(p, _)| p.starts_with("export/stl/")));
    let printed = super::run_outputs(true);
    assert!(
        printed
            .iter()
            .all(|(_, what)| !what.contains("calibration"))
    );
    assert_eq!(printed.len(), 9);
}
