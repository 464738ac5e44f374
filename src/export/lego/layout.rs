//! Where every part of the body goes: the wall's courses brick by brick (runs split 1×4 first,
//! corners interlocking course by course, a gap of `tab_studs` in the middle of each side where
//! a layer's tabs pass, and a bridge brick over each gap in the course above), and the panel
//! mount. The mount is a ledge on each side on which the LED panel rests, LEDs down (see
//! [`choose_ledge`]), or, where no ledge can reach the panel's bare margin without stopping
//! light, two cross-beams of plates across the wall's top under which the panel is fixed. The
//! plan's parts list is the tally of these placements, so the LDraw model and the BrickLink
//! list (both made from it) cannot disagree.
//!
//! (Over 600 lines: the courses, their tab gaps and bridges, and the two panel mounts place
//! parts in one coordinate frame with shared helpers; splitting them would scatter that frame.)

use serde::Serialize;

use super::parts::{self, RUN_LENGTHS};
use super::{BRICK, Body, PLATE, STUD, STUD_HEIGHT};

/// Which way a part's studs point: up for the wall; for a plate or tile laid on edge, its stud
/// face; for a brick with studs on one side (upright), its side studs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Facing {
    #[serde(rename = "up")]
    Up,
    #[serde(rename = "+x")]
    PlusX,
    #[serde(rename = "-x")]
    MinusX,
    #[serde(rename = "+y")]
    PlusY,
    #[serde(rename = "-y")]
    MinusY,
}

impl Facing {
    /// The direction in the lamp's (x, y, z).
    pub fn vector(self) -> [f64; 3] {
        match self {
            Facing::Up => [0.0, 0.0, 1.0],
            Facing::PlusX => [1.0, 0.0, 0.0],
            Facing::MinusX => [-1.0, 0.0, 0.0],
            Facing::PlusY => [0.0, 1.0, 0.0],
            Facing::MinusY => [0.0, -1.0, 0.0],
        }
    }

    /// The horizontal facing along `axis` (0 = x, 1 = y) with `sign`.
    fn along(axis: usize, sign: f64) -> Facing {
        match (axis, sign > 0.0) {
            (0, true) => Facing::PlusX,
            (0, false) => Facing::MinusX,
            (_, true) => Facing::PlusY,
            (_, false) => Facing::MinusY,
        }
    }
}

/// One placed part, in the lamp's millimetres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Brick {
    /// The plan's part name (see [`parts::CATALOG`]).
    pub part: String,
    /// The wall course (1-based), or the course number after the wall's last for the mount.
    pub course: usize,
    /// Centre of the part's footprint (x, y).
    pub center_mm: [f64; 2],
    /// Bottom of the part's box.
    pub bottom_mm: f64,
    /// The part's length runs along x (else along y).
    pub along_x: bool,
    /// Where its studs point ([`Facing`]); a part not `up` other than a side-stud brick is laid
    /// on edge: its length along `along_x`, its width upright, its thickness along `studs`.
    pub studs: Facing,
}

