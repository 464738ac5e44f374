//! The "Lamp" section: each lighting's LED pattern (as the lights lie, seen from above) beside
//! the shadow it casts, and the sketch's cap. It takes a list, one entry per lighting, so a
//! design with several lightings shows them all.

use std::fmt::Write as _;

use super::Picture;
use super::page::{empty, escape, img};

/// Largest edge, in CSS pixels, of a pattern and of its shadow (`lego-lamp`'s 96-pixel shadow
/// and its 16-LED pattern at 6 pixels a LED both scale ×3).
const BOX_PX: u32 = 288;

/// One lighting of the lamp.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LampLighting {
    pub name: String,
    /// The LEDs' design colours, one pixel per light ([`crate::export::leds::LedPlan::pattern_png`]).
    pub pattern: Picture,
    /// The predicted shadow under this lighting.
    pub shadow: Option<Picture>,
    /// Its estimated draw as the sketch pushes it, A.
    pub current_a: f64,
}

/// What the section shows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Lamp {
    pub lightings: Vec<LampLighting>,
    /// One line on the wiring and the cap, e.g. "256 LEDs, serpentine from the top-left ...".
    pub note: String,
}

/// The section's fragment; `None` says the run has no LED plan.
pub fn lamp(lamp: Option<&Lamp>) -> String {
    let Some(l) = lamp else {
        return empty("No LED plan in this run.");
    };
    let mut out = format!("<p class=\"note\">{}</p>", escape(&l.note));
    if l.lightings.is_empty() {
        out.push_str(&empty("No lightings."));
        return out;
    }
    for (k, lit) in l.lightings.iter().enumerate() {
        let _ = write!(
            out,
            "<h3>Lighting {k}: {} <small>({:.2} A as capped)</small></h3><div class=\"pair\">",
            escape(&lit.name),
            lit.current_a
        );
        let _ = write!(
            out,
            "<figure>{}<figcaption>{}</figcaption></figure>",
            img(&lit.pattern.png, &lit.pattern.label, "", BOX_PX),
            escape(&lit.pattern.label)
        );
        match &lit.shadow {
            Some(s) => {
                let _ = write!(
                    out,
                    "<figure>{}<figcaption>{}</figcaption></figure>",
                    img(&s.png, &s.label, "", BOX_PX),
                    escape(&s.label)
                );
            }
            None => out.push_str(&empty("No predicted shadow for this lighting.")),
        }
        out.push_str("</div>");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::Png;

    #[test]
    fn every_lighting_gets_its_pattern_and_shadow() {
        let pic = |label: &str| Picture {
            label: label.into(),
            png: Png::gray(2, 1, vec![0, 255]),
        };
        let l = Lamp {
            lightings: vec![
                LampLighting {
                    name: "left".into(),
                    pattern: pic("pattern left"),
                    shadow: Some(pic("shadow left")),
                    current_a: 1.0,
                },
                LampLighting {
                    name: "right".into(),
                    pattern: pic("pattern right"),
                    shadow: None,
                    current_a: 2.5,
                },
            ],
            note: "two halves".into(),
        };
        let html = lamp(Some(&l));
        assert!(html.contains("Lighting 0: left"));
        assert!(html.contains("Lighting 1: right <small>(2.50 A as capped)</small>"));
        assert_eq!(html.matches("<img").count(), 3);
        assert!(html.contains("No predicted shadow for this lighting."));
        assert!(lamp(None).contains("No LED plan"));
    }
}
