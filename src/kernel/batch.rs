//! Batch entry points over slices of points, for solvers that evaluate many
//! points at once: allocation-free per point (results are `Copy`, undefined
//! points carry an [`Undefined`] with `&'static str` reasons, no `String`,
//! no `Box`), in the `bulk_*` pattern of argmin next to the per-point calls.
//!
//! * [`bulk_frame`], [`bulk_residual`]: sequential, on the calling thread.
//! * [`frame_into`], [`residual_into`]: the same, split into blocks of
//!   [`BLOCK`] points evaluated on rayon's thread pool.
//!
//! The foliation is evaluated chunk by chunk through its batch form
//! ([`Foliation::theta_jets_into`]). For Rust code (`scalar_field!`) that is
//! the per-point evaluation, so each point's value is the per-point call's
//! exactly (the example below); a formula runs its tape once per block of
//! points and agrees with the per-point call to rounding. Either way the
//! bits do not depend on the number of threads or on how the points are
//! split into calls.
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
use crate::kernel::frame::{theta_jets_by_chunks, ShearFreeFrame};
use crate::kernel::residual::{residuals_par, residuals_seq, ResidualValues};
use crate::model::constitutive::BodyForce;
use crate::model::foliation::Foliation;
use crate::model::geometry::Geometry;
use crate::model::stress::StressModel;
use crate::quantity::Quantity;
use rayon::prelude::*;

pub use crate::kernel::frame::BLOCK;

pub(crate) fn same_length(points: usize, out: usize) -> Result<()> {
    if points == out {
        Ok(())
    } else {
        Err(Error::Malformed {
            quantity: Quantity::OutputSlice,
            text: format!("{out} entries"),
            reason: format!("needs one entry per point ({points})"),
        })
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
    theta_jets_by_chunks(geometry, foliation, points, out, |p, t| {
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
    residuals_seq(geometry, foliation, stress, body, points, out);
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
    residuals_par(geometry, foliation, stress, body, points, out);
    Ok(())
}
