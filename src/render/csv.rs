//! CSV tables: a header line, then one row per point, as
//! `numpy.genfromtxt(f, names=True, delimiter=',', comments='#')` and
//! `pandas.read_csv(f, comment='#')` read them. Per-point tables have a
//! `status` (`ok` or `undefined`) and a numeric `status_code` (0, or
//! [`Undefined::code`], named by [`Undefined::KINDS`]) after the coordinates,
//! and the reason of an undefined point in the last column as plain text
//! without the delimiter, quotes or `#` ([`text_cell`]), since neither reader
//! takes quoted fields alike.

use crate::error::Undefined;
use crate::kernel::outcome::Outcome;
use crate::kernel::residual::{ResidualReport, ResidualValues};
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
    w: &mut (dyn std::io::Write + Send),
    report: &ResidualReport,
    bars: Option<&[ErrorBars]>,
    comment: &str,
) -> std::io::Result<()> {
    let mut csv = ResidualCsv::new(report.geometry, bars.is_some());
    csv.write_header(w, comment)?;
    // A window at a time: memory bounded by the window, not the report.
    let len = crate::kernel::residual::stream_window();
    for (wi, window) in report.points.chunks(len).enumerate() {
        csv.write_rows(w, wi * len, window.len(), bars, |k| {
            let p = &window[k];
            let v = match &p.outcome {
                Outcome::Ok(v) => Ok(v),
                Outcome::Undefined { detail, .. } => Err(detail),
            };
            (p.coords, v)
        })?;
    }
    csv.finish(w)
}

/// The residual CSV written window by window, for points that are never
/// held all at once ([`crate::kernel::residual::stream_residual`]): the
/// rows of a window are formatted in parallel blocks into buffers kept from
/// one window to the next, while the previous window's rows are written
/// (so the copy into the file overlaps the formatting). Call
/// [`ResidualCsv::finish`] after the last window.
pub struct ResidualCsv {
    geometry: crate::model::geometry::Geometry,
    with_bars: bool,
    /// The blocks being formatted.
    fill: Vec<Vec<u8>>,
    /// The previous window's blocks, formatted and not yet written.
    ready: Vec<Vec<u8>>,
    /// How many of `ready` hold rows.
    ready_n: usize,
}

/// Rows per formatting block.
const ROW_BLOCK: usize = 4096;

impl ResidualCsv {
    /// A writer for `geometry`'s coordinates, with the `*_std` columns when
    /// `with_bars`.
    pub fn new(geometry: crate::model::geometry::Geometry, with_bars: bool) -> Self {
        ResidualCsv {
            geometry,
            with_bars,
            fill: Vec::new(),
            ready: Vec::new(),
            ready_n: 0,
        }
    }

    /// The header line, then `comment`.
    pub fn write_header(
        &self,
        w: &mut (dyn std::io::Write + Send),
        comment: &str,
    ) -> std::io::Result<()> {
        let [h, z] = self.geometry.coordinate_names();
        let std_head = if self.with_bars {
            "theta_std,kappa1_std,kappa3_std,R1_std,R2_std,R3_std,"
        } else {
            ""
        };
        writeln!(
            w,
            "{h},{z},status,status_code,theta,kappa1,kappa3,R1,R2,R3,norm,relative,P_prime,P,tau,{std_head}reason"
        )?;
        w.write_all(comment.as_bytes())
    }

    /// `rows` rows, the first of which is point `first` (its index into
    /// `bars`; the `*_std` cells are empty where `bars` has nothing);
    /// `row(k)` gives the coordinates and values of the k-th row. They are
    /// written by the next call or by [`ResidualCsv::finish`].
    pub fn write_rows<'a>(
        &mut self,
        w: &mut (dyn std::io::Write + Send),
        first: usize,
        rows: usize,
        bars: Option<&[ErrorBars]>,
        row: impl Fn(usize) -> ([f64; 2], Result<&'a ResidualValues, &'a Undefined>) + Sync,
    ) -> std::io::Result<()> {
        use rayon::prelude::*;
        let n = rows.div_ceil(ROW_BLOCK);
        if self.fill.len() < n {
            self.fill.resize_with(n, Vec::new);
        }
        let with_bars = self.with_bars;
        let ready = &self.ready[..self.ready_n];
        let fill = &mut self.fill[..n];
        let (written, ()) = rayon::join(
            || ready.iter().try_for_each(|b| w.write_all(b)),
            || {
                fill.par_iter_mut().enumerate().for_each(|(bi, out)| {
                    out.clear();
                    let mut buf = zmij::Buffer::new();
                    for k in bi * ROW_BLOCK..rows.min((bi + 1) * ROW_BLOCK) {
                        let i = first + k;
                        let bar = with_bars.then(|| crate::kernel::uncertainty::bars_at(bars, i));
                        let (coords, values) = row(k);
                        residual_row(out, &mut buf, coords, values, bar);
                    }
                })
            },
        );
        written?;
        std::mem::swap(&mut self.fill, &mut self.ready);
        self.ready_n = n;
        Ok(())
    }

    /// Write the rows of the last window.
    pub fn finish(&mut self, w: &mut (dyn std::io::Write + Send)) -> std::io::Result<()> {
        let ready = &self.ready[..self.ready_n];
        ready.iter().try_for_each(|b| w.write_all(b))?;
        self.ready_n = 0;
        Ok(())
    }
}

