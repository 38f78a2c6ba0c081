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
//! cargo run --release --example calibrate -- balance 24 GRID  # q on mm
//! cargo run --release --example calibrate -- law 24   # q on the laws' sheets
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
    print_balance(zone.name, grid, &d, t0);
}

/// `law N`: the balance's calibration on the zones of the laws' own
/// sheets (`studies::balanced_zone`), where the law's q is the truth.
fn run_law_balance(draws: u64) {
    use shearfree::studies::balanced_zone::LAW_ZONES;
    use shearfree::studies::calibration::calibrate_law_balance;
    for spec in &LAW_ZONES {
        let t0 = std::time::Instant::now();
        let zone = spec.build().expect("the law's sheets");
        let g = shearfree::model::points::parse_grid(spec.points).expect("grid");
        let seeds: Vec<u64> = (2000..2000 + draws).collect();
        let d = calibrate_law_balance(
            &zone,
            &seeds,
            &g.points(),
            &[1.0],
            &PSplineOptions::default(),
        )
        .expect("the balance runs");
        print_balance(spec.name, spec.points, &d, t0);
    }
}

/// One line of a balance calibration: the coverage of the first
/// parameter's errors, the spread over draws against the median error,
/// and the means of the truth and of the fitted values.
fn print_balance(
    name: &str,
    grid: &str,
    d: &[shearfree::studies::calibration::BalanceDraw],
    t0: std::time::Instant,
) {
    let c = shearfree::studies::calibration::BalanceCoverage::of(d, 0);
    println!(
        "\nbalance on {name} ({} draws, grid {grid}, {:.1} s): 1-sigma {:.0}%, 2-sigma {:.0}%, spread/median std {:.2} (median std {:.3}), truth q mean {:.3}, fitted mean {:.3} (its standard error {:.3})",
        d.len(),
        t0.elapsed().as_secs_f64(),
        100.0 * c.within[0],
        100.0 * c.within[1],
        c.spread / c.median_std,
        c.median_std,
        c.truth,
        c.mean,
        c.spread / (d.len() as f64).sqrt()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let draws = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(12);
    if args.first().is_some_and(|a| a == "centre") {
        run_centre(draws as usize);
        return;
    }
    if args.first().is_some_and(|a| a == "law") {
        run_law_balance(draws);
        return;
    }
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

/// `centre N`: the law's q fitted to N noisy tables of surface radii made
/// from q = 0.3 (11 heights H/Rs = 0.10..0.50, sigma = 2e-3, Box-Muller
/// deviates from a fixed LCG): the coverage of the reported errors.
fn run_centre(draws: usize) {
    use shearfree::expr::Expr;
    use shearfree::studies::centre::AngleLaw;
    use shearfree::studies::rc_fit::{fit_centre, RcTarget};
    use shearfree::studies::unger::UngerOptions;
    let opt = UngerOptions::default();
    let e = Expr::parse(
        "0.4*(1 - q*theta^2/2)",
        &["theta", "q"],
        &Default::default(),
    )
    .unwrap();
    let law = AngleLaw::new(e, vec![0.0]).unwrap();
    let ratios: Vec<f64> = (0..11).map(|i| 0.1 + 0.04 * i as f64).collect();
    let (truth, sigma) = (0.3, 2e-3);
    let blank = RcTarget::Surface {
        ratios: ratios.clone(),
        rc: vec![0.0; 11],
        std: None,
    };
    let exact = blank.predict(&law.with_values(&[truth]), &opt).unwrap();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let (mut one, mut two, mut ss, mut stds) = (0, 0, 0.0, Vec::new());
    for _ in 0..draws {
        let rc: Vec<f64> = exact
            .iter()
            .map(|v| {
                let (u1, u2) = (uniform(), uniform());
                v + sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
            })
            .collect();
        let t = RcTarget::Surface {
            ratios: ratios.clone(),
            rc,
            std: Some(vec![sigma; 11]),
        };
        let f = fit_centre(&law, &["q".into()], &[0.0], &t, &opt).unwrap();
        let p = &f.parameters[0];
        let pull = (p.value - truth) / p.std;
        one += usize::from(pull.abs() < 1.0);
        two += usize::from(pull.abs() < 2.0);
        ss += pull * pull;
        stds.push(p.std);
    }
    stds.sort_by(f64::total_cmp);
    println!(
        "centre fit, q = {truth}, sigma = {sigma}, {draws} draws: 1-sigma {:.0} %, 2-sigma {:.0} %, rms pull {:.3}, median std {:.5}",
        100.0 * one as f64 / draws as f64,
        100.0 * two as f64 / draws as f64,
        (ss / draws as f64).sqrt(),
        stds[draws / 2]
    );
}
