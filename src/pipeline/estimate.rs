//! The up-front estimate of a command's work: ray tests per render and peak memory, from the
//! scene alone (no table is built), so that a scene far beyond the machine is refused in one
//! line before any work, and a large one is announced with its figures (`docs/reliability.md`).
//!
//! The memory figure follows the engine's layout (`render::tables`, `render::engine`): the ray
//! tables hold one cell span (8 bytes) per (sub-slab, pixel column, light column) and per
//! (sub-slab, pixel row, light row) of every layer — for point lights every light is its own
//! column and row, so they grow with pixels × lights —; the grid path adds one 64-light word
//! per (sub-slab, cell row, pixel column, 64 light columns); per pixel and per cell a few
//! numbers; post-processing's search graph 8 edges per cell of the largest layer. Under a light
//! model every emitter sample is a ray light: `n × n` samples per light make `n` times the
//! light columns and rows, `n²` times the rays, and add the per-ray weight table in the tables
//! of each renderer and engine, counted as the engine stores it (`scene::weight_bytes`: by value
//! class for grid lights, 8 bytes per pixel and ray light for point lights). A scene with light groups
//! holds one engine per group (each on its own lights) and per lighting and channel an image,
//! target and residual. It is an
//! estimate (within a factor of about 2 of the measured peak in `docs/reliability.md`), not a
//! bound.

use crate::render::Model;
use crate::scene::{Lights, Scene};

/// Estimated peak memory above which a command is refused before any work (bytes).
pub const MAX_BYTES: f64 = 16.0 * GIB;
/// Estimated peak memory above which a command warns, with the figure, and goes on.
pub const WARN_BYTES: f64 = 2.0 * GIB;
/// Ray tests per render above which a command warns (about a minute per render on 2 cores).
pub const WARN_RAY_TESTS: f64 = 2.0e10;

const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// Which stages a command runs, for the memory they add.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Work {
    /// `render`: one renderer.
    Render,
    /// `optimize`: the engine and, afterwards, a renderer for the design's images.
    Optimize,
    /// `postprocess`: the engine and its search graph.
    Postprocess,
    /// `run`: all of them (one at a time).
    Run,
}

/// The estimated work of one command on one scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Ray-cell tests of one full render: pixels × lights × layers × sub-slabs.
    pub ray_tests: f64,
    /// Estimated peak memory, in bytes.
    pub bytes: f64,
}

/// The estimate of `work` on `scene`.
pub fn estimate(scene: &Scene, work: Work) -> Estimate {
    if !scene.has_groups() {
        return single(scene, work);
    }
    // One engine per group, each on its own lights: the sum of the group scenes' estimates
    // (each counts the screen's own arrays again: a little over, never under), plus the
    // combined state's image, target and residual per lighting and channel.
    let groups = scene.groups();
    let sum = groups.iter().map(|g| single(&g.scene, work)).fold(
        Estimate {
            ray_tests: 0.0,
            bytes: 0.0,
        },
        |a, b| Estimate {
            ray_tests: a.ray_tests + b.ray_tests,
            bytes: a.bytes + b.bytes,
        },
    );
    let channels = 3.0 * scene.lighting_count() as f64;
    Estimate {
        ray_tests: sum.ray_tests,
        bytes: sum.bytes + scene.pixel_count() as f64 * channels * 3.0 * 8.0,
    }
}

/// The estimate of one scene's engine and renderer (no groups).
fn single(scene: &Scene, work: Work) -> Estimate {
    let model = Model::of(scene);
    let slabs = model.slabs as f64;
    let [nx, ny] = scene.screen.pixels.map(|v| v as f64);
    // Emitter samples per axis of each light (1 for ideal points).
    let n = scene.light_model.map_or(1, |m| m.per_axis()) as f64;
    let (la, lb) = match &scene.lights {
        Lights::Grid(g) => (g.count[0] as f64 * n, g.count[1] as f64 * n),
        Lights::Points(p) => (p.len() as f64 * n * n, p.len() as f64 * n * n),
    };
    let rays = scene.light_count() as f64 * n * n;
    let grid = matches!(scene.lights, Lights::Grid(_));
    let layers = scene.layers.len() as f64;
    let cells: f64 = scene
        .layers
        .iter()
        .map(|l| (l.cells[0] * l.cells[1]) as f64)
        .sum();
    let largest = scene
        .layers
        .iter()
        .map(|l| (l.cells[0] * l.cells[1]) as f64)
        .fold(0.0, f64::max);
    // The per-ray weights of a light model, in every table set, as the engine stores them (by
    // value class for grid lights, one per pixel and ray light for point lights).
    let weights = crate::scene::weight_bytes(scene);
    let tables = layers * slabs * (nx * la + ny * lb) * 8.0 + weights;
    let words: f64 = if grid {
        let w = (la / 64.0).ceil();
        let per_layer = scene.layers.iter().map(|l| (l.cells[1] + 1) as f64);
        per_layer.map(|rows| slabs * rows * nx * w * 8.0).sum()
    } else {
        0.0
    };
    // Image, target, residual, weights and their copies; cell grids, footprints and caches.
    let fixed = nx * ny * 64.0 + cells * 48.0;
    // A renderer of the ideal model too, when the scene has a build.
    let renderer = tables * if scene.build.is_some() { 2.0 } else { 1.0 };
    let engine = tables + words;
    // petgraph: a node (8 bytes) per cell and 8 edges (16 bytes each), plus a cost per cell.
    let graph = largest * (8.0 + 8.0 * 16.0 + 8.0);
    let bytes = fixed
        + match work {
            Work::Render => renderer,
            Work::Optimize => engine.max(renderer),
            Work::Postprocess => engine + graph,
            Work::Run => (engine + graph).max(renderer),
        };
    Estimate {
        ray_tests: nx * ny * rays * layers * slabs,
        bytes,
    }
}

