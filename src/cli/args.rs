//! The command line's arguments (clap definitions and help texts).

pub use crate::cli::gridout::GridOutputArgs;
use crate::cli::input::DataModel;
use clap::{ArgGroup, Args, Parser, Subcommand};
use shearfree::model::constitutive::{DEFAULT_MU, DEFAULT_NU};
use shearfree::model::geometry::Geometry;
use std::path::PathBuf;

/// `--tol`'s default as the help shows it; the same number as `shearfree::kernel::check::DEFAULT_TOL` (tested below).
pub const DEFAULT_TOL_TEXT: &str = "1e-10";

#[derive(Parser)]
#[command(
    name = "shearfree",
    version,
    about = "Force balance on shear-free sheets in slow, dense granular flow",
    long_about = "Force balance on shear-free sheets (SFS) in slow, dense granular flow, after \
Depken, van Hecke and van Saarloos, Phys. Rev. E 73, 031302 (2006).\n\n\
Exit status: 0 success, 1 a check failed, a point is undefined or no solution exists, 2 bad input."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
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
    /// Fit sampled omega (--data): smoothing chosen, noise, residuals, masked regions.
    Fit(FitArgs),
    /// Which parameters balance the sheets: least-squares fit of the residual over points.
    Balance(Box<BalanceArgs>),
    /// Test eq:stressr and mu(theta), nu(theta) on measured stresses (DEM, experiments).
    Measure(Box<MeasureArgs>),
    /// Fields from DEM particles: LAMMPS/LIGGGHTS dumps averaged onto a grid, with time-block errors.
    CoarseGrain(Box<CoarseGrainArgs>),
    /// The sheets a friction law mu(theta) predicts, by characteristics from the slit.
    Forward(Box<crate::cli::forward::ForwardArgs>),
}

