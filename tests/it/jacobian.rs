//! The residual's parameter Jacobian dR/dp: the relative scale, the batch
//! and fast paths against the per-point and nested references and central
//! differences, and points where a derivative is not finite.

use super::balance::*;
use shearfree::expr::Params;
use shearfree::kernel::jacobian::{residual_jacobian, residual_parametric};
use shearfree::model::constitutive::LawFormulas;
use shearfree::model::parametric::{FreeParameter, StressInput};
use shearfree::prelude::*;
use shearfree::studies::balance::ResidualScale;

#[test]
fn the_relative_jacobian_agrees_with_central_differences() {
    use shearfree::studies::balance::point_residuals;
    let stress = StressInput::Law {
        law: LawFormulas {
            mu: "m*(1 - q*theta^2/2)",
            nu: "1 + n*theta^2",
            pressure: "c*(1.3 - z) + 0.1*r",
        },
        height: 1.2,
    };
    let free = vec![
        FreeParameter::new("a", 2.5),
        FreeParameter::new("m", 0.4),
        FreeParameter::new("q", 1.5),
        FreeParameter::new("n", 0.2),
        FreeParameter::new("c", 0.9),
    ];
    let at = [[0.93, 0.3], [0.88, 0.2]];
    let sc = scene(
        Geometry::Axisymmetric,
        "omega",
        "0.5*erfc((r - 1 + z^a)/(0.08*(z + 0.02)^0.4))",
        stress,
        upright(),
        &Params::new(),
        free,
        &at,
    );
    let p0 = sc.start();
    let eval = |p: &[f64]| {
        point_residuals(
            sc.geometry,
            &sc.foliation,
            &sc.stress,
            sc.body,
            p,
            &at,
            ResidualScale::Stress,
        )
        .unwrap()
    };
    let base = eval(&p0);
    for j in 0..p0.len() {
        let (up, dn, h) = central_steps(&p0, j);
        let (u, d) = (eval(&up), eval(&dn));
        for i in 0..at.len() {
            let b = base[i].as_ref().unwrap();
            for c in 0..3 {
                let fd = (u[i].as_ref().unwrap().residual[c] - d[i].as_ref().unwrap().residual[c])
                    / (2.0 * h);
                let ad = b.jacobian[c][j];
                let scale = ad
                    .abs()
                    .max(1e-3 * b.residual.iter().map(|v| v.abs()).fold(0.0, f64::max));
                assert!(
                    (fd - ad).abs() <= 1e-7 * scale,
                    "d(R{}/s)/d{}: {ad:e} vs {fd:e}",
                    c + 1,
                    sc.free[j].name
                );
            }
        }
    }
}

/// The batch Jacobian is the per-point one: to rounding where no parameter
/// moves the sheets (then they are evaluated in one batch through the
/// formula's tape), to the bit where one does (then both go point by point).
#[test]
fn the_batch_jacobian_is_the_per_point_one() {
    use shearfree::kernel::jacobian::residual_jacobian_into;
    let g = Geometry::Axisymmetric;
    let omega = "0.5*erfc((r - 1 + z^2.5)/(w*((z + 0.02)/0.6)^0.4))";
    let mut pts = Vec::new();
    for i in 0..50 {
        for j in 0..30 {
            // the zone, its tails, and a point on the axis
            pts.push([-0.02 + 1.6 * i as f64 / 49.0, 0.05 + 0.5 * j as f64 / 29.0]);
        }
    }
    for (free, exact) in [
        (vec![("m", 0.4), ("q", 1.5)], false),
        (vec![("m", 0.4), ("w", 0.08)], true),
    ] {
        let fixed = if exact {
            Params::new()
        } else {
            params(&[("w", 0.08)])
        };
        let free = frees(&free);
        let stress = StressInput::Law {
            law: LawFormulas {
                mu: if exact { "m" } else { "m*(1 - q*theta^2/2)" },
                nu: "1",
                pressure: "hydrostatic",
            },
            height: 0.6,
        };
        let sc = scene(g, "omega", omega, stress, upright(), &fixed, free, &pts);
        let p0 = sc.start();
        let mut batch = vec![Err(Undefined::DegenerateGradient); pts.len()];
        residual_jacobian_into(g, &sc.foliation, &sc.stress, sc.body, &p0, &pts, &mut batch)
            .unwrap();
        let mut defined = 0;
        for (p, b) in pts.iter().zip(&batch) {
            let one =
                residual_jacobian(g, &sc.foliation, &sc.stress, sc.body, &p0, p[0], p[1]).unwrap();
            match (one, b) {
                (Ok(a), Ok(b)) => {
                    defined += 1;
                    if exact {
                        assert_eq!(a, *b, "{p:?}");
                        continue;
                    }
                    let scale = a
                        .residual
                        .iter()
                        .chain(a.jacobian.iter().flatten())
                        .fold(0.0f64, |m, v| m.max(v.abs()));
                    for (x, y) in a
                        .residual
                        .iter()
                        .chain(a.jacobian.iter().flatten())
                        .zip(b.residual.iter().chain(b.jacobian.iter().flatten()))
                    {
                        assert!((x - y).abs() <= 1e-13 * scale, "{p:?}: {x} against {y}");
                    }
                    assert!((a.theta - b.theta).abs() <= 1e-15 * a.theta.abs().max(1.0));
                }
                (Err(e), Err(f)) => assert_eq!(e, *f, "{p:?}"),
                (a, b) => panic!("{p:?}: {a:?} against {b:?}"),
            }
        }
        assert!(defined > pts.len() / 2, "{defined}");
    }
}

