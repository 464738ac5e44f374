//! The physical images of a scene with light groups: one [`Engine`] per group (each on the
//! group's own lights, all holding the same layers), and per lighting the colour sum of its
//! groups' images, kept exact flip by flip with the exact ΔE of any flip.
//!
//! **Image.** A lighting's image in channel c is `I_c,p = Σ_g a_g,c · lit_g,p / D_c`, over the
//! groups g of the lighting, with `lit_g` the group engine's raw [`Engine::lit`]. A colour
//! target has the three channels R, G, B with `a_g,c = colour_g[c]`; a gray target one channel
//! with `a_g = luminance(colour_g)`. The normaliser `D_c = Σ_g a_g,c · scale_g` is the channel's
//! value with every light of the lighting in view, `scale_g` the group engine's divisor (its
//! light count today): so a scene without groups is today's `lit / L` bit for bit, an open
//! design under a balanced R+G+B panel is white, and one number per channel is the whole
//! calibration. (The maximum of the all-open image, the other choice, would depend on the
//! layers' housing and make a design's scale change with `outside`.) A channel no group emits
//! has `D = 1` and image 0: its error is a constant the optimiser cannot change.
//!
//! **Exact ΔE.** Flipping cell x changes each group's `lit` by `s·m_g,p` on the pixels of the
//! group engine's [`Engine::count`]; channel c of a lighting moves by
//! `d_p = Σ_g a_g,c s m_g,p / D_c` and `ΔE = Σ_c Σ_p w_p d_p (2 R_c,p + d_p)` with the current
//! residuals R. Nothing else changes, so the running state equals a full recompute (checked by
//! the tests against a fresh build and the ray-by-ray reference).

use std::cell::RefCell;

use rayon::prelude::*;

use super::Engine;
use crate::colour::luminance;
use crate::grid::LayerGrid;
use crate::scene::Scene;

/// A lighting's target: one channel (gray) or three (linear R, G, B), each one value per
/// screen pixel in [0, 1], row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Picture {
    pub channels: Vec<Vec<f64>>,
}

impl Picture {
    /// A gray picture.
    pub fn gray(values: Vec<f64>) -> Picture {
        Picture {
            channels: vec![values],
        }
    }

    /// Whether it has the three colour channels.
    pub fn is_colour(&self) -> bool {
        self.channels.len() == 3
    }

    /// Per pixel linear RGB (a gray picture repeated on the three channels).
    pub fn rgb(&self) -> Vec<[f64; 3]> {
        let c = &self.channels;
        (0..c[0].len())
            .map(|p| {
                if c.len() == 3 {
                    [c[0][p], c[1][p], c[2][p]]
                } else {
                    [c[0][p]; 3]
                }
            })
            .collect()
    }
}

/// The divisor of a group engine's raw `lit`: [`Engine::scale`], the brightest pixel of the
/// group's lights with no layers (its light count for ideal lights). Under a light model the
/// sum of the groups' maxima bounds the lighting's brightest pixel from above.
pub fn group_scale(engine: &Engine) -> f64 {
    engine.scale()
}

/// Per lighting and channel of its target, the groups that light it with their coefficients
/// `a_g,c` (the colour's channel for a colour target, its luminance for a gray one; only
/// those above 0) and the normaliser `D_c = Σ_g a_g,c · scales[g]` (1 where no group emits the
/// channel): the one definition of a lighting's image from its groups' raw light, shared by
/// the binary state ([`Lightings`]) and the gray layers' ([`crate::render::gray::lighting`]).
pub type ChannelTerms = Vec<Vec<(Vec<(usize, f64)>, f64)>>;

