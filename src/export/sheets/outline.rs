//! Blocker outlines: the union of a layer's blocker squares as closed lattice polygons.
//!
//! Every cell edge between a blocker and a portal (or the grid's edge) is a boundary edge,
//! directed so that the blocker lies on its right in grid coordinates (x = column, y = row,
//! y growing downwards), i.e. on its left in installation coordinates (y up). Outer boundaries
//! then run counter-clockwise in installation coordinates and holes clockwise, so the nonzero and
//! the even-odd rule both fill exactly the blocker cells. Linking edges into loops cannot change
//! the winding number (it is a sum over edges); at a vertex where two blockers touch only at a
//! corner the walk turns towards the blocker it came along, so such cells end up in separate
//! loops and no loop crosses itself.

use crate::grid::LayerGrid;

/// One closed polygon on the cell lattice: corner vertices `(column, row)`, without the closing
/// repeat. Consecutive vertices differ in exactly one coordinate.
pub type Loop = Vec<[u32; 2]>;

const DX: [i64; 4] = [1, 0, -1, 0];
const DY: [i64; 4] = [0, 1, 0, -1];

/// The blocker outlines of the cells `cols × rows` starting at (`c0`, `r0`) of `grid`; cells
/// outside that window count as portals. Vertices are in the grid's own lattice coordinates.
/// Loops come in a fixed order (by their first vertex in row-major order), so output is
/// deterministic.
pub fn trace_window(grid: &LayerGrid, c0: usize, r0: usize, cols: usize, rows: usize) -> Vec<Loop> {
    let blocked = |c: i64, r: i64| -> bool {
        c >= 0
            && r >= 0
            && (c as usize) < cols
            && (r as usize) < rows
            && grid.get(c0 + c as usize, r0 + r as usize)
    };
    let vw = cols + 1;
    // Outgoing boundary edges per lattice vertex, one bit per direction (0 = +x, 1 = +y,
    // 2 = −x, 3 = −y).
    let mut out = vec![0u8; vw * (rows + 1)];
    for r in 0..rows as i64 {
        for c in 0..cols as i64 {
            if !blocked(c, r) {
                continue;
            }
            let (cu, ru) = (c as usize, r as usize);
            if !blocked(c, r - 1) {
                out[ru * vw + cu] |= 1 << 0;
            }
            if !blocked(c + 1, r) {
                out[ru * vw + cu + 1] |= 1 << 1;
            }
            if !blocked(c, r + 1) {
                out[(ru + 1) * vw + cu + 1] |= 1 << 2;
            }
            if !blocked(c - 1, r) {
                out[(ru + 1) * vw + cu] |= 1 << 3;
            }
        }
    }
    let mut loops = Vec::new();
    for start in 0..out.len() {
        while out[start] != 0 {
            // The first edge stays in `out` until the walk picks it again: that closes the loop.
            let d0 = out[start].trailing_zeros() as usize;
            let (mut x, mut y) = ((start % vw) as i64, (start / vw) as i64);
            let mut dir = d0;
            let mut verts: Loop = Vec::new();
            loop {
                x += DX[dir];
                y += DY[dir];
                let v = y as usize * vw + x as usize;
                // Right turn first (towards the blocker we walk along), then straight, then left.
                let next = [(dir + 1) % 4, dir, (dir + 3) % 4]
                    .into_iter()
                    .find(|d| out[v] & (1 << d) != 0)
                    .expect("every boundary edge into a vertex has a successor");
                out[v] &= !(1 << next);
                if next != dir {
                    verts.push([x as u32, y as u32]);
                }
                if v == start && next == d0 {
                    break;
                }
                dir = next;
            }
            // The start (first in row-major order) is the loop's top-left corner: put it first.
            verts.rotate_right(1);
            loops.push(verts);
        }
    }
    loops
}

/// The blocker outlines of a whole layer grid.
#[cfg(test)]
pub fn trace(grid: &LayerGrid) -> Vec<Loop> {
    trace_window(grid, 0, 0, grid.cols, grid.rows)
}

#[cfg(test)]
fn direction(a: [u32; 2], b: [u32; 2]) -> Option<usize> {
    use std::cmp::Ordering::*;
    match (b[0].cmp(&a[0]), b[1].cmp(&a[1])) {
        (Greater, Equal) => Some(0),
        (Equal, Greater) => Some(1),
        (Less, Equal) => Some(2),
        (Equal, Less) => Some(3),
        _ => None,
    }
}

