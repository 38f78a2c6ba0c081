//! Fenistein's procedure for split-bottom data: at each height a fit of the
//! profile omega(h) = a + b erfc((h - Rc)/W)/2 (Fenistein and van Hecke,
//! Nature 425, 256 (2003); the reference's `eq:fenistein` shape), giving the
//! tables Rc(z) and W(z) with standard errors, then a smooth polynomial in z
//! for each (degree chosen by BIC), which makes an analytic foliation: the
//! level sets of (h - Rc(z))/W(z), written as a formula that `check`,
//! `residual` and `balance` take as `--omega`.
//!
//! Fits: Levenberg-Marquardt (`levenberg-marquardt`, feature `balance`) with
//! the Jacobian by AD through `special::erfc`; standard errors from
//! (J^T J)^-1 scaled by the height's residual variance. The polynomials are
//! weighted by those errors; their chi2/dof says whether a polynomial of
//! that degree describes the table within its errors. A downward profile
//! (omega falling outward, the usual split-bottom orientation) has W > 0;
//! an upward one W < 0, which the formula keeps.

use crate::ad::special::erfc;
use crate::error::{Error, Result};
use crate::model::table::GridSamples;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra_lm::{storage::Owned, DVector as LmVector, Dyn, U4};
use num_dual::DualSVec64;

/// The fit at one height.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct HeightFit {
    /// The height.
    pub z: f64,
    /// Centre of the zone, where omega is halfway.
    pub rc: f64,
    /// Its standard error.
    pub rc_std: f64,
    /// Width (signed: negative when omega rises outward).
    pub w: f64,
    /// Its standard error.
    pub w_std: f64,
    /// The plateaus: omega = a + b erfc(...)/2 (a outside, a + b inside).
    pub a: f64,
    /// See `a`.
    pub b: f64,
    /// RMS of the profile's residuals.
    pub rms: f64,
    /// Samples in the profile.
    pub points: usize,
}

/// A weighted polynomial in z.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Polynomial {
    /// Coefficients of 1, z, z^2, ...
    pub coefficients: Vec<f64>,
    /// Their standard errors.
    pub std: Vec<f64>,
    /// chi-square per degree of freedom against the table's errors.
    pub chi2_per_dof: f64,
}

impl Polynomial {
    /// The value at z.
    pub fn at(&self, z: f64) -> f64 {
        self.coefficients
            .iter()
            .rev()
            .fold(0.0, |acc, c| acc * z + c)
    }

    /// As a formula in `z` (Horner form, full precision).
    pub fn formula(&self) -> String {
        let mut s = String::new();
        for (k, c) in self.coefficients.iter().enumerate().rev() {
            if k == self.coefficients.len() - 1 {
                s = format!("{c:e}");
            } else {
                s = format!("({s})*z + {c:e}");
            }
        }
        s.replace("+ -", "- ")
    }
}

/// Fenistein's procedure on grid samples.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ErfcModel {
    /// The fits per height.
    pub heights: Vec<HeightFit>,
    /// Heights without a fit, and why.
    pub skipped: Vec<(f64, String)>,
    /// Rc(z).
    pub rc: Polynomial,
    /// W(z).
    pub w: Polynomial,
    /// The level function as a formula of the scene coordinates.
    pub omega: String,
    /// The pooled RMS of the profiles' residuals (the noise, if the erfc
    /// shape holds).
    pub rms: f64,
}

type D4 = DualSVec64<4>;

/// The profile a + b erfc((h - rc)/w)/2 and its derivatives in (a, b, rc, w).
fn profile(h: f64, p: &[f64; 4]) -> (f64, [f64; 4]) {
    let v: [D4; 4] = std::array::from_fn(|k| D4::from_re(p[k]).derivative(k));
    let y = v[0] + v[1] * erfc((-v[2] + h) / v[3]) * 0.5;
    let g = y.eps.unwrap_generic(nalgebra::Const::<4>, nalgebra::U1);
    (y.re, [g[0], g[1], g[2], g[3]])
}

struct Profile<'a> {
    h: &'a [f64],
    y: &'a [f64],
    p: [f64; 4],
}

