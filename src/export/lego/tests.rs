//! Unit tests of the parent module.
//!
//! (Over 600 lines of tests: one case per LEGO rule of the body, plan and coupon.)

use super::*;
use crate::scene::preset;

#[test]
fn snapped_heights_are_distinct_plate_multiples_near_the_design() {
    let scene = preset("paper-fig10").unwrap();
    let (snapped, snaps) = snap_heights(&scene, &ExportOptions::default()).unwrap();
    for (s, l) in snaps.iter().zip(&snapped.layers) {
        assert_eq!(l.z, (s.plates * 32) as f64 / 10.0);
        assert!((l.z - s.plates as f64 * PLATE).abs() < 1e-9);
        assert!(s.moved_mm.abs() <= PLATE / 2.0 + 1e-9, "{s:?}");
    }
    let mut plates: Vec<usize> = snaps.iter().map(|s| s.plates).collect();
    plates.sort();
    plates.dedup();
    assert_eq!(plates.len(), snaps.len());
}

#[test]
fn close_layers_are_pushed_apart() {
    let mut scene = preset("small").unwrap();
    scene.layers[1].z = 100.5;
    scene.layers[2].z = 100.0;
    let (_, snaps) = snap_heights(&scene, &ExportOptions::default()).unwrap();
    assert_ne!(snaps[1].plates, snaps[2].plates);
}

#[test]
fn frames_fill_the_body_and_cover_every_ray_to_the_screen() {
    let opts = ExportOptions::default();
    // Point lights at different heights, off centre, beside the presets.
    let mut points = preset("small").unwrap();
    points.lights = crate::scene::Lights::Points(vec![
        [-150.0, 40.0, 900.0],
        [220.0, -10.0, 1400.0],
        [0.0, 260.0, 600.0],
    ]);
    let points = Scene::new(points).unwrap();
    for name in ["lego-lamp", "paper-fig10", "small", "points"] {
        let scene = if name == "points" {
            points.clone()
        } else {
            preset(name).unwrap()
        };
        let body = Body::for_scene(&scene, &opts);
        let lights = scene.light_positions();
        let s = &scene.screen;
        let c = to_um(opts.clearance);
        for k in 0..scene.layers.len() {
            let fp = footprint(&scene, k, &body, &opts);
            // Solid out to the wall, less the clearance.
            assert_eq!(fp.frame_outer.x1, body.center_um[0] + body.half_um[0] - c);
            assert_eq!(fp.frame_outer.y0, body.center_um[1] - body.half_um[1] + c);
            let r = reach(&scene, k, opts.thickness);
            assert!(
                fp.frame_outer.x0 <= r.x0
                    && fp.frame_outer.y0 <= r.y0
                    && fp.frame_outer.x1 >= r.x1
                    && fp.frame_outer.y1 >= r.y1,
                "{name} layer {k}: frame {:?} does not cover reach {r:?}",
                fp.frame_outer
            );
            // Rays from every light to the screen's corners and centre, at both faces of
            // the slab, cross inside the reach.
            let z0 = scene.layers[k].z;
            for l in &lights {
                for p in [
                    [s.center[0] - s.size[0] / 2.0, s.center[1] - s.size[1] / 2.0],
                    [s.center[0] + s.size[0] / 2.0, s.center[1] + s.size[1] / 2.0],
                    [s.center[0] - s.size[0] / 2.0, s.center[1] + s.size[1] / 2.0],
                    s.center,
                ] {
                    for z in [z0, z0 + opts.thickness] {
                        let x = crate::scene::crossing(p[0], l[0], z, l[2]) * 1000.0;
                        let y = crate::scene::crossing(p[1], l[1], z, l[2]) * 1000.0;
                        assert!(
                            r.x0 as f64 <= x && x <= r.x1 as f64,
                            "{name} {k} x {x} {r:?}"
                        );
                        assert!(
                            r.y0 as f64 <= y && y <= r.y1 as f64,
                            "{name} {k} y {y} {r:?}"
                        );
                    }
                }
            }
        }
    }
    // The LEGO lamp's wall is 192 mm inside: the rays' reach (±94.7 mm at the bottom layer)
    // needs it, and the largest frame (88 + 6 mm) fits in it, so its prints are 208 mm.
    let scene = preset("lego-lamp").unwrap();
    assert_eq!(Body::for_scene(&scene, &opts).half_um, [96_000, 96_000]);
    // paper-fig10's bottom layer (366.7 mm, z = 100 mm) is crossed out to ±(200 − 42.5/12)
    // mm (outermost light centres at ±157.5 mm, 1200 mm up): the wall moves out.
    let scene = preset("paper-fig10").unwrap();
    let r = reach(&scene, 2, opts.thickness);
    assert!((r.x1 - r.x0 - 392_917).abs() <= 2, "{r:?}");
    assert!(Body::for_scene(&scene, &opts).half_um[0] * 2 >= r.x1 - r.x0);
}

