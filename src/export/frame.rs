//! The frame every layer carries, from one geometry source for the printed layers (the STL
//! meshes, `export::mesh`) and the film sheets (`export::sheets`): where rays that reach the
//! screen cross a layer ([`reach`]), the frame solid from the cell grid out to the LEGO body's
//! wall with one tab per side through the wall's gaps and the tabs' stud holes ([`footprint`]),
//! and, for film, the same footprint as printed loops and as the cut outline ([`sheet_frame`]).
//!
//! Why one source: `outside: blocked` says nothing passes beside a layer's grid; the object
//! keeps that promise only where a frame covers the layer's reach out to the wall. The STL and
//! the film sheet must carry the same frame and tabs, or one of them is a different lamp.

use super::ExportOptions;
use super::lego::{Body, STUD, STUD_DIAMETER};
use super::mesh::{Footprint, RectUm, cell_edges_um, to_um};
use super::sheets::outline;
use crate::grid::LayerGrid;
use crate::scene::Scene;

const STUD_UM: i64 = (STUD * 1000.0) as i64;

/// Where rays that reach the screen cross layer `k`'s slab, in micrometres: the bounding box of
/// every segment from a light to a point of the screen rectangle, between the heights `z` and
/// `z + thickness` (the slab's faces). Outside it no such ray passes, so a frame that covers it
/// blocks everything the model's `outside: blocked` says is blocked.
///
/// The crossing `p + (l − p)·z/l_z` is affine in the screen point p and in z, so its extremes over
/// the screen rectangle and the slab lie at the screen's edges and the slab's faces; the box is
/// rounded outwards to whole micrometres.
pub fn reach(scene: &Scene, k: usize, thickness: f64) -> RectUm {
    let s = &scene.screen;
    let sx = [s.center[0] - s.size[0] / 2.0, s.center[0] + s.size[0] / 2.0];
    let sy = [s.center[1] - s.size[1] / 2.0, s.center[1] + s.size[1] / 2.0];
    let z0 = scene.layers[k].z;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for l in scene.light_positions() {
        for z in [z0, z0 + thickness] {
            // Slabs end below the lowest light (the scene's build rule); clamp for scenes
            // without a build whose export thickness is only checked later.
            let t = (z / l[2]).min(1.0);
            for (a, edges) in [sx, sy].iter().enumerate() {
                for p in edges {
                    let x = p + (l[a] - p) * t;
                    lo[a] = lo[a].min(x);
                    hi[a] = hi[a].max(x);
                }
            }
        }
    }
    RectUm {
        x0: (lo[0] * 1000.0).floor() as i64,
        y0: (lo[1] * 1000.0).floor() as i64,
        x1: (hi[0] * 1000.0).ceil() as i64,
        y1: (hi[1] * 1000.0).ceil() as i64,
    }
}

