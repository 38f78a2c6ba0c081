//! Scenes with free parameters: the foliation and the stress model as
//! functions of the scene coordinates *and* of named parameters p, so that
//! AD gives the residual's Jacobian dR/dp (`kernel::jacobian`).
//!
//! A parameter enters as one more argument of the user's function, of the
//! same dual type as the coordinates: the caller nests a parameter dual
//! (value and dR/dp) under the space jets, and every derivative comes from
//! one evaluation. A formula ([`Expr`]) is parametric when its free names are
//! bound as variables after the scene's own ([`ParametricField`] for `Expr`
//! reads `[a, b, p_0, ..., p_k-1]`); Rust code implements the trait directly.
//!
//! * [`ParamLevelSet`], [`ParamAngleField`], [`ParamCurveFamily`]: the three
//!   foliation kinds of [`crate::model::foliation`] with parameters;
//!   [`Fixed`] lifts any [`Foliation`] (a data foliation, say) whose sheets
//!   do not depend on the parameters.
//! * [`ParametricStress`]: (P', P, tau) with parameters;
//!   [`ParametricLaw`] is `eq:23` with mu(theta; p), nu(theta; p) and a
//!   pressure formula, [`StressFields`] takes three parametric fields.

use crate::ad::jet::Jet2;
use crate::ad::mixed::{Space2ParamJet, SpaceParamJet};
use crate::ad::DualF64;
use crate::error::Undefined;
use crate::expr::Expr;
use crate::model::constitutive::BodyForce;
use crate::model::field::ScalarField;
use crate::model::foliation::{turn, CurveFamily, Foliation, Oriented};
use crate::model::stress::StressFields;
use nalgebra::{Const, U1};
use num_dual::{Dual, Dual2Vec, DualNum, DualSVec, DualSVec64};

/// Most free parameters one Jacobian evaluation carries.
pub const MAX_FREE: usize = 8;

/// A scalar function of two variables and of parameters, generic over dual
/// numbers (the parametric [`ScalarField`]). `params.len()` is the number of
/// free parameters, at most [`MAX_FREE`].
pub trait ParametricField {
    /// The value at (a, b) with parameters `params`.
    fn value<D: DualF64>(&self, a: D, b: D, params: &[D]) -> D;

    /// Whether the field as given is finite where `value` returned `value`
    /// (as [`ScalarField::value_is_finite`]).
    fn value_is_finite(&self, value: f64) -> bool {
        value.is_finite()
    }
}

/// A formula parsed with the variables `[a, b, p_0, ..., p_k-1]`.
impl ParametricField for Expr {
    #[inline]
    fn value<D: DualF64>(&self, a: D, b: D, params: &[D]) -> D {
        let mut v = [D::from(0.0); 2 + MAX_FREE];
        v[0] = a;
        v[1] = b;
        v[2..2 + params.len()].copy_from_slice(params);
        self.eval(&v[..2 + params.len()])
    }

    fn value_is_finite(&self, value: f64) -> bool {
        Expr::value_is_finite(self, value)
    }
}

impl<F: ParametricField> ParametricField for &F {
    #[inline]
    fn value<D: DualF64>(&self, a: D, b: D, params: &[D]) -> D {
        (**self).value(a, b, params)
    }

    fn value_is_finite(&self, value: f64) -> bool {
        (**self).value_is_finite(value)
    }
}

/// A parametric field with its parameters fixed at values: an ordinary
/// [`ScalarField`] (for the label search and the orientation survey).
#[derive(Clone, Copy, Debug)]
pub struct AtValues<'a, F> {
    /// The field.
    pub field: &'a F,
    /// The parameter values.
    pub params: &'a [f64],
}

impl<F: ParametricField> ScalarField for AtValues<'_, F> {
    #[inline]
    fn value<D: DualF64>(&self, a: D, b: D) -> D {
        self.field
            .value(a, b, &lift(self.params, D::from)[..self.params.len()])
    }

    fn value_is_finite(&self, value: f64) -> bool {
        self.field.value_is_finite(value)
    }
}

