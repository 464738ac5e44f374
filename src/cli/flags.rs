//! The flag groups that more than one command takes, each flattened into its commands so a
//! flag has one name, default and help everywhere: the optimiser's ([`SearchFlags`]: `optimize`,
//! `run`), the export's ([`ExportFlags`]: `export`, `run`) and the design read and folder
//! written ([`DesignFolders`]: `postprocess`, `export`). Each builds its library options.

use std::path::PathBuf;
use std::sync::atomic::Ordering;

use anyhow::Result;
use clap::Args;

use softshadow::colour::Transfer;
use softshadow::export::build::BuildFlags;
use softshadow::export::leds::{self, Corner, LedOptions, Wiring};
use softshadow::export::print::Bed;
use softshadow::export::sheets::Page;
use softshadow::export::{ExportOptions, halftone};
use softshadow::optimize::Control;
use softshadow::optimize::exact::ExactOptions;
use softshadow::pipeline::{
    self, DEFAULT_PRESET, Effort, ErrorSpace, ExportSettings, Layers, LightsChoice, Method,
    OptimizeOptions, OptimizeRequest, ProblemFiles,
};
use softshadow::scene::PRESET_NAMES;

use super::common::named;

/// `--preset`'s help: `what`, then the library's presets by name, so the list cannot go stale.
pub fn presets_help(what: &str) -> String {
    let names = PRESET_NAMES.join(", ");
    format!("{what}: {names} (docs/format.md#presets)")
}

/// The scene and the optimiser's flags (`run` words `--time-limit` its own way: `mut_arg`
/// there; `optimize` requires a scene or a preset).
#[derive(Args, Debug)]
pub struct SearchFlags {
    /// Scene file.
    #[arg(long, value_name = "S.json")]
    pub scene: Option<PathBuf>,
    #[arg(long, value_name = "NAME", conflicts_with = "scene",
        help = presets_help("A preset instead of a scene file (`run` without either: lego-lamp)"))]
    pub preset: Option<String>,
    /// Optimiser.
    #[arg(long, value_name = "METHOD", value_parser = named::<Method>(), default_value = "exact")]
    pub method: Method,
    /// How long the exact method searches past its first local minimum.
    #[arg(long, value_parser = named::<Effort>(), default_value = "default")]
    pub effort: Effort,
    /// Layer kind (fixed layers stay binary).
    #[arg(long, value_parser = named::<Layers>(), default_value = "binary")]
    pub layers: Layers,
    /// Random seed; the same seed and inputs give byte-identical layer and shadow images.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stop after this many seconds, keeping the best design so far, its images made within it.
    #[arg(long, value_name = "SECONDS")]
    pub time_limit: Option<f64>,
    /// How the target decodes to linear light: srgb, or G: value^G (docs/colour-management.md).
    #[arg(long, value_name = "srgb|G", value_parser = str::parse::<Transfer>, default_value = "srgb")]
    pub gamma: Transfer,
    /// The space of the minimised error [default: srgb; --method paper takes only linear]
    #[arg(long, value_parser = named::<ErrorSpace>())]
    pub error_space: Option<ErrorSpace>,
    /// Snap layer heights to LEGO plates (3.2 mm) first, for the body (docs/fabrication.md#lego).
    #[arg(long)]
    pub lego: bool,
    /// The lights: the scene's light_model, or ideal points for comparison (docs/lights.md).
    #[arg(long, value_parser = named::<LightsChoice>(), default_value = "model")]
    pub lights: LightsChoice,
    /// Multiply the target by the light model's vignette map, so unlit corners are not fought.
    #[arg(long)]
    pub flatten: bool,
}

impl SearchFlags {
    /// What the optimiser is asked under these flags for `targets` into `output`: the scene
    /// file (else the preset, else [`DEFAULT_PRESET`]) and the options; the mask, given layers
    /// and paper settings are `optimize`'s own.
    pub fn request(&self, targets: Vec<PathBuf>, output: PathBuf) -> OptimizeRequest {
        let files = ProblemFiles {
            scene: self.scene.clone(),
            preset: self.preset.clone().unwrap_or(DEFAULT_PRESET.into()),
            lego: self.lego,
            gamma: self.gamma,
            lights: self.lights,
            flatten: self.flatten,
            ..ProblemFiles::default()
        };
        let options = OptimizeOptions {
            method: self.method,
            layers: self.layers,
            exact: ExactOptions::of(self.effort),
            ..OptimizeOptions::default()
        };
        OptimizeRequest::new(files, targets, output, options, self.error_space)
    }

    /// The optimiser's control: the seed, the time limit (checked) and a stop flag set by
    /// Ctrl-C.
    pub fn control(&self) -> Result<Control> {
        let control = pipeline::control(self.seed, self.time_limit)?;
        let stop = control.stop.clone();
        // A second handler cannot be installed in one process; the first one is enough.
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
        Ok(control)
    }
}

