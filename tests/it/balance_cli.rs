//! `shearfree balance` from the command line: the JSON contract, exit
//! statuses, --compare and bad input (issue 13).

use crate::common;
use common::{json, run};

const EQ_RES: &str = "-x/(2.5*(1 - z)*ln(1 - z))";
const GRID: &str = "-0.005:0.005:9,0.2:0.62:7";

fn small_angle(extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "balance",
        "--geometry",
        "planar",
        "--theta",
        EQ_RES,
        "--height",
        "1",
        "--grid",
        GRID,
    ];
    args.extend_from_slice(extra);
    run(&args)
}

#[test]
fn the_json_carries_values_errors_correlations_and_the_verdict() {
    let o = small_angle(&["--mu", "0.4*(1 - q*theta^2/2)", "--free", "q=0", "--json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = json(&o);
    let q = &v["parameters"]["q"];
    let value = q["value"].as_f64().unwrap();
    assert!((value - 1.5).abs() <= 1e-3 * 1.5, "{value}");
    assert!(q["std"].as_f64().unwrap() > 0.0);
    assert_eq!(v["correlation"][0][0].as_f64(), Some(1.0));
    let (start, end) = (
        v["residual_rms_start"].as_f64().unwrap(),
        v["residual_rms"].as_f64().unwrap(),
    );
    assert!(start > 1e-4 && end < 1e-3 * start, "{start} -> {end}");
    assert!(v["iterations"].as_u64().unwrap() >= 1);
    assert_eq!(v["converged"], true);
    assert!(v["reason"].as_str().unwrap().contains("converged"));
    assert_eq!(v["parameter_order"][0], "q");
    assert_eq!(v["scale"], "absolute");
}

#[test]
fn the_inclined_plane_recovers_tan_beta_and_writes_the_residual_table() {
    let dir = std::env::temp_dir().join(format!("shearfree-balance-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("r.csv");
    let o = run(&[
        "balance",
        "--geometry",
        "planar",
        "--omega",
        "z",
        "--incline",
        "0.3",
        "--mu",
        "m",
        "--free",
        "m=0.1",
        "--grid",
        "-0.5:0.5:5,0.05:0.5:4",
        "--json",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let m = json(&o)["parameters"]["m"]["value"].as_f64().unwrap();
    assert!((m - 0.3f64.tan()).abs() < 1e-12, "{m}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        head[..9],
        [
            "x",
            "z",
            "status",
            "status_code",
            "theta",
            "R1",
            "R2",
            "R3",
            "norm"
        ]
    );
    assert!(head.contains(&"dR2_dm"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 20);
    for r in &rows {
        assert_eq!(r.len(), head.len());
        let r2: f64 = r[6].parse().unwrap();
        assert!(r2.abs() < 1e-14);
    }
}

#[test]
fn compare_ranks_the_laws_and_constant_mu_leaves_a_residual_thousands_of_times_larger() {
    let o = small_angle(&[
        "--compare",
        "--law",
        "constant:0.4",
        "--law",
        "quadratic:0.4*(1 - q*theta^2/2)",
        "--free",
        "q=1",
        "--scale",
        "stress",
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = json(&o);
    assert_eq!(v["ranking"][0], "quadratic");
    assert_eq!(v["ranking"][1], "constant");
    assert_eq!(v["comparable"], true);
    let rms = |i: usize| v["laws"][i]["residual_rms"].as_f64().unwrap();
    assert!(rms(0) > 1e3 * rms(1), "{} vs {}", rms(0), rms(1));
    assert!(v["laws"][1]["aic"].as_f64().unwrap() < v["laws"][0]["aic"].as_f64().unwrap());
    // The constant law has no free parameter: evaluated, not fitted.
    assert_eq!(v["laws"][0]["parameter_order"].as_array().unwrap().len(), 0);
}

#[test]
fn an_undetermined_factor_is_named_and_the_exit_status_is_1() {
    let o = small_angle(&[
        "--mu",
        "m*(1 - q*theta^2/2)",
        "--free",
        "q=1",
        "--free",
        "m=0.3",
        "--scale",
        "stress",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let v = json(&o);
    assert_eq!(v["converged"], false);
    assert_eq!(v["undetermined"][0]["combination"][0]["parameter"], "m");
    assert!(v["parameters"]["m"]["value"].is_null());
    assert!(v["parameters"]["q"]["value"].as_f64().is_some());
    assert!(v["reason"].as_str().unwrap().contains("not determined"));
}

/// The demo's sheets on the absolute scale with mu = m (1 - q theta^2/2): no
/// law balances them, so m runs to 0 (tau = 0, hydrostatic rest, R at
/// rounding) and q, which then moves R by m q theta^2/2 ~ 1e-33, is not
/// determined. The column-normalised SVD alone saw a healthy column and
/// reported q = 1.0 +/- 0.15, converged.
#[test]
fn a_parameter_whose_factor_ran_to_zero_is_undetermined() {
    let demo = "0.5*erfc((r - 1 + z^2.5)/(0.08*((z + 0.02)/0.6)^0.4))";
    let fit = |extra: &[&str]| {
        let mut args = vec![
            "balance",
            "--omega",
            demo,
            "--grid",
            "0.8:1.1:11,0.05:0.45:9",
            "--mu",
            "m*(1 - q*theta^2/2)",
            "--free",
            "m=0.4",
            "--free",
            "q=1",
            "--json",
        ];
        args.extend_from_slice(extra);
        run(&args)
    };
    let o = fit(&[]);
    assert_eq!(o.status.code(), Some(1));
    let v = json(&o);
    assert_eq!(v["converged"], false);
    let m = v["parameters"]["m"]["value"].as_f64().unwrap();
    assert!(m.abs() < 1e-20, "m = {m}");
    assert!(v["parameters"]["q"]["value"].is_null());
    assert!(v["parameters"]["q"]["std"].is_null());
    assert_eq!(v["undetermined"].as_array().unwrap().len(), 1);
    assert_eq!(v["undetermined"][0]["combination"][0]["parameter"], "q");
    // Kept away from 0 by a bound, m leaves q an effect: q is determined.
    let o = fit(&["--bound", "m=0.1:1"]);
    let v = json(&o);
    assert!(v["undetermined"].as_array().unwrap().is_empty());
    let q = v["parameters"]["q"]["value"].as_f64().unwrap();
    let sq = v["parameters"]["q"]["std"].as_f64().unwrap();
    assert!(q.is_finite() && sq > 0.0 && sq < 1.0, "q = {q} +/- {sq}");
}

/// Issue 41, item 2: constant mu on the demo's sheets runs to mu = 0, a
/// stress without shear that balances anything; that is reported as
/// DEGENERATE with exit 1, with the question and its answer, never as
/// `m = 0 ± 0, CONVERGED`.
#[test]
fn a_fit_that_reaches_no_shear_stress_is_degenerate_not_converged() {
    let args = [
        "balance",
        "--omega",
        "0.5*erfc((r - 1 + z^2.5)/(0.08*((z + 0.02)/0.6)^0.4))",
        "--mu",
        "m",
        "--free",
        "m=0.4",
        "--grid",
        "0.8:1.1:11,0.05:0.45:9",
    ];
    let o = run(&args);
    assert_eq!(o.status.code(), Some(1));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("DEGENERATE") && !text.contains("CONVERGED"),
        "{text}"
    );
    assert!(
        text.contains("question: does mu = m, with m fitted, balance"),
        "{text}"
    );
    assert!(
        text.contains("answer: no balance with a shear stress"),
        "{text}"
    );
    assert!(!text.contains("± 0.00e0"), "{text}");
    let mut with_json = args.to_vec();
    with_json.push("--json");
    let v = json(&run(&with_json));
    assert_eq!(v["converged"], false);
    assert!(v["degenerate"]
        .as_str()
        .unwrap()
        .contains("no shear stress"));
    assert!(v["parameters"]["m"]["std"].is_null());
    assert!(v["answer"].as_str().unwrap().starts_with("no balance"));
    // Compared with a law that is not degenerate, it ranks last.
    let o = run(&[
        "balance",
        "--omega",
        "0.5*erfc((r - 1 + z^2.5)/(0.08*((z + 0.02)/0.6)^0.4))",
        "--grid",
        "0.8:1.1:11,0.05:0.45:9",
        "--free",
        "m=0.4",
        "--bound",
        "m=0.1:1",
        "--compare",
        "--law",
        "trivial:m - m",
        "--law",
        "bounded:m",
        "--json",
    ]);
    let v = json(&o);
    assert_eq!(v["ranking"], serde_json::json!(["bounded", "trivial"]));
}

/// The negligible-effect rule compares each parameter's effect over its
/// own size, so it does not depend on units: q in units of 1e-12 (Q = 1e12 q,
/// a column 1e-12 the size) is as determined as q, next to a parameter c of
/// nu = 1 + c that stays at exactly 0 from a start of 0 (its size is then
/// the width of its bounds, or 1).
#[test]
fn the_negligible_effect_rule_does_not_depend_on_units_or_on_a_value_of_zero() {
    let fit = |mu: &str, name: &str, extra: &[&str]| {
        let free = format!("{name}=0");
        let mut args = vec![
            "--mu", mu, "--nu", "1 + c", "--free", &free, "--free", "c=0",
        ];
        args.extend_from_slice(extra);
        args.push("--json");
        let o = small_angle(&args);
        assert_eq!(o.status.code(), Some(0), "{mu} {extra:?}");
        let v = json(&o);
        assert!(
            v["undetermined"].as_array().unwrap().is_empty(),
            "{mu} {extra:?}"
        );
        assert_eq!(v["parameters"]["c"]["value"].as_f64(), Some(0.0));
        assert!(v["parameters"]["c"]["std"].as_f64().unwrap() > 0.0);
        let p = &v["parameters"][name];
        (p["value"].as_f64().unwrap(), p["std"].as_f64().unwrap())
    };
    let (q, sq) = fit("0.4*(1 - q*theta^2/2)", "q", &[]);
    assert!((q - 1.4997).abs() < 1e-3, "q = {q}");
    for extra in [&[][..], &["--bound", "c=-1:1"][..]] {
        let (big_q, s_big_q) = fit("0.4*(1 - Q*1e-12*theta^2/2)", "Q", extra);
        assert!(
            (big_q * 1e-12 - q).abs() <= 1e-9 * q,
            "Q = {big_q}, q = {q}"
        );
        assert!(
            (s_big_q * 1e-12 - sq).abs() <= 1e-6 * sq,
            "{s_big_q} vs {sq}"
        );
    }
}

#[test]
fn bad_input_is_exit_2_with_the_flag_named() {
    let cases: [(&[&str], &str); 7] = [
        (
            &[
                "--mu",
                "0.4*(1 - q*theta^2/2)",
                "--param",
                "q=1",
                "--free",
                "k=1",
            ],
            "not used by any formula",
        ),
        (&["--mu", "0.4", "--free", "x=1"], "clashes"),
        (
            &["--mu", "m", "--free", "m=2", "--bound", "m=0:1"],
            "outside its bounds",
        ),
        (
            &["--mu", "m", "--free", "m=0.5", "--bound", "k=0:1"],
            "names no free parameter",
        ),
        (&["--mu", "m", "--free", "m"], "NAME=START"),
        (&["--mu", "m"], "--free"),
        (
            &[
                "--mu",
                "0.4*(1 - q*theta^2/2)",
                "--free",
                "q=1",
                "--weights",
                "1,1",
            ],
            "--weights",
        ),
    ];
    for (extra, needle) in cases {
        let o = small_angle(extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(needle), "{extra:?}: {err}");
        assert!(!err.contains("panicked"));
    }
}

/// Issue 41, items 1 and 3: on sheets from data the JSON has the data's
/// errors (noise and smoothing bias) beside the residual scatter's, the
/// goodness of fit with its verdict, and with --bootstrap the spread of
/// refits; --compare ranks by the effective criterion.
#[test]
fn sheets_from_data_report_their_errors_goodness_and_bootstrap() {
    let dir = std::env::temp_dir().join(format!("shearfree-balance-data-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("plane.csv");
    let mut rng = common::Rng(5);
    let mut text = String::from("x,z,omega\n");
    for i in 0..51 {
        for j in 0..31 {
            let (x, z) = (-0.5 + 0.02 * i as f64, 0.02 * j as f64);
            let w = 0.5 * (1.0 + ((z - 0.3) / 0.15f64).tanh()) + 0.01 * x + 0.005 * rng.normal();
            text.push_str(&format!("{x},{z},{w}\n"));
        }
    }
    std::fs::write(&file, text).unwrap();
    let base = [
        "balance",
        "--geometry",
        "planar",
        "--data",
        file.to_str().unwrap(),
        "--incline",
        "0.3",
        "--height",
        "0.6",
        "--grid",
        "-0.3:0.3:7,0.15:0.45:7",
        "--json",
    ];
    let mut a = base.to_vec();
    a.extend(["--mu", "m", "--free", "m=0.1", "--bootstrap", "8"]);
    let o = run(&a);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = json(&o);
    let m = &v["parameters"]["m"];
    let (value, std) = (m["value"].as_f64().unwrap(), m["std"].as_f64().unwrap());
    assert!(
        (value - 0.3f64.tan()).abs() < 4.0 * std,
        "{value} +/- {std}"
    );
    assert!(std >= v["data"]["std"][0].as_f64().unwrap());
    assert!(std >= m["scatter_std"].as_f64().unwrap());
    // The noise part from the default 40 refits, every one converged.
    assert_eq!(v["data"]["noise_draws"], 40);
    assert_eq!(v["data"]["noise_draws_failed"], 0);
    // The resolution part: refits on one and two segments fewer, inside
    // the total error.
    assert_eq!(
        v["data"]["resolution_refits"]["fewer"],
        serde_json::json!([1, 2])
    );
    let res = v["data"]["resolution"][0].as_f64().unwrap();
    assert!(
        res.is_finite() && res <= v["data"]["std"][0].as_f64().unwrap(),
        "{res}"
    );
    assert_eq!(m["sign_determined"], true);
    let g = &v["data"]["goodness"];
    assert!(
        g["verdict"].as_str().unwrap().starts_with("consistent"),
        "{g}"
    );
    assert!(g["effective_values"].as_f64().unwrap() < g["values"].as_f64().unwrap());
    assert!(
        v["answer"].as_str().unwrap().starts_with("yes"),
        "{}",
        v["answer"]
    );
    let b = &v["bootstrap"];
    assert_eq!(b["draws"], 8);
    let spread = b["std"][0].as_f64().unwrap();
    assert!(
        spread > 0.0 && spread < 3.0 * std,
        "bootstrap spread {spread}, std {std}"
    );
    // --compare: a constant law against one with a free slope in theta.
    let mut a = base.to_vec();
    a.extend([
        "--free",
        "m=0.1",
        "--free",
        "c=0",
        "--compare",
        "--law",
        "constant:m",
        "--law",
        "linear:m + c*theta",
    ]);
    let v = json(&run(&a));
    for law in v["laws"].as_array().unwrap() {
        assert!(law["effective_aic"].as_f64().is_some(), "{law}");
    }
}
