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
