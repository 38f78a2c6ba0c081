//! Writes `examples/data/demo_omega.csv`: the demo scene's split-bottom
//! zone sampled on a grid, with Gaussian noise, as a measured field would
//! come (the README's `--data` example reads it).
//!
//! omega = 0.5 erfc((r - Rc(z)) / W(z)), Rc = 1 - z^2.5, W = 0.08 ((z + 0.02)/0.6)^0.4,
//! on r = 0.60, 0.61, ..., 1.20 and z = 0.00, 0.01, ..., 0.60, plus noise of
//! standard deviation 0.005 (0.5 % of omega's range), seed 2026.
//!
//! It also writes `examples/data/scattered_omega.csv`: the same zone at
//! 3000 points placed uniformly at random in the same rectangle (as PIV
//! vectors on an irregular mesh or DEM particles come), with the same
//! noise, seed 2027, and a hole (no points within 0.05 of (0.8, 0.4)) to
//! show the gap mask.
//!
//! Run: `cargo run --example make_demo_data`.

use shearfree::expr::{Expr, Params};
use shearfree::numerics::rng::SplitMix64;
use std::fmt::Write;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let omega = Expr::parse(
        "0.5*erfc((r - (1 - z^2.5))/(0.08*((z + 0.02)/0.6)^0.4))",
        &["r", "z"],
        &Params::new(),
    )?;
    let mut rng = SplitMix64(2026);
    let mut out = String::from(
        "# demo split-bottom zone: omega = 0.5 erfc((r - (1 - z^2.5))/(0.08 ((z + 0.02)/0.6)^0.4)) + N(0, 0.005^2)\n\
         # written by examples/make_demo_data.rs (seed 2026)\n\
         r,z,omega\n",
    );
    for i in 0..=60 {
        for j in 0..=60 {
            let (r, z) = (0.6 + 0.01 * i as f64, 0.01 * j as f64);
            let w: f64 = omega.eval(&[r, z]) + 0.005 * rng.normal();
            writeln!(out, "{r:.2},{z:.2},{w:.6}")?;
        }
    }
    std::fs::create_dir_all("examples/data")?;
    std::fs::write("examples/data/demo_omega.csv", out)?;
    println!("wrote examples/data/demo_omega.csv (61 x 61 points)");

    let mut rng = SplitMix64(2027);
    let mut out = String::from(
        "# demo split-bottom zone at scattered points: omega = 0.5 erfc((r - (1 - z^2.5))/(0.08 ((z + 0.02)/0.6)^0.4)) + N(0, 0.005^2)\n\
         # 3000 uniform random points in [0.6, 1.2] x [0, 0.6], none within 0.05 of (0.8, 0.4); written by examples/make_demo_data.rs (seed 2027)\n\
         r,z,omega\n",
    );
    let mut n = 0;
    while n < 3000 {
        let (r, z) = (rng.uniform(0.6, 1.2), rng.uniform(0.0, 0.6));
        if (r - 0.8).hypot(z - 0.4) < 0.05 {
            continue;
        }
        let w: f64 = omega.eval(&[r, z]) + 0.005 * rng.normal();
        writeln!(out, "{r:.6},{z:.6},{w:.6}")?;
        n += 1;
    }
    std::fs::write("examples/data/scattered_omega.csv", out)?;
    println!("wrote examples/data/scattered_omega.csv (3000 scattered points)");
    Ok(())
}
