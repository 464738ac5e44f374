//! The inputs of `optimize`, `run` and `render` named by path: their flags checked before any
//! work, listed (so that an output can be kept off them) and read, through [`crate::input`]
//! (regular files only, size caps), into a [`Problem`] or a scene with its layers. These are the
//! only functions of `pipeline` that read files; each says so in its name.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::colour::Transfer;
use crate::design::{Design, input_files, read_design};
use crate::export::lego::snap_scene;
use crate::grid::LayerGrid;
use crate::imageio;
use crate::input::{InputError, check_output_dir, preset_scene, read_picture, read_scene};
use crate::optimize::{Control, Problem};
use crate::scene::Scene;

use super::method::LightsChoice;

use super::estimate::{Work, estimate};
use super::export::ExportSettings;
use super::optimize::OptimizeOptions;
use super::problem::{ProblemBuilder, layer_spec};
use super::run::RunOptions;

/// The picture a run uses when given none: the NASA portrait of astronaut Eileen Collins
/// (public domain), as shipped in `fixtures/`.
pub const DEFAULT_PICTURE: &[u8] = include_bytes!("../../fixtures/astronaut.png");
/// How the embedded default picture is named in messages and the report.
pub const DEFAULT_PICTURE_NAME: &str = "astronaut.png (embedded default)";
/// The preset of a plain `softshadow run`: the LEGO lamp, something a maker builds on a desk
/// (its prints fit a 250 × 210 mm bed), not the paper's 1.2 m tall Fig. 10.
pub const DEFAULT_PRESET: &str = "lego-lamp";
/// The optimiser's time (seconds) of a run on the default preset, so that the whole run stays
/// within a minute on a 2-core machine.
pub const DEFAULT_PRESET_SECONDS: f64 = 40.0;

/// `--time-limit` as a duration; it must be a positive number of seconds.
pub fn time_limit(seconds: Option<f64>) -> Result<Option<Duration>, InputError> {
    match seconds {
        None => Ok(None),
        Some(t) if t.is_finite() && t > 0.0 => Ok(Some(Duration::from_secs_f64(t.min(1e9)))),
        Some(t) => Err(InputError::Refused(format!(
            "--time-limit {t}: must be a positive number of seconds"
        ))),
    }
}

/// The optimiser's control for `--seed` and `--time-limit` (checked as [`time_limit`]), with
/// a stop flag of its own that the caller may set from outside (the command line's Ctrl-C).
pub fn control(seed: u64, seconds: Option<f64>) -> Result<Control, InputError> {
    Ok(Control {
        seed,
        time_limit: time_limit(seconds)?,
        stop: Default::default(),
    })
}

/// Everything a [`Problem`] is made from, by path.
#[derive(Debug, Clone)]
pub struct ProblemFiles {
    /// A scene file; without one, [`preset`](Self::preset).
    pub scene: Option<PathBuf>,
    pub preset: String,
    /// Snap the layer heights to LEGO plates first, so the design is made at the heights it is
    /// built at.
    pub lego: bool,
    /// The target picture; without one, [`DEFAULT_PICTURE`].
    pub target: Option<PathBuf>,
    /// How the target's values decode to linear light (`--gamma`: sRGB by default, `Gamma(1.0)`
    /// to take them as linear).
    pub gamma: Transfer,
    /// A gray importance mask: black = 1, white = `importance_max`.
    pub importance: Option<PathBuf>,
    pub importance_max: f64,
    /// Raise the importance of the target's edges to `importance_max`.
    pub edges: bool,
    /// `K=PNG`: layer K kept exactly as drawn.
    pub fixed_layers: Vec<String>,
    /// `K=PNG`: layer K starts from the image.
    pub init_layers: Vec<String>,
    /// `--lights`: the scene's light model, or ideal points.
    pub lights: LightsChoice,
    /// `--flatten`: match the target times the vignette map (the brightest image over its
    /// maximum), dividing the light model's vignetting out of the comparison.
    pub flatten: bool,
}

impl Default for ProblemFiles {
    fn default() -> ProblemFiles {
        ProblemFiles {
            scene: None,
            preset: DEFAULT_PRESET.into(),
            lego: false,
            target: None,
            gamma: Transfer::Srgb,
            importance: None,
            importance_max: 8.0,
            edges: false,
            fixed_layers: Vec::new(),
            init_layers: Vec::new(),
            lights: LightsChoice::Model,
            flatten: false,
        }
    }
}

impl ProblemFiles {
    /// Refuse flags out of range, before anything is read; the message names the flag.
    pub fn check(&self) -> Result<(), InputError> {
        let refuse = |m: String| Err(InputError::Refused(m));
        if let Transfer::Gamma(g) = self.gamma
            && !(g.is_finite() && g > 0.0)
        {
            return refuse(format!("--gamma {g}: must be srgb or a positive number"));
        }
        if !(self.importance_max.is_finite() && self.importance_max >= 1.0) {
            let m = self.importance_max;
            return refuse(format!("--importance-max {m}: must be at least 1"));
        }
        Ok(())
    }

