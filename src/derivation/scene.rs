//! Scene files: a derivation as data (TOML, read with serde; unknown keys
//! are rejected). See `docs/derivations.md` for the format.

use crate::app::{FoliationSource, LawSpec, SceneSpec};
use crate::error::{Error, Result};
use crate::expr::{Expr, Params};
use crate::model::constitutive::Constitutive;
use crate::model::foliation::{FoliationKind, FoliationSpec};
use crate::model::geometry::Geometry;
use crate::model::points::{parse_grid, Grid};
use crate::model::stress::FormulaStress;
use crate::quantity::Quantity;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;
use toml::Spanned;

/// Largest scene file read, in bytes.
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// The foliation section: exactly one of `omega`, `theta`, `family`, `data`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FoliationSection {
    /// A data file of omega samples (docs/data.md), relative to the scene
    /// file's directory; fitted with the default P-spline options.
    pub data: Option<Spanned<String>>,
    /// With `data`: the column holding the level function.
    pub column: Option<String>,
    /// Level function of the scene coordinates.
    pub omega: Option<Spanned<String>>,
    /// Angle field.
    pub theta: Option<Spanned<String>>,
    /// Curve family h = f(z; label).
    pub family: Option<Spanned<String>>,
    /// Label of the family (default A).
    pub label: Option<String>,
}

/// The stress section. With `mu` (and optionally `nu`, `pressure`) it is the
/// constitutive law `eq:23`; with `pp`, `p`, `tau` it is three coordinate fields.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StressSection {
    /// mu(theta).
    pub mu: Option<Spanned<String>>,
    /// nu(theta) (default 1).
    pub nu: Option<Spanned<String>>,
    /// `hydrostatic` (default) or a formula of the coordinates.
    pub pressure: Option<Spanned<String>>,
    /// Filling height H (default 0.6; required with `foliation.data` and a
    /// law).
    pub height: Option<f64>,
    /// rho g (default 1).
    pub rho_g: Option<f64>,
    /// Incline angle (planar inclined plane; default 0).
    pub incline: Option<f64>,
    /// P' as a coordinate field.
    pub pp: Option<Spanned<String>>,
    /// P as a coordinate field.
    pub p: Option<Spanned<String>>,
    /// tau as a coordinate field.
    pub tau: Option<Spanned<String>>,
}

fn default_points() -> usize {
    100
}
fn default_rs() -> f64 {
    1.0
}

/// A numerical check, with the figure it measures.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CheckSpec {
    /// eq. (18), the moving-frame formula and the Cartesian divergence agree on the grid.
    Divergence {
        /// Relative tolerance.
        tol: f64,
    },
    /// The derived connection coefficients match AD at random points of random foliations.
    Connection {
        /// Number of points.
        #[serde(default = "default_points")]
        points: usize,
    },
    /// Every exact derived step matches the numerical residual at random points of the scene.
    Steps {
        /// Number of points.
        #[serde(default = "default_points")]
        points: usize,
        /// Relative tolerance.
        tol: f64,
    },
    /// The force residual of the scene vanishes on the grid.
    Residual {
        /// Largest |R| allowed.
        max: f64,
    },
    /// Unger's centre curve exists and balances forces with constant mu.
    Unger {
        /// Filling height.
        height: f64,
        /// Slit radius.
        #[serde(default = "default_rs")]
        rs: f64,
    },
    /// The Euler-Lagrange equation of `eq:26` is `eq:alpha` on random trial curves.
    EulerLagrange {
        /// Number of trial curves.
        #[serde(default = "default_points")]
        curves: usize,
    },
    /// The power-law family scan.
    FamilyScan {
        /// Exponents alpha.
        alpha: Vec<f64>,
        /// Tolerance on alpha - 2.
        tol: f64,
        /// Filling height.
        height: f64,
    },
    /// The planar tension test.
    Tension {
        /// Exponents alpha.
        alpha: Vec<f64>,
    },
    /// eq:res solves eq:30 and the level curves grow as z^(1/(1+q)).
    SmallTheta {
        /// Values of q.
        q: Vec<f64>,
        /// Tolerance on the exponent.
        tol: f64,
    },
}

/// A scene file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// What the file shows.
    pub title: String,
    /// Labels of the reference it reproduces.
    #[serde(default)]
    pub reference: Vec<String>,
    /// `axisymmetric` or `planar`.
    pub geometry: Spanned<String>,
    /// The foliation.
    pub foliation: Spanned<FoliationSection>,
    /// The stress model.
    #[serde(default)]
    pub stress: Option<StressSection>,
    /// Named parameters of the formulas.
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
    /// The grid, `A0:A1:N,B0:B1:M`.
    pub grid: Spanned<String>,
    /// The symbolic steps after the balance.
    #[serde(default)]
    pub steps: Vec<Spanned<String>>,
    /// The numerical checks.
    #[serde(default)]
    pub check: Vec<CheckSpec>,
    /// The conclusion, printed when every check passes.
    pub conclusion: Option<String>,
}

