//! The whole benchmark run: workers for every method and workload, the peers,
//! accuracy against the reference, and the report (JSON, table, chart).

use super::chart::{chart_svg, Marker};
use super::{accuracy, peers, points, read_rows, reference, Job, Method, WorkerOutput};
use crate::error::{Error, Result};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Sizes of a run.
#[derive(Clone, Debug)]
pub struct BenchConfig {
    /// W1 points.
    pub n_w1: usize,
    /// W2 points.
    pub n_w2: usize,
    /// W3 grid sides.
    pub w3_sides: Vec<usize>,
    /// Points of the accuracy subsample.
    pub sample: usize,
    /// Repetitions per measurement (best time kept).
    pub reps: usize,
    /// N of the scaling study.
    pub scaling: Vec<usize>,
    /// FD steps.
    pub fd_steps: Vec<f64>,
    /// Run the peers.
    pub peers: bool,
    /// Interleaved rounds for the one-thread speed ratios of the targets
    /// ([`super::paired`]); 0 leaves them out.
    pub rounds: usize,
}

impl BenchConfig {
    /// The workloads as the issue fixes them.
    pub fn full() -> Self {
        BenchConfig {
            n_w1: 1_000_000,
            n_w2: 200_000,
            w3_sides: vec![1000, 3000],
            sample: 200_000,
            reps: 3,
            scaling: vec![1_000, 10_000, 100_000, 1_000_000, 10_000_000],
            fd_steps: (1..=12).map(|k| 10f64.powi(-k)).collect(),
            peers: true,
            rounds: 5,
        }
    }

    /// A quick run (about a tenth of the work).
    pub fn quick() -> Self {
        BenchConfig {
            n_w1: 100_000,
            n_w2: 20_000,
            w3_sides: vec![300, 900],
            sample: 20_000,
            reps: 2,
            scaling: vec![1_000, 10_000, 100_000, 1_000_000],
            fd_steps: (1..=12).map(|k| 10f64.powi(-k)).collect(),
            peers: true,
            rounds: 2,
        }
    }
}

/// The machine, as far as the process can see it.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let mem = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines().next().and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|k| k.parse::<f64>().ok())
            })
        })
        .map(|kb| format!("{:.0} GiB", kb / 1024.0 / 1024.0))
        .unwrap_or_else(|| "unknown memory".into());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    format!(
        "{cpu}, {cores} cores, {mem}, {} {}",
        std::env::consts::OS,
        std::env::consts::ARCH
    )
}

fn run_worker(
    exe: &Path,
    job: Job,
    reps: usize,
    out: Option<&Path>,
    sample: usize,
) -> Result<WorkerOutput> {
    let spec = serde_json::to_string(&job).map_err(|e| Error::Invalid(e.to_string()))?;
    let mut cmd = Command::new(exe);
    cmd.args([
        "bench",
        "--worker",
        &spec,
        "--reps",
        &reps.to_string(),
        "--sample",
        &sample.to_string(),
    ]);
    if let Some(p) = out {
        cmd.arg("--worker-out").arg(p);
    }
    let o = cmd
        .output()
        .map_err(|e| Error::Invalid(format!("cannot start a bench worker: {e}")))?;
    if !o.status.success() {
        return Err(Error::Invalid(format!(
            "bench worker {spec} failed: {}",
            String::from_utf8_lossy(&o.stderr).trim()
        )));
    }
    let s = String::from_utf8_lossy(&o.stdout);
    let line = s.lines().last().unwrap_or("");
    serde_json::from_str(line)
        .map_err(|e| Error::Invalid(format!("bench worker {spec}: unreadable output ({e})")))
}

/// The target speed ratios on one thread: (what, a, b) for the speed of a
/// against b, names as in `workloads.W1`.
const TARGET_RATIOS: [(&str, &str, &str); 3] = [
    (
        "formula path / SymPy-C param (1 thread)",
        "ad_expr_1_thread",
        "sympy_c_param",
    ),
    (
        "compiled AD / closed form (1 thread)",
        "ad_1_thread",
        "closed_form_1_thread",
    ),
    (
        "compiled AD, erfc declared (MonotoneOuter) / closed form (1 thread)",
        "ad_monotone_1_thread",
        "closed_form_1_thread",
    ),
];

