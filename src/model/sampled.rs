//! Foliations from data: omega sampled on a grid (PIV, MRI, coarse-grained
//! DEM), smoothed by a P-spline whose derivatives AD takes exactly, so every
//! path that takes a formula (frame, connection, divergences, residuals,
//! traces) takes data unchanged.
//!
//! A fitted field is only trusted where the data define it: inside the
//! rectangle the samples cover (no extrapolation), farther than two spline
//! segments from its edges (where the fit is held from one side only and its
//! derivatives are biased), and where |grad omega|
//! stands out of its own noise by [`SampledFoliation::noise_gate`] standard
//! deviations (the tails, where omega is 0 or 1 within noise, have no normal).

use crate::ad::jet::{Jet2, Jet3};
use crate::ad::DualF64;
use crate::error::{Result, Undefined};
use crate::model::field::ScalarField;
use crate::model::foliation::{Foliation, LevelSet};
use crate::model::geometry::Geometry;
use crate::model::table::{GridSamples, NodeErrors, Samples};
use crate::numerics::pspline::{
    fit_grid, fit_grid_with_errors, fit_scattered, JetWeights, PSpline, PSplineOptions,
};
use nalgebra::{Const, DMatrix, U1};

/// Spline segments masked along each edge of the data. With one, the
/// synthetic zones of tests/it/data.rs with 0.5 % noise still showed edge bias
/// of 4 standard deviations in theta just inside the band; two remove it.
pub const EDGE_SEGMENTS: f64 = 3.0;

/// The largest fraction of the data's extent along a direction that the
/// edge band takes: a field that is nearly polynomial along a direction
/// (the penalty's null space) is smoothed over a window of a third of the
/// data, and is not biased at the edge by it.
pub const EDGE_MAX_FRACTION: f64 = 0.2;

/// Samples needed in the 3 x 3 spline cells around a point of a
/// scattered-data fit (one per cell on average; the automatic segments put
/// about four per cell), besides one in the point's own cell.
pub const MIN_LOCAL_SAMPLES: u32 = 9;

/// omega(h, z) as a P-spline fitted to samples on a grid or scattered.
#[derive(Clone, Debug)]
pub struct SampledField {
    spline: PSpline,
    /// Data range [[h0, h1], [z0, z1]] (for scattered data, the bounding
    /// rectangle).
    pub range: [[f64; 2]; 2],
    /// The scene the data belong to.
    pub geometry: Geometry,
    /// Grid lines (h, z) of grid samples; `None` for scattered samples.
    pub grid: Option<[usize; 2]>,
    /// Number of samples.
    pub samples: usize,
    /// Where omega came from (`omega`, `v_phi / r`, ...).
    pub source: String,
    /// Scattered samples, or a grid with missing nodes: how many samples
    /// fall in each spline cell, for the gap mask.
    occupancy: Option<Occupancy>,
    /// What the field was fitted to, for refits on another basis
    /// ([`SampledField::refit_coarser`]).
    data: Option<std::sync::Arc<FitData>>,
}

/// The samples, their per-node errors and the fit's settings.
#[derive(Debug)]
struct FitData {
    samples: Samples,
    errors: Option<NodeErrors>,
    options: PSplineOptions,
}

/// Samples per spline cell (h-major), and for a grid with missing nodes
/// the nodes each cell would hold if none were missing.
#[derive(Clone, Debug)]
struct Occupancy {
    counts: Vec<u32>,
    full: Option<Vec<u32>>,
}

impl SampledField {
    /// Fit grid samples; a missing node (NaN) has weight 0 and the gaps it
    /// leaves are masked ([`Undefined::SparseData`]).
    pub fn fit(samples: &GridSamples, opt: &PSplineOptions) -> Result<Self> {
        let (nh, nz) = (samples.h.len(), samples.z.len());
        let y = DMatrix::from_fn(nh, nz, |i, j| samples.at(i, j));
        let spline = fit_grid(&samples.h, &samples.z, &y, opt)?;
        Ok(Self::of_grid(samples, spline).keeping(Samples::Grid(samples.clone()), None, opt))
    }

    /// This field with the data it was fitted to.
    fn keeping(
        mut self,
        samples: Samples,
        errors: Option<NodeErrors>,
        opt: &PSplineOptions,
    ) -> Self {
        self.data = Some(std::sync::Arc::new(FitData {
            samples,
            errors,
            options: *opt,
        }));
        self
    }

