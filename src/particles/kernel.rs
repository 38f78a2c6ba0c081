//! The coarse-graining grid and kernels: how one grain's mass, momentum and
//! stress are spread onto the nodes of the (h, z) plane after averaging over
//! the symmetry direction (y in the planar scene, phi about the axis in the
//! axisymmetric one).
//!
//! A grain i at (h_i, z_i) contributes q_i W(h - h_i, z - z_i) / L_i to the
//! density of a quantity q at node (h, z), with W a kernel normalised in the
//! plane (its integral over h and z is 1) and L_i the length of the symmetry
//! direction: the box's y length (planar) or 2 pi h_i (axisymmetric, the
//! circle through the grain). Because W is symmetric, the integral of the
//! density over the cell, with the volume element dy dh dz or 2 pi h dh dz,
//! is exactly q_i wherever the kernel's support lies inside the cell: mass
//! and momentum are conserved. `Bins` gives the grain to the node of the bin
//! its centre lies in, divided by the bin's volume.

use crate::error::{Error, Result};
use crate::model::geometry::Geometry;
use crate::quantity::Quantity;

/// The kernel W of the coarse-graining.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Kernel {
    /// Lucy's polynomial, 5 / (pi c^2) (1 + 3 s/c) (1 - s/c)^3 for s < c,
    /// with c = the width (its standard deviation per direction is
    /// 0.30 c).
    Lucy,
    /// The Gaussian of standard deviation `width` per direction, cut at
    /// 3 widths and renormalised.
    Gaussian,
    /// The bin of the grain's centre (bins centred on the nodes).
    Bins,
}

impl std::str::FromStr for Kernel {
    type Err = Error;

    /// `lucy`, `gaussian` or `bins`.
    fn from_str(s: &str) -> Result<Kernel> {
        match s.trim() {
            "lucy" => Ok(Kernel::Lucy),
            "gaussian" => Ok(Kernel::Gaussian),
            "bins" => Ok(Kernel::Bins),
            other => Err(Error::Malformed {
                quantity: Quantity::Kernel,
                text: other.to_string(),
                reason: "expected lucy, gaussian or bins".into(),
            }),
        }
    }
}

/// One axis of the grid: `n` nodes from `lo` to `hi`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    /// First node.
    pub lo: f64,
    /// Last node.
    pub hi: f64,
    /// Number of nodes (at least 2).
    pub n: usize,
}

impl Axis {
    /// The node spacing.
    pub fn step(&self) -> f64 {
        (self.hi - self.lo) / (self.n - 1) as f64
    }

    /// The i-th node.
    pub fn node(&self, i: usize) -> f64 {
        self.lo + self.step() * i as f64
    }
}

/// The nodes (h, z) of the coarse-grained fields, h (r or x) slowest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// The h axis (r or x).
    pub h: Axis,
    /// The z axis.
    pub z: Axis,
}

impl Grid {
    /// A grid from its two axes; each needs finite ends, hi > lo and n >= 2.
    pub fn new(h: Axis, z: Axis) -> Result<Grid> {
        for (name, a) in [("grid h axis", h), ("grid z axis", z)] {
            if !(a.lo.is_finite() && a.hi.is_finite() && a.hi > a.lo && a.n >= 2) {
                return Err(Error::Malformed {
                    quantity: Quantity::Grid,
                    text: format!("{}:{}:{}", a.lo, a.hi, a.n),
                    reason: format!("the {name} needs finite ends, hi > lo and at least 2 nodes"),
                });
            }
        }
        Ok(Grid { h, z })
    }

    /// The grid of a parsed `A0:A1:N,Z0:Z1:M` (evenly spaced axes only).
    pub fn from_points(g: &crate::model::points::Grid) -> Result<Grid> {
        let axis = |a: &crate::model::points::Axis| {
            if a.log {
                return Err(Error::Malformed {
                    quantity: Quantity::Grid,
                    text: format!("{}:{}:{}log", a.start, a.end, a.n),
                    reason: "coarse-graining nodes are evenly spaced (no log axis)".into(),
                });
            }
            Ok(Axis {
                lo: a.start,
                hi: a.end,
                n: a.n,
            })
        };
        Grid::new(axis(&g.a)?, axis(&g.b)?)
    }

    /// The number of nodes.
    pub fn len(&self) -> usize {
        self.h.n * self.z.n
    }

    /// Whether the grid has no nodes (never, for a built grid).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The flat index of node (i, j): h index i, z index j.
    pub fn index(&self, i: usize, j: usize) -> usize {
        i * self.z.n + j
    }
}

/// The kernel with its width, ready to weigh grains.
#[derive(Clone, Copy, Debug)]
pub struct Weights {
    kernel: Kernel,
    width: f64,
    cutoff: f64,
    norm: f64,
}

impl Weights {
    /// The kernel of `width` (Lucy: cutoff radius; Gaussian: standard
    /// deviation; Bins: unused).
    pub fn new(kernel: Kernel, width: f64) -> Result<Weights> {
        if kernel != Kernel::Bins && !(width.is_finite() && width > 0.0) {
            return Err(Error::OutOfRange {
                quantity: Quantity::KernelWidth,
                value: width,
                expected: "a positive length",
            });
        }
        let pi = std::f64::consts::PI;
        let (cutoff, norm) = match kernel {
            Kernel::Lucy => (width, 5.0 / (pi * width * width)),
            Kernel::Gaussian => (
                3.0 * width,
                1.0 / (2.0 * pi * width * width * (1.0 - (-4.5f64).exp())),
            ),
            Kernel::Bins => (0.0, 1.0),
        };
        Ok(Weights {
            kernel,
            width,
            cutoff,
            norm,
        })
    }

