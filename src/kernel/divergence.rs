//! div(sigma) in the SFS basis, three independent ways.
//!
//! * [`div_closed_form`]: the paper's eq. (18) (label `eq:euler`) for the
//!   axisymmetric scene, and the same equations without the 1/r terms for
//!   the planar scene (the unlabelled eqnarray before `eq:27`).
//! * [`div_frame`]: the general moving-frame formula for any orthonormal frame,
//!   (div sigma)_c = sum_a d_a s_ac + sum_a s_ac sum_i connection[i][a][i]
//!   + sum_{a,b} s_ab connection[a][b][c], built from the connection table.
//! * [`div_cartesian`]: d_j sigma_ij of the embedded 3D Cartesian stress field,
//!   differentiated by AD in (X, Y, Z) and projected on the frame. It shares
//!   nothing with the other two but the foliation and the stress model.
//!
//! All three return the components along (e1, e2, e3).

use crate::ad::jet::{jet3, seed3};
use crate::ad::vmath;
use crate::ad::DualF64;
use crate::error::Undefined;
use crate::kernel::frame::{grad2, seed2, Jet2, ShearFreeFrame};
use crate::model::foliation::Foliation;
use crate::model::geometry::Geometry;
use crate::model::stress::{sfs_matrix, StressModel};
use nalgebra::{Const, U1};

/// The SFS stress components (P', P, tau) at a point with their (h, z) gradients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StressJet {
    /// [P', P, tau].
    pub value: [f64; 3],
    /// Gradients (d_h, d_z) of P', P and tau, derivatives of theta(h, z)
    /// included for constitutive laws.
    pub grad: [[f64; 2]; 3],
}

/// The frame and the stress jet at (h, z): one evaluation of theta as a
/// first-order dual serves both.
pub fn frame_and_stress<F: Foliation, S: StressModel>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    h: f64,
    z: f64,
) -> Result<(ShearFreeFrame, StressJet), Undefined> {
    ShearFreeFrame::check_point(geometry, h, z)?;
    let (hd, zd) = seed2(h, z);
    let theta: Jet2 = foliation.theta_jet(h, z)?;
    let frame = ShearFreeFrame::from_theta(geometry, [h, z], theta)?;
    let s = stress.components(hd, zd, theta);
    let jet = StressJet {
        value: [s[0].re, s[1].re, s[2].re],
        grad: [grad2(s[0]), grad2(s[1]), grad2(s[2])],
    };
    let finite = jet
        .value
        .iter()
        .chain(jet.grad.iter().flatten())
        .all(|v| v.is_finite());
    if !finite {
        return Err(Undefined::NonFinite {
            what: "the stress or its gradient",
        });
    }
    Ok((frame, jet))
}

/// Eq. (18) (`eq:euler`), left-hand sides:
/// [dP'/dx^1 + (P - P')(kappa3 - sin(theta)/r),
///  dtau/dx^3 + (kappa1 - 2 cos(theta)/r) tau,
///  dP/dx^3 + (P - P') kappa1];
/// in the planar scene the 1/r terms are absent.
pub fn div_closed_form(frame: &ShearFreeFrame, stress: &StressJet) -> [f64; 3] {
    eq18(
        frame.geometry,
        frame.coords[0],
        frame.theta.sin_cos(),
        [frame.kappa1, frame.kappa3],
        stress.value,
        [
            frame.d(0, stress.grad[0]),
            frame.d(2, stress.grad[2]),
            frame.d(2, stress.grad[1]),
        ],
    )
}

/// The left-hand sides of eq. (18) from (sin(theta), cos(theta)), the
/// curvatures, the stress values and the three frame derivatives it needs,
/// [dP'/dx^1, dtau/dx^3, dP/dx^3]; `h` is r in the axisymmetric scene.
#[inline]
pub fn eq18<D: DualF64>(
    geometry: Geometry,
    h: f64,
    (s, c): (D, D),
    kappa: [D; 2],
    [pp, p, tau]: [D; 3],
    d: [D; 3],
) -> [D; 3] {
    let inv_r = match geometry {
        Geometry::Axisymmetric => 1.0 / h,
        Geometry::Planar => 0.0,
    };
    [
        d[0] + (p - pp) * (kappa[1] - s * inv_r),
        d[1] + (kappa[0] - c * (2.0 * inv_r)) * tau,
        d[2] + (p - pp) * kappa[0],
    ]
}

