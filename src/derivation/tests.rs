use super::*;

#[test]
fn a_planted_wrong_coefficient_fails_the_connection_check() {
    for g in [Geometry::Axisymmetric, Geometry::Planar] {
        let good = derive::connection(g);
        assert!(check_connection_table(g, &good, 50).pass);
        // [1][1][3] = -kappa1 in the paper's indices; plant q - kappa1 (an
        // atom with no value here: NaN) and kappa3 instead (a wrong value).
        let mut nan = good.clone();
        nan[0][0][2] = Poly::atom(Atom::Q).sub(&Poly::atom(Atom::Kappa1));
        let r = check_connection_table(g, &nan, 50);
        assert!(!r.pass && r.figure.contains("NaN"), "{}", r.figure);
        let mut wrong = good.clone();
        wrong[0][0][2] = Poly::atom(Atom::Kappa3);
        assert!(!check_connection_table(g, &wrong, 50).pass);
        assert!(
            !check_connection_table(g, &good, 0).pass,
            "zero points is not agreement"
        );
    }
}

#[test]
fn nan_latches_in_the_worst_figure() {
    assert!(worse(worse(0.0, f64::NAN), 1.0).is_nan());
    let passes = worse(0.0, f64::NAN) <= 1e-12;
    assert!(!passes);
    assert_eq!(figure(0.0, 1e-12), "0 (exactly)");
}

/// The figure's scale is 1 + |reference|: absolute below 1, relative
/// above, and never negative (pinned: mutants of the scale in the
/// connection and Euler-Lagrange checks went unnoticed, docs/reliability.md).
#[test]
fn mixed_difference_is_absolute_below_one_and_relative_above() {
    assert_eq!(mixed_difference(0.25, 0.0), 0.25);
    assert_eq!(mixed_difference(-3.0, -2.0), 1.0 / 3.0);
    assert_eq!(mixed_difference(5.0, 3.0), 0.5);
    assert_eq!(mixed_difference(1.0, -1.0), 1.0);
    assert!(mixed_difference(f64::NAN, 1.0).is_nan());
}

use num_rational::Rational64;

const EQ18: &str = include_str!("../../derivations/couette-eq18.toml");
const SMALL_THETA: &str = include_str!("../../derivations/small-theta.toml");

fn eq18_scene() -> Scene {
    Scene::parse("couette-eq18.toml", EQ18).unwrap()
}

const CONSTANT_MU: &str = include_str!("../../derivations/couette-constant-mu.toml");

/// A law scene with rho g = `k`: its stress and body force are
/// proportional to rho g.
fn with_rho_g(src: &str, height: &str, k: f64) -> Scene {
    let line = format!("pressure = \"hydrostatic\"\nheight = {height}\n");
    let scaled = src.replace(&line, &format!("{line}rho_g = {k}\n"));
    assert_ne!(scaled, src);
    Scene::parse("scaled.toml", &scaled).unwrap()
}

fn small_theta_scene(k: f64) -> Scene {
    with_rho_g(SMALL_THETA, "1.0", k)
}

/// The first exact step's first equation, with `f` applied to its lhs.
fn plant(derived: &mut Derived, f: impl Fn(&Poly) -> Poly) {
    let (_, _, eqs, _) = derived
        .steps
        .iter_mut()
        .find(|(_, _, eqs, exact)| *exact && !eqs.is_empty())
        .unwrap();
    eqs[0].lhs = f(&eqs[0].lhs);
}

/// Every equation of every exact step, with `f` applied to its lhs.
fn plant_all(derived: &mut Derived, f: impl Fn(&Poly) -> Poly) {
    for (_, _, eqs, exact) in derived.steps.iter_mut() {
        if *exact {
            for e in eqs.iter_mut() {
                e.lhs = f(&e.lhs);
            }
        }
    }
}

fn steps_figure(r: &CheckReport) -> &str {
    let tail = r.figure.split("max relative difference ").nth(1).unwrap();
    tail.split(" (tol").next().unwrap()
}

