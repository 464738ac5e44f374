//! Ray-by-ray evaluation of docs/format.md's formulas, one segment per (pixel, light), for tests.
//! Slow and obviously right: it shares only the crossing formula and the cell lookup. For
//! built scenes [`built`] traces each ray's segment through every slab against every grown
//! blocker box, exactly or as the engine's sub-slab rectangles.

use rayon::prelude::*;

use crate::grid::LayerGrid;
use crate::scene::{Build, Outside, Profile, Scene, Shape, crossing};

/// Visible-light count per pixel on the ideal plane, by tracing every segment through every
/// layer.
pub fn physical(scene: &Scene, layers: &[LayerGrid]) -> Vec<u32> {
    let (xs, ys) = scene.pixel_centers();
    let lights = scene.light_positions();
    let mut out = Vec::with_capacity(xs.len() * ys.len());
    for &py in &ys {
        for &px in &xs {
            let lit = lights
                .iter()
                .filter(|l| (0..layers.len()).all(|k| ray_open(scene, layers, k, px, py, l)))
                .count();
            out.push(lit as u32);
        }
    }
    out
}

/// How a layer is tested against one ray in [`built`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slab {
    /// The whole segment through the slab against every grown blocker box: the truth.
    Exact,
    /// The slab cut into this many equal sub-slabs, each sub-segment replaced by its bounding
    /// rectangle widened by the growth: what the engine computes (see `render::tables`).
    Boxes(usize),
}

/// Light per pixel under the scene's build model, in units of one light (`Σ_l Π_k t_k`), by
/// tracing every segment: film multiplies τ per blocking layer; a printed layer blocks when
/// the segment through its slab meets a grown blocker (or grown housing), tested as `slab`
/// says. Without a build this is [`physical`].
pub fn built(scene: &Scene, layers: &[LayerGrid], slab: Slab) -> Vec<f64> {
    let n = scene.light_model.map_or(1, |m| m.per_axis());
    built_sampled(scene, layers, slab, n, COVERAGE)
}

/// Points per axis of each emitter sample cell at which a disc's coverage is tested (the
/// definition of a disc's sample weights, docs/format.md).
const COVERAGE: usize = 8;

/// [`built`] with every emitter sampled `n × n` times, each sample's disc coverage tested at
/// `cover × cover` points (the brute-force reference: large n). Under a light model each ray
/// carries `sample weight × cos θ_screen · I(θ_emitter) / r²` (times z², so a light straight
/// above gives 1), traced from the sample's own position; without one, 1.
pub fn built_sampled(
    scene: &Scene,
    layers: &[LayerGrid],
    slab: Slab,
    n: usize,
    cover: usize,
) -> Vec<f64> {
    let (tau, thickness, growth) = match scene.build {
        None => (0.0, 0.0, 0.0),
        Some(Build::Film(f)) => (f.blocker_transmittance, 0.0, 0.0),
        Some(Build::Printed(p)) => (0.0, p.thickness, p.growth),
    };
    per_ray(scene, &ray_lights(scene, n, cover), |mut t, [px, py], l| {
        for k in 0..layers.len() {
            let blocked = if thickness == 0.0 {
                !ray_open(scene, layers, k, px, py, l)
            } else {
                slab_blocked(scene, layers, k, [px, py], l, thickness, growth, slab)
            };
            if blocked {
                t *= tau;
            }
        }
        t
    })
}

/// Light per pixel, the sum over `lights` (each ray's light and sample weight) of
/// `through(radiometry × sample weight, pixel, light)`: what is left of the ray past the
/// layers. Rows in parallel; each pixel is still traced alone, light by light.
fn per_ray(
    scene: &Scene,
    lights: &[([f64; 3], f64)],
    through: impl Fn(f64, [f64; 2], &[f64; 3]) -> f64 + Sync,
) -> Vec<f64> {
    let (xs, ys) = scene.pixel_centers();
    let through = &through;
    ys.par_iter()
        .flat_map_iter(|&py| {
            xs.iter().map(move |&px| {
                let mut v = 0.0;
                for (l, sw) in lights {
                    v += through(radiometry(scene, [px, py], l) * sw, [px, py], l);
                }
                v
            })
        })
        .collect()
}