/// The target ratios measured in interleaved rounds ([`super::paired`]): W1
/// on one thread, `cfg.n_w1` points, each measurement the best of
/// `cfg.reps`, no output sample. The contestants are the methods of
/// `one_thread` (name, method) that a target ratio names, and the SymPy-C
/// peer where it was built.
fn interleaved(
    cfg: &BenchConfig,
    exe: &Path,
    one_thread: &[(&str, Method)],
    sympy_c: Option<&Path>,
    scratch: &Path,
    log: &mut dyn FnMut(&str),
) -> Value {
    use super::paired::{run_rounds, Contestant};
    if cfg.rounds == 0 {
        return json!({"skipped": "0 rounds asked for"});
    }
    log(&format!(
        "interleaved rounds: {} rounds of the one-thread target ratios",
        cfg.rounds
    ));
    let worker = |name: &str, method: Method| Contestant {
        name: name.to_string(),
        time: Box::new(move || {
            let job = Job::W1 {
                method,
                n: cfg.n_w1,
                threads: 1,
            };
            run_worker(exe, job, cfg.reps, None, 0)
                .map(|w| w.seconds)
                .map_err(|e| e.to_string())
        }),
    };
    let named = |name: &str| {
        TARGET_RATIOS
            .iter()
            .any(|&(_, a, b)| a == name || b == name)
    };
    let mut contestants: Vec<Contestant> = one_thread
        .iter()
        .filter(|&&(name, _)| named(name))
        .map(|&(name, m)| worker(name, m))
        .collect();
    let mut absent = serde_json::Map::new();
    match sympy_c {
        Some(c) => contestants.push(Contestant {
            name: "sympy_c_param".into(),
            time: Box::new(move || {
                let args = [
                    "param".to_string(),
                    cfg.n_w1.to_string(),
                    cfg.reps.max(1).to_string(),
                    scratch.display().to_string(),
                    "0".to_string(),
                ];
                let line = peers::run_c(c, &args)?;
                if line.n != cfg.n_w1 || line.variant != "param" {
                    return Err(format!("unexpected result {line:?}"));
                }
                Ok(line.seconds)
            }),
        }),
        None => {
            absent.insert(
                "sympy_c_param".into(),
                json!("not built in this run (peers skipped or not available)"),
            );
        }
    }
    let rounds = run_rounds(cfg.rounds, &mut contestants);
    let mut seconds = serde_json::Map::new();
    for (name, (t, d)) in rounds
        .names
        .iter()
        .zip(rounds.seconds.iter().zip(&rounds.dropped))
    {
        seconds.insert(
            name.clone(),
            json!(t
                .iter()
                .map(|x| opt(x.is_finite().then_some(*x)))
                .collect::<Vec<_>>()),
        );
        if let Some(why) = d {
            absent.insert(name.clone(), json!(why));
        }
    }
    let ratios: Vec<Value> = TARGET_RATIOS
        .iter()
        .map(|&(what, a, b)| match rounds.speed_ratio(a, b) {
            Some(s) => json!({"what": what, "a": a, "b": b, "median": s.median, "min": s.min,
                              "max": s.max, "per_round": s.per_round}),
            None => json!({"what": what, "a": a, "b": b,
                           "skipped": "no round with a time for both"}),
        })
        .collect();
    json!({
        "rounds": cfg.rounds, "reps": cfg.reps, "points": cfg.n_w1, "threads": 1,
        "order": "the contestants rotated by one place each round",
        "ratio": "time of b / time of a within each round (above 1: a is faster); median and range over the rounds",
        "seconds": seconds, "dropped": absent, "ratios": ratios,
    })
}

fn opt(v: Option<f64>) -> Value {
    v.map(|x| json!(x)).unwrap_or(Value::Null)
}

