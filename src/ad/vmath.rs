//! Special functions of f64 evaluated four lanes at a time (`wide::f64x4`,
//! portable SIMD on stable Rust; two SSE2 registers on the x86_64 baseline,
//! one AVX register where the target has it), for the batch paths where
//! libm's scalar calls dominate the cost of a point.
//!
//! Each function has a one-value form and a slice form. The one-value form is
//! lane 0 of the same four-lane kernel, and every lane runs the same
//! operations, so a value is the same bits whichever form computed it and
//! however the points were split into blocks (the batch calls' contract: the
//! same results as the per-point ones).
//!
//! Accuracy, against libm over wide samples of arguments (the unit tests
//! below, which state and check each bound): [`atan2`] within 1 ulp of
//! libm's `atan2` (which is within 1 ulp of the true value), with libm's
//! values at signed zeros and infinities; [`sin_cos`] within 2 ulp of
//! libm's sin and cos (1 ulp for all but one of 4e5 arguments), libm's own
//! values beyond |x| = 1024.
//!
//! `wide`'s sin_cos costs about 340 instructions per four lanes on the
//! x86_64 baseline (its rounding and float-to-integer steps are emulated
//! without SSE4.1), about libm's merged sincos per point; [`sin_cos`] is the
//! same polynomials with the reduction and quadrant done by bit operations,
//! in plain f64 code (no FMA contraction: the same bits on every target).
//! The batch residual takes (sin theta, cos theta) for a whole chunk from
//! [`sin_cos_into`], and the per-point residual the one-value form, for the
//! same bits. The frame's duals of sin and cos (`sfs_frame_field`) stay
//! libm's.

use wide::f64x4;

/// Lanes per kernel call.
pub const LANES: usize = 4;

/// atan2(y, x), the angle of (x, y) in [-pi, pi]: the Cephes rational
/// approximation of atan on [0, 0.66] after reduction to the first
/// octant, as Agner Fog's vector class library and `wide` write it; within
/// 1 ulp of libm's atan2 (tested on 4e5 directions and magnitudes).
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    f64x4::splat(y).atan2(f64x4::splat(x)).to_array()[0]
}

/// [`atan2`] of each pair: `out[i] = atan2(y[i], x[i])`, four at a time; the
/// same bits as the one-value form. The three slices must have one length.
pub fn atan2_into(y: &[f64], x: &[f64], out: &mut [f64]) {
    assert!(
        y.len() == x.len() && x.len() == out.len(),
        "atan2_into: slices of lengths {}, {}, {}",
        y.len(),
        x.len(),
        out.len()
    );
    let mut yc = y.chunks_exact(LANES);
    let mut xc = x.chunks_exact(LANES);
    let mut oc = out.chunks_exact_mut(LANES);
    for ((yy, xx), oo) in (&mut yc).zip(&mut xc).zip(&mut oc) {
        let yv = f64x4::new([yy[0], yy[1], yy[2], yy[3]]);
        let xv = f64x4::new([xx[0], xx[1], xx[2], xx[3]]);
        oo.copy_from_slice(&yv.atan2(xv).to_array());
    }
    let (yr, xr, or) = (yc.remainder(), xc.remainder(), oc.into_remainder());
    if !or.is_empty() {
        let (mut yy, mut xx) = ([0.0; LANES], [1.0; LANES]);
        yy[..yr.len()].copy_from_slice(yr);
        xx[..xr.len()].copy_from_slice(xr);
        let t = f64x4::new(yy).atan2(f64x4::new(xx)).to_array();
        or.copy_from_slice(&t[..or.len()]);
    }
}

/// Largest |x| for which [`sin_cos`] uses its polynomial kernel; beyond it
/// (and for non-finite x) the values are libm's, because the kernel's
/// three-part reduction by pi/2 loses digits as |x| grows.
pub const SIN_COS_KERNEL_MAX: f64 = 1024.0;

