//! [`ProblemBuilder`]: a [`Problem`] from the bytes of its inputs — the target picture (decoded
//! to linear light with a [`Transfer`]), an importance mask, edges, the error space's per-pixel
//! weights, layers given or fixed — decoded and checked in the order they are added, so a
//! caller that reads files one by one reports the first bad one first.

use std::borrow::Cow;

use crate::colour::{self, Transfer};
use crate::grid::LayerGrid;
use crate::imageio::{self, ImageIoError};
use crate::optimize::{Problem, importance};
use crate::scene::Scene;

use super::method::ErrorSpace;

/// Parse `K=PNG` (a layer index, `=`, an image path) for a scene of `layers` layers; the error
/// says what is wrong with the text.
pub fn layer_spec(text: &str, layers: usize) -> Result<(usize, &str), String> {
    let Some((k, path)) = text.split_once('=') else {
        return Err("expected K=PNG, a layer index, '=' and an image path".into());
    };
    let Ok(index) = k.trim().parse::<usize>() else {
        return Err(format!("{k:?} is not a layer index (0, 1, ...)"));
    };
    if index >= layers {
        return Err(format!(
            "layer {index} does not exist, the scene has {layers} layers (0..={})",
            layers - 1
        ));
    }
    if path.is_empty() {
        return Err("expected K=PNG, the image path is empty".into());
    }
    Ok((index, path))
}

/// A [`Problem`] under construction; [`ProblemBuilder::build`] finishes it.
#[derive(Debug, Clone)]
pub struct ProblemBuilder {
    scene: Scene,
    target: Vec<f64>,
    /// Width / height of the target picture as given (before cropping to the screen).
    target_aspect: f64,
    mask: Option<Vec<f64>>,
    edges: Option<Vec<f64>>,
    init: Vec<LayerGrid>,
    fixed: Vec<bool>,
}

impl ProblemBuilder {
    /// Start from `scene` and the bytes of the target picture (any common format), loaded to
    /// the screen's pixels as linear light, its values decoded with `transfer`
    /// (`Transfer::Srgb` for ordinary pictures, `Transfer::Gamma(1.0)` to take them as linear);
    /// `name` names the picture in errors.
    pub fn new(
        scene: Scene,
        target: &[u8],
        name: &str,
        transfer: Transfer,
    ) -> Result<ProblemBuilder, ImageIoError> {
        let pixels = scene.screen.pixels;
        let screen_aspect = scene.screen.size[0] / scene.screen.size[1];
        let picture = imageio::load_picture(target, pixels, screen_aspect, transfer, name)?;
        let target_aspect = imageio::aspect_of(target, name)?;
        let init = scene.layers.iter().map(LayerGrid::open_for).collect();
        let fixed = vec![false; scene.layers.len()];
        Ok(ProblemBuilder {
            scene,
            target: picture,
            target_aspect,
            mask: None,
            edges: None,
            init,
            fixed,
        })
    }

    /// A gray importance mask with the target's aspect ratio: black = 1, white = `max`.
    pub fn mask(mut self, bytes: &[u8], name: &str, max: f64) -> Result<Self, ImageIoError> {
        let s = &self.scene.screen;
        let m = imageio::load_mask(
            bytes,
            self.target_aspect,
            s.pixels,
            s.size[0] / s.size[1],
            name,
        )?;
        self.mask = Some(importance::from_mask(&m, max));
        Ok(self)
    }

    /// Raise the importance of the target's edges to `max`.
    pub fn edges(mut self, max: f64) -> Self {
        let [w, h] = self.scene.screen.pixels;
        let e = importance::edges(&self.target, w, h);
        self.edges = Some(importance::from_mask(&e, max));
        self
    }

    /// Layer `k` from a layer image: its start (`fixed` false) or kept exactly (`fixed` true).
    /// `k` must be a layer of the scene.
    pub fn layer(
        mut self,
        k: usize,
        fixed: bool,
        bytes: &[u8],
        name: &str,
    ) -> Result<Self, ImageIoError> {
        self.init[k] = imageio::decode_layer(bytes, self.scene.layers[k].cells, name)?;
        self.fixed[k] = fixed;
        Ok(self)
    }

    /// The scene the problem is built on.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    pub fn build(self) -> Problem {
        Problem {
            scene: self.scene,
            target: self.target,
            user_importance: importance::combine(self.mask, self.edges),
            init: self.init,
            fixed: self.fixed,
        }
    }
}

