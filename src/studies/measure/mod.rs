//! Testing the reference's two assumptions on measured stresses (DEM
//! coarse-grained fields, experiments): that in the SFS basis the stress has
//! the form of `eq:stressr`, sigma = P' e1e1 + P (e2e2 + e3e3) + tau (e2e3 +
//! e3e2), and that mu = tau/P and nu = P'/P depend on the sheet angle theta
//! alone (`eq:23`).
//!
//! The sheets come from the velocity samples (the P-spline of
//! `model::sampled`, with its error bars); the stress is read at the same
//! grid nodes, in the scene's coordinates, compression-positive. At every
//! node where the frame is defined the stress is rotated into (e1, e2, e3);
//! the departures from `eq:stressr` are s12/P, s13/P and (s22 - s33)/P with
//! P = s33, and mu = s23/s33, nu = s11/s33. Their standard deviations
//! propagate the noise of each stress component (estimated by a P-spline
//! fit of that component, as for omega) and the standard deviation of theta
//! (delta method, the derivatives by AD: one dual variable for theta and one
//! per stress component).
//!
//! The force balance of the measured stress itself, div(sigma) - F, comes
//! from the P-splines of the six components (their derivatives by AD), in
//! the scene's coordinates: axisymmetric, with fields independent of phi,
//! (div sigma)_r = d_r s_rr + d_z s_rz + (s_rr - s_pp)/r,
//! (div sigma)_phi = d_r s_rp + d_z s_zp + 2 s_rp/r,
//! (div sigma)_z = d_r s_rz + d_z s_zz + s_rz/r; planar, the same without
//! the hoop terms. F = (0, -rho g sin(beta), -rho g cos(beta)), the
//! library's body force.

use crate::ad::DualF64;
use crate::error::{Error, Result, Undefined};
use crate::kernel::outcome::{AtPoint, Outcome};
use crate::model::constitutive::BodyForce;
use crate::model::foliation::{Foliation, FoliationSpec, Oriented};
use crate::model::geometry::Geometry;
use crate::model::sampled::SampledField;
use crate::model::table::{GridSamples, Table};
use crate::numerics::pspline::PSplineOptions;
use crate::quantity::Quantity;
use num_dual::DualSVec64;

pub use crate::studies::theta_bins::Binning;
use crate::studies::theta_bins::{bins_of, in_theta_range};

mod read;
mod sheets;
mod synthetic;
mod tally;

pub use read::*;
pub use sheets::{ErfcModel, SheetModel, ERFC_TAIL_GATE, PLATEAU_U};
pub use synthetic::*;

pub use crate::model::stat::stress_columns;

/// How the file's stress is signed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum StressSign {
    /// Compression positive (the reference's convention, MercuryCG's).
    Compression,
    /// Tension positive (most DEM codes' contact sums, continuum mechanics).
    Tension,
}

/// Options of [`measure`].
#[derive(Clone, Debug)]
pub struct MeasureOptions {
    /// Number of theta bins.
    pub bins: usize,
    /// How the bins are chosen.
    pub binning: Binning,
    /// The body force of the balance check.
    pub body: BodyForce,
    /// Smoothing of the velocity and stress fields.
    pub spline: PSplineOptions,
    /// Only the nodes with theta in [lo, hi] (radians) enter the bins, the
    /// theta-alone test and a law fit to the bins (`None`: every defined
    /// node): one shear zone of a cell with two, or the angles a law is
    /// meant for.
    pub theta_range: Option<[f64; 2]>,
    /// Grid nodes per independent value of the stress errors (1: the
    /// nodes' errors are independent). A kernel-smoothed field (e.g.
    /// `coarse-grain`'s, correlation length L on spacing dh, dz) has about
    /// pi L^2 / (dh dz): the bins' standard errors, the chi-square tests of
    /// the theta-alone test and the departures' standard errors count that
    /// many nodes as one.
    pub correlated_nodes: f64,
    /// How omega is modelled to find the sheets.
    pub sheets: SheetModel,
}

impl Default for MeasureOptions {
    fn default() -> Self {
        MeasureOptions {
            bins: 10,
            binning: Binning::EqualCount,
            body: BodyForce {
                rho_g: 1.0,
                incline: 0.0,
            },
            spline: PSplineOptions::default(),
            theta_range: None,
            correlated_nodes: 1.0,
            sheets: SheetModel::Spline,
        }
    }
}

