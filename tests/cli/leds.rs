//! CLI tests: the LED files of an export (`leds/patterns.json`, `leds/lamp/lamp.ino`), their
//! flags and refusals, and the sketch itself compiled on the host against the stand-ins of
//! `scripts/checks/arduino/` with several lightings of random colours.

use std::path::Path;
use std::process::Command;

use softshadow::export::leds::{self, Corner, LedOptions, Wiring};
use softshadow::rng::Rng;
use softshadow::scene::{Lights, preset};
use softshadow::{Renderer, Scene, testkit};

use crate::{assert_user_error, files_under, json, ok, run_in};

fn make_design(dir: &Path, scene: Scene) {
    let layers = testkit::layers_from(&scene, testkit::comb);
    let design = testkit::design(scene.clone(), layers);
    design.to_files(&Renderer::new(&scene)).commit(dir).unwrap();
}

#[test]
fn export_writes_the_led_files_and_the_supply_follows_the_cap() {
    let tmp = tempfile::tempdir().unwrap();
    make_design(&tmp.path().join("d"), preset("lego-lamp").unwrap());
    let out = run_in(tmp.path(), &["export", "--design", "d", "-o", "x"]);
    ok(&out);
    let files = files_under(&tmp.path().join("x"));
    for f in ["leds/patterns.json", "leds/lamp/lamp.ino"] {
        assert!(files.contains(&f.to_string()), "{f} missing from {files:?}");
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("leds: 256 LEDs, 1 lighting(s), capped at 4 A"),
        "{stdout}"
    );
    let p = json(&tmp.path().join("x/leds/patterns.json"));
    assert_eq!(p["wiring"], "row-major");
    assert_eq!(p["brightness"], 62);
    assert_eq!(p["light_of_led"][17], 17);
    let s = json(&tmp.path().join("x/export.json"));
    let panel = &s["bom"]["led_panel"];
    assert_eq!(panel["max_current_amps"], 4.0);
    assert_eq!(panel["supply"], serde_json::json!([5.0, 5.0]));

    // Serpentine from the bottom-right, a tighter cap: the order, the bytes and the supply follow.
    let out = run_in(
        tmp.path(),
        &[
            "export",
            "--design",
            "d",
            "-o",
            "y",
            "--serpentine",
            "--led-first",
            "bottom-right",
            "--max-current",
            "1.5",
            "--white-balance",
            "1,0.8,0.6",
            "--cycle-seconds",
            "2.5",
        ],
    );
    ok(&out);
    let p = json(&tmp.path().join("y/leds/patterns.json"));
    assert_eq!(p["wiring"], "serpentine");
    assert_eq!(p["light_of_led"][0], 255);
    // Row 14 runs back: from column 0.
    assert_eq!(p["light_of_led"][16], 224);
    assert_eq!(p["cycle_ms"], 2500);
    assert_eq!(p["white_balance"], serde_json::json!([255, 204, 153]));
    let worst = p["lightings"][0]["current_a"].as_f64().unwrap();
    assert!(worst <= 1.5 && worst > 1.4, "{worst}");
    let s = json(&tmp.path().join("y/export.json"));
    assert_eq!(
        s["bom"]["led_panel"]["supply"],
        serde_json::json!([5.0, 2.0])
    );
    let ino = std::fs::read_to_string(tmp.path().join("y/leds/lamp/lamp.ino")).unwrap();
    assert!(ino.contains("#define MAX_CURRENT_MA 1500ULL"), "{ino}");
    assert!(ino.contains("#define CYCLE_MS 2500UL"));
}