#[test]
fn snap_scene_uses_the_build_and_check_on_plates_refuses_moves() {
    let opts = ExportOptions::default();
    // lego-lamp is on plates: nothing moves, the check passes.
    let lamp = preset("lego-lamp").unwrap();
    let snaps = check_on_plates(&lamp, &opts).unwrap();
    assert!(snaps.iter().all(|s| s.moved_mm == 0.0));
    // small (100, 200, 300 mm) is not: refused, and snap_scene puts it on plates.
    let small = preset("small").unwrap();
    let e = check_on_plates(&small, &opts).unwrap_err().to_string();
    assert!(
        e.contains("--lego") && e.contains("before optimising"),
        "{e}"
    );
    let (snapped, _) = snap_scene(&small).unwrap();
    check_on_plates(&snapped, &opts).unwrap();
    assert_eq!(
        snap_scene(&snapped).unwrap().0,
        snapped,
        "snapping is idempotent"
    );
}

#[test]
fn tab_holes_sit_on_wall_studs() {
    let scene = preset("lego-lamp").unwrap();
    for studs in [1, 2, 3] {
        let opts = ExportOptions {
            tab_studs: studs,
            ..ExportOptions::default()
        };
        let body = Body::for_scene(&scene, &opts);
        let fp = footprint(&scene, 0, &body, &opts);
        assert_eq!(fp.holes.len(), 4 * studs);
        // The wall's studs lie at half a stud plus whole studs from its outer corner.
        let corner = [
            body.center_um[0] - body.half_um[0] - STUD_UM,
            body.center_um[1] - body.half_um[1] - STUD_UM,
        ];
        for h in &fp.holes {
            let c = [(h.x0 + h.x1) / 2 - corner[0], (h.y0 + h.y1) / 2 - corner[1]];
            assert_eq!(c[0].rem_euclid(STUD_UM), STUD_UM / 2, "{h:?}");
            assert_eq!(c[1].rem_euclid(STUD_UM), STUD_UM / 2, "{h:?}");
        }
    }
}

#[test]
fn plan_has_a_course_for_every_layer_and_reaches_the_leds() {
    let scene = preset("lego-lamp").unwrap();
    let opts = ExportOptions::default();
    let (scene, _) = snap_heights(&scene, &opts).unwrap();
    let plan = plan(&scene, &Body::for_scene(&scene, &opts), &opts);
    for k in 0..scene.layers.len() {
        let c = plan
            .courses
            .iter()
            .find(|c| c.holds_layer == Some(k))
            .expect("a course holds every layer");
        assert!((c.bottom_mm - scene.layers[k].z).abs() < 1e-9);
    }
    for w in plan.courses.windows(2) {
        assert!((w[0].top_mm - w[1].bottom_mm).abs() < 1e-9);
    }
    assert!(plan.led_gap_mm >= 0.0 && plan.led_gap_mm < PLATE);
    assert!(plan.to_markdown(&[]).contains("Parts list"));
}

fn lamp_plan() -> Plan {
    let scene = preset("lego-lamp").unwrap();
    let opts = ExportOptions::default();
    plan(&scene, &Body::for_scene(&scene, &opts), &opts)
}

/// (part number, count) of the plan's LEGO parts.
fn numbered(plan: &Plan) -> Vec<(String, usize)> {
    let mut v: Vec<(String, usize)> = plan
        .parts
        .iter()
        .filter_map(|(n, c)| parts::by_name(n).map(|p| (p.number.to_string(), *c)))
        .collect();
    v.sort();
    v
}

