//! Gray layers on a scene with light groups: per lighting the colour image of its groups, each
//! group's image that of a [`GrayModel`] on the group's own lights (the same split into group
//! scenes as the binary state, [`crate::render::lighting::Lightings`]), and the exact gradient of
//! the error summed over every lighting and channel (docs/colour.md).
//!
//! Lighting l's image in channel c is `I_c,p = Σ_g a_g,c · lit_g,p / D_c` with the terms and
//! normalisers of [`channel_terms`] (the binary state's own definition), `lit_g` the group
//! model's raw light. The error is `E = Σ_c Σ_p u_p (I_c,p − T_c,p)²`, so by the chain rule
//! `∂E/∂t = Σ_g Σ_p (Σ_c 2 u_p R_c,p a_g,c / D_c) · ∂lit_g,p/∂t`: each group's share is the
//! gray model's own gradient pass ([`GrayModel::gradient_of`]) with those per-pixel
//! coefficients, and the shares are added group by group in order (deterministic).

use super::{ErrorGradient, GrayModel};
use crate::render::lighting::{Picture, channel_terms};
use crate::render::{Model, Tables};
use crate::scene::Scene;

#[derive(Debug, Clone)]
struct Channel {
    /// (group, coefficient `a`).
    terms: Vec<(usize, f64)>,
    /// The normaliser `D`.
    d: f64,
    target: Vec<f64>,
}

/// The gray model of every group of a scene and the targets of its lightings. Build with
/// [`GrayLightings::new`]; the scene must hold gray layers ([`super::check_scene`]).
#[derive(Debug, Clone)]
pub struct GrayLightings {
    models: Vec<GrayModel>,
    /// Every lighting's channels, lighting by lighting.
    channels: Vec<Channel>,
    /// Per lighting, the indices of its channels in `channels`.
    lightings: Vec<Vec<usize>>,
    /// Pixel weights `u` (empty: uniform).
    weight: Vec<f64>,
    pixels: usize,
}

impl GrayLightings {
    /// The group models of `scene` against one target per lighting
    /// (`targets.len() == scene.lighting_count()`), the error weighted per pixel by `weight`.
    ///
    /// # Panics
    /// When the scene's model meets more than one cell per ray and layer (printed slabs).
    pub fn new(scene: &Scene, targets: &[Picture], weight: Option<Vec<f64>>) -> GrayLightings {
        assert_eq!(
            targets.len(),
            scene.lighting_count(),
            "one target per lighting"
        );
        let groups = scene.groups();
        let models: Vec<GrayModel> = groups
            .iter()
            .map(|g| GrayModel::new(&Tables::new(&g.scene, Model::of(&g.scene))))
            .collect();
        let scales: Vec<f64> = models.iter().map(GrayModel::scale).collect();
        let pixels = scene.pixel_count();
        let mut channels = Vec::new();
        let mut lightings = Vec::new();
        for (target, terms) in targets.iter().zip(channel_terms(&groups, targets, &scales)) {
            let mut ids = Vec::new();
            for (t, (terms, d)) in target.channels.iter().zip(terms) {
                assert_eq!(t.len(), pixels, "one target value per pixel");
                ids.push(channels.len());
                channels.push(Channel {
                    terms,
                    d,
                    target: t.clone(),
                });
            }
            lightings.push(ids);
        }
        GrayLightings {
            models,
            channels,
            lightings,
            weight: weight.unwrap_or_default(),
            pixels,
        }
    }

    /// The medium's darkest transmittance.
    pub fn tau(&self) -> f64 {
        self.models[0].tau()
    }

    /// Number of channels over every lighting (the PSNR's pixel count is this times the
    /// screen's).
    pub fn channel_count(&self) -> usize {
        self.channels.len()
    }

    /// Screen pixels.
    pub fn pixel_count(&self) -> usize {
        self.pixels
    }