/// (sin x, cos x) for |x| <= [`SIN_COS_KERNEL_MAX`], branch-free so that a
/// loop over a slice vectorises: x = y pi/2 + r with y = round(2|x|/pi) by
/// the 1.5 * 2^52 rounding trick (y's last two bits are the quadrant), r by
/// Cody and Waite's three-part pi/2, the Cephes polynomials on
/// [-pi/4, pi/4] (the coefficients of Agner Fog's vector class library and
/// `wide`, evaluated in the same order), and the quadrant and the sign of x
/// applied as bit operations.
// (The coefficients are written as Cephes publishes them; they round to the
// same doubles as `wide`'s.)
#[allow(clippy::excessive_precision)]
#[inline(always)]
fn sin_cos_kernel(x: f64) -> (f64, f64) {
    const P_SIN: [f64; 6] = [
        -1.666_666_666_666_663_072_95E-1,
        8.333_333_333_322_118_588_78E-3,
        -1.984_126_982_958_953_859_96E-4,
        2.755_731_362_138_572_452_13E-6,
        -2.505_074_776_285_780_728_66E-8,
        1.589_623_015_765_465_680_60E-10,
    ];
    const P_COS: [f64; 6] = [
        4.166_666_666_666_659_292_18E-2,
        -1.388_888_888_887_305_641_16E-3,
        2.480_158_728_885_170_453_48E-5,
        -2.755_731_417_929_673_881_12E-7,
        2.087_570_084_197_473_167_78E-9,
        -1.135_853_652_138_768_173_00E-11,
    ];
    const DP1: f64 = 7.853_981_554_508_209_228_515_625E-1 * 2.0;
    const DP2: f64 = 7.946_627_356_147_928_367_14E-9 * 2.0;
    const DP3: f64 = 3.061_616_997_868_382_943_07E-17 * 2.0;
    // 1.5 * 2^52: adding it rounds a number below 2^51 to an integer.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    // c0 + c1 u + ... + c5 u^5, in the order of wide's `polynomial_5`.
    let poly = |u: f64, c: &[f64; 6]| {
        let (u2, u4) = (u * u, u * u * (u * u));
        (c[3] * u + c[2]) * u2 + ((c[5] * u + c[4]) * u4 + (c[1] * u + c[0]))
    };
    let xa = x.abs();
    let t = xa * std::f64::consts::FRAC_2_PI + ROUND;
    let q = t.to_bits();
    let y = t - ROUND;
    let r = ((xa - y * DP1) - y * DP2) - y * DP3;
    let r2 = r * r;
    let s = (r * r2) * poly(r2, &P_SIN) + r;
    let c = (r2 * r2) * poly(r2, &P_COS) + (1.0 - r2 * 0.5);
    // Odd quadrants swap sin and cos; quadrants 2, 3 negate sin, 1, 2 cos.
    let swap = (q & 1).wrapping_neg();
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let sin = ((sb & !swap) | (cb & swap)) ^ ((q & 2) << 62) ^ (x.to_bits() & (1 << 63));
    let cos = ((cb & !swap) | (sb & swap)) ^ ((q.wrapping_add(1) & 2) << 62);
    (f64::from_bits(sin), f64::from_bits(cos))
}

/// |x| <= [`SIN_COS_KERNEL_MAX`] (false for NaN): where [`sin_cos`] uses its
/// kernel.
#[inline(always)]
fn in_kernel_range(x: f64) -> bool {
    x.abs() <= SIN_COS_KERNEL_MAX
}

/// (sin x, cos x): a polynomial kernel for |x| <= [`SIN_COS_KERNEL_MAX`],
/// libm's values beyond it and for non-finite x; within 2 ulp of libm's sin
/// and cos, and within 1 ulp for all but one of 4e5 arguments tested.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if in_kernel_range(x) {
        sin_cos_kernel(x)
    } else {
        x.sin_cos()
    }
}

