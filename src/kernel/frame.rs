//! The shear-free-sheet (SFS) frame at a point and its connection coefficients.
//!
//! Index convention (conventions.md): `connection[a][b][c] = e_c . (grad_{e_a} e_b)`,
//! with a, b, c = 0, 1, 2 standing for e1, e2, e3 (the paper's 1, 2, 3).
//! The table is antisymmetric in (b, c) for any orthonormal frame. For the
//! SFS frame of the axisymmetric scene (paper indices):
//! connection[1][1][3] = -kappa1, connection[3][3][1] = kappa3,
//! connection[2][2][1] = -sin(theta)/r, connection[2][2][3] = cos(theta)/r,
//! connection[2][1][2] = sin(theta)/r, connection[2][3][2] = -cos(theta)/r;
//! the planar scene has the same table without the 1/r (hoop) terms.

pub use crate::ad::jet::{grad2, seed2, Jet2};
use crate::ad::DualF64;
use crate::error::Undefined;
use crate::model::foliation::Foliation;
use crate::model::geometry::Geometry;

/// Connection coefficients, `connection[a][b][c] = e_c . (grad_{e_a} e_b)`.
pub type Connection = [[[f64; 3]; 3]; 3];

/// The SFS frame and its derivatives at one point of a scene.
///
/// ```
/// use shearfree::prelude::*;
/// // Cones r = A + z: theta = pi/4 everywhere, kappa1 = kappa3 = 0, and the
/// // hoop terms of the connection are sin(theta)/r and cos(theta)/r.
/// let fol = CurveFamily::new(shearfree::scalar_field!(|z, a| a + z));
/// let f = ShearFreeFrame::at(Geometry::Axisymmetric, &fol, 1.5, 0.5).unwrap();
/// let s = std::f64::consts::FRAC_PI_4.sin();
/// assert!((f.theta - std::f64::consts::FRAC_PI_4).abs() < 1e-14);
/// assert!((f.connection[1][0][1] - s / 1.5).abs() < 1e-14); // [2][1][2] = sin(theta)/r
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShearFreeFrame {
    /// The scene.
    pub geometry: Geometry,
    /// Scene coordinates (h, z): (r, z) or (x, z).
    pub coords: [f64; 2],
    /// Angle of e1 with the z axis.
    pub theta: f64,
    /// (d_h theta, d_z theta).
    pub grad_theta: [f64; 2],
    /// e1, e2, e3 in the local basis (e_h, e_2, e_z), which is the Cartesian
    /// basis (e_x, e_y, e_z) at azimuth phi = 0.
    pub e: [[f64; 3]; 3],
    /// kappa1 = d theta / dx^1, the curvature of the sheets' traces.
    pub kappa1: f64,
    /// kappa3 = d theta / dx^3, the curvature of the integral curves of e3.
    pub kappa3: f64,
    /// The full connection table; see the module docs for the convention.
    pub connection: Connection,
}

/// The SFS frame field (e1, e2, e3) in local components, as functions of theta.
#[inline]
pub fn sfs_frame_field<D: DualF64>(theta: D) -> [[D; 3]; 3] {
    let (s, c) = theta.sin_cos();
    let (zero, one) = (D::from(0.0), D::from(1.0));
    [[s, zero, c], [zero, one, zero], [-c, zero, s]]
}

/// The curvatures [kappa1, kappa3] = [d theta/dx^1, d theta/dx^3] from theta
/// and its gradient (d_h theta, d_z theta), with e1 = (sin theta, cos theta)
/// and e3 = (-cos theta, sin theta) in (e_h, e_z). Generic, so that AD gives
/// their sensitivities too.
#[inline]
pub fn curvatures<D: DualF64>(theta: D, grad_theta: [D; 2]) -> [D; 2] {
    let (s, c) = theta.sin_cos();
    let [th, tz] = grad_theta;
    [s * th + c * tz, -c * th + s * tz]
}

/// Connection coefficients of any orthonormal frame field given in local
/// components (e_h, e_2, e_z) as first-order duals in (h, z):
/// grad_{e_a} e_b = e_a^h d_h e_b + e_a^z d_z e_b + (hoop term of the scene),
/// projected on e_c. Nothing here is specific to the SFS frame.
pub fn connection_table(geometry: Geometry, h: f64, frame: &[[Jet2; 3]; 3]) -> Connection {
    let re = |v: &[Jet2; 3]| [v[0].re, v[1].re, v[2].re];
    let e: [[f64; 3]; 3] = [re(&frame[0]), re(&frame[1]), re(&frame[2])];
    let mut table = [[[0.0; 3]; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            let hoop = geometry.hoop(h, e[a], e[b]);
            let mut d = [0.0; 3];
            for (k, dk) in d.iter_mut().enumerate() {
                let g = grad2(frame[b][k]);
                *dk = e[a][0] * g[0] + e[a][2] * g[1] + hoop[k];
            }
            for c in 0..3 {
                table[a][b][c] = e[c][0] * d[0] + e[c][1] * d[1] + e[c][2] * d[2];
            }
        }
    }
    table
}

/// Points per parallel block of the batch calls (`kernel::batch`): large
/// enough to amortise scheduling, small enough to balance two to a few
/// dozen cores on 1e4..1e7 points.
pub const BLOCK: usize = 4096;

