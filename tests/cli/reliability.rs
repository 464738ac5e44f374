//! CLI tests: the permanent corpus of issue 15 — valid-but-extreme scenes that must neither
//! exhaust memory nor hang, absurd flags, kills at every step of a folder commit, concurrent
//! runs into one folder, foreign and special output paths, inputs outside their folder, special
//! files, oversized files, EXIF orientation. Each runs the real binary under its bound
//! (5 s, and 500 MB of address space where memory is the risk).
//!
//! One file over 600 lines on purpose: it is a corpus, every test independent and short, all
//! sharing the bounded runner and the design and snapshot helpers at the top; its sections
//! (`// ---- N: …`) are the issue's items, so a reader finds a case by its item.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use softshadow::atomic::{FAILPOINT_ENV, MARKER};
use softshadow::design::Design;
use softshadow::rng::Rng;
use softshadow::scene::{Lights, Scene, preset};
use softshadow::{LayerGrid, Renderer, testkit};

use crate::{argv, assert_user_error, bin, files_under, fixtures, ok, run_in};

/// Run the binary in `dir` with a wall-clock bound and, when `mb` is given, an address-space
/// limit (`ulimit -v`; two malloc arenas and two threads keep the reservation honest).
fn bounded(dir: &Path, args: &[&str], secs: u64, mb: Option<u64>, env: &[(&str, &str)]) -> Output {
    let exe = env!("CARGO_BIN_EXE_softshadow");
    let mut cmd = match mb {
        Some(mb) => {
            let mut c = Command::new("bash");
            c.arg("-c")
                .arg(format!("ulimit -v {}; exec \"$0\" \"$@\"", mb * 1024))
                .arg(exe)
                .args(args)
                .env("MALLOC_ARENA_MAX", "2")
                .env("RAYON_NUM_THREADS", "2");
            c
        }
        None => {
            let mut c = bin();
            c.args(args);
            c
        }
    };
    for (k, v) in env {
        cmd.env(k, v);
    }
    let start = Instant::now();
    let mut child = cmd
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary runs");
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if start.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("softshadow {args:?} ran past {secs} s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// Write a design of `scene` with random one-piece-ish layers into `dir` (via the library).
fn write_design(dir: &Path, scene: &Scene, seed: u64) {
    let mut rng = Rng::new(seed);
    let layers = scene
        .layers
        .iter()
        .map(|l| {
            let mut g = LayerGrid::open_for(l);
            for r in 0..g.rows {
                for c in 0..g.cols {
                    g.set(c, r, r % 4 == 0 || (c % 3 == 0 && rng.chance(0.5)));
                }
            }
            g
        })
        .collect();
    let d = Design {
        gray: Vec::new(),
        target: Some(vec![0.5; scene.pixel_count()]),
        ..softshadow::testkit::design(scene.clone(), layers)
    };
    d.to_files(&Renderer::new(scene)).commit(dir).unwrap();
}

fn small_with(edit: impl Fn(&mut Scene)) -> Scene {
    let mut s = preset("small").unwrap();
    edit(&mut s);
    Scene::new(s).expect("the extreme scene is still a valid scene")
}

fn two_layer() -> Scene {
    small_with(|s| {
        s.layers.truncate(2);
    })
}

/// Every file of a folder with its bytes, for "old or new, never a mix".
type Snapshot = Vec<(String, Vec<u8>)>;

fn snapshot(dir: &Path) -> Snapshot {
    files_under(dir)
        .into_iter()
        .map(|f| {
            let b = std::fs::read(dir.join(&f)).unwrap();
            (f, b)
        })
        .collect()
}

/// What a commit to `dir/NAME` left beside it (its staging and set-aside folders are
/// `.NAME.*`).
fn staged(dir: &Path, name: &str) -> Vec<String> {
    let prefix = format!(".{name}.");
    siblings(dir)
        .into_iter()
        .filter(|n| n.starts_with(&prefix))
        .collect()
}

fn siblings(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

// ---- 1, 2: valid but extreme scenes (issue items 1, 2) ----

#[test]
fn export_with_lights_at_1e8_is_refused_within_bounds() {
    let tmp = tempfile::tempdir().unwrap();
    for z in [1e8, 1e10, 1e308] {
        let scene = small_with(|s| {
            if let Lights::Grid(g) = &mut s.lights {
                g.z = z;
            }
        });
        write_design(&tmp.path().join("d"), &scene, 1);
        for lego in [false, true] {
            let mut args = vec!["export", "--design", "d", "-o", "x"];
            if lego {
                args.push("--lego");
            }
            let out = bounded(tmp.path(), &args, 5, Some(500), &[]);
            assert_user_error(&out, "lights.grid.z");
            assert!(!tmp.path().join("x").exists());
        }
    }
}

#[test]
fn run_refuses_an_unexportable_scene_before_optimising() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = small_with(|s| {
        if let Lights::Grid(g) = &mut s.lights {
            g.z = 1e8;
        }
    });
    std::fs::write(tmp.path().join("s.json"), scene.to_json()).unwrap();
    let horse = fixtures().join("horse.png");
    let t0 = Instant::now();
    let args = argv("run {} --scene s.json -o r", &[horse.to_str().unwrap()]);
    let out = bounded(tmp.path(), &args, 5, Some(500), &[]);
    assert_user_error(&out, "10000 mm");
    assert!(t0.elapsed() < Duration::from_secs(2), "refused up front");
    assert!(!tmp.path().join("r").exists());
}

/// `export` in `dir` of a design `d` of `scene` (random layers of `seed`) within 5 s and
/// 500 MB: the bound every absurd scene's export runs under.
fn export_bounded(dir: &Path, scene: &Scene, seed: u64) -> Output {
    write_design(&dir.join("d"), scene, seed);
    let args = ["export", "--design", "d", "-o", "x"];
    bounded(dir, &args, 5, Some(500), &[])
}

#[test]
fn export_with_a_layer_centred_at_1e9_does_not_hang() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = small_with(|s| s.layers[0].center = [1e9, 1e9]);
    let out = export_bounded(tmp.path(), &scene, 2);
    assert_user_error(&out, "layers[0]");
}

#[test]
fn a_huge_layer_names_the_field_not_a_negative_cell_width() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = small_with(|s| s.layers[2].size = [1e308, 1e308]);
    let out = export_bounded(tmp.path(), &scene, 3);
    assert_user_error(&out, "layers[2]");
    assert!(!String::from_utf8_lossy(&out.stderr).contains("-92233"));
}

// ---- 5: absurd flags (issue item 6) ----

#[test]
fn absurd_export_flags_are_refused_naming_the_flag_and_range() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(&tmp.path().join("d"), &preset("small").unwrap(), 4);
    for (flag, value, needle) in [
        ("--thickness", "1e308", "between 0.01 and 100"),
        ("--thickness", "0.0004", "between 0.01 and 100"),
        ("--thickness", "0", "--thickness"),
        ("--frame-width", "1e308", "at most 1000"),
        ("--page", "1e308x1e308", "5080 mm"),
        // 200 in = 14 400 pt is PDF's largest page; 5081 mm is just beyond it.
        ("--page", "5081x400", "14 400 pt"),
        ("--page", "100x100", "--page"),
    ] {
        let out = bounded(
            tmp.path(),
            &["export", "--design", "d", "-o", "x", flag, value],
            5,
            Some(500),
            &[],
        );
        assert_user_error(&out, needle);
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(flag),
            "{flag} {value}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!tmp.path().join("x").exists(), "{flag} {value}");
    }
    // The largest accepted page still works.
    let out = bounded(
        tmp.path(),
        &["export", "--design", "d", "-o", "x", "--page", "5080x5080"],
        20,
        None,
        &[],
    );
    ok(&out);
    let pdf = std::fs::read(tmp.path().join("x/sheets.pdf")).unwrap();
    let text = String::from_utf8_lossy(&pdf);
    assert!(
        text.contains("/MediaBox [0 0 14400 14400]"),
        "PDF's largest page, finite"
    );
}

