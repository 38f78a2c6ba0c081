//! The P-spline of scattered samples: the Demmler-Reinsch solve of G + P,
//! since the data's Gram matrix is no tensor product.

use super::{
    difference_penalty, validate_options, Budget, Criterion, PSpline, PSplineOptions, Whitening,
    LOG_LAMBDA, MAX_SCATTERED_BASIS,
};
use crate::error::{Error, Result};
use crate::numerics::bspline::{UniformBasis, MAX_DEGREE};
use crate::quantity::Quantity;
use nalgebra::DMatrix;
use rayon::prelude::*;

/// log10 (lambda_z / lambda_x) tried for scattered data before the best is
/// refined a factor 10 either way.
const LOG_RATIOS: [f64; 7] = [-6.0, -4.0, -2.0, 0.0, 2.0, 4.0, 6.0];

/// The automatic segments of a scattered fit of `n` points spanning
/// `span` = (x1 - x0, z1 - z0): one per two lines of a grid of the same
/// density (spacing sqrt(area / n)) in each direction, so that a box
/// longer in x gets more segments in x, reduced in proportion until the
/// (mx + degree)(mz + degree) coefficients fit [`MAX_SCATTERED_BASIS`].
/// The same count in both directions left a zone 1.4 segments wide
/// unresolved on a 1.0 x 0.6 box (kappa3 6 standard errors off, the same
/// in every noise draw); by the aspect ratio it is 2 segments wide.
fn auto_segments(n: usize, span: [f64; 2], degree: usize) -> [usize; 2] {
    let d = (span[0] * span[1] / n as f64).sqrt();
    let ideal = span.map(|s| 0.5 * s / d - 0.5);
    let mut f = 1.0;
    loop {
        let m = ideal.map(|v| ((v * f).round() as usize).max(1));
        if (m[0] + degree) * (m[1] + degree) <= MAX_SCATTERED_BASIS || m == [1, 1] {
            return m;
        }
        f *= 0.98;
    }
}

/// The eigen-decomposition of the scattered fit for one penalty
/// P = a Px (x) I + b I (x) Pz: M = G + P = L L^T, L^-1 G L^-T = U diag(gamma) U^T,
/// T = L^-T U, so that T^T G T = diag(gamma) and T^T P T = I - diag(gamma).
struct Demmler {
    /// T, K x K.
    t: DMatrix<f64>,
    /// gamma_k in [0, 1].
    gamma: Vec<f64>,
    /// y~ = T^T B^T y.
    yt: Vec<f64>,
}

impl Demmler {
    fn new(g: &DMatrix<f64>, p: &DMatrix<f64>, bty: &[f64]) -> Result<Self> {
        let m = g + p;
        let Some(chol) = m.cholesky() else {
            return Err(Error::Invalid(
                "data: the scattered points do not determine the spline (too few points, or all on a few lines); add points or lower the segments".into(),
            ));
        };
        let l = chol.l();
        let mut a = g.clone();
        let singular = || Error::Invalid("data: singular spline normal matrix".into());
        if !l.solve_lower_triangular_mut(&mut a) {
            return Err(singular());
        }
        let mut a = a.transpose();
        if !l.solve_lower_triangular_mut(&mut a) {
            return Err(singular());
        }
        let a = (&a + a.transpose()) * 0.5;
        let eig = a.symmetric_eigen();
        let mut t = eig.eigenvectors;
        if !l.transpose().solve_upper_triangular_mut(&mut t) {
            return Err(singular());
        }
        let gamma: Vec<f64> = eig.eigenvalues.iter().map(|&v| v.clamp(0.0, 1.0)).collect();
        let yt = (t.transpose() * nalgebra::DVector::from_column_slice(bty))
            .iter()
            .copied()
            .collect();
        Ok(Demmler { t, gamma, yt })
    }

    /// (edf, rss, gcv) at penalty scale `lambda`; the rss is |y|^2 minus the
    /// fitted part (`yy` = |y|^2), accurate to rounding of |y|^2.
    fn score(&self, lambda: f64, yy: f64, n: usize) -> (f64, f64, f64) {
        let (mut edf, mut fit) = (0.0, 0.0);
        for (&g, &y) in self.gamma.iter().zip(&self.yt) {
            let den = g + lambda * (1.0 - g);
            if den > 0.0 {
                edf += g / den;
                fit += y * y * (2.0 / den - g / (den * den));
            }
        }
        let rss = (yy - fit).max(0.0);
        let n = n as f64;
        let gcv = if n > edf {
            n * rss / ((n - edf) * (n - edf))
        } else {
            f64::INFINITY
        };
        (edf, rss, gcv)
    }

