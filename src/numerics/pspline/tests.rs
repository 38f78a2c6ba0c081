//! Unit tests of the P-spline fits.

use super::*;
use num_dual::Dual2_64;

fn grid(n: usize, m: usize) -> (Vec<f64>, Vec<f64>) {
    let xs = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
    let zs = (0..m).map(|j| 0.5 * j as f64 / (m - 1) as f64).collect();
    (xs, zs)
}

#[test]
fn reproduces_a_smooth_surface_and_its_derivatives() {
    let (xs, zs) = grid(41, 31);
    let f = |x: f64, z: f64| (2.0 * x - z).sin() + x * z;
    let y = DMatrix::from_fn(41, 31, |i, j| f(xs[i], zs[j]));
    let s = fit_grid(&xs, &zs, &y, &PSplineOptions::default()).unwrap();
    let d = s.value(
        Dual2_64::from_re(0.37).derivative(),
        Dual2_64::from_re(0.21),
    );
    let u: f64 = 2.0 * 0.37 - 0.21;
    assert!((d.re - f(0.37, 0.21)).abs() < 1e-8, "{}", d.re);
    assert!((d.v1 - (2.0 * u.cos() + 0.21)).abs() < 1e-6, "{}", d.v1);
    assert!((d.v2 + 4.0 * u.sin()).abs() < 1e-4, "{}", d.v2);
    assert!(s.noise < 1e-6, "noise {}", s.noise);
}

#[test]
fn estimates_the_noise_it_was_given() {
    let (xs, zs) = grid(61, 41);
    let mut rng = crate::numerics::rng::SplitMix64(7);
    let sigma = 0.01;
    let y = DMatrix::from_fn(61, 41, |i, j| {
        (3.0 * xs[i]).tanh() * zs[j] + sigma * rng.normal()
    });
    let s = fit_grid(&xs, &zs, &y, &PSplineOptions::default()).unwrap();
    assert!((s.noise / sigma - 1.0).abs() < 0.1, "noise {}", s.noise);
    assert!(s.edf > 6.0 && s.edf < 200.0, "edf {}", s.edf);
    // The posterior std of the value is a fraction of the noise.
    let [sd] = s.noise_std(0.5, 0.25, &[[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]]);
    assert!(sd > 0.0 && sd < sigma, "{sd}");
}

/// Missing nodes (NaN) get zero weight: the fit at a given smoothing is
/// the exact solution of the weighted normal equations (a dense solve
/// here), and a few missing nodes change a noisy fit by a fraction of
/// its own error.
#[test]
fn missing_nodes_have_zero_weight() {
    let (xs, zs) = grid(15, 12);
    let f = |x: f64, z: f64| (2.0 * x - z).sin() + x * z;
    let mut rng = crate::numerics::rng::SplitMix64(3);
    let full = DMatrix::from_fn(15, 12, |i, j| f(xs[i], zs[j]) + 0.01 * rng.normal());
    let mut y = full.clone();
    for (i, j) in [(3, 4), (3, 5), (4, 4), (10, 2), (14, 11), (0, 0)] {
        y[(i, j)] = f64::NAN;
    }
    let lambda = [0.3, 2.0];
    let opt = PSplineOptions {
        segments: Some([5, 4]),
        smoothing: Some(lambda),
        ..Default::default()
    };
    let s = fit_grid(&xs, &zs, &y, &opt).unwrap();
    // The dense weighted solve, vec(C) column-major.
    let bx = basis_matrix(&UniformBasis::new(0.0, 1.0, 5, 5), &xs);
    let bz = basis_matrix(&UniformBasis::new(0.0, 0.5, 4, 5), &zs);
    let (gx, gz) = (bx.transpose() * &bx, bz.transpose() * &bz);
    let (px, pz) = (difference_penalty(10, 3), difference_penalty(9, 3));
    let design = bz.kronecker(&bx);
    let w = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        180,
        y.iter().map(|v| if v.is_nan() { 0.0 } else { 1.0 }),
    ));
    let yw =
        nalgebra::DVector::from_iterator(180, y.iter().map(|v| if v.is_nan() { 0.0 } else { *v }));
    let a = design.transpose() * &w * &design
        + gz.kronecker(&px) * lambda[0]
        + pz.kronecker(&gx) * lambda[1];
    let c = a.lu().solve(&(design.transpose() * yw)).unwrap();
    let coef = DMatrix::from_column_slice(10, 9, c.as_slice());
    for (x, z) in [(0.2, 0.1), (0.25, 0.17), (0.7, 0.05), (0.99, 0.49)] {
        let exact: f64 = {
            let mut vx = [0.0; MAX_DEGREE + 1];
            let mut vz = [0.0; MAX_DEGREE + 1];
            let sx = s.bx.eval(x, &mut vx);
            let sz = s.bz.eval(z, &mut vz);
            (0..6)
                .flat_map(|a| (0..6).map(move |b| (a, b)))
                .map(|(a, b)| vx[a] * vz[b] * coef[(sx + a, sz + b)])
                .sum()
        };
        let v: f64 = s.value(x, z);
        assert!((v - exact).abs() < 1e-10, "({x}, {z}): {v} vs {exact}");
    }
    assert_eq!(s.n, 180 - 6);
    // GCV-chosen smoothing: the missing nodes move the fit by far less
    // than the noise.
    let auto = PSplineOptions::default();
    let (a, b) = (
        fit_grid(&xs, &zs, &y, &auto).unwrap(),
        fit_grid(&xs, &zs, &full, &auto).unwrap(),
    );
    for (x, z) in [(0.2, 0.15), (0.5, 0.25), (0.8, 0.4)] {
        let (va, vb): (f64, f64) = (a.value(x, z), b.value(x, z));
        assert!((va - vb).abs() < 0.005, "({x}, {z}): {va} vs {vb}");
    }
    assert!((a.noise / 0.01 - 1.0).abs() < 0.25, "noise {}", a.noise);
}