/// `params` mapped into another number type, on the stack.
#[inline]
fn lift<T: Copy, D: DualF64>(params: &[T], f: impl Fn(T) -> D) -> [D; MAX_FREE] {
    let mut out = [D::from(0.0); MAX_FREE];
    for (o, p) in out.iter_mut().zip(params) {
        *o = f(*p);
    }
    out
}

/// The parameter values as parameter duals, value j seeded in direction j.
#[inline]
fn lift_seeded<const K: usize>(params: &[f64]) -> [DualSVec64<K>; MAX_FREE] {
    let mut p = [DualSVec64::<K>::from(0.0); MAX_FREE];
    for (j, (o, v)) in p.iter_mut().zip(params).enumerate() {
        *o = DualSVec64::<K>::from_re(*v).derivative(j);
    }
    p
}

/// [`ParametricFoliation::theta_jet`] in `DualSVec64<K>`, as a
/// [`SpaceParamJet`]: the default of [`ParametricFoliation::theta_space_param`].
#[inline]
fn theta_by_parameter_duals<const K: usize, F: ParametricFoliation + ?Sized>(
    foliation: &F,
    h: f64,
    z: f64,
    params: &[f64],
) -> Result<SpaceParamJet<K>, Undefined> {
    let p = lift_seeded::<K>(params);
    let (t, g) = foliation.theta_jet(h, z, &p[..params.len()])?;
    Ok(SpaceParamJet::from_parameter_duals(t, g))
}

/// theta and its gradient (d_h theta, d_z theta) in a number type `T` that
/// carries the parameter derivatives: a foliation whose sheets may depend on
/// free parameters.
pub trait ParametricFoliation {
    /// theta at (h, z) with its gradient, for parameters `params`.
    fn theta_jet<T: DualF64>(&self, h: f64, z: f64, params: &[T])
        -> Result<(T, [T; 2]), Undefined>;

    /// theta's jet with its parameter derivatives as a [`SpaceParamJet`],
    /// for the parameter values `params` (seeded as directions 0, 1, ...):
    /// what the residual's Jacobian reads. The default is
    /// [`Self::theta_jet`] in `DualSVec64<K>`; a level-set formula evaluates
    /// omega on flat second-order jets instead (the same numbers to rounding).
    fn theta_space_param<const K: usize>(
        &self,
        h: f64,
        z: f64,
        params: &[f64],
    ) -> Result<SpaceParamJet<K>, Undefined> {
        theta_by_parameter_duals(self, h, z, params)
    }

    /// [`Self::theta_space_param`] at each point (`out[i]` at `points[i]`,
    /// for the first `min(points.len(), out.len())`). The default calls it
    /// point by point; a level-set formula evaluates omega in blocks of
    /// points (the same numbers).
    fn theta_space_params_into<const K: usize>(
        &self,
        points: &[[f64; 2]],
        params: &[f64],
        out: &mut [Result<SpaceParamJet<K>, Undefined>],
    ) {
        for (o, p) in out.iter_mut().zip(points) {
            *o = self.theta_space_param::<K>(p[0], p[1], params);
        }
    }

    /// When no parameter moves the sheets ([`Fixed`], and [`Oriented`] of
    /// it): theta's jet at each point through the foliation's batch form
    /// ([`Foliation::theta_jets_into`]), and `true`. The default returns
    /// `false` without touching `out`: the jet then depends on the
    /// parameters and is taken point by point with their derivatives.
    fn fixed_theta_jets_into(
        &self,
        _points: &[[f64; 2]],
        _out: &mut [Result<Jet2, Undefined>],
    ) -> bool {
        false
    }
}

/// Sheets as the level sets of omega(h, z; p).
#[derive(Clone, Debug)]
pub struct ParamLevelSet<F>(pub F);

/// Sheets given by their angle field theta(h, z; p).
#[derive(Clone, Debug)]
pub struct ParamAngleField<F>(pub F);

