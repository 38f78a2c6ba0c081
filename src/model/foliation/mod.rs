//! Foliations: the family of shear-free sheets, given three ways.
//!
//! Every foliation reduces to the angle field theta(h, z), the angle that e1
//! makes with the z axis (conventions.md): e1 = sin(theta) e_h + cos(theta) e_z,
//! e3 = -cos(theta) e_h + sin(theta) e_z. [`Foliation::theta`] is generic over
//! the dual type, so the caller chooses how many derivatives it pays for:
//! `f64` for the angle alone, a first-order dual for grad(theta) (kappa1,
//! kappa3, connection), a 3D dual for the Cartesian cross-check.
//!
//! * [`LevelSet`]: a level function omega(h, z); e3 = grad(omega)/|grad(omega)|,
//!   theta = atan2(d_z omega, -d_h omega). Costs one derivative order more than
//!   the caller asks for (theta needs grad omega).
//! * [`AngleField`]: theta(h, z) directly; the cheapest input.
//! * [`CurveFamily`]: curves h = f(z; A) labelled by A; tan(theta) = d_z f at
//!   fixed A. The label through a point is found by a safeguarded Newton
//!   solve, and its derivatives by the implicit-function theorem.

use crate::ad::flat::{FlatDual2, FlatDual3};
use crate::ad::jet::{jet3, seed2, seed3, Jet2, Jet3};
use crate::ad::mixed::{Space2ParamJet, SpaceParamJet};
use crate::ad::DualF64;
use crate::ad::{special, vmath};
use crate::error::Undefined;
use crate::expr::Expr;
use crate::model::field::ScalarField;
use crate::model::geometry::Geometry;
use nalgebra::{Const, U1};
use num_dual::{Derivative, Dual, Dual2SVec64, Dual64, DualSVec};

/// A foliation of the scene by shear-free sheets.
pub trait Foliation {
    /// The sheet angle theta at (h, z), with as many derivatives as `D` carries.
    fn theta<D: DualF64>(&self, h: D, z: D) -> Result<D, Undefined>;

    /// theta with its gradient in (h, z): what the frame, the curvatures and
    /// eq. (18) need. The default evaluates [`Foliation::theta`] with a
    /// first-order dual; level sets override it with one evaluation of omega
    /// as a flat second-order dual (value, gradient, Hessian).
    fn theta_jet(&self, h: f64, z: f64) -> Result<Jet2, Undefined> {
        let (hd, zd) = seed2(h, z);
        self.theta(hd, zd)
    }

    /// [`Foliation::theta_jet`] at each point, `out[i]` for `points[i]`
    /// (the shorter slice sets the count): the batch form that the `bulk_*`
    /// calls use. The default calls `theta_jet` point by point; level sets
    /// and angle fields override it with the batch evaluation of their
    /// field ([`ScalarField::hessians_into`], [`ScalarField::gradients_into`]),
    /// which for a formula runs the tape once per block of points.
    fn theta_jets_into(&self, points: &[[f64; 2]], out: &mut [Result<Jet2, Undefined>]) {
        for (o, p) in out.iter_mut().zip(points) {
            *o = self.theta_jet(p[0], p[1]);
        }
    }

    /// [`Foliation::theta_jet`] with (sin theta, cos theta): what the force
    /// residual needs. The default takes them from theta's value
    /// ([`vmath::sin_cos`]); level sets take them from the unit normal,
    /// sin theta = d_z omega/|grad omega|, cos theta = -d_h omega/|grad omega|
    /// (a square root and two divisions instead of a sine and a cosine).
    /// A foliation that overrides this must override
    /// [`Foliation::theta_sin_cos_into`] with the same numbers, and the
    /// other way round: the batch and the per-point residual agree bit for
    /// bit.
    fn theta_jet_sin_cos(&self, h: f64, z: f64) -> Result<(Jet2, (f64, f64)), Undefined> {
        let t = self.theta_jet(h, z)?;
        Ok((t, vmath::sin_cos(t.re)))
    }