/// The measured fields on one grid: omega (or the velocity it came from)
/// and the six stress components, compression-positive, in the order of
/// [`stress_columns`].
#[derive(Clone, Debug)]
pub struct MeasuredFields {
    /// The samples of omega.
    pub omega: GridSamples,
    /// The stress components on the same grid, `stress[c].omega[k]` is
    /// component c at node k.
    pub stress: [GridSamples; 6],
    /// Per-node standard deviations of the stress components, from the
    /// file's `NAME_std` columns when it has them for all six (e.g.
    /// `coarse-grain`'s time-block errors); else None and the noise is
    /// estimated from the fields.
    pub stress_std: Option<[Vec<f64>; 6]>,
    /// Per-node errors of omega (the file's `NAME_std` column of the level
    /// function, e.g. `v_y_std`), which theta's error bars are then
    /// propagated from ([`SampledField::fit_with_errors`]).
    pub omega_std: Option<crate::model::table::NodeErrors>,
}

/// The stress at a node of the sheets' frame, with its error bars.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct MeasuredPoint {
    /// Sheet angle and its standard deviation.
    pub theta: f64,
    /// Standard deviation of theta (from the velocity's noise).
    pub theta_std: f64,
    /// Its noise part (without the smoothing bias).
    pub theta_noise_std: f64,
    /// z (copied for binning by height).
    pub z: f64,
    /// The fitted omega here (which sheet).
    pub omega: f64,
    /// The stress in the SFS basis, s_ab = e_a . sigma . e_b.
    pub sfs: [[f64; 3]; 3],
    /// P = s33.
    pub p: f64,
    /// [s12/P, s13/P, (s22 - s33)/P]: the departures from `eq:stressr`.
    pub departures: [f64; 3],
    /// Their standard deviations.
    pub departures_std: [f64; 3],
    /// mu = s23/s33.
    pub mu: f64,
    /// Standard deviation of mu.
    pub mu_std: f64,
    /// The part of mu_std that comes from theta (correlated between
    /// neighbouring points; the rest is independent noise).
    pub mu_std_theta: f64,
    /// nu = s11/s33.
    pub nu: f64,
    /// Standard deviation of nu.
    pub nu_std: f64,
    /// The part of nu_std that comes from theta.
    pub nu_std_theta: f64,
}

/// One theta bin of mu and nu.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Bin {
    /// Mean theta of the bin's points.
    pub theta: f64,
    /// The bin's edges.
    pub theta_range: [f64; 2],
    /// Points in the bin.
    pub count: usize,
    /// Mean mu.
    pub mu: f64,
    /// Its standard error: the independent noise averaged down, the theta
    /// part taken as fully correlated within the bin.
    pub mu_std: f64,
    /// Mean nu.
    pub nu: f64,
    /// Its standard error.
    pub nu_std: f64,
    /// chi-square per degree of freedom of mu about a straight line in
    /// theta within the bin (1 when the scatter is the measurement noise).
    pub mu_chi2_per_dof: f64,
    /// The same for nu.
    pub nu_chi2_per_dof: f64,
    /// Mean of mu minus the line, upper half of the bin's z minus lower,
    /// over its standard error: a dependence on height at fixed theta.
    pub mu_split_z: f64,
    /// The same split by omega (inner sheets against outer ones).
    pub mu_split_sheet: f64,
}

/// Statistics of one departure from `eq:stressr` over the defined points.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Departure {
    /// Inverse-variance weighted mean.
    pub mean: f64,
    /// Its standard error.
    pub mean_std: f64,
    /// Root mean square over the points.
    pub rms: f64,
    /// Root mean square of the points' standard deviations: the noise
    /// level that `rms` is to be compared with.
    pub rms_noise: f64,
    /// Largest |value|.
    pub max: f64,
    /// chi-square per degree of freedom against 0 (about 1: at the noise).
    pub chi2_per_dof: f64,
}

