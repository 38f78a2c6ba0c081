//! [`SceneSpec`]: the geometry, the sheets, the parameters and the law as
//! a front end gives them, and [`SceneSpec::build`], which applies every
//! rule once: the implied names H and rho_g, the filling height of data
//! scenes, the parameters' checks, the foliation's kind and the law.

use crate::error::{Error, Result};
use crate::expr::Params;
use crate::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use crate::model::foliation::{FoliationKind, FoliationSpec};
use crate::model::geometry::Geometry;
use crate::model::sampled::SampledFoliation;
use crate::quantity::Quantity;

/// The filling height H of a formula scene whose height is not given: the
/// reference's demo cell (Rs = 1).
pub const DEFAULT_HEIGHT: f64 = 0.6;

/// The names a law scene gives every formula: the filling height H and
/// rho g ([`add_law_names`]).
pub const LAW_NAMES: [&str; 2] = ["H", "rho_g"];

/// Where the sheets come from.
#[derive(Clone, Debug)]
pub enum FoliationSource {
    /// A formula of `kind`; `label` names a family's label (`A` by default).
    Formula {
        /// How the formula gives the sheets.
        kind: FoliationKind,
        /// The formula as written.
        text: String,
        /// The family's label name.
        label: String,
    },
    /// The level sets of samples already fitted (a front end reads and fits
    /// its data files with its own options).
    Fitted(Box<SampledFoliation>),
}

impl FoliationSource {
    /// The foliation in `geometry`: the formula parsed by its kind with
    /// `params` ([`FoliationSpec::of_kind`]), or the fitted data, which
    /// must belong to `geometry`.
    pub fn into_spec(self, geometry: Geometry, params: &Params) -> Result<FoliationSpec> {
        match self {
            FoliationSource::Formula { kind, text, label } => {
                FoliationSpec::of_kind(kind, &text, geometry, &label, params)
            }
            FoliationSource::Fitted(d) if d.field.geometry != geometry => {
                Err(Error::Invalid(format!(
                    "data: the samples were fitted in the {} scene, not the {geometry} one",
                    d.field.geometry
                )))
            }
            FoliationSource::Fitted(d) => Ok(FoliationSpec::Data(d)),
        }
    }
}

/// A constitutive law (`eq:23`) as text, with the filling and gravity.
#[derive(Clone, Debug)]
pub struct LawSpec {
    /// mu(theta) (and of the coordinates).
    pub mu: String,
    /// nu(theta).
    pub nu: String,
    /// `hydrostatic` or a formula of the coordinates.
    pub pressure: String,
    /// The filling height H; `None`: the top of fitted data, or
    /// [`DEFAULT_HEIGHT`] for a formula scene.
    pub height: Option<f64>,
    /// rho g.
    pub rho_g: f64,
    /// The incline of a planar scene (radians).
    pub incline: f64,
}

/// An angle as text: radians (`0.3`, `0.3rad`) or degrees (`30deg`).
pub fn parse_angle(text: &str) -> Result<f64> {
    let t = text.trim();
    let (num, scale) = if let Some(d) = t.strip_suffix("deg") {
        (d, std::f64::consts::PI / 180.0)
    } else {
        (t.strip_suffix("rad").unwrap_or(t), 1.0)
    };
    let bad = || Error::Malformed {
        quantity: Quantity::Incline,
        text: text.to_string(),
        reason: "not an angle: radians (0.3) or degrees (30deg)".into(),
    };
    let v = num.trim().parse::<f64>().map_err(|_| bad())? * scale;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(bad())
    }
}

/// What the build did that the user did not write, for the front end to
/// say in its own words.
#[derive(Clone, Debug, PartialEq)]
pub enum Note {
    /// No height was given with fitted data: H is the top of the data.
    HeightFromData {
        /// The data's largest z.
        top: f64,
    },
}

/// A scene as a front end gives it.
#[derive(Clone, Debug)]
pub struct SceneSpec {
    /// Axisymmetric (r, z) or planar (x, z).
    pub geometry: Geometry,
    /// The sheets.
    pub foliation: FoliationSource,
    /// Named parameters of the formulas.
    pub params: Params,
    /// The law, for the jobs that evaluate one.
    pub law: Option<LawSpec>,
}

