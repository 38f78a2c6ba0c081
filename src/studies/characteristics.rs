//! `eq:full` beyond the small-angle limit, by the method of characteristics,
//! in the planar scene and in the axisymmetric cell.
//!
//! With m(theta) = d ln mu / d theta, `eq:full` is the quasi-linear equation
//! a theta_x + b theta_z = c with a = sin(theta) - m cos(theta),
//! b = cos(theta) + m sin(theta), c = sin(theta)/(H - z). In the
//! axisymmetric cell (nu = 1, tau = mu P, P = rho g (H - z); the e2
//! component of `eq:euler`, docs/theory.md "The forward problem") the same
//! holds with c = sin(theta)/(H - z) + 2 cos(theta)/r. Along its
//! characteristics, parametrised by z,
//! dx/dz = a/b, d theta/dz = c/b.
//! Each characteristic starts on boundary data theta_b(x0) at z = z_b near
//! the bottom. The sensitivities (dx/dx0, dtheta/dx0) are integrated with it
//! (the variational equations, Jacobians by AD), which gives
//! theta_x = theta_x0 / x_x0 and theta_z = (c - a theta_x)/b at any point.
//!
//! The solution breaks down where characteristics cross (x_x0 -> 0: theta
//! becomes multivalued), where they turn horizontal (b -> 0), where |theta|
//! leaves the range where the friction law is meaningful (mu <= 0), and it
//! cannot be continued to the free surface, where c is singular; the solver
//! reports each instead of returning numbers.

use crate::ad::DualF64;
use crate::error::Undefined;
use crate::expr::Expr;
use crate::kernel::frame::Jet2;
use crate::model::field::ScalarField;
use crate::numerics::ode::integrate_until;
use num_dual::{Derivative, Dual64, DualNum};

/// Where and why the characteristic solution ends.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(tag = "kind", rename_all = "snake_case"))]
pub enum Breakdown {
    /// Neighbouring characteristics cross: theta is multivalued (a shock).
    #[error("characteristics cross near z = {z:.4}: theta becomes multivalued")]
    Crossing {
        /// Height.
        z: f64,
    },
    /// The characteristic direction turns horizontal (b = 0).
    #[error("characteristics turn horizontal near z = {z:.4} (cos(theta) + m sin(theta) = 0)")]
    Horizontal {
        /// Height.
        z: f64,
    },
    /// mu(theta) <= 0, theta not finite, or the integration failed as theta grew.
    #[error("theta reaches {theta:.3} near z = {z:.4}: outside the friction law's range (mu <= 0) or the solution diverges")]
    OutOfRange {
        /// Height.
        z: f64,
        /// The angle reached.
        theta: f64,
    },
    /// The free surface z = H is singular for eq:full.
    #[error("z = {z:.4} is at or above the free surface H = {height}, where sin(theta)/(H - z) is singular")]
    Surface {
        /// Height.
        z: f64,
        /// H.
        height: f64,
    },
    /// Below the boundary data.
    #[error("z = {z:.4} is below the boundary data at z_b = {zb}: the region near the slit is not solved (not quasi-static there)")]
    BelowData {
        /// Height.
        z: f64,
        /// Where the data are given.
        zb: f64,
    },
    /// No characteristic from the data reaches the point.
    #[error("no characteristic from the boundary data reaches x = {x:.4} at z = {z:.4}")]
    Unreached {
        /// x.
        x: f64,
        /// z.
        z: f64,
    },
}

impl Breakdown {
    /// A short fixed description of the breakdown kind (no numbers), for the
    /// per-point status.
    pub fn summary(&self) -> &'static str {
        match self {
            Breakdown::Crossing { .. } => "the characteristic solution (characteristics cross)",
            Breakdown::Horizontal { .. } => {
                "the characteristic solution (characteristics turn horizontal)"
            }
            Breakdown::OutOfRange { .. } => {
                "the characteristic solution (theta outside the friction law's range)"
            }
            Breakdown::Surface { .. } => "the characteristic solution (at the free surface)",
            Breakdown::BelowData { .. } => "the characteristic solution (below the boundary data)",
            Breakdown::Unreached { .. } => {
                "the characteristic solution (no characteristic reaches the point)"
            }
        }
    }
}