/// `problem` with its error measured in `space`: each pixel's squared error weighted by
/// [`error_space_weights`] of the target, on top of its user importance (a mask or edges scale
/// the error of whichever space is chosen, so the two multiply). The linear space borrows it
/// unchanged.
pub fn weighted(problem: &Problem, space: ErrorSpace) -> Cow<'_, Problem> {
    let Some(w) = error_space_weights(&problem.target, space) else {
        return Cow::Borrowed(problem);
    };
    let user_importance = Some(match &problem.user_importance {
        Some(u) => u.iter().zip(&w).map(|(u, w)| u * w).collect(),
        None => w,
    });
    Cow::Owned(Problem {
        user_importance,
        ..problem.clone()
    })
}

/// The darkest target luminance whose slope weights an error: darker pixels are weighted as
/// this one. The linearisation at the target overstates the cost of a shadow brighter than a
/// near-black target (the curves are steepest at black, so their chord from the target to a
/// lighter value is far less steep than their tangent), and no soft shadow reaches black; the
/// cap keeps near-black pixels from taking the whole budget (docs/colour-management.md).
pub const WEIGHT_FLOOR: f64 = 0.01;

/// Per-pixel weights that make the engine's weighted quadratic error `Σ w_p (I_p − T_p)²` the
/// error of `space` linearised at the target: `w_p = enc'(max(T_p, WEIGHT_FLOOR))²`, scaled so
/// that white weighs 1 (every weight ≥ 1, as user importances are). `None` for the linear
/// space (every weight 1).
pub fn error_space_weights(target: &[f64], space: ErrorSpace) -> Option<Vec<f64>> {
    let slope: fn(f64) -> f64 = match space {
        ErrorSpace::Linear => return None,
        ErrorSpace::Srgb => colour::linear_to_srgb_slope,
        ErrorSpace::Lstar => colour::lightness_slope,
    };
    let white = slope(1.0);
    Some(
        target
            .iter()
            .map(|&t| (slope(t.max(WEIGHT_FLOOR)) / white).powi(2))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_space_weights_follow_the_curves_slope_and_are_capped() {
        let t = [0.0, 0.005, 0.01, 0.2, 1.0];
        assert_eq!(error_space_weights(&t, ErrorSpace::Linear), None);
        for space in [ErrorSpace::Srgb, ErrorSpace::Lstar] {
            let w = error_space_weights(&t, space).unwrap();
            assert!((w[4] - 1.0).abs() < 1e-12, "{space}: white weighs 1");
            assert!(
                w[3] > 1.0 && w[2] > w[3],
                "{space}: darker weighs more {w:?}"
            );
            assert_eq!(w[0], w[2], "{space}: capped at the floor");
            assert_eq!(w[1], w[2], "{space}: capped at the floor");
        }
        // sRGB: the slope ratio between 0.01 and 1 is 0.01^(1/2.4 − 1), squared.
        let w = error_space_weights(&[0.01], ErrorSpace::Srgb).unwrap()[0];
        assert!(
            (w - 0.01f64.powf(2.0 * (1.0 / 2.4 - 1.0))).abs() < 1e-9 * w,
            "{w}"
        );
        // L*: (0.01^(−2/3))².
        let w = error_space_weights(&[0.01], ErrorSpace::Lstar).unwrap()[0];
        assert!((w - 0.01f64.powf(-4.0 / 3.0)).abs() < 1e-9 * w, "{w}");
    }

    #[test]
    fn weights_multiply_the_user_importance() {
        let scene = crate::scene::preset("small").unwrap();
        let n = scene.pixel_count();
        let mut problem = Problem {
            target: (0..n).map(|i| i as f64 / n as f64).collect(),
            user_importance: None,
            init: scene.layers.iter().map(LayerGrid::open_for).collect(),
            fixed: vec![false; scene.layers.len()],
            scene,
        };
        assert!(matches!(
            weighted(&problem, ErrorSpace::Linear),
            Cow::Borrowed(_)
        ));
        let w = error_space_weights(&problem.target, ErrorSpace::Srgb).unwrap();
        assert_eq!(
            weighted(&problem, ErrorSpace::Srgb)
                .user_importance
                .as_ref(),
            Some(&w)
        );
        problem.user_importance = Some(vec![2.0; n]);
        let both = weighted(&problem, ErrorSpace::Srgb)
            .user_importance
            .clone()
            .unwrap();
        assert!(both.iter().zip(&w).all(|(b, w)| *b == 2.0 * w));
    }
}
