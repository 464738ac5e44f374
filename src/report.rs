//! The HTML report of a run (`report.html`): one self-contained page that shows the target next
//! to the physical shadow, the shadow layer by layer, the layer images, the convergence plot, the
//! metrics, the fabrication summary and links to every file.
//!
//! [`html`] turns a plain [`ReportInput`] into the page's text; it does no I/O and gives the same
//! bytes for the same input. The page opens offline: images are base64 `data:` URIs, the plots
//! are inline SVG, the CSS is inline, and nothing refers to the network (file links are relative
//! and percent-encoded, so even a path that looks like a URL stays one). The skeleton lives in
//! `templates/report.html`; its `{{name}}` placeholders are filled here with escaped text or with
//! HTML fragments built from escaped text.

use std::fmt::Write as _;

use crate::atomic::FileSet;
use crate::metrics::Metrics;
use crate::scene::{Lights, Scene};

/// The page skeleton, compiled in so the binary needs no files beside it.
const TEMPLATE: &str = include_str!("../templates/report.html");

/// Everything the report shows. Every part is optional: what a run lacks is left out of the page
/// with a short note saying so.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReportInput {
    /// Page heading, e.g. the name of the target picture.
    pub title: String,
    /// The target as optimised (`target.png`, screen pixels).
    pub target_png: Option<Vec<u8>>,
    /// The physical shadow (`shadow.png`).
    pub shadow_png: Option<Vec<u8>>,
    /// The shadow with layers engaged one by one from the top (`cumulative/NN.png`), captioned.
    pub cumulative: Vec<Picture>,
    /// The layer images (`layers/NN.png`), captioned, e.g. "layer 0 · z 300 mm".
    pub layers: Vec<Picture>,
    /// The optimiser's log, in order; drawn as PSNR and energy against the iteration.
    pub convergence: Vec<ConvergencePoint>,
    /// Physical shadow against the target.
    pub metrics: Option<Metrics>,
    /// Optimisation method, seed, iterations and wall time, as in the design's provenance.
    pub method: Option<String>,
    pub seed: Option<u64>,
    pub iterations: Option<u64>,
    pub seconds: Option<f64>,
    /// Free-form rows describing the set-up (screen, lights, layers), shown with the metrics.
    pub scene: Vec<(String, String)>,
    /// Free-form rows from post-processing (cells changed, components joined, ...).
    pub postprocess: Vec<(String, String)>,
    /// One row per STL file.
    pub stl: Vec<StlRow>,
    /// What to print or cut and how large (layers, sheets, frame parts).
    pub print_sizes: Vec<PrintSize>,
    /// Fraction of the open (portal) area of each layer lost to cell growth, in [0, 1],
    /// by layer label.
    pub open_area_lost: Vec<(String, f64)>,
    /// LEGO parts list: part name and count.
    pub lego_parts: Vec<(String, u64)>,
    /// Every output file, by path relative to the report's folder.
    pub files: Vec<FileLink>,
}