/// True for a number > 0 (false for NaN).
fn positive(v: f64) -> bool {
    v > 0.0
}

/// A solver of `eq:full` (or, with `hoop`, its axisymmetric form) from
/// boundary data at z = z_b.
pub struct CharacteristicSolver<B> {
    /// mu(theta).
    pub mu: Expr,
    /// The axisymmetric cell's hoop term 2 cos(theta)/r in c (x is then r).
    pub hoop: bool,
    /// H.
    pub height: f64,
    /// Height of the boundary data.
    pub zb: f64,
    /// theta_b(x0) at z_b, as `value(x0, z_b)`.
    pub boundary: B,
    /// Integrator tolerance.
    pub tol: f64,
}

/// The characteristic through x0, at height z: (x, theta, dx/dx0, dtheta/dx0).
pub type CharState = [f64; 4];

impl<B: ScalarField> CharacteristicSolver<B> {
    /// m(theta) = d ln mu / d theta and the characteristic speeds (a/b, c/b)
    /// at (x, z), generic.
    fn speeds<D: DualF64>(&self, theta: D, x: D, z: f64) -> Option<(D, D)> {
        if !positive(self.mu.eval(&[theta.re()])) {
            return None;
        }
        // m as a function of theta to the order D carries: evaluate ln mu with
        // a nested dual so that d m/d theta is exact.
        let m = {
            let t = num_dual::Dual::from_re(theta).derivative();
            self.mu.eval(&[t]).ln().eps
        };
        let (s, c) = theta.sin_cos();
        let a = s - m * c;
        let b = c + m * s;
        let mut rhs = s / (self.height - z);
        if self.hoop {
            rhs += c * 2.0 / x;
        }
        Some((a / b, rhs / b))
    }

    /// The characteristic equations with their variational part: the state
    /// (x, theta) and its sensitivity to the label, d/dx0 of both.
    fn rhs(&self, z: f64, y: &CharState) -> CharState {
        use num_dual::DualSVec64;
        let th = DualSVec64::<2>::from_re(y[1]).derivative(0);
        let x = DualSVec64::<2>::from_re(y[0]).derivative(1);
        match self.speeds(th, x, z) {
            Some((fx, ft)) => {
                use nalgebra::Const;
                let gx = fx.eps.unwrap_generic(Const::<2>, Const::<1>);
                let gt = ft.eps.unwrap_generic(Const::<2>, Const::<1>);
                [
                    fx.re,
                    ft.re,
                    gx[0] * y[3] + gx[1] * y[2],
                    gt[0] * y[3] + gt[1] * y[2],
                ]
            }
            None => [f64::NAN; 4],
        }
    }

    fn check(&self, z: f64, y: &CharState) -> Option<Breakdown> {
        let th = y[1];
        let mu = self.mu.eval(&[th]);
        if !th.is_finite() || !positive(mu) {
            return Some(Breakdown::OutOfRange { z, theta: th });
        }
        let m = self.mu.eval(&[Dual64::from_re(th).derivative()]).ln().eps;
        if th.cos() + m * th.sin() <= 1e-3 {
            return Some(Breakdown::Horizontal { z });
        }
        // dx/dx0 starts at 1 on the data; its collapse means crossing.
        if y[2] <= 1e-3 {
            return Some(Breakdown::Crossing { z });
        }
        None
    }