/// A negative number after a flag is that flag's value, refused by its own rule, not an unknown
/// flag `-1` (which told the user nothing about the flag).
#[test]
fn negative_values_are_refused_by_the_flags_rule() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(&tmp.path().join("d"), &preset("small").unwrap(), 4);
    for (args, needle) in [
        (
            &["run", "--seed", "-1"][..],
            "invalid value '-1' for '--seed",
        ),
        (
            &["export", "--design", "d", "-o", "x", "--frame-width", "-1"][..],
            "--frame-width -1",
        ),
        (
            &["export", "--design", "d", "-o", "x", "--clearance", "-0.5"][..],
            "--clearance -0.5",
        ),
        (
            &["postprocess", "--design", "d", "-o", "x", "--polish", "-2"][..],
            "'--polish",
        ),
        (
            &["tolerance", "--design", "d", "--layer-mm", "-1"][..],
            "--layer-mm",
        ),
    ] {
        let out = bounded(tmp.path(), args, 10, None, &[]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
        assert_user_error(&out, needle);
        assert!(!tmp.path().join("x").exists(), "{args:?}");
    }
}

// ---- 2: folder-level atomic commit (issue item 3) ----

/// Two reference export folders: A from a 3-layer design, B from a 2-layer one.
fn references(tmp: &Path) -> (Snapshot, Snapshot) {
    write_design(&tmp.join("d3"), &preset("small").unwrap(), 5);
    write_design(&tmp.join("d2"), &two_layer(), 6);
    ok(&run_in(tmp, &["export", "--design", "d3", "-o", "A"]));
    ok(&run_in(tmp, &["export", "--design", "d2", "-o", "B"]));
    (snapshot(&tmp.join("A")), snapshot(&tmp.join("B")))
}

/// Export design `design` (`d3` or `d2` of [`references`]) into `K`: it succeeds.
fn export_into_k(dir: &Path, design: &str) {
    ok(&run_in(dir, &["export", "--design", design, "-o", "K"]));
}

/// Export `d2` into `K` with the failpoints `points` set (they abort it).
fn export_d2_into_k_failing_at(dir: &Path, points: &str) -> Output {
    let args = ["export", "--design", "d2", "-o", "K"];
    bounded(dir, &args, 20, None, &[(FAILPOINT_ENV, points)])
}

#[test]
fn a_new_run_leaves_no_stale_file_of_an_earlier_one() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = references(tmp.path());
    assert!(a.iter().any(|(f, _)| f == "stl/layer-02.stl"));
    export_into_k(tmp.path(), "d3");
    assert_eq!(snapshot(&tmp.path().join("K")), a);
    export_into_k(tmp.path(), "d2");
    assert_eq!(
        snapshot(&tmp.path().join("K")),
        b,
        "exactly the 2-layer files"
    );
    assert!(
        a.iter().any(|(f, _)| f == MARKER),
        "every output folder is marked"
    );
}

#[test]
fn a_kill_at_any_step_of_a_commit_leaves_the_old_folder_or_the_new_one() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = references(tmp.path());
    // (failpoints, whether the new folder is in place after the kill)
    for (points, new_in_place) in [
        ("commit-staged", false),
        ("commit-swapped", true),
        ("commit-no-exchange,commit-staged", false),
        ("commit-no-exchange,commit-aside", false),
        ("commit-no-exchange,commit-swapped", true),
    ] {
        let k = tmp.path().join("K");
        let _ = std::fs::remove_dir_all(&k);
        export_into_k(tmp.path(), "d3");
        let out = export_d2_into_k_failing_at(tmp.path(), points);
        assert!(!out.status.success(), "{points}: the failpoint aborts");
        // Killed after the swap, the old folder waits beside K under the name the path used:
        // the staging name after the one-call exchange, `.K.old-PID` after two renames.
        if points.ends_with("commit-swapped") {
            let aside = if points.contains("no-exchange") {
                ".K.old-"
            } else {
                ".K.staging-"
            };
            assert!(
                siblings(tmp.path()).iter().any(|n| n.starts_with(aside)),
                "{points}: {:?}",
                siblings(tmp.path())
            );
        }
        if points.ends_with("commit-aside") {
            // Between the two renames the old folder sits beside its name; the next commit to
            // the same folder puts it back before anything else.
            assert!(!k.exists(), "{points}");
        } else {
            let now = snapshot(&k);
            assert_eq!(now == b, new_in_place, "{points}");
            assert!(now == a || now == b, "{points}: a mix of old and new");
        }
        // The next run cleans the dead process's staging and commits normally.
        export_into_k(tmp.path(), "d3");
        assert_eq!(snapshot(&k), a, "{points}");
        let left = staged(tmp.path(), "K");
        assert!(left.is_empty(), "{points}: left {left:?}");
    }
}

#[test]
fn a_kill_in_the_middle_of_the_staging_writes_leaves_the_old_folder_and_no_stale_staging() {
    // Not only at each rename: killed half-way through writing the staging folder (a file cut
    // in half) or through syncing it, a commit into an existing folder leaves it exactly as it
    // was, and one into a new folder leaves nothing under the name; the partial staging folder
    // it leaves beside the destination is removed by the next commit there.
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = references(tmp.path());
    for point in ["commit-writing", "commit-syncing"] {
        for existing in [true, false] {
            let what = format!("{point}, existing folder: {existing}");
            let k = tmp.path().join("K");
            let _ = std::fs::remove_dir_all(&k);
            if existing {
                export_into_k(tmp.path(), "d3");
            }
            let out = export_d2_into_k_failing_at(tmp.path(), point);
            assert!(!out.status.success(), "{what}: the failpoint aborts");
            if existing {
                assert_eq!(snapshot(&k), a, "{what}: the old folder intact");
            } else {
                assert!(!k.exists(), "{what}: nothing under the name");
            }
            // The kill left a staging folder: partial when killed writing (fewer files than B,
            // the last one cut short), complete but not all synced when killed syncing.
            let left = staged(tmp.path(), "K");
            assert_eq!(left.len(), 1, "{what}: {left:?}");
            assert!(left[0].starts_with(".K.staging-"), "{what}: {left:?}");
            if point == "commit-writing" {
                let partial = snapshot(&tmp.path().join(&left[0]));
                assert!(
                    partial.len() < b.len(),
                    "{what}: killed before the last file"
                );
                for (f, bytes) in &partial {
                    let whole = b.iter().find(|(g, _)| g == f).map(|(_, c)| c);
                    assert!(
                        whole.is_some_and(|c| c.starts_with(bytes)),
                        "{what}: {f} is not (a prefix of) B's"
                    );
                }
            }
            // The next commit removes it and commits normally.
            export_into_k(tmp.path(), "d2");
            assert_eq!(snapshot(&k), b, "{what}");
            assert!(
                staged(tmp.path(), "K").is_empty(),
                "{what}: stale staging left"
            );
        }
    }
}

