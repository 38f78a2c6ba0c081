//! Traces of the sheets in the scene plane: the integral curves of e1,
//! dh/ds = sin(theta), dz/ds = cos(theta), for any foliation kind.

use crate::model::foliation::Foliation;
use crate::model::geometry::Geometry;

/// A rectangle of the scene plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// [h_min, h_max].
    pub h: [f64; 2],
    /// [z_min, z_max].
    pub z: [f64; 2],
}

impl Bounds {
    fn contains(&self, p: [f64; 2]) -> bool {
        p[0] >= self.h[0] && p[0] <= self.h[1] && p[1] >= self.z[0] && p[1] <= self.z[1]
    }
}

fn direction<F: Foliation>(g: Geometry, fol: &F, p: [f64; 2]) -> Option<[f64; 2]> {
    if g == Geometry::Axisymmetric && p[0] <= 0.0 {
        return None;
    }
    let t = fol.theta(p[0], p[1]).ok()?;
    t.is_finite().then(|| [t.sin(), t.cos()])
}

/// The sheet through `start`, traced both ways with classical RK4 steps of
/// arc length `step` until it leaves `bounds` or the frame is undefined.
/// Points are returned from one end to the other.
pub fn trace_sheet<F: Foliation>(
    geometry: Geometry,
    foliation: &F,
    start: [f64; 2],
    bounds: Bounds,
    step: f64,
    max_steps: usize,
) -> Vec<[f64; 2]> {
    let mut halves = [Vec::new(), Vec::new()];
    for (half, sign) in halves.iter_mut().zip([1.0, -1.0]) {
        let mut p = start;
        for _ in 0..max_steps {
            let k =
                |q: [f64; 2]| direction(geometry, foliation, q).map(|d| [sign * d[0], sign * d[1]]);
            let Some(k1) = k(p) else { break };
            let Some(k2) = k([p[0] + 0.5 * step * k1[0], p[1] + 0.5 * step * k1[1]]) else {
                break;
            };
            let Some(k3) = k([p[0] + 0.5 * step * k2[0], p[1] + 0.5 * step * k2[1]]) else {
                break;
            };
            let Some(k4) = k([p[0] + step * k3[0], p[1] + step * k3[1]]) else {
                break;
            };
            let next = [
                p[0] + step / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
                p[1] + step / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            ];
            if !bounds.contains(next) {
                break;
            }
            half.push(next);
            p = next;
        }
    }
    let [up, down] = halves;
    let mut out: Vec<[f64; 2]> = down.into_iter().rev().collect();
    out.push(start);
    out.extend(up);
    out
}

/// `n` sheets traced across a grid's rectangle from seeds evenly spaced on
/// its horizontal mid-line.
pub fn sheets_across<F: Foliation>(
    geometry: Geometry,
    foliation: &F,
    grid: &crate::model::points::Grid,
    n: usize,
) -> Vec<Vec<[f64; 2]>> {
    let bounds = Bounds {
        h: [grid.a.start.min(grid.a.end), grid.a.start.max(grid.a.end)],
        z: [grid.b.start.min(grid.b.end), grid.b.start.max(grid.b.end)],
    };
    let diag = ((bounds.h[1] - bounds.h[0]).powi(2) + (bounds.z[1] - bounds.z[0]).powi(2)).sqrt();
    let zmid = 0.5 * (bounds.z[0] + bounds.z[1]);
    (0..n)
        .map(|i| {
            let h = bounds.h[0] + (bounds.h[1] - bounds.h[0]) * (i as f64 + 0.5) / n as f64;
            trace_sheet(geometry, foliation, [h, zmid], bounds, diag / 400.0, 2000)
        })
        .filter(|s| s.len() > 1)
        .collect()
}

/// The sheets of a field `value` at round levels (about ten steps of 1, 2
/// or 5 times a power of ten across the range of `values`), each traced
/// from where `value` crosses its level on the rectangle's horizontal
/// mid-line, with the level. A level that the mid-line does not cross is
/// left out.
pub fn sheets_at_levels<F: Foliation>(
    geometry: Geometry,
    foliation: &F,
    grid: &crate::model::points::Grid,
    values: impl Iterator<Item = f64>,
    value: impl Fn(f64, f64) -> f64,
) -> Vec<(f64, Vec<[f64; 2]>)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if hi <= lo || !hi.is_finite() {
        return Vec::new();
    }
    let step = round_step((hi - lo) / 10.0);
    let bounds = Bounds {
        h: [grid.a.start.min(grid.a.end), grid.a.start.max(grid.a.end)],
        z: [grid.b.start.min(grid.b.end), grid.b.start.max(grid.b.end)],
    };
    let diag = ((bounds.h[1] - bounds.h[0]).powi(2) + (bounds.z[1] - bounds.z[0]).powi(2)).sqrt();
    let zmid = 0.5 * (bounds.z[0] + bounds.z[1]);
    let n = 400;
    let hs: Vec<f64> = (0..=n)
        .map(|i| bounds.h[0] + (bounds.h[1] - bounds.h[0]) * i as f64 / n as f64)
        .collect();
    let vs: Vec<f64> = hs.iter().map(|&h| value(h, zmid)).collect();
    let first = (lo / step).floor() as i64 + 1;
    let last = (hi / step).ceil() as i64 - 1;
    (first..=last)
        .filter_map(|k| {
            let level = k as f64 * step;
            let i = (0..n)
                .find(|&i| (vs[i] - level) * (vs[i + 1] - level) <= 0.0 && vs[i] != vs[i + 1])?;
            let (mut a, mut b) = (hs[i], hs[i + 1]);
            let fa = vs[i] - level;
            for _ in 0..50 {
                let m = 0.5 * (a + b);
                if (value(m, zmid) - level) * fa > 0.0 {
                    a = m;
                } else {
                    b = m;
                }
            }
            let sheet = trace_sheet(
                geometry,
                foliation,
                [0.5 * (a + b), zmid],
                bounds,
                diag / 400.0,
                2000,
            );
            (sheet.len() > 1).then_some((level, sheet))
        })
        .collect()
}

/// The round step (1, 2 or 5 times a power of ten) nearest to `x` (in
/// its logarithm).
fn round_step(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .min_by(|a, b| (a / x).ln().abs().total_cmp(&(b / x).ln().abs()))
        .unwrap_or(p)
}
