//! Where every part of the body goes: the wall's courses brick by brick (runs split 1×4 first,
//! corners interlocking course by course, a gap of `tab_studs` in the middle of each side where
//! a layer's tabs pass, and a bridge brick over each gap in the course above), and the panel
//! mount: two cross-beams of two staggered layers of 2-wide plates across the wall's top, under
//! which the LED panel is fixed LEDs down. The plan's parts list is the tally of these
//! placements, so the LDraw model and the BrickLink list (both made from it) cannot disagree.

use serde::Serialize;

use super::parts::{self, RUN_LENGTHS};
use super::{Body, PLATE, STUD};

/// One placed part, in the lamp's millimetres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Brick {
    /// The plan's part name (see [`parts::CATALOG`]).
    pub part: String,
    /// The wall course (1-based), or the course number after the wall's last for the mount.
    pub course: usize,
    /// Centre of the part's footprint (x, y).
    pub center_mm: [f64; 2],
    /// Bottom of the part (its studs stand above `bottom + height`).
    pub bottom_mm: f64,
    /// The part's length runs along x (else along y).
    pub along_x: bool,
}

/// One straight side of a course: its centre line, where its first stud starts, its length.
#[derive(Debug, Clone, Copy)]
struct Side {
    along_x: bool,
    /// The centre line's other coordinate (y for a side along x).
    line_mm: f64,
    /// Where the side's first stud begins along its direction.
    start_mm: f64,
    len: usize,
}

/// The four sides of a course. Even courses run the ±y sides (along x) the full length and fit
/// the ±x sides between them; odd courses the other way, so corners interlock.
fn sides(body: &Body, even: bool) -> [Side; 4] {
    let [sx, sy] = body.outer_studs();
    let (cx, cy) = (
        body.center_um[0] as f64 / 1000.0,
        body.center_um[1] as f64 / 1000.0,
    );
    let (hx, hy) = (
        body.half_um[0] as f64 / 1000.0,
        body.half_um[1] as f64 / 1000.0,
    );
    let h = STUD / 2.0;
    let along_x = |y: f64, full: bool| Side {
        along_x: true,
        line_mm: y,
        start_mm: if full { cx - hx - STUD } else { cx - hx },
        len: if full { sx } else { sx - 2 },
    };
    let along_y = |x: f64, full: bool| Side {
        along_x: false,
        line_mm: x,
        start_mm: if full { cy - hy - STUD } else { cy - hy },
        len: if full { sy } else { sy - 2 },
    };
    if even {
        [
            along_x(cy - hy - h, true),
            along_x(cy + hy + h, true),
            along_y(cx - hx - h, false),
            along_y(cx + hx + h, false),
        ]
    } else {
        [
            along_y(cx - hx - h, true),
            along_y(cx + hx + h, true),
            along_x(cy - hy - h, false),
            along_x(cy + hy + h, false),
        ]
    }
}

/// The shortest standard 1-wide part of `kind` at least `n` studs long.
fn bridge_length(kind: &str, n: usize) -> Option<usize> {
    (n..=8).find(|&l| parts::find(kind, 1, l).is_some())
}

/// How a course treats the middle of each side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Middle {
    Plain,
    /// A gap this many studs wide for a layer's tabs.
    Gap(usize),
    /// A bridge over the gap of this many studs in the course below.
    Bridge(usize),
}

/// Place the parts of one course: `(part name, start index, length)` per run on each side.
fn place(
    body: &Body,
    number: usize,
    even: bool,
    kind: &str,
    bottom: f64,
    middle: Middle,
    out: &mut Vec<Brick>,
) -> bool {
    let mut bridged = true;
    for side in sides(body, even) {
        let len = side.len;
        // Runs as (start, length); the bridge is one part.
        let mut runs: Vec<(usize, usize, bool)> = Vec::new();
        match middle {
            Middle::Plain => runs.push((0, len, false)),
            Middle::Gap(g) => {
                let rest = len.saturating_sub(g);
                runs.push((0, rest / 2, false));
                runs.push((rest / 2 + g.min(len), rest - rest / 2, false));
            }
            Middle::Bridge(g) => {
                let rest = len.saturating_sub(g);
                match bridge_length(kind, g + 2) {
                    Some(b) if (b - g) / 2 <= rest / 2 && rest / 2 - (b - g) / 2 + b <= len => {
                        let s = rest / 2 - (b - g) / 2;
                        runs.push((0, s, false));
                        runs.push((s, b, true));
                        runs.push((s + b, len - s - b, false));
                    }
                    _ => {
                        bridged = false;
                        runs.push((0, len, false));
                    }
                }
            }
        }
        for (start, n, whole) in runs {
            let mut pieces = Vec::new();
            if whole {
                pieces.push(n);
            } else {
                let mut rest = n;
                for l in RUN_LENGTHS {
                    while rest >= l {
                        pieces.push(l);
                        rest -= l;
                    }
                }
            }
            let mut at = start;
            for l in pieces {
                let part = parts::find(kind, 1, l).expect("1-wide runs use standard parts");
                let mid = side.start_mm + (at as f64 + l as f64 / 2.0) * STUD;
                out.push(Brick {
                    part: part.name.to_string(),
                    course: number,
                    center_mm: if side.along_x {
                        [mid, side.line_mm]
                    } else {
                        [side.line_mm, mid]
                    },
                    bottom_mm: bottom,
                    along_x: side.along_x,
                });
                at += l;
            }
        }
    }
    bridged
}

