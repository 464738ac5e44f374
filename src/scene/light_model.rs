//! The light model of a scene (docs/format.md, "Light model"; docs/lights.md): what each light
//! really is — an emitting area instead of a point, an emission profile, and the radiometric
//! falloff at the screen. Absent, every light is today's ideal point of equal strength to every
//! pixel, and nothing here is used.
//!
//! An emitter is sampled on an `n × n` tensor grid over its square (a disc keeps the same
//! samples, each weighted by the share of its sub-square the disc covers), so for grid lights
//! the samples of all emitters are still a grid of light columns × light rows and the engine's
//! separable tables hold. A ray from a sample to a pixel carries
//! `w = sample weight × (cos θ)^e`, θ being the angle from the vertical at the sample (emitter
//! and screen are both horizontal, so the emitter's and the screen's angles are the same),
//! `e = n_profile` without falloff and `n_profile + 3` with it: `cos θ_screen · I(θ) / r²`
//! with `r = z / cos θ`, scaled by `z²` so that a light straight above a pixel gives 1.

use serde::{Deserialize, Serialize};

use super::{LightGrid, Lights, Scene, SceneError, grid_light_axes, invalid};

/// Per-axis samples of an emitter when the scene does not say. Chosen for cost, not for the
/// 45 dB goal: on `lego-lamp` 2 × 2 against 4 × 4 give 38.29 dB, 5 × 5 against 10 × 10 49.68
/// dB (docs/lights.md, "Sample count"); every sample is one more light column and row for the
/// engine. `lego-lamp` uses it, `lego-lamp-film` says 3, and the exact optimiser
/// searches any finer sampling on a proxy of this count (`ExactOptions::proxy_samples`).
pub const DEFAULT_SAMPLES: usize = 2;
/// Largest per-axis sample count of an emitter.
pub const MAX_SAMPLES: usize = 16;
/// Largest emitter size in mm (an LED panel's emitters are a few mm; a light bigger than this
/// is not a point light at all).
pub const MAX_EMITTER_MM: f64 = 100.0;
/// Beam angles (full angle at half intensity) the profile accepts, in degrees. At 10° the
/// exponent is about 182; narrower beams raise `cos θ` to powers that underflow to 0 for any
/// oblique ray, and a set-up whose brightest pixel is 0 has no brightness at all.
pub const BEAM_ANGLE_RANGE: (f64, f64) = (10.0, 179.0);
/// Largest per-ray weight table the engine may hold, as it stores it ([`weight_bytes`]: by
/// value class for grid lights, one f64 per pixel and light sample for point lights).
pub const MAX_WEIGHT_BYTES: f64 = 2.0 * (1u64 << 30) as f64;
/// Largest count of (pixel, ray light) pairs along one axis whose weight classes a scene's
/// check counts one by one; past it (far beyond every preset: lego-lamp has 3 072,
/// paper-fig10 at 2 × 2 samples 32 768) each pair is taken as a class of its own, an upper
/// bound of the table, so that a check stays quick on any scene.
pub const EXACT_CLASS_PAIRS: usize = 1 << 22;
/// Sub-points per axis of each sample cell when a disc's coverage is measured.
pub const COVERAGE_POINTS: usize = 8;

/// The shape of an emitter's light-emitting area, centred on the light and facing down.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// A square of side `size`, aligned with x and y.
    Square,
    /// A disc of diameter `size`.
    Disc,
}

/// The emitting area of every light.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Emitter {
    pub shape: Shape,
    /// Side (square) or diameter (disc) in mm.
    pub size: f64,
    /// Samples per axis (n × n per emitter).
    #[serde(default = "default_samples")]
    pub samples: usize,
}

fn default_samples() -> usize {
    DEFAULT_SAMPLES
}

/// How strongly a light emits at an angle θ from straight down.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(try_from = "ProfileText", into = "ProfileText")]
pub enum Profile {
    /// The same in every direction.
    #[default]
    Isotropic,
    /// `cos θ` (a flat diffuse emitter).
    Lambertian,
    /// `cosⁿ θ` with n such that the intensity halves at half the beam angle (degrees).
    Beam(f64),
}

