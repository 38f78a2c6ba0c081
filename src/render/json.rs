//! JSON of the reports whose shape is more than their `Serialize` derive
//! (feature `serde`): shared by the command line and the Python bindings, so
//! that both give the same document.

use serde_json::json;

/// The JSON of a branch selection. The top-level fields are the selected
/// branch's (its torque, curve and own quantities: `rc` and
/// `slope_at_bottom` of an open band, `apex_height` of a dome,
/// `contact_height` and `wall_torque` of an inner-wall branch) beside
/// Fenistein's law at this height; `alternatives` lists every other solution
/// that was found, each distinct (other roots of the same branch included),
/// in order of torque.
pub fn selection_json(s: &crate::studies::dome::Selection) -> serde_json::Value {
    use crate::studies::dome::Branch;
    let mut v = json!({
        "height": s.height,
        "rs": s.rs,
        "branch": s.branch,
        "torque": s.torque(),
        "fenistein_rc": crate::studies::unger::fenistein_rc(s.height, s.rs),
    });
    let mut alternatives: Vec<(f64, serde_json::Value)> = Vec::new();
    if let Some(o) = &s.open {
        let fields = json!({"branch": "open", "torque": o.torque, "rc": o.rc, "slope_at_bottom": o.slope_at_bottom});
        if s.branch == Branch::Open {
            merge(&mut v, fields);
            v["curve"] = json!(o.curve);
        } else {
            alternatives.push((o.torque, fields));
        }
        for [rc, t] in &o.other_roots {
            alternatives.push((*t, json!({"branch": "open", "torque": t, "rc": rc})));
        }
    }
    if let Some(d) = &s.dome {
        let fields = json!({"branch": "dome", "torque": d.torque, "apex_height": d.apex_height});
        if s.branch == Branch::Dome {
            merge(&mut v, fields);
            v["curve"] = json!(d.curve);
        } else {
            alternatives.push((d.torque, fields));
        }
        for [a, t] in &d.other_roots {
            alternatives.push((*t, json!({"branch": "dome", "torque": t, "apex_height": a})));
        }
    }
    if let Some(w) = &s.wall {
        let fields = json!({"branch": "inner_wall", "torque": w.torque, "contact_height": w.contact_height, "wall_torque": w.wall_torque});
        if s.branch == Branch::InnerWall {
            merge(&mut v, fields);
            v["curve"] = json!(w.curve);
        } else {
            alternatives.push((w.torque, fields));
        }
    }
    alternatives.sort_by(|a, b| a.0.total_cmp(&b.0));
    v["ends_on"] = json!(s.branch.ends_on());
    v["cell"] = json!(s.cell);
    v["alternatives"] = json!(alternatives.into_iter().map(|a| a.1).collect::<Vec<_>>());
    v
}

/// Copy the fields of the object `from` into the object `into`.
fn merge(into: &mut serde_json::Value, from: serde_json::Value) {
    if let (Some(a), serde_json::Value::Object(b)) = (into.as_object_mut(), from) {
        a.extend(b);
    }
}

#[cfg(feature = "balance")]
/// The JSON of one balance fit: the report with the parameters keyed by
/// name, the `question` it answers and its `answer`.
pub fn balance_json(
    r: &crate::studies::balance::BalanceReport,
    sc: &crate::model::parametric::ParametricScene,
    question: &str,
) -> crate::error::Result<serde_json::Value> {
    let mut v = serde_json::to_value(r).map_err(|e| crate::error::Error::Invalid(e.to_string()))?;
    v["question"] = json!(question);
    v["answer"] = json!(crate::studies::balance::answer(r));
    if let Some(g) = r.data.as_ref().and_then(|d| d.goodness.as_ref()) {
        v["data"]["goodness"]["verdict"] = json!(g.verdict());
        v["effective_aic"] = json!(r.effective_aic());
    }
    let mut params = serde_json::Map::new();
    for (p, f) in r.parameters.iter().zip(&sc.free) {
        params.insert(
            p.name.clone(),
            json!({
                "value": p.value,
                "std": p.std,
                "scatter_std": p.scatter_std,
                "sign_determined": match (p.value, p.std) {
                    (Some(v), Some(s)) => Some(v.abs() > 2.0 * s),
                    _ => None,
                },
                "start": p.start,
                "lower": f.lower.is_finite().then_some(f.lower),
                "upper": f.upper.is_finite().then_some(f.upper),
                "at_bound": p.at_bound,
                "value_at_stop": p.value_at_stop,
            }),
        );
    }
    v["parameter_order"] = json!(r.parameters.iter().map(|p| &p.name).collect::<Vec<_>>());
    v["parameters"] = serde_json::Value::Object(params);
    v["undetermined"] = json!(r
        .undetermined
        .iter()
        .map(|u| json!({
            "combination": u.combination.iter().map(|(n, c)| json!({"parameter": n, "coefficient": c})).collect::<Vec<_>>(),
            "relative_singular_value": u.relative_singular_value,
        }))
        .collect::<Vec<_>>());
    v["geometry"] = json!(sc.geometry.to_string());
    v["orientation"] = json!({
        "reversed": sc.orientation.flip,
        "defined_at_start": sc.orientation.defined,
        "backwards_after": sc.orientation.backwards_after,
    });
    Ok(v)
}