/// Place one wall course; returns false if a bridge was asked for and no standard part spans
/// the gap.
pub fn course(
    body: &Body,
    number: usize,
    kind: &str,
    bottom_mm: f64,
    middle: Middle,
    out: &mut Vec<Brick>,
) -> bool {
    place(body, number, number % 2 == 1, kind, bottom_mm, middle, out)
}

/// How thick the LED panel is from its LED faces to its back (mm): a flexible 16×16 WS2812B
/// panel is a 0.3 mm circuit board with 1.6 mm 5050 LEDs on it. Measure yours.
pub const PANEL_THICKNESS_MM: f64 = 2.0;

/// The panel mount: two beams across the top of the wall.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mount {
    pub kind: &'static str,
    /// Centre line of each beam (y, mm); the beams run along x across the whole wall.
    pub beam_y_mm: Vec<f64>,
    /// Bottom of the beams = the wall's top; the panel's back is fixed under them.
    pub bottom_mm: f64,
    pub top_mm: f64,
    /// What to put between the panel's back and the beams so its LEDs are at the lights' height.
    pub spacer_mm: f64,
    pub how: String,
}

/// Split `n` studs into 2-wide plate lengths, longest first, never leaving 1.
fn plate_run(n: usize) -> Vec<usize> {
    let lengths = [16usize, 12, 10, 8, 6, 4, 3, 2];
    let mut rest = n;
    let mut out = Vec::new();
    while rest > 0 {
        let l = lengths
            .iter()
            .copied()
            .find(|&l| l <= rest && rest - l != 1)
            .unwrap_or(rest);
        out.push(l);
        rest -= l;
    }
    out
}

/// The two beams over a panel `panel_mm` wide: each is two layers of 2×N plates across the
/// full outer width of the wall (its ends on the ±x walls' studs), the second layer's joints
/// offset from the first's; each beam halfway between the panel's centre and its ±y edge, on
/// the wall's stud rows. `bottom` is the wall's top.
pub fn mount(
    body: &Body,
    number: usize,
    panel_mm: [f64; 2],
    bottom: f64,
    led_z: f64,
    out: &mut Vec<Brick>,
) -> Mount {
    let [sx, _] = body.outer_studs();
    let cx = body.center_um[0] as f64 / 1000.0;
    let cy = body.center_um[1] as f64 / 1000.0;
    let hx = body.half_um[0] as f64 / 1000.0;
    let hy = body.half_um[1] as f64 / 1000.0;
    // 2-wide beam centres lie on a stud boundary of the ±x walls (cy − hy + 8j).
    let want = panel_mm[1] / 4.0;
    let j = ((want + hy) / STUD).round();
    let off = (j * STUD - hy).max(STUD);
    let ys = vec![cy - off, cy + off];
    let first = plate_run(sx);
    let mut second = first.clone();
    second.reverse();
    for &y in &ys {
        for (layer, run) in [&first, &second].into_iter().enumerate() {
            let mut at = 0usize;
            for &l in run {
                let part = parts::find("plate", 2, l).expect("2-wide plate lengths are standard");
                out.push(Brick {
                    part: part.name.to_string(),
                    course: number,
                    center_mm: [cx - hx - STUD + (at as f64 + l as f64 / 2.0) * STUD, y],
                    bottom_mm: bottom + layer as f64 * PLATE,
                    along_x: true,
                });
                at += l;
            }
        }
    }
    let spacer = ((bottom - PANEL_THICKNESS_MM - led_z) * 1000.0).round() / 1000.0;
    Mount {
        kind: "cross-beams",
        beam_y_mm: ys,
        bottom_mm: bottom,
        top_mm: ((bottom + 2.0 * PLATE) * 1000.0).round() / 1000.0,
        spacer_mm: spacer,
        how: format!(
            "lay the two beams across the wall's top (their ends on the studs of the ±x walls), then fix the panel's back under them, LEDs down, centred, with {spacer:.1} mm of spacer (foam tape) between panel and beams, so the LED faces are at z = {led_z:.1} mm; the LEDs reach within 2.5 mm of the panel's edge, so no stud-grid ledge can hold it from below without covering LEDs"
        ),
    }
}
