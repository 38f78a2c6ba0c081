//! The fitted field of sampled omega as a Python object, and `fit`, which
//! makes one.

use super::*;

/// A fitted field as Python sees it: `shearfree.fit` returns one, and every
/// function takes it as `data=`.
#[pyclass(name = "SampledFoliation", module = "shearfree._native", frozen)]
pub(crate) struct PySampled {
    pub(crate) foliation: SampledFoliation,
    pub(crate) criterion: &'static str,
}

#[pymethods]
impl PySampled {
    /// The scene of the data: "axisymmetric" or "planar".
    #[getter]
    fn geometry(&self) -> String {
        self.foliation.field.geometry.to_string()
    }

    /// The smoothing model: "spline" (a tensor-product P-spline).
    #[getter]
    fn model(&self) -> &'static str {
        "spline"
    }

    /// How the smoothing was chosen: "gcv", "reml" or "given".
    #[getter]
    fn criterion(&self) -> &'static str {
        self.criterion
    }

    /// The smoothing parameters (lambda_h, lambda_z).
    #[getter]
    fn smoothing(&self) -> (f64, f64) {
        let l = self.foliation.field.spline().lambda;
        (l[0], l[1])
    }

    /// The estimated standard deviation of the noise of omega.
    #[getter]
    fn noise_std(&self) -> f64 {
        self.foliation.field.spline().noise
    }

    /// Effective degrees of freedom of the fit.
    #[getter]
    fn edf(&self) -> f64 {
        self.foliation.field.spline().edf
    }

    /// Spline segments (along h, along z).
    #[getter]
    fn segments(&self) -> (usize, usize) {
        let s = self.foliation.field.spline().segments();
        (s[0], s[1])
    }

    /// Grid lines of the samples (along h, along z), or None for scattered
    /// samples.
    #[getter]
    fn grid(&self) -> Option<(usize, usize)> {
        self.foliation.field.grid.map(|g| (g[0], g[1]))
    }

    /// Number of samples fitted.
    #[getter]
    fn samples(&self) -> usize {
        self.foliation.field.samples
    }

    /// The rectangle the data cover, ((h0, h1), (z0, z1)).
    #[getter]
    fn range(&self) -> ((f64, f64), (f64, f64)) {
        let [[a, b], [c, d]] = self.foliation.field.range;
        ((a, b), (c, d))
    }

    /// The band along each edge where the fit is not trusted (h, z).
    #[getter]
    fn edge_margin(&self) -> (f64, f64) {
        let m = self.foliation.field.edge_margin();
        (m[0], m[1])
    }

    /// |grad omega| must exceed this many of its standard deviations.
    #[getter]
    fn noise_gate(&self) -> f64 {
        self.foliation.noise_gate
    }

    /// Whether the smoothing search stopped at the edge of its range.
    #[getter]
    fn smoothing_at_search_edge(&self) -> bool {
        self.foliation.field.spline().smoothing_at_search_edge
    }

    /// The fitted omega and its standard deviation at the points (h, z)
    /// (`SampledField::omega_std`: the larger of the bias-aware error and
    /// the posterior), as arrays of the coordinates' broadcast shape (NaN
    /// outside the data). `outputs`: the names wanted (omega always comes;
    /// without `omega_std` it is not computed).
    #[pyo3(signature = (h, z, outputs=None))]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        h: &Bound<'py, PyAny>,
        z: &Bound<'py, PyAny>,
        outputs: Option<Vec<String>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        if let Some(bad) = outputs
            .iter()
            .flatten()
            .find(|o| !["omega", "omega_std"].contains(&o.as_str()))
        {
            return Err(PyValueError::new_err(format!(
                "argument `outputs`: `{bad}` is not an output of evaluate; expected some of omega, omega_std"
            )));
        }
        let want_std = outputs
            .as_ref()
            .is_none_or(|o| o.iter().any(|n| n == "omega_std"));
        // The package's own broadcasting rule, so that evaluate reads
        // coordinates as every other function does.
        let coords = py
            .import("shearfree")?
            .getattr("_coordinates")?
            .call1((h, z))?;
        let (shape, h, z): (
            Vec<usize>,
            PyReadonlyArray1<'py, f64>,
            PyReadonlyArray1<'py, f64>,
        ) = coords.extract()?;
        let pts = points(&h, &z)?;
        let field = &self.foliation.field;
        let (value, std): (Vec<f64>, Vec<f64>) = py.detach(|| {
            if !want_std {
                let v = pts
                    .par_iter()
                    .map(|p| match field.contains(p[0], p[1]) {
                        true => field.jet(p[0], p[1]).0,
                        false => f64::NAN,
                    })
                    .collect();
                return (v, Vec::new());
            }
            pts.par_iter()
                .map(|p| {
                    if field.contains(p[0], p[1]) {
                        let (v, ..) = field.jet(p[0], p[1]);
                        (v, field.omega_std(p[0], p[1]))
                    } else {
                        (f64::NAN, f64::NAN)
                    }
                })
                .unzip()
        });
        let d = PyDict::new(py);
        d.set_item("omega", value.into_pyarray(py).reshape(shape.clone())?)?;
        if want_std {
            d.set_item("omega_std", std.into_pyarray(py).reshape(shape)?)?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let f = &self.foliation.field;
        let s = f.spline();
        format!(
            "SampledFoliation(model='spline', geometry='{}', {}, segments={}x{}, smoothing=({:.3e}, {:.3e}) by {}, edf={:.1}, noise_std={:.3e}, source='{}')",
            f.geometry,
            match f.grid {
                Some([a, b]) => format!("grid={a}x{b}"),
                None => format!("scattered={}", f.samples),
            },
            s.segments()[0],
            s.segments()[1],
            s.lambda[0],
            s.lambda[1],
            self.criterion,
            s.edf,
            s.noise,
            f.source
        )
    }
}

