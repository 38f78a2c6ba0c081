//! Constitutive laws and body force: `eq:23`, tau = mu(theta) P, P' = nu(theta) P,
//! with a pressure model and F = -rho g e_z.
//!
//! For the inclined plane the planar scene is read with z normal to the
//! incline and e2 = e_y pointing up the slope; gravity is then tilted by the
//! incline angle beta (radians), F = -rho g (cos(beta) e_z + sin(beta) e_2),
//! whose component -rho g sin(beta) along e2 pulls down the slope, and the
//! hydrostatic overburden is P = rho g cos(beta) (H - z). beta = 0 (the
//! default) is the upright scene of every other section of the reference.

use crate::ad::jet::Jet2;
use crate::ad::DualF64;
use crate::error::{ensure, Error, Result};
use crate::expr::{Expr, Params};
use crate::model::geometry::Geometry;
use crate::model::stress::{components_jet_by_duals, StressModel};
use crate::quantity::Quantity;

/// How P is given.
#[derive(Clone, Debug)]
pub enum Pressure {
    /// P = rho g cos(beta) (H - z).
    Hydrostatic,
    /// P as a formula of the scene coordinates.
    Field(Expr),
}

/// Body force F = -rho g (cos(beta) e_z + sin(beta) e_2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyForce {
    /// rho g.
    pub rho_g: f64,
    /// Incline angle beta (0: gravity along -e_z).
    pub incline: f64,
}

impl BodyForce {
    /// F along (e1, e2, e3) of a sheet with angle theta
    /// (e1 . e_z = cos(theta), e3 . e_z = sin(theta)).
    pub fn along_frame(&self, theta: f64) -> [f64; 3] {
        let (s, c) = theta.sin_cos();
        self.along_frame_sc(s, c)
    }

    /// rho g cos(beta), the weight per volume normal to the incline: the
    /// slope of the hydrostatic overburden P = rho g cos(beta) (H - z).
    #[inline]
    fn normal_weight(&self) -> f64 {
        let cb = if self.incline == 0.0 {
            1.0
        } else {
            self.incline.cos()
        };
        self.rho_g * cb
    }

    /// F along (e1, e2, e3) from (sin(theta), cos(theta)).
    #[inline]
    pub fn along_frame_sc<D: DualF64>(&self, s: D, c: D) -> [D; 3] {
        let (sb, cb) = if self.incline == 0.0 {
            (0.0, 1.0)
        } else {
            self.incline.sin_cos()
        };
        [
            c * (-self.rho_g * cb),
            D::from(-self.rho_g * sb),
            s * (-self.rho_g * cb),
        ]
    }
}

/// Check the numbers of a scene that physics constrains: H > 0 (the free
/// surface above the bottom), rho g >= 0, |beta| < pi/2 (beta in radians;
/// a larger tilt turns gravity past the plane), and an incline only in the
/// planar scene.
pub fn validate_scene_numbers(geometry: Geometry, height: f64, body: BodyForce) -> Result<()> {
    ensure(
        Quantity::Height,
        height,
        height > 0.0,
        "must be a finite positive number: the free surface z = H lies above the bottom z = 0",
    )?;
    validate_body(geometry, body)
}

/// The body-force part of [`validate_scene_numbers`] (for stress models
/// without a filling height).
pub fn validate_body(geometry: Geometry, body: BodyForce) -> Result<()> {
    ensure(
        Quantity::RhoG,
        body.rho_g,
        body.rho_g >= 0.0,
        "must be a finite number >= 0 (gravity points down, along -e_z)",
    )?;
    ensure(
        Quantity::Incline,
        body.incline,
        body.incline.abs() < std::f64::consts::FRAC_PI_2,
        "must be a finite angle in (-pi/2, pi/2) radians (write degrees as 30deg); a larger tilt turns gravity past the plane",
    )?;
    if body.incline != 0.0 && geometry != Geometry::Planar {
        return Err(Error::OutOfRange {
            quantity: Quantity::Incline,
            value: body.incline,
            expected: "an incline tilts gravity along e2 and only fits the planar scene",
        });
    }
    Ok(())
}