    /// Every file this problem reads (the embedded picture aside).
    pub fn inputs(&self) -> Vec<PathBuf> {
        let layers = self.fixed_layers.iter().chain(&self.init_layers);
        let layers = layers.filter_map(|a| a.split_once('=').map(|(_, p)| PathBuf::from(p)));
        [&self.scene, &self.target, &self.importance]
            .into_iter()
            .flatten()
            .cloned()
            .chain(layers)
            .collect()
    }

    /// How the target is named in messages and the report.
    pub fn target_name(&self) -> String {
        self.target
            .as_ref()
            .map_or(DEFAULT_PICTURE_NAME.into(), |t| t.display().to_string())
    }

    /// The optimiser's own limit of a `run` given no `--time-limit`: on the default preset,
    /// [`DEFAULT_PRESET_SECONDS`] (post-processing then takes what it needs); else none.
    pub fn run_default_limit(&self) -> Option<Duration> {
        let default = self.scene.is_none() && self.preset == DEFAULT_PRESET;
        default.then(|| Duration::from_secs_f64(DEFAULT_PRESET_SECONDS))
    }

    /// A run's options on these files: the report titled by the target, and without a time
    /// limit given (`limited`), the optimiser's [`run_default_limit`](Self::run_default_limit).
    pub fn run_options(
        &self,
        optimize: OptimizeOptions,
        export: ExportSettings,
        limited: bool,
    ) -> RunOptions {
        RunOptions {
            optimize,
            export,
            title: format!("softshadow: {}", self.target_name()),
            optimiser_limit: self.run_default_limit().filter(|_| !limited),
            ..RunOptions::default()
        }
    }

    /// The scene: the file's or the preset's, snapped to LEGO plates with `lego`.
    pub fn read_scene(&self) -> Result<Scene, InputError> {
        let scene = match &self.scene {
            Some(path) => read_scene(path)?,
            None => preset_scene(&self.preset)?,
        };
        let scene = match self.lights {
            LightsChoice::Model => scene,
            LightsChoice::Ideal => scene.without_light_model(),
        };
        Ok(if self.lego {
            snap_scene(&scene)?.0
        } else {
            scene
        })
    }

    /// Read every file and build the problem, checking each input as it is read, so the first
    /// bad one is reported first.
    pub fn read(&self) -> Result<Problem, InputError> {
        self.read_on(self.read_scene()?)
    }

    /// What `optimize` and `run` do before any work on `scene` (as
    /// [`read_scene`](Self::read_scene) read it, so that it is read once): check the flags and
    /// the output folder `out` (`-o`), refuse a scene that `options` cannot optimise or whose
    /// `work` is over the memory cap ([`estimate`]), then read the pictures. Returns the
    /// problem and the estimate's warning, if any.
    pub fn prepare(
        &self,
        scene: Scene,
        out: &Path,
        work: Work,
        options: &OptimizeOptions,
    ) -> Result<(Problem, Option<String>), InputError> {
        self.check()?;
        check_output_dir("-o", out, &self.inputs())?;
        if scene.has_groups() {
            return Err(InputError::Refused(
                "the scene has light groups: one target per lighting, through `pipeline::lighting` (`softshadow optimize` or `run` with one --target per lighting), not a one-image problem".into(),
            ));
        }
        options.check_scene(&scene).map_err(InputError::Refused)?;
        let warning = estimate(&scene, work)
            .checked()
            .map_err(InputError::Refused)?;
        Ok((self.read_on(scene)?, warning))
    }

    /// [`read`](Self::read) on a scene already read with [`read_scene`](Self::read_scene) (so
    /// that the work can be estimated from it before the pictures are decoded).
    pub fn read_on(&self, scene: Scene) -> Result<Problem, InputError> {
        let (name, shown) = (self.target_name(), |p: &Path| p.display().to_string());
        let target = match &self.target {
            Some(t) => read_picture(t)?,
            None => DEFAULT_PICTURE.to_vec(),
        };
        let mut builder = ProblemBuilder::new(scene, &target, &name, self.gamma)?;
        if let Some(p) = &self.importance {
            builder = builder.mask(&read_picture(p)?, &shown(p), self.importance_max)?;
        }
        if self.edges {
            builder = builder.edges(self.importance_max);
        }
        let n = builder.scene().layers.len();
        let mut given = vec![None::<&str>; n];
        for (flag, list, fixed) in [
            ("--fixed-layer", &self.fixed_layers, true),
            ("--init-layer", &self.init_layers, false),
        ] {
            for text in list {
                let refuse = |e: String| InputError::Refused(format!("{flag} {text:?}: {e}"));
                let (k, path) = layer_spec(text, n).map_err(refuse)?;
                if let Some(prev) = given[k] {
                    return Err(refuse(format!("layer {k} is already given by {prev}")));
                }
                given[k] = Some(flag);
                let path = Path::new(path);
                builder = builder.layer(k, fixed, &read_picture(path)?, &shown(path))?;
            }
        }
        let mut problem = builder.build();
        if self.flatten {
            flatten(&mut problem, self.gamma);
        }
        Ok(problem)
    }
}

