//! Seconds per call of the batch residual API on N points (the Rust side of
//! the Python bindings' overhead measurement, docs/performance.md):
//! `cargo run --release --example batch_timing -- N REPEATS [fresh|frame]`
//! (`fresh`: a new output buffer per call instead of one reused; `frame`:
//! the frame alone, `bulk_frame`, one buffer reused).
//!
//! The scene is the one `python/bench/overhead.py` times through Python:
//! omega = 0.5 erfc((r - 1 + 0.4 z^2)/0.15), the law mu = 0.4 (1 - 0.75
//! theta^2), nu = 1, hydrostatic pressure with H = 0.6, on N points along
//! r in [0.5, 1.5] at z = 0.3.

use shearfree::model::constitutive::LawFormulas;
use shearfree::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(Ok(1_000_000), |s| s.parse())?;
    let repeats: usize = args.get(2).map_or(Ok(5), |s| s.parse())?;
    let g = Geometry::Axisymmetric;
    let params = Params::new();
    let omega = Expr::parse("0.5*erfc((r - 1 + 0.4*z^2)/0.15)", &["r", "z"], &params)?;
    let fol = LevelSet(omega);
    let law = Constitutive::from_formulas(
        g,
        LawFormulas {
            mu: "0.4*(1 - 0.75*theta^2)",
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
    let points: Vec<[f64; 2]> = (0..n)
        .map(|i| [0.5 + i as f64 / (n - 1).max(1) as f64, 0.3])
        .collect();
    if args.get(3).is_some_and(|a| a == "frame") {
        let mut out = vec![Err(Undefined::DegenerateGradient); n];
        for _ in 0..repeats {
            let t = std::time::Instant::now();
            shearfree::kernel::batch::bulk_frame(g, &fol, &points, &mut out)?;
            let s = t.elapsed().as_secs_f64();
            let defined = out.iter().filter(|o| o.is_ok()).count();
            println!("{s:.6} {defined}");
        }
        return Ok(());
    }
    let mut out = vec![Err(Undefined::DegenerateGradient); n];
    let fresh = args.get(3).is_some_and(|a| a == "fresh");
    for _ in 0..repeats {
        let t = std::time::Instant::now();
        if fresh {
            // A new output buffer per call, as a caller without one to reuse has.
            out = vec![Err(Undefined::DegenerateGradient); n];
        }
        residual_into(g, &fol, &law, law.body, &points, &mut out)?;
        let s = t.elapsed().as_secs_f64();
        let defined = out.iter().filter(|o| o.is_ok()).count();
        println!("{s:.6} {defined}");
    }
    Ok(())
}
