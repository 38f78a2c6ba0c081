//! Human-readable reports. The library renders; the binary only prints.

use crate::check::{CheckReport, Outcome};
use crate::demo::DemoReport;
use std::fmt::Write;

/// A number in a fixed-width scientific format.
pub fn sci(v: f64) -> String {
    format!("{v:>+.6e}")
}

fn vec3(v: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", sci(v[0]), sci(v[1]), sci(v[2]))
}

/// Paper index names of the frame vectors.
const E: [&str; 3] = ["e1", "e2", "e3"];

/// The verdict line of a check.
pub fn verdict(report: &CheckReport) -> String {
    let s = &report.summary;
    let defined = s.points - s.undefined;
    if s.agree {
        format!(
            "verdict: AGREE - eq. (18), the moving-frame formula and the Cartesian divergence agree to {:.1e} relative (tol {:.0e}) at all {} point(s)",
            s.max_rel_disagreement, s.tol, s.points
        )
    } else if defined > 0 && s.max_rel_disagreement > s.tol {
        format!(
            "verdict: DISAGREE - largest relative disagreement {:.2e} > tol {:.0e} at {:?}; {} of {} point(s) undefined",
            s.max_rel_disagreement, s.tol, s.worst_point.unwrap_or([f64::NAN; 2]), s.undefined, s.points
        )
    } else {
        format!(
            "verdict: INCOMPLETE - {} of {} point(s) undefined; the defined ones agree to {:.1e} relative (tol {:.0e})",
            s.undefined, s.points, s.max_rel_disagreement, s.tol
        )
    }
}

/// Render a check. With few points each is shown in full (frame, non-zero
/// connection coefficients, the three divergences); with many, one table row
/// per point.
pub fn check_text(report: &CheckReport, header: &str) -> String {
    let mut out = String::new();
    let [h, z] = report.geometry.coordinate_names();
    let _ = writeln!(out, "{header}");
    let detailed = report.points.len() <= 4;
    if !detailed {
        let _ = writeln!(
            out,
            "{:>10} {:>10} {:>14} {:>14} {:>14} {:>14} {:>10}",
            h, z, "theta", "kappa1", "kappa3", "|div|", "rel.diff"
        );
    }
    for p in &report.points {
        match (&p.outcome, detailed) {
            (Outcome::Ok(v), true) => {
                let _ = writeln!(out, "\npoint {h} = {}, {z} = {}", p.coords[0], p.coords[1]);
                let _ = writeln!(out, "  theta  = {}", sci(v.theta));
                let _ = writeln!(
                    out,
                    "  kappa1 = {}   kappa3 = {}",
                    sci(v.kappa1),
                    sci(v.kappa3)
                );
                for (name, e) in E.iter().zip([&v.e1, &v.e2, &v.e3]) {
                    let _ = writeln!(out, "  {name} = {}  (e_{h}, e_2, e_z)", vec3(e));
                }
                let _ = writeln!(
                    out,
                    "  connection e_c.(grad_(e_a) e_b), non-zero entries [a][b][c]:"
                );
                for a in 0..3 {
                    for b in 0..3 {
                        for c in 0..3 {
                            let g = v.connection[a][b][c];
                            if g.abs() > 1e-14 {
                                let _ = writeln!(
                                    out,
                                    "    [{}][{}][{}] = {}",
                                    a + 1,
                                    b + 1,
                                    c + 1,
                                    sci(g)
                                );
                            }
                        }
                    }
                }
                let _ = writeln!(out, "  div sigma along (e1, e2, e3):");
                let _ = writeln!(out, "    eq. (18)      {}", vec3(&v.div_closed_form));
                let _ = writeln!(out, "    moving frame  {}", vec3(&v.div_frame));
                let _ = writeln!(out, "    Cartesian     {}", vec3(&v.div_cartesian));
                let _ = writeln!(
                    out,
                    "  disagreement: {:.2e} absolute, {:.2e} relative",
                    v.abs_disagreement, v.rel_disagreement
                );
            }
            (Outcome::Ok(v), false) => {
                let d = v.div_frame;
                let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let _ = writeln!(
                    out,
                    "{:>10.4} {:>10.4} {:>14} {:>14} {:>14} {:>14} {:>10.2e}",
                    p.coords[0],
                    p.coords[1],
                    sci(v.theta),
                    sci(v.kappa1),
                    sci(v.kappa3),
                    sci(norm),
                    v.rel_disagreement
                );
            }
            (Outcome::Undefined { reason, .. }, true) => {
                let _ = writeln!(
                    out,
                    "\npoint {h} = {}, {z} = {}: UNDEFINED: {reason}",
                    p.coords[0], p.coords[1]
                );
            }
            (Outcome::Undefined { reason, .. }, false) => {
                let _ = writeln!(
                    out,
                    "{:>10.4} {:>10.4}   UNDEFINED: {reason}",
                    p.coords[0], p.coords[1]
                );
            }
        }
    }
    let _ = writeln!(out, "\n{}", verdict(report));
    out
}

/// Render the demo report.
pub fn demo_text(d: &DemoReport) -> String {
    let mut out = String::new();
    let s = &d.check;
    let _ = writeln!(
        out,
        "shearfree demo: split-bottom Couette cell, erfc foliation"
    );
    let _ = writeln!(out, "  omega(r, z) = {}", d.omega);
    let _ = writeln!(
        out,
        "  stress: P = rho g (H - z), tau = mu P, P' = P  (rho g = 1, mu = 0.4, H = 0.6)"
    );
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "eq. (18) check on a {} x {} grid, r in [{}, {}], z in [{}, {}]:",
        d.grid.a.n, d.grid.b.n, d.grid.a.start, d.grid.a.end, d.grid.b.start, d.grid.b.end
    );
    let _ = writeln!(
        out,
        "  points defined           {} of {}",
        s.points - s.undefined,
        s.points
    );
    let _ = writeln!(
        out,
        "  max |difference|         {:.2e}",
        s.max_abs_disagreement
    );
    let _ = writeln!(
        out,
        "  max relative difference  {:.2e}  (tol {:.0e})",
        s.max_rel_disagreement, s.tol
    );
    let _ = writeln!(
        out,
        "  (eq. (18) vs the moving-frame formula vs d_j sigma_ij of the 3D Cartesian field)"
    );
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "the frame along the centre of the shear zone, r = Rc(z):"
    );
    let _ = writeln!(
        out,
        "{:>8} {:>10} {:>14} {:>14} {:>14}",
        "z", "r", "theta", "kappa1", "kappa3"
    );
    for row in &d.center_line {
        let _ = writeln!(
            out,
            "{:>8.3} {:>10.5} {:>14} {:>14} {:>14}",
            row[0],
            row[1],
            sci(row[2]),
            sci(row[3]),
            sci(row[4])
        );
    }
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "{}",
        if s.agree {
            format!("verdict: AGREE - the three divergences agree to {:.1e} relative everywhere on the grid", s.max_rel_disagreement)
        } else {
            format!(
                "verdict: FAIL - {} undefined point(s), max relative difference {:.2e}",
                s.undefined, s.max_rel_disagreement
            )
        }
    );
    out
}
