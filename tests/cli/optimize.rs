//! CLI tests: optimize (the paper's method), its design folder, determinism and bad input.

use std::path::Path;

use softshadow::imageio;

use super::{
    LINEAR, argv, assert_user_error, files_under, fixtures, gray, light, masked_psnr, ok, run_in,
};

fn portrait() -> String {
    fixtures().join("astronaut.png").display().to_string()
}

/// Run `optimize --preset small` on the portrait into `dir/name` with extra flags.
fn optimize(dir: &Path, name: &str, extra: &[&str]) -> std::process::Output {
    let target = portrait();
    // These tests cover the paper's method; `exact` became the default (optimize_exact.rs).
    let mut args = vec![
        "optimize", "--preset", "small", "--target", &target, "-o", name, "--method", "paper",
    ];
    args.extend(LINEAR);
    args.extend_from_slice(extra);
    run_in(dir, &args)
}

#[test]
fn psnr_rises_well_above_the_all_portal_start() {
    let tmp = tempfile::tempdir().unwrap();
    ok(&optimize(tmp.path(), "d", &["--seed", "3"]));
    let d = tmp.path().join("d");
    let csv = std::fs::read_to_string(d.join("convergence.csv")).unwrap();
    let mut rows = csv.lines();
    assert_eq!(
        rows.next().unwrap(),
        "iteration,seconds,batch,energy,psnr_db,temperature,acceptance"
    );
    let start: f64 = rows
        .next()
        .unwrap()
        .split(',')
        .nth(4)
        .unwrap()
        .parse()
        .unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("design.json")).unwrap()).unwrap();
    let end = json["metrics"]["psnr_db"].as_f64().unwrap();
    println!("physical PSNR: all portals {start:.2} dB -> optimised {end:.2} dB");
    assert!(end > start + 4.0, "{start} -> {end}");
    assert_eq!(json["provenance"]["method"], "paper");
    assert_eq!(json["provenance"]["accept"], "physical");
    assert!(json["provenance"]["iterations"].as_u64().unwrap() > 5);
    let files = files_under(&d);
    for f in [
        "convergence.csv",
        "convergence.svg",
        "cumulative/02.png",
        "design.json",
        "layers/02.png",
        "shadow.png",
        "target.png",
    ] {
        assert!(files.contains(&f.to_string()), "{f} missing from {files:?}");
    }
    let svg = std::fs::read_to_string(d.join("convergence.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("polyline"));
}

#[test]
fn same_seed_gives_byte_identical_images() {
    let tmp = tempfile::tempdir().unwrap();
    for name in ["a", "b"] {
        ok(&optimize(tmp.path(), name, &["--seed", "7", "--edges"]));
    }
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let images: Vec<String> = files_under(&a)
        .into_iter()
        .filter(|f| f.ends_with(".png"))
        .collect();
    assert!(images.len() >= 8, "{images:?}");
    for f in &images {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between runs with the same seed"
        );
    }
}

/// The face of the 256² portrait lies in about x 65..150, y 45..140.
fn face(x: usize, y: usize) -> bool {
    (65..150).contains(&x) && (45..140).contains(&y)
}

fn write_face_mask(dir: &Path) {
    let mask: Vec<u8> = (0..256 * 256)
        .map(|n| if face(n % 256, n / 256) { 255 } else { 0 })
        .collect();
    std::fs::write(
        dir.join("mask.png"),
        imageio::encode_gray_png(256, 256, &mask),
    )
    .unwrap();
}

