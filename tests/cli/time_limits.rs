//! `--time-limit` honoured by every command that takes it (`optimize`, `postprocess`, `run`),
//! both methods, on a scene where one render is long next to the limit: 1024 point lights
//! (the per-ray path) over 256² pixels and three 64² layers, about a second a render on a quiet
//! machine, against a limit of a quarter or half of one.
//!
//! The promise (`docs/reliability.md`) is wall ≤ 1.1 · limit + one render. Each test times the
//! command and then one `softshadow render` of what it wrote, on the machine as loaded then,
//! and allows on top of the promise a generous slack of 3 s plus half a render: process start,
//! PNG reading and writing, and a shared 2-core CI machine whose load changes between the two
//! timings. They catch a stage that ignores the clock (a render or more each), not noise.

use std::path::Path;
use std::time::Instant;

use softshadow::scene::Scene;

use crate::{argv, fixtures, ok, run_in};

/// 1024 point lights, 256² pixels, three 64² layers.
fn slow_scene() -> Scene {
    softshadow::testkit::points_scene()
}

/// Run `args` in `dir`, returning its wall seconds (it must succeed).
fn timed(dir: &Path, args: &[&str]) -> f64 {
    let t = Instant::now();
    let out = run_in(dir, args);
    let wall = t.elapsed().as_secs_f64();
    ok(&out);
    wall
}

/// Wall seconds of one `softshadow render` of the design folder `d`.
fn render_seconds(dir: &Path, d: &str) -> f64 {
    timed(dir, &["render", "--design", d, "-o", "render.png"])
}

fn within(what: &str, limit: f64, wall: f64, render: f64) {
    let bound = 1.1 * limit + render;
    assert!(
        wall <= bound + 3.0 + 0.5 * render,
        "{what} --time-limit {limit} took {wall:.2} s; one render {render:.2} s, bound {bound:.2} s"
    );
}

/// A temporary folder holding the slow scene as `s.json`.
fn setup() -> tempfile::TempDir {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.json"), slow_scene().to_json()).unwrap();
    tmp
}

fn optimize(dir: &Path, method: &str, limit: &str) -> f64 {
    let horse = fixtures().join("horse.png");
    timed(
        dir,
        &argv(
            "optimize --scene s.json --target {} --method {} -o o --time-limit {}",
            &[horse.to_str().unwrap(), method, limit],
        ),
    )
}

#[test]
fn optimize_holds_its_time_limit_with_either_method_when_a_render_is_slow() {
    for method in ["exact", "paper"] {
        let tmp = setup();
        let wall = optimize(tmp.path(), method, "0.25");
        let render = render_seconds(tmp.path(), "o");
        within(&format!("optimize --method {method}"), 0.25, wall, render);
    }
}

#[test]
fn postprocess_holds_its_time_limit_when_a_render_is_slow() {
    let tmp = setup();
    optimize(tmp.path(), "exact", "0.25");
    let wall = timed(
        tmp.path(),
        &argv("postprocess --design o -o p --time-limit 0.25", &[]),
    );
    let render = render_seconds(tmp.path(), "p");
    within("postprocess", 0.25, wall, render);
    let d = softshadow::design::read_design(&tmp.path().join("p")).unwrap();
    assert!(d.layers.iter().all(softshadow::postprocess::is_one_piece));
}

#[test]
fn run_holds_its_time_limit_with_either_method_when_a_render_is_slow() {
    // Before: about four renders past the limit (the optimised shadow, post-processing's
    // engine, the final shadow and the export's); now the final design is rendered once.
    let horse = fixtures().join("horse.png");
    for method in ["exact", "paper"] {
        let tmp = setup();
        let wall = timed(
            tmp.path(),
            &argv(
                "run {} --scene s.json --method {} -o r --time-limit 0.5",
                &[horse.to_str().unwrap(), method],
            ),
        );
        let render = render_seconds(tmp.path(), "r/postprocess");
        within(&format!("run --method {method}"), 0.5, wall, render);
        let d = softshadow::design::read_design(&tmp.path().join("r/postprocess")).unwrap();
        assert!(d.layers.iter().all(softshadow::postprocess::is_one_piece));
        // The export's shadow is post-processing's, not a second render of something else.
        assert_eq!(
            std::fs::read(tmp.path().join("r/export/shadow.png")).unwrap(),
            std::fs::read(tmp.path().join("r/postprocess/shadow.png")).unwrap()
        );
    }
}

