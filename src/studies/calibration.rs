//! Calibration of the error bars of foliations from data: synthetic zones
//! with known truth, sampled with Gaussian noise, fitted, and every point
//! the fit reports as defined compared with the exact frame and residual.
//! A pull is (estimate - truth) / reported standard deviation; calibrated
//! bars have about 95 % of the pulls within 2 and none far beyond.
//!
//! The zones are the cases where bars have failed: a millimetre zone with
//! Fenistein's Rc(z) (`mm`), a planar zone whose centre goes as z^1.5 near
//! the bottom (the shape of `eq:wide`) scattered and on a grid, a zone two
//! to four grid spacings wide, and the resolved erfc and bending tanh zones.
//! `cargo run --release --example calibrate` prints the table of
//! docs/data.md ("Calibration"); the tests assert it on fewer draws.

use crate::ad::special::{erfc, powf};
use crate::ad::DualF64;
use crate::kernel::frame::ShearFreeFrame;
use crate::kernel::residual::residual_with;
use crate::kernel::uncertainty::{frame_std, residual_std};
use crate::model::constitutive::Constitutive;
use crate::model::field::ScalarField;
use crate::model::foliation::LevelSet;
use crate::model::geometry::Geometry;
use crate::model::sampled::{SampledField, SampledFoliation};
use crate::model::table::Samples;
use crate::numerics::pspline::PSplineOptions;

/// A synthetic zone: omega = 1/2 erfc(u) or 1/2 (1 - tanh(u)) with
/// u = (h - centre(z)) / width(z), centre = c0 + c1 (z / s_c)^c2 and
/// width = w0 + w1 (z / s_w)^w2, sampled on a grid or at uniform random
/// points of a rectangle with Gaussian noise.
#[derive(Clone, Copy, Debug)]
pub struct Zone {
    /// Its name in tables.
    pub name: &'static str,
    /// The scene.
    pub geometry: Geometry,
    /// (c0, c1, c2) of the centre.
    pub centre: [f64; 3],
    /// (w0, w1, w2) of the width.
    pub width: [f64; 3],
    /// The lengths (s_c, s_w) that z is divided by in the power laws.
    pub scale: [f64; 2],
    /// erfc profile (else tanh).
    pub erfc: bool,
    /// The rectangle, h0..h1.
    pub h: [f64; 2],
    /// The rectangle, z0..z1.
    pub z: [f64; 2],
    /// Grid step, or `None` for scattered points.
    pub step: Option<f64>,
    /// Number of scattered points.
    pub scattered: usize,
    /// Noise standard deviation (omega's range is 1).
    pub noise: f64,
    /// Filling height of the law the residual is taken with.
    pub height: f64,
}

impl ScalarField for Zone {
    fn value<D: DualF64>(&self, h: D, z: D) -> D {
        let c = powf(z / self.scale[0], self.centre[2]) * self.centre[1] + self.centre[0];
        let w = powf(z / self.scale[1], self.width[2]) * self.width[1] + self.width[0];
        let u = (h - c) / w;
        if self.erfc {
            erfc(u) * 0.5
        } else {
            (-u.tanh() + 1.0) * 0.5
        }
    }
}

/// A zone on a grid of step `step`, or at `scattered` points when `step` is
/// `None`.
#[allow(clippy::too_many_arguments)] // a table row
const fn zone(
    name: &'static str,
    geometry: Geometry,
    centre: [f64; 3],
    width: [f64; 3],
    scale: [f64; 2],
    erfc: bool,
    box_: ([f64; 2], [f64; 2]),
    step: Option<f64>,
    scattered: usize,
    noise: f64,
) -> Zone {
    Zone {
        name,
        geometry,
        centre,
        width,
        scale,
        erfc,
        h: box_.0,
        z: box_.1,
        step,
        scattered,
        noise,
        height: box_.1[1],
    }
}

const UNIT: ([f64; 2], [f64; 2]) = ([0.6, 1.2], [0.0, 0.6]);
const PLANAR: ([f64; 2], [f64; 2]) = ([-0.4, 0.6], [0.0, 0.6]);