impl Brick {
    fn kind(&self) -> &'static parts::PartKind {
        parts::by_name(&self.part).expect("the plan places standard parts")
    }

    /// Laid on edge (a plate or tile whose studs point sideways).
    pub fn on_edge(&self) -> bool {
        self.studs != Facing::Up && self.kind().kind != "snot"
    }

    /// The part's box (min and max corner, mm), its studs left out.
    pub fn bounds_mm(&self) -> [[f64; 3]; 2] {
        let p = self.kind();
        let len = p.studs[1] as f64 * STUD;
        let wid = p.studs[0] as f64 * STUD;
        let thick = p.plates as f64 * PLATE;
        let (dx, dy, dz) = if !self.on_edge() {
            if self.along_x {
                (len, wid, thick)
            } else {
                (wid, len, thick)
            }
        } else if matches!(self.studs, Facing::PlusX | Facing::MinusX) {
            (thick, len, wid)
        } else {
            (len, thick, wid)
        };
        let [cx, cy] = self.center_mm;
        [
            [cx - dx / 2.0, cy - dy / 2.0, self.bottom_mm],
            [cx + dx / 2.0, cy + dy / 2.0, self.bottom_mm + dz],
        ]
    }

    /// The box grown by a stud's height on every face that carries studs, covered or not: all
    /// the room the part can take from light.
    pub fn reach_mm(&self) -> [[f64; 3]; 2] {
        let [mut lo, mut hi] = self.bounds_mm();
        let p = self.kind();
        if p.kind == "tile" {
            return [lo, hi];
        }
        let mut grow = |f: Facing| {
            let v = f.vector();
            for a in 0..3 {
                if v[a] > 0.0 {
                    hi[a] += STUD_HEIGHT;
                } else if v[a] < 0.0 {
                    lo[a] -= STUD_HEIGHT;
                }
            }
        };
        if self.on_edge() {
            grow(self.studs);
        } else {
            grow(Facing::Up);
            if p.kind == "snot" {
                grow(self.studs);
            }
        }
        [lo, hi]
    }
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
    let ([cx, cy], [hx, hy]) = (body.center_mm(), body.half_mm());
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
    /// The panel ledge's course: on each side a 2-wide plate over the wall and one stud inside
    /// it, spanning `x` (mm) on the ±y sides and `y` on the ±x sides.
    Ledge {
        x: [f64; 2],
        y: [f64; 2],
    },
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
        let mut ledge_at = None;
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
            Middle::Ledge { x, y } => {
                let r = if side.along_x { x } else { y };
                let s = ((r[0] - side.start_mm) / STUD).round() as usize;
                let n = ((r[1] - r[0]) / STUD).round() as usize;
                runs.push((0, s, false));
                runs.push((s + n, len - s - n, false));
                ledge_at = Some((s, n));
            }
        }
        if let Some((s, n)) = ledge_at {
            let part =
                parts::find("plate", 2, n).expect("ledge lengths are standard 2-wide plates");
            let mid = side.start_mm + (s as f64 + n as f64 / 2.0) * STUD;
            let c = if side.along_x {
                body.center_um[1]
            } else {
                body.center_um[0]
            } as f64
                / 1000.0;
            // Half a stud towards the inside: over the wall and one stud in.
            let across = side.line_mm + (c - side.line_mm).signum() * STUD / 2.0;
            out.push(Brick {
                part: part.name.to_string(),
                course: number,
                center_mm: if side.along_x {
                    [mid, across]
                } else {
                    [across, mid]
                },
                bottom_mm: bottom,
                along_x: side.along_x,
                studs: Facing::Up,
            });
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
                    studs: Facing::Up,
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
/// How far an LED's face stands below the board (a 5050 package is 1.6 mm tall).
pub const LED_HEIGHT_MM: f64 = 1.6;
/// The LED package's side (mm): a WS2812B is a 5 × 5 mm 5050 package.
pub const LED_PACKAGE_MM: f64 = 5.0;
/// The least width of bare board that must rest on a ledge (mm).
pub const MIN_REST_MM: f64 = 1.0;
/// The least gap between a ledge and the nearest LED package (mm): placing the panel.
pub const MIN_LED_GAP_MM: f64 = 0.5;

/// The LED panel as the mount sees it: its board, the box round its LED packages, the height
/// of the LED faces, and the screen the light must reach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Panel {
    /// The board (x0, y0, x1, y1), mm.
    pub board: [f64; 4],
    /// The LED packages' bounding box (x0, y0, x1, y1).
    pub leds: [f64; 4],
    pub led_z: f64,
    /// The screen (x0, y0, x1, y1) at z = 0.
    pub screen: [f64; 4],
}

impl Panel {
    /// The panel of a scene lit by a grid of lights (None for point lights).
    pub fn of(scene: &crate::scene::Scene) -> Option<Panel> {
        let crate::scene::Lights::Grid(g) = &scene.lights else {
            return None;
        };
        let h = LED_PACKAGE_MM / 2.0;
        let mut leds = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for l in scene.light_positions() {
            leds = [
                leds[0].min(l[0] - h),
                leds[1].min(l[1] - h),
                leds[2].max(l[0] + h),
                leds[3].max(l[1] + h),
            ];
        }
        let s = &scene.screen;
        Some(Panel {
            board: [
                g.center[0] - g.size[0] / 2.0,
                g.center[1] - g.size[1] / 2.0,
                g.center[0] + g.size[0] / 2.0,
                g.center[1] + g.size[1] / 2.0,
            ],
            leds,
            led_z: g.z,
            screen: [
                s.center[0] - s.size[0] / 2.0,
                s.center[1] - s.size[1] / 2.0,
                s.center[0] + s.size[0] / 2.0,
                s.center[1] + s.size[1] / 2.0,
            ],
        })
    }