    /// Best log10 lambda over [-12, 12] by GCV: step 0.25, then 0.01.
    fn search(&self, yy: f64, n: usize) -> (f64, f64) {
        let scan = |lo: f64, hi: f64, step: f64, best: &mut (f64, f64)| {
            let k = ((hi - lo) / step).round() as i32;
            for i in 0..=k {
                let l = (lo + i as f64 * step).clamp(LOG_LAMBDA[0], LOG_LAMBDA[1]);
                let (_, _, gcv) = self.score(10f64.powf(l), yy, n);
                if gcv < best.0 {
                    *best = (gcv, l);
                }
            }
        };
        let mut best = (f64::INFINITY, 0.0);
        scan(LOG_LAMBDA[0], LOG_LAMBDA[1], 0.25, &mut best);
        let c = best.1;
        scan(c - 0.25, c + 0.25, 0.01, &mut best);
        best
    }
}

/// Fit a P-spline surface to scattered samples y_a at (xs_a, zs_a) (any
/// layout: a grid with holes, a mesh, particle positions).
///
/// The penalty is lambda_x |Dx C|^2 + lambda_z |Dz C|^2 with unweighted
/// coefficient differences (the data Gram matrix is not a tensor product
/// here, so the grid fit's separation does not apply, and the smoothing
/// values are not comparable with a grid fit's). The fit is solved in the
/// Demmler-Reinsch basis of G + P (G = B^T B), which exists also where a
/// basis function has no data (holes are filled by the penalty), so one
/// K x K eigenproblem gives every trial lambda in O(K). The smoothing is
/// chosen by GCV: the ratio lambda_z / lambda_x over 10^-6 ... 10^6
/// (seven ratios a factor 100 apart, then the two neighbours of the best a
/// factor 10 from it; a ratio of 10^7 or 10^-7 counts as the edge of the
/// search), the scale over 10^-12 ... 10^12 for each. REML is
/// not implemented for scattered data (an error). Segments: `opt.segments`,
/// or [`auto_segments`] (at most 625 quintic coefficients).
pub fn fit_scattered(xs: &[f64], zs: &[f64], y: &[f64], opt: &PSplineOptions) -> Result<PSpline> {
    let (bx, bz) = scattered_basis(xs, zs, y, opt)?;
    let n = y.len();
    let ([mx, mz], [kx, kz]) = ([bx.segments(), bz.segments()], [bx.len(), bz.len()]);
    let (g, bty, yy) = normal_equations(&bx, &bz, xs, zs, y);
    let (px, pz) = (
        difference_penalty(kx, opt.penalty_order),
        difference_penalty(kz, opt.penalty_order),
    );
    // Scale the penalties to the data so that lambda = 1 is a middling
    // smoothing: trace P = trace G for each.
    let tg: f64 = g.diagonal().sum();
    let (ix, iz) = (DMatrix::identity(kx, kx), DMatrix::identity(kz, kz));
    // Differences along x act on the index i of C_ij: I (x) Px on vec(C).
    let pen_x = iz.kronecker(&px) * (tg / (px.trace() * kz as f64));
    let pen_z = pz.kronecker(&ix) * (tg / (pz.trace() * kx as f64));
    let (lambda, scale, dm, at_edge) = choose_smoothing(&g, [&pen_x, &pen_z], &bty, yy, n, opt)?;
    let (edf, _, gcv) = dm.score(scale, yy, n);
    let d: Vec<f64> = dm
        .gamma
        .iter()
        .zip(&dm.yt)
        .map(|(&g, &y)| {
            let den = g + scale * (1.0 - g);
            if den > 0.0 {
                y / den
            } else {
                0.0
            }
        })
        .collect();
    let budget = Budget::demmler(&dm.gamma, scale, &dm.yt);
    let c = &dm.t * nalgebra::DVector::from_vec(d);
    let coef = DMatrix::from_column_slice(kx, kz, c.as_slice());
    let mut spline = PSpline {
        bx,
        bz,
        coef,
        whitening: Whitening::Full {
            tt: dm.t.transpose(),
        },
        budget,
        lambda,
        edf,
        rss: 0.0,
        noise: f64::NAN,
        gcv,
        n,
        smoothing_at_search_edge: at_edge,
        // Per coefficient the penalty along z is lambda_z kz Pz / tr Pz
        // against the mean of G's diagonal (likewise along x).
        window: [(&px, mx, lambda[0]), (&pz, mz, lambda[1])].map(|(p, m, l)| window(p, m, l)),
        given: None,
        local: Default::default(),
    };
    // The residual directly (the search's difference formula loses digits
    // when the fit is close to the data).
    let rss: f64 = (0..n)
        .map(|a| {
            let e = y[a] - spline.value(xs[a], zs[a]);
            e * e
        })
        .sum();
    let dof = n as f64 - edf;
    spline.rss = rss;
    spline.noise = if dof > 0.0 {
        (rss / dof).sqrt()
    } else {
        f64::NAN
    };
    Ok(spline)
}