/// Append `v` in the shortest form that reads back to the same f64.
#[inline]
fn num(out: &mut Vec<u8>, buf: &mut zmij::Buffer, v: f64) {
    out.extend_from_slice(buf.format(v).as_bytes());
}

/// Append `values`, each followed by a comma.
#[inline]
fn nums(out: &mut Vec<u8>, buf: &mut zmij::Buffer, values: &[f64]) {
    for v in values {
        num(out, buf, *v);
        out.push(b',');
    }
}

/// Text written into a row as one plain cell: `,` becomes `;`, `"` becomes
/// `'`, `#` becomes `no.` and a line break a space, so that no reader splits
/// it, quotes it or takes the rest of the row for a comment.
struct PlainCell<'a>(&'a mut Vec<u8>);

impl std::fmt::Write for PlainCell<'_> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        for b in s.bytes() {
            match b {
                b',' => self.0.push(b';'),
                b'"' => self.0.push(b'\''),
                b'#' => self.0.extend_from_slice(b"no."),
                b'\n' | b'\r' => self.0.push(b' '),
                _ => self.0.push(b),
            }
        }
        Ok(())
    }
}

/// `text` as one plain CSV cell (see [`PlainCell`]).
pub fn text_cell(text: &str) -> String {
    let mut out = Vec::with_capacity(text.len());
    let _ = write!(PlainCell(&mut out), "{text}");
    String::from_utf8_lossy(&out).into_owned()
}

/// One row of the residual CSV; `bar` is None without error bars, Some(None)
/// for a point without them.
fn residual_row(
    out: &mut Vec<u8>,
    b: &mut zmij::Buffer,
    coords: [f64; 2],
    values: Result<&ResidualValues, &Undefined>,
    bar: Option<Option<crate::kernel::uncertainty::PointBars>>,
) {
    nums(out, b, &coords);
    let std_cells = |out: &mut Vec<u8>, b: &mut zmij::Buffer| match bar {
        None => {}
        Some(Some(bars)) => {
            nums(
                out,
                b,
                &[bars.frame.theta, bars.frame.kappa1, bars.frame.kappa3],
            );
            match bars.residual {
                Some(r) => nums(out, b, &r),
                None => out.extend_from_slice(b",,,"),
            }
        }
        Some(None) => out.extend_from_slice(b",,,,,,"),
    };
    match values {
        Ok(v) => {
            out.extend_from_slice(b"ok,0,");
            nums(out, b, &[v.theta, v.kappa1, v.kappa3]);
            nums(out, b, &v.residual);
            nums(out, b, &[v.norm]);
            if let Some(r) = v.relative {
                num(out, b, r);
            }
            out.push(b',');
            nums(out, b, &v.stress);
            std_cells(out, b);
            out.push(b'\n');
        }
        Err(reason) => {
            out.extend_from_slice(b"undefined,");
            out.extend_from_slice(reason.code().to_string().as_bytes());
            out.extend_from_slice(b",,,,,,,,,,,,");
            std_cells(out, b);
            let _ = write!(PlainCell(out), "{reason}");
            out.push(b'\n');
        }
    }
}

