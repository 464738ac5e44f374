//! How the layers are made: the optional `build` section of a scene.
//!
//! Absent, every layer is the ideal of the paper: a zero-thickness plane of exact, opaque
//! cells. Present, it says what the object as built is, so that every stage (render, optimise,
//! post-process, export) predicts and makes the same thing:
//!
//! - `printed`: each layer is a solid slab `thickness` mm thick whose **bottom face lies at the
//!   layer's `z`** (the face that rests on its support; the STL export uses the same face), so
//!   the slab spans `[z, z + thickness]`. Blockers (and the frame) are grown by `growth` mm on
//!   every side, as the printed part is. A ray passes the layer only if its whole segment
//!   through the slab stays out of every grown blocker.
//! - `film`: each layer is a transparency sheet `thickness` mm thick (bottom face at `z`);
//!   a printed blocker passes the fraction `blocker_transmittance` of the light that reaches it,
//!   a portal passes all of it. A ray's contribution is the product of the transmittances it
//!   meets. A film may carry a measured `tone_curve` ([`ToneCurve`]): the transmittance a
//!   halftoned cell passes for each fraction of its area covered by toner; without one the
//!   film follows [`ToneCurve::linear`] (the Murray–Davies area mix of clear film and toner).

use serde::{Deserialize, Serialize};

/// Most points a tone curve may hold (the calibration page prints 11 patches; a hand-made
/// curve may be finer, but 64 is past what a phone photo can tell apart).
pub const MAX_CURVE_POINTS: usize = 64;

/// Transmittance of a halftoned film cell against its toner coverage: points
/// `(coverage, transmittance)`, coverage strictly increasing from exactly 0 to exactly 1,
/// transmittance strictly decreasing from exactly 1 (clear film is the unit: the model's
/// portal passes all the light) to the film's `blocker_transmittance` (full coverage *is* the
/// blocker), linear between points. Strictness makes the curve invertible, so every
/// transmittance in `[τ_min, 1]` has one coverage ([`ToneCurve::coverage`]).
///
/// Fixed capacity so that [`Film`] and [`Build`] stay `Copy` (every stage passes builds by
/// value); serialised as a JSON array of `[coverage, transmittance]` pairs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToneCurve {
    len: usize,
    points: [[f64; 2]; MAX_CURVE_POINTS],
}

impl ToneCurve {
    /// The curve through `points` as given (not yet checked: [`ToneCurve::check`] does, and
    /// a scene checks its own curve). More than [`MAX_CURVE_POINTS`] points are refused.
    pub fn new(points: &[[f64; 2]]) -> Result<ToneCurve, String> {
        if points.len() > MAX_CURVE_POINTS {
            return Err(format!(
                "{} points is more than the {MAX_CURVE_POINTS} a tone curve may hold",
                points.len()
            ));
        }
        let mut c = ToneCurve {
            len: points.len(),
            points: [[0.0; 2]; MAX_CURVE_POINTS],
        };
        c.points[..points.len()].copy_from_slice(points);
        Ok(c)
    }

    /// The default: `t(c) = 1 − c·(1 − τ_min)`, each toner dot passing τ_min and the clear
    /// film around it 1, mixed by area (Murray–Davies). Right for a binary halftone whose
    /// dots print at their nominal size; a measured curve adds the printer's dot gain.
    pub fn linear(tau_min: f64) -> ToneCurve {
        ToneCurve::new(&[[0.0, 1.0], [1.0, tau_min]]).expect("two points fit")
    }