#[test]
fn a_set_aside_folder_of_a_killed_run_is_restored_by_the_next_commit() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, _) = references(tmp.path());
    export_into_k(tmp.path(), "d3");
    let crash = |points: &str| {
        let out = export_d2_into_k_failing_at(tmp.path(), points);
        assert!(!out.status.success(), "{points}");
    };
    crash("commit-no-exchange,commit-aside");
    assert!(!tmp.path().join("K").exists());
    assert!(
        siblings(tmp.path())
            .iter()
            .any(|n| n.starts_with(".K.old-"))
    );
    // The next commit to K puts the old folder back before it stages; killed right after
    // staging, it leaves exactly the old folder.
    crash("commit-staged");
    assert_eq!(snapshot(&tmp.path().join("K")), a);
}

#[test]
fn concurrent_runs_into_one_folder_leave_one_complete_result() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = references(tmp.path());
    for round in 0..4 {
        let spawn = |d: &str| {
            bin()
                .current_dir(tmp.path())
                .args(["export", "--design", d, "-o", "C"])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        };
        let (p, q) = (spawn("d3"), spawn("d2"));
        let (p, q) = (p.wait_with_output().unwrap(), q.wait_with_output().unwrap());
        assert!(p.status.success() || q.status.success(), "round {round}");
        let now = snapshot(&tmp.path().join("C"));
        assert!(now == a || now == b, "round {round}: a mix");
        let left = staged(tmp.path(), "C");
        assert!(left.is_empty(), "round {round}: left {left:?}");
    }
}

#[test]
fn foreign_folders_links_and_mount_points_are_refused_up_front() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(&tmp.path().join("d"), &preset("small").unwrap(), 7);
    let mine = tmp.path().join("Pictures");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("holiday.jpg"), b"not softshadow's").unwrap();
    let out = run_in(&mine, &["export", "--design", "../d", "-o", "."]);
    assert_user_error(&out, MARKER);
    let out = run_in(tmp.path(), &["export", "--design", "d", "-o", "Pictures"]);
    assert_user_error(&out, "did not write");
    assert_eq!(siblings(&mine), vec!["holiday.jpg".to_string()]);
    std::os::unix::fs::symlink(tmp.path().join("nowhere"), tmp.path().join("dangling")).unwrap();
    let horse = fixtures().join("horse.png");
    let t0 = Instant::now();
    let args = argv(
        "run {} --preset small -o dangling",
        &[horse.to_str().unwrap()],
    );
    let out = run_in(tmp.path(), &args);
    assert_user_error(&out, "symbolic link");
    assert!(
        t0.elapsed() < Duration::from_secs(2),
        "refused before the pipeline"
    );
    if Path::new("/proc/self").exists() {
        let out = run_in(tmp.path(), &["export", "--design", "d", "-o", "/proc"]);
        assert_user_error(&out, "mount point");
    }
}

#[test]
fn a_failed_cumulative_folder_leaves_the_image_alone() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(&tmp.path().join("d"), &preset("small").unwrap(), 8);
    std::fs::write(tmp.path().join("rc.png"), b"old").unwrap();
    // /proc accepts no new folder, even from root (a read-only folder would not stop root).
    let out = run_in(
        tmp.path(),
        &argv(
            "render --design d -o rc.png --cumulative /proc/softshadow-cum",
            &[],
        ),
    );
    assert_user_error(&out, "/proc/softshadow-cum");
    assert_eq!(std::fs::read(tmp.path().join("rc.png")).unwrap(), b"old");
    let out = run_in(
        tmp.path(),
        &argv(
            "render --design d -o new.png --cumulative /proc/softshadow-cum",
            &[],
        ),
    );
    assert!(!out.status.success());
    assert!(!tmp.path().join("new.png").exists());
}

// ---- 4: inputs (issue items 5, 9, 10) ----

fn edit_design(dir: &Path, edit: impl Fn(&mut serde_json::Value)) {
    let p = dir.join("design.json");
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
    edit(&mut v);
    std::fs::write(&p, serde_json::to_vec(&v).unwrap()).unwrap();
}

/// `render`, `postprocess` and `export` of the design `d` in `dir` are each refused within
/// the bounds with one line naming `needle`, and none of the three outputs is written.
fn design_readers_refuse(dir: &Path, needle: &str) {
    for args in [
        vec!["render", "--design", "d", "-o", "o.png"],
        vec!["postprocess", "--design", "d", "-o", "p"],
        vec!["export", "--design", "d", "-o", "e"],
    ] {
        let out = bounded(dir, &args, 5, Some(500), &[]);
        assert_user_error(&out, needle);
        for o in ["o.png", "p", "e"] {
            assert!(!dir.join(o).exists(), "{args:?} wrote {o}");
        }
    }
}

#[test]
fn design_paths_must_stay_inside_the_design_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = preset("small").unwrap();
    write_design(&tmp.path().join("x"), &scene, 9);
    let outside = tmp.path().join("x/layers/00.png");
    for (field, path, needle) in [
        ("layers", "../x/layers/00.png", "relative path inside"),
        ("layers", outside.to_str().unwrap(), "relative path inside"),
        ("layers", "/proc/self/environ", "relative path inside"),
        ("layers", "/dev/zero", "relative path inside"),
        ("target", "../x/target.png", "relative path inside"),
        ("layers", "escape.png", "symbolic link"),
    ] {
        let d = tmp.path().join("d");
        let _ = std::fs::remove_dir_all(&d);
        write_design(&d, &scene, 9);
        std::os::unix::fs::symlink(&outside, d.join("escape.png")).unwrap();
        edit_design(&d, |v| {
            if field == "layers" {
                v["layers"][0] = path.into();
            } else {
                v["target"] = path.into();
            }
        });
        design_readers_refuse(tmp.path(), needle);
    }
}

#[test]
fn special_files_and_oversized_inputs_are_refused_quickly() {
    let tmp = tempfile::tempdir().unwrap();
    let fifo = tmp.path().join("fifo");
    let made = Command::new("mkfifo").arg(&fifo).status();
    let horse = fixtures().join("horse.png");
    let h = horse.to_str().unwrap();
    let mut cases: Vec<Vec<&str>> = vec![
        argv("optimize --preset small --target /dev/zero -o o", &[]),
        vec!["scene", "--check", "/dev/zero"],
    ];
    let made = match made {
        Ok(s) => {
            assert!(s.success(), "mkfifo failed: {s}");
            true
        }
        Err(_) => {
            softshadow::testkit::tool_missing("mkfifo", "the FIFO input cases");
            false
        }
    };
    if made {
        cases.push(vec![
            "optimize", "--scene", "fifo", "--target", h, "-o", "o",
        ]);
        cases.push(vec![
            "optimize", "--preset", "small", "--target", "fifo", "-o", "o",
        ]);
        cases.push(vec!["render", "--design", "fifo", "-o", "o.png"]);
    }
    for args in &cases {
        let out = bounded(tmp.path(), args, 5, Some(500), &[]);
        assert_user_error(&out, "regular file");
    }
    // A scene file over the 16 MiB cap (valid JSON padded with spaces).
    let mut big = preset("small").unwrap().to_json().into_bytes();
    big.resize((17 << 20) as usize, b' ');
    std::fs::write(tmp.path().join("big.json"), big).unwrap();
    let out = bounded(
        tmp.path(),
        &["optimize", "--scene", "big.json", "--target", h, "-o", "o"],
        5,
        Some(500),
        &[],
    );
    assert_user_error(&out, "16 MiB");
}

