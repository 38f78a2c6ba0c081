//! Calibration of the error bars of foliations from data
//! (`shearfree::studies::calibration`): over noise draws on synthetic
//! zones with known truth, how often the reported bars of theta, kappa1,
//! kappa3, the residual R and |grad omega| cover the exact values, and how
//! far the worst reported point is off. The table in docs/data.md
//! ("Calibration") is this program's output:
//!
//! ```sh
//! cargo run --release --example calibrate            # every zone, 12 draws each
//! cargo run --release --example calibrate -- mm 24   # one zone, 24 draws
//! ```
//!
//! "all" counts every point the fit reports as defined (tails and edges
//! included), "zone" the points with 0.1 <= omega <= 0.9; the lattice is
//! 40 x 40. The residual is that of mu = 0.4 (1 - 0.75 theta^2), nu = 1 +
//! 0.1 theta, hydrostatic with H at the top of the data.

use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use shearfree::numerics::pspline::PSplineOptions;
use shearfree::studies::calibration::{calibrate, Coverage, Zone, QUANTITIES, ZONES};

fn cells(c: &Coverage) -> String {
    format!(
        "{:>6} {:>5.1}% {:>5.1}% {:>7.1} {:>4}",
        c.values,
        100.0 * c.within1,
        100.0 * c.within2,
        c.worst,
        c.beyond5
    )
}

fn run(zone: &Zone, draws: u64) {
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
    let seeds: Vec<u64> = (1000..1000 + draws).collect();
    let t0 = std::time::Instant::now();
    let c = calibrate(zone, &seeds, 40, &law, &PSplineOptions::default()).expect("the zone fits");
    println!(
        "\n{} ({} draws, {:.1} s)\n{:<10} {:>6} {:>6} {:>6} {:>7} {:>4} | {:>6} {:>6} {:>6} {:>7} {:>4}",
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
    for (name, (all, inside)) in QUANTITIES.iter().zip(&c.coverage) {
        println!("{name:<10} {} | {}", cells(all), cells(inside));
    }
}

/// The balance's calibration: q in mu = 0.4 (1 - q theta^2/2) on the
/// zone's sheets from data against q on its exact sheets.
fn run_balance(zone: &Zone, draws: u64, grid: &str) {
    use shearfree::model::parametric::FreeParameter;
    use shearfree::studies::calibration::calibrate_balance;
    let g = shearfree::model::points::parse_grid(grid).expect("grid");
    let seeds: Vec<u64> = (2000..2000 + draws).collect();
    let free = [FreeParameter::new("q", 1.0)];
    let t0 = std::time::Instant::now();
    let d = calibrate_balance(
        zone,
        &seeds,
        &g.points(),
        "0.4*(1 - q*theta^2/2)",
        &free,
        &PSplineOptions::default(),
    )
    .expect("the balance runs");
    let pulls: Vec<f64> = d
        .iter()
        .filter_map(|b| b.std[0].map(|s| (b.fitted[0] - b.truth[0]) / s))
        .collect();
    let n = pulls.len() as f64;
    let within = |t: f64| pulls.iter().filter(|p| p.abs() <= t).count() as f64 / n;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let fitted: Vec<f64> = d.iter().map(|b| b.fitted[0]).collect();
    let m = mean(&fitted);
    let spread = (fitted.iter().map(|q| (q - m) * (q - m)).sum::<f64>() / (n - 1.0)).sqrt();
    let mut stds: Vec<f64> = d.iter().filter_map(|b| b.std[0]).collect();
    stds.sort_by(f64::total_cmp);
    println!(
        "\nbalance on {} ({} draws, grid {grid}, {:.1} s): 1-sigma {:.0}%, 2-sigma {:.0}%, spread/median std {:.2} (median std {:.3}), truth q mean {:.3}, fitted mean {:.3}",
        zone.name,
        draws,
        t0.elapsed().as_secs_f64(),
        100.0 * within(1.0),
        100.0 * within(2.0),
        spread / stds[stds.len() / 2],
        stds[stds.len() / 2],
        mean(&d.iter().map(|b| b.truth[0]).collect::<Vec<_>>()),
        m
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let draws = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(12);
    if args.first().is_some_and(|a| a == "balance") {
        let zone = shearfree::studies::calibration::zone_named("mm").expect("mm");
        let grid = args.get(2).map_or("72:90:10,6:30:7", |g| g.as_str());
        run_balance(zone, draws, grid);
        return;
    }
    for zone in &ZONES {
        if args.first().is_none_or(|a| a == zone.name || a == "all") {
            run(zone, draws);
        }
    }
}