/// Points per batch evaluation of the foliation inside the batch calls (a
/// multiple of the formula tape's block): its scratch stays in the L2 cache,
/// and its buffers are allocated once per call, not per point.
pub(crate) const CHUNK: usize = 1024;

/// theta's jet at the points, chunk by chunk through the foliation's batch
/// form ([`Foliation::theta_jets_into`]), then `finish(point, theta)` per
/// point, with the point checked first ([`ShearFreeFrame::check_point`]),
/// so that each result is that of the per-point call; on the calling thread.
pub(crate) fn theta_jets_by_chunks<F: Foliation, T>(
    geometry: Geometry,
    foliation: &F,
    points: &[[f64; 2]],
    out: &mut [Result<T, Undefined>],
    finish: impl Fn([f64; 2], Jet2) -> Result<T, Undefined>,
) {
    by_chunks(geometry, foliation, points, out, false, |p, t, _| {
        finish(p, t)
    });
}

/// [`theta_jets_by_chunks`] with (sin theta, cos theta) for each point as
/// well, from one [`Foliation::theta_sin_cos_into`] call per chunk (the same
/// bits as [`Foliation::theta_jet_sin_cos`] at the point), for callers that
/// need the numbers and not the frame's duals.
pub(crate) fn theta_sin_cos_by_chunks<F: Foliation, T>(
    geometry: Geometry,
    foliation: &F,
    points: &[[f64; 2]],
    out: &mut [Result<T, Undefined>],
    finish: impl Fn([f64; 2], Jet2, (f64, f64)) -> Result<T, Undefined>,
) {
    by_chunks(geometry, foliation, points, out, true, finish);
}

fn by_chunks<F: Foliation, T>(
    geometry: Geometry,
    foliation: &F,
    points: &[[f64; 2]],
    out: &mut [Result<T, Undefined>],
    sin_cos: bool,
    finish: impl Fn([f64; 2], Jet2, (f64, f64)) -> Result<T, Undefined>,
) {
    let m = points.len().min(CHUNK);
    let mut thetas = vec![Err(Undefined::DegenerateGradient); m];
    let m = if sin_cos { m } else { 0 };
    let (mut sin, mut cos) = (vec![0.0; m], vec![0.0; m]);
    for (p, o) in points.chunks(CHUNK).zip(out.chunks_mut(CHUNK)) {
        let t = &mut thetas[..p.len()];
        if sin_cos {
            let n = p.len();
            foliation.theta_sin_cos_into(p, t, &mut sin[..n], &mut cos[..n]);
        } else {
            foliation.theta_jets_into(p, t);
        }
        for (i, ((o, p), t)) in o.iter_mut().zip(p).zip(t.iter()).enumerate() {
            let sc = if sin_cos {
                (sin[i], cos[i])
            } else {
                (0.0, 0.0)
            };
            *o = ShearFreeFrame::check_point(geometry, p[0], p[1])
                .and(*t)
                .and_then(|t| finish(*p, t, sc));
        }
    }
}

impl ShearFreeFrame {
    /// The frame of `foliation` at the scene point (h, z).
    pub fn at<F: Foliation>(
        geometry: Geometry,
        foliation: &F,
        h: f64,
        z: f64,
    ) -> Result<Self, Undefined> {
        Self::check_point(geometry, h, z)?;
        let theta = foliation.theta_jet(h, z)?;
        Self::from_theta(geometry, [h, z], theta)
    }

    /// Reject points outside the scene before anything is evaluated.
    pub fn check_point(geometry: Geometry, h: f64, z: f64) -> Result<(), Undefined> {
        if !h.is_finite() || !z.is_finite() {
            return Err(Undefined::NonFinite { what: "the point" });
        }
        if geometry == Geometry::Axisymmetric && h <= 0.0 {
            return Err(Undefined::OnAxis { r: h });
        }
        Ok(())
    }

    /// The frame from theta as a first-order dual in (h, z).
    pub fn from_theta(
        geometry: Geometry,
        coords: [f64; 2],
        theta: Jet2,
    ) -> Result<Self, Undefined> {
        let grad_theta = grad2(theta);
        if !theta.re.is_finite() {
            return Err(Undefined::NonFinite { what: "theta" });
        }
        if !(grad_theta[0].is_finite() && grad_theta[1].is_finite()) {
            return Err(Undefined::NonFinite { what: "grad theta" });
        }
        let field = sfs_frame_field(theta);
        let connection = connection_table(geometry, coords[0], &field);
        let re = |v: &[Jet2; 3]| [v[0].re, v[1].re, v[2].re];
        let e = [re(&field[0]), re(&field[1]), re(&field[2])];
        let [kappa1, kappa3] = curvatures(theta.re, grad_theta);
        Ok(ShearFreeFrame {
            geometry,
            coords,
            theta: theta.re,
            grad_theta,
            kappa1,
            kappa3,
            e,
            connection,
        })
    }

    /// d/dx^a of a scalar field with (h, z) gradient `grad` (a = 0, 1, 2 for
    /// e1, e2, e3; d/dx^2 is zero by the scene's symmetry).
    #[inline]
    pub fn d(&self, a: usize, grad: [f64; 2]) -> f64 {
        self.e[a][0] * grad[0] + self.e[a][2] * grad[1]
    }
}