impl LeastSquaresProblem<f64, Dyn, U4> for Profile<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U4>;
    type ParameterStorage = Owned<f64, U4>;

    fn set_params(&mut self, x: &nalgebra_lm::Vector4<f64>) {
        self.p = [x[0], x[1], x[2], x[3]];
    }

    fn params(&self) -> nalgebra_lm::Vector4<f64> {
        nalgebra_lm::Vector4::new(self.p[0], self.p[1], self.p[2], self.p[3])
    }

    fn residuals(&self) -> Option<LmVector<f64>> {
        let r: Vec<f64> = (0..self.h.len())
            .map(|i| profile(self.h[i], &self.p).0 - self.y[i])
            .collect();
        r.iter()
            .all(|v| v.is_finite())
            .then(|| LmVector::from_vec(r))
    }

    fn jacobian(&self) -> Option<nalgebra_lm::OMatrix<f64, Dyn, U4>> {
        let mut j = nalgebra_lm::OMatrix::<f64, Dyn, U4>::zeros(self.h.len());
        for i in 0..self.h.len() {
            let (_, g) = profile(self.h[i], &self.p);
            for k in 0..4 {
                j[(i, k)] = g[k];
            }
        }
        j.iter().all(|v| v.is_finite()).then_some(j)
    }
}

/// Where the profile crosses `level` first (linear interpolation).
fn crossing(h: &[f64], y: &[f64], level: f64) -> Option<f64> {
    (1..h.len()).find_map(|i| {
        let (a, b) = (y[i - 1] - level, y[i] - level);
        (a * b <= 0.0 && a != b).then(|| h[i - 1] + (h[i] - h[i - 1]) * a / (a - b))
    })
}

fn fit_height(h: &[f64], y: &[f64], z: f64) -> std::result::Result<HeightFit, String> {
    let n = h.len();
    if n < 6 {
        return Err(format!("{n} samples; a profile fit needs at least 6"));
    }
    let (lo, hi) = y
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    // Inside (small h) high for the usual orientation.
    let falling = y[0] > y[n - 1];
    let (a0, b0) = if falling {
        (lo, hi - lo)
    } else {
        (hi, lo - hi)
    };
    if hi - lo <= 0.0 {
        return Err("omega is constant along this height".into());
    }
    let mid = crossing(h, y, lo + 0.5 * (hi - lo)).ok_or("no crossing of the halfway level")?;
    let q = |f: f64| crossing(h, y, lo + f * (hi - lo));
    let step = (h[n - 1] - h[0]) / (n - 1) as f64;
    let w0 = match (q(0.2), q(0.8)) {
        (Some(a), Some(b)) => ((a - b) / 1.19).abs().max(step),
        _ => step * 3.0,
    };
    let w0 = if falling { w0 } else { -w0 };
    let problem = Profile {
        h,
        y,
        p: [a0, b0, mid, w0],
    };
    let (solved, report) = LevenbergMarquardt::new()
        .with_ftol(1e-14)
        .with_xtol(1e-14)
        .minimize(problem);
    if !report.termination.was_successful() {
        return Err(format!(
            "the fit did not converge ({:?})",
            report.termination
        ));
    }
    let p = solved.p;
    let r = solved
        .residuals()
        .ok_or("the fitted profile is not finite")?;
    let ssr: f64 = r.iter().map(|v| v * v).sum();
    let j = solved
        .jacobian()
        .ok_or("the fitted profile is not finite")?;
    let jtj = j.transpose() * &j;
    let cov = jtj
        .try_inverse()
        .ok_or("the profile does not determine Rc and W (flat or no zone)")?;
    let s2 = ssr / (n - 4) as f64;
    let std = |k: usize| (cov[(k, k)] * s2).sqrt();
    if !(p[2] >= h[0] && p[2] <= h[n - 1]) {
        return Err(format!(
            "the fitted centre {:e} lies outside the data",
            p[2]
        ));
    }
    Ok(HeightFit {
        z,
        rc: p[2],
        rc_std: std(2),
        w: p[3],
        w_std: std(3),
        a: p[0],
        b: p[1],
        rms: (ssr / n as f64).sqrt(),
        points: n,
    })
}

