//! Tests of post-processing: the image-neutral fill, the one-piece guarantee, exact accounting.

use serde_json::Map;

use super::*;
use crate::render::Renderer;
use crate::rng::Rng;
use crate::scene::{Outside, Scene, preset};

/// A smooth target with a bright disk: something an optimiser can approach.
fn target(scene: &Scene) -> Vec<f64> {
    let [w, h] = scene.screen.pixels;
    (0..w * h)
        .map(|p| {
            let (x, y) = ((p % w) as f64 / w as f64, (p / w) as f64 / h as f64);
            let disk = ((x - 0.45).powi(2) + (y - 0.5).powi(2) < 0.06) as u8 as f64;
            (0.2 + 0.3 * x + 0.4 * disk).min(1.0)
        })
        .collect()
}

fn random_layers(scene: &Scene, rng: &mut Rng, p: f64) -> Vec<LayerGrid> {
    crate::testkit::random_layers_with(rng, scene, p)
}

fn design(scene: &Scene, layers: Vec<LayerGrid>, target: Option<Vec<f64>>) -> Design {
    Design {
        gray: Vec::new(),
        scene: scene.clone(),
        layers,
        target,
        provenance: Map::new(),
        extra: Map::new(),
    }
}

/// A quick greedy optimiser (single-cell flips that lower the physical error, random order):
/// gives optimised-looking layers with the speckle the paper's post-processing is for.
fn greedy(scene: &Scene, target: &[f64], passes: usize, seed: u64) -> Vec<LayerGrid> {
    let layers = scene.layers.iter().map(LayerGrid::open_for).collect();
    let mut st = Engine::new(scene, layers, target.to_vec(), None);
    let mut rng = Rng::new(seed);
    let cells: Vec<(usize, usize)> = (0..scene.layers.len())
        .flat_map(|k| (0..scene.layers[k].len()).map(move |i| (k, i)))
        .collect();
    for _ in 0..passes {
        let mut order = cells.clone();
        for n in (1..order.len()).rev() {
            order.swap(n, rng.below(n + 1));
        }
        for (k, i) in order {
            let to = !st.layers()[k].blocker[i];
            if st.delta_to(k, i, to) < 0.0 {
                st.set_cells(k, &[i], to);
            }
        }
    }
    st.into_layers()
}

#[test]
fn filling_indecisive_cells_keeps_the_image_pixel_for_pixel() {
    arbtest::arbtest(|u| {
        let seed: u64 = u.arbitrary()?;
        let mut rng = Rng::new(seed);
        let mut scene = preset("small").unwrap();
        if rng.chance(0.3) {
            scene.outside = Outside::Open;
        }
        let density = 0.2 + 0.7 * rng.next_f64();
        let layers = random_layers(&scene, &mut rng, density);
        let r = Renderer::new(&scene);
        let before = r.physical(&layers);
        let mut st = Engine::new(&scene, layers.clone(), vec![0.5; scene.pixel_count()], None);
        let order = scene.layers_top_down();
        for n in 0..order.len() {
            fill_indecisive(&mut st, order[n], &order[..n]);
        }
        assert_eq!(r.physical(st.layers()), before);
        assert_eq!(st.lit(), before.lit.as_slice());
        Ok(())
    })
    .budget_ms(1500);
}

#[test]
fn indecisive_cells_exist_and_are_found() {
    // A solid top layer hides everything below it, so every lower portal is indecisive.
    let scene = preset("small").unwrap();
    let order = scene.layers_top_down();
    let mut rng = Rng::new(4);
    let mut layers = random_layers(&scene, &mut rng, 0.3);
    layers[order[0]].blocker.fill(true);
    let mut st = Engine::new(&scene, layers.clone(), vec![0.5; scene.pixel_count()], None);
    for n in 0..order.len() {
        let k = order[n];
        let filled = fill_indecisive(&mut st, k, &order[..n]);
        assert!(
            st.layers()[k].blocker.iter().all(|&b| b),
            "layer {k} not filled"
        );
        assert_eq!(filled, layers[k].blocker.len() - layers[k].blocker_count());
    }
}