/// The JSON of a profile: `"isotropic"`, `"lambertian"` or `{"beam_angle": degrees}`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
enum ProfileText {
    Name(String),
    Beam(BeamAngle),
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BeamAngle {
    beam_angle: f64,
}

impl TryFrom<ProfileText> for Profile {
    type Error = String;
    fn try_from(t: ProfileText) -> Result<Profile, String> {
        match t {
            ProfileText::Name(n) if n == "isotropic" => Ok(Profile::Isotropic),
            ProfileText::Name(n) if n == "lambertian" => Ok(Profile::Lambertian),
            ProfileText::Name(n) => Err(format!(
                "unknown profile {n:?} (isotropic, lambertian or {{\"beam_angle\": degrees}})"
            )),
            ProfileText::Beam(b) => Ok(Profile::Beam(b.beam_angle)),
        }
    }
}

impl From<Profile> for ProfileText {
    fn from(p: Profile) -> ProfileText {
        match p {
            Profile::Isotropic => ProfileText::Name("isotropic".into()),
            Profile::Lambertian => ProfileText::Name("lambertian".into()),
            Profile::Beam(a) => ProfileText::Beam(BeamAngle { beam_angle: a }),
        }
    }
}

impl Profile {
    /// The exponent n of `cosⁿ θ`.
    pub fn exponent(&self) -> f64 {
        match *self {
            Profile::Isotropic => 0.0,
            Profile::Lambertian => 1.0,
            // cosⁿ(angle / 2) = 1/2.
            Profile::Beam(angle) => 0.5f64.ln() / (angle.to_radians() / 2.0).cos().ln(),
        }
    }
}

/// The scene's light model (docs/format.md): every field optional, all absent = ideal points.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightModel {
    /// The emitting area; absent = a point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub emitter: Option<Emitter>,
    #[serde(default)]
    pub profile: Profile,
    /// Whether the screen receives `cos θ / r²` of the light (irradiance), not all of it.
    #[serde(default)]
    pub falloff: bool,
}

/// One emitter sample: offset from the light's centre (x, y in mm; y up) and its weight (the
/// weights of one emitter sum to 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub dx: f64,
    pub dy: f64,
    pub weight: f64,
}

impl LightModel {
    /// Samples per axis of each emitter (1 for a point).
    pub fn per_axis(&self) -> usize {
        self.emitter.map_or(1, |e| e.samples)
    }

    /// Offsets of the samples along one axis, ascending (x) — rows use them negated, from +y.
    pub fn axis_offsets(&self) -> Vec<f64> {
        match self.emitter {
            None => vec![0.0],
            Some(e) => sample_axis(e.size, e.samples),
        }
    }

    /// The samples of one emitter, row by row from +y (index `row·n + column`, as grid lights).
    pub fn samples(&self) -> Vec<Sample> {
        let xs = self.axis_offsets();
        let n = xs.len();
        let weights = match self.emitter {
            None => vec![1.0],
            Some(e) => match e.shape {
                Shape::Square => vec![1.0 / (n * n) as f64; n * n],
                Shape::Disc => disc_weights(e.size, n),
            },
        };
        let mut out = Vec::with_capacity(n * n);
        for b in 0..n {
            for (a, &dx) in xs.iter().enumerate() {
                out.push(Sample {
                    dx,
                    dy: -xs[b],
                    weight: weights[b * n + a],
                });
            }
        }
        out
    }

