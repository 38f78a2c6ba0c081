//! The data path's cost in this process: the fit of sampled omega and the
//! frame with its error bars from the fitted P-spline, one thread (the
//! scattered fit also on all threads: its smoothing trials run in
//! parallel).
//!
//! The zone is the demo data's (`examples/make_demo_data.rs`): omega =
//! 0.5 erfc((r - (1 - z^2.5)) / (0.08 ((z + 0.02)/0.6)^0.4)) with noise of
//! standard deviation 0.005.
//!
//! * Grid: 61 x 61 nodes on [0.6, 1.2] x [0, 0.6], the default quintic fit
//!   (48 x 48 segments) and a cubic one; the frame (`bulk_frame`, which
//!   applies the noise gate and so needs |grad omega|'s error bar) and the
//!   frame with the error bars of theta, kappa1 and kappa3 (`frame_std`)
//!   on a lattice of points over [0.7, 1.1] x [0.1, 0.5], row by row as a
//!   caller evaluates a grid. `cold`: the first pass, which builds the
//!   per-cell covariance blocks it visits; otherwise the best of the
//!   later passes.
//! * Scattered: 3,000 uniform random points with a hole (the demo's
//!   `scattered_omega.csv`), the default fit.

use crate::error::{Error, Result, Undefined};
use crate::kernel::batch::bulk_frame;
use crate::kernel::uncertainty::frame_std;
use crate::model::geometry::Geometry;
use crate::model::sampled::{SampledField, SampledFoliation};
use crate::model::table::GridSamples;
use crate::numerics::pspline::{fit_scattered, PSplineOptions};
use crate::numerics::rng::SplitMix64;
use serde_json::{json, Value};
use std::time::Instant;

/// The per-point target of the frame with error bars (ns).
pub const FRAME_STD_TARGET_NS: f64 = 1000.0;

/// The target of the scattered fit of 3,000 points (s).
pub const SCATTERED_FIT_TARGET_S: f64 = 0.3;

fn omega(r: f64, z: f64) -> f64 {
    let w = 0.08 * ((z + 0.02) / 0.6).powf(0.4);
    0.5 * crate::ad::special::erfc((r - (1.0 - z.powf(2.5))) / w)
}

fn seconds<F: FnMut()>(mut f: F) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64()
}

/// The demo zone on a `side` x `side` grid over [0.6, 1.2] x [0, 0.6]
/// (61: the demo data's 0.01 spacing).
fn grid_samples(side: usize) -> GridSamples {
    let mut rng = SplitMix64(2026);
    let step = 0.6 / (side - 1) as f64;
    let h: Vec<f64> = (0..side).map(|i| 0.6 + step * i as f64).collect();
    let z: Vec<f64> = (0..side).map(|j| step * j as f64).collect();
    let mut values = Vec::with_capacity(side * side);
    for &a in &h {
        for &b in &z {
            values.push(omega(a, b) + 0.005 * rng.normal());
        }
    }
    GridSamples {
        geometry: Geometry::Axisymmetric,
        h,
        z,
        omega: values,
        source: "bench: demo zone".into(),
    }
}

/// A lattice of about `n` points over [0.7, 1.1] x [0.1, 0.5], z outer.
fn lattice(n: usize) -> Vec<[f64; 2]> {
    let side = (n as f64).sqrt().ceil().max(2.0) as usize;
    let step = 0.4 / (side - 1) as f64;
    (0..side * side)
        .map(|k| {
            [
                0.7 + step * (k % side) as f64,
                0.1 + step * (k / side) as f64,
            ]
        })
        .collect()
}

fn one_thread() -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| Error::Invalid(format!("bench: one-thread pool: {e}")))
}

/// The frame's and the error bars' cost of one fit on `points`.
fn frame_costs(fol: &SampledFoliation, points: &[[f64; 2]], reps: usize) -> Result<Value> {
    let n = points.len() as f64;
    let pool = one_thread()?;
    let mut out = vec![Err(Undefined::DegenerateGradient); points.len()];
    let frame = |out: &mut Vec<_>| {
        pool.install(|| seconds(|| drop(bulk_frame(Geometry::Axisymmetric, fol, points, out))))
    };
    let cold = frame(&mut out);
    let warm = (0..reps.max(1))
        .map(|_| frame(&mut out))
        .fold(f64::INFINITY, f64::min);
    let defined = out.iter().filter(|o| o.is_ok()).count();
    let mut bars = 0usize;
    let std = (0..reps.max(1))
        .map(|_| {
            seconds(|| {
                bars = points
                    .iter()
                    .filter(|p| frame_std(fol, p[0], p[1]).is_ok())
                    .count()
            })
        })
        .fold(f64::INFINITY, f64::min);
    Ok(json!({
        "points": points.len(), "defined": defined, "with_error_bars": bars,
        "segments": fol.field.spline().segments(), "degree": fol.field.spline().degree(),
        "frame_cold_ns_per_point": 1e9 * cold / n,
        "frame_ns_per_point": 1e9 * warm / n,
        "frame_std_ns_per_point": 1e9 * std / n,
    }))
}