/// On sheets that no parameter moves, the batch call takes the stress's
/// parameter derivatives on flat jets and the columns from eq. (18)'s
/// linearity: each column against a central difference of the f64 residual,
/// for a law (mu, nu and a pressure field with parameters, an operation of
/// two variable arguments among them) and for three stress fields.
#[test]
fn on_fixed_sheets_the_batch_jacobian_agrees_with_central_differences() {
    use shearfree::kernel::jacobian::residual_jacobian_into;
    let g = Geometry::Axisymmetric;
    let omega = "0.5*erfc((r - 1 + z^2.5)/(0.08*((z + 0.02)/0.6)^0.4))";
    let pts = [[0.93, 0.3], [1.02, 0.12], [0.7, 0.45]];
    let cases: Vec<(StressInput<'_>, Vec<(&str, f64)>)> = vec![
        (
            StressInput::Law {
                law: LawFormulas {
                    mu: "m*(1 - q*theta^2/2) + 0.01*atan2(z, r)*q",
                    nu: "1 + n*sin(theta)^2",
                    pressure: "c*(0.6 - z)^1.5 + 0.1*r^c",
                },
                height: 0.6,
            },
            vec![("m", 0.4), ("q", 1.5), ("n", 0.1), ("c", 1.2)],
        ),
        (
            StressInput::Fields {
                pp: "a*(0.6 - z) + 0.05*r*z",
                p: "exp(-b*z)*(1 + 0.1*r^2)",
                tau: "a*b*r/(1 + z)",
            },
            vec![("a", 0.9), ("b", 1.3)],
        ),
    ];
    for (stress, free) in cases {
        let free = frees(&free);
        let sc = scene(
            g,
            "omega",
            omega,
            stress,
            upright(),
            &Params::new(),
            free,
            &pts,
        );
        let p0 = sc.start();
        let mut out = vec![Err(Undefined::DegenerateGradient); pts.len()];
        residual_jacobian_into(g, &sc.foliation, &sc.stress, sc.body, &p0, &pts, &mut out).unwrap();
        for (at, rj) in pts.iter().zip(&out) {
            let rj = rj.as_ref().unwrap();
            let eval = |p: &[f64]| {
                residual_parametric::<f64, _, _>(
                    g,
                    &sc.foliation,
                    &sc.stress,
                    sc.body,
                    p,
                    at[0],
                    at[1],
                )
                .unwrap()
            };
            let plain = eval(&p0);
            for c in 0..3 {
                let scale = 1.0 + plain.residual[c].abs();
                assert!((plain.residual[c] - rj.residual[c]).abs() <= 1e-13 * scale);
                assert!((plain.stress[c] - rj.stress[c]).abs() <= 1e-14 * scale);
            }
            for j in 0..p0.len() {
                let (up, dn, h) = central_steps(&p0, j);
                let (ru, rd) = (eval(&up), eval(&dn));
                for c in 0..3 {
                    let fd = (ru.residual[c] - rd.residual[c]) / (2.0 * h);
                    let fd_stress = (ru.stress[c] - rd.stress[c]) / (2.0 * h);
                    let (ad, ad_stress) = (rj.jacobian[c][j], rj.stress_jacobian[c][j]);
                    let scale = ad
                        .abs()
                        .max(1e-3 * rj.residual.iter().map(|v| v.abs()).fold(0.0, f64::max));
                    assert!(
                        (fd - ad).abs() <= 1e-7 * scale.max(1e-12),
                        "{at:?}: dR{}/d{}: AD {ad:e}, central difference {fd:e}",
                        c + 1,
                        sc.free[j].name
                    );
                    assert!(
                        (fd_stress - ad_stress).abs() <= 1e-7 * ad_stress.abs().max(1e-6),
                        "{at:?}: dS{}/d{}: AD {ad_stress:e}, central difference {fd_stress:e}",
                        c + 1,
                        sc.free[j].name
                    );
                }
            }
            // The unused columns stay 0, and the derivatives are not all 0.
            assert!(rj
                .jacobian
                .iter()
                .all(|row| row[p0.len()..].iter().all(|v| *v == 0.0)));
            assert!(rj.jacobian.iter().any(|row| row[0] != 0.0));
        }
    }
}