/// The JSON of a `measure` report: the bins, the `eq:stressr` departures
/// under their names, the theta-alone test, the balance of the measured
/// stress and the noise estimates (per-point values are in the CSV).
pub fn measure_json(r: &crate::studies::measure::MeasureReport) -> serde_json::Value {
    let [a, b, c] = &r.sfs_form;
    let mut form = serde_json::Map::new();
    for (name, d) in [
        ("s12_over_p", a),
        ("s13_over_p", b),
        ("s22_minus_s33_over_p", c),
    ] {
        form.insert(format!("rms_{name}"), json!(d.rms));
        form.insert(format!("max_{name}"), json!(d.max));
        form.insert(format!("mean_{name}"), json!(d.mean));
        form.insert(format!("mean_{name}_std"), json!(d.mean_std));
        form.insert(format!("noise_rms_{name}"), json!(d.rms_noise));
        form.insert(format!("chi2_per_dof_{name}"), json!(d.chi2_per_dof));
    }
    json!({
        "geometry": r.geometry.to_string(),
        "nodes": r.points.len(),
        "defined": r.defined,
        "binning": r.binning,
        "theta_range": r.theta_range,
        "bins": r.bins,
        "sfs_form": form,
        "theta_alone": r.theta_alone,
        "balance": r.balance,
        "stress_noise": r.stress_noise,
        "stress_errors_given": r.stress_errors_given,
        "correlated_nodes": r.correlated_nodes,
        "omega_noise": r.omega_noise,
        "sheets": r.sheets,
        "erfc_model": r.erfc,
        "omega_errors_given": r.omega_given_noise.map(|[rms, l]| {
            serde_json::json!({"rms": rms, "correlation_length": l})
        }),
        "orientation": {"reversed": r.reversed},
    })
}

/// The JSON of a residual report, written into `w` as it is serialised
/// (pretty-printed; no tree of values is built for the points, so a large
/// report costs its text, not a tree several times its size). The document
/// is `serde_json::to_value(report)` with `extra` merged in at the top and
/// each defined point's error bars as `"uncertainty"` (`bars`, by point
/// index); its keys are in alphabetical order, as that tree's are.
pub fn write_residual_json(
    w: impl std::io::Write,
    report: &crate::kernel::residual::ResidualReport,
    bars: Option<&[crate::kernel::uncertainty::ErrorBars]>,
    extra: &serde_json::Map<String, serde_json::Value>,
) -> serde_json::Result<()> {
    let mut top = extra.clone();
    top.insert("geometry".into(), serde_json::to_value(report.geometry)?);
    top.insert("summary".into(), serde_json::to_value(&report.summary)?);
    write_document(w, &top, &ResidualPointsJson { report, bars })
}

/// A report's JSON written into `w` as it is serialised: the keys of `top`
/// and `"points"`, the `n` points given one at a time by `point(i)` as small
/// trees, so that memory holds one point's tree, not the whole document's.
/// Pretty-printed, keys in alphabetical order at every level (the bytes of
/// the whole document built as one tree).
pub fn write_points_json(
    w: impl std::io::Write,
    top: &serde_json::Map<String, serde_json::Value>,
    n: usize,
    point: impl Fn(usize) -> serde_json::Result<serde_json::Value>,
) -> serde_json::Result<()> {
    write_document(w, top, &PointsByIndex { n, point })
}

