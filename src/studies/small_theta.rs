//! Orientation-dependent friction in the linear split-bottom cell (the
//! reference's "Translation symmetry along the shearing direction").
//!
//! With nu = 1 and hydrostatic pressure the planar balance reduces to
//! `eq:full`, d ln mu(theta)/dx^3 + d theta/dx^1 = sin(theta)/(H - z). For
//! mu(theta) = mu0 (1 - q theta^2/2) (`eq:28`) and small theta it becomes
//! `eq:30`, (1 + q) theta d_x theta + d_z theta = theta/(H - z), solved by the
//! characteristic solution `eq:res`,
//! theta = -(x/H) / ((1 + q)(1 - z/H) ln(1 - z/H)), whose level curves grow as
//! x ~ z^(1/(1+q)) near the bottom (`eq:wide`). (The reference writes r for
//! the horizontal distance from the centre plane; here it is x.)

use crate::ad::DualF64;
use crate::error::Undefined;
use crate::expr::Expr;
use crate::kernel::frame::{grad2, seed2, Jet2};
use crate::model::field::ScalarField;
use crate::model::foliation::{AngleField, Foliation};
use crate::numerics::ode::integrate_until;
use crate::quantity::Quantity;
use num_dual::DualNum;

/// The characteristic solution `eq:res` as an angle field theta(x, z).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResField {
    /// The curvature q of mu(theta) = mu0 (1 - q theta^2 / 2).
    pub q: f64,
    /// Filling height H.
    pub height: f64,
}

impl ScalarField for ResField {
    #[inline]
    fn value<D: DualF64>(&self, x: D, z: D) -> D {
        let u = -(z / self.height) + 1.0; // 1 - z/H
        -(x / self.height) / (u * u.ln() * (1.0 + self.q))
    }
}

/// The quadratic friction law `eq:28` as a formula in theta, with mu0 = 1
/// (mu0 drops out of d ln mu). Fails for a non-finite q.
pub fn quadratic_mu(q: f64) -> crate::error::Result<Expr> {
    crate::error::ensure(
        Quantity::Q,
        q,
        q > -1.0,
        "needs q > -1 (the exponent is 1/(1+q))",
    )?;
    Expr::parse(
        &format!("1 - 0.5*({q})*theta^2"),
        &["theta"],
        &Default::default(),
    )
    .map_err(|e| crate::error::Error::Formula {
        quantity: Quantity::QuadraticFrictionLaw,
        source: e,
    })
}

/// Residual of `eq:30`, (1 + q) theta theta_x + theta_z - theta/(H - z), from a
/// first-order jet of theta, and the scale of its terms (largest |term|).
pub fn eq30_residual(theta: Jet2, z: f64, q: f64, height: f64) -> (f64, f64) {
    let g = grad2(theta);
    let t = theta.re;
    let terms = [(1.0 + q) * t * g[0], g[1], -t / (height - z)];
    let scale = terms.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (terms.iter().sum(), scale)
}

/// Residual of `eq:full`, d ln mu(theta)/dx^3 + d theta/dx^1 - sin(theta)/(H - z),
/// from a first-order jet of theta; mu is differentiated by AD. Also returns
/// the scale of its terms.
pub fn full_residual(theta: Jet2, z: f64, mu: &Expr, height: f64) -> Result<(f64, f64), Undefined> {
    let m = mu.eval(&[theta]);
    if !m.re.is_finite() {
        return Err(Undefined::NonFinite { what: "mu(theta)" });
    }
    if m.re <= 0.0 {
        return Err(Undefined::NotPositive {
            what: "mu(theta) under ln mu",
            value: m.re,
        });
    }
    let lnmu = grad2(m.ln());
    let g = grad2(theta);
    let (s, c) = theta.re.sin_cos();
    // d/dx^1 = sin d_x + cos d_z,  d/dx^3 = -cos d_x + sin d_z.
    let terms = [
        -c * lnmu[0] + s * lnmu[1],
        s * g[0] + c * g[1],
        -s / (height - z),
    ];
    let scale = terms.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
    let r: f64 = terms.iter().sum();
    if !r.is_finite() {
        return Err(Undefined::NonFinite {
            what: "the eq:full residual",
        });
    }
    Ok((r, scale))
}