/// Run the benchmark with workers spawned from `exe` (this binary); temporary
/// files go to `dir`. Returns the JSON report.
pub fn run_bench(
    cfg: &BenchConfig,
    exe: &Path,
    dir: &Path,
    log: &mut dyn FnMut(&str),
) -> Result<Value> {
    std::fs::create_dir_all(dir).map_err(|e| Error::Invalid(format!("{}: {e}", dir.display())))?;
    let all = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let pts = points(cfg.n_w1);
    let k = cfg.sample.min(cfg.n_w1);
    log(&format!(
        "reference: closed form in double-double at {k} points"
    ));
    let refs = reference(&pts[..k]);
    let out_file = |name: &str| -> PathBuf { dir.join(format!("{name}.f64")) };

    let mut w1 = serde_json::Map::new();
    let mut markers = Vec::new();
    let w1_methods: Vec<(&str, Method, usize)> = vec![
        ("ad", Method::Ad, all),
        ("ad_1_thread", Method::Ad, 1),
        ("ad_monotone", Method::AdMonotone, all),
        ("ad_monotone_1_thread", Method::AdMonotone, 1),
        ("ad_expr", Method::AdExpr, all),
        ("ad_expr_1_thread", Method::AdExpr, 1),
        ("theta_input", Method::ThetaInput, all),
        ("closed_form", Method::ClosedForm, all),
        ("closed_form_1_thread", Method::ClosedForm, 1),
    ];
    for &(name, m, threads) in &w1_methods {
        log(&format!(
            "W1 {name} ({threads} thread(s), {} points)",
            cfg.n_w1
        ));
        let f = out_file(name);
        let w = run_worker(
            exe,
            Job::W1 {
                method: m,
                n: cfg.n_w1,
                threads,
            },
            cfg.reps,
            Some(&f),
            k,
        )?;
        let acc = accuracy(&pts[..k], &read_rows(&f, 6)?, &refs, &[0, 1, 2, 3, 4, 5]);
        if threads == all {
            markers.push(Marker {
                label: format!("W1 {name}"),
                ns: 1e9 / w.points_per_s,
                err: acc.max_rel_error_defined,
            });
        }
        w1.insert(name.into(), json!({
            "points_per_s": w.points_per_s, "ns_per_point": 1e9 / w.points_per_s, "threads": threads,
            "max_rel_error": opt(acc.max_rel_error), "max_rel_error_zone": opt(acc.max_rel_error_zone),
            "failed_points": acc.failed, "peak_rss_bytes": w.peak_rss_bytes,
        }));
    }
    let mut fd = Vec::new();
    let mut fd_line = Vec::new();
    for &h in &cfg.fd_steps {
        log(&format!("W1 fd h = {h:e}"));
        let f = out_file("fd");
        let w = run_worker(
            exe,
            Job::W1 {
                method: Method::Fd(h),
                n: cfg.n_w1,
                threads: all,
            },
            cfg.reps,
            Some(&f),
            k,
        )?;
        let acc = accuracy(&pts[..k], &read_rows(&f, 6)?, &refs, &[0, 1, 2, 3, 4, 5]);
        if let Some(e) = acc.max_rel_error_zone {
            fd_line.push((h, 1e9 / w.points_per_s, e));
        }
        fd.push(json!({
            "h": h, "points_per_s": w.points_per_s, "ns_per_point": 1e9 / w.points_per_s,
            "max_rel_error": opt(acc.max_rel_error), "max_rel_error_zone": opt(acc.max_rel_error_zone),
            "max_rel_error_defined": acc.max_rel_error_defined, "failed_points": acc.failed,
            "peak_rss_bytes": w.peak_rss_bytes,
        }));
    }
    w1.insert("fd".into(), Value::Array(fd));
    let mut scaling = Vec::new();
    for &n in &cfg.scaling {
        log(&format!("W1 ad scaling N = {n}"));
        let w = run_worker(
            exe,
            Job::W1 {
                method: Method::Ad,
                n,
                threads: all,
            },
            cfg.reps,
            None,
            0,
        )?;
        scaling.push(json!({"n": n, "points_per_s": w.points_per_s, "seconds": w.seconds, "peak_rss_bytes": w.peak_rss_bytes}));
    }
    w1.insert("ad_scaling".into(), Value::Array(scaling));

    // W2.
    let m = cfg.n_w2.min(cfg.n_w1);
    let km = k.min(m);
    let mut w2 = serde_json::Map::new();
    for (name, threads) in [("ad", all), ("ad_1_thread", 1)] {
        log(&format!("W2 {name} ({threads} thread(s), {m} points)"));
        let f = out_file("w2");
        let w = run_worker(exe, Job::W2 { n: m, threads }, cfg.reps, Some(&f), km)?;
        let acc = accuracy(&pts[..km], &read_rows(&f, 3)?, &refs[..km], &[3, 4, 5]);
        if threads == all {
            markers.push(Marker {
                label: format!("W2 {name}"),
                ns: 1e9 / w.points_per_s,
                err: acc.max_rel_error_defined,
            });
        }
        w2.insert(name.into(), json!({
            "points_per_s": w.points_per_s, "ns_per_point": 1e9 / w.points_per_s, "threads": threads,
            "max_rel_error": opt(acc.max_rel_error), "failed_points": acc.failed, "peak_rss_bytes": w.peak_rss_bytes,
        }));
    }

    // W3.
    let mut w3 = serde_json::Map::new();
    for &side in &cfg.w3_sides {
        log(&format!("W3 {side} x {side} grid"));
        let w = run_worker(exe, Job::W3 { side, threads: all }, 1, None, 0)?;
        let s = w.summary.unwrap_or([f64::NAN; 2]);
        w3.insert(
            format!("ad_{}", side * side),
            json!({
                "points": side * side, "points_per_s": w.points_per_s, "seconds": w.seconds,
                "max_residual": s[0], "rms_residual": s[1], "peak_rss_bytes": w.peak_rss_bytes,
            }),
        );
    }

    // Peers, on the same points.
    let mut sympy_c: Option<PathBuf> = None;
    if cfg.peers {
        let pfile = dir.join("points.f64");
        let phis = super::azimuths(m);
        let mut bytes = Vec::with_capacity(8 * (2 * cfg.n_w1 + m));
        for p in &pts {
            bytes.extend(p[0].to_le_bytes());
        }
        for p in &pts {
            bytes.extend(p[1].to_le_bytes());
        }
        for a in &phis {
            bytes.extend(a.to_le_bytes());
        }
        std::fs::write(&pfile, &bytes)
            .map_err(|e| Error::Invalid(format!("{}: {e}", pfile.display())))?;
        let p = pfile.display().to_string();
        let (o1, o2, o3) = (out_file("jax_w1"), out_file("jax_w2"), out_file("sympy_w1"));
        log("peer: JAX");
        let jax_args = vec![
            p.clone(),
            cfg.n_w1.to_string(),
            m.to_string(),
            k.to_string(),
            o1.display().to_string(),
            o2.display().to_string(),
        ];
        match peers::run(dir, "jax_w1_w2.py", peers::JAX_SCRIPT, &jax_args) {
            Ok(line) => {
                let a1 = accuracy(&pts[..k], &read_rows(&o1, 6)?, &refs, &[0, 1, 2, 3, 4, 5]);
                let a2 = accuracy(&pts[..km], &read_rows(&o2, 3)?, &refs[..km], &[3, 4, 5]);
                markers.push(Marker {
                    label: "W1 JAX".into(),
                    ns: 1e9 / line.w1_points_per_s,
                    err: a1.max_rel_error_defined,
                });
                let w2r = line.w2_points_per_s.unwrap_or(f64::NAN);
                markers.push(Marker {
                    label: "W2 JAX".into(),
                    ns: 1e9 / w2r,
                    err: a2.max_rel_error_defined,
                });
                w1.insert("jax".into(), json!({"points_per_s": line.w1_points_per_s, "ns_per_point": 1e9 / line.w1_points_per_s,
                    "max_rel_error": opt(a1.max_rel_error), "max_rel_error_zone": opt(a1.max_rel_error_zone),
                    "failed_points": a1.failed, "peak_rss_bytes": line.peak_rss_bytes, "version": line.version}));
                w2.insert("jax".into(), json!({"points_per_s": w2r, "ns_per_point": 1e9 / w2r,
                    "max_rel_error": opt(a2.max_rel_error), "failed_points": a2.failed, "peak_rss_bytes": line.peak_rss_bytes}));
            }
            Err(why) => {
                w1.insert("jax".into(), json!({"skipped": why}));
                w2.insert("jax".into(), json!({"skipped": why}));
            }
        }
        log("peer: SymPy");
        let sy_args = vec![
            p,
            cfg.n_w1.to_string(),
            k.to_string(),
            o3.display().to_string(),
        ];
        match peers::run(dir, "sympy_w1.py", peers::SYMPY_SCRIPT, &sy_args) {
            Ok(line) => {
                let a = accuracy(&pts[..k], &read_rows(&o3, 6)?, &refs, &[0, 1, 2, 3, 4, 5]);
                markers.push(Marker {
                    label: "W1 SymPy (lambdify, cse)".into(),
                    ns: 1e9 / line.w1_points_per_s,
                    err: a.max_rel_error_defined,
                });
                w1.insert("sympy".into(), json!({"points_per_s": line.w1_points_per_s, "ns_per_point": 1e9 / line.w1_points_per_s,
                    "max_rel_error": opt(a.max_rel_error), "max_rel_error_zone": opt(a.max_rel_error_zone),
                    "failed_points": a.failed, "peak_rss_bytes": line.peak_rss_bytes, "version": line.version}));
            }
            Err(why) => {
                w1.insert("sympy".into(), json!({"skipped": why}));
            }
        }
        // Compiled peers, one thread each: SymPy's derivation emitted as C
        // (`param`: the scene's constants as run-time inputs; `direct`:
        // folded), and the hand-written limit kernel with its memory floor.
        // They generate the same points (SplitMix64, the bench's seed).
        log("peer: SymPy emitted as C (gcc -O3 -march=native)");
        let c_peers = [
            (
                peers::build_sympy_c(dir),
                [("sympy_c_param", "param"), ("sympy_c_direct", "direct")],
            ),
            (
                peers::build_limit(dir),
                [("limit", "kernel"), ("limit_memory_floor", "mem")],
            ),
        ];
        sympy_c = c_peers[0].0.clone().ok();
        for (exe, variants) in &c_peers {
            for &(key, v) in variants {
                let result = exe.as_ref().map_err(|e| e.clone()).and_then(|exe| {
                    let f = out_file(key);
                    let line = peers::run_c(
                        exe,
                        &[
                            v.to_string(),
                            cfg.n_w1.to_string(),
                            cfg.reps.max(1).to_string(),
                            f.display().to_string(),
                            k.to_string(),
                        ],
                    )?;
                    if line.n != cfg.n_w1 || line.variant != v || line.seconds <= 0.0 {
                        return Err(format!("unexpected result {line:?}"));
                    }
                    Ok((line, f))
                });
                match result {
                    Ok((line, f)) => {
                        let pps = cfg.n_w1 as f64 / line.seconds;
                        let mut entry = json!({"points_per_s": pps, "ns_per_point": 1e9 / pps, "threads": 1,
                            "compiler": "gcc -O3 -march=native"});
                        if v != "mem" {
                            let rows = read_rows(&f, 6)?;
                            let a = accuracy(
                                &pts[..k],
                                &rows[..k.min(rows.len())],
                                &refs,
                                &[0, 1, 2, 3, 4, 5],
                            );
                            if rows.len() < k {
                                entry["skipped_accuracy"] =
                                    json!(format!("{} of {k} sample rows", rows.len()));
                            } else {
                                markers.push(Marker {
                                    label: format!("W1 {key} (1 thread)"),
                                    ns: 1e9 / pps,
                                    err: a.max_rel_error_defined,
                                });
                                entry["max_rel_error"] = opt(a.max_rel_error);
                                entry["max_rel_error_zone"] = opt(a.max_rel_error_zone);
                                entry["failed_points"] = json!(a.failed);
                            }
                        } else {
                            entry["note"] =
                                json!("reads r, z and writes six doubles per point: no physics");
                        }
                        w1.insert(key.into(), entry);
                    }
                    Err(why) => {
                        w1.insert(key.into(), json!({"skipped": why}));
                    }
                }
            }
        }
    }
    let one_thread: Vec<(&str, Method)> = w1_methods
        .iter()
        .filter(|&&(_, _, threads)| threads == 1)
        .map(|&(name, m, _)| (name, m))
        .collect();
    let paired = interleaved(
        cfg,
        exe,
        &one_thread,
        sympy_c.as_deref(),
        &dir.join("paired.f64"),
        log,
    );
    let nj = (cfg.n_w1 / 10).max(1000);
    log(&format!(
        "Jacobian cost ({nj} points, one thread, in process)"
    ));
    let jac = super::jacobian::jacobian_cost(nj, cfg.reps)?;
    let nd = (cfg.n_w1 / 10).max(10_000);
    log(&format!(
        "data path (fits, frame with error bars on {nd} points, one thread)"
    ));
    let data = super::data::data_cost(nd, cfg.reps)?;
    let chart = chart_svg(
        "W1/W2 speed against accuracy (demo scene)",
        &markers,
        &fd_line,
        1e-17,
    )?;
    Ok(json!({
        "workloads": {"W1": w1, "W2": w2, "W3": w3},
        "jacobian": jac,
        "data": data,
        "paired": paired,
        "machine": machine(),
        "config": {"n_w1": cfg.n_w1, "n_w2": m, "w3_sides": cfg.w3_sides, "accuracy_sample": k, "reps": cfg.reps,
                   "reference": "closed form of the demo foliation in double-double arithmetic (twofloat)"},
        "chart_svg": chart,
    }))
}

