//! Parameter fits of the balance (issue 13): the Jacobian against central
//! differences, the parametric residual against the plain one, and the four
//! worked cases of docs/theory.md.
#![allow(clippy::too_many_arguments, clippy::type_complexity)]

use shearfree::expr::Params;
use shearfree::kernel::jacobian::{residual_jacobian, residual_parametric};
use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use shearfree::model::foliation::{Foliation, FoliationSpec};
use shearfree::model::parametric::{
    BuildOptions, FoliationInput, FreeParameter, ParametricScene, StressInput, MAX_FREE,
};
use shearfree::prelude::*;
use shearfree::studies::balance::{balance, BalanceOptions, BalanceReport, ResidualScale};

pub(super) const EQ_RES: &str = "-x/((1 + Q)*(1 - z/H)*ln(1 - z/H))/H";

pub(super) fn law(mu: &str) -> StressInput<'_> {
    StressInput::Law {
        law: LawFormulas {
            mu,
            nu: "1",
            pressure: "hydrostatic",
        },
        height: 1.0,
    }
}

pub(super) fn upright() -> BodyForce {
    BodyForce {
        rho_g: 1.0,
        incline: 0.0,
    }
}

/// `p0` moved up and down by h in parameter `j`, and h = 1e-5 (1 + |p_j|):
/// the steps of the central differences the Jacobians are checked against.
pub(super) fn central_steps(p0: &[f64], j: usize) -> (Vec<f64>, Vec<f64>, f64) {
    let h = 1e-5 * (1.0 + p0[j].abs());
    let (mut up, mut dn) = (p0.to_vec(), p0.to_vec());
    up[j] += h;
    dn[j] -= h;
    (up, dn, h)
}

/// Unbounded free parameters from (name, start) pairs.
pub(super) fn frees(pairs: &[(&str, f64)]) -> Vec<FreeParameter> {
    pairs
        .iter()
        .map(|(n, v)| FreeParameter::new(n, *v))
        .collect()
}

pub(super) fn params(pairs: &[(&str, f64)]) -> Params {
    pairs.iter().map(|(k, v)| (k.to_string(), *v)).collect()
}

/// A small-angle grid of the planar scene (the CLI's
/// `--grid -0.005:0.005:9,0.2:0.62:7`): |theta| < 0.01 for q = 1.5, H = 1.
pub(super) fn small_angle_grid() -> Vec<[f64; 2]> {
    let mut pts = Vec::new();
    for i in 0..9 {
        for j in 0..7 {
            pts.push([-0.005 + 0.00125 * i as f64, 0.2 + 0.07 * j as f64]);
        }
    }
    pts
}

pub(super) fn fit(scene: &ParametricScene, points: &[[f64; 2]]) -> BalanceReport {
    balance(
        scene.geometry,
        &scene.foliation,
        &scene.stress,
        scene.body,
        &scene.free,
        points,
        &BalanceOptions::default(),
    )
    .unwrap()
}

pub(super) fn scene(
    geometry: Geometry,
    kind: &str,
    source: &str,
    stress: StressInput<'_>,
    body: BodyForce,
    fixed: &Params,
    free: Vec<FreeParameter>,
    points: &[[f64; 2]],
) -> ParametricScene {
    ParametricScene::from_formulas(
        geometry,
        FoliationInput::Formula {
            kind,
            source,
            label: "A",
        },
        stress,
        body,
        fixed,
        free,
        points,
        BuildOptions::default(),
    )
    .unwrap()
}

