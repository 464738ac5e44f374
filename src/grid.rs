//! The state of one occluder layer: a grid of blocker/portal cells.

/// Cells of one layer, row-major from the +y edge (index = row·cols + col); `true` = blocker.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct LayerGrid {
    pub cols: usize,
    pub rows: usize,
    pub blocker: Vec<bool>,
}

impl LayerGrid {
    /// A layer of portals only (the paper's starting point).
    pub fn open(cols: usize, rows: usize) -> LayerGrid {
        LayerGrid {
            cols,
            rows,
            blocker: vec![false; cols * rows],
        }
    }

    /// A layer of blockers only.
    pub fn solid(cols: usize, rows: usize) -> LayerGrid {
        LayerGrid {
            cols,
            rows,
            blocker: vec![true; cols * rows],
        }
    }

    /// A layer matching a scene layer's cell counts, all portals.
    pub fn open_for(layer: &crate::scene::Layer) -> LayerGrid {
        LayerGrid::open(layer.cells[0], layer.cells[1])
    }

    #[inline]
    pub fn get(&self, c: usize, r: usize) -> bool {
        self.blocker[r * self.cols + c]
    }

    #[inline]
    pub fn set(&mut self, c: usize, r: usize, blocker: bool) {
        self.blocker[r * self.cols + c] = blocker;
    }

    /// Flip cell index `i` between blocker and portal.
    #[inline]
    pub fn flip(&mut self, i: usize) {
        self.blocker[i] = !self.blocker[i];
    }

    /// Number of blocker cells.
    pub fn blocker_count(&self) -> usize {
        self.blocker.iter().filter(|b| **b).count()
    }

    /// 8-bit gray pixels as stored in a layer PNG: 0 for a blocker, 255 for a portal.
    pub fn to_gray8(&self) -> Vec<u8> {
        self.blocker
            .iter()
            .map(|&b| if b { 0 } else { 255 })
            .collect()
    }
}

/// What a layer's cells are: binary blocker/portal cells (a printed slab, or toner that is all
/// or nothing) or gray levels (film printed as a fine halftone, any transmittance between the
/// medium's darkest and clear). Recorded per layer in the design; stacks may mix the two.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum LayerKind {
    #[default]
    Binary,
    Gray,
}

impl LayerKind {
    /// The name written in `design.json` and taken by `--layers`.
    pub fn name(self) -> &'static str {
        match self {
            LayerKind::Binary => "binary",
            LayerKind::Gray => "gray",
        }
    }
}

/// The largest gray level: a clear cell.
pub const CLEAR: u8 = 255;

/// Transmittance of gray level `level` on a medium whose darkest cell passes `tau_min`:
/// `τ_min + (1 − τ_min)·level/255`. The one formula; the renderer, the optimiser and the
/// exporters all go through it (or [`level_of`], its inverse), so what is written is what is
/// rendered.
#[inline]
pub fn transmittance(level: u8, tau_min: f64) -> f64 {
    tau_min + (1.0 - tau_min) * (level as f64 / 255.0)
}

/// The gray level whose transmittance is nearest `t` (clamped to `[tau_min, 1]`).
#[inline]
pub fn level_of(t: f64, tau_min: f64) -> u8 {
    let span = 1.0 - tau_min;
    if span <= 0.0 {
        return CLEAR;
    }
    (((t - tau_min) / span).clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Cells of one gray layer, row-major from the +y edge like [`LayerGrid`]: level 0 is the
/// darkest the medium gives (transmittance τ_min, the film's `blocker_transmittance`), 255 is
/// clear; see [`transmittance`].
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct GrayGrid {
    pub cols: usize,
    pub rows: usize,
    pub level: Vec<u8>,
}

impl GrayGrid {
    /// A clear layer.
    pub fn clear(cols: usize, rows: usize) -> GrayGrid {
        GrayGrid {
            cols,
            rows,
            level: vec![CLEAR; cols * rows],
        }
    }

    /// A clear layer matching a scene layer's cell counts.
    pub fn clear_for(layer: &crate::scene::Layer) -> GrayGrid {
        GrayGrid::clear(layer.cells[0], layer.cells[1])
    }

    /// The binary layer drawn in gray: a blocker is level 0, a portal 255 (so it renders as
    /// the binary layer does).
    pub fn from_binary(grid: &LayerGrid) -> GrayGrid {
        GrayGrid {
            cols: grid.cols,
            rows: grid.rows,
            level: grid.to_gray8(),
        }
    }

    /// Quantise per-cell transmittances to levels (row-major, one per cell).
    pub fn from_transmittance(cols: usize, rows: usize, t: &[f64], tau_min: f64) -> GrayGrid {
        assert_eq!(t.len(), cols * rows, "one transmittance per cell");
        GrayGrid {
            cols,
            rows,
            level: t.iter().map(|&v| level_of(v, tau_min)).collect(),
        }
    }

    #[inline]
    pub fn get(&self, c: usize, r: usize) -> u8 {
        self.level[r * self.cols + c]
    }

    #[inline]
    pub fn set(&mut self, c: usize, r: usize, level: u8) {
        self.level[r * self.cols + c] = level;
    }

    /// Every cell's transmittance on a medium of darkest transmittance `tau_min`.
    pub fn transmittances(&self, tau_min: f64) -> Vec<f64> {
        self.level
            .iter()
            .map(|&l| transmittance(l, tau_min))
            .collect()
    }

    /// The binary view of the layer for stages that only know blocker/portal cells: a level
    /// below 128 is a blocker (the same threshold a binary layer PNG is read with).
    pub fn threshold(&self) -> LayerGrid {
        LayerGrid {
            cols: self.cols,
            rows: self.rows,
            blocker: self.level.iter().map(|&l| l < 128).collect(),
        }
    }

    /// Whether every level is 0 or 255 (the layer could be binary).
    pub fn is_binary(&self) -> bool {
        self.level.iter().all(|&l| l == 0 || l == CLEAR)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_and_transmittances_round_trip() {
        for tau in [0.0, 0.05, 0.3] {
            assert_eq!(transmittance(0, tau), tau);
            assert_eq!(transmittance(CLEAR, tau), 1.0);
            for l in 0..=255u8 {
                assert_eq!(level_of(transmittance(l, tau), tau), l, "τ {tau} level {l}");
            }
            assert_eq!(level_of(-1.0, tau), 0);
            assert_eq!(level_of(2.0, tau), CLEAR);
        }
    }

    #[test]
    fn a_binary_layer_in_gray_thresholds_back() {
        let mut g = LayerGrid::open(3, 2);
        g.set(1, 1, true);
        let gray = GrayGrid::from_binary(&g);
        assert!(gray.is_binary());
        assert_eq!(gray.threshold(), g);
        assert_eq!(gray.transmittances(0.1)[4], 0.1);
    }
}