/// The test of "mu and nu depend on theta alone" over all bins.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ThetaAlone {
    /// Total chi-square per degree of freedom of mu about the in-bin
    /// quadratics in theta.
    pub mu_chi2_per_dof: f64,
    /// Degrees of freedom.
    pub dof: usize,
    /// Its z-score (Wilson-Hilferty): above 3, more scatter than noise.
    pub mu_chi2_z: f64,
    /// The bins' height splits combined (Stouffer): a trend with z at
    /// fixed theta.
    pub mu_split_z: f64,
    /// The bins' sheet splits combined.
    pub mu_split_sheet: f64,
    /// The same chi-square for nu.
    pub nu_chi2_per_dof: f64,
    /// Its z-score.
    pub nu_chi2_z: f64,
    /// On data whose noise is below [`RESOLUTION`] (most points' std of mu
    /// at the floor): the rms of mu about the in-bin quadratics, to which
    /// mu depends on theta alone. `None` on noisy data.
    pub exact_to: Option<f64>,
    /// Binned nodes with |theta| > pi/2 (cos theta < 0) in the oriented
    /// frame: where they are more than [`MIXED_FRACTION`] of the binned
    /// nodes but not most of them, the bins mix the sheets of two zones (a
    /// periodic cell's second zone, or a zone cut by the data's edge), and
    /// the test is not passed; `--theta-range` keeps one zone.
    pub beyond_vertical: usize,
    /// Whether they mix two zones (see `beyond_vertical`).
    pub mixed_zones: bool,
    /// True when at least one bin was tested and none of the z-scores
    /// exceeds 3 (a NaN counts as exceeding): the data do not show a
    /// dependence on anything but theta.
    pub consistent: bool,
}

/// The force balance of the measured stress.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct MeasuredBalance {
    /// Points where it was evaluated.
    pub points: usize,
    /// RMS of |div sigma - F|.
    pub rms: f64,
    /// Largest |div sigma - F|.
    pub max: f64,
    /// RMS of |div sigma - F| / (rho g).
    pub rms_relative: Option<f64>,
}

/// Everything [`measure`] finds.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct MeasureReport {
    /// The scene.
    pub geometry: Geometry,
    /// Per node: the values, or why the frame is undefined there.
    pub points: Vec<AtPoint<MeasuredPoint>>,
    /// div(sigma) - F per node in the scene's coordinates (h, 2, z), where
    /// the stress fit is trusted.
    pub balance_points: Vec<Option<[f64; 3]>>,
    /// How the bins were chosen.
    pub binning: Binning,
    /// mu and nu per theta bin.
    pub bins: Vec<Bin>,
    /// s12/P, s13/P, (s22 - s33)/P.
    pub sfs_form: [Departure; 3],
    /// The theta-alone test.
    pub theta_alone: ThetaAlone,
    /// The balance of the measured stress.
    pub balance: MeasuredBalance,
    /// Noise of each stress component (P-spline estimate).
    pub stress_noise: [f64; 6],
    /// Whether the stress errors are the file's per-node `NAME_std`
    /// columns (else `stress_noise`, estimated, at every node).
    pub stress_errors_given: bool,
    /// [`MeasureOptions::correlated_nodes`] as used.
    pub correlated_nodes: f64,
    /// Noise of omega.
    pub omega_noise: f64,
    /// When theta's errors are propagated from the file's per-node errors
    /// of omega: their rms and the correlation length taken (0:
    /// independent); else `null`.
    pub omega_given_noise: Option<[f64; 2]>,
    /// Points where the frame and the stress are defined.
    pub defined: usize,
    /// Whether e1, e3 were reversed (the reference's orientation).
    pub reversed: bool,
    /// The theta range of the bins ([`MeasureOptions::theta_range`]).
    pub theta_range: Option<[f64; 2]>,
    /// The sheets fitted to the velocity, oriented (for residuals of a law
    /// on the same foliation).
    #[cfg_attr(feature = "serde", serde(skip))]
    pub foliation: Oriented<FoliationSpec>,
    /// How omega was modelled to find the sheets.
    pub sheets: SheetModel,
    /// The erfc model, when the sheets are its ([`SheetModel::Erfc`]).
    pub erfc: Option<ErfcModel>,
}

/// s_ab = e_a . S . e_b for the SFS frame of angle theta, with S in the
/// local basis (e_h, e_2, e_z) given by [hh, 22, zz, hz, h2, z2]; generic so
/// that AD gives the sensitivities to theta and to every component.
pub fn rotate<D: DualF64>(theta: D, s: [D; 6]) -> [[D; 3]; 3] {
    let m = [[s[0], s[4], s[3]], [s[4], s[1], s[5]], [s[3], s[5], s[2]]];
    let e = crate::kernel::frame::sfs_frame_field(theta);
    let mut out = [[D::from(0.0); 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            let mut acc = D::from(0.0);
            for i in 0..3 {
                for j in 0..3 {
                    acc += e[a][i] * m[i][j] * e[b][j];
                }
            }
            out[a][b] = acc;
        }
    }
    out
}

type D7 = DualSVec64<7>;

/// The fraction of binned nodes at |theta| > pi/2 above which the bins
/// mix two zones ([`ThetaAlone::beyond_vertical`]).
pub const MIXED_FRACTION: f64 = 0.01;