#[derive(Args)]
#[command(after_help = "Examples:\n  \
shearfree measure --data examples/data/synthetic_dem.csv\n  \
shearfree measure --data cell.stat --bins 12 --json\n  \
shearfree measure --data run.csv --stress-sign tension --column s_rz=sxz --csv points.csv\n\n\
The file: as for --data (delimited text with a header, NumPy .npy/.npz, or a MercuryCG .stat \
file) with the coordinates, omega or a velocity (v_phi / v), and the stress tensor in the scene's \
coordinates: axisymmetric s_rr, s_pp, s_zz, s_rz, s_rp, s_zp (p = phi), planar s_xx, s_yy, s_zz, \
s_xz, s_xy, s_yz, on a full grid. The stress is compression-positive unless --stress-sign tension \
(a file whose mean normal stress comes out negative at most nodes is refused: the sign is wrong). \
From a .stat file the stress is NormalStress + TangentialStress + the kinetic stress (MomentumFlux \
- Momentum Momentum/Density), the velocity MomentumY/Density (docs/theory.md).\n\n\
At every node where the sheets' frame is defined the stress is rotated into (e1, e2, e3); the \
departures from eq:stressr are s12/P, s13/P, (s22 - s33)/P with P = s33, and mu = s23/s33, \
nu = s11/s33, each with its standard deviation (the stress noise, estimated by a P-spline of each \
component, and the error of theta, by the delta method). mu and nu are binned in theta; the \
theta-alone test is the chi-square of mu and nu about a straight line in theta within each bin and \
the difference between the upper and lower halves of each bin by height and by sheet (omega), as \
z-scores (above 3: a dependence on more than theta). The balance of the measured stress, \
div(sigma) - F, comes from the P-splines of the six components.\n\n\
Exit status: 0 when measured (the findings are in the output, not the status), 2 for bad input.")]
pub struct MeasureArgs {
    /// Scene: axisymmetric (columns r, z) or planar (x, z).
    #[arg(long, default_value = "axisymmetric", value_parser = parse_geometry)]
    pub geometry: Geometry,
    /// The data file (text, .npy/.npz or MercuryCG .stat).
    #[arg(long, value_name = "FILE")]
    pub data: PathBuf,
    /// Use only the data rows with (h, z) in H0:H1,Z0:Z1 (bounds included; inf/-inf leave a side
    /// open): one zone of a cell with two, or away from a wall.
    #[arg(long, value_name = "H0:H1,Z0:Z1", allow_hyphen_values = true)]
    pub window: Option<String>,
    /// NAME: the column of the level function (default omega, else v_phi or v); KEY=NAME: read the stress column KEY (e.g. s_rz) from the file's column NAME. Repeatable.
    #[arg(long, value_name = "NAME|KEY=NAME")]
    pub column: Vec<String>,
    /// How the file signs its stress: compression (positive in compression, the reference's and MercuryCG's) or tension.
    #[arg(long, value_name = "SIGN", default_value = "compression", value_parser = ["compression", "tension"])]
    pub stress_sign: String,
    /// Number of theta bins.
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub bins: usize,
    /// How the bins divide theta: equal-count (quantiles) or equal-width.
    #[arg(long, value_name = "HOW", default_value = "equal-count", value_parser = ["equal-count", "equal-width"])]
    pub binning: String,
    /// Bin only the nodes with theta in [LO, HI] (radians, in the oriented frame): the bins, the
    /// theta-alone test and --law use them (e.g. one zone of a cell with two, or the small
    /// angles a template is meant for); the SFS departures use every node.
    #[arg(long, value_name = "LO:HI", allow_hyphen_values = true)]
    pub theta_range: Option<String>,
    /// rho g of the body force in the balance check (uniform).
    #[arg(
        long,
        value_name = "RHO_G",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    pub rho_g: f64,
    /// Incline angle of the planar scene: radians (0.3) or degrees (30deg).
    #[arg(long, value_name = "ANGLE", default_value = "0", value_parser = parse_angle, allow_hyphen_values = true)]
    pub incline: f64,
    /// The length over which the nodes' errors are correlated (a smoothing kernel's), in
    /// the data's unit: pi L^2 / (dh dz) nodes count as one independent value in the bins'
    /// errors and the chi-square tests, and omega's NAME_std errors are correlated over it.
    /// Default: the file's `# correlation_length:` line (coarse-grain writes it), else 0
    /// (independent nodes).
    #[arg(long, value_name = "L", allow_hyphen_values = true)]
    pub correlation_length: Option<f64>,
    /// How omega is modelled to find the sheets: spline (a P-spline over the grid, masked along
    /// the data's edges) or erfc (Fenistein's erfc profile at each height, Rc(z) and W(z)
    /// smoothed by polynomials: no edge band, so the sheets reach the bottom rows; theta's
    /// errors from the tables; masked where the profile is flat within its noise).
    #[arg(long, value_name = "MODEL", value_enum, default_value_t = DataModel::Spline)]
    pub data_model: DataModel,
    /// Smoothing parameters LH,LZ (or one value for both) instead of choosing them.
    #[arg(long, value_name = "LH,LZ", allow_hyphen_values = true)]
    pub smoothing: Option<String>,
    /// Spline segments NH,NZ (default: one per two grid lines, at most 40; scattered points: about one per two points of a square grid holding as many, at most 20 each, 625 coefficients in all).
    #[arg(long, value_name = "NH,NZ")]
    pub segments: Option<String>,
    /// How the smoothing is chosen: gcv or reml.
    #[arg(long, value_name = "NAME", default_value = "gcv")]
    pub criterion: String,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write every node (frame, SFS stress, departures, mu, nu with std, balance) to FILE as CSV.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Fit a law template in theta to the binned mu (weighted least squares, AD Jacobian), e.g. 'mu0*(1 - q*theta^2/2)'; its free names come from --free.
    #[arg(long, value_name = "FORMULA", requires = "free")]
    pub law: Option<String>,
    /// A free parameter of --law with its start, NAME=START (repeatable).
    #[arg(
        long = "free",
        value_name = "NAME=START",
        requires = "law",
        allow_hyphen_values = true
    )]
    pub free: Vec<String>,
    /// Write the figure of mu(theta) and nu(theta) per bin with error bars (and the fitted --law) to FILE (SVG).
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// The same figure as PNG to FILE (rasterised from the SVG at 2 pixels per SVG unit).
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
    /// Write a map of a departure from eq:stressr over its standard deviation, with the sheets, to FILE (SVG, or PNG when FILE ends in .png; needs evenly spaced data).
    #[arg(long, value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// Write a map of |div sigma - F| of the measured stress (does the coarse-graining conserve momentum?), with the sheets, to FILE (SVG, or PNG when FILE ends in .png; needs evenly spaced data).
    #[arg(long, value_name = "FILE")]
    pub balance_map: Option<PathBuf>,
    /// Which departure --map shows: s12, s13 or s22-s33 (each over P = s33).
    #[arg(long, value_name = "NAME", default_value = "s13", value_parser = ["s12", "s13", "s22-s33"])]
    pub departure: String,
    /// With --law: also the residual of eq. (18) on the measured sheets for the fitted mu, nu = the weighted mean of the measured nu, and the hydrostatic pressure with this filling height H.
    #[arg(long, value_name = "H", requires = "law")]
    pub height: Option<f64>,
    #[command(flatten)]
    pub grid_out: GridOutputArgs,
}