#[test]
fn cells_no_ray_reaches_are_filled() {
    // A top layer much wider than the cone of rays: its outer ring meets no ray at all.
    let mut scene = preset("small").unwrap();
    let top = scene.layers_top_down()[0];
    scene.layers[top].size = [600.0, 600.0];
    let scene = Scene::new(scene).unwrap();
    let layers: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
    let mut st = Engine::new(&scene, layers, vec![0.5; scene.pixel_count()], None);
    let filled = fill_indecisive(&mut st, top, &[]);
    let g = &st.layers()[top];
    assert!(filled > 0);
    assert!(g.get(0, 0) && g.get(31, 31) && g.get(0, 16));
    assert!(!g.get(16, 16));
}

#[test]
fn a_lit_cell_is_not_indecisive() {
    let scene = preset("small").unwrap();
    let layers: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
    let mut st = Engine::new(&scene, layers, vec![0.5; scene.pixel_count()], None);
    let order = scene.layers_top_down();
    let centre = 16 * 32 + 16;
    for n in 0..order.len() {
        fill_indecisive(&mut st, order[n], &order[..n]);
        assert!(!st.layers()[order[n]].blocker[centre]);
    }
}

#[test]
fn every_layer_ends_as_one_piece_on_random_layers() {
    arbtest::arbtest(|u| {
        let seed: u64 = u.arbitrary()?;
        let mut rng = Rng::new(seed);
        let scene = preset("small").unwrap();
        let density = 0.05 + 0.6 * rng.next_f64();
        let layers = random_layers(&scene, &mut rng, density);
        let t = if rng.chance(0.7) {
            Some(target(&scene))
        } else {
            None
        };
        let d = design(&scene, layers, t);
        let opts = PostOptions {
            frame_width: 1 + rng.below(3),
            epsilon: DEFAULT_EPSILON,
            polish_passes: rng.below(3),
        };
        let (out, rep) = postprocess(&d, &opts).unwrap();
        for (k, g) in out.layers.iter().enumerate() {
            assert!(is_one_piece(g), "layer {k} floats pieces (seed {seed})");
        }
        check_accounting(&d, &out, &rep);
        Ok(())
    })
    .budget_ms(2500);
}

/// The report's qualities equal a fresh render, and the energy changes add up exactly.
fn check_accounting(input: &Design, out: &Design, rep: &PostReport) {
    let scene = &input.scene;
    let r = Renderer::new(scene);
    let [w, h] = scene.screen.pixels;
    let t = match &input.target {
        Some(t) => t.clone(),
        None => r.physical(&input.layers).brightness(),
    };
    let before = Metrics::compare(&r.physical(&input.layers).brightness(), &t, w, h);
    let after = Metrics::compare(&r.physical(&out.layers).brightness(), &t, w, h);
    assert!((rep.before.psnr_db - before.psnr_db).abs() < 1e-9);
    assert!((rep.after.psnr_db - after.psnr_db).abs() < 1e-9);
    assert!((rep.after.ssim - after.ssim).abs() < 1e-9);
    let changes: f64 = rep
        .layers
        .iter()
        .map(|l| {
            l.joined.iter().map(|j| j.delta_e).sum::<f64>()
                + l.removed.iter().map(|r| r.delta_e).sum::<f64>()
        })
        .sum::<f64>()
        + rep.polish.delta_e;
    assert!(
        (after.energy - before.energy - changes).abs() < 1e-9 * (1.0 + before.energy),
        "energy {} → {}, reported changes {changes}",
        before.energy,
        after.energy
    );
    for l in &rep.layers {
        assert!(l.joined.iter().all(|j| j.delta_e <= j.remove_delta_e));
        assert!(l.removed.iter().all(|r| r.delta_e < r.join_delta_e));
        assert_eq!(
            l.floating_components,
            l.joined.len() + l.removed.len() + l.merged_by_other_paths
        );
    }
}

