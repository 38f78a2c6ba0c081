//! Batch entry points over slices of points, for solvers that evaluate many
//! points at once: allocation-free per point (results are `Copy`, undefined
//! points carry an [`Undefined`] with `&'static str` reasons, no `String`,
//! no `Box`), in the `bulk_*` pattern of argmin next to the per-point calls.
//!
//! * [`bulk_frame`], [`bulk_residual`]: sequential, on the calling thread.
//! * [`frame_into`], [`residual_into`]: the same, split into blocks of
//!   [`BLOCK`] points evaluated on rayon's thread pool. Each point's value is
//!   the same as the per-point call's, whatever the number of threads.
//!
//! ```
//! use shearfree::prelude::*;
//! let fol = LevelSet(shearfree::scalar_field!(|r, z| -r + z * 0.5));
//! let law = Constitutive::constant_mu(0.4, 0.6, 1.0);
//! let points: Vec<[f64; 2]> = (1..=1000).map(|i| [0.5 + i as f64 * 1e-3, 0.3]).collect();
//! let mut out = vec![Err(Undefined::DegenerateGradient); points.len()];
//! residual_into(Geometry::Axisymmetric, &fol, &law, law.body, &points, &mut out).unwrap();
//! let first = out[0].as_ref().unwrap();
//! let single = residual_with(Geometry::Axisymmetric, &fol, &law, law.body, 0.501, 0.3).unwrap();
//! assert_eq!(*first, single);
//! ```

use crate::error::{Error, Result, Undefined};
use crate::kernel::frame::ShearFreeFrame;
use crate::kernel::residual::{residual_from_theta, ResidualValues};
use crate::model::constitutive::BodyForce;
use crate::model::foliation::Foliation;
use crate::model::geometry::Geometry;
use crate::model::stress::StressModel;
use rayon::prelude::*;

/// Points per parallel block: large enough to amortise scheduling, small
/// enough to balance two to a few dozen cores on 1e4..1e7 points.
pub const BLOCK: usize = 4096;

pub(crate) fn same_length(points: usize, out: usize) -> Result<()> {
    if points == out {
        Ok(())
    } else {
        Err(Error::Malformed {
            quantity: "output slice",
            text: format!("{out} entries"),
            reason: format!("needs one entry per point ({points})"),
        })
    }
}

/// Points per batch evaluation of the foliation inside the `bulk_*` calls
/// (a multiple of the formula tape's block): its scratch stays in the L2
/// cache, and its buffers are allocated once per call, not per point.
const CHUNK: usize = 1024;

/// theta's jet at the points of one chunk (the foliation's batch form),
/// then `finish(point, theta)` per point, with the point checked first, so
/// that each result is that of the per-point call.
fn by_chunks<F: Foliation, T>(
    geometry: Geometry,
    foliation: &F,
    points: &[[f64; 2]],
    out: &mut [std::result::Result<T, Undefined>],
    finish: impl Fn([f64; 2], crate::ad::jet::Jet2) -> std::result::Result<T, Undefined>,
) {
    let mut thetas = vec![Err(Undefined::DegenerateGradient); points.len().min(CHUNK)];
    for (p, o) in points.chunks(CHUNK).zip(out.chunks_mut(CHUNK)) {
        let t = &mut thetas[..p.len()];
        foliation.theta_jets_into(p, t);
        for ((o, p), t) in o.iter_mut().zip(p).zip(t.iter()) {
            *o = ShearFreeFrame::check_point(geometry, p[0], p[1])
                .and(*t)
                .and_then(|t| finish(*p, t));
        }
    }
}

/// The SFS frame at each point, on the calling thread. `out[i]` is
/// `ShearFreeFrame::at(geometry, foliation, points[i])`.
pub fn bulk_frame<F: Foliation>(
    geometry: Geometry,
    foliation: &F,
    points: &[[f64; 2]],
    out: &mut [std::result::Result<ShearFreeFrame, Undefined>],
) -> Result<()> {
    same_length(points.len(), out.len())?;
    by_chunks(geometry, foliation, points, out, |p, t| {
        ShearFreeFrame::from_theta(geometry, p, t)
    });
    Ok(())
}

/// The SFS frame at each point, in parallel blocks.
pub fn frame_into<F: Foliation + Sync>(
    geometry: Geometry,
    foliation: &F,
    points: &[[f64; 2]],
    out: &mut [std::result::Result<ShearFreeFrame, Undefined>],
) -> Result<()> {
    same_length(points.len(), out.len())?;
    out.par_chunks_mut(BLOCK)
        .zip(points.par_chunks(BLOCK))
        .try_for_each(|(o, p)| bulk_frame(geometry, foliation, p, o))
}

/// R = div(sigma) - F at each point
/// ([`residual_with`](crate::kernel::residual::residual_with)), on the
/// calling thread.
pub fn bulk_residual<F: Foliation, S: StressModel>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    points: &[[f64; 2]],
    out: &mut [std::result::Result<ResidualValues, Undefined>],
) -> Result<()> {
    same_length(points.len(), out.len())?;
    by_chunks(geometry, foliation, points, out, |p, t| {
        residual_from_theta(geometry, stress, body, p, t)
    });
    Ok(())
}

/// R = div(sigma) - F at each point, in parallel blocks.
pub fn residual_into<F: Foliation + Sync, S: StressModel + Sync>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    points: &[[f64; 2]],
    out: &mut [std::result::Result<ResidualValues, Undefined>],
) -> Result<()> {
    same_length(points.len(), out.len())?;
    out.par_chunks_mut(BLOCK)
        .zip(points.par_chunks(BLOCK))
        .try_for_each(|(o, p)| bulk_residual(geometry, foliation, stress, body, p, o))
}