/// The bases along x and z of a scattered fit of `y` at (`xs`, `zs`), the
/// data and the options checked: `opt.segments` or [`auto_segments`], at
/// most [`MAX_SCATTERED_BASIS`] coefficients.
fn scattered_basis(
    xs: &[f64],
    zs: &[f64],
    y: &[f64],
    opt: &PSplineOptions,
) -> Result<(UniformBasis, UniformBasis)> {
    validate_options(opt)?;
    let n = y.len();
    if xs.len() != n || zs.len() != n {
        return Err(Error::Invalid(format!(
            "values: {} values at {} x and {} z coordinates",
            n,
            xs.len(),
            zs.len()
        )));
    }
    if opt.smoothing.is_none() && opt.criterion == Criterion::Reml {
        return Err(Error::Malformed {
            quantity: Quantity::SmoothingCriterion,
            text: "reml".into(),
            reason: "REML is implemented for grid data only; scattered data use GCV".into(),
        });
    }
    let p = opt.degree;
    let need = (p + 2) * (p + 2);
    if n < need {
        return Err(Error::OutOfRange {
            quantity: Quantity::ScatteredPoints,
            value: n as f64,
            expected: "a spline fit of scattered data needs at least (degree + 2)^2 points (49 for the default quintic)",
        });
    }
    let span = |v: &[f64]| {
        v.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            })
    };
    let ((x0, x1), (z0, z1)) = (span(xs), span(zs));
    if !(x1 > x0 && z1 > z0) {
        return Err(Error::Invalid(
            "data: the scattered points span no area (all on one line)".into(),
        ));
    }
    let [mx, mz] = opt
        .segments
        .unwrap_or_else(|| auto_segments(n, [x1 - x0, z1 - z0], p));
    for (quantity, m) in [
        (Quantity::SegmentsAlongH, mx),
        (Quantity::SegmentsAlongZ, mz),
    ] {
        if m == 0 {
            return Err(Error::OutOfRange {
                quantity,
                value: 0.0,
                expected: "must be at least 1",
            });
        }
    }
    let (kx, kz) = (mx + p, mz + p);
    if kx * kz > MAX_SCATTERED_BASIS {
        return Err(Error::OutOfRange {
            quantity: Quantity::SplineCoefficients,
            value: (kx * kz) as f64,
            expected: "a scattered-data fit takes at most 625 coefficients ((segments along h + degree) x (segments along z + degree))",
        });
    }
    Ok((
        UniformBasis::new(x0, x1, mx, p),
        UniformBasis::new(z0, z1, mz, p),
    ))
}

