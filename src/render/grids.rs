//! The [`GridDataset`] of each gridded report: which variables a check, a
//! residual map, a fit or a coarse-graining writes, with their names, long names, units and
//! error bars. Every gridded format (`.npz`, netCDF, VTK) is written from
//! these.

use crate::error::{Error, Result};
use crate::kernel::check::{CheckReport, PointValues};
use crate::kernel::outcome::Outcome;
use crate::kernel::residual::{ResidualReport, ResidualValues};
use crate::kernel::uncertainty::ErrorBars;
use crate::model::points::Grid;
use crate::render::dataset::{GridAxis, GridDataset, GridStatus, Units};
use crate::studies::fit::FitReport;

#[cfg(feature = "particles")]
use crate::particles::CoarseGrained;

/// The per-point quantities of a frame, a check and a residual, by the name
/// every output gives them (CSV columns, netCDF and VTK variables, Python
/// keys): (name, long name, units in the symbols of [`Units::render`]).
pub const POINT_VARIABLES: [(&str, &str, &str); 16] = [
    ("theta", "angle of e1 with the z axis", "rad"),
    ("kappa1", "d theta / dx^1 (curvature of the sheets)", "L-1"),
    ("kappa3", "d theta / dx^3", "L-1"),
    ("P_prime", "normal stress P' along e1", "rho_g L"),
    ("P", "normal stress P along e2 and e3", "rho_g L"),
    ("tau", "shear stress tau (the e2 e3 component)", "rho_g L"),
    ("R1", "residual div sigma - F along e1", "rho_g"),
    ("R2", "residual div sigma - F along e2", "rho_g"),
    ("R3", "residual div sigma - F along e3", "rho_g"),
    ("R", "residual div sigma - F along (e1, e2, e3)", "rho_g"),
    ("norm", "|R|", "rho_g"),
    ("relative", "|R| / (rho g)", "1"),
    (
        "e1",
        "unit vector along the sheets, in the (h, phi or y, z) basis",
        "1",
    ),
    (
        "e2",
        "unit vector along the flow, in the (h, phi or y, z) basis",
        "1",
    ),
    (
        "e3",
        "unit normal of the sheets, in the (h, phi or y, z) basis",
        "1",
    ),
    (
        "connection",
        "connection coefficients e_c . (grad_{e_a} e_b)",
        "L-1",
    ),
];

/// The long name and units of a quantity of [`POINT_VARIABLES`].
pub fn point_variable(name: &str) -> Option<(&'static str, &'static str)> {
    POINT_VARIABLES
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|&(_, long, units)| (long, units))
}

/// Add the quantity `name` of [`POINT_VARIABLES`] with its long name and units.
fn push_point_variable(ds: &mut GridDataset, name: &str, values: Vec<f64>) {
    let (long, units) = point_variable(name).unwrap_or(("", "1"));
    ds.push(name, long, units, values);
}

/// The coarse-grained fields and their time-block errors, with the kernel,
/// the snapshots and the correlation length as global attributes.
#[cfg(feature = "particles")]
pub fn coarse_grained(cg: &CoarseGrained, units: Units) -> GridDataset {
    let g = cg.grid;
    let [hname, zname] = cg.geometry.coordinate_names();
    let axes = [
        GridAxis {
            name: hname,
            nodes: (0..g.h.n).map(|i| g.h.node(i)).collect(),
        },
        GridAxis {
            name: zname,
            nodes: (0..g.z.n).map(|j| g.z.node(j)).collect(),
        },
    ];
    let mut ds = GridDataset::new(cg.geometry, axes, units, "coarse-grained DEM fields");
    for (f, v) in cg.fields.iter().zip(&cg.values) {
        ds.push(
            &f.name(cg.geometry),
            &f.long_name(cg.geometry),
            f.unit(),
            v.clone(),
        );
    }
    if let Some(errors) = &cg.errors {
        for (f, e) in cg.fields.iter().zip(errors) {
            if f.has_error() {
                ds.push_error(&f.name(cg.geometry), e.clone());
            }
        }
    }
    let mut attr = |k: &str, v: String| ds.attributes.push((k.to_string(), v));
    attr(
        "unit_symbols",
        "M and T: the dump's mass and time units".into(),
    );
    attr("snapshots", cg.snapshots.to_string());
    attr(
        "timesteps",
        format!("{} to {}", cg.timesteps[0], cg.timesteps[1]),
    );
    attr("correlation_length", cg.correlation_length.to_string());
    attr(
        "errors",
        match cg.blocks {
            Some(b) => format!(
                "delete-one jackknife over {} time blocks of {} snapshot(s), plateau {:?}",
                b.blocks, b.snapshots_per_block, b.plateau
            ),
            None => "none (one snapshot)".into(),
        },
    );
    ds
}

