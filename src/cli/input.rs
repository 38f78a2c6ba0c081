//! From flag values to library inputs: the scene options shared by `check`
//! and `residual`, lists and sweeps, and the flag names that errors get.
//!
//! The library names the quantity that is wrong; this module adds the flag
//! it came from (ripgrep's rule: the parser adds the flag name).

use crate::cli::args::SceneArgs;
use shearfree::error::Error;
use shearfree::model::foliation::FoliationSpec;
use shearfree::model::points::{check_explicit_point, parse_grid, parse_params, parse_point, Grid};

/// The flag that gives a quantity on the command line.
pub fn flag_for(quantity: &str) -> Option<&'static str> {
    Some(match quantity {
        "omega" => "--omega",
        "theta" => "--theta",
        "family" => "--family",
        "label" => "--label",
        "mu" => "--mu",
        "nu" => "--nu",
        "pressure" => "--pressure",
        "P'" => "--pp",
        "P" => "--p",
        "tau" => "--tau",
        "height" => "--height",
        "rho_g" => "--rho-g",
        "incline" => "--incline",
        "rs" => "--rs",
        "tol" => "--tol",
        "q" => "--q",
        "alpha" => "--alpha",
        "point" => "--at",
        "grid" | "grid axis" => "--grid",
        "parameter" => "--param",
        "sweep" => "--sweep",
        _ => return None,
    })
}

/// The error as the command line shows it: with the flag that gave the
/// wrong value in front, and how to give an unknown name a value.
pub fn explain(e: Error) -> String {
    let hint = e
        .unknown_name()
        .map(|n| format!("\n  (give `{n}` a value with --param {n}=VALUE)"));
    let e = match &e {
        Error::Context { .. } => e,
        _ => match e.quantity().and_then(flag_for) {
            Some(flag) => e.context(flag),
            None => e,
        },
    };
    format!("{e}{}", hint.unwrap_or_default())
}

/// The parsed scene options.
pub struct Scene {
    pub foliation: FoliationSpec,
    pub params: shearfree::expr::Params,
    pub points: Vec<[f64; 2]>,
    pub grid: Option<Grid>,
    pub kind: &'static str,
    pub source: String,
}

pub fn scene(a: &SceneArgs) -> Result<Scene, Error> {
    let mut reserved = a.geometry.coordinate_names().to_vec();
    if a.family.is_some() {
        reserved.push(a.label.as_str());
    }
    let params = parse_params(&a.params, &reserved)?;
    let (kind, source) = match (&a.omega, &a.theta, &a.family) {
        (Some(s), _, _) => ("omega", s),
        (_, Some(s), _) => ("theta", s),
        (_, _, Some(s)) => ("family", s),
        _ => {
            return Err(Error::Invalid(
                "give one of --omega, --theta, --family".into(),
            ))
        }
    };
    let foliation = FoliationSpec::from_formula(kind, source, a.geometry, &a.label, &params)?;
    let mut points = Vec::new();
    for s in &a.at {
        let p = parse_point(s)?;
        check_explicit_point(a.geometry, p)?;
        points.push(p);
    }
    let grid = a.grid.as_deref().map(parse_grid).transpose()?;
    if let Some(g) = &grid {
        points.extend(g.points());
    }
    Ok(Scene {
        foliation,
        params,
        points,
        grid,
        kind,
        source: source.clone(),
    })
}

/// A comma-separated list of finite numbers for `quantity`.
pub fn parse_list(s: &str, quantity: &'static str) -> Result<Vec<f64>, Error> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|x| x.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if !v.is_empty() && v.iter().all(|x| x.is_finite()) => Ok(v),
        _ => Err(Error::Malformed {
            quantity,
            text: s.to_string(),
            reason: "expected comma-separated numbers, e.g. 0.2,0.4".into(),
        }),
    }
}
