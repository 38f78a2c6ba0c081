//! A synthetic DEM-like data set with known truth, for `shearfree measure`:
//! the sheets of omega = 0.5 erfc((r - 1 + z^2/2)/(0.25 + 0.2 z)), the stress
//! of eq:stressr with P = rho g (H - z), H = 0.7, mu = 0.4 (1 - 0.75
//! theta^2), nu = 1.1, and 1 % Gaussian noise (0.01 on omega, 0.01 rho g H on
//! each stress component), on an 81 x 41 grid of (r, z) in [0.5, 1.5] x
//! [0, 0.6].
//!
//! ```text
//! cargo run --release --example synthetic_dem -- examples/data/synthetic_dem.csv
//! cargo run --release --example synthetic_dem -- planted.csv --s13 0.05
//! cargo run --release --example synthetic_dem -- exact.csv --noise 0
//! cargo run --release --example synthetic_dem -- height.csv --mu '0.4*(1 - 0.75*theta^2)*(1 + 0.3*(z - 0.3))'
//! cargo run --release -- measure --data examples/data/synthetic_dem.csv
//! ```
//!
//! `--s13 X` plants a departure from eq:stressr, s13 = X P; `--mu FORMULA`
//! another friction law (of theta, r and z); `--seed N` another noise.

use shearfree::model::geometry::Geometry;
use shearfree::studies::measure::synthetic;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut path = "examples/data/synthetic_dem.csv".to_string();
    let (mut s13, mut mu, mut seed) = (0.0, "0.4*(1 - 0.75*theta^2)".to_string(), 1u64);
    let mut noise = 0.01;
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--s13" => {
                s13 = args.get(i + 1).ok_or("--s13 needs a value")?.parse()?;
                i += 1;
            }
            "--mu" => {
                mu = args.get(i + 1).ok_or("--mu needs a formula")?.clone();
                i += 1;
            }
            "--noise" => {
                noise = args.get(i + 1).ok_or("--noise needs a value")?.parse()?;
                i += 1;
            }
            "--seed" => {
                seed = args.get(i + 1).ok_or("--seed needs a value")?.parse()?;
                i += 1;
            }
            other => path = other.to_string(),
        }
        i += 1;
    }
    let table = synthetic(
        Geometry::Axisymmetric,
        "0.5*erfc((r - 1 + 0.5*z^2)/(0.25 + 0.2*z))",
        &mu,
        "1.1",
        s13,
        0.7,
        ([0.5, 1.5], 81, [0.0, 0.6], 41),
        noise,
        noise,
        seed,
    )?;
    // The header first (numpy.genfromtxt(names=True) reads the first line),
    // what made the data as a comment at the end.
    let mut text = format!("{}\n", table.names.join(","));
    for (_, row) in &table.rows {
        let fields: Vec<String> = row.iter().map(|v| format!("{v:.8e}")).collect();
        text.push_str(&fields.join(","));
        text.push('\n');
    }
    text.push_str(&format!(
        "# synthetic DEM-like fields: omega = 0.5 erfc((r - 1 + z^2/2)/(0.25 + 0.2 z)), mu = {mu}, nu = 1.1, s13 = {s13} P, P = H - z with H = 0.7, 1 % noise, seed {seed}\n"
    ));
    std::fs::write(&path, text)?;
    eprintln!("wrote {} rows to {path}", table.rows.len());
    Ok(())
}