/// The residual map of a `--grid`: theta, kappa1, kappa3, the stress
/// (P', P, tau), R1..R3, |R| (and |R| / rho g), with the error bars of a
/// data foliation and the status of every node.
pub fn residual(
    rep: &ResidualReport,
    bars: Option<&[ErrorBars]>,
    grid: &Grid,
    units: Units,
) -> Result<GridDataset> {
    let axes = grid_axes(rep.geometry, grid, rep.points.len())?;
    let mut ds = GridDataset::new(rep.geometry, axes, units, "force-balance residual");
    let column = |f: &dyn Fn(&ResidualValues) -> f64| -> Vec<f64> {
        rep.points
            .iter()
            .map(|p| p.outcome.values().map_or(f64::NAN, f))
            .collect()
    };
    type Value = fn(&ResidualValues) -> f64;
    let fields: [(&str, Value); 11] = [
        ("theta", |v| v.theta),
        ("kappa1", |v| v.kappa1),
        ("kappa3", |v| v.kappa3),
        ("P_prime", |v| v.stress[0]),
        ("P", |v| v.stress[1]),
        ("tau", |v| v.stress[2]),
        ("R1", |v| v.residual[0]),
        ("R2", |v| v.residual[1]),
        ("R3", |v| v.residual[2]),
        ("norm", |v| v.norm),
        ("relative", |v| v.relative.unwrap_or(f64::NAN)),
    ];
    for (name, f) in fields {
        push_point_variable(&mut ds, name, column(&f));
    }
    if let Some(b) = bars {
        let std = |f: &dyn Fn(&crate::kernel::uncertainty::PointBars) -> Option<f64>| {
            b.iter()
                .map(|p| p.as_ref().and_then(f).unwrap_or(f64::NAN))
                .collect::<Vec<_>>()
        };
        ds.push_error("theta", std(&|p| Some(p.frame.theta)));
        ds.push_error("kappa1", std(&|p| Some(p.frame.kappa1)));
        ds.push_error("kappa3", std(&|p| Some(p.frame.kappa3)));
        for (k, name) in ["R1", "R2", "R3"].into_iter().enumerate() {
            if b.iter().flatten().any(|p| p.residual.is_some()) {
                ds.push_error(name, std(&|p| p.residual.map(|r| r[k])));
            }
        }
    }
    ds.status = Some(status(rep.points.iter().map(|p| &p.outcome)));
    ds.validate()?;
    Ok(ds)
}

/// The check of eq. (18) on a `--grid`: theta, kappa1, kappa3, the three
/// divergences (eq. (18), the moving frame, the Cartesian field) and their
/// relative disagreement, with the status of every node.
pub fn check(rep: &CheckReport, grid: &Grid, units: Units) -> Result<GridDataset> {
    let axes = grid_axes(rep.geometry, grid, rep.points.len())?;
    let mut ds = GridDataset::new(rep.geometry, axes, units, "check of eq. (18)");
    let column = |f: &dyn Fn(&PointValues) -> f64| -> Vec<f64> {
        rep.points
            .iter()
            .map(|p| p.outcome.values().map_or(f64::NAN, |v| f(v)))
            .collect()
    };
    push_point_variable(&mut ds, "theta", column(&|v| v.theta));
    push_point_variable(&mut ds, "kappa1", column(&|v| v.kappa1));
    push_point_variable(&mut ds, "kappa3", column(&|v| v.kappa3));
    type Divergence = fn(&PointValues) -> [f64; 3];
    let methods: [(&str, &str, Divergence); 3] = [
        ("div_eq18", "eq. (18)", |v| v.div_closed_form),
        ("div_frame", "the moving-frame formula", |v| v.div_frame),
        ("div_cartesian", "the Cartesian divergence", |v| {
            v.div_cartesian
        }),
    ];
    for (name, how, f) in methods {
        for k in 0..3 {
            ds.push(
                &format!("{name}_{}", k + 1),
                &format!("div sigma along e{} by {how}", k + 1),
                "S L-1",
                column(&|v| f(v)[k]),
            );
        }
    }
    ds.push(
        "rel_disagreement",
        "largest relative disagreement between the three divergences",
        "1",
        column(&|v| v.rel_disagreement),
    );
    ds.attributes.push((
        "unit_symbols".into(),
        "S: the unit of the stress formulas".into(),
    ));
    ds.status = Some(status(rep.points.iter().map(|p| &p.outcome)));
    ds.validate()?;
    Ok(ds)
}

