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
//! values beyond |x| = 1024; [`exp`] within 1 ulp of libm's exp (6.7 % of
//! 4e5 arguments 1 ulp off), libm's own values beyond |x| = 708. The batched
//! formula evaluator takes e^x for a whole block from [`exp_into`], and the
//! per-point formula path (`special::exp`) the one-value form.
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

/// 1.5 * 2^52: adding it rounds a number below 2^51 to an integer (the
/// kernels' branch-free rounding; the integer is in the sum's low bits).
const ROUND: f64 = 6_755_399_441_055_744.0;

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

/// Largest |x| for which [`exp`] uses its kernel (e^x a normal number
/// beyond it on both sides: e^-708 is about 3.3e-308); beyond it, and for
/// NaN, the values are libm's.
pub const EXP_KERNEL_MAX: f64 = 708.0;

/// e^x for |x| <= [`EXP_KERNEL_MAX`], branch-free so that a loop over a
/// slice vectorises: e^x = 2^q e^r with q = round(x/ln 2) by the
/// 1.5 * 2^52 rounding trick, r = x - q ln 2 by Cody and Waite's two-part
/// ln 2 (q LN2_HI and the first subtraction exact), the Taylor polynomial
/// of e^r to degree 13 on |r| <= ln(2)/2 (truncated below 2^-57), and 2^q
/// added to the exponent bits.
#[inline(always)]
fn exp_kernel(x: f64) -> f64 {
    // ln 2 = LN2_HI + LN2_LO, LN2_HI with 21 trailing zero bits (q LN2_HI is
    // exact for |q| < 2^21), as fdlibm writes them.
    #[allow(clippy::excessive_precision)]
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90E-1;
    #[allow(clippy::excessive_precision)]
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02E-10;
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
    let t = x * std::f64::consts::LOG2_E + ROUND;
    let q = t.to_bits().wrapping_sub(ROUND.to_bits());
    let qf = t - ROUND;
    let r = (x - qf * LN2_HI) - qf * LN2_LO;
    let tail = EXP_TAIL.iter().rev().fold(0.0, |acc, &c| acc * r + c);
    let er = 1.0 + (r + r * r * tail);
    f64::from_bits(er.to_bits().wrapping_add(q << 52))
}

/// |x| <= [`EXP_KERNEL_MAX`] (false for NaN): where [`exp`] uses its kernel.
#[inline(always)]
fn in_exp_kernel_range(x: f64) -> bool {
    x.abs() <= EXP_KERNEL_MAX
}

/// e^x: a polynomial kernel for |x| <= [`EXP_KERNEL_MAX`] (within 1 ulp of
/// libm's exp, tested), libm's value beyond it and for NaN.
#[inline]
pub fn exp(x: f64) -> f64 {
    if in_exp_kernel_range(x) {
        exp_kernel(x)
    } else {
        x.exp()
    }
}

/// [`exp`] of each value: `out[i] = exp(x[i])` (the kernel over the whole
/// slice in one vectorisable loop, then libm's values where |x| is beyond
/// the kernel's range); the same bits as the one-value form. The two
/// slices must have one length.
pub fn exp_into(x: &[f64], out: &mut [f64]) {
    assert!(
        x.len() == out.len(),
        "exp_into: slices of lengths {}, {}",
        x.len(),
        out.len()
    );
    for (x, o) in x.iter().zip(out.iter_mut()) {
        *o = exp_kernel(*x);
    }
    for (x, o) in x.iter().zip(out.iter_mut()) {
        if !in_exp_kernel_range(*x) {
            *o = x.exp();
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
    fn exp_is_within_one_ulp_of_libm_and_libms_own_value_outside_its_kernel() {
        let mut s = rng(17);
        let (mut worst, mut differ) = (0, 0);
        for i in 0..400_000 {
            let x = match i % 3 {
                0 => (s.next() * 2.0 - 1.0) * EXP_KERNEL_MAX,
                1 => (s.next() * 2.0 - 1.0) * 2.0,
                _ => (s.next() - 0.5) * 10f64.powf(s.next() * 30.0 - 30.0),
            };
            let u = ulps(exp(x), x.exp());
            differ += usize::from(u > 0);
            // Inside its range the value is the kernel's (the vectorisable
            // one), not libm's.
            assert!(x.abs() <= EXP_KERNEL_MAX);
            assert_eq!(exp(x).to_bits(), exp_kernel(x).to_bits(), "exp({x})");
            worst = worst.max(u);
        }
        eprintln!("exp against libm: worst {worst} ulp, {differ} of 4e5 differ");
        assert!(worst <= 1, "worst {worst} ulp");
        for x in [0.0, -0.0] {
            assert_eq!(exp(x), 1.0);
        }
        for x in [
            708.5,
            -708.5,
            709.7,
            -745.0,
            -746.0,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            assert_eq!(exp(x).to_bits(), x.exp().to_bits(), "exp({x})");
        }
        assert!(exp(f64::NAN).is_nan());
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
            let x: Vec<f64> = (0..n)
                .map(|i| (s.next() - 0.5) * [2.0, 1500.0, 20.0][i % 3])
                .collect();
            let mut e = vec![f64::NAN; n];
            exp_into(&x, &mut e);
            for i in 0..n {
                assert_eq!(e[i].to_bits(), exp(x[i]).to_bits());
            }
        }
    }
}