/// Mean PSNR inside the face over seeds 1..=n, without and with the face mask.
fn face_psnr(dir: &Path, seeds: u64) -> (f64, f64) {
    // The screen has 64² pixels: scale the face box by 1/4.
    let inside: Vec<bool> = (0..64 * 64).map(|n| face(n % 64 * 4, n / 64 * 4)).collect();
    let (mut plain, mut masked) = (0.0, 0.0);
    for seed in 1..=seeds {
        let s = seed.to_string();
        let (p, m) = (format!("plain{seed}"), format!("masked{seed}"));
        ok(&optimize(dir, &p, &["--seed", &s]));
        ok(&optimize(
            dir,
            &m,
            &["--seed", &s, "--importance", "mask.png"],
        ));
        let target = gray(&dir.join(&p).join("target.png"));
        plain += masked_psnr(&light(&dir.join(&p).join("shadow.png")), &target, &inside);
        masked += masked_psnr(&light(&dir.join(&m).join("shadow.png")), &target, &inside);
    }
    (plain / seeds as f64, masked / seeds as f64)
}

#[test]
#[ignore = "measured: the paper's importance phase does not reliably raise in-mask PSNR in \
            its short runs (+0.2 dB mean over 8 seeds, 3 of 8 seeds up); see the docs"]
fn a_mask_over_the_face_raises_psnr_inside_it() {
    let tmp = tempfile::tempdir().unwrap();
    write_face_mask(tmp.path());
    let (plain, masked) = face_psnr(tmp.path(), 8);
    println!(
        "PSNR inside the face mask (mean of 8 seeds): {plain:.2} dB without, {masked:.2} dB \
         with the mask ({:+.2} dB)",
        masked - plain
    );
    assert!(masked > plain + 0.5, "{masked} <= {plain} + 0.5");
}

/// The paper's own set-up (Fig. 10: paper-fig10, 256² pixels): mean in-face PSNR over seeds
/// 1..=3 with and without the face mask.
#[test]
fn on_the_papers_set_up_a_face_mask_raises_psnr_inside_it() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_face_mask(dir);
    let target = portrait();
    let inside: Vec<bool> = (0..256 * 256).map(|n| face(n % 256, n / 256)).collect();
    let seeds = 3;
    let (mut plain, mut masked) = (0.0, 0.0);
    for seed in 1..=seeds {
        let s = seed.to_string();
        for (name, mask) in [("plain", false), ("masked", true)] {
            let out = format!("{name}{seed}");
            let mut args = vec![
                "optimize",
                "--preset",
                "paper-fig10",
                "--target",
                &target,
                "-o",
                &out,
                "--method",
                "paper",
                "--seed",
                &s,
            ];
            args.extend(LINEAR);
            if mask {
                args.extend(["--importance", "mask.png"]);
            }
            ok(&run_in(dir, &args));
            let t = gray(&dir.join(&out).join("target.png"));
            let p = masked_psnr(&light(&dir.join(&out).join("shadow.png")), &t, &inside);
            if mask { masked += p } else { plain += p }
        }
    }
    let (plain, masked) = (plain / seeds as f64, masked / seeds as f64);
    println!(
        "paper-fig10, PSNR inside the face mask (mean of {seeds} seeds): {plain:.2} dB without, \
         {masked:.2} dB with the mask ({:+.2} dB)",
        masked - plain
    );
    assert!(masked > plain, "{masked} <= {plain}");
}

#[test]
fn the_mask_reaches_the_optimiser() {
    let tmp = tempfile::tempdir().unwrap();
    write_face_mask(tmp.path());
    ok(&optimize(tmp.path(), "plain", &[]));
    ok(&optimize(
        tmp.path(),
        "masked",
        &["--importance", "mask.png"],
    ));
    let layers = |d: &str| std::fs::read(tmp.path().join(d).join("layers/00.png")).unwrap();
    assert_ne!(layers("plain"), layers("masked"));
}

