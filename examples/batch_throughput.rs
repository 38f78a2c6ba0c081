//! Throughput of the batch API against the per-point call, on the demo
//! foliation given as a formula (the path the CLI takes) and 1e6 points.
//!
//! ```sh
//! cargo run --release --example batch_throughput
//! ```
//!
//! Prints Mpoints/s for: the per-point `residual_with` in a loop, the
//! sequential `bulk_residual`, and the parallel `residual_into` on all cores.

use shearfree::bulk_residual;
use shearfree::model::constitutive::LawFormulas;
use shearfree::prelude::*;
use std::time::Instant;

fn main() -> Result<(), Error> {
    let params = Params::new();
    let g = Geometry::Axisymmetric;
    let fol = FoliationSpec::from_formula("omega", "0.5*erfc((r-1+z^2.5)/0.08)", g, "A", &params)?;
    let law = Constitutive::from_formulas(
        g,
        LawFormulas {
            mu: "0.4",
            nu: "1",
            pressure: "hydrostatic",
        },
        0.6,
        BodyForce {
            rho_g: 1.0,
            incline: 0.0,
        },
        &params,
    )?;
    let n = 1_000_000usize;
    let pts: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let (a, b) = (i / 1000, i % 1000);
            [0.5 + 0.7 * a as f64 / 999.0, 0.05 + 0.5 * b as f64 / 999.0]
        })
        .collect();
    let mut out = vec![Err(Undefined::DegenerateGradient); n];
    let rate = |t: f64| n as f64 / t / 1e6;
    let best = |f: &mut dyn FnMut()| {
        (0..3)
            .map(|_| {
                let t0 = Instant::now();
                f();
                t0.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let t_point = best(&mut || {
        for (o, p) in out.iter_mut().zip(&pts) {
            *o = residual_with(g, &fol, &law, law.body, p[0], p[1]);
        }
    });
    let t_bulk = best(&mut || {
        let _ = bulk_residual(g, &fol, &law, law.body, &pts, &mut out);
    });
    let t_par = best(&mut || {
        let _ = residual_into(g, &fol, &law, law.body, &pts, &mut out);
    });
    let defined = out.iter().filter(|r| r.is_ok()).count();
    println!(
        "points: {n} ({defined} defined), threads: {}",
        rayon::current_num_threads()
    );
    println!(
        "per-point residual_with loop: {:.3} Mpoints/s",
        rate(t_point)
    );
    println!(
        "bulk_residual (1 thread):     {:.3} Mpoints/s",
        rate(t_bulk)
    );
    println!("residual_into (all threads):  {:.3} Mpoints/s", rate(t_par));
    Ok(())
}