    /// The same data fitted with `fewer` segments fewer in each direction
    /// (at least one), the smoothing chosen as the original fit chose it:
    /// another basis of about the same resolution. `None` for a field not
    /// fitted here (no data kept).
    pub fn refit_coarser(&self, fewer: usize) -> Option<Result<SampledField>> {
        let (samples, errors, options) = self.fit_data()?;
        let segments = self
            .spline
            .segments()
            .map(|m| m.saturating_sub(fewer).max(1));
        let opt = PSplineOptions {
            segments: Some(segments),
            ..*options
        };
        Some(Self::fit_samples_given(samples, errors, &opt))
    }

    /// The samples the field was fitted to, their per-node errors and the
    /// fit's settings; `None` for a field not fitted here.
    pub fn fit_data(&self) -> Option<(&Samples, Option<&NodeErrors>, &PSplineOptions)> {
        let d = self.data.as_ref()?;
        Some((&d.samples, d.errors.as_ref(), &d.options))
    }

    /// The field of a spline fitted to grid samples, with the occupancy of
    /// its cells when nodes are missing.
    fn of_grid(samples: &GridSamples, spline: PSpline) -> Self {
        let (nh, nz) = (samples.h.len(), samples.z.len());
        let mut field = SampledField {
            spline,
            range: [
                [samples.h[0], samples.h[nh - 1]],
                [samples.z[0], samples.z[nz - 1]],
            ],
            geometry: samples.geometry,
            grid: Some([nh, nz]),
            samples: nh * nz - samples.missing(),
            source: samples.source.clone(),
            occupancy: None,
            data: None,
        };
        if samples.missing() > 0 {
            let [mh, mz] = field.spline.segments();
            let (mut counts, mut full) = (vec![0u32; mh * mz], vec![0u32; mh * mz]);
            for (i, &h) in samples.h.iter().enumerate() {
                for (j, &z) in samples.z.iter().enumerate() {
                    let [a, b] = field.cell(h, z);
                    full[a * mz + b] += 1;
                    counts[a * mz + b] += u32::from(!samples.at(i, j).is_nan());
                }
            }
            field.occupancy = Some(Occupancy {
                counts,
                full: Some(full),
            });
        }
        field
    }

    /// Fit grid samples with per-node errors `e` of omega on the same grid:
    /// [`fit_grid_with_errors`] (the smoothing chosen by the unbiased risk
    /// with their covariance, the error bars propagated from them,
    /// correlated over `e.correlation_length`, 0 when `None`).
    pub fn fit_with_errors(
        samples: &GridSamples,
        e: &NodeErrors,
        opt: &PSplineOptions,
    ) -> Result<Self> {
        let (nh, nz) = (samples.h.len(), samples.z.len());
        if e.h != samples.h || e.z != samples.z || e.std.len() != nh * nz {
            return Err(crate::error::Error::Invalid(format!(
                "per-node errors ({}): a {} x {} grid, not the {nh} x {nz} grid of the samples",
                e.column,
                e.h.len(),
                e.z.len()
            )));
        }
        let y = DMatrix::from_fn(nh, nz, |i, j| samples.at(i, j));
        let std = DMatrix::from_fn(nh, nz, |i, j| e.std[i * nz + j]);
        let l = e.correlation_length.unwrap_or(0.0);
        let spline = fit_grid_with_errors(&samples.h, &samples.z, &y, opt, &std, l)
            .map_err(|err| err.context(format!("`{}`", e.column)))?;
        Ok(Self::of_grid(samples, spline).keeping(
            Samples::Grid(samples.clone()),
            Some(e.clone()),
            opt,
        ))
    }

    /// [`SampledField::fit_with_errors`] for grid samples with per-node
    /// errors `errors`, else [`SampledField::fit_samples`] (scattered
    /// samples do not take them).
    pub fn fit_samples_given(
        samples: &Samples,
        errors: Option<&NodeErrors>,
        opt: &PSplineOptions,
    ) -> Result<Self> {
        match (samples, errors) {
            (Samples::Grid(g), Some(e)) => Self::fit_with_errors(g, e, opt),
            _ => Self::fit_samples(samples, opt),
        }
    }