fn tally(items: impl Iterator<Item = (String, usize)>) -> Vec<(String, usize)> {
    let mut m = std::collections::BTreeMap::new();
    for (k, n) in items {
        *m.entry(k).or_insert(0) += n;
    }
    m.into_iter().collect()
}

#[test]
fn ldraw_and_bricklink_agree_with_the_plan_part_for_part() {
    for name in ["lego-lamp", "paper-fig10", "small"] {
        let scene = preset(name).unwrap();
        let opts = ExportOptions::default();
        let plan = plan(&scene, &Body::for_scene(&scene, &opts), &opts);
        let want = numbered(&plan);
        assert!(!want.is_empty());
        // Every part of the list is placed, and only those.
        let placed = tally(plan.bricks.iter().map(|b| (b.part.clone(), 1)));
        let listed: Vec<(String, usize)> = tally(
            plan.parts
                .iter()
                .filter(|(n, _)| parts::by_name(n).is_some())
                .cloned(),
        );
        assert_eq!(placed, listed, "{name}");
        let ldr = ldraw::body_ldr(&plan);
        let from_ldr = tally(ldr.lines().filter(|l| l.starts_with("1 ")).map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            assert_eq!(f.len(), 15, "{l}");
            assert_eq!(f[1], "0", "one colour, black: {l}");
            (f[14].trim_end_matches(".dat").to_string(), 1)
        }));
        assert_eq!(from_ldr, want, "{name}: body.ldr");
        let xml = bricklink::wanted_list(&plan);
        let ids: Vec<&str> = xml
            .split("<ITEMID>")
            .skip(1)
            .map(|s| s.split('<').next().unwrap())
            .collect();
        let qty: Vec<usize> = xml
            .split("<MINQTY>")
            .skip(1)
            .map(|s| s.split('<').next().unwrap().parse().unwrap())
            .collect();
        let from_xml = tally(ids.iter().map(|s| s.to_string()).zip(qty));
        assert_eq!(from_xml, want, "{name}: bricklink.xml");
        assert_eq!(xml.matches("<COLOR>11</COLOR>").count(), want.len());
    }
}

/// A part's footprint (x0, y0, x1, y1) in mm.
fn extent(b: &layout::Brick) -> [f64; 4] {
    let p = parts::by_name(&b.part).unwrap();
    let (w, l) = (p.studs[0] as f64 * STUD, p.studs[1] as f64 * STUD);
    let (dx, dy) = if b.along_x { (l, w) } else { (w, l) };
    [
        b.center_mm[0] - dx / 2.0,
        b.center_mm[1] - dy / 2.0,
        b.center_mm[0] + dx / 2.0,
        b.center_mm[1] + dy / 2.0,
    ]
}

