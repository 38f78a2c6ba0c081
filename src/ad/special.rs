//! Special functions for generic dual numbers.
//!
//! `num-dual` 0.15 has no error function, and its `atan2` is `atan(y/x)` with
//! the real part patched, whose derivatives overflow when `x` is zero (sheets
//! at theta = ±pi/2). The functions here are exact to all orders carried by
//! the dual type `D`: they expand the function in a truncated Taylor series
//! around the real part, `f(x) = sum_k f^(k)(x0) (x - x0)^k / k!`, which is
//! exact because `(x - x0)` is nilpotent of order `D::NDERIV + 1`.

use super::{vmath, DualF64};

const TWO_OVER_SQRT_PI: f64 = std::f64::consts::FRAC_2_SQRT_PI;

/// erf and erfc of the platform's C math library (C99, in every libm Rust's
/// std links: glibc, musl, macOS, the Windows UCRT). glibc's are accurate to
/// about an ulp and take half the time of the `libm` crate's port of musl,
/// whose erfc tail computes two `exp`s in Rust (27 % of the demo scene's
/// compiled-AD time under `perf`, before).
mod cmath {
    unsafe extern "C" {
        /// The error function of C99 `<math.h>`: pure, defined for every f64.
        pub safe fn erf(x: f64) -> f64;
        /// The complementary error function of C99 `<math.h>`.
        pub safe fn erfc(x: f64) -> f64;
    }
}

/// Highest derivative order these functions carry (num-dual's types go to 3;
/// nesting adds orders, so allow some headroom).
const MAX_ORDER: usize = 15;

/// Horner evaluation of `sum_k c[k] dx^k` where `c[k]` already contains `1/k!`.
/// The first step multiplies `dx` by a number, not by a constant dual (which
/// would compute the derivative parts of a product with zeros).
#[inline]
fn taylor<D: DualF64>(coeffs: &[f64], dx: D) -> D {
    let n = coeffs.len();
    if n == 1 {
        return D::from(coeffs[0]);
    }
    let mut acc = dx * coeffs[n - 1] + coeffs[n - 2];
    for &c in coeffs[..n - 2].iter().rev() {
        acc = acc * dx + c;
    }
    acc
}

/// Taylor coefficients `erf^(k)(x0)/k!` for `k = 0..=n` (n <= MAX_ORDER),
/// with `erf(x0)` supplied by the caller (so erfc can pass its own accurate
/// value); written into a stack array, returned with the count used.
#[inline]
fn erf_coefficients(x0: f64, value: f64, sign: f64, n: usize) -> ([f64; MAX_ORDER + 1], usize) {
    let n = n.min(MAX_ORDER);
    let mut c = [0.0; MAX_ORDER + 1];
    c[0] = value;
    if n == 0 {
        return (c, 1);
    }
    // erf^(k+1)(x) = 2/sqrt(pi) (-1)^k H_k(x) exp(-x^2), physicists' Hermite H_k.
    let g = TWO_OVER_SQRT_PI * (-x0 * x0).exp();
    let (mut h_prev, mut h) = (0.0_f64, 1.0_f64); // H_{-1} (unused), H_0
    let mut factorial = 1.0_f64;
    for k in 0..n {
        factorial *= (k + 1) as f64;
        let parity = if k % 2 == 0 { 1.0 } else { -1.0 };
        c[k + 1] = sign * g * parity * h / factorial;
        let h_next = 2.0 * x0 * h - 2.0 * k as f64 * h_prev;
        h_prev = h;
        h = h_next;
    }
    (c, n + 1)
}

/// The error function erf(x), exact to every order of the dual number `D`.
pub fn erf<D: DualF64>(x: D) -> D {
    let x0 = x.re();
    let (c, n) = erf_coefficients(x0, cmath::erf(x0), 1.0, D::NDERIV);
    taylor(&c[..n], x - x0)
}

/// The complementary error function erfc(x) = 1 - erf(x), exact to every order
/// of `D`; its value is computed directly (no cancellation in the tail x >> 1).
pub fn erfc<D: DualF64>(x: D) -> D {
    let x0 = x.re();
    let (c, n) = erf_coefficients(x0, cmath::erfc(x0), -1.0, D::NDERIV);
    taylor(&c[..n], x - x0)
}

