//! The forward model: physical penumbra image and the paper's fractional potential (docs/format.md).
//!
//! Everything physical goes through the one engine of [`engine`] on the ray tables of
//! [`tables`]: [`Renderer::physical`] runs the engine's full-image kernel, and the optimisers
//! and post-processing keep an [`Engine`] up to date flip by flip. The physical image is the
//! scene's build model (printed slabs, film, or the ideal zero-thickness plane when the scene
//! has no `build`); [`Renderer::ideal`] gives the ideal image of any scene. Gray film layers
//! render through [`gray`] (`Renderer::physical_mixed`), the printed halftone through
//! [`halftone`].
//!
//! Two paths give identical results:
//! - **grid lights** exploit the separable geometry: the cells a ray meets in layer k depend
//!   on (pixel column, light column) along x and on (pixel row, light row) along y, so the
//!   openness of the cells seen by every light column is packed into machine words and one AND
//!   per layer and a popcount handle 64 lights at once.
//! - **arbitrary point lights** use per-(pixel column, light) and per-(pixel row, light) tables.
//!
//! Both take their cell indices from [`crate::scene::crossing`] and [`crate::scene::Layer`]'s
//! lookups, as does the ray-by-ray `reference` evaluation the tests compare with.

pub mod engine;
pub mod gray;
pub mod halftone;
pub mod lighting;
/// The slow ray-by-ray evaluation the tests compare every fast path with (tests and the
/// `testkit` feature only).
#[cfg(any(test, feature = "testkit"))]
pub mod reference;
pub mod tables;

pub use engine::{CellRef, Engine};
pub use tables::{Model, Tables};

use crate::grid::{GrayGrid, LayerGrid};
use crate::scene::{Scene, crossing};

/// A physical render: for each screen pixel, how much light it gets.
#[derive(Debug, Clone, PartialEq)]
pub struct Shadow {
    pub width: usize,
    pub height: usize,
    /// Number of point lights L.
    pub lights: usize,
    /// The divisor of brightness, `lit / scale`: L for ideal lights, the global maximum of the
    /// brightest image under a light model ([`Renderer::scale`]).
    pub scale: f64,
    /// Light reaching each pixel in units of one unblocked light, row-major from the top row:
    /// the visible-light count (an exact integer) when blockers pass nothing, `Σ τ^n` over the
    /// lights on film.
    pub lit: Vec<f64>,
}

impl Shadow {
    /// Brightness in [0, 1] per pixel.
    pub fn brightness(&self) -> Vec<f64> {
        let l = self.scale;
        self.lit.iter().map(|&n| n / l).collect()
    }

    /// 8-bit gray pixels, `round(255·I)`.
    pub fn to_gray8(&self) -> Vec<u8> {
        to_gray8(&self.brightness())
    }
}

/// Quantise brightness in [0, 1] to 8-bit gray, `round(255·v)`.
pub fn to_gray8(values: &[f64]) -> Vec<u8> {
    values
        .iter()
        .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect()
}

/// Cell index tables of one layer for the ideal plane under grid lights: `col[i·na + a]`,
/// `row[j·nb + b]`, −1 outside (the paper method's fractional geometry reads them).
#[derive(Debug, Clone)]
pub struct GridLayerMap {
    pub col: Vec<i32>,
    pub row: Vec<i32>,
}

/// Separable ideal-plane geometry of a grid-light scene.
#[derive(Debug, Clone)]
pub struct GridMaps {
    /// Light columns and rows.
    pub na: usize,
    pub nb: usize,
    /// One per scene layer, in scene order.
    pub layers: Vec<GridLayerMap>,
}

/// The ideal-plane cell index tables of a grid-light scene.
pub fn grid_maps(scene: &Scene) -> GridMaps {
    let t = Tables::new(scene, Model::IDEAL);
    assert!(t.grid, "grid_maps needs grid lights");
    GridMaps {
        na: t.na,
        nb: t.nb,
        layers: t
            .layers
            .iter()
            .map(|l| GridLayerMap {
                col: l.col.iter().map(|s| s.0).collect(),
                row: l.row.iter().map(|s| s.0).collect(),
            })
            .collect(),
    }
}