#[test]
fn the_jacobian_agrees_with_central_differences_of_the_residual() {
    // Parameters in the foliation (each kind), in mu, nu and the pressure.
    let cases: Vec<(
        Geometry,
        &str,
        &str,
        &str,
        &str,
        &str,
        Vec<(&str, f64)>,
        [f64; 2],
    )> = vec![
        (
            Geometry::Axisymmetric,
            "omega",
            "0.5*erfc((r - 1 + z^a)/(w*(z + 0.02)^0.4))",
            "m*(1 - q*theta^2/2)",
            "1 + n*theta^2",
            "hydrostatic",
            vec![("a", 2.5), ("w", 0.08), ("m", 0.4), ("q", 1.5), ("n", 0.1)],
            [0.93, 0.3],
        ),
        (
            Geometry::Planar,
            "theta",
            "-x/((1 + a)*(1 - z)*ln(1 - z))",
            "m*(1 - q*theta^2/2)",
            "1",
            "c*(1.2 - z) + 0.1*x",
            vec![("a", 1.2), ("m", 0.5), ("q", 0.8), ("c", 0.9)],
            [0.05, 0.4],
        ),
        (
            Geometry::Axisymmetric,
            "family",
            "A + b*z^2 + c*z^3",
            "m*cos(theta)^2",
            "1",
            "hydrostatic",
            vec![("b", 0.3), ("c", -0.2), ("m", 0.45)],
            [1.1, 0.25],
        ),
    ];
    for (geometry, kind, fol, mu, nu, pressure, free, at) in cases {
        let free = frees(&free);
        let stress = StressInput::Law {
            law: LawFormulas { mu, nu, pressure },
            height: 1.2,
        };
        let sc = scene(
            geometry,
            kind,
            fol,
            stress,
            upright(),
            &Params::new(),
            free,
            &[at],
        );
        let p0 = sc.start();
        let rj = residual_jacobian(
            geometry,
            &sc.foliation,
            &sc.stress,
            sc.body,
            &p0,
            at[0],
            at[1],
        )
        .unwrap()
        .unwrap();
        let eval = |p: &[f64]| {
            residual_parametric::<f64, _, _>(
                geometry,
                &sc.foliation,
                &sc.stress,
                sc.body,
                p,
                at[0],
                at[1],
            )
            .unwrap()
            .residual
        };
        let plain = eval(&p0);
        for c in 0..3 {
            assert!(
                (plain[c] - rj.residual[c]).abs() <= 1e-14 * (1.0 + plain[c].abs()),
                "{kind}: the f64 instantiation is the residual to rounding: {plain:?} vs {:?}",
                rj.residual
            );
        }
        for j in 0..p0.len() {
            let (up, dn, h) = central_steps(&p0, j);
            let (ru, rd) = (eval(&up), eval(&dn));
            for c in 0..3 {
                let fd = (ru[c] - rd[c]) / (2.0 * h);
                let ad = rj.jacobian[c][j];
                let scale = ad
                    .abs()
                    .max(1e-3 * rj.residual.iter().map(|v| v.abs()).fold(0.0, f64::max))
                    .max(1e-12);
                assert!(
                    (fd - ad).abs() <= 1e-7 * scale,
                    "{kind}: dR{}/d{}: AD {ad:e}, central difference {fd:e}",
                    c + 1,
                    sc.free[j].name
                );
            }
        }
        for j in p0.len()..MAX_FREE {
            assert!(rj.jacobian.iter().all(|row| row[j] == 0.0));
        }
    }
}

#[test]
fn without_free_parameters_in_the_sheets_the_parametric_residual_is_the_plain_one() {
    // The demo's foliation and law, through both paths.
    let omega = shearfree::studies::demo::DemoScene::default().omega_formula();
    let plain_fol =
        FoliationSpec::from_formula("omega", &omega, Geometry::Axisymmetric, "A", &Params::new())
            .unwrap();
    let plain_law = Constitutive::from_formulas(
        Geometry::Axisymmetric,
        LawFormulas {
            mu: "0.4*(1 - 1.5*theta^2/2)",
            nu: "1",
            pressure: "hydrostatic",
        },
        0.6,
        upright(),
        &Params::new(),
    )
    .unwrap();
    let free = vec![FreeParameter::new("m", 0.4)];
    let stress = StressInput::Law {
        law: LawFormulas {
            mu: "m*(1 - 1.5*theta^2/2)",
            nu: "1",
            pressure: "hydrostatic",
        },
        height: 0.6,
    };
    let sc = scene(
        Geometry::Axisymmetric,
        "omega",
        &omega,
        stress,
        upright(),
        &Params::new(),
        free,
        &[[0.9, 0.3]],
    );
    for p in [[0.9, 0.3], [0.97, 0.1], [0.8, 0.45]] {
        let a = residual_with(
            Geometry::Axisymmetric,
            &plain_fol,
            &plain_law,
            plain_law.body,
            p[0],
            p[1],
        )
        .unwrap();
        let b = residual_jacobian(
            Geometry::Axisymmetric,
            &sc.foliation,
            &sc.stress,
            sc.body,
            &[0.4],
            p[0],
            p[1],
        )
        .unwrap()
        .unwrap();
        let t: f64 = plain_fol.theta(p[0], p[1]).unwrap();
        assert!((b.theta - t).abs() <= 1e-15 * (1.0 + t.abs()));
        for c in 0..3 {
            assert!(
                (a.residual[c] - b.residual[c]).abs() <= 1e-14 * (1.0 + a.norm),
                "{c}: {} vs {}",
                a.residual[c],
                b.residual[c]
            );
        }
        // dR/dm = R2(m)/m: R2 is linear in m, the other components do not depend on it.
        assert!((b.jacobian[1][0] - a.residual[1] / 0.4).abs() <= 1e-12);
        assert_eq!(b.jacobian[0][0], 0.0);
        assert_eq!(b.jacobian[2][0], 0.0);
    }
}