/// Residual of `eq:full` for any foliation of the planar scene at (x, z).
pub fn full_residual_at<F: Foliation>(
    foliation: &F,
    mu: &Expr,
    height: f64,
    x: f64,
    z: f64,
) -> Result<(f64, f64), Undefined> {
    let (xd, zd) = seed2(x, z);
    full_residual(foliation.theta(xd, zd)?, z, mu, height)
}

/// A level curve x(z) of a sheet field, integrated from a start point.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct LevelCurve {
    /// Where the integration started, [x, z].
    pub start: [f64; 2],
    /// Points [x, z], z ascending.
    pub points: Vec<[f64; 2]>,
    /// Why it stopped short of the requested range, if it did.
    pub stopped: Vec<String>,
}

/// Integrate the level curve dx/dz = tan(theta(x, z)) of `foliation` through
/// `start`, down to `z_range[0]` and up to `z_range[1]`, with the adaptive
/// Dormand-Prince integrator at tolerance `tol`; `n_out` points each way,
/// evenly spaced in ln z. Stops where |theta| exceeds `theta_max` or the
/// field is undefined.
pub fn level_curve<F: Foliation>(
    foliation: &F,
    start: [f64; 2],
    z_range: [f64; 2],
    theta_max: f64,
    tol: f64,
    n_out: usize,
) -> LevelCurve {
    let theta = |x: f64, z: f64| foliation.theta(x, z).ok().filter(|t| t.is_finite());
    let rhs = |z: f64, y: &[f64; 1]| [theta(y[0], z).map(|t| t.tan()).unwrap_or(f64::NAN)];
    let stop = |z: f64, y: &[f64; 1]| match theta(y[0], z) {
        None => Some(format!("the field is undefined at z = {z:.4e}")),
        Some(t) if t.abs() > theta_max => Some(format!(
            "|theta| > {theta_max} at z = {z:.4e}: the small-angle regime ends"
        )),
        _ => None,
    };
    let mut stopped = Vec::new();
    let mut halves = Vec::new();
    for z_end in z_range {
        // Log-spaced outputs (integration in ln z) resolve the power law near the bottom.
        let (traj, why, _) = if (z_end - start[1]).abs() <= 1e-15 * start[1].abs() {
            (
                vec![(start[1], [start[0]])],
                None,
                crate::numerics::ode::Stats::default(),
            )
        } else if z_end > 0.0 && start[1] > 0.0 {
            let (lz0, lz1) = (start[1].ln(), z_end.ln());
            let out = integrate_until(
                |s: f64, y: &[f64; 1]| {
                    let z = s.exp();
                    [rhs(z, y)[0] * z]
                },
                lz0,
                lz1,
                [start[0]],
                tol,
                n_out,
                |s: f64, y: &[f64; 1]| stop(s.exp(), y),
            );
            // Back from ln z to z.
            let (mut traj, why, stats) = out;
            for p in &mut traj {
                p.0 = p.0.exp();
            }
            (traj, why, stats)
        } else {
            integrate_until(rhs, start[1], z_end, [start[0]], tol, n_out, stop)
        };
        if let Some(w) = why {
            stopped.push(w);
        }
        halves.push(traj);
    }
    let mut points: Vec<[f64; 2]> = halves[0].iter().rev().map(|(z, y)| [y[0], *z]).collect();
    points.extend(halves[1].iter().skip(1).map(|(z, y)| [y[0], *z]));
    LevelCurve {
        start,
        points,
        stopped,
    }
}

/// Fit x ~ z^alpha (least squares of ln|x| on ln z) to the points with z in
/// `range`; returns (alpha, points used).
pub fn fit_power_law(points: &[[f64; 2]], range: [f64; 2]) -> Option<(f64, usize)> {
    let sel: Vec<&[f64; 2]> = points
        .iter()
        .filter(|p| {
            p[1] >= range[0] * (1.0 - 1e-12) && p[1] <= range[1] * (1.0 + 1e-12) && p[0] != 0.0
        })
        .collect();
    if sel.len() < 3 {
        return None;
    }
    let lx: Vec<f64> = sel.iter().map(|p| p[1].ln()).collect();
    let ly: Vec<f64> = sel.iter().map(|p| p[0].abs().ln()).collect();
    Some((crate::studies::family_scan::fit_slope(&lx, &ly), sel.len()))
}