    /// Weight of the ray from a sample at height `z` to a screen point at horizontal offset
    /// (dx, dy) from it, before the sample weight: `(cos θ)^e` (see the module doc).
    #[inline]
    pub fn ray_weight(&self, dx: f64, dy: f64, z: f64) -> f64 {
        let e = self.profile.exponent() + if self.falloff { 3.0 } else { 0.0 };
        if e == 0.0 {
            return 1.0;
        }
        let cos = z / (dx * dx + dy * dy + z * z).sqrt();
        // Whole exponents (Lambertian with falloff: 4) by multiplication: the weight table of a
        // scene is millions of rays, built for every renderer and engine.
        if e.fract() == 0.0 && e <= 16.0 {
            cos.powi(e as i32)
        } else {
            cos.powf(e)
        }
    }

    /// The rules of docs/format.md: sizes and counts in their ranges, and the engine's weight
    /// table (`weight_bytes`, as [`weight_bytes`] counts it) within [`MAX_WEIGHT_BYTES`]. The
    /// table is counted only after the fields are in range: counting it lays out every emitter
    /// sample, so a huge sample count must be refused first.
    pub(super) fn check(&self, weight_bytes: impl FnOnce() -> f64) -> Result<(), SceneError> {
        if let Some(e) = &self.emitter {
            if !e.size.is_finite() || e.size <= 0.0 || e.size > MAX_EMITTER_MM {
                return Err(invalid(
                    "light_model.emitter.size",
                    format!(
                        "{} must be more than 0 and at most {MAX_EMITTER_MM} mm",
                        e.size
                    ),
                ));
            }
            if e.samples == 0 || e.samples > MAX_SAMPLES {
                return Err(invalid(
                    "light_model.emitter.samples",
                    format!("{} must be from 1 to {MAX_SAMPLES}", e.samples),
                ));
            }
        }
        if let Profile::Beam(a) = self.profile {
            let (lo, hi) = BEAM_ANGLE_RANGE;
            if !a.is_finite() || !(lo..=hi).contains(&a) {
                return Err(invalid(
                    "light_model.profile.beam_angle",
                    format!("{a} must be from {lo} to {hi} degrees"),
                ));
            }
        }
        let bytes = weight_bytes();
        if bytes > MAX_WEIGHT_BYTES {
            return Err(invalid(
                "light_model",
                format!(
                    "the engine's table of ray weights needs {:.1} GiB, more than the {:.0} GiB allowed (fewer emitter samples, pixels or lights)",
                    bytes / (1u64 << 30) as f64,
                    MAX_WEIGHT_BYTES / (1u64 << 30) as f64
                ),
            ));
        }
        Ok(())
    }
}

/// The ray lights of a grid along each axis: every light's emitter samples, light column
/// `a·n + s` at `x_a + o_s`, light row `b·n + s` at `y_b − o_s` (rows run from +y), still one
/// grid; the lights themselves without a light model. The engine's tables and
/// [`weight_bytes`] both take them from here.
pub fn grid_ray_lights(g: &LightGrid, m: Option<&LightModel>) -> (Vec<f64>, Vec<f64>) {
    let (lx, ly) = grid_light_axes(g);
    match m {
        Some(m) => {
            let o = m.axis_offsets();
            (
                lx.iter()
                    .flat_map(|&x| o.iter().map(move |&d| x + d))
                    .collect(),
                ly.iter()
                    .flat_map(|&y| o.iter().map(move |&d| y - d))
                    .collect(),
            )
        }
        None => (lx, ly),
    }
}

/// The weight-class key of the pair `x = u·L + v` of screen positions `p` and ray lights `l`
/// along one axis with `n` samples per emitter: the sample's index within its emitter and the
/// exact `|p_u − l_v|` (the weight depends on the offset only squared). Pairs of one key have
/// bit for bit the same weight, so the engine stores one weight per key pair
/// (`render::tables::Weights::Grid`).
#[inline]
pub fn class_key(p: &[f64], l: &[f64], n: usize, x: usize) -> (usize, u64) {
    let nl = l.len();
    (x % nl % n, (p[x / nl] - l[x % nl]).abs().to_bits())
}

