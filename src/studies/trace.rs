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