    /// Integrate the characteristic from x0 at z_b up to `z`.
    pub fn trace(&self, x0: f64, z: f64) -> Result<CharState, Breakdown> {
        if z >= self.height {
            return Err(Breakdown::Surface {
                z,
                height: self.height,
            });
        }
        if z < self.zb {
            return Err(Breakdown::BelowData { z, zb: self.zb });
        }
        let b = self
            .boundary
            .value(Dual64::from_re(x0).derivative(), Dual64::from_re(self.zb));
        let y0 = [x0, b.re, 1.0, b.eps];
        if let Some(w) = self.check(self.zb, &y0) {
            return Err(w);
        }
        if z == self.zb {
            return Ok(y0);
        }
        let breakdown = std::cell::RefCell::new(None);
        let (traj, why, _) = integrate_until(
            |zz: f64, y: &CharState| self.rhs(zz, y),
            self.zb,
            z,
            y0,
            self.tol,
            2,
            |zz: f64, y: &CharState| {
                let w = self.check(zz, y);
                let msg = w.as_ref().map(|w| w.to_string());
                *breakdown.borrow_mut() = w;
                msg
            },
        );
        if let Some(w) = breakdown.into_inner() {
            return Err(w);
        }
        match (why, traj.last()) {
            (None, Some((_, y))) => Ok(*y),
            _ => Err(Breakdown::OutOfRange { z, theta: f64::NAN }),
        }
    }

    /// The characteristic label x0 whose characteristic passes through (x, z):
    /// Newton on x(x0; z) - x with the sensitivity dx/dx0 from `guess`, and,
    /// if that fails, bisection between the centre plane x0 = 0 (whose
    /// characteristic stays at x = 0 for data with theta_b(0) = 0) and x,
    /// where characteristics that break down count as overshooting.
    pub fn label(&self, x: f64, z: f64, guess: f64) -> Result<(f64, CharState), Breakdown> {
        if z >= self.height {
            return Err(Breakdown::Surface {
                z,
                height: self.height,
            });
        }
        if z < self.zb {
            return Err(Breakdown::BelowData { z, zb: self.zb });
        }
        let newton = |mut x0: f64| -> Option<(f64, CharState)> {
            for _ in 0..30 {
                let y = self.trace(x0, z).ok()?;
                let step = (y[0] - x) / y[2];
                x0 -= step;
                if !x0.is_finite() {
                    return None;
                }
                if step.abs() <= 1e-14 * (1.0 + x0.abs()) {
                    return self.trace(x0, z).ok().map(|y| (x0, y));
                }
            }
            None
        };
        if let Some(found) = newton(guess) {
            return Ok(found);
        }
        let sgn = if x >= 0.0 { 1.0 } else { -1.0 };
        let excess = |x0: f64| match self.trace(x0, z) {
            Ok(y) => (y[0] - x) * sgn,
            Err(_) => f64::INFINITY,
        };
        let (mut lo, mut hi) = (0.0, x);
        if excess(lo).is_nan() || excess(lo) > 0.0 {
            let last = self.trace(x, z).err();
            return Err(last.unwrap_or(Breakdown::Unreached { x, z }));
        }
        let mut k = 0;
        while excess(hi) < 0.0 && k < 60 {
            hi *= 2.0;
            k += 1;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if excess(mid) <= 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
            if (hi - lo).abs() <= 1e-9 * (1.0 + hi.abs()) {
                break;
            }
        }
        if let Some(found) = newton(lo) {
            return Ok(found);
        }
        // The point is beyond the last characteristic that survives: report why.
        Err(self
            .trace(hi, z)
            .err()
            .unwrap_or(Breakdown::Unreached { x, z }))
    }

    /// theta at (x, z) with its gradient, as a first-order jet (theta_x from
    /// the sensitivities, theta_z from the characteristic equation).
    pub fn jet(&self, x: f64, z: f64, guess: f64) -> Result<(Jet2, f64), Breakdown> {
        let (x0, y) = self.label(x, z, guess)?;
        Ok((self.jet_of_state(&y, z)?, x0))
    }

    /// theta with its gradient where the characteristic state `y` is at
    /// height z: theta_x from the sensitivities, theta_z from the
    /// characteristic equation.
    pub fn jet_of_state(&self, y: &CharState, z: f64) -> Result<Jet2, Breakdown> {
        let th = y[1];
        let tx = y[3] / y[2];
        let (fx, ft) = self
            .speeds(th, y[0], z)
            .ok_or(Breakdown::OutOfRange { z, theta: th })?;
        // Along the characteristic: dtheta/dz = theta_z + theta_x dx/dz.
        let tz = ft - tx * fx;
        let eps = Derivative::some(nalgebra::SVector::<f64, 2>::new(tx, tz));
        Ok(Jet2::new(th, eps))
    }
}

