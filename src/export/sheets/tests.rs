use super::text::text_width_em;
use super::tiling::{check_options, frames, tiling};
use super::*;
use crate::scene::preset;
use crate::testkit::{one_page_scene, random_design};

/// The sheets as they were before the frame: cells and crop marks only.
fn unframed() -> SheetOptions {
    SheetOptions {
        frame: None,
        ..SheetOptions::default()
    }
}

fn film(page: Page) -> SheetOptions {
    SheetOptions {
        page,
        frame: Some(ExportOptions {
            thickness: 0.1,
            ..ExportOptions::default()
        }),
        ..SheetOptions::default()
    }
}

fn pages_per_layer(l: &Layout, layers: usize) -> Vec<usize> {
    (0..layers)
        .map(|k| l.sheets.iter().filter(|s| s.layer == k).count())
        .collect()
}

#[test]
fn small_layers_take_one_page_each_and_large_ones_tile() {
    let d = random_design(one_page_scene(), 1);
    let l = layout(&d, &unframed()).unwrap();
    assert_eq!(l.sheets.len(), 2);
    assert!(l.sheets.iter().all(|s| s.tiles == [1, 1]));

    let d = random_design(preset("small").unwrap(), 1);
    let l = layout(&d, &unframed()).unwrap();
    // 300, 333 and 367 mm + 2 × 12 mm ring: on A4 (178 × 243 mm portrait window, 265 ×
    // 156 mm landscape) 324 mm takes 2 × 2 tiles, 357 and 391 mm take 3 × 2 (portrait) or
    // 2 × 3 (landscape), portrait first on a tie.
    assert_eq!(pages_per_layer(&l, 3), [4, 6, 6]);
    assert!(l.sheets.iter().all(|s| s.page == [210.0, 297.0]));
    for s in &l.sheets {
        let [_, _, cols, rows] = s.cells;
        assert!(cols > 0 && rows > 0, "every tile shows part of its layer");
    }
}

#[test]
fn lego_lamp_film_sheets_take_one_a3_page_or_two_a4_tiles_per_layer() {
    let d = random_design(preset("lego-lamp-film").unwrap(), 1);
    // With the frame out to the 192 mm wall and the tabs through it, a sheet is 208 mm.
    let l = layout(&d, &film(Page::A3)).unwrap();
    assert_eq!(pages_per_layer(&l, 3), [1, 1, 1]);
    let l4 = layout(&d, &film(Page::A4)).unwrap();
    assert_eq!(pages_per_layer(&l4, 3), [2, 2, 2]);
    // Two A4 tiles: 208 mm fits neither the portrait window (178 mm across) nor the
    // landscape one (156 mm high), so portrait wins the tie, one tile above the other.
    assert!(
        l4.sheets
            .iter()
            .all(|s| s.page == [210.0, 297.0] && s.tiles == [1, 2]),
        "{:?}",
        l4.sheets
            .iter()
            .map(|s| (s.page, s.tiles))
            .collect::<Vec<_>>()
    );
    let l = layout(&d, &film(Page::Letter)).unwrap();
    assert_eq!(pages_per_layer(&l, 3), [2, 2, 2]);
    // Before the frame: a 128 mm layer fits one A4 page on its own.
    let before = layout(
        &d,
        &SheetOptions {
            frame: None,
            ..film(Page::A4)
        },
    )
    .unwrap();
    assert_eq!(pages_per_layer(&before, 3), [1, 2, 2]);
}

#[test]
fn paper_layers_take_two_by_two_a3_pages() {
    let d = random_design(preset("paper-fig10-film").unwrap(), 1);
    let l = layout(&d, &film(Page::A3)).unwrap();
    assert_eq!(l.sheets[0].tiles, [2, 2]);
    assert_eq!(l.sheets.len(), 12);
    let l = layout(&d, &film(Page::A4)).unwrap();
    assert_eq!(l.sheets.len(), 18);
}

