//! Errors as values: what the library reports instead of panicking.

use crate::expr::ExprError;
pub use crate::quantity::Quantity;
use thiserror::Error;

/// Why the shear-free frame is not defined at a point. Reported per point,
/// never as a silent NaN.
#[derive(Clone, Copy, Debug, PartialEq, Error)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(tag = "kind", rename_all = "snake_case"))]
pub enum Undefined {
    /// The axisymmetric frame is singular on the axis r = 0 (and r < 0 is
    /// outside the scene).
    #[error("r = {r} is on or behind the axis; the axisymmetric frame needs r > 0")]
    OnAxis {
        /// The offending radius.
        r: f64,
    },
    /// grad(omega) vanishes, so e3 = grad(omega)/|grad(omega)| is undefined.
    #[error("grad omega = 0 here: the level set has no normal")]
    DegenerateGradient,
    /// grad(omega) and its Hessian are exactly 0: omega is flat here, or a
    /// saturating function (erfc, erf, tanh deep in their tails) whose
    /// derivatives underflowed to 0 in f64.
    #[error("grad omega and its second derivatives are exactly 0 here (omega = {value:e}): omega is flat, or it saturates (erfc/erf/tanh tails) and its derivatives underflowed to 0 in f64; a level function with the same level sets but better scaled (e.g. the erfc argument itself) defines the frame")]
    FlatOrUnderflow {
        /// omega at the point.
        value: f64,
    },
    /// grad(omega) is non-zero mathematically but below the range where f64
    /// keeps its relative precision (e.g. deep in the tails of erfc).
    #[error("grad omega underflows here (|grad omega| = {magnitude:e}); use a better-scaled level function with the same level sets")]
    GradientUnderflow {
        /// The largest gradient component that was computed.
        magnitude: f64,
    },
    /// The label of the curve family through the point could not be found.
    #[error("no curve of the family passes through this point: {why} (label A near {near:e})")]
    LabelNotFound {
        /// What went wrong in the label solve.
        why: &'static str,
        /// The label value the solve started from or stopped at.
        near: f64,
    },
    /// A quantity that must be positive here is not (e.g. mu(theta) under a
    /// logarithm).
    #[error("{what} = {value} is not positive here")]
    NotPositive {
        /// Which quantity.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// The point lies outside the region the sampled data cover.
    #[error("({h}, {z}) is outside the data (h in [{h0}, {h1}], z in [{z0}, {z1}]); a fitted field is not extrapolated")]
    OutsideData {
        /// The point's h.
        h: f64,
        /// The point's z.
        z: f64,
        /// Data range in h.
        h0: f64,
        /// Data range in h.
        h1: f64,
        /// Data range in z.
        z0: f64,
        /// Data range in z.
        z1: f64,
    },
    /// The point is inside the data but in the band along their edge (the
    /// smoothing's window, at least `model::sampled::EDGE_SEGMENTS` spline
    /// segments), where the fit is constrained from one side only and its
    /// derivatives are biased.
    #[error("({h}, {z}) is in the band along the data's edge ({margin_h:.3e} in h, {margin_z:.3e} in z), where the smoothed field's derivatives are not reliable")]
    NearDataEdge {
        /// The point's h.
        h: f64,
        /// The point's z.
        z: f64,
        /// Margin in h.
        margin_h: f64,
        /// Margin in z.
        margin_z: f64,
    },
    /// The point lies in a gap of scattered data: too few samples near it
    /// for the smoothed field to be the data's rather than the penalty's.
    #[error("({h}, {z}) has {count} samples within 1.5 spline segments, {own} in its own cell (at least {needed}, and one in its own cell, are needed): a gap in the data, where the smoothed field is filled in by the penalty, not by data")]
    SparseData {
        /// The point's h.
        h: f64,
        /// The point's z.
        z: f64,
        /// Samples in the 3 x 3 spline cells around the point.
        count: u32,
        /// Samples in the point's own cell.
        own: u32,
        /// Samples needed in the 3 x 3 cells.
        needed: u32,
    },
    /// |grad omega| of a fitted field is within the noise: the data do not
    /// define a normal here (the tails of the shear zone, omega flat within
    /// noise).
    #[error("|grad omega| = {gradient:.3e} is within {gate} standard deviations ({std:.3e}) of its noise: the data do not define the sheets' normal here")]
    BelowNoise {
        /// The fitted |grad omega|.
        gradient: f64,
        /// Its posterior standard deviation (the derivative along the unit
        /// normal, propagated from the noise).
        std: f64,
        /// How many standard deviations are required.
        gate: f64,
    },
    /// A value or a derivative came out NaN or infinite.
    #[error("{what} is not finite here (domain error in a formula?)")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
    },
}

