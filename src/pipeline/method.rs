//! The names of the library's choices: the optimiser [`Method`], the exact method's
//! [`Effort`], the render [`Model`], and the paper method's [`Accept`] and [`Weighting`], each with `FromStr`/`Display` on one table of
//! names, so a command line, a design file and a report spell them the same way.

use std::fmt;
use std::str::FromStr;

use super::render::Model;
pub use crate::optimize::exact::Effort;
use crate::optimize::paper::{Accept, Weighting};

/// Which optimiser runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Exact physical ΔE: sequential exact sweeps, coarse to fine, annealing (the default).
    #[default]
    Exact,
    /// The paper's stochastic top-down/bottom-up algorithm (§4.1–4.2, Algorithm 1).
    Paper,
}

/// What kind of layers the optimiser makes: binary cells (the chosen [`Method`]) or gray film
/// cells (the gray optimiser, `optimize::gray`; fixed layers stay binary).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Layers {
    #[default]
    Binary,
    Gray,
}

/// Which lights the physics uses: the scene's light model (emitter area, profile, falloff) or
/// ideal points of equal strength, for comparison (`--lights`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LightsChoice {
    #[default]
    Model,
    Ideal,
}

/// A choice spelled by a fixed table of names: `ALL` in order, each with its name and a
/// one-line description (what a `--help` lists).
pub trait Named: Copy + Sized + 'static {
    /// Every value, in the order they are listed.
    const ALL: &'static [Self];
    /// The value's name (as parsed and written).
    fn name(self) -> &'static str;
    /// One line saying what the value does.
    fn about(self) -> &'static str;
}

/// Why a name was not one of a [`Named`] type's names.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{given:?} is not one of {expected}")]
pub struct UnknownName {
    pub given: String,
    pub expected: String,
}

/// `FromStr` for a [`Named`] type: its names exactly (lower case).
pub fn parse_named<T: Named>(s: &str) -> Result<T, UnknownName> {
    T::ALL
        .iter()
        .copied()
        .find(|v| v.name() == s)
        .ok_or_else(|| UnknownName {
            given: s.to_string(),
            expected: T::ALL
                .iter()
                .map(|v| v.name())
                .collect::<Vec<_>>()
                .join(", "),
        })
}

/// The [`Named`] table, `FromStr` and `Display` of an enum, from one list of
/// `Variant => "name", "about"` rows.
macro_rules! named {
    ($ty:ty { $($variant:ident => $name:literal, $about:literal;)+ }) => {
        impl Named for $ty {
            const ALL: &'static [Self] = &[$(<$ty>::$variant),+];
            fn name(self) -> &'static str {
                match self { $(<$ty>::$variant => $name),+ }
            }
            fn about(self) -> &'static str {
                match self { $(<$ty>::$variant => $about),+ }
            }
        }
        impl FromStr for $ty {
            type Err = UnknownName;
            fn from_str(s: &str) -> Result<Self, UnknownName> {
                parse_named(s)
            }
        }
        impl fmt::Display for $ty {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}

named!(Method {
    Exact => "exact", "Exact physical ΔE: sequential exact sweeps, coarse to fine, annealing (the default)";
    Paper => "paper", "The paper's stochastic top-down/bottom-up algorithm (§4.1–4.2, Algorithm 1)";
});

named!(Effort {
    Fast => "fast", "The exact method's greedy descents as before annealing scaled (annealing only on small coarse levels): the quickest";
    Default => "default", "Every level annealed on a fixed schedule of sweeps (a finest level the work budget leaves out gets 20 sweeps of its own), screened recounts: what a user waits for";
    Best => "best", "The default with 60 finest-level sweeps and swap moves, then the finest level reheated from its best design until --time-limit";
});

named!(LightsChoice {
    Model => "model", "The lights as the scene's light_model describes them (ideal points when it has none; the default)";
    Ideal => "ideal", "Ideal point lights of equal strength to every pixel, the scene's light_model dropped";
});

named!(Layers {
    Binary => "binary", "Blocker/portal cells, by the chosen --method (the default)";
    Gray => "gray", "Gray film cells of any transmittance between the film's darkest and clear (film builds or none)";
});

/// The space the optimiser's squared error is measured in (`--error-space`): the linear
/// irradiance itself, or that error weighted per pixel by the slope of a perceptual encoding at
/// the target (sRGB-encoded values, CIE L*), which the exact ΔE keeps exact as a weighted
/// quadratic error (`ProblemBuilder::error_space`, docs/colour-management.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ErrorSpace {
    #[default]
    Linear,
    Srgb,
    Lstar,
}

named!(ErrorSpace {
    Linear => "linear", "Squared error of the irradiance (linear light)";
    Srgb => "srgb", "Squared error of sRGB-encoded values, linearised at the target (per-pixel weights)";
    Lstar => "lstar", "Squared error of CIE L*, linearised at the target (per-pixel weights)";
});

named!(Model {
    Physical => "physical", "What the installation as built shows: the light reaching each pixel through the layers as the scene's build section makes them";
    Ideal => "ideal", "The same with the paper's ideal layers (zero thickness, exact opaque cells), as if the scene had no build section";
    Fractional => "fractional", "The paper's fractional potential (for inspecting the optimizer's view only)";
});

named!(Accept {
    Physical => "physical", "Squared error of the physical image";
    Fractional => "fractional", "Squared error of the paper's fractional potential";
});

named!(Weighting {
    Merit => "merit", "Eq. 6 as printed: importance multiplies the merit (important cells become pickier)";
    Probability => "probability", "Importance multiplies each cell's Boltzmann weight: important cells are drawn more often";
    Energy => "energy", "Importance weights the pixels' squared error that ΔE is computed from";
});

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_ones_list_the_choices() {
        for m in Method::ALL {
            assert_eq!(m.to_string().parse::<Method>(), Ok(*m));
        }
        for w in Weighting::ALL {
            assert_eq!(w.to_string().parse::<Weighting>(), Ok(*w));
        }
        assert_eq!("fractional".parse::<Accept>(), Ok(Accept::Fractional));
        for e in Effort::ALL {
            assert_eq!(e.to_string().parse::<Effort>(), Ok(*e));
        }
        assert_eq!(Effort::default().to_string(), "default");
        let e = "Exact".parse::<Method>().unwrap_err();
        assert_eq!(e.to_string(), "\"Exact\" is not one of exact, paper");
    }
}