#[derive(Args)]
#[command(after_help = "Examples:\n  \
shearfree fit --data examples/data/demo_omega.csv\n  \
shearfree fit --data run.csv --column v_phi --svg fit.svg --csv nodes.csv\n\n\
The file: delimited text (comma, tab or whitespace) with a header row; `#` comment lines. Columns \
r,z,omega (axisymmetric) or x,z,omega (planar), or a velocity v_phi / v instead of omega \
(axisymmetric: omega = v_phi/r). The points may form a full rectangular grid (any spacing) or \
be scattered (a grid with holes, a mesh, particle positions; no point twice). \
The fit is a quintic tensor-product P-spline with third-order difference penalties; its two \
smoothing parameters are chosen by GCV (or REML, grids only) unless given. NaN values, or \
nodes no row gives, are missing samples of a grid (weight 0). The frame is masked within three \
spline segments of the data's edge, in gaps of the data (scattered points: fewer than 9 samples \
in the 3 x 3 spline cells around a point, or none in its own; grids: a quarter of those nodes \
missing), and where |grad omega| is within the noise gate (about 4 standard errors, set by the \
fit's degrees of freedom so that pure noise passes nowhere). Error bars are the noise \
propagated through the spline with the smoothing bias, calibrated on known zones \
(docs/data.md).")]
pub struct FitArgs {
    /// Scene: axisymmetric (columns r, z) or planar (x, z).
    #[arg(long, default_value = "axisymmetric", value_parser = parse_geometry)]
    pub geometry: Geometry,
    /// The data file.
    #[arg(long, value_name = "FILE")]
    pub data: PathBuf,
    /// Use only the data rows with (h, z) in H0:H1,Z0:Z1 (bounds included; inf/-inf leave a side
    /// open): one zone of a cell with two, or away from a wall.
    #[arg(long, value_name = "H0:H1,Z0:Z1", allow_hyphen_values = true)]
    pub window: Option<String>,
    /// The length over which the file's per-node errors (its `NAME_std` columns) are
    /// correlated, in the data's unit (a smoothing kernel's; coarse-grain writes it in a
    /// `# correlation_length:` line, the default); 0: independent nodes.
    #[arg(long, value_name = "L", allow_hyphen_values = true)]
    pub correlation_length: Option<f64>,
    /// The column that holds the level function (default: omega, else v_phi or v).
    #[arg(long, value_name = "NAME")]
    pub column: Option<String>,
    /// Smoothing parameters LH,LZ (or one value for both) instead of choosing them.
    #[arg(long, value_name = "LH,LZ", allow_hyphen_values = true)]
    pub smoothing: Option<String>,
    /// Spline segments NH,NZ (default: one per 1.25 grid lines, at most 48 and lines - 6; scattered points: about one per two points of a square grid holding as many, at most 20 each, 625 coefficients in all).
    #[arg(long, value_name = "NH,NZ")]
    pub segments: Option<String>,
    /// Orientation of e3, as for every command: `auto` reverses e1 and e3 (theta + pi, kappa1
    /// and kappa3 with the opposite sign) when cos(theta) < -1/2 at most nodes, with a note on
    /// stderr; `as-given` keeps e3 along grad omega.
    #[arg(long, value_enum, default_value_t = crate::cli::input::OrientationChoice::Auto)]
    pub orientation: crate::cli::input::OrientationChoice,
    /// The model: spline (a P-spline of omega) or erfc (Fenistein's per-height fit: the tables Rc(z), W(z) with errors, their polynomials, and the foliation as an --omega formula).
    #[arg(long, value_name = "MODEL", value_enum, default_value_t = DataModel::Spline)]
    pub data_model: DataModel,
    /// How the smoothing is chosen: gcv or reml.
    #[arg(long, value_name = "NAME", default_value = "gcv")]
    pub criterion: String,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write every node (data, fit, status, theta, kappa1, kappa3 with std) to FILE as CSV.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Write the figure of the fit to FILE (SVG): the fitted field with its sheets labelled by
    /// level beside the standardised residual with the masked nodes; with --data-model erfc,
    /// Rc(z) and W(z) per height with their error bars, the smoothing polynomials and Fenistein's
    /// law.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// The same figure as PNG to FILE (rasterised from the SVG at 2 pixels per SVG unit).
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
    #[command(flatten)]
    pub grid_out: GridOutputArgs,
}

#[derive(Args)]
#[command(
    after_help = "Runs W1 (frame pipeline, 1e6 points), W2 (Cartesian check, 2e5 points) and W3 \
(3000 x 3000 streamed grid summary) for every method, and the JAX and SymPy peers when python3 has \
them (`python3 -m pip install jax sympy scipy numpy`). Takes a few minutes; --quick about a tenth."
)]
pub struct BenchArgs {
    /// Smaller workloads.
    #[arg(long)]
    pub quick: bool,
    /// Print the JSON report.
    #[arg(long)]
    pub json: bool,
    /// Write the speed-against-accuracy chart to FILE.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// The same figure as PNG to FILE (rasterised from the SVG at 2 pixels per SVG unit).
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
    /// Skip the Python peers.
    #[arg(long)]
    pub no_peers: bool,
    /// Interleaved rounds for the one-thread target ratios: each round times the formula path,
    /// compiled AD (as written and with erfc declared), the closed form and the SymPy-C peer
    /// once, in a rotated order, and a ratio is the median of the ratios within the rounds
    /// (default 5; --quick 2; 0 leaves them out).
    #[arg(long, value_name = "N")]
    pub rounds: Option<usize>,
    /// Only the cost of the residual's parameter Jacobian against the residual (one thread,
    /// in process, 1e5 points; --quick 1e4).
    #[arg(long)]
    pub jacobian: bool,
    /// Only the data path: the grid and scattered fits of the demo zone and the frame with its
    /// error bars from the fitted P-spline, one thread, in process (1e5 points; --quick 1e4).
    #[arg(long, conflicts_with = "jacobian")]
    pub data: bool,
    /// A Python with shearfree installed: add the Python frame's overhead against the Rust
    /// batch call and its memory a point (python/bench/frame_overhead.py; needs the
    /// batch_timing example built) under `python` in the report.
    #[arg(long, value_name = "PYTHON")]
    pub python: Option<PathBuf>,
    /// (internal) run one measurement and print its JSON line.
    #[arg(long, hide = true)]
    pub worker: Option<String>,
    /// (internal) where the worker writes its output sample.
    #[arg(long, hide = true)]
    pub worker_out: Option<PathBuf>,
    /// (internal) repetitions.
    #[arg(long, hide = true, default_value_t = 3)]
    pub reps: usize,
    /// (internal) output rows the worker writes.
    #[arg(long, hide = true, default_value_t = 0)]
    pub sample: usize,
}