/// The undefined-point reason for a breakdown, so a characteristic solution
/// can be used wherever a per-point status is expected.
impl From<Breakdown> for Undefined {
    fn from(b: Breakdown) -> Self {
        Undefined::NonFinite { what: b.summary() }
    }
}

/// A fan of characteristics integrated once onto a common grid of heights,
/// so that theta(x, z) anywhere in the fan is an interpolation: at each
/// level the characteristics are ordered by their label x0, and theta and x
/// are cubic Hermite functions of x0 on each cell (values and the integrated
/// sensitivities dx/dx0, dtheta/dx0 give the slopes).
pub struct CharacteristicFan {
    /// The heights (log-spaced from z_b).
    pub zs: Vec<f64>,
    /// Labels x0 of the characteristics, ascending.
    pub x0s: Vec<f64>,
    /// state[i][k]: characteristic i at level k (None after its breakdown).
    pub states: Vec<Vec<Option<CharState>>>,
    /// Where the fan breaks down, lowest first: (z, what).
    pub breakdowns: Vec<(f64, Breakdown)>,
}

impl<B: ScalarField> CharacteristicSolver<B> {
    /// Integrate `n` characteristics with labels evenly spaced in
    /// [-x0_max, x0_max] onto `levels` heights log-spaced from z_b to `z_end`.
    ///
    /// `n` and `levels` are at least 2 (smaller values are raised to 2: a fan
    /// needs two characteristics and two levels to interpolate between).
    pub fn fan(&self, x0_max: f64, n: usize, z_end: f64, levels: usize) -> CharacteristicFan {
        self.fan_about(0.0, x0_max, n, z_end, levels)
    }

    /// [`CharacteristicSolver::fan`] with labels evenly spaced in
    /// [centre - x0_max, centre + x0_max] (the axisymmetric cell's slit at
    /// r = Rs).
    pub fn fan_about(
        &self,
        centre: f64,
        x0_max: f64,
        n: usize,
        z_end: f64,
        levels: usize,
    ) -> CharacteristicFan {
        let (n, levels) = (n.max(2), levels.max(2));
        let z_end = z_end.min(self.height * (1.0 - 1e-9));
        let (s0, s1) = (self.zb.ln(), z_end.ln());
        let zs: Vec<f64> = (0..levels)
            .map(|k| (s0 + (s1 - s0) * k as f64 / (levels - 1) as f64).exp())
            .collect();
        let x0s: Vec<f64> = (0..n)
            .map(|i| centre - x0_max + 2.0 * x0_max * i as f64 / (n - 1) as f64)
            .collect();
        let mut states = Vec::with_capacity(n);
        let mut breakdowns = Vec::new();
        for &x0 in &x0s {
            let b = self
                .boundary
                .value(Dual64::from_re(x0).derivative(), Dual64::from_re(self.zb));
            let y0 = [x0, b.re, 1.0, b.eps];
            let mut col = vec![None; levels];
            if let Some(w) = self.check(self.zb, &y0) {
                breakdowns.push((self.zb, w));
                states.push(col);
                continue;
            }
            let stopped = std::cell::RefCell::new(None);
            let (traj, why, _) = integrate_until(
                |s: f64, y: &CharState| {
                    let z = s.exp();
                    let d = self.rhs(z, y);
                    [d[0] * z, d[1] * z, d[2] * z, d[3] * z]
                },
                s0,
                s1,
                y0,
                self.tol,
                levels,
                |s: f64, y: &CharState| {
                    let w = self.check(s.exp(), y);
                    let msg = w.as_ref().map(|w| w.to_string());
                    if w.is_some() {
                        *stopped.borrow_mut() = w.map(|w| (s.exp(), w));
                    }
                    msg
                },
            );
            for (k, (_, y)) in traj.iter().enumerate() {
                col[k] = Some(*y);
            }
            if let Some(b) = stopped.into_inner() {
                breakdowns.push(b);
            } else if why.is_some() {
                let z = zs[traj.len().min(levels - 1)];
                let theta = traj.last().map(|(_, y)| y[1]).unwrap_or(f64::NAN);
                breakdowns.push((z, Breakdown::OutOfRange { z, theta }));
            }
            states.push(col);
        }
        // Crossings: x must increase with x0 at every level.
        for k in 0..levels {
            for i in 0..n - 1 {
                if let (Some(a), Some(b)) = (states[i][k], states[i + 1][k])
                    && b[0] <= a[0]
                {
                    breakdowns.push((zs[k], Breakdown::Crossing { z: zs[k] }));
                    for col in states.iter_mut().take(i + 2).skip(i) {
                        for s in col.iter_mut().skip(k) {
                            *s = None;
                        }
                    }
                }
            }
        }
        breakdowns.sort_by(|a, b| a.0.total_cmp(&b.0));
        CharacteristicFan {
            zs,
            x0s,
            states,
            breakdowns,
        }
    }
}