/// The Jacobian-cost section as a table.
pub fn jacobian_table(j: &Value) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "parameter Jacobian of the residual ({} points, {} thread, formula path): residual alone {:.1} ns/point; \
the parametric code with f64 (no derivatives) {:.1} ns/point",
        j["points"], j["threads"], j["residual_ns_per_point"].as_f64().unwrap_or(f64::NAN),
        j["parametric_f64_ns_per_point"].as_f64().unwrap_or(f64::NAN)
    );
    let _ = writeln!(
        out,
        "  {:>2} {:<14} {:>10} {:>8} {:>8} {:>12}",
        "k", "free", "ns/point", "ratio", "target", "max |dR|"
    );
    for r in j["jacobian"].as_array().into_iter().flatten() {
        let free: Vec<&str> = r["free"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|x| x.as_str())
            .collect();
        let _ = writeln!(
            out,
            "  {:>2} {:<14} {:>10.1} {:>8.2} {:>8.2} {:>12.1e}",
            r["k"],
            free.join(","),
            r["ns_per_point"].as_f64().unwrap_or(f64::NAN),
            r["ratio_to_residual"].as_f64().unwrap_or(f64::NAN),
            r["target_ratio"].as_f64().unwrap_or(f64::NAN),
            r["max_residual_difference"].as_f64().unwrap_or(f64::NAN),
        );
    }
    out
}