impl Undefined {
    /// Every kind of reason with its [`Undefined::code`], in code order:
    /// the names are those of the JSON reports (`"kind"`).
    pub const KINDS: [(u8, &'static str); 11] = [
        (1, "on_axis"),
        (2, "degenerate_gradient"),
        (3, "flat_or_underflow"),
        (4, "gradient_underflow"),
        (5, "label_not_found"),
        (6, "not_positive"),
        (7, "outside_data"),
        (8, "near_data_edge"),
        (9, "below_noise"),
        (10, "non_finite"),
        (11, "sparse_data"),
    ];

    /// A small, stable integer for the kind of reason, for outputs that
    /// are arrays of numbers (the Python bindings' `status`): 0 is left
    /// for a defined point; [`Undefined::KINDS`] names each code.
    pub fn code(&self) -> u8 {
        match self {
            Undefined::OnAxis { .. } => 1,
            Undefined::DegenerateGradient => 2,
            Undefined::FlatOrUnderflow { .. } => 3,
            Undefined::GradientUnderflow { .. } => 4,
            Undefined::LabelNotFound { .. } => 5,
            Undefined::NotPositive { .. } => 6,
            Undefined::OutsideData { .. } => 7,
            Undefined::NearDataEdge { .. } => 8,
            Undefined::BelowNoise { .. } => 9,
            Undefined::NonFinite { .. } => 10,
            Undefined::SparseData { .. } => 11,
        }
    }
}

/// Errors the library reports for bad input (nothing evaluated).
///
/// A library error names the *quantity* that is wrong (`mu`, `height`,
/// `point`), never a command-line flag or a file key: the layer that read the
/// value adds that with [`Error::context`] (the CLI adds `--mu`, the scene
/// reader ``key `stress.mu` ``).
#[derive(Debug, Error)]
pub enum Error {
    /// A formula does not parse.
    #[error("formula for {quantity}: {source}")]
    Formula {
        /// Which quantity the formula gives (`omega`, `mu`, `pressure`, ...).
        quantity: Quantity,
        /// The parse error, with position.
        #[source]
        source: ExprError,
    },
    /// A number outside the range its quantity allows.
    #[error("{quantity} = {value}: {expected}")]
    OutOfRange {
        /// The quantity (`height`, `q`, `tol`, ...).
        quantity: Quantity,
        /// The value given.
        value: f64,
        /// What is allowed, as a phrase ("must be positive").
        expected: &'static str,
    },
    /// A value that does not have the form its quantity needs.
    #[error("{quantity} `{text}`: {reason}")]
    Malformed {
        /// The quantity (`point`, `grid`, `parameter`, ...).
        quantity: Quantity,
        /// The text given.
        text: String,
        /// What is wrong with it, and what would be right.
        reason: String,
    },
    /// Reading or writing a file failed.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// `read`, `write`, `create`, ...
        action: &'static str,
        /// The file.
        path: std::path::PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// An error with the place it came from (a flag, a file key) in front.
    #[error("{context}: {source}")]
    Context {
        /// Where the value came from, e.g. `--mu` or ``bad.toml:4: key `stress.mu` ``.
        context: String,
        /// The error itself.
        #[source]
        source: Box<Error>,
    },
    /// A study that the computation depends on failed (e.g. no Unger curve
    /// for the family scan of the demo).
    #[error("{what}: {source}")]
    Study {
        /// Which study.
        what: &'static str,
        /// Why it failed.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A name given twice with two values: as a parameter, and as a
    /// quantity the scene names for its formulas (H, the filling height).
    #[error("`{name}` is given twice, as the parameter {name} = {parameter} and as the {quantity} {value}; give it once")]
    GivenTwice {
        /// The name formulas use (`H`, `rho_g`).
        name: String,
        /// The parameter's value.
        parameter: f64,
        /// The quantity that also gives it (`height`, `rho_g`).
        quantity: Quantity,
        /// Its value.
        value: f64,
    },
    /// Any other bad input, described in words.
    #[error("{0}")]
    Invalid(String),
}

impl Error {
    /// Put where the bad value came from in front of the message.
    pub fn context(self, context: impl Into<String>) -> Error {
        Error::Context {
            context: context.into(),
            source: Box::new(self),
        }
    }