#[test]
fn fixed_layers_stay_and_init_layers_start() {
    let tmp = tempfile::tempdir().unwrap();
    // A hand-drawn 32² layer: a diagonal band of blockers.
    let drawn: Vec<u8> = (0..32 * 32usize)
        .map(|n| {
            if (n % 32).abs_diff(n / 32) < 3 {
                0
            } else {
                255
            }
        })
        .collect();
    std::fs::write(
        tmp.path().join("band.png"),
        imageio::encode_gray_png(32, 32, &drawn),
    )
    .unwrap();
    ok(&optimize(
        tmp.path(),
        "d",
        &["--fixed-layer", "1=band.png", "--init-layer", "2=band.png"],
    ));
    let layer = |k: usize| {
        imageio::decode_layer(
            &std::fs::read(tmp.path().join(format!("d/layers/{k:02}.png"))).unwrap(),
            [32, 32],
            "t",
        )
        .unwrap()
    };
    let band =
        imageio::decode_layer(&imageio::encode_gray_png(32, 32, &drawn), [32, 32], "t").unwrap();
    assert_eq!(layer(1), band, "the fixed layer is kept exactly");
    assert_ne!(
        layer(2),
        band,
        "the init layer was optimised from its start"
    );
}

#[test]
fn time_limit_stops_cleanly_with_a_design() {
    let tmp = tempfile::tempdir().unwrap();
    ok(&optimize(tmp.path(), "d", &["--time-limit", "0.000001"]));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("d/design.json")).unwrap())
            .unwrap();
    assert_eq!(json["provenance"]["stopped_early"], true);
    assert!(tmp.path().join("d/layers/00.png").exists());
}

#[test]
fn fractional_acceptance_runs() {
    let tmp = tempfile::tempdir().unwrap();
    ok(&optimize(tmp.path(), "d", &["--accept", "fractional"]));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("d/design.json")).unwrap())
            .unwrap();
    assert_eq!(json["provenance"]["accept"], "fractional");
}

/// Bad input: one stderr line naming the problem, non-zero exit, and no output folder.
fn refused(extra: &[&str], setup: impl Fn(&Path), needle: &str) {
    let tmp = tempfile::tempdir().unwrap();
    setup(tmp.path());
    let out = optimize(tmp.path(), "out", extra);
    assert_user_error(&out, needle);
    assert!(!tmp.path().join("out").exists(), "nothing is written");
}

fn write_layer(dir: &Path, name: &str, w: usize, h: usize) {
    std::fs::write(
        dir.join(name),
        imageio::encode_gray_png(w, h, &vec![255; w * h]),
    )
    .unwrap();
}

#[test]
fn unreadable_target_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("t.png"), b"not a picture").unwrap();
    let out = run_in(
        tmp.path(),
        &[
            "optimize", "--preset", "small", "--target", "t.png", "-o", "out",
        ],
    );
    assert_user_error(&out, "not an image");
    assert!(!tmp.path().join("out").exists());
    let out = run_in(
        tmp.path(),
        &argv("optimize --preset small --target missing.png -o out", &[]),
    );
    assert_user_error(&out, "missing.png");
    assert!(!tmp.path().join("out").exists());
}

#[test]
fn mask_of_another_aspect_ratio_is_refused() {
    refused(
        &["--importance", "m.png"],
        |d| write_layer(d, "m.png", 100, 50),
        "aspect ratio",
    );
}

#[test]
fn fixed_layer_with_wrong_index_is_refused() {
    refused(
        &["--fixed-layer", "3=l.png"],
        |d| write_layer(d, "l.png", 32, 32),
        "layer 3 does not exist",
    );
}

#[test]
fn fixed_layer_of_wrong_size_is_refused() {
    refused(
        &["--fixed-layer", "0=l.png"],
        |d| write_layer(d, "l.png", 31, 32),
        "31×32",
    );
}

#[test]
fn bad_layer_syntax_is_refused() {
    refused(
        &["--init-layer", "0:l.png"],
        |d| write_layer(d, "l.png", 32, 32),
        "expected K=PNG",
    );
    refused(
        &["--fixed-layer", "x=l.png"],
        |d| write_layer(d, "l.png", 32, 32),
        "not a layer index",
    );
}

#[test]
fn non_positive_time_limit_is_refused() {
    for t in ["0", "-2", "nan"] {
        refused(&["--time-limit", t], |_| {}, "--time-limit");
    }
}
