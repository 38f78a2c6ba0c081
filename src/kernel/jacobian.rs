//! The residual R = div(sigma) - F together with its Jacobian dR/dp with
//! respect to free parameters p of the foliation and the stress model, from
//! one AD evaluation of forward-mode duals. No finite differences.
//!
//! * [`residual_parametric`] is the generic reference (eq. (18), `eq:euler`,
//!   with the stress of [`ParametricStress`] through num-dual's nested space
//!   dual over the number type `T` of the parameters): with `f64` it is the
//!   plain residual, with a parameter dual (`DualSVec64<K>`) it carries dR/dp.
//! * [`residual_jacobian`] (per point), [`bulk_residual_jacobian`] and
//!   [`residual_jacobian_into`] (the allocation-free batch calls, the
//!   `bulk_*` pattern of [`crate::kernel::batch`]) take theta's jet in the
//!   parameter dual (`DualSVec64<K>`, K >= the number of free parameters)
//!   and the stress on flat [`SpaceParamJet`]s (value, gradient, parameter
//!   derivatives and mixed derivatives in fixed arrays), the same numbers as
//!   the nested dual to rounding at a fraction of its cost. On sheets that no
//!   parameter moves, the batch calls take theta's jets from the foliation's
//!   batch form and every column dR/dp_j from eq. (18) of the stress's
//!   parameter derivatives: eq. (18) is linear in the stress and its
//!   gradient, and the body force does not depend on the parameters.
//!
//! A Gauss-Newton loop of a downstream solver, fitting q in
//! mu(theta) = mu0 (1 - q theta^2 / 2) to the small-angle sheets of `eq:res`
//! (planar scene, H = 1, q = 1.5):
//!
//! ```
//! use shearfree::prelude::*;
//! use shearfree::kernel::jacobian::{residual_jacobian_into, ResidualJacobian};
//! use shearfree::model::parametric::{ParamAngleField, ParametricLaw, ParamPressure};
//! use shearfree::expr::{Expr, Params};
//! let fixed = Params::from([("Q".to_string(), 1.5)]);
//! let sheets = ParamAngleField(
//!     Expr::parse("-x/((1 + Q)*(1 - z)*ln(1 - z))", &["x", "z"], &fixed).unwrap(),
//! );
//! let free = ["theta", "x", "z", "q"]; // mu and nu read [theta, x, z, q...]
//! let law = ParametricLaw {
//!     mu: Expr::parse("0.4*(1 - q*theta^2/2)", &free, &Params::new()).unwrap(),
//!     nu: Expr::parse("1", &free, &Params::new()).unwrap(),
//!     pressure: ParamPressure::Hydrostatic,
//!     height: 1.0,
//!     body: BodyForce { rho_g: 1.0, incline: 0.0 },
//! };
//! let points: Vec<[f64; 2]> = (0..50)
//!     .map(|i| [-0.01 + 0.02 * (i % 10) as f64 / 9.0, 0.2 + 0.1 * (i / 10) as f64])
//!     .collect();
//! let mut out = vec![Err(Undefined::DegenerateGradient); points.len()];
//! let mut q = 0.0;
//! for _ in 0..3 {
//!     residual_jacobian_into(Geometry::Planar, &sheets, &law, law.body, &[q], &points, &mut out)
//!         .unwrap();
//!     // Normal equations for one parameter: dq = -sum(J R) / sum(J J).
//!     let (mut jr, mut jj) = (0.0, 0.0);
//!     for rj in out.iter().flatten() {
//!         for c in 0..3 {
//!             jr += rj.jacobian[c][0] * rj.residual[c];
//!             jj += rj.jacobian[c][0] * rj.jacobian[c][0];
//!         }
//!     }
//!     q -= jr / jj;
//! }
//! // eq:res solves the balance to lowest order in theta (here |theta| < 0.02).
//! assert!((q - 1.5).abs() < 1e-3 * 1.5, "{q}");
//! ```

use crate::ad::jet::Jet2;
use crate::ad::mixed::SpaceParamJet;
use crate::ad::DualF64;
use crate::error::{Error, Result, Undefined};
use crate::kernel::batch::{same_length, BLOCK};
use crate::kernel::frame::{ShearFreeFrame, CHUNK};
use crate::kernel::residual::{
    balance_from_jets, divergence_in_frame, finite_residual, finite_theta,
};
use crate::model::constitutive::BodyForce;
use crate::model::geometry::Geometry;
use crate::model::parametric::{ParametricFoliation, ParametricStress, MAX_FREE};
use crate::quantity::Quantity;
use nalgebra::{Const, U1};
use num_dual::{Derivative, DualSVec, DualSVec64};
use rayon::prelude::*;