/// `n` uniform random samples of the demo zone over [0.6, 1.2] x [0, 0.6];
/// with `hole`, none within 0.05 of (0.8, 0.4) (the demo's
/// `scattered_omega.csv`).
fn scattered_samples(n: usize, hole: bool) -> [Vec<f64>; 3] {
    let mut rng = SplitMix64(2027);
    let [mut h, mut z, mut w] = [Vec::new(), Vec::new(), Vec::new()];
    while h.len() < n {
        let (r, zz) = (rng.uniform(0.6, 1.2), rng.uniform(0.0, 0.6));
        if hole && (r - 0.8).hypot(zz - 0.4) < 0.05 {
            continue;
        }
        h.push(r);
        z.push(zz);
        w.push(omega(r, zz) + 0.005 * rng.normal());
    }
    [h, z, w]
}

/// The data path's section of the bench report: fits (seconds) and the
/// frame with error bars (ns a point) on about `n` points, best of `reps`,
/// with the targets and whether they hold.
pub fn data_cost(n: usize, reps: usize) -> Result<Value> {
    let samples = grid_samples(61);
    let pts = lattice(n);
    let mut grid = serde_json::Map::new();
    let mut fit_s = f64::NAN;
    for (name, degree) in [("quintic", 5), ("cubic", 3)] {
        let opt = PSplineOptions {
            degree,
            ..Default::default()
        };
        let mut field = None;
        let t = (0..reps.max(1))
            .map(|_| seconds(|| field = Some(SampledField::fit(&samples, &opt))))
            .fold(f64::INFINITY, f64::min);
        let fol =
            SampledFoliation::new(field.ok_or_else(|| Error::Invalid("bench: no fit".into()))??);
        let mut row = frame_costs(&fol, &pts, reps)?;
        row["fit_s"] = json!(t);
        if degree == 5 {
            fit_s = t;
        }
        grid.insert(name.into(), row);
    }
    let [h, z, w] = scattered_samples(3000, true);
    let mut segments = [0, 0];
    let mut scattered_fit = || {
        (0..reps.max(1))
            .map(|_| {
                seconds(|| {
                    if let Ok(s) = fit_scattered(&h, &z, &w, &PSplineOptions::default()) {
                        segments = s.segments();
                    }
                })
            })
            .fold(f64::INFINITY, f64::min)
    };
    // The fit's smoothing trials run in parallel: all threads (what a
    // caller sees) and one.
    let scattered = scattered_fit();
    let scattered_one = one_thread()?.install(&mut scattered_fit);
    let std_ns = grid["quintic"]["frame_std_ns_per_point"]
        .as_f64()
        .unwrap_or(f64::NAN);
    Ok(json!({
        "threads": 1,
        "grid_nodes": samples.omega.len(),
        "grid_fit_s": fit_s,
        "grid": grid,
        "frame_std_ns_per_point": std_ns,
        "frame_std_target_ns": FRAME_STD_TARGET_NS,
        "frame_std_target_met": std_ns <= FRAME_STD_TARGET_NS,
        "scattered_fit_3000_s": scattered,
        "scattered_fit_3000_threads": rayon::current_num_threads(),
        "scattered_fit_3000_one_thread_s": scattered_one,
        "scattered_fit_3000_segments": segments,
        "scattered_fit_target_s": SCATTERED_FIT_TARGET_S,
        "scattered_fit_target_met": scattered <= SCATTERED_FIT_TARGET_S,
    }))
}

/// The status line `key` of this process (Linux), bytes.
fn status_bytes(key: &str) -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(key))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
mod glibc {
    unsafe extern "C" {
        /// Return the free memory at the top of the heaps to the system
        /// (glibc's `<malloc.h>`); safe to call at any time.
        pub safe fn malloc_trim(pad: usize) -> i32;
    }
}

/// Hand freed heap memory back to the system, so that memory a step
/// reuses shows in the resident set again.
fn trim() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    glibc::malloc_trim(0);
}

