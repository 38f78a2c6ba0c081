//! The statistics of the measured stress ratios per bin of theta, and
//! their sums over the bins: whether theta alone decides mu and nu
//! (`ThetaAlone`).

use super::{mixes_zones, Bin, MeasuredPoint, ThetaAlone, RESOLUTION};

/// The sums over bins behind [`ThetaAlone`].
#[derive(Default)]
pub(super) struct Tally {
    chi_mu: f64,
    chi_nu: f64,
    dof: usize,
    split_z: f64,
    split_sheet: f64,
    bins: usize,
    squares: f64,
    floored: usize,
    counted: usize,
}

impl Tally {
    /// The summary of the bin `[lo, hi]` of `members`, with `c` correlated
    /// nodes counting as one; its terms are added to the sums.
    pub fn bin(&mut self, [lo, hi]: [f64; 2], members: &[&&MeasuredPoint], c: f64) -> Bin {
        let k = members.len();
        let kf = k as f64;
        let theta: Vec<f64> = members.iter().map(|p| p.theta).collect();
        let mean =
            |f: &dyn Fn(&MeasuredPoint) -> f64| members.iter().map(|p| f(p)).sum::<f64>() / kf;
        let se = |tot: &dyn Fn(&MeasuredPoint) -> f64, th: &dyn Fn(&MeasuredPoint) -> f64| {
            let indep: f64 = members
                .iter()
                .map(|p| tot(p).powi(2) - th(p).powi(2))
                .sum::<f64>()
                / (kf * kf)
                * c.min(kf);
            let corr = members.iter().map(|p| th(p)).sum::<f64>() / kf;
            (indep.max(0.0) + corr * corr).sqrt()
        };
        let mu: Vec<f64> = members.iter().map(|p| p.mu).collect();
        let mu_s: Vec<f64> = members.iter().map(|p| p.mu_std).collect();
        let nu: Vec<f64> = members.iter().map(|p| p.nu).collect();
        let nu_s: Vec<f64> = members.iter().map(|p| p.nu_std).collect();
        let rm = curve_residuals(&theta, &mu, &mu_s);
        let rn = curve_residuals(&theta, &nu, &nu_s);
        let cm: f64 = rm.iter().zip(&mu_s).map(|(r, s)| (r / s).powi(2)).sum();
        let cn: f64 = rn.iter().zip(&nu_s).map(|(r, s)| (r / s).powi(2)).sum();
        let zs: Vec<f64> = members.iter().map(|p| p.z).collect();
        let ws: Vec<f64> = members.iter().map(|p| p.omega).collect();
        // Correlated nodes: each half's mean has c.min(k / 2) times the
        // variance the nodes' errors give.
        let deflate = c.min(kf / 2.0).max(1.0).sqrt();
        let split_z = split(&rm, &mu_s, &zs) / deflate;
        let split_sheet = split(&rm, &mu_s, &ws) / deflate;
        self.chi_mu += cm;
        self.squares += rm.iter().map(|r| r * r).sum::<f64>();
        self.floored += mu_s.iter().filter(|s| **s <= RESOLUTION).count();
        self.counted += k;
        self.chi_nu += cn;
        self.dof += k - 3;
        self.split_z += split_z;
        self.split_sheet += split_sheet;
        self.bins += 1;
        Bin {
            theta: mean(&|p| p.theta),
            theta_range: [lo, hi],
            count: k,
            mu: mean(&|p| p.mu),
            mu_std: se(&|p| p.mu_std, &|p| p.mu_std_theta),
            nu: mean(&|p| p.nu),
            nu_std: se(&|p| p.nu_std, &|p| p.nu_std_theta),
            mu_chi2_per_dof: cm / (k - 3) as f64,
            nu_chi2_per_dof: cn / (k - 3) as f64,
            mu_split_z: split_z,
            mu_split_sheet: split_sheet,
        }
    }