/// A scene file read and validated: formulas parsed, names resolved.
pub struct Scene {
    /// The file it came from.
    pub path: String,
    /// The file as written.
    pub file: SceneFile,
    /// The geometry.
    pub geometry: Geometry,
    /// The foliation.
    pub foliation: FoliationSpec,
    /// The constitutive law, when the stress section gives mu.
    pub law: Option<Constitutive>,
    /// Coordinate stress fields otherwise (defaults where not given).
    pub fields: FormulaStress,
    /// The grid.
    pub grid: Grid,
    /// Parameters.
    pub params: Params,
}

/// For an error reported at a table header (serde reports errors inside
/// internally tagged tables there), find the line and key in that table
/// whose value the message quotes, e.g. `invalid type: string "small"`.
fn key_in_table(src: &str, header_line: usize, msg: &str) -> Option<(usize, String)> {
    let quoted = msg
        .split_once("invalid type: ")
        .and_then(|(_, rest)| rest.split_once(", expected"))
        .map(|(v, _)| {
            v.split_once(' ')
                .map(|(_, val)| val.trim_matches('`').to_string())
                .unwrap_or_default()
        })?;
    for (i, line) in src.lines().enumerate().skip(header_line) {
        let t = line.trim();
        if t.starts_with('[') {
            break;
        }
        if let Some((k, v)) = t.split_once('=')
            && (v.trim() == quoted || v.trim().trim_matches('"') == quoted.trim_matches('"'))
        {
            return Some((i + 1, k.trim().to_string()));
        }
    }
    None
}

fn line_of(src: &str, offset: usize) -> usize {
    src[..offset.min(src.len())].matches('\n').count() + 1
}

impl Scene {
    /// Read and validate a scene file. Every error names the file, and where
    /// it can the line and the key.
    pub fn load(path: &Path) -> Result<Scene> {
        let name = path.display().to_string();
        let meta = std::fs::metadata(path)
            .map_err(|e| Error::Invalid(format!("{name}: cannot read: {e}")))?;
        if meta.is_dir() {
            return Err(Error::Invalid(format!(
                "{name}: is a directory, not a scene file"
            )));
        }
        if meta.len() > MAX_FILE_BYTES {
            return Err(Error::Invalid(format!(
                "{name}: {} bytes is larger than the {MAX_FILE_BYTES}-byte limit",
                meta.len()
            )));
        }
        let bytes =
            std::fs::read(path).map_err(|e| Error::Invalid(format!("{name}: cannot read: {e}")))?;
        let src = String::from_utf8(bytes).map_err(|e| {
            Error::Invalid(format!(
                "{name}: not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ))
        })?;
        Scene::parse(&name, &src)
    }

    /// Validate a scene given as text (`name` is used in messages).
    pub fn parse(name: &str, src: &str) -> Result<Scene> {
        let file: SceneFile = toml::from_str(src).map_err(|e| {
            let msg = e.message().trim().to_string();
            match e.span() {
                Some(sp) => {
                    let l = line_of(src, sp.start);
                    let text = src.lines().nth(l - 1).unwrap_or("").trim();
                    // Name the key when the line assigns one (type errors carry no key).
                    match text.split_once('=') {
                        Some((key, _)) if !text.starts_with('[') => {
                            Error::Invalid(format!("{name}:{l}: key `{}`: {msg}", key.trim()))
                        }
                        _ => match key_in_table(src, l, &msg) {
                            Some((kl, key)) => {
                                Error::Invalid(format!("{name}:{kl}: key `{key}`: {msg}"))
                            }
                            None => Error::Invalid(format!("{name}:{l}: {msg} (at `{text}`)")),
                        },
                    }
                }
                None => Error::Invalid(format!("{name}: {msg}")),
            }
        })?;
        let at = |sp: std::ops::Range<usize>| line_of(src, sp.start);
        let geometry: Geometry = file.geometry.get_ref().parse().map_err(|e: String| {
            Error::Invalid(format!(
                "{name}:{}: key `geometry`: {e}",
                at(file.geometry.span())
            ))
        })?;
        let mut params = Params::new();
        for (k, v) in &file.params {
            if !v.is_finite() {
                return Err(Error::Invalid(format!(
                    "{name}: key `params.{k}`: {v} is not finite"
                )));
            }
            params.insert(k.clone(), *v);
        }
        let place = Place { name, src };
        let stress = file.stress.clone().unwrap_or_default();
        let spec = SceneSpec {
            geometry,
            foliation: foliation_source(&place, &file.foliation, geometry)?,
            params,
            law: law_spec(&place, &stress, file.foliation.get_ref().data.is_some())?,
        };
        let built = spec
            .build()
            .map_err(|e| place.key_error(e, file.foliation.get_ref(), &stress))?;
        let params = built.params;
        let coords = geometry.coordinate_names();
        for (sp, key) in [
            (&stress.pp, "stress.pp"),
            (&stress.p, "stress.p"),
            (&stress.tau, "stress.tau"),
        ] {
            if let Some(sp) = sp {
                Expr::parse(sp.get_ref(), &coords, &params).map_err(|e| place.at(sp, key, e))?;
            }
        }
        let fields = FormulaStress::from_formulas(
            geometry,
            stress.pp.as_ref().map(|s| s.get_ref().as_str()),
            stress.p.as_ref().map(|s| s.get_ref().as_str()),
            stress.tau.as_ref().map(|s| s.get_ref().as_str()),
            &params,
        )?;
        let grid = parse_grid(file.grid.get_ref()).map_err(|e| {
            Error::Invalid(format!("{name}:{}: key `grid`: {e}", at(file.grid.span())))
        })?;
        for st in &file.steps {
            if super::steps::Step::named(st.get_ref()).is_none() {
                return Err(Error::Invalid(format!(
                    "{name}:{}: key `steps`: unknown step `{}` (known: {})",
                    at(st.span()),
                    st.get_ref(),
                    super::steps::STEPS.join(", ")
                )));
            }
        }
        Ok(Scene {
            path: name.to_string(),
            file,
            geometry,
            foliation: built.foliation,
            law: built.law,
            fields,
            grid,
            params,
        })
    }
}

/// The file a scene came from, for errors with line and key.
struct Place<'a> {
    name: &'a str,
    src: &'a str,
}

impl Place<'_> {
    /// `error` at the line of `sp`, under `key`.
    fn at(&self, sp: &Spanned<String>, key: &str, error: impl std::fmt::Display) -> Error {
        let line = line_of(self.src, sp.span().start);
        Error::Invalid(format!("{}:{line}: key `{key}`: {error}", self.name))
    }

