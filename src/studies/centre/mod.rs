//! The centre of the zone for a friction law mu(theta): Unger's
//! minimum-torque principle (`eq:26`) generalised. The centre curve r(z)
//! of the split-bottom cell minimises
//!
//!   f[r] = integral_0^H (H - z) mu(theta) r^2 sqrt(1 + r'^2) dz,  theta = atan r',
//!
//! the torque that the sheet's shear stress tau = mu(theta) P, with the
//! hydrostatic P = rho g (H - z), exerts about the axis. Its Lagrangian is
//! L = (H - z) r^2 g(r') with g(p) = mu(atan p) sqrt(1 + p^2), and the
//! Euler-Lagrange equation d/dz (dL/dp) = dL/dr is
//!
//!   r'' = (2 (g - p g')/r + g'/(H - z)) / g''   (p = r'),
//!
//! with g, g' and g'' by AD of the law (nothing about the law is derived
//! by hand). For constant mu it is `eq:alpha`, and the solution is
//! Unger's ([`crate::studies::unger`]). In the sheet's angle it reads
//! (mu + mu'') dtheta/ds = 2 (mu cos(theta) - mu' sin(theta))/r
//! + (mu sin(theta) + mu' cos(theta))/(H - z) (docs/theory.md).
//!
//! **Legendre's condition.** A minimum needs g'' = (mu + mu'')
//! cos^3(theta) positive along the curve; where g'' < 0 a zig-zag of slopes on either side
//! lowers the torque, and no smooth curve minimises it. For the reference's
//! mu0 (1 - q theta^2/2), mu + mu'' = mu0 (1 - q - q theta^2/2): the
//! principle has no smooth minimiser for q >= 1 (the solver says so, with
//! the angle where the condition fails).
//!
//! **The surface.** z = H is a singular point. A regular curve has g'(p_H)
//! = 0 there (p_H = 0 for a law even in theta), and in s = H - z it starts
//! as r = Rc - p_H s + c s^2/2 + O(s^3), c = g(p_H) / (Rc g''(p_H)); the
//! solver starts on that series at s0 = 1e-4 H and integrates down to the
//! bottom with the adaptive integrator of `numerics::ode`, shooting on Rc
//! until r(0) = Rs; of several roots the one of least torque is the centre.

use crate::ad::DualF64;
use crate::error::{Error, Result};
use crate::expr::Expr;
use crate::numerics::ode::integrate;
use crate::studies::unger::{self, UngerError, UngerOptions};
use num_dual::{Dual2_64, DualNum};
use std::cell::Cell;

mod dome;
mod select;
mod sensitivity;
pub use dome::{apex_cone_angles, solve_dome, LawDome};
#[cfg(feature = "serde")]
pub use select::transition_report;
pub use select::{select, transition, LawSelection, LawTransition};
pub use sensitivity::{sensitivity, Sensitivity};

/// A friction law mu(theta; p): a formula whose variables are theta and
/// then its parameters, with the parameters' values.
#[derive(Clone, Debug)]
pub struct AngleLaw {
    expr: Expr,
    values: Vec<f64>,
}

impl AngleLaw {
    /// The law `expr` (variables theta, then one per entry of `values`).
    pub fn new(expr: Expr, values: Vec<f64>) -> Result<Self> {
        if expr.vars().len() != 1 + values.len() {
            return Err(Error::Invalid(format!(
                "friction law: the formula has {} variables (theta and its parameters) but {} parameter values were given",
                expr.vars().len(),
                values.len()
            )));
        }
        Ok(AngleLaw { expr, values })
    }

    /// The same law with other parameter values.
    pub fn with_values(&self, values: &[f64]) -> Self {
        AngleLaw {
            expr: self.expr.clone(),
            values: values.to_vec(),
        }
    }

    /// The parameters' values.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// mu at theta, generic.
    pub fn mu<D: DualF64>(&self, theta: D) -> D {
        let values: Vec<D> = self.values.iter().map(|v| D::from(*v)).collect();
        self.mu_with(theta, &values)
    }

    /// mu at theta with the parameters `values` (dual numbers where the
    /// parameters' derivatives are wanted), generic.
    pub fn mu_with<D: DualF64>(&self, theta: D, values: &[D]) -> D {
        let mut vars = Vec::with_capacity(1 + values.len());
        vars.push(theta);
        vars.extend_from_slice(values);
        self.expr.eval(&vars)
    }

    /// mu, d mu/d theta and d^2 mu/d theta^2 at theta (AD).
    pub fn angle_terms(&self, theta: f64) -> [f64; 3] {
        let m = self.mu(Dual2_64::from_re(theta).derivative());
        [m.re, m.v1, m.v2]
    }

