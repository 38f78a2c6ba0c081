//! The forward problem: the sheets that a friction law mu(theta) predicts
//! in the split-bottom cell (axisymmetric) or its planar analogue.
//!
//! With nu = 1 and tau = mu(theta) P, the e1 and e3 components of
//! `eq:euler` give the hydrostatic P = rho g (H - z), and the e2 component,
//! d ln tau/dx^3 + kappa1 - 2 cos(theta)/r = 0, becomes the field equation
//!
//!   d ln mu(theta)/dx^3 + d theta/dx^1 = sin(theta)/(H - z) + 2 cos(theta)/r,
//!
//! the curved analogue of `eq:full` (docs/theory.md, "The forward
//! problem"). For constant mu it is `eq:24` (each sheet obeys `eq:alpha`);
//! without the hoop term (the planar scene, or r -> infinity) it is
//! `eq:full`. It is solved by characteristics
//! ([`crate::studies::characteristics`]) from the slit's small-angle fan:
//! at a height z_b near the bottom, theta is `eq:res` with x = h - Rs and
//! q = -mu''(0)/mu(0), the curvature of the law at theta = 0 (`eq:28`).
//!
//! [`Forward`] is a [`Foliation`]: theta and its gradient at any point the
//! characteristics reach, by Newton on the characteristic's label and the
//! integrated sensitivities (to the integrator's tolerance); the second
//! derivatives, which [`Foliation::theta`] also gives, by central
//! differences of that gradient. Where the solution breaks down
//! (characteristics cross or turn horizontal, mu <= 0, the free surface,
//! below z_b, or out of the fan's reach) the point is undefined with the
//! reason.

use crate::ad::DualF64;
use crate::error::{Error, Result, Undefined};
use crate::expr::Expr;
use crate::kernel::frame::Jet2;
use crate::model::field::ScalarField;
use crate::model::foliation::Foliation;
use crate::model::geometry::Geometry;
use crate::quantity::Quantity;
use crate::studies::characteristics::{Breakdown, CharacteristicFan, CharacteristicSolver};

/// The slit's small-angle fan `eq:res`, theta(h, z) with x = h - Rs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlitFan {
    /// The law's curvature q = -mu''(0)/mu(0).
    pub q: f64,
    /// Filling height H.
    pub height: f64,
    /// The slit's position Rs (0 in the planar scene).
    pub rs: f64,
}

impl ScalarField for SlitFan {
    #[inline]
    fn value<D: DualF64>(&self, h: D, z: D) -> D {
        let u = -(z / self.height) + 1.0; // 1 - z/H
        -((h - self.rs) / self.height) / (u * u.ln() * (1.0 + self.q))
    }
}

/// The scene of a forward solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForwardOptions {
    /// Axisymmetric (the hoop term) or planar.
    pub geometry: Geometry,
    /// Filling height H.
    pub height: f64,
    /// The slit's position: Rs (axisymmetric), x of the slit (planar).
    pub rs: f64,
    /// The height z_b of the boundary data, as a fraction of H.
    pub start: f64,
    /// The largest |theta| of the boundary data (the fan's edges).
    pub theta_max: f64,
    /// Relative tolerance of the characteristic integrations.
    pub tol: f64,
}

impl Default for ForwardOptions {
    fn default() -> Self {
        ForwardOptions {
            geometry: Geometry::Axisymmetric,
            height: 0.6,
            rs: 1.0,
            start: 0.02,
            theta_max: 1.2,
            tol: 1e-11,
        }
    }
}

/// The characteristics of the fan traced once, for the labels' first
/// guesses and for the sheets.
const FAN_CHARACTERISTICS: usize = 161;
/// Heights of the stored fan (log-spaced from z_b).
const FAN_LEVELS: usize = 240;

/// The forward solution of one law in one scene.
pub struct Forward {
    solver: CharacteristicSolver<SlitFan>,
    fan: CharacteristicFan,
    geometry: Geometry,
    q: f64,
}

/// q = -mu''(0)/mu(0) of a law of theta, with mu(0) > 0 and 1 + q > 0
/// (`eq:res` needs both).
pub fn law_curvature(mu: &Expr) -> Result<f64> {
    let t = num_dual::Dual2_64::from_re(0.0).derivative();
    let m = mu.eval(&[t]);
    if m.re.is_nan() || m.re <= 0.0 {
        return Err(Error::Invalid(format!(
            "friction law: mu(0) = {} must be positive",
            m.re
        )));
    }
    let q = -m.v2 / m.re;
    if q.is_nan() || q <= -1.0 || q.is_infinite() {
        return Err(Error::Invalid(format!(
            "friction law: its curvature q = -mu''(0)/mu(0) = {q} must exceed -1 (the fan eq:res has the exponent 1/(1+q))"
        )));
    }
    Ok(q)
}

