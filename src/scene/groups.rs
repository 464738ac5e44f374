//! Light groups: named selections of the scene's lights, each with a colour (linear RGB) and a
//! lighting number (one switched state of the panel), docs/format.md "Light groups".
//!
//! A scene without `light_groups` has one implicit white group of every light in lighting 0,
//! which is today's scene bit for bit: stages that know no groups never see the difference.
//! Each group becomes a scene of its own lights ([`Scene::group_scene`]): a strided rectangle of
//! a light grid stays a grid (so its engine keeps the word-parallel grid path), explicit indices
//! become point lights (the per-ray path). The layers are shared; only the lights differ.

use serde::{Deserialize, Serialize};

use super::{LightGrid, Lights, Scene, SceneError, invalid};

/// Most light groups in one scene (each costs one engine: its ray tables and its image).
pub const MAX_GROUPS: usize = 16;
/// Most lightings (switched states) in one scene.
pub const MAX_LIGHTINGS: usize = 8;

/// One light group.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightGroup {
    /// A name for people (unique in the scene).
    pub name: String,
    /// Linear RGB emitted by each light of the group, relative to a white light `[1, 1, 1]`.
    #[serde(default = "white")]
    pub colour: [f64; 3],
    /// The lighting (switched state) the group is lit in: 0, 1, … with no number skipped.
    #[serde(default)]
    pub lighting: usize,
    /// Which lights.
    pub select: Select,
}

fn white() -> [f64; 3] {
    [1.0, 1.0, 1.0]
}

/// A selection of the scene's lights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "lowercase")]
pub enum Select {
    /// A strided rectangle of a light grid: columns `columns[0]..columns[1]` and rows
    /// `rows[0]..rows[1]` (half-open, row 0 at the +y edge; absent = all), every `stride`-th
    /// from `offset` within that rectangle. Stays a grid, so its engine keeps the fast path.
    Grid(GridSelect),
    /// Explicit light indices (`Scene::light_positions` order); rendered as point lights.
    Indices(Vec<usize>),
}

/// A strided rectangle of grid lights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSelect {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub columns: Option<[usize; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rows: Option<[usize; 2]>,
    #[serde(default = "one")]
    pub stride: [usize; 2],
    #[serde(default)]
    pub offset: [usize; 2],
}

fn one() -> [usize; 2] {
    [1, 1]
}

impl GridSelect {
    /// Every `stride`-th light from `offset` in the column range and row range.
    pub fn strided(stride: [usize; 2], offset: [usize; 2]) -> GridSelect {
        GridSelect {
            columns: None,
            rows: None,
            stride,
            offset,
        }
    }

    /// The rectangle `columns × rows` of the grid, every light.
    pub fn rect(columns: [usize; 2], rows: [usize; 2]) -> GridSelect {
        GridSelect {
            columns: Some(columns),
            rows: Some(rows),
            stride: [1, 1],
            offset: [0, 0],
        }
    }

    /// The selected light columns and rows of a grid of `count` lights.
    fn axes(&self, count: [usize; 2]) -> [Vec<usize>; 2] {
        let range = |r: Option<[usize; 2]>, n: usize, a: usize| {
            let [lo, hi] = r.unwrap_or([0, n]);
            (lo + self.offset[a]..hi)
                .step_by(self.stride[a].max(1))
                .collect()
        };
        [
            range(self.columns, count[0], 0),
            range(self.rows, count[1], 1),
        ]
    }
}

/// A validated group, resolved against the scene's lights.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    pub name: String,
    pub colour: [f64; 3],
    pub lighting: usize,
    /// Indices of its lights in `Scene::light_positions` order, ascending.
    pub lights: Vec<usize>,
    /// The scene of only its lights (same screen, layers, build).
    pub scene: Scene,
}

impl Scene {
    /// Whether the scene names light groups (else it has the one implicit white group).
    pub fn has_groups(&self) -> bool {
        !self.light_groups.is_empty()
    }

    /// Number of lightings (1 without groups).
    pub fn lighting_count(&self) -> usize {
        self.light_groups
            .iter()
            .map(|g| g.lighting + 1)
            .max()
            .unwrap_or(1)
    }

