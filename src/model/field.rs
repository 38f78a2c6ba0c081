//! Scalar fields of two variables, generic over dual numbers.
//!
//! Everything the user supplies (a level function omega(h, z), an angle
//! field theta(h, z), a curve family h = f(z; A), the stress fields) is a
//! [`ScalarField`]: a function of two arguments that can be evaluated with
//! any `num-dual` number, so that forward-mode AD supplies its derivatives.
//! Formulas ([`Expr`]) implement it, and Rust code implements it either
//! directly or through the [`scalar_field!`](crate::scalar_field) macro,
//! which turns closure syntax into a field generic over the dual type.

use crate::ad::flat::FlatDual2;
use crate::ad::jet::{seed2, Jet2};
use crate::ad::DualF64;
use crate::expr::Expr;
use crate::quantity::Quantity;
use num_dual::Dual2SVec64;

/// A scalar function of two variables, evaluated generically so that AD can
/// differentiate it to any order.
pub trait ScalarField {
    /// The value at (a, b).
    fn value<D: DualF64>(&self, a: D, b: D) -> D;

    /// The value with its gradient and Hessian in (a, b) at each point, the
    /// batch form of [`ScalarField::value`] with a second-order dual:
    /// `out[i]` belongs to `points[i]` (the shorter of the two slices sets
    /// the count). The default evaluates point by point, which is what
    /// compiled Rust code wants; formulas ([`Expr`]) run their tape once per
    /// block of points instead.
    fn hessians_into(&self, points: &[[f64; 2]], out: &mut [Dual2SVec64<2>]) {
        for (o, p) in out.iter_mut().zip(points) {
            let (a, b) = FlatDual2::seed(p[0], p[1]);
            *o = self.value(a, b).to_dual2_svec();
        }
    }

    /// Whether the field as the user gave it is finite where
    /// [`ScalarField::value`] returned `value`: the value itself for most
    /// fields; a formula differentiated through the argument of its monotone
    /// outer function ([`Expr::level_core`]) answers for the formula as
    /// given (exp(1000 r) overflows although 1000 r does not).
    fn value_is_finite(&self, value: f64) -> bool {
        value.is_finite()
    }

    /// The value with its gradient in (a, b) at each point (first
    /// derivatives only), the batch form of [`ScalarField::value`] with a
    /// first-order dual; the default evaluates point by point.
    fn gradients_into(&self, points: &[[f64; 2]], out: &mut [Jet2]) {
        for (o, p) in out.iter_mut().zip(points) {
            let (a, b) = seed2(p[0], p[1]);
            *o = self.value(a, b);
        }
    }
}

impl ScalarField for Expr {
    #[inline]
    fn value<D: DualF64>(&self, a: D, b: D) -> D {
        self.eval(&[a, b])
    }

    fn hessians_into(&self, points: &[[f64; 2]], out: &mut [Dual2SVec64<2>]) {
        self.eval_hessians(points, out)
    }

    fn value_is_finite(&self, value: f64) -> bool {
        Expr::value_is_finite(self, value)
    }

    fn gradients_into(&self, points: &[[f64; 2]], out: &mut [Jet2]) {
        self.eval_gradients(points, out)
    }
}

impl<F: ScalarField> ScalarField for &F {
    #[inline]
    fn value<D: DualF64>(&self, a: D, b: D) -> D {
        (**self).value(a, b)
    }

    fn hessians_into(&self, points: &[[f64; 2]], out: &mut [Dual2SVec64<2>]) {
        (**self).hessians_into(points, out)
    }

    fn value_is_finite(&self, value: f64) -> bool {
        (**self).value_is_finite(value)
    }

    fn gradients_into(&self, points: &[[f64; 2]], out: &mut [Jet2]) {
        (**self).gradients_into(points, out)
    }
}

pub use crate::ad::monotone::Monotone;

