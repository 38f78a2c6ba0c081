//! `measure` on synthetic DEM-like fields with known truth (issue 15): the
//! binned mu(theta), nu(theta) against the law that made them, the
//! departures from eq:stressr at the noise, a planted s13 and a planted
//! height dependence found, the measured balance against eq. (18), the
//! MercuryCG reader and the bad files.

use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use shearfree::model::foliation::{LevelSet, Oriented};
use shearfree::model::geometry::Geometry;
use shearfree::model::table::Table;
use shearfree::studies::measure::{
    measure, read_fields, stress_columns, synthetic, MeasureOptions, MeasureReport, StressSign,
};

const OMEGA: &str = "0.5*erfc((r - 1 + 0.5*z^2)/(0.25 + 0.2*z))";
const MU: &str = "0.4*(1 - 0.75*theta^2)";
const NU: f64 = 1.1;
const G: Geometry = Geometry::Axisymmetric;

fn table(mu: &str, s13: f64, noise: f64, seed: u64) -> Table {
    synthetic(
        G,
        OMEGA,
        mu,
        "1.1",
        s13,
        0.7,
        ([0.5, 1.5], 81, [0.0, 0.6], 41),
        noise,
        noise,
        seed,
    )
    .unwrap()
}

fn run(t: &Table) -> MeasureReport {
    let f = read_fields(
        t,
        "synthetic",
        G,
        None,
        stress_columns(G),
        StressSign::Compression,
    )
    .unwrap();
    measure(&f, &MeasureOptions::default()).unwrap()
}

fn law(theta: f64) -> f64 {
    0.4 * (1.0 - 0.75 * theta * theta)
}

#[test]
fn the_binned_law_is_the_law_that_made_the_data_within_its_errors() {
    let r = run(&table(MU, 0.0, 0.01, 1));
    assert_eq!(r.bins.len(), 10);
    // Trusted farther than the smoothing's window from the data's edge.
    assert!(r.defined > 1200, "{}", r.defined);
    // The noise estimates are the noise put in (1 % of rho g H = 0.007).
    for s in r.stress_noise {
        assert!((s / 0.007 - 1.0).abs() < 0.05, "{s}");
    }
    assert!((r.omega_noise / 0.01 - 1.0).abs() < 0.05);
    let mut pulls = Vec::new();
    for b in &r.bins {
        // The law averaged over the bin's points is what the bin estimates;
        // at the bin's mean theta it differs by O(width^2), far below the error.
        let expected = law(b.theta);
        assert!((b.mu - expected).abs() < 0.01, "{b:?}");
        assert!((b.nu - NU).abs() < 0.01, "{b:?}");
        pulls.push((b.mu - expected) / b.mu_std);
        pulls.push((b.nu - NU) / b.nu_std);
        assert!(b.mu_std < 0.005 && b.nu_std < 0.01, "{b:?}");
    }
    let rms = (pulls.iter().map(|p| p * p).sum::<f64>() / pulls.len() as f64).sqrt();
    assert!(pulls.iter().all(|p| p.abs() < 3.5), "{pulls:?}");
    assert!(
        rms < 1.6,
        "rms pull {rms}: the standard errors are too small ({pulls:?})"
    );
    assert!(
        rms > 0.5,
        "rms pull {rms}: the standard errors are too large"
    );
    // At the noise: departures scatter as their errors say, and average to 0.
    for d in r.sfs_form {
        assert!((d.chi2_per_dof - 1.0).abs() < 0.15, "{d:?}");
        assert!((d.rms / d.rms_noise - 1.0).abs() < 0.1, "{d:?}");
        assert!(d.mean.abs() < 0.003 && d.mean_std < 0.001, "{d:?}");
    }
    assert!(r.theta_alone.consistent, "{:?}", r.theta_alone);
    assert!((r.theta_alone.mu_chi2_per_dof - 1.0).abs() < 0.1);
}

