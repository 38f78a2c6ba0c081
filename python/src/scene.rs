//! The scene a Python call gives, built by the library's one rule set
//! (`shearfree::app::SceneSpec::build`); the library's errors with the
//! Python keyword in front.

use crate::sampled::PySampled;
use numpy::PyReadonlyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use shearfree::app::{FoliationSource, LawSpec, Note, OrientationMode, Scene, SceneSpec};
use shearfree::error::Error;
use shearfree::expr::Params;
use shearfree::model::constitutive::BodyForce;
use shearfree::model::foliation::{FoliationSpec, Orientation, Oriented};
use shearfree::model::geometry::Geometry;
use shearfree::Quantity;
use std::collections::HashMap;

/// The Python keyword that gives a quantity, for error messages (`None`:
/// no keyword gives it).
pub(crate) fn keyword_for(quantity: Quantity) -> Option<&'static str> {
    Some(match quantity {
        Quantity::Omega => "omega",
        Quantity::Theta => "theta",
        Quantity::Family => "family",
        Quantity::Label => "label",
        Quantity::Orientation => "orientation",
        Quantity::Mu => "mu",
        Quantity::Nu => "nu",
        Quantity::Pressure => "pressure",
        Quantity::PPrime => "pp",
        Quantity::P => "p",
        Quantity::Tau => "tau",
        Quantity::Height => "height",
        Quantity::RhoG => "rho_g",
        Quantity::Incline => "incline",
        Quantity::Rs => "rs",
        Quantity::InnerRadius => "inner_radius",
        Quantity::OuterRadius => "outer_radius",
        Quantity::Tol => "tol",
        Quantity::Tolerance => "tol",
        Quantity::Point => "r, z",
        Quantity::Points => "r, z",
        Quantity::Parameter => "params",
        Quantity::FreeParameter => "free",
        Quantity::FreeParameters => "free",
        Quantity::Bound => "bounds",
        Quantity::Weights => "weights",
        Quantity::Data => "omega samples",
        Quantity::CorrelationLength => "correlation_length",
        Quantity::Criterion => "criterion",
        Quantity::SmoothingCriterion => "criterion",
        Quantity::Smoothing => "smoothing",
        Quantity::SegmentsAlongH => "segments",
        Quantity::SegmentsAlongZ => "segments",
        Quantity::StressSign => "stress_sign",
        Quantity::ThetaRange => "theta_range",
        Quantity::Bins => "bins",
        Quantity::KernelWidth => "width",
        Quantity::SlitRadius => "rs",
        Quantity::Law
        | Quantity::FrictionLaw
        | Quantity::QuadraticFrictionLaw
        | Quantity::Q
        | Quantity::Alpha
        | Quantity::AlphaRange
        | Quantity::FitAngle
        | Quantity::Widths
        | Quantity::CentrePositions
        | Quantity::Grid
        | Quantity::GridAxis
        | Quantity::GridR
        | Quantity::OutputSlice
        | Quantity::ParameterScan
        | Quantity::Sweep
        | Quantity::Column
        | Quantity::ColumnMap
        | Quantity::Window
        | Quantity::PenaltyOrder
        | Quantity::SplineCoefficients
        | Quantity::ScatteredPoints
        | Quantity::Dump
        | Quantity::Particles
        | Quantity::Kernel
        | Quantity::OuterFactor
        | Quantity::OuterOffset
        | Quantity::Start
        | Quantity::ThetaMax
        | Quantity::CorrelatedNodes
        | Quantity::FitRangeStart
        | Quantity::FitRangeEnd
        | Quantity::GridLinesAlongH
        | Quantity::GridLinesAlongZ
        | Quantity::SplineDegree
        | Quantity::FoliationKind => return None,
    })
}

/// The library error as a `ValueError`, with the keyword in front and, for
/// an unknown name in a formula, how to give it a value.
pub(crate) fn value_error(e: Error) -> PyErr {
    let hint = e
        .unknown_name()
        .map(|n| format!("\n  (give `{n}` a value with params={{\"{n}\": VALUE}})"));
    let e = match &e {
        Error::Context { .. } => e,
        _ => match e.about().and_then(keyword_for) {
            Some(k) => e.context(format!("argument `{k}`")),
            None => e,
        },
    };
    PyValueError::new_err(format!("{e}{}", hint.unwrap_or_default()))
}