/// The frame, four tabs and their stud holes of layer `k`. The frame is solid from the cell grid
/// out to the body's inner wall less the clearance, so no light passes between a layer and the
/// wall; the tabs go on through the wall's gaps to its outer face.
pub fn footprint(scene: &Scene, k: usize, body: &Body, opts: &ExportOptions) -> Footprint {
    let (ex, ey) = cell_edges_um(&scene.layers[k]);
    let f = to_um(opts.frame_width);
    let c = to_um(opts.clearance);
    let [bx, by] = body.center_um;
    let [hx, hy] = body.half_um;
    let frame_outer = RectUm {
        x0: bx - hx + c,
        y0: by - hy + c,
        x1: bx + hx - c,
        y1: by + hy - c,
    };
    // `Body::for_scene` sized the wall so that every frame is at least `frame_width` wide.
    debug_assert!(
        frame_outer.x0 <= ex[0] - f
            && frame_outer.y0 <= ey[0] - f
            && frame_outer.x1 >= ex[ex.len() - 1] + f
            && frame_outer.y1 >= ey[ey.len() - 1] + f,
        "layer {k}: the body is too small for its frame"
    );
    let n = opts.tab_studs as i64;
    let half_w = n * STUD_UM / 2 - c;
    let hole = to_um(STUD_DIAMETER) / 2 + c;
    let mut tabs = Vec::new();
    let mut holes = Vec::new();
    // Tabs start inside the frame (half its width) so tab and frame overlap, and end at the
    // wall's outer face.
    for side in 0..4 {
        let (tab, centres): (RectUm, Vec<(i64, i64)>) = match side {
            0 => (
                RectUm {
                    x0: frame_outer.x1 - f / 2,
                    x1: bx + hx + STUD_UM,
                    y0: by - half_w,
                    y1: by + half_w,
                },
                (0..n)
                    .map(|i| (bx + hx + STUD_UM / 2, by + STUD_UM / 2 * (2 * i - n + 1)))
                    .collect(),
            ),
            1 => (
                RectUm {
                    x0: bx - hx - STUD_UM,
                    x1: frame_outer.x0 + f / 2,
                    y0: by - half_w,
                    y1: by + half_w,
                },
                (0..n)
                    .map(|i| (bx - hx - STUD_UM / 2, by + STUD_UM / 2 * (2 * i - n + 1)))
                    .collect(),
            ),
            2 => (
                RectUm {
                    x0: bx - half_w,
                    x1: bx + half_w,
                    y0: frame_outer.y1 - f / 2,
                    y1: by + hy + STUD_UM,
                },
                (0..n)
                    .map(|i| (bx + STUD_UM / 2 * (2 * i - n + 1), by + hy + STUD_UM / 2))
                    .collect(),
            ),
            _ => (
                RectUm {
                    x0: bx - half_w,
                    x1: bx + half_w,
                    y0: by - hy - STUD_UM,
                    y1: frame_outer.y0 + f / 2,
                },
                (0..n)
                    .map(|i| (bx + STUD_UM / 2 * (2 * i - n + 1), by - hy - STUD_UM / 2))
                    .collect(),
            ),
        };
        tabs.push(tab);
        for (x, y) in centres {
            holes.push(RectUm {
                x0: x - hole,
                x1: x + hole,
                y0: y - hole,
                y1: y + hole,
            });
        }
    }
    Footprint {
        frame_outer,
        tabs,
        holes,
    }
}

/// A closed polygon in installation micrometres, without the closing repeat; holes are wound
/// the other way from outer boundaries, so the nonzero rule fills exactly the material.
pub type LoopUm = Vec<[i64; 2]>;

/// What a film sheet carries beyond its cells, in installation micrometres.
#[derive(Debug, Clone, PartialEq)]
pub struct SheetFrame {
    /// The footprint the STL of the same layer is meshed with.
    pub footprint: Footprint,
    /// The cell grid's rectangle (the frame's inner edge).
    pub grid: RectUm,
    /// Printed opaque: frame and tabs less the grid and the stud holes.
    pub print: Vec<LoopUm>,
    /// Where the sheet is cut: the outline of frame and tabs, and each stud hole.
    pub cut: Vec<LoopUm>,
}

/// The film frame of layer `k`: [`footprint`]'s frame, tabs and holes as printed loops and as
/// the cut outline.
pub fn sheet_frame(scene: &Scene, k: usize, body: &Body, opts: &ExportOptions) -> SheetFrame {
    let fp = footprint(scene, k, body, opts);
    let (ex, ey) = cell_edges_um(&scene.layers[k]);
    let grid = RectUm {
        x0: ex[0],
        y0: ey[0],
        x1: ex[ex.len() - 1],
        y1: ey[ey.len() - 1],
    };
    let solid = |mx: i64, my: i64| {
        (inside2(&fp.frame_outer, mx, my) || fp.tabs.iter().any(|t| inside2(t, mx, my)))
            && !fp.holes.iter().any(|h| inside2(h, mx, my))
    };
    let cut = region_loops(&fp, &grid, &solid);
    let print = region_loops(&fp, &grid, &|mx, my| {
        solid(mx, my) && !inside2(&grid, mx, my)
    });
    SheetFrame {
        footprint: fp,
        grid,
        print,
        cut,
    }
}

/// Whether the point (mx/2, my/2) lies strictly inside `r`.
fn inside2(r: &RectUm, mx: i64, my: i64) -> bool {
    2 * r.x0 < mx && mx < 2 * r.x1 && 2 * r.y0 < my && my < 2 * r.y1
}