/// A scene built: every formula parsed, the rules applied.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The geometry.
    pub geometry: Geometry,
    /// The sheets, not yet oriented (see
    /// [`OrientationMode::orient`](crate::model::foliation::OrientationMode::orient)).
    pub foliation: FoliationSpec,
    /// The parameters, with H and rho g by name when a law is given.
    pub params: Params,
    /// The law.
    pub law: Option<Constitutive>,
    /// The filling height used (with a law).
    pub height: Option<f64>,
    /// What the build assumed.
    pub notes: Vec<Note>,
}

impl SceneSpec {
    /// Apply the rules once and build the scene:
    /// - every parameter finite;
    /// - with a law: H is the height given, else the top of fitted data
    ///   ([`Note::HeightFromData`]), else [`DEFAULT_HEIGHT`]; H and rho_g
    ///   are names every formula may use, and a parameter of the same name
    ///   with another value is an error;
    /// - fitted data must belong to the scene's geometry;
    /// - the foliation's formula is parsed by its kind
    ///   ([`FoliationSpec::of_kind`]), the law by [`Constitutive::from_formulas`].
    pub fn build(self) -> Result<Scene> {
        let SceneSpec {
            geometry,
            foliation,
            mut params,
            law,
        } = self;
        if let Some((name, v)) = params.iter().find(|(_, v)| !v.is_finite()) {
            return Err(Error::OutOfRange {
                quantity: Quantity::Parameter,
                value: *v,
                expected: "must be finite",
            }
            .context(format!("parameter `{name}`")));
        }
        let mut notes = Vec::new();
        let data_top = match &foliation {
            FoliationSource::Fitted(d) => Some(d.field.range[1][1]),
            FoliationSource::Formula { .. } => None,
        };
        // The law with its filling height.
        let law = match law {
            Some(l) => {
                let (h, note) = filling_height(l.height, data_top);
                notes.extend(note);
                add_law_names(&mut params, h, l.rho_g, &[])?;
                Some((l, h))
            }
            None => None,
        };
        let foliation = foliation.into_spec(geometry, &params)?;
        let height = law.as_ref().map(|(_, h)| *h);
        let law = law
            .map(|(l, h)| {
                Constitutive::from_formulas(
                    geometry,
                    LawFormulas {
                        mu: &l.mu,
                        nu: &l.nu,
                        pressure: &l.pressure,
                    },
                    h,
                    BodyForce {
                        rho_g: l.rho_g,
                        incline: l.incline,
                    },
                    &params,
                )
            })
            .transpose()?;
        Ok(Scene {
            geometry,
            foliation,
            params,
            law,
            height,
            notes,
        })
    }
}

/// The filling height H: the one given; else, for data, the data's top
/// (their largest z, `data_top`) with [`Note::HeightFromData`] (the data's
/// unit is unknown, so no fixed default can stand for it); else
/// [`DEFAULT_HEIGHT`].
pub fn filling_height(given: Option<f64>, data_top: Option<f64>) -> (f64, Option<Note>) {
    match (given, data_top) {
        (Some(h), _) => (h, None),
        (None, Some(top)) => (top, Some(Note::HeightFromData { top })),
        (None, None) => (DEFAULT_HEIGHT, None),
    }
}