    /// The groups, resolved (the implicit white group of every light without `light_groups`).
    pub fn groups(&self) -> Vec<Group> {
        if self.light_groups.is_empty() {
            return vec![Group {
                name: "all".into(),
                colour: white(),
                lighting: 0,
                lights: (0..self.light_count()).collect(),
                scene: self.clone(),
            }];
        }
        self.light_groups
            .iter()
            .map(|g| {
                let lights = self.selected(&g.select);
                Group {
                    name: g.name.clone(),
                    colour: g.colour,
                    lighting: g.lighting,
                    scene: self.group_scene(&g.select),
                    lights,
                }
            })
            .collect()
    }

    /// Per lighting its name (its groups' names joined by `+`) and the linear RGB of every
    /// light of the scene in that lighting, in [`Scene::light_positions`] order (`[0, 0, 0]`
    /// for a light it leaves off): the input of an LED plan. Without groups: one lighting
    /// `"all"` with every light white.
    pub fn lighting_colours(&self) -> Vec<(String, Vec<[f64; 3]>)> {
        let groups = self.groups();
        (0..self.lighting_count())
            .map(|l| {
                let mut colours = vec![[0.0; 3]; self.light_count()];
                let mut names = Vec::new();
                for g in groups.iter().filter(|g| g.lighting == l) {
                    names.push(g.name.clone());
                    for &i in &g.lights {
                        colours[i] = g.colour;
                    }
                }
                (names.join("+"), colours)
            })
            .collect()
    }

    /// The light indices a selection names, ascending (unchecked: out-of-range grid ranges are
    /// clipped; validation refuses them first).
    fn selected(&self, select: &Select) -> Vec<usize> {
        match (select, &self.lights) {
            (Select::Indices(v), _) => {
                let mut v = v.clone();
                v.sort_unstable();
                v
            }
            (Select::Grid(s), Lights::Grid(g)) => {
                let [cols, rows] = s.axes(g.count);
                rows.iter()
                    .flat_map(|&b| cols.iter().map(move |&a| b * g.count[0] + a))
                    .collect()
            }
            (Select::Grid(_), Lights::Points(_)) => Vec::new(),
        }
    }

    /// The scene lit only by the selected lights, without groups.
    pub fn group_scene(&self, select: &Select) -> Scene {
        let lights = match (select, &self.lights) {
            (Select::Grid(s), Lights::Grid(g)) => {
                let [cols, rows] = s.axes(g.count);
                let pitch = [g.size[0] / g.count[0] as f64, g.size[1] / g.count[1] as f64];
                let stride = [s.stride[0] as f64, s.stride[1] as f64];
                let (xs, ys) = super::grid_light_axes(g);
                let (n, m) = (cols.len(), rows.len());
                let sub_pitch = [pitch[0] * stride[0], pitch[1] * stride[1]];
                // Centre of the sub-grid = midpoint of its first and last light (rows run
                // from +y down, so the first row is the highest).
                let cx = (xs[cols[0]] + xs[cols[n - 1]]) / 2.0;
                let cy = (ys[rows[0]] + ys[rows[m - 1]]) / 2.0;
                Lights::Grid(LightGrid {
                    z: g.z,
                    size: [n as f64 * sub_pitch[0], m as f64 * sub_pitch[1]],
                    count: [n, m],
                    center: [cx, cy],
                })
            }
            _ => {
                let all = self.light_positions();
                Lights::Points(self.selected(select).iter().map(|&i| all[i]).collect())
            }
        };
        Scene {
            lights,
            light_groups: Vec::new(),
            ..self.clone()
        }
    }

