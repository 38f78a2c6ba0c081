//! Unger's closed branch: the dome. Minimising the torque functional `eq:26`,
//! f[curve] = integral of (H - z) r^2 ds, over shear surfaces that leave the
//! bottom at the slit (Rs, 0) and close on the axis at an apex height
//! z_a < H (the material above co-rotating), and the selection between the
//! open band of [`crate::studies::unger`] and the dome by the smaller torque.
//!
//! The Euler-Lagrange equation of f in arclength s is the geometric form of
//! `eq:24`: with (dr/ds, dz/ds) = (sin(theta), cos(theta)),
//! dtheta/ds = 2 cos(theta)/r + sin(theta)/(H - z). At the apex the curve is
//! horizontal (theta = pi/2, leaving the axis outwards), and regularity
//! there fixes the start: theta = pi/2 + s/(3 (H - z_a)) + O(s^3), so the
//! dome family has one parameter, z_a. The integration runs in arclength
//! until the curve has turned down by [`SWITCH`], then in z (decreasing) to
//! the bottom, so that it meets neither dz/ds = 0 near the apex nor a
//! vertical tangent in z. The apex height is the root of r(z = 0) - Rs.
//!
//! In an annular cell ([`Cell`] with an inner wall R_i) the dome is
//! impossible; a surface may instead touch the inner wall tangentially at a
//! height z_w and run up along it ([`solve_wall`]), the wall adding
//! R_i^2 (H - z_w)^2 / 2 to f (wall friction equal to the internal one).

use crate::numerics::ode::{integrate, integrate_until};
use crate::quantity::Quantity;
use crate::studies::unger::{self, UngerError, UngerOptions, UngerSolution};

/// theta - pi/2 at which the integration switches from arclength to z.
pub const SWITCH: f64 = 0.3;

/// A dome for one filling height.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct DomeSolution {
    /// Filling height H.
    pub height: f64,
    /// Slit radius Rs.
    pub rs: f64,
    /// Apex height z_a (where the surface meets the axis).
    pub apex_height: f64,
    /// The torque functional f (`eq:26`) along the dome, the same
    /// normalisation as the open band's.
    pub torque: f64,
    /// Other domes (apex height, torque), if any.
    pub other_roots: Vec<[f64; 2]>,
    /// The curve, [[z, r], ...], from the apex (r = 0) to the slit.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Vec::is_empty"))]
    pub curve: Vec<[f64; 2]>,
}

pub(crate) struct DomeShot {
    /// r(z = 0) - Rs.
    pub gap: f64,
    pub torque: f64,
    /// The smallest (m + m'')/m along the curve (Legendre's margin).
    pub margin: f64,
    /// [z, r] from the apex down.
    pub path: Vec<[f64; 2]>,
}

/// How a dome leaves the axis, for a torque with line weight m(phi)
/// along a curve of direction (dr/ds, dz/ds) = (sin(phi), cos(phi)):
/// f = integral of (H - z) r^2 m(phi) ds (m = 1 for `eq:26`).
pub(crate) struct Apex<'a> {
    /// m, m' and m'' at phi.
    pub weight: &'a dyn Fn(f64) -> [f64; 3],
    /// The angle phi_a at which the curve leaves the axis (pi/2: horizontally).
    pub angle: f64,
    /// The angle phi where m <= 0 or m + m'' <= 0 was first met on a shot.
    pub failed: std::cell::Cell<Option<f64>>,
}

/// The constant weight of `eq:26`: m = 1, leaving the axis horizontally.
fn unit_weight(_: f64) -> [f64; 3] {
    [1.0, 0.0, 0.0]
}

/// Integrate the dome with apex height `apex` down to z = 0 (constant mu).
fn shoot(apex: f64, height: f64, rs: f64, opt: &UngerOptions, samples: usize) -> Option<DomeShot> {
    let unit = Apex {
        weight: &unit_weight,
        angle: 0.5 * std::f64::consts::PI,
        failed: std::cell::Cell::new(None),
    };
    shoot_weighted(&unit, apex, height, rs, opt, samples)
}

/// The Euler-Lagrange equation of the weighted torque along the curve:
/// (m + m'') dphi/ds = 2 (m cos(phi) - m' sin(phi))/r + (m sin(phi) + m'
/// cos(phi))/(H - z), with (m + m'')/m, or None where m <= 0 or m + m'' <= 0.
fn turning(w: [f64; 3], phi: f64, r: f64, depth: f64) -> (f64, Option<f64>) {
    let [m, m1, m2] = w;
    let (st, ct) = phi.sin_cos();
    let big = m + m2;
    let rate = (2.0 * (m * ct - m1 * st) / r + (m * st + m1 * ct) / depth) / big;
    let margin = big / m;
    (rate, (m > 0.0 && margin > 0.0).then_some(margin))
}