/// [`ChannelTerms`] of `groups` (`scene.groups()`) against one target per lighting, `scales[g]`
/// group g's divisor ([`group_scale`]).
pub fn channel_terms(
    groups: &[crate::scene::Group],
    targets: &[Picture],
    scales: &[f64],
) -> ChannelTerms {
    targets
        .iter()
        .enumerate()
        .map(|(l, target)| {
            (0..target.channels.len())
                .map(|c| {
                    let coef = |g: &crate::scene::Group| {
                        if target.is_colour() {
                            g.colour[c]
                        } else {
                            luminance(g.colour)
                        }
                    };
                    let members: Vec<(usize, f64)> = groups
                        .iter()
                        .enumerate()
                        .filter(|(_, g)| g.lighting == l)
                        .map(|(i, g)| (i, coef(g)))
                        .filter(|&(_, a)| a > 0.0)
                        .collect();
                    let d: f64 = members.iter().map(|&(i, a)| a * scales[i]).sum();
                    (members, if d > 0.0 { d } else { 1.0 })
                })
                .collect()
        })
        .collect()
}

#[derive(Debug, Clone)]
struct Channel {
    /// (group engine, coefficient `a`).
    terms: Vec<(usize, f64)>,
    /// The normaliser `D`.
    d: f64,
    target: Vec<f64>,
    image: Vec<f64>,
    resid: Vec<f64>,
    /// The weight of this channel's lighting in the energy ([`Lightings::set_lighting_weights`];
    /// 1 unless set, and a factor of exactly 1 leaves every sum bit for bit as it was).
    lighting_weight: f64,
}

/// Per group engine: (its own ΔE, the rays it was counted from).
pub type GroupRays = Vec<(f64, Vec<(u32, f64)>)>;

/// The physical images of every lighting, exact flip by flip. Build with [`Lightings::new`].
#[derive(Debug, Clone)]
pub struct Lightings {
    engines: Vec<Engine>,
    /// Per lighting, the indices of its channels in `channels`.
    lightings: Vec<Vec<usize>>,
    channels: Vec<Channel>,
    weight: Option<Vec<f64>>,
    energy: f64,
    updates: usize,
    pixels: usize,
    /// Screen pixels `[nx, ny]`.
    size: [usize; 2],
    /// Cells flipped by [`Lightings::set_cells`] since the log was last taken.
    flips: Vec<(usize, usize)>,
}