    /// The board's underside, where it rests.
    pub fn rest_z(&self) -> f64 {
        self.led_z + LED_HEIGHT_MM
    }
}

/// Whether the box `lo`–`hi` meets the solid swept by light from the rectangle `top` at height
/// `top_z` to the rectangle `bottom` at z = 0: the convex hull of the two, every segment from a
/// point of one to a point of the other. A horizontal slice of it at `t = (top_z − z) / top_z`
/// is the rectangle `top + t·(bottom − top)`, so each overlap condition is linear in `t` and the
/// test is exact: the box meets the hull iff one `t` satisfies all of them. Touching is not
/// meeting.
pub fn meets_light(
    top: [f64; 4],
    top_z: f64,
    bottom: [f64; 4],
    lo: [f64; 3],
    hi: [f64; 3],
) -> bool {
    // t range of the box's height within [0, top_z].
    let mut t0 = ((top_z - hi[2]) / top_z).max(0.0);
    let mut t1 = ((top_z - lo[2]) / top_z).min(1.0);
    if t0 >= t1 {
        return false;
    }
    let eps = 1e-9;
    // a + b·t > eps on [t0, t1]: narrow the interval.
    let mut keep = |a: f64, b: f64| {
        if b.abs() < 1e-15 {
            if a <= eps {
                t1 = t0 - 1.0;
            }
        } else {
            let r = (eps - a) / b;
            if b > 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    };
    for a in 0..2 {
        // Slice low edge below the box's high edge, slice high edge above its low edge.
        let (l0, l1) = (top[a], bottom[a]);
        let (h0, h1) = (top[a + 2], bottom[a + 2]);
        keep(hi[a] - l0, -(l1 - l0));
        keep(h0 - lo[a], h1 - h0);
    }
    t0 < t1
}

/// The ledge chosen for a panel ([`choose_ledge`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Ledge {
    /// Plates from the base to the ledge course (a plate course of the wall).
    pub course_plate: usize,
    /// The span of the ledges along x (on the ±y sides) and along y (on the ±x sides), mm.
    pub x: [f64; 2],
    pub y: [f64; 2],
    /// Parts laid on edge on each side stud: `on_edge − 1` 2×4 plates, then a 1×4 tile.
    pub on_edge: usize,
    /// The tile hangs on the upper row of the 2×4 plates (its top 8 mm higher).
    pub upper: bool,
    /// Bottom of the side-stud bricks.
    pub snot_bottom_mm: f64,
    /// How far the ledge reaches in from the wall's inner face.
    pub reach_mm: f64,
}

/// The slots (as a stud range along one inner side from `lo`, `n` studs long) a ledge reaching
/// `reach` in may use without meeting the ledges of the two sides beside it: a multiple of 4
/// studs (one side-stud brick each), at most 16 (the longest 2-wide plate), centred.
fn ledge_span(lo: f64, n: usize, reach: f64) -> Option<[f64; 2]> {
    let first = (reach / STUD - 1e-9).ceil() as usize;
    let last = ((n as f64 * STUD - reach) / STUD + 1e-9).floor() as usize;
    let free = last.checked_sub(first)?;
    let len = (free / 4 * 4).min(16);
    if len < 4 {
        return None;
    }
    let start = first + (free - len) / 2;
    Some([lo + start as f64 * STUD, lo + (start + len) as f64 * STUD])
}

/// Place the ledge's parts on the four sides (the ledge course's plates are the wall's).
fn ledge_parts(body: &Body, l: &Ledge, number: usize, out: &mut Vec<Brick>) {
    let (c, h) = (body.center_mm(), body.half_mm());
    let snot = parts::find("snot", 1, 4).expect("the side-stud brick is standard");
    let plate = parts::find("plate", 2, 4).expect("2×4 plates are standard");
    let tile = parts::find("tile", 1, 4).expect("1×4 tiles are standard");
    for axis in 0..2 {
        for sign in [-1.0, 1.0] {
            let wall = c[axis] + sign * h[axis];
            let inward = Facing::along(axis, -sign);
            let span = if axis == 0 { l.y } else { l.x };
            let units = ((span[1] - span[0]) / (4.0 * STUD)).round() as usize;
            for u in 0..units {
                let along = span[0] + (4 * u + 2) as f64 * STUD;
                let at = |across: f64| {
                    if axis == 0 {
                        [across, along]
                    } else {
                        [along, across]
                    }
                };
                let mut put = |name: &str, across: f64, bottom: f64| {
                    out.push(Brick {
                        part: name.to_string(),
                        course: number,
                        center_mm: at(across),
                        bottom_mm: bottom,
                        along_x: axis == 1,
                        studs: inward,
                    });
                };
                put(snot.name, wall - sign * STUD / 2.0, l.snot_bottom_mm);
                // A side stud's centre is 4 mm below the brick's top, so a part on edge on it
                // spans from 1.6 mm above the brick's bottom (a stud row is 8 mm).
                let low = l.snot_bottom_mm + (BRICK - STUD);
                for k in 0..l.on_edge {
                    let across = wall - sign * (STUD + (k as f64 + 0.5) * PLATE);
                    if k + 1 < l.on_edge {
                        put(plate.name, across, low);
                    } else {
                        put(tile.name, across, low + if l.upper { STUD } else { 0.0 });
                    }
                }
            }
        }
    }
}