impl Forward {
    /// Solve the fan of `mu` (a formula of theta) in the scene.
    pub fn new(mu: Expr, opt: &ForwardOptions) -> Result<Self> {
        let h = opt.height;
        crate::error::ensure(
            Quantity::Height,
            h,
            h > 0.0 && h.is_finite(),
            "must be positive",
        )?;
        if opt.geometry == Geometry::Axisymmetric {
            crate::error::ensure(
                Quantity::SlitRadius,
                opt.rs,
                opt.rs > 0.0 && opt.rs.is_finite(),
                "must be positive",
            )?;
        }
        crate::error::ensure(
            Quantity::Start,
            opt.start,
            opt.start > 0.0 && opt.start < 0.5,
            "must lie in (0, 0.5) (a fraction of H)",
        )?;
        crate::error::ensure(
            Quantity::ThetaMax,
            opt.theta_max,
            opt.theta_max > 0.0 && opt.theta_max < 1.5,
            "must lie in (0, 1.5) rad",
        )?;
        let q = law_curvature(&mu)?;
        let zb = opt.start * h;
        let boundary = SlitFan {
            q,
            height: h,
            rs: opt.rs,
        };
        let solver = CharacteristicSolver {
            mu,
            hoop: opt.geometry == Geometry::Axisymmetric,
            height: h,
            zb,
            boundary,
            tol: opt.tol,
        };
        // eq:res is linear in x at z_b: the label where |theta_b| = theta_max.
        let slope = boundary.value(opt.rs + 1.0, zb) - boundary.value(opt.rs, zb);
        let half = opt.theta_max / slope.abs();
        let fan = solver.fan_about(opt.rs, half, FAN_CHARACTERISTICS, 0.999 * h, FAN_LEVELS);
        Ok(Forward {
            solver,
            fan,
            geometry: opt.geometry,
            q,
        })
    }

    /// The law's curvature q = -mu''(0)/mu(0) that set the boundary data.
    pub fn q(&self) -> f64 {
        self.q
    }

    /// The height z_b of the boundary data.
    pub fn start_height(&self) -> f64 {
        self.solver.zb
    }

    /// The breakdowns of the stored fan, lowest first: (z, what).
    pub fn breakdowns(&self) -> &[(f64, Breakdown)] {
        &self.fan.breakdowns
    }

    /// The stored fan of characteristics (labels are the h of each at z_b).
    pub fn fan(&self) -> &CharacteristicFan {
        &self.fan
    }

    /// The label of the characteristic through (h, z) to start Newton from:
    /// interpolated between the fan's characteristics that bracket h at the
    /// stored level nearest below z.
    fn guess(&self, h: f64, z: f64) -> Option<f64> {
        let k = self.fan.zs.partition_point(|zz| *zz <= z).saturating_sub(1);
        let cols = &self.fan.states;
        (0..cols.len() - 1).find_map(|i| match (cols[i][k], cols[i + 1][k]) {
            (Some(a), Some(b)) if a[0] <= h && h <= b[0] && b[0] > a[0] => {
                let t = (h - a[0]) / (b[0] - a[0]);
                Some(self.fan.x0s[i] + t * (self.fan.x0s[i + 1] - self.fan.x0s[i]))
            }
            _ => None,
        })
    }

    /// theta and its gradient at (h, z), or why the solution does not
    /// reach the point.
    pub fn jet(&self, h: f64, z: f64) -> std::result::Result<Jet2, Breakdown> {
        if z < self.solver.zb {
            return Err(Breakdown::BelowData {
                z,
                zb: self.solver.zb,
            });
        }
        if z >= self.solver.height {
            return Err(Breakdown::Surface {
                z,
                height: self.solver.height,
            });
        }
        let guess = self.guess(h, z).ok_or(Breakdown::Unreached { x: h, z })?;
        let (t, _) = self.label_jet(h, z, guess)?;
        Ok(t)
    }

