//! The one generator of random scenes, layers and designs that unit tests, integration tests,
//! benches and the developer tools share (compiled for `cfg(test)` and the `testkit` feature,
//! never in a user's build).
//!
//! Two sources of randomness, for two uses: the `random_*` functions draw from the crate's
//! seeded [`Rng`], for fixtures that must be the same on every run (benches, the tools' design
//! folders); the `arb_*` functions draw every choice from arbtest's [`Unstructured`], so a
//! failing property test shrinks its input (fewer layers, fewer cells, fewer blockers) instead of
//! reporting one opaque seed.

use arbtest::arbitrary::{Result, Unstructured};

use crate::design::Design;
use crate::grid::LayerGrid;
use crate::optimize::{Control, Problem};
use crate::rng::Rng;
use crate::scene::{Layer, LightGrid, Lights, Outside, Scene, Screen};

/// Upper bounds (exclusive, each count is 1 + below(bound)) of a random scene's sizes.
#[derive(Debug, Clone, Copy)]
pub struct Bounds {
    /// Cells per layer along each axis.
    pub cells: usize,
    /// Arbitrary point lights.
    pub points: usize,
    /// Grid light columns and rows.
    pub grid: [usize; 2],
    /// Screen pixels along each axis.
    pub pixels: usize,
}

/// One source of random choices, so [`scene`] is written once for both the seeded generator and
/// the shrinking one.
trait Draw {
    /// A number in `[0, 1)`.
    fn unit(&mut self) -> Result<f64>;
    /// A whole number in `0..n` (`n ≥ 1`).
    fn below(&mut self, n: usize) -> Result<usize>;
    /// Heads or tails.
    fn coin(&mut self) -> Result<bool>;
}

impl Draw for Rng {
    fn unit(&mut self) -> Result<f64> {
        Ok(self.next_f64())
    }
    fn below(&mut self, n: usize) -> Result<usize> {
        Ok(Rng::below(self, n))
    }
    fn coin(&mut self) -> Result<bool> {
        Ok(self.chance(0.5))
    }
}

impl Draw for Unstructured<'_> {
    fn unit(&mut self) -> Result<f64> {
        // 16 bits are plenty for sizes and positions; an exhausted input gives 0, the low end.
        Ok(f64::from(self.arbitrary::<u16>()?) / 65536.0)
    }
    fn below(&mut self, n: usize) -> Result<usize> {
        self.int_in_range(0..=n - 1)
    }
    fn coin(&mut self) -> Result<bool> {
        self.arbitrary()
    }
}

/// A valid random scene: 1–4 uneven layers under grid or point lights, either `outside` rule.
fn scene(d: &mut impl Draw, points: bool, b: &Bounds) -> Result<Scene> {
    let lz = 200.0 + d.unit()? * 800.0;
    let n_layers = 1 + d.below(4)?;
    let mut layers = Vec::with_capacity(n_layers);
    for _ in 0..n_layers {
        layers.push(Layer {
            z: lz * (0.05 + 0.9 * d.unit()?),
            size: [50.0 + d.unit()? * 300.0, 50.0 + d.unit()? * 300.0],
            cells: [1 + d.below(b.cells)?, 1 + d.below(b.cells)?],
            center: [d.unit()? * 40.0 - 20.0, d.unit()? * 40.0 - 20.0],
        });
    }
    let lights = if points {
        let n = 1 + d.below(b.points)?;
        let mut p = Vec::with_capacity(n);
        for _ in 0..n {
            p.push([
                d.unit()? * 300.0 - 150.0,
                d.unit()? * 300.0 - 150.0,
                lz * (1.0 + d.unit()?),
            ]);
        }
        Lights::Points(p)
    } else {
        Lights::Grid(LightGrid {
            z: lz,
            size: [10.0 + d.unit()? * 300.0, 10.0 + d.unit()? * 300.0],
            count: [1 + d.below(b.grid[0])?, 1 + d.below(b.grid[1])?],
            center: [d.unit()? * 20.0 - 10.0, 0.0],
        })
    };
    let screen = Screen {
        size: [100.0 + d.unit()? * 300.0, 100.0 + d.unit()? * 300.0],
        pixels: [1 + d.below(b.pixels)?, 1 + d.below(b.pixels)?],
        center: [0.0, 5.0],
    };
    let outside = if d.coin()? {
        Outside::Open
    } else {
        Outside::Blocked
    };
    Ok(Scene::new(Scene {
        screen,
        lights,
        layers,
        outside,
        build: None,
        light_groups: Vec::new(),
        light_model: None,
    })
    .expect("every drawn scene is valid"))
}

