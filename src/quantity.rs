//! The quantities the library's errors name: a closed set, so that each
//! front end's word for one (the command line's flag, the Python keyword,
//! the scene file's key) is a complete `match` the compiler checks.

/// A quantity an input error is about. [`Quantity::name`] is the word the
/// library's messages use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// The level function omega (`omega`).
    Omega,
    /// The angle field theta (`theta`).
    Theta,
    /// A curve family's formula (`family`).
    Family,
    /// A curve family's label name (`label`).
    Label,
    /// How a formula gives the sheets (`foliation kind`).
    FoliationKind,
    /// Whether e1 and e3 may be reversed (`orientation`).
    Orientation,
    /// The friction mu(theta) (`mu`).
    Mu,
    /// The normal-stress ratio nu(theta) (`nu`).
    Nu,
    /// The pressure model (`pressure`).
    Pressure,
    /// The stress component P' as a field (`P'`).
    PPrime,
    /// The stress component P as a field (`P`).
    P,
    /// The shear stress tau as a field (`tau`).
    Tau,
    /// A law of theta (fit template) (`law`).
    Law,
    /// The friction law of a study (`friction law`).
    FrictionLaw,
    /// Mu0 (1 - q theta^2 / 2) of a study (`the quadratic friction law`).
    QuadraticFrictionLaw,
    /// The filling height H (`height`).
    Height,
    /// The weight density rho g (`rho_g`).
    RhoG,
    /// The incline angle beta of a planar scene (`incline`).
    Incline,
    /// The slit radius Rs (`rs`).
    Rs,
    /// An annular cell's inner wall radius (`inner radius`).
    InnerRadius,
    /// An annular cell's outer wall radius (`outer radius`).
    OuterRadius,
    /// An integrator's or a check's tolerance (`tol`).
    Tol,
    /// A fit's tolerance (`tolerance`).
    Tolerance,
    /// The curvature q of mu(theta) at 0 (`q`).
    Q,
    /// The exponent alpha of a power-law family (`alpha`).
    Alpha,
    /// A range of exponents alpha (`alpha range`).
    AlphaRange,
    /// The angle range of a fit (`fit angle`).
    FitAngle,
    /// Zone widths (`widths`).
    Widths,
    /// Measured centre positions (`centre positions`).
    CentrePositions,
    /// A point of the scene (`point`).
    Point,
    /// A set of points (`points`).
    Points,
    /// A grid of points (`grid`).
    Grid,
    /// One axis of a grid (`grid axis`).
    GridAxis,
    /// The radial axis of a grid (`grid r`).
    GridR,
    /// The slice of a grid written out (`output slice`).
    OutputSlice,
    /// A named parameter of the formulas (`parameter`).
    Parameter,
    /// A scan over a parameter (`parameter scan`).
    ParameterScan,
    /// A parameter to fit (`free parameter`).
    FreeParameter,
    /// The parameters to fit (`free parameters`).
    FreeParameters,
    /// A bound of a free parameter (`bound`).
    Bound,
    /// The residual components' weights (`weights`).
    Weights,
    /// A sweep of heights (`sweep`).
    Sweep,
    /// Data samples or a data file (`data`).
    Data,
    /// A data file's column (`column`).
    Column,
    /// Renamed particle columns (`column map`).
    ColumnMap,
    /// The data's declared correlation length (`correlation length`).
    CorrelationLength,
    /// The window the data are cut to (`window`).
    Window,
    /// The smoothing criterion (`criterion`).
    Criterion,
    /// The smoothing criterion of a fit (`smoothing criterion`).
    SmoothingCriterion,
    /// The smoothing parameters (`smoothing`).
    Smoothing,
    /// The spline degree (`spline degree`).
    SplineDegree,
    /// The difference penalty's order (`penalty order`).
    PenaltyOrder,
    /// Spline segments along h (`spline segments along h`).
    SegmentsAlongH,
    /// Spline segments along z (`spline segments along z`).
    SegmentsAlongZ,
    /// The number of spline coefficients (`spline coefficients`).
    SplineCoefficients,
    /// The number of scattered samples (`scattered points`).
    ScatteredPoints,
    /// The stress sign convention (`stress sign`).
    StressSign,
    /// The range of theta binned (`theta range`).
    ThetaRange,
    /// The number of theta bins (`bins`).
    Bins,
    /// A particle dump file (`dump`).
    Dump,
    /// The particles of a dump (`particles`).
    Particles,
    /// The coarse-graining kernel (`kernel`).
    Kernel,
    /// The coarse-graining kernel's width (`kernel width`).
    KernelWidth,
    /// C of omega = c f(u) + d (`factor of the monotone outer function`).
    OuterFactor,
    /// D of omega = c f(u) + d (`offset of the monotone outer function`).
    OuterOffset,
    /// The slit radius of a forward solve (`slit radius`).
    SlitRadius,
    /// The start height of the fan, a fraction of H (`start`).
    Start,
    /// The largest theta of a fan (`theta_max`).
    ThetaMax,
    /// Grid nodes per independent value (`correlated nodes`).
    CorrelatedNodes,
    /// The start of an exponent fit's range (`fit range start`).
    FitRangeStart,
    /// The end of an exponent fit's range (`fit range end`).
    FitRangeEnd,
    /// The data grid's lines along h (`grid lines along h`).
    GridLinesAlongH,
    /// The data grid's lines along z (`grid lines along z`).
    GridLinesAlongZ,
}

