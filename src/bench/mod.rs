//! The benchmark: speed against accuracy on fixed workloads, for the AD path,
//! hand-written derivatives, finite differences and the peers (JAX, SymPy).
//!
//! * W1: theta, kappa1, kappa3 and the three force residuals of the demo
//!   scene at N points uniform in r in [0.5, 1.2], z in [0.05, 0.55].
//! * W2: d_j sigma_ij of the embedded Cartesian stress at M of those points
//!   (random azimuth), projected on the frame, minus F.
//! * W3: max and RMS |residual| over a side x side grid, streamed.
//!
//! Every measurement runs in a worker process (the same binary, hidden
//! `--worker` mode) so that its peak resident memory is its own. Accuracy is
//! judged against the closed form in double-double arithmetic (`TwoFloat`,
//! about 32 digits) on a subsample of the points.

pub mod chart;
pub mod closed_form;
pub mod data;
pub mod fd;
pub mod jacobian;
pub mod paired;
pub mod peers;
pub mod suite;

use crate::ad::DualF64;
use crate::error::Undefined;
use crate::error::{Error, Result};
use crate::kernel::batch::bulk_residual;
use crate::kernel::residual::{residual_with, ResidualValues};
use crate::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use crate::model::field::ScalarField;
use crate::model::foliation::{AngleField, Foliation, FoliationSpec, LevelSet};
use crate::model::geometry::Geometry;
use crate::model::stress::StressModel;
use crate::studies::demo::DemoScene;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// nu of the workloads (P' = P).
pub const NU: f64 = 1.0;
/// Seed of the workloads' points.
pub const SEED: u64 = 20060331;

/// The workloads' points: r uniform in [0.5, 1.2], z uniform in [0.05, 0.55].
pub fn points(n: usize) -> Vec<[f64; 2]> {
    let mut rng = crate::numerics::rng::SplitMix64(SEED);
    (0..n)
        .map(|_| [0.5 + 0.7 * rng.unit(), 0.05 + 0.5 * rng.unit()])
        .collect()
}

/// Azimuths for W2, uniform in [0, 2 pi).
pub fn azimuths(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| (i as f64 * 0.618_033_988_749_895).fract() * std::f64::consts::TAU)
        .collect()
}

/// The demo's sheet angle in closed form, theta = atan(Rc' + u W'), as an
/// angle field generic over the dual type: the cheapest input (first
/// derivatives only) describing the same sheets as the level function.
#[derive(Clone, Copy, Debug)]
pub struct DemoTheta(pub DemoScene);

impl ScalarField for DemoTheta {
    #[inline]
    fn value<D: DualF64>(&self, r: D, z: D) -> D {
        let s = &self.0;
        let zr = z / s.rs;
        let rc = (-zr.powf(2.5) + 1.0) * s.rs;
        let rc1 = -(zr.powf(1.5) * 2.5);
        let zz = z + s.z0;
        let w = (zz / s.height).powf(0.4) * s.w0;
        let w1 = w * 0.4 / zz;
        let u = (r - rc) / w;
        (rc1 + u * w1).atan()
    }
}

/// A method of computing W1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The library's AD path with the foliation as Rust code (monomorphised).
    Ad,
    /// The library's AD path with the foliation as Rust code, its outer erfc
    /// declared (`MonotoneOuter`): differentiated through erfc's argument.
    AdMonotone,
    /// The AD path through the expression interpreter (what the command line runs).
    AdExpr,
    /// AD with the angle field as input (first derivatives only).
    ThetaInput,
    /// Hand-written derivatives.
    ClosedForm,
    /// Central finite differences of omega with step h.
    Fd(f64),
}

/// One measurement, as a worker runs it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "workload")]
pub enum Job {
    /// W1 with a method.
    W1 {
        /// Method.
        method: Method,
        /// Points.
        n: usize,
        /// Threads.
        threads: usize,
    },
    /// W2 by AD.
    W2 {
        /// Points.
        n: usize,
        /// Threads.
        threads: usize,
    },
    /// W3 on a side x side grid.
    W3 {
        /// Grid side.
        side: usize,
        /// Threads.
        threads: usize,
    },
}

