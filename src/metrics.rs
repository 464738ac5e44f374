//! Image quality figures of a render against its target, both linear light in [0, 1]: PSNR
//! and SSIM of the linear values (what the optimiser matches, and the figure of designs made
//! before colour management, at `--gamma 1`), the same two of the sRGB-encoded images (what a
//! viewer compares on a screen), and the mean CIEDE2000 difference of the two as neutral grays
//! (a perceptual lightness error, in ΔE00 units).
//!
//! The project reports these on the physical image only (docs/format.md).

use serde::{Deserialize, Serialize};

use crate::colour;

/// Quality of a physical render against the target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// PSNR of the linear images (irradiance against the linear target).
    pub psnr_db: f64,
    /// SSIM of the linear images.
    pub ssim: f64,
    /// Sum of squared differences over all pixels, brightness in [0, 1] (linear).
    pub energy: f64,
    /// PSNR of the sRGB-encoded images (both encoded with the sRGB curve first).
    pub psnr_srgb_db: f64,
    /// SSIM of the sRGB-encoded images.
    pub ssim_srgb: f64,
    /// Mean CIEDE2000 difference per pixel, both taken as neutral grays of that luminance.
    pub ciede2000_mean: f64,
}

impl Metrics {
    /// Compare `image` with `target`, both `width × height` values in [0, 1].
    pub fn compare(image: &[f64], target: &[f64], width: usize, height: usize) -> Metrics {
        let a = encoded(image);
        let b = encoded(target);
        Metrics {
            psnr_db: psnr(image, target),
            ssim: ssim(image, target, width, height),
            energy: energy(image, target),
            psnr_srgb_db: psnr(&a, &b),
            ssim_srgb: ssim(&a, &b, width, height),
            ciede2000_mean: gray_ciede2000(image, target),
        }
    }
}

impl Metrics {
    /// The figures for people, each named by its space: `PSNR 21.35 dB, SSIM 0.6123 (linear)
    /// · PSNR 24.10 dB, SSIM 0.7012 (sRGB-encoded) · ΔE00 3.21`.
    pub fn summary(&self) -> String {
        format!(
            "PSNR {:.2} dB, SSIM {:.4} (linear) · PSNR {:.2} dB, SSIM {:.4} (sRGB-encoded) · ΔE00 {:.2}",
            self.psnr_db, self.ssim, self.psnr_srgb_db, self.ssim_srgb, self.ciede2000_mean
        )
    }
}

/// Linear light → sRGB-encoded values in [0, 1].
pub fn encoded(linear: &[f64]) -> Vec<f64> {
    linear.iter().map(|&v| colour::linear_to_srgb(v)).collect()
}

/// Mean CIEDE2000 difference of two linear gray images, each pixel a neutral gray (a* = b* =
/// 0) of that luminance.
pub fn gray_ciede2000(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let lab = |y: f64| [colour::lightness(y.clamp(0.0, 1.0)), 0.0, 0.0];
    let total: f64 = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| colour::ciede2000(lab(x), lab(y)))
        .sum();
    total / a.len().max(1) as f64
}

/// Sum of squared differences.
pub fn energy(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Peak signal-to-noise ratio in dB for a peak of 1. Identical images give +inf, capped at 99 dB
/// so the value stays a JSON number.
pub fn psnr(a: &[f64], b: &[f64]) -> f64 {
    let mse = energy(a, b) / a.len().max(1) as f64;
    if mse <= 1e-10 {
        99.0
    } else {
        (10.0 * (1.0 / mse).log10()).min(99.0)
    }
}

/// Mean structural similarity (Wang et al. 2004): 11×11 Gaussian window, σ = 1.5,
/// K1 = 0.01, K2 = 0.03, peak 1, averaged over the windows that lie inside the image.
/// Images smaller than the window use a window as large as the image.
pub fn ssim(a: &[f64], b: &[f64], width: usize, height: usize) -> f64 {
    assert_eq!(a.len(), width * height);
    assert_eq!(b.len(), width * height);
    let radius = 5.min((width.min(height).saturating_sub(1)) / 2);
    let kernel: Vec<f64> = {
        let k: Vec<f64> = (0..=2 * radius)
            .map(|i| {
                let d = i as f64 - radius as f64;
                (-d * d / (2.0 * 1.5 * 1.5)).exp()
            })
            .collect();
        let s: f64 = k.iter().sum();
        k.into_iter().map(|v| v / s).collect()
    };
    let filter = |img: &[f64]| -> Vec<f64> { separable_valid(img, width, height, &kernel) };
    let aa: Vec<f64> = a.iter().map(|x| x * x).collect();
    let bb: Vec<f64> = b.iter().map(|x| x * x).collect();
    let ab: Vec<f64> = a.iter().zip(b).map(|(x, y)| x * y).collect();
    let (ma, mb, saa, sbb, sab) = (filter(a), filter(b), filter(&aa), filter(&bb), filter(&ab));
    let (c1, c2) = (0.01f64.powi(2), 0.03f64.powi(2));
    let n = ma.len();
    let mut total = 0.0;
    for i in 0..n {
        let (mx, my) = (ma[i], mb[i]);
        let vx = saa[i] - mx * mx;
        let vy = sbb[i] - my * my;
        let cxy = sab[i] - mx * my;
        total +=
            ((2.0 * mx * my + c1) * (2.0 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2));
    }
    total / n.max(1) as f64
}

fn separable_valid(img: &[f64], w: usize, h: usize, k: &[f64]) -> Vec<f64> {
    let n = k.len();
    let (ow, oh) = (w + 1 - n, h + 1 - n);
    let mut tmp = vec![0.0; ow * h];
    for y in 0..h {
        for x in 0..ow {
            tmp[y * ow + x] = (0..n).map(|t| k[t] * img[y * w + x + t]).sum();
        }
    }
    let mut out = vec![0.0; ow * oh];
    for y in 0..oh {
        for x in 0..ow {
            out[y * ow + x] = (0..n).map(|t| k[t] * tmp[(y + t) * ow + x]).sum();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_images_are_perfect() {
        let a: Vec<f64> = (0..400).map(|i| (i % 17) as f64 / 16.0).collect();
        assert_eq!(psnr(&a, &a), 99.0);
        assert!((ssim(&a, &a, 20, 20) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn psnr_of_constant_offset() {
        let a = vec![0.5; 100];
        let b = vec![0.6; 100];
        assert!((psnr(&a, &b) - 20.0).abs() < 1e-9);
        assert!(ssim(&a, &b, 10, 10) < 1.0);
    }

    #[test]
    fn encoded_figures_weigh_the_darks() {
        // The same linear error costs more in the encoded space near black than near white.
        let (w, h) = (12, 12);
        let dark = vec![0.02; w * h];
        let dark_off = vec![0.04; w * h];
        let light = vec![0.80; w * h];
        let light_off = vec![0.82; w * h];
        let d = Metrics::compare(&dark_off, &dark, w, h);
        let l = Metrics::compare(&light_off, &light, w, h);
        assert!((d.psnr_db - l.psnr_db).abs() < 1e-6);
        assert!(d.psnr_srgb_db < l.psnr_srgb_db - 10.0, "{d:?} {l:?}");
        assert!(d.ciede2000_mean > 3.0 * l.ciede2000_mean, "{d:?} {l:?}");
        let same = Metrics::compare(&dark, &dark, w, h);
        assert_eq!((same.psnr_srgb_db, same.ciede2000_mean), (99.0, 0.0));
    }
}