#[test]
fn wall_parts_fill_the_ring_without_overlap_and_bridges_span_every_gap() {
    let plan = lamp_plan();
    let [cx, cy] = plan.body_center_mm;
    let [ix, iy] = plan.body_inner_mm;
    for c in &plan.courses {
        let bricks: Vec<&layout::Brick> = plan
            .bricks
            .iter()
            .filter(|b| b.course == c.number)
            .collect();
        // The ledge course's 2-wide plates reach a stud inside the wall: their half over the
        // wall is the ring's.
        let ring_part = |b: &layout::Brick| {
            let mut e = extent(b);
            if b.along_x {
                if b.center_mm[1] > cy {
                    e[1] = e[1].max(cy + iy / 2.0);
                } else {
                    e[3] = e[3].min(cy - iy / 2.0);
                }
            } else if b.center_mm[0] > cx {
                e[0] = e[0].max(cx + ix / 2.0);
            } else {
                e[2] = e[2].min(cx - ix / 2.0);
            }
            if e != extent(b) {
                let m = plan.mount.as_ref().unwrap();
                assert!(m.kind == "ledge" && (c.bottom_mm - m.bottom_mm).abs() < 1e-9);
            }
            e
        };
        let area: f64 = bricks
            .iter()
            .map(|b| {
                let e = ring_part(b);
                (e[2] - e[0]) * (e[3] - e[1])
            })
            .sum();
        let ring = (ix + 2.0 * STUD) * (iy + 2.0 * STUD) - ix * iy;
        let gaps = if c.holds_layer.is_some() {
            4.0 * plan.tab_studs as f64 * STUD * STUD
        } else {
            0.0
        };
        assert!((area - (ring - gaps)).abs() < 1e-6, "course {}", c.number);
        for (i, a) in bricks.iter().enumerate() {
            let ea = ring_part(a);
            // Inside the ring: outside the inner rectangle, inside the outer.
            assert!(ea[0] >= cx - ix / 2.0 - STUD - 1e-9 && ea[2] <= cx + ix / 2.0 + STUD + 1e-9);
            assert!(ea[1] >= cy - iy / 2.0 - STUD - 1e-9 && ea[3] <= cy + iy / 2.0 + STUD + 1e-9);
            assert!(
                ea[2] <= cx - ix / 2.0 + 1e-9
                    || ea[0] >= cx + ix / 2.0 - 1e-9
                    || ea[3] <= cy - iy / 2.0 + 1e-9
                    || ea[1] >= cy + iy / 2.0 - 1e-9,
                "course {}: {a:?} is inside the wall",
                c.number
            );
            for b in &bricks[i + 1..] {
                let eb = ring_part(b);
                let apart = ea[2] <= eb[0] + 1e-9
                    || eb[2] <= ea[0] + 1e-9
                    || ea[3] <= eb[1] + 1e-9
                    || eb[3] <= ea[1] + 1e-9;
                assert!(apart, "course {}: {a:?} and {b:?} overlap", c.number);
            }
            assert!((a.bottom_mm - c.bottom_mm).abs() < 1e-9);
        }
    }
    // Above each gap course, one part spans each of the four gaps with a stud to spare.
    let g = plan.tab_studs as f64 * STUD;
    for w in plan.courses.windows(2) {
        if w[0].holds_layer.is_none() {
            continue;
        }
        let above: Vec<[f64; 4]> = plan
            .bricks
            .iter()
            .filter(|b| b.course == w[1].number)
            .map(extent)
            .collect();
        let hx = plan.body_inner_mm[0] / 2.0 + STUD / 2.0;
        let hy = plan.body_inner_mm[1] / 2.0 + STUD / 2.0;
        for (gx, gy, along_x) in [
            (cx, cy - hy, true),
            (cx, cy + hy, true),
            (cx - hx, cy, false),
            (cx + hx, cy, false),
        ] {
            let spans = above.iter().any(|e| {
                let on = e[0] <= gx && gx <= e[2] && e[1] <= gy && gy <= e[3];
                let (lo, hi, c) = if along_x {
                    (e[0], e[2], gx)
                } else {
                    (e[1], e[3], gy)
                };
                on && lo <= c - g / 2.0 - STUD + 1e-9 && hi >= c + g / 2.0 + STUD - 1e-9
            });
            assert!(
                spans,
                "course {}: no bridge over the gap at ({gx}, {gy})",
                w[1].number
            );
        }
    }
}