#[test]
fn outputs_may_not_replace_inputs() {
    let tmp = tempfile::tempdir().unwrap();
    write_design(&tmp.path().join("d"), &preset("small").unwrap(), 10);
    let before = snapshot(&tmp.path().join("d"));
    for args in [
        vec!["render", "--design", "d", "-o", "d/layers/00.png"],
        argv("render --design d -o x.png --cumulative d", &[]),
        vec!["postprocess", "--design", "d", "-o", "d"],
        vec!["export", "--design", "d/design.json", "-o", "d"],
        vec!["tolerance", "--design", "d", "-o", "d/design.json"],
        vec!["run", "d/target.png", "--preset", "small", "-o", "d"],
        argv("optimize --preset small --target d/target.png -o d", &[]),
    ] {
        let out = run_in(tmp.path(), &args);
        assert_user_error(&out, "input");
        // The message names the flag of the output at fault.
        let flag = if args.contains(&"--cumulative") {
            "--cumulative d"
        } else {
            "-o d"
        };
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(flag),
            "{args:?}"
        );
    }
    assert_eq!(snapshot(&tmp.path().join("d")), before);
}

#[test]
fn a_scene_file_with_a_byte_order_mark_is_read() {
    let tmp = tempfile::tempdir().unwrap();
    let mut text = "\u{feff}".to_string();
    text.push_str(&preset("small").unwrap().to_json());
    std::fs::write(tmp.path().join("s.json"), text).unwrap();
    ok(&run_in(tmp.path(), &["scene", "--check", "s.json"]));
}

/// A JPEG stored 64×32 (left half black) whose EXIF orientation is 6, "rotate 90° clockwise":
/// viewed, it is a 32×64 portrait with the black half on top.
fn portrait_jpeg() -> Vec<u8> {
    let img = image::GrayImage::from_fn(64, 32, |x, _| image::Luma([if x < 32 { 0 } else { 255 }]));
    let mut jpeg = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut jpeg),
        image::ImageFormat::Jpeg,
    )
    .unwrap();
    let mut app1 =
        b"Exif\0\0MM\0\x2a\0\0\0\x08\0\x01\x01\x12\0\x03\0\0\0\x01\0\x06\0\0\0\0\0\0".to_vec();
    let len = (app1.len() + 2) as u16;
    let mut out = vec![0xff, 0xd8, 0xff, 0xe1];
    out.extend(len.to_be_bytes());
    out.append(&mut app1);
    out.extend(&jpeg[2..]);
    out
}

#[test]
fn phone_portraits_are_used_as_viewed() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("portrait.jpg"), portrait_jpeg()).unwrap();
    let out = run_in(
        tmp.path(),
        &argv(
            "optimize --preset small --target portrait.jpg -o o --time-limit 0.2",
            &[],
        ),
    );
    ok(&out);
    let t = image::open(tmp.path().join("o/target.png"))
        .unwrap()
        .to_luma8();
    let (w, h) = t.dimensions();
    let mean = |y0: u32, y1: u32| {
        let mut s = 0u64;
        for y in y0..y1 {
            for x in 0..w {
                s += t.get_pixel(x, y).0[0] as u64;
            }
        }
        s as f64 / ((y1 - y0) * w) as f64
    };
    let (top, bottom) = (mean(0, h / 4), mean(3 * h / 4, h));
    assert!(
        top < 40.0 && bottom > 215.0,
        "top {top}, bottom {bottom}: used as stored"
    );
}

// ---- 6: messages (issue item 10) ----

#[test]
fn every_message_case_is_one_line_naming_the_flag_or_field() {
    let tmp = tempfile::tempdir().unwrap();
    let horse = fixtures().join("horse.png");
    let h = horse.to_str().unwrap();
    let small = preset("small").unwrap().to_json();
    let mut three = small.clone();
    // screen.size with a third number; a light point with a fourth.
    three = three.replacen(
        "\"size\": [\n      400.0,",
        "\"size\": [\n      400.0,\n      7.0,",
        1,
    );
    std::fs::write(tmp.path().join("three.json"), &three).unwrap();
    let mut points: serde_json::Value = serde_json::from_str(&small).unwrap();
    points["lights"] = serde_json::json!({"points": [[0.0, 0.0, 1000.0, 5.0]]});
    std::fs::write(tmp.path().join("four.json"), points.to_string()).unwrap();
    let fine = small_with(|s| s.layers[0].cells = [1024, 1024]);
    std::fs::write(tmp.path().join("fine.json"), fine.to_json()).unwrap();
    for (args, needle, code) in [
        (vec!["optimize", "--preset", "small"], "--target", 2),
        (vec!["run", h, "--method", "fast"], "--method", 2),
        (
            vec!["scene", "--check", "three.json"],
            "screen.size: must be a list of 2",
            1,
        ),
        (
            vec!["scene", "--check", "four.json"],
            "lights.points[0]: must be a list of 3",
            1,
        ),
        (
            vec!["run", h, "--scene", "fine.json", "-o", "r"],
            "export's default flags",
            1,
        ),
    ] {
        let t0 = Instant::now();
        let out = bounded(tmp.path(), &args, 5, None, &[]);
        assert_user_error(&out, needle);
        assert_eq!(out.status.code(), Some(code), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("error: error:"), "{err}");
        assert!(
            t0.elapsed() < Duration::from_secs(3),
            "{args:?} refused up front"
        );
    }
}

// ---- 7: determinism (issue item 8) ----

#[test]
fn identical_runs_at_different_thread_counts_differ_only_in_timing_fields() {
    let tmp = tempfile::tempdir().unwrap();
    let horse = fixtures().join("horse.png");
    for (dir, threads) in [("t1", "1"), ("t2", "2")] {
        let out = bounded(
            tmp.path(),
            &argv(
                "optimize --preset small --target {} -o {}",
                &[horse.to_str().unwrap(), dir],
            ),
            60,
            None,
            &[("RAYON_NUM_THREADS", threads)],
        );
        ok(&out);
    }
    let (a, b) = (tmp.path().join("t1"), tmp.path().join("t2"));
    // The timing fields of docs/reliability.md: provenance.seconds, the csv's seconds column,
    // the svg's time axis.
    let without_timing = |d: &Path, f: &str| -> Vec<u8> {
        let bytes = std::fs::read(d.join(f)).unwrap();
        match f {
            "design.json" => {
                let mut v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                v["provenance"]["seconds"] = serde_json::Value::Null;
                serde_json::to_vec(&v).unwrap()
            }
            "convergence.csv" => String::from_utf8(bytes)
                .unwrap()
                .lines()
                .map(|l| {
                    let mut c: Vec<&str> = l.split(',').collect();
                    c.remove(1);
                    c.join(",") + "\n"
                })
                .collect::<String>()
                .into_bytes(),
            _ => bytes,
        }
    };
    let files = files_under(&a);
    assert_eq!(files, files_under(&b));
    let csv = String::from_utf8(std::fs::read(a.join("convergence.csv")).unwrap()).unwrap();
    assert!(csv.lines().count() > 3, "a row per sweep: {csv}");
    for f in files.iter().filter(|f| *f != "convergence.svg") {
        assert!(
            without_timing(&a, f) == without_timing(&b, f),
            "{f} differs beyond timing"
        );
    }
}

