//! Atomic output: a command's output folder appears complete or not at all, a failed or killed
//! run never replaces a good earlier result, and no file of an earlier run survives a new one
//! (the guarantees are spelled out in `docs/reliability.md`).
//!
//! A [`FileSet`] is built in memory by the stages, then [`FileSet::commit`] writes the whole
//! folder into a staging folder beside the destination (same parent, so the same filesystem)
//! and swaps it in: on Linux with one `renameat2(RENAME_EXCHANGE)`, elsewhere (or where the
//! filesystem refuses the exchange) by renaming the old folder aside and the new one in. Every
//! folder it writes carries a [`MARKER`] file; a non-empty folder without one is not
//! softshadow's and is refused, never replaced. Staging and set-aside folders of processes that
//! died are cleaned (or, for a set-aside old folder whose replacement never arrived, restored)
//! by the next commit to the same destination.
//!
//! For tests, the environment variable [`FAILPOINT_ENV`] (read only here, only during a commit)
//! aborts the process at a named point of the commit, as a `kill -9` would.

use std::ffi::OsString;
use std::fs;
use std::io::{self, Write};
use std::path::{Component, Path, PathBuf};

/// The file in every output folder that names it as softshadow's.
pub const MARKER: &str = ".softshadow-output";
const MARKER_TEXT: &[u8] =
    b"This folder was written by softshadow; a later softshadow run may replace all of it.\n";

/// Comma-separated failpoints: `commit-writing` (in the middle of the staging writes: half the
/// files written, the next one half), `commit-syncing` (every file written, half of them
/// synced), `commit-staged` (the new folder is staged, nothing swapped yet), `commit-aside`
/// (two-rename path only: the old folder is renamed aside, the new one not yet in),
/// `commit-swapped` (the new folder is in place, the old one not yet removed) abort the
/// process there; `commit-no-exchange` makes the commit use the two-rename path.
pub const FAILPOINT_ENV: &str = "SOFTSHADOW_FAILPOINT";

fn failpoint_set(name: &str) -> bool {
    std::env::var(FAILPOINT_ENV)
        .map(|v| v.split(',').any(|p| p.trim() == name))
        .unwrap_or(false)
}

fn failpoint(name: &str) {
    if failpoint_set(name) {
        std::process::abort();
    }
}

fn err(kind: io::ErrorKind, msg: impl Into<String>) -> io::Error {
    io::Error::new(kind, msg.into())
}

/// A [`FileSet::commit`] or [`write_file`] that failed: the folder or file it was for, and why
/// (`DIR: cannot write: …`), so that every caller's message names it without wrapping it.
#[derive(Debug, thiserror::Error)]
#[error("{}: cannot write: {error}", path.display())]
pub struct WriteError {
    pub path: PathBuf,
    pub error: io::Error,
}

impl WriteError {
    fn at(path: &Path) -> impl FnOnce(io::Error) -> WriteError + '_ {
        move |error| WriteError {
            path: path.to_path_buf(),
            error,
        }
    }
}

/// Files to write, by path relative to the destination folder.
#[derive(Debug, Default, Clone)]
pub struct FileSet {
    pub files: Vec<(String, Vec<u8>)>,
}

/// An output folder resolved for a commit: its parent (canonical, existing) and its name.
#[derive(Debug, Clone)]
pub struct OutDir {
    parent: PathBuf,
    name: OsString,
}

impl OutDir {
    /// The folder's full path.
    pub fn path(&self) -> PathBuf {
        self.parent.join(&self.name)
    }

    /// `.NAME.KIND-PID` beside the folder.
    fn sibling(&self, kind: &str, pid: u32) -> PathBuf {
        let mut n = OsString::from(".");
        n.push(&self.name);
        n.push(format!(".{kind}-{pid}"));
        self.parent.join(n)
    }

    /// Remove staging folders of dead processes; restore an old folder set aside by a process
    /// that died before its new folder arrived. Best effort: a failure here never fails a run.
    fn clean_stale(&self) {
        let Ok(entries) = fs::read_dir(&self.parent) else {
            return;
        };
        let prefix = format!(".{}.", self.name.to_string_lossy());
        let me = std::process::id();
        for e in entries.flatten() {
            let file = e.file_name().to_string_lossy().into_owned();
            let Some(rest) = file.strip_prefix(&prefix) else {
                continue;
            };
            let Some((kind, pid)) = rest.split_once('-') else {
                continue;
            };
            let Ok(pid) = pid.parse::<u32>() else {
                continue;
            };
            if !matches!(kind, "staging" | "old") || pid == me || process_alive(pid) {
                continue;
            }
            let path = e.path();
            let target = self.path();
            if kind == "old" && fs::symlink_metadata(&target).is_err() {
                let _ = fs::rename(&path, &target);
            } else {
                let _ = fs::remove_dir_all(&path);
            }
        }
    }
}

