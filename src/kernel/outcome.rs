//! The result at one point: values, or the reason there are none.

use crate::error::Undefined;

/// Values of type `T` at a point, or why they are undefined there. One type
/// for every per-point computation (the check, the residual, the batch API).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(tag = "status", rename_all = "snake_case"))]
pub enum Outcome<T> {
    /// Defined.
    Ok(T),
    /// Undefined.
    Undefined {
        /// Human-readable reason (the `Display` of `detail`).
        reason: String,
        /// Machine-readable reason.
        detail: Undefined,
    },
}

impl<T> Outcome<T> {
    /// From a per-point result.
    pub fn from_result(r: Result<T, Undefined>) -> Self {
        match r {
            Ok(v) => Outcome::Ok(v),
            Err(u) => Outcome::Undefined {
                reason: u.to_string(),
                detail: u,
            },
        }
    }

    /// The values, or the machine-readable reason they are undefined: the
    /// inverse of [`Outcome::from_result`], borrowing the values.
    pub fn as_result(&self) -> Result<&T, Undefined> {
        match self {
            Outcome::Ok(v) => Ok(v),
            Outcome::Undefined { detail, .. } => Err(*detail),
        }
    }

    /// The values, if defined.
    pub fn values(&self) -> Option<&T> {
        match self {
            Outcome::Ok(v) => Some(v),
            Outcome::Undefined { .. } => None,
        }
    }
}

/// An [`Outcome`] with the scene coordinates it was evaluated at.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct AtPoint<T> {
    /// Scene coordinates.
    pub coords: [f64; 2],
    /// Values or reason.
    #[cfg_attr(feature = "serde", serde(flatten))]
    pub outcome: Outcome<T>,
}
