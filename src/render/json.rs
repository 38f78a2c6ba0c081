//! JSON of the reports whose shape is more than their `Serialize` derive
//! (feature `serde`): shared by the command line and the Python bindings, so
//! that both give the same document.

use serde_json::json;

/// The JSON of a branch selection: the selected branch's torque and curve,
/// the open band's fields where it exists, the dome's apex, the alternatives.
pub fn selection_json(s: &crate::studies::dome::Selection) -> serde_json::Value {
    use crate::studies::dome::Branch;
    let mut v = json!({
        "height": s.height,
        "rs": s.rs,
        "branch": s.branch,
        "torque": s.torque(),
    });
    if let Some(o) = &s.open {
        v["rc"] = json!(o.rc);
        v["slope_at_bottom"] = json!(o.slope_at_bottom);
        v["fenistein_rc"] = json!(o.fenistein_rc);
        v["other_roots"] = json!(o.other_roots);
    }
    if let Some(d) = &s.dome {
        v["apex_height"] = json!(d.apex_height);
    }
    let mut alternatives = Vec::new();
    match s.branch {
        Branch::Open => {
            v["curve"] = json!(s.open.as_ref().map(|o| &o.curve));
            if let Some(d) = &s.dome {
                alternatives.push(
                    json!({"branch": "dome", "torque": d.torque, "apex_height": d.apex_height}),
                );
            }
        }
        Branch::Dome => {
            v["curve"] = json!(s.dome.as_ref().map(|d| &d.curve));
        }
        Branch::InnerWall => {
            v["curve"] = json!(s.wall.as_ref().map(|w| &w.curve));
        }
    }
    if let (Some(d), true) = (&s.dome, s.branch != Branch::Dome) {
        alternatives
            .push(json!({"branch": "dome", "torque": d.torque, "apex_height": d.apex_height}));
    }
    if s.branch != Branch::Open {
        if let Some(o) = &s.open {
            alternatives.push(json!({"branch": "open", "torque": o.torque, "rc": o.rc}));
        }
    }
    if let Some(w) = &s.wall {
        v["contact_height"] = json!(w.contact_height);
        v["wall_torque"] = json!(w.wall_torque);
        if s.branch != Branch::InnerWall {
            alternatives.push(json!({"branch": "inner_wall", "torque": w.torque, "contact_height": w.contact_height}));
        }
    }
    v["ends_on"] = json!(s.branch.ends_on());
    v["cell"] = json!(s.cell);
    v["alternatives"] = json!(alternatives);
    v
}

#[cfg(feature = "balance")]
/// The JSON of one balance fit: the report with the parameters keyed by name.
pub fn balance_json(
    r: &crate::studies::balance::BalanceReport,
    sc: &crate::model::parametric::ParametricScene,
) -> crate::error::Result<serde_json::Value> {
    let mut v = serde_json::to_value(r).map_err(|e| crate::error::Error::Invalid(e.to_string()))?;
    let mut params = serde_json::Map::new();
    for (p, f) in r.parameters.iter().zip(&sc.free) {
        params.insert(
            p.name.clone(),
            json!({
                "value": p.value,
                "std": p.std,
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
        "bins": r.bins,
        "sfs_form": form,
        "theta_alone": r.theta_alone,
        "balance": r.balance,
        "stress_noise": r.stress_noise,
        "omega_noise": r.omega_noise,
        "orientation": {"reversed": r.reversed},
    })
}