/// `--flatten`: the target times the vignette map (the brightest image the set-up can make over
/// its maximum), so the optimiser matches the picture as the lamp's vignetting shades it
/// instead of fighting the corners. Ideal lights have no vignetting: nothing changes. The
/// product is rounded to the 8-bit levels of `transfer`, so `target.png` stays exactly what
/// was optimised for.
fn flatten(problem: &mut Problem, transfer: Transfer) {
    if problem.scene.light_model.is_none() {
        return;
    }
    let r = crate::render::Renderer::new(&problem.scene);
    for (t, v) in problem.target.iter_mut().zip(r.brightest().brightness()) {
        *t = crate::imageio::quantise(transfer, *t * v);
    }
}

/// What `tolerance` compares: a design with its one target, or a design with light groups
/// with one target per lighting.
#[derive(Debug, Clone)]
pub enum ToleranceDesign {
    Plain(Design, Vec<f64>),
    Lighting(crate::design::LightingDesign),
}

/// Read a design for `tolerance`, once: the design with its target taken out, or a design with
/// light groups with its targets; a design without a target, or with a gray layer (the study
/// moves binary cells), is refused, naming it.
pub(crate) fn read_tolerance_design(path: &Path) -> Result<ToleranceDesign, InputError> {
    let design = read_design(path)?;
    if !design.is_lighting() {
        return with_target(design, path).map(|(d, t)| ToleranceDesign::Plain(d, t));
    }
    if design.has_gray() {
        let e = format!(
            "{}: the design has gray film layers, which the tolerance study does not model (it moves binary cells)",
            path.display()
        );
        return Err(InputError::Refused(e));
    }
    Ok(ToleranceDesign::Lighting(
        crate::design::lighting_design_of(design, path)?,
    ))
}

/// A plain design read from `path` with its target taken out, checked as
/// [`read_tolerance_design`] says.
fn with_target(mut design: Design, path: &Path) -> Result<(Design, Vec<f64>), InputError> {
    let Some(target) = design.target.take() else {
        let shown = path.display();
        let e = format!("{shown}: the design has no target picture to compare with");
        return Err(InputError::Refused(e));
    };
    // The tolerance study moves binary cells; a gray layer's binary view is not the object.
    if design.has_gray() {
        let e = format!(
            "{}: the design has gray film layers, which the tolerance study does not model (it moves binary cells)",
            path.display()
        );
        return Err(InputError::Refused(e));
    }
    Ok((design, target))
}

/// The inputs of `render`: a design folder (or its `design.json`), or else a scene file with
/// one layer image per scene layer.
#[derive(Debug, Clone, Default)]
pub struct RenderFiles {
    pub design: Option<PathBuf>,
    pub scene: Option<PathBuf>,
    pub layers: Vec<PathBuf>,
}

impl RenderFiles {
    /// Every file this reads.
    pub fn inputs(&self) -> Vec<PathBuf> {
        let mut inputs: Vec<PathBuf> = self.design.iter().flat_map(|d| input_files(d)).collect();
        inputs.extend(self.scene.iter().chain(&self.layers).cloned());
        inputs
    }

    /// The design (scene, layers and, from a design folder, its target).
    pub fn read(&self) -> Result<Design, InputError> {
        match (&self.design, &self.scene) {
            (Some(d), _) => Ok(read_design(d)?),
            (None, Some(scene)) => {
                let (scene, layers) = read_scene_layers(scene, &self.layers)?;
                Ok(Design::binary(scene, layers, None))
            }
            (None, None) => Err(InputError::Refused(
                "give a design (--design) or a scene (--scene)".into(),
            )),
        }
    }
}

/// Read a scene file and one layer image per scene layer, in the scene's order.
pub fn read_scene_layers(
    scene: &Path,
    layers: &[PathBuf],
) -> Result<(Scene, Vec<LayerGrid>), InputError> {
    let s = read_scene(scene)?;
    if layers.len() != s.layers.len() {
        return Err(InputError::Refused(format!(
            "{}: the scene has {} layers but {} --layer images were given",
            scene.display(),
            s.layers.len(),
            layers.len()
        )));
    }
    let mut grids = Vec::new();
    for (p, l) in layers.iter().zip(&s.layers) {
        let shown = p.display().to_string();
        grids.push(imageio::decode_layer(&read_picture(p)?, l.cells, &shown)?);
    }
    Ok((s, grids))
}
