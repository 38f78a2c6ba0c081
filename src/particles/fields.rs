//! The continuum fields of coarse-grained grains, from the time-averaged
//! kernel sums at the nodes (Goldhirsch's coarse-graining with the contact
//! stress of each grain at its centre):
//!
//! - density rho = sum m_i W_i, solid fraction phi = sum V_i W_i;
//! - velocity u = (sum m_i v_i W_i) / rho (the momentum density over the
//!   density), in the scene's basis: planar (v_x, v_y, v_z), the flow along
//!   y; axisymmetric (v_r, v_phi, v_z) and omega = v_phi / r;
//! - stress, compression-positive: the contact part sum (sigma V)_i W_i
//!   (LAMMPS' per-atom stress with its sign flipped) plus the kinetic part
//!   sum m_i v_i v_i W_i - rho u u (the fluctuations about the time-averaged
//!   mean velocity);
//! - count: the grains per snapshot whose centre the kernel reaches (Bins:
//!   in the bin);
//! - strain rate: planar |grad v_y|, axisymmetric r |grad omega| (the
//!   shear of the primary flow, from central differences on the grid,
//!   one-sided at its edges), and the inertial number
//!   I = strain rate * d / sqrt(P / rho_s), with d the volume-weighted mean
//!   diameter, P = tr(sigma) / 3 and rho_s = rho / phi.

use crate::model::geometry::Geometry;
use crate::particles::kernel::Grid;

/// Index of the mass sum among a node's sums.
pub(crate) const MASS: usize = 0;
/// Grain volume.
pub(crate) const VOLUME: usize = 1;
/// Grain volume times diameter.
pub(crate) const VOLUME_DIAMETER: usize = 2;
/// Momentum (3 components, scene basis).
pub(crate) const MOMENTUM: usize = 3;
/// m v v (6 components: hh, 22, zz, h2, hz, 2z).
pub(crate) const MOMENTUM_FLUX: usize = 6;
/// Contact stress times volume, compression-positive (6 components).
pub(crate) const CONTACT: usize = 12;
/// Grain count.
pub(crate) const COUNT: usize = 18;
/// Sums per node.
pub(crate) const SUMS: usize = 19;
/// The index pairs of the six components of a symmetric tensor, in
/// LAMMPS' order (xx, yy, zz, xy, xz, yz) and the fields' order.
pub(crate) const PAIRS: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];

/// The names of the scene basis (e_h, e_2, e_z): planar x, y, z;
/// axisymmetric r, phi, z.
fn basis_names(geometry: Geometry) -> [&'static str; 3] {
    match geometry {
        Geometry::Planar => ["x", "y", "z"],
        Geometry::Axisymmetric => ["r", "phi", "z"],
    }
}

/// One coarse-grained field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// Solid fraction.
    SolidFraction,
    /// Mass density.
    Density,
    /// Velocity component 0..3 in the scene basis.
    Velocity(usize),
    /// Angular velocity v_phi / r (axisymmetric only).
    Omega,
    /// Stress component 0..6 (hh, 22, zz, h2, hz, 2z), compression-positive.
    Stress(usize),
    /// Grains per snapshot the kernel reaches.
    Count,
    /// The primary flow's shear rate.
    StrainRate,
    /// The inertial number.
    InertialNumber,
}

impl Field {
    /// The fields of a scene, in output order.
    pub fn all(geometry: Geometry) -> Vec<Field> {
        let mut f = vec![Field::SolidFraction, Field::Density];
        f.extend((0..3).map(Field::Velocity));
        if geometry == Geometry::Axisymmetric {
            f.push(Field::Omega);
        }
        f.extend((0..6).map(Field::Stress));
        f.extend([Field::Count, Field::StrainRate, Field::InertialNumber]);
        f
    }

    /// The column name: `phi`, `rho`, `v_x`/`v_r`, ..., `s_xx`/`s_rr`, ...
    pub fn name(self, geometry: Geometry) -> String {
        let axes = basis_names(geometry);
        match self {
            Field::SolidFraction => "phi".into(),
            Field::Density => "rho".into(),
            Field::Velocity(k) => format!("v_{}", axes[k]),
            Field::Omega => "omega".into(),
            Field::Stress(k) => format!("s_{}{}", axes[PAIRS[k].0], axes[PAIRS[k].1]),
            Field::Count => "count".into(),
            Field::StrainRate => "strain_rate".into(),
            Field::InertialNumber => "inertial_number".into(),
        }
    }

    /// What the field is, in words (for the CF `long_name`).
    pub fn long_name(self, geometry: Geometry) -> String {
        let axes = basis_names(geometry);
        match self {
            Field::SolidFraction => "solid fraction".into(),
            Field::Density => "mass density".into(),
            Field::Velocity(k) => format!("velocity, {} component", axes[k]),
            Field::Omega => "angular velocity v_phi / r".into(),
            Field::Stress(k) => format!(
                "stress (compression positive), {}{} component",
                axes[PAIRS[k].0], axes[PAIRS[k].1]
            ),
            Field::Count => "grains per snapshot the kernel reaches".into(),
            Field::StrainRate => "shear rate of the primary flow".into(),
            Field::InertialNumber => "inertial number".into(),
        }
    }