    /// The verdict of the bins summed so far on the `binned` points, `c`
    /// correlated nodes counting as one (chi^2 / c with dof / c).
    pub fn theta_alone(&self, binned: &[&MeasuredPoint], c: f64) -> ThetaAlone {
        let stouffer = |s: f64| {
            if self.bins > 0 {
                s / (self.bins as f64).sqrt()
            } else {
                0.0
            }
        };
        let beyond_vertical = binned.iter().filter(|p| p.theta.cos() < 0.0).count();
        let mixed_zones = mixes_zones(beyond_vertical, binned.len());
        let dof = self.dof;
        let dof_eff = dof as f64 / c;
        let mu_z = chi2_z(self.chi_mu / c, dof_eff);
        let nu_z = chi2_z(self.chi_nu / c, dof_eff);
        let (a, b) = (stouffer(self.split_z), stouffer(self.split_sheet));
        ThetaAlone {
            mu_chi2_per_dof: self.chi_mu / dof.max(1) as f64,
            dof,
            mu_chi2_z: mu_z,
            mu_split_z: a,
            mu_split_sheet: b,
            nu_chi2_per_dof: self.chi_nu / dof.max(1) as f64,
            nu_chi2_z: nu_z,
            exact_to: (2 * self.floored > self.counted)
                .then(|| (self.squares / self.counted as f64).sqrt()),
            beyond_vertical,
            mixed_zones,
            // Nothing compared (every bin too small, or fewer than one
            // independent value once correlated nodes count as one) is not
            // consistency; a NaN z-score fails the comparison; bins that
            // mix two zones compare nothing meaningful.
            consistent: dof > 0
                && dof_eff >= 1.0
                && self.bins > 0
                && !mixed_zones
                && [mu_z, nu_z, a.abs(), b.abs()].iter().all(|v| *v <= 3.0),
        }
    }
}

/// Residuals of y about the weighted least-squares quadratic in x (weights
/// 1 / s^2): within a bin mu(theta) is smooth, and a quadratic takes up its
/// curvature across the bin, which a line would leave as residual (the
/// binning's own resolution, far above the noise on exact data).
fn curve_residuals(x: &[f64], y: &[f64], s: &[f64]) -> Vec<f64> {
    let sw: f64 = s.iter().map(|s| 1.0 / (s * s)).sum();
    let x0 = x.iter().zip(s).map(|(x, s)| x / (s * s)).sum::<f64>() / sw;
    let span = x
        .iter()
        .fold(0.0f64, |m, x| m.max((x - x0).abs()))
        .max(f64::MIN_POSITIVE);
    let mut n = nalgebra::Matrix3::<f64>::zeros();
    let mut r = nalgebra::Vector3::<f64>::zeros();
    for ((x, y), s) in x.iter().zip(y).zip(s) {
        let t = (x - x0) / span;
        let v = nalgebra::Vector3::new(1.0, t, t * t) / *s;
        n += v * v.transpose();
        r += v * (y / s);
    }
    let c = n.cholesky().map(|c| c.solve(&r)).unwrap_or_else(|| {
        nalgebra::Vector3::new(y.iter().sum::<f64>() / y.len() as f64, 0.0, 0.0)
    });
    x.iter()
        .zip(y)
        .map(|(x, y)| {
            let t = (x - x0) / span;
            y - c[0] - c[1] * t - c[2] * t * t
        })
        .collect()
}

/// Mean residual of the upper half (by `key`) minus the lower, over its
/// standard error.
fn split(res: &[f64], s: &[f64], key: &[f64]) -> f64 {
    let mut order: Vec<usize> = (0..res.len()).collect();
    order.sort_by(|&a, &b| key[a].total_cmp(&key[b]));
    let half = order.len() / 2;
    let mean = |idx: &[usize]| {
        let w: f64 = idx.iter().map(|&i| 1.0 / (s[i] * s[i])).sum();
        let m = idx.iter().map(|&i| res[i] / (s[i] * s[i])).sum::<f64>() / w;
        (m, 1.0 / w)
    };
    let (a, va) = mean(&order[..half]);
    let (b, vb) = mean(&order[half..]);
    (b - a) / (va + vb).sqrt()
}

/// Wilson-Hilferty: the z-score of a chi-square with `dof` degrees of
/// freedom.
fn chi2_z(chi2: f64, dof: f64) -> f64 {
    if dof <= 0.0 {
        return 0.0;
    }
    let k = dof;
    ((chi2 / k).cbrt() - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt()
}
