//! Forward-mode automatic differentiation: the dual-number vocabulary of the
//! crate (the [`DualF64`] bound, jets in the scene coordinates) and the special
//! functions that `num-dual` lacks or gets wrong at a singular point.
//!
//! This is the bottom layer: it imports nothing from the rest of the crate.

pub mod flat;
pub mod jet;
pub mod mixed;
pub mod monotone;
pub mod special;
pub mod vmath;

use num_dual::DualNum;

/// The bound every generic numeric function of the crate uses: a `num-dual`
/// number over `f64` that is `Copy` (like num-dual's own `DualNumCopy`, with
/// the primitive fixed to `f64`). `f64` itself, `Dual64`, `Dual2_64`,
/// `DualSVec64<N>`, `HyperDual64` and their nestings all implement it.
///
/// ```
/// use shearfree::ad::DualF64;
/// fn square<D: DualF64>(x: D) -> D { x * x }
/// let d = square(num_dual::Dual64::from_re(3.0).derivative());
/// assert_eq!((d.re, d.eps), (9.0, 6.0));
/// ```
pub trait DualF64: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> DualF64 for T {}
