//! A synthetic zone whose sheets a friction law balances exactly: the
//! level function of the forward solution ([`crate::studies::forward`]).
//!
//! The calibration of a fitted law needs sheets for which the law's
//! parameters are known: a zone made of formulas (erfc profiles with a
//! power-law centre) is balanced by no mu(theta), and the "true" parameter
//! is then only the best compromise on the exact sheets, which moves with
//! the points chosen. The sheets of [`Forward`] obey the field equation of
//! the law they were solved with, so its parameters are the truth.
//!
//! The level function labels each sheet by its position s at a reference
//! height and is omega = 1/2 erfc((s - s_c)/W), with s_c and W chosen so
//! that the sheets the solution reaches from the bottom row to the top
//! row span s_c -/+ 3.5 W (omega within 4e-7 of 0 and 1 beyond, where it
//! is held at those values). Sheets are traced by fourth-order
//! Runge-Kutta, dh/dz = tan(theta) (`conventions.md`), on uniform levels;
//! between levels a sheet's h is the cubic Hermite interpolant with the
//! slope tan(theta), and between sheets the label is the cubic through the
//! four nearest sheets.

use crate::error::{Error, Result};
use crate::expr::Expr;
use crate::model::geometry::Geometry;
use crate::model::synthetic::draw_samples;
use crate::model::table::Samples;
use crate::quantity::Quantity;
use crate::studies::characteristics::hermite;
use crate::studies::forward::{Forward, ForwardOptions};

/// The half-width of the traced sheets in profile widths W: omega is
/// within 4e-7 of 0 and 1 beyond (far below any calibration noise).
const EDGE: f64 = 3.5;

/// Sheets traced on levels z_k: h and dh/dz of each sheet on each level.
pub struct SheetLabels {
    zs: Vec<f64>,
    labels: Vec<f64>,
    /// h[i][k] and slope[i][k] of sheet i on level k.
    h: Vec<Vec<f64>>,
    slope: Vec<Vec<f64>>,
}

/// dh/dz = tan(theta) of the forward solution at (h, z).
fn slope(forward: &Forward, h: f64, z: f64) -> Option<f64> {
    let t = forward.jet(h, z).ok()?.re;
    (t.cos() > 1e-3).then(|| t.tan())
}

/// One fourth-order Runge-Kutta step of a sheet from (h, z) by dz: the new
/// h, and the slope at the start.
fn rk4(forward: &Forward, h: f64, z: f64, dz: f64) -> Option<(f64, f64)> {
    let k1 = slope(forward, h, z)?;
    let k2 = slope(forward, h + 0.5 * dz * k1, z + 0.5 * dz)?;
    let k3 = slope(forward, h + 0.5 * dz * k2, z + 0.5 * dz)?;
    let k4 = slope(forward, h + dz * k3, z + dz)?;
    Some((h + dz / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4), k1))
}

/// Where a point lies when no traced sheet passes through it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Beyond {
    /// Before the first sheet (smaller h).
    First,
    /// After the last sheet (larger h).
    Last,
    /// Outside the traced heights, or too few sheets were kept.
    Levels,
}

impl SheetLabels {
    /// Trace the sheets through (s, z_ref) for each label s, on `levels`
    /// uniform levels from z0 to z1 (z_ref is snapped to the nearest
    /// level), with `substeps` Runge-Kutta steps between levels. Sheets the
    /// solution does not carry over the whole range are dropped.
    pub fn trace(
        forward: &Forward,
        labels: &[f64],
        z_ref: f64,
        z: [f64; 2],
        levels: usize,
        substeps: usize,
    ) -> Self {
        let levels = levels.max(2);
        let dz = (z[1] - z[0]) / (levels - 1) as f64;
        let zs: Vec<f64> = (0..levels).map(|k| z[0] + dz * k as f64).collect();
        let k_ref = (((z_ref - z[0]) / dz).round() as usize).min(levels - 1);
        let mut out = SheetLabels {
            zs,
            labels: Vec::new(),
            h: Vec::new(),
            slope: Vec::new(),
        };
        // The longest run of consecutive labels whose sheets are carried
        // over every level (a gap would be interpolated across).
        let mut run: Vec<(f64, Vec<f64>, Vec<f64>)> = Vec::new();
        let mut best = Vec::new();
        for &s in labels {
            match out.one_sheet(forward, s, k_ref, substeps.max(1)) {
                Some((h, m)) => run.push((s, h, m)),
                None if run.len() > best.len() => best = std::mem::take(&mut run),
                None => run.clear(),
            }
        }
        if run.len() > best.len() {
            best = run;
        }
        for (s, h, m) in best {
            out.labels.push(s);
            out.h.push(h);
            out.slope.push(m);
        }
        out
    }

