//! # shearfree
//!
//! Continuum stress balance on shear-free sheets (SFS), after Depken, van Hecke
//! and van Saarloos, "Continuum approach to wide shear zones in quasi-static
//! granular matter" (Phys. Rev. E 73, 031302, 2006). Equations are named by
//! their LaTeX labels in the reference (`eq:euler` is "eq. (18)").
//!
//! A foliation (the family of SFS) is given as a level function, an angle
//! field or a curve family ([`foliation`]); forward-mode AD (`num-dual`)
//! supplies the SFS frame, theta, kappa1, kappa3 and the connection
//! coefficients ([`frame`]); [`divergence`] computes div(sigma) of the SFS
//! stress (`eq:stressr`) three independent ways, and [`check`] compares them.
//!
//! ```
//! use shearfree::prelude::*;
//! // Concentric cylinders: vertical sheets, only the hoop terms survive.
//! let fol = LevelSet(shearfree::scalar_field!(|r, z| -r + z * 0.0));
//! let f = ShearFreeFrame::at(Geometry::Axisymmetric, &fol, 2.0, 0.3).unwrap();
//! assert_eq!(f.theta, 0.0);
//! assert!((f.connection[1][1][2] - 0.5).abs() < 1e-15); // cos(theta)/r
//! ```

#![warn(missing_docs)]
// No panics on a path a caller can reach with bad input: errors are values.
#![deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod bench;
pub mod characteristics;
pub mod check;
pub mod constitutive;
pub mod demo;
pub mod derivation;
pub mod divergence;
pub mod error;
pub mod expr;
pub mod family_scan;
pub mod field;
pub mod foliation;
pub mod frame;
pub mod geometry;
pub mod ode;
pub mod output;
pub mod plot;
pub mod points;
pub mod report;
pub mod residual;
pub mod rng;
pub mod scene;
pub mod small_theta;
pub mod special;
pub mod stress;
pub mod symbolic;
pub mod tension;
pub mod trace;
pub mod unger;

/// Re-exported so that [`scalar_field!`] works without a direct dependency.
pub use num_dual;

/// The names most programs need.
pub mod prelude {
    pub use crate::check::{run_check, CheckReport};
    pub use crate::divergence::{div_cartesian, div_closed_form, div_frame, frame_and_stress};
    pub use crate::error::{Error, Undefined};
    pub use crate::expr::{Expr, Params};
    pub use crate::field::ScalarField;
    pub use crate::foliation::{AngleField, CurveFamily, Foliation, FoliationSpec, LevelSet};
    pub use crate::frame::ShearFreeFrame;
    pub use crate::geometry::Geometry;
    pub use crate::stress::{StressFields, StressModel};
}
