//! The page: the template filled with escaped text and built fragments, and the helpers every
//! section uses to write safe HTML (escaping, `data:` images, relative links).

use std::fmt::Write as _;

use base64::Engine as _;

use super::ReportInput;
use super::sections::{
    chips, comparison, convergence, fabrication, files, metrics, strip, subtitle,
};
use crate::design::Png;

/// The page skeleton, compiled in so the binary needs no files beside it.
const TEMPLATE: &str = include_str!("../../templates/report.html");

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
                    if input.lightings.is_empty() {
                        "No cumulative shadows in this run."
                    } else {
                        "No cumulative shadows: a design with light groups shows each lighting's shadow above."
                    },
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
            (
                "build_it",
                Slot::Html(&super::build_it::build_it(input.build_it.as_ref())),
            ),
            ("lamp", Slot::Html(&super::lamp::lamp(input.lamp.as_ref()))),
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
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// Percent-encode a relative path for an `href`: only unreserved characters and `/` stay, so
/// `:` and `//` cannot turn a file name into a link off this machine.
pub(super) fn href(path: &str) -> String {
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

/// An `<img>` of a PNG, scaled up by the largest whole factor that keeps its longer edge within
/// `box_px`. Scaled pictures get the class `px` (hard pixel edges); unscaled ones keep smooth
/// down-sampling for narrow windows. `class` adds more classes.
pub(super) fn img(png: &Png, alt: &str, class: &str, box_px: u32) -> String {
    let (w, h) = (png.width, png.height);
    let (size, scaled) = if w > 0 && h > 0 {
        let k = (box_px / w.max(h)).max(1);
        (format!(" width=\"{}\" height=\"{}\"", w * k, h * k), k > 1)
    } else {
        (String::new(), false)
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
        base64(&png.bytes)
    )
}

pub(super) fn empty(note: &str) -> String {
    format!("<p class=\"empty\">{}</p>", escape(note))
}