impl ReportInput {
    /// The parts a design folder provides, taken from its files as [`Design::to_files`] made
    /// them, held in `files` under the folder `prefix` ("" for the top, or e.g. "design"):
    /// target, shadow, cumulative shadows and layer images with captions, metrics and
    /// provenance (method, seed, iterations, seconds) from `design.json`, set-up rows from
    /// `scene`, and links to every file of `files`. Missing files leave their parts empty.
    /// The caller adds the title, convergence log and fabrication rows.
    ///
    /// [`Design::to_files`]: crate::design::Design::to_files
    pub fn from_design_files(scene: &Scene, files: &FileSet, prefix: &str) -> ReportInput {
        let at = |rel: &str| {
            if prefix.is_empty() {
                rel.to_string()
            } else {
                format!("{}/{rel}", prefix.trim_end_matches('/'))
            }
        };
        let get = |rel: &str| files.get(&at(rel)).map(<[u8]>::to_vec);
        let order = scene.layers_top_down();
        let cumulative = (0..order.len())
            .filter_map(|n| {
                let engaged: Vec<String> = order[..=n].iter().map(|k| k.to_string()).collect();
                Some(Picture {
                    label: format!(
                        "layer{} {}",
                        if n == 0 { "" } else { "s" },
                        engaged.join(", ")
                    ),
                    png: get(&format!("cumulative/{n:02}.png"))?,
                })
            })
            .collect();
        let layers = scene
            .layers
            .iter()
            .enumerate()
            .filter_map(|(k, l)| {
                Some(Picture {
                    label: format!(
                        "layer {k} · z {} mm · {}×{}",
                        fmt_mm(l.z),
                        l.cells[0],
                        l.cells[1]
                    ),
                    png: get(&crate::design::layer_path(k))?,
                })
            })
            .collect();
        let json: Option<serde_json::Value> = files
            .get(&at("design.json"))
            .and_then(|b| serde_json::from_slice(b).ok());
        let field = |key: &str| {
            json.as_ref()
                .and_then(|j| j.get("provenance"))
                .and_then(|p| p.get(key))
        };
        let metrics = json
            .as_ref()
            .and_then(|j| j.get("metrics"))
            .and_then(|m| serde_json::from_value(m.clone()).ok());
        let lights = match &scene.lights {
            Lights::Grid(g) => format!(
                "{} × {} grid, {} × {} mm at z {} mm",
                g.count[0],
                g.count[1],
                fmt_mm(g.size[0]),
                fmt_mm(g.size[1]),
                fmt_mm(g.z)
            ),
            Lights::Points(p) => format!("{} point lights", p.len()),
        };
        let s = &scene.screen;
        let mut setup = vec![
            (
                "Screen".to_string(),
                format!(
                    "{} × {} mm, {} × {} px",
                    fmt_mm(s.size[0]),
                    fmt_mm(s.size[1]),
                    s.pixels[0],
                    s.pixels[1]
                ),
            ),
            ("Lights".to_string(), lights),
        ];
        for (k, l) in scene.layers.iter().enumerate() {
            setup.push((
                format!("Layer {k}"),
                format!(
                    "z {} mm, {} × {} mm, {} × {} cells",
                    fmt_mm(l.z),
                    fmt_mm(l.size[0]),
                    fmt_mm(l.size[1]),
                    l.cells[0],
                    l.cells[1]
                ),
            ));
        }
        ReportInput {
            target_png: get("target.png"),
            shadow_png: get("shadow.png"),
            cumulative,
            layers,
            metrics,
            method: field("method").and_then(|v| v.as_str()).map(str::to_string),
            seed: field("seed").and_then(|v| v.as_u64()),
            iterations: field("iterations").and_then(|v| v.as_u64()),
            seconds: field("seconds").and_then(|v| v.as_f64()),
            scene: setup,
            files: file_links(files),
            ..ReportInput::default()
        }
    }
}

/// Links to every file of `files` with its size, sorted by path.
pub fn file_links(files: &FileSet) -> Vec<FileLink> {
    let mut links: Vec<FileLink> = files
        .files
        .iter()
        .map(|(path, bytes)| FileLink {
            path: path.clone(),
            bytes: Some(bytes.len() as u64),
        })
        .collect();
    links.sort_by(|a, b| a.path.cmp(&b.path));
    links
}

/// Millimetres without trailing zeros, at most two decimals (300, 333.33, 3.2).
fn fmt_mm(v: f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// A captioned PNG.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Picture {
    pub label: String,
    pub png: Vec<u8>,
}

/// One point of the convergence log.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ConvergencePoint {
    pub iteration: u64,
    pub seconds: f64,
    /// The energy the method minimises (its own model).
    pub energy: f64,
    /// PSNR of the physical image against the target.
    pub psnr_db: f64,
}

impl From<&crate::optimize::Step> for ConvergencePoint {
    fn from(s: &crate::optimize::Step) -> ConvergencePoint {
        ConvergencePoint {
            iteration: s.iteration as u64,
            seconds: s.seconds,
            energy: s.energy,
            psnr_db: s.psnr_db,
        }
    }
}

/// One STL file of the export.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StlRow {
    /// Path relative to the report (becomes a link).
    pub file: String,
    pub triangles: u64,
    pub bytes: u64,
}

/// The physical size of one thing to fabricate.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PrintSize {
    /// What it is, e.g. "layer 0 (z 300 mm)" or "sheet 1 (A4)".
    pub item: String,
    pub width_mm: f64,
    pub height_mm: f64,
    pub thickness_mm: Option<f64>,
}

/// A link to an output file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FileLink {
    /// Path relative to the report's folder, `/`-separated.
    pub path: String,
    /// File size, shown beside the link when known.
    pub bytes: Option<u64>,
}

