//! Every plot the program draws, built with the `svg` crate: the report's inline line charts
//! ([`line_chart`]) and the stand-alone two-panel convergence plot beside a design
//! ([`stacked_chart`]). Both are pure functions of their numbers; coordinates are written with a
//! fixed number of decimals so the same data gives the same text.
//!
//! Titles and axis labels are `&'static str` on purpose: they are the program's own words, never
//! caller text, so the crate's escaping (`&`, `<`, `>`) is all they need.

use svg::Node;
use svg::node::element::Element;

use crate::format;

/// An element with attributes in the given order (the crate writes them sorted by name).
fn el(name: &str, attrs: &[(&str, String)]) -> Element {
    let mut e = Element::new(name);
    for (k, v) in attrs {
        e.assign(*k, v.as_str());
    }
    e
}

/// A `<text>` element holding `content`.
fn text(attrs: &[(&str, String)], content: &str) -> Element {
    let mut e = el("text", attrs);
    e.append(svg::node::Text::new(content));
    e
}

fn s(v: impl std::fmt::Display) -> String {
    v.to_string()
}

fn f1(v: f64) -> String {
    format!("{v:.1}")
}

/// `lo`, `lo + step`, ... up to `hi` (with a little slack for rounding), by repeated addition.
fn ticks(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let mut v = lo;
    while v <= hi + step * 1e-6 {
        out.push(v);
        v += step;
    }
    out
}

/// A tick or grid line (`x1 x2 y1 y2`) of `class` and its label at `x y`.
fn mark(
    doc: &mut Element,
    class: &str,
    line: [String; 4],
    at: [String; 2],
    anchor: &str,
    label: &str,
) {
    let [x1, x2, y1, y2] = line;
    let attrs = [
        ("class", class.into()),
        ("x1", x1),
        ("x2", x2),
        ("y1", y1),
        ("y2", y2),
    ];
    doc.append(el("line", &attrs));
    let [x, y] = at;
    doc.append(text(
        &[("x", x), ("y", y), ("text-anchor", anchor.into())],
        label,
    ));
}

/// Smallest and largest of `values` (infinite for an empty slice).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// At most `max` of `items`, evenly spaced, first and last kept.
pub fn thin<T>(items: &[T], max: usize) -> Vec<&T> {
    if items.len() <= max || max < 2 {
        return items.iter().collect();
    }
    (0..max)
        .map(|i| &items[i * (items.len() - 1) / (max - 1)])
        .collect()
}

/// A tick spacing of 1, 2 or 5 times a power of ten giving about `span / 4`.
fn nice_step(span: f64) -> f64 {
    let raw = span / 4.0;
    let mag = 10f64.powf(raw.log10().floor());
    let n = raw / mag;
    let k = if n < 1.5 {
        1.0
    } else if n < 3.5 {
        2.0
    } else if n < 7.5 {
        5.0
    } else {
        10.0
    };
    k * mag
}

/// Axis range with nice ends and its tick step; a flat series gets a band around its value.
pub fn axis(lo: f64, hi: f64) -> (f64, f64, f64) {
    let (lo, hi) = if hi - lo > 1e-12 * hi.abs().max(1.0) {
        (lo, hi)
    } else {
        let pad = (lo.abs() * 0.05).max(0.5);
        (lo - pad, hi + pad)
    };
    let step = nice_step(hi - lo);
    ((lo / step).floor() * step, (hi / step).ceil() * step, step)
}

