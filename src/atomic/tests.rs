//! Unit tests of atomic output: commits, refusals, stale files and single-file writes.

use super::*;

fn set(files: &[(&str, &str)]) -> FileSet {
    let mut s = FileSet::new();
    for (p, b) in files {
        s.add(*p, b.as_bytes().to_vec());
    }
    s
}

#[test]
fn commit_writes_all_files() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("out");
    set(&[("a.txt", "a"), ("sub/b.txt", "b")])
        .commit(&dir)
        .unwrap();
    assert_eq!(fs::read(dir.join("sub/b.txt")).unwrap(), b"b");
    assert!(dir.join(MARKER).is_file());
    assert_eq!(
        fs::read_dir(tmp.path()).unwrap().count(),
        1,
        "no staging folder left"
    );
}

#[test]
fn commit_into_missing_parent_fails_cleanly() {
    let tmp = tempfile::tempdir().unwrap();
    assert!(
        set(&[("a.txt", "a")])
            .commit(&tmp.path().join("no/such/out"))
            .is_err()
    );
    assert_eq!(fs::read_dir(tmp.path()).unwrap().count(), 0);
}

#[test]
fn recommit_leaves_no_stale_file_on_either_path() {
    for forced in [false, true] {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("out");
        set(&[("a.txt", "1"), ("sub/old.txt", "1")])
            .commit(&dir)
            .unwrap();
        let second = set(&[("a.txt", "2")]);
        let out = check_out_dir(&dir).unwrap();
        let staging = out.sibling("staging", 7);
        second.stage(&staging).unwrap();
        swap(&out, &staging, &out.path(), 7, !forced).unwrap();
        assert_eq!(fs::read(dir.join("a.txt")).unwrap(), b"2");
        assert!(
            !dir.join("sub").exists(),
            "stale folder of the first commit"
        );
        assert_eq!(fs::read_dir(tmp.path()).unwrap().count(), 1);
    }
}

#[test]
fn foreign_folders_are_refused_and_untouched() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("mine");
    fs::create_dir(&dir).unwrap();
    fs::write(dir.join("photo.jpg"), b"x").unwrap();
    let e = set(&[("a.txt", "a")]).commit(&dir).unwrap_err();
    assert!(e.to_string().contains(MARKER), "{e}");
    // The message names the folder, once.
    let named = format!("{}: cannot write: ", dir.display());
    assert!(e.to_string().starts_with(&named), "{e}");
    assert_eq!(
        e.to_string().matches(&*dir.to_string_lossy()).count(),
        1,
        "{e}"
    );
    assert_eq!(fs::read(dir.join("photo.jpg")).unwrap(), b"x");
    // An empty folder is fine.
    let empty = tmp.path().join("empty");
    fs::create_dir(&empty).unwrap();
    set(&[("a.txt", "a")]).commit(&empty).unwrap();
    // A symbolic link, dangling or not, is refused.
    std::os::unix::fs::symlink(tmp.path().join("nowhere"), tmp.path().join("link")).unwrap();
    let e = set(&[("a.txt", "a")])
        .commit(&tmp.path().join("link"))
        .unwrap_err();
    assert!(e.to_string().contains("symbolic link"), "{e}");
}

#[test]
fn write_file_errors_name_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("no/such/o.png");
    let e = write_file(&path, b"png").unwrap_err();
    assert_eq!(e.path, path);
    assert_eq!(e.error.kind(), io::ErrorKind::NotFound);
    let named = format!("{}: cannot write: ", path.display());
    assert!(e.to_string().starts_with(&named), "{e}");
}

#[test]
fn write_file_removes_temporary_files_of_dead_processes() {
    let tmp = tempfile::tempdir().unwrap();
    // Both the old name and tempfile's `PID-random` one are cleaned.
    let stale = tmp.path().join(".o.png.tmp-4999999");
    let stale2 = tmp.path().join(".o.png.tmp-4999999-Ab3dE9");
    fs::write(&stale, b"half").unwrap();
    fs::write(&stale2, b"half").unwrap();
    write_file(&tmp.path().join("o.png"), b"png").unwrap();
    assert!(!stale.exists() && !stale2.exists());
    assert_eq!(fs::read_dir(tmp.path()).unwrap().count(), 1);
    assert_eq!(fs::read(tmp.path().join("o.png")).unwrap(), b"png");
}

#[test]
fn write_file_gives_the_mode_of_an_ordinary_file() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let (ours, plain) = (tmp.path().join("a"), tmp.path().join("b"));
    write_file(&ours, b"x").unwrap();
    fs::write(&plain, b"x").unwrap();
    let mode = |p: &Path| fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode(&ours), mode(&plain));
}

#[test]
fn stale_staging_of_dead_processes_is_cleaned_and_old_folders_restored() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("out");
    set(&[("a.txt", "1")]).commit(&dir).unwrap();
    // A pid above the kernel's pid_max (4 194 304) is never alive.
    let dead = 4_999_999;
    let out = check_out_dir(&dir).unwrap();
    fs::create_dir(out.sibling("staging", dead)).unwrap();
    fs::write(out.sibling("staging", dead).join("x"), b"x").unwrap();
    set(&[("a.txt", "2")]).commit(&dir).unwrap();
    assert_eq!(fs::read_dir(tmp.path()).unwrap().count(), 1);
    // A dead process's set-aside old folder with nothing in its place comes back.
    fs::rename(&dir, out.sibling("old", dead)).unwrap();
    let other = tmp.path().join("other");
    set(&[("b.txt", "b")]).commit(&other).unwrap();
    assert!(!dir.exists(), "only commits to the same folder restore it");
    check_out_dir(&dir).unwrap().clean_stale();
    assert_eq!(fs::read(dir.join("a.txt")).unwrap(), b"2");
}
