//! CLI tests: `softshadow run`, the README's main-job command, end to end.

use serde_json::Value;

use super::{assert_user_error, files_under, ok, run_in};

#[test]
fn main_job_writes_every_promised_file_and_its_metrics_are_physical() {
    let tmp = tempfile::tempdir().unwrap();
    // Exactly the README's main-job command (there through `cargo run --release --`).
    let out = run_in(tmp.path(), &["run"]);
    ok(&out);
    let dir = tmp.path().join("softshadow-out");
    let files = files_under(&dir);
    let stdout = String::from_utf8_lossy(&out.stdout);
    for promised in [
        "report.html",
        "optimize/design.json",
        "optimize/convergence.csv",
        "optimize/convergence.svg",
        "optimize/shadow.png",
        "optimize/target.png",
        "optimize/layers/00.png",
        "optimize/layers/02.png",
        "optimize/cumulative/02.png",
        "postprocess/design.json",
        "postprocess/postprocess.json",
        "postprocess/shadow.png",
        "export/stl/layer-00.stl",
        "export/stl/layer-01.stl",
        "export/stl/layer-02.stl",
        "export/sheets.pdf",
        "export/sheets.svg",
        "export/scene.glb",
        "export/lego/plan.md",
        "export/lego/plan.json",
        "export/export.json",
    ] {
        assert!(
            files.iter().any(|f| f == promised),
            "{promised} missing from {files:?}"
        );
    }
    // Every folder the closing summary names exists.
    for line in stdout
        .lines()
        .filter(|l| l.trim_start().starts_with("softshadow-out/"))
    {
        let path = line.split_whitespace().next().unwrap();
        assert!(
            tmp.path().join(path).exists(),
            "summary names {path}, which does not exist"
        );
    }
    // design.json's metrics agree with a fresh physical render of its layers.
    for stage in ["optimize", "postprocess"] {
        let design = dir.join(stage).join("design.json");
        let json: Value = serde_json::from_slice(&std::fs::read(&design).unwrap()).unwrap();
        let render = run_in(
            tmp.path(),
            &[
                "render",
                "--design",
                design.to_str().unwrap(),
                "-o",
                "fresh.png",
            ],
        );
        assert!(render.status.success());
        let text = String::from_utf8_lossy(&render.stdout);
        let value = |key: &str| -> f64 {
            text.lines()
                .find_map(|l| l.strip_prefix(key))
                .unwrap()
                .trim()
                .parse()
                .unwrap()
        };
        let m = &json["metrics"];
        assert!(
            (m["psnr_db"].as_f64().unwrap() - value("psnr_db")).abs() < 1e-3,
            "{stage}: {m} vs {text}"
        );
        assert!(
            (m["ssim"].as_f64().unwrap() - value("ssim")).abs() < 1e-3,
            "{stage}: {m} vs {text}"
        );
        assert_eq!(
            std::fs::read(tmp.path().join("fresh.png")).unwrap(),
            std::fs::read(dir.join(stage).join("shadow.png")).unwrap()
        );
    }
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.contains("data:image/png;base64,"));
}

#[test]
fn run_refuses_bad_input_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("junk.png"), b"not a picture").unwrap();
    assert_user_error(
        &run_in(tmp.path(), &["run", "junk.png", "--preset", "small"]),
        "not an image",
    );
    assert_user_error(
        &run_in(tmp.path(), &["run", "--preset", "nope"]),
        "unknown preset",
    );
    assert_user_error(
        &run_in(
            tmp.path(),
            &["run", "--preset", "small", "--time-limit", "0"],
        ),
        "time-limit",
    );
    assert_user_error(
        &run_in(
            tmp.path(),
            &["run", "--preset", "small", "-o", "no/such/out"],
        ),
        "does not exist",
    );
    assert_eq!(files_under(tmp.path()), vec!["junk.png".to_string()]);
}

#[test]
fn provenance_names_the_method_and_only_its_own_settings() {
    let tmp = tempfile::tempdir().unwrap();
    let horse = super::fixtures().join("horse.png");
    let horse = horse.to_str().unwrap();
    for method in ["exact", "paper"] {
        let args = [
            "run",
            horse,
            "--preset",
            "small",
            "--time-limit",
            "5",
            "--method",
            method,
            "-o",
            method,
        ];
        let out = run_in(tmp.path(), &args);
        ok(&out);
        for stage in ["optimize", "postprocess"] {
            let path = tmp.path().join(method).join(stage).join("design.json");
            let json: Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
            let p = &json["provenance"];
            assert_eq!(p["method"], method, "{stage}");
            // The paper's settings are recorded for the paper method only.
            assert_eq!(p.get("accept").is_some(), method == "paper", "{stage}: {p}");
            assert_eq!(p.get("sigma").is_some(), method == "paper", "{stage}: {p}");
        }
        let html = std::fs::read_to_string(tmp.path().join(method).join("report.html")).unwrap();
        assert!(
            html.contains(&format!("method {method}")),
            "report names {method}"
        );
    }
    assert_user_error(
        &run_in(tmp.path(), &["run", horse, "--method", "annealing"]),
        "is not one of exact, paper",
    );
}