#[test]
fn bad_led_flags_are_one_line_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    make_design(&tmp.path().join("d"), preset("lego-lamp").unwrap());
    for (flags, needle) in [
        (&["--max-current", "0.1"][..], "--max-current"),
        (&["--max-current", "-3"][..], "--max-current"),
        (&["--white-balance", "1,0,1"][..], "--white-balance"),
        (&["--cycle-seconds", "0"][..], "--cycle-seconds"),
    ] {
        let mut args = vec!["export", "--design", "d", "-o", "x"];
        args.extend_from_slice(flags);
        let out = run_in(tmp.path(), &args);
        assert_user_error(&out, needle);
        assert!(!tmp.path().join("x").exists(), "{flags:?} wrote files");
    }
    let mut strip = preset("small").unwrap();
    strip.lights = Lights::Points(vec![[0.0, 0.0, 1000.0], [10.0, 0.0, 1000.0]]);
    make_design(&tmp.path().join("p"), Scene::new(strip).unwrap());
    let out = run_in(
        tmp.path(),
        &["export", "--design", "p", "-o", "x", "--serpentine"],
    );
    assert_user_error(&out, "--serpentine");
    let out = run_in(tmp.path(), &["export", "--design", "p", "-o", "x"]);
    ok(&out);
    let p = json(&tmp.path().join("x/leds/patterns.json"));
    assert_eq!(p["layout"]["kind"], "strip");
    assert_eq!(p["light_of_led"], serde_json::json!([0, 1]));
}

/// The sketch of a plan with three lightings of random colours, run on the host for two
/// cycles: every LED index gets patterns.json's colour, under the cap (check_leds.py).
#[test]
fn sketch_pushes_the_planned_colours_on_the_host() {
    let Ok(gpp) = which("g++") else {
        testkit::tool_missing("g++", "the host run of the lamp sketch");
        return;
    };
    let Ok(python) = which("python3") else {
        testkit::tool_missing("python3", "the host run of the lamp sketch");
        return;
    };
    let scene = preset("lego-lamp").unwrap();
    let n = scene.light_positions().len();
    let mut rng = Rng::new(11);
    let lightings: Vec<(String, Vec<[f64; 3]>)> = (0..3)
        .map(|k| {
            let c = (0..n)
                .map(|_| [rng.next_f64(), rng.next_f64(), rng.next_f64()])
                .collect();
            (format!("lighting {k}"), c)
        })
        .collect();
    let opts = LedOptions {
        wiring: Wiring::Serpentine,
        first: Corner::BottomLeft,
        max_current_a: Some(3.0),
        white_balance: [0.9, 0.8, 1.0],
        cycle_seconds: 0.5,
    };
    let plan = leds::plan(&scene, &lightings, &opts).unwrap();
    assert!(plan.brightness < 255, "the cap binds");
    let tmp = tempfile::tempdir().unwrap();
    for (path, bytes) in plan.files() {
        let p = tmp.path().join(path);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
    let standins = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/checks/arduino");
    let sketch = tmp.path().join("leds/lamp/lamp.ino");
    let exe = tmp.path().join("lamp");
    let out = Command::new(gpp)
        .args(["-std=c++17", "-O1", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(&standins)
        .arg(format!("-DSKETCH=\"{}\"", sketch.display()))
        .arg(standins.join("harness.cpp"))
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap();
    ok(&out);
    let run = Command::new(&exe).arg("7").output().unwrap();
    assert!(run.status.success());
    let log = tmp.path().join("log");
    std::fs::write(&log, &run.stdout).unwrap();
    let check = Command::new(python)
        .arg(standins.join("check_leds.py"))
        .arg(tmp.path().join("leds/patterns.json"))
        .arg(&log)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&check.stdout);
    assert!(check.status.success(), "{said}");
    assert!(
        said.contains("7 frames of 3 lighting(s) on 256 LEDs as planned"),
        "{said}"
    );
    // The log is not trivially right: a frame differs from the next lighting's colours.
    let text = String::from_utf8_lossy(&run.stdout);
    let frames: Vec<&str> = text.lines().filter(|l| l.starts_with("show")).collect();
    let colours = |f: &str| f.splitn(3, ' ').nth(2).unwrap_or("").to_string();
    assert_ne!(colours(frames[1]), colours(frames[2]));
}

fn which(tool: &str) -> Result<std::path::PathBuf, ()> {
    let path = std::env::var_os("PATH").ok_or(())?;
    std::env::split_paths(&path)
        .map(|d| d.join(tool))
        .find(|p| p.is_file())
        .ok_or(())
}