/// The general moving-frame divergence (conventions.md), for any orthonormal
/// frame: returns the components and, per component, the sum of the absolute
/// values of its terms (the scale against which rounding is judged).
pub fn div_frame_with_scale(frame: &ShearFreeFrame, stress: &StressJet) -> ([f64; 3], [f64; 3]) {
    let s = sfs_matrix(stress.value);
    let ds = |a: usize, b: usize| -> f64 {
        // d_a s_ab: only the non-zero SFS components have gradients.
        let g = match (a.min(b), a.max(b)) {
            (0, 0) => stress.grad[0],
            (1, 1) | (2, 2) => stress.grad[1],
            (1, 2) => stress.grad[2],
            _ => return 0.0,
        };
        frame.d(a, g)
    };
    let gam = &frame.connection;
    let div_e: [f64; 3] = std::array::from_fn(|a| (0..3).map(|i| gam[i][a][i]).sum());
    let mut out = [0.0; 3];
    let mut scale = [0.0; 3];
    for c in 0..3 {
        let mut terms = [0.0; 15];
        for a in 0..3 {
            terms[5 * a] = ds(a, c);
            terms[5 * a + 1] = s[a][c] * div_e[a];
            for b in 0..3 {
                terms[5 * a + 2 + b] = s[a][b] * gam[a][b][c];
            }
        }
        out[c] = terms.iter().sum();
        scale[c] = terms.iter().map(|t| t.abs()).sum();
    }
    (out, scale)
}

/// The general moving-frame divergence; see [`div_frame_with_scale`].
pub fn div_frame(frame: &ShearFreeFrame, stress: &StressJet) -> [f64; 3] {
    div_frame_with_scale(frame, stress).0
}

pub use crate::ad::jet::Jet3;

/// d_j sigma_ij of the 3D Cartesian stress field at the scene point (h, z),
/// embedded at azimuth `phi` (axisymmetric) or at y = `phi` (planar),
/// projected on the frame (e1, e2, e3) built in Cartesian components there.
pub fn div_cartesian<F: Foliation, S: StressModel>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    h: f64,
    z: f64,
    phi: f64,
) -> Result<[f64; 3], Undefined> {
    div_cartesian_and_theta(geometry, foliation, stress, h, z, phi).map(|(d, _)| d)
}

/// [`div_cartesian`] together with theta at the point (its value from the
/// same 3D evaluation), for callers that need it as well, e.g. for the body
/// force along the frame, without evaluating the foliation again.
pub fn div_cartesian_and_theta<F: Foliation, S: StressModel>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    h: f64,
    z: f64,
    phi: f64,
) -> Result<([f64; 3], f64), Undefined> {
    ShearFreeFrame::check_point(geometry, h, z)?;
    let p = geometry.embed(h, z, phi);
    let x = seed3(p);
    let (zero, one) = (Jet3::from(0.0), Jet3::from(1.0));
    // Horizontal coordinate, its unit vector e_h and the flow direction e2.
    let hc = geometry.horizontal_at(x);
    let (e_h, e_2) = match geometry {
        Geometry::Axisymmetric => ([x[0] / hc, x[1] / hc, zero], [-x[1] / hc, x[0] / hc, zero]),
        Geometry::Planar => ([one, zero, zero], [zero, one, zero]),
    };
    let theta = foliation.theta_cartesian(geometry, p)?;
    // sin and cos of theta as first-order jets: the values by the
    // branch-free kernel, the gradients by the chain rule.
    let (sn, cn) = vmath::sin_cos(theta.re);
    let gt = theta.eps.unwrap_generic(Const::<3>, U1);
    let (s, c) = (jet3(sn, (gt * cn).into()), jet3(cn, (gt * -sn).into()));
    // e1 = s e_h + c e_z and e3 = s e_z - c e_h, with e_h horizontal.
    let e1: [Jet3; 3] = [e_h[0] * s, e_h[1] * s, c];
    let e3: [Jet3; 3] = [-(e_h[0] * c), -(e_h[1] * c), s];
    let [pp, pr, tau] = stress.components(hc, x[2], theta);
    // sigma is symmetric: each entry above the diagonal is built once and
    // its gradient serves d_j sigma_ij and d_i sigma_ji.
    let mut div = [0.0; 3];
    for i in 0..3 {
        for j in i..3 {
            let sij = pp * e1[i] * e1[j]
                + pr * (e_2[i] * e_2[j] + e3[i] * e3[j])
                + tau * (e_2[i] * e3[j] + e3[i] * e_2[j]);
            let g = sij.eps.unwrap_generic(Const::<3>, U1);
            div[i] += g[j];
            if j != i {
                div[j] += g[i];
            }
        }
    }
    if !div.iter().all(|v| v.is_finite()) {
        return Err(Undefined::NonFinite {
            what: "the Cartesian divergence",
        });
    }
    let proj = |e: &[Jet3; 3]| e[0].re * div[0] + e[1].re * div[1] + e[2].re * div[2];
    Ok(([proj(&e1), proj(&e_2), proj(&e3)], theta.re))
}
