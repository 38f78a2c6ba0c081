//! The `shearfree` command line: argument parsing and printing only; all
//! physics lives in the library.

use clap::{ArgGroup, Args, Parser, Subcommand};
use serde_json::json;
use shearfree::check::run_check;

/// `--tol`'s default as the help shows it; the same number as `shearfree::check::DEFAULT_TOL` (tested below).
const DEFAULT_TOL_TEXT: &str = "1e-10";
use shearfree::constitutive::{BodyForce, Constitutive, LawFormulas, DEFAULT_MU, DEFAULT_NU};
use shearfree::demo::{run_demo, DemoScene};
use shearfree::error::Error;
use shearfree::family_scan::{family_scan, ScanOptions};
use shearfree::foliation::FoliationSpec;
use shearfree::geometry::Geometry;
use shearfree::output::write_atomic;
use shearfree::points::{check_explicit_point, parse_grid, parse_params, parse_point, Grid};
use shearfree::report;
use shearfree::residual::{run_residual, to_csv};
use shearfree::stress::FormulaStress;
use shearfree::tension::tension_test;
use shearfree::unger::{self, UngerOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "shearfree",
    version,
    about = "Force balance on shear-free sheets in slow, dense granular flow",
    long_about = "Force balance on shear-free sheets (SFS) in slow, dense granular flow, after \
Depken, van Hecke and van Saarloos, Phys. Rev. E 73, 031302 (2006).\n\n\
Exit status: 0 success, 1 a check failed, a point is undefined or no solution exists, 2 bad input."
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
    /// Force-balance residual div(sigma) - F of a foliation and a friction law.
    Residual(Box<ResidualArgs>),
    /// Unger's centre curve: eq:alpha with r(0) = Rs, regular at the free surface.
    Unger(UngerArgs),
    /// The alpha in {0, 1} argument: residuals of r0(z) + A z^alpha near the bottom.
    FamilyScan(FamilyScanArgs),
    /// The planar tension contradiction (eq:27) for sheets x = A z^alpha.
    Tension(TensionArgs),
    /// Orientation-dependent friction: eq:30, its solution eq:res, the exponent 1/(1+q), eq:full.
    SmallTheta(SmallThetaArgs),
    /// Run a scene file: derive the balance equations symbolically and verify every step.
    Derive(DeriveArgs),
    /// Speed against accuracy: AD, hand-written derivatives, finite differences, JAX, SymPy.
    Bench(BenchArgs),
}

#[derive(Args)]
#[command(
    after_help = "Runs W1 (frame pipeline, 1e6 points), W2 (Cartesian check, 2e5 points) and W3 \
(3000 x 3000 streamed grid summary) for every method, and the JAX and SymPy peers when python3 has \
them (`python3 -m pip install jax sympy scipy numpy`). Takes a few minutes; --quick about a tenth."
)]
struct BenchArgs {
    /// Smaller workloads.
    #[arg(long)]
    quick: bool,
    /// Print the JSON report.
    #[arg(long)]
    json: bool,
    /// Write the speed-against-accuracy chart to FILE.
    #[arg(long, value_name = "FILE")]
    svg: Option<PathBuf>,
    /// Skip the Python peers.
    #[arg(long)]
    no_peers: bool,
    /// (internal) run one measurement and print its JSON line.
    #[arg(long, hide = true)]
    worker: Option<String>,
    /// (internal) where the worker writes its output sample.
    #[arg(long, hide = true)]
    worker_out: Option<PathBuf>,
    /// (internal) repetitions.
    #[arg(long, hide = true, default_value_t = 3)]
    reps: usize,
    /// (internal) output rows the worker writes.
    #[arg(long, hide = true, default_value_t = 0)]
    sample: usize,
}

#[derive(Args)]
#[command(
    after_help = "Example:\n  shearfree derive derivations/couette-constant-mu.toml\n\n\
The files in derivations/ reproduce the results of the reference; docs/derivations.md explains the format."
)]
struct DeriveArgs {
    /// The scene file (TOML).
    file: PathBuf,
    /// Print the equations in LaTeX.
    #[arg(long)]
    latex: bool,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
#[command(
    after_help = "Examples:\n  shearfree small-theta --q 1.5 --svg figure.svg\n  \
shearfree small-theta --q 1 --mu '1 - 0.5*theta^2 + 0.1*theta^4' --json"
)]
struct SmallThetaArgs {
    /// q of mu(theta) = mu0 (1 - q theta^2 / 2) (eq:28).
    #[arg(long, value_name = "Q", allow_hyphen_values = true)]
    q: f64,
    /// Filling height H.
    #[arg(
        long,
        value_name = "H",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    height: f64,
    /// mu(theta) for the full equation eq:full (default: the quadratic law of eq:28 with mu0 = 1).
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    mu: Option<String>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Draw the reference's figure (constant-omega lines, log-log inset) to FILE.
    #[arg(long, value_name = "FILE")]
    svg: Option<PathBuf>,
}