#[derive(Args)]
#[command(
    after_help = "Example:\n  shearfree derive derivations/couette-constant-mu.toml\n\n\
The files in derivations/ reproduce the results of the reference; docs/derivations.md explains the format."
)]
pub struct DeriveArgs {
    /// The scene file (TOML).
    pub file: PathBuf,
    /// Print the equations in LaTeX.
    #[arg(long)]
    pub latex: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
#[command(
    after_help = "Examples:\n  shearfree small-theta --q 1.5 --svg figure.svg\n  \
shearfree small-theta --q 1 --mu '1 - 0.5*theta^2 + 0.1*theta^4' --json"
)]
pub struct SmallThetaArgs {
    /// q of mu(theta) = mu0 (1 - q theta^2 / 2) (eq:28).
    #[arg(long, value_name = "Q", allow_hyphen_values = true)]
    pub q: f64,
    /// Filling height H.
    #[arg(
        long,
        value_name = "H",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    pub height: f64,
    /// mu(theta) for the full equation eq:full (default: the quadratic law of eq:28 with mu0 = 1).
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    pub mu: Option<String>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the level curves (eq:res and eq:full, one row per point) to FILE as CSV.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Draw the reference's figure (constant-omega lines, log-log inset) to FILE.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// The same figure as PNG to FILE (rasterised from the SVG at 2 pixels per SVG unit).
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
}

pub const FORMULA_HELP: &str =
    "Formulas: + - * / ^ (also written **; right-assoc., binds tighter than unary minus), pi, \
sin cos tan asin acos atan atan2 sinh cosh tanh exp ln log log10 sqrt abs pow erf erfc, min(a, b), \
max(a, b), heaviside(x) (or step(x): 0, 1/2 at 0, 1), if(c, a, b) (a where c > 0, else b; e.g. \
if(r - 1, z, -r)); a step's jump has no derivative (AD sees the branch taken). mu and nu are formulas of theta and the coordinates; H and rho_g (from --height, --rho-g) \
are names in every formula of residual and balance. Angles in radians.";

/// Options shared by `check` and `residual`: the scene, the foliation, the points.
#[derive(Args)]
#[command(group(ArgGroup::new("foliation").required(true).args(["omega", "theta", "family", "data"])))]
#[command(group(ArgGroup::new("where").required(true).multiple(true).args(["at", "grid", "points"])))]
pub struct SceneArgs {
    /// Scene: axisymmetric (coordinates r, z; e2 = e_phi) or planar (x, z; e2 = e_y).
    #[arg(long, default_value = "axisymmetric", value_parser = parse_geometry)]
    pub geometry: Geometry,
    /// Level function omega of the scene coordinates; the sheets are its level sets. An outermost
    /// erfc, erf, tanh, exp, atan or sinh (with constant factors and offsets) does not change them,
    /// so it is differentiated through its argument: the frame stays defined where omega itself
    /// saturates (erfc tails), and where omega overflows the point is undefined as before.
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    pub omega: Option<String>,
    /// Angle field theta (angle of e1 with the z axis) of the scene coordinates.
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    pub theta: Option<String>,
    /// Curve family h = f(z; LABEL) (h = r or x), e.g. 'A + 0.5*z^2'.
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    pub family: Option<String>,
    /// Name of the family's label parameter.
    #[arg(long, value_name = "NAME", default_value = "A")]
    pub label: String,
    /// Samples of omega (or a velocity) on a grid or scattered, as delimited text with a header row:
    /// columns r,z,omega (axisymmetric) or x,z,omega (planar); v_phi or v instead of omega
    /// (axisymmetric: omega = v_phi/r). Smoothed by a P-spline; see `shearfree fit`.
    #[arg(long, value_name = "FILE")]
    pub data: Option<PathBuf>,
    /// Use only the data rows with (h, z) in H0:H1,Z0:Z1 (bounds included; inf/-inf leave a side
    /// open): one zone of a cell with two, or away from a wall.
    #[arg(long, value_name = "H0:H1,Z0:Z1", allow_hyphen_values = true)]
    pub window: Option<String>,
    /// The length over which the file's per-node errors (its `NAME_std` columns) are
    /// correlated, in the data's unit (a smoothing kernel's; coarse-grain writes it in a
    /// `# correlation_length:` line, the default); 0: independent nodes.
    #[arg(long, value_name = "L", allow_hyphen_values = true)]
    pub correlation_length: Option<f64>,
    /// Orientation of e3: `auto` reverses e1 and e3 (theta + pi, i.e. -omega) when
    /// cos(theta) < 0 at most of the points, so that theta follows the reference's convention
    /// (omega decreasing outward, |theta| <= pi/2) and mu(theta) is evaluated where it is meant;
    /// a note on stderr says so. `as-given` keeps e3 along grad omega.
    #[arg(long, value_enum, default_value_t = crate::cli::input::OrientationChoice::Auto)]
    pub orientation: crate::cli::input::OrientationChoice,
    /// With --data: the column that holds the level function.
    #[arg(long, value_name = "NAME", requires = "data")]
    pub column: Option<String>,
    /// With --data: smoothing parameters LH,LZ (or one value for both) instead of choosing them by GCV.
    #[arg(
        long,
        value_name = "LH,LZ",
        requires = "data",
        allow_hyphen_values = true
    )]
    pub smoothing: Option<String>,
    /// With --data: spline segments NH,NZ (default: one per two grid lines, at most 40; scattered points: about one per two points of a square grid holding as many, at most 20 each, 625 coefficients in all).
    #[arg(long, value_name = "NH,NZ", requires = "data")]
    pub segments: Option<String>,
    /// With --data: the model of the samples: spline (a P-spline of omega, with error bars) or erfc (Fenistein's per-height fit of 1/2 erfc((r - Rc(z))/W(z)), Rc and W smoothed by polynomials: an analytic foliation, without error bars).
    #[arg(long, value_name = "MODEL", value_enum, default_value_t = DataModel::Spline, requires = "data")]
    pub data_model: DataModel,
    /// A named parameter for the formulas (repeatable).
    #[arg(long = "param", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub params: Vec<String>,
    /// A point in scene coordinates (repeatable); negative values work: --at -0.2,0.15.
    #[arg(long, value_name = "A,B", allow_hyphen_values = true)]
    pub at: Vec<String>,
    /// A grid A0:A1:N,B0:B1:M (N values of the first coordinate, M of z; z runs fastest).
    /// `Nlog` spaces an axis evenly in the logarithm: 0.8:1.1:31,1e-4:0.5:25log.
    #[arg(long, value_name = "A0:A1:N,B0:B1:M", allow_hyphen_values = true)]
    pub grid: Option<String>,
    /// Points from a file: delimited text with a header row (or .npy/.npz), the columns r,z
    /// (axisymmetric) or x,z (planar); other columns are ignored. Evaluated after --at, before --grid.
    #[arg(long, value_name = "FILE")]
    pub points: Option<PathBuf>,
}