/// What a worker reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorkerOutput {
    /// The job.
    pub job: Job,
    /// Best wall time over the repetitions, seconds.
    pub seconds: f64,
    /// Points per second.
    pub points_per_s: f64,
    /// Peak resident memory of the worker process (VmHWM), bytes.
    pub peak_rss_bytes: Option<u64>,
    /// Points where the method gave no result.
    pub failed: usize,
    /// W3: (max |R|, RMS |R|).
    pub summary: Option<[f64; 2]>,
}

/// Peak resident set size of this process (Linux), bytes.
pub fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| Error::Invalid(format!("thread pool: {e}")))
}

const CHUNK: usize = 4096;

fn row(r: &std::result::Result<ResidualValues, Undefined>) -> [f64; 6] {
    match r {
        Ok(v) => [
            v.theta,
            v.kappa1,
            v.kappa3,
            v.residual[0],
            v.residual[1],
            v.residual[2],
        ],
        Err(_) => [f64::NAN; 6],
    }
}

/// The library's AD paths through the batch call (`bulk_residual` on each
/// block of CHUNK points, blocks in parallel), as a solver would call them.
fn library_rows<F: Foliation + Sync, S: StressModel + Sync>(
    fol: &F,
    st: &S,
    body: BodyForce,
    pts: &[[f64; 2]],
    out: &mut [[f64; 6]],
) -> Result<()> {
    out.par_chunks_mut(CHUNK)
        .zip(pts.par_chunks(CHUNK))
        .try_for_each(|(o, p)| {
            let mut r = vec![Err(Undefined::DegenerateGradient); p.len()];
            bulk_residual(Geometry::Axisymmetric, fol, st, body, p, &mut r)?;
            for (oi, ri) in o.iter_mut().zip(&r) {
                *oi = row(ri);
            }
            Ok(())
        })
}

/// Evaluate W1 with a method on `pts` into `out`.
pub fn w1_eval(method: Method, pts: &[[f64; 2]], out: &mut [[f64; 6]]) -> Result<()> {
    let scene = DemoScene::default();
    let body = BodyForce {
        rho_g: scene.rho_g,
        incline: 0.0,
    };
    let go = |f: &(dyn Fn([f64; 2]) -> [f64; 6] + Sync), out: &mut [[f64; 6]]| {
        out.par_chunks_mut(CHUNK)
            .zip(pts.par_chunks(CHUNK))
            .for_each(|(o, p)| {
                for (oi, pi) in o.iter_mut().zip(p) {
                    *oi = f(*pi);
                }
            });
    };
    match method {
        Method::Ad => {
            let fol = LevelSet(scene.omega());
            library_rows(&fol, &scene.stress(), body, pts, out)?;
        }
        Method::AdMonotone => {
            let fol = LevelSet(scene.omega_through_erfc()?);
            library_rows(&fol, &scene.stress(), body, pts, out)?;
        }
        Method::AdExpr => {
            let params = Default::default();
            let fol = FoliationSpec::of_kind(
                crate::model::foliation::FoliationKind::Omega,
                &scene.omega_formula(),
                Geometry::Axisymmetric,
                "A",
                &params,
            )?;
            let mu = scene.mu.to_string();
            let law = Constitutive::from_formulas(
                Geometry::Axisymmetric,
                LawFormulas {
                    mu: &mu,
                    nu: "1",
                    pressure: "hydrostatic",
                },
                scene.height,
                body,
                &params,
            )?;
            library_rows(&fol, &law, body, pts, out)?;
        }
        Method::ThetaInput => {
            let fol = AngleField(DemoTheta(scene));
            library_rows(&fol, &scene.stress(), body, pts, out)?;
        }
        Method::ClosedForm => go(
            &|p| closed_form::w1_point::<f64>(&scene, NU, p[0], p[1]),
            out,
        ),
        Method::Fd(h) => go(
            &|p| fd::w1_point(&scene, NU, h, p[0], p[1]).unwrap_or([f64::NAN; 6]),
            out,
        ),
    }
    Ok(())
}

