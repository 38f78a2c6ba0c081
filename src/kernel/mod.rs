//! The core computation: the SFS frame and its connection table, div(sigma)
//! three ways, the eq. (18) check, force residuals, and batch entry points
//! over slices of points.
//!
//! The kernel formats nothing and prints nothing; it returns values.

pub mod batch;
pub mod check;
pub mod divergence;
pub mod frame;
pub mod goodness;
pub mod jacobian;
pub mod outcome;
pub mod residual;
pub mod uncertainty;
