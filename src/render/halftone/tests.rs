use super::*;
use crate::export::halftone::screen;
use crate::grid::LayerGrid;
use crate::render::Renderer;
use crate::scene::{Layer, Scene, preset};

fn psnr(a: &[f64], b: &[f64]) -> f64 {
    let mse = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64;
    10.0 * (1.0 / mse).log10()
}

#[test]
fn uniform_layers_pass_the_product_of_their_transmittances() {
    // Every cell passing t_k: each inner beam passes Π t_k, whatever the footprints.
    let mut s = preset("small").unwrap();
    s.outside = Outside::Open;
    let ts = [0.9, 0.5, 0.3];
    let fields: Vec<Field> = s
        .layers
        .iter()
        .zip(ts)
        .map(|(l, t)| Field::cells(l, &vec![t; l.len()]))
        .collect();
    let sh = beam_shadow(&s, &fields, 2).brightness();
    let want = ts.iter().product::<f64>();
    // The central pixels see every light through the grids; the outer ones see past them
    // into the open housing, so they pass more.
    for j in 0..64 {
        for i in 0..64 {
            let v = sh[j * 64 + i];
            if (24..40).contains(&i) && (24..40).contains(&j) {
                assert!((v - want).abs() < 1e-9, "({i}, {j}): {v} vs {want}");
            } else {
                assert!(v >= want - 1e-9);
            }
        }
    }
}

#[test]
fn the_shadow_cannot_tell_the_screens_apart() {
    // Gray random cells on lego-lamp-film: both screens render within a few hundredths
    // of a dB of the continuous cells under the same beams (docs/halftone.md).
    let s = preset("lego-lamp-film").unwrap();
    let mut rng = crate::rng::Rng::new(11);
    let covs: Vec<Vec<f64>> = s
        .layers
        .iter()
        .map(|l| (0..l.len()).map(|_| rng.next_f64() * 0.6).collect())
        .collect();
    let tau = 0.05;
    let cells: Vec<Field> = s
        .layers
        .iter()
        .zip(&covs)
        .map(|(l, c)| {
            let t: Vec<f64> = c.iter().map(|c| 1.0 - c * (1.0 - tau)).collect();
            Field::cells(l, &t)
        })
        .collect();
    let reference = beam_shadow(&s, &cells, 1).brightness();
    for (name, f) in [
        ("clustered", screen as fn(&Layer, &[f64], u32) -> Raster),
        (
            "error diffusion",
            crate::export::halftone::screen_error_diffusion,
        ),
    ] {
        let dots: Vec<Field> = s
            .layers
            .iter()
            .zip(&covs)
            .map(|(l, c)| Field::dots(l, &f(l, c, 600), 600, tau))
            .collect();
        let p = psnr(&beam_shadow(&s, &dots, 1).brightness(), &reference);
        println!("{name}: {p:.1} dB against the continuous cells");
        assert!(p > 40.0, "{name}: {p}");
    }
}

#[test]
fn under_a_light_model_uniform_layers_scale_the_clear_image() {
    // Weighted beams: with every cell passing t_k, each inner pixel gets Π t_k of what it
    // gets through clear layers, and the clear stack's brightest pixel is 1.
    // The preset's own panel model (`WS2812B_FILM`, 3 × 3 samples).
    let s = preset("lego-lamp-film").unwrap();
    assert!(s.light_model.is_some());
    let ts = [0.9, 0.5, 0.3];
    let uniform = |t: [f64; 3]| -> Vec<Field> {
        s.layers
            .iter()
            .zip(t)
            .map(|(l, t)| Field::cells(l, &vec![t; l.len()]))
            .collect()
    };
    let clear = beam_shadow(&s, &uniform([1.0; 3]), 2);
    let gray = beam_shadow(&s, &uniform(ts), 2);
    assert_eq!(clear.scale, gray.scale);
    let b = clear.brightness();
    assert!((b.iter().fold(0.0f64, |m, &v| m.max(v)) - 1.0).abs() < 1e-12);
    let want = ts.iter().product::<f64>();
    for j in 40..56 {
        for i in 40..56 {
            let n = j * 96 + i;
            assert!((gray.lit[n] - want * clear.lit[n]).abs() < 1e-9 * clear.lit[n]);
        }
    }
    // The vignetting: a corner gets less than the centre.
    assert!(
        b[0] < 0.9 * b[48 * 96 + 48],
        "{} vs {}",
        b[0],
        b[48 * 96 + 48]
    );
}

