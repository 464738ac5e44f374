//! Reading input files safely: only regular files, never more than a size cap, paths named
//! inside a design folder kept inside it, and outputs kept off inputs (issue 15,
//! `docs/reliability.md`).
//!
//! A FIFO, a terminal or `/dev/zero` named as an input would block forever or be read until
//! memory runs out; a `design.json` naming `../../x.png` or `/proc/self/environ` would make the
//! program read (and post-process copy) files outside the folder it was given. These functions
//! refuse all of them with a message that names the file and the rule.

use std::fs;
use std::io::{self, Read};
use std::path::{Component, Path, PathBuf};

use crate::design::DesignError;
use crate::export::ExportError;
use crate::imageio::ImageIoError;
use crate::scene::{PRESET_NAMES, Scene, SceneError, preset};

/// Largest scene file (a 65 536-light point scene is about 4 MB of JSON).
pub const MAX_SCENE_BYTES: u64 = 16 << 20;
/// Largest `design.json`.
pub const MAX_DESIGN_JSON_BYTES: u64 = 64 << 20;
/// Largest picture file (target, mask, layer image): 256 MiB.
pub const MAX_IMAGE_BYTES: u64 = 256 << 20;

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

/// Read a regular file of at most `cap` bytes. Anything else (a folder, FIFO, device, socket)
/// is refused without being opened for reading in a way that could block.
pub fn read_capped(path: &Path, cap: u64) -> io::Result<Vec<u8>> {
    // The type is checked before opening (opening a FIFO blocks until a writer comes) and
    // again on the open file, in case the path was swapped in between.
    let meta = fs::metadata(path)?;
    if !meta.is_file() {
        return Err(invalid(format!(
            "not a regular file ({}); inputs must be plain files",
            kind(&meta)
        )));
    }
    let file = open_nonblocking(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(invalid(format!(
            "not a regular file ({}); inputs must be plain files",
            kind(&meta)
        )));
    }
    if meta.len() > cap {
        return Err(invalid(too_big(meta.len(), cap)));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // `take` guards against a file that grows while it is read.
    file.take(cap + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > cap {
        return Err(invalid(too_big(bytes.len() as u64, cap)));
    }
    Ok(bytes)
}

fn too_big(len: u64, cap: u64) -> String {
    format!(
        "{len} bytes is more than the {} MiB an input of this kind may have",
        cap >> 20
    )
}

fn kind(meta: &fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "a folder"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a file"
    }
}

#[cfg(target_os = "linux")]
fn open_nonblocking(path: &Path) -> io::Result<fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    fs::OpenOptions::new()
        .read(true)
        .custom_flags(rustix::fs::OFlags::NONBLOCK.bits() as i32)
        .open(path)
}

#[cfg(not(target_os = "linux"))]
fn open_nonblocking(path: &Path) -> io::Result<fs::File> {
    fs::File::open(path)
}

/// Resolve `rel`, a path written inside a design file, against the design folder `dir`: it must
/// be relative, made of plain names (no `..`, no root) and, symbolic links followed, still lie
/// inside `dir`. `field` names where the path was written, for the message.
pub(crate) fn confined(dir: &Path, rel: &str, field: &str) -> Result<PathBuf, String> {
    let p = Path::new(rel);
    if rel.is_empty() || !p.components().all(|c| matches!(c, Component::Normal(_))) {
        return Err(format!(
            "{field} {rel:?} must be a relative path inside the design folder (no leading /, no ..)"
        ));
    }
    let joined = dir.join(p);
    // A missing file is reported by the reader, with the OS's reason.
    let (Ok(real_dir), Ok(real)) = (fs::canonicalize(dir), fs::canonicalize(&joined)) else {
        return Ok(joined);
    };
    if !real.starts_with(&real_dir) {
        return Err(format!(
            "{field} {rel:?} leads outside the design folder (to {}) through a symbolic link",
            real.display()
        ));
    }
    Ok(joined)
}

/// The path an output will have, resolved like an existing one (its parent canonicalised).
fn resolve_out(out: &Path) -> Option<PathBuf> {
    if let Ok(p) = fs::canonicalize(out) {
        return Some(p);
    }
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    Some(fs::canonicalize(parent).ok()?.join(out.file_name()?))
}

/// Check an output folder before any work: it can be made or replaced
/// ([`crate::atomic::check_out_dir`]: its parent exists; it is new, empty or softshadow's own;
/// not a link or a mount point), and it neither is nor holds one of `inputs`. `flag` names it.
pub fn check_output_dir(flag: &str, dir: &Path, inputs: &[PathBuf]) -> Result<(), InputError> {
    let ready = crate::atomic::check_out_dir(dir).map(|_| ());
    check_output(flag, dir, ready, inputs)
}

/// Check an output file before any work: it can be written ([`crate::atomic::check_out_file`])
/// and is not one of `inputs`. `flag` names it.
pub fn check_output_file(flag: &str, path: &Path, inputs: &[PathBuf]) -> Result<(), InputError> {
    check_output(flag, path, crate::atomic::check_out_file(path), inputs)
}

fn check_output(
    flag: &str,
    out: &Path,
    ready: io::Result<()>,
    inputs: &[PathBuf],
) -> Result<(), InputError> {
    let refuse = InputError::Refused;
    ready.map_err(|e| refuse(format!("{}: cannot write output, {e}", out.display())))?;
    check_not_input(out, inputs).map_err(|e| refuse(format!("{flag} {e}")))
}