impl Estimate {
    /// Refuse the work when its memory is over [`MAX_BYTES`]; the message gives the figures.
    pub fn check(&self) -> Result<(), String> {
        if self.bytes > MAX_BYTES {
            return Err(format!(
                "this scene needs about {} of memory ({:.1e} ray tests per render), more than the \
                 {} a command may take; use fewer pixels, lights or cells",
                gib(self.bytes),
                self.ray_tests,
                gib(MAX_BYTES)
            ));
        }
        Ok(())
    }

    /// A warning with the figures when the work is large (over [`WARN_BYTES`] or
    /// [`WARN_RAY_TESTS`]), else none.
    pub fn warning(&self) -> Option<String> {
        let slow = self.ray_tests > WARN_RAY_TESTS;
        (self.bytes > WARN_BYTES || slow).then(|| {
            format!(
                "a large scene: about {} of memory and {:.1e} ray tests per render{}",
                gib(self.bytes),
                self.ray_tests,
                if slow {
                    "; each render may take minutes"
                } else {
                    ""
                }
            )
        })
    }

    /// [`check`](Self::check), then the [`warning`](Self::warning) if there is one.
    pub fn checked(&self) -> Result<Option<String>, String> {
        self.check()?;
        Ok(self.warning())
    }
}

/// Estimated seconds of the work of a run that traces no rays, from the scene's sizes: the
/// export (meshes, sheets, 3MF, glTF, LEGO and LED files, from the shadow it is handed) and the
/// report with the commit of the run folder (its page; every file written and synced). Renders
/// are counted apart, as renders: the tolerance study's, and the report's brightest image of a
/// light model ([`FINISH_RENDERS_OF_A_LIGHT_MODEL`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Finish {
    pub(crate) export: f64,
    pub(crate) report: f64,
}

/// Renders the report makes besides the tolerance study: the brightest image of a scene with a
/// light model (its renderer's tables cost about a render).
pub(crate) fn finish_renders(scene: &Scene) -> f64 {
    f64::from(u8::from(scene.light_model.is_some()))
}

// The seconds of [`Finish`], fitted to `pipeline::run`'s stages timed one by one (best of three)
// on the development machine under its usual load (2 cores shared, load average about 10, 16
// December 2026; `calibrate_finish_seconds` in `run.rs` prints the figures; small 0.11 s of
// export, paper-fig10 0.23 s, its film preset 0.38 s, paper-fig10 at twice the cells 0.47 s,
// 1024 point lights 0.33 s; the report 0.02 to 0.05 s; the commit 0.18 to 0.37 s, mostly
// fsync, before its syncs came in a second pass, 0.03 to 0.5 s after it at load average 20,
// mostly removing the old folder and the parent's fsync), then multiplied by `MARGIN`: an
// estimate low by a factor would let a run overrun by that factor, a high one only stops the
// optimiser early.
const EXPORT_FIXED: f64 = 0.12;
const EXPORT_PER_CELL: f64 = 2.0e-6;
/// A point light is its own node, strip LED and sketch entry (a grid is one of each).
const EXPORT_PER_POINT_LIGHT: f64 = 2.0e-4;
/// A film build's calibration pages and sheet plan.
const EXPORT_FILM: f64 = 0.16;
const REPORT_FIXED: f64 = 0.02;
const REPORT_PER_PIXEL: f64 = 1.0e-7;
/// The commit of a run folder (about 50 files, each synced; `atomic::FileSet::commit`).
const COMMIT: f64 = 0.2;
/// The commit of one design folder (`optimize`, `postprocess`: about ten files).
const DESIGN_COMMIT: f64 = 0.05;
const MARGIN: f64 = 1.5;

/// Estimated seconds of committing one design folder (what `optimize` and `postprocess` write
/// after their work), with the margin.
pub(crate) fn design_commit_seconds() -> f64 {
    MARGIN * DESIGN_COMMIT
}

/// The [`Finish`] of a run on `scene`.
pub(crate) fn finish_seconds(scene: &Scene) -> Finish {
    let cells: f64 = scene
        .layers
        .iter()
        .map(|l| (l.cells[0] * l.cells[1]) as f64)
        .sum();
    let points = match &scene.lights {
        Lights::Points(p) => p.len() as f64,
        Lights::Grid(_) => 0.0,
    };
    let film = matches!(scene.build, Some(crate::scene::Build::Film(_)));
    let export = EXPORT_FIXED
        + EXPORT_PER_CELL * cells
        + EXPORT_PER_POINT_LIGHT * points
        + if film { EXPORT_FILM } else { 0.0 };
    let report = REPORT_FIXED + REPORT_PER_PIXEL * scene.pixel_count() as f64 + COMMIT;
    Finish {
        export: MARGIN * export,
        report: MARGIN * report,
    }
}