/// Integrate the dome of `shape` with apex height `apex` down to z = 0.
pub(crate) fn shoot_weighted(
    shape: &Apex,
    apex: f64,
    height: f64,
    rs: f64,
    opt: &UngerOptions,
    samples: usize,
) -> Option<DomeShot> {
    let depth = height - apex;
    if depth <= 0.0 || apex <= 0.0 {
        return None;
    }
    let weight = shape.weight;
    let pa = shape.angle;
    // Regular start at arclength s0 from the apex: phi = phi_a + c s with
    // c = (m sin(phi_a) + m' cos(phi_a)) / (3 (m + m'') (H - z_a)), r and z
    // to second order in s, torque ~ (H - z_a) m sin(phi_a)^2 s^3/3. For
    // m = 1 and phi_a = pi/2: r = s, z = z_a - c s^2/2, c = 1/(3 (H - z_a)).
    let [ma, m1a, m2a] = weight(pa);
    let (sa, ca) = pa.sin_cos();
    let s0 = opt.series_start * depth;
    let c = (ma * sa + m1a * ca) / (3.0 * (ma + m2a) * depth);
    let y0 = [
        s0 * sa + 0.5 * c * s0 * s0 * ca,
        apex + s0 * ca - 0.5 * c * s0 * s0 * sa,
        pa + c * s0,
        depth * ma * sa * sa * s0.powi(3) / 3.0,
    ];
    let margin = std::cell::Cell::new((ma + m2a) / ma);
    let bad = std::cell::Cell::new(None);
    let watch = |phi: f64, m: Option<f64>| match m {
        Some(m) => margin.set(margin.get().min(m)),
        None => {
            bad.set(Some(phi));
            if shape.failed.get().is_none() {
                shape.failed.set(Some(phi));
            }
        }
    };
    let f_s = |_s: f64, y: &[f64; 4]| {
        let [r, z, t, _] = *y;
        let w = weight(t);
        let (rate, m) = turning(w, t, r, height - z);
        watch(t, m);
        let (st, ct) = t.sin_cos();
        [st, ct, rate, (height - z) * r * r * w[0]]
    };
    let s_max = 4.0 * (height + rs);
    let n_out = 4000;
    let turned = |_: f64, y: &[f64; 4]| {
        if y[2] - 0.5 * std::f64::consts::PI >= SWITCH {
            Some("turned".to_string())
        } else if y[1] <= 0.0 && y[0] > 0.0 && y[2] > 0.5 * std::f64::consts::PI {
            // A flat dome reaches the bottom before it has turned: the
            // last point above it starts the z leg.
            Some("turned".to_string())
        } else if y[0] <= 0.0 || y[1] <= 0.0 || y[2] <= 0.0 {
            Some("lost".to_string())
        } else {
            None
        }
    };
    let mut path: Vec<[f64; 2]> = vec![[apex, 0.0]];
    let start = if pa - 0.5 * std::f64::consts::PI >= SWITCH {
        path.push([y0[1], y0[0]]);
        y0
    } else {
        let (leg1, why, _) = integrate_until(f_s, s0, s_max, y0, opt.tol, n_out, turned);
        if why.as_deref() != Some("turned") {
            return None;
        }
        path.extend(leg1.iter().map(|(_, y)| [y[1], y[0]]));
        leg1.last()?.1
    };
    // Second leg in z, downwards: dr/dz = tan(phi), dphi/dz = (dphi/ds)/cos(phi),
    // df/dz = (H - z) r^2 m / cos(phi) (ds = dz / cos(phi), cos(phi) < 0, dz < 0).
    let f_z = |z: f64, y: &[f64; 3]| {
        let [r, t, _] = *y;
        let w = weight(t);
        let (rate, m) = turning(w, t, r, height - z);
        watch(t, m);
        let (st, ct) = t.sin_cos();
        [st / ct, rate / ct, (height - z) * r * r * w[0] / ct]
    };
    let z1 = start[1];
    let leg2 = integrate(
        f_z,
        z1,
        0.0,
        [start[0], start[2], start[3]],
        opt.tol,
        samples.max(2),
    )
    .ok()?;
    if bad.get().is_some() {
        return None;
    }
    // The curve must keep going down (phi in (pi/2, 3 pi/2)) and stay off the axis.
    let pi = std::f64::consts::PI;
    if leg2
        .iter()
        .any(|(_, y)| y[0] <= 0.0 || y[1] <= 0.5 * pi || y[1] >= 1.5 * pi)
    {
        return None;
    }
    path.extend(leg2.iter().skip(1).map(|(z, y)| [*z, y[0]]));
    // f grows along the whole curve: dz < 0 and cos(phi) < 0 on the z leg.
    let last = leg2.last()?.1;
    let shot = DomeShot {
        gap: last[0] - rs,
        torque: last[2],
        margin: margin.get(),
        path,
    };
    (shot.torque.is_finite() && shot.gap.is_finite()).then_some(shot)
}

