//! Words for a scene text that serde refuses: its messages for a wrong list length, a number
//! that is not finite or a `lights` object of the wrong kind name only a column, so these find
//! the field in the parsed JSON value and say its rule. Used only to explain a syntax error.

/// The first fixed-length list of a scene's text with the wrong number of entries, if any:
/// (field, rule).
pub(super) fn wrong_length(text: &str) -> Option<(String, String)> {
    let v: serde_json::Value = serde_json::from_str(text).ok()?;
    let mut fields: Vec<(String, &serde_json::Value, usize)> = Vec::new();
    for f in ["size", "pixels", "center"] {
        fields.push((format!("screen.{f}"), &v["screen"][f], 2));
    }
    for f in ["size", "count", "center"] {
        fields.push((format!("lights.grid.{f}"), &v["lights"]["grid"][f], 2));
    }
    for (n, p) in v["lights"]["points"]
        .as_array()
        .into_iter()
        .flatten()
        .enumerate()
    {
        fields.push((format!("lights.points[{n}]"), p, 3));
    }
    for (k, l) in v["layers"].as_array().into_iter().flatten().enumerate() {
        for f in ["size", "cells", "center"] {
            fields.push((format!("layers[{k}].{f}"), &l[f], 2));
        }
    }
    fields.into_iter().find_map(|(field, value, n)| {
        let len = value.as_array()?.len();
        (len != n).then(|| (field, format!("must be a list of {n} numbers, found {len}")))
    })
}

/// The first number of a scene's text that is not finite (`NaN`, `Infinity`, which JSON does
/// not have, or one beyond a double's range such as `1e400`), as (field, rule): serde says only
/// "expected value at line 1 column 195" or "number out of range". The field is found by
/// putting a marker string in the number's place and looking for it; where the rest of the
/// text does not parse either, the rule gives the line and column instead. Used only to
/// explain a syntax error.
pub(super) fn non_finite(text: &str) -> Option<(String, String)> {
    let b = text.as_bytes();
    let (mut i, mut bad) = (0, Vec::new());
    while i < b.len() {
        if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
            continue;
        }
        let word = |c: u8| c.is_ascii_alphanumeric() || matches!(c, b'-' | b'+' | b'.');
        if !word(b[i]) {
            i += 1;
            continue;
        }
        let start = i;
        while i < b.len() && word(b[i]) {
            i += 1;
        }
        // Rust reads "NaN", "inf", "Infinity" and "1e400" (as infinity) alike.
        if text[start..i].parse::<f64>().is_ok_and(|v| !v.is_finite()) {
            bad.push(start..i);
        }
    }
    let first = bad.first()?.clone();
    let token = &text[first.clone()];
    let rule = if token.bytes().any(|c| c.is_ascii_digit()) {
        format!("{token} is out of range (not a finite number)")
    } else {
        format!("{token} is not a finite number (JSON has no NaN or infinity)")
    };
    // A string no scene holds (JSON's \u0000 escape), so the search finds only this one.
    const MARK_JSON: &str = "\"\\u0000softshadow-non-finite\"";
    const MARK: &str = "\u{0}softshadow-non-finite";
    let mut patched = String::with_capacity(text.len());
    let mut at = 0;
    for (n, r) in bad.iter().enumerate() {
        patched.push_str(&text[at..r.start]);
        patched.push_str(if n == 0 { MARK_JSON } else { "0" });
        at = r.end;
    }
    patched.push_str(&text[at..]);
    let field = serde_json::from_str::<serde_json::Value>(&patched)
        .ok()
        .and_then(|v| path_to(&v, &|x| x.as_str() == Some(MARK)));
    Some(match field {
        Some(field) => (field, rule),
        None => {
            let line = text[..first.start].matches('\n').count() + 1;
            let column = first.start - text[..first.start].rfind('\n').map_or(0, |n| n + 1) + 1;
            (format!("line {line} column {column}"), rule)
        }
    })
}

/// The path (`layers[0].z`) of the first value of `v` that `hit` accepts, depth first.
fn path_to(v: &serde_json::Value, hit: &dyn Fn(&serde_json::Value) -> bool) -> Option<String> {
    if hit(v) {
        return Some(String::new());
    }
    match v {
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(n, x)| path_to(x, hit).map(|rest| format!("[{n}]{}", dotted(&rest)))),
        serde_json::Value::Object(o) => o
            .iter()
            .find_map(|(k, x)| path_to(x, hit).map(|rest| format!("{k}{}", dotted(&rest)))),
        _ => None,
    }
}

fn dotted(rest: &str) -> String {
    if rest.is_empty() || rest.starts_with('[') {
        rest.to_string()
    } else {
        format!(".{rest}")
    }
}

/// A `lights` object that holds neither or both of `grid` and `points`, as (field, rule):
/// serde's message for it is "expected value" at some column. Used only to explain a syntax
/// error.
pub(super) fn light_kind(text: &str) -> Option<(String, String)> {
    let v: serde_json::Value = serde_json::from_str(text).ok()?;
    let keys: Vec<&String> = v.get("lights")?.as_object()?.keys().collect();
    (keys.len() != 1).then(|| {
        let found = if keys.is_empty() {
            "none".to_string()
        } else {
            keys.iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        (
            "lights".to_string(),
            format!("must hold exactly one of `grid` or `points`, found {found}"),
        )
    })
}