/// What [`residual_parametric`] returns, in its number type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParametricResidual<T> {
    /// Sheet angle.
    pub theta: T,
    /// [P', P, tau].
    pub stress: [T; 3],
    /// [R1, R2, R3] = div(sigma) - F along (e1, e2, e3).
    pub residual: [T; 3],
}

/// R = div(sigma) - F at (h, z) for parameters `params`, in the number type
/// `T` of the parameters: `f64` for the residual, `DualSVec64<K>` for the
/// residual and dR/dp. eq. (18) with the stress and its gradient from AD
/// (theta's gradient included, for laws of theta).
pub fn residual_parametric<T, F, S>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    params: &[T],
    h: f64,
    z: f64,
) -> std::result::Result<ParametricResidual<T>, Undefined>
where
    T: DualF64,
    F: ParametricFoliation,
    S: ParametricStress,
{
    ShearFreeFrame::check_point(geometry, h, z)?;
    let (theta, gt) = foliation.theta_jet(h, z, params)?;
    finite_theta(theta, gt)?;
    // The stress as a first-order dual in (h, z) over T.
    type J<T> = DualSVec<T, 2>;
    let hd = J::<T>::from_re(T::from(h)).derivative(0);
    let zd = J::<T>::from_re(T::from(z)).derivative(1);
    let td = J::<T>::new(
        theta,
        num_dual::Derivative::some(nalgebra::SVector::from(gt)),
    );
    let mut p = [J::<T>::from(0.0); MAX_FREE];
    for (o, v) in p.iter_mut().zip(params) {
        *o = J::<T>::from_re(*v);
    }
    let st = stress.components(hd, zd, td, &p[..params.len()]);
    let grad = |x: J<T>| {
        let g = x.eps.unwrap_generic(Const::<2>, U1);
        [g[0], g[1]]
    };
    let value = [st[0].re, st[1].re, st[2].re];
    let residual = balance_from_jets(
        geometry,
        h,
        theta,
        gt,
        value,
        [grad(st[0]), grad(st[1]), grad(st[2])],
        body,
    )
    .residual;
    finite_residual(&residual)?;
    Ok(ParametricResidual {
        theta,
        stress: value,
        residual,
    })
}

/// The residual and its Jacobian at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResidualJacobian {
    /// Sheet angle.
    pub theta: f64,
    /// [R1, R2, R3] = div(sigma) - F along (e1, e2, e3).
    pub residual: [f64; 3],
    /// `jacobian[c][j]` = dR_c / dp_j for j < the number of free
    /// parameters; the rest is 0.
    pub jacobian: [[f64; MAX_FREE]; 3],
    /// [P', P, tau] at the point.
    pub stress: [f64; 3],
    /// `stress_jacobian[c][j]` = d(P', P, tau)_c / dp_j (for residuals
    /// relative to the stress, by the quotient rule).
    pub stress_jacobian: [[f64; MAX_FREE]; 3],
}