    /// [`Foliation::theta_jet_sin_cos`] at each point: `out[i]` as
    /// [`Foliation::theta_jets_into`] gives it, and `sin[i]`, `cos[i]`
    /// (anything where `out[i]` is an error). The default is
    /// [`Foliation::theta_jets_into`] and [`vmath::sin_cos_into`] over blocks
    /// of the values (the same bits as [`vmath::sin_cos`] of each value),
    /// through a buffer on the stack: no allocation.
    fn theta_sin_cos_into(
        &self,
        points: &[[f64; 2]],
        out: &mut [Result<Jet2, Undefined>],
        sin: &mut [f64],
        cos: &mut [f64],
    ) {
        const BLOCK: usize = 256;
        let n = points.len().min(out.len()).min(sin.len()).min(cos.len());
        self.theta_jets_into(&points[..n], &mut out[..n]);
        let mut angle = [0.0; BLOCK];
        let blocks = out[..n].chunks(BLOCK).zip(sin[..n].chunks_mut(BLOCK));
        for ((t, s), c) in blocks.zip(cos[..n].chunks_mut(BLOCK)) {
            let angle = &mut angle[..t.len()];
            for (a, t) in angle.iter_mut().zip(t) {
                *a = t.as_ref().map_or(0.0, |j| j.re);
            }
            vmath::sin_cos_into(angle, s, c);
        }
    }

    /// theta at the point `x` = (X, Y, Z) of the scene's Cartesian
    /// embedding, the scene point (h, Z) with h = sqrt(X^2 + Y^2) or X
    /// ([`Geometry::horizontal_at`]), with its gradient in (X, Y, Z): what
    /// the Cartesian cross-check ([`crate::kernel::divergence::div_cartesian`])
    /// builds its frame from. The default evaluates [`Foliation::theta`] on
    /// first-order duals in (X, Y, Z); level sets override it with one
    /// evaluation of omega as a flat second-order dual in (X, Y, Z)
    /// ([`FlatDual3`]), instead of nesting those duals in omega's gradient.
    fn theta_cartesian(&self, geometry: Geometry, x: [f64; 3]) -> Result<Jet3, Undefined> {
        let x = seed3(x);
        self.theta(geometry.horizontal_at(x), x[2])
    }
}

/// grad omega = (g_h, g_z): checked and rescaled by a power of two (exact),
/// so that the angle's derivatives, which involve |grad omega|^2, neither
/// underflow nor overflow. Returns the scale factor k.
fn gradient_scale(gh: f64, gz: f64) -> Result<f64, Undefined> {
    let scale = gh.abs().max(gz.abs());
    if !scale.is_finite() || gh.is_nan() || gz.is_nan() {
        return Err(Undefined::NonFinite { what: "grad omega" });
    }
    if scale == 0.0 {
        return Err(Undefined::DegenerateGradient);
    }
    if scale < GRADIENT_UNDERFLOW {
        return Err(Undefined::GradientUnderflow { magnitude: scale });
    }
    // 2^-e with e the binary exponent of `scale` (a normal number here), built
    // from its bits: exact, and much cheaper than powi(log2).
    let e = ((scale.to_bits() >> 52) & 0x7ff) as i64 - 1023;
    let biased = (1023 - e).clamp(1, 2046) as u64;
    Ok(f64::from_bits(biased << 52))
}

/// Sheets as the level sets of omega(h, z) (in the Couette cell, omega is the
/// angular velocity).
///
/// ```
/// use shearfree::prelude::*;
/// // Tilted planes, the level sets of omega = z - x tan(0.3): straight sheets at
/// // |theta| = pi/2 - 0.3, so kappa1 = kappa3 = 0.
/// let fol = LevelSet(shearfree::scalar_field!(|x, z| z - x * 0.3f64.tan()));
/// let f = ShearFreeFrame::at(Geometry::Planar, &fol, 0.2, 0.5).unwrap();
/// assert!((f.theta.abs() - (std::f64::consts::FRAC_PI_2 - 0.3)).abs() < 1e-14);
/// assert!(f.kappa1.abs() < 1e-14 && f.kappa3.abs() < 1e-14);
/// ```
#[derive(Clone, Debug)]
pub struct LevelSet<F>(pub F);

