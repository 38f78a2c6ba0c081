//! Helpers shared by the integration tests.

use shearfree::expr::{Expr, Params};
use shearfree::model::foliation::FoliationSpec;
use shearfree::model::geometry::Geometry;
use shearfree::model::stress::FormulaStress;

/// The library's deterministic generator, under the tests' name.
#[allow(unused_imports)]
pub use shearfree::numerics::rng::SplitMix64 as Rng;

/// Run the command-line tool with `args`.
pub fn run(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_shearfree"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Its stdout as JSON.
pub fn json(o: &std::process::Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).expect("JSON on stdout")
}

/// Run the tool with `args`, assert exit status 0 (showing stderr if not)
/// and return its stdout as JSON.
pub fn run_ok_json(args: &[&str]) -> serde_json::Value {
    let o = run(args);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    json(&o)
}

pub fn foliation(kind: &str, src: &str, g: Geometry) -> FoliationSpec {
    FoliationSpec::from_formula(kind, src, g, "A", &Params::new()).unwrap()
}

pub fn default_stress(g: Geometry) -> FormulaStress {
    FormulaStress::from_formulas(g, None, None, None, &Params::new()).unwrap()
}

pub fn expr(src: &str, vars: &[&str]) -> Expr {
    Expr::parse(src, vars, &Params::new()).unwrap()
}

/// Round every float in a JSON value to `digits` significant digits, so that
/// snapshots are stable across machines.
pub fn round_json(v: &mut serde_json::Value, digits: i32) {
    match v {
        serde_json::Value::Number(n) => {
            if let Some(x) = n.as_f64()
                && x != 0.0
                && x.is_finite()
                && !n.is_i64()
                && !n.is_u64()
            {
                let p = digits - 1 - x.abs().log10().floor() as i32;
                let s = 10f64.powi(p);
                let r = (x * s).round() / s;
                *v = serde_json::json!(r);
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(|x| round_json(x, digits)),
        serde_json::Value::Object(o) => o.values_mut().for_each(|x| round_json(x, digits)),
        _ => {}
    }
}

/// insta settings that keep snapshots in the top-level `snapshots/` folder.
pub fn snapshot_settings() -> insta::Settings {
    let mut s = insta::Settings::clone_current();
    s.set_snapshot_path("../../snapshots");
    s.set_prepend_module_to_snapshot(false);
    s
}

/// The tests' stress law: mu = 0.4 (1 - 0.75 theta^2), nu = 1 + 0.1 theta,
/// hydrostatic pressure under a layer of height 0.6, rho g = 1, no incline.
pub fn theta_law(g: Geometry) -> shearfree::model::constitutive::Constitutive {
    use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
    Constitutive::from_formulas(
        g,
        LawFormulas {
            mu: "0.4*(1 - 0.75*theta^2)",
            nu: "1 + 0.1*theta",
            pressure: "hydrostatic",
        },
        0.6,
        BodyForce {
            rho_g: 1.0,
            incline: 0.0,
        },
        &Params::new(),
    )
    .expect("the tests' law parses")
}

/// A balance calibration's first parameter: every draw has an error bar,
/// the spread over draws is 0.67 to 1.5 times the median error, and two
/// errors cover the truth in at least 90 % of the draws.
pub fn assert_balance_errors_cover(d: &[shearfree::studies::calibration::BalanceDraw]) {
    let c = shearfree::studies::calibration::BalanceCoverage::of(d, 0);
    assert_eq!(c.draws, d.len(), "every draw has an error bar");
    // The errors are neither smaller nor much larger than the spread: the
    // linear propagation's noise part made them 1.6 times the spread on
    // both zones (spread / median std 0.62 and 0.59).
    let ratio = c.spread / c.median_std;
    assert!(
        (0.67..=1.5).contains(&ratio),
        "spread {} / median std {}",
        c.spread,
        c.median_std
    );
    assert!(c.within[1] >= 0.9, "2-sigma coverage {}", c.within[1]);
}
