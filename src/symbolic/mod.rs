//! The symbolic layer: an exact term algebra ([`term`]), derivations of the
//! reference's equations from the frame ansatz and the general moving-frame
//! divergence ([`derive`]), and printing in the reference's notation
//! ([`print`]). The numeric half (AD) checks every symbolic result.

pub mod derive;
pub mod print;
pub mod term;
