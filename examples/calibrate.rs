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

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let draws = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(12);
    for zone in &ZONES {
        if args.first().is_none_or(|a| a == zone.name || a == "all") {
            run(zone, draws);
        }
    }
}