/// Whether process `pid` may still be running (and own its staging folder). Without `/proc`
/// nothing can be known, so every process counts as alive and nothing is removed.
fn process_alive(pid: u32) -> bool {
    if !Path::new("/proc/self").exists() {
        return true;
    }
    Path::new(&format!("/proc/{pid}")).exists()
}

/// Check that `dir` can receive a folder commit, before any work: its parent exists and may be
/// written; `dir` is missing, or an empty folder, or a folder that carries the [`MARKER`] and
/// is not read-only; it is not a symbolic link (dangling or not) and not a mount point. The
/// messages do not repeat the path.
pub fn check_out_dir(dir: &Path) -> io::Result<OutDir> {
    use std::os::unix::fs::MetadataExt;
    let (parent, name) = match (dir.parent(), dir.file_name()) {
        (Some(p), Some(n))
            if !matches!(dir.components().next_back(), Some(Component::ParentDir)) =>
        {
            let p = if p.as_os_str().is_empty() {
                Path::new(".")
            } else {
                p
            };
            if !p.is_dir() {
                return Err(err(
                    io::ErrorKind::NotFound,
                    format!("folder {} does not exist", p.display()),
                ));
            }
            (fs::canonicalize(p)?, n.to_os_string())
        }
        // "." , "..", "a/..", "/": resolve the folder itself.
        _ => {
            let full = fs::canonicalize(dir)?;
            match (full.parent(), full.file_name()) {
                (Some(p), Some(n)) => (p.to_path_buf(), n.to_os_string()),
                _ => {
                    return Err(err(
                        io::ErrorKind::InvalidInput,
                        "the root folder cannot be an output folder",
                    ));
                }
            }
        }
    };
    let out = OutDir { parent, name };
    writable_folder(&out.parent)?;
    let path = out.path();
    match fs::symlink_metadata(&path) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(out),
        Err(e) => Err(e),
        Ok(m) if m.file_type().is_symlink() => Err(err(
            io::ErrorKind::InvalidInput,
            "it is a symbolic link; give the folder itself",
        )),
        Ok(m) if !m.is_dir() => Err(err(
            io::ErrorKind::AlreadyExists,
            "it exists and is not a folder",
        )),
        Ok(m) => {
            let pm = fs::metadata(&out.parent)?;
            if m.dev() != pm.dev() || m.ino() == pm.ino() {
                return Err(err(
                    io::ErrorKind::InvalidInput,
                    "it is a mount point, which cannot be replaced atomically; give a folder inside it",
                ));
            }
            let ours = fs::symlink_metadata(path.join(MARKER)).is_ok_and(|m| m.is_file());
            if !ours && fs::read_dir(&path)?.next().is_some() {
                return Err(err(
                    io::ErrorKind::AlreadyExists,
                    format!(
                        "it is a non-empty folder that softshadow did not write (no {MARKER} file); \
                         refusing to replace it, give a new or empty folder"
                    ),
                ));
            }
            kept_if_read_only(&path, &m, "folder")?;
            Ok(out)
        }
    }
}

/// Check that a single output file can be written with [`write_file`], before any work: its
/// folder exists and may be written, the path is not a folder and, when it exists, is not
/// read-only. The messages do not repeat the path.
pub fn check_out_file(path: &Path) -> io::Result<()> {
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
    let parent = parent.unwrap_or(Path::new("."));
    if !parent.is_dir() {
        let msg = format!("folder {} does not exist", parent.display());
        return Err(err(io::ErrorKind::NotFound, msg));
    }
    if path.is_dir() {
        return Err(err(io::ErrorKind::AlreadyExists, "it is a folder"));
    }
    writable_folder(parent)?;
    if let Ok(m) = fs::metadata(path) {
        kept_if_read_only(path, &m, "file")?;
    }
    Ok(())
}

/// Refuse, before any work, a folder this process may not create files in: the commit would
/// fail only after the work.
fn writable_folder(dir: &Path) -> io::Result<()> {
    use rustix::fs::{Access, access};
    access(dir, Access::WRITE_OK | Access::EXEC_OK).map_err(|_| {
        err(
            io::ErrorKind::PermissionDenied,
            format!("folder {} is not writable", dir.display()),
        )
    })
}

