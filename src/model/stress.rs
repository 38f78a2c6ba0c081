//! Stress in the SFS basis (label `eq:stressr`):
//! sigma = P' e1e1 + P (e2e2 + e3e3) + tau (e2e3 + e3e2).

use crate::ad::jet::{grad2, seed2, Jet2};
use crate::ad::DualF64;
use crate::model::field::ScalarField;
use crate::quantity::Quantity;

/// A stress model: the SFS components (P', P, tau) at a point on a sheet of
/// angle theta. Coordinate-only fields ignore theta; constitutive laws such
/// as tau = mu(theta) P (`eq:23`) use it.
pub trait StressModel {
    /// [P', P, tau] at (h, z) with sheet angle theta.
    fn components<D: DualF64>(&self, h: D, z: D, theta: D) -> [D; 3];

    /// [P', P, tau] and their gradients (d_h, d_z) at (h, z) on a sheet
    /// whose angle has the first-order jet `theta` in (h, z): what the
    /// residual's eq. (18) takes. By default [`components`](Self::components)
    /// on first-order duals. A model may compute the same numbers more
    /// directly (`Constitutive` does for hydrostatic pressure with constant
    /// mu and nu); an override must give what the default gives, to rounding.
    #[inline]
    fn components_jet(&self, h: f64, z: f64, theta: Jet2) -> ([f64; 3], [[f64; 2]; 3]) {
        components_jet_by_duals(self, h, z, theta)
    }
}

/// [`StressModel::components_jet`]'s default: `components` on first-order
/// duals in (h, z), split into values and gradients.
#[inline]
pub(crate) fn components_jet_by_duals<S: StressModel + ?Sized>(
    model: &S,
    h: f64,
    z: f64,
    theta: Jet2,
) -> ([f64; 3], [[f64; 2]; 3]) {
    let (hd, zd) = seed2(h, z);
    let st = model.components(hd, zd, theta);
    (
        [st[0].re, st[1].re, st[2].re],
        [grad2(st[0]), grad2(st[1]), grad2(st[2])],
    )
}

/// Three fields of the scene coordinates: P'(h, z), P(h, z), tau(h, z).
#[derive(Clone, Debug)]
pub struct StressFields<A, B, C> {
    /// P', the normal stress along e1 (within the sheet, across the flow).
    pub pp: A,
    /// P, the normal stress along e2 and e3.
    pub p: B,
    /// tau, the shear stress between sheets (the e2e3 component).
    pub tau: C,
}

impl<A: ScalarField, B: ScalarField, C: ScalarField> StressModel for StressFields<A, B, C> {
    #[inline]
    fn components<D: DualF64>(&self, h: D, z: D, _theta: D) -> [D; 3] {
        [
            self.pp.value(h, z),
            self.p.value(h, z),
            self.tau.value(h, z),
        ]
    }
}

/// The SFS component matrix s_ab of `eq:stressr` from (P', P, tau).
#[inline]
pub fn sfs_matrix<D: DualF64>([pp, p, tau]: [D; 3]) -> [[D; 3]; 3] {
    let zero = D::from(0.0);
    [[pp, zero, zero], [zero, p, tau], [zero, tau, p]]
}

/// Default P' formula of `shearfree check` in terms of the horizontal
/// coordinate `h` (r or x) and z: non-trivial in both, P' != P.
pub const DEFAULT_PP: &str = "1.3 + 0.2*h - 0.4*z^2";
/// Default P formula of `shearfree check`.
pub const DEFAULT_P: &str = "1 + 0.5*z - 0.3*h*z + 0.2*h^2";
/// Default tau formula of `shearfree check`.
pub const DEFAULT_TAU: &str = "0.4 - 0.1*h + 0.25*z*h";

/// Stress fields given as formulas of the scene coordinates.
pub type FormulaStress = StressFields<crate::expr::Expr, crate::expr::Expr, crate::expr::Expr>;

impl FormulaStress {
    /// Parse the three formulas (`None` takes the default, written with the
    /// scene's horizontal coordinate).
    pub fn from_formulas(
        geometry: crate::model::geometry::Geometry,
        pp: Option<&str>,
        p: Option<&str>,
        tau: Option<&str>,
        params: &crate::expr::Params,
    ) -> crate::error::Result<Self> {
        let coords = geometry.coordinate_names();
        let h = geometry.horizontal();
        let parse = |given: Option<&str>, default: &str, quantity: Quantity| {
            let src = match given {
                Some(s) => s.to_string(),
                None => default.replace('h', h),
            };
            crate::expr::Expr::parse(&src, &coords, params).map_err(|e| {
                crate::error::Error::Formula {
                    quantity,
                    source: e,
                }
            })
        };
        Ok(StressFields {
            pp: parse(pp, DEFAULT_PP, Quantity::PPrime)?,
            p: parse(p, DEFAULT_P, Quantity::P)?,
            tau: parse(tau, DEFAULT_TAU, Quantity::Tau)?,
        })
    }
}