/// Constant laws that no cohesionless granular material has: mu < 0 (shear
/// stress against the shear), nu < 0 (tension along e1), P < 0 (tension).
pub fn validate_constants(mu: Option<f64>, nu: Option<f64>, pressure: Option<f64>) -> Result<()> {
    let check = |quantity: Quantity, v: Option<f64>, expected: &'static str| match v {
        Some(v) => ensure(quantity, v, v >= 0.0, expected).map(|_| ()),
        None => Ok(()),
    };
    check(
        Quantity::Mu,
        mu,
        "must be a finite number >= 0: friction opposes the shear",
    )?;
    check(
        Quantity::Nu,
        nu,
        "must be a finite number >= 0: P' = nu P would be a tension",
    )?;
    check(
        Quantity::Pressure,
        pressure,
        "must be >= 0: a cohesionless material carries no tension",
    )
}

/// A constitutive law mu(theta), nu(theta) with a pressure model.
#[derive(Clone, Debug)]
pub struct Constitutive {
    /// mu(theta) = tau / P.
    pub mu: Expr,
    /// nu(theta) = P' / P.
    pub nu: Expr,
    /// The pressure model.
    pub pressure: Pressure,
    /// Filling height H (free surface at z = H).
    pub height: f64,
    /// The body force.
    pub body: BodyForce,
}

/// Defaults of the reference's simplest model: mu = 0.4, nu = 1, hydrostatic, rho g = 1.
pub const DEFAULT_MU: &str = "0.4";
/// Default nu(theta).
pub const DEFAULT_NU: &str = "1";

/// A constitutive law as formulas, the way the command line and scene files give it.
#[derive(Clone, Copy, Debug)]
pub struct LawFormulas<'a> {
    /// mu(theta).
    pub mu: &'a str,
    /// nu(theta).
    pub nu: &'a str,
    /// `hydrostatic` or a formula of the scene coordinates.
    pub pressure: &'a str,
}

impl Constitutive {
    /// Build from formulas: `mu` and `nu` in `theta` (and, to test laws
    /// beyond `eq:23`, the scene coordinates); the pressure is `hydrostatic`
    /// or a formula of the scene coordinates.
    pub fn from_formulas(
        geometry: Geometry,
        law: LawFormulas<'_>,
        height: f64,
        body: BodyForce,
        params: &Params,
    ) -> Result<Self> {
        let LawFormulas { mu, nu, pressure } = law;
        validate_scene_numbers(geometry, height, body)?;
        // mu and nu of the sheet angle and, beyond eq:23, of the position.
        let law_vars = ["theta", geometry.horizontal(), "z"];
        let parse = |src: &str, vars: &[&str], quantity: Quantity| {
            Expr::parse(src, vars, params).map_err(|e| Error::Formula {
                quantity,
                source: e,
            })
        };
        let pressure = if pressure.trim() == "hydrostatic" {
            Pressure::Hydrostatic
        } else {
            Pressure::Field(parse(
                pressure,
                &geometry.coordinate_names(),
                Quantity::Pressure,
            )?)
        };
        let law = Constitutive {
            mu: parse(mu, &law_vars, Quantity::Mu)?,
            nu: parse(nu, &law_vars, Quantity::Nu)?,
            pressure,
            height,
            body,
        };
        let pressure_constant = match &law.pressure {
            Pressure::Field(e) => e.as_constant(),
            Pressure::Hydrostatic => None,
        };
        validate_constants(
            law.mu.as_constant(),
            law.nu.as_constant(),
            pressure_constant,
        )?;
        Ok(law)
    }

    /// Constant mu, nu = 1, hydrostatic pressure: the model of `eq:24`.
    pub fn constant_mu(mu: f64, height: f64, rho_g: f64) -> Self {
        Constitutive {
            mu: Expr::constant(mu, &["theta", "h", "z"]),
            nu: Expr::constant(1.0, &["theta", "h", "z"]),
            pressure: Pressure::Hydrostatic,
            height,
            body: BodyForce {
                rho_g,
                incline: 0.0,
            },
        }
    }

    /// P at (h, z).
    #[inline]
    pub fn pressure<D: DualF64>(&self, h: D, z: D) -> D {
        match &self.pressure {
            Pressure::Hydrostatic => (-z + self.height) * self.body.normal_weight(),
            Pressure::Field(e) => e.eval(&[h, z]),
        }
    }
}