/// `top` with `"points"` at its place in alphabetical order.
fn write_document<P: serde::Serialize>(
    w: impl std::io::Write,
    top: &serde_json::Map<String, serde_json::Value>,
    points: &P,
) -> serde_json::Result<()> {
    use serde::ser::{SerializeMap, Serializer};
    let mut ser = serde_json::Serializer::pretty(w);
    let mut map = ser.serialize_map(Some(top.len() + 1))?;
    let mut points_written = false;
    for (k, v) in top.iter().filter(|(k, _)| k.as_str() != "points") {
        if !points_written && k.as_str() > "points" {
            map.serialize_entry("points", points)?;
            points_written = true;
        }
        map.serialize_entry(k, v)?;
    }
    if !points_written {
        map.serialize_entry("points", points)?;
    }
    map.end()
}

/// The points of [`write_points_json`].
struct PointsByIndex<F> {
    n: usize,
    point: F,
}

impl<F: Fn(usize) -> serde_json::Result<serde_json::Value>> serde::Serialize for PointsByIndex<F> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = s.serialize_seq(Some(self.n))?;
        for i in 0..self.n {
            let v = (self.point)(i).map_err(serde::ser::Error::custom)?;
            seq.serialize_element(&v)?;
        }
        seq.end()
    }
}

/// A point's error bars as JSON: `{"grad_omega", "kappa1", "kappa3",
/// "residual" (with a law), "theta"}` (the tree of what
/// [`write_residual_json`] writes for them).
pub fn uncertainty_json(b: &crate::kernel::uncertainty::PointBars) -> serde_json::Value {
    // A map of numbers: serialising it into a tree cannot fail.
    serde_json::to_value(UncertaintyJson(b)).unwrap_or_default()
}

/// The points of [`write_residual_json`], serialised one by one.
struct ResidualPointsJson<'a> {
    report: &'a crate::kernel::residual::ResidualReport,
    bars: Option<&'a [crate::kernel::uncertainty::ErrorBars]>,
}

impl serde::Serialize for ResidualPointsJson<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = s.serialize_seq(Some(self.report.points.len()))?;
        for (i, p) in self.report.points.iter().enumerate() {
            let bar = crate::kernel::uncertainty::bars_at(self.bars, i);
            seq.serialize_element(&ResidualPointJson { p, bar })?;
        }
        seq.end()
    }
}

/// One point of [`write_residual_json`], keys in alphabetical order.
struct ResidualPointJson<'a> {
    p: &'a crate::kernel::residual::ResidualPoint,
    bar: Option<crate::kernel::uncertainty::PointBars>,
}

impl serde::Serialize for ResidualPointJson<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use crate::kernel::outcome::Outcome;
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(None)?;
        m.serialize_entry("coords", &self.p.coords)?;
        match &self.p.outcome {
            Outcome::Ok(v) => {
                m.serialize_entry("kappa1", &v.kappa1)?;
                m.serialize_entry("kappa3", &v.kappa3)?;
                m.serialize_entry("norm", &v.norm)?;
                m.serialize_entry("relative", &v.relative)?;
                m.serialize_entry("residual", &v.residual)?;
                m.serialize_entry("status", "ok")?;
                m.serialize_entry("stress", &v.stress)?;
                m.serialize_entry("theta", &v.theta)?;
                if let Some(b) = &self.bar {
                    m.serialize_entry("uncertainty", &UncertaintyJson(b))?;
                }
            }
            Outcome::Undefined { reason, detail } => {
                // The detail's fields sorted as well (a small tree, only
                // where the point is undefined).
                let detail = serde_json::to_value(detail).map_err(serde::ser::Error::custom)?;
                m.serialize_entry("detail", &detail)?;
                m.serialize_entry("reason", reason)?;
                m.serialize_entry("status", "undefined")?;
            }
        }
        m.end()
    }
}

/// A point's error bars: `{"grad_omega", "kappa1", "kappa3", "residual"
/// (with a law), "theta"}`.
struct UncertaintyJson<'a>(&'a crate::kernel::uncertainty::PointBars);