fn gib(bytes: f64) -> String {
    format!("{:.1} GiB", bytes / GIB)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::preset;

    #[test]
    fn the_finish_grows_with_cells_point_lights_and_film() {
        let small = finish_seconds(&preset("small").unwrap());
        let fig10 = finish_seconds(&preset("paper-fig10").unwrap());
        let film = finish_seconds(&preset("paper-fig10-film").unwrap());
        // The fixed part alone: the commit's fsyncs and the export's fixed files.
        assert!(small.export >= MARGIN * EXPORT_FIXED && small.report >= MARGIN * COMMIT);
        assert!(fig10.export > small.export && fig10.report > small.report);
        assert!((film.export - fig10.export - MARGIN * EXPORT_FILM).abs() < 1e-12);
        let mut points = preset("small").unwrap();
        points.lights = Lights::Points(points.light_positions());
        let p = finish_seconds(&points);
        let n = points.light_count() as f64;
        assert!((p.export - small.export - MARGIN * EXPORT_PER_POINT_LIGHT * n).abs() < 1e-12);
        // Only a light model's brightest image is a render of the report's own.
        assert_eq!(finish_renders(&preset("small").unwrap()), 0.0);
        assert_eq!(finish_renders(&preset("lego-lamp").unwrap()), 1.0);
    }

    #[test]
    fn presets_pass_quietly_and_big_scenes_warn_or_are_refused() {
        for name in crate::scene::PRESET_NAMES {
            let e = estimate(&preset(name).unwrap(), Work::Run);
            assert!(e.check().is_ok() && e.warning().is_none(), "{name}: {e:?}");
        }
        // The point-light scene: 65 536 lights, 1000² pixels, 3 layers.
        let mut s = preset("small").unwrap();
        s.screen.pixels = [1000, 1000];
        s.lights = Lights::Points(vec![[0.0, 0.0, 1200.0]; 65_536]);
        while s.layers.len() < 3 {
            let mut l = s.layers[0].clone();
            l.z += 10.0 * s.layers.len() as f64;
            s.layers.push(l);
        }
        let e = estimate(&s, Work::Optimize);
        assert!((e.ray_tests - 1.966e11).abs() < 1e9, "{e:?}");
        // 3 layers × (1000 + 1000) × 65 536 spans of 8 bytes: 2.9 GiB of tables.
        assert!(e.bytes > 3.0e9 && e.bytes < 4.0e9, "{e:?}");
        assert!(e.check().is_ok());
        assert!(e.warning().unwrap().contains("GiB"));
        s.screen.pixels = [8000, 8000];
        let e = estimate(&s, Work::Optimize);
        assert!(e.check().unwrap_err().contains("GiB"), "{e:?}");
    }

    #[test]
    fn emitter_samples_multiply_the_rays_and_groups_add_their_engines() {
        let real = preset("lego-lamp").unwrap();
        let ideal = real.without_light_model();
        let n = real.light_model.unwrap().per_axis() as f64;
        assert!(n > 1.0, "the preset samples its emitters");
        let (r, i) = (estimate(&real, Work::Run), estimate(&ideal, Work::Run));
        assert!((r.ray_tests - n * n * i.ray_tests).abs() < 1e-6 * r.ray_tests);
        // n times the table columns and rows, plus the weight table as the engine stores it:
        // by value class, far under the dense pixels × rays × 8 bytes (75 MB here).
        let w = crate::scene::weight_bytes(&real);
        assert!(
            w > 0.0 && w < 96.0 * 96.0 * 256.0 * n * n * 8.0 / 10.0,
            "{w}"
        );
        assert!(r.bytes > i.bytes + w, "{r:?} {i:?}");
        for name in ["lego-lamp-halves", "lego-lamp-rgb3", "lego-lamp-bayer"] {
            let g = preset(name).unwrap();
            let e = estimate(&g, Work::Run);
            let parts: Vec<Estimate> = g
                .groups()
                .iter()
                .map(|x| estimate(&x.scene, Work::Run))
                .collect();
            let rays: f64 = parts.iter().map(|p| p.ray_tests).sum();
            assert!((e.ray_tests - rays).abs() < 1e-6 * rays, "{name}");
            assert!(
                e.bytes > parts.iter().map(|p| p.bytes).sum::<f64>(),
                "{name}"
            );
            // Where the groups hold every light once, as many rays as the whole panel.
            let held: usize = g.groups().iter().map(|x| x.lights.len()).sum();
            if held == g.light_count() {
                let mut all = g.clone();
                all.light_groups.clear();
                let whole = estimate(&all, Work::Run).ray_tests;
                assert!((e.ray_tests - whole).abs() < 1e-6 * rays, "{name}");
            }
        }
    }
}