/// The roots of `gap` on (0, 1): 159 samples, every sign change refined by
/// regula falsi.
pub(crate) fn roots_on_unit_interval(gap: &dyn Fn(f64) -> Option<f64>) -> Vec<f64> {
    let n = 160;
    let samples: Vec<(f64, Option<f64>)> = (1..n)
        .map(|i| (i as f64 / n as f64, gap(i as f64 / n as f64)))
        .collect();
    let mut roots = Vec::new();
    for w in samples.windows(2) {
        if let ((a, Some(ga)), (b, Some(gb))) = (w[0], w[1]) {
            if ga == 0.0 {
                roots.push(a);
            } else if ga.signum() != gb.signum()
                && let Some(r) = unger::refine(gap, a, b, ga)
            {
                roots.push(r);
            }
        }
    }
    roots
}

/// The dome at filling height `height` and slit radius `rs`, the one of
/// least torque when several apex heights close on the slit.
pub fn solve(height: f64, rs: f64, opt: &UngerOptions) -> Result<DomeSolution, UngerError> {
    unger::check_inputs(height, rs, opt)?;
    let gap = |a: f64| shoot(a * height, height, rs, opt, 2).map(|s| s.gap);
    let roots = roots_on_unit_interval(&gap);
    let mut shots: Vec<(f64, DomeShot)> = roots
        .iter()
        .filter_map(|&a| shoot(a * height, height, rs, opt, opt.samples).map(|s| (a * height, s)))
        .collect();
    shots.sort_by(|a, b| a.1.torque.total_cmp(&b.1.torque));
    let Some((apex, best)) = shots.first() else {
        return Err(UngerError::NoDome { ratio: height / rs });
    };
    Ok(DomeSolution {
        height,
        rs,
        apex_height: *apex,
        torque: best.torque,
        other_roots: shots[1..].iter().map(|(a, s)| [*a, s.torque]).collect(),
        curve: best.path.clone(),
    })
}

/// Which branch has the smaller torque.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Branch {
    /// The band reaches the free surface.
    Open,
    /// The shear surface closes on the axis below the surface.
    Dome,
    /// The shear surface meets the inner wall of an annular cell and runs up
    /// along it to the surface.
    InnerWall,
}

impl Branch {
    /// The branch's name as JSON and CSV write it: `open`, `dome`, `inner_wall`.
    pub fn name(self) -> &'static str {
        match self {
            Branch::Open => "open",
            Branch::Dome => "dome",
            Branch::InnerWall => "inner_wall",
        }
    }

    /// Where the shear surface ends, in words.
    pub fn ends_on(self) -> &'static str {
        match self {
            Branch::Open => "the free surface",
            Branch::Dome => "the axis",
            Branch::InnerWall => "the inner wall",
        }
    }
}

/// The cell: the slit radius and, for an annular cell, its walls.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Cell {
    /// Slit radius Rs.
    pub rs: f64,
    /// Inner wall radius R_i (none: material down to the axis).
    pub inner: Option<f64>,
    /// Outer wall radius R_o (none: unbounded).
    pub outer: Option<f64>,
}

impl Cell {
    /// The split-bottom cell without walls.
    pub fn open(rs: f64) -> Self {
        Cell {
            rs,
            inner: None,
            outer: None,
        }
    }

    /// Check 0 < R_i < Rs < R_o.
    pub fn validate(&self) -> crate::error::Result<()> {
        use crate::error::ensure;
        ensure(Quantity::Rs, self.rs, self.rs > 0.0, "must be positive")?;
        if let Some(ri) = self.inner {
            ensure(
                Quantity::InnerRadius,
                ri,
                ri > 0.0 && ri < self.rs,
                "must lie between 0 and the slit radius Rs",
            )?;
        }
        if let Some(ro) = self.outer {
            ensure(
                Quantity::OuterRadius,
                ro,
                ro > self.rs,
                "must be larger than the slit radius Rs",
            )?;
        }
        Ok(())
    }