/// The cubic Hermite interpolant on a cell of width `h` with values p0, p1
/// and slopes m0, m1 at its ends: (value, derivative) at t in [0, 1].
pub(crate) fn hermite(p0: f64, m0: f64, p1: f64, m1: f64, h: f64, t: f64) -> (f64, f64) {
    let (t2, t3) = (t * t, t * t * t);
    let v = (2.0 * t3 - 3.0 * t2 + 1.0) * p0
        + (t3 - 2.0 * t2 + t) * h * m0
        + (-2.0 * t3 + 3.0 * t2) * p1
        + (t3 - t2) * h * m1;
    let d = ((6.0 * t2 - 6.0 * t) * p0
        + (3.0 * t2 - 4.0 * t + 1.0) * h * m0
        + (-6.0 * t2 + 6.0 * t) * p1
        + (3.0 * t2 - 2.0 * t) * h * m1)
        / h;
    (v, d)
}

impl CharacteristicFan {
    /// theta at x on level k, or None outside the surviving part of the fan.
    pub fn theta_at(&self, x: f64, k: usize) -> Option<f64> {
        let n = self.x0s.len();
        let i = (0..n - 1).find(|&i| match (self.states[i][k], self.states[i + 1][k]) {
            (Some(a), Some(b)) => a[0] <= x && x <= b[0],
            _ => false,
        })?;
        let (a, b) = (self.states[i][k]?, self.states[i + 1][k]?);
        let h = self.x0s[i + 1] - self.x0s[i];
        // Solve x(t) = x on the cell, then theta(t).
        let mut t = (x - a[0]) / (b[0] - a[0]);
        for _ in 0..30 {
            let (xv, dx) = hermite(a[0], a[2], b[0], b[2], h, t);
            if dx <= 0.0 {
                break;
            }
            let step = (xv - x) / (dx * h);
            t = (t - step).clamp(0.0, 1.0);
            if step.abs() < 1e-15 {
                break;
            }
        }
        Some(hermite(a[1], a[3], b[1], b[3], h, t).0)
    }

    /// The level curve through x at level `k0`, traced up and down the grid
    /// with Heun's method; stops where it leaves the surviving fan.
    pub fn level_curve(&self, x: f64, k0: usize) -> Vec<[f64; 2]> {
        let mut up = vec![[x, self.zs[k0]]];
        let mut down = Vec::new();
        for dir in [1i64, -1] {
            let (mut xk, mut k) = (x, k0 as i64);
            loop {
                let kn = k + dir;
                if kn < 0 || kn as usize >= self.zs.len() {
                    break;
                }
                let (ku, kv) = (k as usize, kn as usize);
                let dz = self.zs[kv] - self.zs[ku];
                let Some(t0) = self.theta_at(xk, ku) else {
                    break;
                };
                let pred = xk + dz * t0.tan();
                let Some(t1) = self.theta_at(pred, kv) else {
                    break;
                };
                xk += 0.5 * dz * (t0.tan() + t1.tan());
                k = kn;
                if dir > 0 {
                    up.push([xk, self.zs[kv]]);
                } else {
                    down.push([xk, self.zs[kv]]);
                }
            }
        }
        let mut out: Vec<[f64; 2]> = down.into_iter().rev().collect();
        out.extend(up);
        out
    }
}