#[test]
fn the_frame_is_the_stl_frame_and_is_printed_on_every_tile() {
    let d = random_design(preset("lego-lamp-film").unwrap(), 3);
    let o = film(Page::A4);
    let eo = o.frame.clone().unwrap();
    let body = crate::export::lego::Body::for_scene(&d.scene, &eo);
    let fr = frames(&d.scene, &o).unwrap().unwrap();
    for (k, f) in fr.iter().enumerate() {
        assert_eq!(
            f.footprint,
            crate::export::frame::footprint(&d.scene, k, &body, &eo),
            "the sheet's frame is the STL's footprint"
        );
    }
    let l = layout(&d, &o).unwrap();
    for s in &l.sheets {
        assert!(!s.frame.is_empty(), "page {} prints its frame", s.number);
        assert_eq!(s.cut.len(), 1 + fr[s.layer].footprint.holes.len());
    }
    // `outside: open`: nothing is meant to stop light beside a grid, so no frame.
    let mut open = d.clone();
    open.scene.outside = crate::scene::Outside::Open;
    let l = layout(&open, &o).unwrap();
    assert!(
        l.sheets
            .iter()
            .all(|s| s.frame.is_empty() && s.cut.len() == 1)
    );
}

#[test]
fn each_layer_gets_the_fewest_pages_that_cover_it() {
    // Whole millimetres drawn from `u`: a failure shrinks towards small layers at the origin.
    arbtest::arbtest(|u| {
        let mut scene = one_page_scene();
        for l in &mut scene.layers {
            l.center = [
                f64::from(u.int_in_range(-1000..=1000)?),
                f64::from(u.int_in_range(-1000..=1000)?),
            ];
            l.size = [
                f64::from(u.int_in_range(1..=900)?),
                f64::from(u.int_in_range(1..=900)?),
            ];
        }
        let opts = SheetOptions {
            page: *u.choose(&[Page::A4, Page::A3, Page::Letter])?,
            frame: None,
            ..SheetOptions::default()
        };
        let windows = check_options(&opts).unwrap();
        let t = tiling(&scene, &opts, None).unwrap();
        for (k, lt) in t.iter().enumerate() {
            let e = lt.extent;
            let ring = lt.ring;
            let want = [e[0] - ring, e[1] - ring, e[2] + ring, e[3] + ring];
            // The tiles cover the extent and its ring; the last ones still overlap it.
            let first = lt.tile_window(0, 0, opts.overlap_mm);
            let last = lt.tile_window(lt.rows - 1, lt.cols - 1, opts.overlap_mm);
            assert!(
                first[0] <= want[0] + 1e-9 && first[3] >= want[3] - 1e-9,
                "layer {k}"
            );
            assert!(
                last[2] >= want[2] - 1e-9 && last[1] <= want[1] + 1e-9,
                "layer {k}"
            );
            assert!(
                last[0] < want[2] && last[3] > want[1],
                "layer {k}: a tile shows nothing"
            );
            // No orientation takes fewer pages.
            for &(_, [ww, wh]) in &windows {
                let n = |len: f64, win: f64| {
                    if len <= win {
                        1
                    } else {
                        ((len - win) / (win - opts.overlap_mm)).ceil() as usize + 1
                    }
                };
                let other = n(want[2] - want[0], ww) * n(want[3] - want[1], wh);
                assert!(
                    lt.pages() <= other,
                    "layer {k}: {} pages, {other} turned",
                    lt.pages()
                );
            }
        }
        Ok(())
    })
    .budget_ms(300);
}

#[test]
fn labels_stay_inside_the_page_even_with_a_long_name() {
    let d = random_design(one_page_scene(), 6);
    for page in [Page::A4, Page::Letter] {
        let o = SheetOptions {
            page,
            name: "a very long design name ".repeat(10),
            ..SheetOptions::default()
        };
        assert!(o.frame.is_some());
        let l = layout(&d, &o).unwrap();
        for s in &l.sheets {
            for m in &s.marks {
                if let Mark::Text { at, size, text } = m {
                    let right = at[0] + size * text_width_em(text);
                    assert!(
                        right <= s.page[0] - o.margin_mm + 1e-6,
                        "{text:?} ends at {right}"
                    );
                    assert!(*size > 0.5, "still legible");
                }
            }
        }
    }
}

#[test]
fn registration_marks_are_identical_on_every_layer() {
    // With the frame out to the wall every layer's extent is the body's.
    let d = random_design(preset("lego-lamp-film").unwrap(), 2);
    let l = layout(&d, &film(Page::A3)).unwrap();
    let regs = |s: &Sheet| -> Vec<Mark> {
        s.clipped
            .iter()
            .filter(|m| matches!(m, Mark::Circle { .. }))
            .cloned()
            .collect()
    };
    assert_eq!(regs(&l.sheets[0]).len(), 8);
    assert_eq!(regs(&l.sheets[0]), regs(&l.sheets[1]));
    assert_eq!(regs(&l.sheets[0]), regs(&l.sheets[2]));
}

