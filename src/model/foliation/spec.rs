//! The foliation kinds the command line, the scene files and Python give
//! (formulas or data), as one type.

use super::*;

/// A foliation given by formulas, as the command line and scene files build it.
#[derive(Clone, Debug)]
pub enum FoliationSpec {
    /// `--omega EXPR`: a level function of the scene coordinates.
    Level(LevelSet<Expr>),
    /// `--theta EXPR`: the angle field.
    Angle(AngleField<Expr>),
    /// `--family EXPR`: a curve family in z and the label.
    Family(CurveFamily<Expr>),
    /// `--data FILE`: the level sets of omega fitted to samples.
    Data(Box<crate::model::sampled::SampledFoliation>),
}

impl FoliationSpec {
    /// The kind of input, for reports: `omega`, `theta`, `family` or `data`.
    pub fn kind(&self) -> &'static str {
        match self {
            FoliationSpec::Level(_) => "omega",
            FoliationSpec::Angle(_) => "theta",
            FoliationSpec::Family(_) => "family",
            FoliationSpec::Data(_) => "data",
        }
    }

    /// The formula as given.
    pub fn source(&self) -> &str {
        match self {
            FoliationSpec::Level(l) => l.0.source(),
            FoliationSpec::Angle(a) => a.0.source(),
            FoliationSpec::Family(f) => f.f.source(),
            FoliationSpec::Data(d) => &d.field.source,
        }
    }
}

impl Foliation for FoliationSpec {
    fn theta<D: DualF64>(&self, h: D, z: D) -> Result<D, Undefined> {
        match self {
            FoliationSpec::Level(l) => l.theta(h, z),
            FoliationSpec::Angle(a) => a.theta(h, z),
            FoliationSpec::Family(f) => f.theta(h, z),
            FoliationSpec::Data(d) => d.theta(h, z),
        }
    }

    fn theta_jet(&self, h: f64, z: f64) -> Result<Jet2, Undefined> {
        match self {
            FoliationSpec::Level(l) => l.theta_jet(h, z),
            FoliationSpec::Angle(a) => a.theta_jet(h, z),
            FoliationSpec::Family(f) => f.theta_jet(h, z),
            FoliationSpec::Data(d) => d.theta_jet(h, z),
        }
    }

    fn theta_jets_into(&self, points: &[[f64; 2]], out: &mut [Result<Jet2, Undefined>]) {
        match self {
            FoliationSpec::Level(l) => l.theta_jets_into(points, out),
            FoliationSpec::Angle(a) => a.theta_jets_into(points, out),
            FoliationSpec::Family(f) => f.theta_jets_into(points, out),
            FoliationSpec::Data(d) => d.theta_jets_into(points, out),
        }
    }

    fn theta_jet_sin_cos(&self, h: f64, z: f64) -> Result<(Jet2, (f64, f64)), Undefined> {
        match self {
            FoliationSpec::Level(l) => l.theta_jet_sin_cos(h, z),
            FoliationSpec::Angle(a) => a.theta_jet_sin_cos(h, z),
            FoliationSpec::Family(f) => f.theta_jet_sin_cos(h, z),
            FoliationSpec::Data(d) => d.theta_jet_sin_cos(h, z),
        }
    }

    fn theta_sin_cos_into(
        &self,
        points: &[[f64; 2]],
        out: &mut [Result<Jet2, Undefined>],
        sin: &mut [f64],
        cos: &mut [f64],
    ) {
        match self {
            FoliationSpec::Level(l) => l.theta_sin_cos_into(points, out, sin, cos),
            FoliationSpec::Angle(a) => a.theta_sin_cos_into(points, out, sin, cos),
            FoliationSpec::Family(f) => f.theta_sin_cos_into(points, out, sin, cos),
            FoliationSpec::Data(d) => d.theta_sin_cos_into(points, out, sin, cos),
        }
    }

    fn theta_cartesian(&self, geometry: Geometry, x: [f64; 3]) -> Result<Jet3, Undefined> {
        match self {
            FoliationSpec::Level(l) => l.theta_cartesian(geometry, x),
            FoliationSpec::Angle(a) => a.theta_cartesian(geometry, x),
            FoliationSpec::Family(f) => f.theta_cartesian(geometry, x),
            FoliationSpec::Data(d) => d.theta_cartesian(geometry, x),
        }
    }
}

impl FoliationSpec {
    /// Build a foliation from a formula. `kind` is `omega`, `theta` or
    /// `family`; `omega` and `theta` are formulas in the scene coordinates,
    /// `family` a formula for h in `z` and the label `label`.
    ///
    /// A level function whose outermost operations are a strictly monotone
    /// function and affine maps, omega = c f(u) + d (the erfc of a shear
    /// zone), is differentiated through its argument u, with the
    /// orientation of c f' kept ([`Expr::level_core`]): the same sheets and
    /// frame, and a frame also where omega saturates to 0 or 1 in f64 and
    /// its own gradient underflows. `source()` stays the formula as given.
    pub fn from_formula(
        kind: &str,
        source: &str,
        geometry: crate::model::geometry::Geometry,
        label: &str,
        params: &crate::expr::Params,
    ) -> crate::error::Result<Self> {
        use crate::error::Error;
        let quantity: &'static str = match kind {
            "omega" => "omega",
            "theta" => "theta",
            "family" => "family",
            other => return Err(Error::Invalid(format!("unknown foliation kind `{other}`"))),
        };
        let formula = |vars: &[&str]| {
            Expr::parse(source, vars, params).map_err(|e| Error::Formula {
                quantity,
                source: e,
            })
        };
        let coords = geometry.coordinate_names();
        Ok(match kind {
            "omega" => {
                // The same sheets without a monotone outer function (the
                // erfc of a shear zone): fewer operations, and no loss of
                // the gradient where omega saturates (`Expr::level_core`).
                let omega = formula(&coords)?;
                FoliationSpec::Level(LevelSet(omega.level_core().unwrap_or(omega)))
            }
            "theta" => FoliationSpec::Angle(AngleField(formula(&coords)?)),
            "family" => {
                if label == "z" || label == geometry.horizontal() || label == "pi" {
                    return Err(Error::Malformed {
                        quantity: "label",
                        text: label.to_string(),
                        reason: "clashes with a coordinate or constant".into(),
                    });
                }
                FoliationSpec::Family(CurveFamily::new(formula(&["z", label])?))
            }
            other => return Err(Error::Invalid(format!("unknown foliation kind `{other}`"))),
        })
    }
}
