//! The reference's arguments, one module each: Unger's torque-minimising
//! curve (`eq:alpha`, `eq:26`), the alpha in {0, 1} family scan, the planar
//! tension contradiction (`eq:27`), orientation-dependent friction
//! (`eq:30`, `eq:res`, `eq:full`) with its characteristic solver, sheet
//! tracing, and the demo that runs the headline results.
//!
//! Studies use the kernel and the model; they format nothing.

#[cfg(feature = "balance")]
pub mod balance;
pub mod balanced_zone;
pub mod calibration;
pub mod centre;
pub mod characteristics;
pub mod demo;
pub mod dome;
pub mod family_scan;
#[cfg(feature = "balance")]
pub mod fenistein;
pub mod fit;
pub mod forward;
#[cfg(feature = "balance")]
pub mod law_fit;
pub mod measure;
pub mod rc_fit;
pub mod small_theta;
pub mod tension;
pub mod theta_bins;
pub mod trace;
pub mod unger;
pub mod width_exponent;