// ---- the campaign's categories: hostile scene JSON, hostile images, edited design folders ----

#[test]
fn hostile_scene_files_get_one_line_each() {
    let tmp = tempfile::tempdir().unwrap();
    let small: serde_json::Value =
        serde_json::from_str(&preset("small").unwrap().to_json()).unwrap();
    let with = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut v = small.clone();
        edit(&mut v);
        v.to_string().into_bytes()
    };
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "deep",
            ["[".repeat(100_000), "]".repeat(100_000)]
                .concat()
                .into_bytes(),
            "scene",
        ),
        (
            "nan",
            small.to_string().replacen("400.0", "NaN", 1).into_bytes(),
            "scene",
        ),
        (
            "huge-number",
            small.to_string().replacen("400.0", "1e400", 1).into_bytes(),
            "out of range",
        ),
        (
            "unknown",
            with(&|v| v["evil"] = 1.into()),
            "unknown field `evil`",
        ),
        (
            "negative",
            with(&|v| v["screen"]["pixels"][0] = (-1).into()),
            "expected usize",
        ),
        (
            "no-layers",
            with(&|v| v["layers"] = serde_json::json!([])),
            "layers",
        ),
        (
            "zero-size",
            with(&|v| v["layers"][1]["size"][0] = 0.0.into()),
            "layers[1].size[0]",
        ),
        (
            "layer-above-lights",
            with(&|v| v["layers"][0]["z"] = 5000.0.into()),
            "layers[0].z",
        ),
        (
            "too-many-cells",
            with(&|v| v["layers"][0]["cells"] = serde_json::json!([70000, 2])),
            "layers[0].cells[0]",
        ),
        ("binary", (0u8..=255).collect(), "UTF-8"),
        ("empty", Vec::new(), "EOF"),
    ];
    for (name, bytes, needle) in cases {
        let file = format!("{name}.json");
        std::fs::write(tmp.path().join(&file), bytes).unwrap();
        let out = bounded(tmp.path(), &["scene", "--check", &file], 5, Some(500), &[]);
        assert_user_error(&out, needle);
    }
}

#[test]
fn hostile_images_get_one_line_each() {
    let tmp = tempfile::tempdir().unwrap();
    // The horse with its header patched to claim 60 000 × 60 000 pixels: refused from the
    // header, before any pixel buffer is allocated.
    let good = std::fs::read(fixtures().join("horse.png")).unwrap();
    let mut bomb = good.clone();
    assert_eq!(&bomb[12..16], b"IHDR");
    bomb[16..20].copy_from_slice(&60_000u32.to_be_bytes());
    bomb[20..24].copy_from_slice(&60_000u32.to_be_bytes());
    let mut crc = flate2::Crc::new();
    crc.update(&bomb[12..29]);
    bomb[29..33].copy_from_slice(&crc.sum().to_be_bytes());
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("bomb.png", bomb, "pixels is more than"),
        (
            "truncated.png",
            good[..good.len() / 3].to_vec(),
            "cannot decode",
        ),
        ("text.png", b"hello, not an image".to_vec(), "not an image"),
        ("empty.png", Vec::new(), "not an image"),
    ];
    for (name, bytes, needle) in cases {
        std::fs::write(tmp.path().join(name), bytes).unwrap();
        let out = bounded(
            tmp.path(),
            &["optimize", "--preset", "small", "--target", name, "-o", "o"],
            5,
            Some(500),
            &[],
        );
        assert_user_error(&out, needle);
        assert!(!tmp.path().join("o").exists());
    }
}

#[test]
fn edited_design_folders_get_one_line_each() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = preset("small").unwrap();
    type Edit = Box<dyn Fn(&Path)>;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|d| std::fs::remove_file(d.join("layers/01.png")).unwrap()),
            "layers/01.png",
        ),
        (
            Box::new(|d| {
                std::fs::copy(d.join("target.png"), d.join("layers/00.png"))
                    .map(|_| ())
                    .unwrap()
            }),
            "layer image is 64×64",
        ),
        (
            Box::new(|d| edit_design(d, |v| v["layers"].as_array_mut().unwrap().truncate(2))),
            "2 layer images",
        ),
        (
            Box::new(|d| edit_design(d, |v| v["format"] = "other/1".into())),
            "format",
        ),
        (
            Box::new(|d| std::fs::write(d.join("design.json"), b"{").unwrap()),
            "design.json",
        ),
        (
            Box::new(|d| edit_design(d, |v| v["scene"]["layers"][0]["z"] = (-1.0).into())),
            "layers[0].z",
        ),
    ];
    for (edit, needle) in cases {
        let d = tmp.path().join("d");
        let _ = std::fs::remove_dir_all(&d);
        write_design(&d, &scene, 11);
        edit(&d);
        design_readers_refuse(tmp.path(), needle);
    }
}

// ---- 7: bounded work (issue item 7) ----

/// A scene of `lights` point lights in a square over the `small` preset, `pixels`² screen
/// pixels and three layers.
fn point_scene(lights: usize, pixels: usize) -> Scene {
    small_with(|s| {
        let n = (lights as f64).sqrt() as usize;
        let at = |i: usize| -150.0 + 300.0 * (i as f64 + 0.5) / n as f64;
        s.lights = Lights::Points((0..n * n).map(|i| [at(i % n), at(i / n), 1200.0]).collect());
        s.screen.pixels = [pixels, pixels];
        while s.layers.len() < 3 {
            let mut l = s.layers[0].clone();
            l.z = 300.0 + 200.0 * s.layers.len() as f64;
            s.layers.push(l);
        }
    })
}

/// Wall seconds of one `softshadow render` of design folder `d` (the render time the limit's
/// slack is counted in, measured on the machine as loaded now).
fn render_seconds(dir: &Path, d: &str) -> f64 {
    let t = Instant::now();
    ok(&bounded(
        dir,
        &["render", "--design", d, "-o", "r.png"],
        300,
        None,
        &[],
    ));
    t.elapsed().as_secs_f64()
}

fn timed(dir: &Path, args: &[&str]) -> (Output, f64) {
    let t = Instant::now();
    let out = bounded(dir, args, 300, None, &[]);
    (out, t.elapsed().as_secs_f64())
}

#[test]
fn optimize_holds_its_time_limit_with_the_designs_images_at_scale() {
    // 2048 point lights × 256² pixels × 3 layers: one render is 4·10⁸ ray tests (seconds).
    // Before, the limit covered only the optimiser's loop: its levels' engines and the
    // design's three cumulative renders came on top, about five renders past the limit.
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.json"), point_scene(2048, 256).to_json()).unwrap();
    let horse = fixtures().join("horse.png");
    let args = argv(
        "optimize --scene s.json --target {}",
        &[horse.to_str().unwrap()],
    );
    let (out, wall) = timed(
        tmp.path(),
        &[&args[..], &["-o", "o", "--time-limit", "0.5"]].concat(),
    );
    ok(&out);
    let render = render_seconds(tmp.path(), "o");
    // The bound is 10 % of the limit plus one render; twice that and a second of process
    // start and PNG writing keep the test about hangs, not speed.
    assert!(
        wall <= 0.55 + 2.0 * render + 1.0,
        "optimize --time-limit 0.5 took {wall:.1} s, one render {render:.1} s"
    );
}

