//! Fenistein's procedure for split-bottom data: at each height a fit of the
//! profile omega(h) = a + b erfc((h - Rc)/W)/2 (Fenistein and van Hecke,
//! Nature 425, 256 (2003); the reference's `eq:fenistein` shape), giving the
//! tables Rc(z) and W(z) with standard errors, then a smooth polynomial in z
//! for each (degree min(5, heights/4)), which makes an analytic foliation: the
//! level sets of (h - Rc(z))/W(z), written as a formula that `check`,
//! `residual` and `balance` take as `--omega`.
//!
//! Fits: Levenberg-Marquardt (`levenberg-marquardt`, feature `balance`) with
//! the Jacobian by AD through `special::erfc`; standard errors from
//! (J^T J)^-1 scaled by the height's residual variance. The polynomials are
//! weighted by those errors; their chi2/dof says whether a polynomial of
//! that degree describes the table within its errors, and scales up their
//! coefficients' covariance when it exceeds 1. [`ErfcModel::frame_std`]
//! propagates that covariance into theta, kappa1 and kappa3. A downward profile
//! (omega falling outward, the usual split-bottom orientation) has W > 0;
//! an upward one W < 0, which the formula keeps.

use crate::ad::special::erfc;
use crate::error::{Error, Result};
use crate::model::table::GridSamples;
use crate::quantity::Quantity;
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
    /// The coefficients' covariance matrix.
    pub covariance: Vec<Vec<f64>>,
}

impl Polynomial {
    /// The value at z.
    pub fn at(&self, z: f64) -> f64 {
        self.coefficients
            .iter()
            .rev()
            .fold(0.0, |acc, c| acc * z + c)
    }

    /// The standard error of the value at z, from the coefficients'
    /// covariance.
    pub fn std_at(&self, z: f64) -> f64 {
        let row: Vec<f64> = (0..self.coefficients.len())
            .map(|k| z.powi(k as i32))
            .collect();
        let var: f64 = self
            .covariance
            .iter()
            .zip(&row)
            .map(|(c, a)| a * c.iter().zip(&row).map(|(cij, b)| cij * b).sum::<f64>())
            .sum();
        var.max(0.0).sqrt()
    }