#[test]
fn worked_case_1_the_exponent_q_of_eq_res_is_recovered() {
    // eq:res for q = 1.5 (H = 1), fitted for q with mu0 = 0.4 fixed.
    let pts = small_angle_grid();
    let fixed = params(&[("Q", 1.5), ("H", 1.0)]);
    let sc = scene(
        Geometry::Planar,
        "theta",
        EQ_RES,
        law("0.4*(1 - q*theta^2/2)"),
        upright(),
        &fixed,
        vec![FreeParameter::new("q", 0.0)],
        &pts,
    );
    let r = fit(&sc, &pts);
    let q = r.parameters[0].value.unwrap();
    assert!(r.converged, "{}", r.reason);
    assert!((q - 1.5).abs() <= 1e-3 * 1.5, "q = {q}");
    // The start (q = 0) leaves a residual of order 1e-3; the fit removes all
    // but the higher orders in theta (|theta| < 0.01 here).
    assert!(
        r.residual_rms_start > 1e-4 && r.residual_rms_start < 1e-2,
        "{}",
        r.residual_rms_start
    );
    assert!(
        r.residual_rms < 1e-3 * r.residual_rms_start,
        "{} -> {}",
        r.residual_rms_start,
        r.residual_rms
    );
    assert_eq!(r.undefined_points, 0);
    // Only R2 depends on q (R1 = R3 = 0 for a hydrostatic law with nu = 1),
    // and not on the centre line x = 0, where theta = 0.
    let off_centre = pts.iter().filter(|p| p[0] != 0.0).count();
    assert_eq!(r.residuals_used, off_centre);
    assert!(r.parameters[0].std.unwrap() > 0.0);
    // On the relative scale (R2/tau) mu0 drops out: the same q, and mu0
    // free is reported undetermined instead of valued.
    let opt = BalanceOptions {
        scale: ResidualScale::Stress,
        ..BalanceOptions::default()
    };
    let rel = balance(
        sc.geometry,
        &sc.foliation,
        &sc.stress,
        sc.body,
        &sc.free,
        &pts,
        &opt,
    )
    .unwrap();
    assert!((rel.parameters[0].value.unwrap() - 1.5).abs() <= 1e-3 * 1.5);
    let both = scene(
        Geometry::Planar,
        "theta",
        EQ_RES,
        law("m*(1 - q*theta^2/2)"),
        upright(),
        &fixed,
        vec![FreeParameter::new("q", 1.0), FreeParameter::new("m", 0.3)],
        &pts,
    );
    let r = balance(
        both.geometry,
        &both.foliation,
        &both.stress,
        both.body,
        &both.free,
        &pts,
        &opt,
    )
    .unwrap();
    assert!(!r.converged);
    assert_eq!(r.undetermined.len(), 1);
    assert_eq!(r.undetermined[0].combination.len(), 1);
    assert_eq!(r.undetermined[0].combination[0].0, "m");
    assert!(r.parameters[1].value.is_none() && r.parameters[1].std.is_none());
    assert!((r.parameters[0].value.unwrap() - 1.5).abs() <= 1e-3 * 1.5);
}

