//! CSV tables: a header line, then one row per point, as numpy.loadtxt and
//! pandas.read_csv read them.

use crate::kernel::outcome::Outcome;
use crate::kernel::residual::ResidualReport;
use crate::kernel::uncertainty::ErrorBars;
use std::fmt::Write;

/// The report as CSV: a header line, then one row per point; undefined points
/// have empty value cells and their reason in the last column. With error
/// bars (data foliations), `*_std` columns follow the values.
pub fn residual_csv(report: &ResidualReport, bars: Option<&[ErrorBars]>) -> String {
    let [h, z] = report.geometry.coordinate_names();
    let std_head = if bars.is_some() {
        "theta_std,kappa1_std,kappa3_std,R1_std,R2_std,R3_std,"
    } else {
        ""
    };
    let mut out =
        format!("{h},{z},status,theta,kappa1,kappa3,R1,R2,R3,norm,relative,{std_head}reason\n");
    for (i, p) in report.points.iter().enumerate() {
        let std_cells = match bars {
            None => String::new(),
            Some(b) => match b.get(i).copied().flatten() {
                Some(b) => {
                    let r = b.residual.map(|r| r.map(|x| format!("{x:e}")));
                    let [r1, r2, r3] = r.unwrap_or_default();
                    format!(
                        "{:e},{:e},{:e},{r1},{r2},{r3},",
                        b.frame.theta, b.frame.kappa1, b.frame.kappa3
                    )
                }
                None => ",,,,,,".into(),
            },
        };
        match &p.outcome {
            Outcome::Ok(v) => {
                let rel = v.relative.map(|r| format!("{r:e}")).unwrap_or_default();
                let _ = writeln!(
                    out,
                    "{:e},{:e},ok,{:e},{:e},{:e},{:e},{:e},{:e},{:e},{rel},{std_cells}",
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
                    "{:e},{:e},undefined,,,,,,,,,{std_cells}\"{}\"",
                    p.coords[0],
                    p.coords[1],
                    reason.replace('"', "'")
                );
            }
        }
    }
    out
}

/// Every node of a fit: coordinates, data, fit, status, and theta, kappa1,
/// kappa3 with their standard deviations where the frame is defined.
pub fn fit_csv(report: &crate::studies::fit::FitReport) -> String {
    let [h, z] = report.summary.geometry.coordinate_names();
    let mut out =
        format!("{h},{z},data,fitted,status,theta,theta_std,kappa1,kappa1_std,kappa3,kappa3_std\n");
    for n in &report.nodes {
        let frame = match n.frame {
            Some(f) => f.map(|x| format!("{x:e}")).join(","),
            None => ",,,,,".into(),
        };
        let _ = writeln!(
            out,
            "{:e},{:e},{:e},{:e},{},{frame}",
            n.coords[0], n.coords[1], n.data, n.fitted, n.status
        );
    }
    out
}
