//! Scalar fields of two variables, generic over dual numbers.
//!
//! Everything the user supplies (a level function omega(h, z), an angle
//! field theta(h, z), a curve family h = f(z; A), the stress fields) is a
//! [`ScalarField`]: a function of two arguments that can be evaluated with
//! any `num-dual` number, so that forward-mode AD supplies its derivatives.
//! Formulas ([`Expr`]) implement it, and Rust code implements it either
//! directly or through the [`scalar_field!`](crate::scalar_field) macro,
//! which turns closure syntax into a field generic over the dual type.

use crate::expr::Expr;
use num_dual::DualNum;

/// A scalar function of two variables, evaluated generically so that AD can
/// differentiate it to any order.
pub trait ScalarField {
    /// The value at (a, b).
    fn value<D: DualNum<Primitive = f64> + Copy>(&self, a: D, b: D) -> D;
}

impl ScalarField for Expr {
    #[inline]
    fn value<D: DualNum<Primitive = f64> + Copy>(&self, a: D, b: D) -> D {
        self.eval(&[a, b])
    }
}

impl<F: ScalarField> ScalarField for &F {
    #[inline]
    fn value<D: DualNum<Primitive = f64> + Copy>(&self, a: D, b: D) -> D {
        (**self).value(a, b)
    }
}

/// Build a [`ScalarField`] from closure syntax. Rust closures cannot be
/// generic, so the macro writes the generic struct for you; the body is
/// ordinary Rust over a dual type `D` (use `x * 2.0`, not `2.0 * x`, and
/// `shearfree::special::erfc(x)` for the error functions).
///
/// Captured `f64` values are listed in brackets:
///
/// ```
/// use shearfree::{scalar_field, field::ScalarField};
/// let rs = 1.0;
/// let omega = scalar_field!([rs] |r, z| -(r - (z * z + rs * rs).sqrt()));
/// assert_eq!(omega.value(1.0_f64, 0.0_f64), 0.0);
/// ```
#[macro_export]
macro_rules! scalar_field {
    ([$($cap:ident),* $(,)?] |$a:ident, $b:ident| $body:expr) => {{
        #[allow(non_camel_case_types)]
        #[derive(Clone, Copy, Debug)]
        struct __ClosureField { $($cap: f64,)* }
        impl $crate::field::ScalarField for __ClosureField {
            #[inline]
            #[allow(unused_variables)]
            fn value<D: $crate::num_dual::DualNum<Primitive = f64> + Copy>(&self, $a: D, $b: D) -> D {
                $(let $cap = self.$cap;)*
                $body
            }
        }
        __ClosureField { $($cap,)* }
    }};
    (|$a:ident, $b:ident| $body:expr) => {
        $crate::scalar_field!([] |$a, $b| $body)
    };
}