#[test]
fn where_no_ledge_fits_the_panel_hangs_under_beams_that_rest_on_the_wall() {
    // paper-fig10's 64×64 LEDs at 5 mm pitch leave the board no bare margin.
    let scene = preset("paper-fig10").unwrap();
    let opts = ExportOptions::default();
    let plan = plan(&scene, &Body::for_scene(&scene, &opts), &opts);
    let m = plan.mount.as_ref().expect("a grid of lights gets a mount");
    assert_eq!(m.kind, "cross-beams");
    assert!((m.bottom_mm - plan.wall_top_mm).abs() < 1e-9);
    // The LED faces are at the lights' height: wall top − spacer − panel thickness.
    assert!((m.bottom_mm - m.spacer_mm - layout::PANEL_THICKNESS_MM - plan.led_z_mm).abs() < 1e-9);
    assert!(m.spacer_mm >= 0.0 && m.spacer_mm < PLATE);
    let panel = plan.led_panel_mm.unwrap();
    let beams: Vec<&layout::Brick> = plan
        .bricks
        .iter()
        .filter(|b| b.bottom_mm >= plan.wall_top_mm - 1e-9)
        .collect();
    assert!(!beams.is_empty(), "beams on the wall's top");
    let [cx, _] = plan.body_center_mm;
    let outer = plan.body_outer_mm[0] / 2.0;
    for &y in &m.beam_y_mm {
        for layer in [m.bottom_mm, m.bottom_mm + PLATE] {
            let row: Vec<[f64; 4]> = beams
                .iter()
                .filter(|b| (b.center_mm[1] - y).abs() < 1e-9 && (b.bottom_mm - layer).abs() < 1e-9)
                .map(|b| extent(b))
                .collect();
            // Each layer of a beam runs the wall's full outer width: its ends on the ±x walls.
            let lo = row.iter().map(|e| e[0]).fold(f64::INFINITY, f64::min);
            let hi = row.iter().map(|e| e[2]).fold(f64::NEG_INFINITY, f64::max);
            let len: f64 = row.iter().map(|e| e[2] - e[0]).sum();
            assert!((lo - (cx - outer)).abs() < 1e-9 && (hi - (cx + outer)).abs() < 1e-9);
            assert!((len - 2.0 * outer).abs() < 1e-9);
        }
        // Over the panel's back.
        assert!(y.abs() + STUD <= panel[1] / 2.0);
    }
    // The joints of the two layers are staggered.
    let joints = |layer: f64| -> Vec<i64> {
        beams
            .iter()
            .filter(|b| (b.bottom_mm - layer).abs() < 1e-9 && b.center_mm[1] > 0.0)
            .map(|b| (extent(b)[2] * 1000.0).round() as i64)
            .filter(|&x| (x as f64 / 1000.0 - (cx + outer)).abs() > 1e-6)
            .collect()
    };
    let (a, b) = (joints(m.bottom_mm), joints(m.bottom_mm + PLATE));
    assert!(a.iter().all(|x| !b.contains(x)), "{a:?} {b:?}");
}

/// The lamp's ledge parts and the 2-wide plates of its ledge course.
fn ledge_parts(plan: &Plan) -> Vec<&layout::Brick> {
    let m = plan.mount.as_ref().unwrap();
    plan.bricks
        .iter()
        .filter(|b| {
            b.course > plan.courses.len()
                || ((b.bottom_mm - m.bottom_mm).abs() < 1e-9
                    && parts::by_name(&b.part).unwrap().studs[0] == 2)
        })
        .collect()
}

/// Whether the segment p→q passes through the open box lo–hi (slab test).
fn segment_in_box(p: [f64; 3], q: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for a in 0..3 {
        let d = q[a] - p[a];
        if d.abs() < 1e-12 {
            if p[a] <= lo[a] || p[a] >= hi[a] {
                return false;
            }
        } else {
            let (u, v) = ((lo[a] - p[a]) / d, (hi[a] - p[a]) / d);
            t0 = t0.max(u.min(v));
            t1 = t1.min(u.max(v));
        }
    }
    t0 < t1
}

#[test]
fn meets_light_is_exact_against_sampled_rays() {
    // Random rectangles and boxes: a sampled segment through a box means the hull meets it;
    // the hull meeting a box means some finely sampled segment passes through it or near it.
    let mut rng = crate::rng::Rng::new(7);
    let mut u = |a: f64, b: f64| a + (b - a) * rng.next_f64();
    let (mut met, mut missed) = (0, 0);
    for _ in 0..400 {
        let top_z = u(20.0, 60.0);
        let (tx, ty) = (u(-10.0, 10.0), u(-10.0, 10.0));
        let top = [tx, ty, tx + u(1.0, 6.0), ty + u(1.0, 6.0)];
        let (bx, by) = (u(-30.0, 10.0), u(-30.0, 10.0));
        let bottom = [bx, by, bx + u(2.0, 20.0), by + u(2.0, 20.0)];
        let lo = [u(-20.0, 10.0), u(-20.0, 10.0), u(-5.0, 50.0)];
        let hi = [
            lo[0] + u(0.5, 8.0),
            lo[1] + u(0.5, 8.0),
            lo[2] + u(0.5, 15.0),
        ];
        let meets = layout::meets_light(top, top_z, bottom, lo, hi);
        let n = 12;
        let mut hit = false;
        'rays: for i in 0..=n {
            for j in 0..=n {
                let f = |r: [f64; 4], a: usize, k: usize| {
                    r[a] + (r[a + 2] - r[a]) * k as f64 / n as f64
                };
                let p = [f(top, 0, i), f(top, 1, j), top_z];
                for k in 0..=n {
                    for l in 0..=n {
                        let q = [f(bottom, 0, k), f(bottom, 1, l), 0.0];
                        if segment_in_box(p, q, lo, hi) {
                            hit = true;
                            break 'rays;
                        }
                    }
                }
            }
        }
        assert!(
            !hit || meets,
            "a ray passes through a box the hull misses: {top:?} {bottom:?} {lo:?} {hi:?}"
        );
        if meets {
            met += 1;
            if !hit {
                // The hull may meet a box only between samples: it must then meet a box grown
                // by a sample spacing.
                missed += 1;
            }
        }
    }
    // Both outcomes occur, and misses between samples are rare.
    assert!(met > 20 && met < 380, "{met}");
    assert!(missed * 10 < met, "{missed} of {met}");
}