/// Settings of the small-theta analysis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmallThetaOptions {
    /// q of `eq:28`.
    pub q: f64,
    /// Filling height H.
    pub height: f64,
    /// Fit range as fractions of H.
    pub fit_range: [f64; 2],
    /// Largest |theta| on the fit range (picks the curves' offsets).
    pub fit_theta: [f64; 3],
    /// Integrator tolerance.
    pub tol: f64,
}

impl SmallThetaOptions {
    /// Defaults for a given q: H = 1, fit over [1e-4 H, 1e-2 H], curves whose
    /// |theta| on the fit range is at most 0.005, 0.01, 0.02.
    pub fn new(q: f64) -> Self {
        SmallThetaOptions {
            q,
            height: 1.0,
            fit_range: [1e-4, 1e-2],
            fit_theta: [0.005, 0.01, 0.02],
            tol: 1e-12,
        }
    }

    /// Check the options: q > -1, H > 0, 0 < fit range < 1, positive angles
    /// and tolerance.
    pub fn validate(&self) -> crate::error::Result<()> {
        use crate::error::ensure;
        ensure(
            Quantity::Q,
            self.q,
            self.q > -1.0,
            "needs q > -1 (the exponent is 1/(1+q))",
        )?;
        ensure(
            Quantity::Height,
            self.height,
            self.height > 0.0,
            "must be positive",
        )?;
        let [lo, hi] = self.fit_range;
        ensure(
            Quantity::FitRangeStart,
            lo,
            lo > 0.0 && lo < hi,
            "needs 0 < start < end",
        )?;
        ensure(
            Quantity::FitRangeEnd,
            hi,
            hi < 1.0,
            "needs end < 1 (a fraction of H)",
        )?;
        for &t in &self.fit_theta {
            ensure(Quantity::FitAngle, t, t > 0.0, "must be positive")?;
        }
        ensure(Quantity::Tol, self.tol, self.tol > 0.0, "must be positive")?;
        Ok(())
    }
}

/// One fitted curve.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FittedCurve {
    /// The level curve.
    #[cfg_attr(feature = "serde", serde(flatten))]
    pub curve: LevelCurve,
    /// Fitted exponent on the fit range.
    pub fitted_exponent: Option<f64>,
    /// Largest |theta| on the fit range.
    pub max_theta_in_fit: f64,
}

/// The small-theta analysis: fitted exponent of the `eq:res` level curves.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct SmallThetaReport {
    /// q.
    pub q: f64,
    /// H.
    pub height: f64,
    /// Mean fitted exponent over the curves.
    pub fitted_exponent: Option<f64>,
    /// 1/(1+q) (`eq:wide`).
    pub expected_exponent: f64,
    /// [z_min, z_max] of the fit.
    pub fit_range: [f64; 2],
    /// Largest |theta| over the fit range and curves.
    pub max_theta_in_fit: f64,
    /// The fitted curves.
    pub curves: Vec<FittedCurve>,
}

/// Integrate the level curves of `eq:res` and fit their exponent near the bottom.
pub fn small_theta_analysis(opt: &SmallThetaOptions) -> crate::error::Result<SmallThetaReport> {
    opt.validate()?;
    let field = AngleField(ResField {
        q: opt.q,
        height: opt.height,
    });
    let expected = 1.0 / (1.0 + opt.q);
    let (zlo, zhi) = (opt.fit_range[0] * opt.height, opt.fit_range[1] * opt.height);
    let mut curves = Vec::new();
    for &tmax in &opt.fit_theta {
        // On eq:wide, theta ~ x/((1+q) z); |theta| is largest at the bottom
        // of the fit range, so start where x = (1+q) tmax zlo and z = zlo.
        let start = [(1.0 + opt.q) * tmax * zlo, zlo];
        let curve = level_curve(&field, start, [zlo, 0.95 * opt.height], 1.2, opt.tol, 400);
        let fit = fit_power_law(&curve.points, [zlo, zhi]);
        let max_theta = curve
            .points
            .iter()
            .filter(|p| p[1] <= zhi)
            .filter_map(|p| field.theta(p[0], p[1]).ok())
            .fold(0.0f64, |m, t| m.max(t.abs()));
        curves.push(FittedCurve {
            curve,
            fitted_exponent: fit.map(|f| f.0),
            max_theta_in_fit: max_theta,
        });
    }
    let fits: Vec<f64> = curves.iter().filter_map(|c| c.fitted_exponent).collect();
    Ok(SmallThetaReport {
        q: opt.q,
        height: opt.height,
        fitted_exponent: (!fits.is_empty()).then(|| fits.iter().sum::<f64>() / fits.len() as f64),
        expected_exponent: expected,
        fit_range: [zlo, zhi],
        max_theta_in_fit: curves
            .iter()
            .map(|c| c.max_theta_in_fit)
            .fold(0.0, f64::max),
        curves,
    })
}