    /// Fit samples on a grid ([`SampledField::fit`]) or scattered
    /// ([`fit_scattered`]: GCV only, at most 625 coefficients; points in
    /// gaps of the data are masked, [`Undefined::SparseData`]).
    pub fn fit_samples(samples: &Samples, opt: &PSplineOptions) -> Result<Self> {
        let s = match samples {
            Samples::Grid(g) => return Self::fit(g, opt),
            Samples::Scattered(s) => s,
        };
        let spline = fit_scattered(&s.h, &s.z, &s.omega, opt)?;
        let span = |v: &[f64]| {
            v.iter()
                .fold([f64::INFINITY, f64::NEG_INFINITY], |[a, b], &x| {
                    [a.min(x), b.max(x)]
                })
        };
        let mut field = SampledField {
            spline,
            range: [span(&s.h), span(&s.z)],
            geometry: s.geometry,
            grid: None,
            samples: s.omega.len(),
            source: s.source.clone(),
            occupancy: None,
            data: None,
        };
        let [mh, mz] = field.spline.segments();
        let mut counts = vec![0u32; mh * mz];
        for (&h, &z) in s.h.iter().zip(&s.z) {
            let [i, j] = field.cell(h, z);
            counts[i * mz + j] += 1;
        }
        field.occupancy = Some(Occupancy { counts, full: None });
        Ok(field.keeping(samples.clone(), None, opt))
    }

    /// The spline cell (segment indices along h and z) holding (h, z),
    /// clamped to the data's rectangle.
    fn cell(&self, h: f64, z: f64) -> [usize; 2] {
        let [mh, mz] = self.spline.segments();
        let [[h0, h1], [z0, z1]] = self.range;
        let at = |x: f64, lo: f64, hi: f64, m: usize| {
            (((x - lo) / (hi - lo) * m as f64).floor().max(0.0) as usize).min(m - 1)
        };
        [at(h, h0, h1, mh), at(z, z0, z1, mz)]
    }

    /// The fitted spline (smoothing, degrees of freedom, noise estimate,
    /// posterior covariance).
    pub fn spline(&self) -> &PSpline {
        &self.spline
    }

    /// Width of the band along each edge of the data that is masked: the
    /// smoothing's window ([`PSpline::window`]) in h and in z, at least
    /// [`EDGE_SEGMENTS`] spline segments and at most [`EDGE_MAX_FRACTION`]
    /// of the data's extent. Within a window of the edge the
    /// fit leans on one side's data and its bias is not what the change
    /// between smoothing levels shows: on a grid zone whose centre goes as
    /// z^1.5 (kappa1 ~ z^-1/2 at the bottom) a fixed three-segment band left
    /// kappa1 up to 20 standard deviations off in the bottom rows.
    pub fn edge_margin(&self) -> [f64; 2] {
        let [mh, mz] = self.spline.segments();
        let [[h0, h1], [z0, z1]] = self.range;
        let band = |w: f64, m: usize| w.min(m as f64 * EDGE_MAX_FRACTION).max(EDGE_SEGMENTS);
        let [wh, wz] = self.spline.window;
        [
            band(wh, mh) * (h1 - h0) / mh as f64,
            band(wz, mz) * (z1 - z0) / mz as f64,
        ]
    }

    /// Whether (h, z) lies in the data's rectangle.
    pub fn contains(&self, h: f64, z: f64) -> bool {
        let [[h0, h1], [z0, z1]] = self.range;
        (h0..=h1).contains(&h) && (z0..=z1).contains(&z)
    }

    /// Ok inside the data and farther than [`SampledField::edge_margin`]
    /// from their edge: where the fit (and its derivatives) is trusted at
    /// all, before any question of noise.
    pub fn trusted_region(&self, h: f64, z: f64) -> std::result::Result<(), Undefined> {
        let [[h0, h1], [z0, z1]] = self.range;
        if !self.contains(h, z) {
            return Err(Undefined::OutsideData {
                h,
                z,
                h0,
                h1,
                z0,
                z1,
            });
        }
        let [mh, mz] = self.edge_margin();
        if h < h0 + mh || h > h1 - mh || z < z0 + mz || z > z1 - mz {
            return Err(Undefined::NearDataEdge {
                h,
                z,
                margin_h: mh,
                margin_z: mz,
            });
        }
        if let Some(occ) = &self.occupancy {
            let [ci, cj] = self.cell(h, z);
            let [nh, nz] = self.spline.segments();
            let (mut count, mut nodes, own) = (0u32, 0u32, occ.counts[ci * nz + cj]);
            for i in ci.saturating_sub(1)..(ci + 2).min(nh) {
                for j in cj.saturating_sub(1)..(cj + 2).min(nz) {
                    count += occ.counts[i * nz + j];
                    nodes += occ.full.as_ref().map_or(0, |f| f[i * nz + j]);
                }
            }
            // A grid's error bars are the full grid's: trusted where at
            // most a quarter of the neighbourhood's nodes are missing.
            let needed = match occ.full {
                Some(_) => (3 * nodes).div_ceil(4),
                None => MIN_LOCAL_SAMPLES,
            };
            if own == 0 || count < needed {
                return Err(Undefined::SparseData {
                    h,
                    z,
                    count,
                    own,
                    needed,
                });
            }
        }
        Ok(())
    }

