//! Derivations as data: every scene file runs and its report is pinned by a
//! snapshot; the derived equations are the reference's; bad files are
//! reported with file, line and key.

use crate::common;
use common::*;
use shearfree::derivation::scene::Scene;
use shearfree::derivation::{render, run};
use shearfree::kernel::divergence::{div_closed_form, frame_and_stress};
use shearfree::kernel::frame::ShearFreeFrame;
use shearfree::model::geometry::Geometry::{self, Axisymmetric, Planar};
use shearfree::symbolic::derive::{balance, connection};
use shearfree::symbolic::term::{Atom, Field, Poly};

#[test]
fn every_derivation_file_runs_and_matches_its_snapshot() {
    let mut files: Vec<_> = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/derivations"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(
        files.len() >= 8,
        "expected at least 8 derivation files, found {}",
        files.len()
    );
    for path in files {
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        let rel = format!(
            "derivations/{}",
            path.file_name().unwrap().to_string_lossy()
        );
        let src = std::fs::read_to_string(&path).unwrap();
        assert!(
            src.starts_with('#'),
            "{rel} must start with a comment saying what it shows"
        );
        let scene = Scene::parse(&rel, &src).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let rep = run(&scene).unwrap_or_else(|e| panic!("{rel}: {e}"));
        assert!(rep.pass, "{rel} fails:\n{}", render(&rep, false));
        assert!(!rep.checks.is_empty(), "{rel} has no check");
        snapshot_settings()
            .bind(|| insta::assert_snapshot!(format!("derive_{stem}"), render(&rep, false)));
    }
}

fn atom(a: Atom) -> Poly {
    Poly::atom(a)
}

#[test]
fn derived_couette_balance_is_eq_18_term_by_term() {
    // eq. (18), entered by hand:
    //   dP'/dx^1 + (P - P')(kappa3 - sin(theta)/r) = -rho g cos(theta)
    //   dtau/dx^3 + (kappa1 - 2 cos(theta)/r) tau = 0
    //   dP/dx^3 + (P - P') kappa1 = -rho g sin(theta)
    let (pp, p, tau) = (
        atom(Atom::F(Field::Pp)),
        atom(Atom::F(Field::P)),
        atom(Atom::F(Field::Tau)),
    );
    let (s, c, r1) = (atom(Atom::Sin), atom(Atom::Cos), atom(Atom::InvR));
    let (k1, k3, rg) = (atom(Atom::Kappa1), atom(Atom::Kappa3), atom(Atom::RhoG));
    let p_minus = p.sub(&pp);
    let expected_lhs = [
        atom(Atom::D(1, Field::Pp)).add(&p_minus.mul(&k3.sub(&s.mul(&r1)))),
        atom(Atom::D(3, Field::Tau)).add(
            &k1.sub(&c.mul(&r1).scale(shearfree::symbolic::term::q(2, 1)))
                .mul(&tau),
        ),
        atom(Atom::D(3, Field::P)).add(&p_minus.mul(&k1)),
    ];
    let expected_rhs = [rg.mul(&c).neg(), Poly::zero(), rg.mul(&s).neg()];
    let derived = balance(Axisymmetric, false);
    for i in 0..3 {
        assert_eq!(derived[i].lhs, expected_lhs[i], "e{} lhs", i + 1);
        assert_eq!(derived[i].rhs, expected_rhs[i], "e{} rhs", i + 1);
    }
    // The planar form is the same without the 1/r terms.
    let planar = balance(Planar, false);
    for i in 0..3 {
        assert_eq!(
            planar[i].lhs,
            expected_lhs[i]
                .subst(Atom::InvR, &Poly::zero())
                .subst(Atom::InvR, &Poly::zero())
        );
    }
}

#[test]
fn derived_couette_balance_equals_the_numeric_eq_18() {
    // Evaluate the derived left-hand sides with AD values and compare with the
    // hand-coded eq. (18) of the numeric layer at random points.
    let g = Axisymmetric;
    let fol = foliation("omega", "sin(3*r)*cosh(2*z) - z^3 + r*z", g);
    let stress = default_stress(g);
    let derived = balance(g, false);
    let mut rng = Rng(18);
    for _ in 0..100 {
        let (h, z) = (rng.uniform(0.2, 1.5), rng.uniform(-0.5, 0.8));
        let (f, jet) = frame_and_stress(g, &fol, &stress, h, z).unwrap();
        let numeric = div_closed_form(&f, &jet);
        let (s, c) = f.theta.sin_cos();
        let value = |a: Atom| match a {
            Atom::Sin => s,
            Atom::Cos => c,
            Atom::Kappa1 => f.kappa1,
            Atom::Kappa3 => f.kappa3,
            Atom::InvR => 1.0 / h,
            Atom::F(Field::Pp) => jet.value[0],
            Atom::F(Field::P) => jet.value[1],
            Atom::F(Field::Tau) => jet.value[2],
            Atom::D(a, Field::Pp) => f.d(a as usize - 1, jet.grad[0]),
            Atom::D(a, Field::P) => f.d(a as usize - 1, jet.grad[1]),
            Atom::D(a, Field::Tau) => f.d(a as usize - 1, jet.grad[2]),
            _ => f64::NAN,
        };
        for i in 0..3 {
            let sym = derived[i].lhs.eval(&value);
            let scale = derived[i].lhs.eval_scale(&value);
            assert!(
                (sym - numeric[i]).abs() <= 1e-13 * scale.max(1.0),
                "e{}: {sym} vs {}",
                i + 1,
                numeric[i]
            );
        }
    }
}