    /// Whether a curve [[z, r], ...] stays inside the material.
    fn holds(&self, curve: &[[f64; 2]]) -> bool {
        let lo = self.inner.unwrap_or(0.0);
        let hi = self.outer.unwrap_or(f64::INFINITY);
        curve
            .iter()
            .all(|p| p[1] >= lo * (1.0 - 1e-12) && p[1] <= hi * (1.0 + 1e-12))
    }
}

/// The inner-wall branch for one filling height.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct WallSolution {
    /// Filling height H.
    pub height: f64,
    /// Slit radius Rs.
    pub rs: f64,
    /// Inner wall radius R_i.
    pub inner_radius: f64,
    /// Height z_w where the surface touches the wall (tangentially).
    pub contact_height: f64,
    /// f along the curve from the slit to the wall plus the wall's part,
    /// R_i^2 (H - z_w)^2 / 2.
    pub torque: f64,
    /// The wall's part of the torque.
    pub wall_torque: f64,
    /// The curve from the contact point down to the slit, [[z, r], ...],
    /// z descending.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Vec::is_empty"))]
    pub curve: Vec<[f64; 2]>,
}

/// Integrate eq:alpha from the tangential contact with the wall, r(z_w) =
/// R_i, r'(z_w) = 0, down to z = 0: (r(0) - Rs, curve torque, path).
fn wall_shot(
    zw: f64,
    height: f64,
    ri: f64,
    rs: f64,
    opt: &UngerOptions,
    samples: usize,
) -> Option<(f64, f64, Vec<[f64; 2]>)> {
    let sw = height - zw;
    if sw <= 0.0 || zw <= 0.0 {
        return None;
    }
    // In s = H - z: q = dr/ds, q' = (1 + q^2)(2/r - q/s), torque' = s r^2 sqrt(1 + q^2).
    let f = |s: f64, y: &[f64; 3]| {
        let (r, q) = (y[0], y[1]);
        [
            q,
            (1.0 + q * q) * (2.0 / r - q / s),
            s * r * r * (1.0 + q * q).sqrt(),
        ]
    };
    let out = integrate(f, sw, height, [ri, 0.0, 0.0], opt.tol, samples.max(2)).ok()?;
    let last = out.last()?.1;
    let path: Vec<[f64; 2]> = out.iter().map(|(s, y)| [height - s, y[0]]).collect();
    (last[0].is_finite() && last[2].is_finite()).then(|| (last[0] - rs, last[2], path))
}

/// The inner-wall branch at `height` in a cell with inner wall `ri`: the
/// contact height is the root of r(0) - Rs, the one of least torque.
pub fn solve_wall(
    height: f64,
    rs: f64,
    ri: f64,
    opt: &UngerOptions,
) -> Result<WallSolution, UngerError> {
    unger::check_inputs(height, rs, opt)?;
    Cell {
        rs,
        inner: Some(ri),
        outer: None,
    }
    .validate()?;
    let gap = |a: f64| wall_shot(a * height, height, ri, rs, opt, 2).map(|s| s.0);
    let roots = roots_on_unit_interval(&gap);
    let mut best: Option<WallSolution> = None;
    for a in roots {
        let zw = a * height;
        let Some((_, t, path)) = wall_shot(zw, height, ri, rs, opt, opt.samples) else {
            continue;
        };
        let wall = 0.5 * ri * ri * (height - zw).powi(2);
        let cand = WallSolution {
            height,
            rs,
            inner_radius: ri,
            contact_height: zw,
            torque: t + wall,
            wall_torque: wall,
            curve: path,
        };
        if best.as_ref().is_none_or(|b| cand.torque < b.torque) {
            best = Some(cand);
        }
    }
    best.ok_or(UngerError::NoWallContact { ratio: height / rs })
}

/// Both branches at one filling height and the one the torque selects.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Selection {
    /// Filling height H.
    pub height: f64,
    /// Slit radius Rs.
    pub rs: f64,
    /// The branch of least torque.
    pub branch: Branch,
    /// The open band, where one exists.
    pub open: Option<UngerSolution>,
    /// The dome, where one exists.
    pub dome: Option<DomeSolution>,
    /// The inner-wall branch, in an annular cell where one exists.
    pub wall: Option<WallSolution>,
    /// The cell.
    pub cell: Cell,
}

impl Selection {
    /// The selected branch's torque.
    pub fn torque(&self) -> f64 {
        match self.branch {
            Branch::Open => self.open.as_ref().map_or(f64::NAN, |o| o.torque),
            Branch::Dome => self.dome.as_ref().map_or(f64::NAN, |d| d.torque),
            Branch::InnerWall => self.wall.as_ref().map_or(f64::NAN, |w| w.torque),
        }
    }
}

