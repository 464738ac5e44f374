//! The lightings' weights between the levels' solves: the margin balance, `own_balance` and
//! `gap_balance` ([`LightingOptions`]), and the single-image reference errors the gap balance
//! weighs by.

use std::time::Instant;

use super::*;

/// Per lighting the error `E*_l` of [`LightingOptions::gap_balance`] on this level's problem:
/// a greedy descent of the lighting's own picture with every light of the scene on, from open
/// layers, in an order of its own seed (so the group solve's random sequence is untouched).
pub(super) fn reference_errors(levels: &Levels, control: &Control, seed: u64) -> Option<Vec<f64>> {
    let plain = Scene {
        light_groups: Vec::new(),
        ..levels.run.scene.clone()
    };
    let open: Vec<LayerGrid> = plain.layers.iter().map(LayerGrid::open_for).collect();
    let mut rng = Rng::new(seed ^ 0x9e37_79b9_7f4a_7c15);
    let mut log = Log {
        start: Instant::now(),
        control,
        history: Vec::new(),
        iteration: 0,
        on_step: &mut |_| {},
    };
    levels
        .own
        .iter()
        .map(|t| {
            // A colour lighting's picture is matched by its luminance: all lights are white.
            let gray = in_channels(t, 1);
            let mut st = Lightings::new(
                &plain,
                open.clone(),
                std::slice::from_ref(&gray),
                levels.run.weight.clone(),
            );
            let mut order: Vec<(usize, usize)> = (0..plain.layers.len())
                .flat_map(|k| (0..st.cells(k)).map(move |c| (k, c)))
                .collect();
            descend(&mut st, &mut order, &mut log, &mut rng).then(|| st.energy().max(1e-300))
        })
        .collect()
}

/// The balance weights of [`LightingOptions::balance`] for the state's images, on top of the
/// weights `before` (the coarser level's; None: all 1): each lighting's weight is multiplied
/// by `(r_l / mean r)^balance`, `r_l = E_l(own) / E_l(others)` the ratio of its squared error
/// against its own picture to the mean against the other lightings' pictures (the margin of
/// the goal, in linear terms), and by `own_balance`'s factor, which `gap_balance` (given
/// `references`) shares with its own as the margins have room; then the weights are scaled to
/// mean 1.
pub(super) fn balance_weights(
    state: &Lightings,
    own: &[Picture],
    options: &LightingOptions,
    before: Option<&[f64]>,
    references: Option<&[f64]>,
) -> Vec<f64> {
    let error = |l: usize, t: &Picture| -> f64 {
        state
            .image(l)
            .iter()
            .zip(&t.channels)
            .map(|(i, c)| i.iter().zip(c).map(|(a, b)| (a - b) * (a - b)).sum::<f64>())
            .sum()
    };
    let n = own.len();
    let mine: Vec<f64> = (0..n).map(|l| error(l, &own[l])).collect();
    let mine_mean = mine.iter().sum::<f64>() / n.max(1) as f64;
    let gaps: Vec<f64> = match references {
        Some(r) => mine.iter().zip(r).map(|(e, r)| e / r).collect(),
        None => vec![1.0; n],
    };
    let gaps_mean = gaps.iter().sum::<f64>() / n.max(1) as f64;
    let ratios: Vec<f64> = (0..n)
        .map(|l| {
            let mine = mine[l];
            // Another lighting's picture in this lighting's channels: the same count, else the
            // contrast's rule (luminance or a gray repeated).
            let others: f64 = (0..n)
                .filter(|&m| m != l)
                .map(|m| error(l, &in_channels(&own[m], own[l].channels.len())))
                .sum::<f64>()
                / (n - 1).max(1) as f64;
            if mine > 0.0 && others > 0.0 {
                mine / others
            } else {
                1.0
            }
        })
        .collect();
    // The room `t` of the margins (see `gap_balance`), and the margin balance's ratios with
    // margins past `gap_margin_db` counted as that one.
    let (t, ratios) = match references {
        Some(_) if options.gap_balance > 0.0 => {
            let worst = ratios.iter().fold(0.0f64, |a, &r| a.max(r));
            let worst_db = -10.0 * worst.log10();
            let span = options.gap_margin_db - options.margin_goal_db;
            let t = if span > 0.0 {
                ((worst_db - options.margin_goal_db) / span).clamp(0.0, 1.0)
            } else {
                f64::from(worst_db >= options.gap_margin_db)
            };
            let floor = 10f64.powf(-options.gap_margin_db / 10.0);
            let clamped = ratios.iter().map(|&r| r.max(floor)).collect();
            (t, clamped)
        }
        _ => (0.0, ratios),
    };
    let mean = ratios.iter().sum::<f64>() / n.max(1) as f64;
    let mut w: Vec<f64> = ratios
        .iter()
        .enumerate()
        .map(|(l, &r)| {
            let before = before.map_or(1.0, |b| b[l]);
            // (A lighting already at its own picture keeps its weight, as `ratios` does.)
            let mut own_share = if mine_mean > 0.0 && mine[l] > 0.0 {
                (mine[l] / mine_mean).powf(options.own_balance)
            } else {
                1.0
            };
            if t > 0.0 {
                let gap_share = if gaps_mean > 0.0 && gaps[l] > 0.0 {
                    (gaps[l] / gaps_mean).powf(options.gap_balance * t)
                } else {
                    1.0
                };
                own_share = own_share.powf(1.0 - t) * gap_share;
            }
            before * (r / mean).powf(options.balance) * own_share
        })
        .collect();
    let wm = w.iter().sum::<f64>() / n.max(1) as f64;
    for v in &mut w {
        // (A huge `balance` overflows to ∞/∞: such a lighting keeps weight 1, not NaN.)
        let r = *v / wm;
        *v = if r.is_finite() {
            r.clamp(1e-3, 1e3)
        } else {
            1.0
        };
    }
    w
}