/// Fit a P-spline to grid samples of omega given as flat columns.
#[pyfunction]
#[pyo3(signature = (h, z, omega, geometry_name, smoothing=None, segments=None, criterion="gcv", noise_gate=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn fit(
    py: Python<'_>,
    h: PyReadonlyArray1<'_, f64>,
    z: PyReadonlyArray1<'_, f64>,
    omega: PyReadonlyArray1<'_, f64>,
    geometry_name: &str,
    smoothing: Option<(f64, f64)>,
    segments: Option<(usize, usize)>,
    criterion: &str,
    noise_gate: Option<f64>,
) -> PyResult<PySampled> {
    let g = geometry(geometry_name)?;
    let pts = points(&h, &z)?;
    let w = omega.as_slice()?;
    if w.len() != pts.len() {
        return Err(PyValueError::new_err(format!(
            "omega has {} values for {} points",
            w.len(),
            pts.len()
        )));
    }
    let mut opt = PSplineOptions::default();
    let mut label = "gcv";
    match criterion {
        "gcv" => {}
        "reml" => {
            opt.criterion = Criterion::Reml;
            label = "reml";
        }
        other => {
            return Err(PyValueError::new_err(format!(
                "argument `criterion`: `{other}`; expected \"gcv\" or \"reml\""
            )))
        }
    }
    if let Some((a, b)) = smoothing {
        if !(a.is_finite() && b.is_finite() && a > 0.0 && b > 0.0) {
            return Err(PyValueError::new_err(format!(
                "argument `smoothing`: ({a}, {b}); both lambdas must be positive and finite"
            )));
        }
        opt.smoothing = Some([a, b]);
        label = "given";
    }
    if let Some((a, b)) = segments {
        if !((1..=120).contains(&a) && (1..=120).contains(&b)) {
            return Err(PyValueError::new_err(format!(
                "argument `segments`: ({a}, {b}); expected whole numbers in 1..=120"
            )));
        }
        opt.segments = Some([a, b]);
    }
    if let Some(gate) = noise_gate.filter(|g| !(g.is_finite() && *g >= 0.0)) {
        return Err(PyValueError::new_err(format!(
            "argument `noise_gate`: {gate}; must be a finite number >= 0"
        )));
    }
    let [hn, zn] = g.coordinate_names();
    // The samples as a table, so that the checks of data files (NaN rows,
    // duplicates, scattered points, constant omega) apply; "lines" are the
    // flat indices of the input, 0-based.
    let table = Table {
        correlation_length: None,
        names: vec![hn.to_string(), zn.to_string(), "omega".to_string()],
        rows: pts
            .iter()
            .zip(w)
            .enumerate()
            .map(|(i, (p, &v))| (i, vec![p[0], p[1], v]))
            .collect(),
    };
    let fol = py.detach(|| {
        let mut samples = table.samples(g, None)?;
        *samples.source_mut() = "omega from arrays".to_string();
        SampledField::fit_samples(&samples, &opt).map(SampledFoliation::new)
    });
    let mut foliation =
        fol.map_err(|e| value_error(e.context("the samples (flat index where a line is named)")))?;
    if let Some(gate) = noise_gate {
        foliation.noise_gate = gate;
    }
    Ok(PySampled {
        foliation,
        criterion: label,
    })
}