#[test]
fn a_planted_s13_is_reported_with_its_error() {
    let r = run(&table(MU, 0.05, 0.01, 2));
    let d = r.sfs_form[1];
    assert!(d.mean_std > 0.0 && d.mean_std < 0.002, "{d:?}");
    assert!((d.mean - 0.05).abs() < 3.0 * d.mean_std, "{d:?}");
    assert!(
        d.chi2_per_dof > 2.0,
        "a departure far above the noise: {d:?}"
    );
    // The others stay at the noise.
    assert!(r.sfs_form[0].mean.abs() < 0.003 && r.sfs_form[2].mean.abs() < 0.003);
}

#[test]
fn a_friction_that_depends_on_height_at_fixed_theta_is_flagged() {
    let r = run(&table(
        "0.4*(1 - 0.75*theta^2)*(1 + 0.3*(z - 0.3))",
        0.0,
        0.01,
        3,
    ));
    let t = r.theta_alone;
    assert!(!t.consistent, "{t:?}");
    assert!(t.mu_split_z > 3.0, "mu grows with z at fixed theta: {t:?}");
    // nu does depend on theta alone here, and the test says so.
    assert!(t.nu_chi2_z < 3.0, "{t:?}");
}

#[test]
fn the_balance_of_the_measured_stress_is_eq18_of_the_same_scene() {
    // Noise-free fields: the measured div(sigma) - F (from P-splines of the
    // six Cartesian-basis components, the cylindrical divergence) against
    // the library's residual R of the same foliation and law (eq. (18) in the
    // SFS frame), rotated into (e_r, e_phi, e_z).
    let r = run(&table(MU, 0.0, 0.0, 4));
    let fol =
        LevelSet(shearfree::expr::Expr::parse(OMEGA, &["r", "z"], &Default::default()).unwrap());
    let nodes: Vec<[f64; 2]> = r.points.iter().map(|p| p.coords).collect();
    let (fol, _) = Oriented::auto(fol, &nodes);
    let body = BodyForce {
        rho_g: 1.0,
        incline: 0.0,
    };
    let law = Constitutive::from_formulas(
        G,
        LawFormulas {
            mu: MU,
            nu: "1.1",
            pressure: "hydrostatic",
        },
        0.7,
        body,
        &Default::default(),
    )
    .unwrap();
    let mut worst = 0.0f64;
    let mut compared = 0;
    for (p, b) in r.points.iter().zip(&r.balance_points) {
        let (Some(b), [h, z]) = (b, p.coords) else {
            continue;
        };
        if !(0.7..=1.3).contains(&h) || !(0.1..=0.5).contains(&z) {
            continue;
        }
        let v = shearfree::residual_with(G, &fol, &law, body, h, z).unwrap();
        let e = shearfree::kernel::frame::sfs_frame_field(v.theta);
        for i in 0..3 {
            let cart: f64 = (0..3).map(|a| v.residual[a] * e[a][i]).sum();
            worst = worst.max((cart - b[i]).abs());
        }
        compared += 1;
    }
    assert!(compared > 500, "{compared}");
    // |R| is O(1) here (a drawn foliation is far from balanced).
    assert!(worst < 2e-3, "largest difference {worst}");
}

