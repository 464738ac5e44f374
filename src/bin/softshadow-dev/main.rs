//! `softshadow-dev`: the developer tools that serve `scripts/` (fixtures for the external checks,
//! the benchmark runner, the report fixture), built only with the `testkit` feature so a user's
//! `cargo install` gets the one `softshadow` binary:
//! `cargo build --release --features testkit --bin softshadow-dev`.
//!
//! ```text
//! softshadow-dev design|sheets|glb|check|proof ...    sheet and glTF fixtures (sheet.rs)
//! softshadow-dev bench PICTURE PRESET METHOD SECONDS  one optimiser run (bench.rs)
//! softshadow-dev report-fixture OUT_DIR [ITERATIONS]  a complete report (report_fixture.rs)
//! softshadow-dev lights samples|truth|compare ...      the light model's figures (lights.rs)
//! softshadow-dev gray grad|run|ref64 ...               the gray optimiser's figures (gray.rs)
//! softshadow-dev gray-bench PRESET TARGET.png ...      gray vs binary, docs/gray-film.md (gray_bench.rs)
//! softshadow-dev greedy-design PRESET TARGET ...       a greedy design to post-process (greedy_design.rs)
//! softshadow-dev lightings colour|switched ...         docs/colour.md's figures (lightings.rs)
//! ```

mod bench;
mod ceiling;
mod gray;
mod gray_bench;
mod greedy_design;
mod lightings;
mod lights;
mod report_fixture;
mod sheet;

use std::process::ExitCode;

const USAGE: &str = "\
usage: softshadow-dev COMMAND ...
  design OUT (--preset NAME | --one-page) [--seed N]   random design folder
  sheets DESIGN OUT [--mirror] [--page a4|a3|letter] [--no-frame]   sheets through the library
  glb DESIGN OUT.glb                                   glTF, one box per blocker cell
  check DESIGN SHEETS_DIR RASTER_DIR DPI               compare page rasters with the layers
  proof DESIGN SHEETS_DIR RASTER_DIR DPI [--min-db X]  the lamp rebuilt from the rasters, rendered
  bench PICTURE PRESET METHOD SECONDS [SHADOW.png]     one optimiser run, one TSV line
  report-fixture OUT_DIR [ITERATIONS]                  a complete report from fixture data
  lights samples PRESET [NMAX]                         emitter samples n vs 2n per axis, PSNR
  lights truth PRESET [DENSE] [MIN_DB]                 engine vs brute-force reference, PSNR
  lights compare PICTURE PRESET SECONDS [flatten] [ceiling]  optimise ideal vs real lights, view real
  gray grad PRESET [REPS]                              one gray image and gradient, seconds
  gray run PICTURE PRESET SECONDS [flat|binary] [SEED] one gray run, time to 95 % of the gain
  gray ref64 PICTURE SECONDS [SEEDS]                   binary vs continuous on the 64² scene
  gray-bench PRESET TARGET.png [--seconds S] [--seed N] ...  the gray optimiser vs the binary one
  greedy-design PRESET TARGET.png PASSES OUT_DIR [SEED] a greedy design (to try post-processing)
  lightings colour|ceiling PRESET PICTURE OUT | switched A.png B.png OUT   colour and switched figures";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("design" | "sheets" | "glb" | "check" | "proof") => sheet::run(&args),
        Some("bench") => bench::run(&args[1..]),
        Some("lights") => lights::run(&args[1..]),
        Some("gray") => gray::run(&args[1..]),
        Some("gray-bench") => gray_bench::run(&args),
        Some("greedy-design") => greedy_design::run(&args),
        Some("lightings") => lightings::run(&args[1..]),
        Some("report-fixture") => report_fixture::run(&args[1..]),
        Some("help" | "--help" | "-h") => {
            println!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        other => {
            let what = other.map_or("no command".into(), |c| format!("unknown command {c:?}"));
            eprintln!("softshadow-dev: error: {what}; see softshadow-dev help");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("softshadow-dev: error: {e}");
            ExitCode::FAILURE
        }
    }
}