/// An inline SVG line chart with a grid, nice ticks and one series, for an HTML page. It has no
/// `xmlns`: HTML parses inline SVG without it, and the page then names no URL at all.
pub fn line_chart(title: &'static str, x_label: &'static str, pts: &[(f64, f64)]) -> String {
    // Its size, and the plot's margins: the y labels left, the title above, the x labels and
    // the axis label below.
    let (w, h) = (520.0, 280.0);
    let (left, right, top, bottom) = (62.0, 16.0, 30.0, 44.0);
    let mut doc = el(
        "svg",
        &[
            ("class", "chart".into()),
            ("viewBox", format!("0 0 {w} {h}")),
            ("width", s(w)),
            ("height", s(h)),
            ("role", "img".into()),
            ("aria-label", title.into()),
        ],
    );
    doc.append(text(
        &[
            ("class", "title".into()),
            ("x", s(left)),
            ("y", "18".into()),
        ],
        title,
    ));
    if pts.is_empty() {
        doc.append(text(
            &[
                ("x", s(w / 2.0)),
                ("y", s(h / 2.0)),
                ("text-anchor", "middle".into()),
            ],
            "no data",
        ));
        return doc.to_string();
    }
    let (xmin, xmax) = range(pts.iter().map(|p| p.0));
    let (ymin, ymax) = range(pts.iter().map(|p| p.1));
    let (x0, x1, xs) = axis(xmin.min(0.0), xmax);
    let (y0, y1, ys) = axis(ymin, ymax);
    let px = |x: f64| left + (x - x0) / (x1 - x0) * (w - left - right);
    let py = |y: f64| h - bottom - (y - y0) / (y1 - y0) * (h - top - bottom);
    for y in ticks(y0, y1, ys) {
        let v = f1(py(y));
        let line = [s(left), f1(w - right), v.clone(), v];
        let label = [f1(left - 6.0), f1(py(y) + 4.0)];
        mark(&mut doc, "grid", line, label, "end", &format::tick(y, ys));
    }
    for x in ticks(x0, x1, xs) {
        let v = f1(px(x));
        let line = [v.clone(), v.clone(), f1(h - bottom), f1(h - bottom + 4.0)];
        let label = [v, f1(h - bottom + 18.0)];
        mark(
            &mut doc,
            "axis",
            line,
            label,
            "middle",
            &format::tick(x, xs),
        );
    }
    let b = f1(h - bottom);
    for (x2, y1) in [(f1(w - right), b.clone()), (s(left), s(top))] {
        doc.append(el(
            "line",
            &[
                ("class", "axis".into()),
                ("x1", s(left)),
                ("x2", x2),
                ("y1", y1),
                ("y2", b.clone()),
            ],
        ));
    }
    doc.append(text(
        &[
            ("x", f1((left + w - right) / 2.0)),
            ("y", f1(h - 8.0)),
            ("text-anchor", "middle".into()),
        ],
        x_label,
    ));
    let points: Vec<String> = pts
        .iter()
        .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y)))
        .collect();
    doc.append(el(
        "polyline",
        &[("class", "line".into()), ("points", points.join(" "))],
    ));
    doc.to_string()
}

/// One panel of a [`stacked_chart`]: a label, a colour and one value per x.
pub struct Panel<'a> {
    pub label: &'static str,
    pub colour: &'static str,
    pub values: &'a [f64],
}

