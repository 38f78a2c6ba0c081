//! Errors as values: what the library reports instead of panicking.

use crate::expr::ExprError;
use serde::Serialize;
use thiserror::Error;

/// Why the shear-free frame is not defined at a point. Reported per point,
/// never as a silent NaN.
#[derive(Clone, Debug, PartialEq, Serialize, Error)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Undefined {
    /// The axisymmetric frame is singular on the axis r = 0 (and r < 0 is
    /// outside the scene).
    #[error("r = {r} is on or behind the axis; the axisymmetric frame needs r > 0")]
    OnAxis {
        /// The offending radius.
        r: f64,
    },
    /// grad(omega) vanishes, so e3 = grad(omega)/|grad(omega)| is undefined.
    #[error("grad omega = 0 here: the level set has no normal")]
    DegenerateGradient,
    /// grad(omega) is non-zero mathematically but below the range where f64
    /// keeps its relative precision (e.g. deep in the tails of erfc).
    #[error("grad omega underflows here (|grad omega| = {magnitude:e}); use a better-scaled level function with the same level sets")]
    GradientUnderflow {
        /// The largest gradient component that was computed.
        magnitude: f64,
    },
    /// The label of the curve family through the point could not be found.
    #[error("no curve of the family passes through this point: {detail}")]
    LabelNotFound {
        /// What the solver tried.
        detail: String,
    },
    /// A value or a derivative came out NaN or infinite.
    #[error("{what} is not finite here (domain error in a formula?)")]
    NonFinite {
        /// Which quantity.
        what: String,
    },
}

/// Errors the library reports for bad input (nothing evaluated).
#[derive(Debug, Error)]
pub enum Error {
    /// A formula does not parse.
    #[error("in {context}: {source}")]
    Formula {
        /// Which option or key held the formula.
        context: String,
        /// The parse error, with position.
        source: ExprError,
    },
    /// A command-line or file value is malformed or out of range.
    #[error("{0}")]
    Invalid(String),
}

/// Result type of the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;