/// Sheets as the curves h = f(z; A, p), evaluated as `f.value(z, A, p)`.
#[derive(Clone, Debug)]
pub struct ParamCurveFamily<F> {
    /// The family.
    pub f: F,
    /// Where the label search starts.
    pub guess: f64,
}

/// A foliation that does not depend on the parameters (a data foliation, a
/// fixed formula): its theta jet, with zero parameter derivatives.
#[derive(Clone, Debug)]
pub struct Fixed<F>(pub F);

impl<F: ParametricField> ParametricFoliation for ParamLevelSet<F> {
    fn theta_jet<T: DualF64>(
        &self,
        h: f64,
        z: f64,
        params: &[T],
    ) -> Result<(T, [T; 2]), Undefined> {
        // omega as a flat second-order dual in (h, z) over T: value, gradient
        // and Hessian carry dR/dp; then the chain rule of theta = atan2.
        type J<T> = Dual2Vec<T, Const<2>>;
        let hh = J::<T>::from_re(T::from(h)).derivative(0);
        let zz = J::<T>::from_re(T::from(z)).derivative(1);
        let p = lift(params, J::<T>::from_re);
        let w = self.0.value(hh, zz, &p[..params.len()]);
        if !self.0.value_is_finite(w.re.re()) {
            return Err(Undefined::NonFinite { what: "omega" });
        }
        crate::model::foliation::angle_of_omega_jet(&w)
    }
}

/// theta as a first-order dual in (h, z) over T, split into value and gradient.
#[inline]
fn split<T: DualF64>(t: DualSVec<T, 2>) -> (T, [T; 2]) {
    let g = t.eps.unwrap_generic(Const::<2>, U1);
    (t.re, [g[0], g[1]])
}

impl<F: ParametricField> ParametricFoliation for ParamAngleField<F> {
    fn theta_jet<T: DualF64>(
        &self,
        h: f64,
        z: f64,
        params: &[T],
    ) -> Result<(T, [T; 2]), Undefined> {
        let hh = DualSVec::<T, 2>::from_re(T::from(h)).derivative(0);
        let zz = DualSVec::<T, 2>::from_re(T::from(z)).derivative(1);
        let p = lift(params, DualSVec::<T, 2>::from_re);
        Ok(split(self.0.value(hh, zz, &p[..params.len()])))
    }
}

impl<F: ParametricField> ParametricFoliation for ParamCurveFamily<F> {
    fn theta_jet<T: DualF64>(
        &self,
        h: f64,
        z: f64,
        params: &[T],
    ) -> Result<(T, [T; 2]), Undefined> {
        // The label in f64 at the parameters' values, then the implicit-function
        // theorem by Newton steps in dual arithmetic (as CurveFamily::theta).
        let values = lift(params, |p: T| p.re());
        let at = AtValues {
            field: &self.f,
            params: &values[..params.len()],
        };
        let a0 = CurveFamily {
            f: at,
            guess: self.guess,
        }
        .label(h, z)?;
        type D<T> = DualSVec<T, 2>;
        let hd = D::<T>::from_re(T::from(h)).derivative(0);
        let zd = D::<T>::from_re(T::from(z)).derivative(1);
        let p = lift(params, D::<T>::from_re);
        let p = &p[..params.len()];
        let pd = lift(p, Dual::from_re);
        let pd = &pd[..params.len()];
        let mut a = D::<T>::from(a0);
        for _ in 0..D::<T>::NDERIV {
            let v = self
                .f
                .value(Dual::from_re(zd), Dual::from_re(a).derivative(), pd);
            if v.eps.re.re() == 0.0 {
                return Err(Undefined::LabelNotFound {
                    why: "d f/dA = 0: the curves of the family touch here",
                    near: a.re.re(),
                });
            }
            a -= (v.re - hd) / v.eps;
        }
        let slope = self
            .f
            .value(Dual::from_re(zd).derivative(), Dual::from_re(a), pd)
            .eps;
        Ok(split(slope.atan()))
    }
}