/// Seconds of `f` and the peak resident memory it added (bytes): freed
/// memory is handed back and the peak reset to the current resident set
/// first (Linux, `/proc/self/clear_refs`); None where that is not possible.
fn measured<T>(f: impl FnOnce() -> T) -> (f64, Option<f64>, T) {
    trim();
    let reset = std::fs::write("/proc/self/clear_refs", "5").is_ok();
    let before = status_bytes("VmRSS:");
    let t = Instant::now();
    let out = f();
    let s = t.elapsed().as_secs_f64();
    let peak = status_bytes("VmHWM:");
    let grown = match (reset, before, peak) {
        (true, Some(b), Some(p)) => Some((p - b).max(0.0)),
        _ => None,
    };
    (s, grown, out)
}

/// The slope of log y against log x between the first and last rows.
fn exponent(rows: &[(f64, f64)]) -> f64 {
    match (rows.first(), rows.last()) {
        (Some(a), Some(b)) if b.0 > a.0 && a.1 > 0.0 && b.1 > 0.0 => {
            (b.1 / a.1).ln() / (b.0 / a.0).ln()
        }
        _ => f64::NAN,
    }
}

/// Time and peak memory against size, one thread: grid fits of the demo
/// zone on square grids of about `nodes` nodes (cubic), scattered fits of
/// `samples` points, and the frame with error bars of the 61 x 61 cubic fit
/// on `points` lattice points (its blocks built in the first, untimed,
/// pass); with the growth exponent of each (log-log slope between the
/// smallest and the largest).
pub fn scaling(nodes: &[usize], samples: &[usize], points: &[usize]) -> Result<Value> {
    let pool = one_thread()?;
    let cubic = PSplineOptions {
        degree: 3,
        ..Default::default()
    };
    let mut grid = Vec::new();
    for &n in nodes {
        let side = (n as f64).sqrt().round().max(8.0) as usize;
        let s = grid_samples(side);
        let (t, mem, fit) = pool.install(|| measured(|| SampledField::fit(&s, &cubic)));
        let seg = fit?.spline().segments();
        grid.push(
            json!({"samples": side * side, "segments": seg, "seconds": t, "peak_bytes": mem}),
        );
    }
    let mut scattered = Vec::new();
    for &n in samples {
        let [h, z, w] = scattered_samples(n, false);
        let opt = PSplineOptions::default();
        let (t, mem, fit) = pool.install(|| measured(|| fit_scattered(&h, &z, &w, &opt)));
        let seg = fit?.segments();
        scattered.push(json!({"samples": n, "segments": seg, "seconds": t, "peak_bytes": mem}));
    }
    let fol = SampledFoliation::new(SampledField::fit(&grid_samples(61), &cubic)?);
    let warm = lattice(points.iter().copied().max().unwrap_or(0));
    for p in &warm {
        let _ = frame_std(&fol, p[0], p[1]);
    }
    let mut frames = Vec::new();
    for &n in points {
        let pts = lattice(n);
        let (t, mem, ok) = measured(|| {
            let bars: Vec<_> = pts.iter().map(|p| frame_std(&fol, p[0], p[1])).collect();
            bars.iter().filter(|b| b.is_ok()).count()
        });
        frames.push(json!({"points": pts.len(), "defined": ok, "seconds": t, "peak_bytes": mem}));
    }
    let growth = |rows: &[Value], size: &str, what: &str| {
        let pairs: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| Some((r[size].as_f64()?, r[what].as_f64()?)))
            .collect();
        exponent(&pairs)
    };
    Ok(json!({
        "threads": 1,
        "memory": "peak resident set during the step above the resident set before it (Linux)",
        "grid_fit": {"rows": grid, "time_exponent": growth(&grid, "samples", "seconds"),
                     "memory_exponent": growth(&grid, "samples", "peak_bytes")},
        "scattered_fit": {"rows": scattered, "time_exponent": growth(&scattered, "samples", "seconds"),
                          "memory_exponent": growth(&scattered, "samples", "peak_bytes")},
        "frame_std": {"rows": frames, "time_exponent": growth(&frames, "points", "seconds"),
                      "memory_exponent": growth(&frames, "points", "peak_bytes")},
    }))
}

