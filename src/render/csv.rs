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
    let mut out = Vec::new();
    // Writing into memory cannot fail.
    let _ = write_residual_csv(&mut out, report, bars, "");
    String::from_utf8_lossy(&out).into_owned()
}

/// [`residual_csv`] streamed into `w` row by row, with `comment` (`#`
/// lines, e.g. what produced the file) after the header line.
pub fn write_residual_csv(
    w: &mut dyn std::io::Write,
    report: &ResidualReport,
    bars: Option<&[ErrorBars]>,
    comment: &str,
) -> std::io::Result<()> {
    let [h, z] = report.geometry.coordinate_names();
    let std_head = if bars.is_some() {
        "theta_std,kappa1_std,kappa3_std,R1_std,R2_std,R3_std,"
    } else {
        ""
    };
    writeln!(
        w,
        "{h},{z},status,theta,kappa1,kappa3,R1,R2,R3,norm,relative,P_prime,P,tau,{std_head}reason"
    )?;
    w.write_all(comment.as_bytes())?;
    // Rows are formatted in parallel blocks and written in order, a window
    // of blocks at a time (memory bounded by the window, not the report).
    const BLOCK: usize = 4096;
    const WINDOW: usize = 16 * BLOCK;
    use rayon::prelude::*;
    for (wi, window) in report.points.chunks(WINDOW).enumerate() {
        let texts: Vec<String> = window
            .par_chunks(BLOCK)
            .enumerate()
            .map(|(bi, block)| {
                let mut out = String::with_capacity(block.len() * 256);
                for (k, p) in block.iter().enumerate() {
                    let i = wi * WINDOW + bi * BLOCK + k;
                    let bar = bars.map(|b| b.get(i).copied().flatten());
                    residual_row(&mut out, p, bar);
                }
                out
            })
            .collect();
        for t in texts {
            w.write_all(t.as_bytes())?;
        }
    }
    Ok(())
}

/// Append `v` in the shortest form that reads back to the same f64.
#[inline]
fn num(out: &mut String, buf: &mut zmij::Buffer, v: f64) {
    out.push_str(buf.format(v));
}

/// Append `values`, each followed by a comma.
#[inline]
fn nums(out: &mut String, buf: &mut zmij::Buffer, values: &[f64]) {
    for v in values {
        num(out, buf, *v);
        out.push(',');
    }
}

