//! Issue 41, item 5: the error bars of foliations from data are calibrated
//! on known zones: over noise draws, 2-sigma covers the truth at 90-98.5 %
//! of the zone's values for theta, kappa1, kappa3 and each residual
//! component separately (measured over 12 draws: 96-98.2 %; the bars are a
//! little conservative where the zone is smooth, since an estimate of the
//! bias cannot be below 0), and no reported point (tails and edges
//! included) is beyond 5 standard deviations. The zones: the millimetre split-bottom zone
//! (axisymmetric grid), a planar zone whose centre goes as z^1.5 on a grid
//! and scattered, and a zone 2 to 4 grid spacings wide. The release table
//! with more draws is `cargo run --release --example calibrate`.

use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use shearfree::numerics::pspline::PSplineOptions;
use shearfree::studies::calibration::{calibrate, zone_named, QUANTITIES};

fn law(name: &str) -> Constitutive {
    let zone = zone_named(name).unwrap();
    Constitutive::from_formulas(
        zone.geometry,
        LawFormulas {
            mu: "0.4*(1 - 0.75*theta^2)",
            nu: "1 + 0.1*theta",
            pressure: "hydrostatic",
        },
        zone.height,
        BodyForce {
            rho_g: 1.0,
            incline: 0.0,
        },
        &Default::default(),
    )
    .unwrap()
}

/// The zone's calibration over `draws` noise draws on a `lattice` x
/// `lattice` set of points, asserted against the targets.
fn assert_calibrated(name: &str, draws: u64, lattice: usize) {
    let zone = zone_named(name).unwrap();
    let seeds: Vec<u64> = (1000..1000 + draws).collect();
    let c = calibrate(
        zone,
        &seeds,
        lattice,
        &law(name),
        &PSplineOptions::default(),
    )
    .unwrap();
    for (q, (all, inside)) in QUANTITIES.iter().zip(&c.coverage).take(6) {
        assert!(
            inside.values > 100,
            "{name} {q}: {} zone values",
            inside.values
        );
        assert!(
            (0.90..=0.985).contains(&inside.within2),
            "{name} {q}: 2-sigma coverage {} over {} zone values",
            inside.within2,
            inside.values
        );
        assert!(
            all.worst <= 5.0,
            "{name} {q}: a reported value {} standard deviations off",
            all.worst
        );
    }
}

#[test]
fn the_millimetre_zone_on_a_grid() {
    assert_calibrated("mm", 16, 30);
}

#[test]
fn a_zone_bending_as_z_to_the_1_5_on_a_grid() {
    assert_calibrated("tanh-grid", 10, 30);
}

#[test]
fn a_zone_two_to_four_grid_spacings_wide() {
    assert_calibrated("narrow", 6, 30);
}

#[test]
fn a_zone_bending_as_z_to_the_1_5_at_scattered_points() {
    assert_calibrated("tanh-scattered", 3, 30);
}

/// Issue 41, item 1: q fitted on sheets from data has the data's error
/// (the spline's covariance pushed through the balance, with the
/// correlation between neighbouring points): on the millimetre zone at the
/// issue's points the residual scatter gave errors a third of the spread
/// over noise draws; now the reported errors are at least the spread, and
/// 2 sigma covers q fitted on the exact sheets at the same points.
#[test]
fn balance_errors_on_sheets_from_data_cover_the_spread() {
    use shearfree::model::parametric::FreeParameter;
    use shearfree::studies::calibration::calibrate_balance;
    let zone = zone_named("mm").unwrap();
    // The rows z = 6 and 30 lie in the masked band along the
    // data's edge (the smoothing's window, 6.9 mm here): the rows between.
    // On other point sets 2 sigma covers less (docs/theory.md, the table of
    // the balance's calibration).
    let grid = shearfree::model::points::parse_grid("72:90:10,8:28:6").unwrap();
    let seeds: Vec<u64> = (2000..2024).collect();
    let d = calibrate_balance(
        zone,
        &seeds,
        &grid.points(),
        "0.4*(1 - q*theta^2/2)",
        &[FreeParameter::new("q", 1.0)],
        &PSplineOptions::default(),
    )
    .unwrap();
    crate::common::assert_balance_errors_cover(&d);
}

