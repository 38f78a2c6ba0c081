//! The names of the symbolic steps a scene file may list.

/// The symbolic steps a scene file may list after the balance.
pub const STEPS: &[&str] = &[
    "constitutive",
    "hydrostatic",
    "horizontal-sheets",
    "no-gravity",
    "solve-kappa1",
    "curve",
    "eliminate-dP/dx3",
    "divide-by-tau",
    "solve-mu",
    "small-angle",
];
