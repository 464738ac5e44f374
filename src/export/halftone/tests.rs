use super::*;
use crate::scene::preset;

#[test]
fn each_cell_prints_its_coverage_inside_itself() {
    let s = preset("lego-lamp-film").unwrap();
    let layer = &s.layers[0];
    let [cols, rows] = layer.cells;
    let mut rng = crate::rng::Rng::new(4);
    let cov: Vec<f64> = (0..cols * rows).map(|_| rng.next_f64()).collect();
    let r = screen(layer, &cov, 600);
    let dot = dot_mm(600);
    let [px, py] = layer.pitch();
    let (xb, yb) = (boundaries(cols, px, dot), boundaries(rows, py, dot));
    // 2 mm cells at 600 dpi: 47 or 48 dots a side.
    assert!(xb.windows(2).all(|w| (47..=48).contains(&(w[1] - w[0]))));
    for (rr, cc) in [(0, 0), (5, 17), (63, 63), (30, 2)] {
        let (x0, x1, y0, y1) = (xb[cc], xb[cc + 1], yb[rr], yb[rr + 1]);
        let n: u32 = (y0..y1).map(|y| r.count_row(y, x0, x1)).sum();
        let want = (cov[rr * cols + cc] * ((x1 - x0) * (y1 - y0)) as f64).round();
        assert_eq!(f64::from(n), want, "cell ({cc}, {rr})");
    }
    let total: f64 = (0..rows)
        .flat_map(|rr| (0..cols).map(move |cc| (rr, cc)))
        .map(|(rr, cc)| {
            (cov[rr * cols + cc] * ((xb[cc + 1] - xb[cc]) * (yb[rr + 1] - yb[rr])) as f64).round()
        })
        .sum();
    assert_eq!(r.count() as f64, total, "no dot outside its cell's block");
}

#[test]
fn dots_are_clustered_and_clear_of_the_cell_edge_below_half() {
    // One 2.3 mm cell at 600 dpi, 20 % coverage: a few round dots, none touching the
    // cell's border, every toner dot with toner neighbours (no isolated printer dots).
    let l = Layer {
        z: 1.0,
        size: [2.3, 2.3],
        cells: [1, 1],
        center: [0.0, 0.0],
    };
    let r = screen(&l, &[0.2], 600);
    let (w, h) = (r.width, r.height);
    for x in 0..w {
        assert!(!r.get(x, 0) && !r.get(x, h - 1));
    }
    for y in 0..h {
        assert!(!r.get(0, y) && !r.get(w - 1, y));
    }
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            if r.get(x, y) {
                let n = [(0, 1), (2, 1), (1, 0), (1, 2)]
                    .iter()
                    .filter(|(dx, dy)| r.get(x + dx - 1, y + dy - 1))
                    .count();
                assert!(n >= 1, "isolated dot at ({x}, {y})");
            }
        }
    }
    assert_eq!(r.crop(-1, -1, w + 2, h + 2).count(), r.count());
}

#[test]
fn clustered_dots_have_far_less_toner_edge_than_error_diffusion() {
    // The measurement behind the choice of screen (docs/halftone.md): 2 mm cells at
    // 600 dpi, each coverage on a 10 × 10 block of cells.
    let l = Layer {
        z: 1.0,
        size: [20.0, 20.0],
        cells: [10, 10],
        center: [0.0, 0.0],
    };
    for c in [0.05, 0.1, 0.3, 0.5, 0.7] {
        let cov = vec![c; 100];
        let (a, b) = (screen(&l, &cov, 600), screen_error_diffusion(&l, &cov, 600));
        let (ea, eb) = (edges_per_dot(&a), edges_per_dot(&b));
        let mean = |r: &Raster| r.count() as f64 / (r.width * r.height) as f64;
        println!(
            "coverage {c}: clustered {ea:.2} edges/dot (mean {:.4}), error diffusion {eb:.2} (mean {:.4})",
            mean(&a),
            mean(&b)
        );
        assert!(
            (mean(&b) - c).abs() < 0.01,
            "error diffusion keeps the tone"
        );
        assert!(ea * 1.5 < eb, "coverage {c}: {ea} vs {eb}");
    }
}

