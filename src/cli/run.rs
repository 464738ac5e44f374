//! `softshadow run`: flags → a [`RunRequest`] (optimize, post-process, export, report; plain or
//! with light groups) with one progress display → every stage's files under one folder (laid
//! out as docs/report.md says), written in a single atomic commit.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use softshadow::pipeline::{Progress, RunRequest};

use super::common::{prepared, progress, say, show};
use super::flags::{ExportFlags, SearchFlags};

// Where `run` differs from `optimize` in the shared flags: its limit covers every stage.
#[derive(clap::Args, Debug)]
#[command(mut_arg("time_limit", |a| a.help("Seconds the whole run may take, post-processing \
    included (without it: none, but 40 s for the optimiser with the default lego-lamp preset)")))]
pub struct Args {
    /// Target picture (any common format). Without one, an embedded portrait is used.
    #[arg(value_name = "TARGET")]
    target: Option<PathBuf>,
    /// A target picture per lighting of a scene with light groups, in lighting order (repeat
    /// the flag; docs/colour.md). For a plain scene, the same as TARGET.
    #[arg(long = "target", value_name = "T.png")]
    targets: Vec<PathBuf>,
    /// Output folder.
    #[arg(short, long, value_name = "DIR", default_value = "softshadow-out")]
    output: PathBuf,
    #[command(flatten)]
    search: SearchFlags,
    #[command(flatten)]
    export: ExportFlags,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let start = Instant::now();
    let search = &args.search;
    // TARGET and --target name the targets alike, in order.
    let targets = args.target.into_iter().chain(args.targets).collect();
    let request = RunRequest {
        optimize: search.request(targets, args.output),
        export: args.export.settings(search.lego),
        limited: search.time_limit.is_some(),
    };
    let control = search.control()?;
    let input = prepared(request.prepare())?;
    // One progress display (drawn only when stderr is a terminal) for every stage, the export's
    // lines and the commit.
    let bar = progress("{spinner} {elapsed_precise} {prefix} {msg}");
    bar.enable_steady_tick(Duration::from_millis(200));
    let done = request.run(input, &control, &mut |p| show(&bar, p))?;
    super::export::print(done.exported())?;
    show(&bar, Progress::WRITING);
    let committed = done.files().commit(&request.optimize.output);
    bar.finish_and_clear();
    committed?;
    let seconds = start.elapsed().as_secs_f64();
    say(&request.summary(&done, seconds).join("\n"))?;
    Ok(())
}