/// Refuse an output (file or folder) that is an input or would replace a folder holding one:
/// no input may lie at or below `out`. Inputs that do not exist are ignored.
pub fn check_not_input(out: &Path, inputs: &[PathBuf]) -> Result<(), String> {
    let Some(out_real) = resolve_out(out) else {
        return Ok(());
    };
    for i in inputs {
        if let Ok(real) = fs::canonicalize(i)
            && real.starts_with(&out_real)
        {
            return Err(if real == out_real {
                format!(
                    "{} is an input of this command; write the output elsewhere",
                    out.display()
                )
            } else {
                format!(
                    "{} holds the input {}; write the output elsewhere",
                    out.display(),
                    i.display()
                )
            });
        }
    }
    Ok(())
}

/// An input file that could not be read or understood, or a refused input flag; the message
/// names the file or the flag.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error("{0}: cannot read")]
    Read(String, #[source] io::Error),
    #[error("{0}: not a UTF-8 text file")]
    NotUtf8(String),
    #[error("{path}")]
    Scene {
        path: String,
        #[source]
        source: SceneError,
    },
    #[error("unknown preset {name:?}; presets are {}", PRESET_NAMES.join(", "))]
    Preset { name: String },
    #[error(transparent)]
    Image(#[from] ImageIoError),
    #[error(transparent)]
    Export(#[from] ExportError),
    #[error(transparent)]
    Design(#[from] DesignError),
    /// A flag or a file list that does not fit the scene: the message names it.
    #[error("{0}")]
    Refused(String),
}

/// Read a picture file (target, mask, layer image): a regular file of at most
/// [`MAX_IMAGE_BYTES`].
pub fn read_picture(path: &Path) -> Result<Vec<u8>, InputError> {
    read_capped(path, MAX_IMAGE_BYTES).map_err(|e| InputError::Read(path.display().to_string(), e))
}

/// Read and validate a scene file (at most [`MAX_SCENE_BYTES`]; a leading UTF-8 byte-order
/// mark is skipped).
pub fn read_scene(path: &Path) -> Result<Scene, InputError> {
    let shown = || path.display().to_string();
    let bytes = read_capped(path, MAX_SCENE_BYTES).map_err(|e| InputError::Read(shown(), e))?;
    let text = String::from_utf8(bytes).map_err(|_| InputError::NotUtf8(shown()))?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    Scene::from_json(text).map_err(|source| InputError::Scene {
        path: shown(),
        source,
    })
}

/// Read a measured film tone curve (`--film-curve`: CSV lines `coverage,transmittance`, see
/// `ToneCurve::parse`), at most [`MAX_SCENE_BYTES`].
pub fn read_film_curve(path: &Path) -> Result<crate::scene::ToneCurve, InputError> {
    let shown = || path.display().to_string();
    let bytes = read_capped(path, MAX_SCENE_BYTES).map_err(|e| InputError::Read(shown(), e))?;
    let text = String::from_utf8(bytes).map_err(|_| InputError::NotUtf8(shown()))?;
    crate::scene::ToneCurve::parse(&text)
        .map_err(|e| InputError::Refused(format!("{}: {e}", shown())))
}

/// A preset scene by name; the error lists the presets.
pub fn preset_scene(name: &str) -> Result<Scene, InputError> {
    preset(name).ok_or_else(|| InputError::Preset {
        name: name.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_files_and_oversized_files_are_refused() {
        let e = read_capped(Path::new("/dev/zero"), 1 << 20).unwrap_err();
        assert!(e.to_string().contains("device"), "{e}");
        let tmp = tempfile::tempdir().unwrap();
        let e = read_capped(tmp.path(), 1 << 20).unwrap_err();
        assert!(e.to_string().contains("folder"), "{e}");
        let f = tmp.path().join("big");
        fs::write(&f, vec![0u8; 2 << 20]).unwrap();
        let e = read_capped(&f, 1 << 20).unwrap_err();
        assert!(e.to_string().contains("1 MiB"), "{e}");
        assert_eq!(read_capped(&f, 2 << 20).unwrap().len(), 2 << 20);
    }

    #[test]
    fn design_paths_stay_inside_the_folder() {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path().join("d");
        fs::create_dir(&d).unwrap();
        fs::write(tmp.path().join("outside.png"), b"x").unwrap();
        for bad in ["../outside.png", "/etc/passwd", "a/../../outside.png", ""] {
            assert!(confined(&d, bad, "layers[0]").is_err(), "{bad}");
        }
        std::os::unix::fs::symlink(tmp.path().join("outside.png"), d.join("l.png")).unwrap();
        let e = confined(&d, "l.png", "layers[0]").unwrap_err();
        assert!(e.contains("symbolic link"), "{e}");
        assert_eq!(
            confined(&d, "layers/00.png", "layers[0]").unwrap(),
            d.join("layers/00.png")
        );
    }

    #[test]
    fn outputs_may_not_cover_inputs() {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path().join("d");
        fs::create_dir_all(d.join("layers")).unwrap();
        let layer = d.join("layers/00.png");
        fs::write(&layer, b"x").unwrap();
        let inputs = [layer.clone()];
        assert!(check_not_input(&layer, &inputs).is_err());
        assert!(check_not_input(&d, &inputs).is_err());
        assert!(check_not_input(&d.join("layers"), &inputs).is_err());
        assert!(check_not_input(&d.join("export"), &inputs).is_ok());
        assert!(check_not_input(&tmp.path().join("new"), &inputs).is_ok());
    }
}