/// theta's jet at a point, as the batch calls have taken it before the
/// balance (or not).
#[derive(Clone, Copy)]
enum Sheets<const K: usize> {
    /// Not taken: per point, with its parameter derivatives.
    Untaken,
    /// Sheets that no parameter moves, from the foliation's batch form.
    Fixed(std::result::Result<Jet2, Undefined>),
    /// With its parameter derivatives, from the foliation's batch form.
    Moving(std::result::Result<SpaceParamJet<K>, Undefined>),
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn jacobian_k<const K: usize, F: ParametricFoliation, S: ParametricStress>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    params: &[f64],
    h: f64,
    z: f64,
    sheets: Sheets<K>,
) -> std::result::Result<ResidualJacobian, Undefined> {
    if let Sheets::Fixed(t) = sheets {
        return jacobian_on_fixed_sheets::<K, S>(geometry, stress, body, params, h, z, t?);
    }
    // Sheets that move with the parameters: theta's jet in the parameter
    // dual, then the stress on flat jets and eq. (18) in the parameter dual
    // (the frame now depends on the parameters, so the columns are not
    // linear in the stress alone).
    ShearFreeFrame::check_point(geometry, h, z)?;
    let theta_jet = match sheets {
        Sheets::Moving(t) => t?,
        _ => foliation.theta_space_param::<K>(h, z, params)?,
    };
    finite_theta(theta_jet.re, theta_jet.grad)?;
    let (theta, gt) = theta_jet.to_parameter_duals();
    let st = stress.components_space_param::<K>(h, z, theta_jet, params);
    let dual = |v: f64, d: [f64; K]| DualSVec64::<K>::new(v, Derivative::some(d.into()));
    let value = st.map(|x| dual(x.re, x.param));
    let grad = st.map(|x| [dual(x.grad[0], x.mixed[0]), dual(x.grad[1], x.mixed[1])]);
    let residual = balance_from_jets(geometry, h, theta, gt, value, grad, body).residual;
    finite_residual(&residual)?;
    let r = ParametricResidual {
        theta,
        stress: value,
        residual,
    };
    let k = params.len();
    let derivatives = |x: &[DualSVec64<K>; 3]| {
        let mut out = [[0.0; MAX_FREE]; 3];
        for (row, xc) in out.iter_mut().zip(x) {
            let g = xc.eps.unwrap_generic(Const::<K>, U1);
            row[..k].copy_from_slice(&g.as_slice()[..k]);
        }
        out
    };
    let jacobian = derivatives(&r.residual);
    let stress_jacobian = derivatives(&r.stress);
    finite_derivatives(&jacobian, &stress_jacobian, params.len())?;
    Ok(ResidualJacobian {
        theta: r.theta.re,
        residual: [r.residual[0].re, r.residual[1].re, r.residual[2].re],
        jacobian,
        stress: [r.stress[0].re, r.stress[1].re, r.stress[2].re],
        stress_jacobian,
    })
}

/// R and dR/dp on sheets that no parameter moves (theta's jet `t` from the
/// foliation's batch form): the stress as [`SpaceParamJet`]s, R by eq. (18)
/// in f64, and each column dR/dp_j by eq. (18) of the stress's parameter
/// derivatives. eq. (18) is linear in the stress and its gradient, and the
/// body force does not depend on the parameters, so the columns are exact
/// (no nested dual arithmetic in the balance).
#[allow(clippy::too_many_arguments)]
#[inline]
fn jacobian_on_fixed_sheets<const K: usize, S: ParametricStress>(
    geometry: Geometry,
    stress: &S,
    body: BodyForce,
    params: &[f64],
    h: f64,
    z: f64,
    t: Jet2,
) -> std::result::Result<ResidualJacobian, Undefined> {
    ShearFreeFrame::check_point(geometry, h, z)?;
    let gt = crate::ad::jet::grad2(t);
    let theta = t.re;
    finite_theta(theta, gt)?;
    let st =
        stress.components_space_param::<K>(h, z, SpaceParamJet::with_gradient(theta, gt), params);
    let value = st.map(|x| x.re);
    let b = balance_from_jets(geometry, h, theta, gt, value, st.map(|x| x.grad), body);
    finite_residual(&b.residual)?;
    let mut jacobian = [[0.0; MAX_FREE]; 3];
    let mut stress_jacobian = [[0.0; MAX_FREE]; 3];
    for j in 0..params.len() {
        let dv = st.map(|x| x.param[j]);
        let dg = st.map(|x| [x.mixed[0][j], x.mixed[1][j]]);
        let col = divergence_in_frame(geometry, h, b.sc, b.kappa, dv, dg);
        for (i, (r, sj)) in jacobian.iter_mut().zip(&mut stress_jacobian).enumerate() {
            r[j] = col[i];
            sj[j] = dv[i];
        }
    }
    finite_derivatives(&jacobian, &stress_jacobian, params.len())?;
    Ok(ResidualJacobian {
        theta,
        residual: b.residual,
        jacobian,
        stress: value,
        stress_jacobian,
    })
}

/// Every derivative finite in the first `k` columns (the rest are 0), or
/// the point is undefined.
fn finite_derivatives(
    jacobian: &[[f64; MAX_FREE]; 3],
    stress_jacobian: &[[f64; MAX_FREE]; 3],
    k: usize,
) -> std::result::Result<(), Undefined> {
    // 0 x v is NaN exactly when v is infinite or NaN: one sum, no branch
    // per entry.
    let zero: f64 = jacobian
        .iter()
        .chain(stress_jacobian)
        .flat_map(|row| &row[..k])
        .map(|v| 0.0 * v)
        .sum();
    if zero == 0.0 {
        Ok(())
    } else {
        Err(Undefined::NonFinite {
            what: "the derivative of the residual with respect to a parameter",
        })
    }
}