    /// The mean of every target value (the gray optimiser's flat start).
    pub fn mean_target(&self) -> f64 {
        let n = (self.channels.len() * self.pixels).max(1) as f64;
        self.channels
            .iter()
            .map(|c| c.target.iter().sum::<f64>())
            .sum::<f64>()
            / n
    }

    /// Each group's raw light with every layer present, `None` for a group no channel uses.
    fn lits(&self, trans: &[&[f64]]) -> Vec<Option<Vec<f64>>> {
        let all: Vec<usize> = (0..trans.len()).collect();
        self.models
            .iter()
            .enumerate()
            .map(|(g, m)| {
                let used = self
                    .channels
                    .iter()
                    .any(|c| c.terms.iter().any(|&(h, _)| h == g));
                used.then(|| m.image(trans, &all))
            })
            .collect()
    }

    fn channel_image(&self, ch: &Channel, lits: &[Option<Vec<f64>>]) -> Vec<f64> {
        let mut image = vec![0.0; self.pixels];
        for &(g, a) in &ch.terms {
            let lit = lits[g].as_ref().expect("a used group's light");
            for (v, &l) in image.iter_mut().zip(lit) {
                *v += a * l;
            }
        }
        for v in &mut image {
            *v /= ch.d;
        }
        image
    }

    /// Per lighting its image, one vector per channel of its target, with per-cell
    /// transmittances `trans` (one slice per layer).
    pub fn images(&self, trans: &[&[f64]]) -> Vec<Vec<Vec<f64>>> {
        let lits = self.lits(trans);
        self.lightings
            .iter()
            .map(|ids| {
                ids.iter()
                    .map(|&c| self.channel_image(&self.channels[c], &lits))
                    .collect()
            })
            .collect()
    }

    /// The weighted squared error summed over every lighting and channel and its exact
    /// gradient with respect to every cell's transmittance (`sse`: unweighted, summed alike).
    pub fn energy_gradient(&self, trans: &[&[f64]]) -> ErrorGradient {
        self.error_gradient(trans, false)
    }

    /// The gradient against all-zero targets: the positive part of
    /// [`GrayLightings::energy_gradient`]'s (for multiplicative updates).
    pub fn positive_gradient(&self, trans: &[&[f64]]) -> Vec<Vec<f64>> {
        self.error_gradient(trans, true).grad
    }

    fn error_gradient(&self, trans: &[&[f64]], zero_target: bool) -> ErrorGradient {
        let lits = self.lits(trans);
        let mut coef: Vec<Option<Vec<f64>>> = lits
            .iter()
            .map(|l| l.as_ref().map(|_| vec![0.0; self.pixels]))
            .collect();
        let (mut energy, mut sse) = (0.0, 0.0);
        for ch in &self.channels {
            let image = self.channel_image(ch, &lits);
            let resid: Vec<f64> = if zero_target {
                image
            } else {
                image.iter().zip(&ch.target).map(|(i, t)| i - t).collect()
            };
            for (p, r) in resid.iter().enumerate() {
                let u = self.weight.get(p).copied().unwrap_or(1.0);
                energy += u * r * r;
                sse += r * r;
            }
            for &(g, a) in &ch.terms {
                let k = a / ch.d;
                let cg = coef[g].as_mut().expect("a used group's coefficients");
                for (p, (c, r)) in cg.iter_mut().zip(&resid).enumerate() {
                    let u = self.weight.get(p).copied().unwrap_or(1.0);
                    *c += 2.0 * u * r * k;
                }
            }
        }
        let mut grad: Vec<Vec<f64>> = trans.iter().map(|t| vec![0.0; t.len()]).collect();
        for (m, c) in self.models.iter().zip(&coef) {
            let Some(c) = c else { continue };
            for (total, share) in grad.iter_mut().zip(m.gradient_of(trans, c)) {
                for (a, b) in total.iter_mut().zip(share) {
                    *a += b;
                }
            }
        }
        ErrorGradient { energy, sse, grad }
    }
}

#[cfg(test)]
mod tests;
