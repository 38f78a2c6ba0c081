//! The sheets `measure` reads theta from: a P-spline of omega
//! (`model::sampled`) or Fenistein's erfc model per height
//! (`studies::fenistein`), each with its error bars.

use super::MeasuredFields;
use crate::error::{Result, Undefined};
use crate::kernel::uncertainty::FrameStd;
use crate::model::field::ScalarField;
use crate::model::foliation::FoliationSpec;
use crate::model::sampled::{SampledField, SampledFoliation};
use crate::numerics::pspline::PSplineOptions;

#[cfg(feature = "balance")]
pub use crate::studies::fenistein::ErfcModel;

/// Without the `balance` feature (whose Levenberg-Marquardt fits it
/// needs) there is no erfc model: this type has no values.
#[cfg(not(feature = "balance"))]
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum ErfcModel {}

/// How `measure` models omega to find the sheets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum SheetModel {
    /// A P-spline of omega over the grid, masked along the data's edges
    /// and where |grad omega| is within its noise.
    #[default]
    Spline,
    /// An erfc profile fitted at each height, Rc(z) and W(z) smoothed by
    /// polynomials (Fenistein's procedure): no edge band, so the sheets
    /// reach the bottom rows; masked where the profile is flat within its
    /// noise ([`ERFC_TAIL_GATE`]).
    Erfc,
}

/// The erfc model's tail mask: a node's sheets are taken as defined where
/// the model's slope along h, |d omega / dh| = exp(-u^2) / (sqrt(pi) |W|)
/// (omega from 0 to 1), exceeds this many times (rms / step) / |W|, with
/// the profile's residual rms and step b at the nearest fitted height: the
/// slope that a profile of width W and that relative noise cannot tell
/// from flat.
pub const ERFC_TAIL_GATE: f64 = 2.0;

/// The erfc model's edge mask: a height's sheets are taken as defined only
/// where its profile reaches |u| = (h - Rc) / |W| >= this on both sides
/// within the data (omega within 2 % of each plateau). On a synthetic zone
/// whose inner plateau the data cut at |u| = 0.86, theta at the top rows
/// was 3-4 of its standard errors off (`tests/it/measure.rs`).
pub const PLATEAU_U: f64 = 1.5;

/// The sheets with what their error bars come from.
pub(super) struct Sheets {
    /// The foliation (the spline's, or the erfc model's formula).
    pub foliation: FoliationSpec,
    /// The erfc model, when the sheets are its.
    pub erfc: Option<ErfcModel>,
    /// The noise of omega: the spline's estimate, or the erfc profiles'
    /// pooled rms.
    pub omega_noise: f64,
    /// With per-node errors of omega (spline only): their rms and
    /// correlation length.
    pub omega_given_noise: Option<[f64; 2]>,
}

impl Sheets {
    /// Fit the sheets of `fields` with `model`.
    pub fn fit(fields: &MeasuredFields, model: SheetModel, opt: &PSplineOptions) -> Result<Self> {
        match model {
            SheetModel::Spline => {
                let field = match &fields.omega_std {
                    Some(e) => SampledField::fit_with_errors(&fields.omega, e, opt)?,
                    None => SampledField::fit(&fields.omega, opt)?,
                };
                let spline = field.spline();
                let (omega_noise, omega_given_noise) = (spline.noise, spline.node_errors());
                Ok(Sheets {
                    foliation: FoliationSpec::Data(Box::new(SampledFoliation::new(field))),
                    erfc: None,
                    omega_noise,
                    omega_given_noise,
                })
            }
            SheetModel::Erfc => fit_erfc(fields),
        }
    }
}

/// The erfc model's sheets of `fields`.
#[cfg(feature = "balance")]
fn fit_erfc(fields: &MeasuredFields) -> Result<Sheets> {
    let m = crate::studies::fenistein::erfc_model(&fields.omega)?;
    let foliation = FoliationSpec::of_kind(
        crate::model::foliation::FoliationKind::Omega,
        &m.omega,
        fields.omega.geometry,
        "s",
        &Default::default(),
    )?;
    Ok(Sheets {
        foliation,
        omega_noise: m.rms,
        erfc: Some(m),
        omega_given_noise: None,
    })
}

/// Without the `balance` feature: an error.
#[cfg(not(feature = "balance"))]
fn fit_erfc(_: &MeasuredFields) -> Result<Sheets> {
    Err(crate::error::Error::Invalid(
        "sheets: the erfc model needs the library's `balance` feature".into(),
    ))
}

/// The error bars of the frame at (h, z) of `foliation` (as
/// [`Sheets::foliation`]): the erfc model's from its tables, with its tail
/// mask and its edge mask (the data's h range); a spline's from the fit.
pub(super) fn bars_at(
    foliation: &FoliationSpec,
    erfc: Option<(&ErfcModel, [f64; 2])>,
    h: f64,
    z: f64,
) -> std::result::Result<FrameStd, Undefined> {
    match (foliation, erfc) {
        (FoliationSpec::Data(d), _) => crate::kernel::uncertainty::frame_std(d.as_ref(), h, z),
        (FoliationSpec::Level(_), Some((m, range))) => erfc_bars(m, range, h, z),
        _ => Err(Undefined::NonFinite {
            what: "the sheets' error bars (no model for them)",
        }),
    }
}

/// The erfc model's error bars at (h, z), with its edge and tail masks
/// (`[h0, h1]` the data's h range).
#[cfg(feature = "balance")]
fn erfc_bars(
    m: &ErfcModel,
    [h0, h1]: [f64; 2],
    h: f64,
    z: f64,
) -> std::result::Result<FrameStd, Undefined> {
    // A profile cut by the data's edge leaves its plateau, and with
    // it W, to the fit's assumption.
    let margin = PLATEAU_U * m.w.at(z).abs();
    let rc = m.rc.at(z);
    if rc - h0 < margin || h1 - rc < margin {
        return Err(Undefined::NearDataEdge {
            h,
            z,
            margin_h: margin,
            margin_z: 0.0,
        });
    }
    // omega = erfc(u) / 2, u = (h - Rc(z)) / W(z): its slope along h
    // against the profile's noise relative to its step, at the
    // nearest fitted height.
    let near = m
        .heights
        .iter()
        .min_by(|a, b| (a.z - z).abs().total_cmp(&(b.z - z).abs()));
    let relative = near.map_or(f64::NAN, |f| f.rms / f.b.abs());
    let w = m.w.at(z).abs();
    let u = (h - m.rc.at(z)) / w;
    let gradient = (-u * u).exp() / (std::f64::consts::PI.sqrt() * w);
    let std = relative / w;
    // NaN (no fitted height) masks too.
    let resolved = gradient > ERFC_TAIL_GATE * std;
    if !resolved {
        return Err(Undefined::BelowNoise {
            gradient,
            std,
            gate: ERFC_TAIL_GATE,
        });
    }
    m.frame_std(h, z)
}

#[cfg(not(feature = "balance"))]
fn erfc_bars(
    m: &ErfcModel,
    _: [f64; 2],
    _: f64,
    _: f64,
) -> std::result::Result<FrameStd, Undefined> {
    match *m {}
}

/// omega of the sheets at (h, z): which sheet the point is on.
pub(super) fn level(foliation: &FoliationSpec, h: f64, z: f64) -> f64 {
    match foliation {
        FoliationSpec::Data(d) => d.field.jet(h, z).0,
        FoliationSpec::Level(l) => l.0.value(h, z),
        _ => f64::NAN,
    }
}