/// The ledge on which `panel` rests, if one fits: on each side of the wall a 2-wide plate
/// course reaching one stud in, bricks with studs on one side on its inner row, and on their
/// side studs plates laid on edge (3.2 mm each) ending in a tile whose top edge carries the
/// board's bare margin. Horizontally the ledge ends `8 + 3.2·k` mm in from the wall (LEGO's own
/// 8 mm grid could only reach the board's edge, never its 2.5 mm margin); vertically its top is
/// a plate multiple (tile on the side studs' row) or 1.6 mm above one (tile on the upper row of
/// 2×4 plates), which must be the board's underside. The smallest `k` is taken for which, on
/// every side, at least [`MIN_REST_MM`] of board rests on the tile, the tile stays
/// [`MIN_LED_GAP_MM`] clear of the LEDs, and no part ([`Brick::reach_mm`], studs included)
/// meets the light from the LED packages to the screen ([`meets_light`]). `lowest` is the
/// lowest plate the ledge course may take (above every layer's course and bridge), `top` the
/// wall's top in plates.
pub fn choose_ledge(body: &Body, panel: &Panel, lowest: usize, top: usize) -> Option<Ledge> {
    let (c, h) = (body.center_mm(), body.half_mm());
    let rest = panel.rest_z() / PLATE;
    let frac = rest - rest.floor();
    // On a plate multiple (tile on the side-stud row) or half one above (upper row).
    let row = if (frac - 0.5).abs() > 0.5 - 1e-6 {
        Some(false)
    } else if (frac - 0.5).abs() < 1e-6 {
        Some(true)
    } else {
        None
    }?;
    for k in 1..=4usize {
        if row && k < 2 {
            continue;
        }
        let reach = STUD + k as f64 * PLATE;
        let fits = (0..2).all(|a| {
            let inner_lo = c[a] - h[a] + reach;
            let inner_hi = c[a] + h[a] - reach;
            let rests = panel.board[a + 2] - inner_hi >= MIN_REST_MM
                && inner_lo - panel.board[a] >= MIN_REST_MM;
            let clear = inner_hi - panel.leds[a + 2] >= MIN_LED_GAP_MM
                && panel.leds[a] - inner_lo >= MIN_LED_GAP_MM;
            // With the tile low, the 2×4 plates rise beside the board: they must clear it.
            let lip = row
                || k == 1
                || (c[a] + h[a] - STUD - (k - 1) as f64 * PLATE >= panel.board[a + 2]
                    && panel.board[a] >= c[a] - h[a] + STUD + (k - 1) as f64 * PLATE);
            rests && clear && lip
        });
        if !fits {
            continue;
        }
        let snot_bottom = panel.rest_z() - BRICK - if row { STUD } else { 0.0 };
        let snot_plate = (snot_bottom / PLATE).round() as usize;
        if snot_plate < lowest + 1 || snot_plate + 3 > top {
            continue;
        }
        let studs = |a: usize| (2.0 * h[a] / STUD).round() as usize;
        let (Some(x), Some(y)) = (
            ledge_span(c[0] - h[0], studs(0), reach),
            ledge_span(c[1] - h[1], studs(1), reach),
        ) else {
            continue;
        };
        let ledge = Ledge {
            course_plate: snot_plate - 1,
            x,
            y,
            on_edge: k,
            upper: row,
            snot_bottom_mm: (snot_plate * 32) as f64 / 10.0,
            reach_mm: reach,
        };
        let mut trial = Vec::new();
        ledge_parts(body, &ledge, 0, &mut trial);
        let dark = trial.iter().all(|b| {
            let [lo, hi] = b.reach_mm();
            !meets_light(panel.leds, panel.led_z, panel.screen, lo, hi)
        });
        if dark {
            return Some(ledge);
        }
    }
    None
}