/// Level curves of `eq:res` for the figure: through x = `offsets` (fractions
/// of H) at mid-height, both signs, as far as |theta| <= 1.2.
pub fn figure_curves(q: f64, height: f64, offsets: &[f64]) -> Vec<LevelCurve> {
    let field = AngleField(ResField { q, height });
    let mut out = Vec::new();
    for &o in offsets {
        for sign in [1.0, -1.0] {
            out.push(level_curve(
                &field,
                [sign * o * height, 0.5 * height],
                [1e-4 * height, 0.97 * height],
                1.2,
                1e-10,
                200,
            ));
        }
    }
    out
}

/// One level curve of the full `eq:full` solution next to the small-theta one.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ComparedCurve {
    /// Start [x, z].
    pub start: [f64; 2],
    /// Points of the full solution's level curve, one on each level of the
    /// body's fan of characteristics it crosses: 800 levels log-spaced from
    /// z_b = 0.01 H to 0.99 H.
    pub full: Vec<[f64; 2]>,
    /// Largest |x_full / x_small - 1| over the heights both reach.
    pub max_rel_deviation: f64,
    /// [z_min, z_max] reached by the full curve.
    pub z_reached: [f64; 2],
    /// theta of the full solution at the lowest and the highest point reached.
    pub theta_at_ends: [f64; 2],
}

/// The full equation solved by characteristics, compared with `eq:res`.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FullComparison {
    /// mu(theta) used.
    pub mu: String,
    /// Fitted exponent of the full solution's level curves on the small-theta fit range.
    pub fitted_exponent: Option<f64>,
    /// Level curves through the figure's start points (mid-height offsets).
    pub curves: Vec<ComparedCurve>,
    /// Where the fans of characteristics break down: the lowest breakdown of
    /// each kind, lowest first ([`lowest_of_each_kind`]).
    pub breakdowns: Vec<String>,
    /// Heights of the boundary data of the two fans (bottom fit, figure).
    pub boundary_heights: [f64; 2],
}

/// Solve `eq:full` for `mu` by characteristics from `eq:res` data near the
/// bottom and compare with the small-theta solution: the exponent on the
/// small-theta fit range and the level curves through mid-height offsets.
pub fn compare_full(opt: &SmallThetaOptions, mu: &Expr, offsets: &[f64]) -> FullComparison {
    use crate::studies::characteristics::CharacteristicSolver;
    let res = ResField {
        q: opt.q,
        height: opt.height,
    };
    let h = opt.height;
    let small = AngleField(res);
    // 1. Near the bottom: data at the bottom of the fit range, the small-theta analysis' curves.
    let zlo = opt.fit_range[0] * h;
    let zhi = opt.fit_range[1] * h;
    let solver = CharacteristicSolver {
        hoop: false,
        mu: mu.clone(),
        height: h,
        zb: zlo,
        boundary: res,
        tol: 1e-11,
    };
    // eq:res is linear in x: the boundary angle at (x, z_lo) is g x.
    let g = res.value(1.0, zlo).abs();
    let tmax = opt.fit_theta.iter().cloned().fold(0.0, f64::max);
    // This fan serves only the fit: it spans the fit range.
    let fan = solver.fan(2.0 * tmax / g, 41, zhi, 400);
    let fits: Vec<f64> = opt
        .fit_theta
        .iter()
        .filter_map(|&t| {
            // The level curve of angle t starts where the boundary data is t.
            let curve = fan.level_curve(t / g, 0);
            fit_power_law(&curve, [zlo, zhi]).map(|f| f.0)
        })
        .collect();
    // 2. The body of the cell: data at z_b = 0.01 H with |theta_b| <= 0.6.
    let zb = 0.01 * h;
    let solver = CharacteristicSolver {
        hoop: false,
        mu: mu.clone(),
        height: h,
        zb,
        boundary: res,
        tol: 1e-10,
    };
    let fan2 = solver.fan(0.6 / res.value(1.0, zb).abs(), 121, 0.99 * h, 800);
    let k0 = fan2.zs.iter().position(|z| *z >= 0.5 * h).unwrap_or(0);
    let curves = offsets
        .iter()
        .map(|&o| {
            let start = [o * h, fan2.zs[k0]];
            let full = fan2.level_curve(start[0], k0);
            let z_reached = [
                full.first().map(|p| p[1]).unwrap_or(start[1]),
                full.last().map(|p| p[1]).unwrap_or(start[1]),
            ];
            // The small-theta curve over the heights the full one reached.
            let sm = level_curve(&small, start, z_reached, 1.2, 1e-11, 400);
            let mut dev = 0.0f64;
            for p in &full {
                if let Some(xs) = sheet_x_at(&small, &sm.points, p[1]) {
                    dev = dev.max((p[0] / xs - 1.0).abs());
                }
            }
            let level = |z: f64| {
                fan2.zs
                    .iter()
                    .position(|zz| (zz - z).abs() <= 1e-12 * h)
                    .unwrap_or(k0)
            };
            let theta_end = |p: Option<&[f64; 2]>| {
                p.and_then(|p| fan2.theta_at(p[0], level(p[1])))
                    .unwrap_or(f64::NAN)
            };
            let theta_at_ends = [theta_end(full.first()), theta_end(full.last())];
            ComparedCurve {
                start,
                full,
                max_rel_deviation: dev,
                z_reached,
                theta_at_ends,
            }
        })
        .collect();
    FullComparison {
        mu: mu.source().to_string(),
        fitted_exponent: (!fits.is_empty()).then(|| fits.iter().sum::<f64>() / fits.len() as f64),
        curves,
        breakdowns: lowest_of_each_kind(fan.breakdowns.iter().chain(&fan2.breakdowns)),
        boundary_heights: [zlo, zb],
    }
}