#[test]
fn mercurycg_stat_files_are_read_as_the_documented_layout() {
    // Write the synthetic fields as MercuryCG would: contact stress split
    // into normal and tangential parts, a kinetic stress from a density and
    // momentum, the velocity as MomentumY / Density.
    let t = table(MU, 0.0, 0.0, 5);
    let rows: Vec<[f64; 24]> = t
        .rows
        .iter()
        .map(|(_, v)| {
            let (r, z, omega) = (v[0], v[1], v[2]);
            let rho = 1.5 + 0.1 * z;
            let vel = [0.01 * z, omega * r, -0.02 * r];
            let m = vel.map(|u| rho * u);
            // Kinetic stress T_ab = 1e-3 delta_ab; flux = T + rho v v.
            let axes = [[0, 0], [0, 1], [0, 2], [1, 1], [1, 2], [2, 2]];
            let flux = axes.map(|[a, b]| if a == b { 1e-3 } else { 0.0 } + rho * vel[a] * vel[b]);
            // s_rr, s_pp, s_zz, s_rz, s_rp, s_zp -> XX XY XZ YY YZ ZZ.
            let s = [v[3], v[7], v[6], v[4], v[8], v[5]];
            let kinetic = axes.map(|[a, b]| if a == b { 1e-3 } else { 0.0 });
            let contact: Vec<f64> = (0..6).map(|k| s[k] - kinetic[k]).collect();
            let mut row = [0.0; 24];
            row[0] = r;
            row[1] = z;
            row[2] = rho;
            row[3..6].copy_from_slice(&m);
            row[6..12].copy_from_slice(&flux);
            for k in 0..6 {
                row[12 + k] = 0.8 * contact[k];
                row[18 + k] = 0.2 * contact[k];
            }
            row
        })
        .collect();
    let text = shearfree::model::stat::write_stat(&rows, 0.05);
    let (names, back) = shearfree::model::stat::parse_stat(&text, "cell.stat", G).unwrap();
    assert_eq!(
        names,
        ["r", "z", "v_phi", "s_rr", "s_pp", "s_zz", "s_rz", "s_rp", "s_zp"]
    );
    assert_eq!(back.len(), t.rows.len());
    for ((_, a), (line, b)) in t.rows.iter().zip(&back) {
        assert!(*line >= 4);
        assert!((b[2] - a[2] * a[0]).abs() < 1e-12, "v_phi = omega r");
        for k in 0..6 {
            assert!(
                (a[3 + k] - b[3 + k]).abs() < 1e-12,
                "{k}: {} {}",
                a[3 + k],
                b[3 + k]
            );
        }
    }
    // Several time intervals, and a row of the wrong width, are refused with the line.
    let two = format!("{text}1 2\n");
    let e = shearfree::model::stat::parse_stat(&two, "cell.stat", G)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cell.stat:") && e.contains("time interval"),
        "{e}"
    );
    let short: String = text.lines().take(4).collect::<Vec<_>>().join("\n") + "\n1 2 3\n";
    let e = shearfree::model::stat::parse_stat(&short, "cell.stat", G)
        .unwrap_err()
        .to_string();
    assert!(e.contains("cell.stat:5") && e.contains("3 fields"), "{e}");
    let e = shearfree::model::stat::parse_stat("Density\nw 1\n0 1\n1 0 1 2\n", "a.stat", G)
        .unwrap_err()
        .to_string();
    assert!(e.contains("MomentumX"), "{e}");
}

#[test]
fn bad_files_are_errors_that_name_the_problem() {
    let t = table(MU, 0.0, 0.01, 6);
    let cols = stress_columns(G);
    // A missing stress column.
    let mut missing = t.clone();
    missing.names[5] = "sigma_zz".into();
    let e = read_fields(&missing, "f.csv", G, None, cols, StressSign::Compression)
        .unwrap_err()
        .to_string();
    assert!(e.contains("s_zz") && e.contains("stress columns"), "{e}");
    // Tension-positive stress read as compression.
    let e = read_fields(&t, "f.csv", G, None, cols, StressSign::Tension).unwrap_err();
    assert_eq!(e.quantity(), Some("stress sign"));
    assert!(e.to_string().contains("compression"), "{e}");
    // A NaN row names its line.
    let mut nan = t.clone();
    nan.rows[17].1[4] = f64::NAN;
    let line = nan.rows[17].0;
    let e = read_fields(&nan, "f.csv", G, None, cols, StressSign::Compression)
        .unwrap_err()
        .to_string();
    assert!(e.contains(&line.to_string()) && e.contains("NaN"), "{e}");
}