#[derive(Args)]
#[command(after_help = format!("Examples:\n  \
shearfree check --omega '0.5*erfc((r-1+z^2.5)/0.08)' --at 0.95,0.3\n  \
shearfree check --geometry planar --theta '0.3*x - 0.2*z' --grid -0.5:0.5:5,0.1:0.5:3 --json\n  \
shearfree check --family 'A + 0.5*z^2' --label A --at 1.1,0.2\n\n\
Default stress fields (h = r or x): P' = 1.3 + 0.2*h - 0.4*z^2, P = 1 + 0.5*z - 0.3*h*z + 0.2*h^2, \
tau = 0.4 - 0.1*h + 0.25*z*h.\n{FORMULA_HELP}"))]
pub struct CheckArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Stress P' (normal stress along e1) as a formula of the coordinates.
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    pub pp: Option<String>,
    /// Stress P (normal stress along e2 and e3).
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    pub p: Option<String>,
    /// Shear stress tau between the sheets.
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true)]
    pub tau: Option<String>,
    /// Relative tolerance of the agreement.
    #[arg(long, value_name = "REL", default_value = DEFAULT_TOL_TEXT, allow_hyphen_values = true)]
    pub tol: f64,
    /// Also write the per-point table as CSV to FILE (with `#` lines saying what produced it).
    #[arg(long, value_name = "FILE", conflicts_with = "summary")]
    pub csv: Option<PathBuf>,
    #[command(flatten)]
    pub grid_out: GridOutputArgs,
    /// Only the summary and verdict over a --grid, streamed line by line in constant memory
    /// (no per-point output; up to 1e10 points).
    #[arg(long, requires = "grid", conflicts_with_all = ["at", "points", "netcdf", "vtk"])]
    pub summary: bool,
    /// No progress bar on stderr (shown only on a terminal, for --summary).
    #[arg(long)]
    pub quiet: bool,
    /// Print one JSON object instead of the report.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
