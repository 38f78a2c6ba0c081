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

/// A free parameter: its name in the formulas, where the fit starts, and
/// the closed range it must stay in (infinite ends for none).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FreeParameter {
    /// The name as the formulas use it.
    pub name: String,
    /// Starting value.
    pub start: f64,
    /// Lower bound (`-inf` for none).
    pub lower: f64,
    /// Upper bound (`inf` for none).
    pub upper: f64,
}

impl FreeParameter {
    /// An unbounded parameter.
    pub fn new(name: &str, start: f64) -> Self {
        FreeParameter {
            name: name.to_string(),
            start,
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
        }
    }
}

/// Free parameters from `NAME=START` items and bounds from `NAME=LO:HI`
/// items (an empty side or `inf` for none), as the command line and scene
/// files give them. A bound for a name that is not free is an error.
pub fn parse_free(items: &[String], bounds: &[String]) -> crate::error::Result<Vec<FreeParameter>> {
    use crate::error::Error;
    let malformed = |quantity: &'static str, text: &str, reason: &str| Error::Malformed {
        quantity,
        text: text.to_string(),
        reason: reason.to_string(),
    };
    let mut free = Vec::new();
    for item in items {
        let Some((name, start)) = item.split_once('=') else {
            return Err(malformed(
                "free parameter",
                item,
                "expected NAME=START, e.g. q=1.5",
            ));
        };
        let start: f64 = start
            .trim()
            .parse()
            .map_err(|_| malformed("free parameter", item, "the start is not a number"))?;
        free.push(FreeParameter::new(name.trim(), start));
    }
    for item in bounds {
        let parsed = item.split_once('=').and_then(|(name, range)| {
            let (lo, hi) = range.split_once(':')?;
            let side = |t: &str, inf: f64| -> Option<f64> {
                match t.trim() {
                    "" => Some(inf),
                    "inf" | "+inf" if inf > 0.0 => Some(inf),
                    "-inf" if inf < 0.0 => Some(inf),
                    v => v.parse::<f64>().ok().filter(|x| x.is_finite()),
                }
            };
            Some((
                name.trim(),
                side(lo, f64::NEG_INFINITY)?,
                side(hi, f64::INFINITY)?,
            ))
        });
        let Some((name, lo, hi)) = parsed else {
            return Err(malformed(
                "bound",
                item,
                "expected NAME=LO:HI, e.g. q=0:5 or m=0.1:",
            ));
        };
        let Some(f) = free.iter_mut().find(|f| f.name == name) else {
            return Err(malformed("bound", item, "names no free parameter"));
        };
        f.lower = lo;
        f.upper = hi;
    }
    Ok(free)
}

/// The foliation of a [`ParametricScene`]: a formula whose free names are
/// variables, or a foliation that does not depend on them.
#[derive(Clone, Debug)]
pub enum FormulaFoliation {
    /// omega(h, z; p).
    Level(ParamLevelSet<Expr>),
    /// theta(h, z; p).
    Angle(ParamAngleField<Expr>),
    /// h = f(z; A, p).
    Family(ParamCurveFamily<Expr>),
    /// Sheets that no free parameter moves (a data foliation, say).
    Fixed(Fixed<crate::model::foliation::FoliationSpec>),
}

impl ParametricFoliation for FormulaFoliation {
    fn theta_jet<T: DualF64>(
        &self,
        h: f64,
        z: f64,
        params: &[T],
    ) -> Result<(T, [T; 2]), Undefined> {
        match self {
            FormulaFoliation::Level(f) => f.theta_jet(h, z, params),
            FormulaFoliation::Angle(f) => f.theta_jet(h, z, params),
            FormulaFoliation::Family(f) => f.theta_jet(h, z, params),
            FormulaFoliation::Fixed(f) => f.theta_jet(h, z, params),
        }
    }

    fn theta_space_param<const K: usize>(
        &self,
        h: f64,
        z: f64,
        params: &[f64],
    ) -> Result<SpaceParamJet<K>, Undefined> {
        let FormulaFoliation::Level(ParamLevelSet(e)) = self else {
            return theta_by_parameter_duals(self, h, z, params);
        };
        let mut out = [Err(Undefined::DegenerateGradient)];
        level_thetas(e, &[[h, z]], params, &mut out);
        out[0]
    }

