//! Verdicts that cannot lie: the reproductions of the trust issue, run as the
//! CLI runs them.

use std::io::Read;
use std::process::{Command, Stdio};

use crate::common;
use common::{json, run};

/// Largest per-component disagreement between the three divergences, on the
/// scale of that component (max |div_c| over the methods).
fn own_scale_disagreement(p: &serde_json::Value) -> f64 {
    let get = |k: &str| -> Vec<f64> {
        p[k].as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (a, b, c) = (
        get("div_closed_form"),
        get("div_frame"),
        get("div_cartesian"),
    );
    (0..3)
        .map(|i| {
            let d = (a[i] - b[i])
                .abs()
                .max((a[i] - c[i]).abs())
                .max((b[i] - c[i]).abs());
            let s = a[i].abs().max(b[i].abs()).max(c[i].abs());
            if d == 0.0 {
                0.0
            } else {
                d / s
            }
        })
        .fold(0.0, f64::max)
}

#[test]
fn near_the_axis_the_verdict_is_agreement_or_ill_conditioned_never_a_wrong_agree() {
    let mut seen_ill = false;
    let mut seen_agree = false;
    for k in 2..=15 {
        let at = format!("1e-{k},0.5");
        let o = run(&[
            "check",
            "--omega",
            "exp(-r^2/(0.1 + z))",
            "--at",
            &at,
            "--pp",
            "1.3 - 0.4*z",
            "--p",
            "1 + 0.2*r",
            "--tau",
            "0.4*r",
            "--json",
        ]);
        let v = json(&o);
        let s = &v["summary"];
        let p = &v["points"][0];
        if s["agree"].as_bool().unwrap() {
            assert_eq!(o.status.code(), Some(0));
            let d = own_scale_disagreement(p);
            assert!(d <= 1e-10, "r = 1e-{k}: AGREE with disagreement {d}");
            seen_agree = true;
        } else {
            assert_eq!(o.status.code(), Some(1), "r = 1e-{k}");
            assert!(p["ill_conditioned"].as_bool().unwrap(), "r = 1e-{k}: {p}");
            seen_ill = true;
        }
    }
    assert!(seen_agree && seen_ill);
    // The exact case from the issue: e3 is -0.2, the methods give -0.2, -0.25, -0.12.
    let o = run(&[
        "check",
        "--omega",
        "exp(-r^2/(0.1 + z))",
        "--at",
        "1e-15,0.5",
        "--pp",
        "1.3 - 0.4*z",
        "--p",
        "1 + 0.2*r",
        "--tau",
        "0.4*r",
    ]);
    let t = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        t.contains("ILL-CONDITIONED") && !t.contains("AGREE -"),
        "{t}"
    );
}

#[test]
fn masking_between_components_is_not_agreement() {
    let o = run(&["check", "--theta", "0.3*z", "--at", "1e-10,0.5", "--json"]);
    let v = json(&o);
    assert_eq!(o.status.code(), Some(1));
    assert!(!v["summary"]["agree"].as_bool().unwrap());
}

/// Where the frame is reversed (theta = 0 at z = 0 of sin(3 r) cosh(2 z)),
/// eq. (18) and the moving frame give e1 = 0 exactly, from terms that are
/// all 0; the Cartesian e1 is rounding of theta's azimuthal gradient
/// (about 1e-31). That is agreement on the vector's scale, not a 100 %
/// disagreement; a false DISAGREE found in the 2026-12-21 session.
#[test]
fn a_component_that_vanishes_exactly_agrees_with_its_rounding() {
    let o = run(&[
        "check",
        "--omega",
        "sin(3*r)*cosh(2*z)",
        "--at",
        "0.5,0",
        "--tol",
        "1e-10",
        "--json",
    ]);
    let v = json(&o);
    let p = &v["points"][0];
    assert_eq!(o.status.code(), Some(0), "{p}");
    assert!(v["summary"]["agree"].as_bool().unwrap(), "{p}");
    assert_eq!(p["div_closed_form"][0].as_f64(), Some(0.0), "{p}");
    let e1 = p["div_cartesian"][0].as_f64().unwrap();
    let e2 = p["div_cartesian"][1].as_f64().unwrap();
    assert!(e1.abs() < 1e-20 * e2.abs(), "{p}");
    // The other two components agree on their own scales to rounding.
    for c in 1..3 {
        let r = p["rel_by_component"][c].as_f64().unwrap();
        assert!(r < 1e-14, "component {c}: {r}");
    }
}

