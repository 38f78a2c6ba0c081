//! The centre's derivatives with respect to the law's parameters, by
//! forward-mode AD through the shooting problem (the Jacobian of
//! [`crate::studies::rc_fit`]).
//!
//! The open band is the root Rc(p) of gap(Rc, p) = r(z = 0; Rc, p) - Rs.
//! Each direction v (Rc, or one parameter p_k) is integrated with the curve
//! as a `Dual64` state: (r, dr/ds) and their derivatives along v, the
//! right-hand side evaluated in dual numbers (g, g', g'' nested inside, by
//! [`AngleLaw::slope_terms_with`]), and the start on the surface series
//! differentiated too, the surface slope p_H through g'(p_H; p) = 0 (dp_H =
//! -d_p g' / g''). Then dRc/dp_k = -(d gap/dp_k)/(d gap/dRc), and at a fixed
//! height z, dr/dp_k = d_p r + d_Rc r dRc/dp_k (the same for r').

use super::{surface_slope, AngleLaw, Centre};
use crate::error::{Error, Result};
use crate::numerics::ode::integrate;
use crate::studies::unger::UngerOptions;
use num_dual::Dual64;

/// The centre's derivatives with respect to the law's parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensitivity {
    /// dRc/dp_k, one per parameter.
    pub rc: Vec<f64>,
    /// dr/dp_k at the heights of [`Centre::curve`] (z held), one vector per parameter.
    pub curve: Vec<Vec<f64>>,
    /// dr'/dp_k there.
    pub slope: Vec<Vec<f64>>,
}

/// (d r, d r') along one direction (None: Rc; Some(k): parameter k) at the
/// curve's points, bottom first, as `Centre::curve` orders them.
/// `p_h` is the law's surface slope (g'(p_h) = 0).
fn directional(
    law: &AngleLaw,
    c: &Centre,
    p_h: f64,
    opt: &UngerOptions,
    dir: Option<usize>,
) -> Result<Vec<[f64; 2]>> {
    let seed = |on: bool| if on { 1.0 } else { 0.0 };
    let values: Vec<Dual64> = law
        .values()
        .iter()
        .enumerate()
        .map(|(j, v)| Dual64::new(*v, seed(dir == Some(j))))
        .collect();
    let rc = Dual64::new(c.rc, seed(dir.is_none()));
    let [_, g1, g2] = law.slope_terms_with(Dual64::from(p_h), &values);
    let p_h = Dual64::new(p_h, -g1.eps / g2.re);
    let [g_h, _, g2_h] = law.slope_terms_with(p_h, &values);
    let height = c.height;
    let s0 = opt.series_start * height;
    let curv = g_h / (rc * g2_h);
    let r0 = rc - p_h * s0 + curv * (0.5 * s0 * s0);
    let q0 = -p_h + curv * s0;
    let f = |s: f64, y: &[f64; 4]| {
        let r = Dual64::new(y[0], y[2]);
        let q = Dual64::new(y[1], y[3]);
        let [g, g1, g2] = law.slope_terms_with(-q, &values);
        let rpp = ((g + q * g1) * 2.0 / r + g1 / s) / g2;
        [q.re, rpp.re, q.eps, rpp.eps]
    };
    let samples = c.curve.len() - 1;
    let out = integrate(
        f,
        s0,
        height,
        [r0.re, q0.re, r0.eps, q0.eps],
        opt.tol,
        samples,
    )
    .map_err(|why| Error::Invalid(format!("centre sensitivity: {why}")))?;
    let mut d: Vec<[f64; 2]> = vec![[rc.eps, p_h.eps]];
    d.extend(out.iter().map(|(_, y)| [y[2], -y[3]]));
    d.reverse();
    Ok(d)
}

/// The derivatives of the centre `c` (the open band of [`super::solve`]
/// for `law` with options `opt`) with respect to the law's parameters.
pub fn sensitivity(law: &AngleLaw, c: &Centre, opt: &UngerOptions) -> Result<Sensitivity> {
    let p_h = surface_slope(law)?;
    let by_rc = directional(law, c, p_h, opt, None)?;
    let d_gap = by_rc[0][0];
    if !(d_gap.is_finite() && d_gap != 0.0) {
        return Err(Error::Invalid(format!(
            "centre sensitivity: r(0) does not move with Rc (d r(0)/d Rc = {d_gap}): the root is degenerate (a fold)"
        )));
    }
    let mut out = Sensitivity {
        rc: Vec::new(),
        curve: Vec::new(),
        slope: Vec::new(),
    };
    for k in 0..law.values().len() {
        let by_p = directional(law, c, p_h, opt, Some(k))?;
        let d_rc = -by_p[0][0] / d_gap;
        out.rc.push(d_rc);
        out.curve.push(
            by_p.iter()
                .zip(&by_rc)
                .map(|(p, r)| p[0] + r[0] * d_rc)
                .collect(),
        );
        out.slope.push(
            by_p.iter()
                .zip(&by_rc)
                .map(|(p, r)| p[1] + r[1] * d_rc)
                .collect(),
        );
    }
    Ok(out)
}
