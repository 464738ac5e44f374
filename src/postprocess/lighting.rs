//! Post-processing of a design with light groups (`softshadow-design/4`): the same stages as
//! a plain design — indecisive cells filled, every layer one 8-connected piece with its frame,
//! the polish — on the [`Lightings`] state, so every join, removal and polish flip is chosen by
//! the exact change of the error summed over every lighting and channel (gray lightings one
//! channel, colour lightings R, G and B), through the group engines the optimiser used and no
//! other. A cell is indecisive when no ray of any group reaches it past the layers above: it
//! changes no lighting's image, so filling it leaves every lighting bit for bit unchanged.
//!
//! **The optimiser's balance is kept.** A switched-image design is optimised for a weighted
//! error, lighting l's squared error times the weight the optimiser's balance ended on
//! ([`LightingDesign::lighting_weights`], recorded in the provenance); the unweighted sum
//! would let the easier picture take back cells at every join and polish flip. So every cost
//! here is the exact change of that same weighted error; a design without weights (one
//! lighting, or written before they were recorded) is weighed 1 everywhere, as before. The
//! figures reported stay unweighted.
//!
//! No I/O. The report's quality figures are the pooled ones ([`super::Costs::quality`]: PSNR
//! of the squared error over every lighting and channel, mean SSIM); each lighting's own
//! metrics come with the design's images ([`LightingDesign::images`]).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use super::{PostError, PostOptions, PostReport, check, record, stages};
use crate::design::LightingDesign;
use crate::render::lighting::Lightings;

