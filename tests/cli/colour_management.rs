//! CLI tests of colour management (issue 13, item 6): `--gamma srgb|G` decodes the target,
//! `target.png` keeps the encoded levels with the decode recorded, shadow PNGs are sRGB-encoded
//! and tagged (`sRGB` chunk), layers are untagged, the figures of both spaces are reported, and
//! bad values are refused in one line.

use std::path::Path;

use serde_json::Value;
use softshadow::colour::{Transfer, srgb_to_linear};
use softshadow::design::read_design;
use softshadow::imageio;

use super::{assert_user_error, json, light, ok, run_in};

/// The chunks of a PNG file, by name with their data, read straight from the bytes (not
/// through the PNG library that wrote them).
fn chunks(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    let mut out = Vec::new();
    let mut at = 8;
    while at + 8 <= bytes.len() {
        let len = u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
        let name = String::from_utf8_lossy(&bytes[at + 4..at + 8]).into_owned();
        out.push((name, bytes[at + 8..at + 8 + len].to_vec()));
        at += 12 + len;
    }
    out
}

fn chunk(path: &Path, name: &str) -> Option<Vec<u8>> {
    let bytes = std::fs::read(path).unwrap();
    chunks(&bytes)
        .into_iter()
        .find(|(n, _)| n == name)
        .map(|(_, d)| d)
}

/// gAMA as stored: the file gamma × 100000.
fn gama(path: &Path) -> Option<u32> {
    chunk(path, "gAMA").map(|d| u32::from_be_bytes(d[..4].try_into().unwrap()))
}

/// A 32×32 picture, left half level `a` and right half level `b`, as 8-bit gray PNG.
fn picture(dir: &Path, a: u8, b: u8) -> String {
    let px: Vec<u8> = (0..32 * 32)
        .map(|n| if n % 32 < 16 { a } else { b })
        .collect();
    let path = dir.join("halves.png");
    std::fs::write(&path, imageio::encode_gray_png(32, 32, &px)).unwrap();
    path.display().to_string()
}

fn optimize(dir: &Path, out: &str, extra: &[&str]) -> std::process::Output {
    let target = picture(dir, 64, 192);
    let mut args = vec![
        "optimize", "--preset", "small", "--target", &target, "-o", out,
        // The greedy level: quick and independent of the machine's load (no time limit, so
        // every image, cumulative ones included, is made).
        "--effort", "fast",
    ];
    args.extend_from_slice(extra);
    run_in(dir, &args)
}

#[test]
fn gamma_decodes_the_target_and_target_png_keeps_the_encoded_levels() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    // (flag, decoded value of level 64 and of level 192, the recorded gamma, the gAMA chunk)
    let cases: [(Option<&str>, Transfer, Value, Option<u32>); 3] = [
        (None, Transfer::Srgb, "srgb".into(), Some(45_455)),
        (Some("1"), Transfer::Gamma(1.0), 1.0.into(), Some(100_000)),
        (Some("2.2"), Transfer::Gamma(2.2), 2.2.into(), Some(45_455)),
    ];
    for (k, (flag, transfer, recorded, gamma_chunk)) in cases.into_iter().enumerate() {
        let out = format!("d{k}");
        let extra: Vec<&str> = flag.map(|g| vec!["--gamma", g]).unwrap_or_default();
        let o = optimize(dir, &out, &extra);
        ok(&o);
        let d = dir.join(&out);
        let design = read_design(&d).unwrap();
        let target = design.target.clone().unwrap();
        let w = design.scene.screen.pixels[0];
        // Well inside each half, the linear target is the decoded level.
        let (left, right) = (target[w + 2], target[2 * w - 3]);
        let want = [64.0, 192.0].map(|v: f64| transfer.decode(v / 255.0));
        assert!(
            (left - want[0]).abs() < 1e-9,
            "{flag:?}: {left} vs {}",
            want[0]
        );
        assert!(
            (right - want[1]).abs() < 1e-9,
            "{flag:?}: {right} vs {}",
            want[1]
        );
        // target.png holds the encoded levels, tagged; the decode is in the provenance.
        let stored = imageio::decode_gray(&std::fs::read(d.join("target.png")).unwrap(), "t")
            .unwrap()
            .2;
        assert_eq!((stored[w + 2] * 255.0).round(), 64.0, "{flag:?}");
        assert_eq!((stored[2 * w - 3] * 255.0).round(), 192.0, "{flag:?}");
        let j = json(&d.join("design.json"));
        assert_eq!(j["provenance"]["gamma"], recorded, "{flag:?}");
        assert_eq!(j["provenance"]["error_space"], "srgb", "{flag:?}");
        assert_eq!(gama(&d.join("target.png")), gamma_chunk, "{flag:?}");
        assert_eq!(
            chunk(&d.join("target.png"), "sRGB").is_some(),
            transfer == Transfer::Srgb,
            "{flag:?}"
        );
        // Reading the design back gives the target exactly as optimised for.
        let again = read_design(&d).unwrap().target.unwrap();
        assert_eq!(again, target);
        // Both spaces' figures, named, in design.json and on stderr.
        let m = &j["metrics"];
        for key in [
            "psnr_db",
            "ssim",
            "psnr_srgb_db",
            "ssim_srgb",
            "ciede2000_mean",
        ] {
            assert!(m[key].is_f64(), "{key} missing from {m}");
        }
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("(linear)") && err.contains("(sRGB-encoded)"),
            "{err}"
        );
    }
    // The default decodes sRGB: level 64 is about 5 % light, not 25 %.
    let d0 = read_design(&dir.join("d0")).unwrap();
    let (t, w) = (d0.target.unwrap(), d0.scene.screen.pixels[0]);
    assert!((t[w + 2] - srgb_to_linear(64.0 / 255.0)).abs() < 1e-9 && t[w + 2] < 0.06);
}