    /// The points, coverage increasing.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points[..self.len]
    }

    /// Whether the curve keeps the rules of the type's documentation for a film whose
    /// blocker passes `tau_min`; the message says which rule broke.
    pub fn check(&self, tau_min: f64) -> Result<(), String> {
        let p = self.points();
        if p.len() < 2 {
            return Err("needs at least two points (coverage 0 and coverage 1)".into());
        }
        for (n, &[c, t]) in p.iter().enumerate() {
            if !(c.is_finite() && t.is_finite()) {
                return Err(format!("point {n} ({c}, {t}) is not two finite numbers"));
            }
            if !(0.0..=1.0).contains(&c) || !(0.0..=1.0).contains(&t) {
                return Err(format!(
                    "point {n} ({c}, {t}) is out of range: coverage and transmittance lie in [0, 1]"
                ));
            }
        }
        if p[0][0] != 0.0 || p[p.len() - 1][0] != 1.0 {
            return Err(format!(
                "coverage must run from 0 to 1 (it runs from {} to {})",
                p[0][0],
                p[p.len() - 1][0]
            ));
        }
        if p[0][1] != 1.0 {
            return Err(format!(
                "transmittance at coverage 0 is {}, not 1: divide every measurement by the clear film's",
                p[0][1]
            ));
        }
        for (n, w) in p.windows(2).enumerate() {
            if w[1][0] <= w[0][0] {
                return Err(format!(
                    "coverage is not increasing at point {} ({} after {})",
                    n + 1,
                    w[1][0],
                    w[0][0]
                ));
            }
            if w[1][1] >= w[0][1] {
                return Err(format!(
                    "not monotone: transmittance must fall as coverage rises, but point {} ({}, {}) passes at least as much as point {n} ({}, {})",
                    n + 1,
                    w[1][0],
                    w[1][1],
                    w[0][0],
                    w[0][1]
                ));
            }
        }
        let end = p[p.len() - 1][1];
        if (end - tau_min).abs() > CURVE_END_TOLERANCE {
            return Err(format!(
                "transmittance at coverage 1 is {end} but blocker_transmittance is {tau_min}: full coverage is the blocker, so the two must agree (within {CURVE_END_TOLERANCE})"
            ));
        }
        Ok(())
    }

    /// The transmittance at `coverage` in [0, 1] (linear between points).
    pub fn transmittance(&self, coverage: f64) -> f64 {
        let p = self.points();
        let c = coverage.clamp(0.0, 1.0);
        let n = p.partition_point(|q| q[0] < c).clamp(1, p.len() - 1);
        let ([c0, t0], [c1, t1]) = (p[n - 1], p[n]);
        t0 + (t1 - t0) * (c - c0) / (c1 - c0)
    }

    /// The coverage that passes `t` (clamped to the curve's range): the inverse of
    /// [`ToneCurve::transmittance`], which the halftoner prints.
    pub fn coverage(&self, t: f64) -> f64 {
        let p = self.points();
        let (lo, hi) = (p[p.len() - 1][1], p[0][1]);
        let t = t.clamp(lo, hi);
        // Transmittance falls along the curve: the first point at or below t ends the segment.
        let n = p.partition_point(|q| q[1] > t).clamp(1, p.len() - 1);
        let ([c0, t0], [c1, t1]) = (p[n - 1], p[n]);
        (c0 + (c1 - c0) * (t0 - t) / (t0 - t1)).clamp(0.0, 1.0)
    }

    /// Parse a measured curve from text: one `coverage,transmittance` pair a line (comma,
    /// semicolon, tab or spaces between), `#` starting a comment, a first line that is not
    /// two numbers taken as a header, a number ending in `%` read as percent (`50%` = 0.5).
    /// Only the syntax is checked here.
    pub fn parse(text: &str) -> Result<ToneCurve, String> {
        let mut points = Vec::new();
        for (n, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let fields: Vec<&str> = line
                .split([',', ';', '\t', ' '])
                .filter(|f| !f.is_empty())
                .collect();
            let number = |f: &str| -> Option<f64> {
                match f.strip_suffix('%') {
                    Some(p) => p.trim().parse::<f64>().ok().map(|v| v / 100.0),
                    None => f.parse().ok(),
                }
            };
            let nums: Option<Vec<f64>> = fields.iter().map(|f| number(f)).collect();
            match nums {
                Some(v) if v.len() == 2 => points.push([v[0], v[1]]),
                _ if points.is_empty() && n == first_content_line(text) => {} // a header
                _ => {
                    return Err(format!(
                        "line {}: {line:?} is not two numbers `coverage,transmittance`",
                        n + 1
                    ));
                }
            }
        }
        ToneCurve::new(&points)
    }
}