impl<F: Foliation> ParametricFoliation for Fixed<F> {
    fn theta_jet<T: DualF64>(
        &self,
        h: f64,
        z: f64,
        _params: &[T],
    ) -> Result<(T, [T; 2]), Undefined> {
        let t = self.0.theta_jet(h, z)?;
        let g = crate::ad::jet::grad2(t);
        Ok((T::from(t.re), [T::from(g[0]), T::from(g[1])]))
    }

    fn fixed_theta_jets_into(
        &self,
        points: &[[f64; 2]],
        out: &mut [Result<Jet2, Undefined>],
    ) -> bool {
        self.0.theta_jets_into(points, out);
        true
    }
}

impl<F: ParametricFoliation> ParametricFoliation for Oriented<F> {
    fn theta_jet<T: DualF64>(
        &self,
        h: f64,
        z: f64,
        params: &[T],
    ) -> Result<(T, [T; 2]), Undefined> {
        let (t, g) = self.inner.theta_jet(h, z, params)?;
        Ok((if self.flip { turn(t) } else { t }, g))
    }

    fn theta_space_param<const K: usize>(
        &self,
        h: f64,
        z: f64,
        params: &[f64],
    ) -> Result<SpaceParamJet<K>, Undefined> {
        let mut t = self.inner.theta_space_param::<K>(h, z, params)?;
        if self.flip {
            t.re = turn(t.re);
        }
        Ok(t)
    }

    fn theta_space_params_into<const K: usize>(
        &self,
        points: &[[f64; 2]],
        params: &[f64],
        out: &mut [Result<SpaceParamJet<K>, Undefined>],
    ) {
        self.inner.theta_space_params_into(points, params, out);
        if self.flip {
            for t in out.iter_mut().flatten() {
                t.re = turn(t.re);
            }
        }
    }

    fn fixed_theta_jets_into(
        &self,
        points: &[[f64; 2]],
        out: &mut [Result<Jet2, Undefined>],
    ) -> bool {
        if !self.inner.fixed_theta_jets_into(points, out) {
            return false;
        }
        if self.flip {
            for t in out.iter_mut().flatten() {
                *t = turn(*t);
            }
        }
        true
    }
}

/// A stress model with parameters: (P', P, tau) at (h, z) on a sheet of angle
/// theta, for parameters `params` (all of one dual type).
pub trait ParametricStress {
    /// [P', P, tau].
    fn components<D: DualF64>(&self, h: D, z: D, theta: D, params: &[D]) -> [D; 3];

    /// [P', P, tau] as [`SpaceParamJet`]s at (h, z), on a sheet angle
    /// `theta` (with its gradient) that no parameter moves, for the
    /// parameter values `params` (seeded as directions 0, 1, ...): what the
    /// residual's Jacobian needs. The default runs [`Self::components`] with
    /// num-dual's nested type; the formula stresses evaluate their tapes on
    /// the flat jets (the same numbers to rounding, at a fraction of the cost).
    fn components_space_param<const K: usize>(
        &self,
        h: f64,
        z: f64,
        theta: SpaceParamJet<K>,
        params: &[f64],
    ) -> [SpaceParamJet<K>; 3] {
        type J<const K: usize> = DualSVec<DualSVec64<K>, 2>;
        let hd = J::<K>::from_re(h.into()).derivative(0);
        let zd = J::<K>::from_re(z.into()).derivative(1);
        let n = params.len();
        let p = lift(&lift_seeded::<K>(params)[..n], J::<K>::from_re);
        self.components(hd, zd, theta.to_nested(), &p[..n])
            .map(SpaceParamJet::from_nested)
    }
}

/// The seeded jet of variable `i` of a formula of `[h, z, p...]`
/// (`first = 0`) or of `[theta, h, z, p...]` (`first = 1`, theta given).
#[inline]
fn space_param_var<const K: usize>(
    i: usize,
    first: usize,
    theta: SpaceParamJet<K>,
    h: f64,
    z: f64,
    params: &[f64],
) -> SpaceParamJet<K> {
    match i.checked_sub(first) {
        None => theta,
        Some(0) => SpaceParamJet::with_gradient(h, [1.0, 0.0]),
        Some(1) => SpaceParamJet::with_gradient(z, [0.0, 1.0]),
        Some(j) => SpaceParamJet::parameter(params[j - 2], j - 2),
    }
}

