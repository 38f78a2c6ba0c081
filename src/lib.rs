//! # shearfree
//!
//! Continuum stress balance on shear-free sheets (SFS), after Depken, van Hecke
//! and van Saarloos, "Continuum approach to wide shear zones in quasi-static
//! granular matter" (Phys. Rev. E 73, 031302, 2006). Equations are named by
//! their LaTeX labels in the reference (`eq:euler` is "eq. (18)").
//!
//! A foliation (the family of SFS) is given as a level function, an angle
//! field or a curve family ([`LevelSet`], [`AngleField`], [`CurveFamily`]);
//! forward-mode AD (`num-dual`) supplies the SFS frame, theta, kappa1, kappa3
//! and the connection coefficients ([`ShearFreeFrame`]); div(sigma) of the SFS
//! stress (`eq:stressr`) is computed three independent ways
//! ([`div_closed_form`], [`div_frame`], [`div_cartesian`]), and the force
//! residual R = div(sigma) - F of a constitutive law by [`residual_with`]
//! (per point) or [`residual_into`] (over a slice, in parallel).
//!
//! ```
//! use shearfree::prelude::*;
//! // Concentric cylinders: vertical sheets, only the hoop terms survive.
//! let fol = LevelSet(shearfree::scalar_field!(|r, z| -r + z * 0.0));
//! let f = ShearFreeFrame::at(Geometry::Axisymmetric, &fol, 2.0, 0.3).unwrap();
//! assert_eq!(f.theta, 0.0);
//! assert!((f.connection[1][1][2] - 0.5).abs() < 1e-15); // cos(theta)/r
//! ```
//!
//! ## Layers and the API boundary
//!
//! The modules are layers; each imports only from the layers listed before it
//! (`docs/architecture.md` has the code map):
//!
//! | layer | what | stability |
//! |---|---|---|
//! | [`ad`] | the [`DualF64`] bound, jets, erf/erfc/atan2 | API |
//! | [`expr`] | the formula language (parser, tape) | API |
//! | [`error`], [`quantity`] | [`Error`], [`Undefined`], the [`Quantity`] an error names | API |
//! | [`numerics`] | ODE integrator, seeded random numbers | internal, may change |
//! | [`model`] | geometry, fields, foliations, stress, laws, point sets | API |
//! | [`kernel`] | frame, divergences, check, residual, batch | API |
//! | [`studies`] | the reference's arguments (Unger, family scan, ...) | free to change |
//! | [`app`] | one typed scene for every front end ([`app::SceneSpec`]) | free to change |
//! | [`symbolic`], `derivation` | derivations as data | free to change |
//! | `render` | text, CSV, SVG | free to change |
//! | `bench` | the benchmark harness | free to change |
//!
//! The items re-exported at the crate root (and in [`prelude`]) are the
//! boundary a solver can depend on.
//!
//! ## Cargo features
//!
//! `default = ["cli"]`. A solver that wants frames and residuals only uses
//! `default-features = false` and gets nalgebra, num-dual, rayon and a few
//! small crates. `serde` derives `Serialize` on the report types; `scene`
//! adds the scene-file reader and the derivation runner (toml); `plot` the
//! SVG figures (plotters); `bench` the benchmark harness (twofloat, serde_json);
//! `cli` all of these and clap, for the binary.

#![warn(missing_docs)]
// No panics on a path a caller can reach with bad input: errors are values.
#![deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod ad;
pub mod app;
pub mod error;
pub mod expr;
pub mod kernel;
pub mod model;
pub mod numerics;
#[cfg(feature = "particles")]
pub mod particles;
pub mod quantity;
pub mod studies;
pub mod symbolic;

#[cfg(feature = "bench")]
pub mod bench;
#[cfg(feature = "scene")]
pub mod derivation;
pub mod render;

/// Re-exported so that [`scalar_field!`] works without a direct dependency.
pub use num_dual;

pub use ad::DualF64;
pub use error::{Error, Result, Undefined};
pub use expr::{Expr, Params};
pub use quantity::Quantity;

pub use kernel::batch::{bulk_frame, bulk_residual, frame_into, residual_into};
pub use kernel::check::{run_check, CheckReport};
pub use kernel::divergence::{div_cartesian, div_closed_form, div_frame, frame_and_stress};
pub use kernel::frame::ShearFreeFrame;
pub use kernel::outcome::Outcome;
pub use kernel::residual::{residual_with, ResidualValues};
pub use model::constitutive::{BodyForce, Constitutive, Pressure};
pub use model::field::{Monotone, MonotoneOuter, ScalarField};
pub use model::foliation::{AngleField, CurveFamily, Foliation, FoliationSpec, LevelSet};
pub use model::geometry::Geometry;
pub use model::stress::{StressFields, StressModel};

/// The names most programs need.
pub mod prelude {
    pub use crate::ad::DualF64;
    pub use crate::error::{Error, Undefined};
    pub use crate::expr::{Expr, Params};

    pub use crate::kernel::batch::{bulk_frame, bulk_residual, frame_into, residual_into};
    pub use crate::kernel::check::{run_check, CheckReport};
    pub use crate::kernel::divergence::{
        div_cartesian, div_closed_form, div_frame, frame_and_stress,
    };
    pub use crate::kernel::frame::ShearFreeFrame;
    pub use crate::kernel::outcome::Outcome;
    pub use crate::kernel::residual::{residual_with, ResidualValues};
    pub use crate::model::constitutive::{BodyForce, Constitutive};
    pub use crate::model::field::{Monotone, MonotoneOuter, ScalarField};
    pub use crate::model::foliation::{
        AngleField, CurveFamily, Foliation, FoliationSpec, LevelSet,
    };
    pub use crate::model::geometry::Geometry;
    pub use crate::model::stress::{StressFields, StressModel};
}