/// Solve both branches at `height` and select the one of least torque
/// (`eq:26`); an error only when neither exists or the input is bad.
pub fn select(height: f64, rs: f64, opt: &UngerOptions) -> Result<Selection, UngerError> {
    select_in(height, Cell::open(rs), opt)
}

/// [`select`] in a cell with walls: the open band only where it stays
/// between the walls, the dome only without an inner wall, and the
/// inner-wall branch where there is one.
pub fn select_in(height: f64, cell: Cell, opt: &UngerOptions) -> Result<Selection, UngerError> {
    cell.validate()?;
    let rs = cell.rs;
    let (open, no_band) = match unger::solve(height, rs, opt) {
        Ok(s) if cell.holds(&s.curve) => (Some(s), None),
        Ok(_) => (None, None),
        Err(e @ UngerError::NoBand { .. }) => (None, Some(e)),
        Err(e) => return Err(e),
    };
    let dome = if cell.inner.is_some() {
        None
    } else {
        match solve(height, rs, opt) {
            Ok(d) if cell.holds(&d.curve) => Some(d),
            Ok(_) | Err(UngerError::NoDome { .. }) => None,
            Err(e) => return Err(e),
        }
    };
    let wall = match cell.inner {
        Some(ri) => match solve_wall(height, rs, ri, opt) {
            Ok(w) if cell.holds(&w.curve) => Some(w),
            Ok(_) | Err(UngerError::NoWallContact { .. }) => None,
            Err(e) => return Err(e),
        },
        None => None,
    };
    let candidates = [
        (Branch::Open, open.as_ref().map(|o| o.torque)),
        (Branch::Dome, dome.as_ref().map(|d| d.torque)),
        (Branch::InnerWall, wall.as_ref().map(|w| w.torque)),
    ];
    let Some((branch, _)) = candidates
        .iter()
        .filter_map(|(b, t)| t.map(|t| (*b, t)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
    else {
        return Err(
            match (no_band, cell.inner.is_some() || cell.outer.is_some()) {
                (Some(e), false) => e,
                (_, true) => {
                    UngerError::Failed("no shear surface from the slit fits between the walls")
                }
                (None, false) => UngerError::NoDome { ratio: height / rs },
            },
        );
    };
    Ok(Selection {
        height,
        rs,
        branch,
        open,
        dome,
        wall,
        cell,
    })
}

/// The first-order switch between the branches.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Transition {
    /// Slit radius Rs.
    pub rs: f64,
    /// The filling height where the open band and the dome have equal torque.
    pub transition_height: f64,
    /// The open band's existence limit (its fold).
    pub open_limit: f64,
    /// The dome's apex height at the transition.
    pub apex_height_at_transition: f64,
    /// The torque of both branches there.
    pub torque_at_transition: f64,
}

/// The transition height (root of the torque difference, by the secant and
/// bisection steps of the open band's shooting) and the open limit.
pub fn transition(rs: f64, opt: &UngerOptions) -> Result<Transition, UngerError> {
    unger::check_inputs(rs, rs, opt)?;
    let limit = unger::open_band_limit(rs, opt)? * rs;
    let diff = |h: f64| -> Option<f64> {
        let o = unger::solve(h * rs, rs, opt).ok()?;
        let d = solve(h * rs, rs, opt).ok()?;
        Some(o.torque - d.torque)
    };
    // Scan down from just below the limit for a sign change.
    let hi = limit / rs * (1.0 - 1e-7);
    let mut b = hi;
    let mut gb = diff(b).ok_or(UngerError::Failed("no dome just below the open limit"))?;
    let mut bracket = None;
    for k in 1..=40 {
        let a = hi - 0.005 * k as f64;
        if a <= 0.05 {
            break;
        }
        match diff(a) {
            Some(ga) if ga.signum() != gb.signum() => {
                bracket = Some((a, ga, b));
                break;
            }
            Some(ga) => {
                b = a;
                gb = ga;
            }
            None => break,
        }
    }
    let Some((a, ga, b)) = bracket else {
        return Err(UngerError::Failed(
            "the torques of the open band and the dome do not cross below the open limit",
        ));
    };
    let h = unger::refine(&diff, a, b, ga)
        .ok_or(UngerError::Failed("the transition could not be refined"))?;
    let d = solve(h * rs, rs, opt)?;
    Ok(Transition {
        rs,
        transition_height: h * rs,
        open_limit: limit,
        apex_height_at_transition: d.apex_height,
        torque_at_transition: d.torque,
    })
}
