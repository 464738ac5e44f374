//! CLI tests: the exact optimiser is the default and beats `--method paper` on `small`.

use std::path::Path;

use super::{LINEAR, fixtures, gray, light, masked_psnr, run_in};

fn run(dir: &Path, name: &str, picture: &str, extra: &[&str]) -> serde_json::Value {
    let target = fixtures().join(picture).display().to_string();
    let mut args = vec![
        "optimize", "--preset", "small", "--target", &target, "-o", name,
    ];
    args.extend(LINEAR);
    args.extend_from_slice(extra);
    let out = run_in(dir, &args);
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.join(name).join("design.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn default_is_exact_and_beats_paper_within_the_same_time_limit() {
    let tmp = tempfile::tempdir().unwrap();
    for picture in ["astronaut.png", "camera.png"] {
        let limit = ["--time-limit", "1.5", "--seed", "2"];
        let exact = run(tmp.path(), "exact", picture, &limit);
        let mut with_paper = limit.to_vec();
        with_paper.extend(["--method", "paper"]);
        let paper = run(tmp.path(), "paper", picture, &with_paper);
        assert_eq!(exact["provenance"]["method"], "exact");
        assert_eq!(paper["provenance"]["method"], "paper");
        let (e, p) = (
            exact["metrics"]["psnr_db"].as_f64().unwrap(),
            paper["metrics"]["psnr_db"].as_f64().unwrap(),
        );
        println!("{picture}: exact {e:.2} dB, paper {p:.2} dB (physical)");
        assert!(e > p + 1.0, "{picture}: exact {e} dB vs paper {p} dB");
    }
}

#[test]
fn fixed_layer_stays_with_the_exact_method() {
    let tmp = tempfile::tempdir().unwrap();
    let first = run(tmp.path(), "first", "horse.png", &["--time-limit", "1"]);
    assert_eq!(first["provenance"]["method"], "exact");
    let layer = tmp.path().join("first/layers/01.png");
    let flag = format!("1={}", layer.display());
    run(
        tmp.path(),
        "second",
        "camera.png",
        &["--fixed-layer", &flag, "--time-limit", "1"],
    );
    assert_eq!(
        std::fs::read(&layer).unwrap(),
        std::fs::read(tmp.path().join("second/layers/01.png")).unwrap()
    );
}

#[test]
fn a_face_mask_raises_psnr_inside_it() {
    // The face of the 256² portrait lies in about x 65..150, y 45..140.
    let face = |x: usize, y: usize| (65..150).contains(&x) && (45..140).contains(&y);
    let tmp = tempfile::tempdir().unwrap();
    let mask: Vec<u8> = (0..256 * 256)
        .map(|n| if face(n % 256, n / 256) { 255 } else { 0 })
        .collect();
    std::fs::write(
        tmp.path().join("mask.png"),
        softshadow::imageio::encode_gray_png(256, 256, &mask),
    )
    .unwrap();
    run(tmp.path(), "plain", "astronaut.png", &[]);
    run(
        tmp.path(),
        "masked",
        "astronaut.png",
        &["--importance", "mask.png"],
    );
    let inside: Vec<bool> = (0..64 * 64).map(|n| face(n % 64 * 4, n / 64 * 4)).collect();
    let target = gray(&tmp.path().join("plain/target.png"));
    let psnr = |d: &str| {
        masked_psnr(
            &light(&tmp.path().join(d).join("shadow.png")),
            &target,
            &inside,
        )
    };
    let (plain, masked) = (psnr("plain"), psnr("masked"));
    println!("PSNR inside the face: {plain:.2} dB without, {masked:.2} dB with the mask");
    assert!(masked > plain + 0.5, "{masked} <= {plain} + 0.5");
}
