//! Fit diagnostics for a sampled foliation (`shearfree fit`): how smooth the
//! P-spline was made and why, how large the noise is, how well the surface
//! follows the data, and where the frame is masked, so that a user can judge
//! the fit before trusting kappa.

use crate::error::Result;
use crate::kernel::frame::ShearFreeFrame;
use crate::kernel::uncertainty::frame_std;
use crate::model::field::ScalarField;
use crate::model::foliation::{Orientation, Oriented};
use crate::model::geometry::Geometry;
use crate::model::sampled::{field_from_table, samples_from_table, SampledFoliation};
use crate::model::table::{Samples, Table};
use crate::numerics::pspline::{Criterion, PSplineOptions};

/// The fit as a whole.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FitSummary {
    /// The model, `p-spline`.
    pub model: &'static str,
    /// Where omega came from.
    pub source: String,
    /// The scene.
    pub geometry: Geometry,
    /// Grid lines (h, z); `null` for scattered samples.
    pub grid: Option<[usize; 2]>,
    /// Number of samples (missing grid nodes excluded).
    pub samples: usize,
    /// Grid nodes without a sample (NaN or absent), weighed 0 by the fit.
    pub missing: usize,
    /// Data range [[h0, h1], [z0, z1]].
    pub range: [[f64; 2]; 2],
    /// B-spline degree.
    pub degree: usize,
    /// Order of the penalised differences.
    pub penalty_order: usize,
    /// Spline segments (h, z).
    pub segments: [usize; 2],
    /// Smoothing parameters (lambda_h, lambda_z).
    pub smoothing: [f64; 2],
    /// `given`, or the criterion that chose the smoothing (`risk`: the
    /// unbiased risk with the file's per-node errors).
    pub smoothing_chosen_by: &'static str,
    /// Whether the chosen smoothing is at the edge of the searched range.
    pub smoothing_at_search_edge: bool,
    /// Effective degrees of freedom.
    pub edf: f64,
    /// Noise standard deviation estimated from the residuals.
    pub noise: f64,
    /// When the error bars are propagated from the file's per-node errors
    /// of omega (its `NAME_std` column): their root mean square; else
    /// `null` (the error bars scale with `noise`).
    pub given_noise_rms: Option<f64>,
    /// The correlation length those errors were taken with (0:
    /// independent nodes); `null` without per-node errors.
    pub given_noise_correlation_length: Option<f64>,
    /// RMS of data minus fit.
    pub residual_rms: f64,
    /// Largest |data - fit| / noise.
    pub max_standardised_residual: f64,
    /// Width of the masked band along the data's edges (h, z).
    pub edge_margin: [f64; 2],
    /// Samples where the frame is defined / masked near the edge (or, for
    /// scattered samples, in a gap of the data) / masked
    /// because |grad omega| is within the noise / undefined otherwise.
    pub nodes_defined: usize,
    /// See `nodes_defined`.
    pub nodes_near_edge: usize,
    /// See `nodes_defined`.
    pub nodes_below_noise: usize,
    /// The noise gate: |grad omega| must exceed this many of its standard
    /// errors (`model::sampled::multiple_testing_gate`).
    pub noise_gate: f64,
    /// See `nodes_defined`.
    pub nodes_undefined_otherwise: usize,
    /// Whether e1 and e3 are reversed against grad omega (theta + pi, and
    /// kappa1, kappa3 with the opposite sign), as the other commands orient
    /// the same sheets.
    pub reversed: bool,
}

/// One grid node.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FitNode {
    /// (h, z).
    pub coords: [f64; 2],
    /// The data value.
    pub data: f64,
    /// The fitted value.
    pub fitted: f64,
    /// `ok`, `edge`, `noise` or `undefined`.
    pub status: &'static str,
    /// 0 where the frame is defined, else the reason's
    /// [`crate::error::Undefined::code`].
    pub status_code: u8,
    /// theta, kappa1, kappa3 and their standard deviations where defined:
    /// [theta, theta_std, kappa1, kappa1_std, kappa3, kappa3_std].
    pub frame: Option<[f64; 6]>,
}

/// Diagnostics and the per-node table.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FitReport {
    /// The fit as a whole.
    pub summary: FitSummary,
    /// Every data node.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub nodes: Vec<FitNode>,
}