/// x at height z on a sheet of `foliation` given by its `points` [x, z]
/// (z ascending): cubic Hermite interpolation between the two points around
/// z, with the sheet's slopes dx/dz = tan(theta) there. `None` outside the
/// points, or where theta is undefined at either end.
pub fn sheet_x_at<F: Foliation>(foliation: &F, points: &[[f64; 2]], z: f64) -> Option<f64> {
    let w = points.windows(2).find(|w| w[0][1] <= z && z <= w[1][1])?;
    let ([x0, z0], [x1, z1]) = (w[0], w[1]);
    let slope = |x: f64, z: f64| foliation.theta(x, z).ok().map(f64::tan);
    let (m0, m1) = (slope(x0, z0)?, slope(x1, z1)?);
    let d = z1 - z0;
    if d == 0.0 {
        return Some(x0);
    }
    let t = (z - z0) / d;
    Some(crate::studies::characteristics::hermite(x0, m0, x1, m1, d, t).0)
}

/// The lowest breakdown of each kind, lowest first, as text: what
/// [`FullComparison::breakdowns`] reports from the breakdowns of both fans.
/// A NaN height sorts last.
pub fn lowest_of_each_kind<'a>(
    breakdowns: impl IntoIterator<Item = &'a (f64, crate::studies::characteristics::Breakdown)>,
) -> Vec<String> {
    let mut sorted: Vec<_> = breakdowns.into_iter().collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut seen = Vec::new();
    let mut out = Vec::new();
    for (_, b) in sorted {
        let kind = std::mem::discriminant(b);
        if !seen.contains(&kind) {
            seen.push(kind);
            out.push(b.to_string());
        }
    }
    out
}

/// Mid-height offsets x/H of the figure's curves.
pub const FIGURE_OFFSETS: [f64; 7] = [0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3];

/// The q of a law mu(theta) by its expansion at theta = 0 (`eq:28`):
/// q = -mu''(0) / mu(0), from AD; `None` where mu(0) <= 0 or is not finite.
pub fn law_q(mu: &crate::expr::Expr) -> Option<f64> {
    q_of_jet(mu.eval(&[num_dual::Dual2_64::from_re(0.0).derivative()]))
}

/// q = -mu''(0) / mu(0) from the second-order jet of mu at theta = 0;
/// `None` where mu(0) <= 0 or either is not finite.
pub fn q_of_jet(m: num_dual::Dual2_64) -> Option<f64> {
    (m.re > 0.0 && m.re.is_finite() && m.v2.is_finite()).then(|| -m.v2 / m.re)
}