/// The divisor of brightness from first principles: the largest pixel value with no layers
/// (the light count for ideal lights).
pub fn scale(scene: &Scene) -> f64 {
    scale_sampled(
        scene,
        scene.light_model.map_or(1, |m| m.per_axis()),
        COVERAGE,
    )
}

/// [`scale`] with every emitter sampled `n × n` times (see [`built_sampled`]).
pub fn scale_sampled(scene: &Scene, n: usize, cover: usize) -> f64 {
    let (xs, ys) = scene.pixel_centers();
    let lights = ray_lights(scene, n, cover);
    ys.iter()
        .flat_map(|&py| xs.iter().map(move |&px| (px, py)))
        .map(|(px, py)| {
            lights
                .iter()
                .map(|(l, sw)| radiometry(scene, [px, py], l) * sw)
                .sum::<f64>()
        })
        .fold(0.0, f64::max)
}

/// Every ray's light: each light itself (weight 1) without a light model; under one, the
/// emitter's `n × n` samples over its bounding square (centres of equal sub-squares), each
/// weighted by its share of the emitter's area: `1/n²` for a square, for a disc the share of
/// `cover²` points of the sub-square that lie in the disc over all points in the disc.
fn ray_lights(scene: &Scene, n: usize, cover: usize) -> Vec<([f64; 3], f64)> {
    let centres = scene.light_positions();
    let Some(model) = scene.light_model else {
        return centres.into_iter().map(|q| (q, 1.0)).collect();
    };
    let Some(e) = model.emitter else {
        return centres.into_iter().map(|q| (q, 1.0)).collect();
    };
    let size = e.size;
    // Position of sample s of n along an axis, from the low edge.
    let at = |s: usize| size * ((s as f64 + 0.5) / n as f64 - 0.5);
    let mut weights = vec![0.0; n * n];
    match e.shape {
        Shape::Square => weights.fill(1.0),
        Shape::Disc => {
            let m = n * cover;
            let fine = |s: usize| size * ((s as f64 + 0.5) / m as f64 - 0.5);
            for yb in 0..m {
                for xa in 0..m {
                    let (x, y) = (fine(xa), fine(yb));
                    if x * x + y * y <= size * size / 4.0 {
                        weights[(yb / cover) * n + xa / cover] += 1.0;
                    }
                }
            }
        }
    }
    let total: f64 = weights.iter().sum();
    let mut out = Vec::with_capacity(centres.len() * n * n);
    for q in &centres {
        for b in 0..n {
            for a in 0..n {
                // Rows from +y, as grid lights.
                out.push((
                    [q[0] + at(a), q[1] - at(b), q[2]],
                    weights[b * n + a] / total,
                ));
            }
        }
    }
    out
}

/// Irradiance factor of the ray from light sample `l` to screen point `p` (z = 0) under the
/// scene's light model, from the vectors: the profile `cosⁿ` of the angle between the
/// emitter's normal (straight down) and the ray, the screen's cosine and `1/r²` when the
/// model has falloff, scaled by the sample's height² so a light straight above gives 1.
fn radiometry(scene: &Scene, p: [f64; 2], l: &[f64; 3]) -> f64 {
    let Some(m) = scene.light_model else {
        return 1.0;
    };
    let d = [p[0] - l[0], p[1] - l[1], -l[2]];
    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let cos_emitter = -d[2] / r; // emitter normal (0, 0, −1)
    let cos_screen = -d[2] / r; // screen normal (0, 0, 1) against the incoming direction −d
    let exponent = match m.profile {
        Profile::Isotropic => 0.0,
        Profile::Lambertian => 1.0,
        Profile::Beam(angle) => 0.5f64.ln() / (angle / 2.0).to_radians().cos().ln(),
    };
    let intensity = cos_emitter.powf(exponent);
    if m.falloff {
        intensity * cos_screen * l[2] * l[2] / (r * r)
    } else {
        intensity
    }
}