/// The bytes of the per-ray weight table the engine builds for `scene` under its light model
/// (0 without one), exactly as `render::tables::Weights` stores it: for grid lights a `u32`
/// class per (pixel column, light column) and per (pixel row, light row) and an `f64` per
/// pair of classes; for point lights an `f64` per pixel and ray light. Past
/// [`EXACT_CLASS_PAIRS`] pairs along an axis every pair counts as its own class (an upper
/// bound).
pub fn weight_bytes(scene: &Scene) -> f64 {
    let Some(m) = &scene.light_model else {
        return 0.0;
    };
    let [nx, ny] = scene.screen.pixels;
    match &scene.lights {
        Lights::Grid(g) => {
            let n = m.per_axis();
            let (px, py) = scene.pixel_centers();
            let (ax, ay) = grid_ray_lights(g, Some(m));
            let count = |p: &[f64], l: &[f64]| {
                let pairs = p.len() * l.len();
                if pairs > EXACT_CLASS_PAIRS {
                    return pairs as f64;
                }
                let keys: std::collections::HashSet<(usize, u64)> =
                    (0..pairs).map(|x| class_key(p, l, n, x)).collect();
                keys.len() as f64
            };
            let (cols, rows) = (count(&px, &ax), count(&py, &ay));
            (nx * ax.len() + ny * ay.len()) as f64 * 4.0 + rows * cols * 8.0
        }
        Lights::Points(p) => {
            let n = m.per_axis() as f64;
            (nx * ny) as f64 * p.len() as f64 * n * n * 8.0
        }
    }
}

/// `n` sample offsets over `[−size/2, size/2]`: the centres of n equal sub-intervals.
fn sample_axis(size: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|s| size * ((s as f64 + 0.5) / n as f64 - 0.5))
        .collect()
}

