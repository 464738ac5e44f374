//! `lego/body.ldr`: the body as an LDraw model, made from the plan's placed parts
//! ([`Plan::bricks`]): one type-1 line per part (colour, position, rotation, `NNNN.dat`), a
//! `0 STEP` after each course so a viewer shows the build course by course, everything black.
//!
//! LDraw units: 20 LDU per stud (8 mm), so 2.5 LDU per mm; −Y is up. The lamp's (x, y, z up)
//! becomes LDraw (X, Y, Z) = 2.5·(x, −z, y), a proper rotation, so the model is not mirrored. A
//! part's origin is the centre of its top face (below its studs), and its length runs along X.

use std::fmt::Write as _;

use super::parts::{self, LDRAW_BLACK};
use super::{PLATE, Plan};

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
        let top = b.bottom_mm + part.plates as f64 * PLATE;
        // Along y: a quarter turn about LDraw's Y axis puts the part's X along LDraw Z.
        let rot = if b.along_x {
            "1 0 0 0 1 0 0 0 1"
        } else {
            "0 0 1 0 1 0 -1 0 0"
        };
        let _ = writeln!(
            s,
            "1 {LDRAW_BLACK} {} {} {} {rot} {}.dat",
            ldu(b.center_mm[0]),
            ldu(-top),
            ldu(b.center_mm[1]),
            part.number
        );
    }
    s.push_str("0 STEP\n");
    s
}