/// Whether `beyond` of `n` binned nodes at |theta| > pi/2 mix two zones.
pub fn mixes_zones(beyond: usize, n: usize) -> bool {
    let f = beyond as f64 / n.max(1) as f64;
    f > MIXED_FRACTION && f < 1.0 - MIXED_FRACTION
}

/// The floor of the standard deviation of mu and nu at a point: ratios of
/// fitted fields carry the spline's interpolation error and the file's
/// rounding even when the data have no noise (2.5e-9 on exact fields
/// written with 9 digits), which the noise estimate does not see. Where
/// the floor dominates, the tests of [`ThetaAlone`] say how exact the data
/// are instead of calling their interpolation error inconsistent.
pub const RESOLUTION: f64 = 1e-7;

/// A std of mu or nu at least [`RESOLUTION`]; a NaN stays NaN (f64::max
/// would turn it into the floor, a confident bar from nothing).
fn floored_std(s: f64) -> f64 {
    if s.is_finite() {
        s.max(RESOLUTION)
    } else {
        s
    }
}

fn seeded(theta: f64, s: [f64; 6]) -> (D7, [D7; 6]) {
    let t = D7::from_re(theta).derivative(0);
    let c = std::array::from_fn(|k| D7::from_re(s[k]).derivative(k + 1));
    (t, c)
}

/// Standard deviation of a dual quantity from the std of theta and of each
/// component; (total, theta part).
fn spread(q: D7, theta_std: f64, noise: &[f64; 6]) -> (f64, f64) {
    let g = q.eps.unwrap_generic(nalgebra::Const::<7>, nalgebra::U1);
    let theta_part = (g[0] * theta_std).abs();
    let rest: f64 = (0..6).map(|k| (g[k + 1] * noise[k]).powi(2)).sum();
    ((theta_part * theta_part + rest).sqrt(), theta_part)
}

fn point(
    fol: &Oriented<FoliationSpec>,
    erfc: Option<(&ErfcModel, [f64; 2])>,
    h: f64,
    z: f64,
    s: [f64; 6],
    noise: &[f64; 6],
) -> std::result::Result<MeasuredPoint, Undefined> {
    let theta: f64 = fol.theta(h, z)?;
    let bars = sheets::bars_at(&fol.inner, erfc, h, z)?;
    let (t, c) = seeded(theta, s);
    let r = rotate(t, c);
    let p = r[2][2];
    if p.re.is_nan() || p.re <= 0.0 {
        return Err(Undefined::NotPositive {
            what: "P = s33",
            value: p.re,
        });
    }
    let dep = [r[0][1] / p, r[0][2] / p, (r[1][1] - p) / p];
    let mu = r[1][2] / p;
    let nu = r[0][0] / p;
    let (mu_std, mu_std_theta) = spread(mu, bars.theta, noise);
    let (nu_std, nu_std_theta) = spread(nu, bars.theta, noise);
    let (mu_std, nu_std) = (floored_std(mu_std), floored_std(nu_std));
    let sfs = std::array::from_fn(|a| std::array::from_fn(|b| r[a][b].re));
    Ok(MeasuredPoint {
        theta,
        theta_std: bars.theta,
        theta_noise_std: bars.theta_noise,
        z,
        omega: sheets::level(&fol.inner, h, z),
        sfs,
        p: p.re,
        departures: [dep[0].re, dep[1].re, dep[2].re],
        departures_std: std::array::from_fn(|k| spread(dep[k], bars.theta, noise).0),
        mu: mu.re,
        mu_std,
        mu_std_theta,
        nu: nu.re,
        nu_std,
        nu_std_theta,
    })
}

/// Fit a stress component; a component that is the same at every node
/// (e.g. exactly 0) has no noise and no gradient.
fn fit_component(g: &GridSamples, opt: &PSplineOptions) -> Result<Option<SampledField>> {
    let first = g.omega[0];
    if g.omega.iter().all(|v| *v == first) {
        return Ok(None);
    }
    SampledField::fit(g, opt).map(Some)
}