/// The default basis has about 1.25 grid lines per segment, where the
/// Gram matrix has condition ~10^12: the fit must not depend on the
/// coordinates' last digit (it did, by 10 % in rss at this smoothing,
/// when the whitening came from the Gram matrix's Cholesky factor).
#[test]
fn the_fit_does_not_hang_on_the_coordinates_last_digit() {
    let (xs, zs) = grid(81, 41);
    let mut rng = crate::numerics::rng::SplitMix64(5);
    let y = DMatrix::from_fn(81, 41, |i, j| {
        0.5 * (1.0 - ((xs[i] - 0.5 + 0.3 * zs[j]) / (0.1 + 0.2 * zs[j])).tanh())
            + 0.01 * rng.normal()
    });
    let nudged: Vec<f64> = zs.iter().map(|z| z * (1.0 + f64::EPSILON)).collect();
    let opt = PSplineOptions {
        smoothing: Some([300.0, 250.0]),
        ..Default::default()
    };
    let (a, b) = (
        fit_grid(&xs, &zs, &y, &opt).unwrap(),
        fit_grid(&xs, &nudged, &y, &opt).unwrap(),
    );
    assert!((a.rss / b.rss - 1.0).abs() < 1e-9, "{} vs {}", a.rss, b.rss);
    for (x, z) in [(0.1, 0.02), (0.5, 0.25), (0.97, 0.49)] {
        let (va, vb): (f64, f64) = (a.value(x, z), b.value(x, z));
        assert!((va - vb).abs() < 1e-10, "({x}, {z}): {va} vs {vb}");
    }
    // And the whitening is one: T^T G T = I, T^T P T = diag(s), to
    // rounding scaled by the directions' penalties (a direction the data
    // hardly see has a large s, and f = 1/(1 + lambda s) ~ 0 in the fit).
    let (d, bm) = direction(Quantity::SegmentsAlongZ, &zs, auto_segments(41, 5), &opt).unwrap();
    let g = d.t.transpose() * bm.transpose() * &bm * &d.t;
    let p = d.t.transpose() * difference_penalty(d.t.nrows(), 3) * &d.t;
    let mut worst = [0.0f64; 2];
    for i in 0..g.nrows() {
        for j in 0..g.ncols() {
            let scale = ((1.0 + d.s[i]) * (1.0 + d.s[j])).sqrt();
            let (gw, pw) = if i == j { (1.0, d.s[i]) } else { (0.0, 0.0) };
            worst[0] = worst[0].max((g[(i, j)] - gw).abs() / scale);
            worst[1] = worst[1].max((p[(i, j)] - pw).abs() / (scale * scale));
        }
    }
    assert!(worst[0] < 1e-12 && worst[1] < 1e-12, "{worst:?}");
}

#[test]
fn too_few_grid_lines_are_an_error() {
    let (xs, zs) = grid(6, 20);
    let y = DMatrix::zeros(6, 20);
    let e = fit_grid(&xs, &zs, &y, &PSplineOptions::default()).unwrap_err();
    assert!(e.to_string().contains("grid lines along h"), "{e}");
}
