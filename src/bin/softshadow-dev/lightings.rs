//! The measurements of docs/colour.md: colour shadows against the best gray design, and switched
//! images against the single-image optimum, each side by side on this machine.
//!
//! ```text
//! softshadow-dev lightings colour PRESET PICTURE OUT_DIR
//! softshadow-dev lightings switched A.png B.png OUT_DIR [key=value …]
//! ```
//!
//! `colour`: the colour design (every group's colour, the colour target) and two gray designs
//! optimised on the target's luminance: under the preset's own coloured lights (the lightings
//! optimiser on a gray target: like for like) and, as before, on the same scene with every
//! light white (the default exact optimiser); all viewed under the preset's coloured lights;
//! prints per-channel PSNR, CIEDE2000 mean and CPU seconds, writes the shadows and the target.
//! `switched`: `lego-lamp-halves` with one target per half, against each target's single-image
//! optimum on the same lights all on (`lego-lamp`'s geometry with the ideal lights of the
//! light-group presets); prints each lighting's PSNR against its own and the other target,
//! and CPU seconds. `contrast=`, `balance=`, `rounds=` (`balance_rounds`), `own=` (`own_balance`),
//! `work=` (`level_work`)
//! `gap=` (`gap_balance`), `gapmargin=` (`gap_margin_db`), `goal=` (`margin_goal_db`) set the optimiser's options (`LightingOptions`), `arrangement=`
//! another split of the panel, `single=no` skips the single-image runs, `seed=` the switched
//! design's seed (1).
//!
//! ```text
//! softshadow-dev lightings margins DESIGN_DIR…
//! ```
//!
//! `margins`: per design folder with light groups (`softshadow-design/4`, e.g. a `run`'s
//! `optimize/` and `postprocess/`), each lighting's PSNR against its own target and against
//! every other lighting's, from the design's layers rendered afresh (not its 8-bit PNGs), and
//! the lighting weights its provenance records.

use std::path::Path;

use softshadow::colour::luminance;
use softshadow::design::LightingTarget;
use softshadow::design::{Design, LightingDesign};
use softshadow::metrics::psnr;
use softshadow::optimize::Control;
use softshadow::optimize::exact::{self, ExactOptions};
use softshadow::optimize::lighting::LightingOptions;
use softshadow::pipeline::lighting::{self, LightingOptimized};
use softshadow::render::Renderer;
use softshadow::scene::{Scene, preset};
use softshadow::{LayerGrid, imageio, testkit};

/// This process's CPU seconds (user and system, every thread) from `/proc/self/stat` (0 where
/// it cannot be read): the machine is shared, so wall time says more about the neighbours'
/// builds than about the work, and every time this tool prints is CPU time.
pub(crate) fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // After the command name's closing parenthesis come the fields from the 3rd on: utime and
    // stime are the 14th and 15th, in clock ticks (100 per second on Linux).
    let rest = stat.rsplit_once(')').map_or("", |r| r.1);
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok());
    (tick(11).unwrap_or(0.0) + tick(12).unwrap_or(0.0)) / 100.0
}

pub(crate) fn control() -> Control {
    testkit::control(1, None)
}

/// The colour design of `target` (the scene's one lighting) with the default options and
/// seed, as `optimize` makes it.
pub(crate) fn colour_design(scene: &Scene, target: &LightingTarget) -> LightingOptimized {
    let options = LightingOptions::default();
    lighting::optimize(
        scene,
        vec![target.clone()],
        &options,
        &control(),
        &mut |_| {},
    )
}

/// The best single-image design of `scene` (no groups) for `target`, and its CPU seconds.
fn single(scene: &Scene, target: Vec<f64>) -> (Vec<LayerGrid>, f64) {
    let problem = testkit::open_problem(scene, target);
    let t = cpu_seconds();
    let out = exact::optimize(&problem, &ExactOptions::default(), &control(), &mut |_| {});
    (out.layers, cpu_seconds() - t)
}

