//! Scalar fields of two variables, generic over dual numbers.
//!
//! Everything the user supplies (a level function omega(h, z), an angle
//! field theta(h, z), a curve family h = f(z; A), the stress fields) is a
//! [`ScalarField`]: a function of two arguments that can be evaluated with
//! any `num-dual` number, so that forward-mode AD supplies its derivatives.
//! Formulas ([`Expr`]) implement it, and Rust code implements it either
//! directly or through the [`scalar_field!`](crate::scalar_field) macro,
//! which turns closure syntax into a field generic over the dual type.

use crate::ad::DualF64;
use crate::expr::Expr;

/// A scalar function of two variables, evaluated generically so that AD can
/// differentiate it to any order.
pub trait ScalarField {
    /// The value at (a, b).
    fn value<D: DualF64>(&self, a: D, b: D) -> D;
}

impl ScalarField for Expr {
    #[inline]
    fn value<D: DualF64>(&self, a: D, b: D) -> D {
        self.eval(&[a, b])
    }
}

impl<F: ScalarField> ScalarField for &F {
    #[inline]
    fn value<D: DualF64>(&self, a: D, b: D) -> D {
        (**self).value(a, b)
    }
}

/// Build a [`ScalarField`] from closure syntax. Rust closures cannot be
/// generic, so the macro writes the generic struct for you; the body is
/// ordinary Rust over the dual type `D` (the generic parameter of
/// [`ScalarField::value`]), with `f64` constants on the right of an operator:
/// write `x * 2.0` or `-r + 1.0`, not `2.0 * x` or `1.0 - r` (an `f64` on the
/// left asks for `f64: Sub<D>`, which does not exist, and rustc answers with
/// a long list of candidate types, E0277). `D::from(1.0) - r` also works.
/// Use `shearfree::ad::special::erfc(x)` for the error functions.
///
/// Captured `f64` values are listed in brackets before the closure, separated
/// by a comma (a form rustfmt leaves alone):
///
/// ```
/// use shearfree::{scalar_field, ScalarField};
/// let rs = 1.0;
/// let omega = scalar_field!([rs], |r, z| -(r - (z * z + rs * rs).sqrt()));
/// assert_eq!(omega.value(1.0_f64, 0.0_f64), 0.0);
/// // A constant on the left: through D::from, or moved to the right.
/// let a = scalar_field!(|r, z| D::from(1.0) - r + z * 0.0);
/// let b = scalar_field!(|r, z| -r + 1.0 + z * 0.0);
/// assert_eq!(a.value(0.25_f64, 0.0_f64), b.value(0.25_f64, 0.0_f64));
/// ```
///
/// The older form without the comma, `scalar_field!([rs] |r, z| ...)`, is
/// still accepted.
#[macro_export]
macro_rules! scalar_field {
    ([$($cap:ident),* $(,)?], |$a:ident, $b:ident| $body:expr) => {{
        #[allow(non_camel_case_types)]
        #[derive(Clone, Copy, Debug)]
        struct __ClosureField { $($cap: f64,)* }
        impl $crate::model::field::ScalarField for __ClosureField {
            #[inline]
            #[allow(unused_variables)]
            fn value<D: $crate::ad::DualF64>(&self, $a: D, $b: D) -> D {
                $(let $cap = self.$cap;)*
                $body
            }
        }
        __ClosureField { $($cap,)* }
    }};
    ([$($cap:ident),* $(,)?] |$a:ident, $b:ident| $body:expr) => {
        $crate::scalar_field!([$($cap),*], |$a, $b| $body)
    };
    (|$a:ident, $b:ident| $body:expr) => {
        $crate::scalar_field!([], |$a, $b| $body)
    };
}