impl Quantity {
    /// Every quantity.
    pub const ALL: [Quantity; 73] = [
        Quantity::Omega,
        Quantity::Theta,
        Quantity::Family,
        Quantity::Label,
        Quantity::FoliationKind,
        Quantity::Orientation,
        Quantity::Mu,
        Quantity::Nu,
        Quantity::Pressure,
        Quantity::PPrime,
        Quantity::P,
        Quantity::Tau,
        Quantity::Law,
        Quantity::FrictionLaw,
        Quantity::QuadraticFrictionLaw,
        Quantity::Height,
        Quantity::RhoG,
        Quantity::Incline,
        Quantity::Rs,
        Quantity::InnerRadius,
        Quantity::OuterRadius,
        Quantity::Tol,
        Quantity::Tolerance,
        Quantity::Q,
        Quantity::Alpha,
        Quantity::AlphaRange,
        Quantity::FitAngle,
        Quantity::Widths,
        Quantity::CentrePositions,
        Quantity::Point,
        Quantity::Points,
        Quantity::Grid,
        Quantity::GridAxis,
        Quantity::GridR,
        Quantity::OutputSlice,
        Quantity::Parameter,
        Quantity::ParameterScan,
        Quantity::FreeParameter,
        Quantity::FreeParameters,
        Quantity::Bound,
        Quantity::Weights,
        Quantity::Sweep,
        Quantity::Data,
        Quantity::Column,
        Quantity::ColumnMap,
        Quantity::CorrelationLength,
        Quantity::Window,
        Quantity::Criterion,
        Quantity::SmoothingCriterion,
        Quantity::Smoothing,
        Quantity::SplineDegree,
        Quantity::PenaltyOrder,
        Quantity::SegmentsAlongH,
        Quantity::SegmentsAlongZ,
        Quantity::SplineCoefficients,
        Quantity::ScatteredPoints,
        Quantity::StressSign,
        Quantity::ThetaRange,
        Quantity::Bins,
        Quantity::Dump,
        Quantity::Particles,
        Quantity::Kernel,
        Quantity::KernelWidth,
        Quantity::OuterFactor,
        Quantity::OuterOffset,
        Quantity::SlitRadius,
        Quantity::Start,
        Quantity::ThetaMax,
        Quantity::CorrelatedNodes,
        Quantity::FitRangeStart,
        Quantity::FitRangeEnd,
        Quantity::GridLinesAlongH,
        Quantity::GridLinesAlongZ,
    ];

