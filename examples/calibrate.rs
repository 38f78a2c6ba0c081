//! Calibration of the error bars of foliations from data: over noise draws
//! on synthetic zones with known truth, how often the reported bars of
//! theta, kappa1, kappa3 and the residual R cover the exact values, and how
//! far the worst reported point is off. The table in docs/data.md
//! ("Calibration") is this program's output:
//!
//! ```sh
//! cargo run --release --example calibrate            # every zone, 12 draws each
//! cargo run --release --example calibrate -- mm 4    # one zone, 4 draws
//! ```
//!
//! Every point the fit reports as defined counts (tails and edges
//! included); "zone" restricts to 0.1 <= omega <= 0.9.

use shearfree::ad::special::{erfc, powf};
use shearfree::ad::DualF64;
use shearfree::kernel::frame::ShearFreeFrame;
use shearfree::kernel::residual::residual_with;
use shearfree::kernel::uncertainty::{frame_std, residual_std};
use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use shearfree::model::field::ScalarField;
use shearfree::model::foliation::LevelSet;
use shearfree::model::geometry::Geometry;
use shearfree::model::sampled::{SampledField, SampledFoliation};
use shearfree::model::table::{GridSamples, Samples, ScatteredSamples};
use shearfree::numerics::pspline::PSplineOptions;
use shearfree::numerics::rng::SplitMix64;

/// A synthetic zone: omega(h, z) = 1/2 erfc(u) or 1/2 (1 - tanh(u)), u =
/// (h - centre(z)) / width(z).
#[derive(Clone, Copy)]
struct Zone {
    name: &'static str,
    geometry: Geometry,
    /// centre = c0 + c1 (z / scale)^p, width = w0 + w1 (z / scale)^q.
    centre: [f64; 3],
    width: [f64; 3],
    scale: f64,
    erfc: bool,
    h: [f64; 2],
    z: [f64; 2],
    /// Grid step, or `None` for scattered points.
    step: Option<f64>,
    scattered: usize,
    noise: f64,
    height: f64,
}

impl ScalarField for Zone {
    fn value<D: DualF64>(&self, h: D, z: D) -> D {
        let s = z / self.scale;
        let c = powf(s, self.centre[2]) * self.centre[1] + self.centre[0];
        let w = powf(s, self.width[2]) * self.width[1] + self.width[0];
        let u = (h - c) / w;
        if self.erfc {
            erfc(u) * 0.5
        } else {
            (-u.tanh() + 1.0) * 0.5
        }
    }
}

const ZONES: [Zone; 5] = [
    // The issue's millimetre zone: Rs = 85, H = 35, Fenistein's Rc(z),
    // W = 2 + 6 (z/H)^0.7, 1 mm grid, 2 % noise.
    Zone {
        name: "mm",
        geometry: Geometry::Axisymmetric,
        centre: [85.0, -85.0, 2.5],
        width: [2.0, 6.0, 0.7],
        scale: 85.0,
        erfc: true,
        h: [55.0, 105.0],
        z: [0.0, 35.0],
        step: Some(1.0),
        scattered: 0,
        noise: 0.02,
        height: 35.0,
    },
    // A planar zone whose centre goes as z^1.5 (eq:wide's shape), scattered.
    Zone {
        name: "tanh-scattered",
        geometry: Geometry::Planar,
        centre: [0.0, 0.2, 1.5],
        width: [0.06, 0.1, 1.0],
        scale: 1.0,
        erfc: false,
        h: [-0.4, 0.6],
        z: [0.0, 0.6],
        step: None,
        scattered: 2500,
        noise: 0.005,
        height: 0.6,
    },
    // The same zone on a grid.
    Zone {
        name: "tanh-grid",
        geometry: Geometry::Planar,
        centre: [0.0, 0.2, 1.5],
        width: [0.06, 0.1, 1.0],
        scale: 1.0,
        erfc: false,
        h: [-0.4, 0.6],
        z: [0.0, 0.6],
        step: Some(0.01),
        scattered: 0,
        noise: 0.005,
        height: 0.6,
    },
    // A narrow zone: 2 to 4 grid spacings wide.
    Zone {
        name: "narrow",
        geometry: Geometry::Axisymmetric,
        centre: [1.0, -1.0, 2.5],
        width: [0.02, 0.033, 1.0],
        scale: 1.0,
        erfc: true,
        h: [0.6, 1.2],
        z: [0.0, 0.6],
        step: Some(0.01),
        scattered: 0,
        noise: 0.005,
        height: 0.6,
    },
    // The resolved erfc zone of tests/data.rs.
    Zone {
        name: "erfc",
        geometry: Geometry::Axisymmetric,
        centre: [1.0, -1.0, 2.5],
        width: [0.05, 0.05, 1.0],
        scale: 1.0,
        erfc: true,
        h: [0.6, 1.2],
        z: [0.0, 0.6],
        step: Some(0.01),
        scattered: 0,
        noise: 0.005,
        height: 0.6,
    },
];

