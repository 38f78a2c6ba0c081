//! Running the peer baselines (JAX, SymPy, SymPy emitted as C, the
//! hand-written limit kernel) on the same points, from the same run.

use serde::Deserialize;
use std::path::Path;
use std::process::Command;

/// The JAX script (adapted from ../shared/peers), embedded so the binary can run it anywhere.
pub const JAX_SCRIPT: &str = include_str!("../../bench/peers/jax_w1_w2.py");
/// The SymPy script.
pub const SYMPY_SCRIPT: &str = include_str!("../../bench/peers/sympy_w1.py");

/// The SymPy-to-C generator (../shared/peers/sympy_c/gen.py): the W1
/// derivation with `cse`, printed as C99 in three variants.
pub const SYMPY_C_GEN: &str = include_str!("../../bench/peers/sympy_c_gen.py");
/// The driver of the generated C (the same points, one thread, best of N).
pub const SYMPY_C_BENCH: &str = include_str!("../../bench/peers/sympy_c_bench.c");
/// The hand-written minimal W1 kernel and the memory floor
/// (../shared/peers/limit/limit.c).
pub const LIMIT_C: &str = include_str!("../../bench/peers/limit.c");

/// What a C peer prints.
#[derive(Clone, Debug, Deserialize)]
pub struct CLine {
    /// The variant run.
    pub variant: String,
    /// Points.
    pub n: usize,
    /// Best wall time, seconds.
    pub seconds: f64,
}

fn last_line(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("")
        .to_string()
}

/// Run a command; Err(reason) with its last line of stderr when it fails.
fn checked(cmd: &mut Command, what: &str) -> Result<std::process::Output, String> {
    let out = cmd
        .output()
        .map_err(|e| format!("{what}: cannot start: {e}"))?;
    if out.status.success() {
        Ok(out)
    } else {
        Err(format!("{what} failed: {}", last_line(&out.stderr)))
    }
}

/// Compile `source` (written to `dir/name.c`) with the machine's gcc at
/// -O3 -march=native, with `dir` on the include path.
fn gcc(dir: &Path, name: &str, source: &str) -> Result<std::path::PathBuf, String> {
    let c = dir.join(format!("{name}.c"));
    let exe = dir.join(name);
    std::fs::write(&c, source).map_err(|e| format!("cannot write {}: {e}", c.display()))?;
    checked(
        Command::new("gcc")
            .args(["-O3", "-march=native", "-I"])
            .arg(dir)
            .arg("-o")
            .arg(&exe)
            .arg(&c)
            .arg("-lm"),
        "gcc",
    )?;
    Ok(exe)
}

/// Generate the SymPy C code (needs python3 with sympy) and build its
/// driver; the executable, or why not.
pub fn build_sympy_c(dir: &Path) -> Result<std::path::PathBuf, String> {
    let script = dir.join("sympy_c_gen.py");
    std::fs::write(&script, SYMPY_C_GEN)
        .map_err(|e| format!("cannot write {}: {e}", script.display()))?;
    checked(
        Command::new("python3").arg(&script).arg(dir),
        "python3 (sympy) code generation",
    )
    .map_err(|e| {
        if e.contains("ModuleNotFoundError") {
            format!("{e}; install with `python3 -m pip install sympy`")
        } else {
            e
        }
    })?;
    gcc(dir, "sympy_c_bench", SYMPY_C_BENCH)
}

/// Build the limit kernel.
pub fn build_limit(dir: &Path) -> Result<std::path::PathBuf, String> {
    gcc(dir, "limit", LIMIT_C)
}

/// Run a C peer executable: `VARIANT N REPS SAMPLE_OUT [SAMPLE]`.
pub fn run_c(exe: &Path, args: &[String]) -> Result<CLine, String> {
    let out = checked(Command::new(exe).args(args), "C peer")?;
    let line = last_line(&out.stdout);
    serde_json::from_str(&line).map_err(|e| format!("unreadable result line `{line}`: {e}"))
}

/// What a peer script prints as its last line.
#[derive(Clone, Debug, Deserialize)]
pub struct PeerLine {
    /// The peer's name.
    pub peer: String,
    /// Its version.
    pub version: Option<String>,
    /// W1 throughput.
    pub w1_points_per_s: f64,
    /// W2 throughput (JAX only).
    pub w2_points_per_s: Option<f64>,
    /// Peak RSS of the Python process.
    pub peak_rss_bytes: Option<u64>,
}

/// Run a peer script with `args` in `dir`; Err(reason) when Python or the
/// package is missing or the script fails.
pub fn run(dir: &Path, name: &str, script: &str, args: &[String]) -> Result<PeerLine, String> {
    let path = dir.join(name);
    std::fs::write(&path, script).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    let out = Command::new("python3")
        .arg(&path)
        .args(args)
        .env("JAX_PLATFORMS", "cpu")
        .output()
        .map_err(|e| format!("python3 not available: {e}"))?;
    if !out.status.success() {
        let last = last_line(&out.stderr);
        return Err(if last.contains("ModuleNotFoundError") {
            format!("not installed ({last}); install with `python3 -m pip install jax sympy scipy numpy`")
        } else {
            format!("failed: {last}")
        });
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('{'))
        .ok_or("no JSON line")?;
    serde_json::from_str(line).map_err(|e| format!("unreadable result line: {e}"))
}
