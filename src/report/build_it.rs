//! The report's "Build it" section: what to print with which settings, what to order (part
//! numbers), the assembly course by course with the layer tabs and the panel mount, the bill of
//! materials, and a picture of the body (an inline SVG made by
//! [`crate::export::lego::picture`]). Every caller text goes through [`escape`].

use std::fmt::Write as _;

use super::page::escape;

/// What the section shows; filled from an export by `pipeline::report`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BuildIt {
    /// Print settings, as rows (bed, layer height, infill, material, …).
    pub print: Vec<(String, String)>,
    /// One row per plate: its file and the parts on it.
    pub plates: Vec<(String, String)>,
    /// One line per part too big for the bed.
    pub too_big: Vec<String>,
    /// Filament and time per part: part, grams, minutes.
    pub estimates: Vec<(String, f64, f64)>,
    /// What to order: part number, name, count.
    pub order: Vec<(String, String, u64)>,
    /// Assembly steps, in order.
    pub steps: Vec<String>,
    /// Bill of materials rows.
    pub bom: Vec<(String, String)>,
    /// The body's picture, an SVG element (already markup, made by the library, not by the
    /// user).
    pub picture_svg: String,
}

fn table(head: &[&str], rows: impl Iterator<Item = Vec<String>>) -> String {
    let mut s = String::from("<table><thead><tr>");
    for h in head {
        let _ = write!(s, "<th>{}</th>", escape(h));
    }
    s.push_str("</tr></thead><tbody>");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            let _ = write!(s, "<td>{}</td>", escape(&c));
        }
        s.push_str("</tr>");
    }
    s.push_str("</tbody></table>");
    s
}

/// The section's fragment; a note when the run has nothing to build.
pub(super) fn build_it(b: Option<&BuildIt>) -> String {
    let Some(b) = b else {
        return "<p class=\"note\">No build plan in this run.</p>".into();
    };
    let mut s = String::new();
    if !b.picture_svg.is_empty() {
        let _ = write!(
            s,
            "<figure class=\"body\">{}<figcaption>The LEGO body, the two nearest walls cut away above the first course: the printed layers (gray) rest on their courses and the LED panel (yellow) on its mount (the last step below).</figcaption></figure>",
            b.picture_svg
        );
    }
    s.push_str("<div class=\"tables\">");
    if !b.print.is_empty() {
        s.push_str("<div><h3>Print</h3>");
        s.push_str(&table(
            &["setting", "value"],
            b.print.iter().map(|(k, v)| vec![k.clone(), v.clone()]),
        ));
        s.push_str(&table(
            &["plate", "parts"],
            b.plates.iter().map(|(k, v)| vec![k.clone(), v.clone()]),
        ));
        for t in &b.too_big {
            let _ = write!(s, "<p class=\"note\"><strong>{}</strong></p>", escape(t));
        }
        s.push_str(&table(
            &["part", "filament (g)", "time (min, estimate)"],
            b.estimates
                .iter()
                .map(|(p, g, m)| vec![p.clone(), format!("{g:.1}"), format!("{m:.0}")]),
        ));
        s.push_str("</div>");
    }
    s.push_str("<div><h3>Order</h3>");
    s.push_str(&table(
        &["part", "name", "count"],
        b.order
            .iter()
            .map(|(n, name, c)| vec![n.clone(), name.clone(), c.to_string()]),
    ));
    s.push_str("<p class=\"note\">All black; <code>export/lego/bricklink.xml</code> is this list as a BrickLink wanted list, <code>export/lego/body.ldr</code> the model.</p>");
    s.push_str(&table(
        &["item", "what"],
        b.bom.iter().map(|(k, v)| vec![k.clone(), v.clone()]),
    ));
    s.push_str("</div></div>");
    s.push_str("<h3>Assembly</h3><ol class=\"steps\">");
    for step in &b.steps {
        let _ = write!(s, "<li>{}</li>", escape(step));
    }
    s.push_str("</ol>");
    s
}

