//! Helpers shared by the commands: reading inputs with their path in every error, progress bars.

use std::path::Path;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use softshadow::Scene;

/// Read a file, naming it in the error.
pub fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))
}

/// Read and validate a scene file.
pub fn read_scene(path: &Path) -> Result<Scene> {
    let bytes = read(path)?;
    let text = String::from_utf8(bytes)
        .map_err(|_| anyhow::anyhow!("{}: not a UTF-8 text file", path.display()))?;
    Scene::from_json(&text).with_context(|| path.display().to_string())
}

/// A progress bar on stderr that draws only when stderr is a terminal.
#[allow(dead_code)]
pub fn progress(len: u64, template: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(template) {
        bar.set_style(style);
    }
    bar
}

/// Check that an output folder can be made: its parent must exist and be a folder.
pub fn check_out_dir(dir: &Path) -> Result<()> {
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !parent.is_dir() {
        anyhow::bail!(
            "{}: cannot write output, folder {} does not exist",
            dir.display(),
            parent.display()
        );
    }
    if dir.exists() && !dir.is_dir() {
        anyhow::bail!(
            "{}: cannot write output, it exists and is not a folder",
            dir.display()
        );
    }
    Ok(())
}

/// Check that an output file can be written: its folder must exist.
pub fn check_out_file(path: &Path) -> Result<()> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !parent.is_dir() {
        anyhow::bail!(
            "{}: cannot write output, folder {} does not exist",
            path.display(),
            parent.display()
        );
    }
    if path.is_dir() {
        anyhow::bail!("{}: cannot write output, it is a folder", path.display());
    }
    Ok(())
}