impl StressModel for Constitutive {
    #[inline(always)]
    fn components<D: DualF64>(&self, h: D, z: D, theta: D) -> [D; 3] {
        let p = self.pressure(h, z);
        // A constant mu or nu (the common case) scales P without a dual
        // product; the same numbers as multiplying by the constant's dual.
        let times_p = |law: &Expr| match law.as_constant() {
            Some(c) => p * c,
            None => law.eval(&[theta, h, z]) * p,
        };
        [times_p(&self.nu), p, times_p(&self.mu)]
    }

    /// For hydrostatic P with constant mu and nu (`eq:24`'s model), P =
    /// k (H - z) with k = rho g cos(beta), grad P = (0 k, -k), and P' = nu P,
    /// tau = mu P: the operations of [`components`](Self::components) on
    /// first-order duals, in f64, so the same bits (tested). Otherwise the
    /// default.
    #[inline]
    fn components_jet(&self, h: f64, z: f64, theta: Jet2) -> ([f64; 3], [[f64; 2]; 3]) {
        if let (Pressure::Hydrostatic, Some(nu), Some(mu)) =
            (&self.pressure, self.nu.as_constant(), self.mu.as_constant())
        {
            let k = self.body.normal_weight();
            let p = (-z + self.height) * k;
            // (-z)'s derivative is (-0, -1), times k.
            let g = [-0.0 * k, -k];
            return (
                [p * nu, p, p * mu],
                [[g[0] * nu, g[1] * nu], g, [g[0] * mu, g[1] * mu]],
            );
        }
        components_jet_by_duals(self, h, z, theta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ad::jet::seed2;
    use num_dual::{Derivative, DualSVec64};

    #[test]
    fn the_constant_law_jet_is_the_dual_evaluation_bit_for_bit() {
        let theta = DualSVec64::<2>::new(0.3, Derivative::some([0.7, -1.1].into()));
        let mut inclined = Constitutive::constant_mu(0.4, 0.6, 2.5);
        inclined.body.incline = 0.3;
        let mut upside_down = Constitutive::constant_mu(-0.2, 1.0, -1.0);
        upside_down.nu = Expr::constant(1.7, &["theta", "h", "z"]);
        // Zero constants and no weight: the zeros of the gradient's h part
        // must come out as the duals give them (0 times, not over, a zero).
        let mut frictionless = Constitutive::constant_mu(0.0, 1.0, 1.0);
        frictionless.nu = Expr::constant(0.0, &["theta", "h", "z"]);
        let mut weightless = Constitutive::constant_mu(0.4, 1.0, 0.0);
        weightless.nu = Expr::constant(1.7, &["theta", "h", "z"]);
        let law_of_theta = Constitutive::from_formulas(
            Geometry::Axisymmetric,
            LawFormulas {
                mu: "0.3 + 0.1*theta^2",
                nu: "1",
                pressure: "hydrostatic",
            },
            1.0,
            BodyForce {
                rho_g: 1.0,
                incline: 0.0,
            },
            &Params::new(),
        )
        .unwrap();
        let bits = |(v, g): ([f64; 3], [[f64; 2]; 3])| {
            let mut b = v.map(f64::to_bits).to_vec();
            b.extend(g.iter().flatten().map(|x| x.to_bits()));
            b
        };
        for law in [
            Constitutive::constant_mu(0.4, 1.0, 1.0),
            inclined,
            upside_down,
            frictionless,
            weightless,
            law_of_theta,
        ] {
            for (h, z) in [(0.5, 0.2), (1e-3, 0.0), (2.0, 0.999), (0.1, -0.3)] {
                let fast = law.components_jet(h, z, theta);
                let (hd, zd) = seed2(h, z);
                let st = law.components(hd, zd, theta);
                let duals = components_jet_by_duals(&law, h, z, theta);
                assert_eq!(bits(fast), bits(duals), "{law:?} at ({h}, {z})");
                assert_eq!(fast.0, [st[0].re, st[1].re, st[2].re]);
            }
        }
    }
}
