//! The strictly monotone functions of the whole real line that the crate
//! knows how to see through: the outer layer f of a level function
//! omega = c f(u) + d, whose level sets are those of u. One table for both
//! places that use it: the formula path ([`crate::Expr::level_core`], which
//! strips such layers from a formula) and Rust code
//! ([`crate::MonotoneOuter`], where the user declares them).

use super::{special, DualF64};

/// A strictly increasing or decreasing function of the whole real line: the
/// outer layer f of a level function omega = factor f(u) + offset whose level
/// sets are those of u (see [`crate::MonotoneOuter`]). The same functions that
/// [`crate::Expr::level_core`] strips from a formula.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Monotone {
    /// The complementary error function (decreasing, bounded).
    Erfc,
    /// The error function (increasing, bounded).
    Erf,
    /// tanh (increasing, bounded).
    Tanh,
    /// exp (increasing, overflows above 709.78).
    Exp,
    /// atan (increasing, bounded).
    Atan,
    /// sinh (increasing, overflows beyond |x| = 710.48).
    Sinh,
}

impl Monotone {
    /// The sign of f': -1 for erfc, +1 for the others.
    pub fn direction(self) -> f64 {
        match self {
            Monotone::Erfc => -1.0,
            _ => 1.0,
        }
    }

    /// f(x), for any dual type (`f64` for a value).
    #[inline]
    pub fn apply<D: DualF64>(self, x: D) -> D {
        match self {
            Monotone::Erfc => special::erfc(x),
            Monotone::Erf => special::erf(x),
            Monotone::Tanh => x.tanh(),
            Monotone::Exp => x.exp(),
            Monotone::Atan => x.atan(),
            Monotone::Sinh => x.sinh(),
        }
    }

    /// Whether f is bounded, so that c f(u) + d is finite wherever u is;
    /// exp and sinh are not (their overflow makes omega undefined).
    pub fn bounded(self) -> bool {
        matches!(
            self,
            Monotone::Erfc | Monotone::Erf | Monotone::Tanh | Monotone::Atan
        )
    }
}
