//! Connectivity of a layer's blockers: 8-connected components and the frame.
//!
//! The frame is a solid ring around the cell grid that belongs to every layer. It is not stored
//! in the grid (no cell is overwritten); a component that has a cell on the grid's border row or
//! column touches it and is therefore part of the main body.

use crate::grid::LayerGrid;

/// One 8-connected set of blocker cells.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Component {
    /// Cell indices (r·cols + c), in the order the flood fill found them; the first is the
    /// component's smallest index.
    pub cells: Vec<usize>,
    /// Whether a cell lies on the grid's border (and so touches the frame).
    pub touches_border: bool,
}

/// The 8 neighbours of cell `i` inside a `cols × rows` grid.
pub fn neighbours(cols: usize, rows: usize, i: usize) -> impl Iterator<Item = usize> {
    let (c, r) = ((i % cols) as isize, (i / cols) as isize);
    (-1isize..=1)
        .flat_map(|dr| (-1isize..=1).map(move |dc| (dc, dr)))
        .filter(|&d| d != (0, 0))
        .filter_map(move |(dc, dr)| {
            let (cc, rr) = (c + dc, r + dr);
            (cc >= 0 && rr >= 0 && (cc as usize) < cols && (rr as usize) < rows)
                .then(|| rr as usize * cols + cc as usize)
        })
}

/// Whether cell `i` lies on the border of a `cols × rows` grid.
pub fn on_border(cols: usize, rows: usize, i: usize) -> bool {
    let (c, r) = (i % cols, i / cols);
    c == 0 || r == 0 || c + 1 == cols || r + 1 == rows
}

