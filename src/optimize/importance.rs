//! Pixel importance for the bottom-up phase (§4.2): patch errors d(k), user importance u(k) from
//! a gray mask and/or an edge detector, q(k) = 1 + d(k)·u(k), and the K most significant pixels.
//!
//! Everything here works on plain row-major images of brightness in [0, 1]; the gateways (which
//! cells a pixel's rays cross) live with the ray geometry in the optimiser.

/// Patch side for an image of `width × height` pixels: 5 at 256², scaled in proportion to the
/// image size (§5), rounded to an odd number, at least 1.
pub fn patch_size(width: usize, height: usize) -> usize {
    let scaled = 5.0 * (width.max(height) as f64) / 256.0;
    let half = ((scaled - 1.0) / 2.0).round().max(0.0) as usize;
    2 * half + 1
}

/// Patch mismatch d(k): the mean squared error over the `patch × patch` window centred on each
/// pixel (clipped at the border), normalised so the worst patch has 1 and a perfect match 0.
pub fn patch_errors(
    image: &[f64],
    target: &[f64],
    width: usize,
    height: usize,
    patch: usize,
) -> Vec<f64> {
    assert_eq!(image.len(), width * height);
    assert_eq!(target.len(), width * height);
    let sq: Vec<f64> = image
        .iter()
        .zip(target)
        .map(|(a, b)| (a - b) * (a - b))
        .collect();
    let mean = box_mean(&sq, width, height, patch / 2);
    let worst = mean.iter().cloned().fold(0.0, f64::max);
    if worst <= 0.0 {
        return vec![0.0; mean.len()];
    }
    mean.into_iter().map(|v| v / worst).collect()
}

/// Mean over the (2·radius + 1)² window around each pixel, clipped at the border.
fn box_mean(v: &[f64], w: usize, h: usize, radius: usize) -> Vec<f64> {
    // Summed-area table with a zero border row and column.
    let mut sat = vec![0.0f64; (w + 1) * (h + 1)];
    for y in 0..h {
        let mut row = 0.0;
        for x in 0..w {
            row += v[y * w + x];
            sat[(y + 1) * (w + 1) + x + 1] = sat[y * (w + 1) + x + 1] + row;
        }
    }
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        let (y0, y1) = (y.saturating_sub(radius), (y + radius + 1).min(h));
        for x in 0..w {
            let (x0, x1) = (x.saturating_sub(radius), (x + radius + 1).min(w));
            let s = sat[y1 * (w + 1) + x1] - sat[y0 * (w + 1) + x1] - sat[y1 * (w + 1) + x0]
                + sat[y0 * (w + 1) + x0];
            out[y * w + x] = s / ((x1 - x0) * (y1 - y0)) as f64;
        }
    }
    out
}

/// q(k) = 1 + d(k)·u(k) (Eq. 5); u = 1 everywhere when the user gave none.
pub fn pixel_importance(d: &[f64], u: Option<&[f64]>) -> Vec<f64> {
    match u {
        Some(u) => d.iter().zip(u).map(|(d, u)| 1.0 + d * u).collect(),
        None => d.iter().map(|d| 1.0 + d).collect(),
    }
}

/// Indices of the `k` pixels of largest importance, most important first (ties: lower index).
pub fn most_significant(q: &[f64], k: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..q.len()).collect();
    let k = k.min(q.len());
    if k == 0 {
        return Vec::new();
    }
    let cmp = |a: &usize, b: &usize| q[*b].total_cmp(&q[*a]).then(a.cmp(b));
    if k < order.len() {
        order.select_nth_unstable_by(k - 1, cmp);
        order.truncate(k);
    }
    order.sort_by(cmp);
    order
}

/// User importance from a gray mask (values in [0, 1]): black → 1, white → `max`, linear between.
pub fn from_mask(mask: &[f64], max: f64) -> Vec<f64> {
    mask.iter()
        .map(|m| 1.0 + (max - 1.0) * m.clamp(0.0, 1.0))
        .collect()
}

/// Combine user importances pixel by pixel, keeping the larger (a pixel on an edge inside a
/// painted region is as important as the more important of the two says).
pub fn combine(a: Option<Vec<f64>>, b: Option<Vec<f64>>) -> Option<Vec<f64>> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.iter().zip(&b).map(|(x, y)| x.max(*y)).collect()),
        (a, None) => a,
        (None, b) => b,
    }
}

