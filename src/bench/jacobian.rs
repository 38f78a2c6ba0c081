//! The cost of the residual's parameter Jacobian against the residual alone,
//! on the formula path (what `shearfree residual` and `shearfree balance`
//! run), one thread, in this process: the demo scene with the friction law
//! mu = m (1 - q theta^2 / 2) and the level function's width W0 and exponent
//! a as parameters.
//!
//! * `residual`: `bulk_residual` with every parameter fixed (the plain path).
//! * `k = 1` (m), `k = 2` (m, q): parameters of the law only.
//! * `k = 4` (m, q, a, W0): two of them inside the level function, so its
//!   second-order space jet carries the parameter derivatives too.
//!
//! The target of issue 13 is a cost of at most 1 + 0.5 k times the residual's.

use crate::error::Result;
use crate::expr::Params;
use crate::kernel::batch::bulk_residual;
use crate::kernel::jacobian::bulk_residual_jacobian;
use crate::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use crate::model::foliation::{FoliationKind, FoliationSpec};
use crate::model::geometry::Geometry;
use crate::model::parametric::{
    BuildOptions, FoliationInput, FreeParameter, ParametricScene, StressInput,
};
use crate::studies::demo::DemoScene;
use serde_json::{json, Value};
use std::time::Instant;

const OMEGA: &str = "0.5*erfc((r - RS*(1 - (z/RS)^a))/(w*((z + Z0)/H)^0.4))";
const MU: &str = "m*(1 - q*theta^2/2)";

fn best_of<F: FnMut()>(reps: usize, mut f: F) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    best
}

/// Nanoseconds per point of the residual and of the residual with its
/// Jacobian for k = 1, 2, 4 free parameters, at `n` workload points, best of
/// `reps`; with the ratios and the target 1 + 0.5 k.
pub fn jacobian_cost(n: usize, reps: usize) -> Result<Value> {
    let s = DemoScene::default();
    let pts = super::points(n);
    let body = BodyForce {
        rho_g: s.rho_g,
        incline: 0.0,
    };
    let all: Vec<(&str, f64)> = vec![("m", 0.4), ("q", 1.5), ("a", 2.5), ("w", s.w0)];
    let mut fixed: Params = [("RS", s.rs), ("Z0", s.z0), ("H", s.height)]
        .iter()
        .map(|(k, v)| (k.to_string(), *v))
        .collect();
    // The plain path: every parameter a number.
    let mut plain = fixed.clone();
    plain.extend(all.iter().map(|(k, v)| (k.to_string(), *v)));
    let g = Geometry::Axisymmetric;
    let fol = FoliationSpec::of_kind(FoliationKind::Omega, OMEGA, g, "A", &plain)?;
    let law_formulas = LawFormulas {
        mu: MU,
        nu: "1",
        pressure: "hydrostatic",
    };
    let law = Constitutive::from_formulas(g, law_formulas, s.height, body, &plain)?;
    let mut out = vec![Err(crate::error::Undefined::DegenerateGradient); n];
    let t0 = best_of(reps, || {
        let _ = bulk_residual(g, &fol, &law, body, &pts, &mut out);
    });
    let ns0 = 1e9 * t0 / n as f64;
    let mut rows = Vec::new();
    let mut f64_path = f64::NAN;
    for k in [1usize, 2, 4] {
        let free: Vec<FreeParameter> = all[..k]
            .iter()
            .map(|(name, v)| FreeParameter::new(name, *v))
            .collect();
        fixed.clear();
        fixed
            .extend([("RS", s.rs), ("Z0", s.z0), ("H", s.height)].map(|(a, b)| (a.to_string(), b)));
        fixed.extend(all[k..].iter().map(|(a, b)| (a.to_string(), *b)));
        let sc = ParametricScene::from_formulas(
            g,
            FoliationInput::Formula {
                kind: "omega",
                source: OMEGA,
                label: "A",
            },
            StressInput::Law {
                law: law_formulas,
                height: s.height,
            },
            body,
            &fixed,
            free,
            &pts[..pts.len().min(1000)],
            BuildOptions {
                orient: false,
                drop_unused: false,
            },
        )?;
        let start = sc.start();
        if k == 1 {
            // The same generic code instantiated with f64: what the nesting costs.
            let t = best_of(reps, || {
                for (o, p) in out.iter_mut().zip(&pts) {
                    let r = crate::kernel::jacobian::residual_parametric::<f64, _, _>(
                        g,
                        &sc.foliation,
                        &sc.stress,
                        sc.body,
                        &start,
                        p[0],
                        p[1],
                    );
                    if let (Ok(v), Ok(r)) = (o.as_mut(), r) {
                        v.residual = r.residual;
                    }
                }
            });
            f64_path = 1e9 * t / n as f64;
        }
        let mut jout = vec![Err(crate::error::Undefined::DegenerateGradient); n];
        let t = best_of(reps, || {
            let _ = bulk_residual_jacobian(
                g,
                &sc.foliation,
                &sc.stress,
                sc.body,
                &start,
                &pts,
                &mut jout,
            );
        });
        // The Jacobian path's residual is the plain one (to rounding).
        let worst = largest_difference(&out, &jout);
        let ns = 1e9 * t / n as f64;
        rows.push(json!({
            "k": k,
            "free": all[..k].iter().map(|p| p.0).collect::<Vec<_>>(),
            "ns_per_point": ns,
            "ratio_to_residual": ns / ns0,
            "target_ratio": 1.0 + 0.5 * k as f64,
            "max_residual_difference": worst,
        }));
    }
    Ok(json!({
        "points": n,
        "threads": 1,
        "omega": OMEGA,
        "mu": MU,
        "residual_ns_per_point": ns0,
        "parametric_f64_ns_per_point": f64_path,
        "jacobian": rows,
    }))
}

/// The largest difference of the residuals of the plain path `plain` and
/// the Jacobian path `jacobian`, relative to 1 + |R|.
fn largest_difference(
    plain: &[Result<crate::kernel::residual::ResidualValues, crate::error::Undefined>],
    jacobian: &[Result<crate::kernel::jacobian::ResidualJacobian, crate::error::Undefined>],
) -> f64 {
    let mut worst = 0.0f64;
    for (a, b) in plain.iter().zip(jacobian) {
        if let (Ok(a), Ok(b)) = (a, b) {
            for c in 0..3 {
                worst = worst.max((a.residual[c] - b.residual[c]).abs() / (1.0 + a.norm));
            }
        }
    }
    worst
}