    /// A build error with the key (and the line, where the key has one)
    /// of the quantity it names.
    fn key_error(&self, e: Error, fol: &FoliationSection, stress: &StressSection) -> Error {
        let Some(key) = e.about().and_then(scene_key) else {
            return e.context(format!("{}: key `stress`", self.name));
        };
        let span = match e.about() {
            Some(Quantity::Omega) => &fol.omega,
            Some(Quantity::Theta) => &fol.theta,
            Some(Quantity::Family | Quantity::Label) => &fol.family,
            Some(Quantity::Mu) => &stress.mu,
            Some(Quantity::Nu) => &stress.nu,
            Some(Quantity::Pressure) => &stress.pressure,
            _ => &None,
        };
        match span {
            Some(sp) => self.at(sp, key, &e),
            None => e.context(format!("{}: key `{key}`", self.name)),
        }
    }
}

/// The scene file's key of a quantity (`None`: no key gives it).
fn scene_key(quantity: Quantity) -> Option<&'static str> {
    Some(match quantity {
        Quantity::Omega => "foliation.omega",
        Quantity::Theta => "foliation.theta",
        Quantity::Family => "foliation.family",
        Quantity::Label => "foliation.label",
        Quantity::Mu => "stress.mu",
        Quantity::Nu => "stress.nu",
        Quantity::Pressure => "stress.pressure",
        Quantity::PPrime => "stress.pp",
        Quantity::P => "stress.p",
        Quantity::Tau => "stress.tau",
        Quantity::Height => "stress.height",
        Quantity::RhoG => "stress.rho_g",
        Quantity::Incline => "stress.incline",
        Quantity::Point => "grid",
        Quantity::Grid => "grid",
        Quantity::GridAxis => "grid",
        Quantity::Parameter => "params",
        Quantity::Data => "foliation.data",
        Quantity::Column => "foliation.column",
        Quantity::FoliationKind
        | Quantity::Orientation
        | Quantity::Law
        | Quantity::FrictionLaw
        | Quantity::QuadraticFrictionLaw
        | Quantity::Rs
        | Quantity::InnerRadius
        | Quantity::OuterRadius
        | Quantity::Tol
        | Quantity::Tolerance
        | Quantity::Q
        | Quantity::Alpha
        | Quantity::AlphaRange
        | Quantity::FitAngle
        | Quantity::Widths
        | Quantity::CentrePositions
        | Quantity::Points
        | Quantity::GridR
        | Quantity::OutputSlice
        | Quantity::ParameterScan
        | Quantity::FreeParameter
        | Quantity::FreeParameters
        | Quantity::Bound
        | Quantity::Weights
        | Quantity::Sweep
        | Quantity::ColumnMap
        | Quantity::CorrelationLength
        | Quantity::Window
        | Quantity::Criterion
        | Quantity::SmoothingCriterion
        | Quantity::Smoothing
        | Quantity::SplineDegree
        | Quantity::PenaltyOrder
        | Quantity::SegmentsAlongH
        | Quantity::SegmentsAlongZ
        | Quantity::SplineCoefficients
        | Quantity::ScatteredPoints
        | Quantity::StressSign
        | Quantity::ThetaRange
        | Quantity::Bins
        | Quantity::Dump
        | Quantity::Particles
        | Quantity::Kernel
        | Quantity::KernelWidth
        | Quantity::OuterFactor
        | Quantity::OuterOffset
        | Quantity::SlitRadius
        | Quantity::Start
        | Quantity::ThetaMax
        | Quantity::CorrelatedNodes
        | Quantity::FitRangeStart
        | Quantity::FitRangeEnd
        | Quantity::GridLinesAlongH
        | Quantity::GridLinesAlongZ => return None,
    })
}