/// A valid random scene from a seeded generator (see [`arb_scene`] for the shrinking one).
pub fn random_scene(rng: &mut Rng, points: bool, b: &Bounds) -> Scene {
    scene(rng, points, b).expect("a seeded generator never runs out")
}

/// A valid random scene drawn from `u`; shrinks towards one small layer and few lights.
pub fn arb_scene(u: &mut Unstructured, points: bool, b: &Bounds) -> Result<Scene> {
    scene(u, points, b)
}

/// Random light groups for `scene`: 1–2 lightings of 1–3 groups each, random colours, each
/// group a disjoint column stride of a grid (or every n-th light by index).
pub fn random_groups(rng: &mut Rng, scene: &Scene) -> Vec<crate::scene::LightGroup> {
    use crate::scene::{GridSelect, LightGroup, Select};
    let n = scene.light_count();
    let lightings = 1 + rng.below(2);
    let mut groups = Vec::new();
    for l in 0..lightings {
        let parts = 1 + rng.below(3);
        for part in 0..parts {
            let colour = [rng.next_f64(), rng.next_f64(), rng.next_f64()];
            let select = match &scene.lights {
                Lights::Grid(g) if rng.chance(0.6) => {
                    // Disjoint column strides: group `part` of `parts`.
                    let stride = [parts, 1 + rng.below(2)];
                    Select::Grid(GridSelect {
                        columns: None,
                        rows: Some([0, g.count[1]]),
                        stride,
                        offset: [part, 0],
                    })
                }
                _ => Select::Indices((0..n).filter(|i| i % parts == part).collect()),
            };
            groups.push(LightGroup {
                name: format!("g{l}-{part}"),
                colour,
                lighting: l,
                select,
            });
        }
    }
    groups
}

/// One grid per scene layer, each cell a blocker with probability `p`.
pub fn random_layers_with(rng: &mut Rng, scene: &Scene, p: f64) -> Vec<LayerGrid> {
    scene
        .layers
        .iter()
        .map(|l| {
            let mut g = LayerGrid::open_for(l);
            g.blocker.iter_mut().for_each(|b| *b = rng.chance(p));
            g
        })
        .collect()
}

/// One grid per scene layer, every cell a blocker with one random probability for all layers.
pub fn random_layers(rng: &mut Rng, scene: &Scene) -> Vec<LayerGrid> {
    let p = rng.next_f64();
    random_layers_with(rng, scene, p)
}

/// One grid per scene layer, cell (c, r) of layer k a blocker where `cell(k, c, r)` says.
pub fn layers_from(scene: &Scene, cell: impl Fn(usize, usize, usize) -> bool) -> Vec<LayerGrid> {
    scene
        .layers
        .iter()
        .enumerate()
        .map(|(k, l)| {
            let mut g = LayerGrid::open_for(l);
            for r in 0..g.rows {
                for c in 0..g.cols {
                    g.set(c, r, cell(k, c, r));
                }
            }
            g
        })
        .collect()
}

/// A frame-joined comb, for [`layers_from`]: every fourth row solid, random teeth (p = 0.7) on
/// every third column, so each layer is one 8-connected piece whatever its size. Seeded per
/// cell, so a cell's answer does not depend on the order cells are asked in.
pub fn comb(k: usize, c: usize, r: usize) -> bool {
    let mut rng = Rng::new((k * 10_000 + c * 100 + r) as u64);
    r.is_multiple_of(4) || (r % 4 != 2 && c.is_multiple_of(3) && rng.chance(0.7))
}

/// Each cell of `g` a blocker or a portal as `u` says; an exhausted input leaves portals, so a
/// failing case shrinks towards fewer blockers.
pub fn arb_fill(u: &mut Unstructured, g: &mut LayerGrid) -> Result<()> {
    for b in g.blocker.iter_mut() {
        *b = u.arbitrary()?;
    }
    Ok(())
}

/// A `cols × rows` grid (each 1..=`max`) of cells drawn from `u`.
pub fn arb_grid(u: &mut Unstructured, max: [usize; 2]) -> Result<LayerGrid> {
    let cols = u.int_in_range(1..=max[0])?;
    let rows = u.int_in_range(1..=max[1])?;
    let mut g = LayerGrid::open(cols, rows);
    arb_fill(u, &mut g)?;
    Ok(g)
}

/// One grid per scene layer, every cell drawn from `u`.
pub fn arb_layers(u: &mut Unstructured, scene: &Scene) -> Result<Vec<LayerGrid>> {
    scene
        .layers
        .iter()
        .map(|l| {
            let mut g = LayerGrid::open_for(l);
            arb_fill(u, &mut g)?;
            Ok(g)
        })
        .collect()
}

