//! The command line: clap definitions ([`args`]), reading flag values into
//! library inputs and naming the flag in errors ([`input`]), one function per
//! subcommand ([`commands`]), and printing ([`emit`]).
//!
//! No physics here: every number printed comes from the library.

pub mod args;
pub mod balance;
pub mod coarse;
pub mod commands;
pub mod fit;
pub mod forward;
pub mod forward_centre;
pub mod gridout;
pub mod input;
pub mod measure;
pub mod unger;

use args::{Cli, Command};
use clap::Parser;
use shearfree::error::Error;
use std::io::Write;
use std::process::ExitCode;

/// Print to stdout. A closed pipe (`shearfree ... | head`) ends the program
/// quietly with status 0, as Unix tools do; any other write error is reported.
/// A note for the user on stderr (stdout stays machine-readable).
pub fn note(text: &str) {
    eprintln!("{text}");
}

pub fn emit(text: &str) {
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write to stdout: {e}");
        std::process::exit(2);
    }
}

/// Output written piece by piece into buffered stdout by `write`, with the
/// errors of [`emit`]: a closed pipe ends the program quietly.
pub fn emit_with(write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) {
    let out = std::io::stdout().lock();
    let mut w = std::io::BufWriter::with_capacity(1 << 16, out);
    if let Err(e) = write(&mut w).and_then(|_| w.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write to stdout: {e}");
        std::process::exit(2);
    }
}

/// `println!` through [`emit`].
#[macro_export]
macro_rules! outln {
    ($($t:tt)*) => {{
        let mut s = format!($($t)*);
        s.push('\n');
        $crate::cli::emit(&s);
    }};
}

/// Parse the arguments, run the subcommand, map errors to exit status 2.
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Demo { json } => commands::demo(json),
        Command::Check(a) => commands::check(*a),
        Command::Residual(a) => commands::residual(*a),
        Command::Unger(a) => unger::unger_cmd(a),
        Command::FamilyScan(a) => commands::family_scan_cmd(a),
        Command::Tension(a) => commands::tension_cmd(a),
        Command::SmallTheta(a) => commands::small_theta_cmd(a),
        Command::Derive(a) => commands::derive_cmd(a),
        Command::Bench(a) => commands::bench_cmd(a),
        Command::Fit(a) => fit::fit_cmd(a),
        Command::Balance(a) => balance::balance_cmd(*a),
        Command::Measure(a) => measure::measure_cmd(*a),
        Command::CoarseGrain(a) => coarse::coarse_grain_cmd(*a),
        Command::Forward(a) => forward::forward_cmd(*a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", input::explain(e));
            ExitCode::from(2)
        }
    }
}

/// What produced an output: the command line as typed and the version, for
/// the `produced_by` field of JSON and the `#` lines of CSV.
pub fn provenance() -> serde_json::Value {
    let args: Vec<String> = std::env::args().collect();
    serde_json::json!({
        "program": "shearfree",
        "version": env!("CARGO_PKG_VERSION"),
        "command": args,
    })
}

/// A CSV table with the provenance as `#` lines after its header row:
/// `numpy.genfromtxt(f, delimiter=",", names=True)` takes the header as the
/// names and skips the `#` lines, as do `numpy.loadtxt` and
/// `pandas.read_csv(f, comment="#")` (a `#` line before the header would
/// become numpy's names).
pub fn with_provenance(csv: String) -> String {
    match csv.split_once('\n') {
        Some((head, rest)) => format!("{head}\n{}{rest}", provenance_comment()),
        None => csv,
    }
}

/// The command line as a shell would take it back (arguments with spaces
/// or shell characters single-quoted).
pub fn command_line() -> String {
    let args: Vec<String> = std::env::args()
        .map(|a| {
            if a.chars()
                .any(|c| c.is_whitespace() || "'\"$*()|&;<>".contains(c))
            {
                format!("'{}'", a.replace('\'', "'\\''"))
            } else {
                a
            }
        })
        .collect();
    args.join(" ")
}

/// The provenance as `#` comment lines.
pub fn provenance_comment() -> String {
    format!(
        "# produced by shearfree {}\n# command: {}\n",
        env!("CARGO_PKG_VERSION"),
        command_line()
    )
}

/// Add `produced_by` to a JSON object.
pub fn stamp(v: &mut serde_json::Value) {
    if let Some(o) = v.as_object_mut() {
        o.insert("produced_by".into(), provenance());
    }
}

/// Exit status 0 or 1.
pub fn status(ok: bool) -> ExitCode {
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// Pretty JSON of a serialisable value.
pub fn to_json<T: serde::Serialize>(v: &T) -> Result<String, Error> {
    serde_json::to_string_pretty(v).map_err(|e| Error::Invalid(format!("JSON output: {e}")))
}