/// Twice the signed area of a loop of lattice points (a [`Loop`], or the frame's µm loops),
/// positive for loops that run counter-clockwise with y up: here clockwise in grid coordinates
/// (y down), i.e. counter-clockwise in installation coordinates. Exact: the shoelace sum in
/// `i128`, which neither lattice overflows.
#[cfg(test)]
pub fn signed_area2<T: Copy + Into<i128>>(l: &[[T; 2]]) -> i128 {
    let n = l.len();
    (0..n)
        .map(|i| {
            let (a, b) = (l[i], l[(i + 1) % n]);
            a[0].into() * b[1].into() - b[0].into() * a[1].into()
        })
        .sum()
}

/// Nonzero winding number of the point (x, y) (grid coordinates) with respect to `loops`,
/// counting loops that run clockwise in grid coordinates as +1. Used by the tests.
#[cfg(test)]
pub fn winding(loops: &[Loop], x: f64, y: f64) -> i32 {
    let mut w = 0;
    for l in loops {
        let n = l.len();
        for i in 0..n {
            let (a, b) = (l[i], l[(i + 1) % n]);
            if a[0] != b[0] {
                continue; // horizontal edges never cross a horizontal ray
            }
            let ex = a[0] as f64;
            let (y0, y1) = (a[1] as f64, b[1] as f64);
            if ex > x && y >= y0.min(y1) && y < y0.max(y1) {
                // A ray towards +x crosses this edge. Edges running +y are the right-hand sides
                // of blockers (the blocker lies to the ray's left of them), so they count +1.
                w += if y1 > y0 { 1 } else { -1 };
            }
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows: &[&str]) -> LayerGrid {
        let mut g = LayerGrid::open(rows[0].len(), rows.len());
        for (r, line) in rows.iter().enumerate() {
            for (c, ch) in line.chars().enumerate() {
                g.set(c, r, ch == '#');
            }
        }
        g
    }

    fn check_fill(g: &LayerGrid, loops: &[Loop]) {
        for r in 0..g.rows {
            for c in 0..g.cols {
                let w = winding(loops, c as f64 + 0.5, r as f64 + 0.5);
                assert_eq!(
                    w,
                    g.get(c, r) as i32,
                    "cell ({c}, {r}) of\n{}",
                    crate::testkit::picture(g)
                );
            }
        }
        for l in loops {
            assert!(
                l.len() >= 4 && l.len() % 2 == 0,
                "a lattice loop has an even number ≥ 4"
            );
            for i in 0..l.len() {
                let (a, b) = (l[i], l[(i + 1) % l.len()]);
                assert!(direction(a, b).is_some(), "axis-parallel edges only");
                let p = l[(i + l.len() - 1) % l.len()];
                assert_ne!(direction(p, a), direction(a, b), "no collinear vertex");
            }
        }
    }

    #[test]
    fn one_square_is_one_counter_clockwise_loop() {
        let g = grid(&["...", ".#.", "..."]);
        let loops = trace(&g);
        assert_eq!(loops, vec![vec![[1, 1], [2, 1], [2, 2], [1, 2]]]);
        assert_eq!(signed_area2(&loops[0]), 2);
    }

    #[test]
    fn a_ring_has_a_hole_wound_the_other_way() {
        let g = grid(&["###", "#.#", "###"]);
        let loops = trace(&g);
        assert_eq!(loops.len(), 2);
        let areas: Vec<i128> = loops.iter().map(|l| signed_area2(l)).collect();
        assert_eq!(areas, vec![18, -2]);
        check_fill(&g, &loops);
    }

    #[test]
    fn corner_touching_cells_fill_correctly() {
        // Blockers touching only at corners, and a hole that touches the outside at a corner.
        for rows in [
            &["#.", ".#"][..],
            &[".#", "#."][..],
            &["##.", "#.#", ".##"][..],
            &["#.#", ".#.", "#.#"][..],
        ] {
            let g = grid(rows);
            let loops = trace(&g);
            check_fill(&g, &loops);
        }
        assert_eq!(
            trace(&grid(&["#.", ".#"])).len(),
            2,
            "diagonal cells stay separate"
        );
    }

    #[test]
    fn random_grids_fill_exactly_their_blockers() {
        arbtest::arbtest(|u| {
            let g = crate::testkit::arb_grid(u, [12, 12])?;
            let loops = trace(&g);
            check_fill(&g, &loops);
            let area: i128 = loops.iter().map(|l| signed_area2(l)).sum();
            assert_eq!(area, 2 * g.blocker_count() as i128);
            Ok(())
        })
        .budget_ms(300);
    }

    #[test]
    fn a_window_treats_cells_beyond_it_as_portals() {
        let g = grid(&["####", "####"]);
        let loops = trace_window(&g, 1, 0, 2, 1);
        assert_eq!(loops, vec![vec![[0, 0], [2, 0], [2, 1], [0, 1]]]);
    }
}
