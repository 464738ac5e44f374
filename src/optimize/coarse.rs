//! Coarse-to-fine: the same problem at half the resolution, shared by the exact and the gray
//! optimisers.

use super::Problem;
use crate::grid::LayerGrid;
use crate::scene::Scene;

/// The same problem at half the resolution (screen pixels and every layer's cells halved, the
/// target and weights box-averaged), when that is exact to set up: even sizes, no fixed layer,
/// an all-portal start, and at least `min_cells` cells per axis left on every layer. With
/// `halve_lights`, a light grid is halved per axis too while at least 8 lights a side are left.
pub(crate) fn coarsen(problem: &Problem, min_cells: usize, halve_lights: bool) -> Option<Problem> {
    let scene = &problem.scene;
    let [nx, ny] = scene.screen.pixels;
    let even = |v: usize| v.is_multiple_of(2);
    if !even(nx) || !even(ny) || problem.fixed.iter().any(|&f| f) {
        return None;
    }
    if problem.init.iter().any(|g| g.blocker.iter().any(|&b| b)) {
        return None;
    }
    if scene.layers.iter().any(|l| {
        !even(l.cells[0]) || !even(l.cells[1]) || l.cells[0].min(l.cells[1]) / 2 < min_cells
    }) {
        return None;
    }
    let mut coarse = scene.clone();
    coarse.screen.pixels = [nx / 2, ny / 2];
    for l in &mut coarse.layers {
        l.cells = [l.cells[0] / 2, l.cells[1] / 2];
    }
    // Half as many lights per axis over the same panel too, while at least 8 are left: the
    // coarse level only has to find the start, and each level is then about 16 times cheaper
    // than the next (a quarter of the pixels, a quarter of the rays per pixel).
    if let crate::scene::Lights::Grid(g) = &mut coarse.lights
        && halve_lights
        && g.count.iter().all(|&c| even(c) && c / 2 >= 8)
    {
        g.count = [g.count[0] / 2, g.count[1] / 2];
    }
    let coarse = Scene::new(coarse).ok()?;
    let half = |v: &[f64]| -> Vec<f64> {
        (0..ny / 2)
            .flat_map(|j| (0..nx / 2).map(move |i| (i, j)))
            .map(|(i, j)| {
                let at = |di: usize, dj: usize| v[(2 * j + dj) * nx + 2 * i + di];
                (at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1)) / 4.0
            })
            .collect()
    };
    Some(Problem {
        init: coarse.layers.iter().map(LayerGrid::open_for).collect(),
        fixed: vec![false; coarse.layers.len()],
        target: half(&problem.target),
        user_importance: problem.user_importance.as_deref().map(half),
        scene: coarse,
    })
}

/// Each coarse cell becomes the 2×2 fine cells that cover the same area.
pub(crate) fn upsample(g: &LayerGrid) -> LayerGrid {
    let mut fine = LayerGrid::open(g.cols * 2, g.rows * 2);
    for r in 0..fine.rows {
        for c in 0..fine.cols {
            fine.set(c, r, g.get(c / 2, r / 2));
        }
    }
    fine
}