/// e^x on any dual type, its value from [`vmath::exp`] (within 1 ulp of
/// libm's, and the same bits as the batched formula evaluator's
/// [`vmath::exp_into`]), every Taylor coefficient e^x0 / j!. Where e^x0 is
/// not a normal number (overflow to infinity, underflow), num-dual's `exp`,
/// whose derivative parts keep libm's zeros and infinities.
#[inline]
pub fn exp<D: DualF64>(x: D) -> D {
    let x0 = x.re();
    let e = vmath::exp(x0);
    if !e.is_normal() {
        return x.exp();
    }
    let order = D::NDERIV.min(MAX_ORDER);
    let mut c = [0.0; MAX_ORDER + 1];
    c[0] = e;
    for j in 1..=order {
        c[j] = c[j - 1] / j as f64;
    }
    taylor(&c[..=order], x - x0)
}

/// |n| below which x^n for n = k + 1/2 is x^k sqrt(x) (`powi` and one
/// correctly rounded sqrt, no pow call). `powi` rounds at each
/// multiplication: against 200-bit mpmath on 3000 x in [e^-5, e^5], the
/// worst errors are 1.2, 1.6, 2.3, 3.8 and 27 ulp at k = 1, 2, 3, 7 and 40,
/// where glibc's pow stays within 0.5; so only k <= 3 takes this path.
const HALF_INTEGER_MAX: f64 = 4.0;

/// x^n for a constant exponent, with the derivatives that exist at x = 0.
///
/// For x > 0 the Taylor coefficients binom(n, j) x^(n-j) come from x^n by
/// the recurrence c_j = (n - j + 1) c_(j-1) / x / j, with x^n from one libm
/// pow (or x^k sqrt(x) for n = k + 1/2, see [`powf_derivatives`]); the
/// batched formula evaluator's [`powf_derivatives`] are the same numbers.
/// Where x^n is not a normal number, num-dual's `powf`.
///
/// num-dual's `powf` computes x^(n-3) first and multiplies back, which is
/// 0 * inf = NaN at x = 0 for 0 < n < 3 although x^n is `D::NDERIV` times
/// differentiable there when n > `D::NDERIV` (all derivatives carried are
/// then 0) or n is a non-negative integer (a polynomial). Only the
/// derivatives that really diverge (n < the order asked for, n not an
/// integer) come out non-finite, so the point is reported undefined.
#[inline]
pub fn powf<D: DualF64>(x: D, n: f64) -> D {
    let x0 = x.re();
    if let Some(c0) = powf_value(x0, n) {
        let order = D::NDERIV.min(MAX_ORDER);
        let mut c = [0.0; MAX_ORDER + 1];
        c[0] = c0;
        for j in 1..=order {
            c[j] = (n - (j - 1) as f64) * c[j - 1] / x0 / j as f64;
        }
        return taylor(&c[..=order], x - x0);
    }
    if x0 != 0.0 {
        return x.powf(n);
    }
    if n > D::NDERIV as f64 {
        return D::from(0.0);
    }
    x.powf(n)
}

/// x^n at a finite x > 0 and finite n when it is a normal number, else
/// `None`: one libm pow, or for n = k + 1/2 with |n| < [`HALF_INTEGER_MAX`]
/// x^k sqrt(x) (no pow call: the demo's z^2.5).
#[inline]
fn powf_value(x0: f64, n: f64) -> Option<f64> {
    if !(x0 > 0.0 && x0.is_finite() && n.is_finite()) {
        return None;
    }
    // (n - 1/2 as an integer k, by a cast: no call to trunc)
    let k = (n - 0.5) as i32;
    let f0 = if n.abs() < HALF_INTEGER_MAX && k as f64 == n - 0.5 {
        x0.powi(k) * x0.sqrt()
    } else {
        x0.powf(n)
    };
    f0.is_normal().then_some(f0)
}

/// x^n, n x^(n-1) and n (n-1) x^(n-2) at a real x > 0, for the chain rule of
/// the batched formula evaluator (`expr::block`), which needs these three
/// numbers per point and not a dual: x^n as in [`powf`] and two divisions,
/// the same numbers as [`powf`]'s Taylor coefficients times j!.
///
/// `None` where the caller must use [`powf`] on its dual: x <= 0 (powers at
/// 0 keep only the derivatives that exist; negative bases are undefined), a
/// non-finite x or n, and x^n zero, subnormal or infinite (x^(n-1) = x^n / x
/// would then lose the digits the dual form keeps).
#[inline]
pub fn powf_derivatives(x0: f64, n: f64) -> Option<[f64; 3]> {
    let f0 = powf_value(x0, n)?;
    let f1 = n * f0 / x0;
    Some([f0, f1, (n - 1.0) * f1 / x0])
}