/// Sheets given by their angle field theta(h, z).
///
/// ```
/// use shearfree::prelude::*;
/// // theta = 0.3 x: kappa1 = d theta/dx^1 = sin(theta) * 0.3.
/// let fol = AngleField(shearfree::scalar_field!(|x, z| x * 0.3 + z * 0.0));
/// let f = ShearFreeFrame::at(Geometry::Planar, &fol, 1.0, 0.2).unwrap();
/// assert!((f.kappa1 - 0.3f64.sin() * 0.3).abs() < 1e-15);
/// ```
#[derive(Clone, Debug)]
pub struct AngleField<F>(pub F);

/// Sheets as the curves h = f(z; A) of a family labelled by A; the field is
/// evaluated as `f.value(z, A)`.
///
/// ```
/// use shearfree::prelude::*;
/// // Parabolas x = A + 0.5 z^2: tan(theta) = dx/dz = z at fixed A.
/// let fol = CurveFamily::new(shearfree::scalar_field!(|z, a| a + z * z * 0.5));
/// let f = ShearFreeFrame::at(Geometry::Planar, &fol, 1.1, 0.2).unwrap();
/// assert!((f.theta - 0.2f64.atan()).abs() < 1e-14);
/// ```
#[derive(Clone, Debug)]
pub struct CurveFamily<F> {
    /// The family h = f(z; A).
    pub f: F,
    /// Where the label search starts.
    pub guess: f64,
}

/// Smallest gradient component magnitude below which f64 can no longer
/// carry omega's derivatives with full relative precision (2^-968, about
/// 4e-292: a Hessian entry ~ |grad| times 1e-16 is then subnormal).
pub const GRADIENT_UNDERFLOW: f64 = 4.0e-292;

impl<F: ScalarField> Foliation for LevelSet<F> {
    fn theta<D: DualF64>(&self, h: D, z: D) -> Result<D, Undefined> {
        let hh = DualSVec::<D, 2>::from_re(h).derivative(0);
        let zz = DualSVec::<D, 2>::from_re(z).derivative(1);
        let w = self.0.value(hh, zz);
        if !self.0.value_is_finite(w.re.re()) {
            return Err(Undefined::NonFinite { what: "omega" });
        }
        let g = w.eps.unwrap_generic(Const::<2>, U1);
        let (gh, gz) = (g[0], g[1]);
        let k = gradient_scale(gh.re(), gz.re())?;
        Ok(special::atan2(gz * k, -gh * k))
    }

    fn theta_jet(&self, h: f64, z: f64) -> Result<Jet2, Undefined> {
        // One evaluation of omega with value, gradient and Hessian by AD; then
        // the chain rule of theta = atan2(y, x), y = d_z omega, x = -d_h omega:
        // d theta = (x dy - y dx)/(x^2 + y^2).
        let (hh, zz) = FlatDual2::seed(h, z);
        self.angle_jet(&self.0.value(hh, zz).to_dual2_svec())
    }