#[test]
fn shadows_are_srgb_encoded_and_tagged_layers_are_not() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    ok(&optimize(dir, "d", &[]));
    let d = dir.join("d");
    for f in ["shadow.png", "cumulative/00.png", "cumulative/02.png"] {
        let p = d.join(f);
        let srgb = chunk(&p, "sRGB").unwrap_or_else(|| panic!("{f}: no sRGB chunk"));
        assert_eq!(srgb, vec![0], "{f}: perceptual intent");
        assert_eq!(gama(&p), Some(45_455), "{f}");
    }
    for f in ["layers/00.png", "layers/02.png"] {
        let p = d.join(f);
        assert!(
            chunk(&p, "sRGB").is_none() && chunk(&p, "gAMA").is_none(),
            "{f}"
        );
    }
    // shadow.png is the render encoded: decoded back it is within half a level of it.
    let design = read_design(&d).unwrap();
    let r = softshadow::Renderer::new(&design.scene);
    let shadow = r.physical(&design.layers).brightness();
    let back = light(&d.join("shadow.png"));
    for (a, b) in shadow.iter().zip(&back) {
        let (ea, eb) = (
            softshadow::colour::linear_to_srgb(*a),
            softshadow::colour::linear_to_srgb(*b),
        );
        assert!((ea - eb).abs() <= 0.5 / 255.0 + 1e-12, "{a} vs {b}");
    }
    // `render` writes the same bytes.
    ok(&run_in(dir, &["render", "--design", "d", "-o", "r.png"]));
    assert_eq!(
        std::fs::read(dir.join("r.png")).unwrap(),
        std::fs::read(d.join("shadow.png")).unwrap()
    );
}

#[test]
fn the_error_space_is_recorded_and_changes_the_design() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    ok(&optimize(dir, "lin", &["--error-space", "linear"]));
    ok(&optimize(dir, "lstar", &["--error-space", "lstar"]));
    let (a, b) = (
        json(&dir.join("lin/design.json")),
        json(&dir.join("lstar/design.json")),
    );
    assert_eq!(a["provenance"]["error_space"], "linear");
    assert_eq!(b["provenance"]["error_space"], "lstar");
    // The L* weights favour the dark half: its encoded error is lower than the linear design's.
    let enc = |d: &Value| d["metrics"]["psnr_srgb_db"].as_f64().unwrap();
    assert!(
        enc(&b) > enc(&a),
        "lstar {} vs linear {} (sRGB PSNR)",
        enc(&b),
        enc(&a)
    );
}

#[test]
fn bad_gamma_and_error_space_are_refused_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    for bad in ["0", "-1", "abc", "nan", "inf", ""] {
        let o = optimize(tmp.path(), "x", &["--gamma", bad]);
        assert_user_error(&o, "--gamma");
        assert!(!tmp.path().join("x").exists());
    }
    let o = optimize(tmp.path(), "x", &["--error-space", "cielab"]);
    assert_user_error(&o, "--error-space");
    // The paper method takes only the linear error, and defaults to it.
    let o = optimize(
        tmp.path(),
        "x",
        &["--method", "paper", "--error-space", "srgb"],
    );
    assert_user_error(&o, "--error-space srgb");
    assert!(!tmp.path().join("x").exists());
    let o = optimize(
        tmp.path(),
        "p",
        &["--method", "paper", "--time-limit", "0.5"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = json(&tmp.path().join("p/design.json"));
    assert_eq!(j["provenance"]["error_space"], "linear");
    let o = run_in(
        tmp.path(),
        &["run", "--preset", "small", "-o", "y", "--gamma", "linear"],
    );
    assert_user_error(&o, "--gamma");
}