#[test]
fn run_keeps_its_export_report_and_commit_inside_the_limit() {
    // A scene whose render is a few ms: the run's own work after the optimiser (export,
    // report, commit, about 0.4 s on the loaded development machine) is what decides the
    // bound. `--effort best` runs the optimiser to its limit, so a run that did not reserve
    // that work would end about that much past the limit (2.45 s before this was reserved,
    // against an allowance of 2.5 s, load average about 12); reserved, 1.72 s. The binary
    // before also often passes: its one probe of about a millisecond, slowed by the loaded
    // machine, reserved so much that the optimiser was not started (0.3 s runs). The slack here
    // is 0.3 s and half a render, not the 3 s above: the point is the fixed part that the 3 s
    // would hide. (How long the optimiser ran is not asserted: on a loaded machine a probe
    // of a few ms can still be slowed enough to reserve too much and skip it.)
    let horse = fixtures().join("horse.png");
    let tmp = tempfile::tempdir().unwrap();
    let limit = 2.0;
    let wall = timed(
        tmp.path(),
        &argv(
            "run {} --preset small --effort best -o r --time-limit 2",
            &[horse.to_str().unwrap()],
        ),
    );
    let render = render_seconds(tmp.path(), "r/postprocess");
    let bound = 1.1 * limit + render;
    assert!(
        wall <= bound + 0.3 + 0.5 * render,
        "run --time-limit {limit} took {wall:.2} s; one render {render:.2} s, bound {bound:.2} s"
    );
}

#[test]
fn group_runs_warn_of_a_limit_below_their_fixed_part_as_plain_runs_do() {
    // A limit far below what a run cannot skip (post-processing's engine or state, the
    // export, the report, the commit): plain and light-group runs alike say so up front, one
    // line with the figure, and still write a complete folder.
    let tmp = tempfile::tempdir().unwrap();
    let horse = fixtures().join("horse.png");
    let astronaut = fixtures().join("astronaut.png");
    let (h, a) = (horse.to_str().unwrap(), astronaut.to_str().unwrap());
    let plain = argv("run {} --preset small -o p --time-limit 0.01", &[h]);
    let groups = argv(
        "run --preset lego-lamp-halves --target {} --target {} -o g --time-limit 0.01",
        &[h, a],
    );
    for (args, out) in [(&plain[..], "p"), (&groups[..], "g")] {
        warns_once_of_its_fixed_part(tmp.path(), args, "run", "0.01");
        assert!(tmp.path().join(out).join("report.html").is_file(), "{out}");
    }
}

/// Run `args` in `dir`: it succeeds and says once, with the figure, that `--time-limit
/// limit` is below this `of`'s fixed part.
fn warns_once_of_its_fixed_part(dir: &Path, args: &[&str], of: &str, limit: &str) {
    let done = run_in(dir, args);
    ok(&done);
    let err = String::from_utf8_lossy(&done.stderr);
    let phrase = format!("below this {of}'s fixed part");
    let warned: Vec<&str> = err.lines().filter(|l| l.contains(&phrase)).collect();
    assert_eq!(warned.len(), 1, "{args:?}: {err}");
    assert!(
        warned[0].contains(&format!("--time-limit {limit} s"))
            && warned[0].contains(" s on this machine"),
        "{args:?}: {}",
        warned[0]
    );
}

#[test]
fn optimize_and_postprocess_warn_of_a_limit_below_their_fixed_part() {
    // `optimize` cannot skip the design's shadow and its commit, `postprocess` its engine, its
    // wind-down, the shadow and the commit: below those each says so up front with the
    // figure, once, and still writes a complete design (the start layers; the pieces removed).
    let tmp = tempfile::tempdir().unwrap();
    let horse = fixtures().join("horse.png");
    let h = horse.to_str().unwrap();
    let optimize = argv(
        "optimize --preset small --target {} -o o --time-limit 0.001",
        &[h],
    );
    let post = argv("postprocess --design o -o p --time-limit 0.001", &[]);
    for (args, out) in [(&optimize[..], "o"), (&post[..], "p")] {
        warns_once_of_its_fixed_part(tmp.path(), args, "command", "0.001");
        assert!(tmp.path().join(out).join("design.json").is_file(), "{out}");
    }
    // With room to spare neither warns.
    let roomy = argv(
        "optimize --preset small --target {} -o r --time-limit 30",
        &[h],
    );
    let done = run_in(tmp.path(), &roomy);
    ok(&done);
    assert!(!String::from_utf8_lossy(&done.stderr).contains("fixed part"));
}
