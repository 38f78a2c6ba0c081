//! The width exponent alpha of a shear zone from its measured widths:
//! W(z) ~ z^alpha (`eq:wide`: near the bottom the zone widens as
//! z^(1/(1+q)) for mu = mu0 (1 - q theta^2/2)), fitted as the straight line
//! ln W = ln A + alpha ln z by weighted least squares.
//!
//! With the widths' errors sigma_W, each point weighs (W / sigma_W)^2 (the
//! error of ln W is sigma_W / W to first order), the errors of alpha come
//! from the weights alone, and the misfit's chi-square gives a p-value:
//! a zone that does not widen as a power of z is reported, not averaged.
//! Without errors, they are scaled by the scatter about the line, and the
//! report says so.

use crate::error::{Error, Result};
use crate::model::table::Table;
use crate::numerics::chi2::chi2_sf;
use crate::quantity::Quantity;

/// A fitted width exponent.
#[derive(Clone, Debug, PartialEq)]
pub struct WidthExponent {
    /// alpha, the slope of ln W against ln z.
    pub alpha: f64,
    /// Its standard error.
    pub std: f64,
    /// A in W = A z^alpha (the units of W over those of z^alpha).
    pub prefactor: f64,
    /// Heights used.
    pub points: usize,
    /// The lowest and highest of them.
    pub z_range: [f64; 2],
    /// chi^2 of ln W about the line over (points - 2), with the given
    /// errors; `None` without errors.
    pub chi2_per_dof: Option<f64>,
    /// Its chi-square p-value (`None` without errors).
    pub p_value: Option<f64>,
}

impl WidthExponent {
    /// Whether an exponent `[value, std]` from elsewhere (the centre's
    /// 1/(1+q)) agrees with this one: within two standard errors of their
    /// difference.
    pub fn agrees_with(&self, [value, std]: [f64; 2]) -> bool {
        (value - self.alpha).abs() <= 2.0 * std.hypot(self.std)
    }

    /// |value - alpha| in standard errors of the difference.
    pub fn separation(&self, [value, std]: [f64; 2]) -> f64 {
        (value - self.alpha).abs() / std.hypot(self.std)
    }

    /// Where the error comes from: the given errors, or (without them)
    /// the scatter about the line.
    pub fn errors_from(&self) -> &'static str {
        match self.chi2_per_dof {
            Some(_) => "given errors",
            None => "scatter",
        }
    }

    /// The one report of the fit, for the command line's JSON and Python:
    /// `value` (alpha), `std`, `prefactor`, `points`, `z_range`,
    /// `chi2_per_dof`, `p_value`, `errors_from` and `q` = 1/alpha - 1.
    #[cfg(feature = "serde")]
    pub fn report(&self) -> serde_json::Value {
        serde_json::json!({
            "value": self.alpha,
            "std": self.std,
            "prefactor": self.prefactor,
            "points": self.points,
            "z_range": self.z_range,
            "chi2_per_dof": self.chi2_per_dof,
            "p_value": self.p_value,
            "errors_from": self.errors_from(),
            "q": 1.0 / self.alpha - 1.0,
        })
    }
}

/// The widths' table: heights `z`, widths `w` and their errors `w_std`
/// (optional).
#[derive(Clone, Debug, PartialEq)]
pub struct Widths {
    /// Heights.
    pub z: Vec<f64>,
    /// Widths.
    pub w: Vec<f64>,
    /// Standard errors of the widths.
    pub w_std: Option<Vec<f64>>,
    /// Table lines left out (a width or its error NaN).
    pub skipped: Vec<usize>,
}

