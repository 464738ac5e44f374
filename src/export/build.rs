//! What the export makes follows the design's build section, so the STL is the object the
//! design's shadow was predicted (and optimised) for.
//!
//! - A **printed** build fixes the slab thickness and the growth: the export takes them from the
//!   design; an explicit `--thickness`/`--growth` that differs is refused (the design would have
//!   to be re-optimised for that build), one that agrees is accepted.
//! - A **film** build is printed on transparencies: the export writes the sheets (and the glTF
//!   shows sheets of the film's thickness) but no STL, since an opaque slab is a different
//!   object from the one the design was optimised for; `--thickness`/`--growth` are refused.
//! - **No** build (the ideal model, every version-1 design): the export uses the flags or their
//!   defaults, as before, and `export.json` records what was used.

use serde::Serialize;

use super::{ExportError, ExportOptions};
use crate::design::Design;
use crate::scene::{Build, CURVE_END_TOLERANCE, Scene, ToneCurve};

/// Where the export's thickness and growth came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The design's `scene.build`.
    Design,
    /// The design has no build section: the export flags (or their defaults).
    ExportOptions,
}

/// The build the export makes, as recorded in `export.json` under `"build"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UsedBuild {
    /// `printed`, `film` or `ideal` (the design's scene has no build).
    pub kind: &'static str,
    pub source: Source,
    pub thickness_mm: f64,
    /// Blocker growth per side of the STL (printed and ideal), absent for film.
    pub growth_mm: Option<f64>,
    /// What a printed blocker passes (film only).
    pub blocker_transmittance: Option<f64>,
    /// Whether `stl/layer-NN.stl` files are written (not for film).
    pub stl: bool,
}

/// The export flags that describe the build; `None` = not given on the command line.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BuildFlags {
    pub thickness: Option<f64>,
    pub growth: Option<f64>,
}

/// Two lengths that round to the same micrometre (the export's resolution) are the same.
fn same_mm(a: f64, b: f64) -> bool {
    super::mesh::to_um(a) == super::mesh::to_um(b)
}

/// Resolve the export's thickness and growth for `scene` from its build and the flags, starting
/// from `base` (the other options). The result still has to pass [`ExportOptions::check`].
pub fn resolve(
    scene: &Scene,
    flags: BuildFlags,
    base: &ExportOptions,
) -> Result<(ExportOptions, UsedBuild), ExportError> {
    let defaults = ExportOptions::default();
    let re_optimise = |flag: &str, given: f64, field: &str, has: f64| {
        ExportError::Invalid(format!(
            "--{flag} {given} mm contradicts the design's {field} = {has} mm: the STL would not be the object the design was optimised for; re-optimise with {field} = {given} in the scene to print that build"
        ))
    };
    match scene.build {
        Some(Build::Printed(p)) => {
            if let Some(t) = flags.thickness
                && !same_mm(t, p.thickness)
            {
                return Err(re_optimise(
                    "thickness",
                    t,
                    "build.printed.thickness",
                    p.thickness,
                ));
            }
            if let Some(g) = flags.growth
                && !same_mm(g, p.growth)
            {
                return Err(re_optimise("growth", g, "build.printed.growth", p.growth));
            }
            if super::mesh::to_um(p.growth) < 1 {
                return Err(ExportError::Invalid(format!(
                    "build.printed.growth = {} mm: an STL needs at least 0.001 mm (without growth diagonal blockers touch only at a corner and the mesh is not manifold); re-optimise with build.printed.growth ≥ 0.001",
                    p.growth
                )));
            }
            Ok((
                ExportOptions {
                    thickness: p.thickness,
                    growth: p.growth,
                    ..base.clone()
                },
                UsedBuild {
                    kind: "printed",
                    source: Source::Design,
                    thickness_mm: p.thickness,
                    growth_mm: Some(p.growth),
                    blocker_transmittance: None,
                    stl: true,
                },
            ))
        }
        Some(Build::Film(f)) => {
            for (flag, given) in [("thickness", flags.thickness), ("growth", flags.growth)] {
                if let Some(v) = given {
                    return Err(ExportError::Invalid(format!(
                        "--{flag} {v}: the design is built on film (build.film), which is printed as sheets, not as STL slabs; re-optimise with a build.printed section to print layers"
                    )));
                }
            }
            // The film's own thickness places and draws the sheets (plan, glTF); the smallest
            // growth the mesher takes only closes diagonal corners of the drawn sheets.
            Ok((
                ExportOptions {
                    thickness: f.thickness,
                    growth: 0.001,
                    ..base.clone()
                },
                UsedBuild {
                    kind: "film",
                    source: Source::Design,
                    thickness_mm: f.thickness,
                    growth_mm: None,
                    blocker_transmittance: Some(f.blocker_transmittance),
                    stl: false,
                },
            ))
        }
        None => {
            let thickness = flags.thickness.unwrap_or(defaults.thickness);
            let growth = flags.growth.unwrap_or(defaults.growth);
            Ok((
                ExportOptions {
                    thickness,
                    growth,
                    ..base.clone()
                },
                UsedBuild {
                    kind: "ideal",
                    source: Source::ExportOptions,
                    thickness_mm: thickness,
                    growth_mm: Some(growth),
                    blocker_transmittance: None,
                    stl: true,
                },
            ))
        }
    }
}

