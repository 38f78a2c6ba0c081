//! The zones of laws (`studies::balanced_zone`): sheets that a law
//! balances exactly, made from its forward solution, and the balance's
//! errors on them, where the law's parameter is the truth whatever the
//! points.

use shearfree::model::points::parse_grid;
use shearfree::numerics::pspline::PSplineOptions;
use shearfree::studies::balanced_zone::{law_zone_named, BalancedZone};
use shearfree::studies::calibration::calibrate_law_balance;
use std::sync::OnceLock;

/// The split-bottom cell's zone, traced once for all the tests.
fn cell() -> &'static BalancedZone {
    static ZONE: OnceLock<BalancedZone> = OnceLock::new();
    ZONE.get_or_init(|| law_zone_named("law-cell").unwrap().build().unwrap())
}

/// The level sets of omega are the forward solution's sheets: the angle
/// of omega's level set (by central differences, tan(theta) = -omega_z /
/// omega_h) is the solution's theta to 1e-4 rad, twenty times below the
/// smallest noise-driven error of theta the calibrations see (median 2e-3
/// at 0.5 % noise, docs/data.md); the interpolation between traced sheets
/// leaves about 1e-5 where they converge near the slit.
#[test]
fn the_level_sets_of_a_law_zone_are_the_laws_sheets() {
    let zone = cell();
    let (mut worst, mut n) = (0.0f64, 0);
    for j in 0..15 {
        for i in 0..40 {
            let h = 0.5 + 0.6 * i as f64 / 39.0;
            let z = 0.05 + 0.38 * j as f64 / 14.0;
            let omega = zone.omega(h, z).unwrap();
            if !(0.02..=0.98).contains(&omega) {
                continue;
            }
            let e = 1e-5;
            let d = |dh: f64, dz: f64| zone.omega(h + dh, z + dz).unwrap();
            let level = (-(d(0.0, e) - d(0.0, -e)) / (d(e, 0.0) - d(-e, 0.0))).atan();
            let theta = zone.forward.jet(h, z).unwrap().re;
            worst = worst.max((level - theta).abs());
            n += 1;
        }
    }
    assert!(n > 100, "{n} zone points");
    assert!(worst < 1e-4, "worst |theta| difference {worst:e}");
}

/// Without noise the balance on the fitted sheets gives the law's q.
#[test]
fn the_balance_recovers_the_law_from_its_noise_free_sheets() {
    let mut zone = law_zone_named("law-cell").unwrap().build().unwrap();
    zone.spec.noise = 0.0;
    let points = parse_grid(zone.spec.points).unwrap().points();
    let d =
        calibrate_law_balance(&zone, &[1], &points, &[1.0], &PSplineOptions::default()).unwrap();
    let q = d[0].fitted[0];
    assert!((q - 0.5).abs() < 0.03, "q = {q}");
}

/// Over noise draws on the cell's zone, two standard errors cover the
/// law's q and the errors are not smaller than the spread.
#[test]
fn balance_errors_cover_the_law_on_its_own_sheets() {
    let zone = cell();
    let points = parse_grid(zone.spec.points).unwrap().points();
    let seeds: Vec<u64> = (2000..2016).collect();
    let d =
        calibrate_law_balance(zone, &seeds, &points, &[1.0], &PSplineOptions::default()).unwrap();
    crate::common::assert_balance_errors_cover(&d);
    assert!(d.iter().all(|b| b.truth[0] == 0.5));
}

/// On the planar zone (scattered samples, the basis at its cap of 625
/// coefficients) q depends on the basis that represents the sheets: the
/// refits on one and two segments fewer move it by a sizeable fraction of
/// its error, and that spread is part of the reported error.
#[test]
fn the_balance_error_includes_the_sheets_resolution() {
    use shearfree::model::foliation::FoliationSpec;
    use shearfree::model::parametric::{FoliationInput, FreeParameter};
    use shearfree::model::sampled::{SampledField, SampledFoliation};
    let zone = law_zone_named("law-planar").unwrap().build().unwrap();
    let field = SampledField::fit_samples(&zone.samples(2000), &PSplineOptions::default()).unwrap();
    let coarser = field.refit_coarser(1).unwrap().unwrap();
    let [m, n] = field.spline().segments();
    assert_eq!(coarser.spline().segments(), [m - 1, n - 1]);
    let sheets = FoliationSpec::Data(Box::new(SampledFoliation::new(field)));
    let points = parse_grid(zone.spec.points).unwrap().points();
    let free = [FreeParameter::new("q", 1.0)];
    let sc = shearfree::studies::calibration::law_scene(
        zone.spec.geometry,
        zone.spec.height,
        FoliationInput::Given(sheets),
        zone.spec.mu,
        &free,
        &points,
    )
    .unwrap();
    let opts = shearfree::studies::balance::BalanceOptions {
        noise_draws: 0,
        ..Default::default()
    };
    let r = shearfree::studies::balance::balance_scene(&sc, &points, &opts).unwrap();
    let d = r.data.as_ref().unwrap();
    let refits = d.resolution_refits.as_ref().unwrap();
    assert_eq!(refits.fewer, [1, 2]);
    let res = d.resolution[0].unwrap();
    let std = r.parameters[0].std.unwrap();
    assert!(res > 0.1 && res <= std, "resolution {res}, std {std}");
    // The same errors without the resolution part: the total is theirs
    // plus the resolution's variance.
    let at = [r.parameters[0].value_at_stop];
    let defined =
        shearfree::studies::balance::defined_points(&sc, &at, &points, opts.scale).unwrap();
    let (fol, flip) = sc.sampled().unwrap();
    let ds = shearfree::studies::balance::data::DataScene {
        geometry: sc.geometry,
        foliation: fol,
        flip,
        stress: &sc.stress,
        body: sc.body,
    };
    let mut bare = r.clone();
    bare.use_data_errors(&ds, &defined, &opts, None, None)
        .unwrap();
    let (with, without) = (
        d.std[0].unwrap(),
        bare.data.as_ref().unwrap().std[0].unwrap(),
    );
    assert!(
        (with * with - without * without - res * res).abs() <= 1e-9 * with * with,
        "{with} against {without} and {res}"
    );
    // The parts add up: noise, smoothing bias and resolution.
    let n = d.noise[0].unwrap();
    let b = d.bias[0].unwrap();
    assert!(
        (with * with - n * n - b * b - res * res).abs() <= 1e-9 * with * with,
        "{with}: noise {n}, bias {b}, resolution {res}"
    );
    // The smoothing bias part is the same with or without it.
    let (b1, b0) = (
        d.bias[0].unwrap(),
        bare.data.as_ref().unwrap().bias[0].unwrap(),
    );
    assert!((b1 - b0).abs() <= 1e-6 * with, "bias {b1} against {b0}");
}