    fn theta_cartesian(&self, geometry: Geometry, x: [f64; 3]) -> Result<Jet3, Undefined> {
        // omega(h(X, Y), Z) with its Cartesian gradient and Hessian from one
        // evaluation. The embedding h is differentiated by the same
        // arithmetic: grad h = e_h, and its Hessian is how e_h turns.
        let x = FlatDual3::seed(x);
        let h = geometry.horizontal_at(x);
        let w = self.0.value(h, x[2]);
        if !self.0.value_is_finite(w.re) {
            return Err(Undefined::NonFinite { what: "omega" });
        }
        let (gw, hw) = (w.gradient(), w.hessian());
        let (gh, hh) = (h.gradient(), h.hessian());
        // d_h omega = grad h . grad omega and d_z omega = d_Z omega as
        // first-order duals in (X, Y, Z); theta = atan2(d_z omega, -d_h omega).
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let omega_h = jet3(
            dot(gh, gw),
            std::array::from_fn(|j| dot(hh[j], gw) + dot(gh, hw[j])),
        );
        let omega_z = jet3(gw[2], hw[2]);
        let k = level_gradient_scale(
            w.re,
            [omega_h.re, omega_z.re],
            [w.d0, w.d1, w.d2, w.d00, w.d01, w.d02, w.d11, w.d12, w.d22],
        )?;
        Ok(special::atan2(omega_z * k, -omega_h * k))
    }

    fn theta_jets_into(&self, points: &[[f64; 2]], out: &mut [Result<Jet2, Undefined>]) {
        self.jets_and_normals(points, out);
    }

    fn theta_jet_sin_cos(&self, h: f64, z: f64) -> Result<(Jet2, (f64, f64)), Undefined> {
        let (hh, zz) = FlatDual2::seed(h, z);
        let ([y, x], grad) = self.angle_parts(&self.0.value(hh, zz).to_dual2_svec())?;
        Ok((theta_jet(vmath::atan2(y, x), grad), sin_cos_of_normal(y, x)))
    }

    fn theta_sin_cos_into(
        &self,
        points: &[[f64; 2]],
        out: &mut [Result<Jet2, Undefined>],
        sin: &mut [f64],
        cos: &mut [f64],
    ) {
        let (y, x) = self.jets_and_normals(points, out);
        for (((s, c), y), x) in sin.iter_mut().zip(cos.iter_mut()).zip(&y).zip(&x) {
            (*s, *c) = sin_cos_of_normal(*y, *x);
        }
    }
}

/// (sin theta, cos theta) of theta = atan2(y, x) from the vector itself,
/// (y, x)/|(y, x)|: for a level set (y, x) = (d_z omega, -d_h omega), the
/// normal rescaled by a power of two (so neither square underflows to
/// matter or overflows). Within about 1.5 ulp (one rounding in the sum of
/// squares, the correctly rounded sqrt and division), and |sin|, |cos| <= 1
/// (sqrt is monotone and sqrt(y*y) = |y| in binary floating point).
#[inline]
fn sin_cos_of_normal(y: f64, x: f64) -> (f64, f64) {
    let n = (y * y + x * x).sqrt();
    (y / n, x / n)
}

impl<F: ScalarField> LevelSet<F> {
    /// [`Foliation::theta_jets_into`], returning the vectors (y, x) =
    /// (d_z omega, -d_h omega) rescaled, whose angles the jets' values are
    /// ((0, 1) where a jet is an error). theta's gradient per point, its
    /// value (atan2) four points at a time: the same bits as `angle_jet`
    /// (vmath's one-value form is lane 0 of the same kernel).
    fn jets_and_normals(
        &self,
        points: &[[f64; 2]],
        out: &mut [Result<Jet2, Undefined>],
    ) -> (Vec<f64>, Vec<f64>) {
        let n = points.len().min(out.len());
        let mut w = vec![Dual2SVec64::<2>::from_re(0.0); n];
        self.0.hessians_into(&points[..n], &mut w);
        let (mut y, mut x, mut theta) = (vec![0.0; n], vec![1.0; n], vec![0.0; n]);
        for (i, (o, w)) in out.iter_mut().zip(&w).enumerate() {
            *o = self.angle_parts(w).map(|(yx, grad)| {
                [y[i], x[i]] = yx;
                theta_jet(0.0, grad)
            });
        }
        vmath::atan2_into(&y, &x, &mut theta);
        for (o, t) in out.iter_mut().zip(theta) {
            if let Ok(j) = o {
                j.re = t;
            }
        }
        (y, x)
    }

