//! Hand-written derivatives of the demo foliation: the "as fast as this can
//! be" reference of the benchmark, and, in double-double arithmetic, the
//! high-precision reference every method is judged against.
//!
//! For omega = 0.5 erfc(u), u = (r - Rc(z))/W(z), the erfc factor cancels
//! from the angle: theta = atan2(d_z omega, -d_r omega) = atan(t) with
//! t = Rc'(z) + u W'(z). Then theta_r = (W'/W)/(1 + t^2) and
//! theta_z = (Rc'' + u_z W' + u W'')/(1 + t^2), u_z = -(Rc' + u W')/W.
//! Stress: P = rho g (H - z), P' = nu P, tau = mu P (constant mu, nu).

use crate::studies::demo::DemoScene;
use std::ops::{Add, Div, Mul, Neg, Sub};
use twofloat::TwoFloat;

/// The arithmetic the closed form needs.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// From an f64.
    fn c(v: f64) -> Self;
    /// x^y for x > 0 (y a multiple of 1/2 or of 1/5 is all the closed form uses).
    fn powf(self, y: f64) -> Self;
    /// Arctangent.
    fn atan(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// To f64.
    fn f(self) -> f64;
}

impl Real for f64 {
    #[inline]
    fn c(v: f64) -> Self {
        v
    }
    #[inline]
    fn powf(self, y: f64) -> Self {
        f64::powf(self, y)
    }
    #[inline]
    fn atan(self) -> Self {
        f64::atan(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn f(self) -> f64 {
        self
    }
}

// The reference arithmetic. twofloat 0.8's powf, exp, ln and atan are only
// about as accurate as f64 (powf was measured 1e-13 off at x = 0.3), and its
// TwoFloat / TwoFloat division loses the low word without a fused multiply-add
// (3 (1/3) - 1 came out -5.6e-17). `Dd` keeps twofloat's exact +, -, * and
// sqrt, and divides by remainder correction.

/// A double-double number for the reference (about 32 significant digits).
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct Dd(pub TwoFloat);

impl Add for Dd {
    type Output = Dd;
    fn add(self, o: Dd) -> Dd {
        Dd(self.0 + o.0)
    }
}
impl Sub for Dd {
    type Output = Dd;
    fn sub(self, o: Dd) -> Dd {
        Dd(self.0 - o.0)
    }
}
impl Mul for Dd {
    type Output = Dd;
    fn mul(self, o: Dd) -> Dd {
        Dd(self.0 * o.0)
    }
}
impl Neg for Dd {
    type Output = Dd;
    fn neg(self) -> Dd {
        Dd(-self.0)
    }
}
impl Div for Dd {
    type Output = Dd;
    fn div(self, o: Dd) -> Dd {
        // q = q1 + q2 + q3 with each correction from the exact remainder.
        let b = o.0;
        let q1 = self.0.hi() / b.hi();
        let r1 = self.0 - b * q1;
        let q2 = r1.hi() / b.hi();
        let r2 = r1 - b * q2;
        let q3 = r2.hi() / b.hi();
        Dd(TwoFloat::from(q1) + TwoFloat::from(q2) + TwoFloat::from(q3))
    }
}

impl Real for Dd {
    fn c(v: f64) -> Self {
        Dd(TwoFloat::from(v))
    }
    fn powf(self, y: f64) -> Self {
        let one = Dd::c(1.0);
        let int_pow = |x: Dd, n: i64| (0..n.unsigned_abs()).fold(one, |a, _| a * x);
        let inv = |x: Dd, n: i64| if n < 0 { one / x } else { x };
        if (2.0 * y).fract() == 0.0 {
            // x^(n/2) = x^floor(n/2) sqrt(x)^(n mod 2)
            let n = (2.0 * y) as i64;
            let whole = inv(int_pow(self, n.abs() / 2), n);
            if n % 2 != 0 {
                whole * inv(self.sqrt(), n)
            } else {
                whole
            }
        } else if (5.0 * y).fract() == 0.0 {
            // x^(k/5): Newton on v^5 = x^k from the f64 value.
            let k = (5.0 * y) as i64;
            let target = inv(int_pow(self, k.abs()), k);
            let mut v = Dd::c(self.f().powf(y));
            for _ in 0..3 {
                let v4 = v * v * v * v;
                v = v - (v4 * v - target) / (Dd::c(5.0) * v4);
            }
            v
        } else {
            Dd::c(f64::NAN)
        }
    }
    fn atan(self) -> Self {
        // Halve the argument three times, atan(t) = 2 atan(t / (1 + sqrt(1 + t^2))),
        // then sum the Taylor series.
        let one = Dd::c(1.0);
        let mut t = self;
        for _ in 0..3 {
            t = t / (one + (one + t * t).sqrt());
        }
        let t2 = t * t;
        let mut term = t;
        let mut sum = t;
        for k in 1..80 {
            term = -(term * t2);
            sum = sum + term / Dd::c((2 * k + 1) as f64);
            if term.f().abs() < 1e-36 {
                break;
            }
        }
        sum * Dd::c(8.0)
    }
    fn sqrt(self) -> Self {
        Dd(self.0.sqrt())
    }
    fn f(self) -> f64 {
        self.0.hi() + self.0.lo()
    }
}

/// The six W1 outputs at (r, z): theta, kappa1, kappa3, R1, R2, R3
/// (R = div(sigma) - F along e1, e2, e3, with eq. (18)).
#[inline]
pub fn w1_point<T: Real>(s: &DemoScene, nu: f64, r: f64, z: f64) -> [f64; 6] {
    let c = T::c;
    let (r, z) = (c(r), c(z));
    let (rs, h, w0, z0, rg, mu) = (c(s.rs), c(s.height), c(s.w0), c(s.z0), c(s.rho_g), c(s.mu));
    let zr = z / rs;
    let rc = rs * (c(1.0) - zr.powf(2.5));
    let rc1 = -(c(2.5) * zr.powf(1.5));
    let rc2 = -(c(3.75) * zr.powf(0.5)) / rs;
    let zz = z + z0;
    let w = w0 * (zz / h).powf(0.4);
    let w1 = c(0.4) * w / zz;
    let w2 = -(c(0.24) * w / (zz * zz));
    let u = (r - rc) / w;
    let t = rc1 + u * w1;
    let theta = t.atan();
    let den = c(1.0) + t * t;
    // theta = atan(t) lies in (-pi/2, pi/2): sin and cos follow exactly from t.
    let sec = den.sqrt();
    let uz = -(rc1 + u * w1) / w;
    let th_r = (w1 / w) / den;
    let th_z = (rc2 + uz * w1 + u * w2) / den;
    let (sn, cs) = (t / sec, c(1.0) / sec);
    let k1 = sn * th_r + cs * th_z;
    let k3 = -(cs * th_r) + sn * th_z;
    let p = rg * (h - z);
    let nu = c(nu);
    let pp = nu * p;
    let tau = mu * p;
    // Gradients of the stress: (0, -rho g) times nu, 1, mu.
    let d1pp = -(nu * rg * cs);
    let d3p = -(rg * sn);
    let d3tau = -(mu * rg * sn);
    let r1 = d1pp + (p - pp) * (k3 - sn / r) + rg * cs;
    let r2 = d3tau + (k1 - c(2.0) * cs / r) * tau;
    let r3 = d3p + (p - pp) * k1 + rg * sn;
    [theta.f(), k1.f(), k3.f(), r1.f(), r2.f(), r3.f()]
}