#[test]
fn outlines_cover_exactly_the_blocker_cells() {
    arbtest::arbtest(|u| {
        let scene = one_page_scene();
        let layers = crate::testkit::arb_layers(u, &scene)?;
        outlines_cover(&crate::testkit::design(scene, layers));
        Ok(())
    })
    .budget_ms(300);
}

fn outlines_cover(d: &Design) {
    let l = layout(d, &unframed()).unwrap();
    let s = &l.sheets[0];
    let layer = &d.scene.layers[0];
    // Shoelace area of the loops (v down: positive = blocker) equals the blocker area.
    let area: f64 = s
        .outlines
        .iter()
        .map(|lp| {
            let n = lp.len();
            (0..n)
                .map(|i| {
                    let (a, b) = (lp[i], lp[(i + 1) % n]);
                    a[0] * b[1] - b[0] * a[1]
                })
                .sum::<f64>()
                / 2.0
        })
        .sum();
    let [px, py] = layer.pitch();
    let want = d.layers[0].blocker_count() as f64 * px * py;
    // Loops are rounded to 1 µm, so allow a thousandth of the area (at least of one cell).
    assert!(
        (area - want).abs() < 1e-3 * want.max(px * py),
        "{area} vs {want}"
    );
}

#[test]
fn bad_options_are_refused() {
    let d = random_design(one_page_scene(), 4);
    let mut o = SheetOptions {
        margin_mm: 60.0,
        ..SheetOptions::default()
    };
    assert!(export(&d, &o).is_err());
    o.margin_mm = f64::NAN;
    assert!(export(&d, &o).is_err());
    o.margin_mm = 10.0;
    o.overlap_mm = 100.0;
    assert!(export(&d, &o).is_err());
    o.overlap_mm = 10.0;
    let mut huge = d.clone();
    huge.scene.layers[1].size = [20_000.0, 20_000.0];
    assert!(export(&huge, &o).is_err(), "too many pages");
    o.page = Page::Custom {
        width_mm: -1.0,
        height_mm: 100.0,
    };
    assert!(export(&d, &o).is_err());
}

#[test]
fn far_apart_layers_are_refused_without_walking_the_tiles() {
    // Issue 15: a layer centred at 1e9 mm walked rows × cols (~10¹⁴) tiles first.
    let mut scene = one_page_scene();
    scene.layers[0].center = [1e9, 1e9];
    // A frame out to a wall round both is refused: beyond the 10 m export range.
    assert!(check(&scene, &SheetOptions::default()).is_err());
    let t0 = std::time::Instant::now();
    let pages = check(&scene, &unframed()).unwrap();
    assert!(t0.elapsed().as_secs_f64() < 1.0);
    // Each layer is laid out on its own and fits one page.
    assert_eq!(pages, 2);
    let mut huge = one_page_scene();
    huge.layers[0].size = [1e300, 1e300];
    let e = check(&huge, &unframed()).unwrap_err();
    assert!(e.to_string().contains("--page"), "{e}");
    let big = SheetOptions {
        page: Page::Custom {
            width_mm: 5081.0,
            height_mm: 300.0,
        },
        ..SheetOptions::default()
    };
    assert!(
        check(&one_page_scene(), &big)
            .unwrap_err()
            .to_string()
            .contains("5080")
    );
}

#[test]
fn output_is_deterministic() {
    let d = random_design(preset("small").unwrap(), 5);
    let o = SheetOptions {
        mirror: true,
        ..SheetOptions::default()
    };
    let a = export(&d, &o).unwrap();
    let b = export(&d, &o).unwrap();
    assert_eq!(a.files, b.files);
    assert!(a.get("sheets.pdf").unwrap().starts_with(b"%PDF-"));
    assert!(a.get("sheets/18.svg").is_some());
    assert!(a.get("sheets/19.svg").is_none());
}

#[test]
fn numbers_have_fixed_precision() {
    assert_eq!(num(1.0), "1");
    assert_eq!(num(-0.0001), "0");
    assert_eq!(num(2.864583333), "2.865");
    assert_eq!(num(-12.5), "-12.5");
}
