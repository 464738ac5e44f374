//! One integration-test binary that drives the real `softshadow` CLI, one module per area.

mod build;
mod colour;
mod colour_management;
mod export;
mod foundation;
mod groups_run;
mod halftone;
mod kit;
mod leds;
mod lights;
mod optimize;
mod optimize_exact;
mod postprocess;
mod reliability;
mod run;
mod time_limits;
mod tolerance;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The flags of the behaviour before colour management (issue 13): target values taken as
/// linear light, the linear error. Tests whose thresholds were measured that way pass them.
pub const LINEAR: [&str; 4] = ["--gamma", "1", "--error-space", "linear"];

/// A shadow PNG (sRGB-encoded, docs/format.md) as linear light.
pub fn light(path: &Path) -> Vec<f64> {
    let bytes = std::fs::read(path).unwrap();
    let srgb = softshadow::colour::Transfer::Srgb;
    softshadow::imageio::decode_target(&bytes, srgb, "shadow")
        .unwrap()
        .2
}

/// A gray PNG (a mask, a layer) as values in [0, 1], as encoded.
pub fn gray(path: &Path) -> Vec<f64> {
    let bytes = std::fs::read(path).unwrap();
    softshadow::imageio::decode_gray(&bytes, "test").unwrap().2
}

/// PSNR over the pixels where `mask` is set.
pub fn masked_psnr(a: &[f64], b: &[f64], mask: &[bool]) -> f64 {
    let (mut e, mut n) = (0.0, 0);
    for i in 0..a.len() {
        if mask[i] {
            e += (a[i] - b[i]).powi(2);
            n += 1;
        }
    }
    10.0 * (n as f64 / e).log10()
}

/// The built binary.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_softshadow"))
}

/// Run the binary with `args` in `dir`.
pub fn run_in(dir: &Path, args: &[&str]) -> Output {
    bin()
        .current_dir(dir)
        .args(args)
        .output()
        .expect("binary runs")
}

/// A command line written as one string: `line` split at spaces, each `{}` in it replaced by
/// the next of `values` (passed whole, so a path holding a space stays one argument).
pub fn argv<'a>(line: &'a str, values: &[&'a str]) -> Vec<&'a str> {
    let mut values = values.iter();
    let args = line
        .split(' ')
        .map(|w| match w {
            "{}" => *values.next().expect("a value for each {}"),
            _ => w,
        })
        .collect();
    assert!(values.next().is_none(), "a {{}} for each value");
    args
}

/// The repository's fixtures folder.
pub fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

/// Assert a successful run (its stderr in the message otherwise); its stderr then stdout, as
/// a person would read them.
pub fn ok(out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "failed: {err}");
    err.into_owned() + &String::from_utf8_lossy(&out.stdout)
}

/// A JSON file the binary wrote.
pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// Assert a failed run: non-zero exit, exactly one line on stderr mentioning `needle`, no panic.
pub fn assert_user_error(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "expected failure, got success; stderr: {err}"
    );
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "expected one stderr line, got: {err}"
    );
    assert!(!err.contains("panicked"), "panic: {err}");
    assert!(
        err.to_lowercase().contains(&needle.to_lowercase()),
        "stderr {err:?} does not mention {needle:?}"
    );
}

/// Every file under `dir`, relative, sorted.
pub fn files_under(dir: &Path) -> Vec<String> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<String>) {
        if let Ok(rd) = std::fs::read_dir(d) {
            for e in rd.flatten() {
                let p = e.path();
                if p.is_dir() {
                    walk(base, &p, out);
                } else {
                    out.push(p.strip_prefix(base).unwrap().display().to_string());
                }
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}