    fn theta_space_params_into<const K: usize>(
        &self,
        points: &[[f64; 2]],
        params: &[f64],
        out: &mut [Result<SpaceParamJet<K>, Undefined>],
    ) {
        match self {
            FormulaFoliation::Level(ParamLevelSet(e)) => level_thetas(e, points, params, out),
            _ => {
                for (o, p) in out.iter_mut().zip(points) {
                    *o = self.theta_space_param::<K>(p[0], p[1], params);
                }
            }
        }
    }

    fn fixed_theta_jets_into(
        &self,
        points: &[[f64; 2]],
        out: &mut [Result<Jet2, Undefined>],
    ) -> bool {
        match self {
            FormulaFoliation::Fixed(f) => f.fixed_theta_jets_into(points, out),
            _ => false,
        }
    }
}

/// theta's jets with their parameter derivatives from the level function
/// omega at each point, omega evaluated on flat second-order jets in
/// blocks of points. Only the parameters omega reads get derivative
/// directions (the others' derivatives are 0): jets of width K2 <= K,
/// scattered back into the K columns.
fn level_thetas<const K: usize>(
    omega: &Expr,
    points: &[[f64; 2]],
    params: &[f64],
    out: &mut [Result<SpaceParamJet<K>, Undefined>],
) {
    let mut used = [0usize; MAX_FREE];
    let mut n = 0;
    for j in 0..params.len() {
        if omega.uses_var(2 + j) {
            used[n] = j;
            n += 1;
        }
    }
    let used = &used[..n];
    let run = match n {
        0 | 1 if K > 1 => level_thetas_k::<1, K>,
        2 if K > 2 => level_thetas_k::<2, K>,
        3 | 4 if K > 4 => level_thetas_k::<4, K>,
        _ => level_thetas_k::<K, K>,
    };
    run(omega, points, params, used, out)
}

fn level_thetas_k<const K2: usize, const K: usize>(
    omega: &Expr,
    points: &[[f64; 2]],
    params: &[f64],
    used: &[usize],
    out: &mut [Result<SpaceParamJet<K>, Undefined>],
) {
    use crate::expr::FLAT_LANES;
    // The parameters' jets are the same at every point.
    let mut pj = [Space2ParamJet::<K2>::constant(0.0); MAX_FREE];
    for (j, (x, v)) in pj.iter_mut().zip(params).enumerate() {
        *x = match used.iter().position(|u| *u == j) {
            Some(s) => Space2ParamJet::parameter(*v, s),
            None => Space2ParamJet::constant(*v),
        };
    }
    if let ([[h, z]], [o]) = (points, &mut *out) {
        // One point (the per-point call): on the machine stack, no block.
        let w = omega.eval_space2_param_with(|i| match i {
            0 => Space2ParamJet::coordinate(*h, 0),
            1 => Space2ParamJet::coordinate(*z, 1),
            _ => pj[i - 2],
        });
        *o = level_theta(omega, &w, used);
        return;
    }
    let mut w = [Space2ParamJet::<K2>::constant(0.0); FLAT_LANES];
    let mut scratch = Vec::new();
    for (p, o) in points.chunks(FLAT_LANES).zip(out.chunks_mut(FLAT_LANES)) {
        let w = &mut w[..p.len().min(o.len())];
        omega.eval_space2_param_block(
            |i, lanes: &mut [Space2ParamJet<K2>]| match i {
                0 | 1 => {
                    for (x, p) in lanes.iter_mut().zip(p) {
                        *x = Space2ParamJet::constant(p[i]);
                        x.parts[1 + i] = 1.0;
                    }
                }
                _ => lanes.fill(pj[i - 2]),
            },
            w,
            &mut scratch,
        );
        for (o, w) in o.iter_mut().zip(w.iter()) {
            *o = level_theta(omega, w, used);
        }
    }
}

/// theta's jet from omega's flat jet at one point, scattered into K columns.
#[inline]
fn level_theta<const K2: usize, const K: usize>(
    omega: &Expr,
    w: &Space2ParamJet<K2>,
    used: &[usize],
) -> Result<SpaceParamJet<K>, Undefined> {
    if !omega.value_is_finite(w.parts[0]) {
        return Err(Undefined::NonFinite { what: "omega" });
    }
    let sub = crate::model::foliation::angle_of_flat_omega_jet(w)?;
    let mut out = SpaceParamJet::<K>::with_gradient(sub.re, sub.grad);
    for (s, &j) in used.iter().enumerate() {
        out.param[j] = sub.param[s];
        out.mixed[0][j] = sub.mixed[0][s];
        out.mixed[1][j] = sub.mixed[1][s];
    }
    Ok(out)
}