/// The normal equations of the least-squares fit in the tensor basis
/// bx (x) bz: G = B^T B (coefficient i + kx j for x-function i and
/// z-function j), B^T y, and y^T y.
fn normal_equations(
    bx: &UniformBasis,
    bz: &UniformBasis,
    xs: &[f64],
    zs: &[f64],
    y: &[f64],
) -> (DMatrix<f64>, Vec<f64>, f64) {
    let (kx, kz) = (bx.len(), bz.len());
    let p = bx.degree();
    let n = y.len();
    let k = kx * kz;
    let mut g = DMatrix::<f64>::zeros(k, k);
    let mut bty = vec![0.0; k];
    let mut yy = 0.0;
    let (mut vx, mut vz) = ([0.0; MAX_DEGREE + 1], [0.0; MAX_DEGREE + 1]);
    let mut idx = [0usize; (MAX_DEGREE + 1) * (MAX_DEGREE + 1)];
    let mut val = [0.0; (MAX_DEGREE + 1) * (MAX_DEGREE + 1)];
    for a in 0..n {
        let sx = bx.eval(xs[a], &mut vx);
        let sz = bz.eval(zs[a], &mut vz);
        let mut c = 0;
        for (j, wz) in vz[..=p].iter().enumerate() {
            for (i, wx) in vx[..=p].iter().enumerate() {
                idx[c] = (sx + i) + kx * (sz + j);
                val[c] = wx * wz;
                c += 1;
            }
        }
        for u in 0..c {
            bty[idx[u]] += val[u] * y[a];
            for v in 0..c {
                g[(idx[u], idx[v])] += val[u] * val[v];
            }
        }
        yy += y[a] * y[a];
    }
    (g, bty, yy)
}

/// The smoothing (lambda_x, lambda_z), its scale, the Demmler-Reinsch
/// basis at the chosen ratio and whether the choice sits at the edge of the
/// search: `opt.smoothing` when given, else by GCV over the ratios
/// [`LOG_RATIOS`] and the two neighbours of the best.
fn choose_smoothing(
    g: &DMatrix<f64>,
    [pen_x, pen_z]: [&DMatrix<f64>; 2],
    bty: &[f64],
    yy: f64,
    n: usize,
    opt: &PSplineOptions,
) -> Result<([f64; 2], f64, Demmler, bool)> {
    Ok(match opt.smoothing {
        Some([lx, lz]) => {
            let dm = Demmler::new(g, &(pen_x * lx + pen_z * lz), bty)?;
            ([lx, lz], 1.0, dm, false)
        }
        None => {
            let fit = |log_ratio: f64| -> Result<(f64, f64, Demmler)> {
                let r = 10f64.powf(log_ratio);
                let dm = Demmler::new(g, &(pen_x + pen_z * r), bty)?;
                let (gcv, l) = dm.search(yy, n);
                Ok((gcv, l, dm))
            };
            // Each ratio's eigenproblem is independent: they run in
            // parallel, and the best is taken in the ratios' order (the
            // first of equal scores), as one after the other would.
            let mut best: Option<(f64, f64, f64, Demmler)> = None;
            let consider =
                |ratios: &[f64], best: &mut Option<(f64, f64, f64, Demmler)>| -> Result<()> {
                    let trials: Vec<Result<(f64, f64, Demmler)>> =
                        ratios.par_iter().map(|&lr| fit(lr)).collect();
                    for (&lr, trial) in ratios.iter().zip(trials) {
                        let (gcv, l, dm) = trial?;
                        if best.as_ref().is_none_or(|b| gcv < b.0) {
                            *best = Some((gcv, lr, l, dm));
                        }
                    }
                    Ok(())
                };
            consider(&LOG_RATIOS, &mut best)?;
            let centre = best.as_ref().map_or(0.0, |b| b.1);
            consider(&[centre - 1.0, centre + 1.0], &mut best)?;

            let Some((_, lr, l, dm)) = best else {
                return Err(Error::Invalid("data: no smoothing was tried".into()));
            };
            let at_edge = l <= LOG_LAMBDA[0] + 0.5
                || l >= LOG_LAMBDA[1] - 0.5
                || lr.abs() >= LOG_RATIOS[LOG_RATIOS.len() - 1] + 1.0;
            let s = 10f64.powf(l);
            ([s, s * 10f64.powf(lr)], s, dm, at_edge)
        }
    })
}