    /// Newton on the label (the characteristic's h at z_b) from `guess`,
    /// then the jet from the characteristic's sensitivities.
    fn label_jet(&self, h: f64, z: f64, guess: f64) -> std::result::Result<(Jet2, f64), Breakdown> {
        let mut x0 = guess;
        for _ in 0..40 {
            let y = self.solver.trace(x0, z)?;
            let step = (y[0] - h) / y[2];
            x0 -= step;
            if !x0.is_finite() {
                break;
            }
            if step.abs() <= 1e-14 * (1.0 + x0.abs()) {
                let y = self.solver.trace(x0, z)?;
                return Ok((self.solver.jet_of_state(&y, z)?, x0));
            }
        }
        Err(Breakdown::Unreached { x: h, z })
    }

    /// The width exponent alpha near the bottom: the distance between the
    /// two sheets that leave the slit's fan at theta = +-0.03 rad (small angles, where
    /// eq:wide holds), fitted as
    /// z^alpha over z in [1e-5, 1e-3] H (a fan of its own from z_b = 1e-5
    /// H); `eq:wide` predicts 1/(1+q). With the fit range.
    pub fn width_exponent(&self) -> Option<(f64, [f64; 2])> {
        let h = self.solver.height;
        let range = [1e-5 * h, 1e-3 * h];
        let boundary = self.solver.boundary;
        let solver = CharacteristicSolver {
            mu: self.solver.mu.clone(),
            hoop: self.solver.hoop,
            height: h,
            zb: range[0],
            boundary,
            tol: self.solver.tol,
        };
        let rs = boundary.rs;
        let g = (boundary.value(rs + 1.0, range[0]) - boundary.value(rs, range[0])).abs();
        let t = 0.03;
        let fan = solver.fan_about(rs, 2.0 * t / g, 41, range[1], 400);
        let up = fan.level_curve(rs + t / g, 0);
        let down = fan.level_curve(rs - t / g, 0);
        if up.len() != down.len() || up.len() < 3 {
            return None;
        }
        let width: Vec<[f64; 2]> = up
            .iter()
            .zip(&down)
            .map(|(a, b)| [a[0] - b[0], a[1]])
            .collect();
        crate::studies::small_theta::fit_power_law(&width, range).map(|f| (f.0, range))
    }

    /// `n` sheets (integral curves of e1 through the fan, `level_curve`)
    /// started at mid-height at labels spread across the fan's surviving
    /// part.
    pub fn sheets(&self, n: usize) -> Vec<Vec<[f64; 2]>> {
        let k = self
            .fan
            .zs
            .partition_point(|z| *z <= 0.5 * self.solver.height)
            .saturating_sub(1);
        let xs: Vec<f64> = self
            .fan
            .states
            .iter()
            .filter_map(|c| c[k].map(|s| s[0]))
            .collect();
        let (Some(lo), Some(hi)) = (xs.first(), xs.last()) else {
            return Vec::new();
        };
        (0..n)
            .map(|i| lo + (hi - lo) * (i as f64 + 0.5) / n as f64)
            .map(|x| self.fan.level_curve(x, k))
            .filter(|c| c.len() > 1)
            .collect()
    }
}

impl Foliation for Forward {
    /// theta as a quadratic Taylor model about (h.re, z.re): the exact
    /// gradient, and the second derivatives by central differences of it.
    fn theta<D: DualF64>(&self, h: D, z: D) -> std::result::Result<D, Undefined> {
        let (h0, z0) = (h.re(), z.re());
        let t = self.jet(h0, z0)?;
        let g = |a: f64, b: f64| -> std::result::Result<[f64; 2], Undefined> {
            let j = self.jet(a, b)?;
            Ok(crate::ad::jet::grad2(j))
        };
        let d = 1e-4 * self.solver.height;
        let (hp, hm) = (g(h0 + d, z0)?, g(h0 - d, z0)?);
        let (zp, zm) = (g(h0, z0 + d)?, g(h0, z0 - d)?);
        let thh = (hp[0] - hm[0]) / (2.0 * d);
        let tzz = (zp[1] - zm[1]) / (2.0 * d);
        let thz = 0.5 * ((hp[1] - hm[1]) + (zp[0] - zm[0])) / (2.0 * d);
        let [th, tz] = crate::ad::jet::grad2(t);
        let (dh, dz) = (h - h0, z - z0);
        Ok(
            dh * th
                + dz * tz
                + (dh * dh * thh + dh * dz * (2.0 * thz) + dz * dz * tzz) * 0.5
                + t.re,
        )
    }

    fn theta_jet(&self, h: f64, z: f64) -> std::result::Result<Jet2, Undefined> {
        if self.geometry == Geometry::Axisymmetric && h <= 0.0 {
            return Err(Undefined::OnAxis { r: h });
        }
        Ok(self.jet(h, z)?)
    }
}
