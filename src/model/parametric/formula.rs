//! The parametric foliation and stress of formulas: the kinds the scene
//! files and the command line give, with their batch forms.

use super::*;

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