/// Largest edge, in CSS pixels, of the two main pictures and of the strip pictures. Pictures are
/// scaled up by a whole factor so their cells stay square and crisp.
const MAIN_PX: u32 = 512;
const STRIP_PX: u32 = 256;
/// More points than this in the convergence log are thinned out (evenly, keeping both ends).
const MAX_PLOT_POINTS: usize = 400;

/// The report page for `input`, as UTF-8 HTML.
pub fn html(input: &ReportInput) -> String {
    let version = env!("CARGO_PKG_VERSION");
    let title = if input.title.trim().is_empty() {
        "Soft shadow"
    } else {
        input.title.as_str()
    };
    fill(
        TEMPLATE,
        &[
            ("version", Slot::Text(version)),
            ("title", Slot::Text(title)),
            ("subtitle", Slot::Text(&subtitle(input))),
            ("chips", Slot::Html(&chips(input))),
            ("comparison", Slot::Html(&comparison(input))),
            (
                "cumulative",
                Slot::Html(&strip(
                    &input.cumulative,
                    "",
                    "No cumulative shadows in this run.",
                )),
            ),
            (
                "layers",
                Slot::Html(&strip(
                    &input.layers,
                    "layer",
                    "No layer images in this run.",
                )),
            ),
            ("convergence", Slot::Html(&convergence(&input.convergence))),
            ("metrics", Slot::Html(&metrics(input))),
            ("fabrication", Slot::Html(&fabrication(input))),
            ("files", Slot::Html(&files(&input.files))),
        ],
    )
}

/// What goes into a placeholder: text to escape, or a fragment that is already HTML.
enum Slot<'a> {
    Text(&'a str),
    Html(&'a str),
}

/// Replace each `{{name}}` of `template` by its slot, in one pass (filled-in text is never
/// scanned again, so a title containing `{{` stays as it is). An unknown name is a bug in the
/// template; the tests check that none is left.
fn fill(template: &str, slots: &[(&str, Slot)]) -> String {
    let mut out = String::with_capacity(template.len() * 2);
    let mut rest = template;
    while let Some(start) = rest.find("{{") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let Some(end) = after.find("}}") else {
            break;
        };
        let name = after[..end].trim();
        match slots.iter().find(|(n, _)| *n == name) {
            Some((_, Slot::Text(t))) => out.push_str(&escape(t)),
            Some((_, Slot::Html(h))) => out.push_str(h),
            None => out.push_str(&rest[start..start + 2 + end + 2]),
        }
        rest = &after[end + 2..];
    }
    out.push_str(rest);
    out
}

/// Escape text for HTML content and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for ch in text.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Percent-encode a relative path for an `href`: only unreserved characters and `/` stay, so
/// `:` and `//` cannot turn a file name into a link off this machine.
fn href(path: &str) -> String {
    let mut out = String::with_capacity(path.len());
    for &b in path.as_bytes() {
        if b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.' | b'~' | b'/') {
            out.push(b as char);
        } else {
            let _ = write!(out, "%{b:02X}");
        }
    }
    out
}

/// Width and height from a PNG's IHDR chunk, if the bytes are a PNG.
fn png_size(png: &[u8]) -> Option<(u32, u32)> {
    const SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";
    if png.len() < 24 || &png[..8] != SIGNATURE || &png[12..16] != b"IHDR" {
        return None;
    }
    let w = u32::from_be_bytes(png[16..20].try_into().ok()?);
    let h = u32::from_be_bytes(png[20..24].try_into().ok()?);
    (w > 0 && h > 0).then_some((w, h))
}

/// An `<img>` of a PNG, scaled up by the largest whole factor that keeps its longer edge within
/// `box_px`. Scaled pictures get the class `px` (hard pixel edges); unscaled ones keep smooth
/// down-sampling for narrow windows. `class` adds more classes.
fn img(png: &[u8], alt: &str, class: &str, box_px: u32) -> String {
    let (size, scaled) = match png_size(png) {
        Some((w, h)) => {
            let k = (box_px / w.max(h)).max(1);
            (format!(" width=\"{}\" height=\"{}\"", w * k, h * k), k > 1)
        }
        None => (String::new(), false),
    };
    let class = match (scaled, class.is_empty()) {
        (true, true) => "px".to_string(),
        (true, false) => format!("px {class}"),
        (false, _) => class.to_string(),
    };
    format!(
        "<img class=\"{}\" alt=\"{}\"{} src=\"data:image/png;base64,{}\">",
        escape(&class),
        escape(alt),
        size,
        base64(png)
    )
}

