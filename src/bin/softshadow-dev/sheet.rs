//! Fixtures and checks for the transparency sheets and the glTF scene, used by
//! `scripts/checks/20-sheets.sh` and `30-gltf.sh`.
//!
//! ```text
//! softshadow-dev design OUT (--preset NAME | --one-page) [--seed N]   random design folder
//! softshadow-dev sheets DESIGN OUT [--mirror] [--page a4|a3|letter] [--no-frame]
//!                                                sheets through the library (film frame unless
//!                                                --no-frame: cells and crop marks only)
//! softshadow-dev glb DESIGN OUT.glb                                   glTF, one box per blocker
//! softshadow-dev check DESIGN SHEETS_DIR RASTER_DIR DPI               compare page rasters
//!     (RASTER_DIR holds NAME-N.pgm from `pdftoppm -gray` or NAME-N.png screenshots, N = page)
//! softshadow-dev proof DESIGN SHEETS_DIR RASTER_DIR DPI [--min-db X]  the lamp rebuilt from the
//!     rasters, rendered, against the design's shadow (fails below X dB)
//! ```
//!
//! `sheets` and `glb` stand in for `softshadow export` where that command is not built; the
//! glTF's box meshes are a simple stand-in for the printable layer meshes.

use std::path::Path;

use serde_json::Map;
use softshadow::Renderer;
use softshadow::atomic::write_file;
use softshadow::design::{Design, read_design};
use softshadow::export::gltf::scene_glb;
use softshadow::export::sheets::verify::{self, Raster};
use softshadow::export::sheets::{self, Manifest, Page, SheetOptions};
use softshadow::export::{ExportOptions, TriMesh};
use softshadow::grid::LayerGrid;
use softshadow::rng::Rng;
use softshadow::scene::{Scene, preset};
use softshadow::testkit;

/// Random blockers, plus a solid "F" in the top-left quarter so orientation shows at a glance.
fn random_layers(scene: &Scene, seed: u64) -> Vec<LayerGrid> {
    testkit::random_layers_with(&mut Rng::new(seed), scene, 0.35)
        .into_iter()
        .map(|mut g| {
            let (w, h) = (g.cols / 4, g.rows / 3);
            let (c0, r0) = (g.cols / 12, g.rows / 12);
            for r in 0..h {
                for c in 0..w {
                    let stem = c < w / 4 + 1;
                    let top = r < h / 5 + 1;
                    let bar = r >= 2 * h / 5 && r < 3 * h / 5 && c < 3 * w / 4;
                    g.set(c0 + c, r0 + r, stem || top || bar);
                }
            }
            g
        })
        .collect()
}

/// One closed box per blocker cell, printed flat with z ∈ [0, thickness].
fn box_meshes(d: &Design, thickness: f64) -> Vec<TriMesh> {
    d.scene
        .layers
        .iter()
        .zip(&d.layers)
        .map(|(l, g)| {
            let mut m = TriMesh::default();
            let [px, py] = l.pitch();
            for r in 0..g.rows {
                for c in 0..g.cols {
                    if !g.get(c, r) {
                        continue;
                    }
                    let [x, y] = l.cell_center(c, r);
                    let (x0, x1, y0, y1) = (x - px / 2.0, x + px / 2.0, y - py / 2.0, y + py / 2.0);
                    let base = m.vertices.len() as u32;
                    for z in [0.0, thickness] {
                        m.vertices
                            .extend([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]);
                    }
                    for q in [
                        [0, 3, 2, 1],
                        [4, 5, 6, 7],
                        [0, 1, 5, 4],
                        [1, 2, 6, 5],
                        [2, 3, 7, 6],
                        [3, 0, 4, 7],
                    ] {
                        let q = q.map(|i| base + i);
                        m.triangles.push([q[0], q[1], q[2]]);
                        m.triangles.push([q[0], q[2], q[3]]);
                    }
                }
            }
            m
        })
        .collect()
}