/// Cell indices that can meet `[lo, hi]` (in cell units), with a margin of two cells (more
/// than the growth) on each side, clamped to the grid: only a speed-up, each candidate is
/// still tested exactly.
fn near(lo: f64, hi: f64, n: usize) -> (usize, usize) {
    let a = lo.floor() - 2.0;
    let b = hi.floor() + 3.0;
    (
        a.clamp(0.0, n as f64) as usize,
        b.clamp(0.0, n as f64) as usize,
    )
}

/// Whether the segment of the ray through layer k's slab `[z, z + thickness]` meets a grown
/// blocker or the grown housing.
#[allow(clippy::too_many_arguments)]
fn slab_blocked(
    scene: &Scene,
    layers: &[LayerGrid],
    k: usize,
    p: [f64; 2],
    l: &[f64; 3],
    thickness: f64,
    g: f64,
    slab: Slab,
) -> bool {
    let layer = &scene.layers[k];
    let grid = &layers[k];
    let blocked_out = scene.outside == Outside::Blocked;
    // Cell units from the grid's first edge: column c is u ∈ [c, c + 1], row r is v ∈ [r, r + 1]
    // (v down from the top edge). Grown boxes are open sets, so a ray grazing one passes.
    let left = layer.center[0] - layer.size[0] / 2.0;
    let top = layer.center[1] + layer.size[1] / 2.0;
    let (su, sv) = (
        grid.cols as f64 / layer.size[0],
        grid.rows as f64 / layer.size[1],
    );
    let (nu, nv) = (grid.cols as f64, grid.rows as f64);
    let at = |z: f64| [crossing(p[0], l[0], z, l[2]), crossing(p[1], l[1], z, l[2])];
    match slab {
        Slab::Exact => {
            let (a, b) = (at(layer.z), at(layer.z + thickness));
            let (ua, ub) = ((a[0] - left) * su, (b[0] - left) * su);
            let (va, vb) = ((top - a[1]) * sv, (top - b[1]) * sv);
            let (gu, gv) = (g * su, g * sv);
            // The depth interval (open) during which the segment is strictly inside (lo, hi).
            let inside = |a: f64, b: f64, lo: f64, hi: f64| -> Option<(f64, f64)> {
                let d = b - a;
                if d == 0.0 {
                    return (lo < a && a < hi).then_some((0.0, 1.0));
                }
                let (t0, t1) = ((lo - a) / d, (hi - a) / d);
                let (t0, t1) = (t0.min(t1).max(0.0), t0.max(t1).min(1.0));
                (t0 < t1).then_some((t0, t1))
            };
            if blocked_out {
                // The housing fills everything beyond the grid, grown inwards by g.
                let out = inside(ua, ub, f64::NEG_INFINITY, gu).is_some()
                    || inside(ua, ub, nu - gu, f64::INFINITY).is_some()
                    || inside(va, vb, f64::NEG_INFINITY, gv).is_some()
                    || inside(va, vb, nv - gv, f64::INFINITY).is_some();
                if out {
                    return true;
                }
            }
            let (c_lo, c_hi) = near(ua.min(ub), ua.max(ub), grid.cols);
            let (r_lo, r_hi) = near(va.min(vb), va.max(vb), grid.rows);
            let cols: Vec<(usize, (f64, f64))> = (c_lo..c_hi)
                .filter_map(|c| {
                    inside(ua, ub, c as f64 - gu, c as f64 + 1.0 + gu).map(|iv| (c, iv))
                })
                .collect();
            (r_lo..r_hi).any(|r| {
                let Some((r0, r1)) = inside(va, vb, r as f64 - gv, r as f64 + 1.0 + gv) else {
                    return false;
                };
                cols.iter()
                    .any(|&(c, (c0, c1))| grid.get(c, r) && c0.max(r0) < c1.min(r1))
            })
        }
        Slab::Boxes(n) => (0..n).any(|s| {
            let za = layer.z + thickness * s as f64 / n as f64;
            let zb = layer.z + thickness * (s + 1) as f64 / n as f64;
            let (e, f) = (at(za), at(zb));
            let u0 = (e[0].min(f[0]) - g - left) * su;
            let u1 = (e[0].max(f[0]) + g - left) * su;
            let v0 = (top - (e[1].max(f[1]) + g)) * sv;
            let v1 = (top - (e[1].min(f[1]) - g)) * sv;
            if blocked_out && (u0 < 0.0 || u1 > nu || v0 < 0.0 || v1 > nv) {
                return true;
            }
            let (c_lo, c_hi) = near(u0, u1, grid.cols);
            let (r_lo, r_hi) = near(v0, v1, grid.rows);
            (r_lo..r_hi).any(|r| {
                v1 > r as f64
                    && v0 < r as f64 + 1.0
                    && (c_lo..c_hi).any(|c| grid.get(c, r) && u1 > c as f64 && u0 < c as f64 + 1.0)
            })
        }),
    }
}