/// `params` with the law's names H (`height`) and rho_g added, except
/// those that are `free` (fitted) parameters; a name also given as a
/// parameter with another value is [`Error::GivenTwice`].
pub fn add_law_names(params: &mut Params, height: f64, rho_g: f64, free: &[&str]) -> Result<()> {
    let [h, g] = LAW_NAMES;
    for (name, value, quantity) in [(h, height, Quantity::Height), (g, rho_g, Quantity::RhoG)] {
        if free.contains(&name) {
            continue;
        }
        match params.get(name) {
            Some(v) if *v != value => {
                return Err(Error::GivenTwice {
                    name: name.to_string(),
                    parameter: *v,
                    quantity,
                    value,
                })
            }
            _ => {
                params.insert(name.to_string(), value);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::foliation::OrientationMode;

    fn formula(text: &str) -> FoliationSource {
        FoliationSource::Formula {
            kind: FoliationKind::Omega,
            text: text.into(),
            label: "A".into(),
        }
    }

    fn law(height: Option<f64>) -> LawSpec {
        LawSpec {
            mu: "0.4".into(),
            nu: "1".into(),
            pressure: "hydrostatic".into(),
            height,
            rho_g: 2.0,
            incline: 0.0,
        }
    }

    #[test]
    fn a_law_scene_names_h_and_rho_g_for_every_formula() {
        let spec = SceneSpec {
            geometry: Geometry::Axisymmetric,
            foliation: formula("r - H*z - rho_g"),
            params: Params::new(),
            law: Some(law(None)),
        };
        let s = spec.build().unwrap();
        assert_eq!(s.height, Some(DEFAULT_HEIGHT));
        assert_eq!(s.params.get("H"), Some(&DEFAULT_HEIGHT));
        assert_eq!(s.params.get("rho_g"), Some(&2.0));
        assert!(s.law.is_some() && s.notes.is_empty());
        // Without a law the names are not defined.
        let bare = SceneSpec {
            geometry: Geometry::Axisymmetric,
            foliation: formula("r - H*z"),
            params: Params::new(),
            law: None,
        };
        let e = bare.build().unwrap_err().to_string();
        assert!(e.contains("H"), "{e}");
    }

    #[test]
    fn a_name_given_twice_with_two_values_is_refused() {
        let mut params = Params::new();
        params.insert("H".into(), 0.5);
        let spec = SceneSpec {
            geometry: Geometry::Planar,
            foliation: formula("x - z"),
            params: params.clone(),
            law: Some(law(Some(0.7))),
        };
        let e = spec.build().unwrap_err().to_string();
        assert!(
            e.contains("`H` is given twice") && e.contains("give it once"),
            "{e}"
        );
        assert!(e.contains("0.5") && e.contains("0.7"), "{e}");
        // The same value twice is one value.
        let same = SceneSpec {
            geometry: Geometry::Planar,
            foliation: formula("x - z"),
            params,
            law: Some(law(Some(0.5))),
        };
        assert_eq!(same.build().unwrap().height, Some(0.5));
    }

    #[test]
    fn a_parameter_that_is_not_finite_is_refused() {
        let mut params = Params::new();
        params.insert("a".into(), f64::NAN);
        let spec = SceneSpec {
            geometry: Geometry::Planar,
            foliation: formula("x - a*z"),
            params,
            law: None,
        };
        let e = spec.build().unwrap_err().to_string();
        assert!(e.contains("`a`") && e.contains("finite"), "{e}");
    }

    #[test]
    fn the_height_is_given_or_the_datas_top_or_the_default() {
        assert_eq!(filling_height(Some(0.3), Some(35.0)), (0.3, None));
        assert_eq!(
            filling_height(None, Some(35.0)),
            (35.0, Some(Note::HeightFromData { top: 35.0 }))
        );
        assert_eq!(filling_height(None, None), (DEFAULT_HEIGHT, None));
        // A free H is fitted, not implied.
        let mut p = Params::new();
        p.insert("H".into(), 0.5);
        add_law_names(&mut p, 0.6, 1.0, &["H"]).unwrap();
        assert_eq!(p.get("H"), Some(&0.5));
        assert_eq!(p.get("rho_g"), Some(&1.0));
        assert!(add_law_names(&mut p, 0.6, 1.0, &[]).is_err());
    }

    #[test]
    fn angles_read_in_radians_or_degrees() {
        assert_eq!(parse_angle("0.3").unwrap(), 0.3);
        assert_eq!(parse_angle("0.3rad").unwrap(), 0.3);
        assert!((parse_angle("30deg").unwrap() - std::f64::consts::PI / 6.0).abs() < 1e-15);
        assert!((parse_angle(" -45 deg").unwrap() + std::f64::consts::PI / 4.0).abs() < 1e-15);
        for bad in ["", "deg", "thirty", "1e999", "nan"] {
            let e = parse_angle(bad).unwrap_err().to_string();
            assert!(e.contains("incline") && e.contains("30deg"), "{bad}: {e}");
        }
    }

    #[test]
    fn orientation_modes_read_as_the_front_ends_spell_them() {
        for (t, m) in [
            ("auto", OrientationMode::Auto),
            ("as-given", OrientationMode::AsGiven),
            ("as_given", OrientationMode::AsGiven),
        ] {
            assert_eq!(t.parse::<OrientationMode>().unwrap(), m);
        }
        assert!("backwards".parse::<OrientationMode>().is_err());
    }
}