/// The 8-connected blocker components of a layer, by increasing first cell.
pub fn components(grid: &LayerGrid) -> Vec<Component> {
    let (cols, rows) = (grid.cols, grid.rows);
    let mut seen = vec![false; grid.blocker.len()];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..grid.blocker.len() {
        if !grid.blocker[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let mut cells = Vec::new();
        let mut touches = false;
        while let Some(i) = stack.pop() {
            cells.push(i);
            touches |= on_border(cols, rows, i);
            for n in neighbours(cols, rows, i) {
                if grid.blocker[n] && !seen[n] {
                    seen[n] = true;
                    stack.push(n);
                }
            }
        }
        out.push(Component {
            cells,
            touches_border: touches,
        });
    }
    out
}

/// Whether the layer's blockers together with the frame form exactly one 8-connected piece:
/// every blocker component touches the grid's border. (The frame alone is one piece, so a layer
/// without blockers is one piece too.) Export can call this to warn about floating pieces.
pub fn is_one_piece(grid: &LayerGrid) -> bool {
    floating_pieces(grid) == 0
}

/// The number of blocker components that do not touch the frame (they would fall out of a print).
pub fn floating_pieces(grid: &LayerGrid) -> usize {
    components(grid)
        .iter()
        .filter(|c| !c.touches_border)
        .count()
}

/// The 8 cells around cell `i` in order round the ring (from the upper left, clockwise);
/// `true` where a blocker or the frame (beyond the grid) is.
fn ring(grid: &LayerGrid, i: usize) -> [bool; 8] {
    const AROUND: [(isize, isize); 8] = [
        (-1, -1),
        (0, -1),
        (1, -1),
        (1, 0),
        (1, 1),
        (0, 1),
        (-1, 1),
        (-1, 0),
    ];
    let (c, r) = ((i % grid.cols) as isize, (i / grid.cols) as isize);
    AROUND.map(|(dc, dr)| {
        let (cc, rr) = (c + dc, r + dr);
        if cc < 0 || rr < 0 || cc as usize >= grid.cols || rr as usize >= grid.rows {
            true
        } else {
            grid.blocker[rr as usize * grid.cols + cc as usize]
        }
    })
}

/// Number of 8-connected pieces among the solid cells of a ring (paths may not use the centre).
fn ring_pieces(f: [bool; 8]) -> usize {
    let mut parent = [0usize, 1, 2, 3, 4, 5, 6, 7];
    fn find(p: &mut [usize; 8], mut x: usize) -> usize {
        while p[x] != x {
            x = p[x];
        }
        x
    }
    let mut join = |a: usize, b: usize| {
        if f[a] && f[b] {
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            parent[ra] = rb;
        }
    };
    for a in 0..8 {
        // Neighbours round the ring touch; so do two edge cells with a corner between them.
        join(a, (a + 1) % 8);
        if a % 2 == 1 {
            join(a, (a + 2) % 8);
        }
    }
    (0..8)
        .filter(|&a| f[a] && find(&mut parent, a) == a)
        .count()
}

/// Whether portal `i` can become a blocker without making a floating piece: it touches a
/// blocker or the frame.
pub fn can_fill(grid: &LayerGrid, i: usize) -> bool {
    ring(grid, i).iter().any(|&b| b)
}

/// Whether blocker `i` can become a portal without splitting its piece: the blockers (and
/// frame) around it stay connected among themselves. This is a local, sufficient test.
pub fn can_clear(grid: &LayerGrid, i: usize) -> bool {
    ring_pieces(ring(grid, i)) <= 1
}

/// Whether blocker `i` can become a portal without leaving a floating piece, decided exactly:
/// the local test first, and where it is unsure, a search from each blocker piece around `i`
/// for the frame that does not pass through `i`.
pub fn can_clear_exactly(grid: &LayerGrid, i: usize) -> bool {
    if can_clear(grid, i) {
        return true;
    }
    let (cols, rows) = (grid.cols, grid.rows);
    // Which search first met each cell (0: none). A cell met by an earlier search is joined to
    // the frame without `i`, because every earlier search succeeded.
    let mut met = vec![0u32; grid.blocker.len()];
    met[i] = u32::MAX;
    let mut stack = Vec::new();
    let mut search = 0;
    for start in neighbours(cols, rows, i) {
        if !grid.blocker[start] || met[start] != 0 {
            continue;
        }
        search += 1;
        stack.clear();
        stack.push(start);
        met[start] = search;
        let mut reached = false;
        'search: while let Some(v) = stack.pop() {
            if on_border(cols, rows, v) {
                reached = true;
                break;
            }
            for n in neighbours(cols, rows, v) {
                if !grid.blocker[n] || met[n] == search || met[n] == u32::MAX {
                    continue;
                }
                if met[n] != 0 {
                    reached = true;
                    break 'search;
                }
                met[n] = search;
                stack.push(n);
            }
        }
        if !reached {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows: &[&str]) -> LayerGrid {
        let cols = rows[0].len();
        let mut g = LayerGrid::open(cols, rows.len());
        for (r, line) in rows.iter().enumerate() {
            for (c, ch) in line.chars().enumerate() {
                g.set(c, r, ch == '#');
            }
        }
        g
    }

    #[test]
    fn diagonal_neighbours_connect() {
        let g = grid(&["#....", ".#...", "..#..", ".....", "....."]);
        let comps = components(&g);
        assert_eq!(comps.len(), 1);
        assert!(comps[0].touches_border);
        assert!(is_one_piece(&g));
    }

    #[test]
    fn an_island_floats() {
        let g = grid(&["#....", ".....", "..#..", ".....", "....#"]);
        assert_eq!(components(&g).len(), 3);
        assert_eq!(floating_pieces(&g), 1);
        assert!(!is_one_piece(&g));
    }

    #[test]
    fn empty_and_full_layers_are_one_piece() {
        assert!(is_one_piece(&LayerGrid::open(7, 5)));
        assert!(is_one_piece(&LayerGrid::solid(7, 5)));
        assert!(is_one_piece(&LayerGrid::solid(1, 1)));
    }

    #[test]
    fn local_flips_keep_one_piece() {
        // Random one-piece layers: every flip the local tests allow keeps them one piece.
        arbtest::arbtest(|u| {
            let cols = u.int_in_range(1..=9)?;
            let rows = u.int_in_range(1..=9)?;
            let mut g = LayerGrid::open(cols, rows);
            for b in g.blocker.iter_mut() {
                *b = u.arbitrary()?;
            }
            // Drop floating pieces to start from a valid layer.
            for c in components(&g) {
                if !c.touches_border {
                    c.cells.iter().for_each(|&i| g.blocker[i] = false);
                }
            }
            for i in 0..g.blocker.len() {
                let mut h = g.clone();
                h.flip(i);
                if g.blocker[i] && can_clear(&g, i) || !g.blocker[i] && can_fill(&g, i) {
                    assert!(is_one_piece(&h), "{g:?} flip {i}");
                }
                if g.blocker[i] {
                    assert_eq!(
                        can_clear_exactly(&g, i),
                        is_one_piece(&h),
                        "{g:?} clear {i}"
                    );
                }
            }
            Ok(())
        })
        .budget_ms(500);
    }

    #[test]
    fn a_bridge_cell_cannot_be_cleared() {
        let g = grid(&[
            ".......", ".......", ".......", "###....", ".......", ".......", ".......",
        ]);
        assert!(!can_clear(&g, 3 * 7 + 1));
        assert!(can_clear(&g, 3 * 7 + 2));
        assert!(can_fill(&g, 2 * 7 + 3));
        assert!(!can_fill(&g, 5 * 7 + 5));
        // Beyond the grid is the frame: a border cell can always be filled.
        assert!(can_fill(&g, 6));
    }

    #[test]
    fn neighbours_stay_inside() {
        assert_eq!(neighbours(3, 3, 4).count(), 8);
        assert_eq!(neighbours(3, 3, 0).collect::<Vec<_>>(), vec![1, 3, 4]);
        assert_eq!(neighbours(1, 1, 0).count(), 0);
    }
}