/// `small` with 1024 point lights (32 × 32 over 300 mm, 1.2 m up), 256² pixels and three 64²
/// layers at 300, 500 and 700 mm: the slow points-path scale of the time-limit tests and of
/// `scripts/time_limits.sh`.
pub fn points_scene() -> Scene {
    let mut s = crate::scene::preset("small").expect("the small preset");
    let n = 32;
    let at = |i: usize| -150.0 + 300.0 * (i as f64 + 0.5) / n as f64;
    s.lights = Lights::Points((0..n * n).map(|i| [at(i % n), at(i / n), 1200.0]).collect());
    s.screen.pixels = [256, 256];
    s.layers = layer_stack(&s.layers[0], 3, [300.0, 200.0], [64, 64]);
    Scene::new(s).expect("a valid scene")
}

/// `count` copies of `base` with `cells` cells each, the k-th at height `z[0] + z[1]·k`: the
/// stacks of many alike layers that the scale and the memory-cap tests build.
pub fn layer_stack(base: &Layer, count: usize, z: [f64; 2], cells: [usize; 2]) -> Vec<Layer> {
    (0..count)
        .map(|k| Layer {
            z: z[0] + z[1] * k as f64,
            cells,
            ..base.clone()
        })
        .collect()
}

/// Two layers of different size and centre that each fit one A4 sheet, under a 6 × 6 grid: the
/// sheet tests' and `softshadow-dev design --one-page`'s scene.
pub fn one_page_scene() -> Scene {
    let layer = |z, size, cells, center| Layer {
        z,
        size,
        cells,
        center,
    };
    // `small` with a 150 mm screen of 64² pixels and the lights 600 mm up, 6 × 6 over 100 mm.
    let mut s = crate::scene::preset("small").expect("the small preset");
    s.screen.size = [150.0, 150.0];
    s.screen.pixels = [64, 64];
    if let Lights::Grid(g) = &mut s.lights {
        (g.z, g.size, g.count) = (600.0, [100.0, 100.0], [6, 6]);
    }
    s.layers = vec![
        layer(100.0, [120.0, 90.0], [24, 18], [5.0, -3.0]),
        layer(50.0, [140.0, 140.0], [35, 35], [0.0, 0.0]),
    ];
    Scene::new(s).expect("a valid scene")
}

/// The problem of `target` on `scene` from open layers, none fixed and no importance map: what
/// the tests, benches and tools that run an optimiser directly start from.
pub fn open_problem(scene: &Scene, target: Vec<f64>) -> Problem {
    Problem {
        init: scene.layers.iter().map(LayerGrid::open_for).collect(),
        fixed: vec![false; scene.layers.len()],
        scene: scene.clone(),
        target,
        user_importance: None,
    }
}

/// An optimiser's [`Control`] of `seed` with an optional time limit in seconds and a stop flag
/// that nothing sets.
pub fn control(seed: u64, seconds: Option<f64>) -> Control {
    Control {
        seed,
        time_limit: seconds.map(std::time::Duration::from_secs_f64),
        stop: std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)),
    }
}

/// A property test over seeds: arbtest draws seeds for `budget_ms` milliseconds (and prints the
/// one that fails, to rerun it); `check` gets each seed, for its messages, and the crate's
/// generator seeded with it.
pub fn for_seeds(budget_ms: u64, mut check: impl FnMut(u64, &mut Rng) -> Result<()>) {
    arbtest::arbtest(|u| {
        let seed: u64 = u.arbitrary()?;
        check(seed, &mut Rng::new(seed))
    })
    .budget_ms(budget_ms);
}