/// The calibration zones.
pub const ZONES: [Zone; 6] = [
    // Rs = 85 mm, H = 35 mm, Fenistein's Rc(z) = Rs (1 - (z/Rs)^2.5),
    // W = 2 + 6 (z/H)^0.7 mm, 1 mm grid, 2 % noise.
    zone(
        "mm",
        Geometry::Axisymmetric,
        [85.0, -85.0, 2.5],
        [2.0, 6.0, 0.7],
        [85.0, 35.0],
        true,
        ([55.0, 105.0], [0.0, 35.0]),
        Some(1.0),
        0,
        0.02,
    ),
    zone(
        "tanh-scattered",
        Geometry::Planar,
        [0.0, 0.2, 1.5],
        [0.06, 0.1, 1.0],
        [1.0; 2],
        false,
        PLANAR,
        None,
        2500,
        0.005,
    ),
    zone(
        "tanh-grid",
        Geometry::Planar,
        [0.0, 0.2, 1.5],
        [0.06, 0.1, 1.0],
        [1.0; 2],
        false,
        PLANAR,
        Some(0.01),
        0,
        0.005,
    ),
    zone(
        "narrow",
        Geometry::Axisymmetric,
        [1.0, -1.0, 2.5],
        [0.02, 0.033, 1.0],
        [1.0; 2],
        true,
        UNIT,
        Some(0.01),
        0,
        0.005,
    ),
    zone(
        "tanh-bend",
        Geometry::Planar,
        [0.0, 0.5, 2.0],
        [0.06, 0.1, 1.0],
        [1.0; 2],
        false,
        PLANAR,
        Some(0.01),
        0,
        0.005,
    ),
    zone(
        "erfc",
        Geometry::Axisymmetric,
        [1.0, -1.0, 2.5],
        [0.05, 0.05, 1.0],
        [1.0; 2],
        true,
        UNIT,
        Some(0.01),
        0,
        0.005,
    ),
];

/// The zone named `name`.
pub fn zone_named(name: &str) -> Option<&'static Zone> {
    ZONES.iter().find(|z| z.name == name)
}

impl Zone {
    /// One noise draw of the samples.
    pub fn samples(&self, seed: u64) -> Samples {
        let value = |h: f64, z: f64| self.value(h, z);
        crate::model::synthetic::draw_samples(
            &value,
            self.geometry,
            [self.h, self.z],
            self.step,
            self.scattered,
            self.noise,
            seed,
        )
    }

    /// An n x n lattice of cell centres over the rectangle.
    pub fn lattice(&self, n: usize) -> Vec<[f64; 2]> {
        let at = |a: [f64; 2], i: usize| a[0] + (a[1] - a[0]) * (i as f64 + 0.5) / n as f64;
        (0..n)
            .flat_map(|i| (0..n).map(move |j| [at(self.h, i), at(self.z, j)]))
            .collect()
    }
}

/// The quantities whose bars are calibrated.
pub const QUANTITIES: [&str; 7] = ["theta", "kappa1", "kappa3", "R1", "R2", "R3", "grad_omega"];

/// The pulls of one quantity over the reported points.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pulls {
    /// Every reported point.
    pub all: Vec<f64>,
    /// The points in the zone, 0.1 <= omega <= 0.9.
    pub zone: Vec<f64>,
}

/// Summary statistics of a set of pulls.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Coverage {
    /// Number of pulls.
    pub values: usize,
    /// Fraction with |pull| <= 1.
    pub within1: f64,
    /// Fraction with |pull| <= 2.
    pub within2: f64,
    /// Largest |pull|.
    pub worst: f64,
    /// Number with |pull| > 5.
    pub beyond5: usize,
}

impl Coverage {
    /// The statistics of `pulls`.
    pub fn of(pulls: &[f64]) -> Self {
        let n = pulls.len().max(1) as f64;
        let frac = |t: f64| pulls.iter().filter(|x| x.abs() <= t).count() as f64 / n;
        Coverage {
            values: pulls.len(),
            within1: frac(1.0),
            within2: frac(2.0),
            worst: pulls.iter().fold(0.0f64, |a, x| a.max(x.abs())),
            beyond5: pulls.iter().filter(|x| x.abs() > 5.0).count(),
        }
    }
}

