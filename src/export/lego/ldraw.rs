//! `lego/body.ldr`: the body as an LDraw model, made from the plan's placed parts
//! ([`Plan::bricks`]): one type-1 line per part (colour, position, rotation, `NNNN.dat`), a
//! `0 STEP` after each course so a viewer shows the build course by course, everything black.
//!
//! LDraw units: 20 LDU per stud (8 mm), so 2.5 LDU per mm; −Y is up. The lamp's (x, y, z up)
//! becomes LDraw (X, Y, Z) = 2.5·(x, −z, y), a proper rotation, so the model is not mirrored. A
//! part's origin is the centre of its top face (below its studs), and its length runs along X;
//! the panel ledge's plates and tiles lie on edge and its side-stud bricks face the inside, so
//! each line's matrix is built from where the part's axes go.

use std::fmt::Write as _;

use super::Plan;
use super::layout::Brick;
use super::parts::{self, LDRAW_BLACK};

/// LDraw units per millimetre.
pub const LDU_PER_MM: f64 = 2.5;

fn ldu(mm: f64) -> String {
    // Positions are whole or half LDU (half studs are 10 LDU, plates 8): one decimal is exact.
    let v = (mm * LDU_PER_MM * 10.0).round() / 10.0;
    let s = format!("{v:.1}");
    let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    if s == "-0" { "0".into() } else { s }
}

/// The LDraw text of the plan's body.
pub fn body_ldr(plan: &Plan) -> String {
    let mut s = String::new();
    s.push_str("0 softshadow LEGO lamp body\n");
    s.push_str("0 Name: body.ldr\n");
    s.push_str("0 Author: softshadow\n");
    let _ = writeln!(
        s,
        "0 // wall {:.0} x {:.0} mm outside, {} courses, top at {:.1} mm; one STEP per course, then the panel mount",
        plan.body_outer_mm[0],
        plan.body_outer_mm[1],
        plan.courses.len(),
        plan.wall_top_mm
    );
    let mut course = None;
    for b in &plan.bricks {
        if course.is_some_and(|c| c != b.course) {
            s.push_str("0 STEP\n");
        }
        course = Some(b.course);
        let part = parts::by_name(&b.part).expect("the plan places standard parts");
        let (origin, rot) = placement(b);
        let _ = writeln!(
            s,
            "1 {LDRAW_BLACK} {} {} {} {} {}.dat",
            ldu(origin[0]),
            ldu(-origin[2]),
            ldu(origin[1]),
            rot.map(|v| v.to_string()).join(" "),
            part.number
        );
    }
    s.push_str("0 STEP\n");
    s
}

/// A lamp direction (x, y, z) in LDraw axes (X, Y, Z) = (x, −z, y).
fn to_ldraw(v: [f64; 3]) -> [i32; 3] {
    [v[0] as i32, -v[2] as i32, v[1] as i32]
}

fn cross(a: [i32; 3], b: [i32; 3]) -> [i32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// A part's origin (lamp mm: the centre of the face its studs stand on; for an upright part its
/// top) and its rotation matrix, row by row, whose columns are where the part's own X (its
/// length), Y (down, away from its studs) and Z go. Z = X × Y keeps it a rotation.
fn placement(b: &Brick) -> ([f64; 3], [i32; 9]) {
    let [lo, hi] = b.bounds_mm();
    let mid = [
        (lo[0] + hi[0]) / 2.0,
        (lo[1] + hi[1]) / 2.0,
        (lo[2] + hi[2]) / 2.0,
    ];
    let length = to_ldraw(if b.along_x {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    });
    let (origin, cols) = if b.on_edge() {
        let f = b.studs.vector();
        let mut o = mid;
        for a in 0..3 {
            if f[a] > 0.0 {
                o[a] = hi[a];
            } else if f[a] < 0.0 {
                o[a] = lo[a];
            }
        }
        let y = to_ldraw([-f[0], -f[1], -f[2]]);
        (o, [length, y, cross(length, y)])
    } else {
        let o = [mid[0], mid[1], hi[2]];
        let y = [0, 1, 0];
        if parts::by_name(&b.part).is_some_and(|p| p.kind == "snot") {
            // Its side studs are on its own −Z face: −Z goes where they point.
            let f = b.studs.vector();
            let z = to_ldraw([-f[0], -f[1], -f[2]]);
            (o, [cross(y, z), y, z])
        } else if b.along_x {
            (o, [[1, 0, 0], y, [0, 0, 1]])
        } else {
            // A quarter turn about LDraw's Y axis puts the part's X along LDraw Z.
            (o, [[0, 0, -1], y, [1, 0, 0]])
        }
    };
    let m = [
        cols[0][0], cols[1][0], cols[2][0], cols[0][1], cols[1][1], cols[2][1], cols[0][2],
        cols[1][2], cols[2][2],
    ];
    (origin, m)
}