#[test]
fn worked_case_2_the_inclined_plane_gives_mu_equal_to_tan_beta() {
    let beta = 0.3f64;
    let pts: Vec<[f64; 2]> = (0..12)
        .map(|i| [-0.5 + 0.1 * i as f64, 0.05 + 0.04 * i as f64])
        .collect();
    let body = BodyForce {
        rho_g: 1.0,
        incline: beta,
    };
    let sc = scene(
        Geometry::Planar,
        "omega",
        "z",
        law("m"),
        body,
        &Params::new(),
        vec![FreeParameter::new("m", 0.1)],
        &pts,
    );
    let r = fit(&sc, &pts);
    assert!(r.converged, "{}", r.reason);
    let m = r.parameters[0].value.unwrap();
    assert!((m - beta.tan()).abs() <= 1e-12, "{m} vs {}", beta.tan());
    assert!(r.residual_rms <= 1e-14, "{}", r.residual_rms);
    // A bound that excludes tan(beta): the fit stops on the bound.
    let mut bounded = FreeParameter::new("m", 0.1);
    bounded.lower = 0.0;
    bounded.upper = 0.2;
    let sc = scene(
        Geometry::Planar,
        "omega",
        "z",
        law("m"),
        body,
        &Params::new(),
        vec![bounded],
        &pts,
    );
    let r = fit(&sc, &pts);
    let p = &r.parameters[0];
    assert!(p.at_bound && (p.value_at_stop - 0.2).abs() < 1e-6, "{p:?}");
}

#[test]
fn worked_case_3_no_constant_mu_balances_the_demo_sheets() {
    let demo = shearfree::studies::demo::DemoScene::default();
    let omega = demo.omega_formula();
    let mut pts = Vec::new();
    for i in 0..11 {
        for j in 0..9 {
            pts.push([0.8 + 0.03 * i as f64, 0.05 + 0.05 * j as f64]);
        }
    }
    let stress = |mu| StressInput::Law {
        law: LawFormulas {
            mu,
            nu: "1",
            pressure: "hydrostatic",
        },
        height: demo.height,
    };
    let constant = scene(
        Geometry::Axisymmetric,
        "omega",
        &omega,
        stress("m"),
        upright(),
        &Params::new(),
        vec![FreeParameter::new("m", 0.4)],
        &pts,
    );
    let r = fit(&constant, &pts);
    // For constant mu, R2 = mu (dP/dx3 + (kappa1 - 2 cos(theta)/r) P): linear in mu,
    // minimised at mu = 0 (no shear stress at all); no mu > 0 balances the sheets.
    let m = r.parameters[0].value.unwrap();
    assert!(m.abs() < 1e-6, "m = {m}");
    // That optimum is the trivial balance (issue 41, item 2): degenerate,
    // not converged, and without an error bar.
    assert!(
        r.degenerate.as_deref().unwrap().contains("no shear stress"),
        "{r:?}"
    );
    assert!(!r.converged && r.parameters[0].std.is_none());
    assert!(shearfree::studies::balance::answer(&r).starts_with("no balance with a shear stress"));
    // Bounded to the physical range mu >= 0.1, the residual stays large.
    let mut bounded = FreeParameter::new("m", 0.4);
    bounded.lower = 0.1;
    bounded.upper = 1.0;
    let constant = scene(
        Geometry::Axisymmetric,
        "omega",
        &omega,
        stress("m"),
        upright(),
        &Params::new(),
        vec![bounded],
        &pts,
    );
    let r = fit(&constant, &pts);
    assert!(r.parameters[0].at_bound);
    assert!(r.residual_rms > 1e-2, "{}", r.residual_rms);
    // At the bound mu = 0.1 the stress shears: not degenerate.
    assert!(r.degenerate.is_none(), "{:?}", r.degenerate);
}

#[test]
fn worked_case_4_a_foliation_exponent_is_solved_for_a_given_law() {
    // The level sets of eq:res, x = A (-ln(1 - z/H))^(1/(1 + a)), with the
    // exponent a free and the law mu0 (1 - 1.5 theta^2 / 2) fixed: the sheets
    // that the law balances have a = q = 1.5.
    let pts = small_angle_grid();
    let sc = scene(
        Geometry::Planar,
        "omega",
        "-x*(-ln(1 - z))^(-1/(1 + a))",
        law("0.4*(1 - 1.5*theta^2/2)"),
        upright(),
        &Params::new(),
        vec![FreeParameter::new("a", 0.5)],
        &pts,
    );
    assert!(!sc.orientation.flip);
    let r = fit(&sc, &pts);
    assert!(r.converged, "{}", r.reason);
    let a = r.parameters[0].value.unwrap();
    assert!((a - 1.5).abs() <= 1e-3 * 1.5, "a = {a}");
    assert!(r.residual_rms < 1e-3 * r.residual_rms_start);
}

