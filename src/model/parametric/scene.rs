//! Free parameters and the parametric scene built from formulas or given
//! parts: the names, their starts and bounds, and the validation.
use crate::quantity::Quantity;

use super::*;
use crate::model::foliation::{check_label, FoliationKind};

/// A free parameter: its name in the formulas, where the fit starts, and
/// the closed range it must stay in (infinite ends for none).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FreeParameter {
    /// The name as the formulas use it.
    pub name: String,
    /// Starting value.
    pub start: f64,
    /// Lower bound (`-inf` for none).
    pub lower: f64,
    /// Upper bound (`inf` for none).
    pub upper: f64,
}

impl FreeParameter {
    /// An unbounded parameter.
    pub fn new(name: &str, start: f64) -> Self {
        FreeParameter {
            name: name.to_string(),
            start,
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
        }
    }
}

/// Free parameters from `NAME=START` items and bounds from `NAME=LO:HI`
/// items (an empty side or `inf` for none), as the command line and scene
/// files give them. A bound for a name that is not free is an error.
pub fn parse_free(items: &[String], bounds: &[String]) -> crate::error::Result<Vec<FreeParameter>> {
    use crate::error::Error;
    let malformed = |quantity: Quantity, text: &str, reason: &str| Error::Malformed {
        quantity,
        text: text.to_string(),
        reason: reason.to_string(),
    };
    let mut free = Vec::new();
    for item in items {
        let Some((name, start)) = item.split_once('=') else {
            return Err(malformed(
                Quantity::FreeParameter,
                item,
                "expected NAME=START, e.g. q=1.5",
            ));
        };
        let start: f64 = start
            .trim()
            .parse()
            .map_err(|_| malformed(Quantity::FreeParameter, item, "the start is not a number"))?;
        free.push(FreeParameter::new(name.trim(), start));
    }
    for item in bounds {
        let parsed = item.split_once('=').and_then(|(name, range)| {
            let (lo, hi) = range.split_once(':')?;
            let side = |t: &str, inf: f64| -> Option<f64> {
                match t.trim() {
                    "" => Some(inf),
                    "inf" | "+inf" if inf > 0.0 => Some(inf),
                    "-inf" if inf < 0.0 => Some(inf),
                    v => v.parse::<f64>().ok().filter(|x| x.is_finite()),
                }
            };
            Some((
                name.trim(),
                side(lo, f64::NEG_INFINITY)?,
                side(hi, f64::INFINITY)?,
            ))
        });
        let Some((name, lo, hi)) = parsed else {
            return Err(malformed(
                Quantity::Bound,
                item,
                "expected NAME=LO:HI, e.g. q=0:5 or m=0.1:",
            ));
        };
        let Some(f) = free.iter_mut().find(|f| f.name == name) else {
            return Err(malformed(Quantity::Bound, item, "names no free parameter"));
        };
        f.lower = lo;
        f.upper = hi;
    }
    Ok(free)
}

/// How the foliation of a [`ParametricScene`] is given.
#[derive(Clone, Debug)]
pub enum FoliationInput<'a> {
    /// A formula: `kind` is `omega`, `theta` or `family` (with the label's name).
    Formula {
        /// `omega`, `theta` or `family`.
        kind: &'a str,
        /// The formula.
        source: &'a str,
        /// The family's label name.
        label: &'a str,
    },
    /// A foliation without free parameters (e.g. `--data`).
    Given(crate::model::foliation::FoliationSpec),
}

/// How the stress of a [`ParametricScene`] is given.
#[derive(Clone, Copy, Debug)]
pub enum StressInput<'a> {
    /// A constitutive law (`eq:23`) and the filling height.
    Law {
        /// mu, nu and the pressure.
        law: crate::model::constitutive::LawFormulas<'a>,
        /// Filling height H.
        height: f64,
    },
    /// Three fields of the coordinates.
    Fields {
        /// P'.
        pp: &'a str,
        /// P.
        p: &'a str,
        /// tau.
        tau: &'a str,
    },
}

