//! The branch a law's zone takes: the open band ([`super::solve`]) or the
//! dome ([`super::solve_dome`]), whichever has the smaller torque, the
//! filling height where they switch, and the report both front ends print.

use super::{solve, solve_dome, AngleLaw, Centre, LawDome};
use crate::studies::dome::Branch;
use crate::studies::unger::{self, UngerError, UngerOptions};

/// Both branches of a law at one filling height and the one the torque selects.
#[derive(Debug)]
pub struct LawSelection {
    /// Filling height H.
    pub height: f64,
    /// Slit radius Rs.
    pub rs: f64,
    /// The branch of least torque ([`Branch::Open`] or [`Branch::Dome`]);
    /// none when neither exists.
    pub branch: Option<Branch>,
    /// The open band (the centre reaches the surface), or why there is none.
    pub open: Result<Centre, UngerError>,
    /// The dome, or why there is none.
    pub dome: Result<LawDome, UngerError>,
}

impl LawSelection {
    /// Why neither branch exists: both reasons in one sentence.
    pub fn neither(&self) -> String {
        let why = |e: Option<&UngerError>| e.map(|e| e.to_string()).unwrap_or_default();
        format!(
            "no open band ({}) and no dome ({})",
            why(self.open.as_ref().err()),
            why(self.dome.as_ref().err())
        )
    }

    /// The selected branch's torque (NaN when neither exists).
    pub fn torque(&self) -> f64 {
        match (self.branch, &self.open, &self.dome) {
            (Some(Branch::Open), Ok(o), _) => o.torque,
            (Some(Branch::Dome), _, Ok(d)) => d.torque,
            _ => f64::NAN,
        }
    }
}

/// Solve the open band and the dome of `law` at `height` and select the one
/// of least torque; an error only for bad input.
pub fn select(
    law: &AngleLaw,
    height: f64,
    rs: f64,
    opt: &UngerOptions,
) -> Result<LawSelection, UngerError> {
    unger::check_inputs(height, rs, opt)?;
    let open = solve(law, height, rs, opt);
    let dome = solve_dome(law, height, rs, opt);
    let branch = match (&open, &dome) {
        (Ok(o), Ok(d)) if d.torque < o.torque => Some(Branch::Dome),
        (Ok(_), _) => Some(Branch::Open),
        (Err(_), Ok(_)) => Some(Branch::Dome),
        (Err(_), Err(_)) => None,
    };
    Ok(LawSelection {
        height,
        rs,
        branch,
        open,
        dome,
    })
}

/// Where a law's zone switches from the open band to the dome.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct LawTransition {
    /// Slit radius Rs.
    pub rs: f64,
    /// The filling height where the open band and the dome have equal torque.
    pub transition_height: f64,
    /// The dome's apex height there.
    pub apex_height_at_transition: f64,
    /// The torque of both branches there.
    pub torque_at_transition: f64,
}

/// The lowest filling height in H/Rs = 0.05..2 where the torques of the
/// open band and the dome cross (the dome lower above it): a scan in steps
/// of 0.05 Rs for the switch of the selected branch, a scan in steps of
/// 0.0025 Rs inside that step for the crossing, and regula falsi.
pub fn transition(
    law: &AngleLaw,
    rs: f64,
    opt: &UngerOptions,
) -> Result<LawTransition, UngerError> {
    unger::check_inputs(rs, rs, opt)?;
    super::dome::apex_cone_angles(law)?;
    let quick = UngerOptions { samples: 2, ..*opt };
    let pick = |h: f64| select(law, h * rs, rs, &quick).map(|s| s.branch);
    let diff = |h: f64| -> Option<f64> {
        let s = select(law, h * rs, rs, &quick).ok()?;
        Some(s.open.ok()?.torque - s.dome.ok()?.torque)
    };
    let coarse: Vec<f64> = (1..=40).map(|i| 0.05 * i as f64).collect();
    let mut last_open = None;
    for &h in &coarse {
        match pick(h)? {
            Some(Branch::Open) => last_open = Some(h),
            Some(Branch::Dome) if last_open.is_some() => {
                let a = h - 0.05;
                let fine: Vec<(f64, Option<f64>)> = (0..=20)
                    .map(|k| a + 0.0025 * k as f64)
                    .map(|h| (h, diff(h)))
                    .collect();
                for w in fine.windows(2) {
                    if let ((ha, Some(ga)), (hb, Some(gb))) = (w[0], w[1])
                        && ga < 0.0
                        && gb >= 0.0
                    {
                        let h = unger::refine(&diff, ha, hb, ga)
                            .ok_or(UngerError::Failed("the transition could not be refined"))?;
                        let d = solve_dome(law, h * rs, rs, opt)?;
                        return Ok(LawTransition {
                            rs,
                            transition_height: h * rs,
                            apex_height_at_transition: d.apex_height,
                            torque_at_transition: d.torque,
                        });
                    }
                }
                return Err(UngerError::Failed(
                    "the open band ends at its fold before the dome's torque falls below it: the switch is at the fold, not at a crossing of the torques",
                ));
            }
            _ => {}
        }
    }
    Err(UngerError::Failed(
        "the selected branch does not switch from the open band to the dome for H/Rs in 0.05..2",
    ))
}

