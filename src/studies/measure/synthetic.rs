//! Synthetic measured fields with known truth, for the tests and the
//! calibration of `measure`.

use super::*;

/// A synthetic DEM-like data set with known truth, for tests and the
/// example: omega from `omega` (a formula of the scene coordinates), the
/// stress of `eq:stressr` with P = rho g (H - z), P' = nu P, tau = mu P of
/// the formulas `mu`, `nu` (of theta, h and z), plus `s13` P on e1e3 (a
/// planted departure; 0 for none), and Gaussian noise: `omega_noise` on
/// omega, `stress_noise` rho g H on each stress component. The sheets'
/// frame is oriented by the reference's convention. Returns the table with
/// the columns of [`stress_columns`].
#[allow(clippy::too_many_arguments)]
pub fn synthetic(
    geometry: Geometry,
    omega: &str,
    mu: &str,
    nu: &str,
    s13: f64,
    height: f64,
    grid: ([f64; 2], usize, [f64; 2], usize),
    omega_noise: f64,
    stress_noise: f64,
    seed: u64,
) -> Result<Table> {
    use crate::expr::{Expr, Params};
    use crate::model::foliation::LevelSet;
    let params = Params::new();
    let coords = geometry.coordinate_names();
    let parse = |src: &str, vars: &[&str], q: crate::quantity::Quantity| {
        Expr::parse(src, vars, &params).map_err(|e| Error::Formula {
            quantity: q,
            source: e,
        })
    };
    let w = parse(omega, &coords, Quantity::Omega)?;
    let law_vars = ["theta", geometry.horizontal(), "z"];
    let mu = parse(mu, &law_vars, Quantity::Mu)?;
    let nu = parse(nu, &law_vars, Quantity::Nu)?;
    let ([h0, h1], nh, [z0, z1], nz) = grid;
    let nodes: Vec<[f64; 2]> = (0..nh)
        .flat_map(|i| {
            (0..nz).map(move |j| {
                [
                    h0 + (h1 - h0) * i as f64 / (nh - 1) as f64,
                    z0 + (z1 - z0) * j as f64 / (nz - 1) as f64,
                ]
            })
        })
        .collect();
    let (fol, _) = Oriented::auto(LevelSet(w.clone()), &nodes);
    let mut rng = crate::numerics::rng::SplitMix64(seed);
    let mut rows = Vec::new();
    for (k, p) in nodes.iter().enumerate() {
        let theta: f64 = fol.theta(p[0], p[1]).map_err(|u| {
            Error::Invalid(format!("synthetic: the frame is undefined at {p:?}: {u}"))
        })?;
        let pr = height - p[1];
        let m = mu.eval(&[theta, p[0], p[1]]);
        let n = nu.eval(&[theta, p[0], p[1]]);
        // sigma = P' e1e1 + P (e2e2 + e3e3) + tau (e2e3 + e3e2) + s13 P (e1e3 + e3e1)
        let e = crate::kernel::frame::sfs_frame_field(theta);
        let sfs = [
            [n * pr, 0.0, s13 * pr],
            [0.0, pr, m * pr],
            [s13 * pr, m * pr, pr],
        ];
        let mut cart = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                for a in 0..3 {
                    for b in 0..3 {
                        cart[i][j] += e[a][i] * sfs[a][b] * e[b][j];
                    }
                }
            }
        }
        let s = [
            cart[0][0], cart[1][1], cart[2][2], cart[0][2], cart[0][1], cart[2][1],
        ];
        let wv: f64 = w.eval(&[p[0], p[1]]);
        let mut row = vec![p[0], p[1], wv + omega_noise * rng.normal()];
        row.extend(s.iter().map(|v| v + stress_noise * height * rng.normal()));
        rows.push((k + 2, row));
    }
    let mut names = vec![
        coords[0].to_string(),
        coords[1].to_string(),
        "omega".to_string(),
    ];
    names.extend(stress_columns(geometry).iter().map(|c| c.to_string()));
    Ok(Table {
        names,
        rows,
        correlation_length: None,
    })
}
