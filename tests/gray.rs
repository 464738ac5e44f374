//! Gray layers: the render of mixed stacks against the ray-by-ray reference, the exact gradient
//! against finite differences, and gray designs through a folder.

use softshadow::design::{Design, read_design};
use softshadow::grid::{GrayGrid, LayerKind, transmittance};
use softshadow::render::gray::{GrayModel, stack_transmittances, tau_min};
use softshadow::render::{Renderer, reference};
use softshadow::scene::{Build, Scene};
use softshadow::{LayerGrid, rng::Rng};
mod common;

use common::{Bounds, random_layers, same};

/// A random scene whose build is film or none (the builds that hold gray layers), half of
/// them with a random light model (emitter or point, any profile, falloff or not).
fn film_scene(rng: &mut Rng) -> Scene {
    const BOUNDS: Bounds = Bounds {
        cells: 30,
        points: 60,
        grid: [40, 10],
        pixels: 20,
    };
    let points = rng.chance(0.4);
    let scene = common::random_scene(rng, points, &BOUNDS);
    let s = loop {
        let s = common::random_build(rng, &scene);
        if !matches!(s.build, Some(Build::Printed(_))) {
            break s;
        }
    };
    if rng.chance(0.5) {
        common::random_light_model(rng, &s)
    } else {
        s
    }
}

/// Random gray levels for some layers (at least one), the rest binary.
fn random_gray(rng: &mut Rng, layers: &[LayerGrid]) -> Vec<Option<GrayGrid>> {
    let forced = rng.below(layers.len());
    layers
        .iter()
        .enumerate()
        .map(|(k, g)| {
            (k == forced || rng.chance(0.5)).then(|| GrayGrid {
                cols: g.cols,
                rows: g.rows,
                level: (0..g.cols * g.rows)
                    .map(|_| match rng.below(4) {
                        0 => 0,
                        1 => 255,
                        _ => rng.below(256) as u8,
                    })
                    .collect(),
            })
        })
        .collect()
}

/// Mixed stacks render through the grid path and the point path exactly as the ray-by-ray
/// reference says, film and ideal, housing open or blocked, ideal lights or a light model
/// (weighted rays, the same divisor); the ideal image of a film scene is the same layers at
/// τ = 0; the cumulative images end with the physical one.
#[test]
fn mixed_stacks_render_as_the_reference() {
    common::for_seeds(3_000, |seed, rng| {
        let scene = film_scene(rng);
        let layers = random_layers(rng, &scene);
        let gray = random_gray(rng, &layers);
        let tau = tau_min(&scene);
        let trans = stack_transmittances(&layers, &gray, tau);
        let want = reference::gray(&scene, &trans);
        let fast = Renderer::new(&scene).physical_mixed(&layers, &gray);
        let point = Renderer::new_point_path(&scene).physical_mixed(&layers, &gray);
        same(&fast.lit, &want, &format!("grid path, seed {seed}"));
        same(&point.lit, &want, &format!("point path, seed {seed}"));
        let scale = reference::scale(&scene);
        assert!(
            (fast.scale - scale).abs() <= 1e-9 * scale,
            "scale, seed {seed}: {} vs {scale}",
            fast.scale
        );
        assert!((point.scale - scale).abs() <= 1e-9 * scale);
        let mut ideal_scene = scene.clone();
        ideal_scene.build = None;
        let ideal_want = reference::gray(&ideal_scene, &stack_transmittances(&layers, &gray, 0.0));
        same(
            &Renderer::new(&scene).ideal_mixed(&layers, &gray).lit,
            &ideal_want,
            &format!("ideal, seed {seed}"),
        );
        let cumulative = Renderer::new(&scene).cumulative_mixed(&layers, &gray);
        assert_eq!(cumulative.last(), Some(&fast), "cumulative, seed {seed}");
        Ok(())
    });
}

/// A binary stack through the gray kernel is the binary engine's image; with no gray layer
/// `physical_mixed` is `physical` bit for bit.
#[test]
fn binary_layers_in_gray_render_as_binary() {
    common::for_seeds(2_000, |seed, rng| {
        let scene = film_scene(rng);
        let layers = random_layers(rng, &scene);
        let r = Renderer::new(&scene);
        let binary = r.physical(&layers);
        assert_eq!(r.physical_mixed(&layers, &[]), binary);
        let as_gray: Vec<Option<GrayGrid>> = layers
            .iter()
            .map(|g| Some(GrayGrid::from_binary(g)))
            .collect();
        same(
            &r.physical_mixed(&layers, &as_gray).lit,
            &binary.lit,
            &format!("seed {seed}"),
        );
        Ok(())
    });
}

