//! The eq. (18) check: at each point, the frame, its connection table and the
//! three divergences of the SFS stress, with how far they disagree.

use crate::error::Undefined;
use crate::kernel::divergence::{
    div_cartesian, div_closed_form, div_frame_with_scale, frame_and_stress,
};
use crate::kernel::frame::Connection;
use crate::kernel::outcome::{AtPoint, Outcome};
use crate::model::foliation::Foliation;
use crate::model::geometry::Geometry;
use crate::model::stress::StressModel;
use crate::quantity::Quantity;
use rayon::prelude::*;

/// Azimuth (rad) at which the 3D Cartesian cross-check is evaluated; a
/// generic angle, so that no Cartesian axis lines up with the frame.
pub const CARTESIAN_AZIMUTH: f64 = 0.7;

/// Default relative tolerance of the check.
pub const DEFAULT_TOL: f64 = 1e-10;

/// Everything computed at a point where the frame is defined.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PointValues {
    /// Angle of e1 with the z axis.
    pub theta: f64,
    /// d theta / dx^1.
    pub kappa1: f64,
    /// d theta / dx^3.
    pub kappa3: f64,
    /// e1 in Cartesian components at azimuth 0, (e_h, e_2, e_z).
    pub e1: [f64; 3],
    /// e2 likewise.
    pub e2: [f64; 3],
    /// e3 likewise.
    pub e3: [f64; 3],
    /// connection[a][b][c] = e_c . (grad_{e_a} e_b), indices 0..2 for e1..e3.
    pub connection: Connection,
    /// eq. (18) (or its planar form), components along (e1, e2, e3).
    pub div_closed_form: [f64; 3],
    /// The moving-frame formula.
    pub div_frame: [f64; 3],
    /// d_j sigma_ij of the embedded Cartesian field, projected.
    pub div_cartesian: [f64; 3],
    /// Largest |difference| between any two of the three, over components.
    pub abs_disagreement: f64,
    /// The largest of `rel_by_component`.
    pub rel_disagreement: f64,
    /// Per component c: the largest |difference| between two methods over
    /// the scale of that component, max |div_c| over the methods (or, for a
    /// component that vanishes to rounding, the largest |div| of the vector).
    pub rel_by_component: [f64; 3],
    /// Per component: decimal digits that the cancellation of the summed
    /// terms costs, log10(sum |terms_c| / scale_c) (0 when nothing cancels).
    /// Near the axis the 1/r hoop terms cancel for stresses regular there.
    pub digits_lost: [f64; 3],
    /// True when in some component the rounding noise (NOISE_ULPS eps times
    /// the larger of the summed |terms_c| and the size of the divergence, at
    /// which the Cartesian projection rounds) exceeds tol times that component's scale:
    /// the comparison cannot resolve tol there, and the point is not counted
    /// as agreeing. False when some component nevertheless differs by more
    /// than twice that noise: a disagreement that rounding cannot explain.
    pub ill_conditioned: bool,
}

/// Rounding noise of a sum of terms of total magnitude `terms`, in units of
/// that magnitude: a few roundings per term, with room to spare (the demo grid needs 10 of the 16).
pub const NOISE_ULPS: f64 = 16.0;