#[test]
fn a_combination_the_residual_cannot_see_is_reported_not_valued() {
    let pts = small_angle_grid();
    let fixed = params(&[("Q", 1.5), ("H", 1.0)]);
    // mu = a b (...): only the product a b is determined.
    let sc = scene(
        Geometry::Planar,
        "theta",
        EQ_RES,
        law("a*b*(1 - q*theta^2/2) + 0.1"),
        upright(),
        &fixed,
        vec![
            FreeParameter::new("a", 0.5),
            FreeParameter::new("b", 0.8),
            FreeParameter::new("q", 1.0),
        ],
        &pts,
    );
    let r = fit(&sc, &pts);
    assert!(!r.converged, "{}", r.reason);
    assert_eq!(r.undetermined.len(), 1, "{:?}", r.undetermined);
    let names: Vec<&str> = r.undetermined[0]
        .combination
        .iter()
        .map(|(n, _)| n.as_str())
        .collect();
    assert_eq!(names, ["a", "b"]);
    // Along the undetermined direction d(a b) = b da + a db = 0.
    let c = &r.undetermined[0].combination;
    let (a, b) = (r.parameters[0].value_at_stop, r.parameters[1].value_at_stop);
    assert!(
        (b * c[0].1 + a * c[1].1).abs() < 1e-6 * (a.abs() + b.abs()),
        "{c:?} at a = {a}, b = {b}"
    );
    assert!(r.parameters[0].value.is_none() && r.parameters[1].value.is_none());
    assert!(r.parameters[0].std.is_none() && r.parameters[2].value.is_some());
}

#[test]
fn bad_free_parameters_are_errors_naming_them() {
    let pts = small_angle_grid();
    let fixed = params(&[("Q", 1.5), ("H", 1.0)]);
    let try_free = |free: Vec<FreeParameter>, fixed: &Params| {
        ParametricScene::from_formulas(
            Geometry::Planar,
            FoliationInput::Formula {
                kind: "theta",
                source: EQ_RES,
                label: "A",
            },
            law("0.4*(1 - q*theta^2/2)"),
            upright(),
            fixed,
            free,
            &pts,
            BuildOptions::default(),
        )
        .map(|_| ())
        .unwrap_err()
        .to_string()
    };
    let with_q = params(&[("Q", 1.5), ("H", 1.0), ("q", 1.5)]);
    let unused = try_free(vec![FreeParameter::new("k", 1.0)], &with_q);
    assert!(
        unused.contains("`k`") && unused.contains("not used by any formula"),
        "{unused}"
    );
    let clash = try_free(vec![FreeParameter::new("x", 1.0)], &fixed);
    assert!(clash.contains("clashes"), "{clash}");
    let both = try_free(vec![FreeParameter::new("Q", 1.0)], &fixed);
    assert!(both.contains("fixed value"), "{both}");
    let mut outside = FreeParameter::new("q", 3.0);
    outside.upper = 2.0;
    let out = try_free(vec![outside], &fixed);
    assert!(out.contains("outside its bounds"), "{out}");
    assert!(try_free(vec![], &fixed).contains("no free parameter"));
}

/// The kernel's own guard: more than MAX_FREE parameter values is an error
/// naming the quantity, from the per-point and the batch entry points alike
/// (the balance checks the count too, so only a direct caller reaches it).
#[test]
fn the_jacobian_kernel_refuses_more_parameters_than_it_carries() {
    use shearfree::kernel::jacobian::bulk_residual_jacobian;
    use shearfree::model::parametric::MAX_FREE;
    let g = Geometry::Axisymmetric;
    let pts = [[0.9, 0.3]];
    let sc = scene(
        g,
        "omega",
        "0.5*erfc((r - 1 + z^2.5)/0.1)",
        law("m + q*theta"),
        upright(),
        &params(&[]),
        frees(&[("m", 0.4), ("q", 0.1)]),
        &pts,
    );
    let too_many = vec![0.1; MAX_FREE + 1];
    let e = residual_jacobian(g, &sc.foliation, &sc.stress, sc.body, &too_many, 0.9, 0.3)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("free parameters") && e.contains(&format!("at most {MAX_FREE}")),
        "{e}"
    );
    let mut out = vec![Err(Undefined::DegenerateGradient); 1];
    let e = bulk_residual_jacobian(
        g,
        &sc.foliation,
        &sc.stress,
        sc.body,
        &too_many,
        &pts,
        &mut out,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("free parameters"), "{e}");
    // MAX_FREE itself is accepted.
    let most = vec![0.1; MAX_FREE];
    assert!(residual_jacobian(g, &sc.foliation, &sc.stress, sc.body, &most, 0.9, 0.3).is_ok());
}

