//! Number formatting for people: the one place that decides how millimetres, seconds, byte
//! counts, decibels and axis ticks are written in reports, plots and command summaries, so the
//! same quantity reads the same everywhere.

/// Millimetres without trailing zeros, at most two decimals (300, 333.33, 3.2).
pub fn mm_short(v: f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// Millimetres with one decimal (print sizes).
pub fn mm1(v: f64) -> String {
    format!("{v:.1}")
}

/// A duration: `9.7 s` under a minute, `2:05.3 min` above.
pub fn duration(s: f64) -> String {
    if s < 60.0 {
        format!("{s:.1} s")
    } else {
        format!("{}:{:04.1} min", (s / 60.0).floor() as u64, s % 60.0)
    }
}

/// A byte count: B, KiB or MiB with one decimal.
pub fn bytes(n: u64) -> String {
    if n < 1024 {
        format!("{n} B")
    } else if n < 1024 * 1024 {
        format!("{:.1} KiB", n as f64 / 1024.0)
    } else {
        format!("{:.1} MiB", n as f64 / (1024.0 * 1024.0))
    }
}

/// The metrics of a physical image against its target, one `name value` line each (what
/// `render` prints).
pub fn metrics_lines(m: &crate::metrics::Metrics) -> String {
    let (p, s, e) = (m.psnr_db, m.ssim, m.energy);
    let (ps, ss, de) = (m.psnr_srgb_db, m.ssim_srgb, m.ciede2000_mean);
    format!(
        "psnr_db {p:.4}\nssim {s:.4}\nenergy {e:.4}\npsnr_srgb_db {ps:.4}\nssim_srgb {ss:.4}\nciede2000_mean {de:.4}\n"
    )
}

/// A PSNR in dB with two decimals; an infinite one (identical images) says so.
pub fn db(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.2} dB")
    } else {
        "∞ (identical)".into()
    }
}

/// An axis tick on a grid of spacing `step`: thousands as `k` for large steps, whole numbers
/// for steps of 1 or more, otherwise as many decimals as the step needs.
pub fn tick(v: f64, step: f64) -> String {
    if step >= 1e4 {
        format!("{:.0}k", v / 1e3)
    } else if step >= 1.0 {
        format!("{v:.0}")
    } else {
        let decimals = (-step.log10().floor()).clamp(0.0, 6.0) as usize;
        format!("{v:.decimals$}")
    }
}

/// A range-end label of any magnitude: two decimals, or scientific notation for very large or
/// very small values.
pub fn tick_any(v: f64) -> String {
    if v.abs() >= 1000.0 || (v != 0.0 && v.abs() < 0.01) {
        format!("{v:.3e}")
    } else {
        format!("{v:.2}")
    }
}

/// Rounded to 1/1000 (seconds in provenance records).
pub fn round3(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// The first paragraph of a multi-line message (a clap error) as one line: its lines up to the
/// first blank or `Usage:` line, trimmed and joined, without a leading `error: `; `None` when
/// that leaves nothing. A list that follows the first line (missing flags) is kept.
pub fn first_paragraph(text: &str) -> Option<String> {
    let parts: Vec<&str> = text
        .lines()
        .take_while(|l| !l.trim().is_empty() && !l.starts_with("Usage:"))
        .map(str::trim)
        .collect();
    let line = parts.join(" ");
    let line = line.trim_start_matches("error: ");
    (!line.is_empty()).then(|| line.to_string())
}

/// The figures of a printed render against its target, one `name value` per line: the printed
/// image's, the continuous cells' with the same beams (`cells_`) and the optimiser's
/// point-sampled prediction (`continuous_`).
pub fn printed_metrics_lines(m: &[crate::metrics::Metrics; 3]) -> String {
    let names = ["", "cells_", "continuous_"];
    let line = |(n, m): (&&str, &crate::metrics::Metrics)| {
        format!("{n}psnr_db {:.4}\n{n}ssim {:.4}\n", m.psnr_db, m.ssim)
    };
    names.iter().zip(m).map(line).collect()
}

/// An optimiser step as the progress display shows it.
pub fn step(s: &crate::optimize::Step) -> String {
    let (i, b, p) = (s.iteration, s.batch, s.psnr_db);
    format!("iteration {i} batch {b} PSNR {p:.2} dB")
}

/// The last line of a command that wrote `files` files to `dir` in `seconds`.
pub fn wrote(files: usize, dir: &std::path::Path, seconds: f64) -> String {
    format!("wrote {files} files to {} in {seconds:.2} s", dir.display())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_format_reads_as_documented() {
        assert_eq!(
            [mm_short(300.0), mm_short(1000.0 / 3.0), mm_short(3.2)],
            ["300", "333.33", "3.2"]
        );
        assert_eq!(mm_short(-0.001), "0");
        assert_eq!([duration(9.71), duration(125.3)], ["9.7 s", "2:05.3 min"]);
        assert_eq!(
            [bytes(12), bytes(250_084), bytes(3 << 20)],
            ["12 B", "244.2 KiB", "3.0 MiB"]
        );
        assert_eq!(
            [db(21.347), db(f64::INFINITY)],
            ["21.35 dB", "∞ (identical)"]
        );
        assert_eq!(
            [tick(20000.0, 1e4), tick(4.0, 2.0), tick(0.25, 0.05)],
            ["20k", "4", "0.25"]
        );
        assert_eq!([tick_any(1234.5), tick_any(0.5)], ["1.234e3", "0.50"]);
        assert_eq!(round3(1.23456), 1.235);
    }

    #[test]
    fn first_paragraph_keeps_a_following_list_and_drops_usage() {
        let e = "error: the following required arguments were not provided:\n  --target <T.png>\n\nUsage: x\n";
        let line = first_paragraph(e).unwrap();
        assert_eq!(
            line,
            "the following required arguments were not provided: --target <T.png>"
        );
        assert_eq!(first_paragraph("\nUsage: x"), None);
    }
}
