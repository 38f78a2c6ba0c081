//! Jets in the two scene coordinates (h, z): seeding (first and second
//! order) and reading off the gradient; first-order jets in the three
//! Cartesian coordinates (X, Y, Z) of the embedding.

use nalgebra::{Const, U1};
use num_dual::{Dual2SVec64, DualSVec64};

/// Dual numbers in the two scene coordinates (first derivatives only).
pub type Jet2 = DualSVec64<2>;

/// The gradient part (d_h, d_z) of a first-order dual in the scene coordinates.
#[inline]
pub fn grad2(x: Jet2) -> [f64; 2] {
    let g = x.eps.unwrap_generic(Const::<2>, U1);
    [g[0], g[1]]
}

/// Seed the scene coordinates (h, z) as first-order duals.
#[inline]
pub fn seed2(h: f64, z: f64) -> (Jet2, Jet2) {
    (
        Jet2::from_re(h).derivative(0),
        Jet2::from_re(z).derivative(1),
    )
}

/// Seed the scene coordinates (h, z) as flat second-order duals (value,
/// gradient and Hessian): what a level function's theta jet needs.
#[inline]
pub fn seed2_second(h: f64, z: f64) -> (Dual2SVec64<2>, Dual2SVec64<2>) {
    (
        Dual2SVec64::from_re(h).derivative(0),
        Dual2SVec64::from_re(z).derivative(1),
    )
}

/// First-order duals in the three Cartesian coordinates (X, Y, Z).
pub type Jet3 = DualSVec64<3>;

/// Seed the Cartesian coordinates x = (X, Y, Z) as first-order duals.
#[inline]
pub fn seed3(x: [f64; 3]) -> [Jet3; 3] {
    std::array::from_fn(|i| Jet3::from_re(x[i]).derivative(i))
}

/// A first-order Cartesian jet from its value and gradient.
#[inline]
pub fn jet3(value: f64, grad: [f64; 3]) -> Jet3 {
    Jet3::new(
        value,
        num_dual::Derivative::some(nalgebra::SVector::<f64, 3>::from(grad)),
    )
}
