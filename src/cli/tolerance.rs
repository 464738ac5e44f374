//! `softshadow tolerance`: how the shadow's PSNR changes when each layer, and the LED panel, is
//! built a little off the scene's position (a table on stdout, optionally the figures as JSON);
//! for a design with light groups, each lighting's PSNR against its own target.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args as ClapArgs;

use softshadow::design::input_files;
use softshadow::pipeline::{ToleranceDesign, Work, read_tolerance_design};
use softshadow::tolerance::{ToleranceOptions, tolerance, tolerance_lightings};

use softshadow::input::check_output_file;

use super::common::{check_work, say, write_out};

#[derive(ClapArgs, Debug)]
pub struct Args {
    /// A design folder or its design.json (it must have a target, or one per lighting).
    #[arg(long, value_name = "D.json")]
    design: PathBuf,
    /// Also write the figures as JSON here.
    #[arg(short, long, value_name = "T.json")]
    output: Option<PathBuf>,
    /// How far each layer is moved up, down and sideways, in mm.
    #[arg(long, value_name = "MM", default_value_t = 0.5)]
    layer_mm: f64,
    /// How far the LED panel is moved sideways, in mm.
    #[arg(long, value_name = "MM", default_value_t = 1.0)]
    panel_mm: f64,
}

pub fn run(args: Args) -> Result<()> {
    let opts = ToleranceOptions {
        layer_mm: args.layer_mm,
        panel_mm: args.panel_mm,
    };
    opts.check().map_err(anyhow::Error::msg)?;
    if let Some(p) = &args.output {
        check_output_file("-o", p, &input_files(&args.design))?;
    }
    let (json, table) = match read_tolerance_design(&args.design)? {
        ToleranceDesign::Plain(design, target) => {
            // Renders one at a time, each the renderer's work.
            check_work(&design.scene, Work::Render)?;
            let t = tolerance(&design.scene, &design.layers, &target, &opts);
            (t.to_json(), t.table())
        }
        ToleranceDesign::Lighting(lit) => {
            // One state of every lighting at a time: the group engines' work.
            let scene = &lit.design.scene;
            check_work(scene, Work::Render)?;
            let t = tolerance_lightings(scene, &lit.design.layers, &lit.pictures(), &opts);
            (t.to_json(), t.table())
        }
    };
    if let Some(p) = &args.output {
        write_out(p, &json)?;
    }
    say(table.trim_end());
    Ok(())
}