/// A weighted least-squares polynomial of degree `d`; None if singular.
fn polynomial(x: &[f64], y: &[f64], s: &[f64], d: usize) -> Option<(Polynomial, f64)> {
    let n = x.len();
    let m = d + 1;
    let a = nalgebra::DMatrix::from_fn(n, m, |i, k| x[i].powi(k as i32) / s[i]);
    let b = nalgebra::DVector::from_fn(n, |i, _| y[i] / s[i]);
    let ata = a.transpose() * &a;
    let cov = ata.clone().try_inverse()?;
    let c = &cov * (a.transpose() * &b);
    let r = &a * &c - &b;
    let chi2 = r.norm_squared();
    let dof = (n - m).max(1) as f64;
    let poly = Polynomial {
        coefficients: c.iter().copied().collect(),
        std: (0..m).map(|k| cov[(k, k)].sqrt()).collect(),
        chi2_per_dof: chi2 / dof,
    };
    let bic = chi2 + m as f64 * (n as f64).ln();
    Some((poly, bic))
}

/// The polynomial of least BIC, degree 0 ..= min(5, n - 2).
fn smooth(x: &[f64], y: &[f64], s: &[f64]) -> Result<Polynomial> {
    let top = 5.min(x.len().saturating_sub(2));
    // Scale-free weights: a zero error would be an infinite weight.
    let floor = s.iter().copied().fold(0.0f64, f64::max) * 1e-6 + f64::MIN_POSITIVE;
    let s: Vec<f64> = s.iter().map(|v| v.max(floor)).collect();
    (0..=top)
        .filter_map(|d| polynomial(x, y, &s, d))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(p, _)| p)
        .ok_or_else(|| {
            Error::Invalid("the table of heights does not determine a polynomial".into())
        })
}

/// Fenistein's procedure on grid samples of omega.
pub fn erfc_model(samples: &GridSamples) -> Result<ErfcModel> {
    let (nh, nz) = (samples.h.len(), samples.z.len());
    let mut heights = Vec::new();
    let mut skipped = Vec::new();
    let mut ssr = 0.0;
    let mut count = 0usize;
    for j in 0..nz {
        let y: Vec<f64> = (0..nh).map(|i| samples.at(i, j)).collect();
        match fit_height(&samples.h, &y, samples.z[j]) {
            Ok(f) => {
                ssr += f.rms * f.rms * f.points as f64;
                count += f.points;
                heights.push(f);
            }
            Err(why) => skipped.push((samples.z[j], why)),
        }
    }
    if heights.len() < 3 {
        return Err(Error::Malformed {
            quantity: "data",
            text: samples.source.clone(),
            reason: format!(
                "the erfc profile fits at {} of {nz} heights only (e.g. z = {}: {}); the model needs a zone at three or more",
                heights.len(),
                skipped.first().map_or(f64::NAN, |s| s.0),
                skipped.first().map_or("", |s| s.1.as_str())
            ),
        });
    }
    let z: Vec<f64> = heights.iter().map(|f| f.z).collect();
    let rc = smooth(
        &z,
        &heights.iter().map(|f| f.rc).collect::<Vec<_>>(),
        &heights.iter().map(|f| f.rc_std).collect::<Vec<_>>(),
    )?;
    let w = smooth(
        &z,
        &heights.iter().map(|f| f.w).collect::<Vec<_>>(),
        &heights.iter().map(|f| f.w_std).collect::<Vec<_>>(),
    )?;
    let h = samples.geometry.horizontal();
    let omega = format!("0.5*erfc(({h} - ({}))/({}))", rc.formula(), w.formula());
    Ok(ErfcModel {
        heights,
        skipped,
        rc,
        w,
        omega,
        rms: (ssr / count.max(1) as f64).sqrt(),
    })
}

/// [`erfc_model`] of the omega samples of a parsed table (text, NumPy or
/// `.stat`), as `--data` reads them; `name` names the file in errors.
pub fn erfc_model_of_table(
    table: &crate::model::table::Table,
    name: &str,
    geometry: crate::model::geometry::Geometry,
    column: Option<&str>,
) -> Result<ErfcModel> {
    let samples = crate::model::sampled::samples_from_table(table, name, geometry, column)?;
    erfc_model(&samples)
}
