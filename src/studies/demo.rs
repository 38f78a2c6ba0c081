//! The embedded default scene: the split-bottom Couette cell with an
//! error-function foliation (the experiments' surface profiles are error
//! functions of (r - R_c)/W; conventions.md, "Experimental context").
//!
//! omega = 0.5 erfc((r - Rc(z))/W(z)), Rc = Rs (1 - (z/Rs)^(5/2)),
//! W = W0 ((z + z0)/H)^0.4, with Rs = 1, H = 0.6, W0 = 0.08, z0 = 0.02;
//! hydrostatic pressure P = rho g (H - z), tau = mu P, P' = P, mu = 0.4.

use crate::ad::special;
use crate::ad::DualF64;
use crate::model::field::{Monotone, MonotoneOuter, ScalarField};
use crate::model::stress::StressModel;

/// q of the orientation-dependent friction in the demo's headline (the reference's figure).
pub const DEMO_Q: f64 = 1.5;

/// Parameters of the demo scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DemoScene {
    /// Slit radius R_s.
    pub rs: f64,
    /// Filling height H.
    pub height: f64,
    /// Width scale W0.
    pub w0: f64,
    /// Height offset z0 of the width law.
    pub z0: f64,
    /// rho g.
    pub rho_g: f64,
    /// Effective friction mu = tau/P.
    pub mu: f64,
}

impl Default for DemoScene {
    fn default() -> Self {
        DemoScene {
            rs: 1.0,
            height: 0.6,
            w0: 0.08,
            z0: 0.02,
            rho_g: 1.0,
            mu: 0.4,
        }
    }
}

impl DemoScene {
    /// The level function omega(r, z) as a formula of the expression language
    /// (the same field as [`DemoOmega`], for the command line).
    pub fn omega_formula(&self) -> String {
        format!(
            "0.5*erfc((r - {rs}*(1 - (z/{rs})^2.5))/({w0}*((z + {z0})/{h})^0.4))",
            rs = self.rs,
            w0 = self.w0,
            z0 = self.z0,
            h = self.height
        )
    }

    /// The demo's level function, as Rust code generic over the dual type.
    pub fn omega(&self) -> DemoOmega {
        DemoOmega(*self)
    }

    /// The same omega = 0.5 erfc(u) with its monotone outer layer declared
    /// ([`MonotoneOuter`]): differentiated through u = (r - Rc)/W, as the
    /// formula path differentiates the formula (`Expr::level_core`). The
    /// same sheets and orientation as [`DemoScene::omega`]. (The factor 0.5
    /// is valid, so this never fails; the `Result` is `MonotoneOuter::new`'s.)
    pub fn omega_through_erfc(&self) -> crate::error::Result<MonotoneOuter<DemoArgument>> {
        MonotoneOuter::new(Monotone::Erfc, 0.5, DemoArgument(*self), 0.0)
    }

    /// The demo's stress: hydrostatic P, tau = mu P, P' = P.
    pub fn stress(&self) -> DemoStress {
        DemoStress(*self)
    }

    /// The centre of the shear zone, Rc(z) = Rs (1 - (z/Rs)^(5/2)).
    pub fn center(&self, z: f64) -> f64 {
        self.rs * (1.0 - (z / self.rs).powf(2.5))
    }
}

/// omega(r, z) of the demo scene.
#[derive(Clone, Copy, Debug)]
pub struct DemoOmega(pub DemoScene);

impl ScalarField for DemoOmega {
    #[inline]
    fn value<D: DualF64>(&self, r: D, z: D) -> D {
        special::erfc(DemoArgument(self.0).value(r, z)) * 0.5
    }
}

/// u(r, z) = (r - Rc(z))/W(z) of the demo scene, the core of
/// [`DemoScene::omega_through_erfc`].
#[derive(Clone, Copy, Debug)]
pub struct DemoArgument(pub DemoScene);

impl ScalarField for DemoArgument {
    #[inline]
    fn value<D: DualF64>(&self, r: D, z: D) -> D {
        let s = &self.0;
        // The crate's powers (one libm pow or x^2 sqrt(x), and derivatives
        // that exist at 0), not num-dual's.
        let rc = (-special::powf(z / s.rs, 2.5) + 1.0) * s.rs;
        // 1/W = ((z + z0)/H)^(-0.4) / W0: a power instead of a division.
        let w_inv = special::powf((z + s.z0) / s.height, -0.4) * (1.0 / s.w0);
        (r - rc) * w_inv
    }
}

/// The demo's stress model.
#[derive(Clone, Copy, Debug)]
pub struct DemoStress(pub DemoScene);