/// The per-component comparison of three divergences: relative
/// disagreements, digits lost, and whether tol can be resolved.
///
/// The rounding noise of component c is `NOISE_ULPS` eps times the larger
/// of its summed |terms| and the largest |component| of the moving-frame
/// divergence. The second is the Cartesian projection's share: the Cartesian
/// divergence is a vector of that size in (X, Y, Z), rounded there and
/// projected on the frame, so its rounding reaches every component at that
/// level even where a component's own terms are small or exactly 0 (where
/// the frame is reversed, e1's terms all vanish, and the Cartesian e1 is
/// rounding of theta's azimuthal gradient). It is taken from the moving-frame
/// values, so that a wrong Cartesian value cannot raise its own floor. A
/// component whose values all lie below its noise vanishes to rounding and
/// is judged on the scale of the vector. A component that cannot resolve
/// tol makes the point ill-conditioned, unless two methods differ there by
/// more than twice the noise, more than rounding explains: that is a
/// disagreement.
fn compare(values: [[f64; 3]; 3], term_scale: [f64; 3], tol: f64) -> ([f64; 3], [f64; 3], bool) {
    // f64::max drops NaN: a non-finite value anywhere is a disagreement
    // (NaN relative figures), never a silent 0.
    if values.iter().flatten().any(|v| !v.is_finite()) {
        return ([f64::NAN; 3], [0.0; 3], false);
    }
    let mag = |c: usize| values.iter().fold(0.0f64, |m, v| m.max(v[c].abs()));
    let vector = (0..3).map(mag).fold(0.0f64, f64::max);
    // The size of the moving-frame divergence (values[1]): finite here.
    let framed = values[1].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut rel = [0.0; 3];
    let mut lost = [0.0; 3];
    let mut undecided = false;
    let mut decided_disagreement = false;
    for c in 0..3 {
        let diff = (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .fold(0.0f64, |m, (i, j)| {
                m.max((values[i][c] - values[j][c]).abs())
            });
        // The terms are finite here: values[1] is their sum.
        let noise = NOISE_ULPS * f64::EPSILON * term_scale[c].max(framed);
        let own = mag(c);
        let scale = if own > noise { own } else { vector };
        if term_scale[c] > scale {
            // All digits are lost when the terms cancel to exactly 0.
            lost[c] = (term_scale[c] / scale).log10().min(-f64::EPSILON.log10());
        }
        if diff == 0.0 && noise == 0.0 {
            continue;
        }
        rel[c] = if diff == 0.0 { 0.0 } else { diff / scale };
        let resolvable = noise <= tol * scale;
        if !resolvable {
            // Beyond twice the noise, rel > 2 tol follows (noise > tol scale).
            if diff > 2.0 * noise {
                decided_disagreement = true;
            } else {
                undecided = true;
            }
        }
    }
    (rel, lost, undecided && !decided_disagreement)
}

/// The result at one point.
pub type PointCheck = AtPoint<Box<PointValues>>;

/// Summary over all points.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CheckSummary {
    /// Points evaluated.
    pub points: usize,
    /// Points where the frame is undefined.
    pub undefined: usize,
    /// Largest absolute disagreement.
    pub max_abs_disagreement: f64,
    /// Largest relative disagreement.
    pub max_rel_disagreement: f64,
    /// Where the relative disagreement is largest.
    pub worst_point: Option<[f64; 2]>,
    /// Points where the comparison cannot resolve `tol` (see
    /// [`PointValues::ill_conditioned`]).
    pub ill_conditioned: usize,
    /// Well-conditioned points where two divergences differ by more than
    /// `tol` (or a NaN appeared).
    pub disagreeing: usize,
    /// Most digits lost to cancellation at any point and component.
    pub max_digits_lost: f64,
    /// The tolerance the verdict uses.
    pub tol: f64,
    /// True when there is at least one point, every point is defined and
    /// well conditioned, and all three divergences agree within `tol` in
    /// every component on that component's scale. A NaN anywhere fails.
    pub agree: bool,
}

/// The whole check.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CheckReport {
    /// The scene.
    pub geometry: Geometry,
    /// Per point.
    pub points: Vec<PointCheck>,
    /// Summary.
    pub summary: CheckSummary,
}

/// Check eq. (18) at one point.
pub fn check_point<F: Foliation, S: StressModel>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    h: f64,
    z: f64,
    tol: f64,
) -> PointCheck {
    PointCheck {
        coords: [h, z],
        outcome: Outcome::from_result(
            evaluate(geometry, foliation, stress, h, z, tol).map(Box::new),
        ),
    }
}

fn evaluate<F: Foliation, S: StressModel>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    h: f64,
    z: f64,
    tol: f64,
) -> Result<PointValues, Undefined> {
    let (frame, jet) = frame_and_stress(geometry, foliation, stress, h, z)?;
    let closed = div_closed_form(&frame, &jet);
    let (framed, term_scale) = div_frame_with_scale(&frame, &jet);
    let cart = div_cartesian(geometry, foliation, stress, h, z, CARTESIAN_AZIMUTH)?;
    let mut abs = 0.0f64;
    for c in 0..3 {
        abs = abs
            .max((closed[c] - framed[c]).abs())
            .max((closed[c] - cart[c]).abs())
            .max((framed[c] - cart[c]).abs());
    }
    let (rel_by_component, digits_lost, ill_conditioned) =
        compare([closed, framed, cart], term_scale, tol);
    let rel = rel_by_component.iter().fold(0.0f64, |m, r| m.max(*r));
    Ok(PointValues {
        theta: frame.theta,
        kappa1: frame.kappa1,
        kappa3: frame.kappa3,
        e1: frame.e[0],
        e2: frame.e[1],
        e3: frame.e[2],
        connection: frame.connection,
        div_closed_form: closed,
        div_frame: framed,
        div_cartesian: cart,
        abs_disagreement: abs,
        rel_disagreement: rel,
        rel_by_component,
        digits_lost,
        ill_conditioned,
    })
}