/// W2 at the points with azimuths: [R1, R2, R3] from the Cartesian divergence.
pub fn w2_eval(pts: &[[f64; 2]], phis: &[f64], out: &mut [[f64; 3]]) {
    let scene = DemoScene::default();
    let fol = LevelSet(scene.omega());
    let st = scene.stress();
    let body = BodyForce {
        rho_g: scene.rho_g,
        incline: 0.0,
    };
    out.par_chunks_mut(CHUNK)
        .zip(pts.par_chunks(CHUNK).zip(phis.par_chunks(CHUNK)))
        .for_each(|(o, (p, ph))| {
            for ((oi, pi), phi) in o.iter_mut().zip(p).zip(ph) {
                *oi = match crate::kernel::divergence::div_cartesian_and_theta(
                    Geometry::Axisymmetric,
                    &fol,
                    &st,
                    pi[0],
                    pi[1],
                    *phi,
                ) {
                    Ok((d, t)) => {
                        // theta from the same evaluation (not the foliation again).
                        let f = body.along_frame(t);
                        [d[0] - f[0], d[1] - f[1], d[2] - f[2]]
                    }
                    Err(_) => [f64::NAN; 3],
                };
            }
        });
}

/// W3: (max |R|, RMS |R|) over a side x side grid, streamed row by row; the
/// reduction is in a fixed order, so the result does not depend on threads.
pub fn w3_eval(side: usize) -> [f64; 2] {
    let scene = DemoScene::default();
    let fol = LevelSet(scene.omega());
    let st = scene.stress();
    let body = BodyForce {
        rho_g: scene.rho_g,
        incline: 0.0,
    };
    let per_row: Vec<(f64, f64)> = (0..side)
        .into_par_iter()
        .map(|i| {
            let r = 0.5 + 0.7 * i as f64 / (side - 1).max(1) as f64;
            let (mut mx, mut s2) = (0.0f64, 0.0f64);
            for j in 0..side {
                let z = 0.05 + 0.5 * j as f64 / (side - 1).max(1) as f64;
                if let Ok(v) = residual_with(Geometry::Axisymmetric, &fol, &st, body, r, z) {
                    mx = mx.max(v.norm);
                    s2 += v.norm * v.norm;
                }
            }
            (mx, s2)
        })
        .collect();
    let (mx, s2) = per_row
        .iter()
        .fold((0.0f64, 0.0f64), |(m, s), (a, b)| (m.max(*a), s + b));
    [mx, (s2 / (side * side) as f64).sqrt()]
}

/// The best wall time of `reps` runs of `f`.
fn time_best(reps: usize, mut f: impl FnMut() -> Result<()>) -> Result<f64> {
    let mut best = f64::INFINITY;
    for _ in 0..reps.max(1) {
        let t = std::time::Instant::now();
        f()?;
        best = best.min(t.elapsed().as_secs_f64());
    }
    Ok(best)
}

/// Rows without a finite result, and the first `sample` rows as little-endian bytes.
fn failures_and_sample<const K: usize>(out: &[[f64; K]], sample: usize) -> (usize, Vec<u8>) {
    let failed = out
        .iter()
        .filter(|o| o.iter().any(|v| !v.is_finite()))
        .count();
    let bytes = out
        .iter()
        .take(sample)
        .flat_map(|o| o.iter().flat_map(|v| v.to_le_bytes()))
        .collect();
    (failed, bytes)
}

/// Run one job in this process, writing up to `sample` output rows to `out`.
pub fn run_job(
    job: Job,
    reps: usize,
    out_path: Option<&Path>,
    sample: usize,
) -> Result<WorkerOutput> {
    let best;
    let mut failed = 0;
    let mut summary = None;
    let n;
    let threads = match job {
        Job::W1 { threads, .. } | Job::W2 { threads, .. } | Job::W3 { threads, .. } => threads,
    };
    let pool = pool(threads)?;
    let mut bytes: Vec<u8> = Vec::new();
    match job {
        Job::W1 { method, n: nn, .. } => {
            n = nn;
            let pts = points(nn);
            let mut out = vec![[0.0; 6]; nn];
            best = time_best(reps, || pool.install(|| w1_eval(method, &pts, &mut out)))?;
            (failed, bytes) = failures_and_sample(&out, sample);
        }
        Job::W2 { n: nn, .. } => {
            n = nn;
            let pts = points(nn);
            let phis = azimuths(nn);
            let mut out = vec![[0.0; 3]; nn];
            best = time_best(reps, || {
                pool.install(|| w2_eval(&pts, &phis, &mut out));
                Ok(())
            })?;
            (failed, bytes) = failures_and_sample(&out, sample);
        }
        Job::W3 { side, .. } => {
            n = side * side;
            best = time_best(reps, || {
                summary = Some(pool.install(|| w3_eval(side)));
                Ok(())
            })?;
        }
    }
    if let Some(p) = out_path {
        std::fs::write(p, &bytes)
            .map_err(|e| Error::Invalid(format!("bench output {}: {e}", p.display())))?;
    }
    Ok(WorkerOutput {
        job,
        seconds: best,
        points_per_s: n as f64 / best,
        peak_rss_bytes: peak_rss_bytes(),
        failed,
        summary,
    })
}