fn empty(note: &str) -> String {
    format!("<p class=\"empty\">{}</p>", escape(note))
}

fn subtitle(input: &ReportInput) -> String {
    let mut parts = Vec::new();
    if let Some(m) = &input.method {
        parts.push(format!("method {m}"));
    }
    if let Some(s) = input.seed {
        parts.push(format!("seed {s}"));
    }
    if let Some(i) = input.iterations {
        parts.push(format!("{i} iterations"));
    }
    if !input.layers.is_empty() {
        let n = input.layers.len();
        parts.push(format!("{n} layer{}", if n == 1 { "" } else { "s" }));
    }
    if parts.is_empty() {
        "softshadow report".into()
    } else {
        parts.join(" · ")
    }
}

fn chips(input: &ReportInput) -> String {
    let mut out = String::new();
    let mut chip = |value: String, name: &str| {
        let _ = write!(
            out,
            "<div class=\"chip\"><b>{}</b><span>{}</span></div>",
            escape(&value),
            escape(name)
        );
    };
    if let Some(m) = &input.metrics {
        chip(format!("{:.2} dB", m.psnr_db), "PSNR");
        chip(format!("{:.3}", m.ssim), "SSIM");
    }
    if let Some(s) = input.seconds {
        chip(seconds(s), "time");
    }
    out
}

fn seconds(s: f64) -> String {
    if s < 60.0 {
        format!("{s:.1} s")
    } else {
        format!("{}:{:04.1} min", (s / 60.0).floor() as u64, s % 60.0)
    }
}

fn comparison(input: &ReportInput) -> String {
    let mut out = String::from("<div class=\"pair\">");
    for (png, caption) in [
        (&input.target_png, "Target"),
        (&input.shadow_png, "Physical shadow"),
    ] {
        out.push_str("<figure>");
        match png {
            Some(p) => out.push_str(&img(p, caption, "", MAIN_PX)),
            None => out.push_str(&empty(&format!(
                "No {} in this run.",
                caption.to_lowercase()
            ))),
        }
        let _ = write!(out, "<figcaption>{}</figcaption></figure>", escape(caption));
    }
    out.push_str("</div>");
    out
}

fn strip(pictures: &[Picture], class: &str, none: &str) -> String {
    if pictures.is_empty() {
        return empty(none);
    }
    let mut out = String::from("<div class=\"strip\">");
    for p in pictures {
        let _ = write!(
            out,
            "<figure>{}<figcaption>{}</figcaption></figure>",
            img(&p.png, &p.label, class, STRIP_PX),
            escape(&p.label)
        );
    }
    out.push_str("</div>");
    out
}

fn convergence(points: &[ConvergencePoint]) -> String {
    let points: Vec<&ConvergencePoint> = thin(points, MAX_PLOT_POINTS);
    let psnr: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.iteration as f64, p.psnr_db))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    let energy: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.iteration as f64, p.energy))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    if psnr.is_empty() && energy.is_empty() {
        return empty("No convergence log in this run.");
    }
    format!(
        "<div class=\"charts\"><figure>{}</figure><figure>{}</figure></div>",
        line_chart("Physical PSNR (dB)", "iteration", &psnr),
        line_chart("Energy (method's model)", "iteration", &energy)
    )
}