/// Check eq. (18) at every point and summarise against `tol`.
pub fn run_check<F: Foliation + Sync, S: StressModel + Sync>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    points: &[[f64; 2]],
    tol: f64,
) -> crate::error::Result<CheckReport> {
    check_tolerance(tol)?;
    // Points are independent: evaluated on all cores, collected in order, and
    // summarised sequentially, so the report does not depend on the thread count.
    let points: Vec<PointCheck> = points
        .par_iter()
        .map(|p| check_point(geometry, foliation, stress, p[0], p[1], tol))
        .collect();
    let summary = summarise(&points, tol);
    Ok(CheckReport {
        geometry,
        points,
        summary,
    })
}

/// The summary and verdict of checked points against `tol`: AGREE needs at
/// least one point, none undefined, none ill-conditioned, and every
/// point's disagreement within tol (a NaN fails).
pub fn summarise(points: &[PointCheck], tol: f64) -> CheckSummary {
    let mut summary = CheckSummary {
        points: points.len(),
        undefined: 0,
        max_abs_disagreement: 0.0,
        max_rel_disagreement: 0.0,
        worst_point: None,
        ill_conditioned: 0,
        disagreeing: 0,
        max_digits_lost: 0.0,
        tol,
        agree: false,
    };
    let mut all_within = true;
    for p in points {
        match &p.outcome {
            Outcome::Ok(v) => {
                // `!(x <= tol)` latches NaN as a failure.
                let within = v.rel_disagreement <= tol;
                all_within &= within;
                summary.disagreeing += usize::from(!within && !v.ill_conditioned);
                summary.ill_conditioned += usize::from(v.ill_conditioned);
                for d in v.digits_lost {
                    summary.max_digits_lost = summary.max_digits_lost.max(d);
                }
                summary.max_abs_disagreement = summary.max_abs_disagreement.max(v.abs_disagreement);
                if summary.worst_point.is_none()
                    || v.rel_disagreement > summary.max_rel_disagreement
                {
                    summary.max_rel_disagreement = v.rel_disagreement;
                    summary.worst_point = Some(p.coords);
                }
            }
            Outcome::Undefined { .. } => summary.undefined += 1,
        }
    }
    summary.agree = !points.is_empty()
        && summary.undefined == 0
        && summary.ill_conditioned == 0
        && all_within
        && summary.max_rel_disagreement <= tol;
    summary
}

impl CheckSummary {
    /// The summary of two consecutive point sets checked against the same
    /// tol: counts add, maxima combine (a NaN disagreement stays), the worst
    /// point is the first of the largest, and the verdict is AGREE only when
    /// every non-empty part agrees and there is at least one point.
    pub fn merge(self, next: &CheckSummary) -> CheckSummary {
        let agree = self.points + next.points > 0
            && (self.points == 0 || self.agree)
            && (next.points == 0 || next.agree);
        let take = |a: f64, b: f64| if b.is_nan() || b > a { b } else { a };
        let later_worse = self.worst_point.is_none()
            || (next.worst_point.is_some()
                && next.max_rel_disagreement > self.max_rel_disagreement);
        CheckSummary {
            points: self.points + next.points,
            undefined: self.undefined + next.undefined,
            max_abs_disagreement: take(self.max_abs_disagreement, next.max_abs_disagreement),
            max_rel_disagreement: if later_worse {
                next.max_rel_disagreement
            } else {
                self.max_rel_disagreement
            },
            worst_point: if later_worse {
                next.worst_point
            } else {
                self.worst_point
            },
            ill_conditioned: self.ill_conditioned + next.ill_conditioned,
            disagreeing: self.disagreeing + next.disagreeing,
            max_digits_lost: take(self.max_digits_lost, next.max_digits_lost),
            tol: self.tol,
            agree,
        }
    }
}