/// A scene whose formulas have free parameters: what `shearfree balance`
/// fits. The foliation is oriented at the starting values.
#[derive(Clone, Debug)]
pub struct ParametricScene {
    /// The scene.
    pub geometry: crate::model::geometry::Geometry,
    /// The sheets.
    pub foliation: Oriented<FormulaFoliation>,
    /// What the orientation survey at the starting values found.
    pub orientation: crate::model::foliation::Orientation,
    /// The stress.
    pub stress: FormulaStress,
    /// The body force.
    pub body: BodyForce,
    /// The free parameters, in the order of the Jacobian's columns.
    pub free: Vec<FreeParameter>,
}

impl ParametricScene {
    /// The sampled foliation of a scene whose sheets come from data, and
    /// whether e1 and e3 are reversed.
    pub fn sampled(&self) -> Option<(&crate::model::sampled::SampledFoliation, bool)> {
        match &self.foliation.inner {
            FormulaFoliation::Fixed(Fixed(crate::model::foliation::FoliationSpec::Data(d))) => {
                Some((d, self.foliation.flip))
            }
            _ => None,
        }
    }
}

/// How [`ParametricScene::from_formulas`] treats orientation and unused names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BuildOptions {
    /// Orient the foliation by the reference's convention at the starting
    /// values ([`Oriented::auto`]); `false` keeps it as given.
    pub orient: bool,
    /// Leave out free parameters that no formula uses instead of rejecting
    /// them (for comparing laws that use different subsets).
    pub drop_unused: bool,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            orient: true,
            drop_unused: false,
        }
    }
}

impl ParametricScene {
    /// Parse the formulas with the free names bound as variables after each
    /// formula's own (`params` holds the fixed ones) and check the free
    /// parameters: a name that clashes with a coordinate, `theta`, `pi`, the
    /// label or a fixed parameter, that no formula uses, or whose start lies
    /// outside its bounds is an error (unused names are left out instead with
    /// [`BuildOptions::drop_unused`]). `points` orient the foliation as
    /// [`Oriented::auto`] does, at the starting values.
    #[allow(clippy::too_many_arguments)]
    pub fn from_formulas(
        geometry: crate::model::geometry::Geometry,
        foliation: FoliationInput<'_>,
        stress: StressInput<'_>,
        body: BodyForce,
        params: &crate::expr::Params,
        free: Vec<FreeParameter>,
        points: &[[f64; 2]],
        options: BuildOptions,
    ) -> crate::error::Result<Self> {
        use crate::error::Error;
        let bad = |name: &str, reason: String| Error::Malformed {
            quantity: Quantity::FreeParameter,
            text: name.to_string(),
            reason,
        };
        if free.is_empty() && !options.drop_unused {
            return Err(Error::Invalid(
                "no free parameter: name at least one".into(),
            ));
        }
        if free.len() > MAX_FREE {
            return Err(bad(
                &free[MAX_FREE].name,
                format!("at most {MAX_FREE} parameters can be free at once"),
            ));
        }
        let coords = geometry.coordinate_names();
        let label = match &foliation {
            FoliationInput::Formula { kind, label, .. }
                if kind.parse::<FoliationKind>()? == FoliationKind::Family =>
            {
                Some(*label)
            }
            _ => None,
        };
        check_free(&free, params, &coords, label)?;
        // For a second pass without the unused names (a given foliation is
        // moved back out of the parsed one instead of cloned).
        let formula_again = match &foliation {
            FoliationInput::Formula { .. } => Some(foliation.clone()),
            FoliationInput::Given(_) => None,
        };
        let stress_again = stress;
        let names: Vec<&str> = free.iter().map(|f| f.name.as_str()).collect();
        let mut parser = Parser {
            names: &names,
            params,
            used: vec![false; free.len()],
        };
        let fol = parametric_foliation(&mut parser, foliation, geometry)?;
        let stress = parametric_stress(&mut parser, stress, geometry, body)?;
        let used = parser.used;
        if options.drop_unused && used.iter().any(|u| !u) {
            let kept = free
                .into_iter()
                .zip(&used)
                .filter(|(_, u)| **u)
                .map(|(f, _)| f)
                .collect();
            let foliation = match (fol, formula_again) {
                (FormulaFoliation::Fixed(Fixed(spec)), _) => FoliationInput::Given(spec),
                (_, Some(again)) => again,
                (_, None) => return Err(Error::Invalid("internal: foliation input lost".into())),
            };
            return ParametricScene::from_formulas(
                geometry,
                foliation,
                stress_again,
                body,
                params,
                kept,
                points,
                options,
            );
        }
        if let Some(j) = used.iter().position(|u| !u) {
            return Err(bad(
                &free[j].name,
                "is not used by any formula (the foliation, mu, nu, the pressure or the stress fields)"
                    .into(),
            ));
        }
        let start: Vec<f64> = free.iter().map(|f| f.start).collect();
        let (foliation, orientation) =
            Oriented::surveyed(fol, points, options.orient, |f, h, z| {
                f.theta_jet::<f64>(h, z, &start).ok().map(|t| t.0)
            });
        Ok(ParametricScene {
            geometry,
            foliation,
            orientation,
            stress,
            body,
            free,
        })
    }

