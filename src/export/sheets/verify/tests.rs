//! Tests of the raster checks and the proof, on pages rasterised by `pdftoppm`.

use super::*;
use crate::export::sheets::{SheetOptions, export};
use crate::testkit::{one_page_scene, random_design};

/// Rasterise `sheets.pdf` with pdftoppm when it is installed (scripts/setup installs it);
/// `None` when it is not, which fails the test when CI is set.
fn rasterise(pdf: &[u8], dpi: u32) -> Option<Vec<Raster>> {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.pdf"), pdf).unwrap();
    let status = std::process::Command::new("pdftoppm")
        .args(["-r", &dpi.to_string(), "-gray", "s.pdf", "p"])
        .current_dir(tmp.path())
        .status();
    match status {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            crate::testkit::tool_missing("pdftoppm", "the PDF raster check");
            return None;
        }
        // Installed but failing is a broken PDF or tool, never a reason to skip.
        Err(e) => panic!("pdftoppm: {e}"),
        Ok(s) => assert!(s.success(), "pdftoppm failed on sheets.pdf: {s}"),
    }
    let mut names: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "pgm"))
        .collect();
    names.sort();
    Some(
        names
            .iter()
            .map(|p| parse_pgm(&std::fs::read(p).unwrap()).unwrap())
            .collect(),
    )
}

#[test]
fn pdf_pages_match_their_layers_and_a_wrong_cell_is_caught() {
    let d = random_design(one_page_scene(), 11);
    for mirror in [false, true] {
        let opts = SheetOptions {
            mirror,
            frame: None,
            ..SheetOptions::default()
        };
        let files = export(&d, &opts).unwrap();
        let manifest: Manifest = serde_json::from_slice(files.get("sheets.json").unwrap()).unwrap();
        let Some(rasters) = rasterise(files.get("sheets.pdf").unwrap(), 150) else {
            return;
        };
        let report = check_all(&d, &manifest, &rasters, 150.0).unwrap();
        assert_eq!(report.pages.len(), 2);
        for p in &report.pages {
            assert!((p.scale_x_mm - 100.0).abs() <= SCALE_TOLERANCE_MM);
            assert!((p.scale_y_mm - 100.0).abs() <= SCALE_TOLERANCE_MM);
        }
        // The same rasters against a design with one cell flipped must fail.
        let mut wrong = d.clone();
        wrong.layers[1].flip(17);
        assert!(check_all(&wrong, &manifest, &rasters, 150.0).is_err());
    }
}

fn film(page: crate::export::sheets::Page) -> SheetOptions {
    SheetOptions {
        page,
        frame: Some(crate::export::ExportOptions {
            thickness: 0.1,
            ..crate::export::ExportOptions::default()
        }),
        ..SheetOptions::default()
    }
}

#[test]
fn framed_pages_match_their_layers_and_their_marks_agree() {
    let d = random_design(crate::scene::preset("lego-lamp-film").unwrap(), 12);
    let files = export(&d, &film(crate::export::sheets::Page::A4)).unwrap();
    let manifest: Manifest = serde_json::from_slice(files.get("sheets.json").unwrap()).unwrap();
    let Some(rasters) = rasterise(files.get("sheets.pdf").unwrap(), 100) else {
        return;
    };
    let report = check_all(&d, &manifest, &rasters, 100.0).unwrap();
    assert_eq!(report.pages.len(), 6);
    assert!(
        report.marks_compared > 0,
        "every framed layer has the body's extent"
    );
}

#[test]
fn the_printed_lamp_casts_the_designed_shadow_only_with_its_frame() {
    let d = random_design(crate::scene::preset("lego-lamp-film").unwrap(), 13);
    let dpi = 300;
    let mut psnr = Vec::new();
    for frame in [true, false] {
        let mut opts = film(crate::export::sheets::Page::A3);
        if !frame {
            opts.frame = None;
        }
        let files = export(&d, &opts).unwrap();
        let manifest: Manifest = serde_json::from_slice(files.get("sheets.json").unwrap()).unwrap();
        let Some(rasters) = rasterise(files.get("sheets.pdf").unwrap(), dpi) else {
            return;
        };
        let p = proof(&d, &manifest, &rasters, dpi as f64).unwrap();
        assert_eq!(p.framed, vec![frame; 3]);
        psnr.push(p.psnr_db);
    }
    assert!(psnr[0] >= 35.0, "framed sheets: {} dB", psnr[0]);
    assert!(
        psnr[1] < 25.0,
        "sheets cut at the grid leak light: {} dB",
        psnr[1]
    );
}

