//! Unger's centre curve: the level curves of the Couette cell with constant
//! mu, nu = 1 and hydrostatic pressure obey `eq:alpha`,
//! r'' = (1 + r'^2)(2/r + r'/(H - z)), the Euler-Lagrange equation of Unger's
//! torque functional `eq:26`, f[r] = int_0^H (H - z) r^2 sqrt(1 + r'^2) dz.
//!
//! The free surface z = H is a singular point of the ODE. Regular solutions
//! have r'(H) = 0; in s = H - z they start as r = Rc + s^2/(2 Rc) + O(s^5)
//! (the s^3 and s^4 coefficients vanish), so the solver starts on that series
//! at a small s0, integrates down to the bottom with the adaptive Dormand-Prince 5(4) integrator of `numerics::ode`, and shoots on the
//! surface radius Rc until r(0) = Rs. Every root is found; the one with the
//! least torque is Unger's curve. Where r(0) > Rs for every Rc in (0, Rs) no
//! band reaches the surface and the solver says so.

use crate::ad::DualF64;
use crate::error::ensure;
use crate::numerics::ode::integrate;
use crate::quantity::Quantity;
use num_dual::{Dual, Dual2_64, Dual64};

/// Right-hand side of `eq:alpha`, r'' as a function of (z, r, r'), generic.
#[inline]
pub fn alpha_rhs<D: DualF64>(z: D, r: D, p: D, height: f64) -> D {
    (p * p + 1.0) * (r.recip() * 2.0 + p / (-z + height))
}

/// Unger's Lagrangian L(z, r, r') = (H - z) r^2 sqrt(1 + r'^2) (`eq:26`).
#[inline]
pub fn lagrangian<D: DualF64>(z: D, r: D, p: D, height: f64) -> D {
    (-z + height) * r * r * (p * p + 1.0).sqrt()
}

/// A trial curve r(z), generic so AD can differentiate it.
pub trait Curve {
    /// r at height z.
    fn r<D: DualF64>(&self, z: D) -> D;
}

/// The Euler-Lagrange expression d/dz (dL/dr') - dL/dr of `eq:26` along a
/// trial curve at height z, by AD on the Lagrangian: nothing is derived by hand.
pub fn euler_lagrange<C: Curve>(curve: &C, z: f64, height: f64) -> f64 {
    let c = curve.r(Dual2_64::from_re(z).derivative());
    let (r, p, pp) = (c.re, c.v1, c.v2);
    // Outer dual: total derivative along the curve in z.
    let zo = Dual64::new(z, 1.0);
    let ro = Dual64::new(r, p);
    let po = Dual64::new(p, pp);
    // Inner dual: partial derivative with respect to r'.
    let l_p = lagrangian(
        Dual::from_re(zo),
        Dual::from_re(ro),
        Dual::from_re(po).derivative(),
        height,
    )
    .eps;
    let l_r = lagrangian(
        Dual64::from_re(z),
        Dual64::new(r, 1.0),
        Dual64::from_re(p),
        height,
    )
    .eps;
    l_p.eps - l_r
}

/// The residual r'' - (1 + r'^2)(2/r + r'/(H - z)) of `eq:alpha` along a trial curve.
pub fn alpha_residual<C: Curve>(curve: &C, z: f64, height: f64) -> f64 {
    let c = curve.r(Dual2_64::from_re(z).derivative());
    c.v2 - alpha_rhs(z, c.re, c.v1, height)
}

/// The factor that turns the Euler-Lagrange expression into the `eq:alpha`
/// residual: EL (1 + r'^2)^(3/2) / ((H - z) r^2) = r'' - (1 + r'^2)(2/r + r'/(H - z)).
pub fn euler_lagrange_factor(z: f64, r: f64, p: f64, height: f64) -> f64 {
    (1.0 + p * p).powf(1.5) / ((height - z) * r * r)
}

/// Solver settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UngerOptions {
    /// Relative and absolute tolerance of the integrator.
    pub tol: f64,
    /// Series start s0 = `series_start` H below the surface.
    pub series_start: f64,
    /// Points of the returned curve.
    pub samples: usize,
}

impl Default for UngerOptions {
    fn default() -> Self {
        UngerOptions {
            tol: 1e-11,
            series_start: 1e-4,
            samples: 201,
        }
    }
}