fn flag(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

pub fn run(args: &[String]) -> Result<(), String> {
    let cmd = args.first().map(String::as_str).unwrap_or("");
    let pos: Vec<&String> = {
        let mut out = Vec::new();
        let mut i = 1;
        while i < args.len() {
            if args[i].starts_with("--") {
                i += if args[i] == "--mirror" || args[i] == "--one-page" || args[i] == "--no-frame"
                {
                    1
                } else {
                    2
                };
            } else {
                out.push(&args[i]);
                i += 1;
            }
        }
        out
    };
    let need = |n: usize| -> Result<(), String> {
        if pos.len() < n {
            Err(format!(
                "{cmd}: expected {n} arguments; see softshadow-dev help"
            ))
        } else {
            Ok(())
        }
    };
    match cmd {
        "design" => {
            need(1)?;
            let scene = if args.iter().any(|a| a == "--one-page") {
                testkit::one_page_scene()
            } else {
                let name = flag(args, "--preset").unwrap_or("small".into());
                preset(&name).ok_or(format!("no preset {name}"))?
            };
            let seed = flag(args, "--seed").map_or(Ok(1), |s| s.parse().map_err(|_| "bad seed"))?;
            let layers = random_layers(&scene, seed);
            let mut provenance = Map::new();
            // The name the files have always carried (the tool was examples/sheet_tool).
            provenance.insert("method".into(), "sheet_tool random".into());
            provenance.insert("seed".into(), seed.into());
            let d = Design {
                gray: Vec::new(),
                scene: scene.clone(),
                layers,
                target: None,
                provenance,
                extra: Map::new(),
            };
            d.to_files(&Renderer::new(&scene))
                .commit(Path::new(pos[0]))
                .map_err(|e| e.to_string())
        }
        "sheets" => {
            need(2)?;
            let d = read_design(Path::new(pos[0])).map_err(|e| e.to_string())?;
            let page = match flag(args, "--page").as_deref() {
                None | Some("a4") => Page::A4,
                Some("a3") => Page::A3,
                Some("letter") => Page::Letter,
                Some(p) => return Err(format!("unknown page {p}")),
            };
            let name = softshadow::design::design_dir(Path::new(pos[0]))
                .file_name()
                .map_or("design".into(), |n| n.to_string_lossy().into_owned());
            // The frame as `softshadow export` makes it: the sheet's thickness from the build.
            let frame = (!args.iter().any(|a| a == "--no-frame")).then(|| ExportOptions {
                thickness: d
                    .scene
                    .build
                    .map_or(ExportOptions::default().thickness, |b| b.thickness()),
                ..ExportOptions::default()
            });
            let opts = SheetOptions {
                page,
                mirror: args.iter().any(|a| a == "--mirror"),
                name,
                frame,
                ..SheetOptions::default()
            };
            let t = std::time::Instant::now();
            let files = sheets::export(&d, &opts).map_err(|e| e.to_string())?;
            eprintln!(
                "sheets: {} files in {:.3} s",
                files.files.len(),
                t.elapsed().as_secs_f64()
            );
            files.commit(Path::new(pos[1])).map_err(|e| e.to_string())
        }
        "glb" => {
            need(2)?;
            let d = read_design(Path::new(pos[0])).map_err(|e| e.to_string())?;
            let meshes = box_meshes(&d, 1.5);
            let shadow = Renderer::new(&d.scene).physical(&d.layers);
            let t = std::time::Instant::now();
            let bytes = scene_glb(&d, &meshes, &shadow).map_err(|e| e.to_string())?;
            eprintln!(
                "glb: {} bytes in {:.3} s",
                bytes.len(),
                t.elapsed().as_secs_f64()
            );
            write_file(Path::new(pos[1]), &bytes).map_err(|e| e.to_string())
        }
        "check" => {
            need(4)?;
            let d = read_design(Path::new(pos[0])).map_err(|e| e.to_string())?;
            let manifest = read_manifest(Path::new(pos[1]))?;
            let dpi: f64 = pos[3].parse().map_err(|_| "bad dpi")?;
            let rasters = load_rasters(pos[2])?;
            let report = verify::check_all(&d, &manifest, &rasters, dpi)?;
            let reports = &report.pages;
            for r in reports {
                println!(
                    "page {:2}: {} pixels in {} cells agree with the layer; scale bars {:.3} / \
                     {:.3} mm, square {:.3} × {:.3} mm, bar offset {:.3} mm",
                    r.page,
                    r.pixels_checked,
                    r.cells_checked.len(),
                    r.scale_x_mm,
                    r.scale_y_mm,
                    r.square_mm[0],
                    r.square_mm[1],
                    r.position_error_mm
                );
            }
            let worst = reports
                .iter()
                .flat_map(|r| [r.scale_x_mm - 100.0, r.scale_y_mm - 100.0])
                .fold(0.0f64, |a, b| a.max(b.abs()));
            println!(
                "ok: {} pages, worst scale bar error {:.3} mm (tolerance {} mm); {} registration \
                 marks identical across layers (at most {} edge pixels differ)",
                reports.len(),
                worst,
                verify::SCALE_TOLERANCE_MM,
                report.marks_compared,
                report.marks_max_differing_pixels
            );
            Ok(())
        }
        "proof" => {
            need(4)?;
            let d = read_design(Path::new(pos[0])).map_err(|e| e.to_string())?;
            let manifest = read_manifest(Path::new(pos[1]))?;
            let dpi: f64 = pos[3].parse().map_err(|_| "bad dpi")?;
            let rasters = load_rasters(pos[2])?;
            let t = std::time::Instant::now();
            let p = verify::proof(&d, &manifest, &rasters, dpi)?;
            for k in 0..p.cells.len() {
                println!(
                    "layer {k}: {} × {} cells of {:.4} mm, {} inside the cut, {:.1} % ink, {}",
                    p.cells[k][0],
                    p.cells[k][1],
                    p.pitch_mm,
                    p.inside[k],
                    100.0 * p.ink[k] as f64 / p.inside[k].max(1) as f64,
                    if p.framed[k] { "framed" } else { "no frame" }
                );
            }
            println!(
                "proof: PSNR {:.2} dB, SSIM {:.4} against the design's shadow ({} pages at {dpi} dpi, {:.1} s)",
                p.psnr_db,
                p.ssim,
                rasters.len(),
                t.elapsed().as_secs_f64()
            );
            if let Some(min) = flag(args, "--min-db") {
                let min: f64 = min.parse().map_err(|_| "bad --min-db")?;
                if p.psnr_db < min {
                    return Err(format!(
                        "proof: {:.2} dB is below the goal of {min} dB",
                        p.psnr_db
                    ));
                }
            }
            Ok(())
        }
        _ => Err(format!("{cmd}: not a sheet command")),
    }
}

/// `sheets.json` of a sheets folder.
fn read_manifest(dir: &Path) -> Result<Manifest, String> {
    let path = dir.join("sheets.json");
    let text = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_slice(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Page rasters of a folder, in page order.
fn load_rasters(dir: &str) -> Result<Vec<Raster>, String> {
    // pdftoppm names pages PREFIX-N.pgm with N zero-padded to the page count's width.
    let mut rasters: Vec<(usize, Raster)> = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir))? {
        let p = e.map_err(|e| e.to_string())?.path();
        let stem = p
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        let ext = p.extension().map(|x| x.to_string_lossy().into_owned());
        if !matches!(ext.as_deref(), Some("pgm") | Some("png")) {
            continue;
        }
        let n: usize = stem
            .rsplit('-')
            .next()
            .and_then(|s| s.parse().ok())
            .ok_or(format!("{}: no page number", p.display()))?;
        let raster = if ext.as_deref() == Some("pgm") {
            let bytes = std::fs::read(&p).map_err(|e| e.to_string())?;
            verify::parse_pgm(&bytes)?
        } else {
            // Screenshots (headless chromium rendering the SVG pages).
            let img = image::open(&p)
                .map_err(|e| format!("{}: {e}", p.display()))?
                .to_luma8();
            Raster {
                width: img.width() as usize,
                height: img.height() as usize,
                gray: img.into_raw(),
            }
        };
        rasters.push((n, raster));
    }
    rasters.sort_by_key(|r| r.0);
    let rasters: Vec<Raster> = rasters.into_iter().map(|r| r.1).collect();
    Ok(rasters)
}