#[test]
fn optimised_design_of_small_stays_close_and_becomes_one_piece() {
    let scene = preset("small").unwrap();
    let t = target(&scene);
    let layers = greedy(&scene, &t, 3, 1);
    let d = design(&scene, layers, Some(t));
    let floating: usize = d.layers.iter().map(floating_pieces).sum();
    assert!(
        floating > 5,
        "the greedy design should have floating pieces ({floating})"
    );
    let (out, rep) = postprocess(&d, &PostOptions::default()).unwrap();
    assert!(out.layers.iter().all(is_one_piece));
    check_accounting(&d, &out, &rep);
    let loss = rep.before.psnr_db - rep.after.psnr_db;
    eprintln!(
        "small, greedy design: {:.2} dB -> {:.2} dB",
        rep.before.psnr_db, rep.after.psnr_db
    );
    assert!(loss < 0.5, "post-processing cost {loss:.3} dB");
    assert!(out.provenance.contains_key("postprocess"));
    assert_eq!(out.extra["frame"]["width_cells"], 2);
}

#[test]
fn a_design_without_target_is_kept_close_to_its_own_shadow() {
    let scene = preset("small").unwrap();
    let layers = greedy(&scene, &target(&scene), 2, 3);
    let d = design(&scene, layers, None);
    let (out, rep) = postprocess(&d, &PostOptions::default()).unwrap();
    assert_eq!(rep.target, "shadow before post-processing");
    assert_eq!(rep.before.psnr_db, 99.0);
    assert!(rep.after.psnr_db > 25.0, "{}", rep.after.psnr_db);
    assert!(out.target.is_none());
    assert!(out.layers.iter().all(is_one_piece));
}

#[test]
fn an_island_that_matters_is_joined_and_one_that_hurts_is_removed() {
    // The §4.3 decisions alone, without the polish that would go on to thin the bar.
    let paper_only = PostOptions {
        polish_passes: 0,
        ..PostOptions::default()
    };
    let scene = preset("small").unwrap();
    let r = Renderer::new(&scene);
    let bottom = *scene.layers_top_down().last().unwrap();
    let mut layers: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
    // A bar from the border to the middle, with one cell missing: the island beyond the gap.
    for c in 0..=17 {
        layers[bottom].set(c, 16, true);
    }
    // The target is the shadow of the whole bar: closing the gap helps, removing the island
    // hurts, so the island is joined through the gap.
    let t = r.physical(&layers).brightness();
    layers[bottom].set(14, 16, false);
    let d = design(&scene, layers.clone(), Some(t));
    let (out, rep) = postprocess(&d, &paper_only).unwrap();
    let lr = rep.layers.iter().find(|l| l.layer == bottom).unwrap();
    assert_eq!(lr.joined.len(), 1, "{lr:?}");
    assert_eq!(lr.joined[0].path_cells, 1);
    assert!(lr.joined[0].delta_e < 0.0);
    // The gap is closed by one cell next to it (straight or diagonal).
    assert!(out.layers[bottom].get(15, 16));
    assert!(out.layers[bottom].get(17, 16));
    assert!(is_one_piece(&out.layers[bottom]));
    // With an all-bright target the island only hurts: it goes, the bar (main body) stays.
    let d = design(&scene, layers, Some(vec![1.0; scene.pixel_count()]));
    let (out, rep) = postprocess(&d, &paper_only).unwrap();
    let lr = rep.layers.iter().find(|l| l.layer == bottom).unwrap();
    assert_eq!(lr.removed.len(), 1, "{lr:?}");
    assert!(!out.layers[bottom].get(16, 16));
    assert!(out.layers[bottom].get(10, 16));
}