    /// theta as a first-order jet from omega's second-order one, where omega
    /// as given is finite.
    #[inline]
    fn angle_jet(&self, w: &Dual2SVec64<2>) -> Result<Jet2, Undefined> {
        let ([y, x], grad) = self.angle_parts(w)?;
        Ok(theta_jet(vmath::atan2(y, x), grad))
    }

    /// [`angle_of_omega_jet`] in f64 with theta's value left as the vector
    /// (y, x) whose angle it is, for the batch call to take four at a time,
    /// and theta's gradient (d_h theta, d_z theta).
    #[inline]
    fn angle_parts(&self, w: &Dual2SVec64<2>) -> Result<([f64; 2], [f64; 2]), Undefined> {
        if !self.0.value_is_finite(w.re) {
            return Err(Undefined::NonFinite { what: "omega" });
        }
        let ([gh, gz], hess) = scaled_level_jet(w)?;
        Ok(([gz, -gh], level_set_angle_gradient([gh, gz], hess)))
    }
}

/// theta and its gradient from omega as a second-order dual in (h, z) over
/// any number type T (f64, or a parameter dual): the checks of a level set
/// (omega finite; not flat or underflowed; grad omega usable, rescaled by a
/// power of two) and then [`level_set_angle`].
#[inline]
pub(crate) fn angle_of_omega_jet<T: DualF64>(
    w: &num_dual::Dual2Vec<T, Const<2>>,
) -> Result<(T, [T; 2]), Undefined> {
    let (g, hess) = scaled_level_jet(w)?;
    Ok(level_set_angle(g, hess))
}

/// omega's gradient (g_h, g_z) and Hessian (h_hh, h_hz, h_zz) from its
/// second-order jet, after the checks of a level set, rescaled by the power
/// of two of [`level_gradient_scale`].
#[inline]
fn scaled_level_jet<T: DualF64>(
    w: &num_dual::Dual2Vec<T, Const<2>>,
) -> Result<([T; 2], [T; 3]), Undefined> {
    let g = w.v1.unwrap_generic(U1, Const::<2>);
    let hess = w.v2.unwrap_generic(Const::<2>, Const::<2>);
    let k = level_gradient_scale(
        w.re.re(),
        [g[0].re(), g[1].re()],
        [
            g[0].re(),
            g[1].re(),
            hess[(0, 0)].re(),
            hess[(0, 1)].re(),
            hess[(1, 1)].re(),
        ],
    )?;
    Ok((
        [g[0] * k, g[1] * k],
        [hess[(0, 0)] * k, hess[(0, 1)] * k, hess[(1, 1)] * k],
    ))
}

/// The checks of a level set from omega's value, its gradient g = (d_h
/// omega, d_z omega) and every derivative part of its jet (omega finite;
/// not flat or underflowed, i.e. not all of `derivatives` zero; grad omega
/// usable) and the power of two that rescales grad omega
/// ([`gradient_scale`]). The 2D jets pass their gradient and Hessian, the
/// Cartesian one its gradient and Hessian in (X, Y, Z).
#[inline]
fn level_gradient_scale<const N: usize>(
    value: f64,
    g: [f64; 2],
    derivatives: [f64; N],
) -> Result<f64, Undefined> {
    if !value.is_finite() {
        return Err(Undefined::NonFinite { what: "omega" });
    }
    if derivatives == [0.0; N] {
        // Value-only: a flat omega, or a saturating one (erfc, erf, tanh
        // in their tails) whose derivatives underflowed to exactly 0.
        return Err(Undefined::FlatOrUnderflow { value });
    }
    gradient_scale(g[0], g[1])
}