    /// The quantity this error is about, if it names one (looking through
    /// [`Error::Context`]).
    pub fn quantity(&self) -> Option<&'static str> {
        self.about().map(Quantity::name)
    }

    /// The quantity this error is about, as the closed set front ends
    /// match on (looking through [`Error::Context`]).
    pub fn about(&self) -> Option<Quantity> {
        match self {
            Error::Formula { quantity, .. }
            | Error::OutOfRange { quantity, .. }
            | Error::Malformed { quantity, .. }
            | Error::GivenTwice { quantity, .. } => Some(*quantity),
            Error::Context { source, .. } => source.about(),
            Error::Io { .. } | Error::Study { .. } | Error::Invalid(_) => None,
        }
    }

    /// The unknown name in a formula, if that is what this error is about (so
    /// that a front end can say how to give it a value).
    pub fn unknown_name(&self) -> Option<&str> {
        match self {
            Error::Formula { source, .. } => source.unknown.as_deref(),
            Error::Context { source, .. } => source.unknown_name(),
            _ => None,
        }
    }
}

/// Check that `value` is finite and lies in the range `ok` describes.
/// `expected` is the phrase shown when it does not ("must be positive").
pub fn ensure(quantity: Quantity, value: f64, ok: bool, expected: &'static str) -> Result<f64> {
    if value.is_finite() && ok {
        Ok(value)
    } else {
        Err(Error::OutOfRange {
            quantity,
            value,
            expected,
        })
    }
}

/// Result type of the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(feature = "serde")]
    #[test]
    fn codes_name_the_kinds_of_the_json_reports() {
        let all = [
            Undefined::OnAxis { r: 0.0 },
            Undefined::DegenerateGradient,
            Undefined::FlatOrUnderflow { value: 0.0 },
            Undefined::GradientUnderflow { magnitude: 0.0 },
            Undefined::LabelNotFound {
                why: "x",
                near: 0.0,
            },
            Undefined::NotPositive {
                what: "mu",
                value: -1.0,
            },
            Undefined::OutsideData {
                h: 0.0,
                z: 0.0,
                h0: 0.0,
                h1: 0.0,
                z0: 0.0,
                z1: 0.0,
            },
            Undefined::NearDataEdge {
                h: 0.0,
                z: 0.0,
                margin_h: 0.0,
                margin_z: 0.0,
            },
            Undefined::BelowNoise {
                gradient: 0.0,
                std: 0.0,
                gate: 3.0,
            },
            Undefined::NonFinite { what: "x" },
            Undefined::SparseData {
                h: 0.0,
                z: 0.0,
                count: 0,
                own: 0,
                needed: 9,
            },
        ];
        assert_eq!(all.len(), Undefined::KINDS.len());
        for (u, (code, name)) in all.iter().zip(Undefined::KINDS) {
            assert_eq!(u.code(), code);
            let v = serde_json::to_value(u).unwrap();
            assert_eq!(v["kind"], name, "{u:?}");
        }
    }

    #[test]
    fn context_keeps_the_quantity_and_prefixes_the_message() {
        let e = ensure(
            Quantity::Height,
            f64::INFINITY,
            true,
            "must be a finite number",
        )
        .unwrap_err()
        .context("--height");
        assert_eq!(e.quantity(), Some("height"));
        assert_eq!(
            e.to_string(),
            "--height: height = inf: must be a finite number"
        );
        assert!(ensure(Quantity::Q, -2.0, -2.0 > -1.0, "needs q > -1").is_err());
        assert_eq!(
            ensure(Quantity::Q, 0.5, 0.5 > -1.0, "needs q > -1").unwrap(),
            0.5
        );
    }
}
