//! Laying the parts out on beds: each part, largest first, goes to the first plate with room
//! for it (turned a quarter if that is what fits), at the lowest then leftmost free corner of
//! what is already there, with [`SPACING_MM`] between parts. A part larger than the bed either
//! way round goes on no plate. Deterministic: the same parts give the same plates.

use serde::Serialize;

use super::{Bed, Part};

/// Room left between two parts on a plate, mm (a nozzle's wipe and the first layer's squish).
pub const SPACING_MM: f64 = 4.0;

/// One part on a plate: its lower-left corner on the bed and whether it is turned 90° (its x
/// then runs along the bed's y).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Placement {
    /// Index into the export's parts (layers in order, then the coupon).
    pub part: usize,
    pub name: String,
    pub x_mm: f64,
    pub y_mm: f64,
    pub rotated: bool,
    /// Footprint on the bed after the turn.
    pub size_mm: [f64; 2],
}

/// One bed's worth of parts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plate {
    /// 1-based.
    pub number: usize,
    pub placements: Vec<Placement>,
}

/// Whether a part of this footprint fits the bed either way round.
pub fn fits(size: [f64; 2], bed: &Bed) -> bool {
    let ok = |w: f64, h: f64| w <= bed.width_mm + 1e-9 && h <= bed.depth_mm + 1e-9;
    ok(size[0], size[1]) || ok(size[1], size[0])
}

fn overlaps(a: &Placement, x: f64, y: f64, s: [f64; 2]) -> bool {
    // Rectangles grown by the spacing must not overlap.
    x < a.x_mm + a.size_mm[0] + SPACING_MM
        && a.x_mm < x + s[0] + SPACING_MM
        && y < a.y_mm + a.size_mm[1] + SPACING_MM
        && a.y_mm < y + s[1] + SPACING_MM
}

/// Where on `plate` a part of footprint `s` can go: candidate corners are the bed's origin and
/// the right and top edges of every placed part; the lowest, then leftmost, that fits.
fn spot(plate: &Plate, s: [f64; 2], bed: &Bed) -> Option<(f64, f64)> {
    let mut xs = vec![0.0];
    let mut ys = vec![0.0];
    for p in &plate.placements {
        xs.push(p.x_mm + p.size_mm[0] + SPACING_MM);
        ys.push(p.y_mm + p.size_mm[1] + SPACING_MM);
    }
    let mut best: Option<(f64, f64)> = None;
    for &y in &ys {
        for &x in &xs {
            if x + s[0] > bed.width_mm + 1e-9 || y + s[1] > bed.depth_mm + 1e-9 {
                continue;
            }
            if plate.placements.iter().any(|p| overlaps(p, x, y, s)) {
                continue;
            }
            if best.is_none_or(|(bx, by)| (y, x) < (by, bx)) {
                best = Some((x, y));
            }
        }
    }
    best
}

/// The plates, and the parts that fit no bed.
pub fn pack(parts: &[Part], bed: &Bed) -> (Vec<Plate>, Vec<Part>) {
    let mut order: Vec<usize> = (0..parts.len()).collect();
    // Largest first (by area), then in the export's order.
    order.sort_by(|&a, &b| {
        let area = |i: usize| parts[i].size_mm[0] * parts[i].size_mm[1];
        area(b).total_cmp(&area(a)).then(a.cmp(&b))
    });
    let mut plates: Vec<Plate> = Vec::new();
    let mut too_big = Vec::new();
    for i in order {
        let p = &parts[i];
        if !fits(p.size_mm, bed) {
            too_big.push(p.clone());
            continue;
        }
        let turned = [p.size_mm[1], p.size_mm[0]];
        let mut placed = false;
        let n = plates.len();
        for k in 0..=n {
            if k == n {
                plates.push(Plate {
                    number: n + 1,
                    placements: Vec::new(),
                });
            }
            let plate = &mut plates[k];
            for (rotated, s) in [(false, p.size_mm), (true, turned)] {
                if let Some((x, y)) = spot(plate, s, bed) {
                    plate.placements.push(Placement {
                        part: i,
                        name: p.name.clone(),
                        x_mm: x,
                        y_mm: y,
                        rotated,
                        size_mm: s,
                    });
                    placed = true;
                    break;
                }
            }
            if placed {
                break;
            }
        }
        debug_assert!(placed, "a part that fits the bed fits an empty plate");
    }
    // Centre each plate's parts on the bed, as a slicer's arrange would.
    for plate in &mut plates {
        let w = plate
            .placements
            .iter()
            .map(|p| p.x_mm + p.size_mm[0])
            .fold(0.0, f64::max);
        let h = plate
            .placements
            .iter()
            .map(|p| p.y_mm + p.size_mm[1])
            .fold(0.0, f64::max);
        let (dx, dy) = ((bed.width_mm - w) / 2.0, (bed.depth_mm - h) / 2.0);
        for p in &mut plate.placements {
            // Whole micrometres, so the 3MF's numbers are short and exact.
            p.x_mm = ((p.x_mm + dx) * 1000.0).round() / 1000.0;
            p.y_mm = ((p.y_mm + dy) * 1000.0).round() / 1000.0;
        }
    }
    (plates, too_big)
}
