//! Adaptive explicit Runge-Kutta integration: Dormand-Prince 5(4) with the
//! usual error-per-step control (Hairer, Norsett & Wanner, Solving ODEs I,
//! II.4). Output points are hit exactly by shortening the step, so no
//! interpolation is involved.
//!
//! (`ode_solvers` 0.6.2 was tried first: its dense output returned a wrong
//! value at the end point of the interval, see docs/architecture.md.)

const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// 5th-order minus embedded 4th-order weights.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// Statistics of one integration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
}

/// Solution samples (x, y(x)).
pub type Trajectory<const N: usize> = Vec<(f64, [f64; N])>;

/// Most steps one call may take.
pub const MAX_STEPS: usize = 2_000_000;

/// Integrate y' = f(x, y) from `x0` to `x1` (either direction) with relative
/// and absolute tolerance `tol`, returning the solution at `n_out` evenly
/// spaced x, both ends included. Fails with a message when the step size
/// underflows, the step budget runs out, or the solution stops being finite.
pub fn integrate<const N: usize, F>(
    f: F,
    x0: f64,
    x1: f64,
    y0: [f64; N],
    tol: f64,
    n_out: usize,
) -> Result<Trajectory<N>, String>
where
    F: Fn(f64, &[f64; N]) -> [f64; N],
{
    let (traj, stop, _) = integrate_until(f, x0, x1, y0, tol, n_out, |_, _| None);
    match stop {
        None => Ok(traj),
        Some(why) => Err(why),
    }
}

/// Like [`integrate`], but `stop(x, y)` is asked at every output point and
/// may end the integration with a reason; a failure of the integrator also
/// ends it. Returns the outputs reached, the reason it stopped early (if it
/// did), and step statistics.
pub fn integrate_until<const N: usize, F, S>(
    f: F,
    x0: f64,
    x1: f64,
    y0: [f64; N],
    tol: f64,
    n_out: usize,
    stop: S,
) -> (Trajectory<N>, Option<String>, Stats)
where
    F: Fn(f64, &[f64; N]) -> [f64; N],
    S: Fn(f64, &[f64; N]) -> Option<String>,
{
    let mut out = Vec::with_capacity(n_out.max(2));
    let mut stats = Stats::default();
    let why = step_to_outputs(&f, x0, x1, y0, tol, n_out, &stop, &mut out, &mut stats).err();
    (out, why, stats)
}

#[allow(clippy::too_many_arguments)]
fn step_to_outputs<const N: usize, F, S>(
    f: &F,
    x0: f64,
    x1: f64,
    y0: [f64; N],
    tol: f64,
    n_out: usize,
    stop: &S,
    out: &mut Trajectory<N>,
    stats: &mut Stats,
) -> Result<(), String>
where
    F: Fn(f64, &[f64; N]) -> [f64; N],
    S: Fn(f64, &[f64; N]) -> Option<String>,
{
    let n_out = n_out.max(2);
    let dir = if x1 >= x0 { 1.0 } else { -1.0 };
    let span = (x1 - x0).abs();
    if let Some(why) = stop(x0, &y0) {
        return Err(why);
    }
    out.push((x0, y0));
    let (mut x, mut y) = (x0, y0);
    let mut h = span * 1e-3;
    let mut k1 = f(x, &y);
    for j in 1..n_out {
        let target = if j == n_out - 1 {
            x1
        } else {
            x0 + (x1 - x0) * j as f64 / (n_out - 1) as f64
        };
        while (target - x) * dir > 0.0 {
            if stats.accepted + stats.rejected > MAX_STEPS {
                return Err(format!(
                    "more than {MAX_STEPS} steps needed; stopped at x = {x}"
                ));
            }
            let remaining = (target - x).abs();
            let last = h >= remaining;
            let step = if last { remaining } else { h };
            let hs = dir * step;
            let mut k = [[0.0; N]; 7];
            k[0] = k1;
            for s in 1..7 {
                let mut ys = y;
                for (i, yi) in ys.iter_mut().enumerate() {
                    for (m, km) in k.iter().enumerate().take(s) {
                        *yi += hs * A[s][m] * km[i];
                    }
                }
                k[s] = f(x + C[s] * hs, &ys);
            }
            let mut ynew = y;
            let mut err2 = 0.0;
            for i in 0..N {
                for (s, ks) in k.iter().enumerate().take(6) {
                    ynew[i] += hs * A[6][s] * ks[i];
                }
                let e: f64 = (0..7).map(|s| hs * E[s] * k[s][i]).sum();
                let sc = tol + tol * y[i].abs().max(ynew[i].abs());
                err2 += (e / sc).powi(2);
            }
            let err = (err2 / N as f64).sqrt();
            if !err.is_finite() {
                stats.rejected += 1;
                h = step * 0.2;
                if h < 1e-14 * span.max(x.abs()) {
                    return Err(format!("the solution is not finite near x = {x}"));
                }
                continue;
            }
            let factor = (0.9 * err.powf(-0.2)).clamp(0.2, 5.0);
            if err <= 1.0 {
                stats.accepted += 1;
                x = if last { target } else { x + hs };
                y = ynew;
                k1 = k[6];
                if !last || factor < 1.0 {
                    h = step * factor;
                }
            } else {
                stats.rejected += 1;
                h = step * factor.min(1.0);
                if h < 1e-14 * span.max(x.abs()) {
                    return Err(format!("step size underflow at x = {x}"));
                }
            }
        }
        if let Some(why) = stop(target, &y) {
            return Err(why);
        }
        out.push((target, y));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_and_oscillator_to_tolerance() {
        let out = integrate(|_, y: &[f64; 1]| [-y[0]], 0.0, 5.0, [1.0], 1e-12, 11).unwrap();
        for (x, y) in &out {
            assert!((y[0] - (-x).exp()).abs() < 1e-11, "{x} {}", y[0]);
        }
        let out = integrate(
            |_, y: &[f64; 2]| [y[1], -y[0]],
            0.0,
            10.0,
            [0.0, 1.0],
            1e-12,
            3,
        )
        .unwrap();
        let (x, y) = out[2];
        assert_eq!(x, 10.0);
        assert!((y[0] - 10f64.sin()).abs() < 1e-10);
        // Backwards.
        let out = integrate(|_, y: &[f64; 1]| [y[0]], 1.0, 0.0, [1.0], 1e-12, 2).unwrap();
        assert!((out[1].1[0] - (-1f64).exp()).abs() < 1e-12);
    }
}
