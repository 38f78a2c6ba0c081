//! The symbolic steps a scene file may list after the balance: a closed
//! set, read once from the file's names.

/// A step of a derivation, applied after the balance in the order listed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    /// tau = mu(theta) P (`eq:23`), P' = P when nu = 1, mu' = 0 when mu is constant.
    Constitutive,
    /// The hydrostatic pressure P = rho g cos(beta) (H - z).
    Hydrostatic,
    /// Straight sheets z = const: theta = pi/2, kappa1 = kappa3 = 0.
    HorizontalSheets,
    /// rho g = 0.
    NoGravity,
    /// e2 solved for kappa1.
    SolveKappa1,
    /// A sheet as a curve r(z) (`eq:25`), e2 solved for r''.
    Curve,
    /// dP/dx^3 from e2 substituted into e3.
    EliminateDp3,
    /// e2 divided by tau = mu rho g (H - z).
    DivideByTau,
    /// e2 solved for mu.
    SolveMu,
    /// Small theta with mu = mu0 (1 - q theta^2/2) (`eq:28`), an approximation.
    SmallAngle,
}

impl Step {
    /// Every step, in the order the docs list them.
    pub const ALL: [Step; 10] = [
        Step::Constitutive,
        Step::Hydrostatic,
        Step::HorizontalSheets,
        Step::NoGravity,
        Step::SolveKappa1,
        Step::Curve,
        Step::EliminateDp3,
        Step::DivideByTau,
        Step::SolveMu,
        Step::SmallAngle,
    ];

    /// The name a scene file gives it.
    pub fn name(self) -> &'static str {
        match self {
            Step::Constitutive => "constitutive",
            Step::Hydrostatic => "hydrostatic",
            Step::HorizontalSheets => "horizontal-sheets",
            Step::NoGravity => "no-gravity",
            Step::SolveKappa1 => "solve-kappa1",
            Step::Curve => "curve",
            Step::EliminateDp3 => "eliminate-dP/dx3",
            Step::DivideByTau => "divide-by-tau",
            Step::SolveMu => "solve-mu",
            Step::SmallAngle => "small-angle",
        }
    }

    /// The step a scene file names, if any.
    pub fn named(name: &str) -> Option<Step> {
        Step::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// The names of the steps a scene file may list.
pub const STEPS: [&str; 10] = [
    "constitutive",
    "hydrostatic",
    "horizontal-sheets",
    "no-gravity",
    "solve-kappa1",
    "curve",
    "eliminate-dP/dx3",
    "divide-by-tau",
    "solve-mu",
    "small-angle",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_step_is_named_once_and_listed() {
        for (s, n) in Step::ALL.iter().zip(STEPS) {
            assert_eq!(s.name(), n);
            assert_eq!(Step::named(n), Some(*s));
        }
        assert_eq!(Step::named("magic"), None);
    }
}