/// The level function omega = factor f(u) + offset of a core field u under a
/// strictly monotone outer function f, differentiated through u: the Rust
/// counterpart of what the formula path does with [`Expr::level_core`].
///
/// grad omega = factor f'(u) grad u, so omega has the level sets of u with
/// e3 along s grad u, s = sign(factor f'). As a [`ScalarField`] this is s u:
/// a [`LevelSet`](crate::model::foliation::LevelSet) of it has omega's
/// frame, orientation included, without evaluating f or its derivatives at
/// every point (the demo's 0.5 erfc((r - Rc)/W) costs an erfc and an exp a
/// point otherwise), and stays defined in f's tails, where omega is constant
/// to every digit and its gradient underflows. Whether omega itself is
/// finite is still decided by omega as given ([`ScalarField::value_is_finite`]:
/// exp(u) overflows for u > 709.78).
///
/// ```
/// use shearfree::model::field::{Monotone, MonotoneOuter};
/// use shearfree::prelude::*;
/// let u = shearfree::scalar_field!(|r, z| (r - z * z - 0.8) * 12.5);
/// // omega = 0.5 erfc(u): decreasing in u, so s = -1.
/// let omega = MonotoneOuter::new(Monotone::Erfc, 0.5, u, 0.0).unwrap();
/// let as_written = shearfree::scalar_field!(|r, z| {
///     shearfree::ad::special::erfc((r - z * z - 0.8) * 12.5) * 0.5
/// });
/// let (a, b) = (LevelSet(omega), LevelSet(as_written));
/// let (ta, tb) = (a.theta_jet(0.9, 0.2).unwrap(), b.theta_jet(0.9, 0.2).unwrap());
/// assert!((ta.re - tb.re).abs() < 1e-15);
/// // Far in the tail omega as written is 0 to every digit: no frame there.
/// assert!(b.theta_jet(4.0, 0.2).is_err());
/// assert!(a.theta_jet(4.0, 0.2).is_ok());
/// ```
#[derive(Clone, Copy, Debug)]
pub struct MonotoneOuter<F> {
    core: F,
    outer: Monotone,
    factor: f64,
    offset: f64,
    /// s = sign(factor f'), kept rather than derived at each evaluation:
    /// deriving it cost 4 instructions a point in the benchmark's W1.
    sign: f64,
}

impl<F> MonotoneOuter<F> {
    /// omega = factor outer(core) + offset. The factor must be finite and
    /// non-zero (omega would be constant or undefined), the offset finite.
    pub fn new(outer: Monotone, factor: f64, core: F, offset: f64) -> crate::error::Result<Self> {
        if !(factor.is_finite() && factor != 0.0) {
            return Err(crate::error::Error::OutOfRange {
                quantity: Quantity::OuterFactor,
                value: factor,
                expected: "must be finite and non-zero",
            });
        }
        if !offset.is_finite() {
            return Err(crate::error::Error::OutOfRange {
                quantity: Quantity::OuterOffset,
                value: offset,
                expected: "must be finite",
            });
        }
        Ok(MonotoneOuter {
            core,
            outer,
            factor,
            offset,
            sign: factor.signum() * outer.direction(),
        })
    }

    /// The orientation s = sign(factor f'): the field's value is s u.
    pub fn sign(&self) -> f64 {
        self.sign
    }

    /// omega as given, factor f(u) + offset, at a core value u.
    pub fn omega_of_core(&self, u: f64) -> f64 {
        self.factor * self.outer.apply(u) + self.offset
    }
}

impl<F: ScalarField> ScalarField for MonotoneOuter<F> {
    #[inline]
    fn value<D: DualF64>(&self, a: D, b: D) -> D {
        let u = self.core.value(a, b);
        if self.sign < 0.0 {
            -u
        } else {
            u
        }
    }

    fn hessians_into(&self, points: &[[f64; 2]], out: &mut [Dual2SVec64<2>]) {
        self.core.hessians_into(points, out);
        if self.sign < 0.0 {
            out.iter_mut().for_each(|w| *w = -*w);
        }
    }

    fn value_is_finite(&self, value: f64) -> bool {
        let u = self.sign * value;
        self.core.value_is_finite(u) && (self.outer.bounded() || self.omega_of_core(u).is_finite())
    }

    fn gradients_into(&self, points: &[[f64; 2]], out: &mut [Jet2]) {
        self.core.gradients_into(points, out);
        if self.sign < 0.0 {
            out.iter_mut().for_each(|w| *w = -*w);
        }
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
