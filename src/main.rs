//! The `shearfree` command line: argument parsing and printing only; all
//! physics lives in the library.

use clap::{ArgGroup, Args, Parser, Subcommand};
use shearfree::check::{run_check, DEFAULT_TOL};
use shearfree::demo::{run_demo, DemoScene};
use shearfree::error::Error;
use shearfree::foliation::FoliationSpec;
use shearfree::geometry::Geometry;
use shearfree::points::{check_explicit_point, parse_grid, parse_params, parse_point};
use shearfree::report;
use shearfree::stress::FormulaStress;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "shearfree",
    version,
    about = "Force balance on shear-free sheets in slow, dense granular flow",
    long_about = "Force balance on shear-free sheets (SFS) in slow, dense granular flow, after \
Depken, van Hecke and van Saarloos, Phys. Rev. E 73, 031302 (2006).\n\n\
Exit status: 0 success, 1 a check failed or a point is undefined, 2 bad input."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the main job on the embedded split-bottom Couette scene.
    Demo {
        /// Print one JSON object instead of the report.
        #[arg(long)]
        json: bool,
    },
    /// Frame, curvatures, connection coefficients and the eq. (18) check at points.
    Check(Box<CheckArgs>),
}

#[derive(Args)]
#[command(group(ArgGroup::new("foliation").required(true).args(["omega", "theta", "family"])))]
#[command(group(ArgGroup::new("where").required(true).args(["at", "grid"])))]
#[command(after_help = "Examples:\n  \
shearfree check --omega '0.5*erfc((r-1+z^2.5)/0.08)' --at 0.95,0.3\n  \
shearfree check --geometry planar --theta '0.3*x - 0.2*z' --grid -0.5:0.5:5,0.1:0.5:3 --json\n  \
shearfree check --family 'A + 0.5*z^2' --label A --at 1.1,0.2\n\n\
Default stress fields (h = r or x): P' = 1.3 + 0.2*h - 0.4*z^2, P = 1 + 0.5*z - 0.3*h*z + 0.2*h^2, \
tau = 0.4 - 0.1*h + 0.25*z*h.\n\
Formulas: + - * / ^ (right-assoc., binds tighter than unary minus), pi, sin cos tan asin acos atan \
atan2 sinh cosh tanh exp ln log log10 sqrt abs pow erf erfc.")]
struct CheckArgs {
    /// Scene: axisymmetric (coordinates r, z; e2 = e_phi) or planar (x, z; e2 = e_y).
    #[arg(long, default_value = "axisymmetric", value_parser = parse_geometry)]
    geometry: Geometry,
    /// Level function omega of the scene coordinates; the sheets are its level sets.
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    omega: Option<String>,
    /// Angle field theta (angle of e1 with the z axis) of the scene coordinates.
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    theta: Option<String>,
    /// Curve family h = f(z; LABEL) (h = r or x), e.g. 'A + 0.5*z^2'.
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    family: Option<String>,
    /// Name of the family's label parameter.
    #[arg(long, value_name = "NAME", default_value = "A")]
    label: String,
    /// Stress P' (normal stress along e1) as a formula of the coordinates.
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    pp: Option<String>,
    /// Stress P (normal stress along e2 and e3).
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    p: Option<String>,
    /// Shear stress tau between the sheets.
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    tau: Option<String>,
    /// A named parameter for the formulas (repeatable).
    #[arg(long = "param", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    params: Vec<String>,
    /// A point in scene coordinates (repeatable); negative values work: --at -0.2,0.15.
    #[arg(long, value_name = "A,B", allow_hyphen_values = true)]
    at: Vec<String>,
    /// A grid A0:A1:N,B0:B1:M (N values of the first coordinate, M of z).
    #[arg(long, value_name = "A0:A1:N,B0:B1:M", allow_hyphen_values = true)]
    grid: Option<String>,
    /// Relative tolerance of the agreement.
    #[arg(long, value_name = "REL", default_value_t = DEFAULT_TOL, allow_hyphen_values = true)]
    tol: f64,
    /// Print one JSON object instead of the report.
    #[arg(long)]
    json: bool,
}

fn parse_geometry(s: &str) -> Result<Geometry, String> {
    s.parse()
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Demo { json } => demo(json),
        Command::Check(args) => check(*args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn demo(json: bool) -> Result<ExitCode, Error> {
    let d = run_demo(&DemoScene::default());
    if json {
        println!("{}", to_json(&d)?);
    } else {
        print!("{}", report::demo_text(&d));
    }
    Ok(if d.check.agree {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn to_json<T: serde::Serialize>(v: &T) -> Result<String, Error> {
    serde_json::to_string_pretty(v).map_err(|e| Error::Invalid(format!("JSON output: {e}")))
}

fn check(a: CheckArgs) -> Result<ExitCode, Error> {
    if !(a.tol.is_finite() && a.tol > 0.0) {
        return Err(Error::Invalid(format!(
            "--tol {}: must be a positive number",
            a.tol
        )));
    }
    let coords = a.geometry.coordinate_names();
    let mut reserved = coords.to_vec();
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
    let stress = FormulaStress::from_formulas(
        a.geometry,
        a.pp.as_deref(),
        a.p.as_deref(),
        a.tau.as_deref(),
        &params,
    )?;
    let mut points = Vec::new();
    for s in &a.at {
        let p = parse_point(s)?;
        check_explicit_point(a.geometry, p)?;
        points.push(p);
    }
    if let Some(g) = &a.grid {
        points.extend(parse_grid(g)?.points());
    }
    let report = run_check(a.geometry, &foliation, &stress, &points, a.tol);
    if a.json {
        println!("{}", to_json(&report)?);
    } else {
        let header = format!(
            "shearfree check: {} scene, {} = {}, {} point(s)",
            a.geometry,
            kind,
            source,
            points.len()
        );
        print!("{}", report::check_text(&report, &header));
    }
    Ok(if report.summary.agree {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