impl Zone {
    fn samples(&self, seed: u64) -> Samples {
        let mut rng = SplitMix64(seed);
        match self.step {
            Some(step) => {
                let n = |a: [f64; 2]| ((a[1] - a[0]) / step).round() as usize + 1;
                let hs: Vec<f64> = (0..n(self.h))
                    .map(|i| self.h[0] + step * i as f64)
                    .collect();
                let zs: Vec<f64> = (0..n(self.z))
                    .map(|j| self.z[0] + step * j as f64)
                    .collect();
                let mut omega = Vec::new();
                for &a in &hs {
                    for &b in &zs {
                        omega.push(self.value(a, b) + self.noise * rng.normal());
                    }
                }
                Samples::Grid(GridSamples {
                    geometry: self.geometry,
                    h: hs,
                    z: zs,
                    omega,
                    source: "omega".into(),
                })
            }
            None => {
                let (mut hs, mut zs, mut omega) = (vec![], vec![], vec![]);
                for _ in 0..self.scattered {
                    let (a, b) = (
                        rng.uniform(self.h[0], self.h[1]),
                        rng.uniform(self.z[0], self.z[1]),
                    );
                    hs.push(a);
                    zs.push(b);
                    omega.push(self.value(a, b) + self.noise * rng.normal());
                }
                Samples::Scattered(ScatteredSamples {
                    geometry: self.geometry,
                    h: hs,
                    z: zs,
                    omega,
                    source: "omega".into(),
                    distinct: [self.scattered, self.scattered],
                })
            }
        }
    }

    fn points(&self, n: usize) -> Vec<[f64; 2]> {
        let mut pts = vec![];
        for i in 0..n {
            for j in 0..n {
                pts.push([
                    self.h[0] + (self.h[1] - self.h[0]) * (i as f64 + 0.5) / n as f64,
                    self.z[0] + (self.z[1] - self.z[0]) * (j as f64 + 0.5) / n as f64,
                ]);
            }
        }
        pts
    }
}

/// Pulls of one quantity: (value - truth) / std per reported point.
#[derive(Default)]
struct Pulls {
    all: Vec<f64>,
    zone: Vec<f64>,
}

impl Pulls {
    fn push(&mut self, pull: f64, in_zone: bool) {
        self.all.push(pull);
        if in_zone {
            self.zone.push(pull);
        }
    }
}

fn summary(p: &[f64]) -> String {
    if p.is_empty() {
        return "         -".into();
    }
    let n = p.len() as f64;
    let c1 = p.iter().filter(|x| x.abs() <= 1.0).count() as f64 / n;
    let c2 = p.iter().filter(|x| x.abs() <= 2.0).count() as f64 / n;
    let worst = p.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let beyond5 = p.iter().filter(|x| x.abs() > 5.0).count();
    format!(
        "{:>6} {:>5.1}% {:>5.1}% {:>7.1} {:>4}",
        p.len(),
        100.0 * c1,
        100.0 * c2,
        worst,
        beyond5
    )
}

fn wrap(d: f64) -> f64 {
    (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

fn run(zone: &Zone, draws: u64, verbose: bool) {
    let law = Constitutive::from_formulas(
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
    .expect("the law parses");
    let names = ["theta", "kappa1", "kappa3", "R1", "R2", "R3"];
    let mut pulls: Vec<Pulls> = (0..6).map(|_| Pulls::default()).collect();
    let exact = LevelSet(*zone);
    let pts = zone.points(40);
    let g = zone.geometry;
    let t0 = std::time::Instant::now();
    for seed in 0..draws {
        let samples = zone.samples(1000 + seed);
        let fol = SampledFoliation::new(
            SampledField::fit_samples(&samples, &PSplineOptions::default()).expect("fit"),
        );
        for p in &pts {
            let (Ok(a), Ok(sd)) = (
                ShearFreeFrame::at(g, &fol, p[0], p[1]),
                frame_std(&fol, p[0], p[1]),
            ) else {
                continue;
            };
            let b = ShearFreeFrame::at(g, &exact, p[0], p[1]).expect("exact frame");
            let w = zone.value(p[0], p[1]);
            let in_zone = (0.1..=0.9).contains(&w);
            let frame_pulls = [
                wrap(a.theta - b.theta) / sd.theta,
                (a.kappa1 - b.kappa1) / sd.kappa1,
                (a.kappa3 - b.kappa3) / sd.kappa3,
            ];
            if verbose && frame_pulls.iter().any(|x| x.abs() > 4.0) {
                println!(
                    "  seed {seed} ({:.4}, {:.4}) omega {w:.2e}: theta {:.4} vs {:.4} +/- {:.1e}, kappa1 {:.4} vs {:.4} +/- {:.1e}, kappa3 {:.4} vs {:.4} +/- {:.1e}",
                    p[0], p[1], a.theta, b.theta, sd.theta, a.kappa1, b.kappa1, sd.kappa1, a.kappa3, b.kappa3, sd.kappa3
                );
            }
            for (q, x) in frame_pulls.iter().enumerate() {
                pulls[q].push(*x, in_zone);
            }
            let (Ok(ra), Ok(rb), Ok(rs)) = (
                residual_with(g, &fol, &law, law.body, p[0], p[1]),
                residual_with(g, &exact, &law, law.body, p[0], p[1]),
                residual_std(&fol, false, &law, law.body, g, p[0], p[1]),
            ) else {
                continue;
            };
            for c in 0..3 {
                if rs[c] > 0.0 {
                    pulls[3 + c].push((ra.residual[c] - rb.residual[c]) / rs[c], in_zone);
                }
            }
        }
    }
    println!(
        "\n{} ({} draws, {:.1} s)\n{:<8} {:>6} {:>6} {:>6} {:>7} {:>4} | {:>6} {:>6} {:>6} {:>7} {:>4}",
        zone.name,
        draws,
        t0.elapsed().as_secs_f64(),
        "",
        "all n",
        "1sig",
        "2sig",
        "worst",
        ">5",
        "zone n",
        "1sig",
        "2sig",
        "worst",
        ">5"
    );
    for (name, p) in names.iter().zip(&pulls) {
        println!("{name:<8} {} | {}", summary(&p.all), summary(&p.zone));
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let draws = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(12);
    let verbose = args.iter().any(|a| a == "-v");
    for zone in &ZONES {
        if args.first().is_none_or(|a| a == zone.name || a == "all") {
            run(zone, draws, verbose);
        }
    }
}