/// The sheets the foliation section gives: exactly one of a formula (by
/// its kind) or a data file (relative to the scene file), fitted with the
/// default P-spline options.
fn foliation_source(
    place: &Place<'_>,
    section: &Spanned<FoliationSection>,
    geometry: Geometry,
) -> Result<FoliationSource> {
    let fol = section.get_ref();
    let label = fol.label.clone().unwrap_or_else(|| "A".into());
    let formulas: Vec<(FoliationKind, &Spanned<String>)> = FoliationKind::ALL
        .into_iter()
        .zip([&fol.omega, &fol.theta, &fol.family])
        .filter_map(|(k, v)| v.as_ref().map(|v| (k, v)))
        .collect();
    let line = line_of(place.src, section.span().start);
    let name = place.name;
    match (formulas.as_slice(), &fol.data) {
        ([], Some(sp)) => {
            let base = Path::new(name).parent().unwrap_or(Path::new("."));
            let path = base.join(sp.get_ref());
            let key = "foliation.data";
            let table = crate::model::table::read_data_file(&path, geometry)
                .map_err(|e| place.at(sp, key, e))?;
            let fitted = crate::model::sampled::sampled_from_table(
                &table,
                &path.display().to_string(),
                geometry,
                fol.column.as_deref(),
                &crate::numerics::pspline::PSplineOptions::default(),
            )
            .map_err(|e| place.at(sp, key, e))?;
            Ok(FoliationSource::Fitted(Box::new(fitted)))
        }
        ([(kind, sp)], None) => Ok(FoliationSource::Formula {
            kind: *kind,
            text: sp.get_ref().clone(),
            label,
        }),
        ([], None) => Err(Error::Invalid(format!(
            "{name}:{line}: key `foliation`: give one of `omega`, `theta`, `family` or `data`"
        ))),
        _ => Err(Error::Invalid(format!(
            "{name}:{line}: key `foliation`: give only one of `omega`, `theta`, `family` or `data`"
        ))),
    }
}

/// The law the stress section gives (with `mu`); with data the height is
/// required (the data's unit is unknown: no default H can stand for it).
fn law_spec(place: &Place<'_>, stress: &StressSection, data: bool) -> Result<Option<LawSpec>> {
    let Some(mu) = &stress.mu else {
        return Ok(None);
    };
    if data && stress.height.is_none() {
        return Err(place.at(
            mu,
            "stress.height",
            "required with `foliation.data` and a law (the filling height H, in the data's unit)",
        ));
    }
    let text = |s: &Option<Spanned<String>>, default: &str| {
        s.as_ref()
            .map_or_else(|| default.to_string(), |s| s.get_ref().trim().to_string())
    };
    Ok(Some(LawSpec {
        mu: mu.get_ref().clone(),
        nu: text(&stress.nu, "1"),
        pressure: text(&stress.pressure, "hydrostatic"),
        height: stress.height,
        rho_g: stress.rho_g.unwrap_or(1.0),
        incline: stress.incline.unwrap_or(0.0),
    }))
}