/// The design a command reads and the folder it writes (`postprocess`, `export`: each words
/// `-o` its own way, `mut_arg`).
#[derive(Args, Debug)]
pub struct DesignFolders {
    /// A design folder or its design.json.
    #[arg(long, value_name = "D.json")]
    pub design: PathBuf,
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
}

/// The export's flags (`export`, `run`): build, frame and tabs, sheets, bed, halftone, and the
/// LED panel's (wiring, current cap, white balance, cycle).
#[derive(Args, Debug)]
pub struct ExportFlags {
    /// Layer thickness in mm: the design's build fixes it, 1.2 without one (docs/fabrication.md).
    #[arg(long, value_name = "MM")]
    thickness: Option<f64>,
    /// Blocker growth per side in mm (< half a cell); follows the build like --thickness, 0.2 else.
    #[arg(long, value_name = "MM")]
    growth: Option<f64>,
    /// Least width in mm of the solid frame around the largest layer's cells (more than --growth).
    #[arg(long, value_name = "MM", default_value_t = 6.0)]
    frame_width: f64,
    /// Width of each of the four tabs that hold a layer in the LEGO body, in studs (8 mm each).
    #[arg(long, value_name = "STUDS", default_value_t = 2)]
    tab_size: usize,
    /// Play per side between printed parts and LEGO in mm (tab width, stud holes), below 0.8.
    #[arg(long, value_name = "MM", default_value_t = 0.15)]
    clearance: f64,
    /// Paper of the transparency sheets: a4, a3, letter, or WIDTHxHEIGHT in mm (e.g. 300x400).
    #[arg(long, value_name = "PAGE", default_value = "a4", value_parser = str::parse::<Page>)]
    page: Page,
    /// Mirror the sheets left-right (for film printed with the ink facing the screen).
    #[arg(long)]
    mirror: bool,
    /// The printer's bed in mm, WxD (default 250x210; docs/fabrication.md#the-3mf-print-project).
    #[arg(long, value_name = "WxD", value_parser = str::parse::<Bed>)]
    bed: Option<Bed>,
    /// The LED panel is wired serpentine (every other row backwards), not row-major (docs/leds.md).
    #[arg(long)]
    serpentine: bool,
    /// The corner of LED 0 (the data input) seen from above, +y at the top: top-left, top-right,
    /// bottom-left or bottom-right; rows run along x. Grid lights only.
    #[arg(long, value_name = "CORNER", default_value = "top-left", value_parser = str::parse::<Corner>)]
    led_first: Corner,
    /// The most the LEDs may draw together, in A (docs/leds.md) [default: 4 A per started 256 LEDs]
    #[arg(long, value_name = "A")]
    max_current: Option<f64>,
    /// White balance of the LEDs: red, green and blue scales, each in (0, 1], e.g. 1,0.9,0.8.
    #[arg(long, value_name = "R,G,B", default_value = "1,1,1", value_parser = leds::parse_white_balance)]
    white_balance: [f64; 3],
    /// Seconds the sketch shows each lighting before the next.
    #[arg(long, value_name = "S", default_value_t = leds::DEFAULT_CYCLE_SECONDS)]
    cycle_seconds: f64,
    /// Dots per inch of halftoned gray film layers, at least 8 a cell side (docs/halftone.md).
    #[arg(long, value_name = "DPI", default_value_t = halftone::DEFAULT_DPI)]
    dpi: u32,
    /// Gray layers to STL: cells below LEVEL (0 darkest, 255 clear) are blockers (docs/halftone.md)
    #[arg(long, value_name = "LEVEL")]
    threshold_gray: Option<u8>,
}

impl ExportFlags {
    /// The export's settings, with `lego` (`export --lego`, `run --lego`), the LED flags
    /// among them.
    pub fn settings(&self, lego: bool) -> ExportSettings {
        ExportSettings {
            options: ExportOptions {
                frame_width: self.frame_width,
                tab_studs: self.tab_size,
                clearance: self.clearance,
                dpi: self.dpi,
                ..ExportOptions::default()
            },
            build_flags: BuildFlags {
                thickness: self.thickness,
                growth: self.growth,
            },
            page: self.page,
            mirror: self.mirror,
            leds: LedOptions {
                wiring: if self.serpentine {
                    Wiring::Serpentine
                } else {
                    Wiring::RowMajor
                },
                first: self.led_first,
                max_current_a: self.max_current,
                white_balance: self.white_balance,
                cycle_seconds: self.cycle_seconds,
            },
            lego,
            bed: self.bed,
            threshold_gray: self.threshold_gray,
        }
    }
}