/// Per sample cell of an `n × n` grid over the disc's bounding square: the share of
/// `COVERAGE_POINTS²` points of the cell inside the disc, normalised to sum 1.
fn disc_weights(size: f64, n: usize) -> Vec<f64> {
    let m = n * COVERAGE_POINTS;
    let pts = sample_axis(size, m);
    let r2 = size * size / 4.0;
    let mut w = vec![0.0; n * n];
    for (yb, &y) in pts.iter().enumerate() {
        for (xa, &x) in pts.iter().enumerate() {
            if x * x + y * y <= r2 {
                w[(yb / COVERAGE_POINTS) * n + xa / COVERAGE_POINTS] += 1.0;
            }
        }
    }
    let total: f64 = w.iter().sum();
    w.iter().map(|v| v / total).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_beam_of_120_degrees_is_lambertian() {
        assert!((Profile::Beam(120.0).exponent() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn weights_of_one_emitter_sum_to_one() {
        for shape in [Shape::Square, Shape::Disc] {
            for n in [1, 2, 3, 7] {
                let m = LightModel {
                    emitter: Some(Emitter {
                        shape,
                        size: 5.0,
                        samples: n,
                    }),
                    ..LightModel::default()
                };
                let s: f64 = m.samples().iter().map(|s| s.weight).sum();
                assert!((s - 1.0).abs() < 1e-12, "{shape:?} {n}: {s}");
            }
        }
    }

    #[test]
    fn falloff_and_profile_give_cos_to_the_power() {
        let m = LightModel {
            profile: Profile::Lambertian,
            falloff: true,
            ..LightModel::default()
        };
        // 45° off the vertical: cos⁴ = 1/4.
        assert!((m.ray_weight(1.0, 0.0, 1.0) - 0.25).abs() < 1e-12);
        assert_eq!(LightModel::default().ray_weight(5.0, 3.0, 1.0), 1.0);
    }

    #[test]
    fn bad_light_models_are_refused_with_one_line() {
        use crate::scene::{Scene, preset};
        let base = preset("small").unwrap().to_json();
        let with = |model: &str| {
            base.replacen(
                "\"outside\"",
                &format!("\"light_model\": {model}, \"outside\""),
                1,
            )
        };
        for (model, want) in [
            (
                r#"{"emitter": {"shape": "square", "size": 0}}"#,
                "light_model.emitter.size",
            ),
            (
                r#"{"emitter": {"shape": "disc", "size": 3, "samples": 17}}"#,
                "light_model.emitter.samples",
            ),
            // Refused before the weight table is counted (counting it lays out every
            // sample: this one would not fit in memory).
            (
                r#"{"emitter": {"shape": "square", "size": 3, "samples": 1000000000000}}"#,
                "light_model.emitter.samples",
            ),
            (
                r#"{"profile": {"beam_angle": 180}}"#,
                "light_model.profile.beam_angle",
            ),
            (r#"{"profile": "spot"}"#, "unknown profile"),
            (
                r#"{"emitter": {"shape": "hexagon", "size": 3}}"#,
                "unknown variant",
            ),
            (r#"{"falloff": true, "colour": 1}"#, "unknown field"),
        ] {
            let e = Scene::from_json(&with(model)).unwrap_err().to_string();
            assert!(e.contains(want) && !e.contains('\n'), "{model}: {e}");
        }
        let ok = Scene::from_json(&with(r#"{"emitter": {"shape": "disc", "size": 3}}"#)).unwrap();
        let m = ok.light_model.unwrap();
        assert_eq!(m.per_axis(), DEFAULT_SAMPLES);
        assert_eq!(m.profile, Profile::Isotropic);
        assert_eq!(Scene::from_json(&ok.to_json()).unwrap(), ok);
        // The weight table's memory is capped as the engine stores it: paper-fig10's grid with
        // 2 × 2 samples is a class table of tens of MB, its 4 096 lights as points a dense one
        // of 8 GiB.
        let mut big = preset("paper-fig10").unwrap();
        big.light_model = Some(LightModel {
            emitter: Some(Emitter {
                shape: Shape::Square,
                size: 5.0,
                samples: 2,
            }),
            ..LightModel::default()
        });
        let grid = Scene::new(big.clone()).unwrap();
        assert!(weight_bytes(&grid) < 1e8, "{}", weight_bytes(&grid));
        big.lights = Lights::Points(big.light_positions());
        let e = Scene::new(big).unwrap_err().to_string();
        assert!(e.contains("ray weights needs 8.0 GiB"), "{e}");
    }

    #[test]
    fn an_empty_light_model_renders_as_ideal_points_and_falloff_darkens_the_corners() {
        use crate::render::Renderer;
        use crate::scene::preset;
        let plain = preset("lego-lamp").unwrap().without_light_model();
        let layers = crate::testkit::random_layers_with(&mut crate::rng::Rng::new(5), &plain, 0.4);
        let mut empty = plain.clone();
        empty.light_model = Some(LightModel::default());
        let (a, b) = (Renderer::new(&plain), Renderer::new(&empty));
        assert_eq!(a.scale(), b.scale());
        assert_eq!(a.physical(&layers).lit, b.physical(&layers).lit);
        // The real panel: the corner pixel gets about 0.55 of the centre's light (Σ over the
        // LEDs of cos⁴ θ, worked by hand).
        let real = Renderer::new(&preset("lego-lamp").unwrap());
        let v = real.brightest().brightness();
        let [nx, ny] = plain.screen.pixels;
        let (centre, corner) = (v[(ny / 2) * nx + nx / 2], v[0]);
        assert!(
            (centre - 1.0).abs() < 0.01 && (0.5..0.6).contains(&corner),
            "{centre} {corner}"
        );
    }

    #[test]
    fn profile_text_round_trips() {
        for p in [Profile::Isotropic, Profile::Lambertian, Profile::Beam(30.0)] {
            let t = serde_json::to_string(&p).unwrap();
            assert_eq!(serde_json::from_str::<Profile>(&t).unwrap(), p, "{t}");
        }
        let e = serde_json::from_str::<Profile>("\"spot\"").unwrap_err();
        assert!(e.to_string().contains("unknown profile"), "{e}");
    }
}