/// The gradient of the weighted squared error is the derivative: central differences agree.
#[test]
fn gradient_matches_finite_differences() {
    for seed in 0..6u64 {
        let mut rng = Rng::new(seed);
        let scene = film_scene(&mut rng);
        let r = Renderer::new(&scene);
        let model = GrayModel::new(r.tables());
        let tau = model.tau();
        let mut trans: Vec<Vec<f64>> = (0..scene.layers.len())
            .map(|k| {
                (0..model.cells(k))
                    .map(|_| tau + (1.0 - tau) * rng.next_f64())
                    .collect()
            })
            .collect();
        let n = scene.pixel_count();
        let target: Vec<f64> = (0..n).map(|_| rng.next_f64()).collect();
        let weight: Vec<f64> = (0..n).map(|_| 0.5 + rng.next_f64()).collect();
        let energy = |t: &[Vec<f64>]| {
            let refs: Vec<&[f64]> = t.iter().map(Vec::as_slice).collect();
            let eg = model.energy_gradient(&refs, &target, &weight);
            (eg.energy, eg.grad)
        };
        let (e0, grad) = energy(&trans);
        let lit: Vec<f64> = {
            let refs: Vec<&[f64]> = trans.iter().map(Vec::as_slice).collect();
            model.image(&refs, &(0..scene.layers.len()).collect::<Vec<_>>())
        };
        let l = model.scale();
        let direct: f64 = lit
            .iter()
            .zip(&target)
            .zip(&weight)
            .map(|((v, t), w)| w * (v / l - t).powi(2))
            .sum();
        assert!(
            (e0 - direct).abs() <= 1e-9 * (1.0 + direct),
            "energy, seed {seed}"
        );
        for _ in 0..8 {
            let k = rng.below(scene.layers.len());
            let c = rng.below(model.cells(k));
            let h = 1e-5;
            let keep = trans[k][c];
            trans[k][c] = keep + h;
            let up = energy(&trans).0;
            trans[k][c] = keep - h;
            let down = energy(&trans).0;
            trans[k][c] = keep;
            let fd = (up - down) / (2.0 * h);
            assert!(
                (fd - grad[k][c]).abs() <= 1e-5 * (1.0 + fd.abs()),
                "seed {seed}, layer {k} cell {c}: {fd} vs {}",
                grad[k][c]
            );
        }
    }
}

/// The gray optimiser gives the same levels on one thread and on two from each start: flat
/// (coarse to fine, what `Start::Auto` takes on scenes of many rays) and the binary design;
/// `Start::Auto` takes the binary start on a scene as small as `small`; both starts reach
/// their finest level and end it below where it began.
#[test]
fn gray_optimiser_is_the_same_on_any_thread_count() {
    use softshadow::optimize::gray;
    use softshadow::testkit::{control, open_problem};
    let mut s = softshadow::scene::preset("small").unwrap();
    s.build = Some(Build::Film(softshadow::scene::Film::new(0.1, 0.05)));
    let scene = Scene::new(s).unwrap();
    let mut rng = Rng::new(5);
    let [nx, ny] = scene.screen.pixels;
    // A ramp with some noise: detail for every level of the pyramid.
    let target: Vec<f64> = (0..nx * ny)
        .map(|p| 0.2 + 0.6 * (p % nx) as f64 / nx as f64 + 0.1 * rng.next_f64())
        .collect();
    let problem = open_problem(&scene, target);
    let control = control(2, None);
    let run = |start: gray::Start, threads: usize| {
        let options = gray::GrayOptions {
            start,
            ..gray::GrayOptions::default()
        };
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| gray::optimize(&problem, &options, &control, &mut |_| {}))
    };
    let mut binary = None;
    for start in [gray::Start::Flat, gray::Start::Binary] {
        let (a, b) = (run(start, 1), run(start, 2));
        assert_eq!(
            a.gray, b.gray,
            "{start:?}: levels differ on 1 and 2 threads"
        );
        let h = &a.outcome.history;
        let from = a.finest_from.expect("the finest level is reached");
        assert!(
            h.last().unwrap().energy < h[from].energy,
            "{start:?}: the finest level did not descend"
        );
        if start == gray::Start::Binary {
            binary = Some(a.gray);
        }
    }
    assert_eq!(
        run(gray::Start::Auto, 2).gray,
        binary.unwrap(),
        "Start::Auto takes the binary start on a small scene"
    );
}