/// An existing output that is read-only (no write permission bit at all, as `chmod a-w`
/// leaves it, or none this process has) is a result someone chose to keep: refuse to replace
/// it. The rename that replaces it needs only its folder's permission (and root needs none),
/// so without this check it would be swapped out whatever its own mode says.
fn kept_if_read_only(path: &Path, m: &fs::Metadata, what: &str) -> io::Result<()> {
    use rustix::fs::{Access, access};
    let why = if m.permissions().readonly() {
        "it is read-only"
    } else if access(path, Access::WRITE_OK).is_err() {
        "this user may not write it"
    } else {
        return Ok(());
    };
    Err(err(
        io::ErrorKind::PermissionDenied,
        format!("{why}; refusing to replace it (make it writable or give another {what})"),
    ))
}

impl FileSet {
    pub fn new() -> FileSet {
        FileSet::default()
    }

    /// Add (or replace) a file.
    pub fn add(&mut self, rel: impl Into<String>, bytes: Vec<u8>) {
        let rel = rel.into();
        if let Some(slot) = self.files.iter_mut().find(|(p, _)| *p == rel) {
            slot.1 = bytes;
        } else {
            self.files.push((rel, bytes));
        }
    }

    /// The bytes of a file added earlier.
    pub fn get(&self, rel: &str) -> Option<&[u8]> {
        self.files
            .iter()
            .find(|(p, _)| p == rel)
            .map(|(_, b)| b.as_slice())
    }

    /// Move every file of `other` in, under the folder `prefix` ("" for none).
    pub fn merge(&mut self, prefix: &str, other: FileSet) {
        for (p, b) in other.files {
            let rel = if prefix.is_empty() {
                p
            } else {
                format!("{prefix}/{p}")
            };
            self.add(rel, b);
        }
    }

    /// Make `dir` hold exactly these files (plus the [`MARKER`]), all or nothing: the folder is
    /// staged beside `dir` and swapped in whole, so a failure or kill at any point leaves the old
    /// folder (or none) or the new one, never a mix. See [`check_out_dir`] for what is refused.
    pub fn commit(&self, dir: &Path) -> Result<(), WriteError> {
        self.commit_io(dir).map_err(WriteError::at(dir))
    }

    fn commit_io(&self, dir: &Path) -> io::Result<()> {
        let out = check_out_dir(dir)?;
        out.clean_stale();
        let pid = std::process::id();
        let staging = out.sibling("staging", pid);
        let target = out.path();
        if fs::symlink_metadata(&staging).is_ok() {
            fs::remove_dir_all(&staging)?;
        }
        let staged = self.stage(&staging);
        if let Err(e) = staged {
            let _ = fs::remove_dir_all(&staging);
            return Err(e);
        }
        failpoint("commit-staged");
        let swapped = if fs::symlink_metadata(&target).is_ok() {
            swap(
                &out,
                &staging,
                &target,
                pid,
                !failpoint_set("commit-no-exchange"),
            )
        } else {
            fs::rename(&staging, &target).inspect(|_| failpoint("commit-swapped"))
        };
        if let Err(e) = swapped {
            let _ = fs::remove_dir_all(&staging);
            return Err(e);
        }
        // Durable rename on power loss needs the parent's entry on disk too.
        if let Ok(p) = fs::File::open(&out.parent) {
            let _ = p.sync_all();
        }
        Ok(())
    }

    /// Write every file into `staging` and make it durable before the swap. Each file is
    /// `fsync`ed, in a second pass: the first starts every file's writeback as it is written
    /// (`start_writeback`), so one journal commit carries most of the folder and the `fsync`s
    /// that follow find their data already on disk. One `fsync` per file right after its
    /// write waited for a journal commit each: 0.02–0.47 s for a run folder's 53 files in a
    /// microbenchmark on the loaded development machine, against 0.01–0.10 s this way
    /// (`docs/reliability.md`). Every
    /// file is still synced before the swap, so the power-loss promise is unchanged; `syncfs`
    /// was not used because it flushes every other program's writes to the filesystem too.
    fn stage(&self, staging: &Path) -> io::Result<()> {
        fs::create_dir(staging)?;
        let mut all: Vec<(&str, &[u8])> = self
            .files
            .iter()
            .map(|(r, b)| (r.as_str(), b.as_slice()))
            .collect();
        all.push((MARKER, MARKER_TEXT));
        // Failpoints inside the writes: the file at which `commit-writing` stops half-way, the
        // sync at which `commit-syncing` stops.
        let half = all.len() / 2;
        let cut_write = failpoint_set("commit-writing").then_some(half);
        let cut_sync = failpoint_set("commit-syncing").then_some(half);
        let mut written = Vec::with_capacity(all.len());
        for (n, (rel, bytes)) in all.into_iter().enumerate() {
            // Names come from code, never from input; still, none may leave the folder.
            let rel_path = Path::new(rel);
            if !rel_path
                .components()
                .all(|c| matches!(c, Component::Normal(_)))
            {
                return Err(err(
                    io::ErrorKind::InvalidInput,
                    format!("{rel}: not a plain relative path"),
                ));
            }
            let path = staging.join(rel_path);
            if let Some(p) = path.parent() {
                fs::create_dir_all(p)?;
            }
            let mut f = fs::File::create(&path)?;
            if cut_write == Some(n) {
                // What a kill in the middle of a write leaves: half of this file's bytes.
                f.write_all(&bytes[..bytes.len() / 2])?;
                std::process::abort();
            }
            f.write_all(bytes)?;
            start_writeback(&f);
            written.push(path);
        }
        for (n, path) in written.iter().enumerate() {
            if cut_sync == Some(n) {
                std::process::abort();
            }
            fs::File::open(path)?.sync_all()?;
        }
        Ok(())
    }
}