/// The fast paths (flat jets; omega carried only in the parameters it
/// reads) against the generic reference instantiated with num-dual's
/// parameter dual: the same Jacobian to rounding, for sheets that move
/// with two of four parameters and for sheets that no parameter moves.
#[test]
fn the_fast_jacobian_is_the_nested_reference() {
    use num_dual::DualSVec64;
    let g = Geometry::Axisymmetric;
    let omega = "0.5*erfc((r - 1 + z^a)/(w*((z + 0.02)/0.6)^0.4))";
    let pts: Vec<[f64; 2]> = (0..24)
        .map(|i| [0.85 + 0.02 * (i % 8) as f64, 0.1 + 0.15 * (i / 8) as f64])
        .collect();
    for (free, fixed) in [
        (
            vec![("m", 0.4), ("q", 1.5), ("a", 2.5), ("w", 0.08)],
            vec![],
        ),
        (vec![("m", 0.4), ("q", 1.5)], vec![("a", 2.5), ("w", 0.08)]),
    ] {
        let free = frees(&free);
        let sc = scene(
            g,
            "omega",
            omega,
            law("m*(1 - q*theta^2/2)"),
            upright(),
            &params(&fixed),
            free,
            &pts,
        );
        let p0 = sc.start();
        let mut out = vec![Err(Undefined::DegenerateGradient); pts.len()];
        shearfree::kernel::jacobian::residual_jacobian_into(
            g,
            &sc.foliation,
            &sc.stress,
            sc.body,
            &p0,
            &pts,
            &mut out,
        )
        .unwrap();
        let mut compared = 0;
        for (at, fast) in pts.iter().zip(&out) {
            let seeded: Vec<DualSVec64<4>> = p0
                .iter()
                .enumerate()
                .map(|(j, v)| DualSVec64::from_re(*v).derivative(j))
                .collect();
            let reference =
                residual_parametric(g, &sc.foliation, &sc.stress, sc.body, &seeded, at[0], at[1]);
            let (Ok(fast), Ok(reference)) = (fast, reference) else {
                assert!(fast.is_err(), "{at:?}: defined in one path only");
                continue;
            };
            compared += 1;
            // The per-point call: the same numbers as the batch one.
            let single = shearfree::kernel::jacobian::residual_jacobian(
                g,
                &sc.foliation,
                &sc.stress,
                sc.body,
                &p0,
                at[0],
                at[1],
            )
            .unwrap()
            .unwrap();
            for c in 0..3 {
                let r = &reference.residual[c];
                let near = |a: f64, b: f64| (a - b).abs() <= 1e-13 * (1.0 + b.abs());
                assert!(near(single.residual[c], fast.residual[c]), "{at:?}");
                for j in 0..p0.len() {
                    assert!(near(single.jacobian[c][j], fast.jacobian[c][j]), "{at:?}");
                }
                let d = r.eps.unwrap_generic(nalgebra::Const::<4>, nalgebra::U1);
                let scale = d.iter().fold(r.re.abs(), |m, v| m.max(v.abs()));
                assert!((fast.residual[c] - r.re).abs() <= 1e-13 * scale, "{at:?}");
                for j in 0..p0.len() {
                    assert!(
                        (fast.jacobian[c][j] - d[j]).abs() <= 1e-12 * scale,
                        "{at:?}: dR{}/d{}: {} against {}",
                        c + 1,
                        sc.free[j].name,
                        fast.jacobian[c][j],
                        d[j]
                    );
                }
            }
        }
        assert!(compared >= 20, "{compared}");
    }
}

/// A parameter derivative that is not finite where the residual is (mu =
/// m + atan(q x inf)/100 at q = 1: the value pi/200, the derivative in q
/// inf x 0), in the second column, leaves the point undefined with that
/// reason: on sheets that no parameter moves and on moving ones, in the
/// batch and the per-point call.
#[test]
fn a_parameter_derivative_that_is_not_finite_leaves_the_point_undefined() {
    use shearfree::kernel::jacobian::bulk_residual_jacobian;
    let g = Geometry::Axisymmetric;
    let pts = [[0.9, 0.3], [0.95, 0.2]];
    let omega = "0.5*erfc((r - 1 + z^a)/0.1)";
    for mu in ["m + atan(q*1e308*1e308)/100", "m + atan(q)/100"] {
        for (free, fixed) in [
            (vec![("m", 0.4), ("q", 1.0)], vec![("a", 2.5)]),
            (vec![("m", 0.4), ("q", 1.0), ("a", 2.5)], vec![]),
        ] {
            let sc = scene(
                g,
                "omega",
                omega,
                law(mu),
                upright(),
                &params(&fixed),
                frees(&free),
                &pts,
            );
            let p0 = sc.start();
            let mut out = vec![Err(Undefined::DegenerateGradient); pts.len()];
            bulk_residual_jacobian(g, &sc.foliation, &sc.stress, sc.body, &p0, &pts, &mut out)
                .unwrap();
            for (at, batch) in pts.iter().zip(&out) {
                let single =
                    residual_jacobian(g, &sc.foliation, &sc.stress, sc.body, &p0, at[0], at[1])
                        .unwrap();
                for r in [batch, &single] {
                    if mu.contains("1e308") {
                        assert!(
                            matches!(r, Err(Undefined::NonFinite { what }) if what.contains("derivative")),
                            "{mu} {free:?} at {at:?}: {r:?}"
                        );
                    } else {
                        assert!(r.is_ok(), "{mu} {free:?} at {at:?}: {r:?}");
                    }
                }
            }
        }
    }
}