/// The scene with a measured film tone curve written into `build.film.tone_curve`: what
/// `--film-curve` prints with. Refused on a scene without film, and when the curve breaks a
/// rule of [`ToneCurve::check`] for the design's τ_min: its coverage-1 end *is* the blocker
/// the design was optimised for, so a curve measured on a darker or lighter toner needs the
/// design re-optimised with it (only the curve's shape between its ends changes nothing the
/// design predicts: it only says which coverage prints each transmittance).
pub fn with_film_curve(scene: &Scene, curve: &ToneCurve) -> Result<Scene, ExportError> {
    let Some(Build::Film(film)) = scene.build else {
        return Err(ExportError::Invalid(
            "--film-curve: the design is not built on film (no build.film section); a tone curve says how film prints".into(),
        ));
    };
    curve.check(film.blocker_transmittance).map_err(|rule| {
        let end = curve.points().last().map_or(f64::NAN, |p| p[1]);
        let hint = if (end - film.blocker_transmittance).abs() > CURVE_END_TOLERANCE
            && rule.contains("blocker_transmittance")
        {
            format!(
                "; re-optimise with build.film.blocker_transmittance = {end} to print with this film"
            )
        } else {
            String::new()
        };
        ExportError::Invalid(format!("--film-curve: {rule}{hint}"))
    })?;
    let mut out = scene.clone();
    out.build = Some(Build::Film(crate::scene::Film {
        tone_curve: Some(*curve),
        ..film
    }));
    Scene::new(out).map_err(|e| ExportError::Invalid(format!("--film-curve: {e}")))
}