/// The gray optimiser's history (what `convergence.csv` holds) is one row per iteration,
/// whatever the clock: the same with the progress shown at every step and never, but for the
/// seconds (audit7: two `run --layers gray` of one scene wrote different rows).
#[test]
fn gray_history_does_not_depend_on_the_clock() {
    use softshadow::optimize::gray;
    use softshadow::testkit::{control, open_problem};
    let mut s = softshadow::scene::preset("small").unwrap();
    s.build = Some(Build::Film(softshadow::scene::Film::new(0.1, 0.05)));
    let scene = Scene::new(s).unwrap();
    let [nx, ny] = scene.screen.pixels;
    let target: Vec<f64> = (0..nx * ny)
        .map(|p| 0.2 + 0.6 * (p % nx) as f64 / nx as f64)
        .collect();
    let problem = open_problem(&scene, target);
    let control = control(3, None);
    let rows = |interval: f64| {
        let options = gray::GrayOptions {
            start: gray::Start::Flat,
            report_interval: interval,
            ..gray::GrayOptions::default()
        };
        let out = gray::optimize(&problem, &options, &control, &mut |_| {});
        let rows: Vec<_> = out
            .outcome
            .history
            .iter()
            .map(|h| {
                (
                    h.iteration,
                    h.batch,
                    h.energy.to_bits(),
                    h.psnr_db.to_bits(),
                )
            })
            .collect();
        (rows, out.outcome.iterations)
    };
    let (every, iterations) = rows(0.0);
    let (never, _) = rows(f64::INFINITY);
    assert_eq!(every, never, "the history depends on the progress pacing");
    let logged: std::collections::BTreeSet<usize> = every.iter().map(|r| r.0).collect();
    assert!(
        (1..=iterations).all(|i| logged.contains(&i)),
        "not every one of the {iterations} iterations has a row"
    );
}

/// A design with a gray layer is written as version 3 with its kinds and levels, reads back
/// the same and renders the same; a binary design stays version 2; a gray layer in a printed
/// scene is refused.
#[test]
fn gray_designs_round_trip() {
    let scene = softshadow::scene::preset("lego-lamp-film").unwrap();
    let mut rng = Rng::new(5);
    let layers = random_layers(&mut rng, &scene);
    let mut d = Design::binary(
        scene.clone(),
        layers.clone(),
        Some(vec![0.4; scene.pixel_count()]),
    );
    let r = Renderer::new(&scene);
    let tmp = tempfile::tempdir().unwrap();
    d.to_files(&r).commit(tmp.path()).unwrap();
    let text = std::fs::read_to_string(tmp.path().join("design.json")).unwrap();
    assert!(text.contains("\"softshadow-design/2\"") && !text.contains("layer_kinds"));

    let g = GrayGrid {
        cols: layers[1].cols,
        rows: layers[1].rows,
        level: (0..layers[1].blocker.len())
            .map(|i| (i * 7 % 256) as u8)
            .collect(),
    };
    d.set_gray(1, g.clone());
    assert_eq!(d.layers[1], g.threshold());
    d.to_files(&r).commit(tmp.path()).unwrap();
    let text = std::fs::read_to_string(tmp.path().join("design.json")).unwrap();
    assert!(text.contains("\"softshadow-design/3\""), "{text}");
    let back = read_design(tmp.path()).unwrap();
    assert_eq!(
        back.kinds(),
        vec![LayerKind::Binary, LayerKind::Gray, LayerKind::Binary]
    );
    assert_eq!(back.gray_layer(1), Some(&g));
    assert_eq!(back.layers, d.layers);
    let m = back.metrics(&r).unwrap();
    assert_eq!(Some(m), d.metrics(&r));
    // What is written is what is rendered: the shadow is the mixed stack's.
    let t = stack_transmittances(&d.layers, &d.gray, tau_min(&scene));
    assert_eq!(t[1][3], transmittance(g.level[3], 0.05));

    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["scene"]["build"] = serde_json::json!({"printed": {"thickness": 1.2, "growth": 0.2}});
    std::fs::write(tmp.path().join("design.json"), value.to_string()).unwrap();
    let e = read_design(tmp.path()).unwrap_err().to_string();
    assert!(e.contains("printed"), "{e}");

    value["scene"]["build"] =
        serde_json::json!({"film": {"thickness": 0.1, "blocker_transmittance": 0.05}});
    value.as_object_mut().unwrap().remove("layer_kinds");
    std::fs::write(tmp.path().join("design.json"), value.to_string()).unwrap();
    let e = read_design(tmp.path()).unwrap_err().to_string();
    assert!(e.contains("layer_kinds"), "{e}");
}

fn cli(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    cli_threads(dir, args, None)
}

/// The CLI with `RAYON_NUM_THREADS` set to `threads` (`None`: as the environment has it).
fn cli_threads(
    dir: &std::path::Path,
    args: &[&str],
    threads: Option<usize>,
) -> std::process::Output {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_softshadow"));
    c.current_dir(dir).args(args);
    if let Some(n) = threads {
        c.env("RAYON_NUM_THREADS", n.to_string());
    }
    c.output().expect("binary runs")
}