    /// The unit, in the dump's units (L length, M mass, T time).
    pub fn unit(self) -> &'static str {
        match self {
            Field::SolidFraction | Field::Count | Field::InertialNumber => "1",
            Field::Density => "M L-3",
            Field::Velocity(_) => "L T-1",
            Field::Omega | Field::StrainRate => "T-1",
            Field::Stress(_) => "M L-1 T-2",
        }
    }

    /// Whether the field gets a time-block standard error (all but count).
    pub fn has_error(self) -> bool {
        self != Field::Count
    }
}

/// The fields at every node from the nodes' mean sums per snapshot
/// (`sums[node * SUMS + k]`); `out[f][node]` in the order of `fields`.
/// NaN where no grain reaches a node.
pub fn evaluate(sums: &[f64], grid: &Grid, geometry: Geometry, fields: &[Field]) -> Vec<Vec<f64>> {
    let n = grid.len();
    let mut velocity = vec![[f64::NAN; 3]; n];
    let mut stress = vec![[f64::NAN; 6]; n];
    for node in 0..n {
        let s = &sums[node * SUMS..(node + 1) * SUMS];
        let rho = s[MASS];
        if rho <= 0.0 {
            continue;
        }
        let u = [0, 1, 2].map(|k| s[MOMENTUM + k] / rho);
        for (k, (a, b)) in PAIRS.iter().enumerate() {
            stress[node][k] = s[CONTACT + k] + s[MOMENTUM_FLUX + k] - rho * u[*a] * u[*b];
        }
        velocity[node] = u;
    }
    let flow: Vec<f64> = (0..n)
        .map(|node| match geometry {
            Geometry::Planar => velocity[node][1],
            Geometry::Axisymmetric => {
                let r = grid.h.node(node / grid.z.n);
                if r > 0.0 {
                    velocity[node][1] / r
                } else {
                    f64::NAN
                }
            }
        })
        .collect();
    let rate = strain_rate(&flow, grid, geometry);
    fields
        .iter()
        .map(|f| {
            (0..n)
                .map(|node| {
                    let s = &sums[node * SUMS..(node + 1) * SUMS];
                    let occupied = s[MASS] > 0.0;
                    let nan_if_empty = |v: f64| if occupied { v } else { f64::NAN };
                    match *f {
                        Field::SolidFraction => s[VOLUME],
                        Field::Density => s[MASS],
                        Field::Velocity(k) => velocity[node][k],
                        Field::Omega => flow[node],
                        Field::Stress(k) => stress[node][k],
                        Field::Count => s[COUNT],
                        Field::StrainRate => rate[node],
                        Field::InertialNumber => {
                            nan_if_empty(inertial_number(rate[node], s, &stress[node]))
                        }
                    }
                })
                .collect()
        })
        .collect()
}

/// I = rate d / sqrt(P / rho_s), NaN where P <= 0.
fn inertial_number(rate: f64, s: &[f64], stress: &[f64; 6]) -> f64 {
    let p = (stress[0] + stress[1] + stress[2]) / 3.0;
    let d = s[VOLUME_DIAMETER] / s[VOLUME];
    let rho_s = s[MASS] / s[VOLUME];
    if p > 0.0 {
        rate * d / (p / rho_s).sqrt()
    } else {
        f64::NAN
    }
}

/// Planar |grad v_y|, axisymmetric r |grad omega|, from `flow` (v_y or
/// omega at the nodes) by central differences, one-sided at the edges.
fn strain_rate(flow: &[f64], grid: &Grid, geometry: Geometry) -> Vec<f64> {
    let (nh, nz) = (grid.h.n, grid.z.n);
    let (dh, dz) = (grid.h.step(), grid.z.step());
    let at = |i: usize, j: usize| flow[grid.index(i, j)];
    let diff = |lo: f64, hi: f64, steps: f64, d: f64| (hi - lo) / (steps * d);
    let mut out = vec![f64::NAN; grid.len()];
    for i in 0..nh {
        for j in 0..nz {
            let (ia, ib) = (i.saturating_sub(1), (i + 1).min(nh - 1));
            let (ja, jb) = (j.saturating_sub(1), (j + 1).min(nz - 1));
            let gh = diff(at(ia, j), at(ib, j), (ib - ia) as f64, dh);
            let gz = diff(at(i, ja), at(i, jb), (jb - ja) as f64, dz);
            let scale = match geometry {
                Geometry::Planar => 1.0,
                Geometry::Axisymmetric => grid.h.node(i),
            };
            out[grid.index(i, j)] = scale * gh.hypot(gz);
        }
    }
    out
}