#[cfg(feature = "serde")]
impl LawSelection {
    /// The selection as `forward --json` writes it under `centre` and
    /// Python's `centre()` returns it: `branch` (`open`, `dome` or null),
    /// then the selected branch's fields, each null where it does not
    /// belong to that branch: `rc_surface`, `surface_angle` and
    /// `slope_at_bottom` (open), `apex_height` and `apex_cone_angle`
    /// (dome); `torque`, `legendre_margin`, `other_roots` and `curve` ([r,
    /// z] from the slit up) of the selected branch; `fenistein_rc` at this
    /// height; `alternatives`, the other branch where it exists (metastable);
    /// `absent`, why a branch does not exist; and `none`, why neither does.
    pub fn report(&self) -> serde_json::Value {
        use serde_json::{json, Value};
        let open = self.open.as_ref().ok();
        let dome = self.dome.as_ref().ok();
        let why = |r: Option<&UngerError>| r.map(|e| e.to_string());
        let mut v = json!({
            "branch": self.branch.map(Branch::name),
            "rc_surface": Value::Null,
            "surface_angle": Value::Null,
            "slope_at_bottom": Value::Null,
            "apex_height": Value::Null,
            "apex_cone_angle": Value::Null,
            "torque": Value::Null,
            "legendre_margin": Value::Null,
            "other_roots": [],
            "curve": [],
            "fenistein_rc": unger::fenistein_rc(self.height, self.rs),
            "alternatives": [],
            "absent": {
                "open": why(self.open.as_ref().err()),
                "dome": why(self.dome.as_ref().err()),
            },
        });
        let open_fields = |o: &Centre| {
            json!({"branch": "open", "rc_surface": o.rc, "surface_angle": o.surface_angle,
                   "slope_at_bottom": o.slope_at_bottom, "torque": o.torque,
                   "legendre_margin": o.legendre_margin, "other_roots": o.other_roots,
                   "curve": o.curve.iter().map(|p| [p[1], p[0]]).collect::<Vec<_>>()})
        };
        let dome_fields = |d: &LawDome| {
            json!({"branch": "dome", "apex_height": d.apex_height,
                   "apex_cone_angle": d.apex_cone_angle, "torque": d.torque,
                   "legendre_margin": d.legendre_margin, "other_roots": d.other_roots,
                   "curve": d.curve.iter().rev().map(|p| [p[1], p[0]]).collect::<Vec<_>>()})
        };
        let (chosen, other) = match self.branch {
            Some(Branch::Open) => (open.map(open_fields), dome.map(dome_fields)),
            Some(_) => (dome.map(dome_fields), open.map(open_fields)),
            None => (None, None),
        };
        if let Some(Value::Object(fields)) = chosen {
            for (k, x) in fields {
                v[k] = x;
            }
        }
        if let Some(mut o) = other {
            o.as_object_mut().map(|m| m.remove("curve"));
            v["alternatives"] = json!([o]);
        }
        if self.branch.is_none() {
            v["none"] = json!(self.neither());
        }
        v
    }
}

/// [`transition`]'s answer as `forward --transition --json` writes it
/// under `centre.transition`: `height`, `apex_height` and `torque`, or
/// `none` with the reason.
#[cfg(feature = "serde")]
pub fn transition_report(t: &Result<LawTransition, UngerError>) -> serde_json::Value {
    match t {
        Ok(t) => serde_json::json!({
            "height": t.transition_height,
            "apex_height": t.apex_height_at_transition,
            "torque": t.torque_at_transition,
        }),
        Err(e) => serde_json::json!({"none": e.to_string()}),
    }
}
