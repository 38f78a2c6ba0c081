//! Presentation: text reports, CSV tables, SVG figures, and safe file writes.
//!
//! Rendering formats values that the kernel and the studies computed; it
//! never computes physics itself.

pub mod csv;
#[cfg(feature = "serde")]
pub mod json;
#[cfg(all(feature = "npy", feature = "particles"))]
pub mod npz;
pub mod output;
#[cfg(feature = "plot")]
pub mod plot;
pub mod report;
