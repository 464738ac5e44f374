//! CLI tests: the exact optimiser is the default and beats `--method paper` on `small`.

use std::path::Path;

use super::{fixtures, run_in};

fn run(dir: &Path, name: &str, picture: &str, extra: &[&str]) -> serde_json::Value {
    let target = fixtures().join(picture).display().to_string();
    let mut args = vec![
        "optimize", "--preset", "small", "--target", &target, "-o", name,
    ];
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
