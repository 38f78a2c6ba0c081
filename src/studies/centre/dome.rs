//! The dome for a friction law mu(theta): the closed branch of the
//! minimum-torque principle ([`crate::studies::dome`] for constant mu) with
//! the weight mu(theta) of the sheet's angle, the selection between it and
//! the open band by the smaller torque, and the height where they switch.
//!
//! Along a curve of direction (dr/ds, dz/ds) = (sin(phi), cos(phi)) that
//! goes down from the axis (phi in [pi/2, 3 pi/2)) the sheet's angle is
//! theta = phi - pi (r' = dr/dz = tan(phi)), and the torque is f = integral
//! of (H - z) r^2 m(phi) ds with m(phi) = mu(phi - pi). Its Euler-Lagrange
//! equation in the angle is the open band's (docs/theory.md):
//!
//!   (m + m'') dphi/ds = 2 (m cos(phi) - m' sin(phi))/r + (m sin(phi) + m' cos(phi))/(H - z).
//!
//! **The apex.** Near the axis the 1/r term dominates, so a regular curve
//! leaves the axis at an angle phi_a where A(phi) = m cos(phi) - m' sin(phi)
//! vanishes, i.e. d/dphi (m / sin(phi)) = 0: horizontally (phi_a = pi/2)
//! when mu'(-pi/2) = 0 (constant mu, or a law such as mu0 (1 - q
//! sin(theta)^2/2)), or on a cone. Since A' = -(m + m'') sin(phi), the root
//! is simple where Legendre's condition holds, and phi = phi_a + c s with c =
//! (m sin(phi_a) + m' cos(phi_a)) / (3 (m + m'') (H - z_a)) is the only
//! regular start (the other solutions go as s^-2); for constant mu it is
//! Unger's c = 1/(3 (H - z_a)). Where no such angle lies between the
//! horizontal and the vertical (the reference's mu0 (1 - q theta^2/2) for q >
//! 0, whose friction is least at the horizontal, with a corner there), the
//! least-torque surface would have a flat top; that is not solved, and
//! [`solve_dome`] says so ([`UngerError::SingularApex`]).

use super::AngleLaw;
use crate::studies::dome::{roots_on_unit_interval, shoot_weighted, Apex, DomeShot};
use crate::studies::unger::{self, UngerError, UngerOptions};
use std::cell::Cell;
use std::f64::consts::{FRAC_PI_2, PI};

/// A dome of a friction law for one filling height.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct LawDome {
    /// Filling height H.
    pub height: f64,
    /// Slit radius Rs.
    pub rs: f64,
    /// Apex height z_a, where the surface meets the axis.
    pub apex_height: f64,
    /// The angle below the horizontal at which the surface leaves the axis,
    /// phi_a - pi/2 (0: horizontally; > 0: a cone).
    pub apex_cone_angle: f64,
    /// The torque f = integral of (H - z) mu(theta) r^2 ds, the open band's
    /// normalisation ([`super::Centre::torque`]).
    pub torque: f64,
    /// The smallest (mu + mu'')/mu along the curve (Legendre's margin, > 0).
    pub legendre_margin: f64,
    /// Other domes (apex height, torque), if any.
    pub other_roots: Vec<[f64; 2]>,
    /// The curve, [[z, r], ...], from the apex (r = 0) to the slit.
    pub curve: Vec<[f64; 2]>,
}

/// The sheet's angle theta in [-pi/2, pi/2) of a curve of direction phi.
fn sheet_angle(phi: f64) -> f64 {
    if phi >= FRAC_PI_2 {
        phi - PI
    } else {
        phi
    }
}

/// The angles in [pi/2, pi) at which a dome can leave the axis regularly:
/// the roots of A = m cos(phi) - m' sin(phi) where A falls (A' = -(m + m'')
/// sin(phi) < 0, Legendre's condition).
fn apex_angles(weight: &dyn Fn(f64) -> [f64; 3]) -> Result<Vec<f64>, UngerError> {
    let a = |phi: f64| {
        let [m, m1, _] = weight(phi);
        let v = m * phi.cos() - m1 * phi.sin();
        v.is_finite().then_some(v)
    };
    let [m_h, dm_h, _] = weight(FRAC_PI_2);
    if m_h.is_nan() || m_h <= 0.0 {
        return Err(crate::error::Error::Invalid(format!(
            "friction law: mu = {m_h} at the horizontal (theta = -pi/2); the dome needs it positive"
        ))
        .into());
    }
    if dm_h.abs() <= 1e-12 * m_h {
        return Ok(vec![FRAC_PI_2]);
    }
    let n = 256;
    let mut roots = Vec::new();
    let mut prev = (FRAC_PI_2, a(FRAC_PI_2));
    for i in 1..=n {
        let phi = FRAC_PI_2 + FRAC_PI_2 * i as f64 / n as f64;
        let cur = (phi, a(phi));
        if let ((pa, Some(ga)), (pb, Some(gb))) = (prev, cur)
            && ga > 0.0
            && gb <= 0.0
            && let Some(r) = unger::refine(&a, pa, pb, ga)
        {
            roots.push(r);
        }
        prev = cur;
    }
    if roots.is_empty() {
        return Err(UngerError::SingularApex { dmu: dm_h });
    }
    Ok(roots)
}

/// The angles below the horizontal, phi_a - pi/2 in [0, pi/2), at which a
/// dome of the law can leave the axis regularly (the same at every filling
/// height), or [`solve_dome`]'s error where there is none.
pub fn apex_cone_angles(law: &AngleLaw) -> Result<Vec<f64>, UngerError> {
    let angles = apex_angles(&|phi: f64| law.angle_terms(sheet_angle(phi)))?;
    Ok(angles.into_iter().map(|a| a - FRAC_PI_2).collect())
}

/// The dome of the law at filling height `height` and slit radius `rs`,
/// the one of least torque when several apex heights (or apex angles) close
/// on the slit.
pub fn solve_dome(
    law: &AngleLaw,
    height: f64,
    rs: f64,
    opt: &UngerOptions,
) -> Result<LawDome, UngerError> {
    unger::check_inputs(height, rs, opt)?;
    let weight = |phi: f64| law.angle_terms(sheet_angle(phi));
    let angles = apex_angles(&weight)?;
    let mut shots: Vec<(f64, f64, DomeShot)> = Vec::new();
    let mut failed = None;
    for angle in angles {
        let shape = Apex {
            weight: &weight,
            angle,
            failed: Cell::new(None),
        };
        let gap = |a: f64| shoot_weighted(&shape, a * height, height, rs, opt, 2).map(|s| s.gap);
        for a in roots_on_unit_interval(&gap) {
            if let Some(s) = shoot_weighted(&shape, a * height, height, rs, opt, opt.samples) {
                shots.push((a * height, angle, s));
            }
        }
        failed = failed.or(shape.failed.get());
    }
    shots.sort_by(|a, b| a.2.torque.total_cmp(&b.2.torque));
    let Some((apex, angle, best)) = shots.first() else {
        if let Some(phi) = failed {
            let [m, _, m2] = weight(phi);
            return Err(UngerError::NoMinimum {
                theta: sheet_angle(phi),
                margin: (m + m2) / m,
            });
        }
        return Err(UngerError::NoDome { ratio: height / rs });
    };
    Ok(LawDome {
        height,
        rs,
        apex_height: *apex,
        apex_cone_angle: angle - FRAC_PI_2,
        torque: best.torque,
        legendre_margin: best.margin,
        other_roots: shots[1..].iter().map(|(a, _, s)| [*a, s.torque]).collect(),
        curve: best.path.clone(),
    })
}