/// The high-precision reference for W1 at the points (closed form in double-double).
pub fn reference(pts: &[[f64; 2]]) -> Vec<[f64; 6]> {
    let scene = DemoScene::default();
    pts.par_iter()
        .map(|p| closed_form::w1_point::<closed_form::Dd>(&scene, NU, p[0], p[1]))
        .collect()
}

/// Errors of W1 outputs against the reference: the largest over points and
/// columns of |x - ref| / norm, with norm = max |ref| of the column for
/// theta, kappa1, kappa3 and rho g for the residuals; over all points and over
/// the shear zone |u| < 2. Rows with non-finite values count as failures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Accuracy {
    /// Over every point (None when some point failed).
    pub max_rel_error: Option<f64>,
    /// Over the points where the method gave a result.
    pub max_rel_error_defined: f64,
    /// Over the shear zone |u| < 2 (None when some point there failed).
    pub max_rel_error_zone: Option<f64>,
    /// Points without a result.
    pub failed: usize,
}

/// The shear-zone coordinate u = (r - Rc(z))/W(z) of the demo.
pub fn zone_u(p: [f64; 2]) -> f64 {
    let s = DemoScene::default();
    let w = s.w0 * ((p[1] + s.z0) / s.height).powf(0.4);
    (p[0] - s.center(p[1])) / w
}

/// Compare outputs (k columns, the first k of W1's or W2's R columns) with the reference.
pub fn accuracy(pts: &[[f64; 2]], out: &[Vec<f64>], refs: &[[f64; 6]], cols: &[usize]) -> Accuracy {
    let scene = DemoScene::default();
    let mut norm = [0.0f64; 6];
    for r in refs {
        for c in 0..3 {
            norm[c] = norm[c].max(r[c].abs());
        }
    }
    for n in norm.iter_mut().skip(3) {
        *n = scene.rho_g;
    }
    let mut acc = Accuracy::default();
    let (mut all, mut zone) = (0.0f64, 0.0f64);
    let (mut failed_zone, mut failed) = (0usize, 0usize);
    for ((p, o), r) in pts.iter().zip(out).zip(refs) {
        let in_zone = zone_u(*p).abs() < 2.0;
        if o.iter().any(|v| !v.is_finite()) {
            failed += 1;
            if in_zone {
                failed_zone += 1;
            }
            continue;
        }
        let e = cols
            .iter()
            .zip(o)
            .map(|(&c, v)| (v - r[c]).abs() / norm[c])
            .fold(0.0f64, f64::max);
        all = all.max(e);
        if in_zone {
            zone = zone.max(e);
        }
    }
    acc.failed = failed;
    acc.max_rel_error_defined = all;
    acc.max_rel_error = (failed == 0).then_some(all);
    acc.max_rel_error_zone = (failed_zone == 0).then_some(zone);
    acc
}

/// Read `cols`-column rows of little-endian f64 from a file.
pub fn read_rows(path: &Path, cols: usize) -> Result<Vec<Vec<f64>>> {
    let b = std::fs::read(path).map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))?;
    Ok(b.chunks_exact(8 * cols)
        .map(|row| {
            row.chunks_exact(8)
                .map(|x| f64::from_le_bytes(x.try_into().unwrap_or([0; 8])))
                .collect()
        })
        .collect())
}