/// A grid as rows of `#` (blocker) and `.` (portal), top row first: property tests put it in
/// their failure messages, so a shrunk case can be read at a glance.
pub fn picture(g: &LayerGrid) -> String {
    (0..g.rows)
        .map(|r| {
            (0..g.cols)
                .map(|c| if g.get(c, r) { '#' } else { '.' })
                .collect::<String>()
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// A design of `scene` with these layers, no target and empty provenance.
pub fn design(scene: Scene, layers: Vec<LayerGrid>) -> Design {
    Design::binary(scene, layers, None)
}

/// A design of `scene` whose cells are blockers with probability ½ (seeded).
pub fn random_design(scene: Scene, seed: u64) -> Design {
    let layers = random_layers_with(&mut Rng::new(seed), &scene, 0.5);
    design(scene, layers)
}

/// Whether this run is in CI (`CI` set to anything but empty, `false` or `0`, as CI services do).
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !matches!(v.as_str(), "" | "false" | "0"))
}

/// Report that `tool`, an external program a test needs, is missing, so that `what` cannot be
/// checked: in CI the test fails (a skipped check proves nothing there); run by hand it says so
/// on stderr and the caller skips that part.
pub fn tool_missing(tool: &str, what: &str) {
    assert!(
        !in_ci(),
        "{tool} is missing and CI is set, so {what} fails instead of being skipped \
         (scripts/setup installs it)"
    );
    eprintln!(
        "{tool} is missing: {what} skipped (this fails when CI is set; scripts/setup installs it)"
    );
}

/// The same scene with a random light model: an emitter (square or disc, 0.5–30.5 mm, 1–3
/// samples per axis) or a point, any profile, falloff or not.
pub fn random_light_model(rng: &mut Rng, scene: &Scene) -> Scene {
    use crate::scene::{Emitter, LightModel, Profile, Shape};
    let emitter = rng.chance(0.8).then(|| Emitter {
        shape: if rng.chance(0.5) {
            Shape::Square
        } else {
            Shape::Disc
        },
        size: 0.5 + 30.0 * rng.next_f64(),
        samples: 1 + rng.below(3),
    });
    let profile = match rng.below(3) {
        0 => Profile::Isotropic,
        1 => Profile::Lambertian,
        _ => Profile::Beam(10.0 + 160.0 * rng.next_f64()),
    };
    let mut s = scene.clone();
    s.light_model = Some(LightModel {
        emitter,
        profile,
        falloff: rng.chance(0.7),
    });
    Scene::new(s).expect("a drawn light model is valid")
}

/// The same scene with a random build: none, printed slabs (thickness up to most of the
/// smallest gap, growth below half the smallest cell) or film (τ in [0, 0.9]).
pub fn random_build(rng: &mut Rng, scene: &Scene) -> Scene {
    use crate::scene::{Build, Film, Lights, Printed};
    let mut s = scene.clone();
    let lowest_light = match &s.lights {
        Lights::Grid(g) => g.z,
        Lights::Points(p) => p.iter().map(|q| q[2]).fold(f64::INFINITY, f64::min),
    };
    let mut zs: Vec<f64> = s.layers.iter().map(|l| l.z).collect();
    zs.push(lowest_light);
    zs.sort_by(f64::total_cmp);
    let gap = zs
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let half = s
        .layers
        .iter()
        .flat_map(|l| l.pitch())
        .fold(f64::INFINITY, f64::min)
        / 2.0;
    let thickness = (gap * 0.9 * rng.next_f64())
        .clamp(1e-3, 30.0)
        .min(gap * 0.9);
    s.build = match rng.below(3) {
        0 => None,
        1 => Some(Build::Printed(Printed {
            thickness,
            growth: if rng.chance(0.2) {
                0.0
            } else {
                half * 0.95 * rng.next_f64()
            },
        })),
        _ => Some(Build::Film(Film {
            thickness,
            blocker_transmittance: if rng.chance(0.2) {
                0.0
            } else {
                0.9 * rng.next_f64()
            },
            tone_curve: None,
        })),
    };
    Scene::new(s).unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;

    const B: Bounds = Bounds {
        cells: 9,
        points: 5,
        grid: [4, 4],
        pixels: 12,
    };

    #[test]
    fn drawn_scenes_are_valid_and_within_bounds() {
        arbtest::arbtest(|u| {
            let points = u.arbitrary()?;
            let s = arb_scene(u, points, &B)?;
            let layers = arb_layers(u, &s)?;
            assert!((1..=4).contains(&s.layers.len()));
            for (l, g) in s.layers.iter().zip(&layers) {
                assert!(l.cells[0] <= B.cells && l.cells[1] <= B.cells);
                assert_eq!([g.cols, g.rows], l.cells);
            }
            assert!(s.screen.pixels[0] <= B.pixels);
            Ok(())
        })
        .budget_ms(200);
    }

    #[test]
    fn an_empty_input_gives_the_smallest_case() {
        let mut u = Unstructured::new(&[]);
        let s = arb_scene(&mut u, false, &B).unwrap();
        assert_eq!(s.layers.len(), 1);
        assert_eq!(s.layers[0].cells, [1, 1]);
        let g = arb_grid(&mut u, [5, 5]).unwrap();
        assert_eq!((g.cols, g.rows, g.blocker_count()), (1, 1, 0));
    }

    #[test]
    fn seeded_generators_repeat() {
        let a = random_scene(&mut Rng::new(3), true, &B);
        let b = random_scene(&mut Rng::new(3), true, &B);
        assert_eq!(a, b);
        assert_eq!(
            random_design(a.clone(), 4).layers,
            random_design(b, 4).layers
        );
    }
}