    /// The sheet through (s, z_ref): h and slope on every level.
    fn one_sheet(
        &self,
        forward: &Forward,
        s: f64,
        k_ref: usize,
        substeps: usize,
    ) -> Option<(Vec<f64>, Vec<f64>)> {
        let n = self.zs.len();
        let mut h = vec![f64::NAN; n];
        // The slope on each level: the first Runge-Kutta stage of the step
        // that leaves it, else (the end levels) evaluated on its own.
        let mut m: Vec<Option<f64>> = vec![None; n];
        h[k_ref] = s;
        for dir in [1i64, -1] {
            let mut k = k_ref as i64;
            while (0..n as i64).contains(&(k + dir)) {
                let (a, b) = (self.zs[k as usize], self.zs[(k + dir) as usize]);
                let step = (b - a) / substeps as f64;
                let mut x = h[k as usize];
                for j in 0..substeps {
                    let (next, k1) = rk4(forward, x, a + step * j as f64, step)?;
                    if j == 0 {
                        m[k as usize] = Some(k1);
                    }
                    x = next;
                }
                k += dir;
                h[k as usize] = x;
            }
        }
        let m = (0..n)
            .map(|k| m[k].or_else(|| slope(forward, h[k], self.zs[k])))
            .collect::<Option<Vec<f64>>>()?;
        Some((h, m))
    }

    /// The labels of the sheets kept, ascending.
    pub fn labels(&self) -> &[f64] {
        &self.labels
    }

    /// The label of the sheet through (h, z), or where the point lies
    /// beyond the traced sheets.
    pub fn label(&self, h: f64, z: f64) -> std::result::Result<f64, Beyond> {
        let (z0, z1) = (self.zs[0], self.zs[self.zs.len() - 1]);
        if !(z0..=z1).contains(&z) || self.labels.len() < 4 {
            return Err(Beyond::Levels);
        }
        let dz = self.zs[1] - z0;
        let k = (((z - z0) / dz) as usize).min(self.zs.len() - 2);
        let t = (z - self.zs[k]) / dz;
        let at = |i: usize| {
            let (p, m) = (&self.h[i], &self.slope[i]);
            hermite(p[k], m[k], p[k + 1], m[k + 1], dz, t).0
        };
        let xs: Vec<f64> = (0..self.labels.len()).map(at).collect();
        if h < xs[0] {
            return Err(Beyond::First);
        }
        if h > xs[xs.len() - 1] {
            return Err(Beyond::Last);
        }
        let i = xs.partition_point(|x| *x <= h).clamp(2, xs.len() - 2) - 2;
        Ok(lagrange(&xs[i..i + 4], &self.labels[i..i + 4], h))
    }
}

/// The cubic through four points (x, y) at x.
fn lagrange(x: &[f64], y: &[f64], at: f64) -> f64 {
    (0..4)
        .map(|i| {
            let w: f64 = (0..4)
                .filter(|j| *j != i)
                .map(|j| (at - x[j]) / (x[i] - x[j]))
                .product();
            w * y[i]
        })
        .sum()
}

/// A calibration zone of a law's forward solution: the law (a formula in
/// theta and the parameters), the parameters' true values, the scene and
/// the sampling.
#[derive(Clone, Copy, Debug)]
pub struct LawZone {
    /// Its name in tables.
    pub name: &'static str,
    /// The scene.
    pub geometry: Geometry,
    /// The friction law mu(theta), with the parameters of `truth`.
    pub mu: &'static str,
    /// The parameters' true values.
    pub truth: &'static [(&'static str, f64)],
    /// Filling height H.
    pub height: f64,
    /// The slit's position.
    pub rs: f64,
    /// The labels (h at z_ref) of the sheets traced, from..to.
    pub span: [f64; 2],
    /// Sheets traced over the span.
    pub sheets: usize,
    /// The reference height of the labels.
    pub z_ref: f64,
    /// The rectangle, h0..h1.
    pub h: [f64; 2],
    /// The rectangle, z0..z1 (the sheets are traced over it).
    pub z: [f64; 2],
    /// Grid step, or `None` for scattered points.
    pub step: Option<f64>,
    /// Number of scattered points.
    pub scattered: usize,
    /// Noise standard deviation (omega's range is 1).
    pub noise: f64,
    /// The points of the balance, `A0:A1:N,Z0:Z1:M`.
    pub points: &'static str,
}