/// Ray tables of one model, with the grid path's per-layer row lists.
#[derive(Debug, Clone)]
struct Path {
    t: Tables,
    lists: Vec<(Vec<u32>, Vec<u32>)>,
}

impl Path {
    fn new(t: Tables) -> Path {
        let lists = if t.grid {
            (0..t.layers.len())
                .map(|k| engine::row_lists(&t, k))
                .collect()
        } else {
            Vec::new()
        };
        Path { t, lists }
    }

    /// Light per pixel with the layers in `active` present.
    fn image(&self, layers: &[LayerGrid], active: &[usize]) -> Vec<f64> {
        if self.t.grid {
            let words: Vec<Vec<u64>> = (0..layers.len())
                .map(|k| {
                    if active.contains(&k) {
                        engine::grid_words(&self.t, k, &layers[k])
                    } else {
                        Vec::new()
                    }
                })
                .collect();
            let words: Vec<&[u64]> = words.iter().map(|w| w.as_slice()).collect();
            let lists: Vec<(&[u32], &[u32])> = self
                .lists
                .iter()
                .map(|(s, l)| (s.as_slice(), l.as_slice()))
                .collect();
            engine::grid_image(&self.t, &lists, &words, active)
        } else {
            engine::point_image(&self.t, layers, active)
        }
    }
}

/// Precomputed ray geometry of a scene; build once, render many times.
#[derive(Debug, Clone)]
pub struct Renderer {
    pub scene: Scene,
    /// The scene's build model.
    built: Path,
    /// The ideal plane, when the build model is another one.
    ideal: Option<Path>,
    /// The ideal plane under ideal point lights, for the paper's fractional potential when the
    /// scene has a light model (built on first use).
    plain: std::sync::OnceLock<Path>,
}

impl Renderer {
    /// Build the tables of the fast path for this scene's lights (grid or points).
    pub fn new(scene: &Scene) -> Renderer {
        Renderer::with(scene, false)
    }

    /// Build the tables of the general point-light path even for a grid scene
    /// (tests compare the two paths).
    pub fn new_point_path(scene: &Scene) -> Renderer {
        Renderer::with(scene, true)
    }

    fn with(scene: &Scene, points: bool) -> Renderer {
        let tables = |m: Model| {
            if points {
                Tables::new_point_path(scene, m)
            } else {
                Tables::new(scene, m)
            }
        };
        let model = Model::of(scene);
        Renderer {
            scene: scene.clone(),
            built: Path::new(tables(model)),
            ideal: (model != Model::IDEAL).then(|| Path::new(tables(Model::IDEAL))),
            plain: std::sync::OnceLock::new(),
        }
    }

    /// The divisor of brightness (`lit / scale`): the light count for ideal lights, the global
    /// maximum of [`Renderer::brightest`] under a light model. Combine raw `lit` of several
    /// renders or engines with a common divisor rather than each one's own.
    pub fn scale(&self) -> f64 {
        self.built.t.scale
    }

    /// The brightest image the set-up can make (no layers, so every ray arrives), in the units
    /// of `lit`: divided by [`Renderer::scale`] it is the vignette map, 1 at its brightest pixel
    /// (and everywhere for ideal lights).
    pub fn brightest(&self) -> Shadow {
        self.shadow(self.built.t.brightest())
    }

    /// The ideal plane under ideal point lights (the paper's fractional model).
    fn plain_path(&self) -> &Path {
        if self.scene.light_model.is_none() {
            return self.ideal_path();
        }
        self.plain
            .get_or_init(|| Path::new(Tables::new(&self.scene.without_light_model(), Model::IDEAL)))
    }

    /// The ray tables of the scene's build model (what [`Engine::with_tables`] takes).
    pub fn tables(&self) -> &Tables {
        &self.built.t
    }

    fn ideal_path(&self) -> &Path {
        self.ideal.as_ref().unwrap_or(&self.built)
    }

    fn check(&self, layers: &[LayerGrid]) {
        assert_eq!(
            layers.len(),
            self.scene.layers.len(),
            "one grid per scene layer"
        );
        for (g, l) in layers.iter().zip(&self.scene.layers) {
            assert_eq!([g.cols, g.rows], l.cells, "grid size matches its layer");
        }
    }