impl Widths {
    /// Columns `z`, `w` (or `W`) and optionally `w_std` (or `W_std`) of a
    /// table, as `fit --data-model erfc --csv` writes them (its other
    /// columns are ignored). Rows whose width or error is NaN are left out;
    /// a height or width that is not positive, or an error that is not
    /// positive, is an error naming its line.
    pub fn from_table(table: &Table, name: &str) -> Result<Widths> {
        let col = |c: &[&str]| table.names.iter().position(|n| c.contains(&n.as_str()));
        let bad = |reason: String| Error::Malformed {
            quantity: Quantity::Widths,
            text: name.to_string(),
            reason,
        };
        let z = col(&["z"]).ok_or_else(|| bad("no column `z`".into()))?;
        let w = col(&["w", "W"]).ok_or_else(|| bad("no column `w` (the zone's width)".into()))?;
        let sd = col(&["w_std", "W_std"]);
        let mut out = Widths {
            z: vec![],
            w: vec![],
            w_std: sd.map(|_| vec![]),
            skipped: vec![],
        };
        for (line, row) in &table.rows {
            let (zv, wv, sv) = (row[z], row[w], sd.map(|c| row[c]));
            if wv.is_nan() || sv.is_some_and(f64::is_nan) {
                out.skipped.push(*line);
                continue;
            }
            let ok = zv > 0.0 && zv.is_finite() && wv > 0.0 && wv.is_finite();
            if !ok || sv.is_some_and(|s| !(s > 0.0 && s.is_finite())) {
                return Err(bad(format!(
                    "line {line}: z = {zv}, w = {wv}{}: heights and widths must be positive and finite (ln z, ln W), errors positive",
                    sv.map_or(String::new(), |s| format!(", w_std = {s}"))
                )));
            }
            out.z.push(zv);
            out.w.push(wv);
            if let (Some(e), Some(s)) = (out.w_std.as_mut(), sv) {
                e.push(s);
            }
        }
        Ok(out)
    }

    /// The width exponent of these widths ([`fit_width_exponent`]).
    pub fn exponent(&self) -> Result<WidthExponent> {
        fit_width_exponent(&self.z, &self.w, self.w_std.as_deref())
    }
}