#[test]
fn the_curve_sets_the_coverage_and_dpi_is_checked() {
    let s = preset("paper-fig10-film").unwrap();
    let c = coverages(&s, &[0, 255, 128]);
    assert_eq!((c[0], c[1]), (1.0, 0.0));
    assert!(
        (c[2] - (1.0 - 128.0 / 255.0)).abs() < 1e-12,
        "linear default"
    );
    check_dpi(&s, 600).unwrap();
    // 2.34 mm cells: 8 dots need 87 dpi.
    let e = check_dpi(&s, 80).unwrap_err().to_string();
    assert!(e.contains("--dpi 80") && e.contains("--dpi 87"), "{e}");
    assert!(check_dpi(&s, 0).is_err() && check_dpi(&s, 4800).is_err());
    // A layer taller than the printed render's 16-bit column counts is refused, naming it.
    let mut tall = s.clone();
    tall.layers[2].size = [700.0, 700.0];
    check_dpi(&tall, 600).unwrap();
    let e = check_dpi(&tall, 2400).unwrap_err().to_string();
    assert!(e.contains("layer 2") && e.contains("dots tall"), "{e}");
}

#[test]
fn the_png_decodes_to_the_raster() {
    let l = Layer {
        z: 1.0,
        size: [4.0, 3.0],
        cells: [2, 1],
        center: [0.0, 0.0],
    };
    let r = screen(&l, &[0.3, 0.8], 600);
    let png = png_1bit(&r, 600);
    // The dots per inch are recorded (600 dpi = 23 622 dots a metre).
    let dec = png::Decoder::new(std::io::Cursor::new(&png))
        .read_info()
        .unwrap();
    let d = dec.info().pixel_dims.unwrap();
    assert_eq!((d.xppu, d.yppu, d.unit), (23622, 23622, png::Unit::Meter));
    let img = image::load_from_memory(&png).unwrap().to_luma8();
    assert_eq!(
        (img.width() as usize, img.height() as usize),
        (r.width, r.height)
    );
    for y in 0..r.height {
        for x in 0..r.width {
            assert_eq!(img.get_pixel(x as u32, y as u32).0[0] == 0, r.get(x, y));
        }
    }
}

#[test]
fn packing_and_cropping_agree() {
    let mut r = Raster::new(10, 2);
    r.set(0, 0);
    r.set(9, 1);
    assert_eq!(r.packed(true), vec![0x80, 0x00, 0x00, 0x40]);
    assert_eq!(r.packed_white_is_one(), vec![0x7f, 0xff, 0xff, 0xbf]);
    let c = r.crop(9, 1, 3, 3);
    assert!(c.get(0, 0) && c.count() == 1);
    // Word-wise crops equal dot-by-dot ones, at any offset.
    let mut rng = crate::rng::Rng::new(2);
    let mut big = Raster::new(200, 7);
    for y in 0..7 {
        for x in 0..200 {
            if rng.chance(0.4) {
                big.set(x, y);
            }
        }
    }
    for (x0, y0, w, h) in [
        (-70, -2, 150, 5),
        (3, 0, 64, 7),
        (130, 4, 100, 6),
        (0, 0, 200, 7),
    ] {
        let c = big.crop(x0, y0, w, h);
        for v in 0..h {
            for u in 0..w {
                let (x, y) = (x0 + u as i64, y0 + v as i64);
                let want =
                    (0..200).contains(&x) && (0..7).contains(&y) && big.get(x as usize, y as usize);
                assert_eq!(c.get(u, v), want, "({x0}, {y0}) at ({u}, {v})");
            }
        }
        assert_eq!(c.packed(true).len(), w.div_ceil(8) * h);
    }
}