/// The node axes of a grid whose nodes are the report's `points`.
fn grid_axes(
    geometry: crate::model::geometry::Geometry,
    grid: &Grid,
    points: usize,
) -> Result<[GridAxis; 2]> {
    if grid.a.n * grid.b.n != points {
        return Err(Error::Invalid(format!(
            "gridded output: {points} points for a grid of {} x {} nodes (the grid alone is mapped)",
            grid.a.n, grid.b.n
        )));
    }
    let [hname, zname] = geometry.coordinate_names();
    let nodes = |a: &crate::model::points::Axis| (0..a.n).map(|i| a.value(i)).collect();
    Ok([
        GridAxis {
            name: hname,
            nodes: nodes(&grid.a),
        },
        GridAxis {
            name: zname,
            nodes: nodes(&grid.b),
        },
    ])
}

/// The status codes of per-point outcomes.
fn status<'a, T: 'a>(outcomes: impl Iterator<Item = &'a Outcome<T>>) -> GridStatus {
    GridStatus {
        codes: outcomes
            .map(|o| match o {
                Outcome::Ok(_) => 0,
                Outcome::Undefined { detail, .. } => detail.code(),
            })
            .collect(),
    }
}

/// The P-spline fit of gridded samples on their own nodes: the data, the
/// fit, theta, kappa1, kappa3 with their error bars, and the status (nodes
/// without a sample hold NaN, with the status `outside_data`). Scattered
/// samples have no grid, and are an error.
pub fn fit(rep: &FitReport, units: Units) -> Result<GridDataset> {
    let s = &rep.summary;
    let Some([nh, nz]) = s.grid else {
        return Err(Error::Invalid(
            "gridded output of a fit: the samples are scattered, with no grid of their own".into(),
        ));
    };
    let axis = |k: usize| -> Vec<f64> {
        let mut v: Vec<f64> = rep.nodes.iter().map(|n| n.coords[k]).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let (h, z) = (axis(0), axis(1));
    if h.len() != nh || z.len() != nz {
        return Err(Error::Invalid(format!(
            "gridded output of a fit: the samples span {} x {} node coordinates, not the grid's {nh} x {nz} (a whole line without samples)",
            h.len(),
            z.len()
        )));
    }
    let [hname, zname] = s.geometry.coordinate_names();
    let axes = [
        GridAxis {
            name: hname,
            nodes: h.clone(),
        },
        GridAxis {
            name: zname,
            nodes: z.clone(),
        },
    ];
    let mut ds = GridDataset::new(s.geometry, axes, units, "P-spline fit of omega");
    let at = |c: [f64; 2]| -> Option<usize> {
        let i = h.binary_search_by(|v| v.total_cmp(&c[0])).ok()?;
        let j = z.binary_search_by(|v| v.total_cmp(&c[1])).ok()?;
        Some(i * nz + j)
    };
    let mut cols = vec![vec![f64::NAN; nh * nz]; 8];
    let mut codes = vec![outside_data_code(); nh * nz];
    for n in &rep.nodes {
        let Some(k) = at(n.coords) else { continue };
        cols[0][k] = n.data;
        cols[1][k] = n.fitted;
        if let Some(f) = n.frame {
            for (c, v) in f.iter().enumerate() {
                cols[2 + c][k] = *v;
            }
        }
        codes[k] = n.status_code;
    }
    let mut cols = cols.into_iter();
    let mut next = || cols.next().unwrap_or_default();
    // The names of the fit's CSV columns.
    ds.push("data", "omega as sampled", "1", next());
    ds.push("fitted", "omega of the P-spline fit", "1", next());
    for name in ["theta", "kappa1", "kappa3"] {
        let (value, std) = (next(), next());
        push_point_variable(&mut ds, name, value);
        ds.push_error(name, std);
    }
    ds.status = Some(GridStatus { codes });
    let missing = rep.summary.missing.to_string();
    ds.attributes.extend([
        ("source_file".to_string(), s.source.clone()),
        ("noise".to_string(), s.noise.to_string()),
        ("nodes_without_sample".to_string(), missing),
    ]);
    ds.validate()?;
    Ok(ds)
}

/// The status code of a node outside the data (or without a sample).
fn outside_data_code() -> u8 {
    crate::error::Undefined::KINDS
        .iter()
        .find(|(_, name)| *name == "outside_data")
        .map_or(u8::MAX, |&(code, _)| code)
}

/// The measured stress on its grid (`measure`): theta, omega, P, the three
/// departures from `eq:stressr` over P, mu and nu with their error bars,
/// and |div sigma - F| of the smoothed stress by component, with the status
/// of every node.
pub fn measure(
    rep: &crate::studies::measure::MeasureReport,
    grid: &Grid,
    units: Units,
) -> Result<GridDataset> {
    use crate::studies::measure::MeasuredPoint;
    let axes = grid_axes(rep.geometry, grid, rep.points.len())?;
    let mut ds = GridDataset::new(
        rep.geometry,
        axes,
        units,
        "measured stress in the SFS frame",
    );
    let column = |f: &dyn Fn(&MeasuredPoint) -> f64| -> Vec<f64> {
        rep.points
            .iter()
            .map(|p| p.outcome.values().map_or(f64::NAN, f))
            .collect()
    };
    push_point_variable(&mut ds, "theta", column(&|v| v.theta));
    ds.push_error("theta", column(&|v| v.theta_std));
    ds.push(
        "omega",
        "omega of the velocity field",
        "1",
        column(&|v| v.omega),
    );
    ds.push(
        "P",
        "normal stress P = s33 in the SFS frame",
        "S",
        column(&|v| v.p),
    );
    let departures = [
        ("s12_over_p", "s12 / P (eq:stressr: 0)"),
        ("s13_over_p", "s13 / P (eq:stressr: 0)"),
        ("s22_minus_s33_over_p", "(s22 - s33) / P (eq:stressr: 0)"),
    ];
    for (k, (name, long)) in departures.into_iter().enumerate() {
        ds.push(name, long, "1", column(&|v| v.departures[k]));
        ds.push_error(name, column(&|v| v.departures_std[k]));
    }
    ds.push("mu", "mu = s23 / s33 (tau / P)", "1", column(&|v| v.mu));
    ds.push_error("mu", column(&|v| v.mu_std));
    ds.push("nu", "nu = s11 / s33 (P' / P)", "1", column(&|v| v.nu));
    ds.push_error("nu", column(&|v| v.nu_std));
    let [hname, _] = rep.geometry.coordinate_names();
    for (k, along) in [hname, "2", "z"].into_iter().enumerate() {
        let values = rep
            .balance_points
            .iter()
            .map(|b| b.map_or(f64::NAN, |b| b[k]))
            .collect();
        let long = format!("div sigma - F of the smoothed stress, {along} component");
        ds.push(&format!("balance_{along}"), &long, "S L-1", values);
    }
    ds.attributes.push((
        "unit_symbols".into(),
        "S: the unit of the stress data".into(),
    ));
    ds.status = Some(status(rep.points.iter().map(|p| &p.outcome)));
    ds.validate()?;
    Ok(ds)
}

/// The residual of a balance at its fitted parameters on a `--grid`: theta,
/// R1..R3 (over the stress each balances with `relative`) and |R|, the
/// derivatives dR_c/dp of each free parameter `names`, and the status.
pub fn balance(
    geometry: crate::model::geometry::Geometry,
    grid: &Grid,
    rows: &[std::result::Result<
        crate::kernel::jacobian::ResidualJacobian,
        crate::error::Undefined,
    >],
    names: &[&str],
    relative: bool,
    units: Units,
) -> Result<GridDataset> {
    use crate::kernel::jacobian::ResidualJacobian;
    let axes = grid_axes(geometry, grid, rows.len())?;
    let mut ds = GridDataset::new(
        geometry,
        axes,
        units,
        "force-balance residual at the fitted parameters",
    );
    let column = |f: &dyn Fn(&ResidualJacobian) -> f64| -> Vec<f64> {
        rows.iter()
            .map(|r| r.as_ref().map_or(f64::NAN, f))
            .collect()
    };
    push_point_variable(&mut ds, "theta", column(&|v| v.theta));
    let (prefix, unit, over) = if relative {
        (
            "rR",
            "1",
            " over the stress it balances (R1/P', R2/tau, R3/P)",
        )
    } else {
        ("R", "rho_g", "")
    };
    for c in 0..3 {
        let long = format!("residual div sigma - F along e{}{over}", c + 1);
        ds.push(
            &format!("{prefix}{}", c + 1),
            &long,
            unit,
            column(&|v| v.residual[c]),
        );
        for (k, n) in names.iter().enumerate() {
            let long = format!("d{prefix}{}/d{n}, per unit of {n}", c + 1);
            ds.push(
                &format!("d{prefix}{}_d{n}", c + 1),
                &long,
                unit,
                column(&|v| v.jacobian[c][k]),
            );
        }
    }
    let norm = |v: &ResidualJacobian| v.residual.iter().map(|x| x * x).sum::<f64>().sqrt();
    ds.push("norm", "|R| over the three components", unit, column(&norm));
    ds.status = Some(GridStatus {
        codes: rows
            .iter()
            .map(|r| r.as_ref().map_or_else(|e| e.code(), |_| 0))
            .collect(),
    });
    ds.validate()?;
    Ok(ds)
}