/// A planted error of relative size 1e-3 in one step fails the check, and
/// the figure is relative to the magnitudes of the terms: the same when
/// rho g is 8 times larger (the stress and the body force are proportional
/// to it, so is every term). Pinned because mutants of the scale (`/ scale` -> `* scale`, one
/// `+` of the scale -> `*`) went unnoticed (docs/reliability.md).
#[test]
fn a_planted_step_fails_with_a_figure_relative_to_its_terms() {
    // Sheets that balance (small theta: a residual near 0) and sheets
    // that do not (constant mu on the demo's: the residual is of the
    // order of the terms).
    for (src, height) in [(SMALL_THETA, "1.0"), (CONSTANT_MU, "0.6")] {
        let mut figures = Vec::new();
        for k in [1.0, 8.0] {
            let scene = with_rho_g(src, height, k);
            let mut derived = run_steps(&scene).unwrap();
            let good = check_steps(&scene, &derived, 30, 1e-12);
            assert!(good.pass, "{}", good.figure);
            plant_all(&mut derived, |p| p.add(&p.scale(Rational64::new(1, 1000))));
            let bad = check_steps(&scene, &derived, 30, 1e-12);
            assert!(!bad.pass, "{}", bad.figure);
            // The planted difference is 1e-3 |lhs|, and the scale is at
            // least 2 |lhs|: the lhs's terms give |lhs|, and the rhs's
            // terms with the residual |lhs - rhs| give |lhs| again. So
            // the figure is at most 5e-4 (it reaches it where the terms
            // do not cancel).
            let v: f64 = steps_figure(&bad).parse().unwrap();
            assert!(v > 1e-5 && v <= 5e-4, "{}", bad.figure);
            figures.push(steps_figure(&bad).to_string());
        }
        assert_eq!(figures[0], figures[1]);
    }
}

/// A pass needs defined points and compared numbers; a step that is not
/// a number at the points is reported as infinite, not compared.
#[test]
fn the_steps_check_needs_comparisons_and_refuses_non_numbers() {
    let scene = eq18_scene();
    let derived = run_steps(&scene).unwrap();
    let none = check_steps(&scene, &derived, 0, 1e-12);
    assert!(
        !none.pass && none.figure.contains("at 0 random points"),
        "{}",
        none.figure
    );
    let mut inexact = run_steps(&scene).unwrap();
    for step in &mut inexact.steps {
        step.3 = false;
    }
    let r = check_steps(&scene, &inexact, 10, 1e-12);
    assert!(
        !r.pass && r.figure.contains("(0 comparisons)"),
        "{}",
        r.figure
    );
    let mut nan = run_steps(&scene).unwrap();
    // q has no value in the checks of eq. (18): a NaN in one side.
    plant(&mut nan, |p| p.add(&Poly::atom(Atom::Q)));
    let all = check_steps(&scene, &derived, 10, 1e-12);
    let r = check_steps(&scene, &nan, 10, 1e-12);
    assert!(!r.pass && steps_figure(&r) == "inf", "{}", r.figure);
    let count = |r: &CheckReport| -> usize {
        let t = r.figure.split(" comparisons)").next().unwrap();
        t.rsplit('(').next().unwrap().parse().unwrap()
    };
    assert_eq!(count(&r) + 10, count(&all), "{} / {}", r.figure, all.figure);
}

#[test]
fn a_figure_at_its_floor_is_printed() {
    assert_eq!(figure(1e-12, 1e-12), "1.00e-12");
    assert_eq!(figure(0.99e-12, 1e-12), "< 1e-12");
    assert!(figure(f64::NAN, 1e-12).starts_with("NaN"));
}

/// Dividing e2 by tau drops the identities and keeps the other equations
/// that say something (here e1 and e3, when the hydrostatic step has not
/// made them identities first).
#[test]
fn dividing_by_tau_keeps_the_other_components() {
    for (steps, expect) in [
        ("[\"constitutive\", \"divide-by-tau\"]", vec![0, 2]),
        (
            "[\"constitutive\", \"hydrostatic\", \"divide-by-tau\"]",
            vec![],
        ),
    ] {
        let src = SMALL_THETA.replace(
            "steps = [\"constitutive\", \"hydrostatic\", \"divide-by-tau\", \"small-angle\"]",
            &format!("steps = {steps}"),
        );
        assert_ne!(src, SMALL_THETA);
        let scene = Scene::parse("small-theta-steps.toml", &src).unwrap();
        let derived = run_steps(&scene).unwrap();
        let (_, _, eqs, _) = derived.steps.last().unwrap();
        let others: Vec<usize> = eqs
            .iter()
            .filter(|e| e.component != 1)
            .map(|e| e.component)
            .collect();
        assert_eq!(others, expect, "{steps}");
        assert!(eqs.iter().any(|e| e.component == 1 && !e.is_identity()));
    }
}