    /// The slope part of the Lagrangian, g(p) = mu(atan p) sqrt(1 + p^2),
    /// with g' and g'' (AD).
    pub fn slope_terms(&self, p: f64) -> [f64; 3] {
        self.slope_terms_with(p, &self.values)
    }

    /// g, g' and g'' at slope `p` with the parameters `values`, generic
    /// (the sensitivities carry derivatives in p and in the parameters).
    pub(crate) fn slope_terms_with<D: DualF64>(&self, p: D, values: &[D]) -> [D; 3] {
        let d = num_dual::Dual2::<D>::from_re(p).derivative();
        let values: Vec<num_dual::Dual2<D>> = values
            .iter()
            .map(|v| num_dual::Dual2::from_re(*v))
            .collect();
        let g = self.mu_with(d.atan(), &values) * (d * d + 1.0).sqrt();
        [g.re, g.v1, g.v2]
    }
}

/// The torque Lagrangian L(z, r, r') = (H - z) mu(atan r') r^2
/// sqrt(1 + r'^2), generic (for the Euler-Lagrange check by AD).
pub fn lagrangian<D: DualF64>(law: &AngleLaw, z: D, r: D, p: D, height: f64) -> D {
    (-z + height) * r * r * law.mu(p.atan()) * (p * p + 1.0).sqrt()
}

/// The centre curve for one filling height.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Centre {
    /// Filling height H.
    pub height: f64,
    /// Slit radius Rs.
    pub rs: f64,
    /// Surface radius Rc = r(H).
    pub rc: f64,
    /// The sheet's angle at the surface, atan r'(H) (0 for a law even in theta).
    pub surface_angle: f64,
    /// r'(0).
    pub slope_at_bottom: f64,
    /// The torque functional f[r] (in units of rho g, times 2 pi omitted).
    pub torque: f64,
    /// The smallest g''(r') / g(r') along the curve (Legendre's margin, > 0).
    pub legendre_margin: f64,
    /// Other roots of the shooting problem, (Rc, torque), if any.
    pub other_roots: Vec<[f64; 2]>,
    /// The curve, [[z, r], ...], z ascending.
    pub curve: Vec<[f64; 2]>,
    /// r'(z) at the curve's points.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub slope: Vec<f64>,
}

struct Shot {
    gap: f64,
    torque: f64,
    margin: f64,
    /// (z, [r, r']) from the surface down.
    path: Vec<(f64, [f64; 2])>,
}

/// The sheet's slope p_H at the surface, where g'(p_H) = 0 (Newton from 0).
fn surface_slope(law: &AngleLaw) -> Result<f64> {
    let mut p = 0.0;
    for _ in 0..50 {
        let [g, g1, g2] = law.slope_terms(p);
        if g1.abs() <= 1e-15 * g.abs() {
            return Ok(p);
        }
        let step = g1 / g2;
        p -= step;
        if !p.is_finite() || p.abs() > 10.0 {
            break;
        }
        if step.abs() <= 1e-15 * (1.0 + p.abs()) {
            return Ok(p);
        }
    }
    Err(Error::Invalid(format!(
        "friction law: no surface angle where d(mu/cos theta)/d tan(theta) = 0 near theta = 0 (mu = {}): the centre curve cannot meet the free surface regularly",
        law.expr.source()
    )))
}

/// One shooting problem: the law, the surface slope and the scene.
struct Shooter<'a> {
    law: &'a AngleLaw,
    p_h: f64,
    height: f64,
    rs: f64,
    opt: &'a UngerOptions,
    /// The angle where Legendre's condition (or mu > 0) first failed on a shot.
    failed: Cell<Option<f64>>,
}

impl Shooter<'_> {
    /// Integrate from the surface with radius rc down to z = 0.
    fn shoot(&self, rc: f64, samples: usize) -> Option<Shot> {
        let (law, p_h, height) = (self.law, self.p_h, self.height);
        let s0 = self.opt.series_start * height;
        let [g_h, _, g2_h] = law.slope_terms(p_h);
        let c = g_h / (rc * g2_h);
        let y0 = [
            rc - p_h * s0 + 0.5 * c * s0 * s0,
            -p_h + c * s0,
            0.5 * rc * rc * g_h * s0 * s0,
        ];
        let margin = Cell::new(g2_h / g_h);
        let bad = Cell::new(None);
        let f = |s: f64, y: &[f64; 3]| {
            let (r, q) = (y[0], y[1]);
            let [g, g1, g2] = law.slope_terms(-q);
            let m = g2 / g;
            if !(g > 0.0 && m > 0.0) && bad.get().is_none() {
                bad.set(Some((-q).atan()));
            }
            margin.set(margin.get().min(m));
            let rpp = (2.0 * (g + q * g1) / r + g1 / s) / g2;
            [q, rpp, s * r * r * g]
        };
        let out = integrate(f, s0, height, y0, self.opt.tol, samples);
        if let Some(theta) = bad.get() {
            self.failed.set(Some(theta));
            return None;
        }
        let out = out.ok()?;
        let last = out.last()?.1;
        if out.iter().any(|(_, y)| y[0] <= 0.0) || !last[0].is_finite() {
            return None;
        }
        let mut path: Vec<(f64, [f64; 2])> = vec![(height, [rc, p_h])];
        path.extend(out.iter().map(|(s, y)| (height - s, [y[0], -y[1]])));
        Some(Shot {
            gap: last[0] - self.rs,
            torque: last[2],
            margin: margin.get(),
            path,
        })
    }
}