impl<A: ParametricField, B: ParametricField, C: ParametricField> ParametricStress
    for StressFields<A, B, C>
{
    #[inline]
    fn components<D: DualF64>(&self, h: D, z: D, _theta: D, params: &[D]) -> [D; 3] {
        [
            self.pp.value(h, z, params),
            self.p.value(h, z, params),
            self.tau.value(h, z, params),
        ]
    }
}

/// How P is given in a parametric law.
#[derive(Clone, Debug)]
pub enum ParamPressure {
    /// P = rho g cos(beta) (H - z).
    Hydrostatic,
    /// P(h, z; p), a formula parsed with `[h, z, p...]`.
    Field(Expr),
}

/// `eq:23` with parameters: tau = mu(theta; p) P, P' = nu(theta; p) P. The
/// formulas mu and nu are parsed with the variables `[theta, h, z, p...]`
/// (h = r or x: a law may also depend on the position).
#[derive(Clone, Debug)]
pub struct ParametricLaw {
    /// mu(theta; p).
    pub mu: Expr,
    /// nu(theta; p).
    pub nu: Expr,
    /// The pressure model.
    pub pressure: ParamPressure,
    /// Filling height H.
    pub height: f64,
    /// The body force.
    pub body: BodyForce,
}

impl ParametricStress for ParametricLaw {
    #[inline]
    fn components<D: DualF64>(&self, h: D, z: D, theta: D, params: &[D]) -> [D; 3] {
        let p = match &self.pressure {
            ParamPressure::Hydrostatic => {
                (-z + self.height) * (self.body.rho_g * self.body.incline.cos())
            }
            ParamPressure::Field(e) => ParametricField::value(e, h, z, params),
        };
        let mut v = [D::from(0.0); 3 + MAX_FREE];
        v[0] = theta;
        v[1] = h;
        v[2] = z;
        v[3..3 + params.len()].copy_from_slice(params);
        let v = &v[..3 + params.len()];
        let mu = self.mu.eval(v);
        let nu = self.nu.eval(v);
        [nu * p, p, mu * p]
    }

    #[inline]
    fn components_space_param<const K: usize>(
        &self,
        h: f64,
        z: f64,
        theta: SpaceParamJet<K>,
        params: &[f64],
    ) -> [SpaceParamJet<K>; 3] {
        let p = match &self.pressure {
            ParamPressure::Hydrostatic => {
                let zj = SpaceParamJet::<K>::with_gradient(z, [0.0, 1.0]);
                (-zj + self.height).scale(self.body.rho_g * self.body.incline.cos())
            }
            ParamPressure::Field(e) => {
                e.eval_space_param_with(|i| space_param_var(i, 0, theta, h, z, params))
            }
        };
        let var = |i| space_param_var(i, 1, theta, h, z, params);
        // A constant factor (nu = 1, mu = 0.4) scales P.
        let times_p = |e: &Expr| match e.as_constant() {
            Some(c) => p.scale(c),
            None => e.eval_space_param_with(var) * p,
        };
        [times_p(&self.nu), p, times_p(&self.mu)]
    }
}

mod formula;
mod scene;

pub use formula::*;
pub use scene::*;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::Params;

    #[test]
    fn a_formula_reads_its_parameters_after_the_coordinates() {
        let e = Expr::parse("a*x + b*z^2", &["x", "z", "a", "b"], &Params::new()).unwrap();
        let v: f64 = ParametricField::value(&e, 2.0, 3.0, &[0.5, 0.25]);
        assert_eq!(v, 0.5 * 2.0 + 0.25 * 9.0);
        assert!(e.uses_var(2) && e.uses_var(3));
        let fixed = AtValues {
            field: &e,
            params: &[0.5, 0.25],
        };
        assert_eq!(ScalarField::value(&fixed, 2.0, 3.0), v);
    }
}