#[test]
fn each_cut_tab_matches_the_stl_tab_within_a_tenth_of_a_millimetre() {
    use crate::export::frame::footprint;
    use crate::export::lego::Body;
    let d = random_design(crate::scene::preset("lego-lamp-film").unwrap(), 14);
    let opts = film(crate::export::sheets::Page::A3);
    let eo = opts.frame.clone().unwrap();
    let files = export(&d, &opts).unwrap();
    let manifest: Manifest = serde_json::from_slice(files.get("sheets.json").unwrap()).unwrap();
    let dpi = 600.0;
    let Some(rasters) = rasterise(files.get("sheets.pdf").unwrap(), dpi as u32) else {
        return;
    };
    let body = Body::for_scene(&d.scene, &eo);
    let meshes = crate::export::stl::layers(&d.scene, &d.layers, &eo).unwrap();
    let mut worst: f64 = 0.0;
    for (k, m) in meshes.iter().enumerate() {
        let fp = footprint(&d.scene, k, &body, &eo);
        let (page, raster) = manifest
            .pages
            .iter()
            .zip(&rasters)
            .find(|(p, _)| p.layer == k)
            .unwrap();
        let mm = |v: i64| v as f64 / 1000.0;
        let fo = fp.frame_outer;
        for (side, t) in fp.tabs.iter().enumerate() {
            // Along: the tab's outward axis; its frame edge, its outer end and direction.
            let (a, edge, end, dir) = match side {
                0 => (0, mm(fo.x1), mm(t.x1), 1.0),
                1 => (0, mm(fo.x0), mm(t.x0), -1.0),
                2 => (1, mm(fo.y1), mm(t.y1), 1.0),
                _ => (1, mm(fo.y0), mm(t.y0), -1.0),
            };
            let b = 1 - a;
            let (lo, hi) = if a == 0 {
                (mm(t.y0), mm(t.y1))
            } else {
                (mm(t.x0), mm(t.x1))
            };
            // The STL's tab: its vertices beyond the frame edge.
            let beyond: Vec<&[f64; 3]> = m
                .mesh
                .mesh
                .vertices
                .iter()
                .filter(|v| (v[a] - edge) * dir > 1e-3)
                .collect();
            let stl_end = beyond.iter().map(|v| v[a] * dir).fold(f64::MIN, f64::max) * dir;
            let stl_lo = beyond.iter().map(|v| v[b]).fold(f64::MAX, f64::min);
            let stl_hi = beyond.iter().map(|v| v[b]).fold(f64::MIN, f64::max);
            assert!((stl_end - end).abs() < 1e-6 && (stl_lo - lo).abs() < 1e-6);
            assert!(
                (stl_hi - hi).abs() < 1e-6,
                "the STL is meshed from the footprint"
            );
            let pt = |along: f64, across: f64| {
                let mut p = [0.0; 2];
                p[a] = along;
                p[b] = across;
                p
            };
            // Along the tab's centre line (between its stud holes) the print ends at the tab's end
            // (the scan stops short of the registration mark 1 mm beyond it).
            let mid = (lo + hi) / 2.0;
            let spans = dark_spans(
                page,
                raster,
                dpi,
                pt(edge - 3.0 * dir, mid),
                pt(end + 0.8 * dir, mid),
            );
            let printed_end = if dir > 0.0 {
                spans.last().unwrap().1
            } else {
                spans.first().unwrap().0
            };
            // Across the tab just beyond the frame, before the holes: its width.
            let at = edge + 0.8 * dir;
            let across = dark_spans(page, raster, dpi, pt(at, lo - 3.0), pt(at, hi + 3.0));
            assert_eq!(across.len(), 1, "layer {k} tab {side}: {across:?}");
            for (what, got, want) in [
                ("end", printed_end, stl_end),
                ("side", across[0].0, stl_lo),
                ("side", across[0].1, stl_hi),
            ] {
                assert!(
                    (got - want).abs() <= 0.1,
                    "layer {k} tab {side} {what}: printed {got:.3} mm, STL {want:.3} mm"
                );
                worst = worst.max((got - want).abs());
            }
        }
        // Each stud hole: along the hole's centre line the print stops at its edges.
        for h in &fp.holes {
            let (x0, x1, y0, y1) = (mm(h.x0), mm(h.x1), mm(h.y0), mm(h.y1));
            let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
            // Holes of the ±x tabs lie farther from the body's centre in x than in y.
            let [bx, by] = body.center_um.map(mm);
            let (from, to, want) = if (cx - bx).abs() > (cy - by).abs() {
                ([x0 - 1.0, cy], [x1 + 1.0, cy], (x0, x1))
            } else {
                ([cx, y0 - 1.0], [cx, y1 + 1.0], (y0, y1))
            };
            let spans = dark_spans(page, raster, dpi, from, to);
            assert_eq!(
                spans.len(),
                2,
                "a hole between two printed parts: {spans:?}"
            );
            for (got, want) in [(spans[0].1, want.0), (spans[1].0, want.1)] {
                assert!((got - want).abs() <= 0.1, "hole edge {got:.3} vs {want:.3}");
                worst = worst.max((got - want).abs());
            }
        }
    }
    assert!(worst > 0.0, "something was measured");
}

#[test]
fn pgm_headers_are_parsed() {
    let r = parse_pgm(b"P5\n# c\n2 1\n255\n\x00\xff").unwrap();
    assert_eq!((r.width, r.height, r.gray), (2, 1, vec![0, 255]));
    assert!(parse_pgm(b"P6\n2 1\n255\n").is_err());
    assert!(parse_pgm(b"P5\n2 2\n255\n\x00").is_err());
}