/// [`sin_cos`] of each value: `(sin[i], cos[i]) = sin_cos(x[i])` (the kernel
/// over the whole slice in one vectorisable loop, then libm's values where
/// |x| is beyond the kernel's range); the same bits as the one-value form.
/// The three slices must have one length.
pub fn sin_cos_into(x: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    assert!(
        x.len() == sin.len() && x.len() == cos.len(),
        "sin_cos_into: slices of lengths {}, {}, {}",
        x.len(),
        sin.len(),
        cos.len()
    );
    for ((x, s), c) in x.iter().zip(sin.iter_mut()).zip(cos.iter_mut()) {
        (*s, *c) = sin_cos_kernel(*x);
    }
    for ((x, s), c) in x.iter().zip(sin.iter_mut()).zip(cos.iter_mut()) {
        if !in_kernel_range(*x) {
            (*s, *c) = x.sin_cos();
        }
    }
}

/// Largest |n ln x| for which [`powf`] uses its kernel: x^n between
/// e^-16 and e^16 (about 1.1e-7 to 8.9e6). Beyond it the values are
/// libm's: the error of n ln x, which becomes the relative error of x^n,
/// grows with its size, and from |n ln x| = 27 on the kernel was measured
/// 2 and 3 ulp from libm (bases near sqrt(1/2) and sqrt(2), where the
/// logarithm's series is longest).
pub const POWF_KERNEL_MAX_EXPONENT: f64 = 16.0;