/// Index of the first line of `text` that is not blank or a comment.
fn first_content_line(text: &str) -> usize {
    text.lines()
        .position(|l| !l.split('#').next().unwrap_or("").trim().is_empty())
        .unwrap_or(0)
}

/// How far a curve's coverage-1 transmittance may lie from `blocker_transmittance`: half a
/// step of the 0.001 a film's figures are given to, so a measured curve written with three
/// decimals agrees with the τ_min written from it.
pub const CURVE_END_TOLERANCE: f64 = 0.0005;

impl Serialize for ToneCurve {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.points().serialize(s)
    }
}

impl<'de> Deserialize<'de> for ToneCurve {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<ToneCurve, D::Error> {
        let points = Vec::<[f64; 2]>::deserialize(d)?;
        ToneCurve::new(&points).map_err(serde::de::Error::custom)
    }
}

/// What the layers are made of and how (see the module documentation).
// A film's fixed-capacity tone curve makes this 1 KB; builds are copied a few times per stage,
// never in a loop, and `Copy` keeps every `match scene.build` as it was.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "lowercase")]
pub enum Build {
    /// 3D-printed opaque slabs.
    Printed(Printed),
    /// Printed transparency film.
    Film(Film),
}

/// A 3D-printed layer: an opaque slab with grown blockers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Printed {
    /// Slab thickness in mm (> 0); the slab spans `[z, z + thickness]`.
    pub thickness: f64,
    /// How far every blocker (and the frame) grows on each side, in mm (≥ 0, < half a cell).
    pub growth: f64,
}

/// A transparency-film layer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Film {
    /// Sheet thickness in mm (> 0); the sheet spans `[z, z + thickness]`.
    pub thickness: f64,
    /// Fraction of light a printed blocker cell passes, in [0, 1).
    pub blocker_transmittance: f64,
    /// Measured transmittance against toner coverage (absent: [`ToneCurve::linear`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tone_curve: Option<ToneCurve>,
}

impl Film {
    /// A film without a measured curve.
    pub const fn new(thickness: f64, blocker_transmittance: f64) -> Film {
        Film {
            thickness,
            blocker_transmittance,
            tone_curve: None,
        }
    }

    /// The film's tone curve: the measured one, or the linear default.
    pub fn curve(&self) -> ToneCurve {
        self.tone_curve
            .unwrap_or_else(|| ToneCurve::linear(self.blocker_transmittance))
    }
}

impl Build {
    /// Slab or sheet thickness in mm.
    pub fn thickness(&self) -> f64 {
        match self {
            Build::Printed(p) => p.thickness,
            Build::Film(f) => f.thickness,
        }
    }

    /// Blocker growth per side in mm (0 for film).
    pub fn growth(&self) -> f64 {
        match self {
            Build::Printed(p) => p.growth,
            Build::Film(_) => 0.0,
        }
    }