pub(crate) fn geometry(name: &str) -> PyResult<Geometry> {
    match name {
        "axisymmetric" => Ok(Geometry::Axisymmetric),
        "planar" => Ok(Geometry::Planar),
        other => Err(PyValueError::new_err(format!(
            "argument `geometry`: `{other}` is not a scene; expected \"axisymmetric\" or \"planar\""
        ))),
    }
}

/// The points (h, z) of two flat arrays of equal length.
pub(crate) fn points(
    h: &PyReadonlyArray1<'_, f64>,
    z: &PyReadonlyArray1<'_, f64>,
) -> PyResult<Vec<[f64; 2]>> {
    let (h, z) = coordinate_slices(h, z)?;
    Ok(h.iter().zip(z).map(|(&a, &b)| [a, b]).collect())
}

/// The coordinate slices of two flat arrays of equal length.
pub(crate) fn coordinate_slices<'a>(
    h: &'a PyReadonlyArray1<'_, f64>,
    z: &'a PyReadonlyArray1<'_, f64>,
) -> PyResult<(&'a [f64], &'a [f64])> {
    let (a, b) = (h.as_slice()?, z.as_slice()?);
    if a.len() != b.len() {
        return Err(PyValueError::new_err(format!(
            "the coordinate arrays have {} and {} points; they must have the same number",
            a.len(),
            b.len()
        )));
    }
    Ok((a, b))
}

/// The foliation arguments of every function.
pub(crate) struct FoliationArgs<'a> {
    pub kind: &'a str,
    pub source: &'a str,
    pub label: &'a str,
    pub data: Option<&'a PySampled>,
}

pub(crate) fn params_of(params: Option<HashMap<String, f64>>) -> Params {
    params.unwrap_or_default().into_iter().collect()
}

/// The scene of a call, by the library's rules: the formula's foliation
/// (or the fitted one), with the law when one is given.
pub(crate) fn scene(
    g: Geometry,
    f: &FoliationArgs<'_>,
    params: Params,
    law: Option<LawSpec>,
) -> PyResult<Scene> {
    let foliation = match f.data {
        Some(d) => FoliationSource::Fitted(Box::new(d.foliation.clone())),
        None => FoliationSource::Formula {
            kind: f.kind.parse().map_err(value_error)?,
            text: f.source.to_string(),
            label: f.label.to_string(),
        },
    };
    SceneSpec {
        geometry: g,
        foliation,
        params,
        law,
    }
    .build()
    .map_err(value_error)
}

/// The formula's foliation (or the fitted one), oriented over the points.
pub(crate) fn foliation(
    g: Geometry,
    f: &FoliationArgs<'_>,
    params: &Params,
    pts: &[[f64; 2]],
    orientation: &str,
) -> PyResult<(Oriented<FoliationSpec>, Orientation)> {
    let mode = orientation_mode(orientation)?;
    let spec = scene(g, f, params.clone(), None)?.foliation;
    Ok(mode.orient(spec, pts))
}

/// The body force: gravity rho g, tilted by the incline.
pub(crate) fn body(rho_g: f64, incline: f64) -> BodyForce {
    BodyForce { rho_g, incline }
}

/// `orientation=` as the library's mode.
pub(crate) fn orientation_mode(orientation: &str) -> PyResult<OrientationMode> {
    orientation.parse().map_err(|_| {
        PyValueError::new_err(format!(
            "argument `orientation`: `{orientation}`; expected \"auto\" or \"as-given\""
        ))
    })
}

/// A note as Python receives it: (kind, value).
pub(crate) type NotePair = (&'static str, f64);

/// The scene's notes as (kind, value) pairs; the Python layer says them
/// in its own words.
pub(crate) fn note_pairs(notes: &[Note]) -> Vec<NotePair> {
    notes
        .iter()
        .map(|n| match n {
            Note::HeightFromData { top } => ("height_from_data", *top),
        })
        .collect()
}

/// An angle as the library reads it: radians (`0.3`, `0.3rad`) or degrees
/// (`30deg`).
#[pyfunction]
pub(crate) fn parse_angle(text: &str) -> PyResult<f64> {
    shearfree::app::parse_angle(text).map_err(value_error)
}