/// [`angle_of_omega_jet`] on the flat jet of a level function with K free
/// parameters: theta's value, gradient and their parameter derivatives,
/// in [`crate::ad::mixed::ParamDual`] arithmetic (theta's parameter derivative is the first-
/// order chain rule of atan2, (x dy - y dx)/(x^2 + y^2), its value
/// [`vmath::atan2`], as [`special::atan2`] gives it).
#[inline]
pub(crate) fn angle_of_flat_omega_jet<const K: usize>(
    w: &Space2ParamJet<K>,
) -> Result<SpaceParamJet<K>, Undefined> {
    let [value, gh, gz, hhh, hhz, hzz] = w.parts;
    let k = level_gradient_scale(value, [gh, gz], [gh, gz, hhh, hhz, hzz])?;
    let [gh, gz, hhh, hhz, hzz] = [1, 2, 3, 4, 5].map(|i| w.part(i).scale(k));
    let n2 = gh * gh + gz * gz;
    let t_h = (gz * hhh - gh * hhz) / n2;
    let t_z = (gz * hhz - gh * hzz) / n2;
    // d theta = (x dy - y dx) / (x^2 + y^2) with y = g_z, x = -g_h.
    let mut theta_eps = [0.0; K];
    for (j, t) in theta_eps.iter_mut().enumerate() {
        *t = (gz.re * gh.eps[j] - gh.re * gz.eps[j]) / n2.re;
    }
    Ok(SpaceParamJet {
        re: vmath::atan2(gz.re, -gh.re),
        grad: [t_h.re, t_z.re],
        param: theta_eps,
        mixed: [t_h.eps, t_z.eps],
    })
}

/// theta's first-order jet from its value and gradient (d_h, d_z).
#[inline]
fn theta_jet(theta: f64, [t_h, t_z]: [f64; 2]) -> Jet2 {
    Jet2::new(
        theta,
        Derivative::some(nalgebra::SVector::<f64, 2>::new(t_h, t_z)),
    )
}

/// theta = atan2(d_z omega, -d_h omega) and its gradient (d_h theta,
/// d_z theta) from omega's gradient g = (g_h, g_z) and Hessian
/// (h_hh, h_hz, h_zz): the chain rule d theta = (x dy - y dx)/(x^2 + y^2)
/// with y = g_z, x = -g_h. Invariant under rescaling omega. Generic, so that
/// AD also gives the sensitivities of theta and the curvatures to omega's
/// jet (the error bars of sampled fields).
#[inline]
pub fn level_set_angle<D: DualF64>(g: [D; 2], hess: [D; 3]) -> (D, [D; 2]) {
    let [gh, gz] = g;
    (special::atan2(gz, -gh), level_set_angle_gradient(g, hess))
}

/// The gradient part of [`level_set_angle`].
#[inline]
fn level_set_angle_gradient<D: DualF64>(g: [D; 2], hess: [D; 3]) -> [D; 2] {
    let [gh, gz] = g;
    let [hhh, hhz, hzz] = hess;
    let n2 = gh * gh + gz * gz;
    let t_h = (-gh * hhz + gz * hhh) / n2;
    let t_z = (-gh * hzz + gz * hhz) / n2;
    [t_h, t_z]
}

impl<F: ScalarField> Foliation for AngleField<F> {
    #[inline]
    fn theta<D: DualF64>(&self, h: D, z: D) -> Result<D, Undefined> {
        Ok(self.0.value(h, z))
    }

    fn theta_jets_into(&self, points: &[[f64; 2]], out: &mut [Result<Jet2, Undefined>]) {
        let mut t = vec![Jet2::from_re(0.0); points.len().min(out.len())];
        self.0.gradients_into(points, &mut t);
        for (o, t) in out.iter_mut().zip(t) {
            *o = Ok(t);
        }
    }
}

impl<F: ScalarField> CurveFamily<F> {
    /// A family with the label search starting at A = 0.
    pub fn new(f: F) -> Self {
        CurveFamily { f, guess: 0.0 }
    }

    /// g(A) = f(z; A) - h and dg/dA in f64.
    fn residual(&self, h: f64, z: f64, a: f64) -> (f64, f64) {
        let v = self
            .f
            .value(Dual64::from_re(z), Dual64::from_re(a).derivative());
        (v.re - h, v.eps)
    }

