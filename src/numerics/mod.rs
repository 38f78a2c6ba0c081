//! General numerical methods with no physics in them: the adaptive ODE
//! integrator and the seeded random numbers of the checks and the benchmark.
//!
//! Imports nothing above `ad` and `error`.

pub mod bspline;
pub mod chi2;
pub mod missing;
pub mod ode;
pub mod pspline;
pub mod rng;