    /// The groups' rules (docs/format.md): names unique and not empty; colours finite, at
    /// least 0 and not black; lightings numbered 0.. with none skipped; every group selects at
    /// least one light of the scene; within one lighting no light is in two groups.
    pub(super) fn validate_groups(&self) -> Result<(), SceneError> {
        let groups = &self.light_groups;
        if groups.is_empty() {
            return Ok(());
        }
        if groups.len() > MAX_GROUPS {
            return Err(invalid(
                "light_groups",
                format!(
                    "{} groups is more than the {MAX_GROUPS} one scene may have",
                    groups.len()
                ),
            ));
        }
        let n = self.light_count();
        let lightings = self.lighting_count();
        if lightings > MAX_LIGHTINGS {
            return Err(invalid(
                "light_groups",
                format!(
                    "{lightings} lightings is more than the {MAX_LIGHTINGS} one scene may have"
                ),
            ));
        }
        let mut owner: Vec<Vec<Option<usize>>> = vec![vec![None; n]; lightings];
        for (i, g) in groups.iter().enumerate() {
            let f = |name: &str| format!("light_groups[{i}].{name}");
            if g.name.trim().is_empty() {
                return Err(invalid(f("name"), "must not be empty"));
            }
            if let Some(j) = groups[..i].iter().position(|h| h.name == g.name) {
                return Err(invalid(
                    f("name"),
                    format!("{:?} is already the name of light_groups[{j}]", g.name),
                ));
            }
            for (c, v) in g.colour.iter().enumerate() {
                if !v.is_finite() || *v < 0.0 || *v > 1e6 {
                    return Err(invalid(
                        format!("light_groups[{i}].colour[{c}]"),
                        format!("{v} must be a finite number from 0 to 1e6"),
                    ));
                }
            }
            if g.colour.iter().all(|&v| v == 0.0) {
                return Err(invalid(
                    f("colour"),
                    "a group must emit some light (not [0, 0, 0])",
                ));
            }
            match (&g.select, &self.lights) {
                (Select::Grid(_), Lights::Points(_)) => {
                    return Err(invalid(
                        f("select"),
                        "a grid selection needs grid lights; name point lights by \"indices\"",
                    ));
                }
                (Select::Grid(s), Lights::Grid(grid)) => {
                    for (a, axis) in ["columns", "rows"].iter().enumerate() {
                        let range = if a == 0 { s.columns } else { s.rows };
                        let count = grid.count[a];
                        if let Some([lo, hi]) = range
                            && (lo >= hi || hi > count)
                        {
                            return Err(invalid(
                                format!("light_groups[{i}].select.grid.{axis}"),
                                format!("[{lo}, {hi}] must satisfy lo < hi ≤ {count}"),
                            ));
                        }
                        if s.stride[a] == 0 {
                            return Err(invalid(
                                format!("light_groups[{i}].select.grid.stride[{a}]"),
                                "must be at least 1",
                            ));
                        }
                    }
                }
                (Select::Indices(v), _) => {
                    if let Some(&bad) = v.iter().find(|&&x| x >= n) {
                        return Err(invalid(
                            f("select.indices"),
                            format!("light {bad} is not one of the scene's {n} lights"),
                        ));
                    }
                    let mut s = v.clone();
                    s.sort_unstable();
                    if let Some(w) = s.windows(2).find(|w| w[0] == w[1]) {
                        return Err(invalid(
                            f("select.indices"),
                            format!("light {} is listed twice", w[0]),
                        ));
                    }
                }
            }
            let lights = self.selected(&g.select);
            if lights.is_empty() {
                return Err(invalid(f("select"), "selects no light"));
            }
            for &l in &lights {
                if let Some(j) = owner[g.lighting][l] {
                    return Err(invalid(
                        f("select"),
                        format!(
                            "light {l} is already in light_groups[{j}] of the same lighting {}",
                            g.lighting
                        ),
                    ));
                }
                owner[g.lighting][l] = Some(i);
            }
        }
        for l in 0..lightings {
            if !groups.iter().any(|g| g.lighting == l) {
                return Err(invalid(
                    "light_groups",
                    format!(
                        "lighting {l} has no group (lightings are numbered 0, 1, … with none skipped)"
                    ),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::preset;

    fn with(groups: Vec<LightGroup>) -> Result<Scene, SceneError> {
        let mut s = preset("small").unwrap();
        s.light_groups = groups;
        Scene::new(s)
    }

    fn group(name: &str, lighting: usize, select: Select) -> LightGroup {
        LightGroup {
            name: name.into(),
            colour: white(),
            lighting,
            select,
        }
    }

    #[test]
    fn strided_sub_grid_has_the_full_grids_light_positions() {
        let s = with(vec![group(
            "g",
            0,
            Select::Grid(GridSelect {
                columns: Some([1, 7]),
                rows: Some([2, 8]),
                stride: [2, 3],
                offset: [1, 0],
            }),
        )])
        .unwrap();
        let all = s.light_positions();
        let g = &s.groups()[0];
        let sub = g.scene.light_positions();
        assert_eq!(g.lights.len(), sub.len());
        assert_eq!(sub.len(), 3 * 2);
        for (&i, p) in g.lights.iter().zip(&sub) {
            for a in 0..3 {
                assert!(
                    (all[i][a] - p[a]).abs() < 1e-9,
                    "{i}: {:?} vs {p:?}",
                    all[i]
                );
            }
        }
    }

    #[test]
    fn no_groups_is_one_white_group_of_the_scene_itself() {
        let s = preset("small").unwrap();
        let g = s.groups();
        assert_eq!(g.len(), 1);
        assert_eq!(g[0].scene, s);
        assert_eq!(s.lighting_count(), 1);
        assert!(!s.to_json().contains("light_groups"));
    }

    #[test]
    fn rules_are_one_line_each() {
        let all = || Select::Grid(GridSelect::strided([1, 1], [0, 0]));
        let cases: Vec<(Vec<LightGroup>, &str)> = vec![
            (
                vec![group("a", 0, all()), group("b", 0, all())],
                "already in light_groups[0]",
            ),
            (vec![group("a", 1, all())], "lighting 0 has no group"),
            (
                vec![group("a", 0, all()), group("a", 1, all())],
                "already the name",
            ),
            (
                vec![group("a", 0, Select::Indices(vec![64]))],
                "not one of the scene's 64",
            ),
            (
                vec![group("a", 0, Select::Indices(vec![3, 3]))],
                "listed twice",
            ),
            (
                vec![group("a", 0, Select::Indices(vec![]))],
                "selects no light",
            ),
            (
                vec![group(
                    "a",
                    0,
                    Select::Grid(GridSelect::rect([4, 4], [0, 8])),
                )],
                "lo < hi",
            ),
            (
                vec![LightGroup {
                    colour: [0.0; 3],
                    ..group("a", 0, all())
                }],
                "must emit some light",
            ),
        ];
        for (groups, want) in cases {
            let e = with(groups).unwrap_err().to_string();
            assert!(e.contains(want) && !e.contains('\n'), "{e} (wanted {want})");
        }
        // Two lightings may share lights.
        assert!(with(vec![group("a", 0, all()), group("b", 1, all())]).is_ok());
    }

    #[test]
    fn lighting_colours_give_every_light_its_groups_colour() {
        let s = preset("lego-lamp-bayer").unwrap();
        let l = s.lighting_colours();
        assert_eq!(l.len(), 1);
        assert_eq!(l[0].0, "red+green-a+green-b+blue");
        let c = &l[0].1;
        // Row 0: red, green, red, …; row 1: green, blue, …
        assert_eq!(
            (c[0], c[1], c[16], c[17]),
            (
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0]
            )
        );
        let h = preset("lego-lamp-halves").unwrap().lighting_colours();
        assert_eq!(
            (h[0].1[7], h[0].1[8], h[1].1[8]),
            ([1.0; 3], [0.0; 3], [1.0; 3])
        );
        let plain = preset("small").unwrap().lighting_colours();
        assert!(plain.len() == 1 && plain[0].1.iter().all(|&c| c == [1.0; 3]));
    }

    #[test]
    fn groups_round_trip_through_json() {
        let s = with(vec![
            group("left", 0, Select::Grid(GridSelect::rect([0, 4], [0, 8]))),
            group("right", 1, Select::Indices(vec![5, 6, 7])),
        ])
        .unwrap();
        let back = Scene::from_json(&s.to_json()).unwrap();
        assert_eq!(back, s);
        assert_eq!(back.groups()[1].scene.light_count(), 3);
    }
}