impl serde::Serialize for UncertaintyJson<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let (f, r) = (&self.0.frame, &self.0.residual);
        let mut m = s.serialize_map(None)?;
        m.serialize_entry("grad_omega", &f.grad_omega)?;
        m.serialize_entry("kappa1", &f.kappa1)?;
        m.serialize_entry("kappa3", &f.kappa3)?;
        if let Some(r) = r {
            m.serialize_entry("residual", r)?;
        }
        m.serialize_entry("theta", &f.theta)?;
        m.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::uncertainty::{FrameStd, PointBars};

    /// The streamed document is the tree's, to the byte: defined and
    /// undefined points, error bars with and without the residual's, a
    /// missing `relative`, a NaN, and extra keys on both sides of "points".
    #[test]
    fn the_streamed_residual_json_is_the_tree_printed() {
        use crate::model::foliation::LevelSet;
        let fol = LevelSet(crate::scalar_field!(|r, z| -(r - (z * z + 1.0).sqrt())));
        let g = crate::model::geometry::Geometry::Axisymmetric;
        let law = crate::model::constitutive::Constitutive::constant_mu(0.4, 1.0, 1.0);
        let pts = [[0.9, 0.2], [0.0, 0.3], [1.1, 0.4], [-1.0, 0.1], [1.3, 0.5]];
        let mut rep = crate::kernel::residual::run_residual(g, &fol, &law, &pts);
        if let crate::kernel::outcome::Outcome::Ok(v) = &mut rep.points[2].outcome {
            v.relative = None;
            v.kappa3 = f64::NAN;
        }
        let bar = |residual| {
            Some(PointBars {
                frame: FrameStd {
                    theta: 1e-3,
                    theta_noise: 1e-3,
                    kappa1: 0.25,
                    kappa3: 3.5e-7,
                    grad_omega: 0.125,
                },
                residual,
            })
        };
        let bars = [bar(Some([1.0, 2.0, 3.0])), None, bar(None), None];
        let mut extra = serde_json::Map::new();
        extra.insert(
            "orientation".into(),
            json!({"flipped": false, "e3": "as given"}),
        );
        extra.insert("produced_by".into(), json!({"program": "shearfree"}));
        extra.insert("a_first".into(), json!(1.5));
        for bars in [None, Some(&bars[..])] {
            let mut tree = serde_json::to_value(&rep).unwrap();
            for (k, v) in &extra {
                tree[k] = v.clone();
            }
            for (p, b) in tree["points"]
                .as_array_mut()
                .unwrap()
                .iter_mut()
                .zip(bars.unwrap_or(&[]))
            {
                if let Some(b) = b {
                    let mut u = json!({"theta": b.frame.theta, "kappa1": b.frame.kappa1,
                        "kappa3": b.frame.kappa3, "grad_omega": b.frame.grad_omega});
                    if let Some(r) = b.residual {
                        u["residual"] = json!(r);
                    }
                    p["uncertainty"] = u;
                }
            }
            let mut out = Vec::new();
            write_residual_json(&mut out, &rep, bars, &extra).unwrap();
            let want = serde_json::to_string_pretty(&tree).unwrap();
            assert_eq!(String::from_utf8(out).unwrap(), want);
            assert!(
                want.contains("\"detail\"") && want.contains("\"uncertainty\"") == bars.is_some()
            );
        }
    }

    /// Points given one at a time print as the whole tree would, with the
    /// other keys on both sides of "points" in alphabetical order.
    #[test]
    fn points_by_index_print_as_the_tree() {
        let points: Vec<serde_json::Value> = (0..4)
            .map(|i| json!({"z": i, "a": [i as f64 * 0.5, f64::NAN], "m": {"y": 1, "b": null}}))
            .collect();
        let mut top = serde_json::Map::new();
        for k in ["zeta", "alpha", "points", "q"] {
            top.insert(k.into(), json!({"k": k, "b": 2}));
        }
        let mut out = Vec::new();
        write_points_json(&mut out, &top, points.len(), |i| Ok(points[i].clone())).unwrap();
        let mut tree = serde_json::Value::Object(top);
        tree["points"] = json!(points);
        assert_eq!(
            String::from_utf8(out).unwrap(),
            serde_json::to_string_pretty(&tree).unwrap()
        );
        // A point that cannot be made is an error, not a short document.
        let r = write_points_json(Vec::new(), &serde_json::Map::new(), 2, |i| {
            if i == 1 {
                Err(serde::ser::Error::custom("no point"))
            } else {
                Ok(json!(1))
            }
        });
        assert!(r.unwrap_err().to_string().contains("no point"));
    }
}
