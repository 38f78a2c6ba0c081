//! Orientation: a foliation's e1 and e3 reversed where the reference's
//! convention asks for it, and the survey that decides it.
use crate::quantity::Quantity;

use super::*;

/// A foliation with e1 and e3 reversed when `flip` (the frame of -omega):
/// theta -> theta + pi, wrapped to (-pi, pi]; kappa1 and kappa3 change sign
/// with it, e2 stays. Used to orient a foliation by the reference's
/// convention (conventions.md: omega decreasing outward, cos(theta) > 0)
/// whatever the sign of the user's omega.
#[derive(Clone, Debug)]
pub struct Oriented<F> {
    /// The foliation as given.
    pub inner: F,
    /// Whether e3 is reversed.
    pub flip: bool,
}

impl<F: Foliation> Oriented<F> {
    /// The foliation oriented by the reference's convention: reversed when
    /// most of the `points` where theta is defined are clearly backwards,
    /// cos(theta) < -1/2 (|theta| > 2 pi/3). Nearly horizontal sheets
    /// (|theta| near pi/2, where the sign of cos(theta) is a matter of a
    /// slight tilt) never decide a flip.
    pub fn auto(inner: F, points: &[[f64; 2]]) -> (Self, Orientation) {
        let o = Orientation::survey(batch_thetas(&inner, points), true);
        (
            Oriented {
                inner,
                flip: o.flip,
            },
            o,
        )
    }

    /// The foliation as given (never reversed), with the same count of
    /// points at |theta| > pi/2.
    pub fn as_given(inner: F, points: &[[f64; 2]]) -> (Self, Orientation) {
        let o = Orientation::survey(batch_thetas(&inner, points), false);
        (Oriented { inner, flip: false }, o)
    }
}

/// theta at the points (None where undefined) through the foliation's
/// batch form, chunk by chunk: the survey of an orientation costs what the
/// batch evaluation costs (a formula's tape once per block of points), not
/// a per-point interpretation.
fn batch_thetas<'a, F: Foliation>(
    inner: &'a F,
    points: &'a [[f64; 2]],
) -> impl Iterator<Item = Option<f64>> + 'a {
    points.chunks(1024).flat_map(move |c| {
        let mut t = vec![Err(Undefined::DegenerateGradient); c.len()];
        inner.theta_jets_into(c, &mut t);
        t.into_iter().map(|r| r.ok().map(|j| j.re))
    })
}

impl<F> Oriented<F> {
    /// [`Oriented::auto`] (`auto`) or [`Oriented::as_given`] for any
    /// foliation whose angle `theta(inner, h, z)` gives (None where it is
    /// undefined), e.g. a parametric one at its starting values.
    pub fn surveyed(
        inner: F,
        points: &[[f64; 2]],
        auto: bool,
        theta: impl Fn(&F, f64, f64) -> Option<f64>,
    ) -> (Self, Orientation) {
        let o = Orientation::survey(points.iter().map(|p| theta(&inner, p[0], p[1])), auto);
        let flip = o.flip;
        (Oriented { inner, flip }, o)
    }
}

impl Orientation {
    /// The decision of [`Oriented::auto`] (`auto`) or [`Oriented::as_given`]
    /// from the angles of the foliation as given at the points (None where
    /// it is undefined): for a caller that has computed theta anyway (a
    /// frame or residual as given) and re-evaluates only when `flip`.
    pub fn survey(thetas: impl IntoIterator<Item = Option<f64>>, auto: bool) -> Orientation {
        let (mut defined, mut backwards, mut clearly) = (0, 0, 0);
        for t in thetas.into_iter().flatten() {
            defined += 1;
            backwards += usize::from(t.cos() < 0.0);
            clearly += usize::from(t.cos() < -0.5);
        }
        let flip = auto && 2 * clearly > defined;
        Orientation {
            flip,
            defined,
            backwards_after: if flip { defined - backwards } else { backwards },
        }
    }
}