#[test]
fn with_one_varying_layer_the_product_of_means_is_exact() {
    // Only layer 1 varies (a halftone), the others are uniform: the mean of the product
    // over a pixel is the product of the means, so splitting pixels changes nothing (the
    // sub-pixels' box integrals add up to the pixel's: the integrals are exact).
    // Ideal lights: a light model weighs each sub-pixel's beams at its own centre, so
    // splitting pixels changes the weights too.
    let s = preset("lego-lamp-film").unwrap().without_light_model();
    let mut rng = crate::rng::Rng::new(9);
    let fields: Vec<Field> = s
        .layers
        .iter()
        .enumerate()
        .map(|(k, l)| {
            if k == 1 {
                let cov: Vec<f64> = (0..l.len()).map(|_| rng.next_f64()).collect();
                Field::dots(l, &screen(l, &cov, 600), 600, 0.05)
            } else {
                Field::cells(l, &vec![0.7; l.len()])
            }
        })
        .collect();
    let a = beam_shadow(&s, &fields, 1).brightness();
    let b = beam_shadow(&s, &fields, 3).brightness();
    // The central pixels, whose beams stay inside the uniform layers' grids (beyond them
    // the housing makes those layers vary too).
    let worst = (32..64)
        .flat_map(|j| (32..64).map(move |i| j * 96 + i))
        .map(|n| (a[n] - b[n]).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "{worst}");
}

#[test]
fn beams_converge_to_the_point_sampled_image_as_pixels_shrink() {
    // A binary design: with sub-pixels the beam render is a box-filtered version of the
    // engine's point-sampled image; both agree closely, and the halftone of a binary design
    // (cells fully covered or clear) renders as its cells do.
    // The same under the lego-lamp panel's light model (emitter samples, weights, the
    // brightest pixel as divisor).
    let lit = preset("lego-lamp-film").unwrap();
    assert!(lit.light_model.is_some(), "the preset models its panel");
    for s in [lit.without_light_model(), lit] {
        point_and_beam_agree(&s);
    }
}

fn point_and_beam_agree(s: &Scene) {
    let s = s.clone();
    let layers = crate::testkit::random_layers_with(&mut crate::rng::Rng::new(7), &s, 0.3);
    let tau = s.build.unwrap().blocker_transmittance();
    let engine = Renderer::new(&s).physical(&layers).brightness();
    let t = |g: &LayerGrid| -> Vec<f64> {
        g.blocker
            .iter()
            .map(|&b| if b { tau } else { 1.0 })
            .collect()
    };
    let cells: Vec<Field> = s
        .layers
        .iter()
        .zip(&layers)
        .map(|(l, g)| Field::cells(l, &t(g)))
        .collect();
    let beam = beam_shadow(&s, &cells, 1).brightness();
    let p = psnr(&beam, &engine);
    assert!(p > 25.0, "beam vs point {p:.2} dB");
    let dots: Vec<Field> = s
        .layers
        .iter()
        .zip(&layers)
        .map(|(l, g)| {
            let cov: Vec<f64> = g.blocker.iter().map(|&b| f64::from(u8::from(b))).collect();
            Field::dots(l, &screen(l, &cov, 300), 300, tau)
        })
        .collect();
    let printed = beam_shadow(&s, &dots, 1).brightness();
    let p = psnr(&printed, &beam);
    assert!(p > 40.0, "binary halftone vs cells {p:.2} dB");
}
