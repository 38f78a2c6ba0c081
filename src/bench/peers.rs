//! Running the peer baselines (JAX, SymPy) on the same points, from the same run.

use serde::Deserialize;
use std::path::Path;
use std::process::Command;

/// The JAX script (adapted from ../shared/peers), embedded so the binary can run it anywhere.
pub const JAX_SCRIPT: &str = include_str!("../../bench/peers/jax_w1_w2.py");
/// The SymPy script.
pub const SYMPY_SCRIPT: &str = include_str!("../../bench/peers/sympy_w1.py");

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
        let err = String::from_utf8_lossy(&out.stderr);
        let last = err
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("")
            .to_string();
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
