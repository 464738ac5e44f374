//! `softshadow tolerance`: how the shadow's PSNR changes when each layer, and the LED panel, is
//! built a little off the scene's position (a table on stdout, optionally the figures as JSON);
//! for a design with light groups, each lighting's PSNR against its own target.

use std::path::PathBuf;

use softshadow::atomic::write_file;
use softshadow::pipeline::ToleranceRequest;
use softshadow::tolerance::ToleranceOptions;

use super::common::{prepared, say};

#[derive(clap::Args, Debug)]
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

pub fn run(args: Args) -> anyhow::Result<()> {
    let request = ToleranceRequest {
        design: args.design,
        output: args.output,
        options: ToleranceOptions {
            layer_mm: args.layer_mm,
            panel_mm: args.panel_mm,
        },
    };
    let design = prepared(request.prepare())?;
    let (json, table) = request.run(&design);
    if let Some(p) = &request.output {
        write_file(p, &json)?;
    }
    say(table.trim_end())?;
    Ok(())
}