fn wrap(d: f64) -> f64 {
    (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// The pulls of [`QUANTITIES`] of one fitted draw at `points`, the residual
/// with `law`.
pub fn draw_pulls(
    zone: &Zone,
    fol: &SampledFoliation,
    law: &Constitutive,
    points: &[[f64; 2]],
    pulls: &mut [Pulls; 7],
) {
    let g = zone.geometry;
    let exact = LevelSet(*zone);
    for p in points {
        let (Ok(a), Ok(sd), Ok(b)) = (
            ShearFreeFrame::at(g, fol, p[0], p[1]),
            frame_std(fol, p[0], p[1]),
            ShearFreeFrame::at(g, &exact, p[0], p[1]),
        ) else {
            continue;
        };
        let in_zone = (0.1..=0.9).contains(&zone.value(p[0], p[1]));
        let mut push = |q: usize, x: f64| {
            pulls[q].all.push(x);
            if in_zone {
                pulls[q].zone.push(x);
            }
        };
        push(0, wrap(a.theta - b.theta) / sd.theta);
        push(1, (a.kappa1 - b.kappa1) / sd.kappa1);
        push(2, (a.kappa3 - b.kappa3) / sd.kappa3);
        // |grad omega| against central differences of the exact field.
        let (_, gf, _) = fol.field.jet(p[0], p[1]);
        let d = 1e-5 * (zone.h[1] - zone.h[0]);
        let ge = (zone.value(p[0] + d, p[1]) - zone.value(p[0] - d, p[1]))
            .hypot(zone.value(p[0], p[1] + d) - zone.value(p[0], p[1] - d))
            / (2.0 * d);
        push(6, (gf[0].hypot(gf[1]) - ge) / sd.grad_omega);
        if let (Ok(ra), Ok(rb), Ok(rs)) = (
            residual_with(g, fol, law, law.body, p[0], p[1]),
            residual_with(g, &exact, law, law.body, p[0], p[1]),
            residual_std(fol, false, law, law.body, g, p[0], p[1]),
        ) {
            for (c, s) in rs.iter().enumerate() {
                if *s > 0.0 {
                    push(3 + c, (ra.residual[c] - rb.residual[c]) / s);
                }
            }
        }
    }
}

/// The calibration of one zone.
#[derive(Clone, Debug, PartialEq)]
pub struct ZoneCalibration {
    /// The zone's name.
    pub zone: &'static str,
    /// Noise draws.
    pub draws: usize,
    /// Per quantity ([`QUANTITIES`]): every reported point, and the zone's.
    pub coverage: [(Coverage, Coverage); 7],
}

/// Fit `seeds.len()` noise draws of `zone` with `opt` and compare on an
/// n x n lattice; the residual is taken with `law`.
pub fn calibrate(
    zone: &Zone,
    seeds: &[u64],
    lattice: usize,
    law: &Constitutive,
    opt: &PSplineOptions,
) -> crate::error::Result<ZoneCalibration> {
    let points = zone.lattice(lattice);
    let mut pulls: [Pulls; 7] = Default::default();
    for &seed in seeds {
        let field = SampledField::fit_samples(&zone.samples(seed), opt)?;
        draw_pulls(
            zone,
            &SampledFoliation::new(field),
            law,
            &points,
            &mut pulls,
        );
    }
    Ok(ZoneCalibration {
        zone: zone.name,
        draws: seeds.len(),
        coverage: pulls
            .each_ref()
            .map(|p| (Coverage::of(&p.all), Coverage::of(&p.zone))),
    })
}

impl Zone {
    /// omega as a formula of the scene's coordinates, for the scenes that
    /// take formulas (the exact sheets of a balance).
    pub fn formula(&self) -> String {
        let h = self.geometry.horizontal();
        let [c0, c1, c2] = self.centre;
        let [w0, w1, w2] = self.width;
        let [sc, sw] = self.scale;
        let u = format!("({h} - ({c0} + {c1}*(z/{sc})^{c2}))/({w0} + {w1}*(z/{sw})^{w2})");
        if self.erfc {
            format!("0.5*erfc({u})")
        } else {
            format!("0.5*(1 - tanh({u}))")
        }
    }
}

/// One draw of a balance calibration: the fitted parameters with their
/// standard errors from the data, and the values that balance the exact
/// sheets best at the same points.
#[cfg(feature = "balance")]
#[derive(Clone, Debug, PartialEq)]
pub struct BalanceDraw {
    /// Fitted on the data's sheets.
    pub fitted: Vec<f64>,
    /// Their standard errors (`None`: undetermined).
    pub std: Vec<Option<f64>>,
    /// Fitted on the exact sheets at the points the data's fit used.
    pub truth: Vec<f64>,
}

/// The coverage of one parameter's errors over the draws of a balance
/// calibration.
#[cfg(feature = "balance")]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BalanceCoverage {
    /// Draws with an error bar.
    pub draws: usize,
    /// Fraction of them with |fitted - truth| <= 1 and 2 errors.
    pub within: [f64; 2],
    /// Mean of the fitted values over all draws.
    pub mean: f64,
    /// Their standard deviation over the draws.
    pub spread: f64,
    /// The median reported error.
    pub median_std: f64,
    /// Mean of the truth over the draws.
    pub truth: f64,
}

#[cfg(feature = "balance")]
impl BalanceCoverage {
    /// Parameter `j` over `draws` (at least two, one with an error bar).
    pub fn of(draws: &[BalanceDraw], j: usize) -> Self {
        let fitted: Vec<f64> = draws.iter().map(|b| b.fitted[j]).collect();
        let n = fitted.len() as f64;
        let mean = fitted.iter().sum::<f64>() / n;
        let spread = (fitted.iter().map(|q| (q - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let pulls: Vec<f64> = draws
            .iter()
            .filter_map(|b| b.std[j].map(|s| (b.fitted[j] - b.truth[j]) / s))
            .collect();
        let within = |t: f64| pulls.iter().filter(|p| p.abs() <= t).count() as f64;
        let mut stds: Vec<f64> = draws.iter().filter_map(|b| b.std[j]).collect();
        stds.sort_by(f64::total_cmp);
        let m = pulls.len() as f64;
        BalanceCoverage {
            draws: pulls.len(),
            within: [within(1.0) / m, within(2.0) / m],
            mean,
            spread,
            median_std: stds.get(stds.len() / 2).copied().unwrap_or(f64::NAN),
            truth: draws.iter().map(|b| b.truth[j]).sum::<f64>() / n,
        }
    }
}

/// The parameters that balance a zone's exact sheets at given points.
#[cfg(feature = "balance")]
type TruthAt<'a> = dyn Fn(&[[f64; 2]]) -> crate::error::Result<Vec<f64>> + 'a;

/// What a balance calibration needs of a zone: its scene, its noise
/// draws and the parameters that balance its exact sheets at given points.
#[cfg(feature = "balance")]
struct BalanceTruth<'a> {
    geometry: Geometry,
    height: f64,
    samples: &'a dyn Fn(u64) -> Samples,
    truth: &'a TruthAt<'a>,
}

/// The law `mu` (free parameters `free`, nu = 1, hydrostatic, rho g = 1)
/// at `points` of a scene, with the sheets `fol`.
#[cfg(feature = "balance")]
pub fn law_scene(
    geometry: Geometry,
    height: f64,
    fol: crate::model::parametric::FoliationInput<'_>,
    mu: &str,
    free: &[crate::model::parametric::FreeParameter],
    points: &[[f64; 2]],
) -> crate::error::Result<crate::model::parametric::ParametricScene> {
    use crate::model::constitutive::{BodyForce, LawFormulas};
    use crate::model::parametric::{BuildOptions, ParametricScene, StressInput};
    let law = LawFormulas {
        mu,
        nu: "1",
        pressure: "hydrostatic",
    };
    let body = BodyForce {
        rho_g: 1.0,
        incline: 0.0,
    };
    ParametricScene::from_formulas(
        geometry,
        fol,
        StressInput::Law { law, height },
        body,
        &Default::default(),
        free.to_vec(),
        points,
        BuildOptions::default(),
    )
}

/// Fit the law on each noise draw's sheets and compare with the truth at
/// the points that fit used.
#[cfg(feature = "balance")]
fn balance_draws(
    zone: &BalanceTruth<'_>,
    seeds: &[u64],
    points: &[[f64; 2]],
    mu: &str,
    free: &[crate::model::parametric::FreeParameter],
    opt: &PSplineOptions,
) -> crate::error::Result<Vec<BalanceDraw>> {
    use crate::model::foliation::FoliationSpec;
    use crate::model::parametric::FoliationInput;
    use crate::studies::balance::{balance_scene, defined_points, BalanceOptions};
    let options = BalanceOptions::default();
    let mut out = Vec::with_capacity(seeds.len());
    for &seed in seeds {
        let field = SampledField::fit_samples(&(zone.samples)(seed), opt)?;
        let sheets = FoliationSpec::Data(Box::new(SampledFoliation::new(field)));
        let given = FoliationInput::Given(sheets);
        let data = law_scene(zone.geometry, zone.height, given, mu, free, points)?;
        let r = balance_scene(&data, points, &options)?;
        // The points the data's fit used.
        let at_stop: Vec<f64> = r.parameters.iter().map(|p| p.value_at_stop).collect();
        let used = defined_points(&data, &at_stop, points, options.scale)?;
        out.push(BalanceDraw {
            fitted: r
                .parameters
                .iter()
                .map(|p| p.value.unwrap_or(p.value_at_stop))
                .collect(),
            std: r.parameters.iter().map(|p| p.std).collect(),
            truth: (zone.truth)(&used)?,
        });
    }
    Ok(out)
}

/// Fit the law `mu` (its free parameters `free`, nu = 1, hydrostatic) on
/// noise draws of `zone` at `points`, against the parameters that balance
/// its exact sheets best at the points each draw used.
#[cfg(feature = "balance")]
pub fn calibrate_balance(
    zone: &Zone,
    seeds: &[u64],
    points: &[[f64; 2]],
    mu: &str,
    free: &[crate::model::parametric::FreeParameter],
    opt: &PSplineOptions,
) -> crate::error::Result<Vec<BalanceDraw>> {
    use crate::model::parametric::FoliationInput;
    use crate::studies::balance::{balance_scene, BalanceOptions};
    let formula = zone.formula();
    let truth = |used: &[[f64; 2]]| {
        let exact = FoliationInput::Formula {
            kind: "omega",
            source: &formula,
            label: "A",
        };
        let scene = law_scene(zone.geometry, zone.height, exact, mu, free, used)?;
        let t = balance_scene(&scene, used, &BalanceOptions::default())?;
        Ok(t.parameters.iter().map(|p| p.value_at_stop).collect())
    };
    let truth = BalanceTruth {
        geometry: zone.geometry,
        height: zone.height,
        samples: &|seed| zone.samples(seed),
        truth: &truth,
    };
    balance_draws(&truth, seeds, points, mu, free, opt)
}

/// Fit the law of a [`BalancedZone`] (its parameters free, from `start`)
/// on noise draws of its sheets at `points`, against the parameters it was
/// solved with: the truth whatever the points.
#[cfg(feature = "balance")]
pub fn calibrate_law_balance(
    zone: &crate::studies::balanced_zone::BalancedZone,
    seeds: &[u64],
    points: &[[f64; 2]],
    start: &[f64],
    opt: &PSplineOptions,
) -> crate::error::Result<Vec<BalanceDraw>> {
    use crate::model::parametric::FreeParameter;
    let spec = &zone.spec;
    let free: Vec<FreeParameter> = spec
        .truth
        .iter()
        .zip(start)
        .map(|((name, _), s)| FreeParameter::new(name, *s))
        .collect();
    let values: Vec<f64> = spec.truth.iter().map(|(_, v)| *v).collect();
    let truth = BalanceTruth {
        geometry: spec.geometry,
        height: spec.height,
        samples: &|seed| zone.samples(seed),
        truth: &|_| Ok(values.clone()),
    };
    balance_draws(&truth, seeds, points, spec.mu, &free, opt)
}
