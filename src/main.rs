//! The `shearfree` command line: argument parsing and printing only; all
//! physics lives in the library (`src/cli/` is this binary's module tree).

mod cli;

fn main() -> std::process::ExitCode {
    cli::run()
}