/// Fit and diagnose a parsed table (text or NumPy). With `auto`, e1 and e3
/// are reversed when most nodes have cos(theta) < -1/2 (as every command
/// orients the sheets, [`Oriented::auto`]); otherwise they follow grad
/// omega.
pub fn fit_table(
    table: &Table,
    name: &str,
    geometry: Geometry,
    column: Option<&str>,
    opt: &PSplineOptions,
    auto: bool,
) -> Result<(Oriented<SampledFoliation>, Orientation, FitReport)> {
    let samples = samples_from_table(table, name, geometry, column)?;
    let fol = SampledFoliation::new(field_from_table(table, &samples, geometry, column, opt)?);
    let nodes: Vec<[f64; 2]> = samples.points().iter().map(|p| [p[0], p[1]]).collect();
    let (fol, orientation) = if auto {
        Oriented::auto(fol, &nodes)
    } else {
        Oriented::as_given(fol, &nodes)
    };
    let report = diagnose(&fol, &samples, opt);
    Ok((fol, orientation, report))
}

/// The diagnostics of a fitted foliation, oriented, against its samples:
/// theta, kappa1 and kappa3 in the oriented frame.
pub fn diagnose(
    oriented: &Oriented<SampledFoliation>,
    s: &Samples,
    opt: &PSplineOptions,
) -> FitReport {
    let fol = &oriented.inner;
    let f = &fol.field;
    let sp = f.spline();
    let geometry = s.geometry();
    let mut nodes = Vec::with_capacity(s.len());
    let (mut ok, mut edge, mut noise, mut other) = (0, 0, 0, 0);
    let (mut sum2, mut worst) = (0.0, 0.0f64);
    for [h, z, data] in s.points() {
        if data.is_nan() {
            // A missing grid node: no sample to compare with.
            continue;
        }
        let fitted = f.value(h, z);
        sum2 += (data - fitted) * (data - fitted);
        if sp.noise > 0.0 {
            worst = worst.max((data - fitted).abs() / sp.noise);
        }
        let frame = ShearFreeFrame::at(geometry, oriented, h, z)
            .and_then(|fr| frame_std(fol, h, z).map(|sd| (fr, sd)));
        let status_code = frame.as_ref().err().map_or(0, |e| e.code());
        let (status, frame) = match frame {
            Ok((fr, sd)) => {
                ok += 1;
                (
                    "ok",
                    Some([
                        fr.theta, sd.theta, fr.kappa1, sd.kappa1, fr.kappa3, sd.kappa3,
                    ]),
                )
            }
            Err(
                crate::error::Undefined::NearDataEdge { .. }
                | crate::error::Undefined::SparseData { .. },
            ) => {
                edge += 1;
                ("edge", None)
            }
            Err(crate::error::Undefined::BelowNoise { .. }) => {
                noise += 1;
                ("noise", None)
            }
            Err(_) => {
                other += 1;
                ("undefined", None)
            }
        };
        nodes.push(FitNode {
            coords: [h, z],
            data,
            fitted,
            status,
            status_code,
            frame,
        });
    }
    let n = s.observed();
    let summary = FitSummary {
        model: "p-spline",
        source: s.source().to_string(),
        geometry,
        grid: f.grid,
        samples: n,
        missing: s.len() - n,
        range: f.range,
        degree: sp.degree(),
        penalty_order: opt.penalty_order,
        segments: sp.segments(),
        smoothing: sp.lambda,
        smoothing_chosen_by: match (opt.smoothing, opt.criterion) {
            (Some(_), _) => "given",
            (None, _) if sp.node_errors().is_some() => "risk",
            (None, Criterion::Gcv) => "gcv",
            (None, Criterion::Reml) => "reml",
        },
        smoothing_at_search_edge: sp.smoothing_at_search_edge,
        edf: sp.edf,
        noise: sp.noise,
        given_noise_rms: sp.node_errors().map(|e| e[0]),
        given_noise_correlation_length: sp.node_errors().map(|e| e[1]),
        residual_rms: (sum2 / n as f64).sqrt(),
        max_standardised_residual: worst,
        edge_margin: f.edge_margin(),
        nodes_defined: ok,
        nodes_near_edge: edge,
        nodes_below_noise: noise,
        noise_gate: fol.noise_gate,
        nodes_undefined_otherwise: other,
        reversed: oriented.flip,
    };
    FitReport { summary, nodes }
}