/// The check's summary over a grid, streamed one grid line at a time (in
/// parallel within a line, merged in order), in memory independent of the
/// grid's size; `progress(done, total)` after each line.
pub fn summarise_grid<F: Foliation + Sync, S: StressModel + Sync>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    grid: &crate::model::points::Grid,
    tol: f64,
    progress: &mut dyn FnMut(usize, usize),
) -> crate::error::Result<CheckSummary> {
    check_tolerance(tol)?;
    let total = grid.a.n * grid.b.n;
    let mut acc = summarise(&[], tol);
    let mut line: Vec<PointCheck> = Vec::with_capacity(grid.b.n);
    for i in 0..grid.a.n {
        let h = grid.a.value(i);
        (0..grid.b.n)
            .into_par_iter()
            .map(|j| check_point(geometry, foliation, stress, h, grid.b.value(j), tol))
            .collect_into_vec(&mut line);
        acc = acc.merge(&summarise(&line, tol));
        progress((i + 1) * grid.b.n, total);
    }
    Ok(acc)
}

/// A check's relative tolerance: positive.
fn check_tolerance(tol: f64) -> crate::error::Result<f64> {
    crate::error::ensure(
        Quantity::Tol,
        tol,
        tol > 0.0,
        "the tolerance must be positive",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The summary tests' scene: sheets r = sqrt(z^2 + 1) and a stress of
    /// low-order polynomials in (r, z).
    fn hyperboloid_scene() -> (impl Foliation + Sync, impl StressModel + Sync) {
        use crate::model::foliation::LevelSet;
        use crate::model::stress::StressFields;
        let fol = LevelSet(crate::scalar_field!(|r, z| -(r - (z * z + 1.0).sqrt())));
        let st = StressFields {
            pp: crate::scalar_field!(|r, z| r * 0.2 + 1.3 - z * z * 0.4),
            p: crate::scalar_field!(|r, z| z * 0.5 + 1.0 - r * z * 0.3),
            tau: crate::scalar_field!(|r, z| -r * 0.1 + 0.4 + z * r * 0.25),
        };
        (fol, st)
    }

    #[test]
    fn merged_summaries_are_the_summary_of_all_points() {
        let (fol, st) = hyperboloid_scene();
        let mut agreed = 0;
        for g in ["0.0:1.2:7,0.05:0.5:5", "0.5:1.2:7,0.05:0.5:5"] {
            let grid = crate::model::points::parse_grid(g).unwrap();
            for tol in [1e-10, 1e-20] {
                let all =
                    run_check(Geometry::Axisymmetric, &fol, &st, &grid.points(), tol).unwrap();
                let streamed = summarise_grid(
                    Geometry::Axisymmetric,
                    &fol,
                    &st,
                    &grid,
                    tol,
                    &mut |_, _| {},
                )
                .unwrap();
                assert_eq!(all.summary, streamed, "{g}, tol {tol}");
                agreed += usize::from(streamed.agree);
            }
        }
        // Off the axis at tol 1e-10 the check agrees; on it, or at 1e-20, it does not.
        assert_eq!(agreed, 1);
        let empty = summarise(&[], 1e-10);
        assert!(!empty.agree && !empty.merge(&summarise(&[], 1e-10)).agree);
    }

    /// Merging the summaries of the two parts of any split is the summary
    /// of the whole: counts add (disagreeing, ill-conditioned, undefined in
    /// both parts), maxima combine, and of equal figures the first point
    /// is the worst.
    #[test]
    fn merging_at_any_split_is_the_summary_of_the_whole() {
        let tol = 1e-10;
        let undefined = |h: f64| PointCheck {
            coords: [h, 0.4],
            outcome: Outcome::from_result(Err(Undefined::OnAxis { r: 0.0 })),
        };
        let points = [
            sample(0.1, 1e-12, false),
            sample(0.2, 1e-3, false),
            undefined(0.25),
            sample(0.3, 1e-5, true),
            sample(0.35, 1e-3, false),
            sample(0.4, 2e-4, false),
            undefined(0.45),
            sample(0.5, 1e-6, true),
            sample(0.6, 3e-11, false),
        ];
        let whole = summarise(&points, tol);
        assert_eq!(
            (whole.disagreeing, whole.ill_conditioned, whole.undefined),
            (3, 2, 2)
        );
        assert_eq!(whole.worst_point, Some([0.2, 0.4]));
        for k in 0..=points.len() {
            let merged = summarise(&points[..k], tol).merge(&summarise(&points[k..], tol));
            assert_eq!(merged, whole, "split at {k}");
        }
    }

    /// The streamed grid check refuses a tolerance that is not positive, as
    /// [`run_check`] does, and reports progress after each grid line as the
    /// points done out of the grid's total.
    #[test]
    fn the_grid_check_reports_progress_by_lines_and_refuses_a_zero_tol() {
        use crate::model::foliation::LevelSet;
        use crate::model::stress::FormulaStress;
        let g = Geometry::Planar;
        let fol = LevelSet(crate::scalar_field!(|x, z| z - x * x * 0.3));
        let stress =
            FormulaStress::from_formulas(g, None, None, None, &crate::expr::Params::new()).unwrap();
        let grid = crate::model::points::parse_grid("-0.5:0.5:4,0.1:0.6:3").unwrap();
        let mut calls = Vec::new();
        let s = summarise_grid(g, &fol, &stress, &grid, 1e-10, &mut |done, total| {
            calls.push((done, total))
        })
        .unwrap();
        assert_eq!(calls, [(3, 12), (6, 12), (9, 12), (12, 12)]);
        assert_eq!(
            s,
            run_check(g, &fol, &stress, &grid.points(), 1e-10)
                .unwrap()
                .summary
        );
        for tol in [0.0, -1e-10, f64::NAN] {
            assert!(summarise_grid(g, &fol, &stress, &grid, tol, &mut |_, _| {}).is_err());
            assert!(run_check(g, &fol, &stress, &grid.points(), tol).is_err());
        }
    }

    #[test]
    fn a_nan_divergence_is_a_disagreement_not_agreement() {
        let good = [0.5, -1.2, 0.3];
        let (rel, _, ill) = compare([good, good, [0.5, f64::NAN, 0.3]], [1.0; 3], 1e-10);
        assert!(rel.iter().all(|r| r.is_nan()) && !ill);
        let within = rel[1] <= 1e-10;
        assert!(!within);
        let (rel, _, ill) = compare([good, good, good], [1.0; 3], 1e-10);
        assert_eq!(rel, [0.0; 3]);
        assert!(!ill);
    }

    fn sample(h: f64, rel: f64, ill: bool) -> PointCheck {
        use crate::model::foliation::LevelSet;
        use crate::model::stress::FormulaStress;
        let g = Geometry::Planar;
        let fol = LevelSet(crate::scalar_field!(|x, z| z - x * x * 0.3));
        let stress =
            FormulaStress::from_formulas(g, None, None, None, &crate::expr::Params::new()).unwrap();
        let mut p = check_point(g, &fol, &stress, h, 0.4, 1e-10);
        if let Outcome::Ok(v) = &mut p.outcome {
            v.rel_disagreement = rel;
            v.ill_conditioned = ill;
            v.digits_lost = [h, 0.0, 0.0];
        }
        p
    }

    /// The absolute disagreement is the largest difference between any two
    /// of the three divergences in any component.
    #[test]
    fn the_absolute_disagreement_is_the_largest_pairwise_difference() {
        let (fol, st) = hyperboloid_scene();
        let mut nonzero = 0;
        for (h, z) in [(0.7, 0.1), (1.1, 0.45), (1e-6, 0.3)] {
            let p = check_point(Geometry::Axisymmetric, &fol, &st, h, z, 1e-10);
            let Outcome::Ok(v) = &p.outcome else {
                panic!("undefined at ({h}, {z})");
            };
            let d = [v.div_closed_form, v.div_frame, v.div_cartesian];
            let mut expect = 0.0f64;
            for (i, j) in [(0, 1), (0, 2), (1, 2)] {
                for (a, b) in d[i].iter().zip(&d[j]) {
                    expect = expect.max((a - b).abs());
                }
            }
            assert_eq!(v.abs_disagreement, expect, "({h}, {z}): {d:?}");
            // The divergences are of order 1: a sum or a ratio in place of
            // a difference would be of order 1 too.
            assert!(expect < 1e-3, "({h}, {z}): {expect}");
            nonzero += usize::from(expect > 0.0);
        }
        // Near the axis the Cartesian divergence differs by rounding.
        assert!(nonzero > 0);
    }

    #[test]
    fn the_summary_counts_each_kind_of_point() {
        let tol = 1e-10;
        let good = [sample(0.1, 1e-12, false), sample(0.2, 3e-11, false)];
        let s = summarise(&good, tol);
        assert!(s.agree);
        assert_eq!(
            (s.points, s.undefined, s.ill_conditioned, s.disagreeing),
            (2, 0, 0, 0)
        );
        assert_eq!(s.worst_point, Some([0.2, 0.4]));
        assert_eq!(s.max_rel_disagreement, 3e-11);
        assert_eq!(s.max_digits_lost, 0.2);
        // The worst point is the largest, whatever the order.
        let s = summarise(&[sample(0.2, 3e-11, false), sample(0.1, 1e-12, false)], tol);
        assert_eq!(s.worst_point, Some([0.2, 0.4]));
        // Of equal figures the first is the worst point, as in `merge`.
        let tie = [sample(0.1, 3e-11, false), sample(0.2, 3e-11, false)];
        assert_eq!(summarise(&tie, tol).worst_point, Some([0.1, 0.4]));
        let halves = summarise(&tie[..1], tol).merge(&summarise(&tie[1..], tol));
        assert_eq!(halves, summarise(&tie, tol));

        let mixed = [
            sample(0.1, 1e-12, false),
            sample(0.2, 1e-3, false),
            sample(0.3, 1e-5, true),
            sample(0.4, f64::NAN, false),
        ];
        let s = summarise(&mixed, tol);
        assert!(!s.agree);
        assert_eq!((s.ill_conditioned, s.disagreeing), (1, 2));
        assert_eq!(s.worst_point, Some([0.2, 0.4]));
        assert_eq!(s.max_digits_lost, 0.4);
        // One disagreeing point alone is enough to fail, even if the largest
        // relative figure is within tol (a NaN).
        let s = summarise(
            &[sample(0.1, 1e-12, false), sample(0.4, f64::NAN, false)],
            tol,
        );
        assert!(!s.agree);
        assert_eq!(s.disagreeing, 1);
        assert!(!summarise(&[], tol).agree);
    }

    #[test]
    fn the_comparison_is_scale_free_and_reports_no_digits_lost_without_cancellation() {
        let a = [0.5, 0.0, -0.25];
        let b = [0.5 + 2f64.powi(-45), 0.0, -0.25];
        let (rel1, lost1, ill1) = compare([a, a, b], [0.5, 0.0, 0.25], 1e-10);
        let k = 2f64.powi(20); // exact scaling
        let sc = |v: [f64; 3]| v.map(|x| x * k);
        let (rel2, lost2, ill2) = compare([sc(a), sc(a), sc(b)], [0.5 * k, 0.0, 0.25 * k], 1e-10);
        assert!(!ill1 && !ill2);
        for c in 0..3 {
            assert!(
                (rel1[c] - rel2[c]).abs() <= 1e-12 * rel1[c].abs().max(1e-30),
                "{rel1:?} {rel2:?}"
            );
            assert!(lost1[c] == 0.0 && lost2[c] == 0.0, "{lost1:?} {lost2:?}");
        }
        // A component whose terms cancel from 1e4 to 1: four digits lost.
        let (_, lost, ill) = compare([[1.0, 0.0, 0.0]; 3], [1e4, 0.0, 0.0], 1e-10);
        assert!((lost[0] - 4.0).abs() < 1e-12 && !ill, "{lost:?}");
        // Cancellation beyond what tol can resolve is ill-conditioned.
        let (_, _, ill) = compare([[1.0, 0.0, 0.0]; 3], [1e9, 0.0, 0.0], 1e-10);
        assert!(ill);
    }

    /// The corners of the comparison (pinned: mutants of its zero tests went
    /// unnoticed, docs/reliability.md): exact zeros agree with nothing lost;
    /// terms that cancel to exactly 0 lose every digit and cannot resolve
    /// tol; and a component whose terms are all zero still reports a
    /// disagreement between the methods.
    #[test]
    fn zeros_total_cancellation_and_a_disagreement_without_terms() {
        let (rel, lost, ill) = compare([[0.0; 3]; 3], [0.0; 3], 1e-10);
        assert_eq!((rel, lost, ill), ([0.0; 3], [0.0; 3], false));
        let (_, lost, ill) = compare([[0.0; 3]; 3], [1.0, 0.0, 0.0], 1e-10);
        assert_eq!(lost[0], -f64::EPSILON.log10());
        assert!(ill);
        let (rel, _, _) = compare(
            [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.5]],
            [1.0, 0.0, 0.0],
            1e-10,
        );
        assert!(rel[2] > 0.4, "{rel:?}");
        // Likewise with no noise at all: no terms and a zero moving-frame
        // divergence, but another method is not zero.
        let (rel, _, ill) = compare([[0.0, 0.0, 0.5], [0.0; 3], [0.0; 3]], [0.0; 3], 1e-10);
        assert!(rel[2] == 1.0 && !ill, "{rel:?}");
    }

    /// The Cartesian projection's rounding floor: where a component's own
    /// terms are all exactly 0 (e1 where the frame is reversed) but the
    /// divergence is not, a Cartesian value at the level of the vector's
    /// rounding is no disagreement; the floor comes from the moving-frame
    /// divergence, so a large wrong Cartesian value still disagrees.
    #[test]
    fn a_component_without_terms_is_judged_above_the_projection_rounding() {
        let exact = [0.0, -7.88, 6.38];
        let terms = [0.0, 8.0, 7.0];
        let cart = [2.7e-31, -7.88, 6.38];
        let (rel, _, ill) = compare([exact, exact, cart], terms, 1e-10);
        assert!(!ill && rel[0] < 1e-30, "{rel:?}");
        // Just below and just above the floor, 16 eps 7.88 = 2.8e-14.
        let floor = NOISE_ULPS * f64::EPSILON * 7.88;
        let (rel, _, ill) = compare([exact, exact, [0.9 * floor, -7.88, 6.38]], terms, 1e-10);
        assert!(!ill && rel[0] < 1e-14, "{rel:?}");
        let (rel, _, _) = compare([exact, exact, [1.1 * floor, -7.88, 6.38]], terms, 1e-10);
        assert!(rel[0] > 0.9, "{rel:?}");
        // At the floor exactly (16 eps 1 = 2^-48) a component still vanishes
        // to rounding: judged on the vector's scale.
        let unit = [0.0, 1.0, 0.0];
        let at_floor = [NOISE_ULPS * f64::EPSILON, 1.0, 0.0];
        let (rel, _, ill) = compare([at_floor, unit, unit], [0.0, 1.0, 0.0], 1e-10);
        assert!(!ill && rel[0] == NOISE_ULPS * f64::EPSILON, "{rel:?}");
        // A wrong Cartesian vector does not raise the floor of the others.
        let (rel, _, ill) = compare([exact, exact, [1e20, -7.88, 6.38]], terms, 1e-10);
        assert!(!ill && rel[0] >= 1.0, "{rel:?}");
    }

    /// A component that cannot resolve tol is ill-conditioned only while
    /// its differences are within twice the noise; beyond that rounding
    /// cannot explain them, and the point disagrees.
    #[test]
    fn a_difference_beyond_twice_the_noise_disagrees_even_where_tol_is_unresolvable() {
        // e2 = 1e-6 with terms of 1: noise 16 eps > tol 1e-10 times 1e-6.
        let noise = NOISE_ULPS * f64::EPSILON;
        let base = [1.0, 1e-6, 0.0];
        let with = |d: f64| [1.0, 1e-6 + d, 0.0];
        let terms = [1.0, 1.0, 0.0];
        for (d, ill_expected) in [(1.5 * noise, true), (2.5 * noise, false), (1e-6, false)] {
            let (rel, _, ill) = compare([base, base, with(d)], terms, 1e-10);
            assert_eq!(ill, ill_expected, "d = {d:e}: {rel:?}");
            assert!(rel[1] > 1e-10, "d = {d:e}: {rel:?}");
        }
        // Exactly twice the noise is still within rounding (2^-20 + 2^-47
        // against 2^-20: exact, with noise 16 eps = 2^-48).
        let (b, d) = (
            [1.0, 2f64.powi(-20), 0.0],
            [1.0, 2f64.powi(-20) + 2f64.powi(-47), 0.0],
        );
        assert_eq!(2.0 * noise, 2f64.powi(-47));
        let (_, _, ill) = compare([b, b, d], terms, 1e-10);
        assert!(ill);
        // Resolvable differences below twice the noise are judged on tol.
        let (rel, _, ill) = compare([base, base, with(1.5 * noise)], terms, 1e-6);
        assert!(!ill && rel[1] < 1e-6, "{rel:?}");
    }
}