    fn shadow(&self, lit: Vec<f64>) -> Shadow {
        let [nx, ny] = self.scene.screen.pixels;
        Shadow {
            width: nx,
            height: ny,
            lights: self.scene.light_count(),
            scale: self.built.t.scale,
            lit,
        }
    }

    /// The physical image of the scene's build model with every layer engaged.
    pub fn physical(&self, layers: &[LayerGrid]) -> Shadow {
        let active = vec![true; layers.len()];
        self.physical_subset(layers, &active)
    }

    /// The physical image of the ideal model (zero-thickness opaque planes), whatever the
    /// scene's build.
    pub fn ideal(&self, layers: &[LayerGrid]) -> Shadow {
        self.check(layers);
        let all: Vec<usize> = (0..layers.len()).collect();
        self.shadow(self.ideal_path().image(layers, &all))
    }

    /// The physical image with only the layers marked in `active` present (the others, and
    /// their housing, are taken away).
    pub fn physical_subset(&self, layers: &[LayerGrid], active: &[bool]) -> Shadow {
        self.check(layers);
        let act: Vec<usize> = (0..layers.len()).filter(|&k| active[k]).collect();
        self.shadow(self.built.image(layers, &act))
    }

    /// The paper's fractional potential Î(p) = (1/L)·Σ_l (N − α)/N in [0, 1] (on the ideal
    /// plane under ideal point lights, as the paper defines it, whatever the light model).
    pub fn fractional(&self, layers: &[LayerGrid]) -> Vec<f64> {
        self.check(layers);
        let [nx, ny] = self.scene.screen.pixels;
        let n_layers = layers.len() as f64;
        let lights = self.scene.light_count() as f64;
        let mut open_sum = vec![0u64; nx * ny];
        for k in 0..layers.len() {
            let open = self.layer_open_counts(k, &layers[k]);
            for (s, o) in open_sum.iter_mut().zip(open) {
                *s += o as u64;
            }
        }
        open_sum
            .into_iter()
            .map(|s| s as f64 / (n_layers * lights))
            .collect()
    }

    /// For one layer alone on the ideal plane: how many lights each pixel sees through it (the
    /// other layers ignored). The fractional potential is the mean of these over layers / L.
    pub fn layer_open_counts(&self, k: usize, grid: &LayerGrid) -> Vec<u32> {
        let mut layers: Vec<LayerGrid> =
            self.scene.layers.iter().map(LayerGrid::open_for).collect();
        layers[k] = grid.clone();
        self.plain_path()
            .image(&layers, &[k])
            .into_iter()
            .map(|v| v as u32)
            .collect()
    }

    /// The physical image of a stack whose layers may be gray (`gray` empty, or one entry per
    /// layer, `Some` for a gray layer; see [`gray`]). With no gray layer this is exactly
    /// [`Renderer::physical`].
    ///
    /// # Panics
    /// When a layer is gray and the scene's build is printed ([`gray::check_scene`] refuses
    /// such a scene first; the design reader and the optimiser call it).
    pub fn physical_mixed(&self, layers: &[LayerGrid], gray: &[Option<GrayGrid>]) -> Shadow {
        let active = vec![true; layers.len()];
        self.physical_mixed_subset(layers, gray, &active)
    }

    /// [`Renderer::physical_subset`] of a stack whose layers may be gray.
    pub fn physical_mixed_subset(
        &self,
        layers: &[LayerGrid],
        gray: &[Option<GrayGrid>],
        active: &[bool],
    ) -> Shadow {
        if !gray.iter().any(Option::is_some) {
            return self.physical_subset(layers, active);
        }
        self.check(layers);
        let act: Vec<usize> = (0..layers.len()).filter(|&k| active[k]).collect();
        self.shadow(mixed_image(&self.built.t, layers, gray, &act))
    }

    /// [`Renderer::ideal`] of a stack whose layers may be gray (level 0 passing nothing).
    pub fn ideal_mixed(&self, layers: &[LayerGrid], gray: &[Option<GrayGrid>]) -> Shadow {
        if !gray.iter().any(Option::is_some) {
            return self.ideal(layers);
        }
        self.check(layers);
        let all: Vec<usize> = (0..layers.len()).collect();
        self.shadow(mixed_image(&self.ideal_path().t, layers, gray, &all))
    }