fn write(path: &Path, bytes: &[u8]) {
    std::fs::write(path, bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}

fn colour(name: &str, picture: &Path, out: &Path) {
    let scene = preset(name).unwrap_or_else(|| panic!("no preset {name}"));
    let bytes = std::fs::read(picture).expect("picture");
    let target = lighting::load_target(
        &scene,
        0,
        &bytes,
        softshadow::colour::Transfer::Gamma(1.0),
        "picture",
    )
    .expect("target");
    let t = cpu_seconds();
    let col = colour_design(&scene, &target);
    let colour_s = cpu_seconds() - t;
    let lum: Vec<f64> = target.picture().rgb().into_iter().map(luminance).collect();
    let plain = Scene {
        light_groups: Vec::new(),
        ..scene.clone()
    };
    let (gray_layers, gray_s) = single(&plain, lum.clone());
    let white_psnr = psnr(
        &Renderer::new(&plain).physical(&gray_layers).brightness(),
        &lum,
    );
    let gray = LightingDesign {
        design: Design::binary(scene.clone(), gray_layers, None),
        targets: vec![target.clone()],
    };
    let gi = gray.images();
    // Like for like: the gray design optimised on the luminance under the preset's own
    // coloured lights (each group weighs in by its colour's luminance), viewed in colour.
    let t = cpu_seconds();
    let same = softshadow::optimize::lighting::optimize(
        &softshadow::optimize::lighting::LightingProblem {
            scene: scene.clone(),
            targets: vec![softshadow::render::lighting::Picture::gray(lum.clone())],
            weight: None,
        },
        &LightingOptions::default(),
        &control(),
        &mut |_| {},
    );
    let same_s = cpu_seconds() - t;
    let same_gray = LightingDesign {
        design: Design::binary(scene.clone(), same.layers, None),
        targets: vec![target],
    };
    let si = same_gray.images();
    let s = si.metrics[0];
    let (c, g) = (col.images.metrics[0], gi.metrics[0]);
    println!(
        "{name}: colour design  PSNR R/G/B {:.2}/{:.2}/{:.2} mean {:.2} dB, CIEDE2000 {:.2}, {colour_s:.1} CPU s",
        c.psnr_db[0], c.psnr_db[1], c.psnr_db[2], c.mean_psnr_db, c.ciede2000
    );
    println!(
        "{name}: gray design    PSNR R/G/B {:.2}/{:.2}/{:.2} mean {:.2} dB, CIEDE2000 {:.2}, {gray_s:.1} CPU s (under white light: {white_psnr:.2} dB vs luminance)",
        g.psnr_db[0], g.psnr_db[1], g.psnr_db[2], g.mean_psnr_db, g.ciede2000
    );
    println!(
        "{name}: gray design, same lights  PSNR R/G/B {:.2}/{:.2}/{:.2} mean {:.2} dB, CIEDE2000 {:.2}, {same_s:.1} CPU s",
        s.psnr_db[0], s.psnr_db[1], s.psnr_db[2], s.mean_psnr_db, s.ciede2000
    );
    println!(
        "{name}: colour − gray (white lights): {:+.2} dB mean PSNR, {:+.2} CIEDE2000; time ratio colour/gray {:.2}",
        c.mean_psnr_db - g.mean_psnr_db,
        c.ciede2000 - g.ciede2000,
        colour_s / gray_s
    );
    println!(
        "{name}: colour − gray (same lights): {:+.2} dB mean PSNR, {:+.2} CIEDE2000; time ratio {:.2}",
        c.mean_psnr_db - s.mean_psnr_db,
        c.ciede2000 - s.ciede2000,
        colour_s / same_s
    );
    std::fs::create_dir_all(out).expect("out dir");
    write(
        &out.join(format!("{name}-colour.png")),
        &col.images.shadows[0].bytes,
    );
    write(&out.join(format!("{name}-gray.png")), &gi.shadows[0].bytes);
    write(
        &out.join(format!("{name}-gray-same.png")),
        &si.shadows[0].bytes,
    );
    write(&out.join("target-colour.png"), &col.images.targets[0].bytes);
}

/// The knobs of `switched`, from `key=value` words after OUT_DIR.
struct SwitchedArgs {
    options: LightingOptions,
    /// Which lights form the two lightings: `halves` (the preset), `topbottom` (top and bottom
    /// halves), `quadrants` (two diagonal quadrants each), `columns` (even and odd
    /// columns), `checker` (the two colours of a checkerboard), `rings` (the 8 × 8 centre and
    /// the ring around it; `ringsN` an N × N centre).
    arrangement: String,
    /// Also run the single-image optimum of each target.
    single: bool,
    /// The switched design's seed (the single-image optimum keeps seed 1).
    seed: u64,
}

fn switched_args(words: &[&str]) -> Result<SwitchedArgs, String> {
    let mut a = SwitchedArgs {
        options: LightingOptions::default(),
        arrangement: "halves".into(),
        single: true,
        seed: 1,
    };
    for w in words {
        let (k, v) = w
            .split_once('=')
            .ok_or_else(|| format!("{w}: expected key=value"))?;
        let num = || v.parse::<f64>().map_err(|e| format!("{w}: {e}"));
        match k {
            "contrast" => a.options.contrast = num()?,
            "balance" => a.options.balance = num()?,
            "rounds" => a.options.balance_rounds = num()? as usize,
            "own" => a.options.own_balance = num()?,
            "work" => a.options.level_work = num()?,
            "gap" => a.options.gap_balance = num()?,
            "gapmargin" => a.options.gap_margin_db = num()?,
            "goal" => a.options.margin_goal_db = num()?,
            "arrangement" => a.arrangement = v.into(),
            "single" => a.single = v != "no",
            "seed" => a.seed = v.parse().map_err(|e| format!("{w}: {e}"))?,
            _ => return Err(format!("{w}: unknown key")),
        }
    }
    Ok(a)
}

/// `lego-lamp-halves` with its two lightings' lights chosen by `arrangement` (`halves` and
/// `rings` are the presets `lego-lamp-halves` and `lego-lamp-rings`).
fn arranged(arrangement: &str) -> Scene {
    use softshadow::scene::{GridSelect, LightGroup, Select};
    let halves = preset("lego-lamp-halves").unwrap();
    let group = |name: &str, lighting: usize, select: GridSelect| LightGroup {
        name: name.into(),
        colour: [1.0; 3],
        lighting,
        select: Select::Grid(select),
    };
    let groups = match arrangement {
        "halves" => return halves,
        "rings" => return preset("lego-lamp-rings").unwrap(),
        "columns" => vec![
            group("even", 0, GridSelect::strided([2, 1], [0, 0])),
            group("odd", 1, GridSelect::strided([2, 1], [1, 0])),
        ],
        "topbottom" => vec![
            group("top", 0, GridSelect::rect([0, 16], [0, 8])),
            group("bottom", 1, GridSelect::rect([0, 16], [8, 16])),
        ],
        // Diagonal quadrants: each lighting lights from two opposite corners.
        "quadrants" => vec![
            group("top-left", 0, GridSelect::rect([0, 8], [0, 8])),
            group("bottom-right", 0, GridSelect::rect([8, 16], [8, 16])),
            group("top-right", 1, GridSelect::rect([8, 16], [0, 8])),
            group("bottom-left", 1, GridSelect::rect([0, 8], [8, 16])),
        ],
        "checker" => vec![
            group("a0", 0, GridSelect::strided([2, 2], [0, 0])),
            group("a1", 0, GridSelect::strided([2, 2], [1, 1])),
            group("b0", 1, GridSelect::strided([2, 2], [1, 0])),
            group("b1", 1, GridSelect::strided([2, 2], [0, 1])),
        ],
        ring if ring.starts_with("rings") => {
            // `rings` or `ringsN`: the centre N × N (8 unless given) and the ring around it.
            let n: usize = ring[5..].parse().unwrap_or(8).clamp(2, 14);
            let (a, b) = ((16 - n) / 2, (16 + n) / 2);
            vec![
                group("centre", 0, GridSelect::rect([a, b], [a, b])),
                group("top", 1, GridSelect::rect([0, 16], [0, a])),
                group("bottom", 1, GridSelect::rect([0, 16], [b, 16])),
                group("left", 1, GridSelect::rect([0, a], [a, b])),
                group("right", 1, GridSelect::rect([b, 16], [a, b])),
            ]
        }
        other => panic!("no arrangement {other}"),
    };
    Scene::new(Scene {
        light_groups: groups,
        ..halves
    })
    .expect("a valid arrangement")
}

fn switched(a: &Path, b: &Path, out: &Path, args: &SwitchedArgs) {
    let scene = arranged(&args.arrangement);
    // The single-image optimum is on the same lights as the switched design (the
    // `lego-lamp` geometry with the ideal lights the light-group presets keep), every light on.
    let plain = Scene {
        light_groups: Vec::new(),
        ..scene.clone()
    };
    let targets: Vec<_> = [a, b]
        .iter()
        .enumerate()
        .map(|(l, p)| {
            let bytes = std::fs::read(p).expect("picture");
            lighting::load_target(
                &scene,
                l,
                &bytes,
                softshadow::colour::Transfer::Gamma(1.0),
                "picture",
            )
            .expect("target")
        })
        .collect();
    let pictures: Vec<Vec<f64>> = targets
        .iter()
        .map(|t| t.picture().channels[0].clone())
        .collect();
    let t = cpu_seconds();
    let sw = lighting::optimize(
        &scene,
        targets,
        &args.options,
        &testkit::control(args.seed, None),
        &mut |_| {},
    );
    let sw_s = cpu_seconds() - t;
    let state = sw.design.state();
    if let Ok(Some(w)) = sw.design.lighting_weights() {
        println!("lighting weights {w:.4?}");
    }
    if let Some(r) = sw.design.design.provenance.get("gap_reference_errors") {
        println!("gap reference errors {r}");
    }
    std::fs::create_dir_all(out).expect("out dir");
    for l in 0..2 {
        let img = &state.image(l)[0];
        let own = psnr(img, &pictures[l]);
        let other = psnr(img, &pictures[1 - l]);
        println!(
            "lighting {l}: PSNR vs own target {own:.2} dB, vs the other {other:.2} dB (margin {:+.2})",
            own - other
        );
        write(
            &out.join(format!("switched-{l}.png")),
            &sw.images.shadows[l].bytes,
        );
        if args.single {
            let (layers, single_s) = single(&plain, pictures[l].clone());
            let image = Renderer::new(&plain).physical(&layers).brightness();
            let best = psnr(&image, &pictures[l]);
            println!(
                "lighting {l}: single-image optimum {best:.2} dB in {single_s:.1} CPU s (gap {:.2} dB)",
                best - own
            );
            let [w, h] = plain.screen.pixels;
            let single_png = imageio::encode_gray_png(w, h, &softshadow::render::to_gray8(&image));
            write(&out.join(format!("single-{l}.png")), &single_png);
        }
    }
    println!("switched: {sw_s:.1} CPU s for both lightings");
}

/// `margins`: see the module documentation.
fn margins(dirs: &[&str]) -> Result<(), String> {
    for dir in dirs {
        let d = softshadow::design::read_lighting_design(Path::new(dir))
            .map_err(|e| format!("{dir}: {e}"))?;
        let state = d.state();
        let pictures = d.pictures();
        let weights = d.lighting_weights()?;
        println!("{dir}: lighting weights {weights:.4?}");
        let n = pictures.len();
        for l in 0..n {
            let img = &state.image(l)[0];
            let own = psnr(img, &pictures[l].channels[0]);
            let others: Vec<String> = (0..n)
                .filter(|&m| m != l)
                .map(|m| {
                    let other = psnr(img, &pictures[m].channels[0]);
                    format!("vs {m} {other:.2} dB (margin {:+.2})", own - other)
                })
                .collect();
            println!("  lighting {l}: own {own:.2} dB, {}", others.join(", "));
        }
    }
    Ok(())
}

pub fn run(args: &[String]) -> Result<(), String> {
    match args
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>()
        .as_slice()
    {
        ["colour", name, picture, out] => colour(name, Path::new(picture), Path::new(out)),
        ["ceiling", name, picture, out, rest @ ..] => {
            crate::ceiling::ceiling(name, Path::new(picture), Path::new(out), rest)?
        }
        ["margins", dirs @ ..] if !dirs.is_empty() => margins(dirs)?,
        ["switched", a, b, out, rest @ ..] => switched(
            Path::new(a),
            Path::new(b),
            Path::new(out),
            &switched_args(rest)?,
        ),
        _ => {
            return Err(
                "usage: softshadow-dev lightings colour PRESET PICTURE OUT | ceiling PRESET PICTURE OUT [build=ideal|film] [start=binary|flat] [tolerance=f] [iterations=n] | switched A.png B.png OUT [contrast=λ] [balance=p] [rounds=n] [work=W] [own=q] [gap=q] [gapmargin=dB] [goal=dB] [arrangement=halves|topbottom|quadrants|columns|checker|rings] [single=no] [seed=s] | margins DESIGN_DIR…"
                    .into(),
            );
        }
    }
    Ok(())
}