#[test]
fn run_holds_its_time_limit_post_processing_included() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.json"), point_scene(1024, 256).to_json()).unwrap();
    let horse = fixtures().join("horse.png");
    let (out, wall) = timed(
        tmp.path(),
        &argv(
            "run {} --scene s.json -o r --time-limit 1",
            &[horse.to_str().unwrap()],
        ),
    );
    ok(&out);
    let render = render_seconds(tmp.path(), "r/postprocess");
    // Out of time, a run still builds post-processing's engine (which also gives the
    // optimised design's shadow) and runs its indecisive test, about two renders; the final
    // shadow comes from that engine, the export reuses it, and the report leaves out its
    // tolerance section (23 renders here). The bound allows three times those two renders,
    // plus 3 s for the export's meshes, sheets and glTF and the process: slack for a loaded
    // 2-core machine, so this catches a run that ignores its limit, not a slow one (the
    // measured overruns: docs/reliability.md). Before the limit covered every stage, 111 s.
    assert!(
        wall <= 1.1 + 6.0 * render + 3.0,
        "run --time-limit 1 took {wall:.1} s, one render {render:.1} s"
    );
    let d = softshadow::design::read_design(&tmp.path().join("r/postprocess")).unwrap();
    assert!(d.layers.iter().all(softshadow::postprocess::is_one_piece));
}

/// A design of one 4096² layer with random blockers (10 %): about 780 000 floating pieces.
fn speckled_design(dir: &Path) {
    let scene = small_with(|s| {
        s.layers.truncate(1);
        s.layers[0].cells = [4096, 4096];
        s.screen.pixels = [1024, 1024];
    });
    let mut rng = Rng::new(7);
    let mut g = LayerGrid::open_for(&scene.layers[0]);
    for b in g.blocker.iter_mut() {
        *b = rng.chance(0.1);
    }
    let d = softshadow::testkit::design(scene.clone(), vec![g]);
    d.to_files(&Renderer::new(&scene)).commit(dir).unwrap();
}

#[test]
fn postprocess_of_a_4096_cell_layer_holds_its_time_limit_and_stays_valid() {
    // Before: no time limit, past 40 s at 2.9 GB (the search graph of 16.7 M cells).
    let tmp = tempfile::tempdir().unwrap();
    speckled_design(&tmp.path().join("d"));
    let render = render_seconds(tmp.path(), "d");
    let (out, wall) = timed(
        tmp.path(),
        &argv("postprocess --design d -o p --time-limit 2", &[]),
    );
    ok(&out);
    // The passes over every cell before the search (the engine, finding the pieces) are not
    // interruptible: a few renders' worth at this size.
    assert!(
        wall <= 2.2 + 6.0 * render + 3.0,
        "postprocess --time-limit 2 took {wall:.1} s, one render {render:.1} s"
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning: a large scene") && err.contains("GiB"),
        "{err}"
    );
    let report = std::fs::read_to_string(tmp.path().join("p/postprocess.json")).unwrap();
    assert!(report.contains("\"time_limit_reached\": true"), "{report}");
    assert!(
        report.contains("removed_unsearched"),
        "the pieces not searched are counted"
    );
    let d = softshadow::design::read_design(&tmp.path().join("p")).unwrap();
    assert!(softshadow::postprocess::is_one_piece(&d.layers[0]));
}

#[test]
fn a_scene_beyond_the_memory_cap_is_refused_before_any_work() {
    // Inside the ray-test cap (65 536 × 1 pixels × 65 536 lights × 40 layers = 1.7·10¹¹), but
    // its ray tables alone would be about 1.4 TB.
    let tmp = tempfile::tempdir().unwrap();
    let scene = small_with(|s| {
        s.screen.pixels = [65_536, 1];
        s.screen.size = [400.0, 400.0 / 65_536.0];
        s.lights = Lights::Points(
            (0..65_536)
                .map(|i| [(i % 256) as f64 - 128.0, (i / 256) as f64 - 128.0, 1200.0])
                .collect(),
        );
        s.layers = testkit::layer_stack(&s.layers[0], 40, [100.0, 20.0], [4, 4]);
    });
    std::fs::write(tmp.path().join("s.json"), scene.to_json()).unwrap();
    let horse = fixtures().join("horse.png");
    let t0 = Instant::now();
    let args = argv(
        "optimize --scene s.json --target {} -o o",
        &[horse.to_str().unwrap()],
    );
    let out = bounded(tmp.path(), &args, 20, None, &[]);
    assert_user_error(&out, "GiB of memory");
    assert!(t0.elapsed() < Duration::from_secs(10), "refused up front");
    assert!(!tmp.path().join("o").exists());
}

// ---- the Goals: old outputs intact, a kill at each rename, whole run folders deterministic ----

#[test]
fn every_refused_reproducer_leaves_an_earlier_output_folder_intact() {
    // Items 1, 2, 5, 6 and 10 against an existing output folder K: one line, a non-zero exit,
    // under 5 s and 500 MB each, and K exactly as the earlier good export left it.
    let tmp = tempfile::tempdir().unwrap();
    write_design(&tmp.path().join("good"), &preset("small").unwrap(), 11);
    ok(&run_in(
        tmp.path(),
        &["export", "--design", "good", "-o", "K"],
    ));
    let before = snapshot(&tmp.path().join("K"));
    let high = small_with(|s| {
        if let Lights::Grid(g) = &mut s.lights {
            g.z = 1e8;
        }
    });
    write_design(&tmp.path().join("high"), &high, 12);
    let far = small_with(|s| s.layers[0].center = [1e9, 1e9]);
    write_design(&tmp.path().join("far"), &far, 13);
    let huge = small_with(|s| s.layers[2].size = [1e308, 1e308]);
    write_design(&tmp.path().join("huge"), &huge, 14);
    write_design(&tmp.path().join("escape"), &preset("small").unwrap(), 15);
    edit_design(&tmp.path().join("escape"), |v| {
        v["layers"][0] = "../good/layers/00.png".into()
    });
    for (args, needle) in [
        (
            vec!["export", "--design", "high", "-o", "K"],
            "lights.grid.z",
        ),
        (
            vec!["export", "--design", "high", "-o", "K", "--lego"],
            "lights.grid.z",
        ),
        (vec!["export", "--design", "far", "-o", "K"], "layers[0]"),
        (vec!["export", "--design", "huge", "-o", "K"], "layers[2]"),
        (
            vec!["export", "--design", "escape", "-o", "K"],
            "relative path inside",
        ),
        (
            vec!["postprocess", "--design", "escape", "-o", "K"],
            "relative path inside",
        ),
        (
            argv("export --design good -o K --thickness 1e308", &[]),
            "--thickness",
        ),
        (
            argv("export --design good -o K --page 1e308x1e308", &[]),
            "--page",
        ),
        (
            argv("export --design good -o K --frame-width 1e308", &[]),
            "--frame-width",
        ),
    ] {
        let out = bounded(tmp.path(), &args, 5, Some(500), &[]);
        assert_user_error(&out, needle);
        assert_eq!(snapshot(&tmp.path().join("K")), before, "{args:?}");
    }
}