    /// The starting values, in the order of [`ParametricScene::free`].
    pub fn start(&self) -> Vec<f64> {
        self.free.iter().map(|f| f.start).collect()
    }
}

/// The formulas' parser of a parametric scene: the free names bound after
/// each formula's own variables, and which of them some formula reads.
struct Parser<'a> {
    names: &'a [&'a str],
    params: &'a crate::expr::Params,
    /// used[j]: some formula reads free parameter j.
    used: Vec<bool>,
}

impl Parser<'_> {
    /// `src` with `own` variables and then the free names.
    fn parse(&self, src: &str, own: &[&str], quantity: Quantity) -> crate::error::Result<Expr> {
        let mut vars = own.to_vec();
        vars.extend(self.names);
        Expr::parse(src, &vars, self.params).map_err(|e| crate::error::Error::Formula {
            quantity,
            source: e,
        })
    }

    /// Note the free names `e` reads (its own variables come first).
    fn mark(&mut self, e: &Expr, own: usize) {
        for (j, u) in self.used.iter_mut().enumerate() {
            *u |= e.uses_var(own + j);
        }
    }
}

/// The free parameters checked: names (letters, digits, _), no clash with
/// a coordinate, theta, pi, the label or a fixed parameter, each once, a
/// start inside non-empty bounds.
fn check_free(
    free: &[FreeParameter],
    params: &crate::expr::Params,
    coords: &[&str],
    label: Option<&str>,
) -> crate::error::Result<()> {
    let bad = |name: &str, reason: String| crate::error::Error::Malformed {
        quantity: Quantity::FreeParameter,
        text: name.to_string(),
        reason,
    };
    for (i, f) in free.iter().enumerate() {
        let n = f.name.as_str();
        let valid = n
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !valid {
            return Err(bad(n, "is not a name (letters, digits, _)".into()));
        }
        if coords.contains(&n) || n == "theta" || n == "pi" || label == Some(n) {
            return Err(bad(
                n,
                "clashes with a coordinate, theta, pi or the label".into(),
            ));
        }
        if params.contains_key(n) {
            return Err(bad(
                n,
                "is also given a fixed value (a parameter); give it one role".into(),
            ));
        }
        if free[..i].iter().any(|g| g.name == f.name) {
            return Err(bad(n, "is named twice".into()));
        }
        if f.lower.is_nan() || f.upper.is_nan() || f.lower > f.upper {
            return Err(bad(n, format!("bounds {}..{} are empty", f.lower, f.upper)));
        }
        if !f.start.is_finite() || f.start < f.lower || f.start > f.upper {
            return Err(bad(
                n,
                format!(
                    "start {} lies outside its bounds {}..{}",
                    f.start, f.lower, f.upper
                ),
            ));
        }
    }
    Ok(())
}