    /// The error bars of `Q` linear functionals of omega's jet at (h, z),
    /// each given by its [`JetWeights`]: the fit's bias-aware standard
    /// errors ([`PSpline::bias_aware`]), noise and smoothing bias together.
    pub fn error_bars<const Q: usize>(&self, h: f64, z: f64, w: &[JetWeights; Q]) -> [f64; Q] {
        self.spline.bias_aware(h, z, w).map(|e| e.total())
    }

    /// The error bar of |grad omega| at (h, z) where the fitted gradient is
    /// `g`: the noise gate's and `kernel::uncertainty::frame_std`'s
    /// ([`SampledField::cautious_std`] of the derivative along g / |g|).
    pub fn grad_omega_std(&self, h: f64, z: f64, g: [f64; 2]) -> f64 {
        self.cautious_std(h, z, grad_omega_weights(g))
    }

    /// The error bar of the fitted omega itself at (h, z)
    /// ([`SampledField::cautious_std`]).
    pub fn omega_std(&self, h: f64, z: f64) -> f64 {
        self.cautious_std(h, z, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    }

    /// The larger of the bias-aware standard error and the Bayesian
    /// posterior of one functional: for omega and |grad omega|, whose
    /// smoothing bias in the tails can be a ripple that no smoothing level
    /// removes (an overshoot beyond the plateau, the sheets reversed), which
    /// only the posterior's prior-average bias covers.
    fn cautious_std(&self, h: f64, z: f64, w: JetWeights) -> f64 {
        let [(b, posterior)] = self.spline.bias_aware_with_posterior(h, z, &[w]);
        posterior.max(b.total())
    }

    /// omega with its gradient (g_h, g_z) and Hessian (h_hh, h_hz, h_zz).
    pub fn jet(&self, h: f64, z: f64) -> (f64, [f64; 2], [f64; 3]) {
        let (hh, zz) = crate::ad::jet::seed2_second(h, z);
        let w = self.value(hh, zz);
        let g = w.v1.unwrap_generic(U1, Const::<2>);
        let hs = w.v2.unwrap_generic(Const::<2>, Const::<2>);
        (w.re, [g[0], g[1]], [hs[(0, 0)], hs[(0, 1)], hs[(1, 1)]])
    }
}

/// The samples of omega in a parsed table (text or NumPy), on a grid or
/// scattered, with `name` (the file) in their source: the one path from a
/// data file to samples, for `--data`, scene files and `shearfree fit`.
pub fn samples_from_table(
    table: &crate::model::table::Table,
    name: &str,
    geometry: Geometry,
    column: Option<&str>,
) -> Result<Samples> {
    let mut samples = table.samples(geometry, column)?;
    let source = format!("{} from {name}", samples.source());
    *samples.source_mut() = source;
    Ok(samples)
}

/// Fit a table's samples of omega ([`samples_from_table`]). On a grid whose
/// level function has per-node errors (its `NAME_std` column,
/// [`Table::node_errors`](crate::model::table::Table::node_errors)), the
/// fit's smoothing is chosen and its error bars are propagated from them,
/// correlated over the table's correlation length (0 when it declares
/// none) ([`SampledField::fit_with_errors`]).
pub fn field_from_table(
    table: &crate::model::table::Table,
    samples: &Samples,
    geometry: Geometry,
    column: Option<&str>,
    opt: &PSplineOptions,
) -> Result<SampledField> {
    let errors = table.node_errors(geometry, column)?;
    SampledField::fit_samples_given(samples, errors.as_ref(), opt)
}

/// Take omega from a parsed table (text or NumPy) and fit it.
pub fn sampled_from_table(
    table: &crate::model::table::Table,
    name: &str,
    geometry: Geometry,
    column: Option<&str>,
    opt: &PSplineOptions,
) -> Result<SampledFoliation> {
    let samples = samples_from_table(table, name, geometry, column)?;
    Ok(SampledFoliation::new(field_from_table(
        table, &samples, geometry, column, opt,
    )?))
}

impl ScalarField for SampledField {
    #[inline]
    fn value<D: DualF64>(&self, h: D, z: D) -> D {
        self.spline.value(h, z)
    }
}

/// The sheets of a sampled field: its level sets, where the data define them.
#[derive(Clone, Debug)]
pub struct SampledFoliation {
    /// The fitted field.
    pub field: SampledField,
    /// |grad omega| must exceed this many of its standard errors (the
    /// error bar `frame_std` gives it); default [`multiple_testing_gate`]
    /// of the fit's effective degrees of freedom.
    pub noise_gate: f64,
}

/// The chance, per fit, that some patch of pure noise passes the noise
/// gate ([`multiple_testing_gate`]).
pub const GATE_FALSE_ALARM: f64 = 0.05;

/// The noise gate for a fit with `edf` effective degrees of freedom:
/// sqrt(2 ln(edf / [`GATE_FALSE_ALARM`])), at least 3. Every point of a map
/// is tested, but the fit's noise is correlated over patches, about `edf`
/// of them independent. Where omega is flat the fitted gradient is noise
/// with two components, so |grad omega| / std is Rayleigh, P(> t) =
/// exp(-t^2 / 2): a gate of 3 lets through 1.1 % of the patches, about one
/// per fit of 100 degrees of freedom (in the calibration zones, reversed
/// sheets 3.2 to 4.3 standard errors above the noise, theta off by pi).
/// The gate above keeps the chance that any patch passes below 5 %.
pub fn multiple_testing_gate(edf: f64) -> f64 {
    (2.0 * (edf.max(1.0) / GATE_FALSE_ALARM).ln())
        .sqrt()
        .max(3.0)
}

impl SampledFoliation {
    /// The foliation of a fitted field, with the noise gate of its effective
    /// degrees of freedom ([`multiple_testing_gate`]).
    pub fn new(field: SampledField) -> Self {
        let noise_gate = multiple_testing_gate(field.spline.edf);
        SampledFoliation { field, noise_gate }
    }