/// Issue 41, item 3: the goodness of fit of a residual with error bars from
/// data. On sheets that the law balances exactly (planar horizontal-ish
/// sheets, mu = tan(beta) on an incline) the p-value is roughly uniform
/// over noise draws: few draws below 0.01, chi2/dof near 1; with a law
/// that does not balance the millimetre zone it is far below 0.01.
#[test]
fn the_goodness_of_fit_is_uniform_when_the_law_balances_and_small_when_not() {
    use shearfree::kernel::goodness::residual_goodness;
    use shearfree::kernel::residual::run_residual;
    use shearfree::model::foliation::Oriented;
    use shearfree::model::geometry::Geometry;
    use shearfree::model::sampled::{SampledField, SampledFoliation};
    use shearfree::model::table::GridSamples;
    use shearfree::numerics::rng::SplitMix64;
    let beta: f64 = 0.3;
    let incline = Constitutive::from_formulas(
        Geometry::Planar,
        LawFormulas {
            mu: "tan(0.3)",
            nu: "1",
            pressure: "hydrostatic",
        },
        0.6,
        BodyForce {
            rho_g: 1.0,
            incline: beta,
        },
        &Default::default(),
    )
    .unwrap();
    let h: Vec<f64> = (0..51).map(|i| -0.5 + 0.02 * i as f64).collect();
    let z: Vec<f64> = (0..31).map(|j| 0.02 * j as f64).collect();
    // Points over the trusted region (the edge band is a fifth of the
    // data along h, where the field is linear, and along z).
    let mut points = Vec::new();
    for i in 0..9 {
        for j in 0..9 {
            points.push([-0.28 + 0.07 * i as f64, 0.13 + 0.0425 * j as f64]);
        }
    }
    let (mut low, mut mean) = (0, 0.0);
    let draws = 12;
    for seed in 0..draws {
        let mut rng = SplitMix64(700 + seed);
        let mut omega = Vec::new();
        for &a in &h {
            for &b in &z {
                omega.push(
                    0.5 * (1.0 + ((b - 0.3) / 0.15f64).tanh()) + 0.01 * a + 0.005 * rng.normal(),
                );
            }
        }
        let s = GridSamples {
            geometry: Geometry::Planar,
            h: h.clone(),
            z: z.clone(),
            omega,
            source: "omega".into(),
        };
        let fol = SampledFoliation::new(SampledField::fit(&s, &PSplineOptions::default()).unwrap());
        let (oriented, _) = Oriented::auto(fol, &points);
        let rep = run_residual(Geometry::Planar, &oriented, &incline, &points);
        let g = residual_goodness(&oriented.inner, oriented.flip, &incline, incline.body, &rep)
            .unwrap();
        assert!(g.values > 30 && g.effective_values > 5.0, "{g:?}");
        low += usize::from(g.p_value < 0.01);
        mean += g.chi2_per_dof / draws as f64;
    }
    assert!(low <= 1, "{low} of {draws} draws below p = 0.01");
    assert!((0.6..1.6).contains(&mean), "mean chi2/dof {mean}");
    // The millimetre zone with a law that does not balance it.
    let zone = zone_named("mm").unwrap();
    let fol = SampledFoliation::new(
        SampledField::fit_samples(&zone.samples(3000), &PSplineOptions::default()).unwrap(),
    );
    // The rows z = 6 and 30 lie in the masked band along the
    // data's edge (the smoothing's window, 6.9 mm here): the rows between.
    // On other point sets 2 sigma covers less (docs/theory.md, the table of
    // the balance's calibration).
    let grid = shearfree::model::points::parse_grid("72:90:10,8:28:6").unwrap();
    let (oriented, _) = Oriented::auto(fol, &grid.points());
    let wrong = law("mm");
    let rep = run_residual(zone.geometry, &oriented, &wrong, &grid.points());
    let g = residual_goodness(&oriented.inner, oriented.flip, &wrong, wrong.body, &rep).unwrap();
    assert!(!g.consistent && g.p_value < 1e-6, "{g:?}");
}