fn fixture(name: &str) -> String {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(name)
        .display()
        .to_string()
}

/// One line on stderr naming `needle`, a non-zero exit, no panic.
fn user_error(out: &std::process::Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "expected failure: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains(needle), "{err:?} lacks {needle:?}");
}

/// `optimize --layers gray` on a film scene writes a version-3 design of gray layers whose
/// shadow is their render, the same bytes for the same seed on one thread and on two;
/// postprocess passes it through; `render --design` renders it; a printed scene and `--method
/// paper` are refused with one line and nothing written.
#[test]
fn cli_optimizes_gray_layers_and_refuses_what_cannot_hold_them() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let scene = {
        let mut s = softshadow::scene::preset("small").unwrap();
        s.build = Some(Build::Film(softshadow::scene::Film::new(0.1, 0.05)));
        Scene::new(s).unwrap()
    };
    std::fs::write(
        dir.join("film.json"),
        serde_json::to_string(&scene).unwrap(),
    )
    .unwrap();
    let target = fixture("astronaut.png");
    let args = |out: &'static str| {
        vec![
            "optimize",
            "--scene",
            "film.json",
            "--target",
            &target,
            "--layers",
            "gray",
            "--seed",
            "3",
            "-o",
            out,
        ]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>()
    };
    // One thread and two: the same bytes whatever the thread count.
    for (out, threads) in [("a", 1), ("b", 2)] {
        let a = args(out);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = cli_threads(dir, &a, Some(threads));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    for f in ["layers/00.png", "layers/02.png", "shadow.png"] {
        assert_eq!(
            std::fs::read(dir.join("a").join(f)).unwrap(),
            std::fs::read(dir.join("b").join(f)).unwrap(),
            "{f} differs between two runs of one seed (1 and 2 threads)"
        );
    }
    let d = read_design(&dir.join("a")).unwrap();
    assert_eq!(d.kinds(), vec![LayerKind::Gray; 3]);
    assert!(
        d.gray.iter().flatten().any(|g| !g.is_binary()),
        "some cell is gray"
    );
    assert_eq!(d.provenance["method"], "gray");
    let r = Renderer::new(&d.scene);
    // shadow.png is sRGB-encoded (docs/format.md).
    let shadow: Vec<u8> = r
        .physical_mixed(&d.layers, &d.gray)
        .brightness()
        .iter()
        .map(|&v| softshadow::imageio::level_of(softshadow::colour::Transfer::Srgb, v))
        .collect();
    let (_, _, written) = softshadow::imageio::decode_gray(
        &std::fs::read(dir.join("a/shadow.png")).unwrap(),
        "shadow",
    )
    .unwrap();
    let written: Vec<u8> = written.iter().map(|v| (v * 255.0).round() as u8).collect();
    assert_eq!(written, shadow, "shadow.png is the gray layers' render");

    let o = cli(dir, &["postprocess", "--design", "a", "-o", "p"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let p = read_design(&dir.join("p")).unwrap();
    assert_eq!(p.gray, d.gray, "postprocess passes gray layers through");
    let o = cli(dir, &["render", "--design", "p", "-o", "r.png"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(dir.join("r.png")).unwrap(),
        std::fs::read(dir.join("a/shadow.png")).unwrap()
    );

    // What cannot hold gray layers: a printed scene (optimize and run), the paper method.
    let t = target.as_str();
    let g = ["--layers", "gray", "-o", "c"];
    let refused: [(Vec<&str>, &str); 3] = [
        (
            vec!["optimize", "--preset", "lego-lamp", "--target", t],
            "printed",
        ),
        (
            vec![
                "optimize",
                "--scene",
                "film.json",
                "--target",
                t,
                "--method",
                "paper",
            ],
            "--method paper",
        ),
        (vec!["run", "--preset", "lego-lamp", t], "printed"),
    ];
    for (args, needle) in refused {
        let o = cli(dir, &[args, g.to_vec()].concat());
        user_error(&o, needle);
        assert!(!dir.join("c").exists());
    }
}

/// A gray layer in a scene without a build (whose export writes STL) is refused by `export`
/// with one line, and nothing is written.
#[test]
fn cli_refuses_stl_of_a_gray_layer() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let scene = softshadow::scene::preset("small").unwrap();
    let mut rng = Rng::new(9);
    let layers = random_layers(&mut rng, &scene);
    let mut d = Design::binary(scene.clone(), layers.clone(), None);
    d.set_gray(2, GrayGrid::from_binary(&layers[2]));
    d.to_files(&Renderer::new(&scene))
        .commit(&dir.join("d"))
        .unwrap();
    let o = cli(dir, &["export", "--design", "d", "-o", "e"]);
    user_error(&o, "layer 2 is gray");
    assert!(!dir.join("e").exists());
}
