//! The two scenes and their exact 3D Cartesian embeddings.
//!
//! Both scenes are 2D models: every field depends on a horizontal coordinate
//! `h` (r or x) and the height `z`. The flow direction e2 is e_phi
//! (axisymmetric, split-bottom Couette cell) or e_y (planar: linear
//! split-bottom, planar shear, inclined plane). Vectors are given in the
//! local orthonormal basis (e_h, e_2, e_z); at azimuth phi = 0 this basis is
//! the Cartesian one, (e_x, e_y, e_z).

use crate::ad::DualF64;
use std::fmt;
use std::str::FromStr;

/// The symmetry of a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Geometry {
    /// Rotation about the z axis: coordinates (r, z), e2 = e_phi.
    Axisymmetric,
    /// Translation along y: coordinates (x, z), e2 = e_y.
    Planar,
}

impl Geometry {
    /// Names of the two scene coordinates: `["r", "z"]` or `["x", "z"]`.
    pub fn coordinate_names(self) -> [&'static str; 2] {
        match self {
            Geometry::Axisymmetric => ["r", "z"],
            Geometry::Planar => ["x", "z"],
        }
    }

    /// Name of the horizontal coordinate (`r` or `x`).
    pub fn horizontal(self) -> &'static str {
        self.coordinate_names()[0]
    }

    /// The hoop (metric) part of the covariant derivative of a vector field
    /// `v` along `u`, both in the local basis (e_h, e_2, e_z) with components
    /// that depend on (h, z) only.
    ///
    /// In the axisymmetric scene the covariant derivative is
    /// `grad_u v = u^r d_r v + u^z d_z v + (u^phi / r)(v^r e_phi - v^phi e_r)`,
    /// because d_phi e_r = e_phi and d_phi e_phi = -e_r. The planar scene
    /// has no such term.
    pub fn hoop(self, h: f64, u: [f64; 3], v: [f64; 3]) -> [f64; 3] {
        match self {
            Geometry::Planar => [0.0; 3],
            Geometry::Axisymmetric => {
                let a = u[1] / h;
                [-a * v[1], a * v[0], 0.0]
            }
        }
    }

    /// Cartesian position of the scene point (h, z) at azimuth `phi`
    /// (axisymmetric) or at y = `phi` (planar, where y plays no role).
    pub fn embed(self, h: f64, z: f64, phi: f64) -> [f64; 3] {
        match self {
            Geometry::Axisymmetric => [h * phi.cos(), h * phi.sin(), z],
            Geometry::Planar => [h, phi, z],
        }
    }

    /// The horizontal scene coordinate h of the Cartesian point x = (X, Y,
    /// Z): r = sqrt(X^2 + Y^2) (axisymmetric) or X (planar), over any dual
    /// type, so that AD differentiates the embedding too.
    #[inline]
    pub fn horizontal_at<D: DualF64>(self, x: [D; 3]) -> D {
        match self {
            Geometry::Axisymmetric => (x[0] * x[0] + x[1] * x[1]).sqrt(),
            Geometry::Planar => x[0],
        }
    }
}

impl fmt::Display for Geometry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Geometry::Axisymmetric => "axisymmetric",
            Geometry::Planar => "planar",
        })
    }
}

impl FromStr for Geometry {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "axisymmetric" | "couette" => Ok(Geometry::Axisymmetric),
            "planar" | "linear" => Ok(Geometry::Planar),
            _ => Err(format!(
                "unknown geometry `{s}` (use `axisymmetric` or `planar`)"
            )),
        }
    }
}