/// The measured balance at (h, z): div(sigma) - F in (h, 2, z).
fn measured_balance(
    geometry: Geometry,
    fits: &[Option<SampledField>; 6],
    values: [f64; 6],
    body: BodyForce,
    h: f64,
    z: f64,
) -> [f64; 3] {
    let mut v = values;
    let mut d = [[0.0; 2]; 6];
    for k in 0..6 {
        if let Some(f) = &fits[k] {
            let (val, g, _) = f.jet(h, z);
            v[k] = val;
            d[k] = g;
        }
    }
    // [hh, 22, zz, hz, h2, z2]
    let hoop = geometry == Geometry::Axisymmetric;
    let inv = if hoop { 1.0 / h } else { 0.0 };
    let b = [
        d[0][0] + d[3][1] + (v[0] - v[1]) * inv,
        d[4][0] + d[5][1] + 2.0 * v[4] * inv,
        d[3][0] + d[2][1] + v[3] * inv,
    ];
    let (sb, cb) = body.incline.sin_cos();
    let f = [0.0, -body.rho_g * sb, -body.rho_g * cb];
    [b[0] - f[0], b[1] - f[1], b[2] - f[2]]
}

/// The measured stress's force balance at each node, where the fits are
/// trusted (`None` elsewhere and on the axis).
fn measured_balances(
    g: Geometry,
    fol: &Oriented<FoliationSpec>,
    fits: &[Option<SampledField>; 6],
    nodes: &[[f64; 2]],
    values: &dyn Fn(usize) -> [f64; 6],
    body: BodyForce,
) -> Vec<Option<[f64; 3]>> {
    nodes
        .iter()
        .enumerate()
        .map(|(k, p)| {
            // Trusted where the velocity's fit is (same grid, same margins),
            // or with the erfc model's sheets where the stress fits are;
            // the noise gate of the sheets does not concern the stress.
            let edge_ok = match &fol.inner {
                FoliationSpec::Data(d) => d.field.trusted_region(p[0], p[1]).is_ok(),
                _ => fits
                    .iter()
                    .flatten()
                    .all(|f| f.trusted_region(p[0], p[1]).is_ok()),
            };
            let on_axis = g == Geometry::Axisymmetric && p[0] <= 0.0;
            (edge_ok && !on_axis).then(|| measured_balance(g, fits, values(k), body, p[0], p[1]))
        })
        .collect()
}

/// The `defined` points whose theta lies in `opt.theta_range`, at least
/// two per bin.
fn binned_points<'a>(
    defined: &[&'a MeasuredPoint],
    opt: &MeasureOptions,
) -> Result<Vec<&'a MeasuredPoint>> {
    if let Some([lo, hi]) = opt.theta_range {
        crate::error::ensure(
            Quantity::ThetaRange,
            hi - lo,
            lo.is_finite() && hi.is_finite() && lo < hi,
            "must be LO:HI with finite LO < HI (radians)",
        )?;
    }
    let binned: Vec<&MeasuredPoint> = defined
        .iter()
        .copied()
        .filter(|p| in_theta_range(opt.theta_range, p.theta))
        .collect();
    if binned.len() < 2 * opt.bins.max(2) {
        let range = opt
            .theta_range
            .map(|[lo, hi]| format!(" with theta in [{lo}, {hi}]"))
            .unwrap_or_default();
        return Err(Error::Invalid(format!(
            "the frame and the stress are defined at {} nodes{range} only; {} bins need at least {} (more data, fewer bins, or a lower noise gate)",
            binned.len(),
            opt.bins,
            2 * opt.bins.max(2)
        )));
    }
    Ok(binned)
}

fn departure(values: &[f64], stds: &[f64], correlated: f64) -> Departure {
    let n = values.len().max(1) as f64;
    let w: f64 = stds.iter().map(|s| 1.0 / (s * s)).sum();
    let mean = values
        .iter()
        .zip(stds)
        .map(|(v, s)| v / (s * s))
        .sum::<f64>()
        / w;
    Departure {
        mean,
        mean_std: (correlated.min(n) / w).sqrt(),
        rms: (values.iter().map(|v| v * v).sum::<f64>() / n).sqrt(),
        rms_noise: (stds.iter().map(|s| s * s).sum::<f64>() / n).sqrt(),
        max: values.iter().fold(0.0f64, |m, v| m.max(v.abs())),
        chi2_per_dof: values
            .iter()
            .zip(stds)
            .map(|(v, s)| (v / s).powi(2))
            .sum::<f64>()
            / n,
    }
}