/// Start writing `file`'s data to disk without waiting for it: `posix_fadvise(DONTNEED)`,
/// which on Linux queues the dirty pages for writeback (then drops the clean ones from the
/// cache, which an output does not need). Only a head start for the `fsync` that follows, so
/// a refusal is ignored; elsewhere nothing.
#[cfg(target_os = "linux")]
fn start_writeback(file: &fs::File) {
    use rustix::fs::{Advice, fadvise};
    let _ = fadvise(file, 0, None, Advice::DontNeed);
}

#[cfg(not(target_os = "linux"))]
fn start_writeback(_: &fs::File) {}

/// Put the staged folder in place of the existing `target` and remove the old one.
/// `try_exchange` false takes the two-rename path (tests, `commit-no-exchange`).
fn swap(
    out: &OutDir,
    staging: &Path,
    target: &Path,
    pid: u32,
    try_exchange: bool,
) -> io::Result<()> {
    if try_exchange && exchange(staging, target)? {
        // `staging` now holds the old folder.
        failpoint("commit-swapped");
        let _ = fs::remove_dir_all(staging);
        return Ok(());
    }
    let old = out.sibling("old", pid);
    if fs::symlink_metadata(&old).is_ok() {
        fs::remove_dir_all(&old)?;
    }
    fs::rename(target, &old)?;
    failpoint("commit-aside");
    if let Err(e) = fs::rename(staging, target) {
        let _ = fs::rename(&old, target);
        return Err(e);
    }
    failpoint("commit-swapped");
    let _ = fs::remove_dir_all(&old);
    Ok(())
}

/// Swap two paths atomically; `Ok(false)` where the system or filesystem cannot.
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> io::Result<bool> {
    use rustix::fs::{CWD, RenameFlags, renameat_with};
    use rustix::io::Errno;
    match renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE) {
        Ok(()) => Ok(true),
        Err(Errno::INVAL | Errno::NOSYS | Errno::OPNOTSUPP) => Ok(false),
        Err(e) => Err(e.into()),
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> io::Result<bool> {
    Ok(false)
}

/// Write one file atomically: a temporary file `.NAME.tmp-PID-XXXXXX` in the same folder (so
/// the same filesystem), `fsync`ed, then renamed over `path`; temporary files that dead
/// processes left for the same name are removed first.
///
/// The temporary file is `tempfile`'s: created with `O_EXCL` under a random suffix, so a link
/// planted at a predictable name is never followed and two writers in one process never share
/// one; removed if anything fails. Its mode is asked as 0666 (less the umask), like a file
/// `fs::write` creates, not tempfile's private 0600, so an output reads like any other file.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_file_io(path, bytes).map_err(WriteError::at(path))
}

fn write_file_io(path: &Path, bytes: &[u8]) -> io::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let prefix = format!(".{name}.tmp-");
    // Temporary files of killed runs (dead processes) are removed first.
    if let Ok(entries) = fs::read_dir(&parent) {
        for e in entries.flatten() {
            let file = e.file_name().to_string_lossy().into_owned();
            if let Some(pid) = file
                .strip_prefix(&prefix)
                .and_then(|p| p.split('-').next())
                .and_then(|p| p.parse::<u32>().ok())
                && pid != std::process::id()
                && !process_alive(pid)
            {
                let _ = fs::remove_file(e.path());
            }
        }
    }
    let mut tmp = tempfile::Builder::new()
        .prefix(&format!("{prefix}{}-", std::process::id()))
        .permissions(fs::Permissions::from_mode(0o666))
        .tempfile_in(&parent)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

#[cfg(test)]
mod tests;