    /// [`Renderer::cumulative`] of a stack whose layers may be gray.
    pub fn cumulative_mixed(&self, layers: &[LayerGrid], gray: &[Option<GrayGrid>]) -> Vec<Shadow> {
        self.engaged_one_by_one(layers.len(), |active| {
            self.physical_mixed_subset(layers, gray, active)
        })
    }

    /// `image` of the layers engaged one by one from the lights down: element n with the n + 1
    /// highest layers active.
    fn engaged_one_by_one(&self, n: usize, image: impl Fn(&[bool]) -> Shadow) -> Vec<Shadow> {
        let mut active = vec![false; n];
        self.scene
            .layers_top_down()
            .iter()
            .map(|&k| {
                active[k] = true;
                image(&active)
            })
            .collect()
    }

    /// The physical images with layers engaged one by one from the lights down (Fig. 12):
    /// element n shows the n + 1 highest layers.
    pub fn cumulative(&self, layers: &[LayerGrid]) -> Vec<Shadow> {
        self.engaged_one_by_one(layers.len(), |active| self.physical_subset(layers, active))
    }
}

/// Light per pixel of a mixed stack on single-cell `tables`, layers in `active` present.
fn mixed_image(
    tables: &Tables,
    layers: &[LayerGrid],
    gray_layers: &[Option<GrayGrid>],
    active: &[usize],
) -> Vec<f64> {
    let model = gray::GrayModel::new(tables);
    let trans = gray::stack_transmittances(layers, gray_layers, model.tau());
    let refs: Vec<&[f64]> = trans.iter().map(Vec::as_slice).collect();
    model.image(&refs, active)
}

/// The shadow basis of one blocker cell (Fig. 6): the brightness each pixel gets when cell
/// (column c, row r) of layer k is the only thing between the lights and the screen.
pub fn shadow_basis(scene: &Scene, k: usize, c: usize, r: usize) -> Vec<f64> {
    let layer = &scene.layers[k];
    let (xs, ys) = scene.pixel_centers();
    let lights = scene.light_positions();
    let l = lights.len() as f64;
    let mut out = Vec::with_capacity(xs.len() * ys.len());
    for &py in &ys {
        for &px in &xs {
            let hit = lights
                .iter()
                .filter(|q| {
                    let x = crossing(px, q[0], layer.z, q[2]);
                    let y = crossing(py, q[1], layer.z, q[2]);
                    layer.cell_at(x, y) == Some((c, r))
                })
                .count();
            out.push(1.0 - hit as f64 / l);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::preset;

    #[test]
    fn the_last_cumulative_image_is_the_physical_one() {
        // `Design::images` takes the shadow from the cumulative images; they must agree exactly.
        for name in ["small", "lego-lamp", "lego-lamp-film"] {
            let s = preset(name).unwrap();
            let layers = crate::testkit::random_layers_with(&mut crate::rng::Rng::new(3), &s, 0.3);
            let r = Renderer::new(&s);
            assert_eq!(
                r.cumulative(&layers).last(),
                Some(&r.physical(&layers)),
                "{name}"
            );
        }
    }

    #[test]
    fn all_portals_inside_housing_light_the_centre() {
        let s = preset("small").unwrap();
        let r = Renderer::new(&s);
        let layers: Vec<LayerGrid> = s.layers.iter().map(LayerGrid::open_for).collect();
        let sh = r.physical(&layers);
        let centre = sh.lit[32 * 64 + 32];
        assert_eq!(centre, s.light_count() as f64);
    }

    #[test]
    fn all_blockers_give_darkness() {
        let s = preset("small").unwrap();
        let r = Renderer::new(&s);
        let layers: Vec<LayerGrid> = s
            .layers
            .iter()
            .map(|l| LayerGrid::solid(l.cells[0], l.cells[1]))
            .collect();
        assert!(r.physical(&layers).lit.iter().all(|&n| n == 0.0));
        assert!(r.fractional(&layers).iter().all(|&v| v == 0.0));
    }
}