impl StressModel for DemoStress {
    #[inline]
    fn components<D: DualF64>(&self, _r: D, z: D, _theta: D) -> [D; 3] {
        let p = (-z + self.0.height) * self.0.rho_g;
        [p, p, p * self.0.mu]
    }
}

/// What `shearfree demo` computes: the eq. (18) check on a grid of the demo
/// scene and the frame along the centre of the shear zone.
#[derive(Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct DemoReport {
    /// The scene's parameters.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub scene: DemoScene,
    /// The scene's level function as a formula.
    pub omega: String,
    /// The grid the check ran on.
    pub grid: crate::model::points::Grid,
    /// The check over the grid.
    pub check: crate::kernel::check::CheckSummary,
    /// (z, r, theta, kappa1, kappa3) at r = Rc(z) for a few heights.
    pub center_line: Vec<[f64; 5]>,
    /// Unger's centre curve for the demo's H and Rs, or why there is none.
    pub unger: Result<crate::studies::unger::UngerSolution, crate::studies::unger::UngerError>,
    /// The power-law family scan for alpha in {0, 0.4, 1}.
    pub family_scan: Vec<crate::studies::family_scan::ScanResult>,
    /// The planar tension test for alpha = 0.5 and 1.5.
    pub tension: Vec<crate::studies::tension::TensionResult>,
    /// The small-theta exponent for q = 1.5 (curves left out).
    pub small_theta: crate::studies::small_theta::SmallThetaReport,
}

#[cfg(feature = "serde")]
impl serde::Serialize for crate::model::points::Grid {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("Grid", 2)?;
        st.serialize_field("a", &[self.a.start, self.a.end, self.a.n as f64])?;
        st.serialize_field("b", &[self.b.start, self.b.end, self.b.n as f64])?;
        st.end()
    }
}

/// Run the demo: check eq. (18) on a 36 x 26 grid over r in [0.5, 1.2],
/// z in [0.05, 0.55], and sample the frame on the centre line.
///
/// Fails only if a study it runs fails (the family scan needs Unger's curve
/// at the demo's height, the tension test and the small-theta analysis their
/// valid parameters); Unger's own "no band" is part of the report.
pub fn run_demo(scene: &DemoScene) -> crate::error::Result<DemoReport> {
    use crate::kernel::check::{run_check, DEFAULT_TOL};
    use crate::kernel::frame::ShearFreeFrame;
    use crate::model::foliation::LevelSet;
    use crate::model::geometry::Geometry;
    use crate::model::points::{Axis, Grid};
    let grid = Grid {
        a: Axis {
            start: 0.5,
            end: 1.2,
            n: 36,
            log: false,
        },
        b: Axis {
            start: 0.05,
            end: 0.55,
            n: 26,
            log: false,
        },
    };
    let foliation = LevelSet(scene.omega());
    let report = run_check(
        Geometry::Axisymmetric,
        &foliation,
        &scene.stress(),
        &grid.points(),
        DEFAULT_TOL,
    )?;
    let center_line = [0.1, 0.2, 0.3, 0.4, 0.5]
        .iter()
        .filter_map(|&z| {
            let r = scene.center(z);
            ShearFreeFrame::at(Geometry::Axisymmetric, &foliation, r, z)
                .ok()
                .map(|f| [z, r, f.theta, f.kappa1, f.kappa3])
        })
        .collect();
    let unger =
        crate::studies::unger::solve(scene.height, scene.rs, &Default::default()).map(|mut s| {
            s.curve.clear();
            s
        });
    let scan_opt = crate::studies::family_scan::ScanOptions {
        height: scene.height,
        rs: scene.rs,
        ..Default::default()
    };
    let family_scan =
        crate::studies::family_scan::family_scan(&[0.0, 0.4, 1.0], &scan_opt, scene.mu)
            .map(|v| {
                v.into_iter()
                    .map(|mut r| {
                        r.curves.clear();
                        r
                    })
                    .collect()
            })
            .map_err(|e| crate::error::Error::Study {
                what: "the family scan",
                source: Box::new(e),
            })?;
    let tension = [0.5, 1.5]
        .iter()
        .map(|&a| {
            crate::studies::tension::tension_test(
                a,
                scene.height,
                scene.rho_g,
                &crate::studies::tension::DEFAULT_AMPLITUDES,
                19,
            )
        })
        .collect::<crate::error::Result<Vec<_>>>()?;
    let mut small_theta = crate::studies::small_theta::small_theta_analysis(
        &crate::studies::small_theta::SmallThetaOptions::new(DEMO_Q),
    )?;
    small_theta.curves.clear();
    Ok(DemoReport {
        scene: *scene,
        omega: scene.omega_formula(),
        grid,
        check: report.summary,
        center_line,
        unger,
        family_scan,
        tension,
        small_theta,
    })
}