#[test]
fn a_kill_at_each_rename_into_a_new_folder_leaves_nothing_or_the_new_one() {
    // The first commit to a folder renames the staging folder in (one rename): killed before
    // it, no folder; after it, the complete new one. Either way the next commit cleans up.
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = references(tmp.path());
    for (points, new_in_place) in [("commit-staged", false), ("commit-swapped", true)] {
        let k = tmp.path().join("N");
        let _ = std::fs::remove_dir_all(&k);
        let out = bounded(
            tmp.path(),
            &["export", "--design", "d2", "-o", "N"],
            20,
            None,
            &[(FAILPOINT_ENV, points)],
        );
        assert!(!out.status.success(), "{points}: the failpoint aborts");
        if new_in_place {
            assert_eq!(snapshot(&k), b, "{points}");
        } else {
            assert!(!k.exists(), "{points}: a folder appeared");
        }
        ok(&run_in(
            tmp.path(),
            &["export", "--design", "d3", "-o", "N"],
        ));
        assert_eq!(snapshot(&k), a, "{points}");
        let left = staged(tmp.path(), "N");
        assert!(left.is_empty(), "{points}: left {left:?}");
    }
}

/// `report.html` with every figure in seconds (`<b>0.9 s</b>`, `>0.9 s<`) and the listed size
/// of `convergence.svg` blanked: the time shown and the svg (drawn against time) are listed
/// timing fields.
fn without_seconds(html: &str) -> String {
    let svg = "convergence.svg</a> <small>";
    let html = match html.find(svg) {
        Some(at) => {
            let from = at + svg.len();
            let to = html[from..].find("</small>").map_or(from, |n| from + n);
            format!("{}{}", &html[..from], &html[to..])
        }
        None => html.to_string(),
    };
    let mut out = String::with_capacity(html.len());
    let mut rest = html.as_str();
    while let Some(at) = rest.find(" s<") {
        let head = &rest[..at];
        let keep = head.trim_end_matches(|c: char| c.is_ascii_digit() || c == '.');
        out.push_str(keep);
        if keep.len() < head.len() {
            out.push('T');
        }
        out.push_str(" s<");
        rest = &rest[at + 3..];
    }
    out.push_str(rest);
    out
}

#[test]
fn identical_run_folders_at_different_thread_counts_differ_only_in_timing_fields() {
    // The whole `run` folder (optimise, post-process, export, report), no time limit: every
    // file byte-identical at 1 and 2 threads except the fields docs/reliability.md lists.
    let tmp = tempfile::tempdir().unwrap();
    let horse = fixtures().join("horse.png");
    for (dir, threads) in [("t1", "1"), ("t2", "2")] {
        let args = argv(
            "run {} --preset small --seed 3 -o {}",
            &[horse.to_str().unwrap(), dir],
        );
        ok(&bounded(
            tmp.path(),
            &args,
            120,
            None,
            &[("RAYON_NUM_THREADS", threads)],
        ));
    }
    let (a, b) = (tmp.path().join("t1"), tmp.path().join("t2"));
    let files = files_under(&a);
    assert_eq!(files, files_under(&b));
    assert!(files.iter().any(|f| f.starts_with("export/")), "{files:?}");
    let normal = |d: &Path, f: &str| -> Vec<u8> {
        let bytes = std::fs::read(d.join(f)).unwrap();
        if f.ends_with("design.json") || f.ends_with("postprocess.json") {
            let mut v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
            for p in [
                "/provenance/seconds",
                "/provenance/postprocess/seconds",
                "/seconds",
            ] {
                if let Some(x) = v.pointer_mut(p) {
                    *x = serde_json::Value::Null;
                }
            }
            serde_json::to_vec(&v).unwrap()
        } else if f.ends_with("convergence.csv") {
            let text = String::from_utf8(bytes).unwrap();
            let rows = text.lines().map(|l| {
                let mut c: Vec<&str> = l.split(',').collect();
                c.remove(1);
                c.join(",") + "\n"
            });
            rows.collect::<String>().into_bytes()
        } else if f == "report.html" {
            without_seconds(&String::from_utf8(bytes).unwrap()).into_bytes()
        } else {
            bytes
        }
    };
    let mut compared = 0;
    for f in files.iter().filter(|f| !f.ends_with("convergence.svg")) {
        assert!(normal(&a, f) == normal(&b, f), "{f} differs beyond timing");
        compared += 1;
    }
    assert!(compared > 20, "{compared} files");
}

// ---- the audit of 17 December: what the contract's clauses and odd inputs found ----

/// `NaN`, `Infinity` and numbers beyond a double's range are not JSON numbers, so serde said
/// only "expected value at line 1 column 195"; a `lights` object with neither or both kinds
/// said the same. Each is now named by its field and rule.
#[test]
fn non_finite_numbers_and_light_kinds_are_named_by_their_field() {
    let tmp = tempfile::tempdir().unwrap();
    let small = preset("small").unwrap().to_json();
    let v: serde_json::Value = serde_json::from_str(&small).unwrap();
    let with = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut v = v.clone();
        edit(&mut v);
        v.to_string()
    };
    let grid = v["lights"]["grid"].clone();
    let cases = [
        (
            "nan",
            small.replacen("300.0", "NaN", 1),
            "layers[0].z: NaN is not a finite number",
        ),
        (
            "inf",
            small.replacen("320.0", "-Infinity", 1),
            "lights.grid.size[0]: -Infinity is not a finite number",
        ),
        (
            "huge",
            small.replacen("1200.0", "1e400", 1),
            "lights.grid.z: 1e400 is out of range",
        ),
        (
            "no-kind",
            with(&|v| v["lights"] = serde_json::json!({})),
            "lights: must hold exactly one of `grid` or `points`, found none",
        ),
        (
            "both-kinds",
            with(&|v| {
                v["lights"] = serde_json::json!({"grid": grid, "points": [[0.0, 0.0, 900.0]]})
            }),
            "lights: must hold exactly one of `grid` or `points`, found `grid`, `points`",
        ),
    ];
    for (name, text, needle) in cases {
        let file = format!("{name}.json");
        std::fs::write(tmp.path().join(&file), text).unwrap();
        let out = bounded(tmp.path(), &["scene", "--check", &file], 5, None, &[]);
        assert_user_error(&out, needle);
    }
}

/// Two layers at one height are one plane in the ideal model (accepted, and they render as
/// one), but two printed slabs or film sheets cannot be in one place: with a build the scene
/// is refused, naming the second layer's height. Before, it was accepted and exported three
/// slabs in the same space.
#[test]
fn layers_sharing_a_height_are_refused_only_with_a_build() {
    let tmp = tempfile::tempdir().unwrap();
    let mut s = preset("small").unwrap();
    for l in &mut s.layers {
        l.z = 200.0;
    }
    std::fs::write(tmp.path().join("ideal.json"), s.to_json()).unwrap();
    ok(&bounded(
        tmp.path(),
        &["scene", "--check", "ideal.json"],
        5,
        None,
        &[],
    ));
    for build in [
        r#"{"printed": {"thickness": 1.2, "growth": 0.2}}"#,
        r#"{"film": {"thickness": 0.1, "blocker_transmittance": 0.05}}"#,
    ] {
        let mut v: serde_json::Value = serde_json::from_str(&s.to_json()).unwrap();
        v["build"] = serde_json::from_str(build).unwrap();
        std::fs::write(tmp.path().join("built.json"), v.to_string()).unwrap();
        let out = bounded(
            tmp.path(),
            &["scene", "--check", "built.json"],
            5,
            None,
            &[],
        );
        assert_user_error(&out, "layers[1].z: 200 is the height of layers[0] too");
        let out = bounded(
            tmp.path(),
            &["run", "--scene", "built.json", "-o", "r"],
            5,
            None,
            &[],
        );
        assert_user_error(&out, "layers[1].z");
        assert!(!tmp.path().join("r").exists());
    }
}

