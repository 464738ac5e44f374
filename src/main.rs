//! The `softshadow` command line: glue between flags, files and the library.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