    /// The label A of the curve through (h, z): Newton from the guess, with a
    /// bracketing search and safeguarded Newton/bisection as the fallback.
    pub fn label(&self, h: f64, z: f64) -> Result<f64, Undefined> {
        let tol = |a: f64| 1e-14 * (1.0 + a.abs());
        let accept = |a: f64| {
            let (g, dg) = self.residual(h, z, a);
            g.is_finite() && dg.is_finite() && g.abs() <= 1e-11 * (1.0 + h.abs())
        };
        // 1. Plain Newton.
        let mut a = self.guess;
        for _ in 0..40 {
            let (g, dg) = self.residual(h, z, a);
            if !(g.is_finite() && dg.is_finite()) || dg == 0.0 {
                break;
            }
            let step = g / dg;
            a -= step;
            if step.abs() <= tol(a) {
                if accept(a) {
                    return Ok(a);
                }
                break;
            }
        }
        // 2. Bracket a sign change by expanding steps around the guess.
        let g0 = self.residual(h, z, self.guess).0;
        let mut bracket = None;
        if g0 == 0.0 {
            return Ok(self.guess);
        }
        let mut prev = [(self.guess, g0), (self.guess, g0)];
        for k in 0..64 {
            let d = 0.01 * 2f64.powi(k);
            for (side, sgn) in [(0usize, 1.0), (1usize, -1.0)] {
                let x = self.guess + sgn * d;
                let g = self.residual(h, z, x).0;
                if !g.is_finite() {
                    continue;
                }
                let (xp, gp) = prev[side];
                if gp.is_finite() && g.signum() != gp.signum() {
                    bracket = Some(if xp < x { (xp, x, gp) } else { (x, xp, g) });
                    break;
                }
                prev[side] = (x, g);
            }
            if bracket.is_some() {
                break;
            }
        }
        let Some((mut lo, mut hi, glo)) = bracket else {
            return Err(Undefined::LabelNotFound {
                why: "f(z; A) - h has no sign change for A within 1.8e17 of the start",
                near: self.guess,
            });
        };
        // 3. Safeguarded Newton inside the bracket.
        let mut a = 0.5 * (lo + hi);
        for _ in 0..200 {
            let (g, dg) = self.residual(h, z, a);
            if g == 0.0 {
                break;
            }
            if g.signum() == glo.signum() {
                lo = a;
            } else {
                hi = a;
            }
            let newton = a - g / dg;
            let next = if dg != 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            let done = (next - a).abs() <= tol(a) || (hi - lo) <= tol(a);
            a = next;
            if done {
                break;
            }
        }
        if accept(a) {
            Ok(a)
        } else {
            Err(Undefined::LabelNotFound {
                why: "the solve stopped without reaching f(z; A) = h",
                near: a,
            })
        }
    }
}

impl<F: ScalarField> Foliation for CurveFamily<F> {
    fn theta<D: DualF64>(&self, h: D, z: D) -> Result<D, Undefined> {
        let a0 = self.label(h.re(), z.re())?;
        // Implicit-function theorem by Newton steps in dual arithmetic: each
        // step doubles the number of correct derivative orders of A(h, z).
        let mut a = D::from(a0);
        for _ in 0..D::NDERIV {
            let v = self
                .f
                .value(Dual::from_re(z), Dual::from_re(a).derivative());
            if v.eps.re() == 0.0 {
                return Err(Undefined::LabelNotFound {
                    why: "d f/dA = 0: the curves of the family touch here",
                    near: a.re(),
                });
            }
            a -= (v.re - h) / v.eps;
        }
        let slope = self
            .f
            .value(Dual::from_re(z).derivative(), Dual::from_re(a))
            .eps;
        Ok(slope.atan())
    }
}

mod oriented;
mod spec;

pub use oriented::*;
pub use spec::*;

#[cfg(test)]
mod tests;