#[test]
fn an_undefined_omega_is_an_undefined_point() {
    let o = run(&["check", "--omega", "ln(r - 1)", "--at", "0.5,0.3", "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let v = json(&o);
    assert_eq!(v["points"][0]["status"], "undefined");
    assert!(v["points"][0]["reason"]
        .as_str()
        .unwrap()
        .contains("omega is not finite"));
}

#[test]
fn powers_at_zero_keep_the_derivatives_that_exist() {
    for omega in [
        "0.5*erfc((r-1+z^2.5)/0.1)",
        "0.5*erfc((r-1+pow(z,2.5))/0.1)",
    ] {
        let o = run(&["check", "--omega", omega, "--at", "0.9,0", "--json"]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{omega}: {}",
            String::from_utf8_lossy(&o.stdout)
        );
        assert!(json(&o)["summary"]["agree"].as_bool().unwrap());
    }
}

#[test]
fn saturated_erfc_says_underflow_not_just_zero_gradient() {
    // The erfc inside a power is evaluated as written: saturated, said so.
    let o = run(&[
        "check",
        "--omega",
        "(0.5*erfc((r-1+z^2.5)/0.01))^3",
        "--at",
        "0.5,0.3",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stdout).contains("underflowed"));
    // As the outermost function it is stripped (same sheets): defined there.
    let o = run(&[
        "check",
        "--omega",
        "0.5*erfc((r-1+z^2.5)/0.01)",
        "--at",
        "0.5,0.3",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(!String::from_utf8_lossy(&o.stdout).contains("underflowed"));
}

#[test]
fn a_closed_pipe_ends_quietly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_shearfree"))
        .args([
            "residual",
            "--omega",
            "0.5*erfc((r-1+z^2.5)/0.08)",
            "--grid",
            "0.5:1.2:300,0.05:0.55:300",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut head = [0u8; 200];
    child.stdout.take().unwrap().read_exact(&mut head).unwrap();
    // stdout is dropped here: the pipe is closed while the table is written.
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !err.contains("panicked") && !err.contains("Broken pipe"),
        "{err}"
    );
    assert_eq!(out.status.code(), Some(0), "{err}");
}

#[test]
fn library_errors_get_the_flag_from_the_cli() {
    let o = run(&[
        "residual", "--omega", "r", "--at", "1,0.2", "--height", "inf",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("--height: height = inf"), "{e}");
    let o = run(&["check", "--omega", "r + W", "--at", "1,0.2"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("--omega") && e.contains("--param W=VALUE"),
        "{e}"
    );
}

#[test]
fn zero_points_are_not_agreement() {
    use shearfree::prelude::*;
    let fol = LevelSet(shearfree::scalar_field!(|r, z| -r + z * 0.0));
    let st = shearfree::model::stress::FormulaStress::from_formulas(
        Geometry::Axisymmetric,
        None,
        None,
        None,
        &Params::new(),
    )
    .unwrap();
    let rep = run_check(Geometry::Axisymmetric, &fol, &st, &[], 1e-10).unwrap();
    assert!(!rep.summary.agree);
    assert!(run_check(Geometry::Axisymmetric, &fol, &st, &[[1.0, 0.2]], 0.0).is_err());
}

/// Issue 11, item 5: just below the fold the two roots lie between two scan
/// samples; the CLI must find them, not report "no band".
#[test]
fn unger_finds_both_roots_just_below_the_fold() {
    let o = run(&["unger", "--height", "0.742675", "--json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = json(&o);
    // The dome is selected here; both open roots are alternatives.
    assert_eq!(v["branch"], "dome");
    let mut rcs: Vec<f64> = v["alternatives"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["branch"] == "open")
        .map(|a| a["rc"].as_f64().unwrap())
        .collect();
    rcs.sort_by(f64::total_cmp);
    assert_eq!(rcs.len(), 2, "{rcs:?}");
    assert!(
        (rcs[0] - 0.39014).abs() < 5e-5 && (rcs[1] - 0.39504).abs() < 5e-5,
        "{rcs:?}"
    );
}

/// Issue 14, item 1: omega increasing outward is oriented by the reference's
/// convention (e3 reversed, theta + pi), said on stderr; `--orientation
/// as-given` keeps it, and says that mu(theta) is evaluated at |theta| > pi/2.
#[test]
fn omega_increasing_outward_is_oriented_and_said() {
    let args = [
        "residual",
        "--omega",
        "0.5*erf((r - 1 + z^2.5)/0.08) + 0.5",
        "--mu",
        "0.4*(1 - 0.75*theta^2)",
        "--at",
        "0.95,0.3",
        "--json",
    ];
    let decreasing = run(&[
        "residual",
        "--omega",
        "0.5*erfc((r - 1 + z^2.5)/0.08)",
        "--mu",
        "0.4*(1 - 0.75*theta^2)",
        "--at",
        "0.95,0.3",
        "--json",
    ]);
    let want = &json(&decreasing)["points"][0];
    let o = run(&args);
    assert_eq!(o.status.code(), Some(0));
    let v = json(&o);
    let p = &v["points"][0];
    for k in ["theta", "kappa1", "kappa3"] {
        let (a, b) = (p[k].as_f64().unwrap(), want[k].as_f64().unwrap());
        assert!((a - b).abs() < 1e-12, "{k}: {a} {b}");
    }
    let (r2, w2) = (
        p["residual"][1].as_f64().unwrap(),
        want["residual"][1].as_f64().unwrap(),
    );
    assert!(
        (r2 - w2).abs() < 1e-12 && (r2 + 0.198).abs() < 1e-3,
        "{r2} {w2}"
    );
    assert_eq!(v["orientation"]["flipped"], true);
    assert!(String::from_utf8_lossy(&o.stderr).contains("e1 and e3 are reversed"));
    // As given: theta = 2.75, mu evaluated out of its range, and a note.
    let mut given = args.to_vec();
    given.extend(["--orientation", "as-given"]);
    let o = run(&given);
    let v = json(&o);
    let t = v["points"][0]["theta"].as_f64().unwrap();
    assert!((t - 2.7518).abs() < 1e-3, "{t}");
    assert_eq!(v["orientation"]["flipped"], false);
    assert!(String::from_utf8_lossy(&o.stderr).contains("|theta| > pi/2"));
    // `--omega r` (theta = pi as given) becomes theta = 0.
    let o = run(&["check", "--omega", "r", "--at", "1,0.2", "--json"]);
    let t = json(&o)["points"][0]["theta"].as_f64().unwrap();
    assert_eq!(t, 0.0);
}

/// Issue 41, item 8: every top-level field of `unger --json` belongs to the
/// selected branch, and the alternatives are distinct solutions.
#[test]
fn unger_json_fields_belong_to_the_selected_branch() {
    // H = 0.73: the dome is selected; the open band is an alternative.
    let v = json(&run(&["unger", "--height", "0.73", "--json"]));
    assert_eq!(v["branch"], "dome");
    assert!(v["rc"].is_null() && v["slope_at_bottom"].is_null(), "{v}");
    let apex = v["apex_height"].as_f64().unwrap();
    let curve = v["curve"].as_array().unwrap();
    // The dome's curve starts on the axis at its apex.
    assert_eq!(curve[0][0].as_f64().unwrap(), apex);
    assert_eq!(curve[0][1].as_f64().unwrap(), 0.0);
    let alt = v["alternatives"].as_array().unwrap();
    let open: Vec<_> = alt.iter().filter(|a| a["branch"] == "open").collect();
    assert!(!open.is_empty(), "{alt:?}");
    assert!(open
        .iter()
        .all(|a| a["torque"].as_f64().unwrap() > v["torque"].as_f64().unwrap()));
    // H = 0.7: the open band is selected; the two domes are both listed, once each.
    let v = json(&run(&["unger", "--height", "0.7", "--json"]));
    assert_eq!(v["branch"], "open");
    assert!(v["apex_height"].is_null(), "{v}");
    let domes: Vec<[f64; 2]> = v["alternatives"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["branch"] == "dome")
        .map(|a| {
            [
                a["apex_height"].as_f64().unwrap(),
                a["torque"].as_f64().unwrap(),
            ]
        })
        .collect();
    assert_eq!(domes.len(), 2, "{domes:?}");
    assert!((domes[0][0] - 0.457838).abs() < 1e-5 && (domes[0][1] - 0.2135773).abs() < 1e-6);
    assert!((domes[1][0] - 0.579670).abs() < 1e-5 && (domes[1][1] - 0.2136094).abs() < 1e-6);
}
