//! The standard LEGO parts the body is built from: the name the plan uses, the design number
//! (the same in LDraw and on BrickLink for these parts), size in studs and height in plates.
//! One colour for all: black, which also stops light.

/// One standard part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PartKind {
    /// The plan's name, e.g. `brick 1×4`.
    pub name: &'static str,
    /// LDraw file stem and BrickLink item number.
    pub number: &'static str,
    /// Width and length in studs (the part's length runs along LDraw's X).
    pub studs: [usize; 2],
    /// Height in plates (a brick is 3).
    pub plates: usize,
    /// `brick`, `plate`, `tile` (a plate without studs) or `snot` (a brick with studs on one
    /// side as well: LDraw puts them on its −Z face, 10 LDU below the top, like 87087).
    pub kind: &'static str,
}

const fn p(
    name: &'static str,
    number: &'static str,
    w: usize,
    l: usize,
    plates: usize,
) -> PartKind {
    let kind = if plates == 3 { "brick" } else { "plate" };
    PartKind {
        name,
        number,
        studs: [w, l],
        plates,
        kind,
    }
}

const fn special(
    name: &'static str,
    number: &'static str,
    l: usize,
    plates: usize,
    kind: &'static str,
) -> PartKind {
    PartKind {
        name,
        number,
        studs: [1, l],
        plates,
        kind,
    }
}

/// Every part the plan may use.
pub const CATALOG: &[PartKind] = &[
    p("brick 1×1", "3005", 1, 1, 3),
    p("brick 1×2", "3004", 1, 2, 3),
    p("brick 1×3", "3622", 1, 3, 3),
    p("brick 1×4", "3010", 1, 4, 3),
    p("brick 1×6", "3009", 1, 6, 3),
    p("brick 1×8", "3008", 1, 8, 3),
    p("plate 1×1", "3024", 1, 1, 1),
    p("plate 1×2", "3023", 1, 2, 1),
    p("plate 1×3", "3623", 1, 3, 1),
    p("plate 1×4", "3710", 1, 4, 1),
    p("plate 1×6", "3666", 1, 6, 1),
    p("plate 1×8", "3460", 1, 8, 1),
    p("plate 2×2", "3022", 2, 2, 1),
    p("plate 2×3", "3021", 2, 3, 1),
    p("plate 2×4", "3020", 2, 4, 1),
    p("plate 2×6", "3795", 2, 6, 1),
    p("plate 2×8", "3034", 2, 8, 1),
    p("plate 2×10", "3832", 2, 10, 1),
    p("plate 2×12", "2445", 2, 12, 1),
    p("plate 2×16", "4282", 2, 16, 1),
    // The panel's ledge (layout::mount): studs on the side for the sideways plates, and a tile
    // as the smooth face the panel rests on.
    special("brick 1×4 with 4 studs on 1 side", "30414", 4, 3, "snot"),
    special("tile 1×4", "2431", 4, 1, "tile"),
];

/// LDraw colour code and BrickLink colour id of black.
pub const LDRAW_BLACK: u32 = 0;
pub const BRICKLINK_BLACK: u32 = 11;

/// The part called `name`, if it is standard.
pub fn by_name(name: &str) -> Option<&'static PartKind> {
    CATALOG.iter().find(|p| p.name == name)
}

/// The part `kind` (`brick` or `plate`) `w`×`l` studs, if it is standard.
pub fn find(kind: &str, w: usize, l: usize) -> Option<&'static PartKind> {
    CATALOG.iter().find(|p| p.kind == kind && p.studs == [w, l])
}

/// Lengths of 1-wide parts of `kind`, longest first, that a wall run is split into: 4, 3, 2, 1
/// (the 6 and 8 are kept for the bridges over the tab gaps).
pub const RUN_LENGTHS: [usize; 4] = [4, 3, 2, 1];