#[test]
fn bad_options_and_inconsistent_designs_are_refused() {
    let scene = preset("small").unwrap();
    let layers: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
    let d = design(&scene, layers.clone(), None);
    for opts in [
        PostOptions {
            frame_width: 0,
            ..PostOptions::default()
        },
        PostOptions {
            epsilon: 0.0,
            ..PostOptions::default()
        },
        PostOptions {
            epsilon: f64::NAN,
            ..PostOptions::default()
        },
    ] {
        assert!(matches!(postprocess(&d, &opts), Err(PostError::Invalid(_))));
    }
    let mut bad = d.clone();
    bad.layers.pop();
    assert!(matches!(
        postprocess(&bad, &PostOptions::default()),
        Err(PostError::Inconsistent(_))
    ));
    let mut bad = d.clone();
    bad.layers[0] = LayerGrid::open(3, 3);
    assert!(matches!(
        postprocess(&bad, &PostOptions::default()),
        Err(PostError::Inconsistent(_))
    ));
    let mut bad = d;
    bad.target = Some(vec![0.5; 7]);
    assert!(matches!(
        postprocess(&bad, &PostOptions::default()),
        Err(PostError::Inconsistent(_))
    ));
}

#[test]
fn post_processing_is_deterministic_and_a_second_run_only_improves() {
    let scene = preset("small").unwrap();
    let t = target(&scene);
    let d = design(&scene, greedy(&scene, &t, 2, 5), Some(t));
    let (a, ra) = postprocess(&d, &PostOptions::default()).unwrap();
    let (b, rb) = postprocess(&d, &PostOptions::default()).unwrap();
    assert_eq!(a.layers, b.layers);
    assert_eq!(ra.layers, rb.layers);
    // A second run has nothing to join; it may only polish further.
    let (c, rc) = postprocess(&a, &PostOptions::default()).unwrap();
    assert!(c.layers.iter().all(is_one_piece));
    assert!(rc.after.energy <= ra.after.energy + 1e-9);
    assert!(rc.layers.iter().all(|l| l.joined.is_empty()));
}

#[test]
fn point_lights_and_open_outside_work_too() {
    let mut scene = preset("small").unwrap();
    let mut pts = Vec::new();
    for b in 0..4 {
        for a in 0..5 {
            pts.push([
                -140.0 + 70.0 * a as f64,
                120.0 - 80.0 * b as f64,
                1100.0 + 30.0 * a as f64,
            ]);
        }
    }
    scene.lights = crate::scene::Lights::Points(pts);
    scene.outside = Outside::Open;
    let scene = Scene::new(scene).unwrap();
    let t = target(&scene);
    let d = design(&scene, greedy(&scene, &t, 2, 8), Some(t));
    let (out, rep) = postprocess(&d, &PostOptions::default()).unwrap();
    assert!(out.layers.iter().all(is_one_piece));
    assert!(
        rep.layers
            .iter()
            .map(|l| l.floating_components)
            .sum::<usize>()
            > 0
    );
    check_accounting(&d, &out, &rep);
}

#[test]
fn optimised_design_of_the_lego_lamp_becomes_one_piece_cheaply() {
    // The lamp's geometry with ideal layers, as this bound was measured on; the same greedy
    // stand-in under the preset's printed build (1.2 mm slabs, 0.2 mm growth) loses 1.10 dB,
    // since every joining path also grows. Its bottom layer as it was then: 184 mm at z = 9.6,
    // whose outer cells lie behind the housing (the preset's is now 176 mm at z = 12.8, sized
    // for a 210 mm print bed, and every one of its cells is reached).
    let mut lamp = preset("lego-lamp").unwrap().ideal().without_light_model();
    lamp.layers[2] = crate::scene::Layer {
        z: 9.6,
        size: [184.0, 184.0],
        cells: [92, 92],
        center: [0.0, 0.0],
    };
    let scene = Scene::new(lamp).unwrap();
    let t = target(&scene);
    let d = design(&scene, greedy(&scene, &t, 3, 2), Some(t));
    let (out, rep) = postprocess(&d, &PostOptions::default()).unwrap();
    assert!(out.layers.iter().all(is_one_piece));
    check_accounting(&d, &out, &rep);
    // This greedy stand-in is far speckier than an optimised design: it loses 0.60 dB with the
    // lego-lamp preset's current layers (a real optimised design of the same preset loses about
    // 0.06 dB, see docs/postprocess.md). The test bounds the loss at 1 dB; the 0.5 dB goal on
    // optimised designs is measured by the commands in docs/benchmarks.md.
    let loss = rep.before.psnr_db - rep.after.psnr_db;
    assert!(loss < 1.0, "post-processing cost {loss:.3} dB");
    // Behind the housing the bottom layer's outer cells are hidden: they are filled.
    let bottom = *rep.order.last().unwrap();
    assert!(
        rep.layers
            .iter()
            .any(|l| l.layer == bottom && l.indecisive_filled > 0)
    );
}