/// The parametric foliation of `foliation`; sheets that no free parameter
/// moves take the plain fast path (theta in f64, lifted), so that a law's
/// parameters do not pay for a parameter dual inside omega's jet.
fn parametric_foliation(
    parser: &mut Parser<'_>,
    foliation: FoliationInput<'_>,
    geometry: crate::model::geometry::Geometry,
) -> crate::error::Result<FormulaFoliation> {
    let (kind, source, label) = match foliation {
        FoliationInput::Formula {
            kind,
            source,
            label,
        } => (kind.parse::<FoliationKind>()?, source, label),
        FoliationInput::Given(spec) => return Ok(FormulaFoliation::Fixed(Fixed(spec))),
    };
    if kind == FoliationKind::Family {
        check_label(label, geometry)?;
    }
    let e = parser.parse(source, &kind.variables(geometry, label), kind.into())?;
    parser.mark(&e, 2);
    // The same sheets through the argument of a monotone outer function
    // (FoliationSpec::of_kind does the same): no erfc of nested parameter
    // duals.
    let e = match kind {
        FoliationKind::Omega => e.level_core().unwrap_or(e),
        _ => e,
    };
    if (0..parser.names.len()).all(|j| !e.uses_var(2 + j)) {
        return Ok(FormulaFoliation::Fixed(Fixed(
            crate::model::foliation::FoliationSpec::of_kind(
                kind,
                source,
                geometry,
                label,
                parser.params,
            )?,
        )));
    }
    Ok(match kind {
        FoliationKind::Omega => FormulaFoliation::Level(ParamLevelSet(e)),
        FoliationKind::Theta => FormulaFoliation::Angle(ParamAngleField(e)),
        FoliationKind::Family => FormulaFoliation::Family(ParamCurveFamily { f: e, guess: 0.0 }),
    })
}

/// The parametric stress of `stress`, its scene numbers validated.
fn parametric_stress(
    parser: &mut Parser<'_>,
    stress: StressInput<'_>,
    geometry: crate::model::geometry::Geometry,
    body: BodyForce,
) -> crate::error::Result<FormulaStress> {
    let coords = geometry.coordinate_names();
    match stress {
        StressInput::Law { height, .. } => {
            crate::model::constitutive::validate_scene_numbers(geometry, height, body)?
        }
        StressInput::Fields { .. } => crate::model::constitutive::validate_body(geometry, body)?,
    }
    Ok(match stress {
        StressInput::Law { law, height } => {
            let pressure = if law.pressure.trim() == "hydrostatic" {
                ParamPressure::Hydrostatic
            } else {
                let e = parser.parse(law.pressure, &coords, Quantity::Pressure)?;
                parser.mark(&e, 2);
                ParamPressure::Field(e)
            };
            let law_vars = ["theta", geometry.horizontal(), "z"];
            let mu = parser.parse(law.mu, &law_vars, Quantity::Mu)?;
            let nu = parser.parse(law.nu, &law_vars, Quantity::Nu)?;
            let pressure_constant = match &pressure {
                ParamPressure::Field(e) => e.as_constant(),
                ParamPressure::Hydrostatic => None,
            };
            crate::model::constitutive::validate_constants(
                mu.as_constant(),
                nu.as_constant(),
                pressure_constant,
            )?;
            parser.mark(&mu, 3);
            parser.mark(&nu, 3);
            FormulaStress::Law(ParametricLaw {
                mu,
                nu,
                pressure,
                height,
                body,
            })
        }
        StressInput::Fields { pp, p, tau } => {
            let f = StressFields {
                pp: parser.parse(pp, &coords, Quantity::PPrime)?,
                p: parser.parse(p, &coords, Quantity::P)?,
                tau: parser.parse(tau, &coords, Quantity::Tau)?,
            };
            for e in [&f.pp, &f.p, &f.tau] {
                parser.mark(e, 2);
            }
            FormulaStress::Fields(f)
        }
    })
}
