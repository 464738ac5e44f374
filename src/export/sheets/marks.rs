//! Page marks: crop and registration marks (clipped to the window), overlap ticks at the tile
//! seams, the 100 mm scale bars and the 10 mm square. Every number is rounded to 1 µm.

use super::{
    CROP_GAP, CROP_LEN, HAIR, Mark, REG_CROSS, REG_OFFSET, REG_RADII, SMALL_SIZE, THIN, q,
};

/// Centres of the four registration marks around a sheet's extent [x0, y0, x1, y1]
/// (installation mm): above, below, left, right.
pub(super) fn registration(union: [f64; 4]) -> [[f64; 2]; 4] {
    let centre_u = (union[0] + union[2]) / 2.0;
    let centre_v = (union[1] + union[3]) / 2.0;
    [
        [centre_u, union[3] + REG_OFFSET],
        [centre_u, union[1] - REG_OFFSET],
        [union[0] - REG_OFFSET, centre_v],
        [union[2] + REG_OFFSET, centre_v],
    ]
}

/// Crop marks at the corners of `trim` (none for a framed sheet, which is cut along its cut
/// outline) and the registration marks, in page mm through `to_page`; the writers clip them to
/// the window.
pub(super) fn clipped(
    trim: Option<[f64; 4]>,
    registration: &[[f64; 2]],
    to_page: impl Fn(f64, f64) -> [f64; 2],
) -> Vec<Mark> {
    let reach = CROP_GAP + CROP_LEN;
    let mut clipped = Vec::new();
    if let Some(trim) = trim {
        for [x, y] in [
            [trim[0], trim[1]],
            [trim[0], trim[3]],
            [trim[2], trim[1]],
            [trim[2], trim[3]],
        ] {
            let sx = if x == trim[0] { -1.0 } else { 1.0 };
            let sy = if y == trim[1] { -1.0 } else { 1.0 };
            clipped.push(Mark::Line {
                from: to_page(x + sx * CROP_GAP, y),
                to: to_page(x + sx * reach, y),
                width: THIN,
            });
            clipped.push(Mark::Line {
                from: to_page(x, y + sy * CROP_GAP),
                to: to_page(x, y + sy * reach),
                width: THIN,
            });
        }
    }
    for &[x, y] in registration {
        for r in REG_RADII {
            clipped.push(Mark::Circle {
                center: to_page(x, y),
                radius: r,
                width: HAIR,
            });
        }
        clipped.push(Mark::Line {
            from: to_page(x - REG_CROSS, y),
            to: to_page(x + REG_CROSS, y),
            width: HAIR,
        });
        clipped.push(Mark::Line {
            from: to_page(x, y - REG_CROSS),
            to: to_page(x, y + REG_CROSS),
            width: HAIR,
        });
    }

    clipped
}

/// Where a tile sits and what it shows, for its overlap ticks.
pub(super) struct Seams {
    /// Tile row and column, and the grid's rows and columns.
    pub tile: [usize; 2],
    pub tiles: [usize; 2],
    /// The tile's installation window [x0, y0, x1, y1].
    pub area: [f64; 4],
    pub overlap: f64,
    /// Installation → page offset (u = x + e, v = f − y).
    pub offset: [f64; 2],
    /// The page window [u0, v0, u1, v1].
    pub window: [f64; 4],
}

/// Overlap ticks just outside the window at both edges of every overlap band, at installation
/// coordinates shared by the two neighbouring tiles.
pub(super) fn overlap_ticks(marks: &mut Vec<Mark>, s: &Seams) {
    let [tr, tc] = s.tile;
    let [rows, cols] = s.tiles;
    let [x0, y0, x1, y1] = s.area;
    let (offset, window) = (s.offset, s.window);
    let overlap = s.overlap;
    let tick = |marks: &mut Vec<Mark>, from: [f64; 2], to: [f64; 2]| {
        marks.push(Mark::Line {
            from: [q(from[0]), q(from[1])],
            to: [q(to[0]), q(to[1])],
            width: THIN,
        })
    };
    let mut seams_x = Vec::new();
    if tc > 0 {
        seams_x.extend([x0, x0 + overlap]);
    }
    if tc + 1 < cols {
        seams_x.extend([x1 - overlap, x1]);
    }
    for sx in seams_x {
        let u = sx + offset[0];
        tick(marks, [u, window[1] - 0.5], [u, window[1] - 2.5]);
        tick(marks, [u, window[3] + 0.5], [u, window[3] + 2.5]);
    }
    let mut seams_y = Vec::new();
    if tr > 0 {
        seams_y.extend([y1, y1 - overlap]);
    }
    if tr + 1 < rows {
        seams_y.extend([y0 + overlap, y0]);
    }
    for sy in seams_y {
        let v = offset[1] - sy;
        tick(marks, [window[0] - 0.5, v], [window[0] - 2.5, v]);
        tick(marks, [window[2] + 0.5, v], [window[2] + 2.5, v]);
    }
}

/// End points of the scale bars and the square drawn by [`scale_bars`].
pub(super) struct Scale {
    /// Start of the horizontal bar (its 0 mm tick) and of the vertical one.
    pub bar: [f64; 2],
    pub ybar: [f64; 2],
    /// The 10 mm square [u0, v0, u1, v1].
    pub square: [f64; 4],
}

/// The 100 mm scale bars below and left of the window, with 1 mm ticks (longer every 5 and
/// 10 mm), and the 10 mm square with its caption.
pub(super) fn scale_bars(marks: &mut Vec<Mark>, window: [f64; 4], margin_mm: f64) -> Scale {
    let tick_len = |i: usize| {
        if i.is_multiple_of(10) {
            4.0
        } else if i.is_multiple_of(5) {
            2.5
        } else {
            1.5
        }
    };
    let bar_v = window[3] + 14.0;
    let bar_u = window[0];
    marks.push(Mark::Line {
        from: [q(bar_u), q(bar_v)],
        to: [q(bar_u + 100.0), q(bar_v)],
        width: THIN,
    });
    for i in 0..=100 {
        let u = q(bar_u + i as f64);
        marks.push(Mark::Line {
            from: [u, q(bar_v)],
            to: [u, q(bar_v - tick_len(i))],
            width: THIN,
        });
    }
    let ybar_u = margin_mm + 7.0;
    let ybar_v = window[1];
    marks.push(Mark::Line {
        from: [q(ybar_u), q(ybar_v)],
        to: [q(ybar_u), q(ybar_v + 100.0)],
        width: THIN,
    });
    for i in 0..=100 {
        let v = q(ybar_v + i as f64);
        marks.push(Mark::Line {
            from: [q(ybar_u), v],
            to: [q(ybar_u - tick_len(i)), v],
            width: THIN,
        });
    }
    let square = [bar_u + 108.0, bar_v - 10.0, bar_u + 118.0, bar_v];
    marks.push(Mark::Rect {
        at: [q(square[0]), q(square[1])],
        size: [10.0, 10.0],
        width: THIN,
    });
    marks.push(Mark::Text {
        at: [q(square[2] + 2.0), q(bar_v - 3.5)],
        size: SMALL_SIZE,
        text: "10 mm square".into(),
    });
    Scale {
        bar: [bar_u, bar_v],
        ybar: [ybar_u, ybar_v],
        square,
    }
}