#[test]
fn the_constrained_annealing_keeps_one_piece_and_only_lowers_the_error() {
    let scene = preset("small").unwrap();
    let t = target(&scene);
    let d = design(&scene, greedy(&scene, &t, 3, 7), Some(t.clone()));
    let paper_only = PostOptions {
        polish_passes: 0,
        ..PostOptions::default()
    };
    let (repaired, _) = postprocess(&d, &paper_only).unwrap();
    let mut st = Engine::new(&scene, repaired.layers.clone(), t.clone(), None);
    let before = st.energy();
    let rep = anneal::anneal(&mut st, &scene.layers_top_down(), &|| false);
    assert!(rep.sweeps >= anneal::MIN_SWEEPS, "{rep:?}");
    assert!(rep.delta_e < 0.0, "{rep:?}");
    assert!(st.layers().iter().all(is_one_piece));
    let fresh = Engine::new(&scene, st.layers().to_vec(), t, None);
    assert!((fresh.energy() - st.energy()).abs() < 1e-9 * (1.0 + before));
    assert!((st.energy() - before - rep.delta_e).abs() < 1e-9 * (1.0 + before));
    // The default post-processing runs it after the greedy polish.
    let (_, full) = postprocess(&d, &PostOptions::default()).unwrap();
    assert_eq!(full.polish.anneal_sweeps, rep.sweeps);
}

#[test]
fn out_of_time_every_layers_pieces_go_in_one_update_with_one_figure() {
    // A deadline already past: no piece is searched; every layer's floating pieces are removed
    // together at the end (one update of the engine, also under a printed build, whose update
    // re-counts pixels rather than adding rays), and the steps from the first removal on carry
    // the one figure measured then, which is the fresh render's.
    let mut printed = preset("small").unwrap();
    printed.build = Some(crate::scene::Build::Printed(crate::scene::Printed {
        thickness: 1.2,
        growth: 0.2,
    }));
    for scene in [preset("small").unwrap(), printed] {
        let mut rng = Rng::new(11);
        let layers = random_layers(&scene, &mut rng, 0.3);
        let d = design(&scene, layers.clone(), Some(target(&scene)));
        let opts = PostOptions::default();
        let (out, rep) = postprocess_until(&d, &opts, Some(Instant::now())).unwrap();
        assert!(rep.time_limit_reached);
        // Exactly the floating pieces removed, nothing else changed.
        for (k, (g, was)) in out.layers.iter().zip(&layers).enumerate() {
            let mut want = was.clone();
            for c in components(was).iter().filter(|c| !c.touches_border) {
                c.cells.iter().for_each(|&i| want.blocker[i] = false);
            }
            assert_eq!(g, &want, "layer {k}");
            assert!(is_one_piece(g));
            let l = &rep.layers[k];
            assert_eq!(l.removed_unsearched, l.floating_components, "layer {k}");
            assert_eq!(l.blockers_after, g.blocker_count(), "layer {k}");
        }
        let [w, h] = scene.screen.pixels;
        let fresh = Renderer::new(&scene).physical(&out.layers).brightness();
        let m = Metrics::compare(&fresh, d.target.as_ref().unwrap(), w, h);
        let first = rep
            .steps
            .iter()
            .position(|s| s.deferred)
            .expect("deferred steps");
        assert_eq!(rep.steps[first].step, "connect", "the first removal's step");
        assert!(rep.steps[..first].iter().all(|s| !s.deferred));
        for s in &rep.steps[first..] {
            assert!((s.psnr_db - m.psnr_db).abs() < 1e-9, "{s:?}");
            assert!((s.ssim - m.ssim).abs() < 1e-9 && (s.energy - m.energy).abs() < 1e-6);
        }
        assert!(
            rep.steps.last().is_some_and(|s| !s.deferred),
            "the polish's own figure"
        );
        let json = rep.to_json();
        assert!(json.contains("\"deferred\": true"));
        // Without a deadline nothing is deferred and the key is not written.
        let (_, rep) = postprocess(&d, &opts).unwrap();
        assert!(rep.steps.iter().all(|s| !s.deferred));
        assert!(!rep.to_json().contains("deferred"));
    }
}