/// Fractional potential per pixel, by counting blocking layers along every segment.
pub fn fractional(scene: &Scene, layers: &[LayerGrid]) -> Vec<f64> {
    let (xs, ys) = scene.pixel_centers();
    let lights = scene.light_positions();
    let n = layers.len();
    let mut out = Vec::with_capacity(xs.len() * ys.len());
    for &py in &ys {
        for &px in &xs {
            // Σ_l (N − α) in integers, so ties in the 8-bit rounding fall as in exact arithmetic.
            let mut sum = 0usize;
            for l in &lights {
                let alpha = (0..n)
                    .filter(|&k| !ray_open(scene, layers, k, px, py, l))
                    .count();
                sum += n - alpha;
            }
            out.push(sum as f64 / (n * lights.len()) as f64);
        }
    }
    out
}

fn ray_open(scene: &Scene, layers: &[LayerGrid], k: usize, px: f64, py: f64, l: &[f64; 3]) -> bool {
    let layer = &scene.layers[k];
    let x = crossing(px, l[0], layer.z, l[2]);
    let y = crossing(py, l[1], layer.z, l[2]);
    match layer.cell_at(x, y) {
        Some((c, r)) => !layers[k].get(c, r),
        None => scene.outside == Outside::Open,
    }
}

/// Light per pixel of per-cell transmittances `trans[k][r·cols + c]` on a film scene (or one
/// without a build), in units of one light: `Σ_l Π_k t_k`, each ray traced alone through every
/// layer at the cell [`crate::scene::Layer::cell_at`] gives; the housing passes the film's τ
/// where `outside` is blocked (0 without a build) and 1 where open. Under a light model the
/// rays are the emitters' samples, each weighted as in [`built`] (sample weight × radiometry
/// from the ray's own vectors). The reference for `render::gray`.
pub fn gray(scene: &Scene, trans: &[Vec<f64>]) -> Vec<f64> {
    let n = scene.light_model.map_or(1, |m| m.per_axis());
    let tau = match scene.build {
        None => 0.0,
        Some(Build::Film(f)) => f.blocker_transmittance,
        Some(Build::Printed(_)) => panic!("gray layers need a film build or none"),
    };
    let housing = if scene.outside == Outside::Open {
        1.0
    } else {
        tau
    };
    per_ray(
        scene,
        &ray_lights(scene, n, COVERAGE),
        |mut t, [px, py], l| {
            for (k, layer) in scene.layers.iter().enumerate() {
                let x = crossing(px, l[0], layer.z, l[2]);
                let y = crossing(py, l[1], layer.z, l[2]);
                t *= match layer.cell_at(x, y) {
                    Some((c, r)) => trans[k][r * layer.cells[0] + c],
                    None => housing,
                };
            }
            t
        },
    )
}