/// Fit ln W = ln A + alpha ln z by weighted least squares: weights
/// (W / sigma_W)^2 with errors `w_std`, else 1 with the errors scaled by the
/// scatter. Needs three or more heights, at two or more distinct z.
pub fn fit_width_exponent(z: &[f64], w: &[f64], w_std: Option<&[f64]>) -> Result<WidthExponent> {
    let n = z.len();
    if w.len() != n || w_std.is_some_and(|s| s.len() != n) {
        return Err(Error::Invalid(format!(
            "widths: {n} heights, {} widths{}",
            w.len(),
            w_std.map_or(String::new(), |s| format!(", {} errors", s.len()))
        )));
    }
    if n < 3 {
        return Err(Error::OutOfRange {
            quantity: Quantity::Widths,
            value: n as f64,
            expected: "the width exponent needs three or more heights (a line and its scatter)",
        });
    }
    let positive = |v: f64| v > 0.0 && v.is_finite();
    let bad = (0..n)
        .find(|&i| !(positive(z[i]) && positive(w[i]) && w_std.is_none_or(|s| positive(s[i]))));
    if let Some(i) = bad {
        return Err(Error::Invalid(format!(
            "widths: point {i} (z = {}, w = {}{}): heights, widths and their errors must be positive and finite",
            z[i],
            w[i],
            w_std.map_or(String::new(), |s| format!(", w_std = {}", s[i]))
        )));
    }
    let x: Vec<f64> = z.iter().map(|v| v.ln()).collect();
    let y: Vec<f64> = w.iter().map(|v| v.ln()).collect();
    let weight: Vec<f64> = match w_std {
        Some(s) => w.iter().zip(s).map(|(w, s)| (w / s).powi(2)).collect(),
        None => vec![1.0; n],
    };
    let sw: f64 = weight.iter().sum();
    let mx = x.iter().zip(&weight).map(|(x, c)| c * x).sum::<f64>() / sw;
    let my = y.iter().zip(&weight).map(|(y, c)| c * y).sum::<f64>() / sw;
    let sxx: f64 = (0..n).map(|i| weight[i] * (x[i] - mx).powi(2)).sum();
    if sxx.is_nan() || sxx <= 1e-12 * sw {
        return Err(Error::Invalid(
            "widths: all at one height; the width exponent needs heights that differ".into(),
        ));
    }
    let sxy: f64 = (0..n).map(|i| weight[i] * (x[i] - mx) * (y[i] - my)).sum();
    let alpha = sxy / sxx;
    let intercept = my - alpha * mx;
    let chi2: f64 = (0..n)
        .map(|i| weight[i] * (y[i] - intercept - alpha * x[i]).powi(2))
        .sum();
    let dof = (n - 2) as f64;
    let scale = if w_std.is_some() { 1.0 } else { chi2 / dof };
    let (lo, hi) = z
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    Ok(WidthExponent {
        alpha,
        std: (scale / sxx).sqrt(),
        prefactor: intercept.exp(),
        points: n,
        z_range: [lo, hi],
        chi2_per_dof: w_std.map(|_| chi2 / dof),
        p_value: w_std.map(|_| chi2_sf(chi2, dof)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::rng::SplitMix64;

    /// Exact power laws give the exponent to rounding; over noise draws the
    /// errors cover it as a standard error should.
    #[test]
    fn recovers_the_exponent_with_calibrated_errors() {
        let z: Vec<f64> = (1..=12).map(|i| 0.05 * i as f64).collect();
        let exact: Vec<f64> = z.iter().map(|z| 0.3 * z.powf(0.4)).collect();
        let f = fit_width_exponent(&z, &exact, None).unwrap();
        assert!((f.alpha - 0.4).abs() < 1e-12 && (f.prefactor - 0.3).abs() < 1e-12);
        let mut rng = SplitMix64(11);
        let (mut within, mut chi2) = (0, 0.0);
        let draws = 400;
        for _ in 0..draws {
            let s: Vec<f64> = exact.iter().map(|w| 0.02 * w).collect();
            let w: Vec<f64> = exact
                .iter()
                .zip(&s)
                .map(|(w, s)| w + s * rng.normal())
                .collect();
            let f = fit_width_exponent(&z, &w, Some(&s)).unwrap();
            within += usize::from((f.alpha - 0.4).abs() < f.std);
            chi2 += f.chi2_per_dof.unwrap();
        }
        let cover = within as f64 / draws as f64;
        // 68.3 % expected; 400 draws give a standard error of 2.3 %.
        assert!((0.61..=0.76).contains(&cover), "1-sigma coverage {cover}");
        assert!(
            (chi2 / draws as f64 - 1.0).abs() < 0.15,
            "mean chi2/dof {}",
            chi2 / draws as f64
        );
    }

    #[test]
    fn refuses_widths_that_have_no_logarithm_or_no_spread() {
        let e = fit_width_exponent(&[0.1, 0.1, 0.1], &[1.0, 1.1, 0.9], None).unwrap_err();
        assert!(e.to_string().contains("one height"), "{e}");
        let e = fit_width_exponent(&[0.1, 0.2], &[1.0, 1.1], None).unwrap_err();
        assert!(e.to_string().contains("three or more"), "{e}");
        let e = fit_width_exponent(&[0.1, 0.2, 0.3], &[1.0, -1.1, 1.2], None).unwrap_err();
        assert!(e.to_string().contains("point 1"), "{e}");
        let e = fit_width_exponent(&[0.1, 0.2, 0.3], &[1.0, 1.1, 1.2], Some(&[0.1, 0.1, 0.0]));
        assert!(e.unwrap_err().to_string().contains("point 2"));
        let t = crate::model::table::parse_table("z,w\n0.1,1\n0.2,0\n0.3,1.2\n", "w.csv").unwrap();
        let e = Widths::from_table(&t, "w.csv").unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
    }
}