/// What [`Oriented::auto`] found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Orientation {
    /// Whether e3 was reversed.
    pub flip: bool,
    /// Points where theta is defined.
    pub defined: usize,
    /// Points that have cos(theta) < 0 after orienting, |theta| > pi/2
    /// (omega not monotone across the point set, or nearly horizontal
    /// sheets tilted past the horizontal).
    pub backwards_after: usize,
}

/// theta + pi wrapped to (-pi, pi]: the angle of the reversed frame.
#[inline]
pub(crate) fn turn<D: DualF64>(t: D) -> D {
    let pi = std::f64::consts::PI;
    if t.re() > 0.0 {
        t - pi
    } else {
        t + pi
    }
}

impl<F: Foliation> Foliation for Oriented<F> {
    fn theta<D: DualF64>(&self, h: D, z: D) -> Result<D, Undefined> {
        let t = self.inner.theta(h, z)?;
        Ok(if self.flip { turn(t) } else { t })
    }

    fn theta_jet(&self, h: f64, z: f64) -> Result<Jet2, Undefined> {
        let t = self.inner.theta_jet(h, z)?;
        Ok(if self.flip { turn(t) } else { t })
    }

    fn theta_jets_into(&self, points: &[[f64; 2]], out: &mut [Result<Jet2, Undefined>]) {
        self.inner.theta_jets_into(points, out);
        if self.flip {
            for t in out.iter_mut().flatten() {
                *t = turn(*t);
            }
        }
    }

    fn theta_jet_sin_cos(&self, h: f64, z: f64) -> Result<(Jet2, (f64, f64)), Undefined> {
        let (t, (s, c)) = self.inner.theta_jet_sin_cos(h, z)?;
        // sin and cos of theta + pi: exact negations.
        Ok(if self.flip {
            (turn(t), (-s, -c))
        } else {
            (t, (s, c))
        })
    }

    fn theta_sin_cos_into(
        &self,
        points: &[[f64; 2]],
        out: &mut [Result<Jet2, Undefined>],
        sin: &mut [f64],
        cos: &mut [f64],
    ) {
        self.inner.theta_sin_cos_into(points, out, sin, cos);
        if self.flip {
            for ((t, s), c) in out.iter_mut().zip(sin.iter_mut()).zip(cos.iter_mut()) {
                if let Ok(t) = t {
                    (*t, *s, *c) = (turn(*t), -*s, -*c);
                }
            }
        }
    }

    fn theta_cartesian(&self, geometry: Geometry, x: [f64; 3]) -> Result<Jet3, Undefined> {
        let t = self.inner.theta_cartesian(geometry, x)?;
        Ok(if self.flip { turn(t) } else { t })
    }
}

/// Whether e1 and e3 are reversed where the sheets are given backwards.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OrientationMode {
    /// Reversed (theta + pi) where cos(theta) < -1/2 at most points, so
    /// that theta follows the reference's convention.
    #[default]
    Auto,
    /// As given, never reversed.
    AsGiven,
}

impl OrientationMode {
    /// The foliation oriented over `points`, and what the survey found.
    pub fn orient<F: Foliation>(
        self,
        foliation: F,
        points: &[[f64; 2]],
    ) -> (Oriented<F>, Orientation) {
        match self {
            OrientationMode::Auto => Oriented::auto(foliation, points),
            OrientationMode::AsGiven => Oriented::as_given(foliation, points),
        }
    }
}

impl std::str::FromStr for OrientationMode {
    type Err = crate::error::Error;

    fn from_str(s: &str) -> crate::error::Result<Self> {
        match s {
            "auto" => Ok(OrientationMode::Auto),
            "as-given" | "as_given" => Ok(OrientationMode::AsGiven),
            other => Err(crate::error::Error::Malformed {
                quantity: Quantity::Orientation,
                text: other.to_string(),
                reason: "expected auto or as-given".into(),
            }),
        }
    }
}