    /// The value and its first two derivatives at z, and the rows that map
    /// the coefficients to them (for the delta method).
    fn jet(&self, z: f64) -> ([f64; 3], [Vec<f64>; 3]) {
        let m = self.coefficients.len();
        // d^n/dz^n of z^k, for n = 0, 1, 2.
        let row = |n: i32| -> Vec<f64> {
            (0..m as i32)
                .map(|k| {
                    if k < n {
                        0.0
                    } else {
                        let fall: f64 = (0..n).map(|j| (k - j) as f64).product();
                        fall * z.powi(k - n)
                    }
                })
                .collect()
        };
        let rows = [row(0), row(1), row(2)];
        let dot = |r: &Vec<f64>| r.iter().zip(&self.coefficients).map(|(a, c)| a * c).sum();
        ([dot(&rows[0]), dot(&rows[1]), dot(&rows[2])], rows)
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

/// A dual in the six jet values (Rc, Rc', Rc'', W, W', W'') of the tables at
/// one height.
type ParamDual = DualSVec64<6>;

/// The covariance of the six jet values: one 3 x 3 block per polynomial
/// (Rc and W are fitted independently).
struct JetCovariance {
    rc: [[f64; 3]; 3],
    w: [[f64; 3]; 3],
}

impl JetCovariance {
    /// The standard deviation of a quantity from its sensitivities.
    fn std(&self, q: ParamDual) -> f64 {
        let g = q.eps.unwrap_generic(nalgebra::Const::<6>, nalgebra::U1);
        let mut var = 0.0;
        for a in 0..3 {
            for b in 0..3 {
                var += g[a] * self.rc[a][b] * g[b] + g[3 + a] * self.w[a][b] * g[3 + b];
            }
        }
        var.max(0.0).sqrt()
    }
}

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
fn polynomial(x: &[f64], y: &[f64], s: &[f64], d: usize) -> Option<Polynomial> {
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
    // When the table scatters about the polynomial more than its errors say
    // (chi2/dof > 1), the coefficients' covariance is scaled up by that
    // ratio (Birge); never down.
    let inflate = (chi2 / dof).max(1.0);
    let poly = Polynomial {
        coefficients: c.iter().copied().collect(),
        std: (0..m).map(|k| (inflate * cov[(k, k)]).sqrt()).collect(),
        chi2_per_dof: chi2 / dof,
        covariance: (0..m)
            .map(|a| (0..m).map(|b| inflate * cov[(a, b)]).collect())
            .collect(),
    };
    Some(poly)
}

/// The polynomial of degree min(5, n/4) through the table. The degree is
/// fixed rather than chosen from the data: choosing it by BIC made the error
/// bars of the frame too small (tests/it/fenistein.rs: pull rms 1.32 and 2-sigma
/// coverage 0.92 with BIC, 1.07 and 0.95 with the fixed degree), the usual
/// price of selecting a model on the same data.
fn smooth(x: &[f64], y: &[f64], s: &[f64]) -> Result<Polynomial> {
    let degree = 5.min(x.len() / 4);
    // Scale-free weights: a zero error would be an infinite weight.
    let floor = s.iter().copied().fold(0.0f64, f64::max) * 1e-6 + f64::MIN_POSITIVE;
    let s: Vec<f64> = s.iter().map(|v| v.max(floor)).collect();
    polynomial(x, y, &s, degree).ok_or_else(|| {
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
        // The samples of this height (a missing node has none).
        let (h, y): (Vec<f64>, Vec<f64>) = (0..nh)
            .map(|i| (samples.h[i], samples.at(i, j)))
            .filter(|(_, w)| !w.is_nan())
            .unzip();
        match fit_height(&h, &y, samples.z[j]) {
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
            quantity: Quantity::Data,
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
    let samples = crate::model::sampled::samples_from_table(table, name, geometry, column)?
        .into_grid("the erfc model (a profile per height)")?;
    erfc_model(&samples)
}

/// The level function of the model near a height z0, as a parametric
/// field of the six jet values p = (Rc, Rc', Rc'', W, W', W'') at z0: it has
/// the model's value and first two derivatives there, so its theta, grad
/// theta, kappa1 and kappa3 at z0 are the model's, with their sensitivities
/// to p by AD.
struct LocalLevel {
    z0: f64,
}

impl crate::model::parametric::ParametricField for LocalLevel {
    fn value<D: crate::ad::DualF64>(&self, h: D, z: D, p: &[D]) -> D {
        let dz = z - self.z0;
        let rc = p[0] + p[1] * dz + p[2] * dz * dz * 0.5;
        let w = p[3] + p[4] * dz + p[5] * dz * dz * 0.5;
        (h - rc) / w
    }
}

impl ErfcModel {
    /// theta and its gradient at (h, z) as duals in the six jet values
    /// (Rc, Rc', Rc'', W, W', W'') at z, those values as duals, and their
    /// covariance.
    fn jet_sensitivity(
        &self,
        h: f64,
        z: f64,
    ) -> std::result::Result<
        (ParamDual, [ParamDual; 2], Vec<ParamDual>, JetCovariance),
        crate::error::Undefined,
    > {
        use crate::model::parametric::{ParamLevelSet, ParametricFoliation};
        let (rc, rows_rc) = self.rc.jet(z);
        let (w, rows_w) = self.w.jet(z);
        let values = [rc[0], rc[1], rc[2], w[0], w[1], w[2]];
        let params: Vec<ParamDual> = (0..6)
            .map(|k| ParamDual::from_re(values[k]).derivative(k))
            .collect();
        let (theta, grad) = ParamLevelSet(LocalLevel { z0: z }).theta_jet(h, z, &params)?;
        // Covariance of the six jet values: one block per polynomial.
        let block = |rows: &[Vec<f64>; 3], cov: &Vec<Vec<f64>>| -> [[f64; 3]; 3] {
            let mut out = [[0.0; 3]; 3];
            for a in 0..3 {
                for b in 0..3 {
                    let mut acc = 0.0;
                    for (i, ri) in rows[a].iter().enumerate() {
                        for (j, rj) in rows[b].iter().enumerate() {
                            acc += ri * cov[i][j] * rj;
                        }
                    }
                    out[a][b] = acc;
                }
            }
            out
        };
        let cov = JetCovariance {
            rc: block(&rows_rc, &self.rc.covariance),
            w: block(&rows_w, &self.w.covariance),
        };
        Ok((theta, grad, params, cov))
    }

    /// One standard deviation of the residual components (R1, R2, R3) of
    /// the model's foliation under the stress law `stress` at (h, z), by the
    /// same delta method as [`ErfcModel::frame_std`]: the residual's
    /// sensitivity to the theta jet
    /// ([`crate::kernel::uncertainty::residual_jet_sensitivity`]) chained
    /// with the jet's sensitivity to the tables' polynomials by AD. `flip`
    /// as in [`crate::model::foliation::Oriented`] (theta + pi).
    #[allow(clippy::too_many_arguments)]
    pub fn residual_std<S: crate::model::stress::StressModel>(
        &self,
        flip: bool,
        stress: &S,
        body: crate::model::constitutive::BodyForce,
        geometry: crate::model::geometry::Geometry,
        h: f64,
        z: f64,
    ) -> std::result::Result<[f64; 3], crate::error::Undefined> {
        let (theta, grad, _, cov) = self.jet_sensitivity(h, z)?;
        // The jet is that of u = (h - Rc)/W; omega = erfc(u)/2 decreases
        // with u, so the model's sheets have e3 along -grad u: theta + pi
        // (and another pi when the orientation is flipped), in (-pi, pi]
        // where a law of theta is evaluated.
        let t0 = if flip {
            theta.re
        } else {
            crate::model::foliation::turn(theta.re)
        };
        let d = crate::kernel::uncertainty::residual_jet_sensitivity(
            [t0, grad[0].re, grad[1].re],
            stress,
            body,
            geometry,
            h,
            z,
        )?;
        let p = [theta, grad[0], grad[1]];
        Ok(std::array::from_fn(|k| {
            cov.std(p[0] * d[k][0] + p[1] * d[k][1] + p[2] * d[k][2])
        }))
    }

    /// One standard deviation of theta, kappa1 and kappa3 of the model's
    /// foliation at (h, z), from the covariances of the Rc(z) and W(z)
    /// polynomials (taken as independent of each other) by the delta method:
    /// the sensitivities to (Rc, Rc', Rc'', W, W', W'') at z by AD. The
    /// `grad_omega` entry is that of |grad u|, u = (h - Rc)/W.
    pub fn frame_std(
        &self,
        h: f64,
        z: f64,
    ) -> std::result::Result<crate::kernel::uncertainty::FrameStd, crate::error::Undefined> {
        let (theta, grad, params, cov) = self.jet_sensitivity(h, z)?;
        let std = |q: ParamDual| cov.std(q);
        let [k1, k3] = crate::kernel::frame::curvatures(theta, grad);
        // |grad u| = |(1/W, -(Rc' W + (h - Rc) W')/W^2)|.
        let (prc, pd, pw, pwd) = (params[0], params[1], params[3], params[4]);
        let gz = -(pd * pw + (-prc + h) * pwd) / (pw * pw);
        let grad_u = num_dual::DualNum::sqrt(&(ParamDual::from(1.0) / (pw * pw) + gz * gz));
        let theta_std = std(theta);
        Ok(crate::kernel::uncertainty::FrameStd {
            theta: theta_std,
            theta_noise: theta_std,
            kappa1: std(k1),
            kappa3: std(k3),
            grad_omega: std(grad_u),
        })
    }
}