fn check_count(k: usize) -> Result<()> {
    if k <= MAX_FREE {
        Ok(())
    } else {
        Err(Error::Malformed {
            quantity: Quantity::FreeParameters,
            text: format!("{k}"),
            reason: format!("at most {MAX_FREE} parameters can be free at once"),
        })
    }
}

/// R and dR/dp at (h, z) for the parameter values `params` (at most
/// [`MAX_FREE`]). The dual width is the smallest of 1, 2, 4, 8 that holds
/// them, so k free parameters pay for about k derivative directions.
pub fn residual_jacobian<F: ParametricFoliation, S: ParametricStress>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    params: &[f64],
    h: f64,
    z: f64,
) -> Result<std::result::Result<ResidualJacobian, Undefined>> {
    check_count(params.len())?;
    let run = match params.len() {
        0 | 1 => per_point::<1, F, S>,
        2 => per_point::<2, F, S>,
        3 | 4 => per_point::<4, F, S>,
        _ => per_point::<8, F, S>,
    };
    Ok(run(geometry, foliation, stress, body, params, h, z))
}

fn per_point<const K: usize, F: ParametricFoliation, S: ParametricStress>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    params: &[f64],
    h: f64,
    z: f64,
) -> std::result::Result<ResidualJacobian, Undefined> {
    let untaken = Sheets::<K>::Untaken;
    jacobian_k(geometry, foliation, stress, body, params, h, z, untaken)
}

/// R and dR/dp at each point, on the calling thread: `out[i]` is
/// [`residual_jacobian`] at `points[i]` (to rounding: theta's jets are
/// taken chunk by chunk through the foliation's batch forms). No
/// allocation per point.
pub fn bulk_residual_jacobian<F: ParametricFoliation, S: ParametricStress>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    params: &[f64],
    points: &[[f64; 2]],
    out: &mut [std::result::Result<ResidualJacobian, Undefined>],
) -> Result<()> {
    check_count(params.len())?;
    same_length(points.len(), out.len())?;
    let run = match params.len() {
        0 | 1 => bulk_k::<1, F, S>,
        2 => bulk_k::<2, F, S>,
        3 | 4 => bulk_k::<4, F, S>,
        _ => bulk_k::<8, F, S>,
    };
    run(geometry, foliation, stress, body, params, points, out);
    Ok(())
}

/// [`bulk_residual_jacobian`] with K parameter directions.
fn bulk_k<const K: usize, F: ParametricFoliation, S: ParametricStress>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    params: &[f64],
    points: &[[f64; 2]],
    out: &mut [std::result::Result<ResidualJacobian, Undefined>],
) {
    // Sheets that no parameter moves come from the foliation's batch form
    // without parameter derivatives; the others with them.
    let n = points.len().min(CHUNK);
    let mut fixed = vec![Err(Undefined::DegenerateGradient); n];
    let mut moving = Vec::new();
    for (p, o) in points.chunks(CHUNK).zip(out.chunks_mut(CHUNK)) {
        let t = &mut fixed[..p.len()];
        let at = |p: &[f64; 2], sheets: Sheets<K>| {
            jacobian_k(
                geometry, foliation, stress, body, params, p[0], p[1], sheets,
            )
        };
        if foliation.fixed_theta_jets_into(p, t) {
            for ((o, p), t) in o.iter_mut().zip(p).zip(t.iter()) {
                *o = at(p, Sheets::Fixed(*t));
            }
        } else {
            moving.resize(p.len(), Err(Undefined::DegenerateGradient));
            foliation.theta_space_params_into(p, params, &mut moving);
            for ((o, p), t) in o.iter_mut().zip(p).zip(&moving) {
                *o = at(p, Sheets::Moving(*t));
            }
        }
    }
}

/// R and dR/dp at each point, in parallel blocks (the same values as
/// [`bulk_residual_jacobian`] on any number of threads).
pub fn residual_jacobian_into<F, S>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    params: &[f64],
    points: &[[f64; 2]],
    out: &mut [std::result::Result<ResidualJacobian, Undefined>],
) -> Result<()>
where
    F: ParametricFoliation + Sync,
    S: ParametricStress + Sync,
{
    check_count(params.len())?;
    same_length(points.len(), out.len())?;
    out.par_chunks_mut(BLOCK)
        .zip(points.par_chunks(BLOCK))
        .try_for_each(|(o, p)| {
            bulk_residual_jacobian(geometry, foliation, stress, body, params, p, o)
        })
}
