//! The foliation kinds the command line, the scene files and Python give
//! (formulas or data), as one type.
use crate::quantity::Quantity;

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

/// How a formula gives the sheets: a closed set, parsed once where text
/// comes in (`omega`, `theta`, `family`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FoliationKind {
    /// A level function omega of the scene coordinates: the sheets are its
    /// level sets.
    Omega,
    /// The angle field theta of the scene coordinates (`eq:theta`).
    Theta,
    /// A curve family h = f(z; label), one sheet a label value.
    Family,
}

impl FoliationKind {
    /// Every kind, in the order the front ends list them.
    pub const ALL: [FoliationKind; 3] = [
        FoliationKind::Omega,
        FoliationKind::Theta,
        FoliationKind::Family,
    ];

    /// The kind's name as the front ends spell it (`omega`, `theta`, `family`).
    pub fn name(self) -> &'static str {
        match self {
            FoliationKind::Omega => "omega",
            FoliationKind::Theta => "theta",
            FoliationKind::Family => "family",
        }
    }

    /// The variables its formula is written in: the scene coordinates, or z
    /// and the family's label.
    pub fn variables(self, geometry: Geometry, label: &str) -> Vec<&str> {
        match self {
            FoliationKind::Family => vec!["z", label],
            _ => geometry.coordinate_names().to_vec(),
        }
    }
}

impl std::fmt::Display for FoliationKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for FoliationKind {
    type Err = crate::error::Error;

    fn from_str(s: &str) -> crate::error::Result<Self> {
        FoliationKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| crate::error::Error::Malformed {
                quantity: Quantity::FoliationKind,
                text: s.to_string(),
                reason: "expected omega, theta or family".into(),
            })
    }
}

impl From<FoliationKind> for Quantity {
    fn from(kind: FoliationKind) -> Quantity {
        match kind {
            FoliationKind::Omega => Quantity::Omega,
            FoliationKind::Theta => Quantity::Theta,
            FoliationKind::Family => Quantity::Family,
        }
    }
}

/// The family's label must name neither a coordinate nor a constant.
pub(crate) fn check_label(label: &str, geometry: Geometry) -> crate::error::Result<()> {
    if label == "z" || label == geometry.horizontal() || label == "pi" {
        return Err(crate::error::Error::Malformed {
            quantity: Quantity::Label,
            text: label.to_string(),
            reason: "clashes with a coordinate or constant".into(),
        });
    }
    Ok(())
}

impl FoliationSpec {
    /// Build a foliation from a formula named by its kind as text
    /// (`omega`, `theta` or `family`): [`FoliationSpec::of_kind`].
    pub fn from_formula(
        kind: &str,
        source: &str,
        geometry: Geometry,
        label: &str,
        params: &crate::expr::Params,
    ) -> crate::error::Result<Self> {
        FoliationSpec::of_kind(kind.parse()?, source, geometry, label, params)
    }

    /// Build a foliation from a formula of `kind`: `omega` and `theta` are
    /// formulas in the scene coordinates, `family` a formula for h in `z`
    /// and the label `label`.
    ///
    /// A level function whose outermost operations are a strictly monotone
    /// function and affine maps, omega = c f(u) + d (the erfc of a shear
    /// zone), is differentiated through its argument u, with the
    /// orientation of c f' kept ([`Expr::level_core`]): the same sheets and
    /// frame, and a frame also where omega saturates to 0 or 1 in f64 and
    /// its own gradient underflows. `source()` stays the formula as given.
    pub fn of_kind(
        kind: FoliationKind,
        source: &str,
        geometry: Geometry,
        label: &str,
        params: &crate::expr::Params,
    ) -> crate::error::Result<Self> {
        if kind == FoliationKind::Family {
            check_label(label, geometry)?;
        }
        let formula =
            Expr::parse(source, &kind.variables(geometry, label), params).map_err(|e| {
                crate::error::Error::Formula {
                    quantity: kind.into(),
                    source: e,
                }
            })?;
        Ok(match kind {
            // The same sheets without a monotone outer function (the erfc
            // of a shear zone): fewer operations, and no loss of the
            // gradient where omega saturates (`Expr::level_core`).
            FoliationKind::Omega => {
                FoliationSpec::Level(LevelSet(formula.level_core().unwrap_or(formula)))
            }
            FoliationKind::Theta => FoliationSpec::Angle(AngleField(formula)),
            FoliationKind::Family => FoliationSpec::Family(CurveFamily::new(formula)),
        })
    }
}