/// Under a deadline each layer's search gets its blockers' share of the time left (audit7: on
/// `paper-fig10`, `run --time-limit 20` of a picture whose drawing is one big piece in the
/// bottom layer spent its whole search on the top layer's specks, then removed the drawing
/// unsearched: 10.2 dB optimised, 7.0 dB after post-processing). A clock that ticks once per
/// look makes it exact: the same budget of looks, given as one deadline without shares (as
/// before), removes the big piece; with shares it is joined, and every layer is one piece.
#[test]
fn each_layers_search_gets_its_share_of_the_time_left() {
    let scene = preset("small").unwrap();
    let order = scene.layers_top_down();
    let (top, bottom) = (order[0], order[order.len() - 1]);
    let mut layers: Vec<LayerGrid> = scene.layers.iter().map(LayerGrid::open_for).collect();
    let (cols, rows) = (layers[top].cols, layers[top].rows);
    // Specks near the lights: single blockers on a sparse lattice, each its own piece.
    for r in (4..rows - 4).step_by(4) {
        for c in (4..cols - 4).step_by(4) {
            layers[top].blocker[r * cols + c] = true;
        }
    }
    // The drawing: one 12 × 12 block in the middle of the bottom layer.
    let (bc, br) = (layers[bottom].cols, layers[bottom].rows);
    for r in br / 2 - 6..br / 2 + 6 {
        for c in bc / 2 - 6..bc / 2 + 6 {
            layers[bottom].blocker[r * bc + c] = true;
        }
    }
    let target = Renderer::new(&scene).physical(&layers).brightness();
    let opts = PostOptions::default();
    let run = |budget: u64, shares: bool| {
        let mut st = Engine::new(&scene, layers.clone(), target.clone(), None);
        let looks = std::cell::Cell::new(0u64);
        let late = || {
            looks.set(looks.get() + 1);
            looks.get() >= budget
        };
        let left = || shares.then(|| budget.saturating_sub(looks.get()) as f64);
        let staged = stages(&mut st, &scene, &opts, &late, &left);
        assert!(st.layers().iter().all(is_one_piece));
        staged
    };
    let bottom_of = |staged: &Staged| {
        let r = staged.1.iter().find(|r| r.layer == bottom);
        r.expect("the bottom layer's report").clone()
    };
    // 1000 to 8000 looks show it (16 000 are enough for every speck's search too).
    let budget = 2000;
    let before = bottom_of(&run(budget, false));
    assert_eq!(
        (before.joined.len(), before.removed_unsearched),
        (0, 1),
        "one deadline: the specks' searches spend it and the block goes unsearched: {before:?}"
    );
    let staged = run(budget, true);
    let after = bottom_of(&staged);
    assert_eq!(
        (after.joined.len(), after.removed_unsearched),
        (1, 0),
        "with shares the block is searched and joined: {after:?}"
    );
    // The specks whose layer spent its share went unsearched before the deadline itself: the
    // report still says the time limit cut the search.
    assert!(staged.1.iter().any(|r| r.removed_unsearched > 0));
    let report = PostReport::of(&opts, "target", order.clone(), staged, 0.0, false);
    assert!(report.time_limit_reached);
}