/// Each study check fails when one of its parts misses its tolerance
/// (the verdicts accumulate with `&=`; mutants with `|=` and `||` went
/// unnoticed, docs/reliability.md), and passes at the shipped ones.
#[test]
fn a_study_check_fails_when_one_part_misses() {
    let scene = small_theta_scene(1.0);
    let derived = run_steps(&scene).unwrap();
    let run = |spec: CheckSpec| run_check_spec(&scene, &derived, &spec);
    let scan = |tol: f64| CheckSpec::FamilyScan {
        alpha: vec![0.0, 0.5],
        tol,
        height: 0.6,
    };
    assert!(run(scan(0.05)).pass, "{}", run(scan(0.05)).figure);
    // alpha = 0 still passes (bounded); alpha = 0.5 misses 1e-9.
    assert!(!run(scan(1e-9)).pass);
    let small = |tol: f64| CheckSpec::SmallTheta { q: vec![1.5], tol };
    assert!(run(small(0.02)).pass, "{}", run(small(0.02)).figure);
    // The exponent misses 1e-9; eq:res still solves eq:30.
    let r = run(small(1e-9));
    assert!(
        !r.pass && r.figure.contains("max relative residual <"),
        "{}",
        r.figure
    );
    // Tension: alpha = 1 compares nothing (a failure); an exponent after
    // it whose fraction is the expected one must not turn that into a pass.
    let tension = |alpha: Vec<f64>| run(CheckSpec::Tension { alpha });
    let ok = tension(vec![0.5, 1.5]);
    assert!(ok.pass, "{}", ok.figure);
    for alpha in [vec![1.0, 0.5], vec![1.0, 1.5], vec![0.5, 1.0, 1.5]] {
        let r = tension(alpha.clone());
        assert!(
            !r.pass && r.figure.contains("nothing compared"),
            "{alpha:?}: {}",
            r.figure
        );
    }
}

/// Where half of the grid is undefined (r < 0 is not in the cell), the
/// check draws up to four samples per point asked for, so it still
/// compares at every point asked for.
#[test]
fn the_steps_check_draws_past_undefined_samples() {
    let src = EQ18.replace("grid = \"0.8:1.1:7", "grid = \"-1.0:1.1:7");
    assert_ne!(src, EQ18);
    let scene = Scene::parse("couette-eq18-wide.toml", &src).unwrap();
    let derived = run_steps(&scene).unwrap();
    let r = check_steps(&scene, &derived, 50, 1e-12);
    assert!(
        r.pass && r.figure.contains("at 50 random points"),
        "{}",
        r.figure
    );
}

/// The family-scan check scans at the height it is given: its figure
/// is the scan's own at that height, which differs from the default's.
#[test]
fn the_family_scan_check_uses_its_height() {
    use crate::studies::family_scan::{family_scan, ScanOptions};
    let scene = small_theta_scene(1.0);
    let derived = run_steps(&scene).unwrap();
    let expected = |height: f64| {
        let opt = ScanOptions {
            height,
            ..Default::default()
        };
        let r = &family_scan(&[0.5], &opt, 0.4).unwrap()[0];
        format!("alpha 0.5: |R| ~ z^{:.3}", r.fitted_exponent.unwrap())
    };
    assert_ne!(expected(0.4), expected(ScanOptions::default().height));
    let spec = CheckSpec::FamilyScan {
        alpha: vec![0.5],
        tol: 0.05,
        height: 0.4,
    };
    let r = run_check_spec(&scene, &derived, &spec);
    assert!(r.pass && r.figure.contains(&expected(0.4)), "{}", r.figure);
}

/// A law scene names H and rho g for its formulas, as the command line
/// and Python do (`app::SceneSpec::build`), and a bad value of either is
/// reported under its key.
#[test]
fn a_law_scene_file_names_h_and_rho_g() {
    let base = "title = \"t\"\ngeometry = \"planar\"\ngrid = \"0:1:3,0.1:0.5:3\"\n\n[foliation]\nomega = \"z - x\"\n\n[stress]\nmu = \"0.3\"\nheight = 0.7\nrho_g = 2.0\n";
    let plain = scene::Scene::parse("a.toml", base).unwrap();
    let named =
        scene::Scene::parse("b.toml", &format!("{base}pressure = \"rho_g*(H - z)\"\n")).unwrap();
    assert_eq!(named.params.get("H"), Some(&0.7));
    assert_eq!(named.params.get("rho_g"), Some(&2.0));
    let (a, b) = (plain.law.unwrap(), named.law.unwrap());
    for z in [0.1, 0.4, 0.65] {
        let (pa, pb): (f64, f64) = (a.pressure(0.5, z), b.pressure(0.5, z));
        assert!((pa - pb).abs() < 1e-15 && pa > 0.0, "{pa} {pb}");
    }
    let e = scene::Scene::parse("c.toml", &base.replace("rho_g = 2.0", "rho_g = -1.0"))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("c.toml") && e.contains("stress.rho_g"), "{e}");
    let e = scene::Scene::parse("d.toml", &format!("{base}\n[params]\nH = 0.5\n"))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("`H` is given twice"), "{e}");
}