/// A stand-alone SVG file (640 wide; 480 high for two panels, 230 more per further panel) of
/// panels stacked over one shared x axis, each panel scaled to its own range with its ends
/// labelled; like the paper's Fig. 11 (physical PSNR over energy against time). `x` are the
/// shared abscissae (from 0), `x_unit` their unit; non-finite values are left out.
pub fn stacked_chart(
    x: &[f64],
    x_unit: &'static str,
    x_label: &'static str,
    panels: &[Panel],
) -> String {
    // Each panel 150 high, 80 between panels (room for the next label), 60 below the last.
    let n = panels.len().max(1);
    let boxes: Vec<(f64, f64)> = (0..n)
        .map(|k| {
            let top = 40.0 + 230.0 * k as f64;
            (top, top + 150.0)
        })
        .collect();
    let (w, h) = (640.0, boxes[n - 1].1 + 60.0);
    let (left, right) = (70.0, 20.0);
    let x_max = x.iter().copied().fold(0.0, f64::max).max(1e-3);
    let mut doc = el(
        "svg",
        &[
            ("xmlns", "http://www.w3.org/2000/svg".into()),
            ("width", s(w)),
            ("height", s(h)),
            ("viewBox", format!("0 0 {w} {h}")),
            ("font-family", "sans-serif".into()),
            ("font-size", "12".into()),
        ],
    );
    doc.append(el(
        "rect",
        &[
            ("width", "100%".into()),
            ("height", "100%".into()),
            ("fill", "white".into()),
        ],
    ));
    for (panel, &(top, bottom)) in panels.iter().zip(&boxes) {
        let (lo, hi) = range(panel.values.iter().copied());
        let (lo, hi) = if lo.is_finite() && hi > lo {
            (lo, hi)
        } else {
            (lo - 1.0, lo + 1.0)
        };
        let px = |t: f64| left + (w - left - right) * t / x_max;
        let py = |v: f64| bottom - (bottom - top) * (v - lo) / (hi - lo);
        doc.append(el(
            "rect",
            &[
                ("x", s(left)),
                ("y", s(top)),
                ("width", s(w - left - right)),
                ("height", s(bottom - top)),
                ("fill", "none".into()),
                ("stroke", "#888".into()),
            ],
        ));
        doc.append(text(
            &[
                ("x", s(left)),
                ("y", s(top - 8.0)),
                ("fill", panel.colour.into()),
            ],
            panel.label,
        ));
        for (v, anchor_y) in [(hi, top + 4.0), (lo, bottom)] {
            doc.append(text(
                &[
                    ("x", s(left - 6.0)),
                    ("y", s(anchor_y)),
                    ("text-anchor", "end".into()),
                ],
                &format::tick_any(v),
            ));
        }
        let points: Vec<String> = x
            .iter()
            .zip(panel.values)
            .filter(|(_, v)| v.is_finite())
            .map(|(&t, &v)| format!("{:.2},{:.2}", px(t), py(v)))
            .collect();
        doc.append(el(
            "polyline",
            &[
                ("fill", "none".into()),
                ("stroke", panel.colour.into()),
                ("stroke-width", "1.5".into()),
                ("points", points.join(" ")),
            ],
        ));
    }
    let base = boxes[n - 1].1;
    doc.append(text(
        &[("x", s(left)), ("y", s(base + 18.0))],
        &format!("0 {x_unit}"),
    ));
    doc.append(text(
        &[
            ("x", s(w - right)),
            ("y", s(base + 18.0)),
            ("text-anchor", "end".into()),
        ],
        &format!("{x_max:.1} {x_unit}"),
    ));
    doc.append(text(
        &[
            ("x", s((left + w - right) / 2.0)),
            ("y", s(base + 36.0)),
            ("text-anchor", "middle".into()),
        ],
        x_label,
    ));
    let mut out = doc.to_string();
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_logs_are_thinned_and_flat_ones_drawn() {
        let items: Vec<u32> = (0..1001).collect();
        let t = thin(&items, 400);
        assert_eq!(t.len(), 400);
        assert_eq!((*t[0], *t[399]), (0, 1000));
        let flat = line_chart("t", "x", &[(0.0, 5.0), (10.0, 5.0)]);
        assert!(!flat.contains("NaN") && !flat.contains("inf"));
        let single = line_chart("t", "x", &[(0.0, 5.0)]);
        assert!(single.contains("<polyline") && !single.contains("NaN"));
        let (lo, hi, step) = axis(0.3, 9.7);
        assert_eq!((lo, hi, step), (0.0, 10.0, 2.0));
        assert!(!single.contains("xmlns"), "inline charts name no URL");
    }

    #[test]
    fn stacked_chart_scales_each_panel_and_names_the_x_range() {
        let x = [0.0, 1.0, 2.5];
        let a = [10.0, 12.0, 15.0];
        let b = [5.0, f64::NAN, 1.0];
        let svg = stacked_chart(
            &x,
            "s",
            "time",
            &[
                Panel {
                    label: "a",
                    colour: "#111",
                    values: &a,
                },
                Panel {
                    label: "b",
                    colour: "#222",
                    values: &b,
                },
            ],
        );
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        assert_eq!(svg.matches("<polyline").count(), 2);
        // The top of panel a is its largest value; the NaN point of b is left out.
        assert!(svg.contains(">15.00</text>") && svg.contains(">2.5 s</text>"));
        assert!(
            svg.contains("points=\"70.00,270.00 620.00,420.00\""),
            "{svg}"
        );
    }
}