thread_local! {
    // Per-pixel change of one channel while a flip is counted, and the pixels it touched.
    static SCRATCH: RefCell<(Vec<f64>, Vec<u32>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

impl Lightings {
    /// The images of `layers` on every group of `scene` against one target per lighting
    /// (`targets.len() == scene.lighting_count()`), error weighted per pixel by `weight`.
    pub fn new(
        scene: &Scene,
        layers: Vec<LayerGrid>,
        targets: &[Picture],
        weight: Option<Vec<f64>>,
    ) -> Lightings {
        let groups = scene.groups();
        assert_eq!(
            targets.len(),
            scene.lighting_count(),
            "one target per lighting"
        );
        let n = scene.pixel_count();
        let engines: Vec<Engine> = groups
            .iter()
            .map(|g| Engine::new(&g.scene, layers.clone(), vec![0.0; n], None))
            .collect();
        let scales: Vec<f64> = engines.iter().map(group_scale).collect();
        let mut channels = Vec::new();
        let mut lightings = Vec::new();
        for (target, terms) in targets.iter().zip(channel_terms(&groups, targets, &scales)) {
            let mut ids = Vec::new();
            for (t, (members, d)) in target.channels.iter().zip(terms) {
                assert_eq!(t.len(), n, "one target value per pixel");
                ids.push(channels.len());
                channels.push(Channel {
                    terms: members,
                    d,
                    target: t.clone(),
                    image: Vec::new(),
                    resid: Vec::new(),
                    lighting_weight: 1.0,
                });
            }
            lightings.push(ids);
        }
        let mut s = Lightings {
            engines,
            lightings,
            channels,
            weight,
            energy: 0.0,
            updates: 0,
            pixels: n,
            size: scene.screen.pixels,
            flips: Vec::new(),
        };
        s.recompute();
        s
    }

    /// Rebuild every channel image and the energy from the group engines' images.
    pub fn recompute(&mut self) {
        let n = self.pixels;
        for ch in &mut self.channels {
            let mut image = vec![0.0; n];
            for &(g, a) in &ch.terms {
                for (v, &lit) in image.iter_mut().zip(self.engines[g].lit()) {
                    *v += a * lit;
                }
            }
            for v in &mut image {
                *v /= ch.d;
            }
            ch.resid = image.iter().zip(&ch.target).map(|(i, t)| i - t).collect();
            ch.image = image;
        }
        self.energy = self
            .channels
            .iter()
            .map(|ch| {
                ch.resid
                    .iter()
                    .enumerate()
                    .map(|(p, r)| ch.lighting_weight * w(&self.weight, p) * r * r)
                    .sum::<f64>()
            })
            .sum();
        self.updates = 0;
    }

    /// The weighted squared error summed over every lighting and channel, each lighting's
    /// share times its weight ([`Lightings::set_lighting_weights`]).
    pub fn energy(&self) -> f64 {
        self.energy
    }

    /// Weigh lighting l's error by `weights[l]` in [`Lightings::energy`] and every ΔE from now
    /// on (the optimiser's balance between switched pictures); the energy is re-summed.
    pub fn set_lighting_weights(&mut self, weights: &[f64]) {
        assert_eq!(
            weights.len(),
            self.lightings.len(),
            "one weight per lighting"
        );
        for (ids, &wl) in self.lightings.iter().zip(weights) {
            assert!(wl.is_finite() && wl > 0.0, "a lighting weight is positive");
            for &c in ids {
                self.channels[c].lighting_weight = wl;
            }
        }
        self.recompute();
    }

    /// Per lighting the pixel-weighted squared error summed over its channels, without the
    /// lighting weights.
    pub fn lighting_errors(&self) -> Vec<f64> {
        self.lightings
            .iter()
            .map(|ids| {
                ids.iter()
                    .map(|&c| {
                        self.channels[c]
                            .resid
                            .iter()
                            .enumerate()
                            .map(|(p, r)| w(&self.weight, p) * r * r)
                            .sum::<f64>()
                    })
                    .sum()
            })
            .collect()
    }

    /// The current layers.
    pub fn layers(&self) -> &[LayerGrid] {
        self.engines[0].layers()
    }

    /// Take the layers out.
    pub fn into_layers(mut self) -> Vec<LayerGrid> {
        self.engines.swap_remove(0).into_layers()
    }

    /// Number of cells of layer k.
    pub fn cells(&self, k: usize) -> usize {
        self.engines[0].cells(k)
    }

    /// Number of lightings.
    pub fn lighting_count(&self) -> usize {
        self.lightings.len()
    }

    /// Lighting l's image, one vector per channel of its target.
    pub fn image(&self, l: usize) -> Vec<Vec<f64>> {
        self.lightings[l]
            .iter()
            .map(|&c| self.channels[c].image.clone())
            .collect()
    }

    /// Mean PSNR (dB) over every lighting and channel, unweighted.
    pub fn psnr(&self) -> f64 {
        let mse: f64 = self
            .channels
            .iter()
            .map(|ch| ch.resid.iter().map(|r| r * r).sum::<f64>())
            .sum::<f64>()
            / (self.channels.len() * self.pixels).max(1) as f64;
        if mse <= 1e-10 {
            99.0
        } else {
            (10.0 * (1.0 / mse).log10()).min(99.0)
        }
    }

    /// The union over the group engines of the pixel rectangle cell (k, cell) can shade.
    pub fn footprint_rect(&self, k: usize, cell: usize) -> (usize, usize, usize, usize) {
        self.engines
            .iter()
            .map(|e| e.footprint_rect(k, cell))
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1), a.2.min(b.2), a.3.max(b.3)))
            .expect("at least one group")
    }

    /// The exact ΔE of flipping one cell and the per-group rays it was counted from, changing
    /// nothing (safe from many threads). Pass both to [`Lightings::flip_counted`] while no
    /// other flip has touched the cell's footprint.
    pub fn count(&self, k: usize, cell: usize) -> (f64, GroupRays) {
        let rays: GroupRays = self.engines.iter().map(|e| e.count(k, cell)).collect();
        let s = if self.layers()[k].blocker[cell] {
            1.0
        } else {
            -1.0
        };
        let d = SCRATCH.with_borrow_mut(|(acc, touched)| {
            if acc.len() != self.pixels {
                *acc = vec![0.0; self.pixels];
            }
            let mut d = 0.0;
            for ch in &self.channels {
                for &(g, a) in &ch.terms {
                    for &(p, m) in &rays[g].1 {
                        acc[p as usize] += s * a * m;
                        touched.push(p);
                    }
                }
                touched.sort_unstable();
                touched.dedup();
                for &p in touched.iter() {
                    let p = p as usize;
                    let dp = acc[p] / ch.d;
                    d += ch.lighting_weight * w(&self.weight, p) * dp * (2.0 * ch.resid[p] + dp);
                    acc[p] = 0.0;
                }
                touched.clear();
            }
            d
        });
        (d, rays)
    }

    /// Flip a cell counted by [`Lightings::count`] on the current state.
    pub fn flip_counted(&mut self, k: usize, cell: usize, d: f64, rays: GroupRays) {
        let s = if self.layers()[k].blocker[cell] {
            1.0
        } else {
            -1.0
        };
        for ch in &mut self.channels {
            for &(g, a) in &ch.terms {
                for &(p, m) in &rays[g].1 {
                    let p = p as usize;
                    ch.image[p] += s * a * m / ch.d;
                    ch.resid[p] = ch.image[p] - ch.target[p];
                }
            }
            self.updates += ch
                .terms
                .iter()
                .map(|&(g, _)| rays[g].1.len())
                .sum::<usize>();
        }
        for (e, (dg, r)) in self.engines.iter_mut().zip(rays) {
            e.flip_counted(k, cell, dg, r);
        }
        self.energy += d;
        if self.updates >= 16 * self.pixels * self.channels.len().max(1) {
            // Re-sum so the running values do not drift.
            self.recompute();
        }
    }

    /// Count and flip one cell.
    pub fn flip(&mut self, k: usize, cell: usize) -> f64 {
        let (d, rays) = self.count(k, cell);
        self.flip_counted(k, cell, d, rays);
        d
    }

    /// Screen pixels `[nx, ny]`.
    pub fn pixels(&self) -> [usize; 2] {
        self.size
    }

    /// Every channel's image and target (lighting by lighting, channel by channel).
    pub fn channel_images(&self) -> impl Iterator<Item = (&[f64], &[f64])> {
        self.channels
            .iter()
            .map(|ch| (ch.image.as_slice(), ch.target.as_slice()))
    }

    /// The unweighted squared error summed over every lighting and channel.
    pub fn plain_energy(&self) -> f64 {
        self.channels
            .iter()
            .map(|ch| ch.resid.iter().map(|r| r * r).sum::<f64>())
            .sum()
    }

    /// The exact ΔE of flipping one cell alone.
    pub fn delta(&self, k: usize, cell: usize) -> f64 {
        self.count(k, cell).0
    }

    /// The exact ΔE if cell `cell` of layer k became a blocker (`to_blocker`) or a portal; 0
    /// when it already is one.
    pub fn delta_to(&self, k: usize, cell: usize, to_blocker: bool) -> f64 {
        if self.layers()[k].blocker[cell] == to_blocker {
            0.0
        } else {
            self.delta(k, cell)
        }
    }

    /// Cell columns and rows of layer k (half-open) whose footprint in some group overlaps
    /// that of cell (c, r): the union over the group engines, the cells whose ΔE can change
    /// when (c, r) flips.
    pub fn neighbourhood(&self, k: usize, c: usize, r: usize) -> ((usize, usize), (usize, usize)) {
        self.engines
            .iter()
            .map(|e| e.neighbourhood(k, c, r))
            .reduce(|a, b| {
                (
                    (a.0.0.min(b.0.0), a.0.1.max(b.0.1)),
                    (a.1.0.min(b.1.0), a.1.1.max(b.1.1)),
                )
            })
            .expect("at least one group")
    }

    /// Whether some ray of some group through cell `cell` of layer k carries light past every
    /// layer in `sel`: a cell no group's ray reaches is indecisive under every lighting.
    pub fn reached_past(&self, k: usize, cell: usize, sel: &[usize]) -> bool {
        self.engines.iter().any(|e| e.reached_past(k, cell, sel))
    }

    /// Set the cells of layer k listed in `cells` to blockers (`to_blocker`) or portals, one
    /// exact flip after another (each counted on the state the ones before it left, so cells
    /// whose rays meet are counted right under every build model); returns the exact change
    /// of the energy. The flips are logged for [`Lightings::take_flips`].
    pub fn set_cells(&mut self, k: usize, cells: &[usize], to_blocker: bool) -> f64 {
        let todo = super::engine::pending(&self.layers()[k], cells, to_blocker);
        let mut de = 0.0;
        for &c in &todo {
            de += self.flip(k, c);
            self.flips.push((k, c));
        }
        de
    }

    /// The exact change of the energy if the cells of layer k listed in `cells` became
    /// blockers (`to_blocker`) or portals, all at once, leaving the state as it was: the cells
    /// are set, then set back in reverse order, and the pixels they touched are re-summed from
    /// the group engines so that the channel images are what a fresh sum gives.
    pub fn delta_set(&mut self, k: usize, cells: &[usize], to_blocker: bool) -> f64 {
        let todo = super::engine::pending(&self.layers()[k], cells, to_blocker);
        if todo.is_empty() {
            return 0.0;
        }
        let energy = self.energy;
        let mut de = 0.0;
        let mut touched: Vec<u32> = Vec::new();
        for &c in &todo {
            let (d, rays) = self.count(k, c);
            touched.extend(rays.iter().flat_map(|(_, r)| r.iter().map(|&(p, _)| p)));
            de += d;
            self.flip_counted(k, c, d, rays);
        }
        for &c in todo.iter().rev() {
            self.flip(k, c);
        }
        for e in &mut self.engines {
            // The trial flips are not flips of the design.
            e.take_flips();
        }
        touched.sort_unstable();
        touched.dedup();
        self.resum(&touched);
        self.energy = energy;
        de
    }

    /// Re-sum the channel images at `pixels` from the group engines (as [`Lightings::recompute`]
    /// does), keeping the energy.
    fn resum(&mut self, pixels: &[u32]) {
        for ch in &mut self.channels {
            for &p in pixels {
                let p = p as usize;
                let mut v = 0.0;
                for &(g, a) in &ch.terms {
                    v += a * self.engines[g].lit()[p];
                }
                ch.image[p] = v / ch.d;
                ch.resid[p] = ch.image[p] - ch.target[p];
            }
        }
    }

    /// The cells set by [`Lightings::set_cells`] since the last call, as (layer, cell), in order.
    pub fn take_flips(&mut self) -> Vec<(usize, usize)> {
        for e in &mut self.engines {
            e.take_flips();
        }
        std::mem::take(&mut self.flips)
    }

    /// [`Lightings::count`] of many cells in parallel against the same state.
    pub fn count_many(&self, cells: &[(usize, usize)]) -> Vec<(f64, GroupRays)> {
        cells.par_iter().map(|&(k, c)| self.count(k, c)).collect()
    }
}

fn w(weight: &Option<Vec<f64>>, p: usize) -> f64 {
    weight.as_ref().map_or(1.0, |w| w[p])
}

#[cfg(test)]
mod tests;