/// The smoothing's window along one direction, in segments: `m` segments
/// per effective degree of freedom of the penalty `p` at `lambda` (per
/// coefficient lambda k P / tr P against the mean of G's diagonal).
fn window(p: &DMatrix<f64>, m: usize, lambda: f64) -> f64 {
    let scale = lambda * p.nrows() as f64 / p.trace();
    let eig = p.clone().symmetric_eigenvalues();
    m as f64
        / eig
            .iter()
            .map(|e| 1.0 / (1.0 + scale * e.max(0.0)))
            .sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::pspline::Criterion;
    use num_dual::Dual2_64;

    fn scattered(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = crate::numerics::rng::SplitMix64(seed);
        (0..n)
            .map(|_| (rng.uniform(0.0, 1.0), rng.uniform(0.0, 0.5)))
            .unzip()
    }

    #[test]
    fn scattered_fit_reproduces_a_smooth_surface_and_its_derivatives() {
        let (xs, zs) = scattered(1500, 3);
        let f = |x: f64, z: f64| (2.0 * x - z).sin() + x * z;
        let y: Vec<f64> = xs.iter().zip(&zs).map(|(&x, &z)| f(x, z)).collect();
        // Few segments: the eigenproblems are slow in unoptimised test builds.
        let opt = PSplineOptions {
            segments: Some([8, 8]),
            ..Default::default()
        };
        let s = fit_scattered(&xs, &zs, &y, &opt).unwrap();
        assert!(s.is_scattered());
        let d = s.value(
            Dual2_64::from_re(0.37).derivative(),
            Dual2_64::from_re(0.21),
        );
        let u: f64 = 2.0 * 0.37 - 0.21;
        assert!((d.re - f(0.37, 0.21)).abs() < 1e-7, "{}", d.re);
        assert!((d.v1 - (2.0 * u.cos() + 0.21)).abs() < 1e-5, "{}", d.v1);
        assert!((d.v2 + 4.0 * u.sin()).abs() < 1e-3, "{}", d.v2);
        assert!(s.noise < 1e-6, "noise {}", s.noise);
    }

    /// The noise estimate and the value's error bar on scattered data with
    /// known noise: the truth within 2 sigma at about 95 % of test points
    /// over repeated fits.
    #[test]
    fn scattered_fit_estimates_its_noise_and_calibrated_error_bars() {
        let sigma = 0.01;
        let f = |x: f64, z: f64| (3.0 * (x - 0.5)).tanh() * (1.0 + z);
        let (mut inside, mut total) = (0usize, 0usize);
        let opt = PSplineOptions {
            segments: Some([6, 6]),
            ..Default::default()
        };
        for seed in 0..5 {
            let (xs, zs) = scattered(1500, 100 + seed);
            let mut rng = crate::numerics::rng::SplitMix64(900 + seed);
            let y: Vec<f64> = xs
                .iter()
                .zip(&zs)
                .map(|(&x, &z)| f(x, z) + sigma * rng.normal())
                .collect();
            let s = fit_scattered(&xs, &zs, &y, &opt).unwrap();
            assert!((s.noise / sigma - 1.0).abs() < 0.1, "noise {}", s.noise);
            for i in 1..10 {
                for j in 1..5 {
                    let (x, z) = (0.1 * i as f64, 0.1 * j as f64);
                    let [sd, sdx] = s.noise_std(
                        x,
                        z,
                        &[
                            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                            [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
                        ],
                    );
                    assert!(sd > 0.0 && sd < sigma && sdx > sd, "{sd} {sdx}");
                    let v: f64 = s.value(x, z);
                    total += 1;
                    if (v - f(x, z)).abs() <= 2.0 * sd {
                        inside += 1;
                    }
                }
            }
        }
        let cover = inside as f64 / total as f64;
        assert!((0.88..=0.99).contains(&cover), "2-sigma coverage {cover}");
    }

    #[test]
    fn scattered_fit_refuses_reml_too_few_points_and_a_line() {
        let (xs, zs) = scattered(200, 1);
        let y = vec![0.0; 200];
        let reml = PSplineOptions {
            criterion: Criterion::Reml,
            ..Default::default()
        };
        let e = fit_scattered(&xs, &zs, &y, &reml).unwrap_err();
        assert!(e.to_string().contains("REML"), "{e}");
        let e =
            fit_scattered(&xs[..40], &zs[..40], &y[..40], &PSplineOptions::default()).unwrap_err();
        assert!(e.to_string().contains("at least"), "{e}");
        let line = vec![0.25; 200];
        let e = fit_scattered(&xs, &line, &y, &PSplineOptions::default()).unwrap_err();
        assert!(e.to_string().contains("one line"), "{e}");
    }
}
