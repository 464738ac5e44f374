//! `lego/bricklink.xml`: the plan's parts list as a BrickLink wanted list (Wanted → Upload),
//! one `ITEM` per standard part with its count, all black. Made from [`Plan::parts`], the same
//! tally `body.ldr` draws, so what one orders is what the model shows. The LED panel is not a
//! BrickLink part and is left out (the plan and the report list it).

use std::fmt::Write as _;

use super::Plan;
use super::parts::{self, BRICKLINK_BLACK};

/// The wanted-list XML of the plan's LEGO parts.
pub fn wanted_list(plan: &Plan) -> String {
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<INVENTORY>\n");
    for (name, count) in &plan.parts {
        let Some(p) = parts::by_name(name) else {
            continue;
        };
        let _ = writeln!(
            s,
            "  <ITEM>\n    <ITEMTYPE>P</ITEMTYPE>\n    <ITEMID>{}</ITEMID>\n    <COLOR>{BRICKLINK_BLACK}</COLOR>\n    <MINQTY>{count}</MINQTY>\n    <REMARKS>{name}</REMARKS>\n  </ITEM>",
            p.number
        );
    }
    s.push_str("</INVENTORY>\n");
    s
}