/// At most `max` of `items`, evenly spaced, first and last kept.
fn thin<T>(items: &[T], max: usize) -> Vec<&T> {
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

fn tick_label(v: f64, step: f64) -> String {
    if step >= 1e4 {
        format!("{:.0}k", v / 1e3)
    } else if step >= 1.0 {
        format!("{v:.0}")
    } else {
        let decimals = (-step.log10().floor()).clamp(0.0, 6.0) as usize;
        format!("{v:.decimals$}")
    }
}

/// Axis range with nice ends and its tick step; a flat series gets a band around its value.
fn axis(lo: f64, hi: f64) -> (f64, f64, f64) {
    let (lo, hi) = if hi - lo > 1e-12 * hi.abs().max(1.0) {
        (lo, hi)
    } else {
        let pad = (lo.abs() * 0.05).max(0.5);
        (lo - pad, hi + pad)
    };
    let step = nice_step(hi - lo);
    ((lo / step).floor() * step, (hi / step).ceil() * step, step)
}

/// An inline SVG line chart (no `xmlns`: HTML parses inline SVG without it, and the page then
/// names no URL at all). Coordinates have one decimal so the text is deterministic.
fn line_chart(title: &str, x_label: &str, pts: &[(f64, f64)]) -> String {
    const W: f64 = 520.0;
    const H: f64 = 280.0;
    const L: f64 = 62.0;
    const R: f64 = 16.0;
    const T: f64 = 30.0;
    const B: f64 = 44.0;
    let mut s = format!(
        "<svg class=\"chart\" viewBox=\"0 0 {W} {H}\" width=\"{W}\" height=\"{H}\" role=\"img\" \
         aria-label=\"{}\"><text class=\"title\" x=\"{L}\" y=\"18\">{}</text>",
        escape(title),
        escape(title)
    );
    if pts.is_empty() {
        let _ = write!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">no data</text></svg>",
            W / 2.0,
            H / 2.0
        );
        return s;
    }
    let fold = |f: fn(f64, f64) -> f64, init: f64, sel: fn(&(f64, f64)) -> f64| {
        pts.iter().map(sel).fold(init, f)
    };
    let (x0, x1, xs) = axis(
        fold(f64::min, f64::INFINITY, |p| p.0).min(0.0),
        fold(f64::max, f64::NEG_INFINITY, |p| p.0),
    );
    let (y0, y1, ys) = axis(
        fold(f64::min, f64::INFINITY, |p| p.1),
        fold(f64::max, f64::NEG_INFINITY, |p| p.1),
    );
    let px = |x: f64| L + (x - x0) / (x1 - x0) * (W - L - R);
    let py = |y: f64| H - B - (y - y0) / (y1 - y0) * (H - T - B);
    let mut y = y0;
    while y <= y1 + ys * 1e-6 {
        let _ = write!(
            s,
            "<line class=\"grid\" x1=\"{L}\" x2=\"{:.1}\" y1=\"{v:.1}\" y2=\"{v:.1}\"/>\
             <text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
            W - R,
            L - 6.0,
            py(y) + 4.0,
            tick_label(y, ys),
            v = py(y)
        );
        y += ys;
    }
    let mut x = x0;
    while x <= x1 + xs * 1e-6 {
        let _ = write!(
            s,
            "<line class=\"axis\" x1=\"{v:.1}\" x2=\"{v:.1}\" y1=\"{:.1}\" y2=\"{:.1}\"/>\
             <text x=\"{v:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
            H - B,
            H - B + 4.0,
            H - B + 18.0,
            tick_label(x, xs),
            v = px(x)
        );
        x += xs;
    }
    let _ = write!(
        s,
        "<line class=\"axis\" x1=\"{L}\" x2=\"{:.1}\" y1=\"{b:.1}\" y2=\"{b:.1}\"/>\
         <line class=\"axis\" x1=\"{L}\" x2=\"{L}\" y1=\"{T}\" y2=\"{b:.1}\"/>\
         <text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text><polyline class=\"line\" points=\"",
        W - R,
        (L + W - R) / 2.0,
        H - 8.0,
        escape(x_label),
        b = H - B
    );
    for (i, &(x, y)) in pts.iter().enumerate() {
        let sep = if i == 0 { "" } else { " " };
        let _ = write!(s, "{sep}{:.1},{:.1}", px(x), py(y));
    }
    s.push_str("\"/></svg>");
    s
}

/// A two-column table of label/value rows under a heading.
fn rows_table(heading: &str, rows: &[(String, String)]) -> String {
    let mut out = format!("<div><h3>{}</h3><table><tbody>", escape(heading));
    for (k, v) in rows {
        let _ = write!(
            out,
            "<tr><th>{}</th><td class=\"v\">{}</td></tr>",
            escape(k),
            escape(v)
        );
    }
    out.push_str("</tbody></table></div>");
    out
}

fn metrics(input: &ReportInput) -> String {
    let mut quality = Vec::new();
    if let Some(m) = &input.metrics {
        quality.push(("PSNR".to_string(), format!("{:.2} dB", m.psnr_db)));
        quality.push(("SSIM".to_string(), format!("{:.4}", m.ssim)));
        quality.push((
            "Energy (squared error)".to_string(),
            format!("{:.2}", m.energy),
        ));
    }
    let mut run = Vec::new();
    if let Some(m) = &input.method {
        run.push(("Method".to_string(), m.clone()));
    }
    if let Some(s) = input.seed {
        run.push(("Seed".to_string(), s.to_string()));
    }
    if let Some(i) = input.iterations {
        run.push(("Iterations".to_string(), i.to_string()));
    }
    if let Some(s) = input.seconds {
        run.push(("Time".to_string(), seconds(s)));
    }
    let mut out = String::new();
    for (heading, rows) in [
        ("Quality", &quality),
        ("Run", &run),
        ("Set-up", &input.scene),
        ("Post-processing", &input.postprocess),
    ] {
        if !rows.is_empty() {
            out.push_str(&rows_table(heading, rows));
        }
    }
    if out.is_empty() {
        out = empty("No metrics in this run.");
    }
    out
}