#[command(group(ArgGroup::new("figure").multiple(true).args(["svg", "png"])))]
#[command(after_help = format!("Examples:\n  \
shearfree residual --omega '0.5*erfc((r-1+z^2.5)/0.08)' --grid 0.8:1.1:31,0.05:0.55:26 --svg map.svg\n  \
shearfree residual --family 'A + 0.3*z^0.4' --mu '0.5*(1 - 0.75*theta^2)' --at 0.2,0.1 --json\n  \
shearfree residual --geometry planar --omega z --incline 0.3 --mu 'tan(0.3)' --at 0,0.2\n\n\
R = div(sigma) - F along (e1, e2, e3), div(sigma) from eq. (18) with tau = mu(theta) P, P' = nu(theta) P.\n{FORMULA_HELP}"))]
pub struct ResidualArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub constitutive: LawArgs,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Also write the table as CSV to FILE (with `#` lines saying what produced it).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Also draw a residual map with the sheets on top to FILE (needs --grid).
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// The same figure as PNG to FILE (rasterised from the SVG at 2 pixels per SVG unit).
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
    /// What the --svg / --png map shows: `norm` (log10 |R|) or the signed component `r1`, `r2`, `r3`
    /// on a diverging scale (with nu = 1 and hydrostatic P only R2 is non-zero).
    #[arg(long, value_enum, default_value_t = crate::cli::commands::MapShows::Norm, requires = "figure")]
    pub map: crate::cli::commands::MapShows,
    #[command(flatten)]
    pub grid_out: GridOutputArgs,
    /// Only the summary (max, RMS, worst point) of a --grid, streamed line by line in constant
    /// memory, with no per-point output; takes grids of up to 1e10 points.
    #[arg(long, requires = "grid", conflicts_with_all = ["csv", "svg", "netcdf", "vtk", "at", "points"])]
    pub summary: bool,
    /// No progress bar on stderr (it is shown only on a terminal, for --summary).
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Args)]
#[command(after_help = format!("Examples:\n  \
shearfree balance --geometry planar --theta '-x/(2.5*(1 - z)*ln(1 - z))' --mu '0.4*(1 - q*theta^2/2)' \
--height 1 --free q=0 --grid -0.01:0.01:9,0.2:0.62:7\n  \
shearfree balance --geometry planar --omega z --incline 0.3 --mu m --free m=0.1 --at 0,0.2 --at 0.3,0.4\n  \
shearfree balance --omega '0.5*erfc((r - 1 + z^2.5)/(0.08*((z + 0.02)/0.6)^0.4))' --mu m --free m=0.4 \
--bound m=0.1:1 --grid 0.8:1.1:11,0.05:0.45:9\n  \
shearfree balance --geometry planar --theta '-x/(2.5*(1 - z)*ln(1 - z))' --height 1 \
--grid -0.01:0.01:9,0.2:0.62:7 --compare --law constant:m --law 'quadratic:m*(1 - q*theta^2/2)' \
--free m=0.4 --free q=1 --bound m=0.1:1\n\n\
Minimises sum over points and components c of w_c R_c^2, R = div(sigma) - F from eq. (18), by \
Levenberg-Marquardt with the Jacobian dR/dp from automatic differentiation. A free name is a \
variable of every formula (foliation, mu, nu, pressure or P', P, tau); --param fixes the others. \
Standard errors: Gauss-Newton covariance scaled by the residual variance of the components that \
depend on the parameters. Exit status: 0 converged, 1 not converged or a parameter combination \
undetermined (the reason is printed), 2 bad input.\n{FORMULA_HELP}"))]
#[command(group(ArgGroup::new("stressfields").multiple(true).args(["pp", "p", "tau"])))]
pub struct BalanceArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// A free parameter and where the fit starts (repeatable; at most 8).
    #[arg(long = "free", value_name = "NAME=START", allow_hyphen_values = true)]
    pub free: Vec<String>,
    /// Bounds of a free parameter (repeatable); `inf` or an empty side for none: q=0:, m=0.1:1.
    #[arg(long = "bound", value_name = "NAME=LO:HI", allow_hyphen_values = true)]
    pub bounds: Vec<String>,
    #[command(flatten)]
    pub constitutive: LawArgs,
    /// Instead of a law: the stress fields P', P, tau as formulas (all three).
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true, requires_all = ["p", "tau"], conflicts_with_all = ["compare"])]
    pub pp: Option<String>,
    /// Stress P (with --pp and --tau).
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true, requires_all = ["pp", "tau"])]
    pub p: Option<String>,
    /// Shear stress tau (with --pp and --p).
    #[arg(long, value_name = "EXPR", allow_hyphen_values = true, requires_all = ["pp", "p"])]
    pub tau: Option<String>,
    /// Weights of the components R1, R2, R3.
    #[arg(long, value_name = "W1,W2,W3", default_value = "1,1,1")]
    pub weights: String,
    /// What is minimised: `absolute` (R = div sigma - F, a force density) or `stress` (R1/P',
    /// R2/tau, R3/P: the balance relative to the stress each component balances; an overall
    /// factor of mu then drops out and is reported undetermined).
    #[arg(long, value_name = "absolute|stress", default_value = "absolute", value_parser = crate::cli::balance::parse_scale)]
    pub scale: shearfree::studies::balance::ResidualScale,
    /// Relative tolerance of the objective and of the parameters.
    #[arg(long, value_name = "REL", default_value_t = 1e-12)]
    pub tol: f64,
    /// Most residual evaluations.
    #[arg(long = "max-evaluations", value_name = "N", default_value_t = 400)]
    pub max_evaluations: usize,
    /// Fit every --law on the same sheets and points and rank them (AIC, BIC, residual RMS).
    #[arg(long, requires = "law")]
    pub compare: bool,
    /// With --compare: a law template NAME:FORMULA for mu(theta) (repeatable); each uses the
    /// --free names it contains.
    #[arg(
        long = "law",
        value_name = "NAME:FORMULA",
        allow_hyphen_values = true,
        requires = "compare"
    )]
    pub law: Vec<String>,
    /// Print one JSON object instead of the report.
    #[arg(long)]
    pub json: bool,
    /// Also write the residual at the fitted values, per point, as CSV to FILE.
    #[arg(long, value_name = "FILE", conflicts_with = "compare")]
    pub csv: Option<PathBuf>,
    /// With --data: refit N resampled data sets (the fitted field plus noise of the estimated
    /// size, the spline and the balance fitted anew) and report the parameters' spread, a check of
    /// their standard errors (progress on a terminal).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 0,
        requires = "data",
        conflicts_with = "compare"
    )]
    pub bootstrap: usize,
    /// The seed of --bootstrap's noise.
    #[arg(long, value_name = "SEED", default_value_t = 1, requires = "bootstrap")]
    pub seed: u64,
    /// With --data: the parameters' noise errors from N refits over draws of the data's noise
    /// added to the fitted sheets (smoothing held); 0 propagates the noise linearly instead.
    /// A resolution part (refits on one and two spline segments fewer) is added either way.
    #[arg(long, value_name = "N", default_value_t = shearfree::studies::balance::refits::DEFAULT_NOISE_DRAWS)]
    pub noise_draws: usize,
    #[command(flatten)]
    pub grid_out: GridOutputArgs,
}