#[test]
fn the_panel_rests_on_a_ledge_that_blocks_no_ray_from_any_led_to_any_pixel() {
    let scene = preset("lego-lamp").unwrap();
    let plan = lamp_plan();
    let m = plan.mount.as_ref().expect("a grid of lights gets a mount");
    assert_eq!(m.kind, "ledge");
    let panel = layout::Panel::of(&scene).unwrap();
    let rest = m.rest_z_mm.unwrap();
    // The LED faces are at the lights' height, the board 1.6 mm above them.
    assert!((rest - layout::LED_HEIGHT_MM - plan.led_z_mm).abs() < 1e-9);
    let parts = ledge_parts(&plan);
    assert_eq!(
        parts.len(),
        4 + 4 * 4 * 4,
        "4 ledge plates; 4 sides × 4 × (brick, 2 plates, tile)"
    );
    // Every side carries the board: some part's top face at the board's underside overlaps the
    // bare margin (inside the board, outside the LEDs) by at least MIN_REST_MM, on that side.
    let [bx0, by0, bx1, by1] = panel.board;
    for (axis, sign) in [(0, -1.0), (0, 1.0), (1, -1.0), (1, 1.0)] {
        let edge = if sign > 0.0 {
            panel.board[axis + 2]
        } else {
            panel.board[axis]
        };
        let rests = parts.iter().any(|b| {
            let [lo, hi] = b.bounds_mm();
            let under = lo[0] < bx1 && hi[0] > bx0 && lo[1] < by1 && hi[1] > by0;
            let depth = if sign > 0.0 {
                edge - lo[axis]
            } else {
                hi[axis] - edge
            };
            under && (hi[2] - rest).abs() < 1e-9 && depth >= layout::MIN_REST_MM - 1e-9
        });
        assert!(rests, "nothing carries the board's side {axis} {sign}");
    }
    // No part is in the board or in an LED package.
    let leds = scene.light_positions();
    let h = layout::LED_PACKAGE_MM / 2.0;
    for b in plan.bricks.iter() {
        let [lo, hi] = b.reach_mm();
        let meets =
            |a: [f64; 3], z: [f64; 3]| (0..3).all(|k| lo[k] < z[k] - 1e-9 && hi[k] > a[k] + 1e-9);
        assert!(
            !meets(
                [bx0, by0, rest],
                [bx1, by1, plan.led_z_mm + layout::PANEL_THICKNESS_MM]
            ),
            "{b:?} is in the board"
        );
        for l in &leds {
            assert!(
                !meets([l[0] - h, l[1] - h, l[2]], [l[0] + h, l[1] + h, rest]),
                "{b:?} is in an LED"
            );
        }
    }
    // Every ray from every LED package (5 × 5 mm at the LEDs' height) to every screen pixel
    // (the whole pixel) misses every part of the mount, studs included.
    let s = &scene.screen;
    let (pw, ph) = (
        s.size[0] / s.pixels[0] as f64,
        s.size[1] / s.pixels[1] as f64,
    );
    let boxes: Vec<[[f64; 3]; 2]> = parts.iter().map(|b| b.reach_mm()).collect();
    // The test can fail: the tile moved 0.5 mm towards the LEDs is caught.
    let tile = parts
        .iter()
        .find(|b| b.part == "tile 1×4" && b.center_mm[0] > 50.0)
        .unwrap();
    let [mut tlo, thi] = tile.reach_mm();
    tlo[0] -= 0.5;
    let mut caught = false;
    for l in &leds {
        let pkg = [l[0] - h, l[1] - h, l[0] + h, l[1] + h];
        for r in 0..s.pixels[1] {
            for c in 0..s.pixels[0] {
                let x0 = s.center[0] - s.size[0] / 2.0 + c as f64 * pw;
                let y0 = s.center[1] - s.size[1] / 2.0 + r as f64 * ph;
                let px = [x0, y0, x0 + pw, y0 + ph];
                for (b, [lo, hi]) in parts.iter().zip(&boxes) {
                    assert!(
                        !layout::meets_light(pkg, l[2], px, *lo, *hi),
                        "{b:?} stops light from the LED at {l:?} to pixel ({c}, {r})"
                    );
                }
                caught |= layout::meets_light(pkg, l[2], px, tlo, thi);
            }
        }
    }
    assert!(caught, "a tile 0.5 mm further in would stop light");
}