/// A byte count for people: B, KiB or MiB with one decimal.
fn human_bytes(n: u64) -> String {
    if n < 1024 {
        format!("{n} B")
    } else if n < 1024 * 1024 {
        format!("{:.1} KiB", n as f64 / 1024.0)
    } else {
        format!("{:.1} MiB", n as f64 / (1024.0 * 1024.0))
    }
}

fn mm(v: f64) -> String {
    format!("{v:.1}")
}

fn fabrication(input: &ReportInput) -> String {
    let mut out = String::from("<div class=\"tables\">");
    let mut any = false;
    if !input.stl.is_empty() {
        any = true;
        out.push_str(
            "<div><h3>Layer meshes (STL)</h3><table><thead><tr><th>File</th>\
             <th class=\"n\">Triangles</th><th class=\"n\">Size</th></tr></thead><tbody>",
        );
        for r in &input.stl {
            let _ = write!(
                out,
                "<tr><td><a href=\"{}\">{}</a></td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
                escape(&href(&r.file)),
                escape(&r.file),
                r.triangles,
                human_bytes(r.bytes)
            );
        }
        out.push_str("</tbody></table></div>");
    }
    if !input.print_sizes.is_empty() {
        any = true;
        out.push_str(
            "<div><h3>Print sizes</h3><table><thead><tr><th>Part</th>\
             <th class=\"n\">Size (mm)</th><th class=\"n\">Thickness (mm)</th></tr>\
             </thead><tbody>",
        );
        for p in &input.print_sizes {
            let _ = write!(
                out,
                "<tr><td>{}</td><td class=\"n\">{} × {}</td><td class=\"n\">{}</td></tr>",
                escape(&p.item),
                mm(p.width_mm),
                mm(p.height_mm),
                p.thickness_mm.map(mm).unwrap_or_else(|| "–".into())
            );
        }
        out.push_str("</tbody></table></div>");
    }
    if !input.open_area_lost.is_empty() {
        any = true;
        out.push_str(
            "<div><h3>Open area lost to growth</h3><table><thead><tr><th>Layer</th>\
             <th class=\"n\">Open area lost</th></tr></thead><tbody>",
        );
        for (layer, f) in &input.open_area_lost {
            let _ = write!(
                out,
                "<tr><td>{}</td><td class=\"n\">{:.2} %</td></tr>",
                escape(layer),
                f * 100.0
            );
        }
        out.push_str("</tbody></table></div>");
    }
    if !input.lego_parts.is_empty() {
        any = true;
        out.push_str(
            "<div><h3>LEGO parts</h3><table><thead><tr><th>Part</th><th class=\"n\">Count</th>\
             </tr></thead><tbody>",
        );
        for (part, n) in &input.lego_parts {
            let _ = write!(
                out,
                "<tr><td>{}</td><td class=\"n\">{n}</td></tr>",
                escape(part)
            );
        }
        let total: u64 = input.lego_parts.iter().map(|(_, n)| n).sum();
        let _ = write!(
            out,
            "<tr><th>Total</th><td class=\"n\"><b>{total}</b></td></tr></tbody></table></div>"
        );
    }
    out.push_str("</div>");
    if any {
        out
    } else {
        empty("This run made no fabrication files.")
    }
}