/// The centre curve of the law at filling height `height` and slit radius
/// `rs` (the open branch: the band reaches the free surface).
pub fn solve(
    law: &AngleLaw,
    height: f64,
    rs: f64,
    opt: &UngerOptions,
) -> std::result::Result<Centre, UngerError> {
    unger::check_inputs(height, rs, opt)?;
    let p_h = surface_slope(law)?;
    let [g_h, _, g2_h] = law.slope_terms(p_h);
    if g_h.is_nan() || g_h <= 0.0 {
        return Err(Error::Invalid(format!(
            "friction law: mu = {g_h} at the surface angle theta = {:.4}; it must be positive",
            p_h.atan()
        ))
        .into());
    }
    if g2_h.is_nan() || g2_h <= 0.0 {
        return Err(UngerError::NoMinimum {
            theta: p_h.atan(),
            margin: g2_h / g_h,
        });
    }
    let shooter = Shooter {
        law,
        p_h,
        height,
        rs,
        opt,
        failed: Cell::new(None),
    };
    let gap = |rc: f64| shooter.shoot(rc, 2).map(|s| s.gap);
    let (roots, min_gap) = unger::shooting_roots(&gap, rs);
    if roots.is_empty() {
        if let Some(theta) = shooter.failed.get() {
            let [g, _, g2] = law.slope_terms(theta.tan());
            return Err(UngerError::NoMinimum {
                theta,
                margin: g2 / g,
            });
        }
        return Err(UngerError::NoBand {
            ratio: height / rs,
            min_gap,
        });
    }
    let mut shots: Vec<(f64, Shot)> = roots
        .iter()
        .filter_map(|&rc| shooter.shoot(rc, opt.samples).map(|s| (rc, s)))
        .collect();
    shots.sort_by(|a, b| a.1.torque.total_cmp(&b.1.torque));
    let Some((rc, best)) = shots.first() else {
        return Err(UngerError::Failed(
            "the shooting roots could not be re-integrated",
        ));
    };
    let mut pts = best.path.clone();
    pts.reverse();
    Ok(Centre {
        height,
        rs,
        rc: *rc,
        surface_angle: p_h.atan(),
        slope_at_bottom: pts[0].1[1],
        torque: best.torque,
        legendre_margin: best.margin,
        other_roots: shots[1..].iter().map(|(rc, s)| [*rc, s.torque]).collect(),
        curve: pts.iter().map(|(z, y)| [*z, y[0]]).collect(),
        slope: pts.iter().map(|(_, y)| y[1]).collect(),
    })
}

/// The Euler-Lagrange expression d/dz (dL/dr') - dL/dr of the torque
/// functional at height z along a trial curve given by its jet (r, r',
/// r''), by nested AD on [`lagrangian`]: independent of the solver's
/// form of the equation.
pub fn euler_lagrange(law: &AngleLaw, z: f64, jet: [f64; 3], height: f64) -> f64 {
    use num_dual::{Dual, Dual64};
    let [r, p, pp] = jet;
    let zo = Dual64::new(z, 1.0);
    let ro = Dual64::new(r, p);
    let po = Dual64::new(p, pp);
    let l_p = lagrangian(
        law,
        Dual::from_re(zo),
        Dual::from_re(ro),
        Dual::from_re(po).derivative(),
        height,
    )
    .eps;
    let l_r = lagrangian(
        law,
        Dual64::from_re(z),
        Dual64::new(r, 1.0),
        Dual64::from_re(p),
        height,
    )
    .eps;
    l_p.eps - l_r
}

/// Rc / Rs at each H / Rs of `ratios` (Rs = 1), or why there is none.
pub fn surface_radii(
    law: &AngleLaw,
    ratios: &[f64],
    opt: &UngerOptions,
) -> Vec<std::result::Result<f64, UngerError>> {
    let quick = UngerOptions { samples: 2, ..*opt };
    ratios
        .iter()
        .map(|&h| solve(law, h, 1.0, &quick).map(|c| c.rc))
        .collect()
}