/// tau = m (H - z) cos(beta) + sigma eps_i (z - z_i): at each point the
/// value is the law's, and d tau/dz carries an independent normal error
/// sigma eps_i (eps_i drawn from the point and the seed), so that
/// R2_i = sin(beta) - m cos(beta) + sigma eps_i exactly: a linear model with
/// known noise, to calibrate the standard errors.
pub(super) struct NoisyShear {
    beta: f64,
    sigma: f64,
    seed: u64,
}

impl shearfree::model::parametric::ParametricField for NoisyShear {
    fn value<D: shearfree::ad::DualF64>(&self, x: D, z: D, p: &[D]) -> D {
        let (xr, zr) = (x.re(), z.re());
        let mut rng = common::Rng(self.seed ^ xr.to_bits().rotate_left(17) ^ zr.to_bits());
        let eps = rng.normal();
        (-z + 1.0) * p[0] * self.beta.cos() + (z - zr) * (self.sigma * eps)
    }
}

pub(super) struct Const(f64);
impl shearfree::model::parametric::ParametricField for Const {
    fn value<D: shearfree::ad::DualF64>(&self, _x: D, _z: D, _p: &[D]) -> D {
        D::from(self.0)
    }
}

pub(super) struct Overburden(f64);
impl shearfree::model::parametric::ParametricField for Overburden {
    fn value<D: shearfree::ad::DualF64>(&self, _x: D, z: D, _p: &[D]) -> D {
        (-z + 1.0) * self.0.cos()
    }
}

use crate::common;

#[test]
fn standard_errors_are_calibrated_on_a_residual_with_known_noise() {
    use shearfree::model::parametric::Fixed;
    use shearfree::model::stress::StressFields;
    let beta = 0.3f64;
    let body = BodyForce {
        rho_g: 1.0,
        incline: beta,
    };
    let sheets = Fixed(common::foliation("omega", "z", Geometry::Planar));
    let pts: Vec<[f64; 2]> = (0..40)
        .map(|i| [0.01 * i as f64, 0.1 + 0.015 * i as f64])
        .collect();
    let (mut inside, mut z2) = (0usize, 0.0);
    let trials = 300;
    for seed in 0..trials {
        let stress = StressFields {
            pp: Const(0.7),
            p: Overburden(beta),
            tau: NoisyShear {
                beta,
                sigma: 0.01,
                seed: seed as u64 * 7919 + 1,
            },
        };
        let r = balance(
            Geometry::Planar,
            &sheets,
            &stress,
            body,
            &[FreeParameter::new("m", 0.1)],
            &pts,
            &BalanceOptions::default(),
        )
        .unwrap();
        assert!(r.converged, "{}", r.reason);
        assert_eq!(r.residuals_used, pts.len(), "only R2 depends on m");
        let p = &r.parameters[0];
        let z = (p.value.unwrap() - beta.tan()) / p.std.unwrap();
        inside += usize::from(z.abs() <= 1.0);
        z2 += z * z;
    }
    // z = (m - tan beta)/std follows Student's t with 39 degrees of freedom:
    // P(|z| <= 1) = 0.677, E z^2 = 39/37. With 300 trials the binomial
    // standard error of the fraction is 0.027 and that of mean z^2 about 0.09.
    let frac = inside as f64 / trials as f64;
    let mean_z2 = z2 / trials as f64;
    assert!(
        (frac - 0.677).abs() < 4.0 * 0.027,
        "fraction within 1 std: {frac}"
    );
    assert!(
        (mean_z2 - 39.0 / 37.0).abs() < 4.0 * 0.09,
        "mean z^2: {mean_z2}"
    );
}