#[test]
#[allow(clippy::needless_range_loop)]
fn symbolic_connection_matches_ad_at_100_random_points_per_scene() {
    for (g, src, hr) in [
        (
            Axisymmetric,
            "-(r^2 + 4*(z - 0.5)^2) + 0.3*sin(2*r*z)",
            [0.2, 2.0],
        ),
        (Planar, "sin(3*x)*cosh(2*z) - z^3 + 0.5*x", [-1.0, 1.0]),
    ] {
        let sym = connection(g);
        let fol = foliation("omega", src, g);
        let mut rng = Rng(7);
        let mut n = 0;
        while n < 100 {
            let (h, z) = (rng.uniform(hr[0], hr[1]), rng.uniform(-0.5, 1.0));
            let Ok(f) = ShearFreeFrame::at(g, &fol, h, z) else {
                continue;
            };
            n += 1;
            let (s, c) = f.theta.sin_cos();
            let value = |a: Atom| match a {
                Atom::Sin => s,
                Atom::Cos => c,
                Atom::Kappa1 => f.kappa1,
                Atom::Kappa3 => f.kappa3,
                Atom::InvR => 1.0 / h,
                _ => f64::NAN,
            };
            for a in 0..3 {
                for b in 0..3 {
                    for cc in 0..3 {
                        let d = sym[a][b][cc].eval(&value) - f.connection[a][b][cc];
                        assert!(
                            d.abs() <= 1e-13 * (1.0 + f.connection[a][b][cc].abs()),
                            "{g} [{a}][{b}][{cc}]"
                        );
                    }
                }
            }
        }
    }
}

fn scene_error(src: &str) -> String {
    match Scene::parse("bad.toml", src) {
        Ok(_) => panic!("accepted:\n{src}"),
        Err(e) => e.to_string(),
    }
}

const GOOD: &str = "# ok\ntitle = \"t\"\ngeometry = \"planar\"\ngrid = \"0:1:2,0.1:0.5:2\"\n\n[foliation]\nomega = \"z - x\"\n";

#[test]
fn malformed_scene_files_name_file_line_and_key() {
    assert!(Scene::parse("good.toml", GOOD).is_ok());
    let cases = [
        (
            GOOD.replace("omega = \"z - x\"", "omega = \"z - x\"\nomegaa = \"1\""),
            "bad.toml:8",
            "omegaa",
        ),
        (
            GOOD.replace("grid = \"0:1:2,0.1:0.5:2\"", "grid = 3"),
            "bad.toml:4",
            "grid",
        ),
        (
            GOOD.replace(
                "[foliation]\nomega = \"z - x\"\n",
                "[foliation]\nlabel = \"A\"\n",
            ),
            "bad.toml:6",
            "foliation",
        ),
        (
            GOOD.replace("z - x", "z - xx"),
            "bad.toml:7",
            "foliation.omega",
        ),
        (
            GOOD.replace("z - x", "sin(z"),
            "bad.toml:7",
            "foliation.omega",
        ),
        (
            GOOD.replace("\"planar\"", "\"spherical\""),
            "bad.toml:3",
            "geometry",
        ),
        (
            GOOD.replace("grid = \"0:1:2,0.1:0.5:2\"", "grid = \"0:1,0.1:0.5:2\""),
            "bad.toml:4",
            "grid",
        ),
        (
            GOOD.replace("title = \"t\"\n", "title = \"t\"\nsteps = [\"magic\"]\n"),
            "bad.toml:3",
            "steps",
        ),
        (
            format!("{GOOD}\n[[check]]\nkind = \"divergence\"\ntol = \"small\"\n"),
            "bad.toml:11",
            "tol",
        ),
        (
            format!("{GOOD}\n[[check]]\nkind = \"wishful\"\n"),
            "bad.toml:10",
            "wishful",
        ),
        (
            format!("{GOOD}\n[stress]\nmu = \"0.4*thta\"\n"),
            "bad.toml:10",
            "stress.mu",
        ),
        (GOOD.replace("title = \"t\"\n", ""), "bad.toml", "title"),
    ];
    for (src, place, key) in cases {
        let e = scene_error(&src);
        assert!(e.contains(place), "`{e}` does not name `{place}`");
        assert!(e.contains(key), "`{e}` does not name the key `{key}`");
    }
}

#[test]
fn a_failing_check_fails_the_derivation() {
    // The inclined plane with the wrong friction: the residual does not vanish.
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/derivations/inclined-plane.toml"
    ))
    .unwrap()
    .replace("mu = \"tan(beta)\"", "mu = \"0.3\"");
    let scene = Scene::parse("wrong.toml", &src).unwrap();
    let rep = run(&scene).unwrap();
    assert!(!rep.pass);
    let text = render(&rep, false);
    assert!(text.contains("[FAIL] residual"), "{text}");
    assert!(text.contains("the conclusion does not follow"));
    // The derivation itself still derives mu = sin(beta)/cos(beta).
    assert!(text.contains("mu = sin(beta)/cos(beta)"));
}

#[allow(dead_code)]
fn geometry_is_used(_: Geometry) {}