/// One row of the residual CSV; `bar` is None without error bars, Some(None)
/// for a point without them.
fn residual_row(
    out: &mut String,
    p: &crate::kernel::residual::ResidualPoint,
    bar: Option<Option<crate::kernel::uncertainty::PointBars>>,
) {
    let mut buf = zmij::Buffer::new();
    let b = &mut buf;
    nums(out, b, &p.coords);
    let std_cells = |out: &mut String, b: &mut zmij::Buffer| match bar {
        None => {}
        Some(Some(bars)) => {
            nums(
                out,
                b,
                &[bars.frame.theta, bars.frame.kappa1, bars.frame.kappa3],
            );
            match bars.residual {
                Some(r) => nums(out, b, &r),
                None => out.push_str(",,,"),
            }
        }
        Some(None) => out.push_str(",,,,,,"),
    };
    match &p.outcome {
        Outcome::Ok(v) => {
            out.push_str("ok,");
            nums(out, b, &[v.theta, v.kappa1, v.kappa3]);
            nums(out, b, &v.residual);
            nums(out, b, &[v.norm]);
            if let Some(r) = v.relative {
                num(out, b, r);
            }
            out.push(',');
            nums(out, b, &v.stress);
            std_cells(out, b);
            out.push('\n');
        }
        Outcome::Undefined { reason, .. } => {
            out.push_str("undefined,,,,,,,,,,,,");
            std_cells(out, b);
            out.push('"');
            out.push_str(&reason.replace('"', "'"));
            out.push_str("\"\n");
        }
    }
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

/// The residual of a balance fit per point at the fitted values: R, |R| and
/// dR/dp for each free parameter (columns `dR1_dq`, ...); undefined points
/// have empty cells and their reason in the last column. `relative`: the
/// residual relative to the stress (R1/P', R2/tau, R3/P), columns `rR1`, ...
#[cfg(feature = "balance")]
pub fn balance_csv(
    geometry: crate::model::geometry::Geometry,
    points: &[[f64; 2]],
    rows: &[Result<crate::kernel::jacobian::ResidualJacobian, crate::error::Undefined>],
    names: &[&str],
    relative: bool,
) -> String {
    let [h, z] = geometry.coordinate_names();
    let r = if relative { "rR" } else { "R" };
    let mut head = format!("{h},{z},status,theta,{r}1,{r}2,{r}3,norm");
    for c in 1..=3 {
        for n in names {
            let _ = write!(head, ",d{r}{c}_d{n}");
        }
    }
    let mut out = format!("{head},reason\n");
    for (p, r) in points.iter().zip(rows) {
        match r {
            Ok(v) => {
                let norm = v.residual.iter().map(|x| x * x).sum::<f64>().sqrt();
                let _ = write!(
                    out,
                    "{:e},{:e},ok,{:e},{:e},{:e},{:e},{:e}",
                    p[0], p[1], v.theta, v.residual[0], v.residual[1], v.residual[2], norm
                );
                for row in &v.jacobian {
                    for x in &row[..names.len()] {
                        let _ = write!(out, ",{x:e}");
                    }
                }
                out.push_str(",\n");
            }
            Err(e) => {
                let empty = ",".repeat(5 + 3 * names.len());
                let _ = writeln!(
                    out,
                    "{:e},{:e},undefined{empty},\"{}\"",
                    p[0],
                    p[1],
                    e.to_string().replace('"', "'")
                );
            }
        }
    }
    out
}

fn cell(v: Option<f64>) -> String {
    v.map(|x| format!("{x:e}")).unwrap_or_default()
}

/// The family scan, one row per alpha.
pub fn family_scan_csv(results: &[crate::studies::family_scan::ScanResult]) -> String {
    let mut out = String::from(
        "alpha,fitted_exponent,expected_if_nonvanishing,fit_z0,fit_z1,leading_order_vanishes,max_slope_perturbation,regime\n",
    );
    for r in results {
        let _ = writeln!(
            out,
            "{:e},{},{:e},{:e},{:e},{},{:e},\"{}\"",
            r.alpha,
            cell(r.fitted_exponent),
            r.expected_if_nonvanishing,
            r.fit_range[0],
            r.fit_range[1],
            r.leading_order_vanishes
                .map(|b| b.to_string())
                .unwrap_or_default(),
            r.max_slope_perturbation,
            r.regime.replace('"', "'")
        );
    }
    out
}

/// The tension test, one row per alpha.
pub fn tension_csv(results: &[crate::studies::tension::TensionResult]) -> String {
    let mut out = String::from(
        "alpha,negative_fraction,min_required_pp,max_required_pp,points,straight,z0,z1\n",
    );
    for r in results {
        let _ = writeln!(
            out,
            "{:e},{},{},{},{},{},{:e},{:e}",
            r.alpha,
            cell(r.negative_fraction),
            cell(r.min_required_pp),
            cell(r.max_required_pp),
            r.points,
            r.straight,
            r.z_range[0],
            r.z_range[1]
        );
    }
    out
}

/// An Unger sweep, one row per filling height: the selected branch and
/// every branch that exists (empty cells where it does not).
pub fn unger_sweep_csv(rows: &[(f64, Option<crate::studies::dome::Selection>)]) -> String {
    let mut out = String::from(
        "height,branch,rc,fenistein_rc,apex_height,contact_height,open_torque,dome_torque,wall_torque\n",
    );
    for (h, s) in rows {
        match s {
            Some(s) => {
                let branch = s.branch.name();
                let _ = writeln!(
                    out,
                    "{h:e},{branch},{},{:e},{},{},{},{},{}",
                    cell(s.open.as_ref().map(|o| o.rc)),
                    crate::studies::unger::fenistein_rc(*h, s.rs),
                    cell(s.dome.as_ref().map(|d| d.apex_height)),
                    cell(s.wall.as_ref().map(|w| w.contact_height)),
                    cell(s.open.as_ref().map(|o| o.torque)),
                    cell(s.dome.as_ref().map(|d| d.torque)),
                    cell(s.wall.as_ref().map(|w| w.torque)),
                );
            }
            None => {
                let _ = writeln!(out, "{h:e},none,,,,,,,");
            }
        }
    }
    out
}

/// The check per point: the frame's angle and curvatures, the three
/// divergences (eq. (18), moving frame, Cartesian; components along e1, e2,
/// e3), the disagreement and the digits lost; undefined points have empty
/// cells and their reason in the last column.
pub fn check_csv(report: &crate::kernel::check::CheckReport) -> String {
    let [h, z] = report.geometry.coordinate_names();
    let mut out = format!(
        "{h},{z},status,theta,kappa1,kappa3,eq18_1,eq18_2,eq18_3,frame_1,frame_2,frame_3,cartesian_1,cartesian_2,cartesian_3,abs_disagreement,rel_disagreement,max_digits_lost,ill_conditioned,reason\n"
    );
    for p in &report.points {
        match &p.outcome {
            Outcome::Ok(v) => {
                let _ = write!(
                    out,
                    "{:e},{:e},ok,{:e},{:e},{:e}",
                    p.coords[0], p.coords[1], v.theta, v.kappa1, v.kappa3
                );
                for d in [v.div_closed_form, v.div_frame, v.div_cartesian] {
                    for x in d {
                        let _ = write!(out, ",{x:e}");
                    }
                }
                let lost = v.digits_lost.iter().cloned().fold(0.0f64, f64::max);
                let _ = writeln!(
                    out,
                    ",{:e},{:e},{lost:e},{},",
                    v.abs_disagreement, v.rel_disagreement, v.ill_conditioned
                );
            }
            Outcome::Undefined { reason, .. } => {
                let _ = writeln!(
                    out,
                    "{:e},{:e},undefined{}\"{}\"",
                    p.coords[0],
                    p.coords[1],
                    ",".repeat(17),
                    reason.replace('"', "'")
                );
            }
        }
    }
    out
}

/// Every node of a `measure` report: status, frame, P, the departures, mu
/// and nu with their standard deviations, and the measured balance.
pub fn measure_csv(r: &crate::studies::measure::MeasureReport) -> String {
    let [hn, zn] = r.geometry.coordinate_names();
    let mut s = format!(
        "{hn},{zn},status,theta,theta_std,omega,P,s12_over_p,s12_over_p_std,s13_over_p,s13_over_p_std,s22_minus_s33_over_p,s22_minus_s33_over_p_std,mu,mu_std,nu,nu_std,balance_{hn},balance_2,balance_z\n"
    );
    for (p, b) in r.points.iter().zip(&r.balance_points) {
        let [h, z] = p.coords;
        let bal = b.map_or(",,".to_string(), |b| format!("{},{},{}", b[0], b[1], b[2]));
        match p.outcome.values() {
            Some(v) => s.push_str(&format!(
                "{h},{z},ok,{},{},{},{},{},{},{},{},{},{},{},{},{},{},{bal}\n",
                v.theta,
                v.theta_std,
                v.omega,
                v.p,
                v.departures[0],
                v.departures_std[0],
                v.departures[1],
                v.departures_std[1],
                v.departures[2],
                v.departures_std[2],
                v.mu,
                v.mu_std,
                v.nu,
                v.nu_std
            )),
            None => s.push_str(&format!("{h},{z},undefined,,,,,,,,,,,,,,,{bal}\n")),
        }
    }
    s
}

/// The level curves of `small-theta`: one row per point, the curve's index
/// and start, and which equation drew it (`eq:res`, the small-angle
/// solution, or `eq:full`, the full equation solved by characteristics).
pub fn small_theta_csv(
    rep: &crate::studies::small_theta::SmallThetaReport,
    full: &crate::studies::small_theta::FullComparison,
) -> String {
    let mut s = String::from("curve,equation,x0,z0,x,z\n");
    for (i, c) in rep.curves.iter().enumerate() {
        let [x0, z0] = c.curve.start;
        for [x, z] in &c.curve.points {
            s.push_str(&format!("{i},eq:res,{x0},{z0},{x},{z}\n"));
        }
    }
    for (i, c) in full.curves.iter().enumerate() {
        let [x0, z0] = c.start;
        for [x, z] in &c.full {
            s.push_str(&format!("{i},eq:full,{x0},{z0},{x},{z}\n"));
        }
    }
    s
}

/// The table of Fenistein's per-height fits: z, Rc, W with errors, the
/// plateaus, the residual RMS, and the smooth polynomials at that height.
#[cfg(feature = "balance")]
pub fn erfc_model_csv(m: &crate::studies::fenistein::ErfcModel) -> String {
    let mut s = String::from("z,rc,rc_std,w,w_std,a,b,rms,points,rc_smooth,w_smooth\n");
    for f in &m.heights {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{}",
            f.z,
            f.rc,
            f.rc_std,
            f.w,
            f.w_std,
            f.a,
            f.b,
            f.rms,
            f.points,
            m.rc.at(f.z),
            m.w.at(f.z)
        );
    }
    s
}