const FORMULA_HELP: &str =
    "Formulas: + - * / ^ (right-assoc., binds tighter than unary minus), pi, \
sin cos tan asin acos atan atan2 sinh cosh tanh exp ln log log10 sqrt abs pow erf erfc.";

/// Options shared by `check` and `residual`: the scene, the foliation, the points.
#[derive(Args)]
#[command(group(ArgGroup::new("foliation").required(true).args(["omega", "theta", "family"])))]
#[command(group(ArgGroup::new("where").required(true).args(["at", "grid"])))]
struct SceneArgs {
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
    /// A named parameter for the formulas (repeatable).
    #[arg(long = "param", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    params: Vec<String>,
    /// A point in scene coordinates (repeatable); negative values work: --at -0.2,0.15.
    #[arg(long, value_name = "A,B", allow_hyphen_values = true)]
    at: Vec<String>,
    /// A grid A0:A1:N,B0:B1:M (N values of the first coordinate, M of z).
    #[arg(long, value_name = "A0:A1:N,B0:B1:M", allow_hyphen_values = true)]
    grid: Option<String>,
}

#[derive(Args)]
#[command(after_help = format!("Examples:\n  \
shearfree check --omega '0.5*erfc((r-1+z^2.5)/0.08)' --at 0.95,0.3\n  \
shearfree check --geometry planar --theta '0.3*x - 0.2*z' --grid -0.5:0.5:5,0.1:0.5:3 --json\n  \
shearfree check --family 'A + 0.5*z^2' --label A --at 1.1,0.2\n\n\
Default stress fields (h = r or x): P' = 1.3 + 0.2*h - 0.4*z^2, P = 1 + 0.5*z - 0.3*h*z + 0.2*h^2, \
tau = 0.4 - 0.1*h + 0.25*z*h.\n{FORMULA_HELP}"))]
struct CheckArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Stress P' (normal stress along e1) as a formula of the coordinates.
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    pp: Option<String>,
    /// Stress P (normal stress along e2 and e3).
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    p: Option<String>,
    /// Shear stress tau between the sheets.
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    tau: Option<String>,
    /// Relative tolerance of the agreement.
    #[arg(long, value_name = "REL", default_value = DEFAULT_TOL_TEXT, allow_hyphen_values = true)]
    tol: f64,
    /// Print one JSON object instead of the report.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
#[command(after_help = format!("Examples:\n  \
shearfree residual --omega '0.5*erfc((r-1+z^2.5)/0.08)' --grid 0.8:1.1:31,0.05:0.55:26 --svg map.svg\n  \
shearfree residual --family 'A + 0.3*z^0.4' --mu '0.5*(1 - 0.75*theta^2)' --at 0.2,0.1 --json\n  \
shearfree residual --geometry planar --omega z --incline 0.3 --mu 'tan(0.3)' --at 0,0.2\n\n\
R = div(sigma) - F along (e1, e2, e3), div(sigma) from eq. (18) with tau = mu(theta) P, P' = nu(theta) P.\n{FORMULA_HELP}"))]
struct ResidualArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Effective friction mu(theta) = tau/P, a formula in theta.
    #[arg(long, value_name = "EXPR", default_value = DEFAULT_MU, allow_hyphen_values = true)]
    mu: String,
    /// Normal-stress ratio nu(theta) = P'/P, a formula in theta.
    #[arg(long, value_name = "EXPR", default_value = DEFAULT_NU, allow_hyphen_values = true)]
    nu: String,
    /// Pressure: `hydrostatic` (P = rho g (H - z)) or a formula of the coordinates.
    #[arg(
        long,
        value_name = "hydrostatic|EXPR",
        default_value = "hydrostatic",
        allow_hyphen_values = true
    )]
    pressure: String,
    /// Filling height H (free surface at z = H).
    #[arg(
        long,
        value_name = "H",
        default_value_t = 0.6,
        allow_hyphen_values = true
    )]
    height: f64,
    /// rho g (the body force is F = -rho g e_z).
    #[arg(
        long = "rho-g",
        value_name = "G",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    rho_g: f64,
    /// Planar scene only: incline angle beta; gravity tilts along e2,
    /// F = -rho g (cos(beta) e_z + sin(beta) e2), P = rho g cos(beta) (H - z).
    #[arg(
        long,
        value_name = "BETA",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    incline: f64,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Also write the table as CSV to FILE.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Also draw a residual map with the sheets on top to FILE (needs --grid).
    #[arg(long, value_name = "FILE")]
    svg: Option<PathBuf>,
}