/// The report as a table.
pub fn table(v: &Value) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(out, "machine: {}", v["machine"].as_str().unwrap_or(""));
    let _ = writeln!(out, "accuracy: {} (max over the first {} points; error = |x - ref| / max|ref| per column, rho g for residuals)",
        v["config"]["reference"].as_str().unwrap_or(""), v["config"]["accuracy_sample"]);
    let f = |x: &Value| {
        x.as_f64()
            .map(|v| format!("{v:.3e}"))
            .unwrap_or_else(|| "-".into())
    };
    let mb = |x: &Value| {
        x.as_f64()
            .map(|v| format!("{:.0}", v / 1048576.0))
            .unwrap_or_else(|| "-".into())
    };
    for wl in ["W1", "W2"] {
        let _ = writeln!(
            out,
            "\n{wl}: {:<24} {:>12} {:>10} {:>12} {:>12} {:>8} {:>8}",
            "method", "points/s", "ns/point", "max rel err", "zone err", "failed", "RSS MB"
        );
        if let Some(map) = v["workloads"][wl].as_object() {
            for (name, m) in map {
                if name == "fd" || name == "ad_scaling" {
                    continue;
                }
                if let Some(s) = m.get("skipped") {
                    let _ = writeln!(out, "    {name:<24} skipped: {}", s.as_str().unwrap_or(""));
                    continue;
                }
                let _ = writeln!(
                    out,
                    "    {:<24} {:>12} {:>10.1} {:>12} {:>12} {:>8} {:>8}",
                    name,
                    f(&m["points_per_s"]),
                    m["ns_per_point"].as_f64().unwrap_or(f64::NAN),
                    f(&m["max_rel_error"]),
                    f(&m["max_rel_error_zone"]),
                    m["failed_points"],
                    mb(&m["peak_rss_bytes"])
                );
            }
        }
    }
    let w1 = &v["workloads"]["W1"];
    let pps = |name: &str| w1[name]["points_per_s"].as_f64();
    if let Some(limit) = pps("limit") {
        let _ = writeln!(
            out,
            "\nW1 on one thread against the limit kernel ({:.1} ns/point): time / limit's time",
            1e9 / limit
        );
        for name in [
            "ad_1_thread",
            "ad_monotone_1_thread",
            "ad_expr_1_thread",
            "closed_form_1_thread",
            "sympy_c_param",
            "sympy_c_direct",
            "limit_memory_floor",
        ] {
            if let Some(p) = pps(name) {
                let _ = writeln!(out, "    {name:<24} {:>8.2}x", limit / p);
            }
        }
    }
    for (what, a, b) in TARGET_RATIOS {
        if let (Some(x), Some(y)) = (pps(a), pps(b)) {
            let _ = writeln!(out, "speed ratio, {what}, single run: {:.2}", x / y);
        }
    }
    let paired = &v["paired"];
    if let Some(ratios) = paired["ratios"].as_array() {
        let _ = writeln!(
            out,
            "\nspeed ratios in {} interleaved rounds (W1, {} points, 1 thread, each time the best of {}; \
the ratio within each round, its median and range):",
            paired["rounds"], paired["points"], paired["reps"]
        );
        for r in ratios {
            let what = r["what"].as_str().unwrap_or("");
            match (r["median"].as_f64(), r["min"].as_f64(), r["max"].as_f64()) {
                (Some(m), Some(lo), Some(hi)) => {
                    let _ = writeln!(out, "    {what}: {m:.2} ({lo:.2} - {hi:.2})");
                }
                _ => {
                    let why = r["skipped"].as_str().unwrap_or("no ratio");
                    let _ = writeln!(out, "    {what}: skipped ({why})");
                }
            }
        }
        for (name, why) in paired["dropped"].as_object().into_iter().flatten() {
            let _ = writeln!(out, "    {name}: {}", why.as_str().unwrap_or(""));
        }
    }
    if let Some(fd) = v["workloads"]["W1"]["fd"].as_array() {
        let _ = writeln!(out, "\nW1 central finite differences of omega:");
        let _ = writeln!(
            out,
            "    {:>8} {:>12} {:>14} {:>14} {:>10}",
            "h", "points/s", "err (all)", "err (|u|<2)", "failed"
        );
        for e in fd {
            let _ = writeln!(
                out,
                "    {:>8.0e} {:>12} {:>14} {:>14} {:>10}",
                e["h"].as_f64().unwrap_or(0.0),
                f(&e["points_per_s"]),
                f(&e["max_rel_error"]),
                f(&e["max_rel_error_zone"]),
                e["failed_points"]
            );
        }
    }
    if let Some(sc) = v["workloads"]["W1"]["ad_scaling"].as_array() {
        let _ = writeln!(out, "\nW1 AD throughput against N:");
        for e in sc {
            let _ = writeln!(
                out,
                "    N = {:>9}  {:>12} points/s  {:>8.4} s  RSS {} MB",
                e["n"],
                f(&e["points_per_s"]),
                e["seconds"].as_f64().unwrap_or(0.0),
                mb(&e["peak_rss_bytes"])
            );
        }
    }
    if let Some(w3) = v["workloads"]["W3"].as_object() {
        let _ = writeln!(out, "\nW3 streamed grid summary:");
        for (_, e) in w3 {
            let _ = writeln!(
                out,
                "    {:>9} points  {:>12} points/s  max |R| {}  RMS |R| {}  peak RSS {} MB",
                e["points"],
                f(&e["points_per_s"]),
                f(&e["max_residual"]),
                f(&e["rms_residual"]),
                mb(&e["peak_rss_bytes"])
            );
        }
    }
    if v["data"].is_object() {
        let _ = write!(out, "\n{}", super::data::data_table(&v["data"]));
    }
    if let Some(line) = super::data::python_line(&v["python"]) {
        let _ = writeln!(out, "{line}");
    }
    if v["jacobian"].is_object() {
        let _ = write!(out, "\n{}", jacobian_table(&v["jacobian"]));
    }
    out
}