/// [`super::postprocess_until`] for a design with one target per lighting: the new design
/// (scene and targets unchanged; provenance gains a `postprocess` entry and the design a
/// `frame` key) and the report. `state` may hand over the design's [`Lightings`] already built
/// (its layers against its targets); `None` builds it.
pub fn postprocess_lightings(
    design: &LightingDesign,
    options: &PostOptions,
    deadline: Option<Instant>,
    state: Option<Lightings>,
    stop: Option<&AtomicBool>,
) -> Result<(LightingDesign, PostReport), PostError> {
    check(&design.design, options)?;
    if design.design.has_gray() {
        return Err(PostError::Inconsistent(
            "a design with light groups has binary layers only".into(),
        ));
    }
    if design.targets.len() != design.design.scene.lighting_count() {
        return Err(PostError::Inconsistent(format!(
            "{} targets for a scene of {} lightings",
            design.targets.len(),
            design.design.scene.lighting_count()
        )));
    }
    let n = design.design.scene.pixel_count();
    if let Some(t) = design.targets.iter().find(|t| t.encoded.len() != n) {
        return Err(PostError::Inconsistent(format!(
            "a lighting's target has {} values for {n} screen pixels",
            t.encoded.len()
        )));
    }
    let late = || {
        deadline.is_some_and(|d| Instant::now() >= d)
            || stop.is_some_and(|s| s.load(Ordering::Relaxed))
    };
    let left = || deadline.map(|d| d.saturating_duration_since(Instant::now()).as_secs_f64());
    let started = Instant::now();
    let scene = &design.design.scene;
    let weights = design.lighting_weights().map_err(PostError::Inconsistent)?;
    let mut st = state.unwrap_or_else(|| design.state());
    debug_assert_eq!(st.layers(), &design.design.layers[..]);
    // Set either way: a handed-over state may carry other weights.
    st.set_lighting_weights(
        &weights
            .clone()
            .unwrap_or_else(|| vec![1.0; design.targets.len()]),
    );
    let order = scene.layers_top_down();
    let staged = stages(&mut st, scene, options, &late, &left);
    let target = if weights.is_some() {
        "every lighting's target, every channel, weighted by the optimiser's lighting weights"
    } else {
        "every lighting's target, every channel"
    };
    let seconds = started.elapsed().as_secs_f64();
    let report = PostReport::of(options, target, order, staged, seconds, late());
    let mut out = design.clone();
    out.design.layers = st.into_layers();
    record(&mut out.design, options, &report);
    Ok((out, report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::Transfer;
    use crate::design::{Design, LightingTarget};
    use crate::postprocess::{floating_pieces, is_one_piece};
    use crate::rng::Rng;
    use crate::scene::preset;

    /// A random design on a light-group preset with random gray or colour targets.
    fn random(name: &str, seed: u64) -> LightingDesign {
        let scene = preset(name).unwrap();
        let mut rng = Rng::new(seed);
        let layers = crate::testkit::random_layers(&mut rng, &scene);
        let n = scene.pixel_count();
        let targets = (0..scene.lighting_count())
            .map(|l| {
                let colour = crate::pipeline::lighting::is_colour_lighting(&scene, l);
                LightingTarget {
                    colour,
                    encoded: (0..n)
                        .map(|p| {
                            let v = ((p * 7 + l * 50) % 256) as u8;
                            if colour {
                                [v, 255 - v, (p % 256) as u8]
                            } else {
                                [v; 3]
                            }
                        })
                        .collect(),
                    transfer: Transfer::Srgb,
                }
            })
            .collect();
        LightingDesign {
            design: Design::binary(scene, layers, None),
            targets,
        }
    }

    #[test]
    fn every_layer_ends_one_piece_and_the_reported_error_is_the_combined_one() {
        for (name, seed) in [("lego-lamp-halves", 3), ("lego-lamp-rgb3", 5)] {
            let d = random(name, seed);
            assert!(
                d.design.layers.iter().any(|g| floating_pieces(g) > 0),
                "{name}: the random design has floating pieces to work on"
            );
            let (out, rep) =
                postprocess_lightings(&d, &PostOptions::default(), None, None, None).unwrap();
            assert!(out.design.layers.iter().all(is_one_piece), "{name}");
            assert_eq!(out.targets, d.targets);
            // The figures are those of a fresh combined state of the layers before and after.
            let before = d.state();
            let after = out.state();
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + b.abs());
            assert!(close(rep.before.energy, before.plain_energy()), "{name}");
            assert!(close(rep.after.energy, after.plain_energy()), "{name}");
            assert!(close(rep.after.psnr_db, after.psnr()), "{name}");
            // The indecisive fill changes no lighting's image.
            for (l, q) in rep.steps.windows(2).enumerate() {
                if q[1].step == "indecisive" {
                    assert!(close(q[1].energy, q[0].energy), "{name}: step {l}");
                }
            }
            // Each join was no dearer than the removal it was weighed against, and both are
            // combined ΔE (the sum of every lighting and channel).
            for l in &rep.layers {
                for j in &l.joined {
                    assert!(j.delta_e <= j.remove_delta_e);
                }
                for r in &l.removed {
                    assert!(r.delta_e < r.join_delta_e);
                }
            }
            assert!(out.design.provenance.contains_key("postprocess"));
            assert!(out.design.extra.contains_key("frame"));
        }
    }

    /// `d` with the optimiser's lighting weights `w` recorded.
    fn weighed(d: &LightingDesign, w: &[f64]) -> LightingDesign {
        let mut d = d.clone();
        d.design.provenance.insert(
            crate::design::LIGHTING_WEIGHTS_KEY.into(),
            serde_json::json!(w),
        );
        d
    }

    #[test]
    fn the_costs_are_weighted_by_the_optimisers_lighting_weights() {
        let d = random("lego-lamp-halves", 3);
        let post = |d: &LightingDesign| {
            postprocess_lightings(d, &PostOptions::default(), None, None, None)
                .unwrap()
                .0
        };
        let errors = |d: &LightingDesign| d.state().lighting_errors();
        let plain = post(&d);
        // Weights of exactly 1 are the unweighted design, bit for bit.
        assert_eq!(
            post(&weighed(&d, &[1.0, 1.0])).design.layers,
            plain.design.layers
        );
        let to0 = post(&weighed(&d, &[1.9, 0.1]));
        let to1 = post(&weighed(&d, &[0.1, 1.9]));
        assert!(to0.design.layers.iter().all(is_one_piece));
        assert!(to1.design.layers.iter().all(is_one_piece));
        // The lighting weighed more keeps more of its picture: the joins, removals and polish
        // flips were chosen by the weighted error (unweighted, all three would be `plain`).
        let (e0, e1, ep) = (errors(&to0), errors(&to1), errors(&plain));
        assert!(e0[0] < ep[0] && ep[0] < e1[0], "{e0:?} {ep:?} {e1:?}");
        assert!(e1[1] < ep[1] && ep[1] < e0[1], "{e0:?} {ep:?} {e1:?}");
        // Under its weights the weighted run ends lower than the unweighted one does.
        let weighted = |d: &LightingDesign, w: &[f64]| {
            let mut st = d.state();
            st.set_lighting_weights(w);
            st.energy()
        };
        assert!(weighted(&to0, &[1.9, 0.1]) < weighted(&plain, &[1.9, 0.1]));
        // The weights stay in the provenance, so a second post-processing uses them too.
        assert_eq!(
            to0.lighting_weights().unwrap(),
            Some(vec![1.9, 0.1]),
            "kept in the provenance"
        );
        // Weights that are not one number in [0.001, 1000] per lighting are refused in one line.
        for bad in [
            serde_json::json!([1.0]),
            serde_json::json!([1.0, -1.0]),
            serde_json::json!([1e300, 1.0]),
            serde_json::json!("x"),
        ] {
            let mut b = d.clone();
            b.design
                .provenance
                .insert(crate::design::LIGHTING_WEIGHTS_KEY.into(), bad);
            let e = postprocess_lightings(&b, &PostOptions::default(), None, None, None)
                .unwrap_err()
                .to_string();
            assert!(e.contains("lighting_weights") && !e.contains('\n'), "{e}");
        }
    }

    #[test]
    fn deterministic_and_a_spent_deadline_still_gives_one_piece() {
        let d = random("lego-lamp-halves", 8);
        let a = postprocess_lightings(&d, &PostOptions::default(), None, None, None).unwrap();
        let b = postprocess_lightings(&d, &PostOptions::default(), None, Some(d.state()), None)
            .unwrap();
        assert_eq!(a.0.design.layers, b.0.design.layers);
        assert_eq!(a.1.steps, b.1.steps);
        let late = postprocess_lightings(
            &d,
            &PostOptions::default(),
            Some(Instant::now()),
            None,
            None,
        )
        .unwrap();
        assert!(late.1.time_limit_reached);
        assert!(late.0.design.layers.iter().all(is_one_piece));
    }

    #[test]
    fn the_set_delta_leaves_the_state_as_it_was_and_equals_the_change() {
        let d = random("lego-lamp-rgb3", 2);
        let mut st = d.state();
        let cells: Vec<usize> = (0..st.cells(0)).filter(|c| c % 5 == 0).collect();
        let e0 = st.energy();
        let de = st.delta_set(0, &cells, true);
        assert_eq!(st.layers(), &d.design.layers[..]);
        assert!((st.energy() - e0).abs() < 1e-12 * (1.0 + e0));
        let fresh = d.state();
        for (a, b) in st.channel_images().zip(fresh.channel_images()) {
            assert_eq!(a.0, b.0, "images re-summed as a fresh state");
        }
        let got = st.set_cells(0, &cells, true);
        assert!((got - de).abs() < 1e-9 * (1.0 + de.abs()));
        let mut layers = d.design.layers.clone();
        for &c in &cells {
            layers[0].blocker[c] = true;
        }
        let set = Lightings::new(&d.design.scene, layers, &d.pictures(), None);
        assert!((set.energy() - (e0 + de)).abs() < 1e-9 * (1.0 + set.energy()));
        assert_eq!(
            st.take_flips().len(),
            cells
                .iter()
                .filter(|&&c| !d.design.layers[0].blocker[c])
                .count()
        );
    }
}
