//! CSV tables: a header line, then one row per point, as numpy.loadtxt and
//! pandas.read_csv read them.

use crate::kernel::outcome::Outcome;
use crate::kernel::residual::ResidualReport;
use std::fmt::Write;

/// The report as CSV: a header line, then one row per point; undefined points
/// have empty value cells and their reason in the last column.
pub fn residual_csv(report: &ResidualReport) -> String {
    let [h, z] = report.geometry.coordinate_names();
    let mut out = format!("{h},{z},status,theta,kappa1,kappa3,R1,R2,R3,norm,relative,reason\n");
    for p in &report.points {
        match &p.outcome {
            Outcome::Ok(v) => {
                let rel = v.relative.map(|r| format!("{r:e}")).unwrap_or_default();
                let _ = writeln!(
                    out,
                    "{:e},{:e},ok,{:e},{:e},{:e},{:e},{:e},{:e},{:e},{rel},",
                    p.coords[0],
                    p.coords[1],
                    v.theta,
                    v.kappa1,
                    v.kappa3,
                    v.residual[0],
                    v.residual[1],
                    v.residual[2],
                    v.norm
                );
            }
            Outcome::Undefined { reason, .. } => {
                let _ = writeln!(
                    out,
                    "{:e},{:e},undefined,,,,,,,,,\"{}\"",
                    p.coords[0],
                    p.coords[1],
                    reason.replace('"', "'")
                );
            }
        }
    }
    out
}