#[test]
fn the_coupon_mesh_is_as_large_as_the_size_the_print_packs() {
    let m = coupon(&ExportOptions::default()).unwrap();
    assert!(
        (m.size_mm[0] - COUPON_SIZE_MM[0]).abs() < 1e-9,
        "{:?}",
        m.size_mm
    );
    assert!(
        (m.size_mm[1] - COUPON_SIZE_MM[1]).abs() < 1e-9,
        "{:?}",
        m.size_mm
    );
}

#[test]
fn every_ldraw_line_places_its_part_and_its_studs_where_the_plan_does() {
    let plan = lamp_plan();
    let ldr = ldraw::body_ldr(&plan);
    let lines: Vec<&str> = ldr.lines().filter(|l| l.starts_with("1 ")).collect();
    assert_eq!(lines.len(), plan.bricks.len());
    // LDraw (X, Y, Z) → the lamp's mm (x, y, z) = (X, Z, −Y) / 2.5.
    let lamp = |g: [f64; 3]| [g[0] / 2.5, g[2] / 2.5, -g[1] / 2.5];
    let dir = |g: [f64; 3]| [g[0], g[2], -g[1]];
    let mut turned = 0;
    for (line, b) in lines.iter().zip(&plan.bricks) {
        let v: Vec<f64> = line
            .split_whitespace()
            .skip(2)
            .take(12)
            .map(|t| t.parse().unwrap())
            .collect();
        let m = &v[3..12];
        let det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6])
            + m[2] * (m[3] * m[7] - m[4] * m[6]);
        assert_eq!(det, 1.0, "{line}: not a rotation");
        let p = parts::by_name(&b.part).unwrap();
        // The part's own box: X along its length, Y down from its top face, Z across (LDU).
        let (w, l, h) = (
            p.studs[0] as f64 * 10.0,
            p.studs[1] as f64 * 10.0,
            p.plates as f64 * 8.0,
        );
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for cx in [-l, l] {
            for cy in [0.0, h] {
                for cz in [-w, w] {
                    let q = lamp([
                        v[0] + m[0] * cx + m[1] * cy + m[2] * cz,
                        v[1] + m[3] * cx + m[4] * cy + m[5] * cz,
                        v[2] + m[6] * cx + m[7] * cy + m[8] * cz,
                    ]);
                    for a in 0..3 {
                        lo[a] = lo[a].min(q[a]);
                        hi[a] = hi[a].max(q[a]);
                    }
                }
            }
        }
        let [blo, bhi] = b.bounds_mm();
        for a in 0..3 {
            assert!(
                (lo[a] - blo[a]).abs() < 1e-6 && (hi[a] - bhi[a]).abs() < 1e-6,
                "{line}: {lo:?}–{hi:?}, the plan has {blo:?}–{bhi:?}"
            );
        }
        // Where the studs point: the part's −Y (its top studs), and a side-stud brick's −Z.
        let top = dir([-m[1], -m[4], -m[7]]);
        let want_top = if b.on_edge() {
            b.studs.vector()
        } else {
            [0.0, 0.0, 1.0]
        };
        assert_eq!(top, want_top, "{line}");
        if p.kind == "snot" {
            assert_eq!(dir([-m[2], -m[5], -m[8]]), b.studs.vector(), "{line}");
        }
        turned += usize::from(b.studs != layout::Facing::Up);
    }
    assert_eq!(turned, 4 * 4 * 4, "every ledge part faces the inside");
}
