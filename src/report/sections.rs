//! The fragment of each section of the page: subtitle, chips, pictures, convergence charts,
//! metrics tables, fabrication tables and the file list. Every caller text goes through
//! [`escape`]; numbers are written by [`crate::format`].

use std::fmt::Write as _;

use super::page::{empty, escape, href, img};
use super::{ConvergencePoint, FileLink, Picture, ReportInput};
use crate::chart::{line_chart, thin};
use crate::format;

/// Largest edge, in CSS pixels, of the two main pictures and of the strip pictures. Pictures are
/// scaled up by a whole factor so their cells stay square and crisp.
const MAIN_PX: u32 = 512;
const STRIP_PX: u32 = 256;
/// Largest edge of a lighting's pictures (three side by side).
const LIGHTING_PX: u32 = 320;
/// More points than this in the convergence log are thinned out (evenly, keeping both ends).
const MAX_PLOT_POINTS: usize = 400;

pub(super) fn subtitle(input: &ReportInput) -> String {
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

pub(super) fn chips(input: &ReportInput) -> String {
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
        chip(format!("{:.2} dB", m.psnr_db), "PSNR (linear)");
        chip(format!("{:.2} dB", m.psnr_srgb_db), "PSNR (sRGB-encoded)");
        chip(format!("{:.3}", m.ssim_srgb), "SSIM (sRGB-encoded)");
    }
    for (l, v) in input.lightings.iter().enumerate() {
        chip(
            format!("{:.2} dB", v.psnr_db),
            &format!("PSNR lighting {l}"),
        );
    }
    if let Some(s) = input.seconds {
        chip(format::duration(s), "time");
    }
    out
}

pub(super) fn comparison(input: &ReportInput) -> String {
    if !input.lightings.is_empty() {
        return lightings(input);
    }
    let mut out = String::from("<div class=\"pair\">");
    let mut shown = vec![(&input.target_png, "Target")];
    if input.ideal_png.is_some() {
        shown.push((&input.shadow_png, "Physical shadow as built"));
        shown.push((&input.ideal_png, "Ideal layers (zero thickness)"));
    } else {
        shown.push((&input.shadow_png, "Physical shadow"));
    }
    if input.brightest_png.is_some() {
        shown.push((
            &input.brightest_png,
            "Brightest image the lights can make (no layers)",
        ));
    }
    for (png, caption) in shown {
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

/// A design with light groups: per lighting its target, its predicted shadow and the LEDs
/// that cast it, side by side, with its figures below.
fn lightings(input: &ReportInput) -> String {
    let mut out = String::new();
    for v in &input.lightings {
        let _ = write!(out, "<h3>{}</h3><div class=\"pair\">", escape(&v.name));
        let mut shown = vec![&v.target, &v.shadow];
        shown.extend(v.pattern.as_ref());
        for p in shown {
            let _ = write!(
                out,
                "<figure>{}<figcaption>{}</figcaption></figure>",
                img(&p.png, &p.label, "", LIGHTING_PX),
                escape(&p.label)
            );
        }
        out.push_str("</div>");
        out.push_str(&rows_table("Figures", &v.rows));
    }
    out
}

pub(super) fn strip(pictures: &[Picture], class: &str, none: &str) -> String {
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

pub(super) fn convergence(points: &[ConvergencePoint]) -> String {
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

pub(super) fn metrics(input: &ReportInput) -> String {
    let mut quality = Vec::new();
    if let Some(m) = &input.metrics {
        // Linear: irradiance against the linear target, what the optimiser matches (and the
        // figure of designs made before colour management); sRGB-encoded: what a viewer
        // compares on a screen (docs/colour-management.md).
        quality.push((
            "PSNR, linear (irradiance vs linear target)".to_string(),
            format!("{:.2} dB", m.psnr_db),
        ));
        quality.push(("SSIM, linear".to_string(), format!("{:.4}", m.ssim)));
        quality.push((
            "PSNR, sRGB-encoded (as viewed)".to_string(),
            format!("{:.2} dB", m.psnr_srgb_db),
        ));
        quality.push((
            "SSIM, sRGB-encoded".to_string(),
            format!("{:.4}", m.ssim_srgb),
        ));
        quality.push((
            "Mean CIEDE2000 (as grays)".to_string(),
            format!("{:.2}", m.ciede2000_mean),
        ));
        quality.push((
            "Energy (squared linear error)".to_string(),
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
        run.push(("Time".to_string(), format::duration(s)));
    }
    let mut out = String::new();
    for (heading, rows) in [
        ("Quality", &quality),
        ("Run", &run),
        ("Set-up", &input.scene),
        ("Post-processing", &input.postprocess),
        (
            "Build tolerances (PSNR lost, most sensitive first)",
            &input.tolerance,
        ),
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

pub(super) fn fabrication(input: &ReportInput) -> String {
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
                format::bytes(r.bytes)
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
                format::mm1(p.width_mm),
                format::mm1(p.height_mm),
                p.thickness_mm
                    .map(format::mm1)
                    .unwrap_or_else(|| "–".into())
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
    if let Some(sheet) = sheet_as_cut(input) {
        out.push_str(&sheet);
        any = true;
    }
    if any {
        out
    } else {
        empty("This run made no fabrication files.")
    }
}

/// One film sheet as it will be cut: white is cut away, gray the clear film, black the print.
fn sheet_as_cut(input: &ReportInput) -> Option<String> {
    let p = input.sheet.as_ref()?;
    Some(format!(
        "<figure class=\"sheet\">{}<figcaption>{} (white: cut away; gray: clear film; black: \
         printed)</figcaption></figure>",
        img(&p.png, &p.label, "", MAIN_PX),
        escape(&p.label)
    ))
}

pub(super) fn files(files: &[FileLink]) -> String {
    if files.is_empty() {
        return empty("No files listed.");
    }
    let mut out = String::from("<ul class=\"files\">");
    for f in files {
        let size = f
            .bytes
            .map(|b| format!(" <small>{}</small>", format::bytes(b)))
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