/// The section's content from an export's summary and LEGO plan (paths inside the run folder).
pub fn from_export(
    summary: &crate::export::summary::ExportSummary,
    plan: &crate::export::lego::Plan,
) -> BuildIt {
    use crate::export::lego::parts;
    let mut b = BuildIt::default();
    if let Some(p) = &summary.print {
        let files = p
            .files
            .iter()
            .map(|f| format!("export/{f}"))
            .collect::<Vec<_>>()
            .join(", ");
        b.print = vec![
            ("files".into(), files),
            (
                "bed".into(),
                format!("{} × {} mm", p.bed_mm[0], p.bed_mm[1]),
            ),
            (
                "layer height".into(),
                format!(
                    "{} mm, first layer {} mm: {} layers = {} mm",
                    p.layer_height_mm, p.first_layer_height_mm, p.layers_per_part, p.thickness_mm
                ),
            ),
            (
                "infill".into(),
                "100 %, no supports, no skirt or brim".into(),
            ),
            ("material".into(), p.material.note.into()),
        ];
        b.plates = p
            .plates
            .iter()
            .map(|pl| {
                let file = if p.plates.len() == 1 {
                    "layers.3mf".to_string()
                } else {
                    format!("plate-{}.3mf", pl.number)
                };
                let names: Vec<&str> = pl.placements.iter().map(|q| q.name.as_str()).collect();
                (format!("{} ({file})", pl.number), names.join("; "))
            })
            .collect();
        b.too_big = p.warnings();
        b.estimates = p
            .estimates
            .iter()
            .map(|e| (e.part.clone(), e.filament_g, e.minutes))
            .collect();
    }
    b.order = plan
        .parts
        .iter()
        .map(|(n, c)| {
            let number = parts::by_name(n).map_or("—", |p| p.number);
            (number.to_string(), n.clone(), *c as u64)
        })
        .collect();
    let bom = &summary.bom;
    let [w, d, h] = bom.lamp_size_mm;
    b.bom
        .push(("lamp".into(), format!("{w:.0} × {d:.0} mm, {h:.1} mm tall")));
    if summary.print.is_some() {
        b.bom.push((
            "filament".into(),
            format!(
                "{:.1} g on {} plate(s), about {:.1} h (estimated from the volume)",
                bom.filament_g, bom.plates, bom.print_hours
            ),
        ));
    }
    b.bom.push((
        "film sheets".into(),
        format!("{} page(s) of {}", bom.film.pages, bom.film.page),
    ));
    b.bom
        .push(("LEGO".into(), format!("{} pieces", bom.lego_pieces)));
    if let Some(l) = &bom.led_panel {
        b.bom.push((
            "LED panel".into(),
            format!(
                "{} WS2812B, {:.0} × {:.0} mm; full white {:.1} A at {} V ({:.0} W)",
                l.leds, l.size_mm[0], l.size_mm[1], l.full_white_amps, l.volts, l.full_white_watts
            ),
        ));
        b.bom.push((
            "power supply".into(),
            format!(
                "{} V {} A (the sketch's cap of {:.0} % brightness draws {:.1} A)",
                l.supply[0],
                l.supply[1],
                l.brightness_cap * 100.0,
                l.capped_amps
            ),
        ));
    }
    // Assembly: the coupon first, then the wall course by course.
    if summary.print.is_some() {
        b.steps.push(
            "Print the coupon first and press each of its holes onto a brick's studs: the snug one's clearance is your --clearance (re-export if it is not the one used)."
                .into(),
        );
    }
    let mut run: Option<(usize, usize)> = None;
    let flush = |run: &mut Option<(usize, usize)>, steps: &mut Vec<String>| {
        if let Some((a, z)) = run.take() {
            steps.push(if a == z {
                format!("Course {a}: lay it as plan.md lists.")
            } else {
                format!("Courses {a}–{z}: lay them as plan.md lists, each course's joints over the middle of the parts below.")
            });
        }
    };
    let ledge_course = plan
        .mount
        .as_ref()
        .filter(|m| m.kind == "ledge")
        .map(|m| m.bottom_mm);
    for (i, c) in plan.courses.iter().enumerate() {
        let bridge = i > 0 && plan.courses[i - 1].holds_layer.is_some();
        if ledge_course.is_some_and(|z| (z - c.bottom_mm).abs() < 1e-9) {
            flush(&mut run, &mut b.steps);
            b.steps.push(format!(
                "Course {} ({:.1}–{:.1} mm, plates): the panel's ledge course: lay the 2-wide plates in the middle of each side first, half over the wall and half inside it, then the rest.",
                c.number, c.bottom_mm, c.top_mm
            ));
        } else if let Some(k) = c.holds_layer {
            flush(&mut run, &mut b.steps);
            b.steps.push(format!(
                "Course {} ({:.1}–{:.1} mm, {}s): set layer {k} on the course below with its four tabs' holes over the studs in the middle of each side, then lay this course round it, leaving the {}-stud gaps where the tabs pass.",
                c.number, c.bottom_mm, c.top_mm, c.kind, plan.tab_studs
            ));
        } else if bridge {
            flush(&mut run, &mut b.steps);
            b.steps.push(format!(
                "Course {} ({:.1}–{:.1} mm): lay the bridge {} over each tab gap first, centred on it, then the rest.",
                c.number, c.bottom_mm, c.top_mm, c.kind
            ));
        } else {
            run = Some(run.map_or((c.number, c.number), |(a, _)| (a, c.number)));
        }
    }
    flush(&mut run, &mut b.steps);
    if let Some(m) = plan.mount.as_ref().filter(|m| m.kind == "ledge") {
        b.steps.push(format!(
            "Panel ledge: {}. Wire the panel's 5 V and GND to the supply (not through the controller) and its data-in to the controller, lead the wires out over the wall's top, then lay the panel on the ledges.",
            m.how
        ));
    } else if let Some(m) = &plan.mount {
        b.steps.push(format!(
            "Panel mount: {} ({:.1}–{:.1} mm). Wire the panel's 5 V and GND to the supply (not through the controller) and its data-in to the controller before fixing it.",
            m.how, m.bottom_mm, m.top_mm
        ));
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_section_escapes_its_text_and_lists_every_step() {
        let b = BuildIt {
            print: vec![("bed".into(), "250 × 210 mm".into())],
            plates: vec![("1 (plate-1.3mf)".into(), "layer-00 <top>".into())],
            too_big: vec!["layer-09 is larger than the bed".into()],
            estimates: vec![("layer-00".into(), 31.04, 279.4)],
            order: vec![("3010".into(), "brick 1×4".into(), 432)],
            steps: vec!["Course 1: lay it".into(), "Course 2 & 3".into()],
            bom: vec![("LED panel".into(), "256 WS2812B".into())],
            picture_svg: "<svg></svg>".into(),
        };
        let h = build_it(Some(&b));
        assert!(h.contains("layer-00 &lt;top&gt;") && !h.contains("<top>"));
        assert!(h.contains("Course 2 &amp; 3"));
        assert_eq!(h.matches("<li>").count(), 2);
        assert!(h.contains("<svg></svg>") && h.contains("31.0") && h.contains("279"));
        assert!(h.contains("larger than the bed"));
        assert!(build_it(None).contains("No build plan"));
    }
}