    /// These sheets refitted with `scale` times a fresh draw `xi` of the
    /// data's noise added, the smoothing and the noise gate held
    /// ([`PSpline::with_noise`]).
    pub fn with_noise(&self, xi: &[f64], scale: f64) -> Self {
        let mut field = self.field.clone();
        field.spline = field.spline.with_noise(xi, scale);
        SampledFoliation {
            field,
            noise_gate: self.noise_gate,
        }
    }

    /// Ok where the data define a normal: inside the data and with
    /// |grad omega| above the noise gate.
    pub fn admit(&self, h: f64, z: f64) -> std::result::Result<(), Undefined> {
        self.admit_with(h, z, |g, _| (self.field.grad_omega_std(h, z, g), ()))
    }

    /// [`SampledFoliation::admit`] with the noise gate's |grad omega| error
    /// bar computed by `bars` from omega's gradient and Hessian there,
    /// together with whatever else the caller needs at the same point (one
    /// evaluation of the jet and of the error budget): `bars` returns the
    /// error bar and that, which is returned where the point is admitted.
    pub fn admit_with<T>(
        &self,
        h: f64,
        z: f64,
        bars: impl FnOnce([f64; 2], [f64; 3]) -> (f64, T),
    ) -> std::result::Result<T, Undefined> {
        self.field.trusted_region(h, z)?;
        let (_, g, hs) = self.field.jet(h, z);
        let norm = g[0].hypot(g[1]);
        if !norm.is_finite() {
            return Err(Undefined::NonFinite { what: "grad omega" });
        }
        if norm == 0.0 {
            return Err(Undefined::DegenerateGradient);
        }
        let (std, extra) = bars(g, hs);
        if norm <= self.noise_gate * std {
            return Err(Undefined::BelowNoise {
                gradient: norm,
                std,
                gate: self.noise_gate,
            });
        }
        Ok(extra)
    }
}

/// The jet weights of |grad omega|'s linear change at a point whose fitted
/// gradient is `g`: the derivative along the unit normal g / |g|. The noise
/// gate and `kernel::uncertainty::frame_std`'s |grad omega| error bar both
/// take its bias-aware standard error, so that they are one number.
pub(crate) fn grad_omega_weights(g: [f64; 2]) -> JetWeights {
    let norm = g[0].hypot(g[1]);
    [0.0, g[0] / norm, g[1] / norm, 0.0, 0.0, 0.0]
}

impl Foliation for SampledFoliation {
    fn theta<D: DualF64>(&self, h: D, z: D) -> std::result::Result<D, Undefined> {
        self.admit(h.re(), z.re())?;
        LevelSet(&self.field).theta(h, z)
    }

    fn theta_jet(&self, h: f64, z: f64) -> std::result::Result<Jet2, Undefined> {
        self.admit(h, z)?;
        LevelSet(&self.field).theta_jet(h, z)
    }

    fn theta_cartesian(
        &self,
        geometry: Geometry,
        x: [f64; 3],
    ) -> std::result::Result<Jet3, Undefined> {
        self.admit(geometry.horizontal_at(x), x[2])?;
        LevelSet(&self.field).theta_cartesian(geometry, x)
    }
}