/// H of formula scenes when --height is not given (the demo scene's).
pub use shearfree::app::DEFAULT_HEIGHT;

/// The constitutive law and the body force, shared by `residual` and `balance`.
#[derive(Args)]
pub struct LawArgs {
    /// Effective friction mu(theta) = tau/P, a formula in theta (and the coordinates).
    #[arg(long, value_name = "EXPR", default_value = DEFAULT_MU, allow_hyphen_values = true)]
    pub mu: String,
    /// Normal-stress ratio nu(theta) = P'/P, a formula in theta (and the coordinates).
    #[arg(long, value_name = "EXPR", default_value = DEFAULT_NU, allow_hyphen_values = true)]
    pub nu: String,
    /// Pressure: `hydrostatic` (P = rho g (H - z)) or a formula of the coordinates.
    #[arg(
        long,
        value_name = "hydrostatic|EXPR",
        default_value = "hydrostatic",
        allow_hyphen_values = true
    )]
    pub pressure: String,
    /// Filling height H (free surface at z = H), in the unit of the coordinates. Default: with
    /// --data the top of the data (z max, with a note), else 0.6 (the demo scene's).
    #[arg(long, value_name = "H", allow_hyphen_values = true)]
    pub height: Option<f64>,
    /// rho g (the body force is F = -rho g e_z).
    #[arg(
        long = "rho-g",
        value_name = "G",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    pub rho_g: f64,
    /// Planar scene only: incline angle beta in radians, or in degrees as `30deg`; |beta| < pi/2.
    /// Gravity tilts along e2, F = -rho g (cos(beta) e_z + sin(beta) e2), P = rho g cos(beta) (H - z).
    #[arg(
        long,
        value_name = "BETA",
        default_value = "0",
        value_parser = parse_angle,
        allow_hyphen_values = true
    )]
    pub incline: f64,
}

impl LawArgs {
    /// H: --height, or [`DEFAULT_HEIGHT`] where it was not given and not
    /// resolved from the data (`cli::input::resolve_height`).
    pub fn height(&self) -> f64 {
        self.height.unwrap_or(DEFAULT_HEIGHT)
    }
}

#[derive(Args)]
#[command(group(ArgGroup::new("heights").required(true).args(["height", "sweep", "transition"])))]
pub struct UngerArgs {
    /// Filling height H.
    #[arg(long, value_name = "H", allow_hyphen_values = true)]
    pub height: Option<f64>,
    /// Slit radius Rs.
    #[arg(
        long,
        value_name = "RS",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    pub rs: f64,
    /// Sweep H from H0 to H1 in N steps; prints R_c/Rs against H/Rs next to Fenistein's law.
    #[arg(long, value_name = "H0:H1:N", allow_hyphen_values = true)]
    pub sweep: Option<String>,
    /// Integrator tolerance (relative and absolute).
    #[arg(
        long,
        value_name = "TOL",
        default_value_t = 1e-11,
        allow_hyphen_values = true
    )]
    pub tol: f64,
    /// Annular cell: the inner wall's radius R_i (0 < R_i < Rs). The dome is then impossible;
    /// a surface may instead touch the inner wall and run up along it (wall friction = mu).
    #[arg(
        long = "inner-radius",
        value_name = "RI",
        allow_hyphen_values = true,
        conflicts_with = "transition"
    )]
    pub inner_radius: Option<f64>,
    /// Annular cell: the outer wall's radius R_o (> Rs); surfaces must stay inside it.
    #[arg(
        long = "outer-radius",
        value_name = "RO",
        allow_hyphen_values = true,
        conflicts_with = "transition"
    )]
    pub outer_radius: Option<f64>,
    /// Which branch: `auto` solves the open band and the dome and selects the one of least
    /// torque (eq:26); `open` and `dome` solve that branch alone.
    #[arg(long, value_enum, default_value_t = crate::cli::unger::BranchChoice::Auto)]
    pub branch: crate::cli::unger::BranchChoice,
    /// With --sweep: also write the table as CSV to FILE.
    #[arg(long, value_name = "FILE", requires = "sweep")]
    pub csv: Option<PathBuf>,
    /// With --sweep: draw R_c/Rs and the dome's apex against H/Rs, with Fenistein's law and
    /// the transition, to FILE (SVG).
    #[arg(long, value_name = "FILE", requires = "sweep")]
    pub svg: Option<PathBuf>,
    /// The same figure as PNG to FILE (rasterised from the SVG at 2 pixels per SVG unit).
    #[arg(long, value_name = "FILE", requires = "sweep")]
    pub png: Option<PathBuf>,
    /// Find the height where the open band and the dome have equal torque, and the open
    /// band's existence limit.
    #[arg(long, conflicts_with_all = ["height", "sweep"])]
    pub transition: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct FamilyScanArgs {
    /// Filling height H.
    #[arg(
        long,
        value_name = "H",
        default_value_t = 0.6,
        allow_hyphen_values = true
    )]
    pub height: f64,
    /// Slit radius Rs.
    #[arg(
        long,
        value_name = "RS",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    pub rs: f64,
    /// Comma-separated exponents alpha of the family r0(z) + A z^alpha.
    #[arg(
        long,
        value_name = "LIST",
        default_value = "0,0.2,0.3,0.4,0.5,1",
        allow_hyphen_values = true
    )]
    pub alpha: String,
    /// Constant effective friction mu.
    #[arg(
        long,
        value_name = "MU",
        default_value_t = 0.4,
        allow_hyphen_values = true
    )]
    pub mu: f64,
    /// Amplitude A of the first level curve (default: slope perturbation 1e-3 at the fit range's bottom).
    #[arg(long, value_name = "A", allow_hyphen_values = true)]
    pub amplitude: Option<f64>,
    /// Also write the table as CSV to FILE (with `#` lines saying what produced it).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct TensionArgs {
    /// Comma-separated exponents alpha of the sheets x = A z^alpha.
    #[arg(
        long,
        value_name = "LIST",
        default_value = "0.3,0.5,0.8,1.5,2",
        allow_hyphen_values = true
    )]
    pub alpha: String,
    /// Filling height H.
    #[arg(
        long,
        value_name = "H",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    pub height: f64,
    /// rho g.
    #[arg(
        long = "rho-g",
        value_name = "G",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    pub rho_g: f64,
    /// Also write the table as CSV to FILE (with `#` lines saying what produced it).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// An angle: radians (`0.3`, `0.3rad`) or degrees (`30deg`)