/// The scaling table ([`scaling`]) as text.
pub fn scaling_table(v: &Value) -> String {
    use std::fmt::Write;
    let mut out = String::from("time and peak memory against size (one thread)\n");
    for (key, size, label) in [
        ("grid_fit", "samples", "grid fit, cubic"),
        ("scattered_fit", "samples", "scattered fit"),
        ("frame_std", "points", "frame + bars"),
    ] {
        let s = &v[key];
        let _ = writeln!(
            out,
            "{label}: time ~ n^{:.2}, memory ~ n^{:.2}",
            s["time_exponent"].as_f64().unwrap_or(f64::NAN),
            s["memory_exponent"].as_f64().unwrap_or(f64::NAN)
        );
        for r in s["rows"].as_array().into_iter().flatten() {
            let mb = r["peak_bytes"]
                .as_f64()
                .map_or("n/a".to_string(), |b| format!("{:.1} MB", b / 1e6));
            let seg = r
                .get("segments")
                .map_or(String::new(), |g| format!(" ({}x{} segments)", g[0], g[1]));
            let _ = writeln!(
                out,
                "  {:>9} {size}{seg}: {:.4} s, {mb}",
                r[size],
                r["seconds"].as_f64().unwrap_or(f64::NAN)
            );
        }
    }
    out
}

/// The data-path section as a table.
pub fn data_table(d: &Value) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "data path (one thread; grid {} nodes; frame on {} points)",
        d["grid_nodes"], d["grid"]["quintic"]["points"]
    );
    let _ = writeln!(
        out,
        "{:<8} {:>9} {:>10} {:>14} {:>12} {:>16}",
        "fit", "segments", "fit (s)", "frame cold", "frame", "frame + bars"
    );
    for name in ["quintic", "cubic"] {
        let r = &d["grid"][name];
        let f = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
        let _ = writeln!(
            out,
            "{:<8} {:>9} {:>10.3} {:>11.0} ns {:>9.0} ns {:>13.0} ns",
            name,
            format!("{}x{}", r["segments"][0], r["segments"][1]),
            f("fit_s"),
            f("frame_cold_ns_per_point"),
            f("frame_ns_per_point"),
            f("frame_std_ns_per_point")
        );
    }
    let g = |k: &str| d[k].as_f64().unwrap_or(f64::NAN);
    let _ = writeln!(
        out,
        "frame + bars (quintic): {:.0} ns a point, target {:.0} ns: {}",
        g("frame_std_ns_per_point"),
        g("frame_std_target_ns"),
        if d["frame_std_target_met"] == json!(true) {
            "met"
        } else {
            "NOT met"
        }
    );
    let _ = writeln!(
        out,
        "scattered fit of 3000 points ({}x{} segments): {:.3} s on {} threads ({:.3} s on one), target {:.1} s: {}",
        d["scattered_fit_3000_segments"][0],
        d["scattered_fit_3000_segments"][1],
        g("scattered_fit_3000_s"),
        d["scattered_fit_3000_threads"],
        g("scattered_fit_3000_one_thread_s"),
        g("scattered_fit_target_s"),
        if d["scattered_fit_target_met"] == json!(true) { "met" } else { "NOT met" }
    );
    out
}

/// The Python section as one line, if it was measured.
pub fn python_line(py: &Value) -> Option<String> {
    let f = |k: &str| py[k].as_f64();
    let b = |k: &str| py["bytes_per_point"][k].as_f64().unwrap_or(f64::NAN);
    Some(format!(
        "Python frame on {} points: {:.2}x the Rust call (outputs=kappa1,kappa3: {:.2}x); {:.0} B a point ({:.0} B with theta and the curvatures only)",
        py["points"],
        f("frame_overhead")?,
        f("frame_curvatures_overhead").unwrap_or(f64::NAN),
        b("all"),
        b("theta,kappa1,kappa3")
    ))
}

/// The Python section: `python/bench/frame_overhead.py` run by `python`
/// (an interpreter with shearfree installed) on `n` points, `rounds`
/// rounds, its JSON report; or why it was skipped. The script compares
/// with `target/release/examples/batch_timing`, which must be built.
pub fn python_overhead(python: &std::path::Path, n: usize, rounds: usize) -> Value {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let script = root.join("python/bench/frame_overhead.py");
    let example = root.join("target/release/examples/batch_timing");
    if !example.exists() {
        return json!({"skipped": format!("{} is not built (cargo build --release --example batch_timing)", example.display())});
    }
    let out = std::process::Command::new(python)
        .arg(&script)
        .args([n.to_string(), rounds.to_string(), "--json".into()])
        .output();
    match out {
        Ok(o) if o.status.success() => {
            let text = String::from_utf8_lossy(&o.stdout);
            serde_json::from_str(text.trim())
                .unwrap_or_else(|e| json!({"skipped": format!("its output is not JSON: {e}")}))
        }
        Ok(o) => json!({"skipped": format!("{} failed: {}", script.display(),
            String::from_utf8_lossy(&o.stderr).lines().last().unwrap_or(""))}),
        Err(e) => json!({"skipped": format!("{}: {e}", python.display())}),
    }
}