/// The stress of a [`ParametricScene`].
#[derive(Clone, Debug)]
pub enum FormulaStress {
    /// `eq:23` with mu(theta; p), nu(theta; p) and a pressure model.
    Law(ParametricLaw),
    /// P'(h, z; p), P(h, z; p), tau(h, z; p).
    Fields(StressFields<Expr, Expr, Expr>),
}

impl ParametricStress for FormulaStress {
    #[inline]
    fn components<D: DualF64>(&self, h: D, z: D, theta: D, params: &[D]) -> [D; 3] {
        match self {
            FormulaStress::Law(l) => l.components(h, z, theta, params),
            FormulaStress::Fields(f) => f.components(h, z, theta, params),
        }
    }

    #[inline]
    fn components_space_param<const K: usize>(
        &self,
        h: f64,
        z: f64,
        theta: SpaceParamJet<K>,
        params: &[f64],
    ) -> [SpaceParamJet<K>; 3] {
        match self {
            FormulaStress::Law(l) => l.components_space_param(h, z, theta, params),
            FormulaStress::Fields(f) => {
                let var = |i| space_param_var(i, 0, theta, h, z, params);
                [
                    f.pp.eval_space_param_with(var),
                    f.p.eval_space_param_with(var),
                    f.tau.eval_space_param_with(var),
                ]
            }
        }
    }
}

/// How the foliation of a [`ParametricScene`] is given.
#[derive(Clone, Debug)]
pub enum FoliationInput<'a> {
    /// A formula: `kind` is `omega`, `theta` or `family` (with the label's name).
    Formula {
        /// `omega`, `theta` or `family`.
        kind: &'a str,
        /// The formula.
        source: &'a str,
        /// The family's label name.
        label: &'a str,
    },
    /// A foliation without free parameters (e.g. `--data`).
    Given(crate::model::foliation::FoliationSpec),
}

/// How the stress of a [`ParametricScene`] is given.
#[derive(Clone, Copy, Debug)]
pub enum StressInput<'a> {
    /// A constitutive law (`eq:23`) and the filling height.
    Law {
        /// mu, nu and the pressure.
        law: crate::model::constitutive::LawFormulas<'a>,
        /// Filling height H.
        height: f64,
    },
    /// Three fields of the coordinates.
    Fields {
        /// P'.
        pp: &'a str,
        /// P.
        p: &'a str,
        /// tau.
        tau: &'a str,
    },
}

/// A scene whose formulas have free parameters: what `shearfree balance`
/// fits. The foliation is oriented at the starting values.
#[derive(Clone, Debug)]
pub struct ParametricScene {
    /// The scene.
    pub geometry: crate::model::geometry::Geometry,
    /// The sheets.
    pub foliation: Oriented<FormulaFoliation>,
    /// What the orientation survey at the starting values found.
    pub orientation: crate::model::foliation::Orientation,
    /// The stress.
    pub stress: FormulaStress,
    /// The body force.
    pub body: BodyForce,
    /// The free parameters, in the order of the Jacobian's columns.
    pub free: Vec<FreeParameter>,
}

impl ParametricScene {
    /// The sampled foliation of a scene whose sheets come from data, and
    /// whether e1 and e3 are reversed.
    pub fn sampled(&self) -> Option<(&crate::model::sampled::SampledFoliation, bool)> {
        match &self.foliation.inner {
            FormulaFoliation::Fixed(Fixed(crate::model::foliation::FoliationSpec::Data(d))) => {
                Some((d, self.foliation.flip))
            }
            _ => None,
        }
    }
}

/// How [`ParametricScene::from_formulas`] treats orientation and unused names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BuildOptions {
    /// Orient the foliation by the reference's convention at the starting
    /// values ([`Oriented::auto`]); `false` keeps it as given.
    pub orient: bool,
    /// Leave out free parameters that no formula uses instead of rejecting
    /// them (for comparing laws that use different subsets).
    pub drop_unused: bool,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            orient: true,
            drop_unused: false,
        }
    }
}