/// The calibration zones of laws: the unit split-bottom cell (grid) and
/// the planar scene (scattered points), mu = 0.4 (1 - q theta^2/2) with
/// q = 0.5.
pub const LAW_ZONES: [LawZone; 2] = [
    LawZone {
        name: "law-cell",
        geometry: Geometry::Axisymmetric,
        mu: "0.4*(1 - q*theta^2/2)",
        truth: &[("q", 0.5)],
        height: 0.6,
        rs: 1.0,
        span: [0.5, 0.95],
        sheets: 60,
        z_ref: 0.3,
        h: [0.45, 1.1],
        z: [0.03, 0.45],
        step: Some(0.01),
        scattered: 0,
        noise: 0.005,
        points: "0.6:1.0:21,0.1:0.4:16",
    },
    LawZone {
        name: "law-planar",
        geometry: Geometry::Planar,
        mu: "0.4*(1 - q*theta^2/2)",
        truth: &[("q", 0.5)],
        height: 0.6,
        rs: 0.0,
        span: [-0.3, 0.3],
        sheets: 60,
        z_ref: 0.3,
        h: [-0.3, 0.3],
        z: [0.08, 0.42],
        step: None,
        scattered: 3000,
        noise: 0.005,
        points: "-0.2:0.2:17,0.12:0.4:8",
    },
];

/// The law zone named `name`.
pub fn law_zone_named(name: &str) -> Option<&'static LawZone> {
    LAW_ZONES.iter().find(|z| z.name == name)
}

/// A zone of the forward solution of a law: the level function
/// omega = 1/2 erfc((s - s_c)/W) of its sheets.
pub struct BalancedZone {
    /// Its definition.
    pub spec: LawZone,
    /// The law's forward solution, whose sheets these are.
    pub forward: Forward,
    /// The traced sheets.
    pub sheets: SheetLabels,
    /// s_c, the label of the centre sheet.
    pub centre: f64,
    /// W, the width in labels.
    pub width: f64,
}

impl LawZone {
    /// Solve the law and trace its sheets over the zone's heights.
    pub fn build(&self) -> Result<BalancedZone> {
        let params = self
            .truth
            .iter()
            .map(|(k, v)| (k.to_string(), *v))
            .collect();
        let mu = Expr::parse(self.mu, &["theta"], &params).map_err(|e| Error::Formula {
            quantity: Quantity::Mu,
            source: e,
        })?;
        let options = ForwardOptions {
            geometry: self.geometry,
            height: self.height,
            rs: self.rs,
            tol: 1e-9,
            ..Default::default()
        };
        let forward = Forward::new(mu, &options)?;
        let n = self.sheets.max(8);
        let labels: Vec<f64> = (0..n)
            .map(|i| self.span[0] + (self.span[1] - self.span[0]) * i as f64 / (n - 1) as f64)
            .collect();
        let dz = (self.span[1] - self.span[0]) / (n - 1) as f64;
        let levels = ((self.z[1] - self.z[0]) / dz).ceil() as usize + 1;
        let sheets = SheetLabels::trace(&forward, &labels, self.z_ref, self.z, levels, 1);
        let kept = sheets.labels();
        if kept.len() < 8 {
            return Err(Error::Invalid(format!(
                "law zone {}: only {} sheets are carried over z = {}..{}",
                self.name,
                kept.len(),
                self.z[0],
                self.z[1]
            )));
        }
        let (lo, hi) = (kept[0], kept[kept.len() - 1]);
        Ok(BalancedZone {
            spec: *self,
            forward,
            centre: 0.5 * (lo + hi),
            width: (hi - lo) / (2.0 * EDGE),
            sheets,
        })
    }
}

impl BalancedZone {
    /// omega at (h, z), or `None` outside the traced levels.
    pub fn omega(&self, h: f64, z: f64) -> Option<f64> {
        let u = match self.sheets.label(h, z) {
            Ok(s) => (s - self.centre) / self.width,
            Err(Beyond::First) => -EDGE,
            Err(Beyond::Last) => EDGE,
            Err(Beyond::Levels) => return None,
        };
        Some(0.5 * crate::ad::special::erfc(u))
    }

    /// One noise draw of the samples over the zone's rectangle.
    pub fn samples(&self, seed: u64) -> Samples {
        let s = &self.spec;
        let value = |h: f64, z: f64| self.omega(h, z).unwrap_or(f64::NAN);
        draw_samples(
            &value,
            s.geometry,
            [s.h, s.z],
            s.step,
            s.scattered,
            s.noise,
            seed,
        )
    }
}
