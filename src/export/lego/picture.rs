//! A picture of the body for the report: the plan's placed parts drawn as boxes in an
//! isometric view (from the +x, +y corner, above), back to front so nearer faces cover farther
//! ones, with the printed layers as thin slabs at their heights and the panel on its mount.
//! The front quarter of the wall is left out (a cut-away) so the layers and tabs show. Pure: a
//! plan gives the same SVG text.

use std::fmt::Write as _;

use super::Plan;
use super::layout::{Brick, PANEL_THICKNESS_MM};
use crate::scene::Scene;

/// Isometric projection of (x, y, z) mm onto the page (y down on the page).
fn iso(p: [f64; 3]) -> [f64; 2] {
    let c = std::f64::consts::FRAC_PI_6.cos();
    let s = std::f64::consts::FRAC_PI_6.sin();
    [(p[0] - p[1]) * c, (p[0] + p[1]) * s - p[2]]
}

/// A box: min and max corners, fill colour of its top, and a darker side shade.
struct Cuboid {
    lo: [f64; 3],
    hi: [f64; 3],
    top: &'static str,
    side: &'static str,
    front: &'static str,
}

fn brick_box(b: &Brick) -> Cuboid {
    let [lo, hi] = b.bounds_mm();
    // Each part a hair smaller, so joints show.
    let e = 0.3;
    Cuboid {
        lo: [lo[0] + e, lo[1] + e, lo[2]],
        hi: [hi[0] - e, hi[1] - e, hi[2] - e],
        top: "#3a3a3a",
        side: "#1c1c1c",
        front: "#262626",
    }
}

/// The SVG of the body, `width` CSS pixels wide.
pub fn body_svg(plan: &Plan, scene: &Scene, width: f64) -> String {
    let [cx, cy] = plan.body_center_mm;
    let mut boxes: Vec<Cuboid> = plan
        .bricks
        .iter()
        // Cut away the two walls nearest the viewer (+x and +y) above the first course, so the
        // inside shows.
        .filter(|b| {
            let wall = b.bottom_mm < plan.wall_top_mm;
            let near = b.center_mm[0] > cx + plan.body_inner_mm[0] / 2.0
                || b.center_mm[1] > cy + plan.body_inner_mm[1] / 2.0;
            !(wall && near && b.bottom_mm > 0.0)
        })
        .map(brick_box)
        .collect();
    let half = [
        plan.body_inner_mm[0] / 2.0 - 0.15,
        plan.body_inner_mm[1] / 2.0 - 0.15,
    ];
    for l in &scene.layers {
        boxes.push(Cuboid {
            lo: [cx - half[0], cy - half[1], l.z],
            hi: [cx + half[0], cy + half[1], l.z + 1.2],
            top: "#8a8a8a",
            side: "#555555",
            front: "#6a6a6a",
        });
    }
    if let (Some(_), Some(p)) = (&plan.mount, plan.led_panel_mm) {
        let z = plan.led_z_mm;
        boxes.push(Cuboid {
            lo: [cx - p[0] / 2.0, cy - p[1] / 2.0, z],
            hi: [cx + p[0] / 2.0, cy + p[1] / 2.0, z + PANEL_THICKNESS_MM],
            top: "#c9a227",
            side: "#8a6d12",
            front: "#a8861c",
        });
    }
    // Painter's order: the viewer is at +x, +y, above. The body is horizontal courses and
    // slabs, so low first, then far (small x + y) first within a height.
    boxes.sort_by(|a, b| {
        let key = |c: &Cuboid| (c.lo[2], c.hi[0] + c.hi[1]);
        let (ka, kb) = (key(a), key(b));
        ka.0.total_cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    });
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for b in &boxes {
        for x in [b.lo[0], b.hi[0]] {
            for y in [b.lo[1], b.hi[1]] {
                for z in [b.lo[2], b.hi[2]] {
                    let q = iso([x, y, z]);
                    for a in 0..2 {
                        lo[a] = lo[a].min(q[a]);
                        hi[a] = hi[a].max(q[a]);
                    }
                }
            }
        }
    }
    let pad = 4.0;
    let (w, h) = (hi[0] - lo[0] + 2.0 * pad, hi[1] - lo[1] + 2.0 * pad);
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0}\" height=\"{:.0}\" viewBox=\"{:.1} {:.1} {:.1} {:.1}\" role=\"img\" aria-label=\"the LEGO body, cut away at the front\">",
        width,
        width * h / w,
        lo[0] - pad,
        lo[1] - pad,
        w,
        h
    );
    let pt = |p: [f64; 3]| {
        let q = iso(p);
        format!("{:.1},{:.1}", q[0], q[1])
    };
    for b in &boxes {
        let [x0, y0, z0] = b.lo;
        let [x1, y1, z1] = b.hi;
        // Visible faces from the (+x, +y, +z) side: the +y face, the +x face, the top.
        let faces = [
            (
                [[x0, y1, z0], [x1, y1, z0], [x1, y1, z1], [x0, y1, z1]],
                b.front,
            ),
            (
                [[x1, y0, z0], [x1, y1, z0], [x1, y1, z1], [x1, y0, z1]],
                b.side,
            ),
            (
                [[x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]],
                b.top,
            ),
        ];
        for (quad, fill) in faces {
            let pts: Vec<String> = quad.iter().map(|&p| pt(p)).collect();
            let _ = write!(
                s,
                "<polygon points=\"{}\" fill=\"{fill}\" stroke=\"#000\" stroke-width=\"0.3\"/>",
                pts.join(" ")
            );
        }
    }
    s.push_str("</svg>");
    s
}