/// Every node of a fit: coordinates, data, fit, status, and theta, kappa1,
/// kappa3 with their standard deviations where the frame is defined.
pub fn fit_csv(report: &crate::studies::fit::FitReport) -> String {
    let [h, z] = report.summary.geometry.coordinate_names();
    let mut out =
        format!("{h},{z},data,fitted,status,status_code,theta,theta_std,kappa1,kappa1_std,kappa3,kappa3_std\n");
    for n in &report.nodes {
        let frame = match n.frame {
            Some(f) => f.map(|x| format!("{x:e}")).join(","),
            None => ",,,,,".into(),
        };
        let _ = writeln!(
            out,
            "{:e},{:e},{:e},{:e},{},{},{frame}",
            n.coords[0], n.coords[1], n.data, n.fitted, n.status, n.status_code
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
    let mut head = format!("{h},{z},status,status_code,theta,{r}1,{r}2,{r}3,norm");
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
                    "{:e},{:e},ok,0,{:e},{:e},{:e},{:e},{:e}",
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
                    "{:e},{:e},undefined,{}{empty},{}",
                    p[0],
                    p[1],
                    e.code(),
                    text_cell(&e.to_string())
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
            "{:e},{},{:e},{:e},{:e},{},{:e},{}",
            r.alpha,
            cell(r.fitted_exponent),
            r.expected_if_nonvanishing,
            r.fit_range[0],
            r.fit_range[1],
            r.leading_order_vanishes
                .map(|b| b.to_string())
                .unwrap_or_default(),
            r.max_slope_perturbation,
            text_cell(&r.regime)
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
        "{h},{z},status,status_code,theta,kappa1,kappa3,eq18_1,eq18_2,eq18_3,frame_1,frame_2,frame_3,cartesian_1,cartesian_2,cartesian_3,abs_disagreement,rel_disagreement,max_digits_lost,ill_conditioned,reason\n"
    );
    for p in &report.points {
        match &p.outcome {
            Outcome::Ok(v) => {
                let _ = write!(
                    out,
                    "{:e},{:e},ok,0,{:e},{:e},{:e}",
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
            Outcome::Undefined { reason, detail } => {
                let _ = writeln!(
                    out,
                    "{:e},{:e},undefined,{}{}{}",
                    p.coords[0],
                    p.coords[1],
                    detail.code(),
                    ",".repeat(17),
                    text_cell(reason)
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
        "{hn},{zn},status,status_code,theta,theta_std,omega,P,s12_over_p,s12_over_p_std,s13_over_p,s13_over_p_std,s22_minus_s33_over_p,s22_minus_s33_over_p_std,mu,mu_std,nu,nu_std,balance_{hn},balance_2,balance_z,reason\n"
    );
    for (p, b) in r.points.iter().zip(&r.balance_points) {
        let [h, z] = p.coords;
        let bal = b.map_or(",,".to_string(), |b| format!("{},{},{}", b[0], b[1], b[2]));
        match &p.outcome {
            Outcome::Ok(v) => s.push_str(&format!(
                "{h},{z},ok,0,{},{},{},{},{},{},{},{},{},{},{},{},{},{},{bal},\n",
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
            Outcome::Undefined { reason, detail } => s.push_str(&format!(
                "{h},{z},undefined,{},,,,,,,,,,,,,,,{bal},{}\n",
                detail.code(),
                text_cell(reason)
            )),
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

/// Coarse-grained particle fields, one row a node: the coordinates (`x` or
/// `r`, and `z`), every field, then a `NAME_std` column (time-block standard
/// error) for each field that has one; `#` lines first say how the table
/// was made (`comments`). NaN is written `nan`.
#[cfg(feature = "particles")]
pub fn coarse_grained_csv(cg: &crate::particles::CoarseGrained, comments: &[String]) -> String {
    let g = cg.geometry;
    let mut out = Vec::new();
    for c in comments {
        out.extend_from_slice(format!("# {c}\n").as_bytes());
    }
    let [hname, zname] = g.coordinate_names();
    let mut header = vec![hname.to_string(), zname.to_string()];
    header.extend(cg.fields.iter().map(|f| f.name(g)));
    let with_error: Vec<usize> = match &cg.errors {
        Some(_) => (0..cg.fields.len())
            .filter(|&f| cg.fields[f].has_error())
            .collect(),
        None => Vec::new(),
    };
    header.extend(
        with_error
            .iter()
            .map(|&f| format!("{}_std", cg.fields[f].name(g))),
    );
    out.extend_from_slice(header.join(",").as_bytes());
    out.push(b'\n');
    let mut buf = zmij::Buffer::new();
    let mut cell = |out: &mut Vec<u8>, v: f64| {
        if v.is_finite() {
            num(out, &mut buf, v);
        } else {
            out.extend_from_slice(b"nan");
        }
    };
    for i in 0..cg.grid.h.n {
        for j in 0..cg.grid.z.n {
            let node = cg.grid.index(i, j);
            cell(&mut out, cg.grid.h.node(i));
            out.push(b',');
            cell(&mut out, cg.grid.z.node(j));
            for v in &cg.values {
                out.push(b',');
                cell(&mut out, v[node]);
            }
            if let Some(e) = &cg.errors {
                for &f in &with_error {
                    out.push(b',');
                    cell(&mut out, e[f][node]);
                }
            }
            out.push(b'\n');
        }
    }
    String::from_utf8(out).unwrap_or_default()
}