/// ([`shearfree::app::parse_angle`]).
pub fn parse_angle(s: &str) -> Result<f64, String> {
    shearfree::app::parse_angle(s).map_err(|e| e.to_string())
}

pub fn parse_geometry(s: &str) -> Result<Geometry, String> {
    s.parse()
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn tol_default_text_is_the_library_default() {
        assert_eq!(
            DEFAULT_TOL_TEXT.parse::<f64>().ok(),
            Some(shearfree::kernel::check::DEFAULT_TOL)
        );
    }
}

#[derive(Args)]
#[command(after_help = "Examples:\n  \
shearfree coarse-grain run/dump.*.lammpstrj --geometry planar --grid -20:20:41,0:16:17 --width 1.5 --csv fields.csv\n  \
shearfree coarse-grain dumps/*.gz --geometry axisymmetric --axis 0,0 --grid 0:40:41,0:20:21 --kernel bins --csv fields.csv --json\n\n\
Reads LAMMPS or LIGGGHTS text dumps (dump custom; plain or gzipped; one or more snapshots a file) with the \
columns x y z (or xu, xs), vx vy vz, mass, diameter (or radius) and optionally a six-component per-atom \
stress compute c_NAME[1..6] (compute stress/atom ... virial: LAMMPS' sign, stress times volume, without \
the kinetic part; the kinetic part is added here from the velocity fluctuations). Writes phi, rho, the \
velocity, the stress (compression-positive), count, strain_rate and inertial_number at each node, each \
with a NAME_std column: the standard error from time blocks (the block length is chosen by a blocking \
analysis and reported). Units are the dump's. The CSV is read by fit, check, residual, balance and \
measure (--data).")]
pub struct CoarseGrainArgs {
    /// The dump files (any order: they are sorted by their first timestep).
    #[arg(required = true, value_name = "FILES")]
    pub files: Vec<PathBuf>,
    /// Scene: planar (nodes x, z; averaged over y, the flow direction) or axisymmetric (nodes r, z about --axis).
    #[arg(long, value_parser = parse_geometry)]
    pub geometry: Geometry,
    /// The nodes A0:A1:N,Z0:Z1:M (r or x, then z), in the dump's length unit.
    #[arg(long, value_name = "A0:A1:N,Z0:Z1:M", allow_hyphen_values = true)]
    pub grid: String,
    /// The kernel: lucy (cutoff radius --width), gaussian (standard deviation --width, cut at 3) or bins (the bin of the grain's centre).
    #[arg(long, value_enum, default_value = "lucy")]
    pub kernel: shearfree::particles::Kernel,
    /// The kernel's width (lucy: cutoff radius, gaussian: standard deviation), in the dump's length unit.
    #[arg(long, value_name = "W", allow_hyphen_values = true)]
    pub width: Option<f64>,
    /// The axis X0,Y0 (parallel to z) of the axisymmetric scene.
    #[arg(
        long,
        value_name = "X0,Y0",
        default_value = "0,0",
        allow_hyphen_values = true
    )]
    pub axis: String,
    /// QUANTITY=COLUMN: read QUANTITY (x, y, z, vx, vy, vz, mass, diameter, radius, or stress for the prefix of six columns PREFIX[1..6]) from the dump's COLUMN. Repeatable.
    #[arg(long, value_name = "QUANTITY=COLUMN")]
    pub map: Vec<String>,
    /// Write the fields (one row a node) as CSV.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Write the fields as a NumPy .npz archive (numpy.load): x or r and z (1-D), each field and
    /// NAME_std as arrays of shape (nh, nz).
    #[arg(long, value_name = "FILE")]
    pub npz: Option<PathBuf>,
    #[command(flatten)]
    pub grid_out: GridOutputArgs,
    /// Print one JSON object (the summary) instead of the text.
    #[arg(long)]
    pub json: bool,
}