/// The angle of the vector (x, y), atan2(y, x), with derivatives that stay
/// finite wherever (x, y) != 0, including x = 0.
///
/// The vector is rotated by the real angle theta0 = atan2(y0, x0) so that its
/// real part lies on the positive axis; the remaining angle is then
/// `atan(y'/x')` with `x'` bounded away from zero. The real angle is
/// [`crate::ad::vmath::atan2`] (within 1 ulp of libm's, and the same bits as
/// the four-lane batch form).
pub fn atan2<D: DualF64>(y: D, x: D) -> D {
    if D::NDERIV == 0 {
        // A plain number: nothing to rotate for.
        return D::from(vmath::atan2(y.re(), x.re()));
    }
    let (y0, x0) = (y.re(), x.re());
    let theta0 = vmath::atan2(y0, x0);
    // Any rotation that brings (x, y) near the positive axis keeps the
    // derivatives exact; the branch-free kernel gives it (within 2 ulp of
    // libm) in half of libm's time.
    let (s, c) = vmath::sin_cos(theta0);
    let xr = x * c + y * s;
    let yr = y * c - x * s;
    (yr / xr).atan() + theta0 - (yr.re() / xr.re()).atan()
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::{Dual2_64, Dual3_64, Dual64, DualNum, DualSVec64};

    /// The rotation's correction, theta0 - atan(yr/xr) at the real parts,
    /// leaves the value of a dual's atan2 the plain angle itself: the same
    /// bits as `vmath::atan2`, at any radius (the residual angle yr/xr of
    /// the rotation is a few 1e-16, and must cancel, not double).
    #[test]
    fn the_value_of_atan2_is_the_plain_angle_bit_for_bit() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..20_000 {
            let r = 10f64.powf(uniform() * 8.0 - 4.0);
            let t = (uniform() * 2.0 - 1.0) * std::f64::consts::PI;
            let (x, y) = (r * t.cos(), r * t.sin());
            let plain = vmath::atan2(y, x);
            let first = atan2(Dual64::from_re(y).derivative(), Dual64::from_re(x));
            let second = atan2(Dual2_64::from_re(y), Dual2_64::from_re(x).derivative());
            for (what, v) in [("Dual64", first.re), ("Dual2_64", second.re)] {
                assert_eq!(v.to_bits(), plain.to_bits(), "{what} at ({x:e}, {y:e})");
            }
        }
    }

    #[test]
    fn exp_has_every_derivative_e_to_the_x_from_the_kernels_value() {
        for x0 in [-700.0, -3.7, -1e-9, 0.0, 0.3, 2.5, 40.0, 700.0] {
            let e = vmath::exp(x0);
            let d = exp(Dual3_64::from_re(x0).derivative());
            assert_eq!([d.re, d.v1, d.v2], [e, e, e], "e^{x0}");
            assert!(
                (d.v3 - e).abs() <= 2.0 * f64::EPSILON * e,
                "e^{x0}: {}",
                d.v3
            );
            let g = exp(DualSVec64::<2>::new(
                x0,
                num_dual::Derivative::some(nalgebra::SVector::<f64, 2>::new(2.0, -0.5)),
            ));
            let grad = g.eps.unwrap_generic(nalgebra::Const::<2>, nalgebra::U1);
            assert_eq!([g.re, grad[0], grad[1]], [e, 2.0 * e, -0.5 * e]);
        }
        // Beyond the normal range: num-dual's (libm's) numbers.
        for x0 in [710.0, -746.0, f64::INFINITY, f64::NEG_INFINITY] {
            let (d, want) = (
                exp(Dual64::from_re(x0).derivative()),
                Dual64::from_re(x0).derivative().exp(),
            );
            assert_eq!((d.re, d.eps), (want.re, want.eps), "e^{x0}");
        }
        assert!(exp(Dual64::from_re(f64::NAN)).re.is_nan());
    }

    #[test]
    fn powf_derivatives_are_the_closed_form_to_rounding_and_defer_where_they_would_lose_digits() {
        // Against n x^(n-1) and n (n-1) x^(n-2) by one libm pow each, over
        // exponents and magnitudes (where x^(n-3) x^3, num-dual's form,
        // overflows at x = 1e-200 for n = 0.375, these are still exact). The
        // exponents are dyadic so that n - 1 and n - 2 are exact: a rounded
        // exponent would put |ln x| ulp into the reference.
        for n in [
            0.375, -0.375, 2.5, 1.5, 0.5, -2.5, 3.75, 1.0, 2.0, 0.0, -1.0, 7.5, -7.5, 40.5,
        ] {
            for x0 in [1e-200, 1e-30, 1e-3, 0.7, 1.0, 3.0, 1e5, 1e30] {
                let Some(f) = powf_derivatives(x0, n) else {
                    // Only where x^n leaves the normal range.
                    assert!(!x0.powf(n).is_normal(), "{x0}^{n}");
                    continue;
                };
                let want = [
                    x0.powf(n),
                    n * x0.powf(n - 1.0),
                    n * (n - 1.0) * x0.powf(n - 2.0),
                ];
                for (k, (p, q)) in f.into_iter().zip(want).enumerate() {
                    if q.is_finite() && q.abs() > f64::MIN_POSITIVE {
                        assert!(
                            (p - q).abs() <= 4.0 * f64::EPSILON * q.abs(),
                            "{x0}^{n}, derivative {k}: {p} against {q}"
                        );
                    } else {
                        assert!(p.abs() <= f64::MIN_POSITIVE || p == q, "{x0}^{n}: {p} {q}");
                    }
                }
            }
        }
        // The corners are left to the dual: 0, negative and non-finite bases,
        // non-finite exponents, and x^n under- or overflowing.
        for (x0, n) in [
            (0.0, 2.5),
            (-0.0, 0.4),
            (-1.0, 2.5),
            (f64::INFINITY, 0.4),
            (f64::NAN, 0.4),
            (2.0, f64::NAN),
            (2.0, f64::INFINITY),
            (1e-200, 2.0),
            (1e200, 2.0),
            (1e-300, 1.05),
        ] {
            assert!(powf_derivatives(x0, n).is_none(), "{x0}^{n}");
        }
    }

    #[test]
    fn powf_at_zero_keeps_the_derivatives_that_exist() {
        // z^2.5 at 0 with two derivatives: 0, 0, 0 (C2); with three: the
        // third diverges.
        let z = Dual2_64::from_re(0.0).derivative();
        let p = powf(z, 2.5);
        assert_eq!((p.re, p.v1, p.v2), (0.0, 0.0, 0.0));
        let z3 = Dual3_64::from_re(0.0).derivative();
        assert!(!powf(z3, 2.5).v3.is_finite());
        // Integers are polynomials: z^2 at 0 has second derivative 2, z^3
        // third derivative 6, z^1 first derivative 1, z^0 is 1.
        assert_eq!(powf(z, 2.0).v2, 2.0);
        let p3 = powf(z3, 3.0);
        assert_eq!((p3.re, p3.v1, p3.v2, p3.v3), (0.0, 0.0, 0.0, 6.0));
        let p1 = powf(z3, 1.0);
        assert_eq!((p1.re, p1.v1, p1.v2, p1.v3), (0.0, 1.0, 0.0, 0.0));
        assert_eq!(powf(z3, 0.0).re, 1.0);
        // A negative integer power diverges at 0.
        assert!(!powf(z, -2.0).re.is_finite());
        // Away from 0 it is num-dual's powf to an ulp or two (num-dual's
        // x^(n-3) x^3 rounds three more times; x^(k + 1/2) = x^k sqrt(x)),
        // at every order, negative exponents too.
        // d^3/dx^3 x^0.4 at 0.001 is 24228762.02803941586... (mpmath, 30
        // digits): from x^n here within 2 ulp, where num-dual's is 24228762.02803944.
        let d3 = powf(Dual3_64::from_re(0.001).derivative(), 0.4).v3;
        assert!((d3 - 24228762.028_039_416).abs() <= 2.0 * 3.8e-9, "{d3}");
        for n in [2.4, 0.4, -0.4, 2.5, 1.5, 0.5, -0.5, -2.5, 7.5] {
            for x0 in [0.7, 1e-3, 3.0, 1e5] {
                let (a, b) = (
                    powf(Dual3_64::from_re(x0).derivative(), n),
                    Dual3_64::from_re(x0).derivative().powf(n),
                );
                for (p, q) in [(a.re, b.re), (a.v1, b.v1), (a.v2, b.v2), (a.v3, b.v3)] {
                    assert!(
                        (p - q).abs() <= 8.0 * f64::EPSILON * q.abs(),
                        "{x0}^{n}: {p} {q}"
                    );
                }
            }
        }
    }

    #[test]
    fn half_integer_powers_below_four_are_powi_times_sqrt_and_pow_above() {
        // x^k sqrt(x) and libm's pow differ in the last bit at some of these
        // x, so the bits show which way x^n was computed.
        let xs: Vec<f64> = (0..2000).map(|i| 0.0137 + 0.0021 * i as f64).collect();
        for n in [0.5, 1.5, 2.5, 3.5, -0.5, -1.5, -3.5] {
            let k = (n - 0.5) as i32;
            let mut differ = 0;
            for &x in &xs {
                let f0 = powf_derivatives(x, n).unwrap()[0];
                assert_eq!(f0.to_bits(), (x.powi(k) * x.sqrt()).to_bits(), "{x}^{n}");
                assert_eq!(powf(Dual2_64::from_re(x).derivative(), n).re, f0);
                differ += usize::from(x.powf(n) != f0);
            }
            // (sqrt is correctly rounded, and so is glibc's pow(x, 0.5))
            assert!(
                n == 0.5 || differ > 0,
                "n = {n}: the samples cannot tell the paths apart"
            );
        }
        for n in [4.5, 7.5, -4.5] {
            for &x in &xs {
                let f0 = powf_derivatives(x, n).unwrap()[0];
                assert_eq!(f0.to_bits(), x.powf(n).to_bits(), "{x}^{n}");
            }
        }
    }

    #[test]
    fn erf_derivatives_match_closed_form() {
        for &x0 in &[-2.5, -0.3, 0.0, 0.7, 3.1] {
            let d = erf(Dual3_64::from_re(x0).derivative());
            let g = TWO_OVER_SQRT_PI * (-x0 * x0).exp();
            assert!((d.re - libm::erf(x0)).abs() < 1e-16);
            assert!((d.v1 - g).abs() <= 1e-15 * g.max(1e-300));
            assert!((d.v2 - (-2.0 * x0 * g)).abs() <= 1e-15);
            assert!((d.v3 - (4.0 * x0 * x0 - 2.0) * g).abs() <= 1e-14);
            let e = erfc(Dual2_64::from_re(x0).derivative());
            assert!((e.v1 + g).abs() <= 1e-15);
            assert!((e.v2 - 2.0 * x0 * g).abs() <= 1e-15);
        }
    }

    #[test]
    fn the_c_library_erf_and_erfc_agree_with_the_libm_crate_to_a_few_ulps() {
        // A wrong binding (a swapped symbol, erf for erfc) or a C library
        // with a poor erfc tail would fail here: 4000 points over
        // [-6, 26], where erfc falls to 5.7e-296 (still a normal number, so
        // that an ulp is relative).
        let mut worst = [0.0f64; 2];
        for i in 0..4000 {
            let x = -6.0 + 32.0 * i as f64 / 3999.0;
            for (w, (c, r)) in worst.iter_mut().zip([
                (cmath::erf(x), libm::erf(x)),
                (cmath::erfc(x), libm::erfc(x)),
            ]) {
                let ulps = (c - r).abs() / (r.abs() * f64::EPSILON);
                assert!(ulps.is_finite(), "x = {x}: {c} vs {r}");
                *w = w.max(ulps);
            }
        }
        assert!(
            worst[0] <= 2.0 && worst[1] <= 4.0,
            "worst ulps (erf, erfc): {worst:?}"
        );
    }

    #[test]
    fn erfc_tail_keeps_relative_precision() {
        let e = erfc(Dual2_64::from_re(20.0).derivative());
        // erfc(20) ~ 5.4e-176; the value must not be 1 - erf(20) = 0.
        assert!(e.re > 5.0e-176 && e.re < 6.0e-176);
        assert!(e.v1 < 0.0);
    }

    #[test]
    fn atan2_is_smooth_through_vertical() {
        // At x = 0 the naive atan(y/x) derivative is infinite; ours is -y/(x^2+y^2) = -1.
        let x = DualSVec64::<2>::from_re(0.0).derivative(0);
        let y = DualSVec64::<2>::from_re(1.0).derivative(1);
        let t = atan2(y, x);
        let g = t.eps.unwrap_generic(nalgebra::Const::<2>, nalgebra::U1);
        assert!((t.re - std::f64::consts::FRAC_PI_2).abs() < 1e-16);
        assert!((g[0] + 1.0).abs() < 1e-15 && g[1].abs() < 1e-15);
        for &(yy, xx) in &[(0.3, -0.8), (-0.4, -0.2), (2.0, 1.0)] {
            let t = atan2(Dual2_64::from_re(yy).derivative(), Dual2_64::from_re(xx));
            let n = xx * xx + yy * yy;
            assert!((t.re - f64::atan2(yy, xx)).abs() < 1e-15);
            assert!((t.v1 - xx / n).abs() < 1e-15);
            assert!((t.v2 + 2.0 * xx * yy / (n * n)).abs() < 1e-14);
        }
    }
}