    /// What a blocker cell passes (0 for printed slabs).
    pub fn blocker_transmittance(&self) -> f64 {
        match self {
            Build::Printed(_) => 0.0,
            Build::Film(f) => f.blocker_transmittance,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Scene, preset};

    /// The `small` preset's JSON with `build` set to the given JSON text.
    fn with_build(build: &str) -> String {
        let text = preset("small").unwrap().to_json();
        let end = text.rfind('}').unwrap();
        format!("{},\n  \"build\": {build}\n}}", text[..end].trim_end())
    }

    fn refused(build: &str, field: &str, rule: &str) {
        let e = Scene::from_json(&with_build(build))
            .expect_err(build)
            .to_string();
        assert!(e.contains(field) && e.contains(rule), "{build}: {e}");
    }

    #[test]
    fn printed_and_film_parse_and_round_trip() {
        let s = Scene::from_json(&with_build(
            r#"{"printed": {"thickness": 1.2, "growth": 0.2}}"#,
        ))
        .unwrap();
        assert_eq!(
            s.build,
            Some(Build::Printed(Printed {
                thickness: 1.2,
                growth: 0.2
            }))
        );
        assert_eq!(Scene::from_json(&s.to_json()).unwrap(), s);
        let b = s.build.unwrap();
        assert_eq!(
            (b.thickness(), b.growth(), b.blocker_transmittance()),
            (1.2, 0.2, 0.0)
        );

        let s = Scene::from_json(&with_build(
            r#"{"film": {"thickness": 0.1, "blocker_transmittance": 0.05}}"#,
        ))
        .unwrap();
        let b = s.build.unwrap();
        assert_eq!(
            (b.thickness(), b.growth(), b.blocker_transmittance()),
            (0.1, 0.0, 0.05)
        );
        assert!(s.to_json().contains("\"film\""));
        assert_eq!(Scene::from_json(&s.to_json()).unwrap(), s);
    }

    #[test]
    fn absent_build_is_the_ideal_model_and_is_not_written() {
        let s = preset("small").unwrap();
        assert_eq!(s.build, None);
        assert!(!s.to_json().contains("build"));
        // Growth 0 and τ = 0 are the edges of the allowed ranges.
        Scene::from_json(&with_build(r#"{"printed": {"thickness": 1, "growth": 0}}"#)).unwrap();
        Scene::from_json(&with_build(
            r#"{"film": {"thickness": 1, "blocker_transmittance": 0}}"#,
        ))
        .unwrap();
    }

    #[test]
    fn malformed_sections_are_syntax_errors() {
        for bad in [
            r#"{"printed": {"thickness": 1.2}}"#,
            r#"{"printed": {"thickness": 1.2, "growth": 0.2, "colour": 1}}"#,
            r#"{"printed": {"thickness": 1.2, "growth": 0.2}, "film": {"thickness": 0.1, "blocker_transmittance": 0.05}}"#,
            r#"{"glass": {"thickness": 1}}"#,
            r#"{"film": {"thickness": "thin", "blocker_transmittance": 0.05}}"#,
        ] {
            let e = Scene::from_json(&with_build(bad)).expect_err(bad);
            assert!(
                matches!(e, crate::scene::SceneError::Syntax(_)),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn each_rule_is_refused_naming_its_field() {
        // small: cells of 9.375 mm (half 4.6875), layers at 100, 200, 300 mm, lights at 1200.
        // Printed: (thickness, growth, the field refused, the rule its message names).
        for (t, g, field, rule) in [
            (1.2, -0.1, "growth", "at least 0"),
            (1.2, 4.6875, "growth", "half the smallest cell"),
            (0.0, 0.2, "thickness", "positive"),
            (-1.0, 0.2, "thickness", "positive"),
            (100.0, 0.2, "thickness", "thicker than the gap"),
        ] {
            let build = format!(r#"{{"printed": {{"thickness": {t}, "growth": {g}}}}}"#);
            refused(&build, &format!("build.printed.{field}"), rule);
        }
        // Film: (thickness, blocker transmittance, the field refused, its rule).
        for (t, tau, field, rule) in [
            (0.0, 0.05, "thickness", "positive"),
            (100.0, 0.05, "thickness", "thicker than the gap"),
            (0.1, 1.0, "blocker_transmittance", "less than 1"),
            (0.1, -0.01, "blocker_transmittance", "at least 0"),
        ] {
            let build =
                format!(r#"{{"film": {{"thickness": {t}, "blocker_transmittance": {tau}}}}}"#);
            refused(&build, &format!("build.film.{field}"), rule);
        }
    }

    #[test]
    fn tone_curves_parse_invert_and_are_checked() {
        let c = ToneCurve::parse(
            "# measured 2026-12-16\ncoverage,transmittance\n0,1\n50%;0.4\n100%\t0.05\n",
        )
        .unwrap();
        assert_eq!(c.points(), &[[0.0, 1.0], [0.5, 0.4], [1.0, 0.05]]);
        c.check(0.05).unwrap();
        for t in [1.0, 0.9, 0.4, 0.2, 0.05] {
            assert!((c.transmittance(c.coverage(t)) - t).abs() < 1e-12, "{t}");
        }
        assert_eq!(c.coverage(0.0), 1.0, "clamped to the darkest");
        let lin = ToneCurve::linear(0.05);
        assert!((lin.transmittance(0.5) - 0.525).abs() < 1e-12);
        assert!(
            ToneCurve::parse("0,1\nx,y\n").is_err(),
            "only a first line is a header"
        );
        // Each rule, by the words of its message.
        for (points, rule) in [
            (&[[0.0, 1.0]][..], "two points"),
            (&[[0.0, 1.0], [0.5, 0.5], [1.0, 0.6]][..], "not monotone"),
            (&[[0.0, 1.0], [0.5, 1.2], [1.0, 0.05]][..], "out of range"),
            (&[[0.0, 1.0], [1.0, 0.05], [1.2, 0.01]][..], "out of range"),
            (&[[0.1, 1.0], [1.0, 0.05]][..], "from 0 to 1"),
            (&[[0.0, 0.9], [1.0, 0.05]][..], "not 1"),
            (&[[0.0, 1.0], [1.0, 0.2]][..], "blocker_transmittance"),
        ] {
            let e = ToneCurve::new(points).unwrap().check(0.05).unwrap_err();
            assert!(e.contains(rule), "{points:?}: {e}");
        }
        assert!(ToneCurve::new(&[[0.0, 1.0]; MAX_CURVE_POINTS + 1]).is_err());
        // In a scene: named by its field, and written back as it was read.
        refused(
            r#"{"film": {"thickness": 0.1, "blocker_transmittance": 0.05, "tone_curve": [[0, 1], [0.5, 0.7], [0.6, 0.8], [1, 0.05]]}}"#,
            "build.film.tone_curve",
            "not monotone",
        );
        let s = Scene::from_json(&with_build(
            r#"{"film": {"thickness": 0.1, "blocker_transmittance": 0.05, "tone_curve": [[0, 1], [0.5, 0.4], [1, 0.05]]}}"#,
        ))
        .unwrap();
        assert_eq!(Scene::from_json(&s.to_json()).unwrap(), s);
        match s.build {
            Some(Build::Film(f)) => assert_eq!(f.curve(), c),
            b => panic!("{b:?}"),
        }
    }

    #[test]
    fn the_top_layer_must_fit_below_the_lights() {
        let mut s = preset("small").unwrap();
        s.layers[0].z = 1199.5;
        s.build = Some(Build::Printed(Printed {
            thickness: 0.5,
            growth: 0.2,
        }));
        let e = Scene::new(s).unwrap_err().to_string();
        assert!(
            e.contains("build.printed.thickness") && e.contains("1200"),
            "{e}"
        );
    }

    #[test]
    fn presets_carry_their_builds_and_parse_back() {
        for name in crate::scene::PRESET_NAMES {
            let s = preset(name).unwrap();
            assert_eq!(&Scene::from_json(&s.to_json()).unwrap(), &s, "{name}");
            match (*name, s.build) {
                ("small", None) => {}
                (
                    "paper-fig10" | "lego-lamp" | "lego-lamp-bayer" | "lego-lamp-rgb3"
                    | "lego-lamp-halves" | "lego-lamp-rings",
                    Some(Build::Printed(p)),
                ) => {
                    assert_eq!((p.thickness, p.growth), (1.2, 0.2), "{name}")
                }
                ("paper-fig10-film" | "lego-lamp-film", Some(Build::Film(f))) => {
                    assert_eq!(
                        (f.thickness, f.blocker_transmittance),
                        (0.1, 0.05),
                        "{name}"
                    )
                }
                (n, b) => panic!("{n}: unexpected build {b:?}"),
            }
        }
        // A film preset has the geometry of its printed twin.
        let (a, b) = (
            preset("lego-lamp").unwrap(),
            preset("lego-lamp-film").unwrap(),
        );
        assert_eq!(
            (a.layers, a.screen, a.lights),
            (b.layers, b.screen, b.lights)
        );
    }
}