/// Canny-style edges of an image: Gaussian smoothing (σ = 1), Sobel gradient, non-maximum
/// suppression along the gradient direction, then hysteresis between a high threshold (the
/// 90th percentile of the non-zero suppressed magnitudes) and a low one (40 % of it).
/// Returns 1.0 on edge pixels and 0.0 elsewhere.
pub fn edges(image: &[f64], width: usize, height: usize) -> Vec<f64> {
    let (w, h) = (width, height);
    assert_eq!(image.len(), w * h);
    let at = |v: &[f64], x: isize, y: isize| -> f64 {
        let xc = x.clamp(0, w as isize - 1) as usize;
        let yc = y.clamp(0, h as isize - 1) as usize;
        v[yc * w + xc]
    };
    // Separable 5-tap Gaussian, σ = 1.
    let k: [f64; 5] = {
        let raw: Vec<f64> = (-2..=2)
            .map(|d: i32| (-(d * d) as f64 / 2.0).exp())
            .collect();
        let s: f64 = raw.iter().sum();
        [raw[0] / s, raw[1] / s, raw[2] / s, raw[3] / s, raw[4] / s]
    };
    let mut tmp = vec![0.0; w * h];
    for y in 0..h as isize {
        for x in 0..w as isize {
            tmp[y as usize * w + x as usize] = (0..5)
                .map(|t| k[t] * at(image, x + t as isize - 2, y))
                .sum();
        }
    }
    let mut smooth = vec![0.0; w * h];
    for y in 0..h as isize {
        for x in 0..w as isize {
            smooth[y as usize * w + x as usize] =
                (0..5).map(|t| k[t] * at(&tmp, x, y + t as isize - 2)).sum();
        }
    }
    // Sobel.
    let mut gx = vec![0.0; w * h];
    let mut gy = vec![0.0; w * h];
    let mut mag = vec![0.0; w * h];
    for y in 0..h as isize {
        for x in 0..w as isize {
            let s = |dx: isize, dy: isize| at(&smooth, x + dx, y + dy);
            let a = (s(1, -1) + 2.0 * s(1, 0) + s(1, 1)) - (s(-1, -1) + 2.0 * s(-1, 0) + s(-1, 1));
            let b = (s(-1, 1) + 2.0 * s(0, 1) + s(1, 1)) - (s(-1, -1) + 2.0 * s(0, -1) + s(1, -1));
            let n = y as usize * w + x as usize;
            gx[n] = a;
            gy[n] = b;
            mag[n] = a.hypot(b);
        }
    }
    // Non-maximum suppression: keep a pixel only if it is not smaller than its two neighbours
    // along the gradient direction (quantised to 0°, 45°, 90°, 135°).
    let mut thin = vec![0.0; w * h];
    for y in 0..h as isize {
        for x in 0..w as isize {
            let n = y as usize * w + x as usize;
            let m = mag[n];
            if m <= 0.0 {
                continue;
            }
            let angle = gy[n].atan2(gx[n]).to_degrees().rem_euclid(180.0);
            let (dx, dy) = if !(22.5..157.5).contains(&angle) {
                (1, 0)
            } else if angle < 67.5 {
                (1, 1)
            } else if angle < 112.5 {
                (0, 1)
            } else {
                (-1, 1)
            };
            if m >= at(&mag, x + dx, y + dy) && m >= at(&mag, x - dx, y - dy) {
                thin[n] = m;
            }
        }
    }
    let mut nonzero: Vec<f64> = thin.iter().cloned().filter(|&m| m > 1e-9).collect();
    if nonzero.is_empty() {
        return vec![0.0; w * h];
    }
    let at90 = (nonzero.len() - 1) * 9 / 10;
    nonzero.select_nth_unstable_by(at90, f64::total_cmp);
    let high = nonzero[at90];
    let low = 0.4 * high;
    // Hysteresis: strong pixels seed a flood fill through weak (≥ low) 8-neighbours.
    let mut out = vec![0.0; w * h];
    let mut stack: Vec<usize> = (0..w * h).filter(|&n| thin[n] >= high).collect();
    for &n in &stack {
        out[n] = 1.0;
    }
    while let Some(n) = stack.pop() {
        let (x, y) = ((n % w) as isize, (n / w) as isize);
        for dy in -1..=1 {
            for dx in -1..=1 {
                let (xx, yy) = (x + dx, y + dy);
                if xx < 0 || yy < 0 || xx >= w as isize || yy >= h as isize {
                    continue;
                }
                let m = yy as usize * w + xx as usize;
                if out[m] == 0.0 && thin[m] >= low {
                    out[m] = 1.0;
                    stack.push(m);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patch_size_scales_from_five_at_256() {
        assert_eq!(patch_size(256, 256), 5);
        assert_eq!(patch_size(512, 512), 11);
        assert_eq!(patch_size(64, 64), 1);
        assert_eq!(patch_size(128, 100), 3);
    }

    #[test]
    fn patch_errors_are_normalised() {
        let t = vec![0.0; 100];
        let mut im = vec![0.0; 100];
        im[55] = 1.0;
        let d = patch_errors(&im, &t, 10, 10, 3);
        assert_eq!(d.iter().cloned().fold(0.0, f64::max), 1.0);
        assert_eq!(d[0], 0.0);
        assert!(d[44] > 0.0 && d[44] <= 1.0);
    }

    #[test]
    fn most_significant_picks_the_largest() {
        let q = [1.0, 3.0, 2.0, 3.0, 0.5];
        assert_eq!(most_significant(&q, 3), vec![1, 3, 2]);
        assert_eq!(most_significant(&q, 0), Vec::<usize>::new());
        assert_eq!(most_significant(&q, 9).len(), 5);
    }

    #[test]
    fn edges_of_a_step_lie_on_the_step() {
        let (w, h) = (32, 16);
        let img: Vec<f64> = (0..w * h)
            .map(|n| if n % w < 16 { 0.0 } else { 1.0 })
            .collect();
        let e = edges(&img, w, h);
        for y in 2..h - 2 {
            let xs: Vec<usize> = (0..w).filter(|&x| e[y * w + x] > 0.0).collect();
            assert!(!xs.is_empty(), "row {y} has an edge");
            assert!(
                xs.iter().all(|&x| (14..=17).contains(&x)),
                "row {y}: {xs:?}"
            );
        }
    }

    #[test]
    fn mask_maps_black_to_one_and_white_to_max() {
        assert_eq!(from_mask(&[0.0, 1.0, 0.5], 9.0), vec![1.0, 9.0, 5.0]);
    }
}