    /// The kernel.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// The kernel's correlation length on `grid`: sqrt(A / pi) with
    /// A = 1 / integral of W^2, the area over which the kernel averages
    /// independent grains (Lucy 21 pi c^2 / 55; the cut Gaussian about
    /// 4 pi w^2; bins one cell). Nodes closer than about this share grains,
    /// so their errors are correlated: a mean over a region holds about
    /// pi L^2 / (dh dz) nodes per independent value.
    pub fn correlation_length(&self, grid: &Grid) -> f64 {
        let pi = std::f64::consts::PI;
        let area = match self.kernel {
            Kernel::Lucy => 21.0 * pi * self.width * self.width / 55.0,
            Kernel::Gaussian => {
                let cut = 1.0 - (-4.5f64).exp();
                4.0 * pi * self.width * self.width * cut * cut / (1.0 - (-9.0f64).exp())
            }
            Kernel::Bins => grid.h.step() * grid.z.step(),
        };
        (area / pi).sqrt()
    }

    /// W at distance s in the plane (0 beyond the cutoff).
    pub fn at(&self, s2: f64) -> f64 {
        let c = self.cutoff;
        if s2 >= c * c {
            return 0.0;
        }
        match self.kernel {
            Kernel::Lucy => {
                let u = s2.sqrt() / c;
                self.norm * (1.0 + 3.0 * u) * (1.0 - u).powi(3)
            }
            Kernel::Gaussian => self.norm * (-0.5 * s2 / (self.width * self.width)).exp(),
            Kernel::Bins => 0.0,
        }
    }

    /// Call `visit(node, weight)` for every node a grain at (h, z) reaches,
    /// the weight being W / L (per unit volume of the cell). `length` is the
    /// symmetry direction's length L for a kernel; `period` the h period
    /// (planar periodic x), where the kernel wraps.
    pub fn spread(
        &self,
        grid: &Grid,
        geometry: Geometry,
        [h, z]: [f64; 2],
        length: f64,
        period: Option<f64>,
        mut visit: impl FnMut(usize, f64),
    ) {
        if self.kernel == Kernel::Bins {
            if let Some((node, volume)) = bin_of(grid, geometry, [h, z], length, period) {
                visit(node, 1.0 / volume);
            }
            return;
        }
        let images: &[f64] = match period {
            Some(p) => &[-p, 0.0, p],
            None => &[0.0],
        };
        for shift in images {
            self.spread_image(grid, [h + shift, z], length, &mut visit);
        }
    }

    fn spread_image(
        &self,
        grid: &Grid,
        [h, z]: [f64; 2],
        length: f64,
        visit: &mut impl FnMut(usize, f64),
    ) {
        let c = self.cutoff;
        let Some((i0, i1)) = node_range(&grid.h, h, c) else {
            return;
        };
        let Some((j0, j1)) = node_range(&grid.z, z, c) else {
            return;
        };
        for i in i0..=i1 {
            let dh = grid.h.node(i) - h;
            for j in j0..=j1 {
                let dz = grid.z.node(j) - z;
                let w = self.at(dh * dh + dz * dz);
                if w > 0.0 {
                    visit(grid.index(i, j), w / length);
                }
            }
        }
    }
}

/// The nodes of `axis` within `c` of `x`, or None.
fn node_range(axis: &Axis, x: f64, c: f64) -> Option<(usize, usize)> {
    let step = axis.step();
    let lo = ((x - c - axis.lo) / step).ceil().max(0.0);
    let hi = ((x + c - axis.lo) / step).floor().min((axis.n - 1) as f64);
    (lo <= hi).then_some((lo as usize, hi as usize))
}

/// The bin of a grain's centre and that bin's volume: bins of one node
/// spacing centred on the nodes; planar volume dh dz L, axisymmetric
/// 2 pi r dr dz (the annulus).
fn bin_of(
    grid: &Grid,
    geometry: Geometry,
    [h, z]: [f64; 2],
    length: f64,
    period: Option<f64>,
) -> Option<(usize, f64)> {
    let (dh, dz) = (grid.h.step(), grid.z.step());
    let mut h = h;
    if let Some(p) = period {
        // The image nearest the grid's centre.
        let centre = 0.5 * (grid.h.lo + grid.h.hi);
        h -= p * ((h - centre) / p).round();
    }
    let i = ((h - grid.h.lo) / dh + 0.5).floor();
    let j = ((z - grid.z.lo) / dz + 0.5).floor();
    if i < 0.0 || j < 0.0 || i >= grid.h.n as f64 || j >= grid.z.n as f64 {
        return None;
    }
    let (i, j) = (i as usize, j as usize);
    let volume = match geometry {
        Geometry::Planar => dh * dz * length,
        Geometry::Axisymmetric => {
            let r = grid.h.node(i);
            let (a, b) = ((r - 0.5 * dh).max(0.0), r + 0.5 * dh);
            std::f64::consts::PI * (b * b - a * a) * dz
        }
    };
    Some((grid.index(i, j), volume))
}