/// The panel mount.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mount {
    /// `ledge` (the panel rests on it) or `cross-beams` (it is fixed under them).
    pub kind: &'static str,
    /// Centre line of each beam (y, mm); the beams run along x across the whole wall. Empty for
    /// a ledge.
    pub beam_y_mm: Vec<f64>,
    /// Bottom of the mount: the wall's top under beams, the ledge course's bottom.
    pub bottom_mm: f64,
    /// Top of the lamp: the beams' top, or the wall's top above a ledge.
    pub top_mm: f64,
    /// Where the board's underside rests (a ledge only): the LED faces are 1.6 mm below.
    pub rest_z_mm: Option<f64>,
    /// What to put between the panel's back and the beams so its LEDs are at the lights' height
    /// (0 on a ledge).
    pub spacer_mm: f64,
    pub how: String,
}

/// The ledge's parts and its [`Mount`]; `number` is the course number the mount's parts take.
pub fn ledge(
    body: &Body,
    l: &Ledge,
    panel: &Panel,
    number: usize,
    wall_top: f64,
    out: &mut Vec<Brick>,
) -> Mount {
    ledge_parts(body, l, number, out);
    // The least rest and LED gap over the four sides.
    let (mut rest, mut gap) = (f64::INFINITY, f64::INFINITY);
    for a in 0..2 {
        let c = body.center_um[a] as f64 / 1000.0;
        let inner = body.half_um[a] as f64 / 1000.0 - l.reach_mm;
        rest = rest
            .min(panel.board[a + 2] - (c + inner))
            .min((c - inner) - panel.board[a]);
        gap = gap
            .min(c + inner - panel.leds[a + 2])
            .min(panel.leds[a] - (c - inner));
    }
    let studs = ((l.y[1] - l.y[0]) / STUD).round() as usize;
    let plates = l.on_edge - 1;
    let stack = if plates == 0 {
        "a 1×4 tile".to_string()
    } else {
        let n = ["one", "two", "three"]
            .get(plates - 1)
            .copied()
            .unwrap_or("four");
        format!(
            "{n} 2×4 plate{} and a 1×4 tile (on the {} stud row)",
            if plates == 1 { "" } else { "s" },
            if l.upper { "upper" } else { "lower" }
        )
    };
    Mount {
        kind: "ledge",
        beam_y_mm: Vec::new(),
        bottom_mm: l.course_plate as f64 * PLATE,
        top_mm: wall_top,
        rest_z_mm: Some((panel.rest_z() * 1000.0).round() / 1000.0),
        spacer_mm: 0.0,
        how: format!(
            "the panel rests LEDs down on a ledge on each side, {studs} studs long: the wall's course at {:.1} mm has a 2-wide plate there reaching a stud inside the wall, on its inner row stand bricks with 4 studs on one side (30414) facing in, and on their side studs, laid on edge, {stack}; the tiles' top edges, at z = {:.1} mm, end {:.1} mm in from the wall, so {rest:.1} mm of the board's bare margin rests on them and its LEDs stay {gap:.1} mm clear of them, with the LED faces at z = {:.1} mm; centre the panel: it can move {gap:.1} mm each way before its outer LEDs touch the tiles, which keeps at least {:.1} mm of board on every ledge; no part of the ledge is in the light from any LED to the screen",
            l.course_plate as f64 * PLATE,
            panel.rest_z(),
            l.reach_mm,
            panel.led_z,
            rest - gap,
        ),
    }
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
pub fn beams(
    body: &Body,
    number: usize,
    panel_mm: [f64; 2],
    bottom: f64,
    led_z: f64,
    out: &mut Vec<Brick>,
) -> Mount {
    let [sx, _] = body.outer_studs();
    let ([cx, cy], [hx, hy]) = (body.center_mm(), body.half_mm());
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
                    studs: Facing::Up,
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
        rest_z_mm: None,
        spacer_mm: spacer,
        how: format!(
            "lay the two beams across the wall's top (their ends on the studs of the ±x walls), then fix the panel's back under them, LEDs down, centred, with {spacer:.1} mm of spacer (foam tape) between panel and beams, so the LED faces are at z = {led_z:.1} mm; no ledge of standard parts reaches this panel's bare margin without covering LEDs or stopping light"
        ),
    }
}