#[test]
fn the_law_template_fitted_to_the_bins_recovers_the_law() {
    use shearfree::model::parametric::FreeParameter;
    use shearfree::studies::law_fit::fit_law;
    let r = run(&table(MU, 0.0, 0.01, 7));
    let x: Vec<f64> = r.bins.iter().map(|b| b.theta).collect();
    let y: Vec<f64> = r.bins.iter().map(|b| b.mu).collect();
    let s: Vec<f64> = r.bins.iter().map(|b| b.mu_std).collect();
    let free = [FreeParameter::new("mu0", 0.3), FreeParameter::new("q", 1.0)];
    let f = fit_law(
        "mu0*(1 - q*theta^2/2)",
        &free,
        &Default::default(),
        &x,
        &y,
        &s,
    )
    .unwrap();
    assert!(f.converged, "{f:?}");
    // mu = 0.4 (1 - 0.75 theta^2): mu0 = 0.4, q = 1.5.
    for (p, truth) in f.parameters.iter().zip([0.4, 1.5]) {
        assert!(
            p.std > 0.0 && (p.value - truth).abs() < 3.5 * p.std,
            "{p:?}"
        );
    }
    assert!(f.parameters[1].std < 0.1);
    assert!(f.chi2_per_dof < 3.0, "{f:?}");
    // A template that cannot bend misses the bins by far more than their errors.
    let flat = fit_law(
        "m + 0*theta",
        &[FreeParameter::new("m", 0.3)],
        &Default::default(),
        &x,
        &y,
        &s,
    )
    .unwrap();
    assert!(flat.chi2_per_dof > 20.0, "{flat:?}");
    // Bad templates are errors.
    assert!(fit_law(
        "mu0*(1 - theta",
        &free[..1],
        &Default::default(),
        &x,
        &y,
        &s
    )
    .is_err());
    let e = fit_law("mu0 + 0*theta", &free, &Default::default(), &x, &y, &s).unwrap_err();
    assert!(e.to_string().contains("does not use"), "{e}");
}

