//! The light model on the command line: a scene is checked against the weight table the
//! engine stores (by value class for grid lights), not a dense one it never builds, so the
//! paper's own set-up takes a panel-style light model.

use super::{fixtures, run_in};

/// `paper-fig10` (256² pixels, 64 × 64 lights) under an LED panel's model: 5 mm square
/// emitters, 2 × 2 samples, Lambertian, falloff. Its dense weight table would be 8 GiB (the
/// old check refused it); the class table the engine holds is tens of MB.
fn fig10_panel(dir: &std::path::Path) {
    let out = run_in(dir, &["scene", "--preset", "paper-fig10"]);
    assert!(out.status.success());
    let mut scene: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    scene["light_model"] = serde_json::json!({
        "emitter": {"shape": "square", "size": 5.0, "samples": 2},
        "profile": "lambertian",
        "falloff": true
    });
    std::fs::write(dir.join("fig10-panel.json"), scene.to_string()).unwrap();
}

fn psnr_of(dir: &std::path::Path, design: &str) -> f64 {
    let text = std::fs::read_to_string(dir.join(design).join("design.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert!(
        v["scene"]["light_model"].is_object(),
        "the design keeps its light model"
    );
    v["metrics"]["psnr_db"].as_f64().unwrap()
}

#[test]
fn paper_fig10_with_a_panel_light_model_optimises() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    fig10_panel(dir);
    let target = fixtures().join("astronaut.png");
    let target = target.to_str().unwrap();
    let optimise = |name: &str, seconds: &str| {
        let args = [
            "optimize",
            "--scene",
            "fig10-panel.json",
            "--target",
            target,
            "-o",
            name,
            "--seed",
            "1",
            "--time-limit",
            seconds,
        ];
        let out = run_in(dir, &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{name}: {err}");
        assert!(!err.contains("GiB"), "no memory warning: {err}");
        psnr_of(dir, name)
    };
    // Stopped at once (the open start) against a run: the optimiser works the model. The run
    // keeps renders' worth of its limit for the design's images (each builds the renderer's
    // weights), so a short limit leaves the optimiser nothing: 60 s gave 0 sweeps under a load
    // average of 16 on 2 cores, 150 s 17 sweeps and 19.95 dB from 4.84 (17 Dec 2026).
    let (start, run) = (optimise("start", "0.000001"), optimise("run", "150"));
    println!(
        "paper-fig10 under the panel model: {start:.2} dB at the start, {run:.2} dB after 150 s"
    );
    assert!(
        run > start + 1.0,
        "{run} dB after 150 s against {start} dB at the start"
    );
}