impl ParametricScene {
    /// Parse the formulas with the free names bound as variables after each
    /// formula's own (`params` holds the fixed ones) and check the free
    /// parameters: a name that clashes with a coordinate, `theta`, `pi`, the
    /// label or a fixed parameter, that no formula uses, or whose start lies
    /// outside its bounds is an error (unused names are left out instead with
    /// [`BuildOptions::drop_unused`]). `points` orient the foliation as
    /// [`Oriented::auto`] does, at the starting values.
    #[allow(clippy::too_many_arguments)]
    pub fn from_formulas(
        geometry: crate::model::geometry::Geometry,
        foliation: FoliationInput<'_>,
        stress: StressInput<'_>,
        body: BodyForce,
        params: &crate::expr::Params,
        free: Vec<FreeParameter>,
        points: &[[f64; 2]],
        options: BuildOptions,
    ) -> crate::error::Result<Self> {
        use crate::error::Error;
        let bad = |name: &str, reason: String| Error::Malformed {
            quantity: "free parameter",
            text: name.to_string(),
            reason,
        };
        if free.is_empty() && !options.drop_unused {
            return Err(Error::Invalid(
                "no free parameter: name at least one".into(),
            ));
        }
        if free.len() > MAX_FREE {
            return Err(bad(
                &free[MAX_FREE].name,
                format!("at most {MAX_FREE} parameters can be free at once"),
            ));
        }
        let coords = geometry.coordinate_names();
        let label = match &foliation {
            FoliationInput::Formula {
                kind: "family",
                label,
                ..
            } => Some(*label),
            _ => None,
        };
        for (i, f) in free.iter().enumerate() {
            let n = f.name.as_str();
            let valid = n
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
            if !valid {
                return Err(bad(n, "is not a name (letters, digits, _)".into()));
            }
            if coords.contains(&n) || n == "theta" || n == "pi" || label == Some(n) {
                return Err(bad(
                    n,
                    "clashes with a coordinate, theta, pi or the label".into(),
                ));
            }
            if params.contains_key(n) {
                return Err(bad(
                    n,
                    "is also given a fixed value (--param); give it one role".into(),
                ));
            }
            if free[..i].iter().any(|g| g.name == f.name) {
                return Err(bad(n, "is named twice".into()));
            }
            if f.lower.is_nan() || f.upper.is_nan() || f.lower > f.upper {
                return Err(bad(n, format!("bounds {}..{} are empty", f.lower, f.upper)));
            }
            if !f.start.is_finite() || f.start < f.lower || f.start > f.upper {
                return Err(bad(
                    n,
                    format!(
                        "start {} lies outside its bounds {}..{}",
                        f.start, f.lower, f.upper
                    ),
                ));
            }
        }
        // For a second pass without the unused names (a given foliation is
        // moved back out of the parsed one instead of cloned).
        let formula_again = match &foliation {
            FoliationInput::Formula { .. } => Some(foliation.clone()),
            FoliationInput::Given(_) => None,
        };
        let stress_again = stress;
        let names: Vec<&str> = free.iter().map(|f| f.name.as_str()).collect();
        let parse = |src: &str, own: &[&str], quantity: &'static str| {
            let mut vars = own.to_vec();
            vars.extend(&names);
            Expr::parse(src, &vars, params).map_err(|e| Error::Formula {
                quantity,
                source: e,
            })
        };
        // used[j]: some formula reads free parameter j.
        let mut used = vec![false; free.len()];
        let mut mark = |e: &Expr, own: usize| {
            for (j, u) in used.iter_mut().enumerate() {
                *u |= e.uses_var(own + j);
            }
        };
        let foliation_formula = match &foliation {
            FoliationInput::Formula {
                kind,
                source,
                label,
            } => Some((*kind, *source, *label)),
            FoliationInput::Given(_) => None,
        };
        let fol = match foliation {
            FoliationInput::Formula {
                kind,
                source,
                label,
            } => match kind {
                "omega" => {
                    let e = parse(source, &coords, "omega")?;
                    mark(&e, 2);
                    // The same sheets through the argument of a monotone
                    // outer function (FoliationSpec::from_formula does the
                    // same): no erfc of nested parameter duals.
                    FormulaFoliation::Level(ParamLevelSet(e.level_core().unwrap_or(e)))
                }
                "theta" => {
                    let e = parse(source, &coords, "theta")?;
                    mark(&e, 2);
                    FormulaFoliation::Angle(ParamAngleField(e))
                }
                "family" => {
                    if label == "z" || label == geometry.horizontal() || label == "pi" {
                        return Err(Error::Malformed {
                            quantity: "label",
                            text: label.to_string(),
                            reason: "clashes with a coordinate or constant".into(),
                        });
                    }
                    let e = parse(source, &["z", label], "family")?;
                    mark(&e, 2);
                    FormulaFoliation::Family(ParamCurveFamily { f: e, guess: 0.0 })
                }
                other => return Err(Error::Invalid(format!("unknown foliation kind `{other}`"))),
            },
            FoliationInput::Given(spec) => FormulaFoliation::Fixed(Fixed(spec)),
        };
        // Sheets that no free parameter moves take the plain fast path (theta
        // in f64, lifted), so that a law's parameters do not pay for a
        // parameter dual inside omega's second-order jet.
        let fol = match (&fol, &foliation_formula) {
            (FormulaFoliation::Level(ParamLevelSet(e)), Some((kind, src, label)))
            | (FormulaFoliation::Angle(ParamAngleField(e)), Some((kind, src, label)))
            | (FormulaFoliation::Family(ParamCurveFamily { f: e, .. }), Some((kind, src, label)))
                if (0..free.len()).all(|j| !e.uses_var(2 + j)) =>
            {
                FormulaFoliation::Fixed(Fixed(
                    crate::model::foliation::FoliationSpec::from_formula(
                        kind, src, geometry, label, params,
                    )?,
                ))
            }
            _ => fol,
        };
        match stress {
            StressInput::Law { height, .. } => {
                crate::model::constitutive::validate_scene_numbers(geometry, height, body)?
            }
            StressInput::Fields { .. } => {
                crate::model::constitutive::validate_body(geometry, body)?
            }
        }
        let stress = match stress {
            StressInput::Law { law, height } => {
                let pressure = if law.pressure.trim() == "hydrostatic" {
                    ParamPressure::Hydrostatic
                } else {
                    let e = parse(law.pressure, &coords, "pressure")?;
                    mark(&e, 2);
                    ParamPressure::Field(e)
                };
                let law_vars = ["theta", geometry.horizontal(), "z"];
                let mu = parse(law.mu, &law_vars, "mu")?;
                let nu = parse(law.nu, &law_vars, "nu")?;
                let pressure_constant = match &pressure {
                    ParamPressure::Field(e) => e.as_constant(),
                    ParamPressure::Hydrostatic => None,
                };
                crate::model::constitutive::validate_constants(
                    mu.as_constant(),
                    nu.as_constant(),
                    pressure_constant,
                )?;
                mark(&mu, 3);
                mark(&nu, 3);
                FormulaStress::Law(ParametricLaw {
                    mu,
                    nu,
                    pressure,
                    height,
                    body,
                })
            }
            StressInput::Fields { pp, p, tau } => {
                let f = StressFields {
                    pp: parse(pp, &coords, "P'")?,
                    p: parse(p, &coords, "P")?,
                    tau: parse(tau, &coords, "tau")?,
                };
                for e in [&f.pp, &f.p, &f.tau] {
                    mark(e, 2);
                }
                FormulaStress::Fields(f)
            }
        };
        if options.drop_unused && used.iter().any(|u| !u) {
            let kept = free
                .into_iter()
                .zip(&used)
                .filter(|(_, u)| **u)
                .map(|(f, _)| f)
                .collect();
            let foliation = match (fol, formula_again) {
                (FormulaFoliation::Fixed(Fixed(spec)), _) => FoliationInput::Given(spec),
                (_, Some(again)) => again,
                (_, None) => return Err(Error::Invalid("internal: foliation input lost".into())),
            };
            return ParametricScene::from_formulas(
                geometry,
                foliation,
                stress_again,
                body,
                params,
                kept,
                points,
                options,
            );
        }
        if let Some(j) = used.iter().position(|u| !u) {
            return Err(bad(
                &free[j].name,
                "is not used by any formula (the foliation, mu, nu, the pressure or the stress fields)"
                    .into(),
            ));
        }
        let start: Vec<f64> = free.iter().map(|f| f.start).collect();
        let (foliation, orientation) =
            Oriented::surveyed(fol, points, options.orient, |f, h, z| {
                f.theta_jet::<f64>(h, z, &start).ok().map(|t| t.0)
            });
        Ok(ParametricScene {
            geometry,
            foliation,
            orientation,
            stress,
            body,
            free,
        })
    }

    /// The starting values, in the order of [`ParametricScene::free`].
    pub fn start(&self) -> Vec<f64> {
        self.free.iter().map(|f| f.start).collect()
    }
}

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