/// Refuse an STL of a gray layer: a printed cell is solid or open, so a gray level has no
/// printed form (film prints it as a halftone and writes no STL).
pub fn check_stl_layers(design: &Design, used: &UsedBuild) -> Result<(), ExportError> {
    if !used.stl {
        return Ok(());
    }
    if let Some(k) = (0..design.layers.len()).find(|&k| design.gray_layer(k).is_some()) {
        return Err(ExportError::Invalid(format!(
            "layer {k} is gray, but the design is exported as {} STL slabs, whose cells are solid or open; optimise it with binary layers, or on film (build.film), to print it",
            used.kind
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Film, Printed, preset};

    fn flags(thickness: Option<f64>, growth: Option<f64>) -> BuildFlags {
        BuildFlags { thickness, growth }
    }

    #[test]
    fn printed_build_fixes_thickness_and_growth() {
        let mut scene = preset("small").unwrap();
        scene.build = Some(Build::Printed(Printed {
            thickness: 2.0,
            growth: 0.3,
        }));
        let base = ExportOptions::default();
        let (o, used) = resolve(&scene, flags(None, None), &base).unwrap();
        assert_eq!((o.thickness, o.growth), (2.0, 0.3));
        assert_eq!(
            (used.kind, used.source, used.stl),
            ("printed", Source::Design, true)
        );
        // The same values given explicitly are fine; different ones are refused by name.
        resolve(&scene, flags(Some(2.0), Some(0.3)), &base).unwrap();
        let e = resolve(&scene, flags(Some(1.2), None), &base)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--thickness")
                && e.contains("build.printed.thickness")
                && e.contains("re-optimise"),
            "{e}"
        );
        let e = resolve(&scene, flags(None, Some(0.2)), &base)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--growth") && e.contains("build.printed.growth"),
            "{e}"
        );
    }

    #[test]
    fn zero_growth_cannot_be_meshed() {
        let mut scene = preset("small").unwrap();
        scene.build = Some(Build::Printed(Printed {
            thickness: 1.2,
            growth: 0.0,
        }));
        let e = resolve(&scene, flags(None, None), &ExportOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("build.printed.growth"), "{e}");
    }

    #[test]
    fn film_has_no_stl_and_refuses_slab_flags() {
        let mut scene = preset("small").unwrap();
        scene.build = Some(Build::Film(Film {
            thickness: 0.1,
            blocker_transmittance: 0.05,
            tone_curve: None,
        }));
        let base = ExportOptions::default();
        let (o, used) = resolve(&scene, flags(None, None), &base).unwrap();
        assert_eq!(o.thickness, 0.1);
        assert!(!used.stl && used.kind == "film" && used.blocker_transmittance == Some(0.05));
        o.check(&scene).unwrap();
        for f in [flags(Some(1.2), None), flags(None, Some(0.2))] {
            let e = resolve(&scene, f, &base).unwrap_err().to_string();
            assert!(e.contains("build.film"), "{e}");
        }
    }

    #[test]
    fn a_film_curve_must_end_at_the_design_blocker() {
        let film = preset("lego-lamp-film").unwrap();
        let c = ToneCurve::new(&[[0.0, 1.0], [0.5, 0.45], [1.0, 0.0502]]).unwrap();
        let s = with_film_curve(&film, &c).unwrap();
        match s.build {
            Some(Build::Film(f)) => assert_eq!(f.tone_curve, Some(c)),
            b => panic!("{b:?}"),
        }
        let dark = ToneCurve::new(&[[0.0, 1.0], [1.0, 0.02]]).unwrap();
        let e = with_film_curve(&film, &dark).unwrap_err().to_string();
        assert!(
            e.contains("--film-curve") && e.contains("re-optimise"),
            "{e}"
        );
        let e = with_film_curve(&preset("lego-lamp").unwrap(), &c)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not built on film"), "{e}");
    }

    #[test]
    fn gray_layers_have_no_stl() {
        let scene = preset("small").unwrap();
        let mut d = crate::testkit::random_design(scene.clone(), 2);
        let (_, used) = resolve(&scene, flags(None, None), &ExportOptions::default()).unwrap();
        check_stl_layers(&d, &used).unwrap();
        d.set_gray(1, crate::grid::GrayGrid::clear_for(&scene.layers[1]));
        let e = check_stl_layers(&d, &used).unwrap_err().to_string();
        assert!(e.contains("layer 1 is gray") && e.contains("STL"), "{e}");
    }

    #[test]
    fn no_build_takes_flags_or_defaults() {
        let scene = preset("small").unwrap();
        let base = ExportOptions::default();
        let (o, used) = resolve(&scene, flags(None, None), &base).unwrap();
        assert_eq!((o.thickness, o.growth), (1.2, 0.2));
        assert_eq!((used.kind, used.source), ("ideal", Source::ExportOptions));
        let (o, used) = resolve(&scene, flags(Some(2.5), Some(0.1)), &base).unwrap();
        assert_eq!((o.thickness, o.growth), (2.5, 0.1));
        assert_eq!(used.growth_mm, Some(0.1));
    }
}