    /// The word the library's messages use.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Omega => "omega",
            Quantity::Theta => "theta",
            Quantity::Family => "family",
            Quantity::Label => "label",
            Quantity::FoliationKind => "foliation kind",
            Quantity::Orientation => "orientation",
            Quantity::Mu => "mu",
            Quantity::Nu => "nu",
            Quantity::Pressure => "pressure",
            Quantity::PPrime => "P'",
            Quantity::P => "P",
            Quantity::Tau => "tau",
            Quantity::Law => "law",
            Quantity::FrictionLaw => "friction law",
            Quantity::QuadraticFrictionLaw => "the quadratic friction law",
            Quantity::Height => "height",
            Quantity::RhoG => "rho_g",
            Quantity::Incline => "incline",
            Quantity::Rs => "rs",
            Quantity::InnerRadius => "inner radius",
            Quantity::OuterRadius => "outer radius",
            Quantity::Tol => "tol",
            Quantity::Tolerance => "tolerance",
            Quantity::Q => "q",
            Quantity::Alpha => "alpha",
            Quantity::AlphaRange => "alpha range",
            Quantity::FitAngle => "fit angle",
            Quantity::Widths => "widths",
            Quantity::CentrePositions => "centre positions",
            Quantity::Point => "point",
            Quantity::Points => "points",
            Quantity::Grid => "grid",
            Quantity::GridAxis => "grid axis",
            Quantity::GridR => "grid r",
            Quantity::OutputSlice => "output slice",
            Quantity::Parameter => "parameter",
            Quantity::ParameterScan => "parameter scan",
            Quantity::FreeParameter => "free parameter",
            Quantity::FreeParameters => "free parameters",
            Quantity::Bound => "bound",
            Quantity::Weights => "weights",
            Quantity::Sweep => "sweep",
            Quantity::Data => "data",
            Quantity::Column => "column",
            Quantity::ColumnMap => "column map",
            Quantity::CorrelationLength => "correlation length",
            Quantity::Window => "window",
            Quantity::Criterion => "criterion",
            Quantity::SmoothingCriterion => "smoothing criterion",
            Quantity::Smoothing => "smoothing",
            Quantity::SplineDegree => "spline degree",
            Quantity::PenaltyOrder => "penalty order",
            Quantity::SegmentsAlongH => "spline segments along h",
            Quantity::SegmentsAlongZ => "spline segments along z",
            Quantity::SplineCoefficients => "spline coefficients",
            Quantity::ScatteredPoints => "scattered points",
            Quantity::StressSign => "stress sign",
            Quantity::ThetaRange => "theta range",
            Quantity::Bins => "bins",
            Quantity::Dump => "dump",
            Quantity::Particles => "particles",
            Quantity::Kernel => "kernel",
            Quantity::KernelWidth => "kernel width",
            Quantity::OuterFactor => "factor of the monotone outer function",
            Quantity::OuterOffset => "offset of the monotone outer function",
            Quantity::SlitRadius => "slit radius",
            Quantity::Start => "start",
            Quantity::ThetaMax => "theta_max",
            Quantity::CorrelatedNodes => "correlated nodes",
            Quantity::FitRangeStart => "fit range start",
            Quantity::FitRangeEnd => "fit range end",
            Quantity::GridLinesAlongH => "grid lines along h",
            Quantity::GridLinesAlongZ => "grid lines along z",
        }
    }
}

impl std::fmt::Display for Quantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_quantity_has_its_own_name() {
        let mut names: Vec<&str> = Quantity::ALL.iter().map(|q| q.name()).collect();
        names.sort_unstable();
        let n = names.len();
        names.dedup();
        assert_eq!(names.len(), n, "two quantities share a name");
        assert!(names.iter().all(|s| !s.is_empty() && !s.starts_with('-')));
    }
}