/// An earlier result the user made read-only (`chmod -R a-w`) is kept: the rename that
/// replaces a folder or file needs only its parent's permission (and root needs none), so it
/// used to be swapped out. Now it is refused before any work, with one line, and the old
/// bytes stay; made writable again, it is replaced as usual.
#[test]
fn read_only_earlier_results_are_kept() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("d");
    write_design(&d, &preset("small").unwrap(), 5);
    let set_mode = |p: &Path, mode: u32| {
        std::fs::set_permissions(p, std::fs::Permissions::from_mode(mode)).unwrap()
    };
    ok(&run_in(
        tmp.path(),
        &argv("postprocess --design d -o pp --time-limit 5", &[]),
    ));
    let pp = tmp.path().join("pp");
    let before = snapshot(&pp);
    set_mode(&pp, 0o555);
    let out = bounded(
        tmp.path(),
        &["postprocess", "--design", "d", "-o", "pp"],
        5,
        None,
        &[],
    );
    assert_user_error(&out, "pp: cannot write output, it is read-only");
    assert!(snapshot(&pp) == before, "the read-only folder was changed");
    assert_eq!(staged(tmp.path(), "pp"), Vec::<String>::new());
    set_mode(&pp, 0o755);
    ok(&run_in(
        tmp.path(),
        &argv("postprocess --design d -o pp --time-limit 5", &[]),
    ));

    let shot = tmp.path().join("shot.png");
    std::fs::write(&shot, b"kept").unwrap();
    set_mode(&shot, 0o444);
    let out = bounded(
        tmp.path(),
        &["render", "--design", "d", "-o", "shot.png"],
        5,
        None,
        &[],
    );
    assert_user_error(&out, "shot.png: cannot write output, it is read-only");
    assert_eq!(std::fs::read(&shot).unwrap(), b"kept");
    set_mode(&shot, 0o644);
    ok(&run_in(
        tmp.path(),
        &argv("render --design d -o shot.png", &[]),
    ));
    assert_ne!(std::fs::read(&shot).unwrap(), b"kept");
}

/// `softshadow scene ... | head` closes the pipe before the scene is printed: that is not an
/// error of the command, and it used to be a panic with a backtrace (`println!` on a closed
/// pipe), exit 101. A scene larger than a pipe's buffer makes the write meet the closed pipe
/// whatever the timing.
#[test]
fn printing_a_scene_into_a_closed_pipe_is_not_a_panic() {
    let tmp = tempfile::tempdir().unwrap();
    let mut s = preset("small").unwrap();
    s.lights = Lights::Points(
        (0..20_000)
            .map(|n| [n as f64 * 0.01, 0.0, 1000.0])
            .collect(),
    );
    std::fs::write(tmp.path().join("big.json"), s.to_json()).unwrap();
    let mut child = bin()
        .args(["scene", "--check", "big.json"])
        .current_dir(tmp.path())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_ne!(out.status.code(), Some(101), "{err}");
}

/// A full standard output (`> file` on a full disk) is an error of the command, one line and
/// exit 1: not ignored as a closed pipe is (the JSON would be cut short silently), not a panic.
#[test]
#[cfg(target_os = "linux")]
fn a_full_standard_output_is_one_error_line() {
    let full = std::fs::File::create("/dev/full").unwrap();
    let out = bin()
        .args(["scene", "--preset", "small"])
        .stdout(full)
        .output()
        .unwrap();
    assert_user_error(&out, "standard output: No space left on device");
}

/// A small PNG of a large flat picture (30 megapixels in 40 KB) is a valid target and must
/// load within a modest memory bound: the whole picture used to be converted to 12-byte RGB
/// floats at once (0.36 GB here, 1.2 GB at the 100-megapixel cap), beside its luminance and a
/// copy of the crop, and under 400 MB of address space the old binary panicked inside the
/// image crate. Now it is converted a strip of rows at a time and cropped as a view; the
/// target is the same to the bit (checked against the old binary on nine pictures).
#[test]
fn a_large_flat_target_loads_within_a_memory_bound() {
    let tmp = tempfile::tempdir().unwrap();
    let img = image::GrayImage::from_pixel(5500, 5500, image::Luma([128]));
    img.save(tmp.path().join("flat.png")).unwrap();
    let out = bounded(
        tmp.path(),
        &[
            "optimize",
            "--preset",
            "small",
            "--target",
            "flat.png",
            "-o",
            "o",
            "--time-limit",
            "2",
        ],
        60,
        Some(400),
        &[],
    );
    ok(&out);
    // sRGB level 128 everywhere: the target is that one level.
    let target = crate::gray(&tmp.path().join("o/target.png"));
    assert!(target.iter().all(|&v| v == target[0]), "a flat target");
}

/// A limited run leaves half its free time to post-processing: out of time, post-processing
/// removes the floating pieces it has not searched, and when the optimiser had taken nearly
/// all the limit that wiped out the picture. `run --preset paper-fig10 --time-limit 10` of the
/// embedded portrait: optimised 20.2 and 20.5 dB, post-processed 13.8 and 9.9 dB with the old
/// budget; 20.4 dB and 20.0 dB in both runs beside them with this one (17 Dec, load about 6;
/// `paper-fig10` at 30 s on another picture: 9.9 to 15.2 dB after 24.0 dB in four runs, now
/// 23.7 to 23.9 dB).
#[test]
fn a_limited_run_leaves_post_processing_the_time_to_keep_the_picture() {
    let tmp = tempfile::tempdir().unwrap();
    let out = bounded(
        tmp.path(),
        &argv("run --preset paper-fig10 --time-limit 10 -o r", &[]),
        120,
        None,
        &[],
    );
    ok(&out);
    let psnr = |d: &str| {
        crate::json(&tmp.path().join(format!("r/{d}/design.json")))["metrics"]["psnr_db"]
            .as_f64()
            .unwrap()
    };
    let (optimised, postprocessed) = (psnr("optimize"), psnr("postprocess"));
    // The mechanism, beside the outcome: the optimiser stops by half the limit (6.2 s of 10
    // with the old budget, 3.2 s with this one, 17 Dec, load about 3). Either holding passes,
    // so that a loaded machine slowing post-processing's search alone does not fail the test.
    let design = crate::json(&tmp.path().join("r/optimize/design.json"));
    let seconds = design["provenance"]["seconds"].as_f64().unwrap();
    assert!(
        postprocessed > optimised - 2.0 || seconds <= 5.0,
        "post-processing out of time lost the picture: {optimised:.2} dB optimised in \
         {seconds:.1} s, {postprocessed:.2} dB post-processed"
    );
}
