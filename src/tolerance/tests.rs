//! Unit tests of the tolerance study.

use super::*;
use crate::scene::preset;

/// A design on the `small` geometry with more pixels and lights (denser ray crossings)
/// whose target is its own shadow, so every change of the shadow is a loss.
fn exact_design() -> (Scene, Vec<LayerGrid>, Vec<f64>) {
    let mut scene = preset("small").unwrap();
    scene.screen.pixels = [128, 128];
    if let Lights::Grid(g) = &mut scene.lights {
        g.count = [16, 16];
    }
    let scene = Scene::new(scene).unwrap();
    let layers = crate::testkit::random_layers_with(&mut crate::rng::Rng::new(11), &scene, 0.3);
    let target = Renderer::new(&scene).physical(&layers).brightness();
    (scene, layers, target)
}

#[test]
fn sideways_moves_of_an_exact_design_lose_and_the_table_is_complete() {
    let (scene, layers, target) = exact_design();
    let t = tolerance(&scene, &layers, &target, &ToleranceOptions::default());
    assert_eq!(t.nominal_psnr_db, 99.0);
    assert_eq!(t.displaced.len(), 6 * scene.layers.len() + 4);
    // Half a millimetre sideways moves every crossing of a ~10 mm cell grid, and a 1 mm
    // panel shift moves them by z/1200 mm: thousands of rays change cell, the shadow must
    // change. (A height change moves crossings by only (light − pixel)·Δz/z_light, a few
    // hundredths of a millimetre; on a coarse lattice it may move none.)
    for r in t.displaced.iter().filter(|r| r.axis != Axis::Z) {
        assert!(r.psnr_db.expect("every move fits") < 60.0, "{r:?}");
        assert!(r.change_db.unwrap() < -39.0, "{r:?}");
    }
    assert_eq!(t.ranking.len(), 2 * scene.layers.len() + 1);
    assert!(
        t.ranking
            .windows(2)
            .all(|w| w[0].worst_change_db <= w[1].worst_change_db)
    );
}

#[test]
fn an_open_layer_with_open_outside_is_insensitive() {
    let (mut scene, mut layers, _) = exact_design();
    scene.outside = crate::scene::Outside::Open;
    let scene = Scene::new(scene).unwrap();
    layers[1] = LayerGrid::open_for(&scene.layers[1]);
    let target = Renderer::new(&scene).physical(&layers).brightness();
    let t = tolerance(&scene, &layers, &target, &ToleranceOptions::default());
    for r in &t.displaced {
        if r.part == Part::Layer(1) {
            assert_eq!(r.change_db, Some(0.0), "{r:?}");
        } else if r.axis != Axis::Z {
            assert!(r.change_db.unwrap() < 0.0, "{r:?}");
        }
    }
    let pos = |part: Part, what: &str| {
        t.ranking
            .iter()
            .position(|s| s.part == part && s.what == what)
            .unwrap()
    };
    for what in ["height", "sideways"] {
        assert_eq!(t.ranking[pos(Part::Layer(1), what)].worst_change_db, 0.0);
        for other in [Part::Layer(0), Part::Layer(2), Part::Lights] {
            assert!(pos(other, "sideways") < pos(Part::Layer(1), what));
        }
    }
}

#[test]
fn figures_equal_a_render_of_the_moved_scene() {
    let (scene, layers, target) = exact_design();
    let opts = ToleranceOptions {
        layer_mm: 0.7,
        panel_mm: 2.5,
    };
    let t = tolerance(&scene, &layers, &target, &opts);
    // Layer 1 moved +0.7 mm along y, rendered by hand.
    let mut s = scene.clone();
    s.layers[1].center[1] += 0.7;
    let img = Renderer::new(&s).physical(&layers).brightness();
    let r = t
        .displaced
        .iter()
        .find(|r| r.part == Part::Layer(1) && r.axis == Axis::Y && r.offset_mm > 0.0)
        .unwrap();
    assert_eq!(r.psnr_db, Some(metrics::psnr(&img, &target)));
    // The panel moved −2.5 mm along x.
    let mut s = scene.clone();
    if let Lights::Grid(g) = &mut s.lights {
        g.center[0] -= 2.5;
    }
    let img = Renderer::new(&s).physical(&layers).brightness();
    let r = t
        .displaced
        .iter()
        .find(|r| r.part == Part::Lights && r.axis == Axis::X && r.offset_mm < 0.0)
        .unwrap();
    assert_eq!(r.psnr_db, Some(metrics::psnr(&img, &target)));
    assert_eq!(r.mean_brightness, Some(mean(&img)));
}

#[test]
fn a_move_into_the_screen_is_noted_not_rendered() {
    let (mut scene, layers, target) = exact_design();
    scene.layers[2].z = 0.3;
    let scene = Scene::new(scene).unwrap();
    let t = tolerance(&scene, &layers, &target, &ToleranceOptions::default());
    let r = t
        .displaced
        .iter()
        .find(|r| r.part == Part::Layer(2) && r.axis == Axis::Z && r.offset_mm < 0.0)
        .unwrap();
    assert_eq!(r.psnr_db, None);
    assert!(r.note.as_deref().unwrap().contains("layers[2].z"), "{r:?}");
}

#[test]
fn a_two_lighting_design_gets_a_figure_per_lighting_equal_to_its_render() {
    // lego-lamp-halves at a quarter of its pixels, the targets its own two shadows: every
    // move that changes a lighting's shadow is a loss for that lighting.
    let mut scene = preset("lego-lamp-halves").unwrap();
    scene.screen.pixels = [48, 48];
    let scene = Scene::new(scene).unwrap();
    let layers = crate::testkit::random_layers_with(&mut crate::rng::Rng::new(4), &scene, 0.4);
    let blank = vec![Picture::gray(vec![0.0; scene.pixel_count()]); 2];
    let state = Lightings::new(&scene, layers.clone(), &blank, None);
    let targets: Vec<Picture> = (0..2)
        .map(|l| Picture {
            channels: state.image(l),
        })
        .collect();
    let t = tolerance_lightings(&scene, &layers, &targets, &ToleranceOptions::default());
    assert_eq!(t.nominal_psnr_db, vec![99.0, 99.0]);
    assert_eq!(t.displaced.len(), 6 * scene.layers.len() + 4);
    for r in t.displaced.iter().filter(|r| r.note.is_none()) {
        assert_eq!(r.change_db.len(), 2, "{r:?}");
    }
    // The panel 1 mm along x, rendered by hand: lighting 1's figure.
    let mut s = scene.clone();
    if let Lights::Grid(g) = &mut s.lights {
        g.center[0] += 1.0;
    }
    let moved = Lightings::new(&Scene::new(s).unwrap(), layers.clone(), &targets, None);
    let want = metrics::psnr(&moved.image(1)[0], &targets[1].channels[0]);
    let r = t
        .displaced
        .iter()
        .find(|r| r.part == Part::Lights && r.axis == Axis::X && r.offset_mm > 0.0)
        .unwrap();
    assert_eq!(r.psnr_db[1], want);
    assert!(r.change_db.iter().all(|c| *c < -10.0), "{r:?}");
    let table = t.table();
    assert!(
        table.contains("L1 change") && table.contains("LED panel"),
        "{table}"
    );
}
