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
//! values at signed zeros and infinities.
//!
//! `wide`'s sin_cos was tried for the frame's sin(theta), cos(theta) and
//! measured slower than libm's sincos on the x86_64 baseline (about 100
//! instructions a call against one merged sincos call per point), so it is
//! not used.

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
        }
    }
}