/// The boundary of the region `solid` (tested at doubled cell centres) on the lattice of every
/// edge of the footprint and the grid, traced by the sheets' own outline tracer.
fn region_loops(fp: &Footprint, grid: &RectUm, solid: &dyn Fn(i64, i64) -> bool) -> Vec<LoopUm> {
    let rects: Vec<&RectUm> = std::iter::once(&fp.frame_outer)
        .chain(&fp.tabs)
        .chain(&fp.holes)
        .chain(std::iter::once(grid))
        .collect();
    let mut xs: Vec<i64> = rects.iter().flat_map(|r| [r.x0, r.x1]).collect();
    let mut ys: Vec<i64> = rects.iter().flat_map(|r| [r.y0, r.y1]).collect();
    xs.sort_unstable();
    xs.dedup();
    // Lattice row 0 is the top (largest y), as the tracer's rows grow downwards.
    ys.sort_unstable_by(|a, b| b.cmp(a));
    ys.dedup();
    let (cols, rows) = (xs.len() - 1, ys.len() - 1);
    let mut g = LayerGrid::open(cols, rows);
    for r in 0..rows {
        for c in 0..cols {
            g.set(c, r, solid(xs[c] + xs[c + 1], ys[r] + ys[r + 1]));
        }
    }
    outline::trace_window(&g, 0, 0, cols, rows)
        .into_iter()
        .map(|l| {
            l.into_iter()
                .map(|[c, r]| [xs[c as usize], ys[r as usize]])
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::preset;

    /// Twice the signed area of a loop (positive counter-clockwise), in µm².
    fn area2(l: &LoopUm) -> i128 {
        crate::export::sheets::outline::signed_area2(l)
    }

    #[test]
    fn the_cut_outline_is_the_footprint_and_the_print_is_it_less_the_grid() {
        for name in ["lego-lamp-film", "paper-fig10-film"] {
            let scene = preset(name).unwrap();
            let opts = ExportOptions {
                thickness: 0.1,
                ..ExportOptions::default()
            };
            let body = Body::for_scene(&scene, &opts);
            for k in 0..scene.layers.len() {
                let f = sheet_frame(&scene, k, &body, &opts);
                let fp = &f.footprint;
                // One outer loop and one loop per stud hole, wound the other way.
                let sign = area2(f.cut.iter().max_by_key(|l| area2(l).abs()).unwrap()).signum();
                let outer: Vec<&LoopUm> =
                    f.cut.iter().filter(|l| area2(l).signum() == sign).collect();
                assert_eq!(outer.len(), 1, "{name} layer {k}");
                assert_eq!(f.cut.len(), 1 + fp.holes.len());
                // Area: frame plus the tab parts beyond it, less the holes.
                let mut want =
                    fp.frame_outer.area_mm2() - fp.holes.iter().map(|h| h.area_mm2()).sum::<f64>();
                for t in &fp.tabs {
                    let inside = RectUm {
                        x0: t.x0.max(fp.frame_outer.x0),
                        y0: t.y0.max(fp.frame_outer.y0),
                        x1: t.x1.min(fp.frame_outer.x1),
                        y1: t.y1.min(fp.frame_outer.y1),
                    };
                    want += t.area_mm2() - inside.area_mm2();
                }
                let got: f64 = f
                    .cut
                    .iter()
                    .map(|l| area2(l) as f64 / 2e6)
                    .sum::<f64>()
                    .abs();
                assert!(
                    (got - want).abs() < 1e-6,
                    "{name} layer {k}: {got} vs {want}"
                );
                let print: f64 = f
                    .print
                    .iter()
                    .map(|l| area2(l) as f64 / 2e6)
                    .sum::<f64>()
                    .abs();
                assert!((got - f.grid.area_mm2() - print).abs() < 1e-6);
                // The outline's extreme points are the tabs' outer ends.
                let xmax = outer[0].iter().map(|p| p[0]).max().unwrap();
                assert_eq!(xmax, fp.tabs.iter().map(|t| t.x1).max().unwrap());
            }
        }
    }
}