/// Test `eq:stressr` and `eq:23` on measured fields: fit the sheets and
/// the stress, rotate the stress into the SFS basis at every grid node,
/// bin mu and nu in theta, and check the balance of the measured stress.
pub fn measure(fields: &MeasuredFields, opt: &MeasureOptions) -> Result<MeasureReport> {
    crate::error::ensure(
        Quantity::Bins,
        opt.bins as f64,
        (1..=1000).contains(&opt.bins),
        "must be a whole number in 1..=1000",
    )?;
    crate::model::constitutive::validate_body(fields.omega.geometry, opt.body)?;
    let g = fields.omega.geometry;
    let sheets::Sheets {
        foliation,
        erfc,
        omega_noise,
        omega_given_noise,
    } = sheets::Sheets::fit(fields, opt.sheets, &opt.spline)?;
    let nodes: Vec<[f64; 2]> = fields
        .omega
        .h
        .iter()
        .flat_map(|&h| fields.omega.z.iter().map(move |&z| [h, z]))
        .collect();
    let (fol, orientation) = Oriented::auto(foliation, &nodes);
    let hs = &fields.omega.h;
    let h_range = [hs[0], hs[hs.len() - 1]];
    let fits: Vec<Option<SampledField>> = fields
        .stress
        .iter()
        .map(|s| fit_component(s, &opt.spline))
        .collect::<Result<_>>()?;
    let fits: [Option<SampledField>; 6] = fits
        .try_into()
        .map_err(|_| Error::Invalid("six stress fits".into()))?;
    let noise: [f64; 6] =
        std::array::from_fn(|k| fits[k].as_ref().map_or(0.0, |f| f.spline().noise));
    let values = |k: usize| -> [f64; 6] { std::array::from_fn(|c| fields.stress[c].omega[k]) };
    // The file's per-node errors when it has them, else the estimate.
    let noise_at = |k: usize| -> [f64; 6] {
        match &fields.stress_std {
            Some(s) => std::array::from_fn(|c| s[c][k]),
            None => noise,
        }
    };
    crate::error::ensure(
        Quantity::CorrelatedNodes,
        opt.correlated_nodes,
        opt.correlated_nodes.is_finite() && opt.correlated_nodes >= 1.0,
        "must be at least 1 (nodes per independent value)",
    )?;
    let c = opt.correlated_nodes;
    let points: Vec<AtPoint<MeasuredPoint>> = nodes
        .iter()
        .enumerate()
        .map(|(k, p)| AtPoint {
            coords: *p,
            outcome: Outcome::from_result(point(
                &fol,
                erfc.as_ref().map(|m| (m, h_range)),
                p[0],
                p[1],
                values(k),
                &noise_at(k),
            )),
        })
        .collect();
    let balance_points = measured_balances(g, &fol, &fits, &nodes, &values, opt.body);
    let defined: Vec<&MeasuredPoint> = points.iter().filter_map(|p| p.outcome.values()).collect();
    let binned = binned_points(&defined, opt)?;
    let mut tally = tally::Tally::default();
    let bins: Vec<Bin> = bins_of(&binned, |p| p.theta, opt.bins, opt.binning)
        .into_iter()
        .map(|(range, members)| tally.bin(range, &members, c))
        .collect();
    let theta_alone = tally.theta_alone(&binned, c);
    let sfs_form = std::array::from_fn(|k| {
        let v: Vec<f64> = defined.iter().map(|p| p.departures[k]).collect();
        let s: Vec<f64> = defined.iter().map(|p| p.departures_std[k]).collect();
        departure(&v, &s, c)
    });
    let norms: Vec<f64> = balance_points
        .iter()
        .flatten()
        .map(|r| (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt())
        .collect();
    let rms = (norms.iter().map(|v| v * v).sum::<f64>() / norms.len().max(1) as f64).sqrt();
    let rho_g = opt.body.rho_g.abs();
    Ok(MeasureReport {
        geometry: g,
        defined: defined.len(),
        points,
        balance_points,
        binning: opt.binning,
        bins,
        sfs_form,
        theta_alone,
        balance: MeasuredBalance {
            points: norms.len(),
            rms,
            max: norms.iter().fold(0.0f64, |m, v| m.max(*v)),
            rms_relative: (rho_g > 0.0).then(|| rms / rho_g),
        },
        stress_noise: noise,
        stress_errors_given: fields.stress_std.is_some(),
        correlated_nodes: c,
        omega_noise,
        omega_given_noise,
        reversed: orientation.flip,
        theta_range: opt.theta_range,
        foliation: fol,
        sheets: opt.sheets,
        erfc,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_std_floor_keeps_a_nan() {
        assert!(floored_std(f64::NAN).is_nan());
        assert_eq!(floored_std(1e-12), RESOLUTION);
        assert_eq!(floored_std(0.01), 0.01);
    }
}
