//! Unit tests of the run: its out-of-time paths, the finish estimate and the engine's render.

use super::*;
use crate::scene::preset;
use std::time::Instant;

/// The scales of `scripts/time_limits.sh` (and two film presets), as scenes.
fn scales() -> Vec<(&'static str, crate::scene::Scene)> {
    let mut x2 = preset("paper-fig10").unwrap();
    x2.screen.pixels = x2.screen.pixels.map(|v| 2 * v);
    for l in &mut x2.layers {
        l.cells = l.cells.map(|v| 2 * v);
    }
    let mut out: Vec<_> = [
        "small",
        "lego-lamp",
        "paper-fig10",
        "paper-fig10-film",
        "lego-lamp-film",
    ]
    .into_iter()
    .map(|n| (n, preset(n).unwrap()))
    .collect();
    out.push(("fig10x2", crate::scene::Scene::new(x2).unwrap()));
    out.push(("points", crate::testkit::points_scene()));
    out
}

fn small_problem() -> Problem {
    let scene = preset("small").unwrap();
    let [w, h] = scene.screen.pixels;
    let gray: Vec<u8> = (0..w * h).map(|p| (p % w * 255 / w) as u8).collect();
    let png = crate::imageio::encode_gray_png(w, h, &gray);
    crate::pipeline::ProblemBuilder::new(scene, &png, "gradient", crate::colour::Transfer::Srgb)
        .unwrap()
        .build()
}

#[test]
fn a_stopped_run_takes_every_out_of_time_path_and_says_so() {
    // Ctrl-C before the run: no optimiser step, the optimised design's shadow from
    // post-processing's engine (no cumulative images), the floating pieces removed without
    // a search, and the report's tolerance table left out with a line saying why.
    let problem = small_problem();
    let control = Control {
        seed: 1,
        time_limit: None,
        stop: std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true)),
    };
    let done = run(&problem, &RunOptions::default(), &control, &mut |_| {}).unwrap();
    assert!(done.optimized.images.cumulative.is_empty());
    assert!(done.postprocessed.report.time_limit_reached);
    assert!(
        done.postprocessed
            .design
            .layers
            .iter()
            .all(crate::postprocess::is_one_piece)
    );
    let page = String::from_utf8(done.files.get("report.html").unwrap().to_vec()).unwrap();
    assert!(
        page.contains("not measured"),
        "the page says the table was left out"
    );
    // Not stopped, no limit: the table is there.
    let control = Control {
        stop: Default::default(),
        ..control
    };
    let done = run(&problem, &RunOptions::default(), &control, &mut |_| {}).unwrap();
    let page = String::from_utf8(done.files.get("report.html").unwrap().to_vec()).unwrap();
    assert!(!page.contains("not measured") && page.contains("Build tolerances"));
    assert!(!done.postprocessed.report.time_limit_reached);
}

#[test]
fn a_limit_below_the_fixed_part_warns_and_starts_no_optimiser() {
    // The export, report and commit are reserved before the optimiser: a limit they use up
    // alone (small's estimate is about 0.3 s) is announced up front with the figure, and
    // no optimiser step starts.
    let problem = small_problem();
    let f = finish_seconds(&problem.scene);
    let control = Control {
        seed: 1,
        time_limit: Some(std::time::Duration::from_secs_f64(
            0.5 * (f.export + f.report),
        )),
        stop: Default::default(),
    };
    let mut warned = Vec::new();
    let done = run(&problem, &RunOptions::default(), &control, &mut |p| {
        if let Progress::Warning(w) = p {
            warned.push(w.to_string());
        }
    })
    .unwrap();
    assert_eq!(warned.len(), 1, "{warned:?}");
    assert!(warned[0].contains("fixed part"), "{}", warned[0]);
    assert_eq!(done.optimized.provenance.iterations, 0);
    assert!(done.optimized.design.layers == problem.init);
    // A limit far above the fixed part: no warning.
    let control = Control {
        time_limit: Some(std::time::Duration::from_secs(100)),
        ..control
    };
    let mut warned = false;
    run(&problem, &RunOptions::default(), &control, &mut |p| {
        warned |= matches!(p, Progress::Warning(_))
    })
    .unwrap();
    assert!(!warned);
}

#[test]
#[ignore = "prints the figures `estimate::finish_seconds` is fitted to; run by hand"]
fn calibrate_finish_seconds() {
    let horse = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/horse.png")).unwrap();
    let best = |f: &mut dyn FnMut()| {
        (0..3)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    for (name, scene) in scales() {
        let problem = crate::pipeline::ProblemBuilder::new(
            scene.clone(),
            &horse,
            "horse",
            crate::colour::Transfer::Srgb,
        )
        .unwrap()
        .build();
        let control = Control {
            seed: 1,
            time_limit: Some(std::time::Duration::from_secs_f64(0.5)),
            stop: Default::default(),
        };
        let options = RunOptions::default();
        let done = run(&problem, &options, &control, &mut |_| {}).unwrap();
        let post = &done.postprocessed;
        let mut exported = None;
        let export = best(&mut || {
            exported = Some(export_with(&post.design, &options.export, Some(&post.shadow)).unwrap())
        });
        let exported = exported.unwrap();
        let report = best(&mut || {
            let page = crate::report::html(&report_input_with(
                "t",
                &done.optimized,
                post,
                &exported,
                file_links(&done.files),
                false,
                None,
            ));
            assert!(!page.is_empty());
        });
        let tmp = tempfile::tempdir().unwrap();
        let commit = best(&mut || done.files.commit(&tmp.path().join("r")).unwrap());
        let t = Instant::now();
        let _ = Renderer::new(&scene).physical(&post.design.layers);
        let render = t.elapsed().as_secs_f64();
        let cells: usize = scene.layers.iter().map(|l| l.cells[0] * l.cells[1]).sum();
        let e = finish_seconds(&scene);
        println!(
            "{name}: cells {cells} pixels {} export {export:.3} report {report:.3} commit {commit:.3} \
             render {render:.3} | estimate export {:.3} report+commit {:.3}",
            scene.pixel_count(),
            e.export,
            e.report
        );
    }
}

#[test]
fn the_engine_of_a_design_gives_its_render_bit_for_bit() {
    // A run out of time takes the optimised design's shadow from post-processing's engine
    // instead of a render: the same tables and kernel, so the same bytes, on every build
    // model and both paths (grid lights; the points path of `small` with points).
    let mut points = preset("small").unwrap();
    points.lights = crate::scene::Lights::Points(points.light_positions());
    for scene in [
        preset("small").unwrap(),
        preset("lego-lamp").unwrap(),
        preset("paper-fig10-film").unwrap(),
        points,
    ] {
        let mut rng = crate::rng::Rng::new(3);
        let layers = crate::testkit::random_layers(&mut rng, &scene);
        let target = vec![0.5; scene.pixel_count()];
        let engine = Engine::new(&scene, layers.clone(), target, None);
        let shadow = Renderer::new(&scene).physical(&layers);
        assert_eq!(engine.lit(), &shadow.lit[..]);
        assert_eq!(engine.scale(), shadow.scale);
        // The report's vignette map, too (lego-lamp has a light model).
        assert_eq!(engine.brightest(), Renderer::new(&scene).brightest().lit);
    }
}