fn files(files: &[FileLink]) -> String {
    if files.is_empty() {
        return empty("No files listed.");
    }
    let mut out = String::from("<ul class=\"files\">");
    for f in files {
        let size = f
            .bytes
            .map(|b| format!(" <small>{}</small>", human_bytes(b)))
            .unwrap_or_default();
        let _ = write!(
            out,
            "<li><a href=\"{}\">{}</a>{size}</li>",
            escape(&href(&f.path)),
            escape(&f.path)
        );
    }
    out.push_str("</ul>");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2×1 gray PNG (one black, one white pixel).
    fn tiny_png() -> Vec<u8> {
        crate::imageio::encode_gray_png(2, 1, &[0, 255])
    }

    fn full() -> ReportInput {
        let pic = |label: &str| Picture {
            label: label.into(),
            png: tiny_png(),
        };
        ReportInput {
            title: "Horse".into(),
            target_png: Some(tiny_png()),
            shadow_png: Some(tiny_png()),
            cumulative: vec![pic("layer 0"), pic("layers 0–1")],
            layers: vec![pic("layer 0 · z 300 mm"), pic("layer 1 · z 200 mm")],
            convergence: (0..10)
                .map(|i| ConvergencePoint {
                    iteration: i * 100,
                    seconds: i as f64 * 0.5,
                    energy: 1000.0 / (i + 1) as f64,
                    psnr_db: 10.0 + i as f64,
                })
                .collect(),
            metrics: Some(Metrics {
                psnr_db: 21.347,
                ssim: 0.61234,
                energy: 123.4,
            }),
            method: Some("paper".into()),
            seed: Some(7),
            iterations: Some(812),
            seconds: Some(9.71),
            scene: vec![("Lights".into(), "64 × 64".into())],
            postprocess: vec![("Cells changed".into(), "12".into())],
            stl: vec![StlRow {
                file: "stl/layer-00.stl".into(),
                triangles: 5000,
                bytes: 250_084,
            }],
            print_sizes: vec![PrintSize {
                item: "layer 0".into(),
                width_mm: 300.0,
                height_mm: 300.0,
                thickness_mm: Some(1.5),
            }],
            open_area_lost: vec![("layer 0".into(), 0.0312)],
            lego_parts: vec![("Brick 1 × 2".into(), 40), ("Plate 2 × 4".into(), 8)],
            files: vec![
                FileLink {
                    path: "design.json".into(),
                    bytes: Some(2048),
                },
                FileLink {
                    path: "stl/layer-00.stl".into(),
                    bytes: None,
                },
            ],
        }
    }

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), coded, "{plain:?}");
        }
        assert_eq!(base64(&[0xff, 0xfe, 0xfd]), "//79");
    }

    #[test]
    fn text_is_escaped_everywhere() {
        let evil = "<script>alert('x')</script> & \"q\"";
        let mut input = full();
        input.title = evil.into();
        input.method = Some(evil.into());
        input.layers[0].label = evil.into();
        input.lego_parts[0].0 = evil.into();
        input.files[0].path = evil.into();
        input.scene[0].1 = evil.into();
        let page = html(&input);
        assert!(!page.contains("<script"), "unescaped markup in the page");
        assert!(
            page.contains("&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt; &amp; &quot;q&quot;")
        );
    }

    #[test]
    fn every_section_is_present_and_filled() {
        let page = html(&full());
        assert!(
            !page.contains("{{"),
            "a template placeholder was left unfilled"
        );
        for id in [
            "shadow",
            "cumulative",
            "layers",
            "convergence",
            "metrics",
            "fabrication",
            "files",
        ] {
            assert!(page.contains(&format!("<section id=\"{id}\">")), "{id}");
        }
        for needle in [
            "<h1>Horse</h1>",
            "21.35 dB",
            "0.6123",
            "9.7 s",
            "paper",
            "<td class=\"v\">7</td>",
            "Layer meshes (STL)",
            "<td class=\"n\">5000</td>",
            "244.2 KiB",
            "300.0 × 300.0",
            "3.12 %",
            "Brick 1 × 2",
            "<b>48</b>",
            "<a href=\"design.json\">design.json</a>",
            "<polyline class=\"line\"",
            "layers 0–1",
        ] {
            assert!(page.contains(needle), "missing {needle:?}");
        }
        // Two main pictures, two cumulative, two layers: all embedded, scaled 256× (2 px wide
        // into a 512 box) with crisp pixels.
        assert_eq!(page.matches("src=\"data:image/png;base64,").count(), 6);
        assert!(page.contains("class=\"px\" alt=\"Target\" width=\"512\" height=\"256\""));
        assert!(!page.contains("class=\"empty\""));
    }

    #[test]
    fn missing_parts_say_so() {
        let page = html(&ReportInput::default());
        assert!(!page.contains("{{"));
        for note in [
            "No target in this run.",
            "No physical shadow in this run.",
            "No cumulative shadows in this run.",
            "No layer images in this run.",
            "No convergence log in this run.",
            "No metrics in this run.",
            "This run made no fabrication files.",
            "No files listed.",
        ] {
            assert!(page.contains(note), "{note}");
        }
    }

    #[test]
    fn no_external_references() {
        let mut input = full();
        // A file name that looks like a URL must stay a relative link.
        input.files.push(FileLink {
            path: "http://example.com/x y.stl".into(),
            bytes: None,
        });
        let page = html(&input);
        assert!(page.contains("href=\"http%3A//example.com/x%20y.stl\""));
        let without_that_text = page.replace(">http://example.com/x y.stl<", "><");
        let lower = without_that_text.to_lowercase();
        for bad in [
            "http:", "https:", "//", "url(", "@import", "<script", "<link",
        ] {
            let hits: Vec<_> = lower.match_indices(bad).collect();
            // `//` occurs only inside base64 data and the percent-encoded href above.
            if bad == "//" {
                for (i, _) in hits {
                    let before = &lower[..i];
                    let in_data = before.rfind("base64,") > before.rfind('"');
                    let in_href = lower[i.saturating_sub(7)..i].ends_with("http%3a");
                    assert!(in_data || in_href, "stray // at {i}");
                }
            } else {
                assert!(hits.is_empty(), "page refers to {bad}");
            }
        }
        for (i, _) in page.match_indices("src=\"") {
            assert!(
                page[i + 5..].starts_with("data:"),
                "a src that is not a data URI"
            );
        }
    }

    #[test]
    fn same_input_same_page() {
        assert_eq!(html(&full()), html(&full()));
    }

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
    }

    #[test]
    fn design_files_fill_pictures_metrics_and_provenance() {
        use crate::design::Design;
        let scene = crate::scene::preset("small").unwrap();
        let renderer = crate::Renderer::new(&scene);
        let mut layers: Vec<_> = scene
            .layers
            .iter()
            .map(crate::LayerGrid::open_for)
            .collect();
        layers[1].flip(5);
        let mut provenance = serde_json::Map::new();
        provenance.insert("method".into(), "paper".into());
        provenance.insert("seed".into(), 3.into());
        provenance.insert("iterations".into(), 40.into());
        provenance.insert("seconds".into(), 1.5.into());
        let design = Design {
            target: Some(vec![0.5; scene.pixel_count()]),
            scene: scene.clone(),
            layers,
            provenance,
            extra: serde_json::Map::new(),
        };
        let mut files = FileSet::new();
        files.merge("design", design.to_files(&renderer));
        files.add("stl/layer-00.stl", vec![0; 84]);
        let input = ReportInput::from_design_files(&scene, &files, "design/");
        assert_eq!(input.target_png.as_deref(), files.get("design/target.png"));
        assert_eq!(input.shadow_png.as_deref(), files.get("design/shadow.png"));
        assert_eq!(input.layers.len(), 3);
        assert_eq!(input.layers[0].label, "layer 0 · z 300 mm · 32×32");
        assert_eq!(input.layers[1].label, "layer 1 · z 200 mm · 32×32");
        let captions: Vec<&str> = input.cumulative.iter().map(|p| p.label.as_str()).collect();
        assert_eq!(captions, ["layer 0", "layers 0, 1", "layers 0, 1, 2"]);
        assert_eq!(input.metrics, design.metrics(&renderer));
        assert_eq!(input.method.as_deref(), Some("paper"));
        assert_eq!(
            (input.seed, input.iterations, input.seconds),
            (Some(3), Some(40), Some(1.5))
        );
        assert!(
            input
                .scene
                .iter()
                .any(|(k, v)| k == "Layer 2" && v.contains("366.67 × 366.67 mm"))
        );
        let paths: Vec<&str> = input.files.iter().map(|f| f.path.as_str()).collect();
        assert!(paths.windows(2).all(|w| w[0] < w[1]), "sorted");
        assert!(paths.contains(&"design/design.json") && paths.contains(&"stl/layer-00.stl"));
        assert_eq!(input.files.len(), files.files.len());
        // The page of a design alone has its pictures and says the rest is missing.
        let page = html(&input);
        assert_eq!(page.matches("src=\"data:image/png;base64,").count(), 8);
        assert!(page.contains("This run made no fabrication files."));
    }

    #[test]
    fn png_size_reads_ihdr() {
        assert_eq!(png_size(&tiny_png()), Some((2, 1)));
        assert_eq!(png_size(b"not a png at all, really not"), None);
        // A picture we cannot size still embeds, without width/height.
        let tag = img(b"junk", "a", "", 512);
        assert!(tag.starts_with("<img class=\"\" alt=\"a\" src=\"data:image/png;base64,"));
    }
}