/// Issue 41, item 4: theta from a noisy omega fit flattens the binned law
/// (q was 4 standard errors low at 2 % noise, mostly from an ill-conditioned
/// spline basis). At 4 % noise, over noise draws, the fitted q corrected
/// for theta's errors is within its standard error of the truth on
/// average, and nearer to it than the fit that ignores them.
#[test]
fn the_law_fitted_from_noisy_theta_is_not_biased() {
    use shearfree::model::parametric::FreeParameter;
    use shearfree::studies::law_fit::fit_mu_law;
    let free = [FreeParameter::new("mu0", 0.3), FreeParameter::new("q", 1.0)];
    let (mut naive, mut corrected, mut std) = (vec![], vec![], vec![]);
    for seed in 1..=8 {
        let r = run(&table(MU, 0.0, 0.04, seed));
        let f = fit_mu_law(
            &r,
            "mu0*(1 - q*theta^2/2)",
            &free,
            &Default::default(),
            r.bins.len(),
        )
        .unwrap();
        assert!(f.naive.converged, "{f:?}");
        naive.push(f.naive.parameters[1].value);
        corrected.push(f.corrected[1]);
        std.push(f.naive.parameters[1].std);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (bias, raw) = (mean(&corrected) - 1.5, mean(&naive) - 1.5);
    assert!(bias.abs() < mean(&std), "bias {bias}, std {std:?}");
    assert!(bias.abs() < raw.abs(), "{corrected:?} against {naive:?}");
}

/// Issue 41, item 4: exact fields are not "inconsistent" for their
/// interpolation error. The test says how exact they are, and the law
/// averaged over each bin's thetas is recovered without the binning's bias.
#[test]
fn exact_fields_are_exact_not_inconsistent() {
    use shearfree::model::parametric::FreeParameter;
    use shearfree::studies::law_fit::fit_mu_law;
    let r = run(&table(MU, 0.0, 0.0, 1));
    let t = r.theta_alone;
    assert!(t.consistent, "{t:?}");
    assert!(t.exact_to.is_some_and(|e| e > 0.0 && e < 1e-6), "{t:?}");
    let free = [FreeParameter::new("mu0", 0.3), FreeParameter::new("q", 1.0)];
    let f = fit_mu_law(&r, "mu0*(1 - q*theta^2/2)", &free, &Default::default(), 10).unwrap();
    let q = &f.naive.parameters[1];
    assert!((q.value - 1.5).abs() < 1e-5, "{q:?}");
    assert!((q.value - 1.5).abs() < 3.0 * q.std, "{q:?}");
    assert!(f.naive.chi2_per_dof < 2.0, "{:?}", f.naive);
    // Noisy data are judged against their noise, not the floor.
    assert!(run(&table(MU, 0.0, 0.01, 3)).theta_alone.exact_to.is_none());
}

/// Issue 43, law fits with a theta range: only the nodes in the range are
/// binned (every bin's theta inside it, fewer nodes than the whole), and a
/// template fitted to them recovers the law there; a range with no node is
/// an error that names the range.
#[test]
fn a_theta_range_bins_only_its_nodes() {
    use shearfree::model::parametric::FreeParameter;
    use shearfree::studies::law_fit::fit_mu_law;
    let t = table(MU, 0.0, 0.01, 5);
    let f = read_fields(&t, "t", G, None, stress_columns(G), StressSign::Compression).unwrap();
    let all = measure(&f, &MeasureOptions::default()).unwrap();
    let opt = MeasureOptions {
        theta_range: Some([-0.35, 0.05]),
        ..MeasureOptions::default()
    };
    let r = measure(&f, &opt).unwrap();
    let counted: usize = r.bins.iter().map(|b| b.count).sum();
    let total: usize = all.bins.iter().map(|b| b.count).sum();
    assert!(counted > 200 && counted < total, "{counted} of {total}");
    for b in &r.bins {
        assert!(
            b.theta_range[0] >= -0.35 && b.theta_range[1] <= 0.05,
            "{b:?}"
        );
    }
    let free = [FreeParameter::new("mu0", 0.3), FreeParameter::new("q", 1.0)];
    let fit = fit_mu_law(&r, "mu0*(1 - q*theta^2/2)", &free, &Default::default(), 10).unwrap();
    let q = fit.corrected[1];
    assert!(
        (q - 1.5).abs() < 3.0 * fit.naive.parameters[1].std,
        "{fit:?}"
    );
    let none = MeasureOptions {
        theta_range: Some([3.0, 4.0]),
        ..MeasureOptions::default()
    };
    let e = measure(&f, &none).unwrap_err().to_string();
    assert!(e.contains("theta in [3, 4]"), "{e}");
}

/// Issue 43, two zones: where omega falls and rises again, the second
/// zone's sheets are at |theta| > pi/2 in the oriented frame. Binned with
/// the first they make no theta-alone test: flagged and not consistent;
/// a theta range that keeps one zone is tested as usual.
#[test]
fn bins_that_mix_two_zones_are_not_consistent() {
    let t = synthetic(
        G,
        "0.5*erfc((r - 0.8)/0.1) + 0.5*erfc((1.25 - r)/0.1)",
        MU,
        "1.1",
        0.0,
        0.7,
        ([0.5, 1.5], 81, [0.0, 0.6], 41),
        0.01,
        0.01,
        3,
    )
    .unwrap();
    let f = read_fields(&t, "t", G, None, stress_columns(G), StressSign::Compression).unwrap();
    let r = measure(&f, &MeasureOptions::default()).unwrap();
    let a = r.theta_alone;
    assert!(a.mixed_zones && !a.consistent, "{a:?}");
    assert!(a.beyond_vertical > 100, "{a:?}");
    let one = MeasureOptions {
        theta_range: Some([-1.2, 1.2]),
        ..MeasureOptions::default()
    };
    let a = measure(&f, &one).unwrap().theta_alone;
    assert!(!a.mixed_zones && a.beyond_vertical == 0, "{a:?}");
}

/// The table of `table(MU, 0, 0, seed)` with kernel-correlated noise of std
/// `sigma` on each stress component (white noise convolved with a Lucy
/// stencil of radius `radius` nodes) and the `s_*_std` columns; returns it
/// with the stencil's nodes per independent value, (sum K)^2 / sum K^2.
fn correlated_table(sigma: f64, radius: i64, seed: u64) -> (Table, f64) {
    let mut t = table(MU, 0.0, 0.0, seed);
    let (nh, nz) = (81usize, 41usize);
    let mut stencil = Vec::new();
    for di in -radius..=radius {
        for dj in -radius..=radius {
            let u = ((di * di + dj * dj) as f64).sqrt() / (radius as f64 + 1.0);
            if u < 1.0 {
                stencil.push((di, dj, (1.0 + 3.0 * u) * (1.0 - u).powi(3)));
            }
        }
    }
    let norm = stencil.iter().map(|s| s.2 * s.2).sum::<f64>().sqrt();
    let c = stencil.iter().map(|s| s.2).sum::<f64>().powi(2) / norm.powi(2);
    let mut rng = crate::common::Rng(1000 + seed);
    let pad = radius as usize;
    let (wh, wz) = (nh + 2 * pad, nz + 2 * pad);
    let names = stress_columns(G);
    let col = |t: &Table, n: &str| t.names.iter().position(|x| x == n).unwrap();
    for name in names {
        let white: Vec<f64> = (0..wh * wz).map(|_| rng.normal()).collect();
        let k = col(&t, name);
        for (row, (_, values)) in t.rows.iter_mut().enumerate() {
            // synthetic writes h slowest, z fastest.
            let (i, j) = (row / nz + pad, row % nz + pad);
            let e: f64 = stencil
                .iter()
                .map(|(di, dj, w)| {
                    w * white[(i as i64 + di) as usize * wz + (j as i64 + dj) as usize]
                })
                .sum();
            values[k] += sigma * e / norm;
        }
    }
    for name in names {
        t.names.push(format!("{name}_std"));
    }
    for (_, values) in t.rows.iter_mut() {
        values.extend([sigma; 6]);
    }
    (t, c)
}

/// Issue 43: per-node errors correlated by a kernel. Read from the
/// `_std` columns and counted with the kernel's nodes per independent
/// value, the theta-alone test stays consistent and the bins' mu cover the
/// law; counted as independent, the same data fail the test.
#[test]
fn kernel_correlated_errors_are_counted_as_fewer_independent_nodes() {
    let (mut inside, mut bins, mut consistent, mut flagged_as_independent) = (0, 0, 0, 0);
    let draws = 4;
    for seed in 0..draws {
        let (t, c) = correlated_table(0.007, 3, seed);
        let f = read_fields(&t, "t", G, None, stress_columns(G), StressSign::Compression).unwrap();
        assert!(f.stress_std.is_some());
        let opt = MeasureOptions {
            correlated_nodes: c,
            ..MeasureOptions::default()
        };
        let r = measure(&f, &opt).unwrap();
        assert!(
            r.stress_errors_given && r.correlated_nodes > 10.0,
            "{}",
            r.correlated_nodes
        );
        consistent += usize::from(r.theta_alone.consistent);
        for b in &r.bins {
            bins += 1;
            inside += usize::from((b.mu - law(b.theta)).abs() <= 2.0 * b.mu_std);
        }
        let naive = measure(&f, &MeasureOptions::default()).unwrap();
        flagged_as_independent += usize::from(!naive.theta_alone.consistent);
    }
    let coverage = inside as f64 / bins as f64;
    // Measured: 98.3 % over 6 draws (60 bins); the bins' errors err on the
    // side of caution (the theta part is taken as fully correlated).
    assert!(coverage >= 0.9, "2-sigma coverage of mu {coverage}");
    assert!(
        consistent >= draws as usize - 1,
        "consistent in {consistent} of {draws}"
    );
    assert!(
        flagged_as_independent >= draws as usize / 2,
        "{flagged_as_independent}"
    );
}

#[test]
fn per_node_errors_come_all_six_or_none_and_positive() {
    let (mut t, _) = correlated_table(0.007, 1, 9);
    let last = t.names.len() - 1;
    let mut partial = t.clone();
    partial.names[last] = "something_else".into();
    let e = read_fields(
        &partial,
        "t",
        G,
        None,
        stress_columns(G),
        StressSign::Compression,
    )
    .unwrap_err();
    assert!(e.to_string().contains("all six"), "{e}");
    t.rows[5].1[last] = 0.0;
    let e = read_fields(&t, "t", G, None, stress_columns(G), StressSign::Compression).unwrap_err();
    assert!(e.to_string().contains("not a positive number"), "{e}");
}

#[test]
fn fewer_independent_values_than_one_degree_of_freedom_is_not_consistent() {
    // Twice as many correlated nodes as degrees of freedom: half an
    // independent value, whose chi-square z-score alone would pass.
    let f = read_fields(
        &table(MU, 0.0, 0.01, 2),
        "t",
        G,
        None,
        stress_columns(G),
        StressSign::Compression,
    )
    .unwrap();
    let plain = measure(&f, &MeasureOptions::default()).unwrap();
    let dof = plain.theta_alone.dof as f64;
    let r = measure(
        &f,
        &MeasureOptions {
            correlated_nodes: 2.0 * dof,
            ..MeasureOptions::default()
        },
    )
    .unwrap();
    let t = r.theta_alone;
    assert!(
        t.mu_chi2_z.abs() <= 3.0 && t.nu_chi2_z.abs() <= 3.0,
        "{t:?}"
    );
    assert!(!t.consistent, "{t:?}");
}

/// `--data-model erfc`: Fenistein's per-height fit gives the sheets down
/// to the bottom row, where the spline's edge band leaves none, and the
/// bins' mu and nu are the law's within their errors (the zone is an erfc
/// profile with polynomial Rc(z) and W(z), which the model holds exactly).
#[test]
fn the_erfc_model_reaches_the_bottom_and_recovers_the_law() {
    use shearfree::studies::measure::SheetModel;
    let t = synthetic(
        G,
        OMEGA,
        MU,
        "1.1",
        0.0,
        0.7,
        ([0.2, 1.8], 129, [0.0, 0.6], 41),
        0.01,
        0.01,
        4,
    )
    .unwrap();
    let f = read_fields(
        &t,
        "synthetic",
        G,
        None,
        stress_columns(G),
        StressSign::Compression,
    )
    .unwrap();
    let erfc = MeasureOptions {
        sheets: SheetModel::Erfc,
        ..MeasureOptions::default()
    };
    let r = measure(&f, &erfc).unwrap();
    let spline = measure(&f, &MeasureOptions::default()).unwrap();
    assert_eq!(r.sheets, SheetModel::Erfc);
    assert!(r.erfc.is_some() && spline.erfc.is_none());
    let bottom = |r: &MeasureReport| {
        r.points
            .iter()
            .filter(|p| p.coords[1] < 0.05 && p.outcome.values().is_some())
            .count()
    };
    assert_eq!(bottom(&spline), 0);
    assert!(bottom(&r) > 100, "{}", bottom(&r));
    // The tails, where the profile is flat within its noise, are masked.
    assert!(r.defined < r.points.len(), "{}", r.defined);
    let mut pulls = Vec::new();
    for b in &r.bins {
        pulls.push((b.mu - law(b.theta)) / b.mu_std);
        pulls.push((b.nu - NU) / b.nu_std);
    }
    let rms = (pulls.iter().map(|p| p * p).sum::<f64>() / pulls.len() as f64).sqrt();
    assert!(pulls.iter().all(|p| p.abs() < 3.5), "{pulls:?}");
    assert!((0.5..1.6).contains(&rms), "rms pull {rms} ({pulls:?})");
    // On the narrower grid the data cut the inner plateau at the top
    // (|u| = 0.86 at z = 0.6): those heights are masked, not trusted.
    let cut = read_fields(
        &table(MU, 0.0, 0.01, 4),
        "synthetic",
        G,
        None,
        stress_columns(G),
        StressSign::Compression,
    )
    .unwrap();
    let r = measure(&cut, &erfc).unwrap();
    let top = r.points.iter().filter(|p| p.coords[1] > 0.55);
    assert!(
        top.clone().all(|p| p.outcome.values().is_none()),
        "the cut heights are masked"
    );
    assert!(r
        .points
        .iter()
        .any(|p| p.coords[1] < 0.05 && p.outcome.values().is_some()));
}