/// (a + b rounded, its rounding error): Knuth's two-sum, exact for any
/// order of magnitudes.
#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// (a b rounded, its rounding error): Dekker's exact product, by splitting
/// each factor into 26-bit halves (no fused multiply-add, so the same bits
/// on every target); exact while |a b| is far from overflow and underflow.
#[inline(always)]
fn two_product(a: f64, b: f64) -> (f64, f64) {
    const SPLIT: f64 = 134_217_729.0; // 2^27 + 1
    let split = |v: f64| {
        let c = SPLIT * v;
        let hi = c - (c - v);
        (hi, v - hi)
    };
    let p = a * b;
    let ((ah, al), (bh, bl)) = (split(a), split(b));
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

/// c[0] + c[1] u + c[2] u^2 + ... by Horner's rule.
#[inline(always)]
fn horner<const K: usize>(u: f64, c: &[f64; K]) -> f64 {
    c.iter().rev().fold(0.0, |acc, &c| acc * u + c)
}

/// (x^n, n ln x) for x > 0 a normal number, branch-free so that a loop over
/// a slice vectorises; the value is x^n where |n ln x| <=
/// [`POWF_KERNEL_MAX_EXPONENT`] and any number elsewhere (the caller checks
/// the second component and x).
///
/// x = 2^k m with m in [sqrt(1/2), sqrt(2)) by bit operations; ln m =
/// 2 atanh(s), s = (m - 1)/(m + 1) with m - 1 exact, s in double-double and
/// the series 2s + s^3 (2/3 + 2 s^2/5 + ... + 2 s^22/25) (truncated below
/// 2^-65 of ln m); ln x = k ln 2 + ln m in double-double (Cody and Waite's
/// two-part ln 2); n ln x in double-double (Dekker's product); then
/// e^(n ln x) = 2^q e^r with q = round((n ln x)/ln 2) by the 1.5 * 2^52
/// rounding trick, |r| <= ln(2)/2 and the Taylor polynomial of e^r to
/// degree 13 (truncated below 2^-57).
#[allow(clippy::excessive_precision)]
#[inline(always)]
fn powf_kernel(x: f64, n: f64) -> (f64, f64) {
    // The bits of sqrt(1/2), the lower end of m's range.
    const SQRT_HALF_BITS: u64 = 0x3FE6_A09E_667F_3BCD;
    // 1.5 * 2^52: adding it rounds a number below 2^51 to an integer.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    // ln 2 = LN2_HI + LN2_LO, LN2_HI with 21 trailing zero bits (k LN2_HI is
    // exact for |k| < 2^21), as fdlibm writes them.
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90E-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02E-10;
    // 2/(2j + 1), j = 1, ..., 12.
    const LOG_TAIL: [f64; 12] = [
        2.0 / 3.0,
        2.0 / 5.0,
        2.0 / 7.0,
        2.0 / 9.0,
        2.0 / 11.0,
        2.0 / 13.0,
        2.0 / 15.0,
        2.0 / 17.0,
        2.0 / 19.0,
        2.0 / 21.0,
        2.0 / 23.0,
        2.0 / 25.0,
    ];
    // 1/j!, j = 2, ..., 13.
    const EXP_TAIL: [f64; 12] = [
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5_040.0,
        1.0 / 40_320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    // x = 2^k m.
    let bits = x.to_bits();
    let k = (bits.wrapping_sub(SQRT_HALF_BITS) as i64) >> 52;
    let m = f64::from_bits(bits.wrapping_sub((k as u64) << 52));
    let kf = f64::from_bits(ROUND.to_bits().wrapping_add(k as u64)) - ROUND;
    // s = f/(2 + f) as s + s_lo, f = m - 1 exact (Sterbenz); 2 + f = d + d_lo.
    let f = m - 1.0;
    let d = 2.0 + f;
    let d_lo = (2.0 - d) + f;
    let s = f / d;
    let (p, e) = two_product(s, d);
    let s_lo = (((f - p) - e) - s * d_lo) / d;
    let s2 = s * s;
    let tail = s * s2 * horner(s2, &LOG_TAIL);
    // ln x = k ln 2 + 2 s + (2 s_lo + tail) = l + l_lo.
    let (hi, err) = two_sum(kf * LN2_HI, 2.0 * s);
    let lo = err + (kf * LN2_LO + (2.0 * s_lo + tail));
    let l = hi + lo;
    let l_lo = lo - (l - hi);
    // n ln x = z + z_lo.
    let (z, z_err) = two_product(n, l);
    let z_lo = z_err + n * l_lo;
    // e^(z + z_lo) = 2^q e^r.
    let t = z * std::f64::consts::LOG2_E + ROUND;
    let q = t.to_bits().wrapping_sub(ROUND.to_bits());
    let qf = t - ROUND;
    let r = ((z - qf * LN2_HI) - qf * LN2_LO) + z_lo;
    let er = 1.0 + (r + r * r * horner(r, &EXP_TAIL));
    (f64::from_bits(er.to_bits().wrapping_add(q << 52)), z)
}

/// Where [`powf`] keeps its kernel's value: x a positive normal number and
/// |n ln x| (the kernel's `z`) at most [`POWF_KERNEL_MAX_EXPONENT`] (false
/// for NaN).
#[inline(always)]
fn powf_in_kernel_range(x: f64, z: f64) -> bool {
    x >= f64::MIN_POSITIVE && x < f64::INFINITY && z.abs() <= POWF_KERNEL_MAX_EXPONENT
}

/// x^n: a double-double logarithm and a polynomial exponential for x > 0
/// with |n ln x| <= [`POWF_KERNEL_MAX_EXPONENT`] (within 1 ulp of libm's
/// pow, tested), libm's pow everywhere else (x <= 0, subnormal, infinite
/// or NaN, n not finite, results beyond the kernel's range).
#[inline]
pub fn powf(x: f64, n: f64) -> f64 {
    let (v, z) = powf_kernel(x, n);
    if powf_in_kernel_range(x, z) {
        v
    } else {
        x.powf(n)
    }
}

/// [`powf`] of each value with one exponent: `out[i] = powf(x[i], n)` (the
/// kernel over the whole slice in one vectorisable loop, then libm's values
/// where the kernel does not apply); the same bits as the one-value form.
/// The two slices must have one length.
pub fn powf_into(x: &[f64], n: f64, out: &mut [f64]) {
    assert!(
        x.len() == out.len(),
        "powf_into: slices of lengths {}, {}",
        x.len(),
        out.len()
    );
    let mut z = [0.0; 64];
    for (x, out) in x.chunks(64).zip(out.chunks_mut(64)) {
        let z = &mut z[..x.len()];
        for ((x, o), z) in x.iter().zip(out.iter_mut()).zip(z.iter_mut()) {
            (*o, *z) = powf_kernel(*x, n);
        }
        for ((x, o), z) in x.iter().zip(out.iter_mut()).zip(z.iter()) {
            if !powf_in_kernel_range(*x, *z) {
                *o = x.powf(n);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 (the crate's generator lives in a higher layer).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
    }
    fn rng(seed: u64) -> Rng {
        Rng(seed)
    }

    /// Distance in units in the last place between two finite f64 of one
    /// sign (or both zero).
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "{a} vs {b}");
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn atan2_is_within_one_ulp_of_libm() {
        // Directions over the whole circle, at magnitudes from 1e-300 to
        // 1e300 and ratios up to 1e30 between the components.
        let mut s = rng(7);
        let mut worst = 0;
        for _ in 0..400_000 {
            let phi = (s.next() * 2.0 - 1.0) * std::f64::consts::PI;
            let mag = 10f64.powf(s.next() * 600.0 - 300.0);
            let squash = 10f64.powf(s.next() * 60.0 - 30.0);
            let (y, x) = (mag * phi.sin(), mag * phi.cos() * squash);
            if !(x.is_finite() && y.is_finite()) || (x == 0.0 && y == 0.0) {
                continue;
            }
            let (got, want) = (atan2(y, x), y.atan2(x));
            worst = worst.max(ulps(got, want));
        }
        eprintln!("atan2 against libm: worst {worst} ulp");
        assert!(worst <= 1, "worst {worst} ulp");
    }

    #[test]
    fn atan2_keeps_libms_values_at_zeros_and_infinities() {
        let inf = f64::INFINITY;
        for (y, x) in [
            (0.0, 1.0),
            (-0.0, 1.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (0.0, 0.0),
            (-0.0, 0.0),
            (0.0, -0.0),
            (-0.0, -0.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (1.0, -0.0),
            (1.0, inf),
            (1.0, -inf),
            (-1.0, -inf),
            (inf, 1.0),
            (-inf, 1.0),
            (inf, inf),
            (inf, -inf),
            (-inf, -inf),
        ] {
            let (got, want) = (atan2(y, x), y.atan2(x));
            assert!(
                got.to_bits() == want.to_bits() || ulps(got, want) <= 1,
                "atan2({y}, {x}) = {got}, libm {want}"
            );
        }
        assert!(atan2(f64::NAN, 1.0).is_nan() && atan2(1.0, f64::NAN).is_nan());
    }

    #[test]
    fn sin_cos_is_within_two_ulp_of_libm() {
        // Arguments of every magnitude up to the kernel's bound and past it,
        // denser on [-pi, pi] (the angles of level sets).
        let mut s = rng(5);
        let (mut worst_s, mut worst_c, mut over_one) = (0, 0, 0);
        for i in 0..400_000 {
            let x = match i % 4 {
                0 => (s.next() * 2.0 - 1.0) * std::f64::consts::PI,
                1 => (s.next() * 2.0 - 1.0) * 2.0 * SIN_COS_KERNEL_MAX,
                2 => (s.next() - 0.5) * 10f64.powf(s.next() * 330.0 - 320.0),
                _ => (s.next() * 2.0 - 1.0) * 1e300,
            };
            let ((gs, gc), (ws, wc)) = (sin_cos(x), x.sin_cos());
            if ulps(gs, ws) > 1 || ulps(gc, wc) > 1 {
                over_one += 1;
            }
            worst_s = worst_s.max(ulps(gs, ws));
            worst_c = worst_c.max(ulps(gc, wc));
        }
        eprintln!(
            "sin_cos against libm: worst sin {worst_s}, cos {worst_c} ulp; {over_one} beyond 1 ulp"
        );
        // (One argument in the 4e5, -2.3145929106938476, is 2 ulp from
        // libm's sin.)
        assert!(worst_s <= 2 && worst_c <= 2, "{worst_s}, {worst_c} ulp");
        assert!(over_one <= 10, "{over_one} of 4e5 beyond 1 ulp");
        for x in [0.0, -0.0, 1e-310, -1e-310] {
            let (gs, gc) = sin_cos(x);
            assert_eq!((gs.to_bits(), gc), (x.to_bits(), 1.0), "sin_cos({x})");
        }
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (gs, gc) = sin_cos(x);
            assert!(gs.is_nan() && gc.is_nan(), "sin_cos({x})");
        }
    }

    #[test]
    fn powf_is_within_one_ulp_of_libm_and_libms_own_value_outside_its_kernel() {
        // Bases of every magnitude and near 1, exponents from tiny to the
        // largest the kernel takes, both signs.
        let mut s = rng(13);
        let (mut worst, mut over_half, mut kernel) = (0, 0, 0);
        for i in 0..400_000 {
            let x = match i % 4 {
                0 => 10f64.powf(s.next() * 600.0 - 300.0),
                1 => 0.5 + 1.5 * s.next(),
                2 => 1.0 + (s.next() - 0.5) * 1e-6,
                _ => 10f64.powf(s.next() * 4.0 - 2.0),
            };
            let size = 10f64.powf(s.next() * 6.0 - 4.0);
            let n = (s.next() - 0.5) * 2.0 * size * (1.0 + 1.0 / x.ln().abs()).min(1e300);
            let z = n * x.ln();
            if !z.is_finite() || z.abs() > POWF_KERNEL_MAX_EXPONENT * 1.1 {
                continue;
            }
            let (got, want) = (powf(x, n), x.powf(n));
            let u = ulps(got, want);
            if z.abs() <= POWF_KERNEL_MAX_EXPONENT {
                kernel += 1;
            }
            if u > 0 {
                over_half += 1;
            }
            worst = worst.max(u);
        }
        eprintln!(
            "powf against libm: worst {worst} ulp, {over_half} of {kernel} in the kernel differ"
        );
        assert!(kernel > 200_000, "{kernel} arguments in the kernel's range");
        assert!(worst <= 1, "worst {worst} ulp");
        // Outside the kernel: libm's own bits.
        let inf = f64::INFINITY;
        for (x, n) in [
            (0.0, 0.5),
            (-0.0, 0.5),
            (0.0, -0.5),
            (-2.0, 0.5),
            (-8.0, 3.0),
            (1e-310, 0.5),
            (inf, 0.5),
            (inf, -0.5),
            (1e300, 2.5),
            (1e-300, 0.5),
            (2.0, 100.0),
            (2.0, -100.0),
            (0.5, inf),
            (2.0, f64::NAN),
            (f64::NAN, 0.5),
            (1.0, f64::NAN),
        ] {
            let (got, want) = (powf(x, n), x.powf(n));
            assert!(
                got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                "powf({x}, {n}) = {got}, libm {want}"
            );
        }
        // Exact where x^n is a power of two or 1.
        for (x, n, want) in [
            (1.0, 0.37, 1.0),
            (4.0, 0.5, 2.0),
            (0.25, 1.5, 0.125),
            (2.0, 0.0, 1.0),
        ] {
            assert_eq!(powf(x, n), want, "powf({x}, {n})");
        }
    }

    #[test]
    fn the_slice_form_gives_the_one_value_bits_at_every_length() {
        let mut s = rng(11);
        for n in 0..11 {
            let y: Vec<f64> = (0..n).map(|_| s.next() - 0.5).collect();
            let x: Vec<f64> = (0..n).map(|_| s.next() - 0.5).collect();
            let mut out = vec![f64::NAN; n];
            atan2_into(&y, &x, &mut out);
            for i in 0..n {
                assert_eq!(out[i].to_bits(), atan2(y[i], x[i]).to_bits());
            }
            let t: Vec<f64> = (0..n)
                .map(|i| (s.next() - 0.5) * 10f64.powi(i as i32 - 2))
                .collect();
            let (mut sin, mut cos) = (vec![f64::NAN; n], vec![f64::NAN; n]);
            sin_cos_into(&t, &mut sin, &mut cos);
            for i in 0..n {
                let (a, b) = sin_cos(t[i]);
                assert_eq!(
                    (sin[i].to_bits(), cos[i].to_bits()),
                    (a.to_bits(), b.to_bits())
                );
            }
            let mut pw = vec![f64::NAN; n];
            let x: Vec<f64> = (0..n)
                .map(|i| [2.0, 0.0, -1.0, 1e-310][i % 4] * s.next() + 1e-3)
                .collect();
            powf_into(&x, -0.4, &mut pw);
            for i in 0..n {
                assert_eq!(pw[i].to_bits(), powf(x[i], -0.4).to_bits());
            }
        }
    }
}