/// Unger's centre curve for one filling height.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct UngerSolution {
    /// Filling height H.
    pub height: f64,
    /// Slit radius Rs.
    pub rs: f64,
    /// Surface radius R_c = r(H).
    pub rc: f64,
    /// r'(0).
    pub slope_at_bottom: f64,
    /// Unger's torque functional f[r] (`eq:26`).
    pub torque: f64,
    /// Fenistein's empirical law at this H and Rs, Rs (1 - (H/Rs)^(5/2)), for comparison.
    pub fenistein_rc: f64,
    /// Other roots of the shooting problem, (Rc, torque), if any.
    pub other_roots: Vec<[f64; 2]>,
    /// The curve, [[z, r], ...], z ascending.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Vec::is_empty"))]
    pub curve: Vec<[f64; 2]>,
    /// r'(z) at the curve's points.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub slope: Vec<f64>,
}

/// Why there is no centre curve.
#[derive(Debug, thiserror::Error)]
pub enum UngerError {
    /// No band reaches the free surface for this H/Rs.
    #[error("no shear band reaches the free surface for H/Rs = {ratio:.4}: every centre curve regular at the surface (eq:alpha for constant mu, the least-torque curve of mu(theta) otherwise) ends outside the slit (r(0) - Rs >= {min_gap:.3e} > 0); the shear zone closes below the surface, in a dome where one exists")]
    NoBand {
        /// H/Rs.
        ratio: f64,
        /// The smallest r(0) - Rs found.
        min_gap: f64,
    },
    /// No dome (a shear surface from the slit that closes on the axis below
    /// the surface) exists for this H/Rs.
    #[error("no dome for H/Rs = {ratio:.4}: no surface from the axis below the free surface reaches the bottom at the slit")]
    NoDome {
        /// H/Rs.
        ratio: f64,
    },
    /// No shear surface from the slit touches the inner wall below the surface.
    #[error("no shear surface from the slit touches the inner wall for H/Rs = {ratio:.4}")]
    NoWallContact {
        /// H/Rs.
        ratio: f64,
    },
    /// The friction law fails Legendre's condition g'' = (mu + mu'')
    /// cos^3(theta) > 0 at this sheet angle: the torque has no smooth
    /// minimiser (a zig-zag lowers it).
    #[error("no smooth centre curve: Legendre's condition mu + mu'' > 0 fails at the sheet angle theta = {theta:.4} rad (g''/g = {margin:.3e}) on the curves that would reach the slit, and a zig-zag of sheets lowers the torque there (for mu0 (1 - q theta^2/2), mu + mu'' = mu0 (1 - q - q theta^2/2): at theta = 0 for every q >= 1)")]
    NoMinimum {
        /// The sheet angle where the condition fails.
        theta: f64,
        /// g''/g there.
        margin: f64,
    },
    /// The friction law lets no surface leave the axis regularly: no angle
    /// between the horizontal and the vertical has d/dphi (mu / sin(phi)) =
    /// 0, so the least-torque dome would have a flat top (not solved).
    #[error("no regular dome: a surface can leave the axis only at an angle where d(mu/sin(phi))/dphi = 0, and this law has none between the horizontal and the vertical (mu'(theta) = {dmu:.4e} at the horizontal, theta = -pi/2); its friction has a corner at the horizontal, so the least-torque dome would have a flat top, which is not solved (a law smooth across the horizontal, e.g. with sin(theta)^2 in place of theta^2, has a regular dome)")]
    SingularApex {
        /// mu'(theta) at theta = -pi/2.
        dmu: f64,
    },
    /// Bad parameters (nothing was integrated).
    #[error(transparent)]
    Input(#[from] crate::error::Error),
    /// The integration failed after the shooting roots were found.
    #[error("{0}")]
    Failed(&'static str),
}

#[cfg(feature = "serde")]
impl serde::Serialize for UngerError {
    /// As the derived form would be: `{"NoBand": {"ratio": .., "min_gap": ..}}`,
    /// other errors as `{"Input": "message"}` / `{"Failed": "message"}`.
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStructVariant;
        match self {
            UngerError::NoBand { ratio, min_gap } => {
                let mut v = s.serialize_struct_variant("UngerError", 0, "NoBand", 2)?;
                v.serialize_field("ratio", ratio)?;
                v.serialize_field("min_gap", min_gap)?;
                v.end()
            }
            UngerError::Input(e) => {
                s.serialize_newtype_variant("UngerError", 1, "Input", &e.to_string())
            }
            UngerError::Failed(m) => s.serialize_newtype_variant("UngerError", 2, "Failed", m),
            UngerError::NoDome { ratio } => {
                let mut v = s.serialize_struct_variant("UngerError", 3, "NoDome", 1)?;
                v.serialize_field("ratio", ratio)?;
                v.end()
            }
            UngerError::NoWallContact { ratio } => {
                let mut v = s.serialize_struct_variant("UngerError", 4, "NoWallContact", 1)?;
                v.serialize_field("ratio", ratio)?;
                v.end()
            }
            UngerError::SingularApex { dmu } => {
                let mut v = s.serialize_struct_variant("UngerError", 6, "SingularApex", 1)?;
                v.serialize_field("dmu", dmu)?;
                v.end()
            }
            UngerError::NoMinimum { theta, margin } => {
                let mut v = s.serialize_struct_variant("UngerError", 5, "NoMinimum", 2)?;
                v.serialize_field("theta", theta)?;
                v.serialize_field("margin", margin)?;
                v.end()
            }
        }
    }
}

struct Shot {
    /// r(z = 0) - Rs.
    gap: f64,
    torque: f64,
    /// (z, r, r') from the surface down.
    path: Vec<(f64, [f64; 3])>,
}

/// Integrate from the surface with radius rc down to z = 0.
fn shoot(rc: f64, height: f64, rs: f64, opt: &UngerOptions, samples: usize) -> Option<Shot> {
    let s0 = opt.series_start * height;
    // Series: r = rc + s^2/(2 rc), q = dr/ds = s/rc; torque from 0 to s0 ~ rc^2 s0^2 / 2.
    let y0 = [rc + s0 * s0 / (2.0 * rc), s0 / rc, rc * rc * s0 * s0 / 2.0];
    let f = |s: f64, y: &[f64; 3]| {
        let (r, q) = (y[0], y[1]);
        [
            q,
            (1.0 + q * q) * (2.0 / r - q / s),
            s * r * r * (1.0 + q * q).sqrt(),
        ]
    };
    let out = integrate(f, s0, height, y0, opt.tol, samples).ok()?;
    let last = out.last()?.1;
    if out.iter().any(|(_, y)| y[0] <= 0.0) {
        return None;
    }
    let mut path: Vec<(f64, [f64; 3])> = vec![(height, [rc, 0.0, 0.0])];
    path.extend(out.iter().map(|(s, y)| (height - s, [y[0], -y[1], y[2]])));
    Some(Shot {
        gap: last[0] - rs,
        torque: last[2],
        path,
    })
}

/// Solve for Unger's centre curve at filling height `height` and slit radius `rs`.
pub fn solve(height: f64, rs: f64, opt: &UngerOptions) -> Result<UngerSolution, UngerError> {
    check_inputs(height, rs, opt)?;
    let gap = |rc: f64| shoot(rc, height, rs, opt, 2).map(|s| s.gap);
    let (roots, min_gap) = shooting_roots(&gap, rs);
    if roots.is_empty() {
        return Err(UngerError::NoBand {
            ratio: height / rs,
            min_gap,
        });
    }
    let mut shots: Vec<(f64, Shot)> = roots
        .iter()
        .filter_map(|&rc| shoot(rc, height, rs, opt, opt.samples).map(|s| (rc, s)))
        .collect();
    shots.sort_by(|a, b| a.1.torque.total_cmp(&b.1.torque));
    let Some((rc, best)) = shots.first() else {
        return Err(UngerError::Failed(
            "the shooting roots could not be re-integrated",
        ));
    };
    let other_roots = shots[1..].iter().map(|(rc, s)| [*rc, s.torque]).collect();
    let mut pts: Vec<(f64, [f64; 3])> = best.path.clone();
    pts.reverse();
    Ok(UngerSolution {
        height,
        rs,
        rc: *rc,
        slope_at_bottom: pts[0].1[1],
        torque: best.torque,
        fenistein_rc: fenistein_rc(height, rs),
        other_roots,
        curve: pts.iter().map(|(z, y)| [*z, y[0]]).collect(),
        slope: pts.iter().map(|(_, y)| y[1]).collect(),
    })
}

/// Every root in Rc in (0, Rs) of a shooting gap r(0) - Rs, and the
/// smallest gap seen (for the message when there is none). Sign changes
/// between log-spaced samples are refined by regula falsi; near the fold
/// both roots can fall between two samples, so every sampled local minimum
/// of a positive gap is bracketed and minimised before concluding, and a
/// negative minimum splits its bracket into two roots.
pub(crate) fn shooting_roots(gap: &dyn Fn(f64) -> Option<f64>, rs: f64) -> (Vec<f64>, f64) {
    let samples = scan_gap(gap, rs);
    let mut roots = Vec::new();
    for w in samples.windows(2) {
        if let ((a, Some(ga)), (b, Some(gb))) = (w[0], w[1]) {
            if ga == 0.0 {
                roots.push(a);
            } else if ga.signum() != gb.signum()
                && let Some(r) = refine(gap, a, b, ga)
            {
                roots.push(r);
            }
        }
    }
    let mut min_gap = f64::INFINITY;
    for (lo, mid, hi) in local_minima(&samples) {
        let Some((m, gm)) = golden_min(gap, lo, mid, hi) else {
            continue;
        };
        min_gap = min_gap.min(gm);
        if gm < 0.0 {
            for (a, b) in [(lo, m), (m, hi)] {
                if let Some(ga) = gap(a)
                    && let Some(r) = refine(gap, a, b, ga)
                {
                    roots.push(r);
                }
            }
        }
    }
    let sampled = samples
        .iter()
        .filter_map(|(_, g)| *g)
        .fold(f64::INFINITY, f64::min);
    (roots, min_gap.min(sampled))
}

pub(crate) fn check_inputs(height: f64, rs: f64, opt: &UngerOptions) -> Result<(), UngerError> {
    ensure(Quantity::Height, height, height > 0.0, "must be positive")?;
    ensure(Quantity::Rs, rs, rs > 0.0, "must be positive")?;
    ensure(
        Quantity::Tol,
        opt.tol,
        opt.tol > 0.0 && opt.tol < 1e-2,
        "the integrator tolerance must lie in (0, 1e-2)",
    )?;
    Ok(())
}

/// r(0) - Rs sampled over surface radii Rc: u = 1 - Rc/Rs log-spaced over
/// [1e-13, 1) (the roots sit near u ~ (H/Rs)^2/2), Rc descending.
fn scan_gap(gap: &dyn Fn(f64) -> Option<f64>, rs: f64) -> Vec<(f64, Option<f64>)> {
    let n = 120;
    (0..n)
        .map(|i| {
            let u = 10f64.powf(-13.0 + 13.0 * i as f64 / (n - 1) as f64) * 0.999;
            (rs * (1.0 - u), gap(rs * (1.0 - u)))
        })
        .collect()
}

/// The smallest r(0) - Rs over all surface radii at this filling height, and
/// the Rc where it is taken: negative where open bands exist (two roots on
/// either side), positive above the fold. Every sampled local minimum is
/// refined by golden-section search.
pub fn min_gap(height: f64, rs: f64, opt: &UngerOptions) -> Result<(f64, f64), UngerError> {
    check_inputs(height, rs, opt)?;
    let gap = |rc: f64| shoot(rc, height, rs, opt, 2).map(|s| s.gap);
    let samples = scan_gap(&gap, rs);
    let mut best = samples
        .iter()
        .filter_map(|&(rc, g)| g.map(|g| (rc, g)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or(UngerError::Failed("no curve of eq:alpha reached z = 0"))?;
    for (a, m, b, _) in sampled_minima(&samples) {
        if let Some(found) = golden_min(&gap, a, m, b)
            && found.1 < best.1
        {
            best = found;
        }
    }
    Ok(best)
}

/// The largest H/Rs at which an open band (a curve of eq:alpha from the
/// surface to the slit) exists: the root in H of [`min_gap`], at the fold
/// where the band's two roots merge. Refined until successive brackets agree
/// to 1e-9 Rs.
pub fn open_band_limit(rs: f64, opt: &UngerOptions) -> Result<f64, UngerError> {
    let g = |h: f64| min_gap(h * rs, rs, opt).ok().map(|(_, gap)| gap);
    let (lo, hi) = (0.70, 0.78);
    let glo = g(lo).ok_or(UngerError::Failed("eq:alpha failed at H/Rs = 0.70"))?;
    if g(hi).is_none_or(|ghi| glo.signum() == ghi.signum()) {
        return Err(UngerError::Failed(
            "the open band's existence limit is not bracketed by H/Rs in [0.70, 0.78]",
        ));
    }
    refine(&g, lo, hi, glo).ok_or(UngerError::Failed("eq:alpha failed near the fold"))
}

/// Sampled local minima of the gap, as (left, middle, right) radii and the
/// middle's gap: three neighbouring samples, all defined, whose middle is
/// no larger than either neighbour.
fn sampled_minima(
    samples: &[(f64, Option<f64>)],
) -> impl Iterator<Item = (f64, f64, f64, f64)> + '_ {
    samples.windows(3).filter_map(|w| match (w[0], w[1], w[2]) {
        ((a, Some(ga)), (m, Some(gm)), (b, Some(gb))) if gm <= ga && gm <= gb => {
            Some((a, m, b, gm))
        }
        _ => None,
    })
}

/// Sampled local minima of a positive gap, as (left, middle, right) radii:
/// the places where two roots could hide between neighbouring samples.
fn local_minima(samples: &[(f64, Option<f64>)]) -> Vec<(f64, f64, f64)> {
    sampled_minima(samples)
        .filter(|&(_, _, _, gm)| gm > 0.0)
        .map(|(a, m, b, _)| (a, m, b))
        .collect()
}

/// Golden-section minimisation of `g` on the bracket (a, b) with interior
/// point m where g(m) <= g(a), g(b); returns (argmin, min), or None where
/// the integration fails inside the bracket.
fn golden_min(g: &dyn Fn(f64) -> Option<f64>, a: f64, m: f64, b: f64) -> Option<(f64, f64)> {
    const W: f64 = 0.381_966_011_250_105_1; // 2 - golden ratio
    let (mut a, mut b) = (a.min(b), a.max(b));
    let (mut x, mut gx) = (m, g(m)?);
    while b - a > 1e-13 * x.abs() {
        // Probe the larger of the two sub-intervals.
        let left = x - a > b - x;
        let y = if left {
            x - W * (x - a)
        } else {
            x + W * (b - x)
        };
        let gy = g(y)?;
        if gy < gx {
            if left {
                b = x;
            } else {
                a = x;
            }
            (x, gx) = (y, gy);
        } else if left {
            a = y;
        } else {
            b = y;
        }
    }
    Some((x, gx))
}

/// Bracketed root refinement (Illinois variant of regula falsi).
pub(crate) fn refine(
    g: &dyn Fn(f64) -> Option<f64>,
    mut a: f64,
    mut b: f64,
    mut ga: f64,
) -> Option<f64> {
    let mut gb = g(b)?;
    let mut side = 0i32;
    for _ in 0..200 {
        let c = (a * gb - b * ga) / (gb - ga);
        let c = if c.is_finite() && c > a.min(b) && c < a.max(b) {
            c
        } else {
            0.5 * (a + b)
        };
        let gc = g(c)?;
        if gc == 0.0 || (b - a).abs() <= 4.0 * f64::EPSILON * c.abs() {
            return Some(c);
        }
        if gc.signum() == gb.signum() {
            b = c;
            gb = gc;
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            ga = gc;
            if side == 1 {
                gb *= 0.5;
            }
            side = 1;
        }
    }
    Some(0.5 * (a + b))
}

/// Fenistein's empirical law for the surface position, 1 - Rc/Rs = (H/Rs)^(5/2).
pub fn fenistein_rc(height: f64, rs: f64) -> f64 {
    rs * (1.0 - (height / rs).powf(2.5))
}

/// Naive integration of `eq:alpha` upward from the bottom with classical RK4:
/// `steps` equal steps from (z, r, r') = (0, Rs, `slope0`) to `z_end`.
/// Returns (r, r') at `z_end`. Below the surface this follows the centre
/// curve to RK4's accuracy; see [`naive_slope_at_surface`] for what happens
/// when it is run into the surface.
pub fn naive_shot(height: f64, rs: f64, slope0: f64, z_end: f64, steps: usize) -> (f64, f64) {
    alpha_rk4(height, 0.0, rs, slope0, z_end / steps as f64, steps)
}

/// Naive integration of `eq:alpha` upward from the bottom with classical RK4,
/// straight into the singular surface ([`naive_shot`] with `z_end` = H).
/// Returns r'(z) at the last step it reached; used to show why the solver
/// starts on the series at the surface.
pub fn naive_slope_at_surface(height: f64, rs: f64, slope0: f64, steps: usize) -> f64 {
    naive_shot(height, rs, slope0, height, steps).1
}

/// `steps` classical RK4 steps of size `dz` for `eq:alpha` from (z, r, r');
/// returns (r, r') at the end.
fn alpha_rk4(height: f64, mut z: f64, mut r: f64, mut p: f64, dz: f64, steps: usize) -> (f64, f64) {
    let f = |z: f64, r: f64, p: f64| alpha_rhs(z, r, p, height);
    for _ in 0..steps {
        let k1 = (p, f(z, r, p));
        let k2 = (
            p + 0.5 * dz * k1.1,
            f(z + 0.5 * dz, r + 0.5 * dz * k1.0, p + 0.5 * dz * k1.1),
        );
        let k3 = (
            p + 0.5 * dz * k2.1,
            f(z + 0.5 * dz, r + 0.5 * dz * k2.0, p + 0.5 * dz * k2.1),
        );
        let k4 = (p + dz * k3.1, f(z + dz, r + dz * k3.0, p + dz * k3.1));
        r += dz / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        p += dz / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        z += dz;
    }
    (r, p)
}

/// Unger's centre curve as a smooth function r0(z) that AD can differentiate:
/// r0 and r0' are integrated (RK4, tiny steps) from the nearest stored node,
/// and the higher derivatives follow from the ODE itself (r0'' = `eq:alpha`,
/// r0''' by AD of its right-hand side). Exact for dual types carrying up to
/// third derivatives, which is all this crate uses; valid for 0 <= z < H.
#[derive(Clone, Debug)]
pub struct CenterCurve {
    height: f64,
    nodes: Vec<(f64, f64, f64)>,
}

impl CenterCurve {
    /// Build from a solution (its stored curve and slopes are the nodes).
    pub fn new(sol: &UngerSolution) -> Self {
        let nodes = sol
            .curve
            .iter()
            .zip(&sol.slope)
            .map(|(c, p)| (c[0], c[1], *p))
            .collect();
        CenterCurve {
            height: sol.height,
            nodes,
        }
    }

    /// (r0, r0') at z by RK4 from the nearest node below H.
    pub fn state(&self, z: f64) -> (f64, f64) {
        let idx = self
            .nodes
            .partition_point(|n| n.0 <= z)
            .saturating_sub(1)
            .min(self.nodes.len().saturating_sub(2));
        let (z0, r, p) = self.nodes[idx];
        let total = z - z0;
        let n = ((total.abs() / (self.height * 1e-4)).ceil() as usize).max(1);
        alpha_rk4(self.height, z0, r, p, total / n as f64, n)
    }
}

impl Curve for CenterCurve {
    fn r<D: DualF64>(&self, z: D) -> D {
        let z0 = z.re();
        let (r, p) = self.state(z0);
        let r2 = alpha_rhs(z0, r, p, self.height);
        let r3 = alpha_rhs(
            Dual64::new(z0, 1.0),
            Dual64::new(r, p),
            Dual64::new(p, r2),
            self.height,
        )
        .eps;
        let dz = z - z0;
        // Truncated Taylor series; dz is nilpotent of order D::NDERIV + 1.
        let mut out = D::from(r);
        let mut term = D::from(1.0);
        for (k, c) in [p, r2 / 2.0, r3 / 6.0].iter().enumerate() {
            if k >= D::NDERIV {
                break;
            }
            term *= dz;
            out += term * *c;
        }
        out
    }
}

/// A Chebyshev interpolant of a curve r(z) on [z0, z1], built from values
/// only. Used to judge how well a numerical solution satisfies `eq:alpha`
/// without taking its second derivative from the equation itself.
#[derive(Clone, Debug)]
pub struct ChebyshevCurve {
    z0: f64,
    z1: f64,
    coeffs: Vec<f64>,
}

impl ChebyshevCurve {
    /// Interpolate `f` at `n` Chebyshev points of [z0, z1].
    pub fn fit(f: impl Fn(f64) -> f64, z0: f64, z1: f64, n: usize) -> Self {
        let n = n.max(2);
        let pi = std::f64::consts::PI;
        let vals: Vec<f64> = (0..n)
            .map(|k| {
                let t = (pi * (k as f64 + 0.5) / n as f64).cos();
                f(0.5 * (z0 + z1) + 0.5 * (z1 - z0) * t)
            })
            .collect();
        let coeffs = (0..n)
            .map(|j| {
                2.0 / n as f64
                    * vals
                        .iter()
                        .enumerate()
                        .map(|(k, v)| v * (pi * j as f64 * (k as f64 + 0.5) / n as f64).cos())
                        .sum::<f64>()
            })
            .collect();
        ChebyshevCurve { z0, z1, coeffs }
    }
}

impl Curve for ChebyshevCurve {
    fn r<D: DualF64>(&self, z: D) -> D {
        // Clenshaw recurrence in t = (2z - z0 - z1)/(z1 - z0).
        let t = (z * 2.0 - (self.z0 + self.z1)) / (self.z1 - self.z0);
        let (mut b1, mut b2) = (D::from(0.0), D::from(0.0));
        for &c in self.coeffs.iter().skip(1).rev() {
            let b0 = t * b1 * 2.0 - b2 + c;
            b2 = b1;
            b1 = b0;
        }
        t * b1 - b2 + self.coeffs[0] * 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::{
        fenistein_rc, golden_min, local_minima, refine, sampled_minima, scan_gap, solve,
        UngerOptions,
    };
    use std::cell::Cell;

    /// The series start of the torque, rc^2 s0^2 / 2 from the surface to s0,
    /// is right to O(s0^4): the torque does not depend on where the series
    /// hands over to the integrator. A start wrong by a factor of 2 moves
    /// the torque by about 1e-6 of itself at s0 = 1e-3 H, and not by more
    /// than 1e-9 when it is right (mutation testing, docs/reliability.md).
    #[test]
    fn the_torque_does_not_depend_on_the_series_start() {
        let torque = |series_start: f64| {
            let opt = UngerOptions {
                series_start,
                ..UngerOptions::default()
            };
            solve(0.5, 1.0, &opt).unwrap().torque
        };
        let (near, far) = (torque(1e-5), torque(1e-3));
        let rel = (far - near).abs() / near.abs();
        assert!(
            rel < 1e-9,
            "torque {near} at s0 = 1e-5 H, {far} at 1e-3 H: {rel:.2e}"
        );
    }

    /// The Illinois steps converge superlinearly: a broken step is rescued
    /// by the bisection fallback and the iteration cap, so only the number
    /// of evaluations shows it (mutation testing, docs/reliability.md).
    #[test]
    fn refine_converges_in_few_evaluations() {
        for (f, root) in [
            (&(|x: f64| x.exp() - 2.0) as &dyn Fn(f64) -> f64, 2f64.ln()),
            (&|x: f64| 1.0 / (0.5 + x) - 0.9, 1.0 / 0.9 - 0.5),
        ] {
            let calls = Cell::new(0);
            let g = |x: f64| {
                calls.set(calls.get() + 1);
                Some(f(x))
            };
            let r = refine(&g, 0.0, 1.5, f(0.0)).unwrap();
            assert!((r - root).abs() <= 8.0 * f64::EPSILON, "{r} against {root}");
            // 14 and 10 evaluations; bisection from 1.5 to 8 eps takes about 50.
            assert!(calls.get() <= 20, "{} evaluations", calls.get());
        }
    }

    #[test]
    fn fenistein_law_scales_with_rs() {
        // 1 - Rc/Rs = (H/Rs)^(5/2): the same H/Rs gives the same Rc/Rs.
        let (a, b) = (fenistein_rc(0.3, 1.0), fenistein_rc(0.6, 2.0));
        assert!((a - (1.0 - 0.3f64.powf(2.5))).abs() < 1e-15, "{a}");
        assert!((b - 2.0 * a).abs() < 1e-15, "{b} against {}", 2.0 * a);
    }

    #[test]
    fn refine_returns_the_bracket_when_the_tolerance_cannot_be_met() {
        // A step at 0: every secant point is a midpoint that never hits 0,
        // and a tolerance relative to |c| is never met, so all 200 steps run
        // and the answer is the middle of a bracket about 2^-200 wide.
        let step = |x: f64| {
            Some(if x > 0.0 {
                1.0
            } else if x < 0.0 {
                -1.0
            } else {
                0.0
            })
        };
        let r = refine(&step, -1.0, 2.0, -1.0).unwrap();
        assert!(r.abs() < 1e-55, "{r}");
    }

    /// The sampled minima: defined triples whose middle is no larger than
    /// either neighbour (a tie counts), and of those the positive ones.
    #[test]
    fn sampled_minima_are_the_defined_valleys_and_local_minima_the_positive_ones() {
        let samples = [
            (9.0, Some(3.0)),
            (8.0, Some(1.0)), // a valley
            (7.0, Some(2.0)),
            (6.0, None),
            (5.0, Some(0.5)),
            (4.0, Some(-1.0)), // a negative valley
            (3.0, Some(0.0)),
            (2.0, Some(4.0)),
            (1.5, Some(0.0)), // a valley at exactly 0
            (1.0, Some(3.0)),
            (0.9, Some(3.0)), // a tie with its left neighbour
            (0.8, Some(3.5)),
            (0.7, Some(3.4)), // descending, not a valley
            (0.6, Some(3.3)),
        ];
        let all: Vec<(f64, f64, f64, f64)> = sampled_minima(&samples).collect();
        assert_eq!(
            all,
            [
                (9.0, 8.0, 7.0, 1.0),
                (5.0, 4.0, 3.0, -1.0),
                (2.0, 1.5, 1.0, 0.0),
                (1.0, 0.9, 0.8, 3.0),
            ]
        );
        assert_eq!(local_minima(&samples), [(9.0, 8.0, 7.0), (1.0, 0.9, 0.8)]);
    }

    /// Golden-section search stops at a bracket 1e-13 of the argument wide,
    /// wherever the minimum is: 59 evaluations for a minimum at 100 from a
    /// bracket 10 wide, and for one at 0.01 from a bracket 0.001 wide (an
    /// absolute 1e-15 at 100 is below the spacing of doubles and would never
    /// be met).
    #[test]
    fn golden_min_stops_at_a_relative_bracket() {
        for centre in [100.0, 0.01] {
            let calls = Cell::new(0);
            let g = |x: f64| {
                calls.set(calls.get() + 1);
                (calls.get() <= 1000).then(|| (x - centre).powi(2))
            };
            let (lo, hi) = (centre - 5.0 * centre / 100.0, centre + 5.0 * centre / 100.0);
            let (x, gx) = golden_min(&g, lo, centre - 0.01 * centre, hi).unwrap();
            assert!(
                (x - centre).abs() < 1e-12 * centre,
                "argmin {x} for {centre}"
            );
            assert!(gx == (x - centre).powi(2), "min {gx}");
            assert!(calls.get() < 100, "{} evaluations at {centre}", calls.get());
        }
    }

    /// The scan covers u = 1 - Rc/Rs from 1e-13 to just below 1, log-spaced,
    /// with every surface radius inside (0, Rs), descending.
    #[test]
    fn the_gap_scan_spans_its_range_inside_the_slit() {
        let rs = 2.0;
        let samples = scan_gap(&|rc: f64| Some(rc), rs);
        assert_eq!(samples.len(), 120);
        let u: Vec<f64> = samples.iter().map(|(rc, _)| 1.0 - rc / rs).collect();
        assert!(samples
            .iter()
            .all(|&(rc, g)| rc > 0.0 && rc < rs && g == Some(rc)));
        assert!(
            (u[0] - 1e-13).abs() < 1e-15 && u[119] > 0.99 && u[119] < 1.0,
            "{u:?}"
        );
        let ratio = (u[119] / u[0]).powf(1.0 / 119.0);
        for w in u.windows(2) {
            assert!((w[1] / w[0] / ratio - 1.0).abs() < 1e-3, "{w:?}");
        }
    }
}
