//! What a scene is made of: the geometry, scalar fields, the foliation (the
//! shear-free sheets, given three ways), the stress model and the
//! constitutive law with its body force, and the point sets a computation
//! runs over.
//!
//! The model describes; it does not compute frames or divergences (that is
//! [`crate::kernel`]).

pub mod chunk;
pub mod constitutive;
pub mod field;
pub mod foliation;
pub mod geometry;
#[cfg(feature = "npy")]
pub mod npy;
pub mod parametric;
pub mod points;
pub mod sampled;
pub mod stat;
pub mod stress;
pub mod synthetic;
pub mod table;