#[derive(Args)]
#[command(group(ArgGroup::new("heights").required(true).args(["height", "sweep"])))]
struct UngerArgs {
    /// Filling height H.
    #[arg(long, value_name = "H", allow_hyphen_values = true)]
    height: Option<f64>,
    /// Slit radius Rs.
    #[arg(
        long,
        value_name = "RS",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    rs: f64,
    /// Sweep H from H0 to H1 in N steps; prints R_c/Rs against H/Rs next to Fenistein's law.
    #[arg(long, value_name = "H0:H1:N", allow_hyphen_values = true)]
    sweep: Option<String>,
    /// Integrator tolerance (relative and absolute).
    #[arg(
        long,
        value_name = "TOL",
        default_value_t = 1e-11,
        allow_hyphen_values = true
    )]
    tol: f64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct FamilyScanArgs {
    /// Filling height H.
    #[arg(
        long,
        value_name = "H",
        default_value_t = 0.6,
        allow_hyphen_values = true
    )]
    height: f64,
    /// Slit radius Rs.
    #[arg(
        long,
        value_name = "RS",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    rs: f64,
    /// Comma-separated exponents alpha of the family r0(z) + A z^alpha.
    #[arg(
        long,
        value_name = "LIST",
        default_value = "0,0.2,0.3,0.4,0.5,1",
        allow_hyphen_values = true
    )]
    alpha: String,
    /// Constant effective friction mu.
    #[arg(
        long,
        value_name = "MU",
        default_value_t = 0.4,
        allow_hyphen_values = true
    )]
    mu: f64,
    /// Amplitude A of the first level curve (default: slope perturbation 1e-3 at the fit range's bottom).
    #[arg(long, value_name = "A", allow_hyphen_values = true)]
    amplitude: Option<f64>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct TensionArgs {
    /// Comma-separated exponents alpha of the sheets x = A z^alpha.
    #[arg(
        long,
        value_name = "LIST",
        default_value = "0.3,0.5,0.8,1.5,2",
        allow_hyphen_values = true
    )]
    alpha: String,
    /// Filling height H.
    #[arg(
        long,
        value_name = "H",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    height: f64,
    /// rho g.
    #[arg(
        long = "rho-g",
        value_name = "G",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    rho_g: f64,
    /// Print JSON.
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
        Command::Check(a) => check(*a),
        Command::Residual(a) => residual(*a),
        Command::Unger(a) => unger_cmd(a),
        Command::FamilyScan(a) => family_scan_cmd(a),
        Command::Tension(a) => tension_cmd(a),
        Command::SmallTheta(a) => small_theta_cmd(a),
        Command::Derive(a) => derive_cmd(a),
        Command::Bench(a) => bench_cmd(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn status(ok: bool) -> ExitCode {
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

fn to_json<T: serde::Serialize>(v: &T) -> Result<String, Error> {
    serde_json::to_string_pretty(v).map_err(|e| Error::Invalid(format!("JSON output: {e}")))
}

fn demo(json: bool) -> Result<ExitCode, Error> {
    let d = run_demo(&DemoScene::default());
    if json {
        println!("{}", to_json(&d)?);
    } else {
        print!("{}", report::demo_text(&d));
    }
    Ok(status(d.check.agree))
}

/// The parsed scene options.
struct Scene {
    foliation: FoliationSpec,
    params: shearfree::expr::Params,
    points: Vec<[f64; 2]>,
    grid: Option<Grid>,
    kind: &'static str,
    source: String,
}

fn scene(a: &SceneArgs) -> Result<Scene, Error> {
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

fn check(a: CheckArgs) -> Result<ExitCode, Error> {
    if !(a.tol.is_finite() && a.tol > 0.0) {
        return Err(Error::Invalid(format!(
            "--tol {}: must be a positive number",
            a.tol
        )));
    }
    let g = a.scene.geometry;
    let sc = scene(&a.scene)?;
    let stress = FormulaStress::from_formulas(
        g,
        a.pp.as_deref(),
        a.p.as_deref(),
        a.tau.as_deref(),
        &sc.params,
    )?;
    let report = run_check(g, &sc.foliation, &stress, &sc.points, a.tol);
    if a.json {
        println!("{}", to_json(&report)?);
    } else {
        let header = format!(
            "shearfree check: {g} scene, {} = {}, {} point(s)",
            sc.kind,
            sc.source,
            sc.points.len()
        );
        print!("{}", report::check_text(&report, &header));
    }
    Ok(status(report.summary.agree))
}

fn residual(a: ResidualArgs) -> Result<ExitCode, Error> {
    let g = a.scene.geometry;
    let sc = scene(&a.scene)?;
    let law = Constitutive::from_formulas(
        g,
        LawFormulas {
            mu: &a.mu,
            nu: &a.nu,
            pressure: &a.pressure,
        },
        a.height,
        BodyForce {
            rho_g: a.rho_g,
            incline: a.incline,
        },
        &sc.params,
    )?;
    if a.svg.is_some() && sc.grid.is_none() {
        return Err(Error::Invalid("--svg draws a map and needs --grid".into()));
    }
    let rep = run_residual(g, &sc.foliation, &law, &sc.points);
    if let Some(path) = &a.csv {
        write_atomic(path, to_csv(&rep).as_bytes())?;
    }
    if let (Some(path), Some(grid)) = (&a.svg, &sc.grid) {
        let sheets = shearfree::trace::sheets_across(g, &sc.foliation, grid, 9);
        let title = format!("residual |div sigma - F|, {} = {}", sc.kind, sc.source);
        let svg = shearfree::plot::residual_map_svg(&rep, grid, &sheets, &title)?;
        write_atomic(path, svg.as_bytes())?;
    }
    if a.json {
        println!("{}", to_json(&rep)?);
    } else {
        let header = format!(
            "shearfree residual: {g} scene, {} = {}, mu = {}, nu = {}, pressure {}, H = {}, rho g = {}",
            sc.kind, sc.source, a.mu, a.nu, a.pressure, a.height, a.rho_g
        );
        print!("{}", report::residual_text(&rep, &header));
    }
    Ok(status(rep.summary.undefined == 0))
}

fn unger_cmd(a: UngerArgs) -> Result<ExitCode, Error> {
    let opt = UngerOptions {
        tol: a.tol,
        ..UngerOptions::default()
    };
    if let Some(sweep) = &a.sweep {
        let parts: Vec<&str> = sweep.split(':').collect();
        let bad = || {
            Error::Invalid(format!(
                "--sweep `{sweep}`: expected H0:H1:N, e.g. 0.05:0.7:14"
            ))
        };
        if parts.len() != 3 {
            return Err(bad());
        }
        let h0: f64 = parts[0].trim().parse().map_err(|_| bad())?;
        let h1: f64 = parts[1].trim().parse().map_err(|_| bad())?;
        let n: usize = parts[2].trim().parse().map_err(|_| bad())?;
        if !((1..=10_000).contains(&n) && h0.is_finite() && h1.is_finite()) {
            return Err(bad());
        }
        let heights: Vec<f64> = (0..n)
            .map(|i| {
                if n == 1 {
                    h0
                } else {
                    h0 + (h1 - h0) * i as f64 / (n - 1) as f64
                }
            })
            .collect();
        let results: Vec<_> = heights
            .iter()
            .map(|&h| (h, unger::solve(h, a.rs, &opt)))
            .collect();
        if let Some((_, Err(unger::UngerError::Invalid(m)))) = results
            .iter()
            .find(|(_, r)| matches!(r, Err(unger::UngerError::Invalid(_))))
        {
            return Err(Error::Invalid(m.clone()));
        }
        let all_ok = results.iter().all(|(_, r)| r.is_ok());
        if a.json {
            let arr: Vec<serde_json::Value> = results
                .iter()
                .map(|(h, r)| match r {
                    Ok(s) => json!({"height": s.height, "rs": s.rs, "rc": s.rc,
                        "slope_at_bottom": s.slope_at_bottom, "torque": s.torque,
                        "fenistein_rc": unger::fenistein_rc(s.height, s.rs)}),
                    Err(e) => json!({"height": h, "rs": a.rs, "error": e.to_string()}),
                })
                .collect();
            println!("{}", to_json(&arr)?);
        } else {
            println!(
                "Unger's centre curve against Fenistein's law 1 - R_c/Rs = (H/Rs)^(5/2), Rs = {}",
                a.rs
            );
            println!(
                "{:>8} {:>12} {:>14} {:>12} {:>12}",
                "H/Rs", "R_c/Rs", "Fenistein", "1-R_c/Rs", "(H/Rs)^2.5"
            );
            for (h, r) in &results {
                match r {
                    Ok(s) => println!(
                        "{:>8.4} {:>12.6} {:>14.6} {:>12.4e} {:>12.4e}",
                        h / a.rs,
                        s.rc / a.rs,
                        unger::fenistein_rc(*h, a.rs) / a.rs,
                        1.0 - s.rc / a.rs,
                        (h / a.rs).powf(2.5)
                    ),
                    Err(_) => println!("{:>8.4}   no band reaches the free surface", h / a.rs),
                }
            }
        }
        return Ok(status(all_ok));
    }
    let h = a.height.unwrap_or(f64::NAN);
    match unger::solve(h, a.rs, &opt) {
        Ok(s) => {
            if a.json {
                println!("{}", to_json(&s)?);
            } else {
                print!("{}", report::unger_text(&s));
            }
            Ok(ExitCode::SUCCESS)
        }
        Err(unger::UngerError::Invalid(m)) => Err(Error::Invalid(m)),
        Err(e) => {
            if a.json {
                println!(
                    "{}",
                    to_json(&json!({"height": h, "rs": a.rs, "error": e.to_string()}))?
                );
            } else {
                println!("{e}");
            }
            Ok(ExitCode::from(1))
        }
    }
}

fn parse_list(s: &str, what: &str) -> Result<Vec<f64>, Error> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|x| x.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if !v.is_empty() && v.iter().all(|x| x.is_finite()) => Ok(v),
        _ => Err(Error::Invalid(format!(
            "{what} `{s}`: expected comma-separated numbers, e.g. 0.2,0.4"
        ))),
    }
}

fn family_scan_cmd(a: FamilyScanArgs) -> Result<ExitCode, Error> {
    let alphas = parse_list(&a.alpha, "--alpha")?;
    if let Some(bad) = alphas.iter().find(|x| **x < 0.0 || **x > 4.0) {
        return Err(Error::Invalid(format!(
            "--alpha {bad}: the scan takes 0 <= alpha <= 4"
        )));
    }
    if !(a.mu.is_finite() && a.mu > 0.0) {
        return Err(Error::Invalid(format!("--mu {}: must be positive", a.mu)));
    }
    let opt = ScanOptions {
        height: a.height,
        rs: a.rs,
        amplitude: a.amplitude,
        ..ScanOptions::default()
    };
    let results = match family_scan(&alphas, &opt, a.mu) {
        Ok(r) => r,
        Err(unger::UngerError::Invalid(m)) => return Err(Error::Invalid(m)),
        Err(e) => {
            println!("{e}");
            return Ok(ExitCode::from(1));
        }
    };
    if a.json {
        println!("{}", to_json(&results)?);
    } else {
        print!("{}", report::family_scan_text(&results, &opt));
    }
    Ok(ExitCode::SUCCESS)
}

fn tension_cmd(a: TensionArgs) -> Result<ExitCode, Error> {
    let alphas = parse_list(&a.alpha, "--alpha")?;
    if let Some(bad) = alphas.iter().find(|x| **x <= 0.0) {
        return Err(Error::Invalid(format!(
            "--alpha {bad}: sheets x = A z^alpha need alpha > 0"
        )));
    }
    if !(a.height.is_finite() && a.height > 0.0 && a.rho_g.is_finite()) {
        return Err(Error::Invalid(
            "--height must be positive and --rho-g finite".into(),
        ));
    }
    let results: Vec<_> = alphas
        .iter()
        .map(|&al| {
            tension_test(
                al,
                a.height,
                a.rho_g,
                &shearfree::tension::DEFAULT_AMPLITUDES,
                19,
            )
        })
        .collect();
    if a.json {
        println!("{}", to_json(&results)?);
    } else {
        print!("{}", report::tension_text(&results));
    }
    Ok(ExitCode::SUCCESS)
}

fn small_theta_cmd(a: SmallThetaArgs) -> Result<ExitCode, Error> {
    use shearfree::small_theta::{
        compare_full, figure_curves, quadratic_mu, small_theta_analysis, SmallThetaOptions,
    };
    if !(a.q.is_finite() && a.q > -1.0) {
        return Err(Error::Invalid(format!(
            "--q {}: needs q > -1 (the exponent is 1/(1+q))",
            a.q
        )));
    }
    if !(a.height.is_finite() && a.height > 0.0) {
        return Err(Error::Invalid(format!(
            "--height {}: must be positive",
            a.height
        )));
    }
    let mu =
        match &a.mu {
            Some(src) => shearfree::expr::Expr::parse(src, &["theta"], &Default::default())
                .map_err(|e| Error::Formula {
                    context: "--mu".into(),
                    source: e,
                })?,
            None => quadratic_mu(a.q)?,
        };
    let opt = SmallThetaOptions {
        height: a.height,
        ..SmallThetaOptions::new(a.q)
    };
    let rep = small_theta_analysis(&opt);
    let offsets = shearfree::small_theta::FIGURE_OFFSETS;
    let full = compare_full(&opt, &mu, &offsets[1..5]);
    if let Some(path) = &a.svg {
        let curves = figure_curves(a.q, a.height, &offsets);
        let full_pts: Vec<Vec<[f64; 2]>> = full.curves.iter().map(|c| c.full.clone()).collect();
        let svg = shearfree::plot::small_theta_figure_svg(a.q, a.height, &curves, &full_pts)?;
        write_atomic(path, svg.as_bytes())?;
    }
    if a.json {
        let mut v = serde_json::to_value(&rep).map_err(|e| Error::Invalid(e.to_string()))?;
        let mut f = serde_json::to_value(&full).map_err(|e| Error::Invalid(e.to_string()))?;
        shearfree::small_theta::thin_points(&mut v, 100);
        shearfree::small_theta::thin_points(&mut f, 100);
        v["full"] = f;
        println!("{}", to_json(&v)?);
    } else {
        print!("{}", report::small_theta_text(&rep, &full));
    }
    Ok(status(rep.fitted_exponent.is_some()))
}

fn derive_cmd(a: DeriveArgs) -> Result<ExitCode, Error> {
    let scene = shearfree::scene::Scene::load(&a.file)?;
    let rep = shearfree::derivation::run(&scene)?;
    if a.json {
        println!("{}", to_json(&rep)?);
    } else {
        print!("{}", shearfree::derivation::render(&rep, a.latex));
    }
    Ok(status(rep.pass))
}

fn bench_cmd(a: BenchArgs) -> Result<ExitCode, Error> {
    use shearfree::bench::suite::{run_bench, table, BenchConfig};
    if let Some(spec) = &a.worker {
        let job =
            serde_json::from_str(spec).map_err(|e| Error::Invalid(format!("--worker: {e}")))?;
        let out = shearfree::bench::run_job(job, a.reps, a.worker_out.as_deref(), a.sample)?;
        println!(
            "{}",
            serde_json::to_string(&out).map_err(|e| Error::Invalid(e.to_string()))?
        );
        return Ok(ExitCode::SUCCESS);
    }
    let mut cfg = if a.quick {
        BenchConfig::quick()
    } else {
        BenchConfig::full()
    };
    cfg.peers = !a.no_peers;
    let exe = std::env::current_exe()
        .map_err(|e| Error::Invalid(format!("cannot find this binary: {e}")))?;
    let dir = std::env::temp_dir().join(format!("shearfree-bench-{}", std::process::id()));
    let mut log = |m: &str| eprintln!("bench: {m}");
    let result = run_bench(&cfg, &exe, &dir, &mut log);
    let _ = std::fs::remove_dir_all(&dir);
    let mut v = result?;
    let chart = v
        .as_object_mut()
        .and_then(|o| o.remove("chart_svg"))
        .and_then(|c| c.as_str().map(String::from));
    if let (Some(path), Some(svg)) = (&a.svg, chart) {
        write_atomic(path, svg.as_bytes())?;
    }
    if a.json {
        println!("{}", to_json(&v)?);
    } else {
        print!("{}", table(&v));
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    #[test]
    fn tol_default_text_is_the_library_default() {
        assert_eq!(
            super::DEFAULT_TOL_TEXT.parse::<f64>().ok(),
            Some(shearfree::check::DEFAULT_TOL)
        );
    }
}
